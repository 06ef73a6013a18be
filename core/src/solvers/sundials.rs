//! A thin safe layer over `sundials-sys` 0.6 (SUNDIALS 7.1, vendored and statically linked).
//!
//! * RAII owners of a `SUNContext`, serial `N_Vector`s, a dense `SUNMatrix`, a dense
//!   `SUNLinearSolver`, and the IDA memory block ([`Ida`]; ARKODE's is in `super::arkode`).
//! * Direct linear solvers behind SUNDIALS' custom `SUNLinearSolver` interface
//!   ([`DirectSolver`]): a stack-allocated dense LU of fixed size ([`FixedLu`], instead of the
//!   generic SUNLinSol_Dense) and a block elimination for the five-bar's Newton matrices
//!   ([`BlockLu`]); SUNLinSol_Dense stays available ([`LinearSolverKind::SundialsDense`]).
//! * Flag-to-name mapping ([`ida_flag_name`], [`ls_flag_name`]; `arkode::ark_flag_name`) so that failures
//!   surface as [`PlantError::Solver`] carrying e.g. `"IDA_CONV_FAIL"`.
//! * The residual / right-hand side / Jacobian / root callbacks are generic `extern "C"`
//!   trampolines into a Rust trait object ([`DaeSystem`], [`OdeSystem`]) whose storage is
//!   reached through IDA's / ARKODE's `user_data`. A panic inside a callback is caught
//!   (`catch_unwind`) and turned into an unrecoverable error code (-1); it never unwinds into C.
//!
//! SUNDIALS' default error handler prints to stderr; the [`Context`] replaces it with one that
//! records the last message ([`Context::last_error_message`]), so that an FMU stays silent and
//! can forward the text to its logger.
//!
//! Ownership and drop order: every SUNDIALS object keeps a pointer to its context. Each wrapper
//! therefore holds an `Rc<Context>`, so the context is freed last. The composite owners
//! [`Ida`] and `arkode::Erk` hold every `Rc` clone of their context and never hand one out, which
//! makes moving the whole solver to another thread sound (`unsafe impl Send`).

use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_long, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;
use std::rc::Rc;

use sundials_sys as sys;

use super::PlantError;

// ---------------------------------------------------------------------------------------------
// Flag names
// ---------------------------------------------------------------------------------------------

/// Name of an IDA return flag (`IDASolve`, `IDAInit`, `IDASet*`, ...).
pub fn ida_flag_name(flag: i32) -> &'static str {
    match flag {
        0 => "IDA_SUCCESS",
        1 => "IDA_TSTOP_RETURN",
        2 => "IDA_ROOT_RETURN",
        99 => "IDA_WARNING",
        -1 => "IDA_TOO_MUCH_WORK",
        -2 => "IDA_TOO_MUCH_ACC",
        -3 => "IDA_ERR_FAIL",
        -4 => "IDA_CONV_FAIL",
        -5 => "IDA_LINIT_FAIL",
        -6 => "IDA_LSETUP_FAIL",
        -7 => "IDA_LSOLVE_FAIL",
        -8 => "IDA_RES_FAIL",
        -9 => "IDA_REP_RES_ERR",
        -10 => "IDA_RTFUNC_FAIL",
        -11 => "IDA_CONSTR_FAIL",
        -12 => "IDA_FIRST_RES_FAIL",
        -13 => "IDA_LINESEARCH_FAIL",
        -14 => "IDA_NO_RECOVERY",
        -15 => "IDA_NLS_INIT_FAIL",
        -16 => "IDA_NLS_SETUP_FAIL",
        -17 => "IDA_NLS_FAIL",
        -20 => "IDA_MEM_NULL",
        -21 => "IDA_MEM_FAIL",
        -22 => "IDA_ILL_INPUT",
        -23 => "IDA_NO_MALLOC",
        -24 => "IDA_BAD_EWT",
        -25 => "IDA_BAD_K",
        -26 => "IDA_BAD_T",
        -27 => "IDA_BAD_DKY",
        -28 => "IDA_VECTOROP_ERR",
        -29 => "IDA_CONTEXT_ERR",
        -99 => "IDA_UNRECOGNIZED_ERROR",
        _ => "IDA_UNKNOWN_FLAG",
    }
}

/// Name of a linear-solver-interface flag (`IDASetLinearSolver`, `CVodeSetJacFn`, ...);
/// `prefix` is `"IDALS"` or `"CVLS"`.
pub fn ls_flag_name(prefix: &'static str, flag: i32) -> &'static str {
    let ida = prefix == "IDALS";
    match (flag, ida) {
        (0, true) => "IDALS_SUCCESS",
        (0, false) => "CVLS_SUCCESS",
        (-1, true) => "IDALS_MEM_NULL",
        (-1, false) => "CVLS_MEM_NULL",
        (-2, true) => "IDALS_LMEM_NULL",
        (-2, false) => "CVLS_LMEM_NULL",
        (-3, true) => "IDALS_ILL_INPUT",
        (-3, false) => "CVLS_ILL_INPUT",
        (-4, true) => "IDALS_MEM_FAIL",
        (-4, false) => "CVLS_MEM_FAIL",
        (-5, true) => "IDALS_PMEM_NULL",
        (-5, false) => "CVLS_PMEM_NULL",
        (-6, true) => "IDALS_JACFUNC_UNRECVR",
        (-6, false) => "CVLS_JACFUNC_UNRECVR",
        (-7, true) => "IDALS_JACFUNC_RECVR",
        (-7, false) => "CVLS_JACFUNC_RECVR",
        (-8, true) => "IDALS_SUNMAT_FAIL",
        (-8, false) => "CVLS_SUNMAT_FAIL",
        (-9, true) => "IDALS_SUNLS_FAIL",
        (-9, false) => "CVLS_SUNLS_FAIL",
        (_, true) => "IDALS_UNKNOWN_FLAG",
        (_, false) => "CVLS_UNKNOWN_FLAG",
    }
}

pub(crate) fn solver_error(function: &'static str, flag: i32, flag_name: &'static str, t: f64) -> PlantError {
    PlantError::Solver { function, flag, flag_name, t }
}

/// `Ok(flag)` for flag ≥ 0, else the typed error naming the flag by `name_of`.
#[inline]
pub(crate) fn check_flag(
    function: &'static str,
    flag: c_int,
    t: f64,
    name_of: fn(i32) -> &'static str,
) -> Result<c_int, PlantError> {
    if flag < 0 {
        Err(solver_error(function, flag, name_of(flag), t))
    } else {
        Ok(flag)
    }
}

#[inline]
fn check_ida(function: &'static str, flag: c_int, t: f64) -> Result<c_int, PlantError> {
    check_flag(function, flag, t, ida_flag_name)
}

#[inline]
fn check_ls(prefix: &'static str, function: &'static str, flag: c_int) -> Result<(), PlantError> {
    if flag < 0 {
        Err(solver_error(function, flag, ls_flag_name(prefix, flag), f64::NAN))
    } else {
        Ok(())
    }
}

pub(crate) fn null_error(function: &'static str) -> PlantError {
    solver_error(function, -1, "NULL_RETURN", f64::NAN)
}

/// Runs a callback body, turning a panic into the unrecoverable code -1.
#[inline]
fn guard<F: FnOnce() -> c_int>(f: F) -> c_int {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(-1)
}

// ---------------------------------------------------------------------------------------------
// Context
// ---------------------------------------------------------------------------------------------

/// Owner of a `SUNContext` whose error handler records the last message instead of printing it.
pub struct Context {
    ptr: sys::SUNContext,
    last_error: Box<RefCell<String>>,
}

unsafe extern "C" fn record_error(
    line: c_int,
    func: *const c_char,
    _file: *const c_char,
    msg: *const c_char,
    err_code: sys::SUNErrCode,
    err_user_data: *mut c_void,
    _sunctx: sys::SUNContext,
) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        if err_user_data.is_null() {
            return;
        }
        let sink = &*(err_user_data as *const RefCell<String>);
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        if let Ok(mut s) = sink.try_borrow_mut() {
            *s = format!("{} (line {line}, code {err_code}): {}", text(func), text(msg));
        }
    }));
}

impl Context {
    pub fn new() -> Result<Rc<Self>, PlantError> {
        let mut ptr: sys::SUNContext = ptr::null_mut();
        // SAFETY: plain FFI constructor; SUN_COMM_NULL as there is no MPI.
        let flag = unsafe { sys::SUNContext_Create(sys::SUN_COMM_NULL, &mut ptr) };
        if flag != 0 || ptr.is_null() {
            return Err(solver_error("SUNContext_Create", flag, "SUN_ERR_CONTEXT_CREATE", f64::NAN));
        }
        let last_error = Box::new(RefCell::new(String::new()));
        // SAFETY: ptr is a valid context; the sink outlives it (freed after SUNContext_Free).
        unsafe {
            sys::SUNContext_ClearErrHandlers(ptr);
            sys::SUNContext_PushErrHandler(
                ptr,
                Some(record_error),
                &*last_error as *const RefCell<String> as *mut c_void,
            );
        }
        Ok(Rc::new(Context { ptr, last_error }))
    }

    #[inline]
    pub fn as_raw(&self) -> sys::SUNContext {
        self.ptr
    }

    /// The last error message reported by SUNDIALS through this context (empty if none).
    pub fn last_error_message(&self) -> String {
        self.last_error.borrow().clone()
    }

    pub fn clear_error_message(&self) {
        self.last_error.borrow_mut().clear();
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: every object created with this context holds an Rc to it, so none is alive.
        unsafe {
            sys::SUNContext_Free(&mut self.ptr);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// N_Vector, dense SUNMatrix, dense SUNLinearSolver
// ---------------------------------------------------------------------------------------------

/// A serial `N_Vector` of fixed length.
pub struct NVector {
    ptr: sys::N_Vector,
    len: usize,
    _ctx: Rc<Context>,
}

impl NVector {
    pub fn new(ctx: &Rc<Context>, len: usize) -> Result<Self, PlantError> {
        // SAFETY: FFI constructor with a valid context.
        let ptr = unsafe { sys::N_VNew_Serial(len as sys::sunindextype, ctx.as_raw()) };
        if ptr.is_null() {
            return Err(null_error("N_VNew_Serial"));
        }
        let mut v = NVector { ptr, len, _ctx: ctx.clone() };
        v.as_mut_slice().fill(0.0);
        Ok(v)
    }

    pub fn from_slice(ctx: &Rc<Context>, data: &[f64]) -> Result<Self, PlantError> {
        let mut v = Self::new(ctx, data.len())?;
        v.as_mut_slice().copy_from_slice(data);
        Ok(v)
    }

    #[inline]
    pub fn as_raw(&self) -> sys::N_Vector {
        self.ptr
    }

    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        // SAFETY: a serial vector owns `len` contiguous reals.
        unsafe { std::slice::from_raw_parts(sys::N_VGetArrayPointer(self.ptr), self.len) }
    }

    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        // SAFETY: as above, and &mut self guarantees exclusive access.
        unsafe { std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(self.ptr), self.len) }
    }
}

impl Drop for NVector {
    fn drop(&mut self) {
        // SAFETY: we own the vector.
        unsafe { sys::N_VDestroy(self.ptr) }
    }
}

/// A dense `SUNMatrix` (column-major).
pub struct DenseMatrix {
    ptr: sys::SUNMatrix,
    _ctx: Rc<Context>,
}

impl DenseMatrix {
    pub fn new(ctx: &Rc<Context>, rows: usize, cols: usize) -> Result<Self, PlantError> {
        // SAFETY: FFI constructor with a valid context.
        let ptr = unsafe { sys::SUNDenseMatrix(rows as sys::sunindextype, cols as sys::sunindextype, ctx.as_raw()) };
        if ptr.is_null() {
            return Err(null_error("SUNDenseMatrix"));
        }
        Ok(DenseMatrix { ptr, _ctx: ctx.clone() })
    }

    #[inline]
    pub fn as_raw(&self) -> sys::SUNMatrix {
        self.ptr
    }
}

impl Drop for DenseMatrix {
    fn drop(&mut self) {
        // SAFETY: we own the matrix.
        unsafe { sys::SUNMatDestroy(self.ptr) }
    }
}

/// A mutable view of a dense `n × n` matrix handed to a Jacobian callback (column-major).
pub struct DenseMut<'a> {
    data: &'a mut [f64],
    n: usize,
}

impl<'a> DenseMut<'a> {
    /// Wraps a column-major `n × n` array.
    pub fn new(data: &'a mut [f64], n: usize) -> Self {
        assert_eq!(data.len(), n * n);
        DenseMut { data, n }
    }
    #[inline]
    pub fn n(&self) -> usize {
        self.n
    }
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[j * self.n + i] = v;
    }
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        self.data[j * self.n + i] += v;
    }
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[j * self.n + i]
    }
    #[inline]
    pub fn zero(&mut self) {
        self.data.fill(0.0);
    }
}

/// LU factorisation with partial pivoting of a fixed-size N × N matrix, on the stack.
///
/// Replaces SUNDIALS' generic dense LU (SUNLinSol_Dense) for the small systems here. All inner
/// loops run over the full, constant length N (the factors are kept in zero-padded columns), so
/// they unroll and vectorise; that costs a few redundant multiplications by zero but is several
/// times faster than triangular loops of varying length at these sizes.
#[derive(Clone, Debug)]
pub struct FixedLu<const N: usize> {
    /// Columns of L strictly below the diagonal (zero elsewhere; unit diagonal implied).
    l: [[f64; N]; N],
    /// Columns of U strictly above the diagonal (zero elsewhere).
    u: [[f64; N]; N],
    /// 1 / U_kk.
    dinv: [f64; N],
    piv: [usize; N],
    ok: bool,
}

impl<const N: usize> Default for FixedLu<N> {
    fn default() -> Self {
        FixedLu { l: [[0.0; N]; N], u: [[0.0; N]; N], dinv: [0.0; N], piv: [0; N], ok: false }
    }
}

impl<const N: usize> FixedLu<N> {
    /// Factors the column-major matrix `data` (length N²); false if it is singular.
    pub fn factor(&mut self, data: &[f64]) -> bool {
        let mut a = [[0.0; N]; N];
        for (j, col) in a.iter_mut().enumerate() {
            col.copy_from_slice(&data[j * N..(j + 1) * N]);
        }
        self.ok = false;
        for k in 0..N {
            let mut p = k;
            let mut m = a[k][k].abs();
            for (i, x) in a[k].iter().enumerate().skip(k + 1) {
                if x.abs() > m {
                    m = x.abs();
                    p = i;
                }
            }
            self.piv[k] = p;
            if m == 0.0 || !m.is_finite() {
                return false;
            }
            if p != k {
                for col in a.iter_mut() {
                    col.swap(k, p);
                }
                for col in self.l[..k].iter_mut() {
                    col.swap(k, p);
                }
            }
            let inv = 1.0 / a[k][k];
            self.dinv[k] = inv;
            let mut lk = [0.0; N];
            for i in k + 1..N {
                lk[i] = a[k][i] * inv;
            }
            for col in a[k + 1..].iter_mut() {
                let f = col[k];
                if f != 0.0 {
                    for i in 0..N {
                        col[i] -= lk[i] * f;
                    }
                }
            }
            self.l[k] = lk;
        }
        for (j, col) in a.iter().enumerate() {
            let uj = &mut self.u[j];
            for i in 0..N {
                uj[i] = if i < j { col[i] } else { 0.0 };
            }
        }
        self.ok = true;
        true
    }

    /// Solves A x = b in place with the last factorisation.
    pub fn solve(&self, b: &mut [f64; N]) {
        for k in 0..N {
            let p = self.piv[k];
            if p != k {
                b.swap(k, p);
            }
        }
        for k in 0..N {
            let bk = b[k];
            let col = &self.l[k];
            for i in 0..N {
                b[i] -= col[i] * bk;
            }
        }
        for k in (0..N).rev() {
            let bk = b[k] * self.dinv[k];
            b[k] = bk;
            let col = &self.u[k];
            for i in 0..N {
                b[i] -= col[i] * bk;
            }
        }
    }
}

unsafe extern "C" fn lu_gettype(_s: sys::SUNLinearSolver) -> sys::SUNLinearSolver_Type {
    sys::SUNLinearSolver_Type_SUNLINEARSOLVER_DIRECT
}

unsafe extern "C" fn lu_getid(_s: sys::SUNLinearSolver) -> sys::SUNLinearSolver_ID {
    sys::SUNLinearSolver_ID_SUNLINEARSOLVER_CUSTOM
}

unsafe extern "C" fn lu_initialize(_s: sys::SUNLinearSolver) -> sys::SUNErrCode {
    0
}

unsafe extern "C" fn lu_setup<D: DirectSolver>(s: sys::SUNLinearSolver, a: sys::SUNMatrix) -> c_int {
    guard(|| {
        let lu = &mut *((*s).content as *mut D);
        let data = std::slice::from_raw_parts(sys::SUNDenseMatrix_Data(a), D::N * D::N);
        if lu.factor(data) {
            0
        } else {
            sys::SUNLS_LUFACT_FAIL as c_int
        }
    })
}

unsafe extern "C" fn lu_solve<D: DirectSolver>(
    s: sys::SUNLinearSolver,
    _a: sys::SUNMatrix,
    x: sys::N_Vector,
    b: sys::N_Vector,
    _tol: sys::sunrealtype,
) -> c_int {
    guard(|| {
        let lu = &*((*s).content as *const D);
        let (xp, bp) = (sys::N_VGetArrayPointer(x), sys::N_VGetArrayPointer(b));
        if xp != bp {
            std::ptr::copy_nonoverlapping(bp, xp, D::N);
        }
        if lu.solve(std::slice::from_raw_parts_mut(xp, D::N)) {
            0
        } else {
            sys::SUNLS_PACKAGE_FAIL_REC as c_int
        }
    })
}

unsafe fn drop_content<D>(p: *mut c_void) {
    drop(Box::from_raw(p as *mut D));
}

/// A direct solver of dense N × N systems, plugged into SUNDIALS as a custom SUNLinearSolver
/// (setup = factor the matrix IDA assembled, solve = back-substitute).
pub trait DirectSolver: Default {
    const N: usize;
    /// Factors the column-major N × N matrix `data`; false if it is singular.
    fn factor(&mut self, data: &[f64]) -> bool;
    /// Overwrites `x` (length N, the right-hand side on entry) with the solution; false if no
    /// factorisation is available.
    fn solve(&self, x: &mut [f64]) -> bool;
}

impl<const N: usize> DirectSolver for FixedLu<N> {
    const N: usize = N;
    fn factor(&mut self, data: &[f64]) -> bool {
        FixedLu::factor(self, data)
    }
    fn solve(&self, x: &mut [f64]) -> bool {
        if !self.ok {
            return false;
        }
        let mut v = [0.0; N];
        v.copy_from_slice(x);
        FixedLu::solve(self, &mut v);
        x.copy_from_slice(&v);
        true
    }
}

/// Block elimination for the Newton matrices of the five-bar DAEs (N = 8 + NZ unknowns
/// q' (4), v (4), multipliers z (NZ)):
/// ```text
///     [ A  -I  C1 ]   rows F1 (q̇' = v + ...)       A  = ∂F1/∂q' (c_j I - H_μ)
/// J = [ K   M  C2 ]   rows F2 (dynamics)            M  = ∂F2/∂v + c_j D'
///     [ R   S   0 ]   rows of the constraints       C1, C2, R, S: constraint blocks
/// ```
/// x_v = A x_q + C1 z - b1 eliminates v; N = K + M A (4 × 4), G = N⁻¹ (M C1 + C2) and the
/// Schur complement S C1 - (R + S A) G (NZ × NZ, evaluated without its cancelling leading
/// terms) leave three small LU factorisations instead of one of size N. The pattern (-I block, zero
/// block) is checked at every setup; a matrix without it, or a singular N or Schur complement,
/// is solved by the dense [`FixedLu`] instead. GGL: NZ = 4 (z = λ, μ), index 1: NZ = 2 (z = λ).
#[derive(Clone, Debug)]
pub struct BlockLu<const NZ: usize, const N: usize> {
    a: nalgebra::Matrix4<f64>,
    m: nalgebra::Matrix4<f64>,
    c1: nalgebra::SMatrix<f64, 4, NZ>,
    sc: nalgebra::SMatrix<f64, NZ, 4>,
    k: nalgebra::Matrix4<f64>,
    mk: nalgebra::Matrix4<f64>,
    mc2: nalgebra::SMatrix<f64, 4, NZ>,
    r: nalgebra::SMatrix<f64, NZ, 4>,
    e: nalgebra::SMatrix<f64, NZ, 4>,
    g: nalgebra::SMatrix<f64, 4, NZ>,
    minv: nalgebra::Matrix4<f64>,
    ninv: nalgebra::Matrix4<f64>,
    s_lu: FixedLu<NZ>,
    dense: FixedLu<N>,
    use_dense: bool,
    ok: bool,
}

/// [`BlockLu`] for the GGL DAE (12 unknowns).
pub type GglBlockLu = BlockLu<4, 12>;
/// [`BlockLu`] for the index-1 DAE (10 unknowns).
pub type Index1BlockLu = BlockLu<2, 10>;

impl<const NZ: usize, const N: usize> Default for BlockLu<NZ, N> {
    fn default() -> Self {
        assert_eq!(N, 8 + NZ, "BlockLu<NZ, N> needs N = 8 + NZ");
        BlockLu {
            a: nalgebra::Matrix4::zeros(),
            m: nalgebra::Matrix4::zeros(),
            c1: nalgebra::SMatrix::zeros(),
            sc: nalgebra::SMatrix::zeros(),
            k: nalgebra::Matrix4::zeros(),
            mk: nalgebra::Matrix4::zeros(),
            mc2: nalgebra::SMatrix::zeros(),
            r: nalgebra::SMatrix::zeros(),
            e: nalgebra::SMatrix::zeros(),
            g: nalgebra::SMatrix::zeros(),
            minv: nalgebra::Matrix4::zeros(),
            ninv: nalgebra::Matrix4::zeros(),
            s_lu: FixedLu::default(),
            dense: FixedLu::default(),
            use_dense: false,
            ok: false,
        }
    }
}

/// Inverse of a 4 × 4 matrix. The five-bar's blocks couple only the joints of one arm,
/// (q1, q3) and (q2, q4): when the entries between the arms are zero, two 2 × 2 inverses.
#[inline]
fn inverse4(m: &nalgebra::Matrix4<f64>) -> Option<nalgebra::Matrix4<f64>> {
    const ARMS: [[usize; 2]; 2] = [[0, 2], [1, 3]];
    let decoupled = ARMS[0].iter().all(|&i| ARMS[1].iter().all(|&j| m[(i, j)] == 0.0 && m[(j, i)] == 0.0));
    if !decoupled {
        return m.try_inverse();
    }
    let mut inv = nalgebra::Matrix4::zeros();
    for [a, p] in ARMS {
        let (m11, m12, m21, m22) = (m[(a, a)], m[(a, p)], m[(p, a)], m[(p, p)]);
        let det = m11 * m22 - m12 * m21;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let r = 1.0 / det;
        inv[(a, a)] = m22 * r;
        inv[(a, p)] = -m12 * r;
        inv[(p, a)] = -m21 * r;
        inv[(p, p)] = m11 * r;
    }
    Some(inv)
}

impl<const NZ: usize, const N: usize> BlockLu<NZ, N> {
    /// Whether the last factorisation fell back to the dense LU.
    pub fn used_dense(&self) -> bool {
        self.use_dense
    }

    fn factor_blocks(&mut self, data: &[f64]) -> bool {
        let at = |i: usize, j: usize| data[j * N + i];
        for j in 0..4 {
            for i in 0..4 {
                if at(i, 4 + j) != if i == j { -1.0 } else { 0.0 } {
                    return false;
                }
            }
        }
        for j in 8..N {
            for i in 8..N {
                if at(i, j) != 0.0 {
                    return false;
                }
            }
        }
        let mut c2 = nalgebra::SMatrix::<f64, 4, NZ>::zeros();
        for j in 0..4 {
            for i in 0..4 {
                self.a[(i, j)] = at(i, j);
                self.k[(i, j)] = at(4 + i, j);
                self.m[(i, j)] = at(4 + i, 4 + j);
            }
            for c in 0..NZ {
                self.c1[(j, c)] = at(j, 8 + c);
                c2[(j, c)] = at(4 + j, 8 + c);
                self.r[(c, j)] = at(8 + c, j);
                self.sc[(c, j)] = at(8 + c, 4 + j);
            }
        }
        // Eliminate v with the large pivot block M (as partial pivoting would):
        // x_v = M⁻¹ (b2 - K x_q - C2 z). Then N = A + M⁻¹ K, W = C1 + M⁻¹ C2, E = R - Sc M⁻¹ K,
        // G = N⁻¹ W and the Schur complement -(E G + Sc M⁻¹ C2).
        // M = ∂F2/∂v + c_j D' and N = A + M⁻¹K ≈ c_j I are well conditioned: explicit 4 × 4
        // inverses (cofactors) are accurate and cheaper than triangular solves.
        let Some(minv) = inverse4(&self.m) else { return false };
        let mk = minv * self.k;
        let mc2 = minv * c2;
        let Some(ninv) = inverse4(&(self.a + mk)) else { return false };
        self.g = ninv * (self.c1 + mc2);
        self.minv = minv;
        self.ninv = ninv;
        self.mk = mk;
        self.mc2 = mc2;
        self.e = self.r - self.sc * mk;
        let schur = -(self.e * self.g + self.sc * mc2);
        self.s_lu.factor(schur.as_slice())
    }
}

impl<const NZ: usize, const N: usize> DirectSolver for BlockLu<NZ, N> {
    const N: usize = N;

    fn factor(&mut self, data: &[f64]) -> bool {
        self.ok = false;
        self.use_dense = !self.factor_blocks(data);
        self.ok = if self.use_dense { self.dense.factor(data) } else { true };
        self.ok
    }

    fn solve(&self, x: &mut [f64]) -> bool {
        if !self.ok {
            return false;
        }
        if self.use_dense {
            return DirectSolver::solve(&self.dense, x);
        }
        let b1 = nalgebra::Vector4::from_column_slice(&x[0..4]);
        let b2 = nalgebra::Vector4::from_column_slice(&x[4..8]);
        let bc = nalgebra::SVector::<f64, NZ>::from_column_slice(&x[8..N]);
        // x_q = N⁻¹ (b1 + M⁻¹ b2 - W z) = y - G z, E x_q - Sc M⁻¹ C2 z = bc - Sc M⁻¹ b2.
        let mb2 = self.minv * b2;
        let y = self.ninv * (b1 + mb2);
        let mut z: [f64; NZ] = (bc - self.sc * mb2 - self.e * y).into();
        self.s_lu.solve(&mut z);
        let z = nalgebra::SVector::<f64, NZ>::from(z);
        let xq = y - self.g * z;
        // x_v from its pivot rows F2: x_v = M⁻¹ (b2 - K x_q - C2 z) = M⁻¹ b2 - M⁻¹K x_q - M⁻¹C2 z.
        let xv = mb2 - self.mk * xq - self.mc2 * z;
        x[0..4].copy_from_slice(xq.as_slice());
        x[4..8].copy_from_slice(xv.as_slice());
        x[8..N].copy_from_slice(z.as_slice());
        true
    }
}

/// Which direct linear solver an integrator uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LinearSolverKind {
    /// [`FixedLu`] for n = 2, 4, 10, 12, SUNDIALS' dense LU otherwise.
    #[default]
    Auto,
    /// SUNDIALS' SUNLinSol_Dense.
    SundialsDense,
    /// [`GglBlockLu`] (n = 12), else as `Auto`.
    GglBlocks,
    /// [`Index1BlockLu`] (n = 10), else as `Auto`.
    Index1Blocks,
}

/// A dense direct `SUNLinearSolver`: SUNDIALS' own (SUNLinSol_Dense) or a [`FixedLu`] behind
/// SUNDIALS' custom linear solver interface.
pub struct DenseLinearSolver {
    ptr: sys::SUNLinearSolver,
    drop_content: Option<unsafe fn(*mut c_void)>,
    _ctx: Rc<Context>,
}

impl DenseLinearSolver {
    /// SUNDIALS' dense LU (any size).
    pub fn new(ctx: &Rc<Context>, template: &NVector, a: &DenseMatrix) -> Result<Self, PlantError> {
        // SAFETY: FFI constructor with valid vector, matrix and context.
        let ptr = unsafe { sys::SUNLinSol_Dense(template.as_raw(), a.as_raw(), ctx.as_raw()) };
        if ptr.is_null() {
            return Err(null_error("SUNLinSol_Dense"));
        }
        Ok(DenseLinearSolver { ptr, drop_content: None, _ctx: ctx.clone() })
    }

    /// A [`FixedLu<N>`] for N × N dense matrices.
    pub fn new_fixed<const N: usize>(ctx: &Rc<Context>) -> Result<Self, PlantError> {
        Self::new_custom::<FixedLu<N>>(ctx)
    }

    /// Any [`DirectSolver`] behind SUNDIALS' custom linear solver interface.
    pub fn new_custom<D: DirectSolver>(ctx: &Rc<Context>) -> Result<Self, PlantError> {
        // SAFETY: FFI constructor; the ops table it allocates is filled before use.
        let ptr = unsafe { sys::SUNLinSolNewEmpty(ctx.as_raw()) };
        if ptr.is_null() {
            return Err(null_error("SUNLinSolNewEmpty"));
        }
        // SAFETY: ptr and its ops table are valid; content is our boxed factorisation.
        unsafe {
            let ops = &mut *(*ptr).ops;
            ops.gettype = Some(lu_gettype);
            ops.getid = Some(lu_getid);
            ops.initialize = Some(lu_initialize);
            ops.setup = Some(lu_setup::<D>);
            ops.solve = Some(lu_solve::<D>);
            (*ptr).content = Box::into_raw(Box::<D>::default()) as *mut c_void;
        }
        Ok(DenseLinearSolver { ptr, drop_content: Some(drop_content::<D>), _ctx: ctx.clone() })
    }

    /// The solver of `kind` for n × n systems.
    pub fn of_kind(
        ctx: &Rc<Context>,
        template: &NVector,
        a: &DenseMatrix,
        n: usize,
        kind: LinearSolverKind,
    ) -> Result<Self, PlantError> {
        match (kind, n) {
            (LinearSolverKind::GglBlocks, 12) => Self::new_custom::<GglBlockLu>(ctx),
            (LinearSolverKind::Index1Blocks, 10) => Self::new_custom::<Index1BlockLu>(ctx),
            (LinearSolverKind::SundialsDense, _) => Self::new(ctx, template, a),
            (_, 2) => Self::new_fixed::<2>(ctx),
            (_, 4) => Self::new_fixed::<4>(ctx),
            (_, 10) => Self::new_fixed::<10>(ctx),
            (_, 12) => Self::new_fixed::<12>(ctx),
            _ => Self::new(ctx, template, a),
        }
    }

    #[inline]
    pub fn as_raw(&self) -> sys::SUNLinearSolver {
        self.ptr
    }
}

impl Drop for DenseLinearSolver {
    fn drop(&mut self) {
        // SAFETY: we own the solver; a custom content is freed here, then SUNLinSolFree
        // (with no `free` op) releases the ops table and the object it malloc'ed.
        unsafe {
            if let Some(d) = self.drop_content {
                d((*self.ptr).content);
                (*self.ptr).content = ptr::null_mut();
            }
            sys::SUNLinSolFree(self.ptr);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Systems (callbacks)
// ---------------------------------------------------------------------------------------------

/// An implicit DAE F(t, y, ẏ) = 0 for IDA.
///
/// Return codes follow IDA: 0 success, > 0 recoverable (IDA retries with a smaller step),
/// < 0 unrecoverable.
pub trait DaeSystem {
    fn residual(&mut self, t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) -> i32;
    /// J = ∂F/∂y + cj ∂F/∂ẏ into `jac`; IDA zeroes the matrix before the call, so only the
    /// nonzero entries need to be written.
    fn jacobian(&mut self, t: f64, cj: f64, y: &[f64], yp: &[f64], r: &[f64], jac: &mut DenseMut<'_>) -> i32;
}

/// An explicit ODE ẏ = f(t, y) for ARKODE (`arkode::Erk`), with optional root functions.
pub trait OdeSystem {
    fn rhs(&mut self, t: f64, y: &[f64], ydot: &mut [f64]) -> i32;
    /// Number of root functions (0 for none).
    fn num_roots(&self) -> usize {
        0
    }
    fn roots(&mut self, _t: f64, _y: &[f64], _g: &mut [f64]) -> i32 {
        0
    }
    /// Whether [`OdeSystem::error_weights`] replaces the scalar tolerances (ARKodeWFtolerances).
    fn has_error_weights(&self) -> bool {
        false
    }
    /// Error weights w_i > 0 (the local error test is ‖e w‖_RMS ≤ 1); 0 on success.
    fn error_weights(&mut self, _y: &[f64], _ewt: &mut [f64]) -> i32 {
        -1
    }
}

pub(crate) struct Shared<S> {
    pub(crate) sys: S,
    pub(crate) n: usize,
}

/// What the IDA and ARKODE owners share: the integrator memory, the system the callbacks reach
/// through `user_data`, the state vector y and the context. Dropping it frees the integrator
/// memory first (its free function does not call back), then the system. [`Ida`] and
/// `arkode::Erk` dereference to it for [`SolverCore::system`], [`SolverCore::y`] and the rest.
pub struct SolverCore<S> {
    pub(crate) mem: *mut c_void,
    free: unsafe extern "C" fn(*mut *mut c_void),
    data: *mut Shared<S>,
    pub(crate) y: NVector,
    pub(crate) ctx: Rc<Context>,
}

impl<S> SolverCore<S> {
    /// Takes `mem` (non-null, freed by `free`) and boxes `sys` for the callbacks; `y` is the
    /// state vector the integrator reads and writes.
    pub(crate) fn new(mem: *mut c_void, free: unsafe extern "C" fn(*mut *mut c_void), sys: S, y: NVector) -> Self {
        let ctx = y._ctx.clone();
        let data = Box::into_raw(Box::new(Shared { sys, n: y.len() }));
        SolverCore { mem, free, data, y, ctx }
    }

    /// The pointer to pass as the integrator's `user_data`.
    pub(crate) fn user_data(&self) -> *mut c_void {
        self.data as *mut c_void
    }

    #[inline]
    pub fn system(&self) -> &S {
        // SAFETY: data is valid for the lifetime of self; no callback runs outside a solve, and
        // a solve needs &mut self.
        unsafe { &(*self.data).sys }
    }

    #[inline]
    pub fn system_mut(&mut self) -> &mut S {
        // SAFETY: as above, &mut self is exclusive.
        unsafe { &mut (*self.data).sys }
    }

    #[inline]
    pub fn y(&self) -> &[f64] {
        self.y.as_slice()
    }

    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// y and the system, mutably (disjoint objects).
    #[inline]
    pub(crate) fn y_and_system(&mut self) -> (&mut [f64], &mut S) {
        // SAFETY: data and y are disjoint; &mut self is exclusive.
        let sys = unsafe { &mut (*self.data).sys };
        (self.y.as_mut_slice(), sys)
    }
}

/// `Deref`/`DerefMut` of an integrator owner `$owner<S: $bound>` to its `core: SolverCore<S>`.
macro_rules! deref_to_core {
    ($owner:ident, $bound:ident) => {
        impl<S: $bound> std::ops::Deref for $owner<S> {
            type Target = SolverCore<S>;
            fn deref(&self) -> &SolverCore<S> {
                &self.core
            }
        }

        impl<S: $bound> std::ops::DerefMut for $owner<S> {
            fn deref_mut(&mut self) -> &mut SolverCore<S> {
                &mut self.core
            }
        }
    };
}
pub(crate) use deref_to_core;

impl<S> Drop for SolverCore<S> {
    fn drop(&mut self) {
        // SAFETY: we own mem and data.
        unsafe {
            (self.free)(&mut self.mem);
            drop(Box::from_raw(self.data));
        }
    }
}

unsafe extern "C" fn ida_res<S: DaeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    yp: sys::N_Vector,
    r: sys::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    guard(|| {
        let sh = &mut *(user_data as *mut Shared<S>);
        let n = sh.n;
        let y = std::slice::from_raw_parts(sys::N_VGetArrayPointer(y), n);
        let yp = std::slice::from_raw_parts(sys::N_VGetArrayPointer(yp), n);
        let r = std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(r), n);
        sh.sys.residual(t, y, yp, r)
    })
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn ida_jac<S: DaeSystem>(
    t: sys::sunrealtype,
    cj: sys::sunrealtype,
    y: sys::N_Vector,
    yp: sys::N_Vector,
    r: sys::N_Vector,
    jac: sys::SUNMatrix,
    user_data: *mut c_void,
    _tmp1: sys::N_Vector,
    _tmp2: sys::N_Vector,
    _tmp3: sys::N_Vector,
) -> c_int {
    guard(|| {
        let sh = &mut *(user_data as *mut Shared<S>);
        let n = sh.n;
        let y = std::slice::from_raw_parts(sys::N_VGetArrayPointer(y), n);
        let yp = std::slice::from_raw_parts(sys::N_VGetArrayPointer(yp), n);
        let r = std::slice::from_raw_parts(sys::N_VGetArrayPointer(r), n);
        let data = std::slice::from_raw_parts_mut(sys::SUNDenseMatrix_Data(jac), n * n);
        let mut view = DenseMut::new(data, n);
        sh.sys.jacobian(t, cj, y, yp, r, &mut view)
    })
}

pub(crate) unsafe extern "C" fn cv_rhs<S: OdeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    ydot: sys::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    guard(|| {
        let sh = &mut *(user_data as *mut Shared<S>);
        let n = sh.n;
        let y = std::slice::from_raw_parts(sys::N_VGetArrayPointer(y), n);
        let ydot = std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(ydot), n);
        sh.sys.rhs(t, y, ydot)
    })
}

pub(crate) unsafe extern "C" fn cv_root<S: OdeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    gout: *mut sys::sunrealtype,
    user_data: *mut c_void,
) -> c_int {
    guard(|| {
        let sh = &mut *(user_data as *mut Shared<S>);
        let n = sh.n;
        let m = sh.sys.num_roots();
        let y = std::slice::from_raw_parts(sys::N_VGetArrayPointer(y), n);
        let g = std::slice::from_raw_parts_mut(gout, m);
        sh.sys.roots(t, y, g)
    })
}

pub(crate) unsafe extern "C" fn cv_ewt<S: OdeSystem>(
    y: sys::N_Vector,
    ewt: sys::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    guard(|| {
        let sh = &mut *(user_data as *mut Shared<S>);
        let n = sh.n;
        let y = std::slice::from_raw_parts(sys::N_VGetArrayPointer(y), n);
        let w = std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(ewt), n);
        sh.sys.error_weights(y, w)
    })
}

/// Per-call integrator counters (reset by every re-initialisation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub steps: u64,
    pub rhs_evals: u64,
    pub jac_evals: u64,
    pub error_test_failures: u64,
    pub nonlinear_failures: u64,
}

// ---------------------------------------------------------------------------------------------
// IDA
// ---------------------------------------------------------------------------------------------

/// Tolerances of [`Ida::new`].
#[derive(Clone, Copy, Debug)]
pub enum Tolerances<'a> {
    Scalar { rtol: f64, atol: f64 },
    Vector { rtol: f64, atol: &'a [f64] },
}

/// IDA with a dense direct linear solver and a user Jacobian, owning its system `S`.
pub struct Ida<S: DaeSystem> {
    /// Declared first: dropped (IDAFree) before the linear solver, matrix and vectors below.
    core: SolverCore<S>,
    _ls: DenseLinearSolver,
    _mat: DenseMatrix,
    yp: NVector,
    _id: Option<NVector>,
    _atol: Option<NVector>,
}

deref_to_core!(Ida, DaeSystem);

// SAFETY: all Rc<Context> clones live inside this struct and are never handed out; SUNDIALS
// (serial vectors, no MPI, no threads) keeps no thread-local state.
unsafe impl<S: DaeSystem + Send> Send for Ida<S> {}

impl<S: DaeSystem> Ida<S> {
    /// Creates IDA for `sys` with `n` unknowns at (t0, y0, ẏ0). `id[i]` = 1 for differential,
    /// 0 for algebraic components; `suppress_alg` excludes the algebraic ones from the error test;
    /// `solver` picks the direct linear solver of the Newton iteration.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sys: S,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        tol: Tolerances<'_>,
        id: Option<&[f64]>,
        suppress_alg: bool,
        solver: LinearSolverKind,
    ) -> Result<Self, PlantError> {
        let n = y0.len();
        assert_eq!(yp0.len(), n);
        let ctx = Context::new()?;
        let y = NVector::from_slice(&ctx, y0)?;
        let yp = NVector::from_slice(&ctx, yp0)?;
        let mat = DenseMatrix::new(&ctx, n, n)?;
        let ls = DenseLinearSolver::of_kind(&ctx, &y, &mat, n, solver)?;
        // SAFETY: valid context.
        let mem = unsafe { sys::IDACreate(ctx.as_raw()) };
        if mem.is_null() {
            return Err(null_error("IDACreate"));
        }
        // From here on, dropping `core` frees mem and the system.
        let core = SolverCore::new(mem, sys::IDAFree, sys, y);
        let data = core.user_data();
        let mut ida = Ida { core, _ls: ls, _mat: mat, yp, _id: None, _atol: None };
        // SAFETY: mem, vectors, matrix and solver are valid and owned by `ida`.
        unsafe {
            check_ida("IDAInit", sys::IDAInit(mem, Some(ida_res::<S>), t0, ida.y.as_raw(), ida.yp.as_raw()), t0)?;
            check_ida("IDASetUserData", sys::IDASetUserData(mem, data), t0)?;
            match tol {
                Tolerances::Scalar { rtol, atol } => {
                    check_ida("IDASStolerances", sys::IDASStolerances(mem, rtol, atol), t0)?;
                }
                Tolerances::Vector { rtol, atol } => {
                    let v = NVector::from_slice(&ctx, atol)?;
                    check_ida("IDASVtolerances", sys::IDASVtolerances(mem, rtol, v.as_raw()), t0)?;
                    ida._atol = Some(v);
                }
            }
            check_ls("IDALS", "IDASetLinearSolver", sys::IDASetLinearSolver(mem, ida._ls.as_raw(), ida._mat.as_raw()))?;
            check_ls("IDALS", "IDASetJacFn", sys::IDASetJacFn(mem, Some(ida_jac::<S>)))?;
            if let Some(id) = id {
                let v = NVector::from_slice(&ctx, id)?;
                check_ida("IDASetId", sys::IDASetId(mem, v.as_raw()), t0)?;
                ida._id = Some(v);
                check_ida("IDASetSuppressAlg", sys::IDASetSuppressAlg(mem, suppress_alg as c_int), t0)?;
            }
        }
        Ok(ida)
    }

    #[inline]
    pub fn yp(&self) -> &[f64] {
        self.yp.as_slice()
    }
    /// Both state vectors and the system, mutably (to set consistent initial values).
    #[inline]
    pub fn parts_mut(&mut self) -> (&mut [f64], &mut [f64], &mut S) {
        let (y, sys) = self.core.y_and_system();
        (y, self.yp.as_mut_slice(), sys)
    }

    /// IDAReInit at (t0, y, ẏ) taken from the plant's vectors ([`Ida::parts_mut`]).
    pub fn reinit(&mut self, t0: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory and vectors.
        unsafe {
            check_ida("IDAReInit", sys::IDAReInit(self.core.mem, t0, self.core.y.as_raw(), self.yp.as_raw()), t0)?
        };
        Ok(())
    }

    pub fn set_stop_time(&mut self, tstop: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetStopTime", sys::IDASetStopTime(self.core.mem, tstop), tstop)? };
        Ok(())
    }

    /// Initial step of the next integration (0: IDA's own estimate).
    pub fn set_init_step(&mut self, h0: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetInitStep", sys::IDASetInitStep(self.core.mem, h0), f64::NAN)? };
        Ok(())
    }

    pub fn set_max_order(&mut self, k: i32) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetMaxOrd", sys::IDASetMaxOrd(self.core.mem, k), f64::NAN)? };
        Ok(())
    }

    pub fn set_max_num_steps(&mut self, n: i64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetMaxNumSteps", sys::IDASetMaxNumSteps(self.core.mem, n as c_long), f64::NAN)? };
        Ok(())
    }

    pub fn set_nonlin_conv_coef(&mut self, epcon: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetNonlinConvCoef", sys::IDASetNonlinConvCoef(self.core.mem, epcon), f64::NAN)? };
        Ok(())
    }

    /// IDASolve in normal mode to `tout`; returns (t reached, flag ≥ 0).
    pub fn solve(&mut self, tout: f64) -> Result<(f64, i32), PlantError> {
        let mut tret = 0.0;
        // SAFETY: valid memory and vectors; callbacks reach `data`, which nothing else borrows
        // during the call (we hold &mut self).
        let flag = unsafe {
            sys::IDASolve(self.core.mem, tout, &mut tret, self.core.y.as_raw(), self.yp.as_raw(), sys::IDA_NORMAL)
        };
        if flag < 0 {
            let mut tcur = f64::NAN;
            // SAFETY: valid memory.
            unsafe { sys::IDAGetCurrentTime(self.core.mem, &mut tcur) };
            return Err(solver_error("IDASolve", flag, ida_flag_name(flag), tcur));
        }
        Ok((tret, flag))
    }

    /// IDASetEtaMax: maximum step growth factor (default 2).
    pub fn set_eta_max(&mut self, eta: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetEtaMax", sys::IDASetEtaMax(self.core.mem, eta), f64::NAN)? };
        Ok(())
    }

    /// IDASetEtaFixedStepBounds: the step is kept while eta_min_fx < ratio < eta_max_fx (default 1, 2).
    pub fn set_eta_fixed_step_bounds(&mut self, eta_min_fx: f64, eta_max_fx: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe {
            check_ida(
                "IDASetEtaFixedStepBounds",
                sys::IDASetEtaFixedStepBounds(self.core.mem, eta_min_fx, eta_max_fx),
                f64::NAN,
            )?
        };
        Ok(())
    }

    /// IDASetDeltaCjLSetup: relative change of c_j that triggers a new Jacobian (default 0.25).
    pub fn set_delta_cj_lsetup(&mut self, dcj: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetDeltaCjLSetup", sys::IDASetDeltaCjLSetup(self.core.mem, dcj), f64::NAN)? };
        Ok(())
    }

    /// One internal IDA step towards `tout` (IDA_ONE_STEP); returns (t reached, flag ≥ 0).
    pub fn solve_one_step(&mut self, tout: f64) -> Result<(f64, i32), PlantError> {
        let mut tret = 0.0;
        // SAFETY: see solve.
        let flag = unsafe {
            sys::IDASolve(self.core.mem, tout, &mut tret, self.core.y.as_raw(), self.yp.as_raw(), sys::IDA_ONE_STEP)
        };
        check_ida("IDASolve", flag, tret)?;
        Ok((tret, flag))
    }

    /// Weighted local error estimate of the last step, component by component (|e_i| w_i);
    /// a diagnostic (allocates).
    pub fn weighted_local_errors(&self) -> Vec<f64> {
        let n = self.core.y.len();
        let ctx = self.core.ctx.clone();
        let (Ok(mut e), Ok(mut w)) = (NVector::new(&ctx, n), NVector::new(&ctx, n)) else { return vec![] };
        // SAFETY: valid memory and vectors of the right length.
        unsafe {
            sys::IDAGetEstLocalErrors(self.core.mem, e.as_raw());
            sys::IDAGetErrWeights(self.core.mem, w.as_raw());
        }
        let (e, w) = (e.as_mut_slice().to_vec(), w.as_mut_slice().to_vec());
        e.iter().zip(&w).map(|(a, b)| (a * b).abs()).collect()
    }

    /// (last step size, last order) of the last internal step.
    pub fn last_step(&self) -> (f64, i32) {
        let (mut h, mut k) = (0.0, 0);
        // SAFETY: valid memory; out-pointers to locals.
        unsafe {
            sys::IDAGetLastStep(self.core.mem, &mut h);
            sys::IDAGetLastOrder(self.core.mem, &mut k);
        }
        (h, k)
    }

    /// Counters since the last (re-)initialisation.
    pub fn counters(&self) -> Counters {
        let (mut nst, mut nre, mut nje, mut netf, mut ncfn): (c_long, c_long, c_long, c_long, c_long) = (0, 0, 0, 0, 0);
        // SAFETY: valid memory; out-pointers to locals.
        unsafe {
            sys::IDAGetNumSteps(self.core.mem, &mut nst);
            sys::IDAGetNumResEvals(self.core.mem, &mut nre);
            sys::IDAGetNumJacEvals(self.core.mem, &mut nje);
            sys::IDAGetNumErrTestFails(self.core.mem, &mut netf);
            sys::IDAGetNumNonlinSolvConvFails(self.core.mem, &mut ncfn);
        }
        Counters {
            steps: nst as u64,
            rhs_evals: nre as u64,
            jac_evals: nje as u64,
            error_test_failures: netf as u64,
            nonlinear_failures: ncfn as u64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Panicky;
    impl OdeSystem for Panicky {
        fn rhs(&mut self, _t: f64, _y: &[f64], _ydot: &mut [f64]) -> i32 {
            panic!("deliberate panic inside an ODE callback")
        }
    }

    #[test]
    fn panic_in_callback_becomes_typed_error() {
        use super::super::arkode::{Erk, ErkTable};
        let mut erk = Erk::new(Panicky, 0.0, &[1.0], 1e-8, 1e-10, ErkTable::DormandPrince745).unwrap();
        let err = erk.solve(1.0).unwrap_err();
        match err {
            PlantError::Solver { flag_name, .. } => assert!(flag_name.starts_with("ARK_"), "{flag_name}"),
            e => panic!("unexpected {e:?}"),
        }
        assert!(!erk.context().last_error_message().is_empty());
    }

    #[test]
    fn fixed_lu_solves() {
        // A 4x4 matrix that needs pivoting.
        let a = [0.0, 1.0, 2.0, 3.0, 4.0, 0.5, 1.0, 0.0, 1.0, 2.0, 0.0, 1.0, 3.0, 0.0, 1.0, 2.0]; // column-major
        let x = [1.0, -2.0, 0.5, 3.0];
        let mut b = [0.0; 4];
        for i in 0..4 {
            for j in 0..4 {
                b[i] += a[j * 4 + i] * x[j];
            }
        }
        let mut lu = FixedLu::<4>::default();
        assert!(lu.factor(&a));
        lu.solve(&mut b);
        for i in 0..4 {
            assert!((b[i] - x[i]).abs() < 1e-13, "{b:?}");
        }
        assert!(!lu.factor(&[1.0, 2.0, 0.0, 0.0, 2.0, 4.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]));
        // 12 × 12 pseudo-random matrices with zero blocks (like the DAE Jacobian).
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..100 {
            let mut a = [0.0; 144];
            for (k, v) in a.iter_mut().enumerate() {
                let (i, j) = (k % 12, k / 12);
                *v = if (i >= 8 && j >= 8) || (i < 4 && (4..8).contains(&j) && i + 4 != j) { 0.0 } else { rnd() };
            }
            let x: Vec<f64> = (0..12).map(|_| rnd()).collect();
            let mut b = [0.0; 12];
            for i in 0..12 {
                for j in 0..12 {
                    b[i] += a[j * 12 + i] * x[j];
                }
            }
            let mut lu = FixedLu::<12>::default();
            assert!(lu.factor(&a));
            lu.solve(&mut b);
            for i in 0..12 {
                assert!((b[i] - x[i]).abs() < 1e-9, "{i}: {} vs {}", b[i], x[i]);
            }
        }
    }

    /// A matrix with the structure and scaling of the DAE Newton matrices: A = c_j I + O(1),
    /// M = c_j (I + O(1)) + O(1), constraint blocks O(1) (-Pᵀ in F1 for the second half of z
    /// when NZ = 4), zero multiplier block.
    fn block_case<const NZ: usize, const N: usize>(seed: &mut u64, pattern: bool) -> (f64, bool) {
        let mut rnd = || {
            *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let cj = 1e3;
        let mut a = vec![0.0; N * N];
        for j in 0..N {
            for i in 0..N {
                a[j * N + i] = match (i, j) {
                    (0..=3, 4..=7) => {
                        if i + 4 == j {
                            -1.0
                        } else {
                            0.0
                        }
                    }
                    (8.., 8..) => 0.0,
                    (0..=3, 8..) if NZ == 2 || j < 10 => 0.0,
                    (0..=3, 0..=3) => rnd() * 1e-3 + if i == j { cj } else { 0.0 },
                    (4..=7, 4..=7) => cj * (0.02 * rnd() + if i == j { 0.2 } else { 0.0 }) + rnd(),
                    _ => rnd(),
                };
            }
        }
        if !pattern {
            a[5 * N] = 0.3;
        }
        let x: Vec<f64> = (0..N).map(|_| rnd()).collect();
        let mut b = vec![0.0; N];
        for i in 0..N {
            for j in 0..N {
                b[i] += a[j * N + i] * x[j];
            }
        }
        let b0 = b.clone();
        let mut lu = BlockLu::<NZ, N>::default();
        assert!(DirectSolver::factor(&mut lu, &a));
        assert!(DirectSolver::solve(&lu, &mut b));
        // Backward error ‖J x - b‖ / (‖J‖ ‖x‖) (max norms), the measure that matters to Newton.
        let jn = (0..N).map(|i| (0..N).map(|j| a[j * N + i].abs()).sum::<f64>()).fold(0.0, f64::max);
        let xn = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut res: f64 = 0.0;
        for i in 0..N {
            let r: f64 = (0..N).map(|j| a[j * N + i] * b[j]).sum::<f64>() - b0[i];
            res = res.max(r.abs());
        }
        let _ = &x;
        let mut dense = FixedLu::<N>::default();
        assert!(DirectSolver::factor(&mut dense, &a));
        let mut bd = b0.clone();
        assert!(DirectSolver::solve(&dense, &mut bd));
        let mut resd: f64 = 0.0;
        for i in 0..N {
            let r: f64 = (0..N).map(|j| a[j * N + i] * bd[j]).sum::<f64>() - b0[i];
            resd = resd.max(r.abs());
        }
        // Never much worse than the dense LU's (both are ~1e-16 here).
        assert!(res <= 4.0 * resd + 1e-15 * jn * xn, "block {res:e} vs dense {resd:e}");
        (res / (jn * xn), lu.used_dense())
    }

    #[test]
    fn block_lu_solves_structured_systems() {
        let mut seed = 7u64;
        for _ in 0..200 {
            let (e, dense) = block_case::<4, 12>(&mut seed, true);
            // Backward stable like the dense LU. (The forward error can be larger than the dense
            // LU's: the Schur complement of the index-2 structure is a difference of O(1) terms
            // that cancel to O(1/c_j). tests/plant_jacobian.rs compares both on the real DAE
            // Jacobians.)
            assert!(e < 1e-14 && !dense, "GGL blocks: backward error {e}, dense fallback {dense}");
            let (e, dense) = block_case::<2, 10>(&mut seed, true);
            assert!(e < 1e-14 && !dense, "index-1 blocks: backward error {e}, dense fallback {dense}");
            // Without the -I / zero pattern the dense LU takes over.
            let (e, dense) = block_case::<4, 12>(&mut seed, false);
            assert!(e < 1e-14 && dense, "fallback: backward error {e}, dense {dense}");
        }
    }

    #[test]
    fn flag_names() {
        assert_eq!(ida_flag_name(sys::IDA_CONV_FAIL), "IDA_CONV_FAIL");
        assert_eq!(ls_flag_name("IDALS", sys::IDALS_ILL_INPUT), "IDALS_ILL_INPUT");
        assert_eq!(ls_flag_name("CVLS", -9), "CVLS_SUNLS_FAIL");
    }
}

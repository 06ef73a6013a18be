//! A thin safe layer over `sundials-sys` 0.6 (SUNDIALS 7.1, vendored and statically linked).
//!
//! * RAII owners of a `SUNContext`, serial `N_Vector`s, a dense `SUNMatrix`, a dense
//!   `SUNLinearSolver`, and the IDA / CVODE memory blocks ([`Ida`], [`Cvode`]).
//! * Flag-to-name mapping ([`ida_flag_name`], [`cv_flag_name`], [`ls_flag_name`]) so that failures
//!   surface as [`PlantError::Solver`] carrying e.g. `"IDA_CONV_FAIL"`.
//! * The residual / right-hand side / Jacobian / root callbacks are generic `extern "C"`
//!   trampolines into a Rust trait object ([`DaeSystem`], [`OdeSystem`]) whose storage is
//!   reached through IDA's / CVODE's `user_data`. A panic inside a callback is caught
//!   (`catch_unwind`) and turned into an unrecoverable error code (-1); it never unwinds into C.
//!
//! SUNDIALS' default error handler prints to stderr; the [`Context`] replaces it with one that
//! records the last message ([`Context::last_error_message`]), so that an FMU stays silent and
//! can forward the text to its logger.
//!
//! Ownership and drop order: every SUNDIALS object keeps a pointer to its context. Each wrapper
//! therefore holds an `Rc<Context>`, so the context is freed last. The composite owners
//! [`Ida`] and [`Cvode`] hold every `Rc` clone of their context and never hand one out, which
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

/// Name of a CVODE return flag (`CVode`, `CVodeInit`, `CVodeSet*`, ...).
pub fn cv_flag_name(flag: i32) -> &'static str {
    match flag {
        0 => "CV_SUCCESS",
        1 => "CV_TSTOP_RETURN",
        2 => "CV_ROOT_RETURN",
        99 => "CV_WARNING",
        -1 => "CV_TOO_MUCH_WORK",
        -2 => "CV_TOO_MUCH_ACC",
        -3 => "CV_ERR_FAILURE",
        -4 => "CV_CONV_FAILURE",
        -5 => "CV_LINIT_FAIL",
        -6 => "CV_LSETUP_FAIL",
        -7 => "CV_LSOLVE_FAIL",
        -8 => "CV_RHSFUNC_FAIL",
        -9 => "CV_FIRST_RHSFUNC_ERR",
        -10 => "CV_REPTD_RHSFUNC_ERR",
        -11 => "CV_UNREC_RHSFUNC_ERR",
        -12 => "CV_RTFUNC_FAIL",
        -13 => "CV_NLS_INIT_FAIL",
        -14 => "CV_NLS_SETUP_FAIL",
        -15 => "CV_CONSTR_FAIL",
        -16 => "CV_NLS_FAIL",
        -20 => "CV_MEM_FAIL",
        -21 => "CV_MEM_NULL",
        -22 => "CV_ILL_INPUT",
        -23 => "CV_NO_MALLOC",
        -24 => "CV_BAD_K",
        -25 => "CV_BAD_T",
        -26 => "CV_BAD_DKY",
        -27 => "CV_TOO_CLOSE",
        -28 => "CV_VECTOROP_ERR",
        -29 => "CV_PROJ_MEM_NULL",
        -30 => "CV_PROJFUNC_FAIL",
        -31 => "CV_REPTD_PROJFUNC_ERR",
        -32 => "CV_CONTEXT_ERR",
        -99 => "CV_UNRECOGNIZED_ERR",
        _ => "CV_UNKNOWN_FLAG",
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

fn solver_error(function: &'static str, flag: i32, flag_name: &'static str, t: f64) -> PlantError {
    PlantError::Solver { function, flag, flag_name, t }
}

#[inline]
fn check_ida(function: &'static str, flag: c_int, t: f64) -> Result<c_int, PlantError> {
    if flag < 0 {
        Err(solver_error(function, flag, ida_flag_name(flag), t))
    } else {
        Ok(flag)
    }
}

#[inline]
fn check_cv(function: &'static str, flag: c_int, t: f64) -> Result<c_int, PlantError> {
    if flag < 0 {
        Err(solver_error(function, flag, cv_flag_name(flag), t))
    } else {
        Ok(flag)
    }
}

#[inline]
fn check_ls(prefix: &'static str, function: &'static str, flag: c_int) -> Result<(), PlantError> {
    if flag < 0 {
        Err(solver_error(function, flag, ls_flag_name(prefix, flag), f64::NAN))
    } else {
        Ok(())
    }
}

fn null_error(function: &'static str) -> PlantError {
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
        let text = |p: *const c_char| if p.is_null() { String::new() } else { CStr::from_ptr(p).to_string_lossy().into_owned() };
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
            for i in k + 1..N {
                let v = a[k][i].abs();
                if v > m {
                    m = v;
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

unsafe extern "C" fn lu_setup<const N: usize>(s: sys::SUNLinearSolver, a: sys::SUNMatrix) -> c_int {
    guard(|| {
        let lu = &mut *((*s).content as *mut FixedLu<N>);
        let data = std::slice::from_raw_parts(sys::SUNDenseMatrix_Data(a), N * N);
        if lu.factor(data) {
            0
        } else {
            sys::SUNLS_LUFACT_FAIL as c_int
        }
    })
}

unsafe extern "C" fn lu_solve<const N: usize>(
    s: sys::SUNLinearSolver,
    _a: sys::SUNMatrix,
    x: sys::N_Vector,
    b: sys::N_Vector,
    _tol: sys::sunrealtype,
) -> c_int {
    guard(|| {
        let lu = &*((*s).content as *const FixedLu<N>);
        if !lu.ok {
            return sys::SUNLS_PACKAGE_FAIL_REC as c_int;
        }
        let mut v = [0.0; N];
        v.copy_from_slice(std::slice::from_raw_parts(sys::N_VGetArrayPointer(b), N));
        lu.solve(&mut v);
        std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(x), N).copy_from_slice(&v);
        0
    })
}

unsafe fn drop_fixed_lu<const N: usize>(p: *mut c_void) {
    drop(Box::from_raw(p as *mut FixedLu<N>));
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
            ops.setup = Some(lu_setup::<N>);
            ops.solve = Some(lu_solve::<N>);
            (*ptr).content = Box::into_raw(Box::<FixedLu<N>>::default()) as *mut c_void;
        }
        Ok(DenseLinearSolver { ptr, drop_content: Some(drop_fixed_lu::<N>), _ctx: ctx.clone() })
    }

    /// SUNDIALS' dense LU for other sizes, a [`FixedLu`] for n = 2, 4, 10 and 12.
    pub fn for_size(ctx: &Rc<Context>, template: &NVector, a: &DenseMatrix, n: usize) -> Result<Self, PlantError> {
        match n {
            2 => Self::new_fixed::<2>(ctx),
            4 => Self::new_fixed::<4>(ctx),
            10 => Self::new_fixed::<10>(ctx),
            12 => Self::new_fixed::<12>(ctx),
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
    /// J = ∂F/∂y + cj ∂F/∂ẏ into `jac`, which the implementation must fill completely.
    fn jacobian(&mut self, t: f64, cj: f64, y: &[f64], yp: &[f64], r: &[f64], jac: &mut DenseMut<'_>) -> i32;
}

/// An explicit ODE ẏ = f(t, y) for CVODE, with optional root functions.
pub trait OdeSystem {
    fn rhs(&mut self, t: f64, y: &[f64], ydot: &mut [f64]) -> i32;
    /// Number of root functions (0 for none).
    fn num_roots(&self) -> usize {
        0
    }
    fn roots(&mut self, _t: f64, _y: &[f64], _g: &mut [f64]) -> i32 {
        0
    }
    /// Whether [`OdeSystem::error_weights`] replaces the scalar tolerances (CVodeWFtolerances).
    fn has_error_weights(&self) -> bool {
        false
    }
    /// Error weights w_i > 0 (the local error test is ‖e w‖_RMS ≤ 1); 0 on success.
    fn error_weights(&mut self, _y: &[f64], _ewt: &mut [f64]) -> i32 {
        -1
    }
}

struct Shared<S> {
    sys: S,
    n: usize,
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

unsafe extern "C" fn cv_rhs<S: OdeSystem>(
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

unsafe extern "C" fn cv_root<S: OdeSystem>(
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

unsafe extern "C" fn cv_ewt<S: OdeSystem>(y: sys::N_Vector, ewt: sys::N_Vector, user_data: *mut c_void) -> c_int {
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

/// Tolerances of [`Ida::new`] / [`Cvode::new`].
#[derive(Clone, Copy, Debug)]
pub enum Tolerances<'a> {
    Scalar { rtol: f64, atol: f64 },
    Vector { rtol: f64, atol: &'a [f64] },
}

/// IDA with a dense direct linear solver and a user Jacobian, owning its system `S`.
pub struct Ida<S: DaeSystem> {
    mem: *mut c_void,
    data: *mut Shared<S>,
    _ls: DenseLinearSolver,
    _mat: DenseMatrix,
    y: NVector,
    yp: NVector,
    _id: Option<NVector>,
    _atol: Option<NVector>,
    ctx: Rc<Context>,
}

// SAFETY: all Rc<Context> clones live inside this struct and are never handed out; SUNDIALS
// (serial vectors, no MPI, no threads) keeps no thread-local state.
unsafe impl<S: DaeSystem + Send> Send for Ida<S> {}

impl<S: DaeSystem> Ida<S> {
    /// Creates IDA for `sys` with `n` unknowns at (t0, y0, ẏ0). `id[i]` = 1 for differential,
    /// 0 for algebraic components; `suppress_alg` excludes the algebraic ones from the error test.
    pub fn new(
        sys: S,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        tol: Tolerances<'_>,
        id: Option<&[f64]>,
        suppress_alg: bool,
    ) -> Result<Self, PlantError> {
        let n = y0.len();
        assert_eq!(yp0.len(), n);
        let ctx = Context::new()?;
        let y = NVector::from_slice(&ctx, y0)?;
        let yp = NVector::from_slice(&ctx, yp0)?;
        let mat = DenseMatrix::new(&ctx, n, n)?;
        let ls = DenseLinearSolver::for_size(&ctx, &y, &mat, n)?;
        // SAFETY: valid context.
        let mem = unsafe { sys::IDACreate(ctx.as_raw()) };
        if mem.is_null() {
            return Err(null_error("IDACreate"));
        }
        let data = Box::into_raw(Box::new(Shared { sys, n }));
        // From here on, Drop frees mem and data.
        let mut ida = Ida { mem, data, _ls: ls, _mat: mat, y, yp, _id: None, _atol: None, ctx };
        // SAFETY: mem, vectors, matrix and solver are valid and owned by `ida`.
        unsafe {
            check_ida("IDAInit", sys::IDAInit(mem, Some(ida_res::<S>), t0, ida.y.as_raw(), ida.yp.as_raw()), t0)?;
            check_ida("IDASetUserData", sys::IDASetUserData(mem, data as *mut c_void), t0)?;
            match tol {
                Tolerances::Scalar { rtol, atol } => {
                    check_ida("IDASStolerances", sys::IDASStolerances(mem, rtol, atol), t0)?;
                }
                Tolerances::Vector { rtol, atol } => {
                    let v = NVector::from_slice(&ida.ctx, atol)?;
                    check_ida("IDASVtolerances", sys::IDASVtolerances(mem, rtol, v.as_raw()), t0)?;
                    ida._atol = Some(v);
                }
            }
            check_ls("IDALS", "IDASetLinearSolver", sys::IDASetLinearSolver(mem, ida._ls.as_raw(), ida._mat.as_raw()))?;
            check_ls("IDALS", "IDASetJacFn", sys::IDASetJacFn(mem, Some(ida_jac::<S>)))?;
            if let Some(id) = id {
                let v = NVector::from_slice(&ida.ctx, id)?;
                check_ida("IDASetId", sys::IDASetId(mem, v.as_raw()), t0)?;
                ida._id = Some(v);
                check_ida("IDASetSuppressAlg", sys::IDASetSuppressAlg(mem, suppress_alg as c_int), t0)?;
            }
        }
        Ok(ida)
    }

    #[inline]
    pub fn system(&self) -> &S {
        // SAFETY: data is valid for the lifetime of self; no callback runs outside IDASolve.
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
    #[inline]
    pub fn yp(&self) -> &[f64] {
        self.yp.as_slice()
    }
    /// Both state vectors and the system, mutably (to set consistent initial values).
    #[inline]
    pub fn parts_mut(&mut self) -> (&mut [f64], &mut [f64], &mut S) {
        // SAFETY: three disjoint objects.
        let sys = unsafe { &mut (*self.data).sys };
        (self.y.as_mut_slice(), self.yp.as_mut_slice(), sys)
    }

    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// IDAReInit at (t0, y, ẏ) taken from the plant's vectors ([`Ida::parts_mut`]).
    pub fn reinit(&mut self, t0: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory and vectors.
        unsafe { check_ida("IDAReInit", sys::IDAReInit(self.mem, t0, self.y.as_raw(), self.yp.as_raw()), t0)? };
        Ok(())
    }

    pub fn set_stop_time(&mut self, tstop: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetStopTime", sys::IDASetStopTime(self.mem, tstop), tstop)? };
        Ok(())
    }

    /// Initial step of the next integration (0: IDA's own estimate).
    pub fn set_init_step(&mut self, h0: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetInitStep", sys::IDASetInitStep(self.mem, h0), f64::NAN)? };
        Ok(())
    }

    pub fn set_max_order(&mut self, k: i32) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetMaxOrd", sys::IDASetMaxOrd(self.mem, k), f64::NAN)? };
        Ok(())
    }

    pub fn set_max_num_steps(&mut self, n: i64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetMaxNumSteps", sys::IDASetMaxNumSteps(self.mem, n as c_long), f64::NAN)? };
        Ok(())
    }

    pub fn set_nonlin_conv_coef(&mut self, epcon: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetNonlinConvCoef", sys::IDASetNonlinConvCoef(self.mem, epcon), f64::NAN)? };
        Ok(())
    }

    /// IDASolve in normal mode to `tout`; returns (t reached, flag ≥ 0).
    pub fn solve(&mut self, tout: f64) -> Result<(f64, i32), PlantError> {
        let mut tret = 0.0;
        // SAFETY: valid memory and vectors; callbacks reach `data`, which nothing else borrows
        // during the call (we hold &mut self).
        let flag = unsafe { sys::IDASolve(self.mem, tout, &mut tret, self.y.as_raw(), self.yp.as_raw(), sys::IDA_NORMAL) };
        if flag < 0 {
            let mut tcur = f64::NAN;
            // SAFETY: valid memory.
            unsafe { sys::IDAGetCurrentTime(self.mem, &mut tcur) };
            return Err(solver_error("IDASolve", flag, ida_flag_name(flag), tcur));
        }
        Ok((tret, flag))
    }

    /// IDASetEtaMax: maximum step growth factor (default 2).
    pub fn set_eta_max(&mut self, eta: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetEtaMax", sys::IDASetEtaMax(self.mem, eta), f64::NAN)? };
        Ok(())
    }

    /// IDASetEtaFixedStepBounds: the step is kept while eta_min_fx < ratio < eta_max_fx (default 1, 2).
    pub fn set_eta_fixed_step_bounds(&mut self, eta_min_fx: f64, eta_max_fx: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe {
            check_ida("IDASetEtaFixedStepBounds", sys::IDASetEtaFixedStepBounds(self.mem, eta_min_fx, eta_max_fx), f64::NAN)?
        };
        Ok(())
    }

    /// IDASetDeltaCjLSetup: relative change of c_j that triggers a new Jacobian (default 0.25).
    pub fn set_delta_cj_lsetup(&mut self, dcj: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetDeltaCjLSetup", sys::IDASetDeltaCjLSetup(self.mem, dcj), f64::NAN)? };
        Ok(())
    }

    /// One internal IDA step towards `tout` (IDA_ONE_STEP); returns (t reached, flag ≥ 0).
    pub fn solve_one_step(&mut self, tout: f64) -> Result<(f64, i32), PlantError> {
        let mut tret = 0.0;
        // SAFETY: see solve.
        let flag = unsafe { sys::IDASolve(self.mem, tout, &mut tret, self.y.as_raw(), self.yp.as_raw(), sys::IDA_ONE_STEP) };
        check_ida("IDASolve", flag, tret)?;
        Ok((tret, flag))
    }

    /// Weighted local error estimate of the last step, component by component (|e_i| w_i);
    /// a diagnostic (allocates).
    pub fn weighted_local_errors(&self) -> Vec<f64> {
        let n = self.y.len();
        let ctx = self.ctx.clone();
        let (Ok(mut e), Ok(mut w)) = (NVector::new(&ctx, n), NVector::new(&ctx, n)) else { return vec![] };
        // SAFETY: valid memory and vectors of the right length.
        unsafe {
            sys::IDAGetEstLocalErrors(self.mem, e.as_raw());
            sys::IDAGetErrWeights(self.mem, w.as_raw());
        }
        let (e, w) = (e.as_mut_slice().to_vec(), w.as_mut_slice().to_vec());
        e.iter().zip(&w).map(|(a, b)| (a * b).abs()).collect()
    }

    /// (last step size, last order) of the last internal step.
    pub fn last_step(&self) -> (f64, i32) {
        let (mut h, mut k) = (0.0, 0);
        // SAFETY: valid memory; out-pointers to locals.
        unsafe {
            sys::IDAGetLastStep(self.mem, &mut h);
            sys::IDAGetLastOrder(self.mem, &mut k);
        }
        (h, k)
    }

    /// Counters since the last (re-)initialisation.
    pub fn counters(&self) -> Counters {
        let (mut nst, mut nre, mut nje, mut netf, mut ncfn): (c_long, c_long, c_long, c_long, c_long) = (0, 0, 0, 0, 0);
        // SAFETY: valid memory; out-pointers to locals.
        unsafe {
            sys::IDAGetNumSteps(self.mem, &mut nst);
            sys::IDAGetNumResEvals(self.mem, &mut nre);
            sys::IDAGetNumJacEvals(self.mem, &mut nje);
            sys::IDAGetNumErrTestFails(self.mem, &mut netf);
            sys::IDAGetNumNonlinSolvConvFails(self.mem, &mut ncfn);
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

impl<S: DaeSystem> Drop for Ida<S> {
    fn drop(&mut self) {
        // SAFETY: we own mem and data; IDAFree does not call back into the system.
        unsafe {
            sys::IDAFree(&mut self.mem);
            drop(Box::from_raw(self.data));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// CVODE
// ---------------------------------------------------------------------------------------------

/// CVODE (BDF, Newton, dense direct linear solver with CVODE's difference-quotient Jacobian),
/// owning its system `S`; root functions of `S` are registered when it has any.
pub struct Cvode<S: OdeSystem> {
    mem: *mut c_void,
    data: *mut Shared<S>,
    _ls: DenseLinearSolver,
    _mat: DenseMatrix,
    y: NVector,
    roots_found: Vec<c_int>,
    ctx: Rc<Context>,
}

// SAFETY: see Ida.
unsafe impl<S: OdeSystem + Send> Send for Cvode<S> {}

impl<S: OdeSystem> Cvode<S> {
    pub fn new(sys: S, t0: f64, y0: &[f64], rtol: f64, atol: f64) -> Result<Self, PlantError> {
        let n = y0.len();
        let nroots = sys.num_roots();
        let ctx = Context::new()?;
        let y = NVector::from_slice(&ctx, y0)?;
        let mat = DenseMatrix::new(&ctx, n, n)?;
        let ls = DenseLinearSolver::for_size(&ctx, &y, &mat, n)?;
        // SAFETY: valid context.
        let mem = unsafe { sys::CVodeCreate(sys::CV_BDF, ctx.as_raw()) };
        if mem.is_null() {
            return Err(null_error("CVodeCreate"));
        }
        let data = Box::into_raw(Box::new(Shared { sys, n }));
        let cv = Cvode { mem, data, _ls: ls, _mat: mat, y, roots_found: vec![0; nroots], ctx };
        // SAFETY: valid memory and objects owned by `cv`.
        unsafe {
            check_cv("CVodeInit", sys::CVodeInit(mem, Some(cv_rhs::<S>), t0, cv.y.as_raw()), t0)?;
            check_cv("CVodeSetUserData", sys::CVodeSetUserData(mem, data as *mut c_void), t0)?;
            if (*data).sys.has_error_weights() {
                check_cv("CVodeWFtolerances", sys::CVodeWFtolerances(mem, Some(cv_ewt::<S>)), t0)?;
            } else {
                check_cv("CVodeSStolerances", sys::CVodeSStolerances(mem, rtol, atol), t0)?;
            }
            check_ls("CVLS", "CVodeSetLinearSolver", sys::CVodeSetLinearSolver(mem, cv._ls.as_raw(), cv._mat.as_raw()))?;
            if nroots > 0 {
                check_cv("CVodeRootInit", sys::CVodeRootInit(mem, nroots as c_int, Some(cv_root::<S>)), t0)?;
                check_cv("CVodeSetNoInactiveRootWarn", sys::CVodeSetNoInactiveRootWarn(mem), t0)?;
            }
        }
        Ok(cv)
    }

    /// Direction of each root crossing to report (-1 decreasing, +1 increasing, 0 both).
    pub fn set_root_direction(&mut self, dir: &[i32]) -> Result<(), PlantError> {
        let mut d: Vec<c_int> = dir.to_vec();
        // SAFETY: valid memory; CVODE copies the array.
        unsafe { check_cv("CVodeSetRootDirection", sys::CVodeSetRootDirection(self.mem, d.as_mut_ptr()), f64::NAN)? };
        Ok(())
    }

    #[inline]
    pub fn system(&self) -> &S {
        // SAFETY: see Ida::system.
        unsafe { &(*self.data).sys }
    }
    #[inline]
    pub fn system_mut(&mut self) -> &mut S {
        // SAFETY: see Ida::system_mut.
        unsafe { &mut (*self.data).sys }
    }
    #[inline]
    pub fn y(&self) -> &[f64] {
        self.y.as_slice()
    }
    #[inline]
    pub fn parts_mut(&mut self) -> (&mut [f64], &mut S) {
        // SAFETY: disjoint objects.
        let sys = unsafe { &mut (*self.data).sys };
        (self.y.as_mut_slice(), sys)
    }

    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// CVodeReInit at (t0, y) taken from the plant's vector.
    pub fn reinit(&mut self, t0: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory and vector.
        unsafe { check_cv("CVodeReInit", sys::CVodeReInit(self.mem, t0, self.y.as_raw()), t0)? };
        Ok(())
    }

    pub fn set_stop_time(&mut self, tstop: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_cv("CVodeSetStopTime", sys::CVodeSetStopTime(self.mem, tstop), tstop)? };
        Ok(())
    }

    pub fn set_init_step(&mut self, h0: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_cv("CVodeSetInitStep", sys::CVodeSetInitStep(self.mem, h0), f64::NAN)? };
        Ok(())
    }

    pub fn set_max_order(&mut self, k: i32) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_cv("CVodeSetMaxOrd", sys::CVodeSetMaxOrd(self.mem, k), f64::NAN)? };
        Ok(())
    }

    pub fn set_max_num_steps(&mut self, n: i64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_cv("CVodeSetMaxNumSteps", sys::CVodeSetMaxNumSteps(self.mem, n as c_long), f64::NAN)? };
        Ok(())
    }

    /// CVodeSetEtaMax: maximum step growth factor in general steps (default 10).
    pub fn set_eta_max(&mut self, eta: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe { check_cv("CVodeSetEtaMax", sys::CVodeSetEtaMax(self.mem, eta), f64::NAN)? };
        Ok(())
    }

    /// CVodeSetEtaFixedStepBounds (default 0, 1.5).
    pub fn set_eta_fixed_step_bounds(&mut self, eta_min_fx: f64, eta_max_fx: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe {
            check_cv("CVodeSetEtaFixedStepBounds", sys::CVodeSetEtaFixedStepBounds(self.mem, eta_min_fx, eta_max_fx), f64::NAN)?
        };
        Ok(())
    }

    /// CVodeSetEtaMaxFirstStep (default 1e4) and CVodeSetEtaMaxEarlyStep (default 10).
    pub fn set_eta_max_first_and_early(&mut self, first: f64, early: f64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe {
            check_cv("CVodeSetEtaMaxFirstStep", sys::CVodeSetEtaMaxFirstStep(self.mem, first), f64::NAN)?;
            check_cv("CVodeSetEtaMaxEarlyStep", sys::CVodeSetEtaMaxEarlyStep(self.mem, early), f64::NAN)?;
        };
        Ok(())
    }

    /// CVodeSetDeltaGammaMaxLSetup (default 0.3) and CVodeSetLSetupFrequency (default 20).
    pub fn set_lsetup_policy(&mut self, dgmax: f64, msbp: i64) -> Result<(), PlantError> {
        // SAFETY: valid memory.
        unsafe {
            check_cv("CVodeSetDeltaGammaMaxLSetup", sys::CVodeSetDeltaGammaMaxLSetup(self.mem, dgmax), f64::NAN)?;
            check_cv("CVodeSetLSetupFrequency", sys::CVodeSetLSetupFrequency(self.mem, msbp as c_long), f64::NAN)?;
        };
        Ok(())
    }

    /// CVode in normal mode to `tout`; returns (t reached, flag ≥ 0, e.g. CV_ROOT_RETURN).
    pub fn solve(&mut self, tout: f64) -> Result<(f64, i32), PlantError> {
        let mut tret = 0.0;
        // SAFETY: see Ida::solve.
        let flag = unsafe { sys::CVode(self.mem, tout, self.y.as_raw(), &mut tret, sys::CV_NORMAL) };
        if flag < 0 {
            let mut tcur = f64::NAN;
            // SAFETY: valid memory.
            unsafe { sys::CVodeGetCurrentTime(self.mem, &mut tcur) };
            return Err(solver_error("CVode", flag, cv_flag_name(flag), tcur));
        }
        Ok((tret, flag))
    }

    /// Which roots were found by the last CV_ROOT_RETURN (entries ±1 for found, 0 otherwise).
    pub fn roots_found(&mut self) -> &[c_int] {
        if !self.roots_found.is_empty() {
            // SAFETY: the array has num_roots entries.
            unsafe { sys::CVodeGetRootInfo(self.mem, self.roots_found.as_mut_ptr()) };
        }
        &self.roots_found
    }

    /// Counters since the last (re-)initialisation; `rhs_evals` includes those of the
    /// difference-quotient Jacobian.
    pub fn counters(&self) -> Counters {
        let (mut nst, mut nfe, mut nfels, mut nje, mut netf, mut ncfn): (c_long, c_long, c_long, c_long, c_long, c_long) =
            (0, 0, 0, 0, 0, 0);
        // SAFETY: valid memory; out-pointers to locals.
        unsafe {
            sys::CVodeGetNumSteps(self.mem, &mut nst);
            sys::CVodeGetNumRhsEvals(self.mem, &mut nfe);
            sys::CVodeGetNumLinRhsEvals(self.mem, &mut nfels);
            sys::CVodeGetNumJacEvals(self.mem, &mut nje);
            sys::CVodeGetNumErrTestFails(self.mem, &mut netf);
            sys::CVodeGetNumNonlinSolvConvFails(self.mem, &mut ncfn);
        }
        Counters {
            steps: nst as u64,
            rhs_evals: (nfe + nfels) as u64,
            jac_evals: nje as u64,
            error_test_failures: netf as u64,
            nonlinear_failures: ncfn as u64,
        }
    }
}

impl<S: OdeSystem> Drop for Cvode<S> {
    fn drop(&mut self) {
        // SAFETY: we own mem and data.
        unsafe {
            sys::CVodeFree(&mut self.mem);
            drop(Box::from_raw(self.data));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Decay;
    impl OdeSystem for Decay {
        fn rhs(&mut self, _t: f64, y: &[f64], ydot: &mut [f64]) -> i32 {
            ydot[0] = -y[0];
            0
        }
        fn num_roots(&self) -> usize {
            1
        }
        fn roots(&mut self, _t: f64, y: &[f64], g: &mut [f64]) -> i32 {
            g[0] = y[0] - 0.5;
            0
        }
    }

    #[test]
    fn cvode_decay_and_root() {
        let mut cv = Cvode::new(Decay, 0.0, &[1.0], 1e-10, 1e-12).unwrap();
        let (t, flag) = cv.solve(1.0).unwrap();
        assert_eq!(flag, sys::CV_ROOT_RETURN);
        assert!((t - 2f64.ln()).abs() < 1e-8, "root at {t}");
        assert_eq!(cv.roots_found(), &[-1]);
    }

    struct Panicky;
    impl OdeSystem for Panicky {
        fn rhs(&mut self, _t: f64, _y: &[f64], _ydot: &mut [f64]) -> i32 {
            panic!("deliberate panic inside a CVODE callback")
        }
    }

    #[test]
    fn panic_in_callback_becomes_typed_error() {
        let mut cv = Cvode::new(Panicky, 0.0, &[1.0], 1e-8, 1e-10).unwrap();
        let err = cv.solve(1.0).unwrap_err();
        match err {
            PlantError::Solver { flag_name, .. } => assert!(flag_name.starts_with("CV_"), "{flag_name}"),
            e => panic!("unexpected {e:?}"),
        }
        assert!(!cv.context().last_error_message().is_empty());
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
                *v = if (i >= 8 && j >= 8) || (i < 4 && j >= 4 && j < 8 && i + 4 != j) { 0.0 } else { rnd() };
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

    #[test]
    fn flag_names() {
        assert_eq!(ida_flag_name(sys::IDA_CONV_FAIL), "IDA_CONV_FAIL");
        assert_eq!(cv_flag_name(sys::CV_TOO_MUCH_WORK), "CV_TOO_MUCH_WORK");
        assert_eq!(ls_flag_name("IDALS", sys::IDALS_ILL_INPUT), "IDALS_ILL_INPUT");
        assert_eq!(ls_flag_name("CVLS", sys::CVLS_SUNLS_FAIL), "CVLS_SUNLS_FAIL");
    }
}

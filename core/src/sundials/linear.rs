//! Direct linear solvers behind SUNDIALS' custom `SUNLinearSolver` interface: the
//! [`DirectSolver`] trait, a stack-allocated dense LU of fixed size ([`FixedLu`], instead of the
//! generic SUNLinSol_Dense), and the owner of the plugged-in solver ([`DenseLinearSolver`]).

use std::ffi::{c_int, c_void};
use std::ptr;
use std::rc::Rc;

use sundials_sys as sys;

use super::callbacks::guard;
use super::context::Context;
use super::flags::{null_error, SolverError};

/// LU factorisation with partial pivoting of a fixed-size N × N matrix, on the stack.
///
/// Replaces SUNDIALS' generic dense LU (SUNLinSol_Dense) for the small systems here. All inner
/// loops run over the full, constant length N (the factors are kept in zero-padded columns), so
/// they unroll and vectorise, at the cost of a few redundant multiplications by zero.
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

/// A direct `SUNLinearSolver`: a [`DirectSolver`] behind SUNDIALS' custom linear solver
/// interface (setup = factor the matrix the integrator assembled, solve = back-substitute).
pub struct DenseLinearSolver {
    ptr: sys::SUNLinearSolver,
    drop_content: unsafe fn(*mut c_void),
    _ctx: Rc<Context>,
}

impl DenseLinearSolver {
    /// Any [`DirectSolver`] behind SUNDIALS' custom linear solver interface.
    pub fn new_custom<D: DirectSolver>(ctx: &Rc<Context>) -> Result<Self, SolverError> {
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
        Ok(DenseLinearSolver { ptr, drop_content: drop_content::<D>, _ctx: ctx.clone() })
    }

    #[inline]
    pub fn as_raw(&self) -> sys::SUNLinearSolver {
        self.ptr
    }
}

impl Drop for DenseLinearSolver {
    fn drop(&mut self) {
        // SAFETY: we own the solver; its content is freed here, then SUNLinSolFree
        // (with no `free` op) releases the ops table and the object it malloc'ed.
        unsafe {
            (self.drop_content)((*self.ptr).content);
            (*self.ptr).content = ptr::null_mut();
            sys::SUNLinSolFree(self.ptr);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A x for a column-major n × n matrix.
    fn mat_vec(a: &[f64], x: &[f64]) -> Vec<f64> {
        let n = x.len();
        (0..n).map(|i| (0..n).map(|j| a[j * n + i] * x[j]).fold(0.0, |s, t| s + t)).collect()
    }

    #[test]
    fn fixed_lu_solves() {
        // A 4x4 matrix that needs pivoting.
        let a = [0.0, 1.0, 2.0, 3.0, 4.0, 0.5, 1.0, 0.0, 1.0, 2.0, 0.0, 1.0, 3.0, 0.0, 1.0, 2.0]; // column-major
        let x = [1.0, -2.0, 0.5, 3.0];
        let mut b: [f64; 4] = mat_vec(&a, &x).try_into().unwrap();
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
            let mut b: [f64; 12] = mat_vec(&a, &x).try_into().unwrap();
            let mut lu = FixedLu::<12>::default();
            assert!(lu.factor(&a));
            lu.solve(&mut b);
            for i in 0..12 {
                assert!((b[i] - x[i]).abs() < 1e-9, "{i}: {} vs {}", b[i], x[i]);
            }
        }
    }
}

//! The systems the integrators solve ([`DaeSystem`], [`OdeSystem`]), the storage the callbacks
//! reach through `user_data` ([`SolverCore`]), and the generic `extern "C"` trampolines into
//! them. A panic inside a callback is caught (`catch_unwind`) and turned into an unrecoverable
//! error code (-1); it never unwinds into C.

use std::ffi::{c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::rc::Rc;

use sundials_sys as sys;

use super::context::{Context, DenseMut, NVector};
use super::flags::SolverError;

/// Runs a callback body, turning a panic into the unrecoverable code -1.
#[inline]
pub(crate) fn guard<F: FnOnce() -> c_int>(f: F) -> c_int {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(-1)
}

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
/// memory first (its free function does not call back), then the system. [`super::ida::Ida`] and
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

/// The system behind `user_data` and its number of unknowns.
///
/// # Safety
/// `user_data` is the pointer of [`SolverCore::user_data`] of a live `SolverCore<S>`.
#[inline]
unsafe fn shared<'a, S>(user_data: *mut c_void) -> (&'a mut S, usize) {
    let sh = &mut *(user_data as *mut Shared<S>);
    (&mut sh.sys, sh.n)
}

/// The `n` values of a serial vector.
///
/// # Safety
/// `v` is a serial `N_Vector` of length `n` that nothing else borrows mutably meanwhile.
#[inline]
unsafe fn values<'a>(v: sys::N_Vector, n: usize) -> &'a [f64] {
    std::slice::from_raw_parts(sys::N_VGetArrayPointer(v), n)
}

/// The `n` values of a serial vector, mutably.
///
/// # Safety
/// As [`values`], and nothing else borrows `v` meanwhile.
#[inline]
unsafe fn values_mut<'a>(v: sys::N_Vector, n: usize) -> &'a mut [f64] {
    std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(v), n)
}

pub(crate) unsafe extern "C" fn ida_res<S: DaeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    yp: sys::N_Vector,
    r: sys::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    guard(|| {
        let (sys, n) = shared::<S>(user_data);
        sys.residual(t, values(y, n), values(yp, n), values_mut(r, n))
    })
}

#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn ida_jac<S: DaeSystem>(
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
        let (sys, n) = shared::<S>(user_data);
        let (y, yp, r) = (values(y, n), values(yp, n), values(r, n));
        let mut view = DenseMut::new(std::slice::from_raw_parts_mut(sys::SUNDenseMatrix_Data(jac), n * n), n);
        sys.jacobian(t, cj, y, yp, r, &mut view)
    })
}

pub(crate) unsafe extern "C" fn ode_rhs<S: OdeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    ydot: sys::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    guard(|| {
        let (sys, n) = shared::<S>(user_data);
        sys.rhs(t, values(y, n), values_mut(ydot, n))
    })
}

pub(crate) unsafe extern "C" fn ode_root<S: OdeSystem>(
    t: sys::sunrealtype,
    y: sys::N_Vector,
    gout: *mut sys::sunrealtype,
    user_data: *mut c_void,
) -> c_int {
    guard(|| {
        let (sys, n) = shared::<S>(user_data);
        let g = std::slice::from_raw_parts_mut(gout, sys.num_roots());
        sys.roots(t, values(y, n), g)
    })
}

pub(crate) unsafe extern "C" fn ode_ewt<S: OdeSystem>(
    y: sys::N_Vector,
    ewt: sys::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    guard(|| {
        let (sys, n) = shared::<S>(user_data);
        sys.error_weights(values(y, n), values_mut(ewt, n))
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

/// What IDA ([`super::Ida`]) and ARKODE's ERKStep ([`super::Erk`]) share: re-initialisation
/// from the solver's own state vectors, the stop time, the initial step, one solve, and the
/// counters since the last re-initialisation.
pub trait Integrator {
    /// Re-initialises at `t0` from the state vectors the plant has written; forgets the step-size
    /// history and the counters.
    fn reinit(&mut self, t0: f64) -> Result<(), SolverError>;
    fn set_stop_time(&mut self, tstop: f64) -> Result<(), SolverError>;
    /// Initial step of the next integration (0: the solver's own estimate).
    fn set_init_step(&mut self, h0: f64) -> Result<(), SolverError>;
    /// Integrates in normal mode to `tout`; returns (t reached, flag ≥ 0).
    fn solve(&mut self, tout: f64) -> Result<(f64, i32), SolverError>;
    /// Counters since the last (re-)initialisation.
    fn counters(&self) -> Counters;

    /// One plant step: re-initialises at `t0`, stops exactly at `t1`, starts with the step `h0`
    /// and solves to `t1`. Returns the outcome of the first call that failed, or of the solve;
    /// [`Integrator::counters`] then tells what this integration cost either way.
    #[inline]
    fn restart_to(&mut self, t0: f64, t1: f64, h0: f64) -> Result<(f64, i32), SolverError> {
        self.reinit(t0)?;
        self.set_stop_time(t1)?;
        self.set_init_step(h0)?;
        self.solve(t1)
    }
}

//! SUNDIALS ARKODE's explicit Runge-Kutta stepper (ERKStep) behind the [`OdeSystem`] trait.
//!
//! `sundials-sys` 0.6 builds and links ARKODE (feature `arkode`) but its bindgen header does not
//! include ARKODE's headers, so the handful of functions used here are declared below, copied
//! from `arkode/arkode.h` and `arkode/arkode_erkstep.h` of the vendored SUNDIALS 7.1.1 (the
//! constants are the values printed there).

use std::ffi::{c_int, c_long, c_void};

use sundials_sys as sys;

use super::callbacks::{deref_to_core, ode_ewt, ode_rhs, ode_root, Counters, Integrator, OdeSystem, SolverCore};
use super::context::{Context, NVector};
use super::flags::{check_flag, null_error, solver_error, SolverError};

type ArkRhsFn = Option<unsafe extern "C" fn(f64, sys::N_Vector, sys::N_Vector, *mut c_void) -> c_int>;
type ArkRootFn = Option<unsafe extern "C" fn(f64, sys::N_Vector, *mut f64, *mut c_void) -> c_int>;
type ArkEwtFn = Option<unsafe extern "C" fn(sys::N_Vector, sys::N_Vector, *mut c_void) -> c_int>;

extern "C" {
    fn ERKStepCreate(f: ArkRhsFn, t0: f64, y0: sys::N_Vector, ctx: sys::SUNContext) -> *mut c_void;
    fn ERKStepReInit(mem: *mut c_void, f: ArkRhsFn, t0: f64, y0: sys::N_Vector) -> c_int;
    fn ERKStepSetTableNum(mem: *mut c_void, table: c_int) -> c_int;
    fn ERKStepGetNumRhsEvals(mem: *mut c_void, nfevals: *mut c_long) -> c_int;
    fn ARKodeFree(mem: *mut *mut c_void);
    fn ARKodeSetUserData(mem: *mut c_void, data: *mut c_void) -> c_int;
    fn ARKodeSStolerances(mem: *mut c_void, rtol: f64, atol: f64) -> c_int;
    fn ARKodeWFtolerances(mem: *mut c_void, efun: ArkEwtFn) -> c_int;
    fn ARKodeRootInit(mem: *mut c_void, nrtfn: c_int, g: ArkRootFn) -> c_int;
    fn ARKodeSetRootDirection(mem: *mut c_void, rootdir: *mut c_int) -> c_int;
    fn ARKodeSetNoInactiveRootWarn(mem: *mut c_void) -> c_int;
    fn ARKodeGetRootInfo(mem: *mut c_void, rootsfound: *mut c_int) -> c_int;
    fn ARKodeSetStopTime(mem: *mut c_void, tstop: f64) -> c_int;
    fn ARKodeSetInitStep(mem: *mut c_void, hin: f64) -> c_int;
    fn ARKodeSetMaxNumSteps(mem: *mut c_void, mxsteps: c_long) -> c_int;
    fn ARKodeEvolve(mem: *mut c_void, tout: f64, yout: sys::N_Vector, tret: *mut f64, itask: c_int) -> c_int;
    fn ARKodeGetCurrentTime(mem: *mut c_void, tcur: *mut f64) -> c_int;
    fn ARKodeGetNumSteps(mem: *mut c_void, nsteps: *mut c_long) -> c_int;
    fn ARKodeGetNumErrTestFails(mem: *mut c_void, netfails: *mut c_long) -> c_int;
}

/// `ARK_NORMAL` (arkode.h).
const ARK_NORMAL: c_int = 1;
/// `ARK_ROOT_RETURN` (arkode.h).
pub const ARK_ROOT_RETURN: c_int = 2;

/// The built-in ERK tables used here (`ARKODE_ERKTableID`, arkode_butcher_erk.h).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErkTable {
    /// ARKODE_DORMAND_PRINCE_7_4_5: 7 stages (FSAL), order 5, embedding 4 (the plant's).
    DormandPrince745 = 8,
    /// ARKODE_VERNER_9_5_6: 9 stages, order 6, embedding 5 (a second pair for the tests).
    Verner956 = 18,
}

/// Name of an ARKODE return flag (arkode.h).
pub fn ark_flag_name(flag: i32) -> &'static str {
    match flag {
        0 => "ARK_SUCCESS",
        1 => "ARK_TSTOP_RETURN",
        2 => "ARK_ROOT_RETURN",
        99 => "ARK_WARNING",
        -1 => "ARK_TOO_MUCH_WORK",
        -2 => "ARK_TOO_MUCH_ACC",
        -3 => "ARK_ERR_FAILURE",
        -4 => "ARK_CONV_FAILURE",
        -8 => "ARK_RHSFUNC_FAIL",
        -9 => "ARK_FIRST_RHSFUNC_ERR",
        -10 => "ARK_REPTD_RHSFUNC_ERR",
        -11 => "ARK_UNREC_RHSFUNC_ERR",
        -12 => "ARK_RTFUNC_FAIL",
        -20 => "ARK_MEM_FAIL",
        -21 => "ARK_MEM_NULL",
        -22 => "ARK_ILL_INPUT",
        -23 => "ARK_NO_MALLOC",
        -25 => "ARK_BAD_T",
        -27 => "ARK_TOO_CLOSE",
        -28 => "ARK_VECTOROP_ERR",
        _ => "ARK_UNKNOWN_FLAG",
    }
}

#[inline]
fn check_ark(function: &'static str, flag: c_int, t: f64) -> Result<c_int, SolverError> {
    check_flag(function, flag, t, ark_flag_name)
}

/// ARKODE ERKStep owning its system `S`; root functions of `S` are registered when it has any.
pub struct Erk<S: OdeSystem> {
    core: SolverCore<S>,
    roots_found: Vec<c_int>,
}

deref_to_core!(Erk, OdeSystem);

// SAFETY: as for `Ida`: every Rc<Context> clone lives inside this struct and is never handed
// out; serial vectors keep no thread-local state.
unsafe impl<S: OdeSystem + Send> Send for Erk<S> {}

impl<S: OdeSystem> Erk<S> {
    /// ERKStep for `sys` at (t0, y0) with the Butcher pair `table`. `rtol`, `atol` are scalar
    /// tolerances unless the system supplies its own error weights
    /// ([`OdeSystem::has_error_weights`], ARKodeWFtolerances).
    pub fn new(sys: S, t0: f64, y0: &[f64], rtol: f64, atol: f64, table: ErkTable) -> Result<Self, SolverError> {
        let nroots = sys.num_roots();
        let ctx = Context::new()?;
        let y = NVector::from_slice(&ctx, y0)?;
        // SAFETY: valid context and vector; ERKStepCreate copies y0.
        let mem = unsafe { ERKStepCreate(Some(ode_rhs::<S>), t0, y.as_raw(), ctx.as_raw()) };
        if mem.is_null() {
            return Err(null_error("ERKStepCreate"));
        }
        let has_weights = sys.has_error_weights();
        // From here on, dropping `core` frees mem and the system.
        let erk = Erk { core: SolverCore::new(mem, ARKodeFree, sys, y), roots_found: vec![0; nroots] };
        // SAFETY: valid memory and objects owned by `erk`.
        unsafe {
            check_ark("ARKodeSetUserData", ARKodeSetUserData(mem, erk.core.user_data()), t0)?;
            check_ark("ERKStepSetTableNum", ERKStepSetTableNum(mem, table as c_int), t0)?;
            if has_weights {
                check_ark("ARKodeWFtolerances", ARKodeWFtolerances(mem, Some(ode_ewt::<S>)), t0)?;
            } else {
                check_ark("ARKodeSStolerances", ARKodeSStolerances(mem, rtol, atol), t0)?;
            }
            if nroots > 0 {
                check_ark("ARKodeRootInit", ARKodeRootInit(mem, nroots as c_int, Some(ode_root::<S>)), t0)?;
                check_ark("ARKodeSetNoInactiveRootWarn", ARKodeSetNoInactiveRootWarn(mem), t0)?;
            }
        }
        Ok(erk)
    }

    /// Direction of each root crossing to report (-1 decreasing, +1 increasing, 0 both).
    pub fn set_root_direction(&mut self, dir: &[i32]) -> Result<(), SolverError> {
        let mut d: Vec<c_int> = dir.to_vec();
        // SAFETY: valid memory; ARKODE copies the array.
        unsafe {
            check_ark("ARKodeSetRootDirection", ARKodeSetRootDirection(self.core.mem, d.as_mut_ptr()), f64::NAN)?
        };
        Ok(())
    }

    /// y and the system, mutably.
    #[inline]
    pub fn parts_mut(&mut self) -> (&mut [f64], &mut S) {
        self.core.y_and_system()
    }

    pub fn set_max_num_steps(&mut self, n: i64) -> Result<(), SolverError> {
        // SAFETY: valid memory.
        unsafe { check_ark("ARKodeSetMaxNumSteps", ARKodeSetMaxNumSteps(self.core.mem, n as c_long), f64::NAN)? };
        Ok(())
    }

    /// Which roots were found by the last ARK_ROOT_RETURN (entries ±1 for found, 0 otherwise).
    pub fn roots_found(&mut self) -> &[c_int] {
        if !self.roots_found.is_empty() {
            // SAFETY: the array has num_roots entries.
            unsafe { ARKodeGetRootInfo(self.core.mem, self.roots_found.as_mut_ptr()) };
        }
        &self.roots_found
    }
}

impl<S: OdeSystem> Integrator for Erk<S> {
    /// ERKStepReInit at (t0, y) taken from the plant's vector: forgets the step-size history and
    /// the counters (the stepper has no other history); no allocation.
    fn reinit(&mut self, t0: f64) -> Result<(), SolverError> {
        // SAFETY: valid memory and vector.
        unsafe {
            check_ark("ERKStepReInit", ERKStepReInit(self.core.mem, Some(ode_rhs::<S>), t0, self.core.y.as_raw()), t0)?
        };
        Ok(())
    }

    fn set_stop_time(&mut self, tstop: f64) -> Result<(), SolverError> {
        // SAFETY: valid memory.
        unsafe { check_ark("ARKodeSetStopTime", ARKodeSetStopTime(self.core.mem, tstop), tstop)? };
        Ok(())
    }

    fn set_init_step(&mut self, h0: f64) -> Result<(), SolverError> {
        // SAFETY: valid memory.
        unsafe { check_ark("ARKodeSetInitStep", ARKodeSetInitStep(self.core.mem, h0), f64::NAN)? };
        Ok(())
    }

    /// ARKodeEvolve in normal mode to `tout`; returns (t reached, flag ≥ 0, e.g. [`ARK_ROOT_RETURN`]).
    fn solve(&mut self, tout: f64) -> Result<(f64, i32), SolverError> {
        let mut tret = 0.0;
        // SAFETY: valid memory; the output vector is ours.
        let flag = unsafe { ARKodeEvolve(self.core.mem, tout, self.core.y.as_raw(), &mut tret, ARK_NORMAL) };
        if flag < 0 {
            let mut tcur = f64::NAN;
            // SAFETY: valid memory.
            unsafe { ARKodeGetCurrentTime(self.core.mem, &mut tcur) };
            return Err(solver_error("ARKodeEvolve", flag, ark_flag_name(flag), tcur));
        }
        Ok((tret, flag))
    }

    /// Counters since the last (re-)initialisation (no Jacobians, no nonlinear solves).
    fn counters(&self) -> Counters {
        let (mut nst, mut nfe, mut netf): (c_long, c_long, c_long) = (0, 0, 0);
        // SAFETY: valid memory; out-pointers to locals.
        unsafe {
            ARKodeGetNumSteps(self.core.mem, &mut nst);
            ERKStepGetNumRhsEvals(self.core.mem, &mut nfe);
            ARKodeGetNumErrTestFails(self.core.mem, &mut netf);
        }
        Counters {
            steps: nst as u64,
            rhs_evals: nfe as u64,
            jac_evals: 0,
            error_test_failures: netf as u64,
            nonlinear_failures: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ẏ = A y with A = [[0, 1], [-1, 0]]: y = (cos t, -sin t); root where y0 = 0.5 decreasing.
    struct Oscillator;
    impl OdeSystem for Oscillator {
        fn rhs(&mut self, _t: f64, y: &[f64], ydot: &mut [f64]) -> i32 {
            ydot[0] = y[1];
            ydot[1] = -y[0];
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
    fn integrates_an_oscillator_to_tolerance_and_finds_the_root() {
        // The root is located on ARKODE's Hermite interpolant (degree ≤ 5); over the long steps
        // of the order-8 pair (≈ 0.5 here) that interpolant is only good to ≈ 6e-8, so the root
        // check covers the pairs whose steps the interpolant resolves.
        for table in [ErkTable::DormandPrince745, ErkTable::Verner956] {
            let mut erk = Erk::new(Oscillator, 0.0, &[1.0, 0.0], 1e-10, 1e-12, table).unwrap();
            erk.set_stop_time(0.5).unwrap();
            let (t, flag) = erk.solve(0.5).unwrap();
            assert_eq!(flag, 1, "{table:?}: stop-time return");
            assert_eq!(t, 0.5);
            assert!((erk.y()[0] - 0.5f64.cos()).abs() < 1e-9, "{table:?}: {}", erk.y()[0]);
            assert!((erk.y()[1] + 0.5f64.sin()).abs() < 1e-9, "{table:?}: {}", erk.y()[1]);
            // Restart at t = 0.5 and run into the root cos t = 0.5 at t = π/3.
            erk.reinit(0.5).unwrap();
            erk.set_stop_time(2.0).unwrap();
            let (t, flag) = erk.solve(2.0).unwrap();
            assert_eq!(flag, ARK_ROOT_RETURN, "{table:?}");
            assert!((t - std::f64::consts::FRAC_PI_3).abs() < 1e-8, "{table:?}: root at {t}");
            assert_eq!(erk.roots_found(), &[-1]);
            assert!(erk.counters().steps > 0);
        }
    }

    struct Panicky;
    impl OdeSystem for Panicky {
        fn rhs(&mut self, _t: f64, _y: &[f64], _ydot: &mut [f64]) -> i32 {
            panic!("deliberate panic inside an ODE callback")
        }
    }

    #[test]
    fn panic_in_callback_becomes_typed_error() {
        let mut erk = Erk::new(Panicky, 0.0, &[1.0], 1e-8, 1e-10, ErkTable::DormandPrince745).unwrap();
        let err = erk.solve(1.0).unwrap_err();
        let SolverError { flag_name, .. } = err;
        assert!(flag_name.starts_with("ARK_"), "{flag_name}");
        assert!(!erk.context().last_error_message().is_empty());
    }

    /// A right-hand side that fails for good surfaces as a named ARKODE error, not a crash.
    struct Failing;
    impl OdeSystem for Failing {
        fn rhs(&mut self, _t: f64, _y: &[f64], _ydot: &mut [f64]) -> i32 {
            -1
        }
    }

    #[test]
    fn unrecoverable_rhs_failure_is_a_named_error() {
        let mut erk = Erk::new(Failing, 0.0, &[1.0], 1e-8, 1e-10, ErkTable::Verner956).unwrap();
        match erk.solve(1.0) {
            Err(SolverError { function, flag_name, .. }) => {
                assert_eq!(function, "ARKodeEvolve");
                assert!(flag_name.contains("RHSFUNC"), "{flag_name}");
            }
            other => panic!("expected a solver error, got {other:?}"),
        }
        assert_eq!(ark_flag_name(-1), "ARK_TOO_MUCH_WORK");
    }
}

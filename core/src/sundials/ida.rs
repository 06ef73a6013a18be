//! SUNDIALS IDA (variable-order BDF for implicit DAEs) with a custom direct linear solver and
//! a user Jacobian.

use std::ffi::{c_int, c_long};

use sundials_sys as sys;

use super::callbacks::{deref_to_core, ida_jac, ida_res, Counters, DaeSystem, Integrator, SolverCore};
use super::context::{Context, DenseMatrix, NVector};
use super::flags::{check_ida, check_ls, ida_flag_name, null_error, solver_error, SolverError};
use super::linear::{DenseLinearSolver, DirectSolver};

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
    /// `D` is the direct linear solver of the Newton iteration (`D::N` = n).
    pub fn new<D: DirectSolver>(
        sys: S,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        tol: Tolerances<'_>,
        id: Option<&[f64]>,
        suppress_alg: bool,
    ) -> Result<Self, SolverError> {
        let n = y0.len();
        assert_eq!(yp0.len(), n);
        assert_eq!(D::N, n, "the linear solver is for {} unknowns, the system has {n}", D::N);
        let ctx = Context::new()?;
        let y = NVector::from_slice(&ctx, y0)?;
        let yp = NVector::from_slice(&ctx, yp0)?;
        let mat = DenseMatrix::new(&ctx, n, n)?;
        let ls = DenseLinearSolver::new_custom::<D>(&ctx)?;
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
            check_ls("IDASetLinearSolver", sys::IDASetLinearSolver(mem, ida._ls.as_raw(), ida._mat.as_raw()))?;
            check_ls("IDASetJacFn", sys::IDASetJacFn(mem, Some(ida_jac::<S>)))?;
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

    pub fn set_max_num_steps(&mut self, n: i64) -> Result<(), SolverError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetMaxNumSteps", sys::IDASetMaxNumSteps(self.core.mem, n as c_long), f64::NAN)? };
        Ok(())
    }
}

impl<S: DaeSystem> Integrator for Ida<S> {
    /// IDAReInit at (t0, y, ẏ) taken from the plant's vectors ([`Ida::parts_mut`]).
    fn reinit(&mut self, t0: f64) -> Result<(), SolverError> {
        // SAFETY: valid memory and vectors.
        unsafe {
            check_ida("IDAReInit", sys::IDAReInit(self.core.mem, t0, self.core.y.as_raw(), self.yp.as_raw()), t0)?
        };
        Ok(())
    }

    fn set_stop_time(&mut self, tstop: f64) -> Result<(), SolverError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetStopTime", sys::IDASetStopTime(self.core.mem, tstop), tstop)? };
        Ok(())
    }

    /// Initial step of the next integration (0: IDA's own estimate).
    fn set_init_step(&mut self, h0: f64) -> Result<(), SolverError> {
        // SAFETY: valid memory.
        unsafe { check_ida("IDASetInitStep", sys::IDASetInitStep(self.core.mem, h0), f64::NAN)? };
        Ok(())
    }

    /// IDASolve in normal mode to `tout`; returns (t reached, flag ≥ 0).
    fn solve(&mut self, tout: f64) -> Result<(f64, i32), SolverError> {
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

    /// Counters since the last (re-)initialisation.
    fn counters(&self) -> Counters {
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

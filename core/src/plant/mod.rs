//! Plants: the five-bar advanced in time under zero-order-hold joint torques, and the DC motors
//! that drive it.
//!
//! Formulations with one interface ([`Plant`]):
//! * the unreduced DAE (2.1)-(2.2), index-reduced (GGL stabilised index 2, or index 1), solved by
//!   SUNDIALS IDA ([`dae`], its Newton matrices by [`block_lu`]);
//! * the reduced ODE (2.8)-(2.10) in (q1, q2, q̇1, q̇2), solved by SUNDIALS ARKODE (explicit
//!   Runge-Kutta) ([`ode`]);
//! * the reduced ODE by fixed-step RK4, without SUNDIALS, for the control tests ([`rk4`]).
//!
//! [`motor`] is the DC motor model (5.2) between the armature voltages and the joint torques.
//!
//! A plant's complete state is (t, y, ẏ) of its solver: every [`Plant::step`] re-initialises
//! the integrator at the communication point (the torque input jumps there under zero-order
//! hold), so restoring a [`PlantSnapshot`] and stepping on is bit-identical to never stopping.

use serde::{Deserialize, Serialize};
use std::fmt;

use crate::physics::{DriveTrain, Gear, KinematicsError, ParamError, RobotParams, Vec2, Vec4};
use crate::sundials::{Counters, SolverError};

/// Which equations the plant integrates (the `formulation` parameter of the ParallelRobot FMU).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Formulation {
    /// 1: Gear-Gupta-Leimkuhler stabilised index-2 DAE in q', v, λ, μ (IDA). Default.
    Ggl = 1,
    /// 2: index-1 DAE (acceleration-level constraint) in q', v, λ (IDA); drifts off φ = 0.
    Index1 = 2,
    /// 3: reduced ODE (2.8)-(2.10) in q, q̇ (ARKODE); refuses to cross the singular set.
    ReducedOde = 3,
}

impl Formulation {
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            1 => Some(Formulation::Ggl),
            2 => Some(Formulation::Index1),
            3 => Some(Formulation::ReducedOde),
            _ => None,
        }
    }
}

/// Plant settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantConfig {
    pub params: RobotParams,
    pub formulation: Formulation,
    /// Relative tolerance of the integrator.
    pub rtol: f64,
    /// Absolute tolerance of the integrator.
    pub atol: f64,
    /// The reduced ODE stops with [`PlantError::Singular`] when |sin(q1+q3-q2-q4)| falls below this.
    pub singularity_threshold: f64,
    /// Joint friction and gear play (docs/model.md, "Drive train"); off by default.
    pub drive: DriveTrain,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            params: RobotParams::thesis(),
            formulation: Formulation::Ggl,
            rtol: 1e-8,
            atol: 1e-10,
            singularity_threshold: 1e-2,
            drive: DriveTrain::default(),
        }
    }
}

impl PlantConfig {
    /// The number of unknowns of this configuration's solver: GGL (q', v, λ, μ) 12, index 1
    /// (q', v, λ) 10, reduced ODE (q, q̇) 4; gear play adds the motor side (θm1, θm2, ωm1, ωm2).
    pub fn unknowns(&self) -> usize {
        let n = match self.formulation {
            Formulation::Ggl => 12,
            Formulation::Index1 => 10,
            Formulation::ReducedOde => 4,
        };
        n + if self.drive.gear.is_active() { 4 } else { 0 }
    }

    /// Refuses to start at q = (q1, q2) on the singular set: consistent initial values need
    /// q̇' = ρ q̇ (2.9), and ρ (2.14) does not exist there. The DAE could integrate through the set,
    /// but not start on it with defined passive rates, so this holds for every formulation.
    /// A q outside the workspace passes here; the plant's construction refuses it with its reason.
    pub fn check_start(&self, q: Vec2) -> Result<(), PlantError> {
        let geom = self.params.geometry();
        if let Ok(qp) = geom.sigma(&q) {
            let s = geom.singularity(&qp);
            if s.abs() < self.singularity_threshold {
                return Err(PlantError::BadInput {
                    what: format!(
                        "cannot initialize at q1 = {}, q2 = {} rad: the configuration is singular, |sin(q1+q3-q2-q4)| = {:.3e} < singularity_threshold = {:.1e}, so the passive joint rates dq3, dq4 = rho * (dq1, dq2) are undefined; start away from the singular set",
                        q[0], q[1], s.abs(), self.singularity_threshold
                    ),
                });
            }
        }
        Ok(())
    }
}

/// What a plant reports after each step.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct PlantOutput {
    pub t: f64,
    /// q1..q4 (rad).
    pub q: Vec4,
    /// q̇1..q̇4 (rad/s).
    pub qd: Vec4,
    /// End effector (x, y) (m), along arm 1.
    pub ee: Vec2,
    /// |φ(q')| (m).
    pub phi_norm: f64,
    /// |Φ_q' q̇'| (m/s).
    pub phi_dot_norm: f64,
    /// Mechanical energy T + V (J).
    pub energy: f64,
    /// sin(q1+q3-q2-q4).
    pub singularity: f64,
    /// Lagrange multipliers λ of (2.1) (N·m); 0 for the reduced ODE.
    pub lambda: Vec2,
    /// GGL stabilisation multipliers μ (0 on the exact solution); 0 for index 1 and the ODE.
    pub mu: Vec2,
    /// Joint accelerations q̈1..q̈4 (rad/s²): the integrator's v̇ for the DAE; for the reduced
    /// ODE ρ q̈ + ρ̇ q̇ at the current state, with q̈ of the snapshot's ẋ (evaluated with the
    /// torque of the last step at its start).
    pub qdd: Vec4,
    /// der(q1..q4) as the integrator has it (rad/s): the DAE's q̇' (= v + Φ_q'ᵀ μ for GGL, v to
    /// the Newton tolerance for index 1), [`PlantOutput::qd`] for the reduced ODE.
    pub der_q: Vec4,
    /// Motor-side angles θm1, θm2 at the link side (rad): with gear play the motor-side
    /// states, without it the link angles q1, q2 (a rigid gear).
    pub motor_q: Vec2,
    /// Motor-side rates ωm1, ωm2 (rad/s); q̇1, q̇2 without gear play.
    pub motor_qd: Vec2,
}

/// The motor-side outputs of a plant and the drive train's share of the energy.
pub(crate) struct DriveOutputs {
    pub angle: Vec2,
    pub rate: Vec2,
    /// ½ Σ J_m ω_m² + the energy stored in the gear contacts (J); `None` without gear play.
    pub energy: Option<f64>,
}

impl DriveOutputs {
    /// From the motor-side states (θm1, θm2, ωm1, ωm2) if the plant has gear play, else the links'.
    pub fn of(gear: Option<&Gear>, motor: Option<&[f64]>, q: &Vec4, qd: &Vec4) -> Self {
        match (gear, motor) {
            (Some(g), Some(m)) => {
                let (angle, rate) = (Vec2::new(m[0], m[1]), Vec2::new(m[2], m[3]));
                DriveOutputs { angle, rate, energy: Some(g.energy(&angle, &rate, &Vec2::new(q[0], q[1]))) }
            }
            _ => DriveOutputs { angle: Vec2::new(q[0], q[1]), rate: Vec2::new(qd[0], qd[1]), energy: None },
        }
    }

    /// The total mechanical energy: that of the links plus the drive train's.
    pub fn add_energy(&self, links: f64) -> f64 {
        match self.energy {
            Some(e) => links + e,
            None => links,
        }
    }
}

/// Integrator statistics, cumulative since construction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SolverStats {
    pub steps: u64,
    pub rhs_evals: u64,
    pub jac_evals: u64,
    pub error_test_failures: u64,
    pub nonlinear_failures: u64,
}

impl SolverStats {
    /// Adds the work of one step to these running totals.
    pub fn accumulate(&mut self, step: &SolverStats) {
        self.steps += step.steps;
        self.rhs_evals += step.rhs_evals;
        self.jac_evals += step.jac_evals;
        self.error_test_failures += step.error_test_failures;
        self.nonlinear_failures += step.nonlinear_failures;
    }
}

impl From<Counters> for SolverStats {
    fn from(c: Counters) -> Self {
        SolverStats {
            steps: c.steps,
            rhs_evals: c.rhs_evals,
            jac_evals: c.jac_evals,
            error_test_failures: c.error_test_failures,
            nonlinear_failures: c.nonlinear_failures,
        }
    }
}

/// The largest number of unknowns of a plant: the GGL DAE with gear play (12 + 4).
pub const MAX_UNKNOWNS: usize = 16;

/// A solver's complete state: time, y and ẏ (unused tail entries are zero).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantSnapshot {
    pub formulation: Formulation,
    pub t: f64,
    pub len: usize,
    pub y: [f64; MAX_UNKNOWNS],
    pub yp: [f64; MAX_UNKNOWNS],
}

/// Loop-closure residual |φ(q')| (2.6) a restored DAE state may have, relative to a1 + a2 + a3 + a4.
pub const LOOP_CLOSURE_TOLERANCE: f64 = 1e-3;

impl PlantSnapshot {
    /// Refuses a snapshot that `cfg`'s plant cannot restore: another formulation or number of
    /// unknowns ([`PlantConfig::unknowns`]), a non-finite value, or (DAE) a state off the loop
    /// closure (2.6) by more than [`LOOP_CLOSURE_TOLERANCE`].
    pub fn validate(&self, cfg: &PlantConfig) -> Result<(), PlantError> {
        let bad = |what: String| Err(PlantError::BadInput { what });
        let n = cfg.unknowns();
        if self.formulation != cfg.formulation || self.len != n {
            return bad(format!(
                "the plant snapshot is of formulation {:?} with {} unknowns, the parameter formulation says {:?} with {n}",
                self.formulation, self.len, cfg.formulation
            ));
        }
        if !(self.t.is_finite() && self.y.iter().chain(&self.yp).all(|x| x.is_finite())) {
            return bad("the plant snapshot holds non-finite values".into());
        }
        if cfg.formulation != Formulation::ReducedOde {
            let y = &self.y;
            let phi = cfg.params.geometry().phi(&Vec4::new(y[0], y[1], y[2], y[3])).norm();
            let tol = LOOP_CLOSURE_TOLERANCE * cfg.params.a.iter().sum::<f64>();
            if phi.is_nan() || phi > tol {
                return bad(format!(
                    "the plant snapshot violates the loop closure (2.6): |phi(q')| = {phi:e} m > {tol:e} m at q' = ({}, {}, {}, {}) rad",
                    y[0], y[1], y[2], y[3]
                ));
            }
        }
        Ok(())
    }
}

/// Plant failures.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantError {
    Param(ParamError),
    Kinematics(KinematicsError),
    /// A SUNDIALS function returned a negative flag; `flag_name` is e.g. "IDA_CONV_FAIL".
    Solver {
        function: &'static str,
        flag: i32,
        flag_name: &'static str,
        t: f64,
    },
    /// The reduced ODE reached the singular set, where ρ (2.14) does not exist.
    Singular {
        t: f64,
        q: [f64; 4],
        measure: f64,
        threshold: f64,
    },
    /// A non-finite input, a non-positive step, or a tolerance out of range.
    BadInput {
        what: String,
    },
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::Param(e) => write!(f, "{e}"),
            PlantError::Kinematics(e) => write!(f, "{e}"),
            &PlantError::Solver { function, flag, flag_name, t } => {
                write!(f, "{}", SolverError { function, flag, flag_name, t })
            }
            PlantError::Singular { t, q, measure, threshold } => write!(
                f,
                "reduced ODE stopped at t = {t:.6} s: singular configuration q' = ({:.3}°, {:.3}°, {:.3}°, {:.3}°), |sin(q1+q3-q2-q4)| = {:.3e} < {threshold:.1e}; use the DAE formulation to pass through singularities",
                q[0].to_degrees(), q[1].to_degrees(), q[2].to_degrees(), q[3].to_degrees(), measure.abs()
            ),
            PlantError::BadInput { what } => write!(f, "{what}"),
        }
    }
}
impl std::error::Error for PlantError {}
crate::error_from!(PlantError: Param(ParamError), Kinematics(KinematicsError));
impl From<SolverError> for PlantError {
    fn from(e: SolverError) -> Self {
        let SolverError { function, flag, flag_name, t } = e;
        PlantError::Solver { function, flag, flag_name, t }
    }
}

/// The common interface of the DAE and ODE plants.
pub trait Plant: Send {
    fn config(&self) -> &PlantConfig;
    /// Current outputs.
    fn output(&self) -> PlantOutput;
    /// Advances from t to t + h with the joint torques u = (u1, u2) (N·m) held constant.
    fn step(&mut self, u: Vec2, h: f64) -> Result<(), PlantError>;
    /// Restarts at time `t` from the independent coordinates (q1, q2) and rates (q̇1, q̇2);
    /// q3, q4 = σ(q) and q̇3, q̇4 = ρ q̇ (consistent initial values).
    fn reset(&mut self, t: f64, q: Vec2, qdot: Vec2) -> Result<(), PlantError>;
    fn snapshot(&self) -> PlantSnapshot;
    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), PlantError>;
    fn stats(&self) -> SolverStats;
}

// ---------------------------------------------------------------------------------------------
// The plants and the plant constructor.
// ---------------------------------------------------------------------------------------------

pub mod block_lu;
pub mod dae;
pub mod motor;
pub mod ode;
pub mod rk4;

pub use block_lu::{BlockLu, GearBlockLu, GglBlockLu, GglGearLu, Index1BlockLu, Index1GearLu};
pub use dae::{DaeEquations, DaeForm, DaePlant, GglPlant, Index1Plant};
pub use ode::{OdeEquations, OdeOutput, OdePlant, ReducedSensitivity};
pub use rk4::Rk4ReducedPlant;

/// Checks the parameters (RobotParams::validate, DriveTrain::validate), the tolerances and the
/// singularity threshold.
pub fn validate_config(cfg: &PlantConfig) -> Result<(), PlantError> {
    cfg.params.validate()?;
    cfg.drive.validate()?;
    if !(cfg.rtol.is_finite() && cfg.rtol > 0.0 && cfg.rtol < 1.0) {
        return Err(PlantError::BadInput {
            what: format!("relative tolerance rtol = {} must lie in (0, 1)", cfg.rtol),
        });
    }
    if cfg.rtol < 1e-15 {
        return Err(PlantError::BadInput {
            what: format!("relative tolerance rtol = {} is below 1e-15 (machine precision)", cfg.rtol),
        });
    }
    if !(cfg.atol.is_finite() && cfg.atol > 0.0) {
        return Err(PlantError::BadInput {
            what: format!("absolute tolerance atol = {} must be positive and finite", cfg.atol),
        });
    }
    if !(cfg.singularity_threshold.is_finite() && (0.0..1.0).contains(&cfg.singularity_threshold)) {
        return Err(PlantError::BadInput {
            what: format!("singularity threshold = {} must lie in [0, 1)", cfg.singularity_threshold),
        });
    }
    Ok(())
}

/// Checks that initial joint angles and rates are finite.
pub fn validate_initial(q: Vec2, qdot: Vec2) -> Result<(), PlantError> {
    if !(q.iter().chain(qdot.iter()).all(|x| x.is_finite())) {
        return Err(PlantError::BadInput {
            what: format!("initial state q = ({}, {}), q̇ = ({}, {}) is not finite", q[0], q[1], qdot[0], qdot[1]),
        });
    }
    Ok(())
}

/// A plant of formulation `cfg.formulation` at t = 0 in state (q, q̇) of the actuated joints;
/// q3, q4 = σ(q) (assembly mode of Configuration 1) and q̇3, q̇4 = ρ q̇.
pub fn new_plant(cfg: PlantConfig, q0: Vec2, qdot0: Vec2) -> Result<Box<dyn Plant>, PlantError> {
    Ok(match cfg.formulation {
        Formulation::Ggl | Formulation::Index1 => Box::new(DaePlant::new(cfg, q0, qdot0)?),
        Formulation::ReducedOde => Box::new(OdePlant::new(cfg, q0, qdot0)?),
    })
}

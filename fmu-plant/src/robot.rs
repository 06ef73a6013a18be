//! The `ParallelRobot` FMU: the five-bar plant of `fivebar_core::solvers` (GGL index-2 DAE or
//! index-1 DAE by IDA, or the reduced ODE by ARKODE (explicit Runge-Kutta)) under zero-order-hold
//! joint torques. A co-simulation instance steps the plant on its own integrator ([`RobotCs`]); a
//! Model Exchange one hands the importer the reduced ODE ([`ContinuousRobot`], in `me.rs` and
//! `continuous.rs`).

mod continuous;
mod me;
mod variables;

use fivebar_core::plant::{new_plant, Plant, PlantError, PlantSnapshot};
use fivebar_fmi::{Experiment, Model, ModelError, ModelSpec, Values};

pub use me::ContinuousRobot;
pub use variables::{config_from, spec, RobotKey, RobotReport, RobotStart, Torques, STATES};
use variables::{torques, write_report};

/// The plant of a co-simulation instance: any formulation, on its own integrator.
pub struct RobotCs(Box<dyn Plant>);

/// The configuration of `values`, refused at a start on the singular set.
fn start(values: &Values) -> Result<RobotStart, ModelError> {
    let s = config_from(values)?;
    s.plant.check_start(s.q0).map_err(|e| ModelError::error(e.to_string()))?;
    Ok(s)
}

/// Why the plant cannot start at the start values of `s`.
fn init_failed(s: &RobotStart, e: &dyn std::fmt::Display) -> ModelError {
    let (q, qd) = (s.q0, s.qd0);
    ModelError::error(format!(
        "cannot initialize at q1 = {}, q2 = {} rad, dq1 = {}, dq2 = {} rad/s: {e}",
        q[0], q[1], qd[0], qd[1]
    ))
}

fn plant_error(e: PlantError) -> ModelError {
    match e {
        PlantError::Singular { .. } | PlantError::Solver { .. } => ModelError::discard(e.to_string()),
        _ => ModelError::error(e.to_string()),
    }
}

/// No output depends directly on the inputs: `calculate` is the default (nothing to do).
impl Model for RobotCs {
    type Snapshot = PlantSnapshot;

    fn spec() -> &'static ModelSpec {
        spec()
    }

    fn initialize(values: &mut Values, _exp: &Experiment) -> Result<Self, ModelError> {
        let s = start(values)?;
        let plant = new_plant(s.plant, s.q0, s.qd0).map_err(|e| init_failed(&s, &e))?;
        write_report(plant.output(), s.plant.singularity_threshold, values);
        Ok(RobotCs(plant))
    }

    fn do_step(&mut self, values: &mut Values, _t: f64, h: f64) -> Result<(), ModelError> {
        self.0.step(torques(values), h).map_err(plant_error)?;
        write_report(self.0.output(), self.0.config().singularity_threshold, values);
        Ok(())
    }

    /// A step that meets the singular set (reduced ODE) or that the integrator cannot complete is
    /// discarded (`plant_error`); `values` are written only after a successful step.
    fn may_discard(&self) -> bool {
        true
    }

    fn snapshot(&self) -> PlantSnapshot {
        self.0.snapshot()
    }

    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), ModelError> {
        self.0.restore(s).map_err(|e| ModelError::error(e.to_string()))
    }

    fn validate(init: &Values, s: &PlantSnapshot) -> Result<(), ModelError> {
        s.validate(&config_from(init)?.plant).map_err(|e| ModelError::error(e.to_string()))
    }
}

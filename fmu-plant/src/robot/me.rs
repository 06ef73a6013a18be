//! The `ParallelRobot` of a Model Exchange instance: the reduced ODE (2.8)-(2.10) in
//! x = (q1, q2, q̇1, q̇2) ([`OdeEquations::derivative`]) integrated by the importer's solver, the
//! event indicator |sin(q1+q3-q2-q4)| - singularity_threshold, and the analytic Jacobian (the
//! solver's view, [`fivebar_fmi::ContinuousModel`], is `continuous.rs`).
//!
//! Only the reduced ODE has an explicit state-space form ẋ = f(x, u); the DAE formulations 1
//! and 2 (index-2 GGL and index-1, with the Lagrange multipliers as algebraic unknowns) have
//! none. `formulation` chooses the co-simulation integrator, so a Model Exchange instance
//! integrates the reduced ODE whatever it says (its default 1 included) and logs which at
//! initialization (status OK, category logEvents).

use fivebar_core::plant::{validate_config, Formulation, OdeEquations, PlantError, PlantSnapshot, MAX_UNKNOWNS};
use fivebar_fmi::{Experiment, MeModel, ModelError, Values};

use super::{config_from, init_failed, start, torques, write_report, RobotCs};

/// The reduced ODE (its `threshold` the singularity threshold) with the importer's state.
pub struct ContinuousRobot {
    pub(super) eq: OdeEquations,
    pub(super) x: [f64; 4],
    /// Time and ẋ of the last evaluation (the FMU state's t and ẏ).
    pub(super) t: f64,
    pub(super) xdot: [f64; 4],
    /// The `formulation` parameter (the co-simulation integrator), for the initialization message.
    formulation: Formulation,
}

/// The configuration's `formulation` as its code and name in the description.
fn formulation_text(f: Formulation) -> &'static str {
    match f {
        Formulation::Ggl => "1 (GGL stabilised index-2 DAE)",
        Formulation::Index1 => "2 (index-1 DAE)",
        Formulation::ReducedOde => "3 (reduced ODE)",
    }
}

impl MeModel for ContinuousRobot {
    type Cs = RobotCs;

    /// The reduced ODE at the start values with the torques of the inputs, for every
    /// `formulation` (the co-simulation integrator's choice); refuses gear play (joint friction
    /// (DT.1) enters the reduced ODE and its Jacobians).
    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let mut s = start(values)?;
        let formulation = s.plant.formulation;
        s.plant.formulation = Formulation::ReducedOde;
        let cfg = s.plant;
        validate_config(&cfg).map_err(|e| init_failed(&s, &e))?;
        if let Some(g) = cfg.drive.active_gear() {
            return Err(ModelError::error(format!(
                "backlash1 = {}, backlash2 = {} rad: gear play is co-simulation only: it adds the motor-side angles and rates (DT.6) as states, which the four Model Exchange states (q1, q2, dq1, dq2) do not have; set backlash1 = backlash2 = 0 (joint friction is supported), or instantiate as co-simulation",
                g.backlash[0], g.backlash[1]
            )));
        }
        let mut eq =
            OdeEquations::new(&cfg.params, cfg.singularity_threshold, cfg.rtol, cfg.atol).with_drive(&cfg.drive);
        eq.u = torques(values);
        let x = [s.q0[0], s.q0[1], s.qd0[0], s.qd0[1]];
        let xdot = eq.derivative(&x).map_err(|e| init_failed(&s, &PlantError::from(e)))?;
        let mut robot = ContinuousRobot { eq, x, t: exp.start_time, xdot, formulation };
        robot.calculate(values, exp.start_time)?;
        Ok(robot)
    }

    fn calculate(&mut self, values: &mut Values, t: f64) -> Result<(), ModelError> {
        let xdot = self.evaluate(values, t)?;
        write_report(self.eq.output_at(t, &self.x, &xdot), self.eq.threshold, values);
        Ok(())
    }

    fn init_info(&self) -> Option<String> {
        Some(format!(
            "Model Exchange integrates the reduced ODE (2.8)-(2.10) in x = (q1, q2, dq1, dq2) with the importer's solver; formulation = {} chooses the co-simulation integrator and is not used by Model Exchange",
            formulation_text(self.formulation)
        ))
    }

    /// A snapshot of this instance is of the reduced ODE whatever `formulation` says: the
    /// co-simulation check with formulation 3.
    fn validate(init: &Values, s: &PlantSnapshot) -> Result<(), ModelError> {
        let mut cfg = config_from(init)?.plant;
        cfg.formulation = Formulation::ReducedOde;
        s.validate(&cfg).map_err(|e| ModelError::error(e.to_string()))
    }

    fn snapshot(&self) -> PlantSnapshot {
        let (mut y, mut yp) = ([0.0; MAX_UNKNOWNS], [0.0; MAX_UNKNOWNS]);
        y[..4].copy_from_slice(&self.x);
        yp[..4].copy_from_slice(&self.xdot);
        PlantSnapshot { formulation: Formulation::ReducedOde, t: self.t, len: 4, y, yp }
    }

    /// A snapshot [`MeModel::validate`] accepted is of the reduced ODE without gear play: 4 finite
    /// unknowns.
    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), ModelError> {
        self.x.copy_from_slice(&s.y[..4]);
        self.xdot.copy_from_slice(&s.yp[..4]);
        self.t = s.t;
        Ok(())
    }
}

//! The `ParallelRobot` of a Model Exchange instance: the reduced ODE (2.8)-(2.10) in
//! x = (q1, q2, q̇1, q̇2) ([`OdeEquations::derivative`]) integrated by the importer's solver, the
//! event indicator |sin(q1+q3-q2-q4)| - singularity_threshold, and the analytic Jacobian.
//!
//! Only the reduced ODE has an explicit state-space form ẋ = f(x, u); the DAE formulations 1
//! and 2 (index-2 GGL and index-1, with the Lagrange multipliers as algebraic unknowns) are
//! co-simulation only and refused here with the reason.

use fivebar_core::physics::Vec2;
use fivebar_core::plant::ode::ReducedSensitivity;
use fivebar_core::plant::{validate_config, Formulation, OdeEquations, PlantError, PlantSnapshot, MAX_UNKNOWNS};
use fivebar_fmi2::{ContinuousModel, Directional, EventUpdate, Experiment, Known, MeModel, ModelError, Values};

use super::{init_failed, spec, start, torques, write_report, RobotCs};

/// |sin(q1+q3-q2-q4)| - threshold at or below which an event ends the simulation: the importer's
/// root finder stops within its time tolerance of the zero, which moves the measure by far less.
const EVENT_SLACK: f64 = 1e-8;

/// The reduced ODE with the importer's state.
pub struct ContinuousRobot {
    eq: OdeEquations,
    threshold: f64,
    x: [f64; 4],
    /// Time and ẋ of the last evaluation (the FMU state's t and ẏ).
    t: f64,
    xdot: [f64; 4],
}

impl ContinuousRobot {
    fn evaluate(&mut self, values: &Values, t: f64) -> Result<[f64; 4], ModelError> {
        self.eq.u = torques(values);
        let d = self.eq.derivative(&self.x).map_err(|e| {
            ModelError::error(format!(
                "the reduced ODE cannot be evaluated at t = {t}, x = (q1, q2, dq1, dq2) = ({}, {}, {}, {}): {e}",
                self.x[0], self.x[1], self.x[2], self.x[3]
            ))
        })?;
        self.t = t;
        self.xdot = d;
        Ok(d)
    }

    /// |sin(q1+q3-q2-q4)| at x, or the reason it does not exist.
    fn measure(&self) -> Result<f64, ModelError> {
        let q = Vec2::new(self.x[0], self.x[1]);
        let qp = self
            .eq
            .geom
            .sigma(&q)
            .map_err(|e| ModelError::error(format!("at q1 = {}, q2 = {} rad: {e}", q[0], q[1])))?;
        Ok(self.eq.geom.singularity(&qp).abs())
    }
}

impl MeModel for ContinuousRobot {
    type Cs = RobotCs;

    /// The reduced ODE at the start values with the torques of the inputs; refuses the DAE
    /// formulations and gear play (joint friction (DT.1) enters the reduced ODE and its Jacobians).
    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let s = start(values)?;
        let cfg = s.plant;
        if cfg.formulation != Formulation::ReducedOde {
            let f =
                if cfg.formulation == Formulation::Ggl { "1 (GGL stabilised index-2 DAE)" } else { "2 (index-1 DAE)" };
            return Err(ModelError::error(format!(
                "formulation = {f} is co-simulation only: Model Exchange hands the importer's solver the explicit ODE x' = f(x, u) of the reduced model (2.8)-(2.10) in x = (q1, q2, dq1, dq2), which the DAE formulations (with the Lagrange multipliers as algebraic unknowns) do not have; set formulation = 3, or instantiate as co-simulation to use the DAE (which also passes through the singular set)"
            )));
        }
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
        let mut robot = ContinuousRobot { eq, threshold: cfg.singularity_threshold, x, t: exp.start_time, xdot };
        robot.calculate(values, exp.start_time)?;
        Ok(robot)
    }

    fn calculate(&mut self, values: &mut Values, t: f64) -> Result<(), ModelError> {
        let xdot = self.evaluate(values, t)?;
        write_report(self.eq.output_at(t, &self.x, &xdot), self.threshold, values);
        Ok(())
    }

    fn snapshot(&self) -> PlantSnapshot {
        let (mut y, mut yp) = ([0.0; MAX_UNKNOWNS], [0.0; MAX_UNKNOWNS]);
        y[..4].copy_from_slice(&self.x);
        yp[..4].copy_from_slice(&self.xdot);
        PlantSnapshot { formulation: Formulation::ReducedOde, t: self.t, len: 4, y, yp }
    }

    /// A snapshot [`RobotCs`]'s validation accepted for the configuration of this Model Exchange
    /// instance is of the reduced ODE without gear play: 4 finite unknowns.
    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), ModelError> {
        self.x.copy_from_slice(&s.y[..4]);
        self.xdot.copy_from_slice(&s.yp[..4]);
        self.t = s.t;
        Ok(())
    }
}

/// The states' nominals are the default 1 rad and 1 rad/s: the joint angles and rates are of order one.
impl ContinuousModel for ContinuousRobot {
    fn states(&mut self) -> &mut [f64] {
        &mut self.x
    }

    fn derivatives(&mut self, values: &Values, t: f64, dx: &mut [f64]) -> Result<(), ModelError> {
        dx.copy_from_slice(&self.evaluate(values, t)?);
        Ok(())
    }

    fn event_indicators(&mut self, _values: &Values, _t: f64, z: &mut [f64]) -> Result<(), ModelError> {
        z[0] = self.measure()? - self.threshold;
        Ok(())
    }

    fn event_update(&mut self, _values: &Values, t: f64) -> EventUpdate {
        let (measure, why) = match self.measure() {
            Ok(m) if m - self.threshold > EVENT_SLACK => return EventUpdate::default(),
            Ok(m) => (m, String::new()),
            Err(e) => (f64::NAN, format!(" ({})", e.message)),
        };
        let q = self.eq.geom.sigma(&Vec2::new(self.x[0], self.x[1])).unwrap_or_default();
        EventUpdate {
            terminate: Some(format!(
                "the reduced ODE reached the singular set of the five-bar at t = {t} s: q' = ({:.3}°, {:.3}°, {:.3}°, {:.3}°), |sin(q1+q3-q2-q4)| = {measure:.3e} <= singularity_threshold = {:.1e}{why}; rho (2.14) does not exist there, so the reduced ODE of Model Exchange cannot go on. Only the DAE formulations (formulation = 1 or 2, co-simulation) can pass through the singular set",
                q[0].to_degrees(),
                q[1].to_degrees(),
                q[2].to_degrees(),
                q[3].to_degrees(),
                self.threshold
            )),
        }
    }

    /// From the analytic Jacobian of the reduced ODE ([`OdeEquations::sensitivity`]): the state
    /// derivatives by the states and the torques, the outputs by the states (they do not depend
    /// on the torques; the states' own rows are the layer's). The outputs that are identically
    /// zero or time alone on the reduced model
    /// (lambda, mu, the constraint residuals, plant_time) have zero derivatives; der(dq3),
    /// der(dq4) (which would need the derivatives of ρ̇) and the motor-side outputs have none.
    fn directional_derivative(&mut self, values: &Values, t: f64, d: Directional) -> Result<(), ModelError> {
        self.eq.u = torques(values);
        let sens = self.eq.sensitivity(&self.x).map_err(|e| {
            ModelError::error(format!(
                "the Jacobian of the reduced ODE does not exist at t = {t}, x = {:?}: {e}",
                self.x
            ))
        })?;
        let margin_sign = sens.outputs[7].signum();
        fivebar_fmi2::contract(spec(), d, |un, kn| {
            let by_state = |row: &[f64; 4]| if let Known::State(c) = kn { row[c] } else { 0.0 };
            let xdot = |r: usize| match kn {
                Known::State(c) => sens.dxdot_dx[r][c],
                Known::Input(_, j) => sens.dxdot_du[r][j],
            };
            match un {
                ("der(q{i})", r @ 0..2) => Some(xdot(r)),
                ("der(dq{i})", r @ 0..2) => Some(xdot(2 + r)),
                // der(q3), der(q4) are the outputs dq3, dq4 (2 and 3 of ReducedSensitivity::OUTPUTS).
                ("der(q{i})", r) => Some(by_state(&sens.doutputs_dx[r])),
                ("singularity_margin", _) => Some(margin_sign * by_state(&sens.doutputs_dx[7])),
                ("lambda1" | "lambda2" | "mu{i}" | "phi_norm" | "phi_dot_norm" | "plant_time", _) => Some(0.0),
                (name, _) => ReducedSensitivity::output_index(name).map(|k| by_state(&sens.doutputs_dx[k])),
            }
        })
    }
}

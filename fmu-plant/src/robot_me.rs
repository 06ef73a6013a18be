//! The `ParallelRobot` of a Model Exchange instance: the reduced ODE (2.8)-(2.10) in
//! x = (q1, q2, q̇1, q̇2) ([`OdeEquations::derivative`]) integrated by the importer's solver, the
//! event indicator |sin(q1+q3-q2-q4)| - singularity_threshold, and the analytic Jacobian.
//!
//! Only the reduced ODE has an explicit state-space form ẋ = f(x, u); the DAE formulations 1
//! and 2 (index-2 GGL and index-1, with the Lagrange multipliers as algebraic unknowns) are
//! co-simulation only and refused here with the reason.

use fivebar_core::physics::Vec2;
use fivebar_core::plant::ode::ReducedSensitivity;
use fivebar_core::plant::{
    validate_config, Formulation, OdeEquations, PlantConfig, PlantError, PlantSnapshot, MAX_UNKNOWNS,
};
use fivebar_fmi2::{ContinuousModel, Directional, EventUpdate, ModelError, Values};

use crate::robot::{torques, write_report, STATES};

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

/// Why a Model Exchange plant cannot be built: a configuration Model Exchange does not support
/// (the message says what to do) or a plant error (bad parameters, a start the loop cannot close).
pub enum InitError {
    Refused(ModelError),
    Plant(PlantError),
}

impl From<PlantError> for InitError {
    fn from(e: PlantError) -> Self {
        InitError::Plant(e)
    }
}

fn formulation_name(f: Formulation) -> &'static str {
    match f {
        Formulation::Ggl => "1 (GGL stabilised index-2 DAE)",
        Formulation::Index1 => "2 (index-1 DAE)",
        Formulation::ReducedOde => "3 (reduced ODE)",
    }
}

impl ContinuousRobot {
    /// The reduced ODE at (q0, q̇0) with the torques `u`; refuses the DAE formulations.
    pub fn new(cfg: PlantConfig, q0: Vec2, qd0: Vec2, u: Vec2, t0: f64) -> Result<Self, InitError> {
        if cfg.formulation != Formulation::ReducedOde {
            return Err(InitError::Refused(ModelError::error(format!(
                "formulation = {} is co-simulation only: Model Exchange hands the importer's solver the explicit ODE x' = f(x, u) of the reduced model (2.8)-(2.10) in x = (q1, q2, dq1, dq2), which the DAE formulations (with the Lagrange multipliers as algebraic unknowns) do not have; set formulation = 3, or instantiate as co-simulation to use the DAE (which also passes through the singular set)",
                formulation_name(cfg.formulation)
            ))));
        }
        validate_config(&cfg)?;
        if let Some(g) = cfg.drive.active_gear() {
            return Err(InitError::Refused(ModelError::error(format!(
                "backlash1 = {}, backlash2 = {} rad: gear play is co-simulation only: it adds the motor-side angles and rates (DT.6) as states, which the four Model Exchange states (q1, q2, dq1, dq2) do not have; set backlash1 = backlash2 = 0 (joint friction is supported), or instantiate as co-simulation",
                g.backlash[0], g.backlash[1]
            ))));
        }
        // Joint friction (DT.1) enters the reduced ODE and its Jacobians; gear play is refused above.
        let mut eq =
            OdeEquations::new(&cfg.params, cfg.singularity_threshold, cfg.rtol, cfg.atol).with_drive(&cfg.drive);
        eq.u = u;
        let x = [q0[0], q0[1], qd0[0], qd0[1]];
        let xdot = eq.derivative(&x).map_err(PlantError::from)?;
        Ok(ContinuousRobot { eq, threshold: cfg.singularity_threshold, x, t: t0, xdot })
    }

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

    /// The outputs and locals at (t, x) with the inputs in `values`.
    pub fn write_outputs(&mut self, values: &mut Values, t: f64) -> Result<(), ModelError> {
        let xdot = self.evaluate(values, t)?;
        write_report(self.eq.output_at(t, &self.x, &xdot), self.threshold, values);
        Ok(())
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

    pub fn snapshot(&self) -> PlantSnapshot {
        let mut s = PlantSnapshot {
            formulation: Formulation::ReducedOde,
            t: self.t,
            len: 4,
            y: [0.0; MAX_UNKNOWNS],
            yp: [0.0; MAX_UNKNOWNS],
        };
        s.y[..4].copy_from_slice(&self.x);
        s.yp[..4].copy_from_slice(&self.xdot);
        s
    }

    /// Restores x, t and ẋ of a snapshot the FMU layer has validated (formulation 3, finite).
    pub fn restore(&mut self, s: &PlantSnapshot) -> Result<(), ModelError> {
        if s.formulation != Formulation::ReducedOde || s.len != 4 {
            return Err(ModelError::error(format!(
                "the snapshot of formulation {:?} with {} unknowns is not a Model Exchange state (reduced ODE, 4 states)",
                s.formulation, s.len
            )));
        }
        self.x.copy_from_slice(&s.y[..4]);
        self.xdot.copy_from_slice(&s.yp[..4]);
        self.t = s.t;
        Ok(())
    }
}

impl ContinuousModel for ContinuousRobot {
    fn continuous_states(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x);
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), ModelError> {
        self.x.copy_from_slice(x);
        Ok(())
    }

    /// 1 rad and 1 rad/s: the joint angles and rates are of order one.
    fn nominals(&self, nominals: &mut [f64]) {
        nominals.fill(1.0);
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
    /// on the torques). The outputs that are identically zero or time alone on the reduced model
    /// (lambda, mu, the constraint residuals, plant_time) have zero derivatives; der(dq3),
    /// der(dq4) (which would need the derivatives of ρ̇) have none.
    fn directional_derivative(&mut self, values: &Values, t: f64, d: Directional) -> Result<(), ModelError> {
        self.eq.u = torques(values);
        let sens = self.eq.sensitivity(&self.x).map_err(|e| {
            ModelError::error(format!(
                "the Jacobian of the reduced ODE does not exist at t = {t}, x = {:?}: {e}",
                self.x
            ))
        })?;
        let margin_sign = sens.outputs[7].signum();
        fivebar_fmi2::contract(crate::robot::spec(), d, |un, kn| {
            // Column: a state (0..4) or a torque.
            let state = STATES.iter().position(|s| *s == kn);
            let input = ["tau1", "tau2"].iter().position(|s| *s == kn);
            if state.is_none() && input.is_none() {
                return None;
            }
            let by_state = |row: &[f64; 4]| state.map_or(0.0, |c| row[c]);
            let unknown = match un {
                "der(q3)" => "dq3",
                "der(q4)" => "dq4",
                u => u,
            };
            if let Some(r) = ["der(q1)", "der(q2)", "der(dq1)", "der(dq2)"].iter().position(|d| *d == unknown) {
                return Some(match input {
                    Some(j) => sens.dxdot_du[r][j],
                    None => by_state(&sens.dxdot_dx[r]),
                });
            }
            if let Some(r) = STATES.iter().position(|s| *s == unknown) {
                return Some(if state == Some(r) { 1.0 } else { 0.0 });
            }
            if let Some(k) = ReducedSensitivity::output_index(unknown) {
                return Some(by_state(&sens.doutputs_dx[k]));
            }
            match unknown {
                "singularity_margin" => Some(margin_sign * by_state(&sens.doutputs_dx[7])),
                "lambda1" | "lambda2" | "mu1" | "mu2" | "phi_norm" | "phi_dot_norm" | "plant_time" => Some(0.0),
                _ => None,
            }
        })
    }
}

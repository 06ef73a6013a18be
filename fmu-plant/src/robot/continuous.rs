//! What the importer's solver reads and sets of the Model Exchange `ParallelRobot`
//! ([`ContinuousRobot`]): x, ẋ, the event indicator and its event, the analytic Jacobian.

use fivebar_core::physics::Vec2;
use fivebar_core::plant::ode::OdeOutput;
use fivebar_fmi::{ContinuousModel, Directional, EventUpdate, Known, ModelError, Values};

use super::{spec, torques, ContinuousRobot, RobotKey};

/// |sin(q1+q3-q2-q4)| - threshold at or below which an event ends the simulation: the importer's
/// root finder stops within its time tolerance of the zero, which moves the measure by far less.
const EVENT_SLACK: f64 = 1e-8;

impl ContinuousRobot {
    /// ẋ at t with the torques of the inputs in `values`, kept as the FMU state's ẏ.
    pub(super) fn evaluate(&mut self, values: &Values, t: f64) -> Result<[f64; 4], ModelError> {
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

    /// |sin(q1+q3-q2-q4)| at x; where the loop cannot close (the elbows farther apart than
    /// a3 + a4, or nearer than |a3 - a4|) its continuous extension through the boundary, minus the
    /// relative distance of the elbows beyond it. At the boundary links 3 and 4 are collinear, so
    /// |sin| is 0 there from inside, and the extension makes the event indicator continuous and
    /// negative beyond: an importer's solver whose step overshoots the singular set (as fmusim's
    /// CVODE at its default tolerance does in free fall) still finds the zero, inside.
    fn measure(&self) -> Result<f64, ModelError> {
        let (geom, q) = (&self.eq.geom, Vec2::new(self.x[0], self.x[1]));
        if !(q[0].is_finite() && q[1].is_finite()) {
            return Err(ModelError::error(format!("at q1 = {}, q2 = {} rad: the angles are not finite", q[0], q[1])));
        }
        if let Ok(qp) = geom.sigma(&q) {
            return Ok(geom.singularity(&qp).abs());
        }
        let [a1, a2, a3, a4] = geom.a;
        let e1 = Vec2::new(-0.5 * geom.c + a1 * q[0].cos(), a1 * q[0].sin());
        let e2 = Vec2::new(0.5 * geom.c + a2 * q[1].cos(), a2 * q[1].sin());
        let d = (e1 - e2).norm();
        let beyond = (d - (a3 + a4)).max((a3 - a4).abs() - d).max(0.0);
        Ok(-beyond / (a3 + a4))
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
        z[0] = self.measure()? - self.eq.threshold;
        Ok(())
    }

    fn event_update(&mut self, _values: &Values, t: f64) -> EventUpdate {
        let (measure, why) = match self.measure() {
            Ok(m) if m - self.eq.threshold > EVENT_SLACK => return EventUpdate::default(),
            Ok(m) if m < 0.0 => {
                (0.0, " (the state is beyond the boundary of the workspace: the loop cannot close)".to_string())
            }
            Ok(m) => (m, String::new()),
            Err(e) => (f64::NAN, format!(" ({})", e.message)),
        };
        let q = Vec2::new(self.x[0], self.x[1]);
        let config = match self.eq.geom.sigma(&q) {
            Ok(qp) => {
                let d = qp.map(f64::to_degrees);
                format!("q' = ({:.3}°, {:.3}°, {:.3}°, {:.3}°)", d[0], d[1], d[2], d[3])
            }
            Err(_) => format!("q1 = {:.3}°, q2 = {:.3}° (no q3, q4)", q[0].to_degrees(), q[1].to_degrees()),
        };
        EventUpdate {
            terminate: Some(format!(
                "the reduced ODE reached the singular set of the five-bar at t = {t} s: {config}, |sin(q1+q3-q2-q4)| = {measure:.3e} <= singularity_threshold = {:.1e}{why}; rho (2.14) does not exist there, so the reduced ODE of Model Exchange cannot go on. Only the DAE formulations (formulation = 1 or 2, co-simulation) can pass through the singular set",
                self.eq.threshold
            )),
        }
    }

    /// After an accepted step: only a state beyond the workspace boundary ends the run here (a
    /// fixed-step solver such as fmusim's or the compliance checker's Euler can step past the
    /// singular set before it sees the event, and there the outputs q3, q4, ... do not exist);
    /// the singular set itself is the event's (an adaptive solver locates it inside).
    fn step_update(&mut self, values: &Values, t: f64) -> EventUpdate {
        match self.measure() {
            Ok(m) if m >= 0.0 => EventUpdate::default(),
            _ => self.event_update(values, t),
        }
    }

    /// From the analytic Jacobian of the reduced ODE ([`OdeEquations::sensitivity`]): the state
    /// derivatives by the states and the torques, the outputs by the states (they do not depend
    /// on the torques; the states' own rows are the layer's). The outputs that are identically
    /// zero or time alone on the reduced model (lambda, mu, the constraint residuals, plant_time)
    /// have zero derivatives; der(dq3), der(dq4) (which would need the derivatives of ρ̇) and the
    /// motor-side outputs have none.
    fn directional_derivative(&mut self, values: &Values, t: f64, d: Directional) -> Result<(), ModelError> {
        self.eq.u = torques(values);
        let sens = self.eq.sensitivity(&self.x).map_err(|e| {
            ModelError::error(format!(
                "the Jacobian of the reduced ODE does not exist at t = {t}, x = {:?}: {e}",
                self.x
            ))
        })?;
        let margin_sign = sens.outputs[7].signum();
        fivebar_fmi::contract(spec(), d, |un, kn| {
            let by_state = |row: &[f64; 4]| if let Known::State(c) = kn { row[c] } else { 0.0 };
            let xdot = |r: usize| match kn {
                Known::State(c) => sens.dxdot_dx[r][c],
                Known::Input(_, j) => sens.dxdot_du[r][j],
            };
            use RobotKey::*;
            match un {
                (DerQ, r @ 0..2) => Some(xdot(r)),
                (DerDq, r @ 0..2) => Some(xdot(2 + r)),
                // der(q3), der(q4) are the outputs dq3, dq4 (OdeOutput::Dq3, Dq4 = 2, 3).
                (DerQ, r) => Some(by_state(&sens.doutputs_dx[r])),
                (SingularityMargin, _) => {
                    Some(margin_sign * by_state(&sens.doutputs_dx[OdeOutput::Singularity as usize]))
                }
                (Lambda1 | Lambda2 | Mu | PhiNorm | PhiDotNorm | PlantTime, _) => Some(0.0),
                (key, _) => ode_output(key).map(|o| by_state(&sens.doutputs_dx[o as usize])),
            }
        })
    }
}

/// The output of the reduced ODE's sensitivity ([`OdeOutput`]) that the variable family `key` is,
/// if it is one.
fn ode_output(key: RobotKey) -> Option<OdeOutput> {
    Some(match key {
        RobotKey::Q3 => OdeOutput::Q3,
        RobotKey::Q4 => OdeOutput::Q4,
        RobotKey::Dq3 => OdeOutput::Dq3,
        RobotKey::Dq4 => OdeOutput::Dq4,
        RobotKey::X => OdeOutput::X,
        RobotKey::Y => OdeOutput::Y,
        RobotKey::Energy => OdeOutput::Energy,
        RobotKey::Singularity => OdeOutput::Singularity,
        _ => return None,
    })
}

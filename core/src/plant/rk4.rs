//! A fixed-step RK4 plant of the reduced model (2.8)-(2.10), without SUNDIALS.

use super::{Formulation, Plant, PlantConfig, PlantError, PlantOutput, PlantSnapshot, SolverStats, MAX_UNKNOWNS};
use crate::physics::dynamics::{mechanical_energy, reduced, reduced_acceleration};
use crate::physics::{Geometry, RobotParams, Theta, Vec2, Vec4};

/// A fixed-step RK4 integrator of the reduced model (2.8)-(2.10) behind the [`Plant`] interface:
/// `substeps` RK4 steps per [`Plant::step`]. A dependency-free reference plant for the control
/// tests; the SUNDIALS plants ([`super::DaePlant`], [`super::OdePlant`]) are the production ones.
#[derive(Clone, Debug)]
pub struct Rk4ReducedPlant {
    config: PlantConfig,
    geom: Geometry,
    theta: Theta,
    t: f64,
    q: Vec2,
    qdot: Vec2,
    /// The torque of the last step (zero after a reset).
    u: Vec2,
    pub substeps: usize,
    steps: u64,
}

impl Rk4ReducedPlant {
    pub fn new(params: RobotParams, q: Vec2, qdot: Vec2, substeps: usize) -> Result<Self, PlantError> {
        params.validate()?;
        let config = PlantConfig { params, formulation: Formulation::ReducedOde, ..Default::default() };
        let geom = params.geometry();
        geom.sigma(&q)?;
        Ok(Rk4ReducedPlant {
            config,
            geom,
            theta: params.theta(),
            t: 0.0,
            q,
            qdot,
            u: Vec2::zeros(),
            substeps: substeps.max(1),
            steps: 0,
        })
    }

    fn deriv(&self, q: &Vec2, qdot: &Vec2, u: &Vec2) -> Result<(Vec2, Vec2), PlantError> {
        let qp = self.geom.sigma(q)?;
        let s = self.geom.singularity(&qp);
        if s.abs() < self.config.singularity_threshold {
            return Err(PlantError::Singular {
                t: self.t,
                q: [qp[0], qp[1], qp[2], qp[3]],
                measure: s,
                threshold: self.config.singularity_threshold,
            });
        }
        let red = reduced(&self.geom, &self.theta, &qp, qdot);
        Ok((*qdot, reduced_acceleration(&red, qdot, u)))
    }
}

impl Plant for Rk4ReducedPlant {
    fn config(&self) -> &PlantConfig {
        &self.config
    }
    fn output(&self) -> PlantOutput {
        let qp = self.geom.sigma(&self.q).unwrap_or(Vec4::new(self.q[0], self.q[1], f64::NAN, f64::NAN));
        let qpd = self.geom.rho(&qp) * self.qdot;
        // q̈' = ρ q̈ + ρ̇ q̇ (2.14), (2.16), with q̈ (2.8) at the current state and the last torque.
        let (rho, rho_dot) = self.geom.rho_and_rho_dot(&qp, &qpd);
        let qdd = reduced_acceleration(&reduced(&self.geom, &self.theta, &qp, &self.qdot), &self.qdot, &self.u);
        PlantOutput {
            t: self.t,
            q: qp,
            qd: qpd,
            ee: self.geom.end_effector(&qp),
            phi_norm: self.geom.phi(&qp).norm(),
            phi_dot_norm: (self.geom.phi_q(&qp) * qpd).norm(),
            energy: mechanical_energy(&self.theta, &qp, &qpd),
            singularity: self.geom.singularity(&qp),
            lambda: Vec2::zeros(),
            mu: Vec2::zeros(),
            qdd: rho * qdd + rho_dot * self.qdot,
            der_q: qpd,
            motor_q: self.q,
            motor_qd: self.qdot,
        }
    }
    fn step(&mut self, u: Vec2, h: f64) -> Result<(), PlantError> {
        if !(h > 0.0 && h.is_finite() && u.iter().all(|v| v.is_finite())) {
            return Err(PlantError::BadInput { what: format!("step h = {h}, u = ({}, {})", u[0], u[1]) });
        }
        let dt = h / self.substeps as f64;
        for _ in 0..self.substeps {
            let (q, w) = (self.q, self.qdot);
            let (a1, b1) = self.deriv(&q, &w, &u)?;
            let (a2, b2) = self.deriv(&(q + a1 * (0.5 * dt)), &(w + b1 * (0.5 * dt)), &u)?;
            let (a3, b3) = self.deriv(&(q + a2 * (0.5 * dt)), &(w + b2 * (0.5 * dt)), &u)?;
            let (a4, b4) = self.deriv(&(q + a3 * dt), &(w + b3 * dt), &u)?;
            self.q += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (dt / 6.0);
            self.qdot += (b1 + b2 * 2.0 + b3 * 2.0 + b4) * (dt / 6.0);
            self.steps += 1;
        }
        self.t += h;
        self.u = u;
        Ok(())
    }
    fn reset(&mut self, t: f64, q: Vec2, qdot: Vec2) -> Result<(), PlantError> {
        self.geom.sigma(&q)?;
        self.t = t;
        self.q = q;
        self.qdot = qdot;
        self.u = Vec2::zeros();
        Ok(())
    }
    fn snapshot(&self) -> PlantSnapshot {
        let mut y = [0.0; MAX_UNKNOWNS];
        y[0] = self.q[0];
        y[1] = self.q[1];
        y[2] = self.qdot[0];
        y[3] = self.qdot[1];
        PlantSnapshot { formulation: Formulation::ReducedOde, t: self.t, len: 4, y, yp: [0.0; MAX_UNKNOWNS] }
    }
    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), PlantError> {
        self.reset(s.t, Vec2::new(s.y[0], s.y[1]), Vec2::new(s.y[2], s.y[3]))
    }
    fn stats(&self) -> SolverStats {
        SolverStats { steps: self.steps, rhs_evals: 4 * self.steps, ..Default::default() }
    }
}

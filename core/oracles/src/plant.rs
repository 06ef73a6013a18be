//! The reference residual of the DAE and the reference derivative of the reduced ODE.

use fivebar_core::physics::dynamics::{c_prime, d_prime, g_prime, reduced, reduced_acceleration};
use fivebar_core::physics::{KinematicsError, Vec2, Vec4};
use fivebar_core::plant::ode::RHS_MIN_MEASURE;
use fivebar_core::plant::{DaeEquations, DaeForm, OdeEquations};

fn v4(s: &[f64], o: usize) -> Vec4 {
    Vec4::new(s[o], s[o + 1], s[o + 2], s[o + 3])
}
fn v2(s: &[f64], o: usize) -> Vec2 {
    Vec2::new(s[o], s[o + 1])
}
fn put4(s: &mut [f64], o: usize, v: &Vec4) {
    s[o..o + 4].copy_from_slice(v.as_slice());
}
fn put2(s: &mut [f64], o: usize, v: &Vec2) {
    s[o..o + 2].copy_from_slice(v.as_slice());
}

/// The reference residual of the DAE.
pub trait DaeReference {
    /// F(y, ẏ) of the selected form into `r` (all slices of length `DaeEquations::len`),
    /// assembled from the physics module's D', C', g', φ, Φ_q', Φ̇_q' (a cross-check of the fused
    /// evaluation in `DaeEquations::residual`).
    fn residual_reference(&self, y: &[f64], yp: &[f64], r: &mut [f64]);
}

impl DaeReference for DaeEquations {
    fn residual_reference(&self, y: &[f64], yp: &[f64], r: &mut [f64]) {
        let (q, v, lam, qd, vd) = (v4(y, 0), v4(y, 4), v2(y, 8), v4(yp, 0), v4(yp, 4));
        let pq = self.geom.phi_q(&q);
        let f2 = d_prime(&self.theta, &q) * vd + c_prime(&self.theta, &q, &v) * v + g_prime(&self.theta, &q)
            - self.input_forces(y, &v)
            - pq.transpose() * lam;
        put4(r, 4, &f2);
        self.motor_residual(y, yp, r);
        match self.form {
            DaeForm::Ggl => {
                let mu = v2(y, 10);
                put4(r, 0, &(qd - v - pq.transpose() * mu));
                put2(r, 8, &(pq * v));
                put2(r, 10, &self.geom.phi(&q));
            }
            DaeForm::Index1 => {
                put4(r, 0, &(qd - v));
                put2(r, 8, &(pq * vd + self.geom.phi_q_dot(&q, &v) * v));
            }
        }
    }
}

/// The reference derivative of the reduced ODE.
pub trait OdeReference {
    /// ẋ = (q̇, q̈) of the links at x = (q, q̇) under the held torque through the physics module
    /// (σ, then `dynamics::reduced`, the friction as ρᵀQ'(ρ q̇)), a cross-check of the fused
    /// evaluation in `OdeEquations::derivative`; refused below |sin(q1+q3-q2-q4)| =
    /// [`RHS_MIN_MEASURE`] as there.
    fn derivative_reference(&self, x: &[f64]) -> Result<[f64; 4], KinematicsError>;
}

impl OdeReference for OdeEquations {
    fn derivative_reference(&self, x: &[f64]) -> Result<[f64; 4], KinematicsError> {
        let q = Vec2::new(x[0], x[1]);
        let qd = Vec2::new(x[2], x[3]);
        let qp = self.geom.sigma(&q)?;
        self.geom.check_regular(&qp, RHS_MIN_MEASURE)?;
        let r = reduced(&self.geom, &self.theta, &qp, &qd);
        let mut u = self.u;
        if let Some(fr) = &self.friction {
            let rho = self.geom.rho(&qp);
            u += rho.transpose() * fr.generalized_force(&(rho * qd)).0;
        }
        let qdd = reduced_acceleration(&r, &qd, &u);
        Ok([qd[0], qd[1], qdd[0], qdd[1]])
    }
}

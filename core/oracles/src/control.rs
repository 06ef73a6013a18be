//! The reference path of the chapter-5 controller's steps 3-5: the reference through
//! `Trajectory::reference` (IK through `Geometry::inverse_kinematics_motion`), σ through
//! arctangents (`Geometry::sigma`), ρ, ρ̇ from Φ_q' and the full regressor D_o, C_o, g_o (2.17)
//! of `Regressor::new`, the laws on it.

use fivebar_core::control::laws::LawOutput;
use fivebar_core::control::sampled::{ControllerOutput, SamplePath, SampledController};
use fivebar_core::control::trajectory::{Reference, Trajectory};
use fivebar_core::physics::{Geometry, KinematicsError, Regressor, Theta, Vec2, Vec4};

/// The reference path of the sampled controller.
pub trait SampledReference {
    /// `SampledController::sample` on the reference path (IK through
    /// `Geometry::inverse_kinematics_motion`, σ through arctangents, full regressor).
    fn sample_reference(&mut self, q_meas: Vec2) -> ControllerOutput;
    /// The reference path of `SampledController::law_at`: ρ, ρ̇ from Φ_q', the full regressor
    /// `Regressor::new` and the laws on it.
    fn law_at_reference(&self, qp: &Vec4, qdot: &Vec2, r: &Reference, theta_hat: &Theta) -> LawOutput;
}

impl SampledReference for SampledController {
    fn sample_reference(&mut self, q_meas: Vec2) -> ControllerOutput {
        self.sample_with(q_meas, &ReferencePath)
    }

    fn law_at_reference(&self, qp: &Vec4, qdot: &Vec2, r: &Reference, theta_hat: &Theta) -> LawOutput {
        let geom = self.config.geometry();
        // ρ (2.14) and ρ̇ (2.16) from one evaluation of Φ_q' = [A B]: ρ = [I; -B⁻¹A],
        // ρ̇ = [0; -B⁻¹ Φ̇_q' ρ] (same formulas as Geometry::rho_and_rho_dot, without
        // recomputing Φ_q' for q̇' = ρ q̇).
        let pq = geom.phi_q(qp);
        let (b11, b12, b21, b22) = (pq[(0, 2)], pq[(0, 3)], pq[(1, 2)], pq[(1, 3)]);
        let binv = nalgebra::Matrix2::new(b22, -b12, -b21, b11) / (b11 * b22 - b12 * b21);
        let low = -(binv * pq.fixed_view::<2, 2>(0, 0));
        let rho = nalgebra::Matrix4x2::new(1.0, 0.0, 0.0, 1.0, low[(0, 0)], low[(0, 1)], low[(1, 0)], low[(1, 1)]);
        let qpd = rho * qdot;
        let lowd = -(binv * (geom.phi_q_dot(qp, &qpd) * rho));
        let rho_dot =
            nalgebra::Matrix4x2::new(0.0, 0.0, 0.0, 0.0, lowd[(0, 0)], lowd[(0, 1)], lowd[(1, 0)], lowd[(1, 1)]);
        let reg = Regressor::new(qp, &qpd, &rho, &rho_dot);
        self.law_with(&reg, &Vec2::new(qp[0], qp[1]), qdot, r, theta_hat)
    }
}

/// Steps 3-5 on the reference path.
struct ReferencePath;

impl SamplePath for ReferencePath {
    type Pose = Vec4;

    fn reference(&self, trajectory: &Trajectory, geom: &Geometry, t: f64) -> Result<Reference, KinematicsError> {
        trajectory.reference(geom, t)
    }

    fn sigma(&self, geom: &Geometry, q: &Vec2) -> Result<Vec4, KinematicsError> {
        geom.sigma(q)
    }

    fn pose(&self, qp: &Vec4) -> Vec4 {
        *qp
    }

    fn law(&self, ctl: &SampledController, qp: &Vec4, v: &Vec2, r: &Reference) -> LawOutput {
        ctl.law_at_reference(qp, v, r, ctl.theta_hat())
    }
}

//! The exact Jacobians of the reduced ODE's ẋ and of its outputs (the directional derivatives of
//! Model Exchange), and the typed index of those outputs.

use crate::physics::dynamics::mechanical_energy;
use crate::physics::fast;
use crate::physics::{KinematicsError, Vec4};

use super::OdeEquations;

/// The outputs of the reduced ODE that are not states, in the order of
/// [`ReducedSensitivity::outputs`]: q3, q4 = σ(q) (2.10); q̇3, q̇4 = rows 3, 4 of ρ q̇ (2.14); the end
/// effector x, y (2.19)-(2.20); the mechanical energy T + V; the singularity measure
/// sin(q1+q3-q2-q4). `output as usize` is its index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OdeOutput {
    Q3,
    Q4,
    Dq3,
    Dq4,
    X,
    Y,
    Energy,
    Singularity,
}

impl OdeOutput {
    /// Every output, in index order.
    pub const ALL: [OdeOutput; 8] = [
        OdeOutput::Q3,
        OdeOutput::Q4,
        OdeOutput::Dq3,
        OdeOutput::Dq4,
        OdeOutput::X,
        OdeOutput::Y,
        OdeOutput::Energy,
        OdeOutput::Singularity,
    ];
}

/// ẋ of the reduced ODE at one state and torque, with the exact Jacobians of ẋ and of the
/// plant's outputs that are not states (the directional derivatives of Model Exchange). Index
/// layout: x = (q1, q2, q̇1, q̇2), u = (τ1, τ2), `outputs[o as usize]` is the output `o` of
/// [`OdeOutput`]; every matrix is row-major, `m[i][j]` = ∂(row i)/∂(column j).
/// The outputs do not depend on u (no direct feedthrough); q1, q2, q̇1, q̇2 are x itself, and
/// |φ(σ(q))| is zero on the reduced model (σ closes the loop), so neither is listed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReducedSensitivity {
    /// ẋ = (q̇1, q̇2, q̈1, q̈2), bit-identical to [`OdeEquations::derivative`].
    pub xdot: [f64; 4],
    /// ∂ẋ_i/∂x_j (4×4; rows 0, 1 are (0 I₂)).
    pub dxdot_dx: [[f64; 4]; 4],
    /// ∂ẋ_i/∂u_j (4×2; rows 0, 1 are zero, rows 2, 3 are D⁻¹ of (2.11)).
    pub dxdot_du: [[f64; 2]; 4],
    /// The output values, bit-identical to those of [`OdePlant::output`](super::OdePlant) at x.
    pub outputs: [f64; 8],
    /// ∂outputs_k/∂x_j (8×4).
    pub doutputs_dx: [[f64; 4]; 8],
}

impl OdeEquations {
    /// ẋ at x for the torque `self.u` with the exact Jacobians of ẋ and of the plant's outputs
    /// (see [`ReducedSensitivity`] for the layout and
    /// [`ReducedModel::jacobian`](fast::ReducedModel::jacobian) for the derivation), joint friction
    /// included. These are the link equations driven by `self.u`:
    /// with gear play the links are driven by the contact torques and the state has the four
    /// motor-side entries as well, which this does not cover. Fails where
    /// [`OdeEquations::derivative`] fails (and, within rounding of its refusal threshold
    /// |sin(q1+q3-q2-q4)| = 1e-9, where the arctangent σ of the output values refuses).
    pub fn sensitivity(&self, x: &[f64]) -> Result<ReducedSensitivity, KinematicsError> {
        let (qd, tr) = self.regular_trig(x)?;
        let j = self.model().jacobian(&tr, &qd, &self.u);
        let mut sens = ReducedSensitivity {
            xdot: [qd[0], qd[1], j.qdd[0], j.qdd[1]],
            dxdot_dx: [[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0; 4], [0.0; 4]],
            dxdot_du: [[0.0; 2]; 4],
            outputs: [0.0; OdeOutput::ALL.len()],
            doutputs_dx: [[0.0; 4]; OdeOutput::ALL.len()],
        };
        for i in 0..2 {
            for k in 0..2 {
                sens.dxdot_dx[2 + i][k] = j.dqdd_dq[(i, k)];
                sens.dxdot_dx[2 + i][2 + k] = j.dqdd_dqd[(i, k)];
                sens.dxdot_du[2 + i][k] = j.dqdd_du[(i, k)];
            }
        }
        // Values exactly as `OdePlant::output` computes them.
        let (qp, qpd) = self.dependent(x)?;
        let ee = self.geom.end_effector(&qp);
        sens.outputs = [
            qp[2],
            qp[3],
            qpd[2],
            qpd[3],
            ee[0],
            ee[1],
            mechanical_energy(&self.theta, &qp, &qpd),
            self.geom.singularity(&qp),
        ];
        // Gradients with respect to q' (and q̇'), mapped to x by ∂q'/∂q = ρ, ∂q̇'/∂q = ρ̇,
        // ∂q̇'/∂q̇ = ρ.
        let ee_q = fast::end_effector_gradient(&self.geom, &tr);
        let (e_q, e_v) = fast::energy_gradient(&self.theta, &tr, &j.qpd);
        let cos_s = tr.c[2] * tr.c[3] + tr.s[2] * tr.s[3];
        let s_q = Vec4::new(cos_s, -cos_s, cos_s, -cos_s);
        let (rho, rho_dot) = (&j.rho, &j.rho_dot);
        let through_q = |g: Vec4| rho.tr_mul(&g);
        for k in 0..2 {
            let row = |rk: usize| [rho[(rk, 0)], rho[(rk, 1)]];
            sens.doutputs_dx[k][..2].copy_from_slice(&row(2 + k));
            sens.doutputs_dx[2 + k] = [rho_dot[(2 + k, 0)], rho_dot[(2 + k, 1)], rho[(2 + k, 0)], rho[(2 + k, 1)]];
            let g = through_q(ee_q.row(k).transpose());
            sens.doutputs_dx[4 + k][..2].copy_from_slice(&[g[0], g[1]]);
        }
        let (eq, ev) = (rho.tr_mul(&e_q) + rho_dot.tr_mul(&e_v), rho.tr_mul(&e_v));
        sens.doutputs_dx[6] = [eq[0], eq[1], ev[0], ev[1]];
        let g = through_q(s_q);
        sens.doutputs_dx[7][..2].copy_from_slice(&[g[0], g[1]]);
        Ok(sens)
    }
}

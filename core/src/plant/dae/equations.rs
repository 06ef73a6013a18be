//! The equations of both DAE forms: the residual F(y, ẏ) (2.1)-(2.2) with the drive train
//! (DT.1)-(DT.6), its analytic Jacobian ∂F/∂y + c_j ∂F/∂ẏ and the consistent initial values.

use crate::physics::fast::{
    accel_constraint_dq, constraint_hessian, constraint_jacobian_rate, constraints, dynamics, dynamics_partials,
    inertia, LinkTrig,
};
use crate::physics::kinematics::Geometry;
use crate::physics::{DriveTrain, Friction, Gear, Mat2, Theta, Vec2, Vec4};
use crate::sundials::DenseMut;

use super::super::Formulation;
use super::{put2, put4, v2, v4};

/// Which index-reduced form of the DAE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DaeForm {
    /// Stabilised index 2, y = (q', v, λ, μ), 12 unknowns.
    Ggl,
    /// Index 1 (acceleration-level constraint), y = (q', v, λ), 10 unknowns.
    Index1,
}

impl DaeForm {
    /// Number of unknowns.
    pub const fn len(self) -> usize {
        match self {
            DaeForm::Ggl => 12,
            DaeForm::Index1 => 10,
        }
    }
    pub const fn is_empty(self) -> bool {
        false
    }
    pub fn formulation(self) -> Formulation {
        match self {
            DaeForm::Ggl => Formulation::Ggl,
            DaeForm::Index1 => Formulation::Index1,
        }
    }
    pub fn from_formulation(f: Formulation) -> Option<Self> {
        match f {
            Formulation::Ggl => Some(DaeForm::Ggl),
            Formulation::Index1 => Some(DaeForm::Index1),
            Formulation::ReducedOde => None,
        }
    }
}

/// The unknowns shared by both forms: y = (q', v, λ, ...), ẏ = (q̇', v̇, ...).
struct Unknowns {
    q: Vec4,
    v: Vec4,
    lam: Vec2,
    qd: Vec4,
    vd: Vec4,
}

impl Unknowns {
    #[inline(always)]
    fn of(y: &[f64], yp: &[f64]) -> Self {
        Unknowns { q: v4(y, 0), v: v4(y, 4), lam: v2(y, 8), qd: v4(yp, 0), vd: v4(yp, 4) }
    }
}

/// The equations of both DAE forms: residual, analytic Jacobian, consistent initial values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DaeEquations {
    pub theta: Theta,
    pub geom: Geometry,
    /// Joint torques (u1, u2) held over the current step (N·m).
    pub u: Vec2,
    pub form: DaeForm,
    /// Joint friction (DT.1), if active.
    pub friction: Option<Friction>,
    /// Gear play with motor-side unknowns after the form's own (DT.3)-(DT.6), if active.
    pub gear: Option<Gear>,
}

impl DaeEquations {
    pub fn new(theta: Theta, geom: Geometry, form: DaeForm) -> Self {
        DaeEquations { theta, geom, u: Vec2::zeros(), form, friction: None, gear: None }
    }

    /// The same equations with the active parts of the drive train.
    pub fn with_drive(mut self, drive: &DriveTrain) -> Self {
        self.friction = drive.active_friction();
        self.gear = drive.active_gear();
        self
    }

    /// Number of unknowns: the form's, and 4 motor-side ones with gear play.
    pub fn len(&self) -> usize {
        self.form.len() + if self.gear.is_some() { 4 } else { 0 }
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    #[inline]
    fn u_prime(&self) -> Vec4 {
        Vec4::new(self.u[0], self.u[1], 0.0, 0.0)
    }

    /// The contact torques of the gears at y (motor-side unknowns from `form.len()`).
    #[inline]
    fn contacts(&self, g: &Gear, y: &[f64]) -> [crate::physics::drivetrain::Contact; 2] {
        let m = self.form.len();
        g.contacts(&v2(y, m), &v2(y, m + 2), &v2(y, 0), &v2(y, 4))
    }

    /// The generalized input forces on q' at y: u' = (u1, u2, 0, 0) of the held torques for the
    /// rigid drive, the contact torques (τ_c1, τ_c2, 0, 0) with gear play; plus the friction
    /// Q'(v) if active. Public (hidden) as a building block of the reference residual of the
    /// test oracles.
    #[doc(hidden)]
    #[inline]
    pub fn input_forces(&self, y: &[f64], v: &Vec4) -> Vec4 {
        let mut f = match &self.gear {
            None => self.u_prime(),
            Some(g) => {
                let c = self.contacts(g, y);
                Vec4::new(c[0].torque, c[1].torque, 0.0, 0.0)
            }
        };
        if let Some(fr) = &self.friction {
            f += fr.generalized_force(v).0;
        }
        f
    }

    /// The motor rows F5 = θ̇m - ωm, F6 = J_m ω̇m - u + τ_c (DT.6) into `r`, if the gear has play.
    /// Public (hidden) as a building block of the reference residual of the test oracles.
    #[doc(hidden)]
    #[inline]
    pub fn motor_residual(&self, y: &[f64], yp: &[f64], r: &mut [f64]) {
        if let Some(g) = &self.gear {
            let m = self.form.len();
            let c = self.contacts(g, y);
            for i in 0..2 {
                r[m + i] = yp[m + i] - y[m + 2 + i];
                r[m + 2 + i] = g.motor_inertia[i] * yp[m + 2 + i] - self.u[i] + c[i].torque;
            }
        }
    }

    /// F(y, ẏ) of the selected form into `r` (all slices of length [`DaeEquations::len`]).
    pub fn residual(&self, y: &[f64], yp: &[f64], r: &mut [f64]) {
        let Unknowns { q, v, lam, qd, vd } = Unknowns::of(y, yp);
        let tr = LinkTrig::from_joint_angles(&q);
        let (phi, pq) = constraints(&self.geom, &tr);
        put4(r, 4, &(dynamics(&self.theta, &tr, &v, &vd) - self.input_forces(y, &v) - pq.tr_mul(&lam)));
        self.motor_residual(y, yp, r);
        match self.form {
            DaeForm::Ggl => {
                let mu = v2(y, 10);
                put4(r, 0, &(qd - v - pq.tr_mul(&mu)));
                put2(r, 8, &(pq * v));
                put2(r, 10, &phi);
            }
            DaeForm::Index1 => {
                put4(r, 0, &(qd - v));
                put2(r, 8, &(pq * vd + constraint_jacobian_rate(&self.geom, &tr, &v) * v));
            }
        }
    }

    /// J = ∂F/∂y + cj ∂F/∂ẏ of the selected form into `jac` (n × n, fully overwritten).
    pub fn jacobian(&self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DenseMut<'_>) {
        jac.zero();
        self.jacobian_nonzeros(cj, y, yp, jac);
    }

    /// The entries of J that can be nonzero, into a zeroed `jac` (IDA zeroes the matrix before
    /// it calls the Jacobian function).
    pub(super) fn jacobian_nonzeros(&self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DenseMut<'_>) {
        let q = v4(y, 0);
        let v = v4(y, 4);
        let lam = v2(y, 8);
        let vd = v4(yp, 4);
        let tr = LinkTrig::from_joint_angles(&q);
        let (_, pq) = constraints(&self.geom, &tr);
        let dp = inertia(&self.theta, &tr);
        let (dyn_dq, dyn_dv) = dynamics_partials(&self.theta, &tr, &v, &vd);
        let hl = constraint_hessian(&self.geom, &tr, &lam);
        // Rows 4..8: F2.
        for j in 0..4 {
            for i in 0..4 {
                jac.set(4 + i, j, dyn_dq[(i, j)] - hl[(i, j)]);
                jac.set(4 + i, 4 + j, dyn_dv[(i, j)] + cj * dp[(i, j)]);
            }
        }
        for k in 0..2 {
            for i in 0..4 {
                jac.set(4 + i, 8 + k, -pq[(k, i)]);
            }
        }
        self.drive_jacobian(cj, y, &v, jac);
        let pqd = constraint_jacobian_rate(&self.geom, &tr, &v);
        match self.form {
            DaeForm::Ggl => {
                let mu = v2(y, 10);
                let hm = constraint_hessian(&self.geom, &tr, &mu);
                for i in 0..4 {
                    // F1 = q̇' - v - Φᵀ μ.
                    for j in 0..4 {
                        jac.set(i, j, -hm[(i, j)]);
                    }
                    jac.add(i, i, cj);
                    jac.set(i, 4 + i, -1.0);
                    for k in 0..2 {
                        jac.set(i, 10 + k, -pq[(k, i)]);
                    }
                }
                for k in 0..2 {
                    for j in 0..4 {
                        // F3 = Φ v: ∂/∂q' = Φ̇(q', v), ∂/∂v = Φ.
                        jac.set(8 + k, j, pqd[(k, j)]);
                        jac.set(8 + k, 4 + j, pq[(k, j)]);
                        // F4 = φ.
                        jac.set(10 + k, j, pq[(k, j)]);
                    }
                }
            }
            DaeForm::Index1 => {
                for i in 0..4 {
                    jac.set(i, i, cj);
                    jac.set(i, 4 + i, -1.0);
                }
                // F3 = Φ v̇ + Φ̇(q', v) v.
                let d_vd = constraint_jacobian_rate(&self.geom, &tr, &vd);
                let d_acc = accel_constraint_dq(&self.geom, &tr, &v);
                for k in 0..2 {
                    for j in 0..4 {
                        jac.set(8 + k, j, d_vd[(k, j)] + d_acc[(k, j)]);
                        jac.set(8 + k, 4 + j, 2.0 * pqd[(k, j)] + cj * pq[(k, j)]);
                    }
                }
            }
        }
    }

    /// The drive train's entries of J, added to the rigid ones: -∂Q'/∂v on the diagonal of the
    /// F2 rows, and the contact and motor rows and columns of the gear play.
    #[inline]
    fn drive_jacobian(&self, cj: f64, y: &[f64], v: &Vec4, jac: &mut DenseMut<'_>) {
        if let Some(fr) = &self.friction {
            let (_, dq) = fr.generalized_force(v);
            for i in 0..4 {
                jac.add(4 + i, 4 + i, -dq[i]);
            }
        }
        if let Some(g) = &self.gear {
            let m = self.form.len();
            let c = self.contacts(g, y);
            for (i, c) in c.iter().enumerate() {
                let (th, om) = (m + i, m + 2 + i);
                // F2: -τ_c(θm - q_i, ωm - v_i).
                jac.add(4 + i, i, c.d_angle);
                jac.add(4 + i, 4 + i, c.d_rate);
                jac.set(4 + i, th, -c.d_angle);
                jac.set(4 + i, om, -c.d_rate);
                // F5 = θ̇m - ωm.
                jac.set(th, th, cj);
                jac.set(th, om, -1.0);
                // F6 = J_m ω̇m - u + τ_c.
                jac.set(om, om, cj * g.motor_inertia[i] + c.d_rate);
                jac.set(om, th, c.d_angle);
                jac.set(om, i, -c.d_angle);
                jac.set(om, 4 + i, -c.d_rate);
            }
        }
    }

    /// Given q' and v in `y`, sets the algebraic unknowns (λ; μ for GGL) in `y` and the whole
    /// of `yp` to values consistent with the current torque:
    /// μ = -(Φ Φᵀ)⁻¹ Φ v (zero on the constraint manifold), q̇' = v + Φᵀ μ, and (v̇, λ) from
    /// [D' -Φᵀ; Φ 0] (v̇, λ) = (u' - C' v - g', -Φ̇(q', q̇') v). Fails if D' is not positive
    /// definite or Φ_q' is rank deficient.
    pub fn make_consistent(&self, y: &mut [f64], yp: &mut [f64]) -> Result<(), &'static str> {
        let q = v4(y, 0);
        let v = v4(y, 4);
        let tr = LinkTrig::from_joint_angles(&q);
        let (_, pq) = constraints(&self.geom, &tr);
        let pqt = pq.transpose();
        let qd = match self.form {
            DaeForm::Ggl => {
                let ppt: Mat2 = pq * pqt;
                let mu = -(ppt.try_inverse().ok_or("Φ_q' Φ_q'ᵀ is singular")? * (pq * v));
                put2(y, 10, &mu);
                v + pqt * mu
            }
            DaeForm::Index1 => v,
        };
        let chol = inertia(&self.theta, &tr).cholesky().ok_or("D' is not positive definite")?;
        // f = u' - C' v - g' = u' - dynamics(w = 0) (u' + Q' with the drive train).
        let f = self.input_forces(y, &v) - dynamics(&self.theta, &tr, &v, &Vec4::zeros());
        let dinv_f = chol.solve(&f);
        let dinv_pt = chol.solve(&pqt);
        let m: Mat2 = pq * dinv_pt;
        let b = constraint_jacobian_rate(&self.geom, &tr, &qd) * v;
        let lam = -(m.try_inverse().ok_or("Φ_q' D'⁻¹ Φ_q'ᵀ is singular")? * (b + pq * dinv_f));
        let vd = dinv_f + dinv_pt * lam;
        put2(y, 8, &lam);
        yp.fill(0.0);
        put4(yp, 0, &qd);
        put4(yp, 4, &vd);
        if let Some(g) = &self.gear {
            // θ̇m = ωm, ω̇m = (u - τ_c) / J_m.
            let m = self.form.len();
            let c = self.contacts(g, y);
            for i in 0..2 {
                yp[m + i] = y[m + 2 + i];
                yp[m + 2 + i] = (self.u[i] - c[i].torque) / g.motor_inertia[i];
            }
        }
        Ok(())
    }
}

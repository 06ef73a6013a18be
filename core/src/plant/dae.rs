//! The unreduced five-bar DAE (2.1)-(2.2), index-reduced, solved by SUNDIALS IDA.
//!
//! Two forms ([`DaeForm`]):
//!
//! * **GGL** (Gear-Gupta-Leimkuhler stabilised index 2), unknowns y = (q' (4), v (4), λ (2), μ (2)):
//!   ```text
//!   F1 = q̇' - v - Φ_q'ᵀ μ                       (4)
//!   F2 = D'(q') v̇ + C'(q', v) v + g'(q') - u' - Φ_q'ᵀ λ   (4)
//!   F3 = Φ_q'(q') v                             (2)
//!   F4 = φ(q')                                  (2)
//!   ```
//!   with u' = (u1, u2, 0, 0). λ, μ are algebraic (IDASetId 0, error test suppressed); μ = 0
//!   on the exact solution. Position and velocity constraints are equations of the system, so
//!   they hold to the accuracy of each Newton solve and do not drift.
//! * **Index 1**, unknowns y = (q', v, λ): F1 = q̇' - v, F2 as above, F3 = Φ_q' v̇ + Φ̇_q' v
//!   (the acceleration-level constraint). φ and Φ_q' v are only invariants and drift.
//!
//! Drive train (docs/model.md, "Drive train"): joint friction adds Q'(v) to the right-hand side
//! of F2 (DT.1); gear play appends the motor-side unknowns (θm1, θm2, ωm1, ωm2) with
//! F5 = θ̇m - ωm, F6 = J_m ω̇m - u + τ_c and replaces u' in F2 by the contact torques
//! (τ_c1, τ_c2, 0, 0) (DT.3)-(DT.6); their Newton matrices (16 or 14 unknowns) are solved by
//! eliminating the motor-side unknowns first ([`super::block_lu::GearBlockLu`]).
//!
//! Both are regular through the singular set sin(q1+q3-q2-q4) = 0 of the reduced model: the
//! saddle-point matrix [D' -Φ_q'ᵀ; Φ_q' 0] stays invertible because Φ_q' keeps rank 2.
//!
//! The Jacobian ∂F/∂y + c_j ∂F/∂ẏ is analytic ([`DaeEquations::jacobian`]; a test compares it
//! with finite differences) and IDA's Newton systems with it are solved by block elimination
//! ([`super::block_lu::BlockLu`], falling back to a dense LU). Error weights: angles on a 1 rad
//! scale ([`ANGLE_SCALE`]), λ and μ only in the Newton test ([`ALG_ATOL`]).
//!
//! Each [`Plant::step`] re-initialises IDA at the communication point
//! with values made consistent for the new torque (λ, μ, v̇ from the index-1 saddle-point
//! system, [`DaeEquations::make_consistent`]; computed exactly, so IDACalcIC is not needed),
//! so a snapshot of (t, y, ẏ) restores bit-identically.

use crate::physics::dynamics::{c_prime, d_prime, g_prime, mechanical_energy};
use crate::physics::kinematics::Geometry;
use crate::physics::{DriveTrain, Friction, Gear, Mat2, Theta, Vec2, Vec4};

use crate::physics::fast::{
    accel_constraint_dq, constraint_hessian, constraint_jacobian_rate, constraints, dynamics, dynamics_partials,
    inertia, LinkTrig,
};
use crate::sundials::{DaeSystem, DenseMut, Ida, Tolerances};

use super::block_lu::{GglBlockLu, GglGearLu, Index1BlockLu, Index1GearLu};
use super::{
    validate_config, validate_initial, DriveOutputs, Formulation, Plant, PlantConfig, PlantError, PlantOutput,
    PlantSnapshot, SolverStats, MAX_UNKNOWNS,
};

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

#[inline]
fn v4(s: &[f64], o: usize) -> Vec4 {
    Vec4::new(s[o], s[o + 1], s[o + 2], s[o + 3])
}
#[inline]
fn v2(s: &[f64], o: usize) -> Vec2 {
    Vec2::new(s[o], s[o + 1])
}
#[inline]
fn put4(s: &mut [f64], o: usize, v: &Vec4) {
    s[o..o + 4].copy_from_slice(v.as_slice());
}
#[inline]
fn put2(s: &mut [f64], o: usize, v: &Vec2) {
    s[o..o + 2].copy_from_slice(v.as_slice());
}

/// The equations of both DAE forms: residual, analytic Jacobian, consistent initial values.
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
    /// Q'(v) if active.
    #[inline]
    fn input_forces(&self, y: &[f64], v: &Vec4) -> Vec4 {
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
    #[inline]
    fn motor_residual(&self, y: &[f64], yp: &[f64], r: &mut [f64]) {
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

    /// The same residual assembled from the physics module's D', C', g', φ, Φ_q', Φ̇_q'
    /// (a cross-check of the fused evaluation in [`DaeEquations::residual`]).
    pub fn residual_reference(&self, y: &[f64], yp: &[f64], r: &mut [f64]) {
        let Unknowns { q, v, lam, qd, vd } = Unknowns::of(y, yp);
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

    /// J = ∂F/∂y + cj ∂F/∂ẏ of the selected form into `jac` (n × n, fully overwritten).
    pub fn jacobian(&self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DenseMut<'_>) {
        jac.zero();
        self.jacobian_nonzeros(cj, y, yp, jac);
    }

    /// The entries of J that can be nonzero, into a zeroed `jac` (IDA zeroes the matrix before
    /// it calls the Jacobian function).
    fn jacobian_nonzeros(&self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DenseMut<'_>) {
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

impl DaeSystem for DaeEquations {
    #[inline]
    fn residual(&mut self, _t: f64, y: &[f64], yp: &[f64], r: &mut [f64]) -> i32 {
        DaeEquations::residual(self, y, yp, r);
        if r.iter().all(|x| x.is_finite()) {
            0
        } else {
            1
        }
    }
    #[inline]
    fn jacobian(&mut self, _t: f64, cj: f64, y: &[f64], yp: &[f64], _r: &[f64], jac: &mut DenseMut<'_>) -> i32 {
        // IDALS calls SUNMatZero on the matrix before the Jacobian function.
        self.jacobian_nonzeros(cj, y, yp, jac);
        0
    }
}

/// Absolute tolerance of the algebraic unknowns λ, μ in IDA's Newton convergence test (they
/// are excluded from the error test). In an index-2 system their Newton corrections carry
/// round-off amplified by 1/h; weighting them like q', v makes the Newton iteration fail to
/// converge at tight tolerances (IDA_CONV_FAIL).
pub const ALG_ATOL: f64 = 1e-2;

/// Angles are measured on this scale (rad) in the error test: their weight is
/// 1 / (rtol (|q_i| + 1 rad) + atol). The origin of an angle is arbitrary, so a relative
/// tolerance on |q_i| alone would demand an absolute accuracy of atol from a joint that swings
/// through 0 (docs/performance.md has what that costs in the free fall).
pub const ANGLE_SCALE: f64 = 1.0;

/// Error-test weight of an angle: rtol·(|q| + [`ANGLE_SCALE`]) + atol.
#[inline]
fn angle_weight(rtol: f64, atol: f64, q: f64) -> f64 {
    rtol * (q.abs() + ANGLE_SCALE) + atol
}

/// The initial step of IDA's first (order-1) step after a restart:
/// h0 = min(h, 0.1 √(0.5 / a)), a tenth of the step at which the order-1 local error ½ h0² a
/// equals a quarter of the tolerance, where a = `accel_norm` is the weighted RMS norm of the
/// second derivatives (1 = the tolerance) and `h` the communication step. h0 = h when a is 0 or
/// not finite.
#[inline]
fn restart_step(accel_norm: f64, h: f64) -> f64 {
    if accel_norm > 0.0 && accel_norm.is_finite() {
        (0.1 * (0.5 / accel_norm).sqrt()).min(h)
    } else {
        h
    }
}

/// The five-bar as a DAE plant (GGL or index-1) on IDA.
pub struct DaePlant {
    cfg: PlantConfig,
    form: DaeForm,
    /// Number of unknowns (the form's, + 4 with gear play).
    n: usize,
    ida: Ida<DaeEquations>,
    t: f64,
    stats: SolverStats,
    /// Counters of the last step alone.
    last: SolverStats,
}

/// Alias: the GGL plant is a [`DaePlant`] with [`DaeForm::Ggl`].
pub type GglPlant = DaePlant;
/// Alias: the index-1 plant is a [`DaePlant`] with [`DaeForm::Index1`].
pub type Index1Plant = DaePlant;

impl DaePlant {
    /// A DAE plant at rest-or-moving state (q, q̇) at t = 0: q' = σ(q), q̇' = ρ(q') q̇.
    /// `cfg.formulation` must be `Ggl` or `Index1`.
    pub fn new(cfg: PlantConfig, q0: Vec2, qdot0: Vec2) -> Result<Self, PlantError> {
        validate_config(&cfg)?;
        let form = DaeForm::from_formulation(cfg.formulation)
            .ok_or_else(|| PlantError::BadInput { what: "DaePlant needs formulation Ggl (1) or Index1 (2)".into() })?;
        let (y, yp) = Self::initial_state(&cfg, form, q0, qdot0)?;
        let eq = DaeEquations::new(cfg.params.theta(), cfg.params.geometry(), form).with_drive(&cfg.drive);
        let (m, n) = (form.len(), eq.len());
        let mut id = [1.0; MAX_UNKNOWNS];
        id[8..m].fill(0.0);
        let mut atol = [cfg.atol; MAX_UNKNOWNS];
        for a in &mut atol[..4] {
            *a = cfg.atol + cfg.rtol * ANGLE_SCALE;
        }
        for a in &mut atol[8..m] {
            *a = ALG_ATOL.max(cfg.atol);
        }
        // Motor-side angles on the angle scale, their rates like v.
        for a in &mut atol[m..(m + 2).min(n)] {
            *a = cfg.atol + cfg.rtol * ANGLE_SCALE;
        }
        let tol = Tolerances::Vector { rtol: cfg.rtol, atol: &atol[..n] };
        let (y, yp, id) = (&y[..n], &yp[..n], Some(&id[..n]));
        let ida = match (form, eq.gear.is_some()) {
            (DaeForm::Ggl, false) => Ida::new::<GglBlockLu>(eq, 0.0, y, yp, tol, id, true)?,
            (DaeForm::Index1, false) => Ida::new::<Index1BlockLu>(eq, 0.0, y, yp, tol, id, true)?,
            (DaeForm::Ggl, true) => Ida::new::<GglGearLu>(eq, 0.0, y, yp, tol, id, true)?,
            (DaeForm::Index1, true) => Ida::new::<Index1GearLu>(eq, 0.0, y, yp, tol, id, true)?,
        };
        let mut plant =
            DaePlant { cfg, form, n, ida, t: 0.0, stats: SolverStats::default(), last: SolverStats::default() };
        plant.ida.set_max_num_steps(20_000)?;
        Ok(plant)
    }

    fn initial_state(
        cfg: &PlantConfig,
        form: DaeForm,
        q: Vec2,
        qdot: Vec2,
    ) -> Result<([f64; MAX_UNKNOWNS], [f64; MAX_UNKNOWNS]), PlantError> {
        validate_initial(q, qdot)?;
        let geom = cfg.params.geometry();
        let qp = geom.sigma(&q)?;
        let v = if qdot == Vec2::zeros() {
            Vec4::zeros()
        } else {
            geom.check_regular(&qp, 1e-9)?;
            geom.rho(&qp) * qdot
        };
        let mut y = [0.0; MAX_UNKNOWNS];
        let mut yp = [0.0; MAX_UNKNOWNS];
        put4(&mut y, 0, &qp);
        put4(&mut y, 4, &v);
        let eq = DaeEquations::new(cfg.params.theta(), geom, form).with_drive(&cfg.drive);
        let n = eq.len();
        if eq.gear.is_some() {
            // The motor sides start at the links, in the middle of the play: θm = q, ωm = q̇.
            let m = form.len();
            put2(&mut y, m, &q);
            put2(&mut y, m + 2, &qdot);
        }
        eq.make_consistent(&mut y[..n], &mut yp[..n])
            .map_err(|what| PlantError::BadInput { what: format!("inconsistent initial state: {what}") })?;
        Ok((y, yp))
    }

    pub fn form(&self) -> DaeForm {
        self.form
    }

    /// The equations (parameters, current torque) that IDA integrates.
    pub fn equations(&self) -> &DaeEquations {
        self.ida.system()
    }

    /// The current y = (q', v, λ[, μ]) and ẏ.
    pub fn state(&self) -> (&[f64], &[f64]) {
        (self.ida.y(), self.ida.yp())
    }

    /// Counters of the last step alone.
    pub fn last_step_stats(&self) -> SolverStats {
        self.last
    }

    /// Last message of SUNDIALS' error handler (empty if none).
    pub fn last_solver_message(&self) -> String {
        self.ida.context().last_error_message()
    }

    /// The initial step after the restart for the communication step `h`: [`restart_step`] of
    /// the weighted RMS norm of q̈' = v̇ (the angles' error weights [`angle_weight`], over all
    /// unknowns of the form, the others counting 0). IDA's own choice (0.001 (tout - t), cut by
    /// 0.5/|ẏ|) is far too small here because ẏ includes v̇; a step at the error limit, on the
    /// other hand, leaves an order-1 error of the full tolerance at every communication point,
    /// which dominates the global error of a run of many short steps (docs/performance.md
    /// compares the fractions of the limit).
    fn initial_step(&self, h: f64) -> f64 {
        let (y, yp) = (self.ida.y(), self.ida.yp());
        let mut s = 0.0;
        for i in 0..4 {
            let w = angle_weight(self.cfg.rtol, self.cfg.atol, y[i]);
            let z = yp[4 + i] / w;
            s += z * z;
        }
        // With gear play also the motor-side accelerations ω̇m on the weights of θm.
        let m = self.form.len();
        for i in m..self.n.min(m + 2) {
            let z = yp[i + 2] / angle_weight(self.cfg.rtol, self.cfg.atol, y[i]);
            s += z * z;
        }
        restart_step((s / self.n as f64).sqrt(), h)
    }
}

impl Plant for DaePlant {
    fn config(&self) -> &PlantConfig {
        &self.cfg
    }

    fn output(&self) -> PlantOutput {
        let y = self.ida.y();
        let eq = self.ida.system();
        let q = v4(y, 0);
        let v = v4(y, 4);
        let geom = &eq.geom;
        let m = self.form.len();
        let motor = DriveOutputs::of(eq.gear.as_ref(), y.get(m..m + 4), &q, &v);
        PlantOutput {
            t: self.t,
            q,
            qd: v,
            ee: geom.end_effector(&q),
            phi_norm: geom.phi(&q).norm(),
            phi_dot_norm: (geom.phi_q(&q) * v).norm(),
            energy: motor.add_energy(mechanical_energy(&eq.theta, &q, &v)),
            singularity: geom.singularity(&q),
            lambda: v2(y, 8),
            mu: if self.form == DaeForm::Ggl { v2(y, 10) } else { Vec2::zeros() },
            qdd: v4(self.ida.yp(), 4),
            der_q: v4(self.ida.yp(), 0),
            motor_q: motor.angle,
            motor_qd: motor.rate,
        }
    }

    fn step(&mut self, u: Vec2, h: f64) -> Result<(), PlantError> {
        if !(u[0].is_finite() && u[1].is_finite()) {
            return Err(PlantError::BadInput { what: format!("torque u = ({}, {}) is not finite", u[0], u[1]) });
        }
        if !(h > 0.0 && h.is_finite()) {
            return Err(PlantError::BadInput { what: format!("step h = {h} must be positive and finite") });
        }
        let t1 = self.t + h;
        if t1 <= self.t {
            return Err(PlantError::BadInput { what: format!("step h = {h} vanishes against t = {}", self.t) });
        }
        let n = self.n;
        let mut y0 = [0.0; MAX_UNKNOWNS];
        let mut yp0 = [0.0; MAX_UNKNOWNS];
        {
            let (y, yp, eq) = self.ida.parts_mut();
            let prev_u = eq.u;
            eq.u = u;
            if let Err(what) = eq.make_consistent(y, yp) {
                eq.u = prev_u;
                return Err(PlantError::BadInput {
                    what: format!("cannot make the state consistent at t = {}: {what}", self.t),
                });
            }
            y0[..n].copy_from_slice(y);
            yp0[..n].copy_from_slice(yp);
        }
        let h0 = self.initial_step(h);
        let result = (|| {
            self.ida.reinit(self.t)?;
            self.ida.set_stop_time(t1)?;
            self.ida.set_init_step(h0)?;
            self.ida.solve(t1)
        })();
        let c = self.ida.counters();
        self.last = SolverStats::from(c);
        self.stats.accumulate(&self.last);
        match result {
            Ok(_) => {
                self.t = t1;
                Ok(())
            }
            Err(e) => {
                // Roll back to the start of the step so that the plant stays usable.
                let (y, yp, _) = self.ida.parts_mut();
                y.copy_from_slice(&y0[..n]);
                yp.copy_from_slice(&yp0[..n]);
                Err(e.into())
            }
        }
    }

    fn reset(&mut self, t: f64, q: Vec2, qdot: Vec2) -> Result<(), PlantError> {
        if !t.is_finite() {
            return Err(PlantError::BadInput { what: format!("time t = {t} is not finite") });
        }
        let (y0, yp0) = Self::initial_state(&self.cfg, self.form, q, qdot)?;
        let n = self.n;
        let (y, yp, eq) = self.ida.parts_mut();
        y.copy_from_slice(&y0[..n]);
        yp.copy_from_slice(&yp0[..n]);
        eq.u = Vec2::zeros();
        self.t = t;
        Ok(())
    }

    fn snapshot(&self) -> PlantSnapshot {
        let n = self.n;
        let mut s = PlantSnapshot {
            formulation: self.form.formulation(),
            t: self.t,
            len: n,
            y: [0.0; MAX_UNKNOWNS],
            yp: [0.0; MAX_UNKNOWNS],
        };
        s.y[..n].copy_from_slice(self.ida.y());
        s.yp[..n].copy_from_slice(self.ida.yp());
        s
    }

    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), PlantError> {
        let n = self.n;
        if s.formulation != self.form.formulation() || s.len != n {
            return Err(PlantError::BadInput {
                what: format!(
                    "snapshot of formulation {:?} with {} unknowns does not fit a {:?} plant ({} unknowns)",
                    s.formulation, s.len, self.form, n
                ),
            });
        }
        if !(s.t.is_finite() && s.y[..n].iter().chain(&s.yp[..n]).all(|x| x.is_finite())) {
            return Err(PlantError::BadInput { what: "snapshot contains non-finite values".into() });
        }
        let (y, yp, _) = self.ida.parts_mut();
        y.copy_from_slice(&s.y[..n]);
        yp.copy_from_slice(&s.yp[..n]);
        self.t = s.t;
        Ok(())
    }

    fn stats(&self) -> SolverStats {
        self.stats
    }
}

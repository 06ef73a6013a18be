//! The DAE plant on IDA: the error weights and tolerances of the unknowns, the initial step after
//! each restart, the restart at every communication point under the held torque, snapshots, and
//! the mapping of IDA's failures to [`PlantError`].

use crate::physics::dynamics::mechanical_energy;
use crate::physics::{Vec2, Vec4};
use crate::sundials::{DaeSystem, DenseMut, Ida, Integrator, Tolerances};

use super::super::block_lu::{GglBlockLu, GglGearLu, Index1BlockLu, Index1GearLu};
use super::super::{
    validate_config, validate_initial, DriveOutputs, Plant, PlantConfig, PlantError, PlantOutput, PlantSnapshot,
    SolverStats, MAX_UNKNOWNS,
};
use super::{put2, put4, v2, v4, DaeEquations, DaeForm};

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
        let result = self.ida.restart_to(self.t, t1, h0);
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

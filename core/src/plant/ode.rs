//! The reduced model (2.8)-(2.10) as an ODE in x = (q1, q2, q̇1, q̇2), solved by SUNDIALS ARKODE
//! (ERKStep, the Dormand-Prince 5(4) pair, adaptive steps, error weights below).
//!
//! At every right-hand side evaluation q3, q4 come from σ(q) (assembly mode of Configuration 1),
//! then ρ, ρ̇ and D, C, g (2.11)-(2.16) give q̈ = D⁻¹ (u - C q̇ - g). The model does not exist on
//! the singular set sin(q1+q3-q2-q4) = 0: an ARKODE root function on
//! |sin(q1+q3-q2-q4)| - threshold stops the integration there with [`PlantError::Singular`],
//! before the solver diverges. σ failures (the loop cannot close) are recoverable right-hand
//! side failures for ARKODE (it retries with a smaller step) and become
//! [`PlantError::Kinematics`] if they persist.
//!
//! Why an explicit one-step method: under zero-order hold the torque jumps at every
//! communication point, so a multistep method (BDF, Adams) restarts at order 1 there and climbs
//! back with small steps. A Runge-Kutta method has no history: after a restart its first step is
//! as accurate as any other, and one step of the Dormand-Prince 5(4) pair covers a 0.8 ms (and a
//! 5 ms) communication step (docs/performance.md has the costs, `tests/plant_reference.rs`
//! checks the accuracy against a tight reference). The reduced ODE is not stiff away from the
//! singular set, which the plant refuses to cross anyway. Each step starts with the
//! communication step itself as the trial step; a rejected trial costs one step and is counted.
//!
//! Drive train (docs/model.md, "Drive train"): joint friction enters as ρᵀQ'(q̇') (DT.2); with
//! gear play the state grows to x = (q1, q2, q̇1, q̇2, θm1, θm2, ωm1, ωm2), the links are driven by
//! the contact torques τ_c and the input torques act on the motor-side inertias (DT.6).

use crate::physics::dynamics::{mechanical_energy, reduced, reduced_acceleration};
use crate::physics::kinematics::Geometry;
use crate::physics::{DriveTrain, Friction, Gear, KinematicsError, RobotParams, Theta, Vec2, Vec4};

use crate::physics::fast::{self, LinkTrig};
use crate::sundials::{Erk, ErkTable, OdeSystem, SolverError, ARK_ROOT_RETURN};

use super::dae::ANGLE_SCALE;
use super::{
    validate_config, validate_initial, DriveOutputs, Formulation, Plant, PlantConfig, PlantError, PlantOutput,
    PlantSnapshot, SolverStats, MAX_UNKNOWNS,
};

/// Below this |sin(q1+q3-q2-q4)| the right-hand side refuses to evaluate (ρ blows up); the root
/// function stops the integration well before, at `PlantConfig::singularity_threshold`.
const RHS_MIN_MEASURE: f64 = 1e-9;
/// Cap of the ρ-based error-weight factor (|ρ| grows without bound at the singularity).
const MAX_WEIGHT_SCALE: f64 = 1e3;

/// The reduced equations with the torque of the current step.
#[derive(Clone, Debug, PartialEq)]
pub struct OdeEquations {
    pub theta: Theta,
    pub geom: Geometry,
    pub u: Vec2,
    pub threshold: f64,
    /// Relative and absolute tolerance of the error weights.
    pub rtol: f64,
    pub atol: f64,
    /// Error-weight factors s_1, s_2 (see `error_weights`), set from the state at the start of
    /// each step; 1 until then.
    pub weight_scale: [f64; 2],
    /// The last kinematic failure inside a callback (cleared at each step).
    pub last_error: Option<KinematicsError>,
    /// Joint friction (DT.1), if active.
    pub friction: Option<Friction>,
    /// Gear play with motor-side states (DT.3)-(DT.6), if active.
    pub gear: Option<Gear>,
}

/// Number of unknowns of the reduced ODE: 4, and 4 motor-side states with gear play.
pub const fn ode_len(gear: bool) -> usize {
    if gear {
        8
    } else {
        4
    }
}

impl OdeEquations {
    /// The equations of `params` with zero torque and unit error-weight factors.
    pub fn new(params: &RobotParams, threshold: f64, rtol: f64, atol: f64) -> Self {
        OdeEquations {
            theta: params.theta(),
            geom: params.geometry(),
            u: Vec2::zeros(),
            threshold,
            rtol,
            atol,
            weight_scale: [1.0, 1.0],
            last_error: None,
            friction: None,
            gear: None,
        }
    }

    /// The same equations with the active parts of the drive train.
    pub fn with_drive(mut self, drive: &DriveTrain) -> Self {
        self.friction = drive.active_friction();
        self.gear = drive.active_gear();
        self
    }

    /// Number of unknowns.
    pub fn len(&self) -> usize {
        ode_len(self.gear.is_some())
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    /// ẋ = f(x) of the links: (q̇, q̈) at x = (q, q̇) under the held torque u; fails where σ does
    /// not exist or ρ is undefined. With gear play the links are driven by the contact torques
    /// instead ([`OdeEquations::derivative_into`]).
    pub fn derivative(&self, x: &[f64]) -> Result<[f64; 4], KinematicsError> {
        self.link_derivative(x, &self.u)
    }

    /// The contact torques (τ_c1, τ_c2) of the gears (DT.5) at x; zero without gear play.
    pub fn contact_torques(&self, x: &[f64]) -> Vec2 {
        match &self.gear {
            Some(g) => {
                let c = g.contacts(
                    &Vec2::new(x[4], x[5]),
                    &Vec2::new(x[6], x[7]),
                    &Vec2::new(x[0], x[1]),
                    &Vec2::new(x[2], x[3]),
                );
                Vec2::new(c[0].torque, c[1].torque)
            }
            None => Vec2::zeros(),
        }
    }

    /// The whole ẋ = f(x) into `out` (length [`OdeEquations::len`]): the links' (q̇, q̈) and,
    /// with gear play, θ̇m = ωm, J_m ω̇m = u - τ_c (DT.6), the links driven by τ_c.
    pub fn derivative_into(&self, x: &[f64], out: &mut [f64]) -> Result<(), KinematicsError> {
        match &self.gear {
            None => out.copy_from_slice(&self.derivative(x)?),
            Some(g) => {
                let tc = self.contact_torques(x);
                out[..4].copy_from_slice(&self.link_derivative(x, &tc)?);
                out[4] = x[6];
                out[5] = x[7];
                out[6] = (self.u[0] - tc[0]) / g.motor_inertia[0];
                out[7] = (self.u[1] - tc[1]) / g.motor_inertia[1];
            }
        }
        Ok(())
    }

    /// [`OdeEquations::derivative_into`] as an array (unused tail entries zero).
    pub fn full_derivative(&self, x: &[f64]) -> Result<[f64; 8], KinematicsError> {
        let mut d = [0.0; 8];
        self.derivative_into(x, &mut d[..self.len()])?;
        Ok(d)
    }

    fn link_derivative(&self, x: &[f64], u: &Vec2) -> Result<[f64; 4], KinematicsError> {
        let (qd, tr) = self.regular_trig(x)?;
        let (qdd, _) = fast::reduced_acceleration(&self.theta, &self.geom, &tr, &qd, u, self.friction.as_ref());
        Ok([qd[0], qd[1], qdd[0], qdd[1]])
    }

    /// The same derivative through the physics module (σ, then `dynamics::reduced`, the
    /// friction as ρᵀQ'(ρ q̇)), a cross-check of the fused evaluation in
    /// [`OdeEquations::derivative`].
    pub fn derivative_reference(&self, x: &[f64]) -> Result<[f64; 4], KinematicsError> {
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

    /// ẋ at x for the torque `self.u` with the exact Jacobians of ẋ and of the plant's outputs
    /// (see [`ReducedSensitivity`] for the layout and [`fast::reduced_jacobian`] for the
    /// derivation), joint friction included. These are the link equations driven by `self.u`:
    /// with gear play the links are driven by the contact torques and the state has the four
    /// motor-side entries as well, which this does not cover. Fails where
    /// [`OdeEquations::derivative`] fails (and, within rounding of its refusal threshold
    /// |sin(q1+q3-q2-q4)| = 1e-9, where the arctangent σ of the output values refuses).
    pub fn sensitivity(&self, x: &[f64]) -> Result<ReducedSensitivity, KinematicsError> {
        let (qd, tr) = self.regular_trig(x)?;
        let j = fast::reduced_jacobian(&self.theta, &self.geom, &tr, &qd, &self.u, self.friction.as_ref());
        let mut sens = ReducedSensitivity {
            xdot: [qd[0], qd[1], j.qdd[0], j.qdd[1]],
            dxdot_dx: [[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0; 4], [0.0; 4]],
            dxdot_du: [[0.0; 2]; 4],
            outputs: [0.0; ReducedSensitivity::OUTPUTS.len()],
            doutputs_dx: [[0.0; 4]; ReducedSensitivity::OUTPUTS.len()],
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

    /// q̇ and the link trigonometry of σ(q) at x, refused below [`RHS_MIN_MEASURE`].
    #[inline(always)]
    fn regular_trig(&self, x: &[f64]) -> Result<(Vec2, LinkTrig), KinematicsError> {
        let q = Vec2::new(x[0], x[1]);
        let tr = LinkTrig::sigma(&self.geom, &q)?;
        let s = tr.singularity();
        if s.abs() < RHS_MIN_MEASURE || s.is_nan() {
            return Err(self.near_singular(&q, s));
        }
        Ok((Vec2::new(x[2], x[3]), tr))
    }

    fn near_singular(&self, q: &Vec2, measure: f64) -> KinematicsError {
        let qp = self.geom.sigma(q).unwrap_or(Vec4::new(q[0], q[1], f64::NAN, f64::NAN));
        KinematicsError::NearSingular { q: [qp[0], qp[1], qp[2], qp[3]], measure, threshold: RHS_MIN_MEASURE }
    }

    /// Sets the error-weight factors from the state x (see `error_weights`).
    pub fn update_weight_scale(&mut self, x: &[f64]) {
        let mut s = [1.0, 1.0];
        if let Ok(tr) = LinkTrig::sigma(&self.geom, &Vec2::new(x[0], x[1])) {
            if tr.singularity().abs() > RHS_MIN_MEASURE {
                let (rl, _) = fast::rho_lower(&fast::constraints(&self.geom, &tr).1);
                for (i, si) in s.iter_mut().enumerate() {
                    *si = (1.0 + rl[(0, i)] * rl[(0, i)] + rl[(1, i)] * rl[(1, i)]).sqrt().min(MAX_WEIGHT_SCALE);
                }
            }
        }
        self.weight_scale = s;
    }

    /// The plant outputs at time `t` and state x = `y` (q1, q2, q̇1, q̇2, and with gear play
    /// θm1, θm2, ωm1, ωm2), with ẋ = `xdot` for
    /// the accelerations: q', q̇' (2.9), end effector, residuals, energy, singularity measure, and
    /// q̈' = ρ q̈ + ρ̇ q̇ (2.14), (2.16).
    pub fn output_at(&self, t: f64, y: &[f64], xdot: &[f64]) -> PlantOutput {
        let geom = &self.geom;
        let (q, qd) = match self.dependent(y) {
            Ok(d) => d,
            Err(_) => {
                let q = geom.sigma(&Vec2::new(y[0], y[1])).unwrap_or(Vec4::new(y[0], y[1], f64::NAN, f64::NAN));
                (q, Vec4::new(y[2], y[3], f64::NAN, f64::NAN))
            }
        };
        // q̈' = ρ q̈ + ρ̇ q̇ (2.14), (2.16), with q̈ of `xdot`.
        let (rho, rho_dot) = geom.rho_and_rho_dot(&q, &qd);
        let motor = DriveOutputs::of(self.gear.as_ref(), y.get(4..8), &q, &qd);
        PlantOutput {
            t,
            q,
            qd,
            ee: geom.end_effector(&q),
            phi_norm: geom.phi(&q).norm(),
            phi_dot_norm: (geom.phi_q(&q) * qd).norm(),
            energy: motor.add_energy(mechanical_energy(&self.theta, &q, &qd)),
            singularity: geom.singularity(&q),
            lambda: Vec2::zeros(),
            mu: Vec2::zeros(),
            qdd: rho * Vec2::new(xdot[2], xdot[3]) + rho_dot * Vec2::new(qd[0], qd[1]),
            der_q: qd,
            motor_q: motor.angle,
            motor_qd: motor.rate,
        }
    }

    /// q' = σ(q), q̇' = ρ q̇ at x.
    pub fn dependent(&self, x: &[f64]) -> Result<(Vec4, Vec4), KinematicsError> {
        let q = Vec2::new(x[0], x[1]);
        let qd = Vec2::new(x[2], x[3]);
        let qp = self.geom.sigma(&q)?;
        self.geom.check_regular(&qp, RHS_MIN_MEASURE)?;
        Ok((qp, self.geom.rho(&qp) * qd))
    }
}

impl OdeSystem for OdeEquations {
    fn rhs(&mut self, _t: f64, y: &[f64], ydot: &mut [f64]) -> i32 {
        match self.derivative_into(y, ydot) {
            Ok(()) if ydot.iter().all(|v| v.is_finite()) => 0,
            Ok(()) => 1,
            Err(e) => {
                self.last_error = Some(e);
                1
            }
        }
    }
    fn num_roots(&self) -> usize {
        1
    }
    fn has_error_weights(&self) -> bool {
        true
    }
    /// w_i = s_i / (rtol |x_i| + atol) (for the angles rtol (|q_i| + 1 rad) + atol, as in the DAE,
    /// see [`super::dae::ANGLE_SCALE`]) with s_i = |column i of ρ| = (1 + ρ3i² + ρ4i²)^½ taken at
    /// the start of the step ([`OdeEquations::update_weight_scale`]): an error in q_i (or q̇_i)
    /// moves all of q' (q̇') by ρ times as much, and the DAE plants control the errors of all
    /// four joints. Without this factor the reduced ODE is up to ten times less accurate than
    /// the DAE at the same tolerance. The motor-side states (gear play) have the plain weights
    /// of an angle and a rate, as in the DAE.
    fn error_weights(&mut self, y: &[f64], ewt: &mut [f64]) -> i32 {
        for i in 0..4 {
            let scale = if i < 2 { y[i].abs() + ANGLE_SCALE } else { y[i].abs() };
            ewt[i] = self.weight_scale[i % 2] / (self.rtol * scale + self.atol);
        }
        for i in 4..y.len() {
            let scale = if i < 6 { y[i].abs() + ANGLE_SCALE } else { y[i].abs() };
            ewt[i] = 1.0 / (self.rtol * scale + self.atol);
        }
        0
    }

    fn roots(&mut self, _t: f64, y: &[f64], g: &mut [f64]) -> i32 {
        match LinkTrig::sigma(&self.geom, &Vec2::new(y[0], y[1])) {
            Ok(tr) => {
                g[0] = tr.singularity().abs() - self.threshold;
                0
            }
            Err(e) => {
                self.last_error = Some(e);
                1
            }
        }
    }
}

/// ẋ of the reduced ODE at one state and torque, with the exact Jacobians of ẋ and of the
/// outputs of the ParallelRobot FMU that are not states (the directional derivatives of Model
/// Exchange). Index layout: x = (q1, q2, q̇1, q̇2), u = (τ1, τ2), `outputs[k]` is the output named
/// [`ReducedSensitivity::OUTPUTS`]`[k]`; every matrix is row-major, `m[i][j]` = ∂(row i)/∂(column j).
/// The outputs do not depend on u (no direct feedthrough); q1, q2, dq1, dq2 are x itself, and
/// phi_norm = |φ(σ(q))| is zero on the reduced model (σ closes the loop), so neither is listed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReducedSensitivity {
    /// ẋ = (q̇1, q̇2, q̈1, q̈2), bit-identical to [`OdeEquations::derivative`].
    pub xdot: [f64; 4],
    /// ∂ẋ_i/∂x_j (4×4; rows 0, 1 are (0 I₂)).
    pub dxdot_dx: [[f64; 4]; 4],
    /// ∂ẋ_i/∂u_j (4×2; rows 0, 1 are zero, rows 2, 3 are D⁻¹ of (2.11)).
    pub dxdot_du: [[f64; 2]; 4],
    /// The output values, bit-identical to those of [`OdePlant::output`] at x.
    pub outputs: [f64; 8],
    /// ∂outputs_k/∂x_j (8×4).
    pub doutputs_dx: [[f64; 4]; 8],
}

impl ReducedSensitivity {
    /// The FMU names of `outputs`, in order: q3, q4 = σ(q) (2.10); dq3, dq4 = rows 3, 4 of ρ q̇
    /// (2.14); the end effector x, y (2.19)-(2.20); the mechanical energy T + V; the singularity
    /// measure sin(q1+q3-q2-q4).
    pub const OUTPUTS: [&'static str; 8] = ["q3", "q4", "dq3", "dq4", "x", "y", "energy", "singularity"];

    /// The index in `outputs` of the output named `name`.
    pub fn output_index(name: &str) -> Option<usize> {
        Self::OUTPUTS.iter().position(|n| *n == name)
    }
}

/// The five-bar as the reduced ODE plant on ARKODE's explicit Runge-Kutta stepper.
pub struct OdePlant {
    cfg: PlantConfig,
    erk: Erk<OdeEquations>,
    t: f64,
    /// ẋ at t for the last torque (the snapshot's ẏ; unused tail entries zero).
    xdot: [f64; 8],
    /// Set when the integration stopped at the singularity threshold.
    singular: Option<PlantError>,
    stats: SolverStats,
    last: SolverStats,
}

impl OdePlant {
    pub fn new(cfg: PlantConfig, q0: Vec2, qdot0: Vec2) -> Result<Self, PlantError> {
        validate_config(&cfg)?;
        if cfg.formulation != Formulation::ReducedOde {
            return Err(PlantError::BadInput { what: "OdePlant needs formulation ReducedOde (3)".into() });
        }
        let eq = OdeEquations::new(&cfg.params, cfg.singularity_threshold, cfg.rtol, cfg.atol).with_drive(&cfg.drive);
        let n = eq.len();
        let x0 = initial_ode_state(q0, qdot0);
        let erk = Erk::new(eq, 0.0, &x0[..n], cfg.rtol, cfg.atol, ErkTable::DormandPrince745)?;
        let mut plant = OdePlant {
            cfg,
            erk,
            t: 0.0,
            xdot: [0.0; 8],
            singular: None,
            stats: SolverStats::default(),
            last: SolverStats::default(),
        };
        plant.erk.set_root_direction(&[-1])?;
        plant.erk.set_max_num_steps(20_000)?;
        plant.reset(0.0, q0, qdot0)?;
        Ok(plant)
    }

    pub fn equations(&self) -> &OdeEquations {
        self.erk.system()
    }

    /// x = (q1, q2, q̇1, q̇2) (and θm1, θm2, ωm1, ωm2 with gear play; unused entries zero).
    pub fn state(&self) -> [f64; 8] {
        let mut x = [0.0; 8];
        let y = self.erk.y();
        x[..y.len()].copy_from_slice(y);
        x
    }

    pub fn last_step_stats(&self) -> SolverStats {
        self.last
    }

    pub fn last_solver_message(&self) -> String {
        self.erk.context().last_error_message()
    }

    fn singular_error(&self) -> PlantError {
        let eq = self.erk.system();
        let y = self.erk.y();
        let q = eq.geom.sigma(&Vec2::new(y[0], y[1])).unwrap_or(Vec4::new(y[0], y[1], f64::NAN, f64::NAN));
        PlantError::Singular {
            t: self.t,
            q: [q[0], q[1], q[2], q[3]],
            measure: eq.geom.singularity(&q),
            threshold: eq.threshold,
        }
    }
}

/// The ODE state of a start at (q, q̇) with the motor sides at the links: θm = q, ωm = q̇ (the
/// tail is used only with gear play).
fn initial_ode_state(q: Vec2, qdot: Vec2) -> [f64; 8] {
    [q[0], q[1], qdot[0], qdot[1], q[0], q[1], qdot[0], qdot[1]]
}

/// ARKODE flags by which a failing right-hand side (σ or the singularity check) stops the solve.
fn is_rhs_failure(flag_name: &str) -> bool {
    matches!(
        flag_name,
        "ARK_RHSFUNC_FAIL"
            | "ARK_FIRST_RHSFUNC_ERR"
            | "ARK_REPTD_RHSFUNC_ERR"
            | "ARK_UNREC_RHSFUNC_ERR"
            | "ARK_RTFUNC_FAIL"
    )
}

impl Plant for OdePlant {
    fn config(&self) -> &PlantConfig {
        &self.cfg
    }

    fn output(&self) -> PlantOutput {
        self.erk.system().output_at(self.t, self.erk.y(), &self.xdot)
    }

    fn step(&mut self, u: Vec2, h: f64) -> Result<(), PlantError> {
        if !(u[0].is_finite() && u[1].is_finite()) {
            return Err(PlantError::BadInput { what: format!("torque u = ({}, {}) is not finite", u[0], u[1]) });
        }
        if !(h > 0.0 && h.is_finite()) {
            return Err(PlantError::BadInput { what: format!("step h = {h} must be positive and finite") });
        }
        if let Some(e) = &self.singular {
            return Err(e.clone());
        }
        let t1 = self.t + h;
        if t1 <= self.t {
            return Err(PlantError::BadInput { what: format!("step h = {h} vanishes against t = {}", self.t) });
        }
        let x0 = self.state();
        let n = self.erk.y().len();
        let xdot = {
            let eq = self.erk.system_mut();
            eq.u = u;
            eq.last_error = None;
            eq.update_weight_scale(&x0);
            eq.full_derivative(&x0[..n])?
        };
        self.xdot = xdot;
        let result = (|| {
            self.erk.reinit(self.t)?;
            self.erk.set_stop_time(t1)?;
            self.erk.set_init_step(h)?;
            self.erk.solve(t1)
        })();
        let c = self.erk.counters();
        self.last = SolverStats::from(c);
        self.stats.accumulate(&self.last);
        match result {
            Ok((tret, flag)) if flag == ARK_ROOT_RETURN => {
                // Stopped at |sin(q1+q3-q2-q4)| = threshold: keep that state, refuse to go on.
                self.t = tret;
                let y = self.erk.y().to_vec();
                self.xdot = self.erk.system().full_derivative(&y).unwrap_or([f64::NAN; 8]);
                let e = self.singular_error();
                self.singular = Some(e.clone());
                Err(e)
            }
            Ok(_) => {
                self.t = t1;
                Ok(())
            }
            Err(e) => {
                let kin = self.erk.system_mut().last_error.take();
                let (y, _) = self.erk.parts_mut();
                y.copy_from_slice(&x0[..n]);
                match (e, kin) {
                    (SolverError { flag_name, t, .. }, Some(k)) if is_rhs_failure(flag_name) => match k {
                        KinematicsError::NearSingular { q, measure, .. } => {
                            Err(PlantError::Singular { t, q, measure, threshold: self.cfg.singularity_threshold })
                        }
                        k => Err(PlantError::Kinematics(k)),
                    },
                    (e, _) => Err(e.into()),
                }
            }
        }
    }

    fn reset(&mut self, t: f64, q: Vec2, qdot: Vec2) -> Result<(), PlantError> {
        if !t.is_finite() {
            return Err(PlantError::BadInput { what: format!("time t = {t} is not finite") });
        }
        validate_initial(q, qdot)?;
        let eq = self.erk.system();
        let qp = eq.geom.sigma(&q)?;
        let s = eq.geom.singularity(&qp);
        if s.abs() <= eq.threshold {
            return Err(PlantError::Singular {
                t,
                q: [qp[0], qp[1], qp[2], qp[3]],
                measure: s,
                threshold: eq.threshold,
            });
        }
        let x = initial_ode_state(q, qdot);
        let (y, eq) = self.erk.parts_mut();
        let n = y.len();
        y.copy_from_slice(&x[..n]);
        eq.u = Vec2::zeros();
        eq.last_error = None;
        self.xdot = eq.full_derivative(&x[..n])?;
        self.t = t;
        self.singular = None;
        Ok(())
    }

    fn snapshot(&self) -> PlantSnapshot {
        let n = self.erk.y().len();
        let mut s = PlantSnapshot {
            formulation: Formulation::ReducedOde,
            t: self.t,
            len: n,
            y: [0.0; MAX_UNKNOWNS],
            yp: [0.0; MAX_UNKNOWNS],
        };
        s.y[..n].copy_from_slice(self.erk.y());
        s.yp[..n].copy_from_slice(&self.xdot[..n]);
        s
    }

    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), PlantError> {
        let n = self.erk.y().len();
        if s.formulation != Formulation::ReducedOde || s.len != n {
            return Err(PlantError::BadInput {
                what: format!(
                    "snapshot of formulation {:?} with {} unknowns does not fit the reduced ODE plant",
                    s.formulation, s.len
                ),
            });
        }
        if !(s.t.is_finite() && s.y[..n].iter().chain(&s.yp[..n]).all(|x| x.is_finite())) {
            return Err(PlantError::BadInput { what: "snapshot contains non-finite values".into() });
        }
        let eq = self.erk.system();
        let qp = eq.geom.sigma(&Vec2::new(s.y[0], s.y[1]))?;
        let measure = eq.geom.singularity(&qp);
        let threshold = eq.threshold;
        let (y, _) = self.erk.parts_mut();
        y.copy_from_slice(&s.y[..n]);
        self.xdot = [0.0; 8];
        self.xdot[..n].copy_from_slice(&s.yp[..n]);
        self.t = s.t;
        self.singular = if measure.abs() <= threshold {
            Some(PlantError::Singular { t: s.t, q: [qp[0], qp[1], qp[2], qp[3]], measure, threshold })
        } else {
            None
        };
        Ok(())
    }

    fn stats(&self) -> SolverStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eq() -> OdeEquations {
        OdeEquations::new(&RobotParams::thesis(), 0.01, 1e-8, 1e-10)
    }

    #[test]
    fn rhs_failures_are_recoverable_codes_not_panics() {
        let mut e = eq();
        let mut ydot = [0.0; 4];
        // The loop cannot close: the elbows are 1.344 m apart (> a3 + a4).
        assert_eq!(e.rhs(0.0, &[std::f64::consts::PI, 0.0, 0.0, 0.0], &mut ydot), 1);
        assert!(matches!(e.last_error, Some(KinematicsError::NotAssemblable { .. })));
        // Non-finite state.
        assert_eq!(e.rhs(0.0, &[f64::NAN, 1.0, 0.0, 0.0], &mut ydot), 1);
        assert!(matches!(e.last_error, Some(KinematicsError::NotFinite { .. })));
        // The root function reports the failure as an error code too.
        let mut g = [0.0];
        assert_ne!(e.roots(0.0, &[std::f64::consts::PI, 0.0, 0.0, 0.0], &mut g), 0);
        // A regular state evaluates.
        let q = crate::physics::CONFIG1_Q;
        assert_eq!(e.rhs(0.0, &[q[0], q[1], 0.1, -0.2], &mut ydot), 0);
        assert!(ydot.iter().all(|v| v.is_finite()));
        assert_eq!(e.roots(0.0, &[q[0], q[1], 0.0, 0.0], &mut g), 0);
        assert!((g[0] - (0.818 - 0.01)).abs() < 1e-3, "{}", g[0]);
    }
}

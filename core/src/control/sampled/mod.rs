//! The chapter-5 controller: sampled at T_s = 0.8 ms with zero-order hold, encoder quantization,
//! the velocity filter (5.1), the reference through the inverse kinematics, σ and ρ at the
//! measured joints, the regressor, the control and update laws, torque → armature voltage by
//! inverting (5.2), the backlash voltage compensation of section 5.1 and the 15 V limit.
//!
//! Per sample k (t_k = k T_s), [`SampledController::sample`]:
//! 1. p_k = quantize(q_meas + n_k) (counts per link revolution N; 0 = off; n_k the encoder noise of
//!    [`super::noise`], 0 when off);
//! 2. v_k = (p_k - p_{k-1} + τ v_{k-1})/(τ + T_s) (5.1) for k ≥ 1; v_0 is the filter's initial
//!    estimate ([`FilterStart`]): by default the reference's q̇_d(0) (0 for the set point), so that
//!    a robot started on a moving trajectory is not commanded against a zero velocity estimate;
//! 3. reference q_d(t_k), q̇_d(t_k), q̈_d(t_k) ([`Trajectory::reference`]);
//! 4. q' = σ(p_k), q̇' = ρ v_k, ρ̇, regressor D_o, C_o, g_o ([`Regressor::new`](crate::physics::Regressor::new));
//! 5. law → u_k, V_k, Θ̂̇_k (uses Θ̂_k);
//! 6. Va_k = R u_k/(G K_t) + K_e G v_k, + backlash compensation, clamp to ±V_max;
//! 7. Θ̂_{k+1} = Θ̂_k + T_s Θ̂̇_k (explicit Euler, i.e. the update law integrated over the ZOH interval
//!    with its integrand frozen at t_k, as a real-time loop does).
//!
//! Timing ([`ControllerConfig::computation_delay`] = d samples): the output applied over
//! [t_k, t_{k+1}) (Va, u, and the velocity estimate, Θ̂, V, W of that computation) is the one
//! computed from the measurement at t_{k-d}; the reference outputs (q_d, q̇_d, end effector) are
//! those of t_k. Before the first computation completes (k < d) the applied voltage and torque are
//! 0, V = W = 0, and the velocity estimate and Θ̂ are the controller's initial v_0 and Θ̂(0). d = 0
//! applies the output of the measurement at t_k itself (direct feedthrough); d ≥ 1 makes the
//! output at t_k a function of the controller's state only.
//!
//! [`SampledController::ideal`] is the continuous-time law on exact states (torque output).
//!
//! Steps 3-5 run on the fast path of [`super::fast`] (link trigonometry from σ's construction,
//! per-arm regressor factors, no 2×2×10 regressor). The reference path it is tested against
//! (core/tests/control_fast.rs) is a test oracle outside the library, in the crate
//! fivebar-core-oracles: IK through [`Geometry::inverse_kinematics_motion`], σ through
//! arctangents and the full regressor [`Regressor::new`](crate::physics::Regressor::new), as a
//! [`SamplePath`] for [`SampledController::sample_with`], the laws through
//! [`SampledController::law_with`].
//!
//! The configuration ([`ControllerConfig`]) is in `config`, the sampling schedule under
//! communication steps ([`SampledController::advance`]) in `schedule`.

use serde::{Deserialize, Serialize};

use super::fast::{self, Reduced2};
use super::laws::{self, LawInput, LawKind, LawOutput, RegressorOps};
use super::noise::NoiseState;
use super::trajectory::{Reference, Trajectory};
use crate::physics::fast::LinkTrig;
use crate::physics::{Geometry, KinematicsError, Theta, Vec2, Vec4, CONFIG1_Q};

mod config;
mod schedule;

pub use config::{
    Adaptation, BacklashCompensation, CircleTask, ControllerConfig, ControllerError, FilterStart, LineTask,
    LoopImplementation, SetPointTask, SquareTask, Task, MAX_COMPUTATION_DELAY,
};
pub use schedule::{StepError, LONG_STEP_SAMPLES, MAX_SAMPLES_PER_STEP};

/// What one controller sample produces.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct ControllerOutput {
    /// Sample time t_k (s).
    pub t: f64,
    /// Armature voltages (Va1, Va2) after compensation and saturation (V).
    pub va: Vec2,
    /// Torques the law asked for (u1, u2) (N·m).
    pub u: Vec2,
    /// Reference (q1d, q2d) (rad).
    pub q_d: Vec2,
    /// Reference rates (q̇1d, q̇2d) (rad/s).
    pub qd_d: Vec2,
    /// Desired end effector (xd, yd) (m).
    pub ee_d: Vec2,
    /// Quantized positions used (rad).
    pub q_meas: Vec2,
    /// Velocity estimates (5.1) (rad/s).
    pub qdot_est: Vec2,
    /// Θ̂ used at this sample (for the set-point APD θ1, θ2 stay at Θ(0)).
    pub theta_hat: Theta,
    /// Lyapunov value with `theta_lyapunov`.
    pub v: f64,
    /// Dissipation W predicted by the law (V̇ = -W in continuous time).
    pub w: f64,
}

/// The sampled-data controller with its complete state (serde: the FMU's get/set state).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampledController {
    pub config: ControllerConfig,
    trajectory: Trajectory,
    /// Next sample index k.
    pub k: u64,
    /// p_{k-1} (quantized).
    p_prev: Vec2,
    /// v_{k-1}.
    v_prev: Vec2,
    /// y_{k-1}, the measurement low-pass's output at the previous sample ([`LoopImplementation`]).
    y_prev: Vec2,
    /// v_0, the filter's initial estimate ([`FilterStart`]).
    v_init: Vec2,
    /// Θ̂_k (the nominal Θ for BS, PD).
    theta_hat: Theta,
    /// Last measured (q1, q2) at which σ succeeded (fallback if σ fails on a measurement).
    q_valid: Vec2,
    /// Last valid reference (fallback if the IK fails).
    last_ref: Option<[f64; 12]>,
    /// The encoder-noise generator (advanced only when the noise is on).
    noise: NoiseState,
    /// The computed outputs not yet applied: the computation of sample j sits in slot j mod d
    /// until sample j + d (d = `computation_delay`).
    pending: [ControllerOutput; MAX_COMPUTATION_DELAY as usize],
    pub last: ControllerOutput,
    /// t_0 of the sampling schedule of [`SampledController::advance`] (s).
    t0: f64,
}

/// `x.round()` (half away from zero) without the software `round` of the baseline x86-64 target:
/// truncation by conversion to i64 (exact for |x| < 2^52, where x - trunc(x) is exact), then the
/// half-way correction and the sign of x (so that -0.3 gives -0.0 as `round` does). Bit-identical.
#[inline]
fn round_half_away(x: f64) -> f64 {
    if x.abs() < 4.0e15 {
        let t = (x as i64) as f64;
        let d = x - t;
        let r = if d >= 0.5 {
            t + 1.0
        } else if d <= -0.5 {
            t - 1.0
        } else {
            t
        };
        r.copysign(x)
    } else {
        x.round()
    }
}

/// One sample computed from the controller's state ([`SampledController::compute`]): the output
/// applied, the output computed (stored for sample k + d), Θ̂̇_k and what else the sample changes
/// (the noise generator; the reference, kept as the fallback if it is valid; whether σ succeeded).
struct SampleStep {
    applied: ControllerOutput,
    computed: ControllerOutput,
    theta_hat_dot: Theta,
    noise: NoiseState,
    reference: Reference,
    reference_valid: bool,
    ok: bool,
    /// The measurement low-pass's output y_k (the measurement itself when the filter is off).
    y: Vec2,
}

/// Inputs of the law at one state, evaluated by [`SampledController::law_at`].
#[derive(Clone, Copy, Debug)]
pub struct LawEval {
    pub out: LawOutput,
    pub reference: Reference,
}

/// Steps 3-5 of a sample: the reference at t_k, σ, and the law at a configuration. The controller
/// samples on [`FastPath`]; the test oracles supply the reference path through
/// [`SampledController::sample_with`]. Where σ is evaluated (the measurement, else the last
/// measurement where it succeeded, else the reference pose) the sample decides, the same on both
/// paths (`SampledController::law_at_measurement`).
#[doc(hidden)]
pub trait SamplePath {
    /// A configuration as the path computes σ: the fast path's link trigonometry with the
    /// independent joints, the reference path's q'.
    type Pose;
    /// The reference q_d, q̇_d, q̈_d at `t` (step 3).
    fn reference(&self, trajectory: &Trajectory, geom: &Geometry, t: f64) -> Result<Reference, KinematicsError>;
    /// σ at the independent joints `q` (step 4).
    fn sigma(&self, geom: &Geometry, q: &Vec2) -> Result<Self::Pose, KinematicsError>;
    /// The configuration q' itself (the reference pose, where σ fails at both measurements).
    fn pose(&self, qp: &Vec4) -> Self::Pose;
    /// ρ, the regressor and the law at `pose` with the velocity estimate `v`, the reference `r`
    /// and the controller's Θ̂ (steps 4-5).
    fn law(&self, ctl: &SampledController, pose: &Self::Pose, v: &Vec2, r: &Reference) -> LawOutput;
}

/// The controller's own steps 3-5: the reference of [`fast::reference`], σ by
/// [`LinkTrig::sigma`] and the law on the per-arm regressor factors
/// ([`SampledController::law_at_trig`]).
struct FastPath;

impl SamplePath for FastPath {
    type Pose = (LinkTrig, Vec2);

    #[inline(always)]
    fn reference(&self, trajectory: &Trajectory, geom: &Geometry, t: f64) -> Result<Reference, KinematicsError> {
        fast::reference(trajectory, geom, t)
    }

    #[inline(always)]
    fn sigma(&self, geom: &Geometry, q: &Vec2) -> Result<(LinkTrig, Vec2), KinematicsError> {
        LinkTrig::sigma(geom, q).map(|trig| (trig, *q))
    }

    #[inline(always)]
    fn pose(&self, qp: &Vec4) -> (LinkTrig, Vec2) {
        (LinkTrig::from_angles(qp), Vec2::new(qp[0], qp[1]))
    }

    #[inline(always)]
    fn law(&self, ctl: &SampledController, (trig, q): &(LinkTrig, Vec2), v: &Vec2, r: &Reference) -> LawOutput {
        ctl.law_at_trig(trig, q, v, r, &ctl.theta_hat)
    }
}

impl SampledController {
    /// Validates the configuration and the trajectory (workspace and singularity margins).
    pub fn new(config: ControllerConfig) -> Result<Self, ControllerError> {
        config.check()?;
        let trajectory = config.trajectory();
        let geom = config.geometry();
        trajectory.check_start(&geom)?;
        trajectory.validate(&geom, Some(CONFIG1_Q), config.singularity_threshold)?;
        let theta_hat = Self::initial_theta(&config);
        let r0 = trajectory.reference(&geom, 0.0)?;
        // v_0 from the reference the samples use (the fast path), so that a robot started on the
        // trajectory sees zero velocity error at the first sample.
        let v_init = if config.filter_start.on_reference {
            fast::reference(&trajectory, &geom, 0.0)?.qd
        } else {
            Vec2::from(config.filter_start.v0)
        };
        Ok(SampledController {
            noise: NoiseState::new(config.encoder_noise.seed),
            config,
            trajectory,
            k: 0,
            p_prev: Vec2::zeros(),
            v_prev: Vec2::zeros(),
            y_prev: Vec2::zeros(),
            v_init,
            theta_hat,
            q_valid: r0.q,
            last_ref: None,
            pending: Default::default(),
            last: ControllerOutput::default(),
            t0: 0.0,
        })
    }

    fn initial_theta(config: &ControllerConfig) -> Theta {
        if config.law.is_adaptive() {
            Theta::from_column_slice(&config.adaptation.theta0)
        } else {
            config.theta_nominal
        }
    }

    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }
    pub fn theta_hat(&self) -> &Theta {
        &self.theta_hat
    }
    /// Back to k = 0 with Θ̂ = Θ(0).
    pub fn reset(&mut self) {
        self.k = 0;
        self.p_prev = Vec2::zeros();
        self.v_prev = Vec2::zeros();
        self.y_prev = Vec2::zeros();
        self.theta_hat = Self::initial_theta(&self.config);
        self.last_ref = None;
        self.noise = NoiseState::new(self.config.encoder_noise.seed);
        self.pending = Default::default();
        self.last = ControllerOutput::default();
    }

    /// Encoder quantization to `counts_per_rev` counts per link revolution (round to nearest).
    #[inline]
    pub fn quantize(&self, q: f64) -> f64 {
        self.quantize2(Vec2::new(q, 0.0))[0]
    }

    /// [`SampledController::quantize`] of both joints (one division for the count step).
    #[inline]
    fn quantize2(&self, q: Vec2) -> Vec2 {
        let n = self.config.counts_per_rev;
        if n <= 0.0 {
            q
        } else {
            let step = 2.0 * std::f64::consts::PI / n;
            Vec2::new(round_half_away(q[0] / step) * step, round_half_away(q[1] / step) * step)
        }
    }

    /// The measurement with this sample's encoder noise (unchanged when the noise is off) and the
    /// generator's state after the draw.
    #[inline]
    fn add_noise(&self, q: Vec2) -> (Vec2, NoiseState) {
        let n = self.config.encoder_noise;
        let mut noise = self.noise;
        if !n.is_on() {
            return (q, noise);
        }
        let (z1, z2) = noise.normal_pair();
        (Vec2::new(q[0] + n.std * z1, q[1] + n.std * z2), noise)
    }

    /// The reference at `t` on `path` and whether it is valid (else it is the fallback: the last
    /// valid one held at rest).
    #[inline]
    fn reference<P: SamplePath>(&self, t: f64, path: &P) -> (Reference, bool) {
        let geom = self.config.geometry();
        match path.reference(&self.trajectory, &geom, t) {
            Ok(r) => (r, true),
            Err(_) => {
                let a = self.last_ref.unwrap_or([0.0; 12]);
                let r = Reference {
                    q: Vec2::new(a[0], a[1]),
                    qd: Vec2::zeros(),
                    qdd: Vec2::zeros(),
                    qp: Vec4::new(a[6], a[7], a[8], a[9]),
                    ee: Vec2::new(a[10], a[11]),
                };
                (r, false)
            }
        }
    }

    /// σ at the measurement `p` on `path` (if it fails, σ at the last measurement where it
    /// succeeded, and as a last resort the reference pose) and the law there with the velocity
    /// estimate `v` (steps 4-5); and whether σ succeeded at `p`.
    #[inline(always)]
    fn law_at_measurement<P: SamplePath>(
        &self,
        path: &P,
        geom: &Geometry,
        p: &Vec2,
        v: &Vec2,
        r: &Reference,
    ) -> (LawOutput, bool) {
        let (pose, ok) = match path.sigma(geom, p) {
            Ok(pose) => (pose, true),
            Err(_) => (path.sigma(geom, &self.q_valid).unwrap_or_else(|_| path.pose(&r.qp)), false),
        };
        (path.law(self, &pose, v, r), ok)
    }

    /// The law at state (q', q̇) with reference `r` and estimate Θ̂ (fast path).
    #[inline]
    pub fn law_at(&self, qp: &Vec4, qdot: &Vec2, r: &Reference, theta_hat: &Theta) -> LawOutput {
        self.law_at_trig(&LinkTrig::from_angles(qp), &Vec2::new(qp[0], qp[1]), qdot, r, theta_hat)
    }

    /// The law at the configuration with link trigonometry `trig` and independent joints `q`.
    #[inline]
    pub fn law_at_trig(&self, trig: &LinkTrig, q: &Vec2, qdot: &Vec2, r: &Reference, theta_hat: &Theta) -> LawOutput {
        let red = Reduced2::new(&self.config.geometry(), trig, qdot);
        self.law_with(&red, q, qdot, r, theta_hat)
    }

    /// The law of the configuration on the regressor `reg` at the independent joints `q`, rates
    /// `qdot`, reference `r` and estimate Θ̂. Public (hidden) for the reference path of the test
    /// oracles, which runs the laws on the full regressor.
    #[doc(hidden)]
    #[inline]
    pub fn law_with<R: RegressorOps>(
        &self,
        reg: &R,
        q: &Vec2,
        qdot: &Vec2,
        r: &Reference,
        theta_hat: &Theta,
    ) -> LawOutput {
        let c = &self.config;
        let theta_ref = c.theta_lyapunov;
        let x = LawInput {
            e: q - r.q,
            edot: qdot - r.qd,
            qdot: *qdot,
            qd_dot: r.qd,
            qd_ddot: r.qdd,
            reg,
            theta_hat,
            theta_ref: &theta_ref,
        };
        // The law of `c.law` for the set point or the tracking task, building only the γ it uses.
        let (bs, pd) = (&c.backstepping, &c.pd);
        let gamma = |g: &[f64; 10]| Theta::from_column_slice(g);
        let set_point = self.trajectory.is_set_point();
        match c.law {
            LawKind::AdaptiveBackstepping => laws::backstepping(bs, &x, Some(&gamma(&c.adaptation.gamma))),
            LawKind::Backstepping => laws::backstepping(bs, &x, None),
            LawKind::AdaptivePd if set_point => laws::pd_set_point(pd, &x, Some(&gamma(&c.adaptation.gamma_pd))),
            LawKind::AdaptivePd => laws::pd_tracking(pd, &x, Some(&gamma(&c.adaptation.gamma))),
            LawKind::Pd if set_point => laws::pd_set_point(pd, &x, None),
            LawKind::Pd => laws::pd_tracking(pd, &x, None),
        }
    }

    /// Continuous-time ideal mode: the law on the exact state (q' from σ(q), exact q̇), torque
    /// output. Returns (u, Θ̂̇, V, W). The caller integrates Θ̂.
    #[inline]
    pub fn ideal(
        &self,
        t: f64,
        q: &Vec2,
        qdot: &Vec2,
        theta_hat: &Theta,
    ) -> Result<(LawOutput, Reference), KinematicsError> {
        let geom = self.config.geometry();
        let trig = LinkTrig::sigma(&geom, q)?;
        let r = fast::reference(&self.trajectory, &geom, t)?;
        Ok((self.law_at_trig(&trig, q, qdot, &r, theta_hat), r))
    }

    /// The output applied at this sample for the one just `computed`: itself for d = 0, else the
    /// computation of d samples ago (with this sample's time and reference), or before the first
    /// computation completes the initial state's (Va = u = 0, V = W = 0, v_0, Θ̂(0)).
    /// The computation itself is stored for later samples by [`SampledController::commit`].
    #[inline]
    fn apply_delayed(&self, computed: &ControllerOutput) -> ControllerOutput {
        let d = self.config.computation_delay as u64;
        if d == 0 {
            return *computed;
        }
        let slot = (self.k % d) as usize;
        let applied = if self.k >= d {
            self.pending[slot]
        } else {
            ControllerOutput {
                va: Vec2::zeros(),
                u: Vec2::zeros(),
                qdot_est: self.v_init,
                theta_hat: Self::initial_theta(&self.config),
                v: 0.0,
                w: 0.0,
                ..*computed
            }
        };
        ControllerOutput { t: computed.t, q_d: computed.q_d, qd_d: computed.qd_d, ee_d: computed.ee_d, ..applied }
    }

    /// The computed outputs waiting to be applied (for the FMU's state checks).
    pub fn pending(&self) -> &[ControllerOutput] {
        &self.pending[..self.config.computation_delay as usize]
    }

    /// Backlash compensation (section 5.1) and the driver limit.
    #[inline]
    pub fn shape_voltage(&self, va: f64, motor: usize) -> f64 {
        let c = &self.config;
        let mut v = va;
        let b = &c.backlash;
        if b.on {
            if va > b.threshold {
                v += b.plus[motor];
            } else if va < -b.threshold {
                v += b.minus[motor];
            }
        }
        v.clamp(-c.motor.vmax, c.motor.vmax)
    }

    /// One sample at t_k = k T_s with the measured link angles (q1, q2).
    #[inline]
    pub fn sample(&mut self, q_meas: Vec2) -> ControllerOutput {
        self.sample_with(q_meas, &FastPath)
    }

    /// [`SampledController::sample`] with steps 3-5 evaluated on `path`. Public (hidden) for the
    /// reference path of the test oracles.
    #[doc(hidden)]
    #[inline]
    pub fn sample_with<P: SamplePath>(&mut self, q_meas: Vec2, path: &P) -> ControllerOutput {
        let s = self.compute(q_meas, path);
        self.commit(&s);
        s.applied
    }

    /// Sample k's outputs and the state change it makes, from the state alone (the controller
    /// is not changed: [`SampledController::preview`] uses this without a copy of the controller).
    #[inline]
    fn compute<P: SamplePath>(&self, q_meas: Vec2, path: &P) -> SampleStep {
        let c = &self.config;
        let imp = &c.implementation;
        // the real sample time t_k = k T_s, and the period T_code the code divides by
        let (ts, tau) = (c.ts, c.tau);
        let t_code = imp.code_period(ts);
        let t = self.k as f64 * ts;
        let t_ref = if imp.reference_on_code_clock { self.k as f64 * t_code } else { t };
        let a = imp.measurement_gain(ts);
        let y = if a == 0.0 || self.k == 0 { q_meas } else { self.y_prev + (q_meas - self.y_prev) * a };
        let (q_noisy, noise) = self.add_noise(y);
        let p = self.quantize2(q_noisy);
        let v = if self.k == 0 { self.v_init } else { (p - self.p_prev + self.v_prev * tau) / (tau + t_code) };
        let (r, reference_valid) = self.reference(t_ref, path);
        let geom = self.config.geometry();
        let (out, ok) = self.law_at_measurement(path, &geom, &p, &v, &r);
        let m = &self.config.motor;
        let va = Vec2::new(
            self.shape_voltage(m.voltage_for_torque(out.u[0], v[0]), 0),
            self.shape_voltage(m.voltage_for_torque(out.u[1], v[1]), 1),
        );
        let computed = ControllerOutput {
            t,
            va,
            u: out.u,
            q_d: r.q,
            qd_d: r.qd,
            ee_d: r.ee,
            q_meas: p,
            qdot_est: v,
            theta_hat: self.theta_hat,
            v: out.v,
            w: out.w,
        };
        let applied = self.apply_delayed(&computed);
        SampleStep { applied, computed, theta_hat_dot: out.theta_hat_dot, noise, reference: r, reference_valid, ok, y }
    }

    /// Stores the state change of the sample `s` computed from this state: Θ̂_{k+1}, p_k, v_k,
    /// the computation's delay slot, the fallbacks and the noise generator; then k + 1.
    #[inline]
    fn commit(&mut self, s: &SampleStep) {
        let d = self.config.computation_delay as u64;
        if d != 0 {
            self.pending[(self.k % d) as usize] = s.computed;
        }
        if self.config.law.is_adaptive() {
            self.theta_hat += s.theta_hat_dot * self.config.implementation.code_period(self.config.ts);
        }
        self.y_prev = s.y;
        self.noise = s.noise;
        if s.reference_valid {
            let r = &s.reference;
            let mut a = [0.0; 12];
            a[0..2].copy_from_slice(r.q.as_slice());
            a[2..4].copy_from_slice(r.qd.as_slice());
            a[4..6].copy_from_slice(r.qdd.as_slice());
            a[6..10].copy_from_slice(r.qp.as_slice());
            a[10..12].copy_from_slice(r.ee.as_slice());
            self.last_ref = Some(a);
        }
        let p = s.computed.q_meas;
        self.p_prev = p;
        self.v_prev = s.computed.qdot_est;
        if s.ok {
            self.q_valid = p;
        }
        self.k += 1;
        self.last = s.applied;
    }
}

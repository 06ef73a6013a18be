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
//! 4. q' = σ(p_k), q̇' = ρ v_k, ρ̇, regressor D_o, C_o, g_o ([`Regressor::new`]);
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
//! per-arm regressor factors, no 2×2×10 regressor); [`SampledController::sample_reference`] and
//! [`SampledController::law_at_reference`] are the reference path it is tested against
//! (core/tests/control_fast.rs).

use serde::{Deserialize, Serialize};

use super::fast::{self, Reduced2};
use super::laws::{self, BacksteppingGains, LawInput, LawKind, LawOutput, PdGains, RegressorOps};
use super::noise::{EncoderNoise, NoiseState};
use super::trajectory::{Direction, Reference, Trajectory, TrajectoryError, DEFAULT_SINGULARITY_THRESHOLD};
use crate::physics::fast::LinkTrig;
use crate::physics::{Geometry, KinematicsError, Regressor, RobotParams, Theta, Vec2, Vec4, CONFIG1_Q, CONFIG2_Q};
use crate::plant::motor::MotorConstants;

/// The reference task (the controller FMUs' `task` codes 1..4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Task {
    /// Configuration 2, then Configuration 1 (section 3.2, Fig. 3-1).
    SetPoint,
    /// Circle (section 4.2.1).
    Circle,
    /// Line (section 4.2.2).
    Line,
    /// Square (section 4.2.3).
    Square,
}

/// The parameters of each task, one struct per [`Trajectory`] variant with its fields (the FMU
/// keeps those of every task; [`ControllerConfig::task`] selects one), and the conversions:
/// `struct: Task, ControllerConfig field => Trajectory variant { fields }`.
macro_rules! tasks {
    ($($(#[$doc:meta])* $name:ident: $task:ident, $field:ident => $variant:ident { $($f:ident: $t:ty),+ };)*) => {
        $(
            $(#[$doc])*
            #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
            pub struct $name {
                $(pub $f: $t),+
            }
        )*
        impl ControllerConfig {
            /// Sets the task and its parameters from a [`Trajectory`].
            pub fn set_trajectory(&mut self, t: Trajectory) {
                match t {
                    $(Trajectory::$variant { $($f),+ } => {
                        self.task = Task::$task;
                        self.$field = $name { $($f),+ };
                    })*
                }
            }
            /// The trajectory of the task.
            pub fn trajectory(&self) -> Trajectory {
                match self.task {
                    $(Task::$task => {
                        let $name { $($f),+ } = self.$field;
                        Trajectory::$variant { $($f),+ }
                    })*
                }
            }
        }
    };
}

tasks! {
    /// Set point: the first target (q1, q2) (rad), held for t < `switch_time` (s), then the second.
    SetPointTask: SetPoint, set_point => SetPoint { first: [f64; 2], second: [f64; 2], switch_time: f64 };
    /// Circle of radius `r` (m) centred at (0, 0.85 - r), tracked at `f` (Hz), from the start angle
    /// `phase` (rad, from the top point, counter-clockwise) in `direction` ([`Trajectory::Circle`]).
    CircleTask: Circle, circle => Circle { r: f64, f: f64, phase: f64, direction: Direction };
    /// Straight line from `from` to `to` (m) at `speed` (m/s).
    LineTask: Line, line => Line { from: [f64; 2], to: [f64; 2], speed: f64 };
    /// Square through four apexes (m) at `speed` (m/s).
    SquareTask: Square, square => Square { apexes: [[f64; 2]; 4], speed: f64 };
}

/// The adaptation of the adaptive laws: γ (ABS, tracking APD), γ_pd (set-point APD, slots
/// θ3..θ10 used) and the initial estimate Θ̂(0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adaptation {
    pub gamma: [f64; 10],
    pub gamma_pd: [f64; 10],
    pub theta0: [f64; 10],
}

/// The backlash voltage compensation of section 5.1: `plus` (V) is added per motor above
/// +`threshold`, `minus` below -`threshold`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BacklashCompensation {
    pub on: bool,
    pub plus: [f64; 2],
    pub minus: [f64; 2],
    pub threshold: f64,
}

/// The initial state v_0 of the velocity filter (5.1): the reference's q̇_d(0) (`on_reference`,
/// the default; 0 for the set point), or `v0` (rad/s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterStart {
    pub on_reference: bool,
    pub v0: [f64; 2],
}

/// The real-time loop as the controller's code runs it, against the ideal implementation of
/// chapter 5 (off by default: the ideal one). Two imperfections of the thesis's DAQ loop
/// (section 5.1, section 6.2: "the limitation of ... the data acquisition system"):
/// * the sample period T_code the code assumes in the velocity filter (5.1) and in the update
///   law's Euler step against the real period T_s at which the loop runs: a loop slower than
///   assumed (T_s > T_code) scales the velocity estimate by T_s/T_code;
/// * an analog first-order low-pass (time constant τ_m) on the measured angles before the
///   quantization (section 5.1: the encoders are read "through two analog low pass filters").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopImplementation {
    /// T_code (s); 0 = T_s.
    pub ts_code: f64,
    /// The reference's clock: true = the code's clock k T_code, false (default) = the real time
    /// k T_s of the sample.
    pub reference_on_code_clock: bool,
    /// τ_m (s) of the measurement low-pass; 0 = off.
    pub measurement_tau: f64,
}

impl Default for LoopImplementation {
    fn default() -> Self {
        LoopImplementation { ts_code: 0.0, reference_on_code_clock: false, measurement_tau: 0.0 }
    }
}

impl LoopImplementation {
    /// T_code of a loop whose real period is `ts`.
    #[inline]
    pub fn code_period(&self, ts: f64) -> f64 {
        if self.ts_code > 0.0 {
            self.ts_code
        } else {
            ts
        }
    }
    /// The gain a = 1 - exp(-T_s/τ_m) of the measurement low-pass sampled at T_s: y_k = y_{k-1} +
    /// a (q_k - y_{k-1}), the exact response of τ_m ẏ + y = q to an input held over each sample
    /// (0 when the filter is off).
    #[inline]
    pub fn measurement_gain(&self, ts: f64) -> f64 {
        if self.measurement_tau > 0.0 {
            -(-ts / self.measurement_tau).exp_m1()
        } else {
            0.0
        }
    }
}

/// Largest [`ControllerConfig::computation_delay`] (samples).
pub const MAX_COMPUTATION_DELAY: i32 = 10;

/// Controller configuration (the parameters of the AdaptiveBackstepping / Backstepping /
/// AdaptivePD / PD FMUs). `Default` is the section 5.3 experiment with the ABS on the circle
/// r = 0.2 m, f = 0.2 Hz.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerConfig {
    pub law: LawKind,
    /// The task followed; the parameters of the other tasks are kept but unused.
    pub task: Task,
    pub set_point: SetPointTask,
    pub circle: CircleTask,
    pub line: LineTask,
    pub square: SquareTask,
    /// Backstepping gains c1..c4 (ABS, BS).
    pub backstepping: BacksteppingGains,
    /// PD gains (APD, PD).
    pub pd: PdGains,
    /// Adaptation gains and Θ̂(0) (ABS, APD).
    pub adaptation: Adaptation,
    /// Nominal Θ of the non-adaptive laws (BS, PD).
    pub theta_nominal: Theta,
    /// Θ used in the reported Lyapunov value (only meaningful if it is the plant's Θ).
    pub theta_lyapunov: Theta,
    /// Sampling period T_s (s).
    pub ts: f64,
    /// Samples d between a measurement and the application of the output computed from it
    /// (0..=[`MAX_COMPUTATION_DELAY`]; default 1: the real robot's controller applies at t_{k+1}
    /// what it computed from the measurement at t_k).
    pub computation_delay: i32,
    /// Time constant τ (s) of the velocity filter (5.1).
    pub tau: f64,
    /// Initial estimate v_0 of the velocity filter (5.1).
    pub filter_start: FilterStart,
    /// Encoder counts per link revolution (0 = no quantization). Default 99 000 = 1000 pulses
    /// per motor revolution × gear 99, without ×4 quadrature decoding.
    pub counts_per_rev: f64,
    /// Gaussian encoder noise added to the measured angles before the quantization (off by default).
    pub encoder_noise: EncoderNoise,
    /// Motor constants of (5.2) and the driver limit.
    pub motor: MotorConstants,
    /// Backlash voltage compensation of section 5.1.
    pub backlash: BacklashCompensation,
    /// Link lengths a1..a4 and base distance c (m) used by the controller's kinematics.
    pub a: [f64; 4],
    pub base_c: f64,
    /// Trajectories closer than this to a singular set are refused (|sin| measures).
    pub singularity_threshold: f64,
    /// The real-time loop's implementation (clock, measurement low-pass); ideal by default.
    pub implementation: LoopImplementation,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        let robot = RobotParams::thesis();
        let nominal = robot.theta();
        ControllerConfig {
            law: LawKind::AdaptiveBackstepping,
            task: Task::Circle,
            set_point: SetPointTask { first: CONFIG2_Q, second: CONFIG1_Q, switch_time: 5.0 },
            circle: CircleTask { r: 0.2, f: 0.2, phase: 0.0, direction: Direction::CounterClockwise },
            line: LineTask { from: [-0.312, 0.7], to: [0.288, 0.7], speed: 0.1 },
            square: SquareTask { apexes: [[-0.1, 0.6], [0.1, 0.6], [0.1, 0.8], [-0.1, 0.8]], speed: 0.1 },
            backstepping: BacksteppingGains::experiment_tracking(),
            pd: PdGains::experiment_tracking(),
            adaptation: Adaptation {
                gamma: laws::GAMMA,
                gamma_pd: laws::GAMMA_PD_SET_POINT,
                theta0: laws::THETA0_EXPERIMENT,
            },
            theta_nominal: nominal,
            theta_lyapunov: nominal,
            ts: 0.8e-3,
            computation_delay: 1,
            tau: 0.1,
            filter_start: FilterStart { on_reference: true, v0: [0.0; 2] },
            counts_per_rev: 99_000.0,
            encoder_noise: EncoderNoise::default(),
            motor: MotorConstants::default(),
            backlash: BacklashCompensation { on: true, plus: [0.05, 0.35], minus: [-0.65, -0.65], threshold: 0.01 },
            a: robot.a,
            base_c: robot.c,
            singularity_threshold: DEFAULT_SINGULARITY_THRESHOLD,
            implementation: LoopImplementation::default(),
        }
    }
}

/// Configuration errors.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerError {
    BadParameter { what: String },
    Trajectory(TrajectoryError),
    Kinematics(KinematicsError),
}
impl std::fmt::Display for ControllerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ControllerError::BadParameter { what } => write!(f, "bad controller parameter: {what}"),
            ControllerError::Trajectory(e) => write!(f, "{e}"),
            ControllerError::Kinematics(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for ControllerError {}
crate::error_from!(ControllerError: Trajectory(TrajectoryError), Kinematics(KinematicsError));

impl ControllerConfig {
    /// Section 5.2 set-point experiment for `law` (ABS/BS c = (3, 3, 10, 10), APD/PD kp = 35,
    /// kv = 11, γ_pd = 10, Θ(0) experiment values), Configuration 1 → 2 → 1.
    pub fn experiment_set_point(law: LawKind) -> Self {
        ControllerConfig {
            law,
            task: Task::SetPoint,
            backstepping: BacksteppingGains::experiment_set_point(),
            pd: PdGains::experiment_set_point(),
            ..Default::default()
        }
    }
    /// Section 5.3 tracking experiment for `law` and `trajectory` (task 2, 3 or 4).
    pub fn experiment_tracking(law: LawKind, trajectory: Trajectory) -> Self {
        let mut c = ControllerConfig { law, ..Default::default() };
        c.set_trajectory(trajectory);
        c
    }
    pub fn geometry(&self) -> Geometry {
        Geometry { a: self.a, c: self.base_c }
    }
    fn check(&self) -> Result<(), ControllerError> {
        let bad = |what: String| Err(ControllerError::BadParameter { what });
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return bad(format!("ts = {} s must be > 0", self.ts));
        }
        if !(0..=MAX_COMPUTATION_DELAY).contains(&self.computation_delay) {
            return bad(format!(
                "computation_delay = {} samples must be in 0..={MAX_COMPUTATION_DELAY}",
                self.computation_delay
            ));
        }
        if !(self.tau.is_finite() && self.tau >= 0.0) {
            return bad(format!("tau = {} s must be >= 0", self.tau));
        }
        if !self.filter_start.v0.iter().all(|v| v.is_finite()) {
            return bad(format!("dq_est0 = {:?} rad/s must be finite", self.filter_start.v0));
        }
        if !(self.counts_per_rev.is_finite() && self.counts_per_rev >= 0.0) {
            return bad(format!("counts_per_rev = {} must be >= 0 (0 = off)", self.counts_per_rev));
        }
        if !(self.encoder_noise.std.is_finite() && self.encoder_noise.std >= 0.0) {
            return bad(format!("encoder_noise = {} rad must be >= 0 (0 = off)", self.encoder_noise.std));
        }
        let imp = &self.implementation;
        if !(imp.ts_code.is_finite() && imp.ts_code >= 0.0) {
            return bad(format!("Ts_code = {} s must be >= 0 (0 = Ts)", imp.ts_code));
        }
        if !(imp.measurement_tau.is_finite() && imp.measurement_tau >= 0.0) {
            return bad(format!("measurement_tau = {} s must be >= 0 (0 = off)", imp.measurement_tau));
        }
        if self.encoder_noise.seed < 0 {
            return bad(format!("noise_seed = {} must be >= 0", self.encoder_noise.seed));
        }
        let positive = |name: &str, v: &[f64]| -> Result<(), ControllerError> {
            if v.iter().all(|x| x.is_finite() && *x > 0.0) {
                Ok(())
            } else {
                Err(ControllerError::BadParameter { what: format!("{name} = {v:?} must all be > 0") })
            }
        };
        positive("c", &self.backstepping.c)?;
        positive("kp", &self.pd.kp)?;
        positive("kv", &self.pd.kv)?;
        positive("gamma", &self.adaptation.gamma)?;
        positive("gamma_pd", &self.adaptation.gamma_pd)?;
        positive("motor (G, Kt, R, Vmax)", &[self.motor.g, self.motor.kt, self.motor.r, self.motor.vmax])?;
        for (name, v) in [
            ("theta0", &self.adaptation.theta0[..]),
            ("theta_nominal", self.theta_nominal.as_slice()),
            ("theta_lyapunov", self.theta_lyapunov.as_slice()),
        ] {
            if !v.iter().all(|x| x.is_finite()) {
                return bad(format!("{name} = {v:?} must be finite"));
            }
        }
        Ok(())
    }
}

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

    /// The reference at `t` and whether it is valid (else it is the fallback: the last valid one
    /// held at rest).
    #[inline]
    fn reference(&self, t: f64, fast_path: bool) -> (Reference, bool) {
        let geom = self.config.geometry();
        let r =
            if fast_path { fast::reference(&self.trajectory, &geom, t) } else { self.trajectory.reference(&geom, t) };
        match r {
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

    #[inline]
    fn law_with<R: RegressorOps>(&self, reg: &R, q: &Vec2, qdot: &Vec2, r: &Reference, theta_hat: &Theta) -> LawOutput {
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

    /// The reference path of [`SampledController::law_at`]: ρ, ρ̇ from Φ_q', the full regressor
    /// [`Regressor::new`] and the laws on it.
    #[inline]
    pub fn law_at_reference(&self, qp: &Vec4, qdot: &Vec2, r: &Reference, theta_hat: &Theta) -> LawOutput {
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
        self.sample_impl(q_meas, true)
    }

    /// [`SampledController::sample`] on the reference path (IK through
    /// [`Geometry::inverse_kinematics_motion`], σ through arctangents, full regressor), for tests.
    pub fn sample_reference(&mut self, q_meas: Vec2) -> ControllerOutput {
        self.sample_impl(q_meas, false)
    }

    #[inline]
    fn sample_impl(&mut self, q_meas: Vec2, fast_path: bool) -> ControllerOutput {
        let s = self.compute(q_meas, fast_path);
        self.commit(&s);
        s.applied
    }

    /// Sample k's outputs and the state change it makes, from the state alone (the controller
    /// is not changed: [`SampledController::preview`] uses this without a copy of the controller).
    #[inline]
    fn compute(&self, q_meas: Vec2, fast_path: bool) -> SampleStep {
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
        let (r, reference_valid) = self.reference(t_ref, fast_path);
        let geom = self.config.geometry();
        // σ at the measurement; if it fails, σ at the last measurement where it succeeded (the
        // initial one is the reference's start point), and as a last resort the reference pose.
        let mut ok = true;
        let out = if fast_path {
            let (trig, q_used) = match LinkTrig::sigma(&geom, &p) {
                Ok(trig) => (trig, p),
                Err(_) => {
                    ok = false;
                    match LinkTrig::sigma(&geom, &self.q_valid) {
                        Ok(trig) => (trig, self.q_valid),
                        Err(_) => (LinkTrig::from_angles(&r.qp), Vec2::new(r.qp[0], r.qp[1])),
                    }
                }
            };
            self.law_at_trig(&trig, &q_used, &v, &r, &self.theta_hat)
        } else {
            let qp = match geom.sigma(&p) {
                Ok(qp) => qp,
                Err(_) => {
                    ok = false;
                    geom.sigma(&self.q_valid).unwrap_or(r.qp)
                }
            };
            self.law_at_reference(&qp, &v, &r, &self.theta_hat)
        };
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

/// Most samples one step of [`SampledController::advance`] may take.
pub const MAX_SAMPLES_PER_STEP: f64 = 1e7;
/// A step spanning more samples than this has a [`SampledController::step_warning`].
pub const LONG_STEP_SAMPLES: f64 = 1e5;

/// Why [`SampledController::advance`] refused or stopped a step.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The step of `h` (s) would take `n` > [`MAX_SAMPLES_PER_STEP`] samples of `ts`.
    TooManySamples { h: f64, n: f64, ts: f64 },
    /// The law produced a non-finite voltage or torque at the sample at `t` from the measurement `q`.
    NonFinite { t: f64, q: Vec2 },
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::TooManySamples { h, n, ts } => write!(
                f,
                "communicationStepSize = {h} s would take {n:e} samples of Ts = {ts} s (at most {MAX_SAMPLES_PER_STEP:e} per step)"
            ),
            StepError::NonFinite { t, q } => write!(
                f,
                "the control law produced a non-finite output at t = {t} s (q1 = {}, q2 = {} rad): check gains and Theta",
                q[0], q[1]
            ),
        }
    }
}
impl std::error::Error for StepError {}

/// The sampling schedule under communication steps (a co-simulation master's doStep). Sample k is
/// due at t_k = t_0 + k T_s (by multiplication, never accumulated); its trajectory time is k T_s.
///
/// At a communication point t with a sample due (|t_k - t| ≤ 1e-6 T_s), the outputs are those of
/// sample k ([`SampledController::preview`]): with `computation_delay` d ≥ 1 the output computed
/// from the measurement of sample k - d (a function of the controller's state: no direct
/// feedthrough); with d = 0 the one computed from the measurement present at t (direct
/// feedthrough). The step from t to t + h ([`SampledController::advance`]) commits every sample
/// with t_k in [t, t + h) with the measurement held over the step (zero-order hold); a sample on
/// t + h is left to the next communication point, where a new measurement arrives. With h = T_s
/// each step commits exactly one sample; with h = n T_s the n - 1 inner samples see the held
/// measurement (the velocity filter then decays); with a non-multiple h the samples inside the step
/// are taken at their own t_k and the outputs after the step are those of the last committed sample
/// (held), unless a sample is due exactly at t + h. A step of more than [`MAX_SAMPLES_PER_STEP`]
/// samples is refused.
impl SampledController {
    /// Starts the schedule at `t0` (the experiment's start time; 0 unless set).
    pub fn set_start_time(&mut self, t0: f64) {
        self.t0 = t0;
    }
    /// t_k of sample `k` (s).
    #[inline]
    pub fn sample_time(&self, k: u64) -> f64 {
        self.t0 + k as f64 * self.config.ts
    }
    /// How far from a communication point `t` a sample still counts as due there.
    #[inline]
    fn tolerance(&self, t: f64) -> f64 {
        1e-6 * self.config.ts + 16.0 * f64::EPSILON * t.abs()
    }
    /// The samples a step to `end` takes (rounded up).
    #[inline]
    pub fn samples_until(&self, end: f64) -> f64 {
        ((end - self.sample_time(self.k)) / self.config.ts).ceil()
    }
    /// The outputs of the sample due at `t` with the measurement `q`, if one is due there (the
    /// outputs at a communication point before the step that commits it), computed without
    /// changing the controller (those [`SampledController::sample`] would return).
    #[inline]
    pub fn preview(&self, t: f64, q: Vec2) -> Option<ControllerOutput> {
        ((self.sample_time(self.k) - t).abs() <= self.tolerance(t)).then(|| self.compute(q, true).applied)
    }
    /// The step from `t` to `t + h` with the measurement `q` held: commits every sample with t_k in
    /// [t, t + h), each passed to `commit`.
    pub fn advance(
        &mut self,
        t: f64,
        h: f64,
        q: Vec2,
        mut commit: impl FnMut(&ControllerOutput),
    ) -> Result<(), StepError> {
        let end = t + h;
        let tol = self.tolerance(end);
        let n = self.samples_until(end);
        if n > MAX_SAMPLES_PER_STEP {
            return Err(StepError::TooManySamples { h, n, ts: self.config.ts });
        }
        while self.sample_time(self.k) < end - tol {
            let o = self.sample(q);
            if !(o.va.iter().chain(o.u.iter()).all(|x| x.is_finite())) {
                return Err(StepError::NonFinite { t: self.sample_time(self.k - 1), q });
            }
            commit(&o);
        }
        Ok(())
    }
    /// A warning for a step from `t` to `t + h` of more than [`LONG_STEP_SAMPLES`] samples (most
    /// likely a unit mistake), which is still taken.
    pub fn step_warning(&self, t: f64, h: f64) -> Option<String> {
        let n = self.samples_until(t + h);
        (n > LONG_STEP_SAMPLES && n <= MAX_SAMPLES_PER_STEP).then(|| {
            format!(
                "communicationStepSize = {h} s spans {n:e} samples of Ts = {} s (more than {LONG_STEP_SAMPLES:e}): for a sampled controller this is most likely a unit mistake; the step is taken",
                self.config.ts
            )
        })
    }
    /// Whether t_0 and the outputs the state holds (the last applied one and those pending) are
    /// finite, as those of a state this controller can have reached are.
    pub fn state_finite(&self) -> bool {
        self.t0.is_finite()
            && std::iter::once(&self.last).chain(self.pending()).all(|o| {
                let values = o.va.iter().chain(&o.u).chain(&o.qdot_est).chain(&o.theta_hat).chain([&o.v, &o.w]);
                values.into_iter().all(|x| x.is_finite())
            })
    }
    /// Refuses a saved state (an FMU state) that this controller with configuration `config`
    /// cannot have reached: another configuration, or non-finite values.
    pub fn check_saved(&self, config: &ControllerConfig) -> Result<(), String> {
        let (got, want) = (&self.config, config);
        if got != want {
            return Err(format!(
                "the controller snapshot's configuration (Vmax = {} V, Ts = {} s, ...) differs from the parameters (Vmax = {} V, Ts = {} s, ...)",
                got.motor.vmax, got.ts, want.motor.vmax, want.ts
            ));
        }
        if !self.state_finite() {
            return Err("the controller snapshot's start time, last or pending outputs are not finite".to_string());
        }
        Ok(())
    }
}

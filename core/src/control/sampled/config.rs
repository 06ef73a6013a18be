//! The configuration of the chapter-5 controller: the law, the task and its parameters, the gains
//! and the adaptation, the sampling (T_s, the computation delay, the velocity filter (5.1), the
//! encoder), the motor constants of (5.2), the backlash compensation of section 5.1, the
//! controller's kinematics and the real-time loop's implementation; and the checks of its values.

use serde::{Deserialize, Serialize};

use crate::control::laws::{self, BacksteppingGains, LawKind, PdGains};
use crate::control::noise::EncoderNoise;
use crate::control::trajectory::{Direction, Trajectory, TrajectoryError, DEFAULT_SINGULARITY_THRESHOLD};
use crate::physics::{Geometry, KinematicsError, RobotParams, Theta, CONFIG1_Q, CONFIG2_Q};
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
    pub(super) fn check(&self) -> Result<(), ControllerError> {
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

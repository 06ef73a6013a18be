//! The sampling schedule of the controller under a co-simulation master's communication steps:
//! which samples a step commits, the outputs at a communication point, and the refusals of steps
//! and saved states.

use crate::physics::Vec2;

use super::{ControllerConfig, ControllerOutput, FastPath, SampledController};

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
        ((self.sample_time(self.k) - t).abs() <= self.tolerance(t)).then(|| self.compute(q, &FastPath).applied)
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

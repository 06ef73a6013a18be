//! The DC gear-motor pair of section 5.1, equation (5.2), as a component with inputs armature
//! voltages Va1, Va2 (V) and link speeds w1, w2 (rad/s) and outputs joint torques tau1, tau2 (N·m)
//! and armature currents i1, i2 (A).
//!
//! Thesis model (the default): driver saturation |Va| ≤ Vmax, then
//! i = (Va - Ke G ω)/R, tau = G Kt i, i.e. tau = (G Kt/R)(Va - Ke G ω) (5.2).
//!
//! Options beyond the thesis (its "future work" 6.2), all off by default:
//! * armature inductance L: L di/dt = Va - R i - Ke G ω, integrated exactly over a step with Va, ω
//!   held (zero-order hold): i(t+h) = i∞ + (i - i∞) e^{-Rh/L}, i∞ = (Va - Ke G ω)/R; the output
//!   torque is that of the mean current over the next step of length `output_step` (s), so the
//!   model tends to (5.2) as L → 0 and is stable for every step;
//! * viscous friction b (N·m·s/rad, link side) and Coulomb friction Fc (N·m, smoothed by
//!   tanh(ω/ω_c)): tau = G Kt i - b ω - Fc tanh(ω/ω_c);
//! * the output mode ([`MotorOutputMode`]): `Direct` (the default) evaluates the torque at a
//!   communication point from the inputs present there (direct feedthrough, as (5.2) is
//!   algebraic); `State` reports the armature current of the state at the communication point,
//!   τ(t_k) = G K_t i(t_k) (minus friction at the speed held over the previous step), i.e. the
//!   electrical circuit as a state-space system without direct feedthrough. For L = 0 the current
//!   at t_k is the (5.2) current of the inputs held over [t_{k-1}, t_k). In `State` mode the torque
//!   applied over [t_k, t_{k+1}) does not depend on the inputs set at t_k, so a Jacobi master and a
//!   Gauss-Seidel master give the same signals (docs/control.md, "Timing");
//! * gear backlash as a voltage dead zone [v_minus, v_plus] per motor: the armature sees
//!   Va - v_plus above v_plus, Va - v_minus below v_minus and 0 in between. This is the model for
//!   which the compensation of section 5.1 (+0.05 V / +0.35 V above, -0.65 V below) is the exact
//!   inverse; a geometric gear-gap model would need the motor inertia and gear stiffness, which the
//!   thesis does not give.

use serde::{Deserialize, Serialize};
use std::fmt;

use crate::physics::Vec2;

/// Motor and driver constants of section 5.1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotorConstants {
    /// Gear ratio G = 99.
    pub g: f64,
    /// Torque constant K_t = 0.02282 N·m/A.
    pub kt: f64,
    /// Back-EMF constant K_e = 0.02282 V/(rad/s).
    pub ke: f64,
    /// Armature resistance R = 0.640 Ω.
    pub r: f64,
    /// Driver limit V_max = 15 V.
    pub vmax: f64,
}

impl Default for MotorConstants {
    fn default() -> Self {
        MotorConstants { g: 99.0, kt: 0.02282, ke: 0.02282, r: 0.640, vmax: 15.0 }
    }
}

impl MotorConstants {
    /// Armature voltage that produces torque u at link speed ω: the inverse of (5.2),
    /// Va = R u/(G Kt) + Ke G ω (no saturation).
    #[inline]
    pub fn voltage_for_torque(&self, u: f64, omega: f64) -> f64 {
        self.r * u / (self.g * self.kt) + self.ke * self.g * omega
    }
    /// Torque of (5.2) for an (already saturated) armature voltage.
    #[inline]
    pub fn torque_for_voltage(&self, va: f64, omega: f64) -> f64 {
        self.g * self.kt / self.r * (va - self.ke * self.g * omega)
    }
}

/// What the motor outputs at a communication point t_k.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MotorOutputMode {
    /// From the inputs (Va, ω) present at t_k: (5.2) for L = 0, the mean current over the next
    /// `output_step` for L > 0 (direct feedthrough; the thesis's model).
    Direct,
    /// From the state: the armature current i(t_k) (no direct feedthrough).
    State,
}

/// Motor-pair settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotorConfig {
    pub constants: MotorConstants,
    /// Output mode (default [`MotorOutputMode::Direct`]).
    pub output_mode: MotorOutputMode,
    /// Armature inductance L (H); 0 = the algebraic model (5.2).
    pub inductance: f64,
    /// Step length (s) over which the output torque averages the current when L > 0.
    pub output_step: f64,
    /// Viscous friction b per motor (N·m·s/rad at the link).
    pub viscous: [f64; 2],
    /// Coulomb friction Fc per motor (N·m at the link).
    pub coulomb: [f64; 2],
    /// Smoothing speed ω_c (rad/s) of the Coulomb term.
    pub coulomb_smoothing: f64,
    /// Backlash dead zone on/off.
    pub backlash: bool,
    /// Upper edge of the dead zone per motor (V).
    pub backlash_v_plus: [f64; 2],
    /// Lower edge of the dead zone per motor (V, negative).
    pub backlash_v_minus: [f64; 2],
}

impl Default for MotorConfig {
    fn default() -> Self {
        MotorConfig {
            constants: MotorConstants::default(),
            output_mode: MotorOutputMode::Direct,
            inductance: 0.0,
            output_step: 0.8e-3,
            viscous: [0.0; 2],
            coulomb: [0.0; 2],
            coulomb_smoothing: 1e-3,
            backlash: false,
            backlash_v_plus: [0.05, 0.35],
            backlash_v_minus: [-0.65, -0.65],
        }
    }
}

/// A motor configuration that [`MotorConfig::validate`] rejects, or a saved motor state that
/// [`DcMotors::validate`] rejects; the message names the parameter (by its name in the DcMotors
/// FMU) or the state, its value and the rule it breaks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MotorConfigError(pub String);

impl fmt::Display for MotorConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MotorConfigError {}

impl MotorConfig {
    /// Checks that every constant of (5.2) is > 0, that the output step is > 0 when L > 0, that
    /// the Coulomb smoothing speed is > 0 with Coulomb friction, and that each dead zone
    /// [v_minus, v_plus] is not empty.
    pub fn validate(&self) -> Result<(), MotorConfigError> {
        let k = &self.constants;
        for (name, x) in [("G", k.g), ("Kt", k.kt), ("Ke", k.ke), ("R", k.r), ("Vmax", k.vmax)] {
            if x <= 0.0 {
                return Err(MotorConfigError(format!("parameter {name} = {x} must be > 0")));
            }
        }
        if self.inductance > 0.0 && self.output_step <= 0.0 {
            return Err(MotorConfigError(format!(
                "parameter output_step = {} s must be > 0 when L > 0",
                self.output_step
            )));
        }
        if self.coulomb[0] + self.coulomb[1] > 0.0 && self.coulomb_smoothing <= 0.0 {
            return Err(MotorConfigError(format!(
                "parameter w_c = {} rad/s must be > 0 with Coulomb friction",
                self.coulomb_smoothing
            )));
        }
        for m in 0..2 {
            let (lo, hi) = (self.backlash_v_minus[m], self.backlash_v_plus[m]);
            if lo > hi {
                return Err(MotorConfigError(format!(
                    "parameters v_minus{0} = {lo} V > v_plus{0} = {hi} V: the dead zone is empty",
                    m + 1
                )));
            }
        }
        Ok(())
    }
}

/// Outputs of the motor pair.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct MotorOutput {
    /// Joint torques (N·m).
    pub tau: Vec2,
    /// Armature currents (A) (for L > 0: the mean over the next step).
    pub i: Vec2,
    /// Armature voltages after saturation and dead zone (V).
    pub va_effective: Vec2,
}

/// The DC motor pair with its state (the armature currents, used when L > 0 or in
/// [`MotorOutputMode::State`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DcMotors {
    pub config: MotorConfig,
    /// Armature currents at the current time (A).
    pub current: Vec2,
    /// The inputs (Va, ω) held over the last step (or those of the initialization): the voltage
    /// and the friction speed of [`MotorOutputMode::State`].
    pub held: [Vec2; 2],
}

impl DcMotors {
    pub fn new(config: MotorConfig) -> Self {
        DcMotors { config, current: Vec2::zeros(), held: [Vec2::zeros(); 2] }
    }

    /// Refuses a saved motor state that does not belong to `cfg` (a validated configuration, so
    /// Vmax > 0 and the saturation is well defined) or whose armature currents or held inputs are
    /// not finite; the message says which.
    pub fn validate(&self, cfg: &MotorConfig) -> Result<(), MotorConfigError> {
        let (mine, k) = (&self.config.constants, &cfg.constants);
        if self.config != *cfg {
            return Err(MotorConfigError(format!(
                "the motor snapshot's configuration (Vmax = {} V, G = {}, R = {} Ohm, ...) differs from the parameters (Vmax = {} V, G = {}, R = {} Ohm, ...)",
                mine.vmax, mine.g, mine.r, k.vmax, k.g, k.r
            )));
        }
        if !self.current.iter().all(|x| x.is_finite()) {
            return Err(MotorConfigError(format!(
                "the motor snapshot's currents ({}, {}) A are not finite",
                self.current[0], self.current[1]
            )));
        }
        if !self.held.iter().all(|v| v.iter().all(|x| x.is_finite())) {
            return Err(MotorConfigError(format!(
                "the motor snapshot's held inputs (Va = {:?} V, w = {:?} rad/s) are not finite",
                self.held[0], self.held[1]
            )));
        }
        Ok(())
    }

    /// Voltage reaching the armature: saturation at ±Vmax, then the optional dead zone.
    #[inline]
    pub fn effective_voltage(&self, va: f64, motor: usize) -> f64 {
        let c = &self.config;
        let v = va.clamp(-c.constants.vmax, c.constants.vmax);
        if !c.backlash {
            return v;
        }
        let (lo, hi) = (c.backlash_v_minus[motor], c.backlash_v_plus[motor]);
        if v > hi {
            v - hi
        } else if v < lo {
            v - lo
        } else {
            0.0
        }
    }

    /// d[`DcMotors::effective_voltage`]/d va: 1 on its linear pieces, 0 where the driver saturates
    /// and inside the dead zone. At a kink (|va| = Vmax, v = v_plus, v = v_minus) the two one-sided
    /// derivatives are 1 and 0; this returns 0, the derivative of the flat piece, which is also
    /// the branch `effective_voltage` evaluates there (the clamp returns ±Vmax, the dead zone 0
    /// at its edges). NaN for NaN va.
    #[inline]
    pub fn effective_voltage_slope(&self, va: f64, motor: usize) -> f64 {
        let c = &self.config;
        if va.is_nan() {
            return f64::NAN;
        }
        if va.abs() >= c.constants.vmax {
            return 0.0;
        }
        if c.backlash && (c.backlash_v_minus[motor]..=c.backlash_v_plus[motor]).contains(&va) {
            return 0.0;
        }
        1.0
    }

    /// Sets the state consistently with (5.2) for inputs (va, w) (the algebraic current).
    pub fn initialize(&mut self, va: Vec2, w: Vec2) {
        let k = &self.config.constants;
        for m in 0..2 {
            self.current[m] = (self.effective_voltage(va[m], m) - k.ke * k.g * w[m]) / k.r;
        }
        self.held = [va, w];
    }

    /// Outputs for inputs (va, w) at the current state (in [`MotorOutputMode::State`] the inputs
    /// are not used: the current state and the inputs held over the last step).
    #[inline]
    pub fn output(&self, va: Vec2, w: Vec2) -> MotorOutput {
        let c = &self.config;
        let k = &c.constants;
        let mut out = MotorOutput::default();
        if c.output_mode == MotorOutputMode::State {
            let [va, w] = self.held;
            for m in 0..2 {
                let friction = c.viscous[m] * w[m] + c.coulomb[m] * (w[m] / c.coulomb_smoothing).tanh();
                out.tau[m] = k.g * k.kt * self.current[m] - friction;
                out.i[m] = self.current[m];
                out.va_effective[m] = self.effective_voltage(va[m], m);
            }
            return out;
        }
        for m in 0..2 {
            let v = self.effective_voltage(va[m], m);
            let i_inf = (v - k.ke * k.g * w[m]) / k.r;
            let i = if c.inductance > 0.0 {
                let x = k.r * c.output_step / c.inductance;
                // Mean of i∞ + (i0 - i∞) e^{-R s/L} over s ∈ [0, h]; (1 - e^{-x})/x → 1 as x → 0.
                let f = if x < 1e-8 { 1.0 - 0.5 * x } else { -(-x).exp_m1() / x };
                i_inf + (self.current[m] - i_inf) * f
            } else {
                i_inf
            };
            let friction = c.viscous[m] * w[m] + c.coulomb[m] * (w[m] / c.coulomb_smoothing).tanh();
            out.tau[m] = k.g * k.kt * i - friction;
            out.i[m] = i;
            out.va_effective[m] = v;
        }
        out
    }

    /// Advances the currents from t to t + h with (va, w) held (exact for L > 0).
    #[inline]
    pub fn step(&mut self, va: Vec2, w: Vec2, h: f64) {
        let c = self.config;
        let k = &c.constants;
        for m in 0..2 {
            let v = self.effective_voltage(va[m], m);
            let i_inf = (v - k.ke * k.g * w[m]) / k.r;
            self.current[m] = if c.inductance > 0.0 {
                i_inf + (self.current[m] - i_inf) * (-k.r * h / c.inductance).exp()
            } else {
                i_inf
            };
        }
        self.held = [va, w];
    }
}

/// The motor pair as a Model Exchange component at one instant: the state derivative of the
/// armature circuit L di/dt = Va_eff - R i - Ke G ω (L > 0), the outputs τ and i, and their exact
/// Jacobians ([`DcMotors::sensitivity`]). The two motors are decoupled, so every Jacobian is
/// diagonal; entry m of each array is the derivative of motor m's quantity with respect to
/// motor m's variable (the off-diagonal entries are zero). The kinks of the saturation and the
/// dead zone follow [`DcMotors::effective_voltage_slope`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorSensitivity {
    /// di/dt (A/s) for L > 0; zero for L = 0, where the motors have no states.
    pub didt: [f64; 2],
    /// Its partials: -R/L by i, slope/L by Va, -Ke G/L by ω (all zero for L = 0).
    pub d_didt: MotorPartials,
    /// Current output i (A): the state for L > 0, the (5.2) current (Va_eff - Ke G ω)/R for L = 0.
    pub current: [f64; 2],
    pub d_current: MotorPartials,
    /// Torque output τ = G Kt i - b ω - Fc tanh(ω/ω_c) (N·m) with the current output i.
    pub tau: [f64; 2],
    pub d_tau: MotorPartials,
}

/// The diagonals of the partial derivatives of one quantity of [`MotorSensitivity`]: entry m is
/// ∂(quantity of motor m)/∂(variable of motor m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorPartials {
    /// By the armature current i_m (the state, L > 0).
    pub di: [f64; 2],
    /// By the voltage command Va_m.
    pub dva: [f64; 2],
    /// By the link speed ω_m.
    pub dw: [f64; 2],
}

impl DcMotors {
    /// The Model Exchange view at the state `self.current` (used for L > 0) and inputs (va, w).
    /// For L = 0 the values equal those of [`DcMotors::output`] in [`MotorOutputMode::Direct`];
    /// for L > 0 the torque is that of the state current, as [`DcMotors::output`] reports it in
    /// [`MotorOutputMode::State`] with the inputs held.
    pub fn sensitivity(&self, va: Vec2, w: Vec2) -> MotorSensitivity {
        let c = &self.config;
        let k = &c.constants;
        let mut s = MotorSensitivity::default();
        for m in 0..2 {
            let v = self.effective_voltage(va[m], m);
            let slope = self.effective_voltage_slope(va[m], m);
            let emf = k.ke * k.g;
            if c.inductance > 0.0 {
                let l = c.inductance;
                s.didt[m] = (v - emf * w[m] - k.r * self.current[m]) / l;
                s.d_didt.di[m] = -k.r / l;
                s.d_didt.dva[m] = slope / l;
                s.d_didt.dw[m] = -emf / l;
                s.current[m] = self.current[m];
                s.d_current.di[m] = 1.0;
            } else {
                s.current[m] = (v - emf * w[m]) / k.r;
                s.d_current.dva[m] = slope / k.r;
                s.d_current.dw[m] = -emf / k.r;
            }
            let th = (w[m] / c.coulomb_smoothing).tanh();
            let friction = c.viscous[m] * w[m] + c.coulomb[m] * th;
            // d tanh(ω/ω_c)/dω = (1 - tanh²)/ω_c; ω_c may be 0 when there is no Coulomb friction.
            let dcoulomb = if c.coulomb[m] == 0.0 { 0.0 } else { c.coulomb[m] * (1.0 - th * th) / c.coulomb_smoothing };
            let dfriction_dw = c.viscous[m] + dcoulomb;
            let gain = k.g * k.kt;
            s.tau[m] = gain * s.current[m] - friction;
            s.d_tau.di[m] = gain * s.d_current.di[m];
            s.d_tau.dva[m] = gain * s.d_current.dva[m];
            s.d_tau.dw[m] = gain * s.d_current.dw[m] - dfriction_dw;
        }
        s
    }
}

//! Shared scenarios (a)-(d) of the plant tests: motor model (5.2), input sequences, a runner
//! that records the trajectory, the work done by the motors and the constraint residuals; the
//! drive-train cases and the motor configuration with every term on that several tests (and the
//! sensitivity benchmark) use.
#![allow(dead_code)]

use fivebar_core::physics::{DriveTrain, Friction, Gear, RobotParams, Vec2, Vec4, CONFIG1_Q};
use fivebar_core::plant::motor::MotorConfig;
use fivebar_core::plant::{new_plant, Formulation, Plant, PlantConfig, PlantError, PlantOutput};

/// Sampling period of the experiments (section 5.1): 0.8 ms.
pub const H: f64 = 0.8e-3;
/// Gear ratio, torque constant (N·m/A), back-EMF constant (V·s/rad), armature resistance (Ω) of (5.2).
pub const GEAR: f64 = 99.0;
pub const KT: f64 = 0.02282;
pub const KE: f64 = 0.02282;
pub const R: f64 = 0.640;

/// Damping of a short-circuited motor, u = -b q̇ with b = G² Kt Ke / R.
pub fn short_circuit_damping() -> f64 {
    GEAR * GEAR * KT * KE / R
}

/// (5.2): joint torque from armature voltage and joint (gear shaft) rate.
pub fn motor_torque(va: Vec2, omega: Vec2) -> Vec2 {
    (va - omega * (KE * GEAR)) * (GEAR * KT / R)
}

/// The drive train with `friction` alone, with the gear play `gear` alone, and with both, each
/// with its name.
pub fn drive_train_cases(friction: Friction, gear: Gear) -> [(&'static str, DriveTrain); 3] {
    [
        ("friction", DriveTrain { friction, ..DriveTrain::default() }),
        ("gear play", DriveTrain { gear, ..DriveTrain::default() }),
        ("both", DriveTrain { friction, gear }),
    ]
}

/// The gear play of the drive-train tests: total play `backlash` (rad) at links 1, 2, contact
/// stiffness k = 2000 N·m/rad, damping d = 5 N·m·s/rad, motor-side inertias J_m = 0.05, 0.04 kg·m².
pub fn gear_play(backlash: [f64; 2]) -> Gear {
    Gear { backlash, stiffness: 2000.0, damping: 5.0, motor_inertia: [0.05, 0.04] }
}

/// The DC motors of the thesis (5.2) with every term of the motor model on: armature inductance
/// 0.5 mH, viscous and (smoothed) Coulomb friction, backlash.
pub fn motors_with_inductance_friction_and_backlash() -> MotorConfig {
    MotorConfig {
        inductance: 5e-4,
        viscous: [0.02, 0.03],
        coulomb: [0.1, 0.05],
        coulomb_smoothing: 0.5,
        backlash: true,
        ..MotorConfig::default()
    }
}

/// Deterministic 64-bit LCG (Knuth's MMIX constants).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scenario {
    /// (a) motors short-circuited: Va = 0, u = -b q̇.
    ShortCircuit,
    /// (b) Va = (2 sin πt, 2 cos πt) V through (5.2).
    Sine,
    /// (c) uniformly random Va in [-amp, amp] V, each held 0.8 ms, through (5.2).
    Random { seed: u64, amp: f64 },
    /// (d) free fall, u = 0.
    FreeFall,
}

impl Scenario {
    pub fn name(&self) -> &'static str {
        match self {
            Scenario::ShortCircuit => "(a) short circuit",
            Scenario::Sine => "(b) sine voltages",
            Scenario::Random { .. } => "(c) random voltages",
            Scenario::FreeFall => "(d) free fall",
        }
    }
}

pub const ALL: [Scenario; 4] =
    [Scenario::ShortCircuit, Scenario::Sine, Scenario::Random { seed: 0x5eed_2024, amp: 3.0 }, Scenario::FreeFall];

/// Input generator: the torque of the step starting at `out` (zero-order hold).
pub struct Inputs {
    pub scenario: Scenario,
    rng: Lcg,
}
impl Inputs {
    pub fn new(scenario: Scenario) -> Self {
        let seed = if let Scenario::Random { seed, .. } = scenario { seed } else { 1 };
        Inputs { scenario, rng: Lcg(seed) }
    }
    pub fn torque(&mut self, out: &PlantOutput) -> Vec2 {
        // The back EMF of (5.2) is the motor's: the motor-side rate (= q̇1, q̇2 without gear play).
        let omega = out.motor_qd;
        let t = out.t;
        match self.scenario {
            Scenario::ShortCircuit => motor_torque(Vec2::zeros(), omega),
            Scenario::Sine => {
                let w = std::f64::consts::PI * t;
                motor_torque(Vec2::new(2.0 * w.sin(), 2.0 * w.cos()), omega)
            }
            Scenario::Random { amp, .. } => {
                let va = Vec2::new(amp * (2.0 * self.rng.next_f64() - 1.0), amp * (2.0 * self.rng.next_f64() - 1.0));
                motor_torque(va, omega)
            }
            Scenario::FreeFall => Vec2::zeros(),
        }
    }
}

/// A recorded run.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    pub out: Vec<PlantOutput>,
    /// Work done by the joint torques since t = 0, ∫ (q̇1 u1 + q̇2 u2) dt, at each sample. Exact
    /// under zero-order hold: Σ u·(q(t_k+1) - q(t_k)).
    pub work: Vec<f64>,
    pub error: Option<PlantError>,
}

impl Trace {
    pub fn last(&self) -> &PlantOutput {
        self.out.last().unwrap()
    }
    /// max over samples of |E(t) - E(0) - W(t)| / scale.
    pub fn max_energy_balance_error(&self) -> f64 {
        let e0 = self.out[0].energy;
        self.out.iter().zip(&self.work).map(|(o, w)| (o.energy - e0 - w).abs()).fold(0.0, f64::max)
    }
    pub fn max_phi(&self) -> f64 {
        self.out.iter().map(|o| o.phi_norm).fold(0.0, f64::max)
    }
    pub fn max_phi_dot(&self) -> f64 {
        self.out.iter().map(|o| o.phi_dot_norm).fold(0.0, f64::max)
    }
    pub fn min_measure(&self) -> f64 {
        self.out.iter().map(|o| o.singularity.abs()).fold(f64::INFINITY, f64::min)
    }
}

pub fn config(formulation: Formulation, params: RobotParams, rtol: f64, atol: f64) -> PlantConfig {
    PlantConfig { params, formulation, rtol, atol, ..PlantConfig::default() }
}

pub fn config1() -> Vec2 {
    Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1])
}

/// Runs `scenario` from rest at Configuration 1 for `t_end` seconds in steps of 0.8 ms, or until
/// |sin(q1+q3-q2-q4)| ≤ `stop_measure`; a plant error ends the run and is stored.
pub fn run(cfg: PlantConfig, scenario: Scenario, t_end: f64, stop_measure: f64) -> Trace {
    let mut plant = new_plant(cfg, config1(), Vec2::zeros()).expect("plant");
    run_plant(plant.as_mut(), scenario, t_end, stop_measure)
}

pub fn run_plant(plant: &mut dyn Plant, scenario: Scenario, t_end: f64, stop_measure: f64) -> Trace {
    let mut inputs = Inputs::new(scenario);
    let mut tr = Trace::default();
    let mut out = plant.output();
    tr.out.push(out);
    tr.work.push(0.0);
    let n = (t_end / H).round() as usize;
    for _ in 0..n {
        if out.singularity.abs() <= stop_measure {
            break;
        }
        let u = inputs.torque(&out);
        if let Err(e) = plant.step(u, H) {
            tr.error = Some(e);
            break;
        }
        let new = plant.output();
        let w = tr.work.last().unwrap() + u[0] * (new.q[0] - out.q[0]) + u[1] * (new.q[1] - out.q[1]);
        out = new;
        tr.out.push(out);
        tr.work.push(w);
    }
    tr
}

/// max_k max_i |q_i^A(t_k) - q_i^B(t_k)| over the common samples.
pub fn max_q_diff(a: &Trace, b: &Trace) -> f64 {
    a.out.iter().zip(&b.out).map(|(x, y)| (x.q - y.q).abs().max()).fold(0.0, f64::max)
}

pub fn q_of(o: &PlantOutput) -> Vec4 {
    o.q
}

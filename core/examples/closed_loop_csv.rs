//! The Rust twin of the fmpy closed loop (scripts/cosim.py): the sampled chapter-5 controller,
//! the DC motors and the SUNDIALS plant (the same code the FMUs wrap) in
//! `closed_loop::run_sampled`, written as CSV. python/tests/test_rust_twin.py runs the same case
//! through the FMUs and compares the two trajectories to 1e-9.
//!
//! Usage: cargo run --release -p fivebar-core --example closed_loop_csv -- [--law ABS|BS|APD|PD]
//!        [--task circle|line|square|setpoint] [--radius R] [--frequency F] [--load GRAMS]
//!        [--formulation 1|2|3] [--duration S] [--deadzone] [--delay D] [--motor-state] [--out FILE]
//! Defaults: ABS, circle r = 0.15 m, f = 0.1 Hz, 100 g, GGL (1), one period, no dead zone, the
//! controller's default computation delay, the motor's direct output mode, stdout.
//! `--delay D` sets the controller's computation_delay; `--motor-state` the motor's
//! MotorOutputMode::State (the master-independent loop of docs/control.md).
//! The controller has the FMUs' defaults (section 5.3; section 5.2 gains for the set point), the
//! plant the FMU's defaults (rtol 1e-8, atol 1e-10), the robot starts at rest at q_d(0).

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::{StartState, Trajectory};
use fivebar_core::physics::{RobotParams, CONFIG1_Q};
use fivebar_core::plant::motor::{DcMotors, MotorConfig, MotorOutputMode};
use fivebar_core::plant::{new_plant, Formulation, PlantConfig};
use fivebar_core::sim::closed_loop::run_sampled;

#[path = "common/args.rs"]
mod args;

const OPTS: &[args::Opt] = &[
    args::opt("--law", "ABS|BS|APD|PD", "control law (default ABS)"),
    args::opt("--task", "circle|line|square|setpoint", "task (default circle)"),
    args::opt("--radius", "M", "circle radius r (m, default 0.15)"),
    args::opt("--frequency", "HZ", "circle frequency f (Hz, default 0.1)"),
    args::opt("--load", "G", "load at the end effector (g, default 100)"),
    args::opt("--formulation", "1|2|3", "plant formulation: 1 GGL DAE, 2 index-1 DAE, 3 reduced ODE (default 1)"),
    args::opt("--duration", "S", "simulated time (s, default one period of the task)"),
    args::flag("--deadzone", "the motor's backlash voltage dead zone (the compensation of section 5.1 inverts it)"),
    args::opt("--delay", "D", "the controller's computation_delay (samples; default the controller's, 1)"),
    args::flag("--motor-state", "the motor's state output mode (MotorOutputMode::State)"),
    args::opt("--out", "FILE", "the CSV (default stdout)"),
];

fn main() {
    let cli = args::parse(
        "closed_loop_csv",
        "The Rust twin of the fmpy closed loop (scripts/cosim.py), written as CSV.",
        OPTS,
    );
    let laws: Vec<(&str, LawKind)> = LawKind::ALL.iter().map(|k| (k.short(), *k)).collect();
    let law = cli.choice("--law", &laws).unwrap_or(LawKind::AdaptiveBackstepping);
    let task = cli
        .choice("--task", &[("circle", "circle"), ("line", "line"), ("square", "square"), ("setpoint", "setpoint")])
        .unwrap_or("circle")
        .to_string();
    let (r, f, load_g): (f64, f64, f64) =
        (cli.get_or("--radius", 0.15), cli.get_or("--frequency", 0.1), cli.get_or("--load", 100.0));
    let formulation: i32 = cli.choice("--formulation", &[("1", 1), ("2", 2), ("3", 3)]).unwrap_or(1);
    let duration: Option<f64> = cli.get("--duration");
    let deadzone = cli.flag("--deadzone");
    let delay: Option<i32> = cli.get("--delay");
    let motor_state = cli.flag("--motor-state");
    let out: Option<String> = cli.str("--out").map(str::to_string);
    let traj = match task.as_str() {
        "circle" => Trajectory::circle(r, f),
        "line" => Trajectory::thesis_line(),
        "square" => Trajectory::thesis_square(),
        "setpoint" => Trajectory::set_point_1_2_1(5.0),
        t => panic!("unknown task {t}"),
    };
    let mut cfg = if traj.is_set_point() {
        ControllerConfig::experiment_set_point(law)
    } else {
        ControllerConfig::experiment_tracking(law, traj)
    };
    if let Some(d) = delay {
        cfg.computation_delay = d;
    }
    let mut ctl = SampledController::new(cfg).expect("controller");
    let params = RobotParams::thesis().with_load(load_g * 1e-3);
    let (q0, qd0) = traj.initial_state(&params.geometry(), StartState::AtRest, CONFIG1_Q).expect("initial state");
    let pc = PlantConfig {
        params,
        formulation: Formulation::from_code(formulation).expect("formulation 1, 2 or 3"),
        ..Default::default()
    };
    let mut plant = new_plant(pc, q0, qd0).expect("plant");
    let output_mode = if motor_state { MotorOutputMode::State } else { MotorOutputMode::Direct };
    let mut motor = DcMotors::new(MotorConfig { backlash: deadzone, output_mode, ..Default::default() });
    // the motor starts from the controller's first output and the plant's start speed, as the
    // FMU loops initialize it
    motor.initialize(ctl.clone().sample(q0).va, qd0);
    let n = (duration.unwrap_or_else(|| traj.nominal_duration()) / ctl.config.ts).round() as usize;
    let s = run_sampled(plant.as_mut(), &mut ctl, &mut motor, n).expect("closed loop");
    match out {
        Some(p) => std::fs::write(&p, s.to_csv()).expect("write csv"),
        None => print!("{}", s.to_csv()),
    }
}

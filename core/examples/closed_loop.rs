//! The sampled closed loop in Rust (controller → DC motors → plant at T_s = 0.8 ms), for the
//! performance figures of docs/performance.md and for cross-checks against the fmpy loop and the Python peer.
//!
//! ```text
//! cargo run --release -p fivebar-core --example closed_loop -- \
//!     [--law abs|bs|apd|pd] [--task setpoint|circle|line|square] [--radius 0.2] [--frequency 0.2]
//!     [--load 0 (g)] [--formulation ggl|index1|ode] [--duration 20] [--counts 99000] [--repeat 1]
//!     [--csv out.csv] [--rtol 1e-8] [--atol 1e-10]
//! ```
//! Prints the wall time per run (median of `--repeat` runs), µs per sample, the thesis's error
//! norms and the plant's solver statistics per sample.

use std::time::Instant;

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::{StartState, Trajectory};
use fivebar_core::physics::{RobotParams, CONFIG1_Q};
use fivebar_core::plant::motor::{DcMotors, MotorConfig};
use fivebar_core::plant::{new_plant, Formulation, PlantConfig};
use fivebar_core::sim::closed_loop::run_sampled;

#[path = "common/args.rs"]
mod args;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

const OPTS: &[args::Opt] = &[
    args::opt("--law", "abs|bs|apd|pd", "control law (default abs)"),
    args::opt("--task", "setpoint|circle|line|square", "task (default circle)"),
    args::opt("--radius", "M", "circle radius r (m, default 0.2)"),
    args::opt("--frequency", "HZ", "circle frequency f (Hz, default 0.2)"),
    args::opt("--load", "G", "load at the end effector (g, as every other tool; default 0)"),
    args::opt("--formulation", "ggl|index1|ode", "plant formulation (default ggl; also 1, 2, 3)"),
    args::opt("--duration", "S", "simulated time (s, default 20)"),
    args::opt("--counts", "N", "encoder counts per link revolution (default 99000; 0 = no quantization)"),
    args::opt("--repeat", "N", "runs; the wall time is their median (default 1)"),
    args::opt("--csv", "FILE", "write the run's samples as CSV"),
    args::opt("--rtol", "R", "plant relative tolerance (default the FMU's, 1e-8)"),
    args::opt("--atol", "A", "plant absolute tolerance (default the FMU's, 1e-10)"),
];

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let cli = args::parse(
        "closed_loop",
        "The sampled closed loop in Rust (controller -> DC motors -> plant at Ts = 0.8 ms): wall time, norms, solver statistics.",
        OPTS,
    );
    let law = cli
        .choice(
            "--law",
            &[
                ("abs", LawKind::AdaptiveBackstepping),
                ("bs", LawKind::Backstepping),
                ("apd", LawKind::AdaptivePd),
                ("pd", LawKind::Pd),
            ],
        )
        .unwrap_or(LawKind::AdaptiveBackstepping);
    let task = cli
        .choice("--task", &[("setpoint", "setpoint"), ("circle", "circle"), ("line", "line"), ("square", "square")])
        .unwrap_or("circle")
        .to_string();
    let (r, f): (f64, f64) = (cli.get_or("--radius", 0.2), cli.get_or("--frequency", 0.2));
    let load_g: f64 = cli.get_or("--load", 0.0);
    let duration: f64 = cli.get_or("--duration", 20.0);
    let counts: f64 = cli.get_or("--counts", 99_000.0);
    let repeat: usize = cli.get_or("--repeat", 1);
    let csv: Option<String> = cli.str("--csv").map(str::to_string);
    let rtol: f64 = cli.get_or("--rtol", PlantConfig::default().rtol);
    let atol: f64 = cli.get_or("--atol", PlantConfig::default().atol);
    let formulation = cli
        .choice(
            "--formulation",
            &[
                ("ggl", Formulation::Ggl),
                ("1", Formulation::Ggl),
                ("index1", Formulation::Index1),
                ("2", Formulation::Index1),
                ("ode", Formulation::ReducedOde),
                ("3", Formulation::ReducedOde),
            ],
        )
        .unwrap_or(Formulation::Ggl);
    if !(load_g >= 0.0 && load_g.is_finite() && duration > 0.0 && duration.is_finite()) {
        cli.fail(&format!("--load {load_g} g must be >= 0 and --duration {duration} s positive"));
    }
    let load = load_g * 1e-3;
    let trajectory = match task.as_str() {
        "setpoint" => Trajectory::set_point_1_2_1(duration / 2.0),
        "circle" => Trajectory::circle(r, f),
        "line" => Trajectory::thesis_line(),
        "square" => Trajectory::thesis_square(),
        other => return Err(format!("unknown task {other}").into()),
    };
    let mut cc = if task == "setpoint" {
        ControllerConfig::experiment_set_point(law)
    } else {
        ControllerConfig::experiment_tracking(law, trajectory)
    };
    cc.counts_per_rev = counts;
    let params = RobotParams::thesis().with_load(load);
    let pc = PlantConfig { params, formulation, rtol, atol, ..Default::default() };
    let n = (duration / cc.ts).round() as usize;
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeat.max(1) {
        let mut controller = SampledController::new(cc.clone())?;
        let (q0, qd0) = controller.trajectory().initial_state(&cc.geometry(), StartState::AtRest, CONFIG1_Q)?;
        let t0 = Instant::now();
        let mut plant = new_plant(pc, q0, qd0)?;
        let mut motor = DcMotors::new(MotorConfig::default());
        let series = run_sampled(plant.as_mut(), &mut controller, &mut motor, n)?;
        times.push(t0.elapsed().as_secs_f64());
        last = Some((series, plant.stats()));
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let wall = times[times.len() / 2];
    let (series, stats) = last.unwrap();
    let norms = series.error_norms_deg(0.0, f64::INFINITY);
    println!(
        "rust closed loop: {} {task} ({formulation:?}), {n} samples = {duration} s simulated: {wall:.4} s wall (median of {}), {:.2} us per sample",
        law.short(),
        times.len(),
        wall / n as f64 * 1e6
    );
    println!(
        "plant per sample: {:.2} solver steps, {:.2} residual/rhs evaluations, {:.3} Jacobians",
        stats.steps as f64 / n as f64,
        stats.rhs_evals as f64 / n as f64,
        stats.jac_evals as f64 / n as f64
    );
    println!("error norms (deg): q1 {:.4}, q2 {:.4}, average {:.4}", norms[0], norms[1], 0.5 * (norms[0] + norms[1]));
    if let Some(path) = csv {
        std::fs::write(&path, series.to_csv())?;
        println!("wrote {path}");
    }
    Ok(())
}

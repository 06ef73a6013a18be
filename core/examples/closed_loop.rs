//! The sampled closed loop in Rust (controller → DC motors → plant at T_s = 0.8 ms), for the
//! performance figures of docs/performance.md and for cross-checks against the fmpy loop and the Python peer.
//!
//! ```text
//! cargo run --release -p fivebar-core --example closed_loop -- \
//!     [--law abs|bs|apd|pd] [--task setpoint|circle|line|square] [--radius 0.2] [--frequency 0.2]
//!     [--load 0.0] [--formulation ggl|index1|ode] [--duration 20] [--counts 99000] [--repeat 1]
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

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut law = LawKind::AdaptiveBackstepping;
    let mut task = "circle".to_string();
    let (mut r, mut f, mut load, mut duration, mut counts) = (0.2, 0.2, 0.0, 20.0, 99_000.0);
    let mut formulation = Formulation::Ggl;
    let mut repeat = 1usize;
    let mut csv: Option<String> = None;
    let (mut rtol, mut atol) = (PlantConfig::default().rtol, PlantConfig::default().atol);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < args.len() {
        let val = || args.get(i + 1).cloned().ok_or_else(|| format!("{} needs a value", args[i]));
        match args[i].as_str() {
            "--law" => {
                law = match val()?.to_lowercase().as_str() {
                    "abs" => LawKind::AdaptiveBackstepping,
                    "bs" => LawKind::Backstepping,
                    "apd" => LawKind::AdaptivePd,
                    "pd" => LawKind::Pd,
                    other => return Err(format!("unknown law {other} (abs, bs, apd, pd)").into()),
                }
            }
            "--task" => task = val()?,
            "--radius" => r = val()?.parse()?,
            "--frequency" => f = val()?.parse()?,
            "--load" => load = val()?.parse()?,
            "--duration" => duration = val()?.parse()?,
            "--counts" => counts = val()?.parse()?,
            "--repeat" => repeat = val()?.parse()?,
            "--csv" => csv = Some(val()?),
            "--rtol" => rtol = val()?.parse()?,
            "--atol" => atol = val()?.parse()?,
            "--formulation" => {
                formulation = match val()?.as_str() {
                    "ggl" | "1" => Formulation::Ggl,
                    "index1" | "2" => Formulation::Index1,
                    "ode" | "3" => Formulation::ReducedOde,
                    other => return Err(format!("unknown formulation {other} (ggl, index1, ode)").into()),
                }
            }
            other => return Err(format!("unknown option {other}").into()),
        }
        i += 2;
    }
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

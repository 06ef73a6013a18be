//! The native engine's closed loop without Python, for the figures of docs/performance.md
//! ("Native engine") and instruction counts against core/examples/closed_loop.rs: ABS on the
//! circle r = 0.2 m, f = 0.2 Hz, no load, the FMUs' defaults (the example's run).
//!
//! ```text
//! cargo run --release -p fivebar-native --example native_loop -- [--formulation ggl|index1|ode]
//!     [--duration 20] [--repeat 1]
//! ```
//! Prints the wall time per run (median of `--repeat`) and µs per sample.

use std::time::Instant;

use fivebar_native::{models_for, run, Job, Role, Value};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mut formulation, mut duration, mut repeat) = (1i64, 20.0f64, 1usize);
    let mut i = 0;
    while i + 1 < args.len() {
        match args[i].as_str() {
            "--formulation" => {
                formulation = match args[i + 1].as_str() {
                    "ggl" | "1" => 1,
                    "index1" | "2" => 2,
                    "ode" | "3" => 3,
                    other => panic!("unknown formulation {other} (ggl, index1, ode)"),
                }
            }
            "--duration" => duration = args[i + 1].parse().expect("--duration: a number"),
            "--repeat" => repeat = args[i + 1].parse().expect("--repeat: a count"),
            other => panic!("unknown option {other}"),
        }
        i += 2;
    }
    let id = |role: Role, k: usize| (models_for(role)[k].spec)().info.model_identifier;
    let mut job = Job::new(id(Role::Plant, 0), id(Role::Motor, 0), id(Role::Controller, 0));
    job.duration = duration;
    job.params.plant =
        vec![("formulation".into(), Value::Integer(formulation)), ("load_mass".into(), Value::Real(0.0))];
    job.params.controller = vec![
        ("task".into(), Value::Integer(2)),
        ("circle_r".into(), Value::Real(0.2)),
        ("circle_f".into(), Value::Real(0.2)),
    ];
    let mut walls = Vec::new();
    let mut steps = 0;
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        let out = run(&job).unwrap_or_else(|e| panic!("{e}"));
        walls.push(t0.elapsed().as_secs_f64());
        steps = out.steps;
    }
    walls.sort_by(f64::total_cmp);
    let w = walls[walls.len() / 2];
    println!(
        "native loop, {duration} s, formulation {formulation}: {w:.4} s wall per run ({:.2} us per sample)",
        1e6 * w / steps as f64
    );
}

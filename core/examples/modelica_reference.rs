//! Reference trajectories of the plant for the Modelica library's check (`scripts/modelica_check.py`):
//! one scenario of the plant tests (`core/tests/plant_common`, the same input generator, included
//! below) from rest at Configuration 1 in 0.8 ms zero-order-hold steps, written as CSV at full
//! precision (shortest round-trip decimal of every f64). The wall time of the stepping loop goes to
//! standard error as `wall_time_s=<seconds>`.
//!
//! Usage:
//! `cargo run --release -p fivebar-core --example modelica_reference -- --scenario free-fall
//!  [--formulation ggl|index1|ode] [--rtol 1e-12] [--atol 1e-14] [--t-end 2] [--stop-measure 0]
//!  [--out FILE]` (CSV to standard output without `--out`).
//! Scenarios: `free-fall` (d), `short-circuit` (a), `sine` (b).
#[path = "../tests/plant_common/mod.rs"]
mod plant_common;

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use fivebar_core::physics::{RobotParams, Vec2};
use fivebar_core::plant::{new_plant, Formulation, Plant, PlantConfig};
use plant_common::{config, config1, run_plant, Scenario};

struct Options {
    scenario: Scenario,
    formulation: Formulation,
    rtol: f64,
    atol: f64,
    t_end: f64,
    stop_measure: f64,
    out: Option<String>,
}

const USAGE: &str = "usage: modelica_reference --scenario free-fall|short-circuit|sine [--formulation ggl|index1|ode] [--rtol R] [--atol A] [--t-end T] [--stop-measure S] [--out FILE]";

fn number(flag: &str, value: &str) -> Result<f64, String> {
    match value.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("{flag} = {value:?} is not a finite number; {USAGE}")),
    }
}

#[path = "common/args.rs"]
mod args;

const OPTS: &[args::Opt] = &[
    args::opt("--scenario", "free-fall|short-circuit|sine", "the scenario (required)"),
    args::opt("--formulation", "ggl|index1|ode", "plant formulation (default ggl)"),
    args::opt("--rtol", "R", "relative tolerance (default 1e-12)"),
    args::opt("--atol", "A", "absolute tolerance (default 1e-14)"),
    args::opt("--t-end", "T", "simulated time (s, default 2)"),
    args::opt("--stop-measure", "S", "stop when |sin(q1+q3-q2-q4)| falls below S (default 0: never)"),
    args::opt("--out", "FILE", "the CSV (default stdout)"),
];

const ABOUT: &str = "The Rust plant on a scenario of the Modelica check (scripts/modelica_check.py), as CSV.";

/// `Ok(None)` for `--help`.
fn parse_args(argv: &[String]) -> Result<Option<Options>, String> {
    let Some(a) = args::try_parse("modelica_reference", ABOUT, OPTS, argv)? else { return Ok(None) };
    let mut o = Options {
        scenario: Scenario::FreeFall,
        formulation: Formulation::Ggl,
        rtol: 1e-12,
        atol: 1e-14,
        t_end: 2.0,
        stop_measure: 0.0,
        out: a.str("--out").map(str::to_string),
    };
    o.scenario = match a.str("--scenario") {
        Some("free-fall") => Scenario::FreeFall,
        Some("short-circuit") => Scenario::ShortCircuit,
        Some("sine") => Scenario::Sine,
        Some(other) => return Err(format!("--scenario = {other:?} is not one of free-fall, short-circuit, sine")),
        None => return Err(format!("--scenario is required; {USAGE}")),
    };
    o.formulation = match a.str("--formulation") {
        None | Some("ggl") => Formulation::Ggl,
        Some("index1") => Formulation::Index1,
        Some("ode") => Formulation::ReducedOde,
        Some(other) => return Err(format!("--formulation = {other:?} is not one of ggl, index1, ode")),
    };
    for (flag, slot) in [
        ("--rtol", &mut o.rtol),
        ("--atol", &mut o.atol),
        ("--t-end", &mut o.t_end),
        ("--stop-measure", &mut o.stop_measure),
    ] {
        if let Some(v) = a.str(flag) {
            *slot = number(flag, v)?;
        }
    }
    if o.t_end <= 0.0 {
        return Err(format!("--t-end = {} must be positive", o.t_end));
    }
    Ok(Some(o))
}

fn run(o: &Options) -> Result<(), String> {
    let cfg: PlantConfig = config(o.formulation, RobotParams::thesis(), o.rtol, o.atol);
    let mut plant: Box<dyn Plant> =
        new_plant(cfg, config1(), Vec2::zeros()).map_err(|e| format!("plant construction failed: {e}"))?;
    let start = Instant::now();
    let trace = run_plant(plant.as_mut(), o.scenario, o.t_end, o.stop_measure);
    let wall = start.elapsed().as_secs_f64();
    if let Some(e) = &trace.error {
        return Err(format!("{} stopped at t = {} s: {e}", o.scenario.name(), trace.last().t));
    }
    let mut text = String::from("t,q1,q2,q3,q4,qd1,qd2,qd3,qd4,x,y,energy,singularity,phi_norm\n");
    for s in &trace.out {
        let v = [
            s.t,
            s.q[0],
            s.q[1],
            s.q[2],
            s.q[3],
            s.qd[0],
            s.qd[1],
            s.qd[2],
            s.qd[3],
            s.ee[0],
            s.ee[1],
            s.energy,
            s.singularity,
            s.phi_norm,
        ];
        let row: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    match &o.out {
        Some(path) => std::fs::write(path, text).map_err(|e| format!("cannot write --out {path}: {e}"))?,
        None => std::io::stdout().write_all(text.as_bytes()).map_err(|e| format!("cannot write CSV: {e}"))?,
    }
    eprintln!("wall_time_s={wall:e}");
    Ok(())
}

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let parsed = match parse_args(&argv) {
        Ok(None) => {
            print!("{}", args::usage("modelica_reference", ABOUT, OPTS));
            return ExitCode::SUCCESS;
        }
        Ok(Some(o)) => Ok(o),
        Err(e) => Err(e),
    };
    match parsed.and_then(|o| run(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("modelica_reference: {e}");
            ExitCode::FAILURE
        }
    }
}

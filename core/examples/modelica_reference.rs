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

fn parse_args(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        scenario: Scenario::FreeFall,
        formulation: Formulation::Ggl,
        rtol: 1e-12,
        atol: 1e-14,
        t_end: 2.0,
        stop_measure: 0.0,
        out: None,
    };
    let mut scenario_given = false;
    let mut i = 0;
    while i < args.len() {
        let flag = args[i].as_str();
        let value = args.get(i + 1).ok_or_else(|| format!("{flag} needs a value; {USAGE}"))?;
        match flag {
            "--scenario" => {
                o.scenario = match value.as_str() {
                    "free-fall" => Scenario::FreeFall,
                    "short-circuit" => Scenario::ShortCircuit,
                    "sine" => Scenario::Sine,
                    other => {
                        return Err(format!("--scenario = {other:?} is not one of free-fall, short-circuit, sine"))
                    }
                };
                scenario_given = true;
            }
            "--formulation" => {
                o.formulation = match value.as_str() {
                    "ggl" => Formulation::Ggl,
                    "index1" => Formulation::Index1,
                    "ode" => Formulation::ReducedOde,
                    other => return Err(format!("--formulation = {other:?} is not one of ggl, index1, ode")),
                }
            }
            "--rtol" => o.rtol = number(flag, value)?,
            "--atol" => o.atol = number(flag, value)?,
            "--t-end" => o.t_end = number(flag, value)?,
            "--stop-measure" => o.stop_measure = number(flag, value)?,
            "--out" => o.out = Some(value.clone()),
            other => return Err(format!("unknown option {other:?}; {USAGE}")),
        }
        i += 2;
    }
    if !scenario_given {
        return Err(format!("--scenario is required; {USAGE}"));
    }
    if o.t_end <= 0.0 {
        return Err(format!("--t-end = {} must be positive", o.t_end));
    }
    Ok(o)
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
    let args: Vec<String> = std::env::args().skip(1).collect();
    match parse_args(&args).and_then(|o| run(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("modelica_reference: {e}");
            ExitCode::FAILURE
        }
    }
}

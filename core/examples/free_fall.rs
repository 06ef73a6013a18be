//! Demo (`scripts/run` until the FMUs exist): the five-bar falls from Configuration 1
//! (q1 = q2 = 90°, at rest, no torque) under gravity. The unreduced DAE (GGL, SUNDIALS IDA) and
//! the reduced ODE (2.8)-(2.10) (SUNDIALS ARKODE) are stepped side by side in 0.8 ms steps until
//! the ODE refuses to go on near the singular set sin(q1+q3-q2-q4) = 0; the DAE then falls on
//! through it.
//!
//! Usage: `cargo run --release -p fivebar-core --example free_fall -- [--rtol 1e-10] [--atol 1e-12]
//! [--duration 1]` (`--help` lists the options).
use fivebar_core::physics::{RobotParams, Vec2, CONFIG1_Q};
use fivebar_core::plant::{new_plant, Formulation, PlantConfig, PlantError};

#[path = "common/args.rs"]
mod args;

const H: f64 = 0.8e-3;

const OPTS: &[args::Opt] = &[
    args::opt("--rtol", "R", "relative tolerance of IDA and ARKODE (default 1e-10)"),
    args::opt("--atol", "A", "absolute tolerance (default 1e-12)"),
    args::opt(
        "--duration",
        "S",
        "simulated time of the DAE's fall (s, default 1; the ODE stops at the singular set, 0.44 s)",
    ),
];

fn main() {
    let cli = args::parse(
        "free_fall",
        "The five-bar falling from Configuration 1: GGL index-2 DAE (IDA) vs reduced ODE (ARKODE) in 0.8 ms steps.",
        OPTS,
    );
    let rtol = cli.get_or("--rtol", 1e-10);
    let atol = cli.get_or("--atol", 1e-12);
    let duration: f64 = cli.get_or("--duration", 1.0);
    if !(rtol > 0.0 && rtol < 1.0 && atol > 0.0 && duration > 0.0 && duration.is_finite()) {
        cli.fail(&format!(
            "--rtol {rtol} must lie in (0, 1), --atol {atol} and --duration {duration} must be positive"
        ));
    }
    let cfg =
        |formulation| PlantConfig { params: RobotParams::thesis(), formulation, rtol, atol, ..PlantConfig::default() };
    let q0 = Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1]);
    let mut dae = new_plant(cfg(Formulation::Ggl), q0, Vec2::zeros()).expect("GGL plant");
    let mut ode = new_plant(cfg(Formulation::ReducedOde), q0, Vec2::zeros()).expect("ODE plant");
    println!("Five-bar free fall from Configuration 1, u = 0, steps of 0.8 ms, rtol {rtol:e}, atol {atol:e}");
    println!(
        "GGL index-2 DAE (IDA) vs reduced ODE (ARKODE); angles in degrees, Δ = max_i |q_i DAE - q_i ODE| in rad\n"
    );
    println!(
        "{:>6} | {:>8} {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8} {:>8} | {:>8} | {:>8} | {:>7} | {:>11} {:>11}",
        "t (s)",
        "q1",
        "q2",
        "q3",
        "q4",
        "q1",
        "q2",
        "q3",
        "q4",
        "Δ (rad)",
        "|φ| (m)",
        "sin()",
        "E DAE (J)",
        "E ODE (J)"
    );
    println!("{:>6} | {:^35} | {:^35} |", "", "DAE (GGL)", "ODE");
    let e0 = dae.output().energy;
    let mut max_diff: f64 = 0.0;
    let mut k = 0usize;
    let stop = loop {
        let (a, b) = (dae.output(), ode.output());
        let diff = (a.q - b.q).abs().max();
        max_diff = max_diff.max(diff);
        if k.is_multiple_of(50) {
            println!(
                "{:>6.3} | {:>8.3} {:>8.3} {:>8.3} {:>8.3} | {:>8.3} {:>8.3} {:>8.3} {:>8.3} | {:>8.1e} | {:>8.1e} | {:>7.3} | {:>11.8} {:>11.8}",
                a.t,
                a.q[0].to_degrees(), a.q[1].to_degrees(), a.q[2].to_degrees(), a.q[3].to_degrees(),
                b.q[0].to_degrees(), b.q[1].to_degrees(), b.q[2].to_degrees(), b.q[3].to_degrees(),
                diff, a.phi_norm, a.singularity, a.energy, b.energy
            );
        }
        if a.t >= duration - 1e-9 {
            break None;
        }
        if let Err(e) = ode.step(Vec2::zeros(), H) {
            break Some(e);
        }
        dae.step(Vec2::zeros(), H).expect("the DAE must not fail");
        k += 1;
    };
    let a = dae.output();
    match &stop {
        Some(PlantError::Singular { .. }) => println!("\n{}", stop.as_ref().unwrap()),
        Some(e) => println!("\nODE failed unexpectedly: {e}"),
        None => println!("\nthe ODE did not reach the singular set by t = {duration} s"),
    }
    println!(
        "max |q_DAE - q_ODE| up to there: {max_diff:.2e} rad (DAE at t = {:.4} s, |sin(q1+q3-q2-q4)| = {:.3})",
        a.t,
        a.singularity.abs()
    );
    // The DAE falls on, through the singular set.
    let mut crossed = None;
    let mut max_phi: f64 = a.phi_norm;
    let mut drift: f64 = (a.energy - e0).abs();
    let s0 = a.singularity;
    while dae.output().t < duration - 1e-9 {
        dae.step(Vec2::zeros(), H).expect("the DAE must not fail");
        let o = dae.output();
        max_phi = max_phi.max(o.phi_norm);
        drift = drift.max((o.energy - e0).abs());
        if crossed.is_none() && o.singularity.signum() != s0.signum() {
            crossed = Some(o.t);
        }
    }
    let o = dae.output();
    println!(
        "DAE fell on to t = {:.3} s: crossed the singular set at t = {}, now q = ({:.2}°, {:.2}°, {:.2}°, {:.2}°), max |φ| = {max_phi:.1e} m, relative energy drift {:.1e}",
        o.t,
        crossed.map(|t| format!("{t:.4} s")).unwrap_or_else(|| "never".into()),
        o.q[0].to_degrees(), o.q[1].to_degrees(), o.q[2].to_degrees(), o.q[3].to_degrees(),
        drift / e0.abs()
    );
    let st = dae.stats();
    println!(
        "IDA work for the DAE: {} steps, {} residual evaluations, {} Jacobians in {} plant steps",
        st.steps,
        st.rhs_evals,
        st.jac_evals,
        (o.t / H).round()
    );
}

//! How the plant's cost grows with the communication step: scenario (b) of the plant tests
//! (armature voltages Va = (2 sin πt, 2 cos πt) V through the motor model (5.2), torque computed
//! at each communication point and held) for `--duration` simulated seconds, per formulation and
//! communication step h ∈ {0.1, 0.8, 5} ms. Prints wall time per simulated second (median of
//! `--repeat`), solver steps and residual evaluations per simulated second.
//!
//! `cargo run --release -p fivebar-core --example plant_cost -- [--duration 2] [--repeat 5]`

use std::time::Instant;

use fivebar_core::physics::{Vec2, CONFIG1_Q};
use fivebar_core::plant::{new_plant, Formulation, PlantConfig};

#[path = "common/args.rs"]
mod args;

const OPTS: &[args::Opt] = &[
    args::opt("--duration", "S", "simulated time per run (s, default 2)"),
    args::opt("--repeat", "N", "runs per cell; the wall time is their median (default 5)"),
];

fn main() {
    let cli = args::parse("plant_cost", "How the plant's cost grows with the communication step.", OPTS);
    let duration: f64 = cli.get_or("--duration", 2.0);
    let repeat: usize = cli.get_or("--repeat", 5);
    let (g, kt, ke, r) = (99.0, 0.02282, 0.02282, 0.640);
    println!("formulation,h_ms,wall_s_per_sim_s,steps_per_sim_s,residuals_per_sim_s,jacobians_per_sim_s");
    for formulation in [Formulation::Ggl, Formulation::Index1, Formulation::ReducedOde] {
        for h in [0.1e-3, 0.8e-3, 5e-3] {
            let n = (duration / h).round() as usize;
            let mut walls = Vec::new();
            let mut stats = Default::default();
            for _ in 0..repeat.max(1) {
                let cfg = PlantConfig { formulation, ..Default::default() };
                let mut plant = match new_plant(cfg, Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1]), Vec2::zeros()) {
                    Ok(p) => p,
                    Err(e) => {
                        eprintln!("error: {e}");
                        std::process::exit(2);
                    }
                };
                let t0 = Instant::now();
                for _ in 0..n {
                    let o = plant.output();
                    let th = std::f64::consts::PI * o.t;
                    let va = Vec2::new(2.0 * th.sin(), 2.0 * th.cos());
                    let u = (va - Vec2::new(o.qd[0], o.qd[1]) * (ke * g)) * (g * kt / r);
                    if let Err(e) = plant.step(u, h) {
                        eprintln!("error: {e}");
                        std::process::exit(2);
                    }
                }
                walls.push(t0.elapsed().as_secs_f64());
                stats = plant.stats();
            }
            walls.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let wall = walls[walls.len() / 2] / duration;
            println!(
                "{formulation:?},{},{wall:.6},{:.0},{:.0},{:.0}",
                h * 1e3,
                stats.steps as f64 / duration,
                stats.rhs_evals as f64 / duration,
                stats.jac_evals as f64 / duration
            );
        }
    }
}

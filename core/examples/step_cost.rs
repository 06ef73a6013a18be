//! Fixed-work driver for profiling: `step_cost <ggl|index1|ode> <iterations>` performs that many
//! restore + 0.8 ms steps from the benchmark state (see benches/plant_step.rs).
use fivebar_core::physics::{Vec2, CONFIG1_Q};
use fivebar_core::solvers::{new_plant, Formulation, PlantConfig};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let f = match a.get(1).map(|s| s.as_str()).unwrap_or("ggl") {
        "index1" => Formulation::Index1,
        "ode" => Formulation::ReducedOde,
        _ => Formulation::Ggl,
    };
    let n: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(20000);
    let cfg = PlantConfig { formulation: f, ..PlantConfig::default() };
    let mut p = new_plant(cfg, Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1]), Vec2::zeros()).unwrap();
    let u = Vec2::new(1.6, -1.2);
    for _ in 0..250 {
        p.step(u, 0.8e-3).unwrap();
    }
    let snap = p.snapshot();
    let s0 = p.stats();
    let t = std::time::Instant::now();
    for _ in 0..n {
        p.restore(&snap).unwrap();
        p.step(u, 0.8e-3).unwrap();
    }
    let el = t.elapsed().as_secs_f64() * 1e6 / n as f64;
    let s1 = p.stats();
    println!(
        "{f:?}: {el:.2} us/step (wall), steps {:.2} res {:.2} jac {:.2}",
        (s1.steps - s0.steps) as f64 / n as f64,
        (s1.rhs_evals - s0.rhs_evals) as f64 / n as f64,
        (s1.jac_evals - s0.jac_evals) as f64 / n as f64
    );
}

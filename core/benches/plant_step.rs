//! One 0.8 ms plant step with constant torque, for the GGL DAE, the index-1 DAE (IDA) and the
//! reduced ODE (CVODE), at the default tolerances of `PlantConfig` (rtol 1e-8, atol 1e-10).
//!
//! Every iteration restores the same snapshot (a moving state 0.2 s after leaving
//! Configuration 1 under the torque below) and performs one `step(u, 0.8 ms)`, so every
//! iteration does the same work: IDA/CVODE re-initialisation, consistent ẏ, integration to
//! t + h. The restore is a copy of 2 × 12 floats. Counts of integrator steps and residual
//! (right-hand side) evaluations per 0.8 ms step are printed first.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fivebar_core::physics::{Vec2, CONFIG1_Q};
use fivebar_core::solvers::{new_plant, Formulation, Plant, PlantConfig};
use std::time::Duration;

const H: f64 = 0.8e-3;

fn prepared(f: Formulation) -> (Box<dyn Plant>, Vec2) {
    let cfg = PlantConfig { formulation: f, ..PlantConfig::default() };
    let mut p = new_plant(cfg, Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1]), Vec2::zeros()).expect("plant");
    // Roughly gravity-compensating torque plus a push, so the robot moves but stays regular.
    let u = Vec2::new(1.6, -1.2);
    for _ in 0..250 {
        p.step(u, H).expect("warm-up step");
    }
    (p, u)
}

fn counts() {
    println!("integrator work per 0.8 ms step (constant torque, default tolerances):");
    for f in [Formulation::Ggl, Formulation::Index1, Formulation::ReducedOde] {
        let (mut p, u) = prepared(f);
        let snap = p.snapshot();
        let s0 = p.stats();
        let n = 1000;
        for _ in 0..n {
            p.restore(&snap).unwrap();
            p.step(u, H).unwrap();
        }
        let s1 = p.stats();
        let o = p.output();
        println!(
            "  {:<11} steps {:.2}  residual/rhs evals {:.2}  Jacobians {:.2}  error-test failures {:.2}  (|sin(q1+q3-q2-q4)| = {:.3})",
            format!("{f:?}"),
            (s1.steps - s0.steps) as f64 / n as f64,
            (s1.rhs_evals - s0.rhs_evals) as f64 / n as f64,
            (s1.jac_evals - s0.jac_evals) as f64 / n as f64,
            (s1.error_test_failures - s0.error_test_failures) as f64 / n as f64,
            o.singularity.abs()
        );
    }
}

fn bench(c: &mut Criterion) {
    counts();
    let mut g = c.benchmark_group("plant_step_0.8ms");
    g.sample_size(40).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3));
    for (name, f) in [("ggl", Formulation::Ggl), ("index1", Formulation::Index1), ("reduced_ode", Formulation::ReducedOde)] {
        let (mut p, u) = prepared(f);
        let snap = p.snapshot();
        g.bench_function(name, |b| {
            b.iter(|| {
                p.restore(&snap).unwrap();
                p.step(black_box(u), H).unwrap();
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! One 0.8 ms plant step with constant torque for the GGL DAE, the index-1 DAE (IDA) and the
//! reduced ODE (ARKODE), at the default tolerances of `PlantConfig` (rtol 1e-8, atol 1e-10).
//!
//! Every iteration restores the same snapshot and performs one `step(u, 0.8 ms)`, so every
//! iteration does the same work: re-initialisation, consistent ẏ for u, integration to t + h
//! (the restore is a copy of 2 × 12 floats). Two states:
//! * `moderate`: Configuration 1 after 0.4 s of armature voltages (2 sin πt, 2 cos πt) V
//!   through the motor model (5.2) (joint rates up to 1.2 rad/s, like the thesis' experiments),
//!   with the torque of that instant;
//! * `fast`: 0.2 s of u = (1.6, -1.2) N·m from rest at Configuration 1 (the passive joints turn
//!   at 11 rad/s), a stress case.
//!
//! Integrator work per 0.8 ms step (internal steps, residual or right-hand side evaluations,
//! Jacobians) is printed first. `examples/step_cost.rs` runs the same steps without criterion,
//! for profilers.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fivebar_core::physics::{Vec2, CONFIG1_Q};
use fivebar_core::plant::{new_plant, Formulation, Plant, PlantConfig};
use std::time::Duration;

const H: f64 = 0.8e-3;
const FORMS: [(&str, Formulation); 3] =
    [("ggl", Formulation::Ggl), ("index1", Formulation::Index1), ("reduced_ode", Formulation::ReducedOde)];

fn prepared(f: Formulation, which: &str) -> (Box<dyn Plant>, Vec2) {
    let cfg = PlantConfig { formulation: f, ..PlantConfig::default() };
    let mut p = new_plant(cfg, Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1]), Vec2::zeros()).expect("plant");
    if which == "fast" {
        let u = Vec2::new(1.6, -1.2);
        for _ in 0..250 {
            p.step(u, H).expect("warm-up step");
        }
        return (p, u);
    }
    let motor = |va: Vec2, w: Vec2| (va - w * (0.02282 * 99.0)) * (99.0 * 0.02282 / 0.640);
    let mut u = Vec2::zeros();
    for _ in 0..500 {
        let o = p.output();
        let th = std::f64::consts::PI * o.t;
        u = motor(Vec2::new(2.0 * th.sin(), 2.0 * th.cos()), Vec2::new(o.qd[0], o.qd[1]));
        p.step(u, H).expect("warm-up step");
    }
    (p, u)
}

fn counts() {
    println!("integrator work per 0.8 ms step (constant torque, rtol 1e-8, atol 1e-10):");
    for which in ["moderate", "fast"] {
        for (name, f) in FORMS {
            let (mut p, u) = prepared(f, which);
            let snap = p.snapshot();
            p.restore(&snap).unwrap();
            let s0 = p.stats();
            p.step(u, H).unwrap();
            let s1 = p.stats();
            let o = p.output();
            println!(
                "  {which:<8} {name:<11}: {} steps, {} residual/rhs evaluations, {} Jacobians, {} error-test failures (max |q̇'| = {:.2} rad/s)",
                s1.steps - s0.steps,
                s1.rhs_evals - s0.rhs_evals,
                s1.jac_evals - s0.jac_evals,
                s1.error_test_failures - s0.error_test_failures,
                o.qd.abs().max()
            );
        }
    }
}

fn bench(c: &mut Criterion) {
    counts();
    for which in ["moderate", "fast"] {
        let mut g = c.benchmark_group(format!("plant_step_0.8ms_{which}"));
        g.sample_size(50).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3));
        for (name, f) in FORMS {
            let (mut p, u) = prepared(f, which);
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
}

criterion_group!(benches, bench);
criterion_main!(benches);

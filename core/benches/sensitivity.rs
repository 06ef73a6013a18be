//! Cost of the analytic sensitivities against the plain right-hand side: one
//! `OdeEquations::derivative` (ẋ only), one `OdeEquations::sensitivity` (ẋ, ∂ẋ/∂x, ∂ẋ/∂u, the
//! eight outputs and their gradients) and, for scale, the central finite differences of ẋ that the
//! analytic Jacobian replaces (12 further right-hand sides for x and u), at a moving state near
//! Configuration 1; and one `DcMotors::sensitivity` with inductance, friction and backlash.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fivebar_core::physics::{RobotParams, Vec2, CONFIG1_Q};
use fivebar_core::plant::motor::DcMotors;
use fivebar_core::plant::OdeEquations;
use std::time::Duration;

#[path = "../tests/plant_common/mod.rs"]
mod plant_common;
use plant_common::motors_with_inductance_friction_and_backlash;

fn bench(c: &mut Criterion) {
    let mut eq = OdeEquations::new(&RobotParams::thesis().with_load(0.161), 0.01, 1e-8, 1e-10);
    eq.u = Vec2::new(0.3, -0.2);
    let x = [CONFIG1_Q[0] + 0.2, CONFIG1_Q[1] - 0.1, 0.7, -1.1];
    let mut g = c.benchmark_group("reduced_ode_sensitivity");
    g.sample_size(50).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    g.bench_function("derivative", |b| b.iter(|| eq.derivative(black_box(&x)).unwrap()));
    g.bench_function("sensitivity", |b| b.iter(|| eq.sensitivity(black_box(&x)).unwrap()));
    g.bench_function("central_differences_of_derivative", |b| {
        b.iter(|| {
            let mut acc = [0.0; 4];
            for j in 0..6 {
                for sign in [1.0, -1.0] {
                    let mut e = eq.clone();
                    let mut y = x;
                    if j < 4 {
                        y[j] += sign * 1e-6;
                    } else {
                        e.u[j - 4] += sign * 1e-6;
                    }
                    let d = e.derivative(black_box(&y)).unwrap();
                    for (a, v) in acc.iter_mut().zip(d) {
                        *a += sign * v;
                    }
                }
            }
            acc
        })
    });
    g.finish();
    let m = DcMotors::new(motors_with_inductance_friction_and_backlash());
    let mut g = c.benchmark_group("motor_sensitivity");
    g.sample_size(50).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    g.bench_function("sensitivity", |b| {
        b.iter(|| m.sensitivity(black_box(Vec2::new(3.0, -2.0)), black_box(Vec2::new(0.4, -0.7))))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

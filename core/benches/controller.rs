//! One controller sample (quantize, filter (5.1), reference through the IK, σ, ρ, ρ̇, regressor,
//! law, update law, torque → voltage); targets: ABS tracking ≤ 1 µs, PD ≤ 0.3 µs.
//!
//! `sample_tracking_<law>` is the controller's `sample` (the fast path of control/fast.rs);
//! `sample_tracking_<law>_reference_path` is `sample_reference` (IK through
//! Geometry::inverse_kinematics_motion, σ through arctangents, the full 2×2×10 regressor), the
//! implementation the fast path is tested against (core/tests/control_fast.rs). Load-independent
//! instruction counts: core/examples/controller_sample_count.rs under callgrind.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::Trajectory;
use fivebar_core::physics::Vec2;
use fivebar_core_oracles::SampledReference;

fn bench(c: &mut Criterion) {
    for reference in [false, true] {
        for law in LawKind::ALL {
            let cfg = ControllerConfig::experiment_tracking(law, Trajectory::circle(0.2, 0.2));
            let mut ctl = SampledController::new(cfg).unwrap();
            let q0 = Trajectory::circle(0.2, 0.2).reference(&ctl.config.geometry(), 0.0).unwrap().q;
            let mut k = 0u64;
            let name = format!("sample_tracking_{}{}", law.short(), if reference { "_reference_path" } else { "" });
            c.bench_function(&name, |b| {
                b.iter(|| {
                    k += 1;
                    // Keep t_k within one period so the cost is that of a typical sample.
                    if ctl.k > 6000 {
                        ctl.reset();
                    }
                    let d = 1e-4 * ((k % 100) as f64);
                    let q = black_box(q0 + Vec2::new(d, -d));
                    black_box(if reference { ctl.sample_reference(q) } else { ctl.sample(q) })
                })
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

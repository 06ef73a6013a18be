//! Load-independent cost of one controller sample: run under
//! `valgrind --tool=callgrind` with two sample counts and divide the difference in instructions
//! by the difference in samples (this removes the set-up cost). Same workload as
//! core/benches/controller.rs (circle r = 0.2 m, f = 0.2 Hz, section 5.3 gains, quantizer on).
//!
//! `cargo run --release -p fivebar-core --example controller_sample_count -- ABS 10000`
use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::Trajectory;
use fivebar_core::physics::Vec2;
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let law = LawKind::ALL
        .into_iter()
        .find(|l| args.get(1).map(|a| a.eq_ignore_ascii_case(l.short())).unwrap_or(false))
        .unwrap_or(LawKind::AdaptiveBackstepping);
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let cfg = ControllerConfig::experiment_tracking(law, Trajectory::circle(0.2, 0.2));
    let mut ctl = SampledController::new(cfg).unwrap();
    let q0 = Trajectory::circle(0.2, 0.2).reference(&ctl.config.geometry(), 0.0).unwrap().q;
    let mut acc = 0.0;
    for k in 0..n {
        if ctl.k > 6000 {
            ctl.reset();
        }
        let d = 1e-4 * ((k % 100) as f64);
        let out = ctl.sample(black_box(q0 + Vec2::new(d, -d)));
        acc += out.va[0] + out.va[1];
    }
    println!("{} {} samples, checksum {:.17e}", law.short(), n, acc);
}

//! Load-independent cost of one controller sample, the workload of core/benches/controller.rs
//! (circle r = 0.2 m, f = 0.2 Hz, section 5.3 gains, quantizer on).
//!
//! * Instructions: run under `valgrind --tool=callgrind` with two sample counts and divide the
//!   difference in instructions by the difference in samples (this removes the set-up cost):
//!   `controller_sample_count --law ABS --samples 2000` and `... --samples 12000`.
//! * CPU time: `controller_sample_count --time [--samples N]` prints, for every law, the median over 31
//!   batches of N samples (default 20 000) of the thread CPU time per sample (CLOCK_THREAD_CPUTIME_ID,
//!   which does not count time the thread is descheduled on a loaded machine, unlike criterion's
//!   wall clock), for the fast path (`sample`) and the reference path (`sample_reference`).
//!
//! `cargo run --release -p fivebar-core --example controller_sample_count -- --law ABS --samples 10000`
use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::Trajectory;
use fivebar_core::physics::Vec2;
use fivebar_core_oracles::SampledReference;
use std::hint::black_box;

#[path = "common/args.rs"]
mod args;

const OPTS: &[args::Opt] = &[
    args::opt("--law", "ABS|BS|APD|PD", "the law of the instruction count (default ABS)"),
    args::opt("--samples", "N", "samples (default 10000; with --time the batch size, default 20000)"),
    args::flag("--reference", "the reference path (sample_reference) instead of the fast path"),
    args::flag("--time", "thread CPU time per sample of every law, fast and reference path"),
];

#[repr(C)]
struct Timespec {
    tv_sec: i64,
    tv_nsec: i64,
}
extern "C" {
    fn clock_gettime(clk: i32, ts: *mut Timespec) -> i32;
}
const CLOCK_THREAD_CPUTIME_ID: i32 = 3;

fn thread_cpu_ns() -> f64 {
    let mut ts = Timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec (two C longs on x86-64 / aarch64 Linux).
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0);
    ts.tv_sec as f64 * 1e9 + ts.tv_nsec as f64
}

fn controller(law: LawKind) -> (SampledController, Vec2) {
    let cfg = ControllerConfig::experiment_tracking(law, Trajectory::circle(0.2, 0.2));
    let ctl = SampledController::new(cfg).unwrap();
    let q0 = Trajectory::circle(0.2, 0.2).reference(&ctl.config.geometry(), 0.0).unwrap().q;
    (ctl, q0)
}

fn run(ctl: &mut SampledController, q0: Vec2, n: u64, reference: bool) -> f64 {
    let mut acc = 0.0;
    for k in 0..n {
        // Keep t_k within one period so the cost is that of a typical sample (as the bench).
        if ctl.k > 6000 {
            ctl.reset();
        }
        let d = 1e-4 * ((k % 100) as f64);
        let q = black_box(q0 + Vec2::new(d, -d));
        let out = if reference { ctl.sample_reference(q) } else { ctl.sample(q) };
        acc += out.va[0] + out.va[1];
    }
    acc
}

fn main() {
    let cli = args::parse("controller_sample_count", "Load-independent cost of one controller sample.", OPTS);
    if cli.flag("--time") {
        let n: u64 = cli.get_or("--samples", 20_000);
        println!("thread CPU time per sample, median of 31 batches of {n} samples (ns)");
        println!("law  fast  reference");
        for law in LawKind::ALL {
            let mut med = [0.0; 2];
            for (i, reference) in [false, true].into_iter().enumerate() {
                let (mut ctl, q0) = controller(law);
                black_box(run(&mut ctl, q0, n, reference));
                let mut t: Vec<f64> = (0..31)
                    .map(|_| {
                        let t0 = thread_cpu_ns();
                        black_box(run(&mut ctl, q0, n, reference));
                        (thread_cpu_ns() - t0) / n as f64
                    })
                    .collect();
                t.sort_by(|a, b| a.partial_cmp(b).unwrap());
                med[i] = t[15];
            }
            println!("{:<4} {:.1} {:.1}", law.short(), med[0], med[1]);
        }
        return;
    }
    let laws: Vec<(&str, LawKind)> = LawKind::ALL.iter().map(|k| (k.short(), *k)).collect();
    let law = cli.choice("--law", &laws).unwrap_or(LawKind::AdaptiveBackstepping);
    let n: u64 = cli.get_or("--samples", 10_000);
    let reference = cli.flag("--reference");
    let (mut ctl, q0) = controller(law);
    let acc = run(&mut ctl, q0, n, reference);
    println!(
        "{} {} samples ({}), checksum {:.17e}",
        law.short(),
        n,
        if reference { "reference path" } else { "fast path" },
        acc
    );
}

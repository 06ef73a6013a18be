//! Communication-time bookkeeping over 25,000 steps: the FMU's time is the importer's
//! currentCommunicationPoint + communicationStepSize (no accumulated `t += h`), importers that
//! compute t = k h and importers that accumulate t += h are both accepted, and the controllers'
//! sample schedule t_k = k Ts does not depend on which.

use std::ffi::c_int;

use integration_tests::fmu::*;

const N: usize = 25_000;
const H: f64 = 0.8e-3;

fn last_successful_time(i: &Instance) -> f64 {
    let mut t = f64::NAN;
    assert_eq!(unsafe { (i.api.get_real_status)(i.c, 2, &mut t) }, OK);
    t
}

/// Runs N steps; `accumulate` chooses the importer's time arithmetic. Returns the bits of all
/// Reals after the last step and the last communication point used.
fn run(model: &str, accumulate: bool) -> (Vec<u64>, f64, f64) {
    let i = Instance::new(model, "time");
    i.init();
    let mut t = 0.0;
    for k in 0..N {
        if !accumulate {
            t = k as f64 * H;
        }
        if model == "DCMotors" {
            assert_eq!(i.set_real("Va1", (k as f64 * 1e-3).sin()), OK);
        } else {
            assert_eq!(i.set_reals(&["q1", "q2"], &[1.57 + 1e-6 * (k % 7) as f64, 1.57]), OK);
        }
        let st: c_int = i.step(t, H);
        assert_eq!(st, OK, "{model} step {k} at t = {t}: {}", i.log.all());
        if accumulate {
            t += H;
        }
    }
    let last = if accumulate { t - H } else { (N - 1) as f64 * H };
    (i.all_real_bits(), last, last_successful_time(&i))
}

#[test]
fn twenty_five_thousand_steps_follow_the_importers_time() {
    for model in ["DCMotors", "AdaptiveBackstepping"] {
        let (exact, t_exact, fmu_exact) = run(model, false);
        let (acc, t_acc, fmu_acc) = run(model, true);
        // The FMU's time is exactly the importer's last point + h, in both cases.
        assert_eq!(fmu_exact, t_exact + H);
        assert_eq!(fmu_acc, t_acc + H);
        // The accumulating importer has drifted (in the last bits) ...
        assert_ne!(t_acc, t_exact, "expected the accumulated sum to differ from k*h");
        assert!((t_acc - t_exact).abs() < 1e-9);
        // ... yet every output is bit-identical: the FMUs never use an accumulated time.
        assert!(exact == acc, "{model}: outputs depend on the importer's rounding of t");
    }
}

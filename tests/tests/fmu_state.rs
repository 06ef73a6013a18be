//! FMU state and independence: get/set and serialize/deserialize mid-run, then continuing, is
//! bit-identical to the uninterrupted run; two instances in one process and instances in 8
//! threads do not influence each other.

use std::f64::consts::FRAC_PI_2;

use integration_tests::fmu::*;

const H: f64 = 0.8e-3;

/// Deterministic inputs of step k for each model (torques, voltages and speeds, joint angles).
fn drive(i: &Instance, k: usize, amp: f64) {
    let s = (k as f64 * 0.02).sin();
    let st = match i.model.as_str() {
        "ParallelRobot" => i.set_reals(&["tau1", "tau2"], &[amp * s, -0.5 * amp * s]),
        "DCMotors" => i.set_reals(&["Va1", "Va2", "w1", "w2"], &[3.0 * amp * s, -2.0 * amp, 0.5 * s, 0.1]),
        _ => i.set_reals(&["q1", "q2"], &[FRAC_PI_2 + 0.01 * amp * s, FRAC_PI_2 - 0.02 * amp * s]),
    };
    assert_eq!(st, OK, "{}", i.log.all());
}

/// Runs steps k0..k1 from communication point k0*H and returns the bits of every Real after each.
fn run(i: &Instance, k0: usize, k1: usize, amp: f64) -> Vec<Vec<u64>> {
    let mut out = Vec::with_capacity(k1 - k0);
    for k in k0..k1 {
        drive(i, k, amp);
        assert_eq!(i.step(k as f64 * H, H), OK, "{} step {k}: {}", i.model, i.log.all());
        out.push(i.all_real_bits());
    }
    out
}

/// `formulation`: the plant's; for the controllers [`NOISY`] switches the encoder noise on.
fn configure(i: &Instance, formulation: i32) {
    match i.model.as_str() {
        "ParallelRobot" => assert_eq!(i.set_integer("formulation", formulation), OK),
        // An inductance gives the motor model a state.
        "DCMotors" => assert_eq!(i.set_real("L", 2e-3), OK),
        // The noise generator's state is part of the controller's state.
        _ if formulation == NOISY => {
            assert_eq!(i.set_real("encoder_noise", 2e-4), OK);
            assert_eq!(i.set_integer("noise_seed", 11), OK);
        }
        _ => {}
    }
}

/// The controllers' `configure` variant with encoder noise.
const NOISY: i32 = 1;

fn check_state_roundtrip(model: &str, formulation: i32) {
    let (n1, n2) = (150, 250);
    let a = Instance::new(model, "a");
    configure(&a, formulation);
    a.init();
    run(&a, 0, n1, 1.0);
    let s = a.get_state();
    let bytes = a.serialize(s);
    let reference = run(&a, n1, n1 + n2, 1.0);

    // Back to the saved state in the same instance.
    assert_eq!(a.set_state(s), OK, "{}", a.log.all());
    let again = run(&a, n1, n1 + n2, 1.0);
    assert!(again == reference, "{model} (formulation {formulation}): continuing after fmi2SetFMUstate differs");

    // The serialized state in a fresh instance that never ran.
    let b = Instance::new(model, "b");
    configure(&b, formulation);
    b.init();
    let (st, sb) = b.deserialize(&bytes);
    assert_eq!(st, OK, "{}", b.log.all());
    assert_eq!(b.set_state(sb), OK, "{}", b.log.all());
    let restored = run(&b, n1, n1 + n2, 1.0);
    assert!(restored == reference, "{model} (formulation {formulation}): continuing after deserialization differs");

    // Serialization is deterministic.
    assert_eq!(b.serialize(sb), bytes);
    assert_eq!(a.free_state(s), OK);
    assert_eq!(b.free_state(sb), OK);
}

#[test]
fn plant_state_roundtrip_is_bit_identical_for_each_formulation() {
    for f in [1, 2, 3] {
        check_state_roundtrip("ParallelRobot", f);
    }
}

#[test]
fn motor_state_roundtrip_is_bit_identical() {
    check_state_roundtrip("DCMotors", 0);
}

#[test]
fn controller_state_roundtrip_is_bit_identical() {
    for m in controllers() {
        check_state_roundtrip(m, 0);
    }
}

#[test]
fn controller_state_roundtrip_with_encoder_noise_is_bit_identical() {
    for m in controllers() {
        check_state_roundtrip(m, NOISY);
        // the noise is on: the signals differ from the noise-free ones
        let (quiet, noisy) = (Instance::new(m, "quiet"), Instance::new(m, "noisy"));
        configure(&noisy, NOISY);
        quiet.init();
        noisy.init();
        assert!(run(&quiet, 0, 50, 1.0) != run(&noisy, 0, 50, 1.0), "{m}: encoder_noise changed nothing");
    }
}

#[test]
fn state_saved_before_initialization_restores_the_instantiated_state() {
    let p = Instance::new("ParallelRobot", "p");
    let s0 = p.get_state();
    p.init();
    run(&p, 0, 10, 1.0);
    assert_eq!(p.set_state(s0), OK, "{}", p.log.all());
    // Back in the instantiated state: stepping is refused there (and ends the instance in the
    // error state), restoring s0 again leaves it, initialization works again.
    assert_fails(&p, p.step(0.0, H), &["instantiated"]);
    assert_eq!(p.set_state(s0), OK, "{}", p.log.all());
    p.init();
    let fresh = Instance::new("ParallelRobot", "q");
    fresh.init();
    assert!(run(&p, 0, 20, 1.0) == run(&fresh, 0, 20, 1.0));
    p.free_state(s0);
}

#[test]
fn reset_then_rerun_is_bit_identical() {
    for model in all() {
        let i = Instance::new(model, "i");
        i.init();
        let first = run(&i, 0, 100, 0.7);
        assert_eq!(i.terminate(), OK);
        assert_eq!(i.reset(), OK);
        i.init();
        assert!(run(&i, 0, 100, 0.7) == first, "{model}: a run after fmi2Reset differs");
    }
}

#[test]
fn two_instances_in_one_process_are_independent() {
    for model in all() {
        let alone_a = {
            let a = Instance::new(model, "a");
            a.init();
            run(&a, 0, 200, 1.0)
        };
        let alone_b = {
            let b = Instance::new(model, "b");
            b.init();
            run(&b, 0, 200, -0.6)
        };
        assert!(alone_a != alone_b, "{model}: the two drives must give different runs");
        let a = Instance::new(model, "a");
        let b = Instance::new(model, "b");
        a.init();
        b.init();
        let (mut ra, mut rb) = (Vec::new(), Vec::new());
        for k in 0..200 {
            ra.extend(run(&a, k, k + 1, 1.0));
            rb.extend(run(&b, k, k + 1, -0.6));
        }
        assert!(ra == alone_a && rb == alone_b, "{model}: interleaved instances influenced each other");
    }
}

#[test]
fn instances_in_eight_threads_are_independent() {
    for model in ["ParallelRobot", "AdaptiveBackstepping", "DCMotors"] {
        let amps: Vec<f64> = (0..8).map(|j| 0.2 + 0.15 * j as f64).collect();
        let sequential: Vec<Vec<Vec<u64>>> = amps
            .iter()
            .map(|&amp| {
                let i = Instance::new(model, "seq");
                i.init();
                run(&i, 0, 300, amp)
            })
            .collect();
        let threaded: Vec<Vec<Vec<u64>>> = std::thread::scope(|s| {
            let hs: Vec<_> = amps
                .iter()
                .map(|&amp| {
                    s.spawn(move || {
                        let i = Instance::new(model, "thread");
                        i.init();
                        run(&i, 0, 300, amp)
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().expect("thread")).collect()
        });
        assert!(threaded == sequential, "{model}: results in 8 threads differ from sequential runs");
    }
}

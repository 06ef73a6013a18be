//! The sampling schedule of `SampledController` under communication steps: t_k = t_0 + k T_s,
//! the samples a step commits (those with t_k in [t, t + h)), the preview at a communication point
//! with a sample due, and the limits on the samples per step.

use fivebar_core::control::sampled::{
    ControllerConfig, ControllerOutput, SampledController, StepError, LONG_STEP_SAMPLES, MAX_SAMPLES_PER_STEP,
};
use fivebar_core::physics::{Vec2, CONFIG1_Q};

const T0: f64 = 1.5;

fn controller() -> SampledController {
    let mut c = SampledController::new(ControllerConfig::default()).unwrap();
    c.set_start_time(T0);
    c
}

/// The outputs one step commits, in order.
fn step(c: &mut SampledController, t: f64, h: f64, q: Vec2) -> Vec<ControllerOutput> {
    let mut committed = Vec::new();
    c.advance(t, h, q, |o| committed.push(*o)).unwrap();
    committed
}

#[test]
fn a_step_of_ts_commits_one_sample_and_the_preview_is_what_it_commits() {
    let ts = ControllerConfig::default().ts;
    let mut c = controller();
    // The same controller sampled directly: the schedule only decides when.
    let mut direct = SampledController::new(ControllerConfig::default()).unwrap();
    let q = Vec2::from(CONFIG1_Q);
    for k in 0..50u64 {
        let t = c.sample_time(k);
        assert_eq!(t, T0 + k as f64 * ts);
        let preview = c.preview(t, q).expect("a sample is due at t_k");
        let committed = step(&mut c, t, ts, q);
        assert_eq!(committed.len(), 1, "k = {k}");
        assert_eq!(committed[0], preview, "k = {k}");
        assert_eq!(committed[0], direct.sample(q), "k = {k}");
        assert_eq!(c.k, k + 1);
    }
    // Between samples nothing is due.
    assert!(c.preview(c.sample_time(c.k) + 0.5 * ts, q).is_none());
}

#[test]
fn a_longer_step_commits_the_samples_before_its_end_and_leaves_the_one_on_it() {
    let ts = ControllerConfig::default().ts;
    let mut c = controller();
    let q = Vec2::from(CONFIG1_Q);
    // [t0, t0 + 2.5 Ts): samples 0, 1, 2.
    assert_eq!(step(&mut c, T0, 2.5 * ts, q).len(), 3);
    assert_eq!(c.k, 3);
    // [t0 + 2.5 Ts, t0 + 3 Ts): sample 3 is on the end, left to the next communication point.
    let end = c.sample_time(3);
    assert!(step(&mut c, T0 + 2.5 * ts, end - (T0 + 2.5 * ts), q).is_empty());
    assert!(c.preview(end, q).is_some());
    // Four samples of Ts in one step of 4 Ts.
    assert_eq!(step(&mut c, end, 4.0 * ts, q).len(), 4);
    assert_eq!(c.k, 7);
}

#[test]
fn too_many_samples_are_refused_and_many_warn() {
    let ts = ControllerConfig::default().ts;
    let mut c = controller();
    let q = Vec2::from(CONFIG1_Q);
    let h = 2.0 * MAX_SAMPLES_PER_STEP * ts;
    match c.advance(T0, h, q, |_| {}) {
        Err(e @ StepError::TooManySamples { .. }) => assert!(e.to_string().contains("2e7 samples"), "{e}"),
        other => panic!("expected TooManySamples, got {other:?}"),
    }
    assert_eq!(c.k, 0, "a refused step commits nothing");
    let long = 2.0 * LONG_STEP_SAMPLES * ts;
    let w = c.step_warning(T0, long).expect("a warning above LONG_STEP_SAMPLES");
    assert!(w.contains("2e5 samples"), "{w}");
    assert!(c.step_warning(T0, ts).is_none());
    assert!(c.state_finite());
}

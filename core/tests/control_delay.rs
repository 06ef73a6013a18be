//! The controller's timing model (`computation_delay` = d samples): the output applied at sample k
//! is the computation of sample k - d, with sample k's time and reference; before the first
//! computation completes Va = u = 0, V = W = 0, the velocity estimate is v_0 and Θ̂ = Θ̂(0). The
//! computations themselves (filter, update law) do not depend on d.

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, ControllerOutput, SampledController, MAX_COMPUTATION_DELAY};
use fivebar_core::control::trajectory::Trajectory;
use fivebar_core::physics::Vec2;

fn config(law: LawKind, d: i32) -> ControllerConfig {
    let mut c = ControllerConfig::experiment_tracking(law, Trajectory::circle(0.15, 0.1));
    c.computation_delay = d;
    c
}

/// A measurement sequence around the reference (the robot lagging and wobbling).
fn measurements(c: &ControllerConfig, n: usize) -> Vec<Vec2> {
    let traj = c.trajectory();
    (0..n)
        .map(|k| {
            let t = k as f64 * c.ts;
            let r = traj.reference(&c.geometry(), t - 0.01).unwrap();
            r.q + Vec2::new(1e-3 * (37.0 * t).sin(), -2e-3 * (23.0 * t).cos())
        })
        .collect()
}

fn run(c: ControllerConfig, meas: &[Vec2]) -> Vec<ControllerOutput> {
    let mut ctl = SampledController::new(c).unwrap();
    meas.iter().map(|q| ctl.sample(*q)).collect()
}

#[test]
fn delayed_output_is_the_computation_d_samples_earlier() {
    for law in LawKind::ALL {
        let meas = measurements(&config(law, 0), 300);
        let zero = run(config(law, 0), &meas);
        let ctl0 = SampledController::new(config(law, 0)).unwrap();
        for d in [1, 2, 5, MAX_COMPUTATION_DELAY] {
            let out = run(config(law, d), &meas);
            for (k, o) in out.iter().enumerate() {
                // time and reference are those of sample k
                assert_eq!((o.t, o.q_d, o.qd_d, o.ee_d), (zero[k].t, zero[k].q_d, zero[k].qd_d, zero[k].ee_d));
                if k >= d as usize {
                    let c = &zero[k - d as usize];
                    assert_eq!(
                        (o.va, o.u, o.qdot_est, o.theta_hat, o.v, o.w, o.q_meas),
                        (c.va, c.u, c.qdot_est, c.theta_hat, c.v, c.w, c.q_meas),
                        "{} d = {d} k = {k}",
                        law.short()
                    );
                } else {
                    assert_eq!((o.va, o.u, o.v, o.w), (Vec2::zeros(), Vec2::zeros(), 0.0, 0.0));
                    assert_eq!((o.qdot_est, o.theta_hat), (zero[0].qdot_est, *ctl0.theta_hat()));
                }
            }
            assert!(zero[d as usize].va.norm() > 0.0, "the comparison is not trivial");
        }
    }
}

/// A clone (the FMU's state) in the middle of the delay line continues bit-identically.
#[test]
fn state_with_pending_outputs_continues_bit_identically() {
    let c = config(LawKind::AdaptiveBackstepping, 3);
    let meas = measurements(&c, 100);
    let mut a = SampledController::new(c).unwrap();
    for q in &meas[..41] {
        a.sample(*q);
    }
    assert_eq!(a.pending().len(), 3);
    let mut b = a.clone();
    for q in &meas[41..] {
        assert_eq!(a.sample(*q), b.sample(*q));
    }
}

#[test]
fn delay_out_of_range_is_refused_by_name() {
    for d in [-1, MAX_COMPUTATION_DELAY + 1] {
        let e = SampledController::new(config(LawKind::Pd, d)).unwrap_err().to_string();
        assert!(e.contains(&format!("computation_delay = {d} samples must be in 0..=10")), "{e}");
    }
}

//! The real-time loop's implementation ([`LoopImplementation`]): the period T_code the code
//! assumes in the velocity filter (5.1) and the update law against the real sample period T_s,
//! the clock of the reference, and the analog low-pass on the measured angles. Each test derives
//! its expected value from the definition, not from a run.

use std::f64::consts::PI;

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{
    ControllerConfig, ControllerOutput, FilterStart, LoopImplementation, SampledController,
};
use fivebar_core::control::trajectory::Trajectory;
use fivebar_core::physics::Vec2;

fn config(law: LawKind) -> ControllerConfig {
    let mut c = ControllerConfig::experiment_tracking(law, Trajectory::circle(0.15, 0.1));
    c.computation_delay = 0;
    c.counts_per_rev = 0.0;
    c
}

fn run(c: &ControllerConfig, meas: impl Fn(f64) -> Vec2, n: usize) -> Vec<ControllerOutput> {
    let mut ctl = SampledController::new(c.clone()).unwrap();
    (0..n).map(|k| ctl.sample(meas(k as f64 * c.ts))).collect()
}

/// A measurement moving at the constant rates w from the reference's start point.
fn ramp(c: &ControllerConfig, w: Vec2) -> impl Fn(f64) -> Vec2 {
    let q0 = c.trajectory().reference(&c.geometry(), 0.0).unwrap().q;
    move |t| q0 + w * t
}

#[test]
fn a_loop_slower_than_the_code_assumes_scales_the_velocity_estimate_by_ts_over_ts_code() {
    // (5.1) with T_code: v_k = (p_k - p_{k-1} + τ v_{k-1})/(τ + T_code). For p moving by w T_s per
    // sample its fixed point is v = w T_s / T_code, approached as ((τ)/(τ + T_code))^k.
    let w = Vec2::new(0.3, -0.2);
    for rho in [0.45, 1.0, 1.55, 2.0] {
        let mut c = config(LawKind::AdaptiveBackstepping);
        c.implementation.ts_code = c.ts / rho;
        let n = 20_000; // 16 s: ((0.1)/(0.1 + T_code))^n < 1e-30
        let out = run(&c, ramp(&c, w), n);
        let v = out[n - 1].qdot_est;
        for j in 0..2 {
            let want = w[j] * rho;
            assert!((v[j] - want).abs() <= 1e-9 * want.abs(), "rho = {rho}: v = {} want {want}", v[j]);
        }
    }
}

#[test]
fn ts_code_zero_is_the_ideal_implementation_bit_for_bit() {
    let w = Vec2::new(0.3, -0.2);
    for law in LawKind::ALL {
        let ideal = config(law);
        let mut same = config(law);
        same.implementation = LoopImplementation { ts_code: ideal.ts, ..LoopImplementation::default() };
        assert_eq!(run(&ideal, ramp(&ideal, w), 500), run(&same, ramp(&same, w), 500), "{}", law.short());
    }
}

#[test]
fn the_update_law_integrates_over_ts_code() {
    // Θ̂_1 = Θ̂_0 + T_code Θ̂̇_0, and Θ̂̇_0 does not depend on T_code (v_0 is the filter's start
    // value, here off the reference's rate so that APD's ė ≠ 0, and the reference is at t = 0):
    // doubling T_code doubles the first increment.
    for law in [LawKind::AdaptiveBackstepping, LawKind::AdaptivePd] {
        let mut c1 = config(law);
        c1.filter_start = FilterStart { on_reference: false, v0: [0.1, -0.1] };
        let mut c2 = c1.clone();
        c2.implementation.ts_code = 2.0 * c1.ts;
        let meas = |_t: f64| c1.trajectory().reference(&c1.geometry(), 0.0).unwrap().q + Vec2::new(2e-3, -1e-3);
        let (o1, o2) = (run(&c1, meas, 2), run(&c2, meas, 2));
        let (d1, d2) = (o1[1].theta_hat - o1[0].theta_hat, o2[1].theta_hat - o2[0].theta_hat);
        assert!(d1.norm() > 0.0, "the increment is not trivial");
        // the increments are differences of Θ̂ (about 1) and carry its rounding: a few ulp of |Θ̂_0|
        let ulp = f64::EPSILON * o1[0].theta_hat.norm();
        assert!((d2 - 2.0 * d1).norm() <= 8.0 * ulp, "{}: {d1:?} vs {d2:?}", law.short());
    }
}

#[test]
fn the_reference_runs_on_the_clock_chosen() {
    let mut c = config(LawKind::Pd);
    c.implementation.ts_code = 0.5e-3;
    let traj = c.trajectory();
    let geom = c.geometry();
    for on_code in [false, true] {
        c.implementation.reference_on_code_clock = on_code;
        let q0 = traj.reference(&geom, 0.0).unwrap().q;
        let out = run(&c, |_| q0, 3000);
        for (k, o) in out.iter().enumerate().step_by(250) {
            // the output's t is the real sample time; the reference is at the chosen clock
            assert_eq!(o.t, k as f64 * c.ts);
            let tr = k as f64 * if on_code { 0.5e-3 } else { c.ts };
            let want = traj.reference(&geom, tr).unwrap().q;
            assert!((o.q_d - want).norm() <= 1e-12, "k = {k} on_code = {on_code}");
        }
    }
}

#[test]
fn the_measurement_low_pass_has_the_response_of_its_definition() {
    // y_k = (1 - a) y_{k-1} + a q_k, a = 1 - exp(-T_s/τ_m): H(e^{iωT}) = a / (1 - (1 - a) e^{-iωT}).
    // Its magnitude and phase at ω, and their limit 1/(1 + iωτ_m) of the analog filter for ωT ≪ 1.
    let mut c = config(LawKind::Pd);
    let tau_m = 0.02;
    c.implementation.measurement_tau = tau_m;
    let q0 = c.trajectory().reference(&c.geometry(), 0.0).unwrap().q;
    let (amp, f) = (1e-3, 2.0);
    let omega = 2.0 * PI * f;
    let n = 5000; // 4 s: 200 τ_m, the start transient has decayed to exp(-200)
    let out = run(&c, |t| q0 + Vec2::new(amp * (omega * t).sin(), 0.0), n);
    let ts = c.ts;
    let a = 1.0 - (-ts / tau_m).exp();
    let (re, im) = (1.0 - (1.0 - a) * (omega * ts).cos(), (1.0 - a) * (omega * ts).sin());
    let (mag, phase) = (a / re.hypot(im), -im.atan2(re));
    // the last whole period's measured p_k against amp |H| sin(ωt + phase)
    let per = (1.0 / (f * ts)).round() as usize;
    for o in &out[n - per..] {
        let want = q0[0] + amp * mag * (omega * o.t + phase).sin();
        assert!((o.q_meas[0] - want).abs() <= 1e-12, "t = {}: {} vs {want}", o.t, o.q_meas[0]);
        assert_eq!(o.q_meas[1], q0[1], "a constant input passes unchanged");
    }
    // against the analog filter: |H| within 1e-3 of 1/sqrt(1 + (ωτ)²), lag within 1e-3 rad of atan(ωτ)
    let wt: f64 = omega * tau_m;
    assert!((mag - 1.0 / (1.0 + wt * wt).sqrt()).abs() < 1e-3, "{mag}");
    assert!((phase + wt.atan()).abs() < 1e-3 + omega * ts, "{phase}");
}

//! The unreduced DAE (GGL, IDA) and the reduced ODE (ARKODE) integrate
//! the same mechanics: from the same initial state, through scenarios (a)-(d), they agree to
//! 1e-7 rad on all four joints, and σ applied to the ODE's (q1, q2) reproduces the DAE's q3, q4.
//! A 100 g end-effector load changes the motion measurably, and both formulations still agree
//! with it.
//!
//! Tolerances: the ODE runs at rtol 1e-10, the GGL DAE at rtol 1e-11. Measured against a
//! rtol 1e-13 GGL reference (`plant_reference.rs`), the ODE's one-step Runge-Kutta solution is
//! within 6e-10 rad at any rtol from 1e-8 down, while IDA, restarted at order 1 at each of the
//! 2500 communication points, accumulates 1.5e-7 rad at rtol 1e-10 in (a) and (b) (6.6e-8 at
//! 1e-11, 2e-9 at 1e-12). With CVODE as the ODE integrator (until this version) the two
//! restarted multistep codes agreed to 5.7e-8 at rtol 1e-10 because their errors were
//! correlated (CVODE alone was 1e-7 from the reference); the comparison now measures the
//! DAE's own error, so the DAE gets the tolerance at which it is within the bound.
mod plant_common;

use fivebar_core::physics::{DriveTrain, Friction, RobotParams, Vec2};
use fivebar_core::plant::{Formulation, PlantConfig};
use plant_common::*;

const RTOL: f64 = 1e-10;
const ATOL: f64 = 1e-12;
/// The DAE's tolerances (see the module comment).
const DAE_RTOL: f64 = 1e-11;
const DAE_ATOL: f64 = 1e-13;

fn stop(s: Scenario) -> f64 {
    if s == Scenario::FreeFall {
        0.2
    } else {
        0.0
    }
}

/// Runs both formulations and returns (max |Δq| over q1..q4, max |σ(q_ODE) - q_DAE| over q3, q4,
/// number of samples compared).
fn compare(params: RobotParams, s: Scenario, t_end: f64, stop_measure: f64) -> (f64, f64, usize, Trace, Trace) {
    compare_with(params, DriveTrain::default(), s, t_end, stop_measure)
}

/// [`compare`] with a drive train.
fn compare_with(
    params: RobotParams,
    drive: DriveTrain,
    s: Scenario,
    t_end: f64,
    stop_measure: f64,
) -> (f64, f64, usize, Trace, Trace) {
    let with = |c: PlantConfig| PlantConfig { drive, ..c };
    let dae = run(with(config(Formulation::Ggl, params, DAE_RTOL, DAE_ATOL)), s, t_end, stop_measure);
    let ode = run(with(config(Formulation::ReducedOde, params, RTOL, ATOL)), s, t_end, stop_measure);
    assert!(dae.error.is_none(), "{} DAE: {:?}", s.name(), dae.error);
    assert!(ode.error.is_none(), "{} ODE: {:?}", s.name(), ode.error);
    assert_eq!(dae.out.len(), ode.out.len(), "{}: both must run equally long", s.name());
    let geom = params.geometry();
    let mut sigma_diff: f64 = 0.0;
    for (d, o) in dae.out.iter().zip(&ode.out) {
        assert_eq!(d.t, o.t);
        let qs = geom.sigma(&Vec2::new(o.q[0], o.q[1])).expect("σ of the ODE state");
        sigma_diff = sigma_diff.max((qs[2] - d.q[2]).abs()).max((qs[3] - d.q[3]).abs());
    }
    (max_q_diff(&dae, &ode), sigma_diff, dae.out.len(), dae, ode)
}

#[test]
fn dae_and_ode_agree_on_all_scenarios() {
    for s in ALL {
        let (dq, ds, n, dae, _) = compare(RobotParams::thesis(), s, 2.0, stop(s));
        println!(
            "{:<20} {:>5} samples to t = {:.4} s: max |q_DAE - q_ODE| = {dq:.2e} rad, max |σ(q_ODE)_3,4 - q_DAE 3,4| = {ds:.2e} rad",
            s.name(),
            n,
            dae.last().t
        );
        assert!(dq <= 1e-7, "{}: DAE and ODE differ by {dq:e} rad", s.name());
        assert!(ds <= 1e-7, "{}: σ(q_ODE) misses the DAE's q3, q4 by {ds:e} rad", s.name());
        // The runs must actually move (a comparison of two resting robots proves nothing).
        let moved = dae.out.iter().map(|o| (o.q - dae.out[0].q).abs().max()).fold(0.0, f64::max);
        assert!(moved > 0.05, "{}: the robot barely moved ({moved} rad)", s.name());
    }
}

#[test]
fn index1_and_ode_agree_too() {
    for s in [Scenario::Sine, Scenario::FreeFall] {
        let a = run(config(Formulation::Index1, RobotParams::thesis(), RTOL, ATOL), s, 2.0, stop(s));
        let b = run(config(Formulation::ReducedOde, RobotParams::thesis(), RTOL, ATOL), s, 2.0, stop(s));
        let d = max_q_diff(&a, &b);
        println!("{:<20} index 1 vs ODE: max |Δq| = {d:.2e} rad", s.name());
        assert!(d <= 1e-6);
    }
}

/// With the load, the sine voltages (b) drive the robot towards the singular set
/// (|sin(q1+q3-q2-q4)| = 0.2 at 1.8 s, 0.01 at 1.88 s); near it the motion is so sensitive that
/// the DAE at rtol 1e-11 leaves a rtol 1e-13 GGL reference by 4.3e-7 rad by 1.88 s, while the ODE
/// at rtol 1e-10 stays within 3e-9 of it. The loaded runs therefore last 1.5 s (|sin| ≥ 0.45),
/// and (d) stops at 0.2 as before.
#[test]
fn load_changes_the_motion_and_both_still_agree() {
    let load = RobotParams::thesis().with_load(0.1);
    for s in ALL {
        let (dq, ds, _, dae_l, _) = compare(load, s, 1.5, 0.2);
        let dae0 = run(config(Formulation::Ggl, RobotParams::thesis(), DAE_RTOL, DAE_ATOL), s, 1.5, 0.2);
        let effect = max_q_diff(&dae_l, &dae0);
        println!(
            "{:<20} 100 g load, to t = {:.4} s: changes q by up to {effect:.3e} rad; loaded DAE vs ODE max |Δq| = {dq:.2e} rad, σ check {ds:.2e} rad",
            s.name(),
            dae_l.last().t
        );
        assert!(effect > 1e-3, "{}: the load has no measurable effect ({effect:e} rad)", s.name());
        assert!(dq <= 1e-7 && ds <= 1e-7, "{}: with the load DAE and ODE differ by {dq:e} rad", s.name());
    }
}

/// The drive train (docs/model.md, "Drive train") on: friction on all four joints with the
/// Stribeck term, gear play on both drives, each alone and together. The DAE carries Q'(v) and
/// the motor-side unknowns, the ODE ρᵀQ' and the motor-side states; they agree as tightly as the
/// rigid plants, at the same tolerances. The motors' back EMF in scenarios (a)-(c) is that of the
/// motor-side rate (with the link rate instead, the short-circuit damping of 8 N·m·s/rad acts
/// across the gear play, a non-collocated feedback that rattles the drive and amplified the two
/// plants' difference to 2e-7 rad).
#[test]
fn drive_train_keeps_dae_and_ode_in_agreement() {
    let friction = Friction {
        coulomb: [0.1, 0.15, 0.01, 0.02],
        viscous: [0.05, 0.02, 0.002, 0.001],
        stribeck: [0.05, 0.05, 0.005, 0.0],
        stribeck_velocity: 0.1,
        velocity_scale: 0.01,
    };
    let gear = gear_play([0.03, 0.02]);
    for (name, drive) in drive_train_cases(friction, gear) {
        for s in ALL {
            let (dq, ds, n, dae, _) = compare_with(RobotParams::thesis(), drive, s, 1.5, 0.2);
            let rigid = run(config(Formulation::Ggl, RobotParams::thesis(), DAE_RTOL, DAE_ATOL), s, 1.5, 0.2);
            let effect = max_q_diff(&dae, &rigid);
            println!(
                "{name:<10} {:<20} {n:>5} samples: max |q_DAE - q_ODE| = {dq:.2e} rad, σ check {ds:.2e} rad; the drive train changes q by {effect:.2e} rad",
                s.name()
            );
            assert!(effect > 1e-3, "{name} {}: the drive train has no measurable effect ({effect:e} rad)", s.name());
            assert!(dq <= 1e-7 && ds <= 1e-7, "{name} {}: DAE and ODE differ by {dq:e} rad", s.name());
        }
    }
}

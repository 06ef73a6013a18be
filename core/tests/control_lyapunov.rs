//! In the continuous-time ideal loop (exact state feedback, RK4 with a small step
//! on the combined state (q, q̇, Θ̂)), the Lyapunov functions V2 of (3.5)/(4.6) and V of
//! (3.13)/(4.14) never increase beyond the integration tolerance, for ABS, BS, APD and PD, set
//! point and tracking; and V(t) - V(0) equals -∫W dt with W the dissipation the derivation
//! predicts ((3.12), (3.19), (4.13), (4.20)). Adaptive laws start from Θ̂(0) = [0.1 ×6, 1 ×4] ≠ Θ;
//! BS and PD use the exact Θ (the theory's Θ̂ = Θ).

use fivebar_core::control::laws::{BacksteppingGains, LawKind, PdGains, THETA0_SIMULATION};
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::{StartState, Trajectory};
use fivebar_core::physics::{RobotParams, Theta, CONFIG1_Q};
use fivebar_core::sim::closed_loop::{run_ideal, Series};

fn config(law: LawKind, traj: Trajectory, theta: Theta) -> ControllerConfig {
    let set_point = traj.is_set_point();
    let mut c = ControllerConfig {
        law,
        backstepping: if set_point {
            BacksteppingGains::set_point_case(1)
        } else {
            BacksteppingGains::tracking_case(1)
        },
        pd: if set_point { PdGains::set_point_case(1) } else { PdGains::tracking_case(1) },
        theta_nominal: theta,
        theta_lyapunov: theta,
        ..Default::default()
    };
    c.adaptation.theta0 = THETA0_SIMULATION;
    c.set_trajectory(traj);
    c
}

fn check(name: &str, s: &Series, h: f64) {
    let v0 = s.rows[0].v;
    let n = s.rows.len() - 1;
    assert!(n.is_multiple_of(2), "Simpson needs an even number of intervals");
    // ∫W by Simpson's rule (O(h⁴)); the trapezoid rule's O(h²) error is ~1e-4 here.
    let mut integral = 0.0;
    for i in (0..n).step_by(2) {
        integral += h / 3.0 * (s.rows[i].w + 4.0 * s.rows[i + 1].w + s.rows[i + 2].w);
    }
    let mut worst_rise: f64 = 0.0;
    for w in s.rows.windows(2) {
        worst_rise = worst_rise.max(w[1].v - w[0].v);
    }
    let v_end = s.rows.last().unwrap().v;
    let balance = (v_end - v0 + integral).abs();
    println!("{name}: V(0) = {v0:.6e}, V(T) = {v_end:.6e}, ∫W = {integral:.6e}, |balance| = {balance:.2e}, worst step rise {worst_rise:.2e}");
    assert!(worst_rise <= 1e-9 * v0.max(1.0), "{name}: V rose by {worst_rise:e} in one step");
    assert!(v_end < v0, "{name}: V did not decrease");
    assert!(balance <= 1e-6 * v0.max(1e-3), "{name}: V(T) - V(0) = {} but -∫W = {}", v_end - v0, -integral);
}

#[test]
fn lyapunov_set_point_all_laws() {
    let params = RobotParams::thesis();
    let th = params.theta();
    let traj = Trajectory::SetPoint { first: fivebar_core::physics::CONFIG2_Q, second: CONFIG1_Q, switch_time: 10.0 };
    let h = 2e-4;
    for law in LawKind::ALL {
        let ctl = SampledController::new(config(law, traj, th)).unwrap();
        let s = run_ideal(
            &ctl,
            &params,
            nalgebra::Vector2::new(CONFIG1_Q[0], CONFIG1_Q[1]),
            nalgebra::Vector2::zeros(),
            2.0,
            h,
            1,
        )
        .unwrap();
        check(&format!("set point {}", law.short()), &s, h);
    }
}

#[test]
fn lyapunov_tracking_circle_all_laws() {
    let params = RobotParams::thesis();
    let th = params.theta();
    let traj = Trajectory::circle(0.2, 0.2);
    let geom = params.geometry();
    let (q0, qd0) = traj.initial_state(&geom, StartState::AtRest, CONFIG1_Q).unwrap();
    // Starting at rest on the moving circle, z(0) = -q̇_d(0) decays at ≈ c3/D ≈ 10³ s⁻¹: h = 25 µs.
    let h = 2.5e-5;
    for law in LawKind::ALL {
        let ctl = SampledController::new(config(law, traj, th)).unwrap();
        let s = run_ideal(&ctl, &params, q0, qd0, 0.5, h, 1).unwrap();
        check(&format!("circle {}", law.short()), &s, h);
    }
}

#[test]
fn lyapunov_tracking_square_abs_apd_with_load() {
    // Square with a 100 g load unknown to Θ̂(0), up to just before the first corner at t = 2 s
    // (there q̇_d jumps, so ė and V jump: V is only piecewise continuous on the square).
    let params = RobotParams::thesis().with_load(0.1);
    let th = params.theta();
    let traj = Trajectory::thesis_square();
    let geom = params.geometry();
    let (q0, qd0) = traj.initial_state(&geom, StartState::OnTrajectory, CONFIG1_Q).unwrap();
    let h = 1e-4;
    for law in [LawKind::AdaptiveBackstepping, LawKind::AdaptivePd] {
        let ctl = SampledController::new(config(law, traj, th)).unwrap();
        let s = run_ideal(&ctl, &params, q0, qd0, 1.9, h, 1).unwrap();
        check(&format!("square+100 g {}", law.short()), &s, h);
    }
}

//! Convergence in the continuous-time ideal loop:
//! * set point Configuration 1 → 2 → 1 (section 3.2 Case 1 gains, Θ̂(0) = [0.1 ×6, 1 ×4]):
//!   ABS, BS and PD (exact compensation) end within 0.01°; APD ends at rest with
//!   K_p e = g_o(q)(Θ̂ - Θ) (its equilibrium condition), i.e. a steady-state error;
//! * circle r = 0.2 m, f = 0.2 Hz, tracking Case 1: joint error norms (reported next to Table 4-1);
//! * adaptation with a 261 g load unknown to the nominal Θ of BS/PD.

use fivebar_core::control::laws::{BacksteppingGains, LawKind, PdGains, THETA0_SIMULATION};
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::{StartState, Trajectory};
use fivebar_core::physics::{Regressor, RobotParams, Theta, Vec2, CONFIG1_Q, CONFIG2_Q};
use fivebar_core::sim::closed_loop::{run_ideal, Series};

fn config(law: LawKind, traj: Trajectory, case: u8, nominal: Theta, truth: Theta) -> ControllerConfig {
    let sp = traj.is_set_point();
    let (bs, pd) = if sp {
        (BacksteppingGains::set_point_case(case), PdGains::set_point_case(case))
    } else {
        (BacksteppingGains::tracking_case(case), PdGains::tracking_case(case))
    };
    let mut c = ControllerConfig {
        law,
        backstepping: bs,
        pd,
        theta_nominal: nominal,
        theta_lyapunov: truth,
        ..Default::default()
    };
    c.adaptation.theta0 = THETA0_SIMULATION;
    c.set_trajectory(traj);
    c
}

const SWITCH: f64 = 10.0;

fn set_point_run(law: LawKind, case: u8) -> (Series, SampledController) {
    let params = RobotParams::thesis();
    let th = params.theta();
    let traj = Trajectory::SetPoint { first: CONFIG2_Q, second: CONFIG1_Q, switch_time: SWITCH };
    let ctl = SampledController::new(config(law, traj, case, th, th)).unwrap();
    let s =
        run_ideal(&ctl, &params, Vec2::new(CONFIG1_Q[0], CONFIG1_Q[1]), Vec2::zeros(), 2.0 * SWITCH, 5e-4, 2).unwrap();
    (s, ctl)
}

#[test]
fn set_point_bs_pd_converge() {
    for law in [LawKind::Backstepping, LawKind::Pd] {
        let (s, _) = set_point_run(law, 1);
        let down = s.error_before_deg(SWITCH);
        let up = s.error_before_deg(2.0 * SWITCH + 1.0);
        let ts_down = s.settling_time(0.0, SWITCH, 0.01);
        let ts_up = s.settling_time(SWITCH, 2.0 * SWITCH + 1.0, 0.01);
        println!(
            "{}: steady-state error (q_d - q) D = ({:.2e}, {:.2e})°, U = ({:.2e}, {:.2e})°, settling to 0.01°: D {:?} s, U {:?} s",
            law.short(), down[0], down[1], up[0], up[1], ts_down, ts_up
        );
        for e in down.iter().chain(up.iter()) {
            assert!(e.abs() < 0.01, "{}: steady-state error {e}° ≥ 0.01°", law.short());
        }
        assert!(ts_down.is_some() && ts_up.is_some());
    }
}

/// Gravity regressor g_o at rest at q' (C_o vanishes at q̇ = 0).
fn g_o_at(qp: &fivebar_core::physics::Vec4) -> [Theta; 2] {
    let geom = RobotParams::thesis().geometry();
    let rho = geom.rho(qp);
    let reg = Regressor::new(qp, &fivebar_core::physics::Vec4::zeros(), &rho, &nalgebra::Matrix4x2::zeros());
    reg.g
}

/// ABS set point: V̇2 ≤ -c|e|² - c|z|² gives e → 0 only asymptotically. Near rest, C_o = 0 and
/// Λ_o = -g_o, so (3.10) is u = -(1 + c1 c3) e + g_o Θ̂ (per joint) and the plant's u = g_o Θ: the
/// quasi-equilibrium is (1 + c_j c_{j+2}) e_j = g_oj (Θ̂ - Θ), a steady-state-like error (Case 1:
/// 1 + 3·10 = 31 = the APD's kp of Case 1). It drifts away only through (3.11),
/// Θ̂̇ = -Γ⁻¹ g_oᵀ z with z = c e: d/dt e = -K⁻¹ g_o Γ⁻¹ g_oᵀ C1 e (K = 1 + c1c3, C1 = diag(c1, c2)),
/// a mode of rate ~1e-4 s⁻¹ with γ = [30 ×7, 60, 150, 150]. We assert the balance and the drift rate.
#[test]
fn set_point_abs_quasi_equilibrium_and_slow_drift() {
    let theta = RobotParams::thesis().theta();
    let gamma = Theta::from_column_slice(&fivebar_core::control::laws::GAMMA);
    // Case 2 (c3 = c4 = 1) is strongly underdamped and still oscillating at t = 10 s: not quasi-static.
    for case in [1u8, 3] {
        let (s, ctl) = set_point_run(LawKind::AdaptiveBackstepping, case);
        let c = ctl.config.backstepping.c;
        for t_end in [SWITCH, 2.0 * SWITCH + 1.0] {
            let i = s.rows.iter().rposition(|r| r.t < t_end).unwrap();
            let (r, r0) = (&s.rows[i], &s.rows[i - 500]); // 0.5 s earlier
            let e = Vec2::new(r.q[0] - r.q_d[0], r.q[1] - r.q_d[1]);
            let e0 = Vec2::new(r0.q[0] - r0.q_d[0], r0.q[1] - r0.q_d[1]);
            let g = g_o_at(&r.q);
            let dth = r.theta_hat - theta;
            let k = [1.0 + c[0] * c[2], 1.0 + c[1] * c[3]];
            let pred = Vec2::new(g[0].dot(&dth) / k[0], g[1].dot(&dth) / k[1]);
            // Drift: d/dt (g_o Θ̂) = g_o Θ̂̇ with Θ̂̇ = -Γ⁻¹ g_oᵀ diag(c1, c2) e.
            let thd = -(g[0] * (c[0] * e[0]) + g[1] * (c[1] * e[1])).component_div(&gamma);
            let rate_pred = Vec2::new(g[0].dot(&thd) / k[0], g[1].dot(&thd) / k[1]);
            let rate = (e - e0) / (r.t - r0.t);
            println!(
                "ABS case {case} t = {:.1}: q_d - q = ({:.4}, {:.4})°, predicted -K⁻¹ g_o(Θ̂ - Θ) = ({:.4}, {:.4})°; drift ė = ({:.3e}, {:.3e}) rad/s, predicted ({:.3e}, {:.3e})",
                r.t, -e[0].to_degrees(), -e[1].to_degrees(), -pred[0].to_degrees(), -pred[1].to_degrees(), rate[0], rate[1], rate_pred[0], rate_pred[1]
            );
            // Precondition (the slow drift itself is ~1e-4 rad/s): the fast modes have died out.
            assert!(r.qdot.norm() < 1e-3, "case {case}: not quasi-static: q̇ = {:?}", r.qdot);
            assert!((e - pred).norm() < 2e-3 * e.norm(), "case {case}: e = {e:?}, predicted {pred:?}");
            assert!(
                (rate - rate_pred).norm() < 0.05 * rate_pred.norm(),
                "case {case}: drift {rate:?}, predicted {rate_pred:?}"
            );
            assert!(e.norm().to_degrees() > 0.01, "the analysis predicts a visible error here");
        }
    }
}

/// APD: V̇ = -q̇ᵀK_v q̇ only gives q̇ → 0. At rest Θ̂ stops adapting (Θ̂̇ = Γ⁻¹Λᵀq̇ = 0) and the
/// equilibrium of (3.17) with the plant's u = g(q) is K_p e = g_o(q)(Θ̂ - Θ): the gravity-estimate
/// error. We check q̇ ≈ 0 and that this balance holds at the end of each phase, and report e.
#[test]
fn set_point_apd_settles_where_gravity_error_balances_kp_e() {
    let params = RobotParams::thesis();
    let theta = params.theta();
    for case in [1u8, 2, 3] {
        let (s, ctl) = set_point_run(LawKind::AdaptivePd, case);
        let kp = ctl.config.pd.kp;
        let mut report = Vec::new();
        for t_end in [SWITCH, 2.0 * SWITCH + 1.0] {
            let r = s.rows.iter().rev().find(|r| r.t < t_end).unwrap();
            assert!(r.qdot.norm() < 1e-5, "case {case}: not at rest at t = {}: q̇ = {:?}", r.t, r.qdot);
            let e = Vec2::new(r.q[0] - r.q_d[0], r.q[1] - r.q_d[1]);
            let g = g_o_at(&r.q);
            let mut dth = r.theta_hat - theta;
            dth[0] = 0.0;
            dth[1] = 0.0;
            let pred = Vec2::new(g[0].dot(&dth) / kp[0], g[1].dot(&dth) / kp[1]);
            println!(
                "APD case {case} t = {:.1}: q_d - q = ({:.4}, {:.4})°, predicted -K_p⁻¹ g_o (Θ̂ - Θ) = ({:.4}, {:.4})°",
                r.t,
                -e[0].to_degrees(),
                -e[1].to_degrees(),
                -pred[0].to_degrees(),
                -pred[1].to_degrees()
            );
            assert!((e - pred).norm() < 1e-3 * e.norm().max(1e-3), "case {case}: e = {e:?}, predicted {pred:?}");
            report.push(e);
        }
        // θ̂3..θ̂6 never adapt in (3.18).
        let last = s.rows.last().unwrap().theta_hat;
        for n in 2..6 {
            // Λ_pdoᵀq̇ is zero up to round-off in these slots.
            assert!((last[n] - THETA0_SIMULATION[n]).abs() < 1e-12, "θ̂{} adapted: {}", n + 1, last[n]);
        }
        // With Θ̂(0) = [.., 1, 1, 1, 1] far from Θ = [.., 1.79, 1.79, 0.60, 0.60], the error is not small.
        assert!(report[0].norm().to_degrees() > 0.01);
    }
}

fn circle_norms(law: LawKind, case: u8, load: f64, nominal_unloaded: bool) -> ([f64; 2], Series) {
    let plant = RobotParams::thesis().with_load(load);
    let truth = plant.theta();
    let nominal = if nominal_unloaded { RobotParams::thesis().theta() } else { truth };
    let traj = Trajectory::circle(0.2, 0.2);
    let ctl = SampledController::new(config(law, traj, case, nominal, truth)).unwrap();
    let (q0, qd0) = traj.initial_state(&plant.geometry(), StartState::AtRest, CONFIG1_Q).unwrap();
    // One period (5 s); record at the 0.8 ms sample of the thesis's norm.
    let h = 1e-4;
    let s = run_ideal(&ctl, &plant, q0, qd0, 5.0, h, 8).unwrap();
    (s.error_norms_deg(0.0, 5.0 + 1e-9), s)
}

/// Circle r = 0.2, f = 0.2, Case 1 (ABS c = (20, 20, 80, 80), APD kp = 1600, kv = 80). The
/// thesis's Table 4-1 lists "average 2-norms" 0.864e-3 (ABS q1), 0.623e-3 (APD q1), 1.304e-3
/// (ABS q2), 0.618e-3 (APD q2), labelled degrees. We report our norms (2-norm of the 0.8 ms
/// sampled error sequence over one period, degrees, starting at rest on the circle). The
/// assertion: adaptive laws track (bounded small error after the start transient).
#[test]
fn circle_case1_norms_reported() {
    for case in [1u8, 2, 3] {
        for law in [LawKind::AdaptiveBackstepping, LawKind::AdaptivePd] {
            let (n, s) = circle_norms(law, case, 0.0, false);
            let n_after = s.error_norms_deg(1.0, 5.0 + 1e-9);
            let max_after = s.max_error_after_deg(1.0);
            let count = s.rows.iter().filter(|r| r.t < 5.0 + 1e-9).count() as f64;
            println!(
                "circle r=0.2 f=0.2 case {case} {}: 2-norm (deg) q1 {:.4e} q2 {:.4e}; RMS (deg) {:.4e} {:.4e}; RMS (rad) {:.4e} {:.4e}; after 1 s: q1 {:.4e} q2 {:.4e}; max |e| after 1 s {:.4e}°",
                law.short(), n[0], n[1], n[0] / count.sqrt(), n[1] / count.sqrt(), n[0].to_radians() / count.sqrt(), n[1].to_radians() / count.sqrt(),
                n_after[0], n_after[1], max_after
            );
            if case == 1 {
                assert!(max_after < 1.0, "{}: error {max_after}° after the transient", law.short());
            }
        }
    }
}

/// 261 g load, BS/PD with the no-load nominal Θ, ABS/APD from Θ̂(0) (no-load
/// experiment values are irrelevant in the ideal loop; we use the simulation Θ̂(0)).
#[test]
fn adaptation_with_261g_load() {
    let mut rows = Vec::new();
    for law in LawKind::ALL {
        let (n, s) = circle_norms(law, 1, 0.261, true);
        // Second half of the period: after the adaptive transient.
        let late = s.error_norms_deg(2.5, 5.0 + 1e-9);
        println!("261 g, circle r=0.2 f=0.2, case 1, {}: norms (deg) whole period q1 {:.4} q2 {:.4}, second half q1 {:.4} q2 {:.4}", law.short(), n[0], n[1], late[0], late[1]);
        rows.push((law, n, late));
    }
    let avg = |i: usize| 0.5 * (rows[i].2[0] + rows[i].2[1]);
    // Physics: BS/PD with a wrong nominal Θ have a persistent model error, the adaptive laws
    // reduce theirs as Θ̂ adapts; compare on the second half of the period.
    println!("second-half averages: ABS {:.4} BS {:.4} APD {:.4} PD {:.4}", avg(0), avg(1), avg(2), avg(3));
    assert!(avg(0) < avg(1), "ABS not better than BS with the load");
    assert!(avg(2) < avg(3), "APD not better than PD with the load");
}

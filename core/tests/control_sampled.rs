//! The chapter-5 interface: velocity filter (5.1), quantization, torque → voltage (5.2) with
//! backlash compensation and saturation, the DC motor model, controller state, and boundedness:
//! all four laws stay bounded on circle, line and square with loads 0 and 100 g in the sampled
//! loop (controller → motor → plant at 0.8 ms).

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, ControllerOutput, SampledController};
use fivebar_core::control::trajectory::{StartState, Trajectory};
use fivebar_core::physics::{RobotParams, Vec2, CONFIG1_Q};
use fivebar_core::plant::motor::{DcMotors, MotorConfig, MotorConstants};
use fivebar_core::plant::Rk4ReducedPlant;
use fivebar_core::sim::closed_loop::{run_sampled, Series};

fn run(law: LawKind, traj: Trajectory, load: f64, duration: f64) -> Series {
    run_with(law, traj, load, duration, MotorConfig::default())
}

fn run_with(law: LawKind, traj: Trajectory, load: f64, duration: f64, motor: MotorConfig) -> Series {
    let plant_params = RobotParams::thesis().with_load(load);
    let cfg = if traj.is_set_point() {
        let mut c = ControllerConfig::experiment_set_point(law);
        c.set_trajectory(traj);
        c
    } else {
        ControllerConfig::experiment_tracking(law, traj)
    };
    let mut ctl = SampledController::new(cfg).unwrap();
    let (q0, qd0) = traj.initial_state(&plant_params.geometry(), StartState::AtRest, CONFIG1_Q).unwrap();
    let mut plant = Rk4ReducedPlant::new(plant_params, q0, qd0, 2).unwrap();
    let mut motor = DcMotors::new(motor);
    let n = (duration / ctl.config.ts).round() as usize;
    run_sampled(&mut plant, &mut ctl, &mut motor, n).unwrap()
}

/// Bounded means: the loop runs to the end (no singularity, finite state), the
/// voltages respect ±15 V, and the joint error stays below 5° (the thesis's experimental norms
/// correspond to RMS errors of a fraction of a degree).
#[test]
fn all_laws_bounded_on_circle_line_square_with_loads() {
    let trajs = [
        ("circle r=0.2 f=0.2", Trajectory::circle(0.2, 0.2), 5.0),
        ("line", Trajectory::thesis_line(), 6.0),
        ("square", Trajectory::thesis_square(), 8.0),
    ];
    for (name, traj, dur) in trajs {
        for load in [0.0, 0.1] {
            for law in LawKind::ALL {
                let s = run(law, traj, load, dur);
                let n = s.error_norms_deg(0.0, dur + 1.0);
                let max_e = s.max_error_after_deg(0.0);
                let max_va = s.rows.iter().map(|r| r.va[0].abs().max(r.va[1].abs())).fold(0.0, f64::max);
                println!(
                    "{name} load {load} {}: norms q1 {:.4} q2 {:.4} avg {:.4} (deg), max |e| {max_e:.4}°, max |Va| {max_va:.2} V",
                    law.short(), n[0], n[1], 0.5 * (n[0] + n[1])
                );
                assert!(max_va <= 15.0 + 1e-12);
                assert!(max_e < 5.0, "{name} load {load} {}: error {max_e}°", law.short());
                assert!(s.rows.iter().all(|r| r.theta_hat.iter().all(|x| x.is_finite())));
            }
        }
    }
}

/// Set point with the section 5.2 gains. The compensation adds up to 0.65 V (≈ 2.3 N·m) of
/// torque error if the motor has no dead zone, so the motor here has the dead zone it compensates.
#[test]
fn set_point_sampled_all_laws_bounded() {
    let traj = Trajectory::set_point_1_2_1(5.0);
    for law in LawKind::ALL {
        let s = run_with(law, traj, 0.1, 10.0, MotorConfig { backlash: true, ..Default::default() });
        let d = s.error_before_deg(5.0);
        let u = s.error_before_deg(10.0);
        println!(
            "set point 100 g {}: q_d - q D ({:.4}, {:.4})°, U ({:.4}, {:.4})°",
            law.short(),
            d[0],
            d[1],
            u[0],
            u[1]
        );
        // Section 5.2: "no more than 1.5° steady state errors" (with a 100 g load).
        assert!(d.iter().chain(u.iter()).all(|e| e.abs() < 1.5));
    }
}

#[test]
fn velocity_filter_is_5_1_and_quantization_rounds_to_counts() {
    // computation_delay = 0: the output of each sample carries that sample's estimate
    // (core/tests/control_delay.rs tests the delayed outputs).
    let mut cfg = ControllerConfig { counts_per_rev: 0.0, computation_delay: 0, ..ControllerConfig::default() };
    cfg.backlash.on = false;
    let mut ctl = SampledController::new(cfg.clone()).unwrap();
    let r0 = Trajectory::circle(0.2, 0.2).reference(&cfg.geometry(), 0.0).unwrap();
    // Positions p_k = q0 + w k T (ramp): v_k follows (5.1) exactly and tends to w.
    let (tau, t) = (cfg.tau, cfg.ts);
    let w = Vec2::new(0.3, -0.2);
    // v_0 is the filter's initial estimate: by default the reference's q̇_d(0).
    let mut v = r0.qd;
    let mut p_prev = r0.q;
    for k in 0..2000 {
        let p = r0.q + w * (k as f64 * t);
        let out = ctl.sample(p);
        if k > 0 {
            v = (p - p_prev + v * tau) / (tau + t);
        }
        p_prev = p;
        assert!((out.qdot_est - v).norm() <= 1e-12 * (1.0 + v.norm()), "k = {k}");
    }
    // After 1.6 s = 16 τ the lag has decayed to e^{-16 T/(τ+T)·(1/T)}…: within 1e-6 of w.
    assert!((v - w).norm() < 1e-6 * w.norm(), "{v:?}");
    let q = ControllerConfig::default();
    let ctl = SampledController::new(q).unwrap();
    let step = 2.0 * std::f64::consts::PI / 99_000.0;
    assert_eq!(ctl.quantize(10.4 * step), 10.0 * step);
    assert_eq!(ctl.quantize(-10.6 * step), -11.0 * step);
}

#[test]
fn voltage_inverts_5_2_then_compensation_then_saturation() {
    let m = MotorConstants::default();
    for (u, w) in [(0.5, 0.3), (-1.2, -2.0), (0.0, 1.0)] {
        let va = m.voltage_for_torque(u, w);
        assert!((m.torque_for_voltage(va, w) - u).abs() < 1e-12);
    }
    // Va = R u/(G Kt) + Ke G ω: u = 1 N·m at rest → 0.640/(99·0.02282) = 0.28329 V.
    assert!((m.voltage_for_torque(1.0, 0.0) - 0.640 / (99.0 * 0.02282)).abs() < 1e-15);
    let ctl = SampledController::new(ControllerConfig::default()).unwrap();
    assert_eq!(ctl.shape_voltage(1.0, 0), 1.05);
    assert_eq!(ctl.shape_voltage(1.0, 1), 1.35);
    assert_eq!(ctl.shape_voltage(-1.0, 0), -1.65);
    assert_eq!(ctl.shape_voltage(-1.0, 1), -1.65);
    assert_eq!(ctl.shape_voltage(0.005, 1), 0.005);
    assert_eq!(ctl.shape_voltage(20.0, 0), 15.0);
    assert_eq!(ctl.shape_voltage(-14.8, 0), -15.0);
}

#[test]
fn motor_model_thesis_default_inductance_and_deadzone() {
    let k = MotorConstants::default();
    let m = DcMotors::new(MotorConfig::default());
    let (va, w) = (Vec2::new(3.0, -20.0), Vec2::new(0.5, -0.1));
    let o = m.output(va, w);
    assert!((o.tau[0] - k.torque_for_voltage(3.0, 0.5)).abs() < 1e-12);
    assert!((o.tau[1] - k.torque_for_voltage(-15.0, -0.1)).abs() < 1e-12, "saturation at -15 V");
    // Inductance: exact ZOH step equals a fine explicit integration of L di/dt = V - R i - Ke G ω.
    let l = 2e-3;
    let mut ml = DcMotors::new(MotorConfig { inductance: l, ..Default::default() });
    let h = 0.8e-3;
    ml.step(va, w, h);
    let mut i = [0.0f64; 2];
    let n = 100_000;
    for _ in 0..n {
        for (j, ij) in i.iter_mut().enumerate() {
            let v = va[j].clamp(-15.0, 15.0);
            *ij += h / n as f64 * (v - k.r * *ij - k.ke * k.g * w[j]) / l;
        }
    }
    for (c, ij) in ml.current.iter().zip(&i) {
        assert!((c - ij).abs() < 1e-4 * ij.abs(), "{c} vs {ij}");
    }
    // L → 0 recovers (5.2): from i(0) = 0 the step-mean current misses i∞ by the fraction
    // (1 - e^{-x})/x ≈ 1/x, x = R h/L = 5.1e8.
    let tiny = DcMotors::new(MotorConfig { inductance: 1e-12, ..Default::default() });
    let x = k.r * 0.8e-3 / 1e-12;
    assert!((tiny.output(va, w).tau - o.tau).norm() <= 1.01 / x * o.tau.norm());
    // Dead zone + the controller's compensation: the armature sees exactly the commanded voltage
    // outside the thresholds.
    let dz = DcMotors::new(MotorConfig { backlash: true, ..Default::default() });
    let ctl = SampledController::new(ControllerConfig::default()).unwrap();
    for v in [0.5, -0.5, 2.0, -7.0] {
        for j in 0..2 {
            assert!((dz.effective_voltage(ctl.shape_voltage(v, j), j) - v).abs() < 1e-12);
        }
    }
    assert_eq!(dz.effective_voltage(0.2, 1), 0.0);
    // Friction opposes motion.
    let f = DcMotors::new(MotorConfig { viscous: [0.1, 0.1], coulomb: [0.05, 0.05], ..Default::default() });
    let d = f.output(va, w).tau - o.tau;
    assert!((d[0] + 0.1 * 0.5 + 0.05).abs() < 1e-9 && (d[1] - 0.1 * 0.1 - 0.05).abs() < 1e-9);
}

fn assert_serde<T: serde::Serialize + serde::de::DeserializeOwned>() {}

/// The controller's complete state is in the (Clone, serde) struct: a clone taken mid-run
/// continues bit-identically (what the FMU's get/set FMU state relies on).
#[test]
fn controller_state_clone_continues_identically() {
    assert_serde::<SampledController>();
    assert_serde::<ControllerOutput>();
    assert_serde::<DcMotors>();
    let mut a = SampledController::new(ControllerConfig::default()).unwrap();
    let r0 = Trajectory::circle(0.2, 0.2).reference(&a.config.geometry(), 0.0).unwrap();
    for k in 0..100 {
        a.sample(r0.q + Vec2::new(1e-4 * k as f64, -2e-4 * k as f64));
    }
    let mut b = a.clone();
    for k in 100..200 {
        let q = r0.q + Vec2::new(1e-4 * k as f64, -2e-4 * (k as f64).sqrt());
        assert_eq!(a.sample(q), b.sample(q));
    }
}

/// The controller's inlined ρ, ρ̇ give the same law output as Geometry::rho_and_rho_dot.
#[test]
fn law_at_matches_geometry_rho() {
    use fivebar_core::control::laws::{backstepping, LawInput, GAMMA};
    use fivebar_core::physics::{Regressor, Theta};
    let cfg = ControllerConfig::default();
    let ctl = SampledController::new(cfg.clone()).unwrap();
    let geom = cfg.geometry();
    let r = Trajectory::circle(0.2, 0.2).reference(&geom, 0.7).unwrap();
    let q = r.q + Vec2::new(0.01, -0.02);
    let qdot = Vec2::new(0.4, -0.7);
    let qp = geom.sigma(&q).unwrap();
    let th = Theta::from_column_slice(&cfg.adaptation.theta0);
    let a = ctl.law_at(&qp, &qdot, &r, &th);
    let rho0 = geom.rho(&qp);
    let qpd = rho0 * qdot;
    let (rho, rho_dot) = geom.rho_and_rho_dot(&qp, &qpd);
    let reg = Regressor::new(&qp, &qpd, &rho, &rho_dot);
    let theta_ref = cfg.theta_lyapunov;
    let x = LawInput {
        e: q - r.q,
        edot: qdot - r.qd,
        qdot,
        qd_dot: r.qd,
        qd_ddot: r.qdd,
        reg: &reg,
        theta_hat: &th,
        theta_ref: &theta_ref,
    };
    let b = backstepping(&cfg.backstepping, &x, Some(&Theta::from_column_slice(&GAMMA)));
    assert!((a.u - b.u).norm() < 1e-12 * b.u.norm());
    assert!((a.theta_hat_dot - b.theta_hat_dot).norm() < 1e-12 * b.theta_hat_dot.norm());
    assert!((a.v - b.v).abs() < 1e-12 * b.v);
}

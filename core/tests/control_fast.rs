//! The fast path of one controller sample (core/src/control/fast.rs: link trigonometry from σ's
//! construction, per-arm regressor factors, Λ Θ without the 2×2×10 regressor, the IK with shared
//! trigonometry) equals the reference path (Geometry::sigma, Geometry::rho_and_rho_dot,
//! Regressor::new, Trajectory::reference) to 1e-12 relative, at random states, for every law,
//! set point and tracking.

use fivebar_core::control::fast::{self, Reduced2};
use fivebar_core::control::laws::{LawKind, RegressorOps};
use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::Trajectory;
use fivebar_core::physics::fast::{self as physics_fast, LinkTrig};
use fivebar_core::physics::{Geometry, KinematicsError, Regressor, RobotParams, Theta, Vec2, Vec4, WorkingMode};
use fivebar_core_oracles::SampledReference;

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
}

const TOL: f64 = 1e-12;

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= TOL * b.abs(),
        "{what}: fast {a:.17e} vs reference {b:.17e}, rel {:.2e}",
        (a - b).abs() / b.abs()
    );
}
fn close_v<const N: usize>(a: &nalgebra::SVector<f64, N>, b: &nalgebra::SVector<f64, N>, what: &str) {
    let d = (a - b).norm();
    assert!(d <= TOL * b.norm(), "{what}: fast {a:?} vs reference {b:?}, rel {:.2e}", d / b.norm());
}

fn trajectories() -> Vec<(&'static str, Trajectory)> {
    vec![
        ("set point", Trajectory::set_point_1_2_1(5.0)),
        ("circle", Trajectory::circle(0.2, 0.2)),
        ("circle small", Trajectory::circle(0.05, 0.05)),
        ("line", Trajectory::thesis_line()),
        ("square", Trajectory::thesis_square()),
    ]
}

fn config(law: LawKind, traj: Trajectory) -> ControllerConfig {
    let mut c = if traj.is_set_point() {
        ControllerConfig::experiment_set_point(law)
    } else {
        ControllerConfig::experiment_tracking(law, traj)
    };
    c.set_trajectory(traj);
    // The filter (5.1) starts at 0: the first samples then see the velocity error of a robot at
    // rest while the reference moves, so V stays far from 0 and its relative comparison measures
    // the two paths, not the cancellation in a V near 0.
    c.filter_start.on_reference = false;
    c
}

fn random_theta(rng: &mut Rng, base: &[f64]) -> Theta {
    Theta::from_iterator(base.iter().map(|x| x * rng.range(0.5, 1.5)))
}

/// σ without arctangents gives the sines and cosines of the link angles of Geometry::sigma.
#[test]
fn sigma_trig_matches_sigma() {
    let geom = RobotParams::thesis().geometry();
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut n = 0;
    while n < 2000 {
        let q = Vec2::new(rng.range(0.3, 2.8), rng.range(0.3, 2.8));
        let (Ok(qp), Ok(t)) = (geom.sigma(&q), LinkTrig::sigma(&geom, &q)) else {
            assert_eq!(geom.sigma(&q).is_err(), LinkTrig::sigma(&geom, &q).is_err(), "q = {q:?}");
            // The same error; the elbow distance is computed from sines within 1 ulp of libm's.
            match (geom.sigma(&q).unwrap_err(), LinkTrig::sigma(&geom, &q).unwrap_err()) {
                (
                    KinematicsError::NotAssemblable { q1, q2, elbow_distance, min, max },
                    KinematicsError::NotAssemblable { q1: f1, q2: f2, elbow_distance: fd, min: fmin, max: fmax },
                ) => {
                    assert_eq!((q1, q2, min, max), (f1, f2, fmin, fmax));
                    close(fd, elbow_distance, "elbow distance");
                }
                (r, f) => panic!("q = {q:?}: reference {r:?}, fast {f:?}"),
            }
            continue;
        };
        let r = LinkTrig::from_angles(&qp);
        for i in 0..4 {
            assert!((t.s[i] - r.s[i]).abs() < 1e-14 && (t.c[i] - r.c[i]).abs() < 1e-14, "q = {q:?}: {t:?} vs {r:?}");
        }
        n += 1;
    }
}

/// The per-arm contractions equal those of the full regressor.
#[test]
fn reduced_factors_match_regressor() {
    let geom = RobotParams::thesis().geometry();
    let theta = RobotParams::thesis().theta();
    let mut rng = Rng(0x0bad_cafe_1234_5678);
    let mut n = 0;
    while n < 2000 {
        let q = Vec2::new(rng.range(0.5, 2.6), rng.range(0.5, 2.6));
        let Ok(qp) = geom.sigma(&q) else { continue };
        if geom.singularity(&qp).abs() < 0.1 {
            continue;
        }
        let qdot = Vec2::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let (acc, vel) = (
            Vec2::new(rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)),
            Vec2::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)),
        );
        let red = Reduced2::new(&geom, &LinkTrig::from_angles(&qp), &qdot);
        let qpd = geom.rho(&qp) * qdot;
        let (rho, rho_dot) = geom.rho_and_rho_dot(&qp, &qpd);
        let reg = Regressor::new(&qp, &qpd, &rho, &rho_dot);
        let (lf, lr) = (red.lambda(&acc, &vel), reg.lambda(&acc, &vel));
        let (sf, sr) = (red.lambda_set_point(&qdot), reg.lambda_set_point(&qdot));
        for j in 0..2 {
            // Entry-wise against the row's scale (some entries are exact zeros in both).
            for k in 0..10 {
                assert!(
                    (lf[j][k] - lr[j][k]).abs() <= TOL * lr[j].norm(),
                    "Λ[{j}][{k}] at q = {q:?}: {} vs {}",
                    lf[j][k],
                    lr[j][k]
                );
                assert!(
                    (sf[j][k] - sr[j][k]).abs() <= TOL * sr[j].norm(),
                    "Λ_pd[{j}][{k}] at q = {q:?}: {} vs {}",
                    sf[j][k],
                    sr[j][k]
                );
            }
        }
        close_v(&red.lambda_theta(&acc, &vel, &theta), &reg.lambda_theta(&acc, &vel, &theta), "Λ Θ");
        close(red.quad_d(&theta, &vel), reg.quad_d(&theta, &vel), "vᵀ D v");
        n += 1;
    }
}

/// The IK with shared trigonometry equals Trajectory::reference along every trajectory.
#[test]
fn fast_reference_matches_reference() {
    let geom = RobotParams::thesis().geometry();
    let mut rng = Rng(0x5555_aaaa_1234_4321);
    for (name, traj) in trajectories() {
        for _ in 0..500 {
            let t = rng.range(0.0, 1.5 * traj.nominal_duration());
            let (f, r) = (fast::reference(&traj, &geom, t).unwrap(), traj.reference(&geom, t).unwrap());
            close_v(&f.q, &r.q, &format!("{name} q_d at t = {t}"));
            close_v(&f.qp, &r.qp, &format!("{name} q'_d at t = {t}"));
            close_v(&f.ee, &r.ee, &format!("{name} end effector at t = {t}"));
            if r.qd.norm() == 0.0 {
                assert_eq!(f.qd.norm(), 0.0, "{name} t = {t}");
            } else {
                close_v(&f.qd, &r.qd, &format!("{name} q̇_d at t = {t}"));
            }
            if r.qdd.norm() == 0.0 {
                assert_eq!(f.qdd.norm(), 0.0, "{name} t = {t}");
            } else {
                close_v(&f.qdd, &r.qdd, &format!("{name} q̈_d at t = {t}"));
            }
        }
    }
    // Random reachable points, velocities and accelerations in both working modes of each arm.
    for _ in 0..2000 {
        let p = Vec2::new(rng.range(-0.4, 0.4), rng.range(0.3, 0.95));
        let (pd, pdd) = (
            Vec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)),
            Vec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)),
        );
        let mode = WorkingMode {
            q3_sign: if rng.uniform() < 0.5 { -1.0 } else { 1.0 },
            q4_sign: if rng.uniform() < 0.5 { -1.0 } else { 1.0 },
        };
        match (
            fast::inverse_kinematics_motion(&geom, &p, &pd, &pdd, mode),
            geom.inverse_kinematics_motion(&p, &pd, &pdd, mode),
        ) {
            (Ok(f), Ok(r)) => {
                if r.q[2].sin().abs() < 0.05 || r.q[3].sin().abs() < 0.05 {
                    continue; // arm nearly stretched: ill-conditioned in both
                }
                close_v(&f.q, &r.q, &format!("q' at p = {p:?}"));
                close_v(&f.qd, &r.qd, &format!("q̇' at p = {p:?}"));
                close_v(&f.qdd, &r.qdd, &format!("q̈' at p = {p:?}"));
            }
            (Err(f), Err(r)) => assert_eq!(f, r),
            (f, r) => panic!("p = {p:?}: fast {f:?} vs reference {r:?}"),
        }
    }
    let far = fast::inverse_kinematics_motion(
        &geom,
        &Vec2::new(0.0, 2.0),
        &Vec2::zeros(),
        &Vec2::zeros(),
        WorkingMode::CONFIG1,
    );
    assert!(matches!(far, Err(KinematicsError::Unreachable { arm: 1, .. })), "{far:?}");
    assert_eq!(
        far,
        geom.inverse_kinematics_motion(&Vec2::new(0.0, 2.0), &Vec2::zeros(), &Vec2::zeros(), WorkingMode::CONFIG1)
    );
    let nan = fast::inverse_kinematics_motion(
        &geom,
        &Vec2::new(f64::NAN, 0.5),
        &Vec2::zeros(),
        &Vec2::zeros(),
        WorkingMode::CONFIG1,
    );
    assert!(matches!(nan, Err(KinematicsError::NotFinite { .. })));
}

/// law_at (fast) equals law_at_reference for every law and task at random states, Θ̂ and gains.
#[test]
fn fast_law_matches_reference_law() {
    let mut rng = Rng(0xdead_beef_0000_0001);
    for (name, traj) in trajectories() {
        for law in LawKind::ALL {
            let mut cfg = config(law, traj);
            let mut checked = 0;
            while checked < 300 {
                // Random gains and Lyapunov Θ too: nothing in the fast path may depend on presets.
                for c in cfg.backstepping.c.iter_mut() {
                    *c = rng.range(1.0, 100.0);
                }
                cfg.pd.kp = [rng.range(10.0, 2000.0), rng.range(10.0, 2000.0)];
                cfg.pd.kv = [rng.range(1.0, 100.0), rng.range(1.0, 100.0)];
                cfg.theta_lyapunov = random_theta(&mut rng, ControllerConfig::default().theta_nominal.as_slice());
                let ctl = SampledController::new(cfg.clone()).unwrap();
                let geom: Geometry = cfg.geometry();
                let t = rng.range(0.0, traj.nominal_duration());
                let r = traj.reference(&geom, t).unwrap();
                let q = r.q + Vec2::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1));
                let Ok(qp) = geom.sigma(&q) else { continue };
                if geom.singularity(&qp).abs() < 0.1 {
                    continue;
                }
                let qdot = Vec2::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
                let th = random_theta(&mut rng, &cfg.adaptation.theta0);
                let what = format!("{name} {} t = {t:.3} q = {q:?} q̇ = {qdot:?}", law.short());
                let b = ctl.law_at_reference(&qp, &qdot, &r, &th);
                for a in [
                    ctl.law_at(&qp, &qdot, &r, &th),
                    ctl.law_at_trig(&LinkTrig::sigma(&geom, &q).unwrap(), &q, &qdot, &r, &th),
                ] {
                    close_v(&a.u, &b.u, &format!("{what}: u"));
                    close(a.v, b.v, &format!("{what}: V"));
                    close(a.w, b.w, &format!("{what}: W"));
                    if law.is_adaptive() {
                        close_v(&a.theta_hat_dot, &b.theta_hat_dot, &format!("{what}: Θ̂̇"));
                    } else {
                        assert_eq!(a.theta_hat_dot, Theta::zeros());
                        assert_eq!(b.theta_hat_dot, Theta::zeros());
                    }
                }
                checked += 1;
            }
        }
    }
}

/// Whole samples (quantizer, filter, reference, σ, law, voltage, update law): from the same
/// controller state the fast and the reference sample agree; also when σ fails on a measurement.
#[test]
fn fast_sample_matches_reference_sample() {
    let mut rng = Rng(0x0123_4567_89ab_cdef);
    for (name, traj) in trajectories() {
        for law in LawKind::ALL {
            let mut a = SampledController::new(config(law, traj)).unwrap();
            let q0 = traj.reference(&a.config.geometry(), 0.0).unwrap().q;
            let bad = Vec2::new(std::f64::consts::PI, 0.0);
            assert!(a.config.geometry().sigma(&bad).is_err() && LinkTrig::sigma(&a.config.geometry(), &bad).is_err());
            let mut q = q0;
            for k in 0..400 {
                let mut b = a.clone();
                q += Vec2::new(rng.range(-2e-3, 2e-3), rng.range(-2e-3, 2e-3));
                // Every 50th measurement is one at which the loop cannot close (σ fails).
                let meas = if k % 50 == 49 { bad } else { q };
                let (oa, ob) = (a.sample(meas), b.sample_reference(meas));
                let what = format!("{name} {} k = {k}", law.short());
                close_v(&oa.u, &ob.u, &format!("{what}: u"));
                close_v(&oa.va, &ob.va, &format!("{what}: Va"));
                close_v(&oa.q_d, &ob.q_d, &format!("{what}: q_d"));
                close(oa.v, ob.v, &format!("{what}: V"));
                close_v(a.theta_hat(), b.theta_hat(), &format!("{what}: Θ̂ after the update"));
                assert_eq!((oa.t, oa.q_meas, oa.qdot_est), (ob.t, ob.q_meas, ob.qdot_est));
                close_v(&oa.ee_d, &ob.ee_d, &format!("{what}: end effector"));
            }
        }
    }
}

/// The reference path itself still agrees with the physics module's reduced model: D from the
/// fast factors equals ρᵀ D' ρ of physics::dynamics::reduced.
#[test]
fn quad_d_matches_reduced_model() {
    let p = RobotParams::thesis();
    let (geom, theta) = (p.geometry(), p.theta());
    let q = Vec2::new(1.7, 1.3);
    let qp: Vec4 = geom.sigma(&q).unwrap();
    let qdot = Vec2::new(0.3, -0.2);
    let red = Reduced2::new(&geom, &LinkTrig::from_angles(&qp), &qdot);
    let model = fivebar_core::physics::dynamics::reduced(&geom, &theta, &qp, &qdot);
    for s in [Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0), Vec2::new(0.7, -1.3)] {
        close(red.quad_d(&theta, &s), s.dot(&(model.d * s)), "sᵀ D s");
    }
}

/// The quantizer's rounding (truncation by i64 conversion plus the half-way correction) is
/// bit-identical to f64::round, including exact half counts, signed zeros and huge values.
#[test]
fn quantize_is_bit_identical_to_round() {
    let mut rng = Rng(0x7777_1111_2222_3333);
    for counts in [99_000.0, 396_000.0, 1000.0, 7.0] {
        let cfg = ControllerConfig { counts_per_rev: counts, ..ControllerConfig::default() };
        let ctl = SampledController::new(cfg).unwrap();
        let step = 2.0 * std::f64::consts::PI / counts;
        let reference = |q: f64| (q / step).round() * step;
        let mut qs: Vec<f64> = (0..20_000).map(|_| rng.range(-20.0, 20.0)).collect();
        for k in -50..50 {
            qs.push((k as f64 + 0.5) * step);
            qs.push(k as f64 * step);
        }
        qs.extend([
            0.0,
            -0.0,
            0.3 * step,
            -0.3 * step,
            0.5 * step,
            -0.5 * step,
            1e300,
            -1e300,
            5e15 * step,
            f64::INFINITY,
        ]);
        for q in qs {
            assert_eq!(ctl.quantize(q).to_bits(), reference(q).to_bits(), "q = {q:e}, counts {counts}");
        }
        assert!(ctl.quantize(f64::NAN).is_nan());
    }
}

/// fast::sin_cos (fdlibm's reduction and kernels) is within 1 ulp of libm's sin_cos, over the
/// angles a sample sees (joint angles, ωt of long runs) and the reduction's hard cases.
#[test]
fn sin_cos_within_one_ulp_of_libm() {
    let ulp = |v: f64| if v == 0.0 { f64::MIN_POSITIVE } else { f64::from_bits(v.abs().to_bits() + 1) - v.abs() };
    let mut rng = Rng(0x4242_4242_1357_9bdf);
    let mut xs: Vec<f64> = (0..200_000).map(|_| rng.range(-8.0, 8.0)).collect();
    xs.extend((0..50_000).map(|_| rng.range(-2.0e4, 2.0e4)));
    xs.extend((0..20_000).map(|_| rng.range(-1.0e6, 1.0e6)));
    for k in -2000i32..2000 {
        let m = k as f64 * std::f64::consts::FRAC_PI_2;
        if k != 0 {
            xs.extend([m, f64::from_bits(m.to_bits() + 1), f64::from_bits(m.to_bits() - 1)]);
        }
    }
    xs.extend([
        0.0,
        -0.0,
        1e-300,
        -1e-300,
        1e-9,
        std::f64::consts::FRAC_PI_4,
        -std::f64::consts::FRAC_PI_4,
        355.0,
        103993.0,
        1e300,
    ]);
    let mut worst: f64 = 0.0;
    for x in xs {
        let (s, c) = physics_fast::sin_cos(x);
        let (sr, cr) = x.sin_cos();
        let es = (s - sr).abs() / ulp(sr);
        let ec = (c - cr).abs() / ulp(cr);
        worst = worst.max(es).max(ec);
        assert!(es <= 1.0 && ec <= 1.0, "x = {x:e}: sin {s:e} vs {sr:e} ({es} ulp), cos {c:e} vs {cr:e} ({ec} ulp)");
    }
    println!("fast::sin_cos worst deviation from libm: {worst} ulp");
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (s, c) = physics_fast::sin_cos(x);
        assert!(s.is_nan() && c.is_nan());
    }
}

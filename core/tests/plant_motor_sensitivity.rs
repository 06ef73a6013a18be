//! The Model Exchange view of the DC motors (`DcMotors::sensitivity`): values agree with the
//! exact step and with `DcMotors::output`, every Jacobian entry agrees with central finite
//! differences away from the kinks of the saturation and the dead zone, and at the kinks the
//! slope follows the documented convention (0, the flat piece).
mod plant_common;

use fivebar_core::physics::Vec2;
use fivebar_core::plant::motor::{DcMotors, MotorConfig, MotorOutputMode, MotorSensitivity};
use plant_common::{motors_with_inductance_friction_and_backlash, Lcg};

fn configs() -> Vec<(&'static str, MotorConfig)> {
    let thesis = MotorConfig::default();
    let inductive = MotorConfig { inductance: 2e-3, ..thesis };
    let full = motors_with_inductance_friction_and_backlash();
    let algebraic_full = MotorConfig { inductance: 0.0, ..full };
    vec![
        ("thesis (L = 0)", thesis),
        ("L = 2 mH", inductive),
        ("L, friction, backlash", full),
        ("L = 0, friction, backlash", algebraic_full),
    ]
}

/// Outputs (didt, current, tau) of both motors as one vector of 6.
fn values(m: &DcMotors, va: Vec2, w: Vec2) -> [f64; 6] {
    let s = m.sensitivity(va, w);
    [s.didt[0], s.didt[1], s.current[0], s.current[1], s.tau[0], s.tau[1]]
}

/// Diagonal Jacobians of (didt, current, tau) by (i, Va, w): `jac[q][v][m]`.
fn analytic(s: &MotorSensitivity) -> [[[f64; 2]; 3]; 3] {
    [s.d_didt, s.d_current, s.d_tau].map(|p| [p.di, p.dva, p.dw])
}

/// Worst relative error of the analytic Jacobian against central differences (all 6 × 6
/// entries, the off-diagonal ones must vanish); `None` if a kink lies within a step.
fn worst_error(m: &DcMotors, va: Vec2, w: Vec2, jac: &[[[f64; 2]; 3]; 3]) -> Option<f64> {
    let c = &m.config;
    let h = 1e-6;
    for k in 0..2 {
        let mut kinks = vec![c.constants.vmax, -c.constants.vmax];
        if c.backlash {
            kinks.extend([c.backlash_v_plus[k], c.backlash_v_minus[k]]);
        }
        if kinks.iter().any(|x| (va[k] - x).abs() < 10.0 * h) {
            return None;
        }
    }
    let mut worst: f64 = 0.0;
    for var in 0..3 {
        for col in 0..2 {
            let at = |e: f64| {
                let mut mm = *m;
                let (mut a, mut b) = (va, w);
                match var {
                    0 => mm.current[col] += e,
                    1 => a[col] += e,
                    _ => b[col] += e,
                }
                values(&mm, a, b)
            };
            let (p, n) = (at(h), at(-h));
            for q in 0..3 {
                for row in 0..2 {
                    let fd = (p[2 * q + row] - n[2 * q + row]) / (2.0 * h);
                    let an = if row == col { jac[q][var][row] } else { 0.0 };
                    let scale = jac[q].iter().fold(1.0f64, |s, v| s.max(v[row].abs()));
                    worst = worst.max((fd - an).abs() / scale);
                }
            }
        }
    }
    Some(worst)
}

#[test]
fn values_agree_with_the_exact_step_and_the_outputs() {
    let mut rng = Lcg(3);
    for (name, cfg) in configs() {
        for _ in 0..200 {
            let va = Vec2::new(40.0 * rng.next_f64() - 20.0, 40.0 * rng.next_f64() - 20.0);
            let w = Vec2::new(6.0 * rng.next_f64() - 3.0, 6.0 * rng.next_f64() - 3.0);
            let mut m = DcMotors::new(cfg);
            m.current = Vec2::new(20.0 * rng.next_f64() - 10.0, 20.0 * rng.next_f64() - 10.0);
            let s = m.sensitivity(va, w);
            if cfg.inductance > 0.0 {
                // di/dt is the slope at h = 0 of the exact zero-order-hold solution.
                let tau_e = cfg.inductance / cfg.constants.r;
                let h = 1e-4 * tau_e;
                let (mut p, mut n) = (m, m);
                p.step(va, w, h);
                n.step(va, w, -h);
                for k in 0..2 {
                    let slope = (p.current[k] - n.current[k]) / (2.0 * h);
                    assert!(
                        (slope - s.didt[k]).abs() <= 1e-7 * (1.0 + s.didt[k].abs()),
                        "{name}: di{k}/dt {} vs {slope}",
                        s.didt[k]
                    );
                }
                // The torque of the state current, as MotorOutputMode::State reports it.
                let mut st = m;
                st.config.output_mode = MotorOutputMode::State;
                st.held = [va, w];
                let o = st.output(va, w);
                assert_eq!(s.tau, [o.tau[0], o.tau[1]], "{name}");
                assert_eq!(s.current, [m.current[0], m.current[1]], "{name}");
            } else {
                assert_eq!(s.didt, [0.0; 2]);
                let o = m.output(va, w);
                assert_eq!(s.tau, [o.tau[0], o.tau[1]], "{name}");
                assert_eq!(s.current, [o.i[0], o.i[1]], "{name}");
            }
        }
    }
}

#[test]
fn jacobians_match_finite_differences() {
    let mut rng = Lcg(5);
    for (name, cfg) in configs() {
        let mut checked = 0;
        let mut worst: f64 = 0.0;
        for _ in 0..300 {
            // Voltages across both saturation limits and the dead zone.
            let va = Vec2::new(40.0 * rng.next_f64() - 20.0, 3.0 * rng.next_f64() - 1.5);
            let w = Vec2::new(4.0 * rng.next_f64() - 2.0, 4.0 * rng.next_f64() - 2.0);
            let mut m = DcMotors::new(cfg);
            m.current = Vec2::new(10.0 * rng.next_f64() - 5.0, 10.0 * rng.next_f64() - 5.0);
            let jac = analytic(&m.sensitivity(va, w));
            if let Some(e) = worst_error(&m, va, w, &jac) {
                assert!(e < 1e-6, "{name}: Va = {va:?}, w = {w:?}, i = {:?}: relative difference {e:.2e}", m.current);
                worst = worst.max(e);
                checked += 1;
            }
        }
        assert!(checked > 250, "{name}: only {checked} points away from the kinks");
        println!("{name}: worst relative difference {worst:.2e} over {checked} points");
    }
}

#[test]
fn a_wrong_entry_is_detected() {
    let (_, cfg) = configs()[2];
    let mut m = DcMotors::new(cfg);
    m.current = Vec2::new(1.0, -2.0);
    let (va, w) = (Vec2::new(3.0, -2.0), Vec2::new(0.4, -0.7));
    let jac = analytic(&m.sensitivity(va, w));
    assert!(worst_error(&m, va, w, &jac).unwrap() < 1e-6);
    for q in 0..3 {
        for v in 0..3 {
            let mut bad = jac;
            bad[q][v][1] += 1e-4 * (1.0 + bad[q][v][1].abs());
            assert!(worst_error(&m, va, w, &bad).unwrap() > 1e-6, "a wrong entry [{q}][{v}] went unnoticed");
        }
    }
}

#[test]
fn kinks_take_the_slope_of_the_flat_piece() {
    let (_, cfg) = configs()[2];
    let m = DcMotors::new(cfg);
    let vmax = cfg.constants.vmax;
    let (hi, lo) = (cfg.backlash_v_plus[0], cfg.backlash_v_minus[0]);
    // (Va, slope, direction of the flat piece from Va or 0 inside a linear piece).
    for (va, slope, flat) in [
        (vmax, 0.0, 1.0),
        (-vmax, 0.0, -1.0),
        (vmax - 1e-9, 1.0, 0.0),
        (vmax + 1e-9, 0.0, 1.0),
        (hi, 0.0, -1.0),
        (hi + 1e-9, 1.0, 0.0),
        (lo, 0.0, 1.0),
        (lo - 1e-9, 1.0, 0.0),
        (0.5 * (lo + hi), 0.0, 1.0),
    ] {
        assert_eq!(m.effective_voltage_slope(va, 0), slope, "slope at Va = {va}");
        // A zero slope at a kink is the one-sided derivative towards the flat piece: the value
        // does not change that way.
        if flat != 0.0 {
            assert_eq!(m.effective_voltage(va + flat * 1e-7, 0), m.effective_voltage(va, 0), "flat side at Va = {va}");
        }
    }
    assert!(m.effective_voltage_slope(f64::NAN, 0).is_nan());
    // Without backlash only the saturation has kinks.
    let plain = DcMotors::new(MotorConfig::default());
    assert_eq!(plain.effective_voltage_slope(0.0, 0), 1.0);
    assert_eq!(plain.effective_voltage_slope(vmax, 1), 0.0);
}

//! The analytic sensitivities of the reduced ODE (`OdeEquations::sensitivity`): the values agree
//! with `derivative`, `derivative_reference` (of the oracles) and `OdePlant::output`, and every Jacobian entry
//! agrees with central finite differences (Richardson-extrapolated) of the same equations, at
//! regular configurations, near (not at) the singular set and with an end-effector load. A
//! deliberately wrong entry makes the comparison fail.
mod plant_common;

use fivebar_core::physics::{DriveTrain, Friction, RobotParams, Vec2, CONFIG1_Q, CONFIG2_Q};
use fivebar_core::plant::{Formulation, OdeEquations, OdeOutput, OdePlant, Plant, PlantConfig, ReducedSensitivity};
use fivebar_core_oracles::OdeReference;
use plant_common::Lcg;

const TOL: f64 = 1e-6;

fn equations(params: &RobotParams, u: Vec2) -> OdeEquations {
    let mut eq = OdeEquations::new(params, 1e-4, 1e-8, 1e-10);
    eq.u = u;
    eq
}

/// The function values at x: ẋ (4) followed by the outputs (8).
fn values(eq: &OdeEquations, x: &[f64; 4]) -> Vec<f64> {
    let s = eq.sensitivity(x).expect("regular state");
    s.xdot.iter().chain(&s.outputs).copied().collect()
}

/// Richardson-extrapolated central difference of `f` with step `h` (error O(h⁴)). The step is
/// rounded to a power of two, so that x ± h and x ± h/2 are exact for the |x| < 4 used here
/// (near the singular set the steps are a few hundred ulps, and an inexact step would be an
/// error of the same relative size).
fn central(f: &dyn Fn(f64) -> Vec<f64>, h: f64) -> Vec<f64> {
    let h = 2f64.powi(h.log2().round() as i32);
    let d = |h: f64| -> Vec<f64> {
        let (p, m) = (f(h), f(-h));
        p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect()
    };
    let (d1, d2) = (d(h), d(0.5 * h));
    d2.iter().zip(&d1).map(|(a, b)| (4.0 * a - b) / 3.0).collect()
}

/// The analytic Jacobian rows (ẋ then outputs) by x (4 columns) and by u (2 columns).
fn analytic(s: &ReducedSensitivity) -> (Vec<[f64; 4]>, Vec<[f64; 2]>) {
    let mut jx: Vec<[f64; 4]> = s.dxdot_dx.to_vec();
    jx.extend_from_slice(&s.doutputs_dx);
    let mut ju: Vec<[f64; 2]> = s.dxdot_du.to_vec();
    ju.extend(std::iter::repeat_n([0.0; 2], s.outputs.len()));
    (jx, ju)
}

/// Worst error |fd - analytic| / max(|analytic|, largest entry of that row), over all entries.
/// Each row is one function (q̈_i or one output), so its entries are compared against the size
/// of that function's gradient.
fn worst_error(eq: &OdeEquations, x: &[f64; 4], jx: &[[f64; 4]], ju: &[[f64; 2]], h_angle: f64) -> f64 {
    let rows = jx.len();
    // Difference quotients, one column per direction: x0..x3, then u0, u1.
    let mut cols: Vec<Vec<f64>> = (0..4)
        .map(|j| {
            // Angles move by h_angle, rates by a step of the same relative size.
            let h = if j < 2 { h_angle } else { h_angle * (1.0 + x[j].abs()) };
            let f = |e: f64| {
                let mut y = *x;
                y[j] += e;
                values(eq, &y)
            };
            central(&f, h)
        })
        .collect();
    cols.extend((0..2).map(|j| {
        let f = |e: f64| {
            let mut e2 = eq.clone();
            e2.u[j] += e;
            values(&e2, x)
        };
        central(&f, 1e-3 * (1.0 + eq.u[j].abs()))
    }));
    let mut worst: f64 = 0.0;
    for i in 0..rows {
        let scale = jx[i].iter().chain(&ju[i]).fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.0, "row {i} of the Jacobian is zero");
        for (an, col) in jx[i].iter().chain(&ju[i]).zip(&cols) {
            let fd = col[i];
            worst = worst.max((fd - an).abs() / an.abs().max(scale));
        }
    }
    worst
}

/// q1 on the segment from Configuration 1 (q2 = 90°) towards q1 = 180° where
/// |sin(q1+q3-q2-q4)| = target (links 3 and 4 stretch into a line at the end of that segment).
fn near_singular_q1(params: &RobotParams, target: f64) -> f64 {
    let geom = params.geometry();
    let regular = |q1: f64| {
        geom.sigma(&Vec2::new(q1, CONFIG1_Q[1])).map(|qp| geom.singularity(&qp).abs() > target).unwrap_or(false)
    };
    let (mut lo, mut hi) = (CONFIG1_Q[0], std::f64::consts::PI);
    assert!(regular(lo) && !regular(hi));
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if regular(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// States (q1, q2, q̇1, q̇2) and torques to test: the two configurations of Fig. 3-1, random
/// regular states, and states at |sin(q1+q3-q2-q4)| = 1e-2 and 1e-3 with nonzero rates.
fn cases(params: &RobotParams) -> Vec<([f64; 4], Vec2, f64)> {
    let geom = params.geometry();
    let mut rng = Lcg(7);
    let mut out = vec![
        ([CONFIG1_Q[0], CONFIG1_Q[1], 0.0, 0.0], Vec2::zeros(), 1e-4),
        ([CONFIG1_Q[0], CONFIG1_Q[1], 0.7, -1.1], Vec2::new(0.3, -0.2), 1e-4),
        ([CONFIG2_Q[0], CONFIG2_Q[1], -0.4, 2.0], Vec2::new(-1.0, 0.5), 1e-4),
    ];
    while out.len() < 23 {
        let q = Vec2::new(0.5 + 2.2 * rng.next_f64(), 0.2 + 2.2 * rng.next_f64());
        let regular = geom.sigma(&q).map(|qp| geom.singularity(&qp).abs() > 0.05).unwrap_or(false);
        if !regular {
            continue;
        }
        let qd = [6.0 * rng.next_f64() - 3.0, 6.0 * rng.next_f64() - 3.0];
        let u = Vec2::new(4.0 * rng.next_f64() - 2.0, 4.0 * rng.next_f64() - 2.0);
        out.push(([q[0], q[1], qd[0], qd[1]], u, 1e-4));
    }
    for target in [1e-2, 1e-3] {
        let q1 = near_singular_q1(params, target);
        // Near the stretched-out singular set the measure behaves like the square root of the
        // distance δ in q1 to it (δ ≈ measure²), and the k-th derivatives like δ^(1/2-k): steps
        // of δ/300 balance the truncation error of the extrapolated difference quotient, of order
        // (1/300)⁴, against the rounding errors of the values, of relative order ε/measure².
        out.push(([q1, CONFIG1_Q[1], 0.3, -0.2], Vec2::new(0.5, 0.1), 3e-3 * target * target));
    }
    out
}

fn params_sets() -> [(&'static str, RobotParams); 2] {
    [("no load", RobotParams::thesis()), ("161 g load", RobotParams::thesis().with_load(0.161))]
}

#[test]
fn values_agree_with_derivative_and_plant_output() {
    for (name, params) in params_sets() {
        for (x, u, _) in cases(&params) {
            let eq = equations(&params, u);
            let s = eq.sensitivity(&x).unwrap();
            let d = eq.derivative(&x).unwrap();
            assert_eq!(s.xdot, d, "{name}: ẋ at {x:?} must be bit-identical to derivative");
            // The reference computes σ through arctangents and ρ from libm's sines: the two agree
            // to rounding, amplified near the singular set by the conditioning of σ there
            // (the height of the end effector over the elbow line is a square root whose radicand
            // is of order measure², so ρ = -B⁻¹A, with B of order measure, carries relative
            // rounding errors of order ε/measure²).
            let r = eq.derivative_reference(&x).unwrap();
            let measure = s.outputs[OdeOutput::Singularity as usize].abs();
            let scale = r.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (i, (a, b)) in s.xdot.iter().zip(&r).enumerate() {
                let rel = (a - b).abs() / scale;
                let tol = 1e-14 / measure.min(1.0).powi(2);
                assert!(rel <= tol, "{name}: measure {measure:.1e}: ẋ{i} {a} vs reference {b}");
            }
            // The plant's outputs at the same state (they do not depend on the torque).
            let cfg = PlantConfig {
                params,
                formulation: Formulation::ReducedOde,
                singularity_threshold: 1e-4,
                ..PlantConfig::default()
            };
            let plant = OdePlant::new(cfg, Vec2::new(x[0], x[1]), Vec2::new(x[2], x[3])).unwrap();
            let o = plant.output();
            let expected = [o.q[2], o.q[3], o.qd[2], o.qd[3], o.ee[0], o.ee[1], o.energy, o.singularity];
            for (k, o) in OdeOutput::ALL.iter().enumerate() {
                assert_eq!(s.outputs[k], expected[k], "{name}: output {o:?} at {x:?}");
                assert_eq!(*o as usize, k);
            }
            assert!(o.phi_norm < 1e-12, "phi_norm is zero on the reduced model: {}", o.phi_norm);
        }
    }
}

#[test]
fn jacobians_match_finite_differences() {
    for (name, params) in params_sets() {
        let mut worst: f64 = 0.0;
        for (x, u, h) in cases(&params) {
            let eq = equations(&params, u);
            let s = eq.sensitivity(&x).unwrap();
            let (jx, ju) = analytic(&s);
            let w = worst_error(&eq, &x, &jx, &ju, h);
            assert!(w < TOL, "{name}: at x = {x:?}, u = {u:?}: worst relative difference {w:.2e}");
            worst = worst.max(w);
        }
        println!("{name}: worst relative difference of the analytic Jacobians {worst:.2e}");
    }
}

/// With joint friction (DT.1) on all four joints, Stribeck term included and a regularisation
/// width that the random rates of `cases` cross, the Jacobians still match the differences, and
/// friction changes them (so the comparison sees the friction terms).
#[test]
fn jacobians_with_friction_match_finite_differences() {
    let drive = DriveTrain {
        friction: Friction {
            coulomb: [0.05, 0.04, 0.02, 0.03],
            viscous: [0.02, 0.03, 0.01, 0.01],
            stribeck: [0.03, 0.02, 0.01, 0.01],
            stribeck_velocity: 0.3,
            velocity_scale: 0.2,
        },
        ..DriveTrain::default()
    };
    for (name, params) in params_sets() {
        for (x, u, h) in cases(&params) {
            let rigid = equations(&params, u);
            let eq = rigid.clone().with_drive(&drive);
            let s = eq.sensitivity(&x).unwrap();
            assert_eq!(s.xdot, eq.derivative(&x).unwrap(), "{name}: ẋ with friction at {x:?}");
            let (jx, ju) = analytic(&s);
            let w = worst_error(&eq, &x, &jx, &ju, h);
            assert!(w < TOL, "{name}: friction, x = {x:?}, u = {u:?}: worst relative difference {w:.2e}");
            let (jx0, _) = analytic(&rigid.sensitivity(&x).unwrap());
            let changed = (0..jx.len()).any(|r| (0..4).any(|c| (jx[r][c] - jx0[r][c]).abs() > 1e-9));
            assert!(changed, "{name}: friction must change the Jacobian at {x:?}");
        }
    }
}

#[test]
fn a_wrong_entry_is_detected() {
    let params = RobotParams::thesis();
    let (x, u, h) = cases(&params)[1];
    let eq = equations(&params, u);
    let s = eq.sensitivity(&x).unwrap();
    let (jx, ju) = analytic(&s);
    assert!(worst_error(&eq, &x, &jx, &ju, h) < TOL);
    // One entry of each block off by 1e-4 of its row's size: every one must be caught.
    for (i, j) in [(2, 0), (3, 3), (4, 1), (7, 2), (10, 0), (11, 1)] {
        let mut bad = jx.clone();
        let scale = bad[i].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        bad[i][j] += 1e-4 * scale;
        assert!(worst_error(&eq, &x, &bad, &ju, h) > TOL, "a wrong ∂(row {i})/∂x{j} went unnoticed");
    }
    let mut bad = ju.clone();
    bad[3][0] *= 1.0 + 1e-4;
    assert!(worst_error(&eq, &x, &jx, &bad, h) > TOL, "a wrong ∂q̈2/∂u1 went unnoticed");
}

#[test]
fn fails_where_derivative_fails() {
    let eq = equations(&RobotParams::thesis(), Vec2::zeros());
    let x = [std::f64::consts::PI, 0.0, 0.0, 0.0];
    assert_eq!(eq.sensitivity(&x).unwrap_err(), eq.derivative(&x).unwrap_err());
    let x = [f64::NAN, 1.0, 0.0, 0.0];
    assert_eq!(eq.sensitivity(&x).unwrap_err(), eq.derivative(&x).unwrap_err());
}

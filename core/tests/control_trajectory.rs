//! Reference trajectories: analytic q̇_d, q̈_d against finite differences of q_d,
//! the IK working mode against σ, singularity margins and refusals.

use fivebar_core::control::sampled::{ControllerConfig, SampledController};
use fivebar_core::control::trajectory::{
    Direction, SingularityKind, Trajectory, TrajectoryError, DEFAULT_SINGULARITY_THRESHOLD,
};
use fivebar_core::physics::{RobotParams, CONFIG1_Q};

fn all_tracking() -> Vec<(String, Trajectory)> {
    let mut v = Vec::new();
    for r in [0.05, 0.1, 0.15, 0.2] {
        for f in [0.05, 0.1, 0.2] {
            v.push((format!("circle r={r} f={f}"), Trajectory::circle(r, f)));
        }
    }
    for (phase, direction) in [(1.0, Direction::Clockwise), (-2.5, Direction::CounterClockwise)] {
        v.push((
            format!("circle r=0.15 f=0.1 phase={phase} {direction:?}"),
            Trajectory::Circle { r: 0.15, f: 0.1, phase, direction },
        ));
    }
    v.push(("line".into(), Trajectory::thesis_line()));
    v.push(("square".into(), Trajectory::thesis_square()));
    v
}

/// Central differences of q_d (step h, error O(h²)) against the analytic q̇_d and of q̇_d against
/// q̈_d, at 200 points of each trajectory away from the corners (where q̇_d jumps).
#[test]
fn derivatives_match_finite_differences() {
    let geom = RobotParams::thesis().geometry();
    for (name, traj) in all_tracking() {
        let dur = traj.nominal_duration();
        let h = 1e-5;
        let mut worst: f64 = 0.0;
        for i in 0..200 {
            let t = dur * (i as f64 + 0.5) / 200.0;
            // Skip points within 2h of a square corner or the line's end.
            let corner = match traj {
                Trajectory::Square { .. } => ((t / 2.0).round() * 2.0 - t).abs() < 1e-3,
                Trajectory::Line { .. } => (t - dur).abs() < 1e-3,
                _ => false,
            };
            if corner {
                continue;
            }
            let r = traj.reference(&geom, t).unwrap();
            let rp = traj.reference(&geom, t + h).unwrap();
            let rm = traj.reference(&geom, t - h).unwrap();
            for j in 0..2 {
                let fd_v = (rp.q[j] - rm.q[j]) / (2.0 * h);
                let fd_a = (rp.qd[j] - rm.qd[j]) / (2.0 * h);
                let scale_v = r.qd.norm().max(1e-3);
                let scale_a = r.qdd.norm().max(r.qd.norm() * r.qd.norm()).max(1e-3);
                let ev = (fd_v - r.qd[j]).abs() / scale_v;
                let ea = (fd_a - r.qdd[j]).abs() / scale_a;
                assert!(ev < 1e-6, "{name} t={t}: q̇_d{j} = {} vs FD {fd_v} (rel {ev:e})", r.qd[j]);
                assert!(ea < 1e-6, "{name} t={t}: q̈_d{j} = {} vs FD {fd_a} (rel {ea:e})", r.qdd[j]);
                worst = worst.max(ev).max(ea);
            }
        }
        println!("{name}: worst relative FD mismatch {worst:.2e}");
    }
}

/// The IK working mode CONFIG1 and σ (assembly mode of Configuration 1) describe the same
/// configurations along every path (so the controller's σ(q_d) matches the reference q'_d).
#[test]
fn ik_working_mode_agrees_with_sigma() {
    let geom = RobotParams::thesis().geometry();
    for (name, traj) in all_tracking() {
        let dur = traj.nominal_duration();
        for i in 0..100 {
            let t = dur * i as f64 / 100.0;
            let r = traj.reference(&geom, t).unwrap();
            let s = geom.sigma(&r.q).unwrap();
            assert!((s - r.qp).norm() < 1e-9, "{name} t={t}: IK q' {:?} vs σ {:?}", r.qp, s);
            assert!((geom.end_effector(&s) - r.ee).norm() < 1e-9);
        }
    }
}

/// Path shapes: circle starts at the top and runs counter-clockwise; the square visits its
/// apexes at t = 0, 2, 4, 6 s; the line ends at t = 6 s and holds.
#[test]
fn path_conventions() {
    let c = Trajectory::circle(0.2, 0.2);
    let (p0, v0, _) = c.cartesian(0.0).unwrap();
    assert!((p0[0]).abs() < 1e-15 && (p0[1] - 0.85).abs() < 1e-15);
    assert!(v0[0] < 0.0, "counter-clockwise from the top goes left");
    let (pq, _, _) = c.cartesian(1.25).unwrap(); // quarter period: leftmost point
    assert!((pq[0] + 0.2).abs() < 1e-12 && (pq[1] - 0.65).abs() < 1e-12);
    let s = Trajectory::thesis_square();
    for (t, x, y) in [(0.0, -0.1, 0.6), (2.0, 0.1, 0.6), (4.0, 0.1, 0.8), (6.0, -0.1, 0.8), (8.0, -0.1, 0.6)] {
        let (p, _, _) = s.cartesian(t).unwrap();
        assert!((p[0] - x).abs() < 1e-12 && (p[1] - y).abs() < 1e-12, "square at {t}: {p:?}");
    }
    let (_, v_before, _) = s.cartesian(1.999).unwrap();
    let (_, v_after, _) = s.cartesian(2.0).unwrap();
    assert!((v_before - nalgebra::Vector2::new(0.1, 0.0)).norm() < 1e-12);
    assert!((v_after - nalgebra::Vector2::new(0.0, 0.1)).norm() < 1e-12, "right-continuous at the corner");
    let l = Trajectory::thesis_line();
    assert!((l.nominal_duration() - 6.0).abs() < 1e-12);
    let (p, v, _) = l.cartesian(7.0).unwrap();
    assert!((p[0] - 0.288).abs() < 1e-12 && v.norm() == 0.0);
}

/// Margins of the thesis's paths from the singular sets; all pass the default threshold.
#[test]
fn thesis_paths_are_regular_and_margins_reported() {
    let geom = RobotParams::thesis().geometry();
    let mut all = all_tracking();
    all.push(("set point 1-2-1".into(), Trajectory::set_point_1_2_1(5.0)));
    for (name, traj) in all {
        let m = traj.validate(&geom, Some(CONFIG1_Q), DEFAULT_SINGULARITY_THRESHOLD).unwrap();
        println!(
            "{name}: min |sin(q1+q3-q2-q4)| = {:.4} (t = {:.3} s), min(|sin q3|,|sin q4|) = {:.4} (t = {:.3} s)",
            m.constraint, m.constraint_t, m.arm, m.arm_t
        );
        assert!(m.constraint >= DEFAULT_SINGULARITY_THRESHOLD);
        if !traj.is_set_point() {
            assert!(m.arm >= DEFAULT_SINGULARITY_THRESHOLD);
        }
    }
}

#[test]
fn refuses_bad_trajectories() {
    let geom = RobotParams::thesis().geometry();
    // Circle of radius 1 m centred at (0, -0.15): its leftmost point is out of reach.
    let e = Trajectory::circle(1.0, 0.1).validate(&geom, None, 0.1).unwrap_err();
    assert!(
        matches!(e, TrajectoryError::LeavesWorkspace { .. } | TrajectoryError::TooCloseToSingularity { .. }),
        "{e}"
    );
    println!("{e}");
    // A line close to the top of the workspace: arms nearly stretched.
    let e = Trajectory::Line { from: [-0.05, 0.905], to: [0.05, 0.905], speed: 0.1 }
        .validate(&geom, None, 0.1)
        .unwrap_err();
    println!("{e}");
    assert!(matches!(
        e,
        TrajectoryError::TooCloseToSingularity { kind: SingularityKind::ArmStretched, .. }
            | TrajectoryError::LeavesWorkspace { .. }
    ));
    // The circle r = 0.2 has min |sin(q1+q3-q2-q4)| ≈ 0.259 at its bottom (t = 2.5 s at f = 0.2):
    // a threshold of 0.3 must refuse it there with the constraint measure.
    let e = Trajectory::circle(0.2, 0.2).validate(&geom, None, 0.3).unwrap_err();
    println!("{e}");
    match e {
        TrajectoryError::TooCloseToSingularity { kind, t, ee, .. } => {
            assert_eq!(kind, SingularityKind::Constraint);
            assert!(
                (t - 2.5).abs() < 0.01 && ee[0].abs() < 1e-3 && (ee[1] - 0.45).abs() < 1e-3,
                "t = {t}, ee = {ee:?}"
            );
        }
        other => panic!("expected a singularity refusal, got {other}"),
    }
    let e = Trajectory::circle(-0.1, 0.1).validate(&geom, None, 0.1).unwrap_err();
    assert!(matches!(e, TrajectoryError::BadParameter { .. }));
    let e = Trajectory::Line { from: [0.0, 0.7], to: [0.0, 0.7], speed: 0.1 }.validate(&geom, None, 0.1).unwrap_err();
    assert!(matches!(e, TrajectoryError::BadParameter { .. }));
    // Set point to an unassemblable target.
    let e = Trajectory::SetPoint { first: [0.0, std::f64::consts::PI], second: CONFIG1_Q, switch_time: 1.0 }
        .validate(&geom, Some(CONFIG1_Q), 0.1)
        .unwrap_err();
    println!("{e}");
}

/// The circle's start phase and direction: θ(t) = φ0 + s ω t, p = c + r(-sin θ, cos θ). The start
/// point is where φ0 puts it; a phase shift is a time shift; clockwise with φ0 is the mirror image
/// x → -x of counter-clockwise with -φ0; the default is φ0 = 0, counter-clockwise (the top point).
#[test]
fn circle_start_phase_and_direction() {
    let geom = RobotParams::thesis().geometry();
    let (r, f) = (0.15, 0.1);
    let w = 2.0 * std::f64::consts::PI * f;
    let circle = |phase, direction| Trajectory::Circle { r, f, phase, direction };
    assert_eq!(Trajectory::circle(r, f), circle(0.0, Direction::CounterClockwise));
    let top = Trajectory::circle(r, f).reference(&geom, 0.0).unwrap().ee;
    assert_eq!((top[0], top[1]), (0.0, 0.85));
    for phase in [0.3, 1.2, -2.0, 3.0] {
        let p0 = circle(phase, Direction::Clockwise).reference(&geom, 0.0).unwrap().ee;
        assert!((p0[0] + r * phase.sin()).abs() < 1e-15 && (p0[1] - (0.85 - r + r * phase.cos())).abs() < 1e-15);
        for t in [0.0, 0.7, 3.1, 8.9] {
            let shifted = circle(phase, Direction::CounterClockwise).reference(&geom, t).unwrap();
            let later = circle(0.0, Direction::CounterClockwise).reference(&geom, t + phase / w).unwrap();
            assert!(
                (shifted.q - later.q).norm() < 1e-12 && (shifted.qd - later.qd).norm() < 1e-12,
                "phase {phase} t {t}"
            );
            let cw = circle(phase, Direction::Clockwise).cartesian(t).unwrap();
            let ccw = circle(-phase, Direction::CounterClockwise).cartesian(t).unwrap();
            for (a, b) in [(cw.0, ccw.0), (cw.1, ccw.1), (cw.2, ccw.2)] {
                assert!((a[0] + b[0]).abs() < 1e-14 && (a[1] - b[1]).abs() < 1e-14, "mirror at phase {phase} t {t}");
            }
        }
    }
}

/// A circle whose start point is out of reach is refused by name before anything else is checked.
#[test]
fn refuses_an_unreachable_start() {
    let geom = RobotParams::thesis().geometry();
    let bad =
        Trajectory::Circle { r: 1.0, f: 0.1, phase: std::f64::consts::PI, direction: Direction::CounterClockwise };
    let e = bad.check_start(&geom).unwrap_err();
    assert!(matches!(e, TrajectoryError::StartUnreachable { .. }), "{e}");
    // the controller refuses it at initialization with that error
    let mut cfg = ControllerConfig::default();
    cfg.set_trajectory(bad);
    assert_eq!(SampledController::new(cfg).unwrap_err().to_string(), e.to_string());
    let msg = e.to_string();
    println!("{msg}");
    assert!(
        msg.contains("circle_phase = 3.14159") && msg.contains("circle_r = 1 m") && msg.contains("0.0000, -1.1500) m"),
        "{msg}"
    );
    let line = Trajectory::Line { from: [0.0, 1.5], to: [0.0, 0.7], speed: 0.1 };
    let e = line.check_start(&geom).unwrap_err();
    assert!(
        matches!(e, TrajectoryError::StartUnreachable { .. })
            && e.to_string().contains("line_x0 = 0 m, line_y0 = 1.5 m"),
        "{e}"
    );
    assert!(Trajectory::Circle { r: 0.2, f: 0.2, phase: 2.0, direction: Direction::Clockwise }
        .validate(&geom, None, 0.1)
        .is_ok());
}

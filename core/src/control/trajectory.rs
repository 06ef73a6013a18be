//! Reference trajectories of chapters 3-5: the set point Configuration 1 → 2 → 1 (section 3.2),
//! and the circle, line and square of section 4.2, with q_d, q̇_d, q̈_d computed analytically
//! through the inverse kinematics ([`Geometry::inverse_kinematics_motion`]).
//!
//! Conventions (documented in docs/control.md):
//! * circle: centre (0, 0.85 - r), radius r, angular rate ω = 2πf, start phase φ0 (the angle of the
//!   start point from the top of the circle, counter-clockwise) and direction s = +1
//!   (counter-clockwise) or -1 (clockwise): θ(t) = φ0 + s ω t, p(t) = c + r(-sin θ, cos θ). The
//!   default φ0 = 0, s = +1 is the thesis's start at the top point (0, 0.85), counter-clockwise;
//! * line: from (-0.312, 0.7) to (0.288, 0.7) at constant speed 0.1 m/s (6 s), then holding the
//!   end point (velocity jumps 0.1 → 0 m/s there);
//! * square: apexes (-0.1, 0.6) → (0.1, 0.6) → (0.1, 0.8) → (-0.1, 0.8) → back, counter-clockwise
//!   at 0.1 m/s, periodic with period 8 s. At a corner the path velocity jumps by 90° (|Δṗ| =
//!   0.1·√2 m/s): the reference is the piecewise-linear constant-speed profile of the thesis, with
//!   p̈ = 0 on each side; exactly at a corner the outgoing segment is used (right-continuous).
//!   No blending: the jump in q̇_d is what the controllers see (as on the real robot).
//! * set point: q_d = `first` for t < `switch_time`, `second` afterwards; q̇_d = q̈_d = 0.
//!
//! A tracking task starts at rest at q_d(0) by default (see [`StartState`]).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

use crate::physics::{Geometry, JointMotion, KinematicsError, Vec2, Vec4, WorkingMode, CONFIG1_Q, CONFIG2_Q};

/// One reference point: independent joints (q1, q2) with their rates, all four joints of the
/// reference (q3d, q4d from σ or the IK) and the desired end-effector position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// q_d = (q1d, q2d).
    pub q: Vec2,
    /// q̇_d.
    pub qd: Vec2,
    /// q̈_d.
    pub qdd: Vec2,
    /// All four joints of the reference configuration.
    pub qp: Vec4,
    /// Desired end effector (x_d, y_d).
    pub ee: Vec2,
}

impl Reference {
    /// The reference of the joint motion `m` that moves the end effector along `ee`.
    #[inline(always)]
    pub fn from_motion(m: JointMotion, ee: Vec2) -> Self {
        let JointMotion { q, qd, qdd } = m;
        Reference { q: Vec2::new(q[0], q[1]), qd: Vec2::new(qd[0], qd[1]), qdd: Vec2::new(qdd[0], qdd[1]), qp: q, ee }
    }
}

/// Path of the end effector or joint targets.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Trajectory {
    /// Set point (section 3.2): joint targets (q1, q2) in rad, `first` until `switch_time` (s),
    /// then `second`.
    SetPoint { first: [f64; 2], second: [f64; 2], switch_time: f64 },
    /// Circle of radius `r` (m) centred at (0, 0.85 - r) at tracking frequency `f` (Hz), starting
    /// at the angle `phase` (rad) from the top point, counter-clockwise, running in `direction`.
    Circle { r: f64, f: f64, phase: f64, direction: Direction },
    /// Straight line from `from` to `to` (m) at `speed` (m/s), then holding `to`.
    Line { from: [f64; 2], to: [f64; 2], speed: f64 },
    /// Closed polygon through the four apexes at `speed` (m/s), periodic.
    Square { apexes: [[f64; 2]; 4], speed: f64 },
}

/// The sense in which the circle is run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Direction {
    /// Counter-clockwise (the thesis's circle, Fig. 4-1).
    CounterClockwise,
    Clockwise,
}

impl Direction {
    /// +1 counter-clockwise, -1 clockwise.
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            Direction::CounterClockwise => 1.0,
            Direction::Clockwise => -1.0,
        }
    }
}

/// How the plant is initialised for a task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StartState {
    /// q(0) = q_d(0), q̇(0) = 0 (the robot waits at the start point; the default).
    AtRest,
    /// q(0) = q_d(0), q̇(0) = q̇_d(0) (zero initial tracking error).
    OnTrajectory,
}

/// A trajectory that cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub enum TrajectoryError {
    /// A parameter is not finite or out of range (e.g. r ≤ 0, f ≤ 0, speed ≤ 0).
    BadParameter { what: String },
    /// A point of the path is outside the workspace (the IK or σ fails there).
    LeavesWorkspace { t: f64, source: KinematicsError },
    /// The start point p(0) of a Cartesian path is outside the workspace; `parameters` names the
    /// parameters that place it (with their values).
    StartUnreachable { ee: [f64; 2], parameters: String, source: KinematicsError },
    /// The path comes closer to a singular configuration than allowed.
    TooCloseToSingularity { t: f64, kind: SingularityKind, measure: f64, threshold: f64, ee: [f64; 2] },
}

/// Which singular set a measure refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SingularityKind {
    /// |sin(q1+q3-q2-q4)| → 0: ψ_q' of (2.15) singular, ρ (2.14) undefined (the "singular region"
    /// of the thesis, where the two passive links are aligned).
    Constraint,
    /// |sin q3| or |sin q4| → 0: one arm stretched or folded, the inverse kinematics (2.24)/(2.25)
    /// loses rank (boundary of the workspace).
    ArmStretched,
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrajectoryError::BadParameter { what } => write!(f, "bad trajectory parameter: {what}"),
            TrajectoryError::LeavesWorkspace { t, source } => {
                write!(f, "trajectory leaves the workspace at t = {t:.4} s: {source}")
            }
            TrajectoryError::StartUnreachable { ee, parameters, source } => write!(
                f,
                "the start point ({:.4}, {:.4}) m of the trajectory ({parameters}) is not reachable: {source}; move the start point into the workspace",
                ee[0], ee[1]
            ),
            TrajectoryError::TooCloseToSingularity { t, kind, measure, threshold, ee } => write!(
                f,
                "trajectory comes too close to a singularity at t = {t:.4} s, end effector ({:.4}, {:.4}) m: {} = {measure:.4e} < {threshold:.4e}",
                ee[0],
                ee[1],
                match kind {
                    SingularityKind::Constraint => "|sin(q1+q3-q2-q4)|",
                    SingularityKind::ArmStretched => "min(|sin q3|, |sin q4|)",
                }
            ),
        }
    }
}
impl std::error::Error for TrajectoryError {}

/// Distances of a path from the singular sets (minimum over the path).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SingularityMargin {
    /// min over the path of |sin(q1+q3-q2-q4)|.
    pub constraint: f64,
    /// Where (s) it is attained.
    pub constraint_t: f64,
    /// min over the path of min(|sin q3|, |sin q4|) (enforced for Cartesian paths only).
    pub arm: f64,
    /// Where (s) it is attained.
    pub arm_t: f64,
}

/// Default threshold for both singularity measures (|sin| ≥ 0.1, i.e. at least ≈ 5.7° away).
pub const DEFAULT_SINGULARITY_THRESHOLD: f64 = 0.1;

/// Points per nominal duration at which [`Trajectory::singularity_margin`] samples a path.
pub const MARGIN_SAMPLES: usize = 2000;

impl Trajectory {
    /// The set point of section 3.2: Configuration 1 → Configuration 2 at t = 0, back to
    /// Configuration 1 at `switch_time` (the robot starts in Configuration 1).
    pub fn set_point_1_2_1(switch_time: f64) -> Self {
        Trajectory::SetPoint { first: CONFIG2_Q, second: CONFIG1_Q, switch_time }
    }
    /// Circle of section 4.2.1: from the top point, counter-clockwise.
    pub fn circle(r: f64, f: f64) -> Self {
        Trajectory::Circle { r, f, phase: 0.0, direction: Direction::CounterClockwise }
    }
    /// Line of section 4.2.2.
    pub fn thesis_line() -> Self {
        Trajectory::Line { from: [-0.312, 0.7], to: [0.288, 0.7], speed: 0.1 }
    }
    /// Square of section 4.2.3.
    pub fn thesis_square() -> Self {
        Trajectory::Square { apexes: [[-0.1, 0.6], [0.1, 0.6], [0.1, 0.8], [-0.1, 0.8]], speed: 0.1 }
    }

    /// True for the set-point task (laws (3.10), (3.17) instead of (4.11), (4.18)).
    pub fn is_set_point(&self) -> bool {
        matches!(self, Trajectory::SetPoint { .. })
    }

    /// The natural duration used for error norms: one period of the circle and square, the
    /// travel time of the line, 2 × switch_time for the set point.
    pub fn nominal_duration(&self) -> f64 {
        match *self {
            Trajectory::SetPoint { switch_time, .. } => 2.0 * switch_time,
            Trajectory::Circle { f, .. } => 1.0 / f,
            Trajectory::Line { from, to, speed } => ((to[0] - from[0]).hypot(to[1] - from[1])) / speed,
            Trajectory::Square { apexes, speed } => perimeter(&apexes) / speed,
        }
    }

    /// End-effector path point p, ṗ, p̈ at time t (Cartesian trajectories only).
    #[inline]
    pub fn cartesian(&self, t: f64) -> Option<(Vec2, Vec2, Vec2)> {
        match *self {
            Trajectory::SetPoint { .. } => None,
            Trajectory::Circle { r, f, phase, direction } => {
                // θ = φ0 + s ω t; with φ0 = 0, s = +1 exactly ω t (0 + x and 1·x are exact).
                let w = 2.0 * PI * f;
                let ws = direction.sign() * w;
                let (s, c) = (phase + ws * t).sin_cos();
                let centre = Vec2::new(0.0, 0.85 - r);
                Some((
                    centre + Vec2::new(-r * s, r * c),
                    Vec2::new(-r * ws * c, -r * ws * s),
                    Vec2::new(r * w * w * s, -r * w * w * c),
                ))
            }
            Trajectory::Line { from, to, speed } => {
                let (a, b) = (Vec2::new(from[0], from[1]), Vec2::new(to[0], to[1]));
                let len = (b - a).norm();
                let dir = (b - a) / len;
                let s = (speed * t.max(0.0)).min(len);
                let v = if t >= 0.0 && speed * t < len { dir * speed } else { Vec2::zeros() };
                Some((a + dir * s, v, Vec2::zeros()))
            }
            Trajectory::Square { apexes, speed } => {
                let per = perimeter(&apexes);
                let mut s = (speed * t).rem_euclid(per);
                for i in 0..4 {
                    let a = Vec2::new(apexes[i][0], apexes[i][1]);
                    let b = Vec2::new(apexes[(i + 1) % 4][0], apexes[(i + 1) % 4][1]);
                    let len = (b - a).norm();
                    if s < len || i == 3 {
                        let dir = (b - a) / len;
                        return Some((a + dir * s.min(len), dir * speed, Vec2::zeros()));
                    }
                    s -= len;
                }
                unreachable!()
            }
        }
    }

    /// The reference at time t: q_d, q̇_d, q̈_d of the independent joints, analytic
    /// (section 2.2 IK for Cartesian paths in working mode [`WorkingMode::CONFIG1`], σ for set points).
    pub fn reference(&self, geom: &Geometry, t: f64) -> Result<Reference, KinematicsError> {
        match *self {
            Trajectory::SetPoint { first, second, switch_time } => {
                let target = if t < switch_time { first } else { second };
                let q = Vec2::new(target[0], target[1]);
                let qp = geom.sigma(&q)?;
                Ok(Reference { q, qd: Vec2::zeros(), qdd: Vec2::zeros(), qp, ee: geom.end_effector(&qp) })
            }
            _ => {
                let (p, pd, pdd) = self.cartesian(t).expect("Cartesian trajectory");
                Ok(Reference::from_motion(geom.inverse_kinematics_motion(&p, &pd, &pdd, WorkingMode::CONFIG1)?, p))
            }
        }
    }

    fn check_parameters(&self) -> Result<(), TrajectoryError> {
        let bad = |what: String| Err(TrajectoryError::BadParameter { what });
        match *self {
            Trajectory::SetPoint { first, second, switch_time } => {
                if !(first.iter().chain(second.iter()).all(|v| v.is_finite())
                    && switch_time.is_finite()
                    && switch_time >= 0.0)
                {
                    return bad(format!("set point targets {first:?}, {second:?} and switch time {switch_time} must be finite, switch time >= 0"));
                }
            }
            Trajectory::Circle { r, f, phase, .. } => {
                if !(r.is_finite() && r > 0.0 && f.is_finite() && f > 0.0) {
                    return bad(format!("circle radius r = {r} m and frequency f = {f} Hz must be positive"));
                }
                if !phase.is_finite() {
                    return bad(format!("circle start phase = {phase} rad must be finite"));
                }
            }
            Trajectory::Line { from, to, speed } => {
                let len = (to[0] - from[0]).hypot(to[1] - from[1]);
                if !(len.is_finite() && len > 0.0 && speed.is_finite() && speed > 0.0) {
                    return bad(format!(
                        "line from {from:?} to {to:?} at {speed} m/s: length and speed must be positive"
                    ));
                }
            }
            Trajectory::Square { apexes, speed } => {
                let per = perimeter(&apexes);
                let degenerate = (0..4).any(|i| {
                    let (a, b) = (apexes[i], apexes[(i + 1) % 4]);
                    (b[0] - a[0]).hypot(b[1] - a[1]) <= 0.0
                });
                if !(per.is_finite() && !degenerate && speed.is_finite() && speed > 0.0) {
                    return bad(format!("square {apexes:?} at {speed} m/s: sides and speed must be positive"));
                }
            }
        }
        Ok(())
    }

    /// Minimum distance from the singular sets along the path (sampled at [`MARGIN_SAMPLES`]
    /// points of one nominal duration, plus every corner), or the first point outside the
    /// workspace.
    ///
    /// For the set point the path is the straight segment in (q1, q2) between the start
    /// `q_start` and the two targets (start → first → second), through σ.
    pub fn singularity_margin(
        &self,
        geom: &Geometry,
        q_start: Option<[f64; 2]>,
    ) -> Result<SingularityMargin, TrajectoryError> {
        self.check_parameters()?;
        let mut m = SingularityMargin { constraint: f64::INFINITY, constraint_t: 0.0, arm: f64::INFINITY, arm_t: 0.0 };
        let mut visit = |t: f64, qp: &Vec4| {
            let s = geom.singularity(qp).abs();
            if s < m.constraint {
                m.constraint = s;
                m.constraint_t = t;
            }
            let a = qp[2].sin().abs().min(qp[3].sin().abs());
            if a < m.arm {
                m.arm = a;
                m.arm_t = t;
            }
        };
        let n = MARGIN_SAMPLES;
        match *self {
            Trajectory::SetPoint { first, second, switch_time } => {
                let start = q_start.unwrap_or(CONFIG1_Q);
                for (seg, (a, b)) in [(start, first), (first, second)].into_iter().enumerate() {
                    for i in 0..=n {
                        let lam = i as f64 / n as f64;
                        let q = Vec2::new(a[0] + lam * (b[0] - a[0]), a[1] + lam * (b[1] - a[1]));
                        let t = if seg == 0 { 0.0 } else { switch_time };
                        let qp = geom.sigma(&q).map_err(|source| TrajectoryError::LeavesWorkspace { t, source })?;
                        visit(t, &qp);
                    }
                }
            }
            _ => {
                let dur = self.nominal_duration();
                let mut times: Vec<f64> = (0..=n).map(|i| dur * i as f64 / n as f64).collect();
                if let Trajectory::Square { apexes, speed } = *self {
                    let mut s = 0.0;
                    for i in 0..4 {
                        times.push(s / speed);
                        s += (apexes[(i + 1) % 4][0] - apexes[i][0]).hypot(apexes[(i + 1) % 4][1] - apexes[i][1]);
                    }
                }
                for t in times {
                    let (p, _, _) = self.cartesian(t).unwrap();
                    let qp = geom
                        .inverse_kinematics(p[0], p[1], WorkingMode::CONFIG1)
                        .map_err(|source| TrajectoryError::LeavesWorkspace { t, source })?;
                    // The IK point must also be the assembly mode σ gives (Configuration 1).
                    visit(t, &qp);
                }
            }
        }
        Ok(m)
    }

    /// Refuses a trajectory that leaves the workspace or comes within `threshold` of a singular
    /// set (both measures of [`SingularityMargin`]); returns the margin otherwise.
    pub fn validate(
        &self,
        geom: &Geometry,
        q_start: Option<[f64; 2]>,
        threshold: f64,
    ) -> Result<SingularityMargin, TrajectoryError> {
        let m = self.singularity_margin(geom, q_start)?;
        let ee_at = |t: f64| -> [f64; 2] {
            match self.reference(geom, t) {
                Ok(r) => [r.ee[0], r.ee[1]],
                Err(_) => [f64::NAN, f64::NAN],
            }
        };
        if m.constraint < threshold {
            return Err(TrajectoryError::TooCloseToSingularity {
                t: m.constraint_t,
                kind: SingularityKind::Constraint,
                measure: m.constraint,
                threshold,
                ee: ee_at(m.constraint_t),
            });
        }
        // For set points the arm measure is informational: the reference is a joint target and the
        // move from Configuration 1 to 2 passes q4 = 0 (arm 2 changes working mode), which is a
        // singularity of the inverse kinematics only, not of ρ or of the dynamics.
        if m.arm < threshold && !self.is_set_point() {
            return Err(TrajectoryError::TooCloseToSingularity {
                t: m.arm_t,
                kind: SingularityKind::ArmStretched,
                measure: m.arm,
                threshold,
                ee: ee_at(m.arm_t),
            });
        }
        Ok(m)
    }

    /// The start point p(0) of a Cartesian path must be reachable in the working mode of
    /// Configuration 1 (the error names the parameters that place it). The controller checks it
    /// at initialization before [`Trajectory::validate`].
    pub fn check_start(&self, geom: &Geometry) -> Result<(), TrajectoryError> {
        self.check_parameters()?;
        let parameters = match *self {
            Trajectory::SetPoint { .. } => return Ok(()),
            Trajectory::Circle { r, phase, direction, .. } => {
                format!("circle_r = {r} m, circle_phase = {phase} rad, direction = {direction:?}")
            }
            Trajectory::Line { from, .. } => format!("line_x0 = {} m, line_y0 = {} m", from[0], from[1]),
            Trajectory::Square { apexes, .. } => {
                format!("square_x1 = {} m, square_y1 = {} m", apexes[0][0], apexes[0][1])
            }
        };
        let (p, _, _) = self.cartesian(0.0).expect("Cartesian trajectory");
        match geom.inverse_kinematics(p[0], p[1], WorkingMode::CONFIG1) {
            Ok(_) => Ok(()),
            Err(source) => Err(TrajectoryError::StartUnreachable { ee: [p[0], p[1]], parameters, source }),
        }
    }

    /// Initial plant state (q, q̇) for this task.
    pub fn initial_state(
        &self,
        geom: &Geometry,
        start: StartState,
        set_point_start: [f64; 2],
    ) -> Result<(Vec2, Vec2), KinematicsError> {
        match self {
            Trajectory::SetPoint { .. } => Ok((Vec2::new(set_point_start[0], set_point_start[1]), Vec2::zeros())),
            _ => {
                let r = self.reference(geom, 0.0)?;
                Ok((r.q, if start == StartState::OnTrajectory { r.qd } else { Vec2::zeros() }))
            }
        }
    }
}

fn perimeter(apexes: &[[f64; 2]; 4]) -> f64 {
    (0..4).map(|i| (apexes[(i + 1) % 4][0] - apexes[i][0]).hypot(apexes[(i + 1) % 4][1] - apexes[i][1])).sum()
}

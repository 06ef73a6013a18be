//! Kinematics of the five-bar: constraints φ (2.6), their Jacobian Φ_q' (rows 1-2 of ψ_q', 2.15),
//! ρ (2.14), ρ̇ (2.16), forward position kinematics q' = σ(q) (2.10), inverse kinematics
//! (2.19)-(2.31) and the singularity measure sin(q1+q3-q2-q4).
//!
//! Conventions (Fig. 2-1, 2-2): the base joint of arm 1 (links 1, 3) is at (-c/2, 0), that of
//! arm 2 (links 2, 4) at (+c/2, 0); y points up, against gravity. q1, q2 are absolute angles of
//! links 1, 2 from the x axis; q3, q4 are the relative angles of links 3, 4 with respect to links
//! 1, 2, so link 3 points along q1+q3 and link 4 along q2+q4. The end effector is the common tip
//! of links 3 and 4.

use std::fmt;

use super::{Mat2, Mat2x4, Mat4x2, Vec2, Vec4};

/// Lengths a_1..a_4 and base distance c.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    pub a: [f64; 4],
    pub c: f64,
}

/// Inverse-kinematics working mode: the signs of q3 and q4 in (2.24), (2.25).
///
/// Configuration 1 (q1 = q2 = 90°) has q3 < 0, q4 > 0 ([`WorkingMode::CONFIG1`]); Configuration 2
/// of Fig. 3-1 (q1 = 150°, q2 = 160°) has q3 < 0 and q4 < 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorkingMode {
    pub q3_sign: f64,
    pub q4_sign: f64,
}

impl WorkingMode {
    pub const CONFIG1: WorkingMode = WorkingMode { q3_sign: -1.0, q4_sign: 1.0 };
}

/// A kinematic failure; every variant names the point and the measure that failed.
#[derive(Clone, Debug, PartialEq)]
pub enum KinematicsError {
    /// (x, y) is outside the annulus reachable by arm `arm` (1 or 2): |cos q| > 1 in (2.24)/(2.25).
    Unreachable { x: f64, y: f64, arm: u8, cos_value: f64 },
    /// The elbows at (q1, q2) are further apart than a3 + a4 (or closer than |a3 - a4|), so the
    /// loop does not close: σ(q) does not exist.
    NotAssemblable { q1: f64, q2: f64, elbow_distance: f64, min: f64, max: f64 },
    /// |sin(q1+q3-q2-q4)| is below the threshold: ψ_q' is (nearly) singular and ρ is undefined.
    NearSingular { q: [f64; 4], measure: f64, threshold: f64 },
    /// A non-finite input.
    NotFinite { what: &'static str },
}

impl fmt::Display for KinematicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KinematicsError::Unreachable { x, y, arm, cos_value } => write!(
                f,
                "point (x, y) = ({x:.6}, {y:.6}) m is unreachable by arm {arm}: cos q{} = {cos_value:.6} is outside [-1, 1]",
                if *arm == 1 { 3 } else { 4 }
            ),
            KinematicsError::NotAssemblable { q1, q2, elbow_distance, min, max } => write!(
                f,
                "the loop cannot close at q1 = {:.4}°, q2 = {:.4}°: elbow distance {elbow_distance:.6} m is outside [{min:.6}, {max:.6}] m",
                q1.to_degrees(), q2.to_degrees()
            ),
            KinematicsError::NearSingular { q, measure, threshold } => write!(
                f,
                "configuration q' = ({:.4}°, {:.4}°, {:.4}°, {:.4}°) is singular: |sin(q1+q3-q2-q4)| = {:.3e} < {threshold:.3e}",
                q[0].to_degrees(), q[1].to_degrees(), q[2].to_degrees(), q[3].to_degrees(), measure.abs()
            ),
            KinematicsError::NotFinite { what } => write!(f, "{what} is not finite"),
        }
    }
}
impl std::error::Error for KinematicsError {}

/// Elbows p1, p2 and end effector e of an assembled configuration, in the frame of arm 1's base.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Assembly {
    pub p1: [f64; 2],
    pub p2: [f64; 2],
    pub e: [f64; 2],
}

/// Joint positions, velocities and accelerations of all four joints (a reference point).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMotion {
    pub q: Vec4,
    pub qd: Vec4,
    pub qdd: Vec4,
}

#[inline]
fn wrap_angle(a: f64) -> f64 {
    // `a % 2π` is exact and returns `a` itself for |a| < 2π; skipping the (slow, software) fmod
    // in that case gives bit-identical results.
    let mut x = if a.abs() < 2.0 * std::f64::consts::PI { a } else { a % (2.0 * std::f64::consts::PI) };
    if x > std::f64::consts::PI {
        x -= 2.0 * std::f64::consts::PI;
    } else if x <= -std::f64::consts::PI {
        x += 2.0 * std::f64::consts::PI;
    }
    x
}

impl Geometry {
    /// Singularity measure sin(q1+q3-q2-q4) (section 2.2). ψ_q' (2.15) has
    /// det ψ_q' = a3 a4 sin(q1+q3-q2-q4) (the thesis prints it without the factor a3 a4).
    #[inline]
    pub fn singularity(&self, qp: &Vec4) -> f64 {
        (qp[0] + qp[2] - qp[1] - qp[3]).sin()
    }

    /// Constraints φ(q') of (2.6): position of the tip of arm 1 minus that of arm 2.
    #[inline]
    pub fn phi(&self, qp: &Vec4) -> Vec2 {
        let [a1, a2, a3, a4] = self.a;
        let (q1, q2, q13, q24) = (qp[0], qp[1], qp[0] + qp[2], qp[1] + qp[3]);
        Vec2::new(
            a1 * q1.cos() + a3 * q13.cos() - self.c - a2 * q2.cos() - a4 * q24.cos(),
            a1 * q1.sin() + a3 * q13.sin() - a2 * q2.sin() - a4 * q24.sin(),
        )
    }

    /// Constraint Jacobian Φ_q' = ∂φ/∂q', the first two rows of ψ_q' in (2.15).
    #[inline]
    pub fn phi_q(&self, qp: &Vec4) -> Mat2x4 {
        let [a1, a2, a3, a4] = self.a;
        let (s1, c1) = qp[0].sin_cos();
        let (s2, c2) = qp[1].sin_cos();
        let (s13, c13) = (qp[0] + qp[2]).sin_cos();
        let (s24, c24) = (qp[1] + qp[3]).sin_cos();
        Mat2x4::new(
            -a1 * s1 - a3 * s13,
            a2 * s2 + a4 * s24,
            -a3 * s13,
            a4 * s24,
            a1 * c1 + a3 * c13,
            -a2 * c2 - a4 * c24,
            a3 * c13,
            -a4 * c24,
        )
    }

    /// d/dt Φ_q'(q') along the velocity q̇' (the upper rows of ψ̇_q' in (2.16)).
    #[inline]
    pub fn phi_q_dot(&self, qp: &Vec4, qpd: &Vec4) -> Mat2x4 {
        let [a1, a2, a3, a4] = self.a;
        let (s1, c1) = qp[0].sin_cos();
        let (s2, c2) = qp[1].sin_cos();
        let (s13, c13) = (qp[0] + qp[2]).sin_cos();
        let (s24, c24) = (qp[1] + qp[3]).sin_cos();
        let (w1, w2, w13, w24) = (qpd[0], qpd[1], qpd[0] + qpd[2], qpd[1] + qpd[3]);
        Mat2x4::new(
            -a1 * c1 * w1 - a3 * c13 * w13,
            a2 * c2 * w2 + a4 * c24 * w24,
            -a3 * c13 * w13,
            a4 * c24 * w24,
            -a1 * s1 * w1 - a3 * s13 * w13,
            a2 * s2 * w2 + a4 * s24 * w24,
            -a3 * s13 * w13,
            a4 * s24 * w24,
        )
    }

    /// ρ(q') of (2.14): q̇' = ρ q̇, i.e. ρ = [I₂; -B⁻¹A] with Φ_q' = [A B].
    /// Undefined at the singular set; the caller checks [`Geometry::singularity`] first.
    #[inline]
    pub fn rho(&self, qp: &Vec4) -> Mat4x2 {
        let pq = self.phi_q(qp);
        Self::rho_from_phi_q(&pq)
    }

    #[inline]
    fn passive_block_inverse(pq: &Mat2x4) -> Mat2 {
        let (b11, b12, b21, b22) = (pq[(0, 2)], pq[(0, 3)], pq[(1, 2)], pq[(1, 3)]);
        let det = b11 * b22 - b12 * b21;
        Mat2::new(b22, -b12, -b21, b11) / det
    }

    #[inline]
    fn rho_from_phi_q(pq: &Mat2x4) -> Mat4x2 {
        let binv = Self::passive_block_inverse(pq);
        let a = pq.fixed_view::<2, 2>(0, 0).into_owned();
        let lower = -(binv * a);
        Mat4x2::new(1.0, 0.0, 0.0, 1.0, lower[(0, 0)], lower[(0, 1)], lower[(1, 0)], lower[(1, 1)])
    }

    /// ρ and ρ̇ of (2.14), (2.16): ρ̇ = -ψ_q'⁻¹ ψ̇_q' ρ, whose upper rows are zero.
    #[inline]
    pub fn rho_and_rho_dot(&self, qp: &Vec4, qpd: &Vec4) -> (Mat4x2, Mat4x2) {
        let pq = self.phi_q(qp);
        let rho = Self::rho_from_phi_q(&pq);
        let binv = Self::passive_block_inverse(&pq);
        let low = -(binv * (self.phi_q_dot(qp, qpd) * rho));
        let rho_dot = Mat4x2::new(0.0, 0.0, 0.0, 0.0, low[(0, 0)], low[(0, 1)], low[(1, 0)], low[(1, 1)]);
        (rho, rho_dot)
    }

    /// End-effector position (x, y) of (2.19)-(2.20), computed along arm 1.
    #[inline]
    pub fn end_effector(&self, qp: &Vec4) -> Vec2 {
        let [a1, _, a3, _] = self.a;
        let q13 = qp[0] + qp[2];
        Vec2::new(a1 * qp[0].cos() + a3 * q13.cos() - 0.5 * self.c, a1 * qp[0].sin() + a3 * q13.sin())
    }

    /// End-effector velocity (ẋ, ẏ) along arm 1.
    #[inline]
    pub fn end_effector_velocity(&self, qp: &Vec4, qpd: &Vec4) -> Vec2 {
        let [a1, _, a3, _] = self.a;
        let (s1, c1) = qp[0].sin_cos();
        let (s13, c13) = (qp[0] + qp[2]).sin_cos();
        let w13 = qpd[0] + qpd[2];
        Vec2::new(-a1 * s1 * qpd[0] - a3 * s13 * w13, a1 * c1 * qpd[0] + a3 * c13 * w13)
    }

    /// The construction behind σ (2.10), shared by every σ of the project: from (sin, cos) of
    /// q1 and q2, the elbows p1, p2 and the end effector e (frame of arm 1's base), e being the
    /// intersection of the circles of radii a3, a4 about the elbows to the left of p1 → p2 (the
    /// assembly mode of Configuration 1). `q` only names the configuration in the error.
    #[inline]
    pub fn assemble(&self, q: &Vec2, (s1, c1): (f64, f64), (s2, c2): (f64, f64)) -> Result<Assembly, KinematicsError> {
        let [a1, a2, a3, a4] = self.a;
        let p1 = [a1 * c1, a1 * s1];
        let p2 = [self.c + a2 * c2, a2 * s2];
        let (dx, dy) = (p2[0] - p1[0], p2[1] - p1[1]);
        let d2 = dx * dx + dy * dy;
        let dist = d2.sqrt();
        let (min, max) = ((a3 - a4).abs(), a3 + a4);
        if !(dist > min && dist < max) {
            return Err(KinematicsError::NotAssemblable { q1: q[0], q2: q[1], elbow_distance: dist, min, max });
        }
        // Distance from elbow 1 along p1 → p2 to the foot of the end effector, and its height.
        let inv_dist = 1.0 / dist;
        let along = (a3 * a3 - a4 * a4 + d2) * (0.5 * inv_dist);
        let h = (a3 * a3 - along * along).max(0.0).sqrt();
        let (ux, uy) = (dx * inv_dist, dy * inv_dist);
        // e = p1 + u along + left h, left = (-uy, ux).
        let e = [p1[0] + ux * along - uy * h, p1[1] + uy * along + ux * h];
        Ok(Assembly { p1, p2, e })
    }

    /// Forward position kinematics q' = σ(q) of (2.10) for the assembly mode of Configuration 1
    /// ([`Geometry::assemble`]). Four-quadrant arctangents throughout (the printed σ3 uses tan⁻¹
    /// of a quotient, which loses the quadrant).
    pub fn sigma(&self, q: &Vec2) -> Result<Vec4, KinematicsError> {
        if !(q[0].is_finite() && q[1].is_finite()) {
            return Err(KinematicsError::NotFinite { what: "joint angle q1 or q2" });
        }
        let Assembly { p1, p2, e } = self.assemble(q, q[0].sin_cos(), q[1].sin_cos())?;
        let q13 = (e[1] - p1[1]).atan2(e[0] - p1[0]);
        let q24 = (e[1] - p2[1]).atan2(e[0] - p2[0]);
        Ok(Vec4::new(q[0], q[1], wrap_angle(q13 - q[0]), wrap_angle(q24 - q[1])))
    }

    /// Inverse kinematics (2.19)-(2.31): joint angles q' that put the end effector at (x, y)
    /// in the given working mode. Solved with four-quadrant arctangents instead of the printed
    /// squared quadratic (2.28)-(2.31), which admits spurious roots; the result is the same on
    /// the thesis's region of interest (q1, q2 in [0, π]).
    pub fn inverse_kinematics(&self, x: f64, y: f64, mode: WorkingMode) -> Result<Vec4, KinematicsError> {
        if !(x.is_finite() && y.is_finite()) {
            return Err(KinematicsError::NotFinite { what: "end-effector position (x, y)" });
        }
        let [a1, a2, a3, a4] = self.a;
        let half = 0.5 * self.c;
        // Arm 1: (2.23), (2.24).
        let (px, py) = (x + half, y);
        let cos3 = (px * px + py * py - a1 * a1 - a3 * a3) / (2.0 * a1 * a3);
        if !(-1.0..=1.0).contains(&cos3) {
            return Err(KinematicsError::Unreachable { x, y, arm: 1, cos_value: cos3 });
        }
        let q3 = mode.q3_sign.signum() * cos3.acos();
        let q1 = py.atan2(px) - (a3 * q3.sin()).atan2(a1 + a3 * q3.cos());
        // Arm 2: (2.21), (2.22), (2.25).
        let (rx, ry) = (x - half, y);
        let cos4 = (rx * rx + ry * ry - a2 * a2 - a4 * a4) / (2.0 * a2 * a4);
        if !(-1.0..=1.0).contains(&cos4) {
            return Err(KinematicsError::Unreachable { x, y, arm: 2, cos_value: cos4 });
        }
        let q4 = mode.q4_sign.signum() * cos4.acos();
        let q2 = ry.atan2(rx) - (a4 * q4.sin()).atan2(a2 + a4 * q4.cos());
        Ok(Vec4::new(wrap_angle(q1), wrap_angle(q2), q3, q4))
    }

    /// Jacobian of the tip of one arm with respect to (actuated, passive) joint rates, from
    /// (sin, cos) of the actuated angle and of the absolute angle of the passive link.
    #[inline]
    fn arm_jacobian(a_act: f64, a_pas: f64, (s, c): (f64, f64), (s2, c2): (f64, f64)) -> Mat2 {
        Mat2::new(-a_act * s - a_pas * s2, -a_pas * s2, a_act * c + a_pas * c2, a_pas * c2)
    }

    /// Inverse kinematics of position, velocity and acceleration: given the end-effector path
    /// point p, ṗ, p̈, returns q', q̇', q̈' analytically through each arm's Jacobian J and its
    /// derivative (p̈ = J q̈ + J̇ q̇), not by finite differences.
    pub fn inverse_kinematics_motion(
        &self,
        p: &Vec2,
        pd: &Vec2,
        pdd: &Vec2,
        mode: WorkingMode,
    ) -> Result<JointMotion, KinematicsError> {
        let q = self.inverse_kinematics(p[0], p[1], mode)?;
        let [a1, a2, a3, a4] = self.a;
        let mut qd = Vec4::zeros();
        let mut qdd = Vec4::zeros();
        for (arm, (ia, ip, aa, ap)) in [(0usize, 2usize, a1, a3), (1, 3, a2, a4)].into_iter().enumerate() {
            let (s, c) = q[ia].sin_cos();
            let (s2, c2) = (q[ia] + q[ip]).sin_cos();
            let j = Self::arm_jacobian(aa, ap, (s, c), (s2, c2));
            let det = j[(0, 0)] * j[(1, 1)] - j[(0, 1)] * j[(1, 0)];
            if det.abs() < 1e-12 {
                return Err(KinematicsError::Unreachable { x: p[0], y: p[1], arm: arm as u8 + 1, cos_value: 1.0 });
            }
            let jinv = Mat2::new(j[(1, 1)], -j[(0, 1)], -j[(1, 0)], j[(0, 0)]) / det;
            let w = jinv * pd;
            let (wa, wp) = (w[0], w[1]);
            // J̇ w for the planar two-link arm.
            let w2 = wa + wp;
            let jdot_w = Vec2::new(-aa * c * wa * wa - ap * c2 * w2 * w2, -aa * s * wa * wa - ap * s2 * w2 * w2);
            let acc = jinv * (pdd - jdot_w);
            qd[ia] = wa;
            qd[ip] = wp;
            qdd[ia] = acc[0];
            qdd[ip] = acc[1];
        }
        Ok(JointMotion { q, qd, qdd })
    }

    /// Checks that ρ is well defined at q': |sin(q1+q3-q2-q4)| ≥ threshold.
    pub fn check_regular(&self, qp: &Vec4, threshold: f64) -> Result<f64, KinematicsError> {
        let s = self.singularity(qp);
        if s.abs() < threshold || !s.is_finite() {
            return Err(KinematicsError::NearSingular { q: [qp[0], qp[1], qp[2], qp[3]], measure: s, threshold });
        }
        Ok(s)
    }
}

//! The fast path of one controller sample: the same mathematics as the reference path
//! ([`Trajectory::reference`] → [`Geometry::inverse_kinematics_motion`], [`Geometry::sigma`],
//! [`Geometry::rho_and_rho_dot`], [`Regressor::new`](crate::physics::Regressor::new) and the laws
//! on the full regressor), reorganised so that nothing is computed twice:
//!
//! * every quantity of the measured configuration is a polynomial in the sines and cosines of the
//!   four absolute link angles q1, q2, q1+q3, q2+q4 ([`LinkTrig`] of `crate::physics::fast`). σ (2.10) constructs the end
//!   effector as a point, so these come straight from its geometry ([`LinkTrig::sigma`]): two
//!   `sin_cos` and two square roots, no arctangent, and the angles q3, q4 are never formed;
//! * Φ_q', Φ̇_q' (2.15), ρ (2.14), ρ̇ (2.16) and the per-arm factors of the regressor share those
//!   values ([`Reduced2`]);
//! * the laws never build the 2×2×10 regressors D_o, C_o, g_o (2.17): they need only
//!   Λ = -(D_o a + C_o v + g_o) for two vectors a, v ((4.10), (4.18)), which factorises per arm
//!   into five scalars ([`Reduced2::lambda`]); the non-adaptive BS and PD need only Λ Θ_nominal
//!   ([`Reduced2::lambda_theta`]), and the Lyapunov value only sᵀ D(Θ) s ([`Reduced2::quad_d`]);
//! * the reference IK shares each arm's trigonometry between the position, the Jacobian and J̇
//!   and takes sin, cos of the joint angles from the triangle (law of cosines) instead of
//!   re-evaluating them ([`inverse_kinematics_motion`]).
//!
//! * sines and cosines come from [`sin_cos`] (`crate::physics::fast`: fdlibm's algorithm, within
//!   1 ulp of libm's) instead of glibc's `sincos`, which saves and restores the rounding mode on
//!   every call; the IK keeps libm's `atan2` and `acos` (docs/performance.md, "Controller sample").
//!
//! Nothing is cached across samples: every call starts from the configuration's current geometry,
//! gains and Θ. The results equal those of the reference path up to rounding
//! (core/tests/control_fast.rs checks 1e-12 relative at random states for every law).

use std::f64::consts::PI;

use super::laws::RegressorOps;
use super::trajectory::{Reference, Trajectory};
use crate::physics::fast::{sin_cos, LinkTrig};
use crate::physics::{Geometry, JointMotion, KinematicsError, Theta, Vec2, Vec4, WorkingMode};

/// The reduced-model factors at one measured state (q', q̇) that the laws need: rows 3, 4 of ρ
/// and ρ̇ and, per arm i (actuated joint i, passive joint i+2), cos, sin of the relative passive
/// angle, cos of the actuated and of the absolute passive-link angle, and q̇'.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reduced2 {
    /// `rp[i]` = row 3+i of ρ (passive joint of arm i).
    pub rp: [[f64; 2]; 2],
    /// `rpd[i]` = row 3+i of ρ̇.
    pub rpd: [[f64; 2]; 2],
    /// cos q3, cos q4.
    pub cp: [f64; 2],
    /// sin q3, sin q4.
    pub sp: [f64; 2],
    /// cos q1, cos q2.
    pub ca: [f64; 2],
    /// cos(q1+q3), cos(q2+q4).
    pub cap: [f64; 2],
    /// q̇1, q̇2.
    pub wa: [f64; 2],
    /// q̇3, q̇4 = ρ q̇.
    pub wp: [f64; 2],
}

impl Reduced2 {
    /// ρ = [I; -B⁻¹A] with Φ_q' = [A B], q̇' = ρ q̇, ρ̇ = [0; -B⁻¹ Φ̇_q' ρ] (same formulas as
    /// [`Geometry::rho_and_rho_dot`]), from the link trigonometry.
    #[inline]
    pub fn new(geom: &Geometry, t: &LinkTrig, qdot: &Vec2) -> Self {
        let [a1, a2, a3, a4] = geom.a;
        let [s1, s2, s13, s24] = t.s;
        let [c1, c2, c13, c24] = t.c;
        // Φ_q' = [A B].
        let (a11, a12, a21, a22) = (-a1 * s1 - a3 * s13, a2 * s2 + a4 * s24, a1 * c1 + a3 * c13, -a2 * c2 - a4 * c24);
        let (b11, b12, b21, b22) = (-a3 * s13, a4 * s24, a3 * c13, -a4 * c24);
        let inv = 1.0 / (b11 * b22 - b12 * b21);
        let (i11, i12, i21, i22) = (b22 * inv, -b12 * inv, -b21 * inv, b11 * inv);
        let rp = [
            [-(i11 * a11 + i12 * a21), -(i11 * a12 + i12 * a22)],
            [-(i21 * a11 + i22 * a21), -(i21 * a12 + i22 * a22)],
        ];
        let wa = [qdot[0], qdot[1]];
        let wp = [rp[0][0] * wa[0] + rp[0][1] * wa[1], rp[1][0] * wa[0] + rp[1][1] * wa[1]];
        // Φ̇_q' along q̇' (Geometry::phi_q_dot), times ρ.
        let (w13, w24) = (wa[0] + wp[0], wa[1] + wp[1]);
        let (f13, f14) = (-a3 * c13 * w13, a4 * c24 * w24);
        let (f23, f24) = (-a3 * s13 * w13, a4 * s24 * w24);
        let (f11, f12) = (-a1 * c1 * wa[0] + f13, a2 * c2 * wa[1] + f14);
        let (f21, f22) = (-a1 * s1 * wa[0] + f23, a2 * s2 * wa[1] + f24);
        let g11 = f11 + f13 * rp[0][0] + f14 * rp[1][0];
        let g12 = f12 + f13 * rp[0][1] + f14 * rp[1][1];
        let g21 = f21 + f23 * rp[0][0] + f24 * rp[1][0];
        let g22 = f22 + f23 * rp[0][1] + f24 * rp[1][1];
        let rpd = [
            [-(i11 * g11 + i12 * g21), -(i11 * g12 + i12 * g22)],
            [-(i21 * g11 + i22 * g21), -(i21 * g12 + i22 * g22)],
        ];
        Reduced2 { rp, rpd, cp: t.cp, sp: t.sp, ca: [c1, c2], cap: [c13, c24], wa, wp }
    }

    /// Per-arm factors of Λ = -(D_o a + C_o v + g_o): for arm i with ρ rows e_i (actuated) and
    /// r = rp[i] (passive), w = e_i + r, row j of Λ is, in the arm's parameter slots
    /// (θ_inertia_active, θ_inertia_passive, θ_coupling, θ_gravity_active, θ_gravity_passive) =
    /// (i, 2+i, 4+i, 6+i, 8+i):
    /// -[δ_ij a_i, w_j (w·a + ρ̇_r·v), δ_ij X + r_j Y, δ_ij cos q_i, w_j cos(q_i+q_p)], with
    /// X = cos q_p (2a_i + r·a + ρ̇_r·v) - sin q_p (q̇_p v_i + (q̇_i + q̇_p) r·v),
    /// Y = cos q_p a_i + sin q_p q̇_i v_i (from the per-parameter D'_n, C'_n of Regressor::new).
    #[inline]
    fn arm_factors(&self, i: usize, acc: &Vec2, vel: &Vec2) -> (f64, f64, f64, f64, [f64; 2]) {
        let r = self.rp[i];
        let rd = self.rpd[i];
        let a = acc[i];
        let p = r[0] * acc[0] + r[1] * acc[1];
        let vpd = rd[0] * vel[0] + rd[1] * vel[1];
        let va = vel[i];
        let vp = r[0] * vel[0] + r[1] * vel[1];
        let (cp, sp, wa, wp) = (self.cp[i], self.sp[i], self.wa[i], self.wp[i]);
        let inertia_passive = a + p + vpd;
        let x = cp * (2.0 * a + p + vpd) - sp * (wp * va + (wa + wp) * vp);
        let y = cp * a + sp * wa * va;
        let mut w = r;
        w[i] += 1.0;
        (a, inertia_passive, x, y, w)
    }

    /// sᵀ D(Θ) s with D = ρᵀ D'(Θ) ρ (2.11): per arm θ_a (s_i)² + θ_p (w·s)² +
    /// θ_c cos q_p (2 s_i² + 2 s_i (r·s)).
    #[inline]
    pub fn quad_d_fast(&self, theta: &Theta, s: &Vec2) -> f64 {
        let mut v = 0.0;
        for i in 0..2 {
            let r = self.rp[i];
            let si = s[i];
            let rs = r[0] * s[0] + r[1] * s[1];
            let ws = si + rs;
            v += theta[i] * si * si
                + theta[2 + i] * ws * ws
                + theta[4 + i] * self.cp[i] * (2.0 * si * si + 2.0 * si * rs);
        }
        v
    }
}

impl RegressorOps for Reduced2 {
    #[inline]
    fn lambda(&self, acc: &Vec2, vel: &Vec2) -> [Theta; 2] {
        let mut lam = [Theta::zeros(); 2];
        for i in 0..2 {
            let (a, ip, x, y, w) = self.arm_factors(i, acc, vel);
            let r = self.rp[i];
            for (j, row) in lam.iter_mut().enumerate() {
                let d = if i == j { 1.0 } else { 0.0 };
                row[i] = -d * a;
                row[2 + i] = -w[j] * ip;
                row[4 + i] = -(d * x + r[j] * y);
                row[6 + i] = -d * self.ca[i];
                row[8 + i] = -w[j] * self.cap[i];
            }
        }
        lam
    }

    #[inline]
    fn lambda_theta(&self, acc: &Vec2, vel: &Vec2, theta: &Theta) -> Vec2 {
        let mut out = Vec2::zeros();
        for i in 0..2 {
            let (a, ip, x, y, w) = self.arm_factors(i, acc, vel);
            let r = self.rp[i];
            let along_w = theta[2 + i] * ip + theta[8 + i] * self.cap[i];
            let along_r = theta[4 + i] * y;
            out[0] -= w[0] * along_w + r[0] * along_r;
            out[1] -= w[1] * along_w + r[1] * along_r;
            out[i] -= theta[i] * a + theta[4 + i] * x + theta[6 + i] * self.ca[i];
        }
        out
    }

    #[inline]
    fn lambda_set_point(&self, qdot: &Vec2) -> [Theta; 2] {
        // C_o jk in the slots θ_p (2+i) and θ_c (4+i) of arm i (Regressor::new), skew part
        // C_o21 - C_o12; g_o in θ_ga (6+i), θ_gp (8+i).
        let mut lam = [Theta::zeros(); 2];
        for i in 0..2 {
            let r = self.rp[i];
            let rd = self.rpd[i];
            let mut ra = [0.0; 2];
            ra[i] = 1.0;
            let w = [ra[0] + r[0], ra[1] + r[1]];
            let (cp, sp, wa, wp) = (self.cp[i], self.sp[i], self.wa[i], self.wp[i]);
            let c_coupling = |j: usize, k: usize| {
                sp * (-wp * ra[j] * ra[k] - (wa + wp) * ra[j] * r[k] + wa * r[j] * ra[k]) + cp * ra[j] * rd[k]
            };
            let skew_p = w[1] * rd[0] - w[0] * rd[1];
            let skew_c = c_coupling(1, 0) - c_coupling(0, 1);
            let half = [0.5 * qdot[1], -0.5 * qdot[0]];
            for (j, row) in lam.iter_mut().enumerate() {
                row[2 + i] = skew_p * half[j];
                row[4 + i] = skew_c * half[j];
                row[6 + i] = -(self.ca[i] * ra[j]);
                row[8 + i] = -(self.cap[i] * w[j]);
            }
        }
        lam
    }

    #[inline]
    fn quad_d(&self, theta: &Theta, s: &Vec2) -> f64 {
        self.quad_d_fast(theta, s)
    }
}

/// [`Trajectory::cartesian`] with the circle's sin ωt, cos ωt from [`sin_cos`].
#[inline]
pub fn cartesian(traj: &Trajectory, t: f64) -> Option<(Vec2, Vec2, Vec2)> {
    match *traj {
        Trajectory::Circle { r, f, phase, direction } => {
            let w = 2.0 * PI * f;
            let ws = direction.sign() * w;
            let (s, c) = sin_cos(phase + ws * t);
            let centre = Vec2::new(0.0, 0.85 - r);
            Some((
                centre + Vec2::new(-r * s, r * c),
                Vec2::new(-r * ws * c, -r * ws * s),
                Vec2::new(r * w * w * s, -r * w * w * c),
            ))
        }
        _ => traj.cartesian(t),
    }
}

#[inline]
fn wrap_angle(a: f64) -> f64 {
    let mut x = if a.abs() < 2.0 * PI { a } else { a % (2.0 * PI) };
    if x > PI {
        x -= 2.0 * PI;
    } else if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

/// [`Geometry::inverse_kinematics_motion`] with each arm's trigonometry computed once: from the
/// law of cosines cos q_p = (|p|² - a_a² - a_p²)/(2 a_a a_p), sin q_p = ±√((1 - cos)(1 + cos)),
/// the actuated angle as one arctangent of the angle difference ∠p - ∠(a_a + a_p cos q_p,
/// a_p sin q_p), and its sine and cosine from the same cross and dot products. Same errors.
#[inline]
pub fn inverse_kinematics_motion(
    geom: &Geometry,
    p: &Vec2,
    pd: &Vec2,
    pdd: &Vec2,
    mode: WorkingMode,
) -> Result<JointMotion, KinematicsError> {
    let (x, y) = (p[0], p[1]);
    if !(x.is_finite() && y.is_finite()) {
        return Err(KinematicsError::NotFinite { what: "end-effector position (x, y)" });
    }
    let [a1, a2, a3, a4] = geom.a;
    let half = 0.5 * geom.c;
    let mut q = Vec4::zeros();
    let mut qd = Vec4::zeros();
    let mut qdd = Vec4::zeros();
    // Both cosines are checked before any arm is solved, in the order of the reference.
    let arms = [(0usize, 2usize, a1, a3, x + half, mode.q3_sign), (1, 3, a2, a4, x - half, mode.q4_sign)];
    let mut cosv = [0.0; 2];
    let mut p2 = [0.0; 2];
    for (n, &(_, _, aa, ap, px, _)) in arms.iter().enumerate() {
        p2[n] = px * px + y * y;
        let cv = (p2[n] - aa * aa - ap * ap) / (2.0 * aa * ap);
        if !(-1.0..=1.0).contains(&cv) {
            return Err(KinematicsError::Unreachable { x, y, arm: n as u8 + 1, cos_value: cv });
        }
        cosv[n] = cv;
    }
    for (n, &(ia, ip, aa, ap, px, sign)) in arms.iter().enumerate() {
        let cv = cosv[n];
        let sg = sign.signum();
        let qp_rel = sg * cv.acos();
        let sp = sg * ((1.0 - cv) * (1.0 + cv)).sqrt();
        // det J = a_a a_p sin q_p (the Jacobian below), known before the angles: the divisions
        // and the arctangent then run side by side instead of one after the other.
        let det = aa * ap * sp;
        if det.abs() < 1e-12 {
            return Err(KinematicsError::Unreachable { x, y, arm: n as u8 + 1, cos_value: 1.0 });
        }
        let idet = 1.0 / det;
        let (bx, by) = (aa + ap * cv, ap * sp);
        let (dot, cross) = (px * bx + y * by, y * bx - px * by);
        let qa = wrap_angle(cross.atan2(dot));
        // |(dot, cross)| = |p| |b| = |p|² (|b| = |p| by the law of cosines).
        let inv = 1.0 / p2[n];
        let (sa, ca) = (cross * inv, dot * inv);
        let (s2, c2) = (sa * cv + ca * sp, ca * cv - sa * sp);
        // Jacobian of the arm tip with respect to (q_a, q_p) and J̇ w (as the reference).
        let (j11, j12, j21, j22) = (-aa * sa - ap * s2, -ap * s2, aa * ca + ap * c2, ap * c2);
        let (k11, k12, k21, k22) = (j22 * idet, -j12 * idet, -j21 * idet, j11 * idet);
        let (wa, wp) = (k11 * pd[0] + k12 * pd[1], k21 * pd[0] + k22 * pd[1]);
        let w2 = wa + wp;
        let (jx, jy) = (-aa * ca * wa * wa - ap * c2 * w2 * w2, -aa * sa * wa * wa - ap * s2 * w2 * w2);
        let (rx, ry) = (pdd[0] - jx, pdd[1] - jy);
        q[ia] = qa;
        q[ip] = qp_rel;
        qd[ia] = wa;
        qd[ip] = wp;
        qdd[ia] = k11 * rx + k12 * ry;
        qdd[ip] = k21 * rx + k22 * ry;
    }
    Ok(JointMotion { q, qd, qdd })
}

/// [`Trajectory::reference`] through [`inverse_kinematics_motion`] (set points through σ, as
/// the reference: they are constant and cheap).
#[inline]
pub fn reference(traj: &Trajectory, geom: &Geometry, t: f64) -> Result<Reference, KinematicsError> {
    match cartesian(traj, t) {
        None => traj.reference(geom, t),
        Some((p, pd, pdd)) => {
            Ok(Reference::from_motion(inverse_kinematics_motion(geom, &p, &pd, &pdd, WorkingMode::CONFIG1)?, p))
        }
    }
}

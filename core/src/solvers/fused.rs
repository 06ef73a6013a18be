//! Fused evaluation of the five-bar model: one set of sines and cosines ([`Trig`]) shared by
//! every term of a residual, Jacobian or right-hand side (the physics module recomputes them in
//! each of φ, Φ_q', D', C', g'). Both plants use these; tests compare them with the physics
//! module (`DaeEquations::residual_reference`, `OdeEquations::derivative_reference`).
//! Sines and cosines come from `control::fast::sin_cos` (fdlibm's algorithm, within 1 ulp of
//! libm, without glibc's rounding-mode save and restore: libm's sincos was 11% of a GGL step).

use crate::control::fast::{sin_cos, LinkTrig};
use crate::physics::kinematics::{Geometry, KinematicsError};
use crate::physics::{Mat2, Mat2x4, Mat4, Mat4x2, Theta, Vec2, Vec4};

/// Joint indices (actuated, passive) and Θ indices (inertia active, inertia passive, coupling,
/// gravity active, gravity passive) of the two arms, 0-based (as in physics::dynamics).
pub(crate) const ARMS: [(usize, usize, [usize; 5]); 2] = [(0, 2, [0, 2, 4, 6, 8]), (1, 3, [1, 3, 5, 7, 9])];

/// Sines and cosines of q1, q2, q3, q4, q1+q3, q2+q4 (4 sin_cos calls, sums by addition
/// theorems), shared by every term of one residual or Jacobian evaluation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Trig {
    /// (sin, cos) of the actuated angle of arm 1, 2 (q1, q2).
    pub sa: [f64; 2],
    pub ca: [f64; 2],
    /// (sin, cos) of the passive angle of arm 1, 2 (q3, q4).
    pub sp: [f64; 2],
    pub cp: [f64; 2],
    /// (sin, cos) of the absolute angle of the passive link of arm 1, 2 (q1+q3, q2+q4).
    pub st: [f64; 2],
    pub ct: [f64; 2],
}

impl Trig {
    #[inline]
    pub fn new(q: &Vec4) -> Self {
        let (s1, c1) = sin_cos(q[0]);
        let (s2, c2) = sin_cos(q[1]);
        let (s3, c3) = sin_cos(q[2]);
        let (s4, c4) = sin_cos(q[3]);
        Trig {
            sa: [s1, s2],
            ca: [c1, c2],
            sp: [s3, s4],
            cp: [c3, c4],
            st: [s1 * c3 + c1 * s3, s2 * c4 + c2 * s4],
            ct: [c1 * c3 - s1 * s3, c2 * c4 - s2 * s4],
        }
    }
}

impl Trig {
    /// The trigonometry of q' = σ(q) (assembly mode of Configuration 1, exactly as
    /// [`Geometry::sigma`]) without the arctangents: the directions of links 3 and 4 are the
    /// unit vectors from the elbows to the end effector, and sin q3, cos q3 (q4) follow by the
    /// subtraction theorems. Two sin_cos and a square root instead of σ's four arctangents and
    /// the four sin_cos of [`Trig::new`].
    pub fn from_sigma(geom: &Geometry, q: &Vec2) -> Result<Self, KinematicsError> {
        let LinkTrig { s: [s1, s2, s13, s24], c: [c1, c2, c13, c24] } = LinkTrig::sigma(geom, q)?;
        Ok(Trig {
            sa: [s1, s2],
            ca: [c1, c2],
            sp: [s13 * c1 - c13 * s1, s24 * c2 - c24 * s2],
            cp: [c13 * c1 + s13 * s1, c24 * c2 + s24 * s2],
            st: [s13, s24],
            ct: [c13, c24],
        })
    }

    /// The singularity measure sin(q1+q3-q2-q4).
    #[inline]
    pub fn singularity(&self) -> f64 {
        self.st[0] * self.ct[1] - self.ct[0] * self.st[1]
    }
}

/// Lengths (a_actuated, a_passive) and the sign of each arm in φ = tip(arm 1) - tip(arm 2).
pub(crate) const ARM_SIGN: [f64; 2] = [1.0, -1.0];

#[inline]
pub(crate) fn arm_lengths(geom: &Geometry, arm: usize) -> (f64, f64) {
    let a = geom.a;
    if arm == 0 {
        (a[0], a[2])
    } else {
        (a[1], a[3])
    }
}

/// φ (2.6) and Φ_q' from shared trigonometry.
#[inline]
pub(crate) fn constraints(geom: &Geometry, tr: &Trig) -> (Vec2, Mat2x4) {
    let mut phi = Vec2::new(-geom.c, 0.0);
    let mut pq = Mat2x4::zeros();
    for (arm, &(ia, ip, _)) in ARMS.iter().enumerate() {
        let (la, lp) = arm_lengths(geom, arm);
        let sg = ARM_SIGN[arm];
        phi[0] += sg * (la * tr.ca[arm] + lp * tr.ct[arm]);
        phi[1] += sg * (la * tr.sa[arm] + lp * tr.st[arm]);
        pq[(0, ia)] = -sg * (la * tr.sa[arm] + lp * tr.st[arm]);
        pq[(0, ip)] = -sg * lp * tr.st[arm];
        pq[(1, ia)] = sg * (la * tr.ca[arm] + lp * tr.ct[arm]);
        pq[(1, ip)] = sg * lp * tr.ct[arm];
    }
    (phi, pq)
}

/// Φ̇_q'(q', w) = Σ_i ∂Φ_q'/∂q_i w_i, which also equals ∂(Φ_q' w)/∂q'.
#[inline]
pub(crate) fn constraint_jacobian_rate(geom: &Geometry, tr: &Trig, w: &Vec4) -> Mat2x4 {
    let mut m = Mat2x4::zeros();
    for (arm, &(ia, ip, _)) in ARMS.iter().enumerate() {
        let (la, lp) = arm_lengths(geom, arm);
        let sg = ARM_SIGN[arm];
        let (wa, wt) = (w[ia], w[ia] + w[ip]);
        m[(0, ia)] = -sg * (la * tr.ca[arm] * wa + lp * tr.ct[arm] * wt);
        m[(0, ip)] = -sg * lp * tr.ct[arm] * wt;
        m[(1, ia)] = -sg * (la * tr.sa[arm] * wa + lp * tr.st[arm] * wt);
        m[(1, ip)] = -sg * lp * tr.st[arm] * wt;
    }
    m
}

/// D'(q') w + C'(q', v) v + g'(q') of (2.1), (2.3)-(2.5), arm by arm.
#[inline]
pub(crate) fn dynamics(theta: &Theta, tr: &Trig, v: &Vec4, w: &Vec4) -> Vec4 {
    let th = theta;
    let mut f = Vec4::zeros();
    for (arm, &(ia, ip, t)) in ARMS.iter().enumerate() {
        let (ti, tp, tc, tga, tgp) = (th[t[0]], th[t[1]], th[t[2]], th[t[3]], th[t[4]]);
        let cp = tr.cp[arm];
        let h = tc * tr.sp[arm];
        let (va, vp) = (v[ia], v[ip]);
        let dap = tp + tc * cp;
        let gt = tgp * tr.ct[arm];
        f[ia] = (ti + tp + 2.0 * tc * cp) * w[ia] + dap * w[ip] - h * (2.0 * va * vp + vp * vp) + tga * tr.ca[arm] + gt;
        f[ip] = dap * w[ia] + tp * w[ip] + h * va * va + gt;
    }
    f
}

/// D'(q') (4×4, block-diagonal per arm after permutation).
#[inline]
pub(crate) fn inertia(theta: &Theta, tr: &Trig) -> Mat4 {
    let th = theta;
    let mut d = Mat4::zeros();
    for (arm, &(ia, ip, t)) in ARMS.iter().enumerate() {
        let (ti, tp, tc) = (th[t[0]], th[t[1]], th[t[2]]);
        let cp = tr.cp[arm];
        d[(ia, ia)] = ti + tp + 2.0 * tc * cp;
        d[(ia, ip)] = tp + tc * cp;
        d[(ip, ia)] = tp + tc * cp;
        d[(ip, ip)] = tp;
    }
    d
}

/// Hessian of wᵀφ(q') with respect to q' (= ∂(Φ_q'ᵀ w)/∂q'), symmetric.
#[inline]
pub(crate) fn constraint_hessian(geom: &Geometry, tr: &Trig, w: &Vec2) -> Mat4 {
    let mut h = Mat4::zeros();
    for (arm, &(ia, ip, _)) in ARMS.iter().enumerate() {
        let (la, lp) = arm_lengths(geom, arm);
        let sg = ARM_SIGN[arm];
        let ht = -sg * lp * (w[0] * tr.ct[arm] + w[1] * tr.st[arm]);
        let ha = -sg * la * (w[0] * tr.ca[arm] + w[1] * tr.sa[arm]) + ht;
        h[(ia, ia)] = ha;
        h[(ia, ip)] = ht;
        h[(ip, ia)] = ht;
        h[(ip, ip)] = ht;
    }
    h
}

/// ∂/∂q' of D'(q') w + C'(q', v) v + g'(q') for fixed w, v (4×4), and ∂(C'(q', v) v)/∂v.
#[inline]
pub(crate) fn dynamics_partials(theta: &Theta, tr: &Trig, v: &Vec4, w: &Vec4) -> (Mat4, Mat4) {
    let th = theta;
    let mut dq = Mat4::zeros();
    let mut dv = Mat4::zeros();
    for (arm, &(ia, ip, t)) in ARMS.iter().enumerate() {
        let (sp, cp) = (tr.sp[arm], tr.cp[arm]);
        let tc = th[t[2]];
        let (va, vp) = (v[ia], v[ip]);
        let h = tc * sp;
        // D' w (through cos q_p) and C' v v = (-h (2 va vp + vp²), h va²), h = tc sin q_p.
        dq[(ia, ip)] = -h * (2.0 * w[ia] + w[ip]) - tc * cp * (2.0 * va * vp + vp * vp);
        dq[(ip, ip)] = -h * w[ia] + tc * cp * va * va;
        dv[(ia, ia)] = -2.0 * h * vp;
        dv[(ia, ip)] = -2.0 * h * (va + vp);
        dv[(ip, ia)] = 2.0 * h * va;
        // g'.
        let (tga, tgp) = (th[t[3]], th[t[4]]);
        let gt = -tgp * tr.st[arm];
        dq[(ia, ia)] = -tga * tr.sa[arm] + gt;
        dq[(ia, ip)] += gt;
        dq[(ip, ia)] = gt;
        dq[(ip, ip)] += gt;
    }
    (dq, dv)
}

/// ∂/∂q' of Φ̇_q'(q', v) v (2×4): third derivatives of φ.
#[inline]
pub(crate) fn accel_constraint_dq(geom: &Geometry, tr: &Trig, v: &Vec4) -> Mat2x4 {
    let mut m = Mat2x4::zeros();
    for (arm, &(ia, ip, _)) in ARMS.iter().enumerate() {
        let (la, lp) = arm_lengths(geom, arm);
        let sg = ARM_SIGN[arm];
        let wa = v[ia] * v[ia];
        let wt = (v[ia] + v[ip]) * (v[ia] + v[ip]);
        m[(0, ia)] = sg * (la * tr.sa[arm] * wa + lp * tr.st[arm] * wt);
        m[(0, ip)] = sg * lp * tr.st[arm] * wt;
        m[(1, ia)] = -sg * (la * tr.ca[arm] * wa + lp * tr.ct[arm] * wt);
        m[(1, ip)] = -sg * lp * tr.ct[arm] * wt;
    }
    m
}

/// The lower block -B⁻¹A of ρ (2.14), with Φ_q' = [A B], and B⁻¹.
#[inline]
pub(crate) fn rho_lower(pq: &Mat2x4) -> (Mat2, Mat2) {
    let (b11, b12, b21, b22) = (pq[(0, 2)], pq[(0, 3)], pq[(1, 2)], pq[(1, 3)]);
    let det = b11 * b22 - b12 * b21;
    let binv = Mat2::new(b22, -b12, -b21, b11) / det;
    let a = Mat2::new(pq[(0, 0)], pq[(0, 1)], pq[(1, 0)], pq[(1, 1)]);
    (-(binv * a), binv)
}

/// q̈ = D⁻¹ (u - C q̇ - g) of the reduced model (2.8)-(2.16), with C q̇ = ρᵀ (C' q̇' + D' ρ̇ q̇),
/// q̇' = ρ q̇ and ρ̇ q̇ = -B⁻¹ Φ̇_q' q̇'. Returns q̈ and q̇'.
#[inline]
pub(crate) fn reduced_acceleration(theta: &Theta, geom: &Geometry, tr: &Trig, qd: &Vec2, u: &Vec2) -> (Vec2, Vec4) {
    let (_, pq) = constraints(geom, tr);
    let (rl, binv) = rho_lower(&pq);
    let low = rl * qd;
    let qpd = Vec4::new(qd[0], qd[1], low[0], low[1]);
    let acc = -(binv * (constraint_jacobian_rate(geom, tr, &qpd) * qpd));
    let f = dynamics(theta, tr, &qpd, &Vec4::new(0.0, 0.0, acc[0], acc[1]));
    let rhs = u - Vec2::new(f[0], f[1]) - rl.transpose() * Vec2::new(f[2], f[3]);
    let rho = Mat4x2::new(1.0, 0.0, 0.0, 1.0, rl[(0, 0)], rl[(0, 1)], rl[(1, 0)], rl[(1, 1)]);
    let d = rho.transpose() * inertia(theta, tr) * rho;
    let det = d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)];
    let qdd = Vec2::new(d[(1, 1)] * rhs[0] - d[(0, 1)] * rhs[1], -d[(1, 0)] * rhs[0] + d[(0, 0)] * rhs[1]) / det;
    (qdd, qpd)
}

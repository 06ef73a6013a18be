//! The one fast evaluation of the five-bar model that the plants and the controller share.
//!
//! * [`sin_cos`]: sin x and cos x by fdlibm's algorithm (within 1 ulp of libm's), without glibc's
//!   rounding-mode save and restore on every call.
//! * [`LinkTrig`]: the sines and cosines of one configuration q', computed once and shared by
//!   every term of a residual, Jacobian, right-hand side or control law. σ (2.10) constructs the
//!   end effector as a point, so [`LinkTrig::sigma`] reads the link directions off that
//!   construction: two `sin_cos` and two square roots, no arctangent.
//! * The model terms from shared trigonometry, arm by arm ([`ARMS`]): φ and Φ_q' (2.6),
//!   Φ̇_q', D'(q') w + C'(q', v) v + g'(q') of (2.1), (2.3)-(2.5), their partial derivatives,
//!   and q̈ of the reduced model (2.8)-(2.16). [`super::dynamics`] and [`super::kinematics`]
//!   recompute the sines and cosines in each term; they are the reference these are tested
//!   against (the reference residual, derivative and control law of the test oracles in the
//!   crate fivebar-core-oracles, core/oracles/).

use super::drivetrain::Friction;
use super::kinematics::{Assembly, Geometry, KinematicsError};
use super::{Mat2, Mat2x4, Mat4, Mat4x2, Theta, Vec2, Vec4};

/// Joint indices (actuated, passive) and Θ indices (inertia active, inertia passive, coupling,
/// gravity active, gravity passive) of the two arms, 0-based (as in physics::dynamics). The
/// five-bar's matrices couple only the joints of one arm, (q1, q3) and (q2, q4).
pub const ARMS: [(usize, usize, [usize; 5]); 2] = [(0, 2, [0, 2, 4, 6, 8]), (1, 3, [1, 3, 5, 7, 9])];

/// Sines and cosines of one configuration q' = (q1, q2, q3, q4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkTrig {
    /// Sines of the absolute link angles, index 0: q1, 1: q2, 2: q1+q3, 3: q2+q4.
    pub s: [f64; 4],
    /// Cosines of the same angles.
    pub c: [f64; 4],
    /// sin q3, sin q4 (the passive angles relative to their actuated links).
    pub sp: [f64; 2],
    /// cos q3, cos q4.
    pub cp: [f64; 2],
}

impl LinkTrig {
    /// From the absolute link angles; q3, q4 by the subtraction theorems.
    #[inline(always)]
    fn from_absolute(s: [f64; 4], c: [f64; 4]) -> Self {
        let [s1, s2, s13, s24] = s;
        let [c1, c2, c13, c24] = c;
        LinkTrig {
            s,
            c,
            sp: [s13 * c1 - c13 * s1, s24 * c2 - c24 * s2],
            cp: [c13 * c1 + s13 * s1, c24 * c2 + s24 * s2],
        }
    }

    /// From q' with four `sin_cos` of the absolute angles q1, q2, q1+q3, q2+q4 (the controller's
    /// path when σ fails).
    #[inline]
    pub fn from_angles(qp: &Vec4) -> Self {
        let (s1, c1) = sin_cos(qp[0]);
        let (s2, c2) = sin_cos(qp[1]);
        let (s13, c13) = sin_cos(qp[0] + qp[2]);
        let (s24, c24) = sin_cos(qp[1] + qp[3]);
        Self::from_absolute([s1, s2, s13, s24], [c1, c2, c13, c24])
    }

    /// From q' with four `sin_cos` of the joint angles q1..q4; q1+q3, q2+q4 by the addition
    /// theorems (the DAE's path: its unknowns are the joint angles).
    #[inline]
    pub fn from_joint_angles(q: &Vec4) -> Self {
        let (s1, c1) = sin_cos(q[0]);
        let (s2, c2) = sin_cos(q[1]);
        let (s3, c3) = sin_cos(q[2]);
        let (s4, c4) = sin_cos(q[3]);
        LinkTrig {
            s: [s1, s2, s1 * c3 + c1 * s3, s2 * c4 + c2 * s4],
            c: [c1, c2, c1 * c3 - s1 * s3, c2 * c4 - s2 * s4],
            sp: [s3, s4],
            cp: [c3, c4],
        }
    }

    /// σ(q) of (2.10) as link trigonometry: the same construction and the same errors as
    /// [`Geometry::sigma`] (assembly mode of Configuration 1), with the directions of links 3
    /// and 4 read off the constructed end effector (unit vectors from the elbows) instead of
    /// through arctangents. Always inlined: its callers are the controller sample and the ODE
    /// right-hand side, which use a few of its twelve values each.
    #[inline(always)]
    pub fn sigma(geom: &Geometry, q: &Vec2) -> Result<Self, KinematicsError> {
        if !(q[0].is_finite() && q[1].is_finite()) {
            return Err(KinematicsError::NotFinite { what: "joint angle q1 or q2" });
        }
        let (s1, c1) = sin_cos(q[0]);
        let (s2, c2) = sin_cos(q[1]);
        let Assembly { p1, p2, e } = geom.assemble(q, (s1, c1), (s2, c2))?;
        let (i3, i4) = (1.0 / geom.a[2], 1.0 / geom.a[3]);
        Ok(Self::from_absolute(
            [s1, s2, (e[1] - p1[1]) * i3, (e[1] - p2[1]) * i4],
            [c1, c2, (e[0] - p1[0]) * i3, (e[0] - p2[0]) * i4],
        ))
    }

    /// The singularity measure sin(q1+q3-q2-q4).
    #[inline]
    pub fn singularity(&self) -> f64 {
        self.s[2] * self.c[3] - self.c[2] * self.s[3]
    }
}

/// sin x and cos x to within 1 ulp of libm's, without glibc's rounding-mode save and restore:
/// the fdlibm/FreeBSD algorithm, i.e. Cody-Waite
/// reduction by π/2 in three parts (`__ieee754_rem_pio2`, medium case, exact to 118-151 bits)
/// and the minimax kernels `__kernel_sin`, `__kernel_cos` on [-π/4, π/4]. Outside
/// |x| < 2^19 π/2 (and for non-finite x) it calls `f64::sin_cos`.
#[inline]
#[allow(clippy::excessive_precision)] // fdlibm's constants, digit for digit
pub fn sin_cos(x: f64) -> (f64, f64) {
    // fdlibm's pio4 and invpio2 are exactly these constants (same bits).
    const PIO4: f64 = std::f64::consts::FRAC_PI_4;
    const INVPIO2: f64 = std::f64::consts::FRAC_2_PI;
    const PIO2_1: f64 = 1.57079632673412561417e+00;
    const PIO2_1T: f64 = 6.07710050650619224932e-11;
    const PIO2_2: f64 = 6.07710050630396597660e-11;
    const PIO2_2T: f64 = 2.02226624879595063154e-21;
    const PIO2_3: f64 = 2.02226624871116645580e-21;
    const PIO2_3T: f64 = 8.47842766036889956997e-32;
    const TOINT: f64 = 6755399441055744.0; // 1.5 · 2^52: (v + TOINT) - TOINT rounds v to an integer
    let ax = x.abs();
    if ax <= PIO4 {
        return (k_sin(x, 0.0), k_cos(x, 0.0));
    }
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take this branch
    if !(ax < 823_549.6) {
        return x.sin_cos();
    }
    let fnn = (x * INVPIO2 + TOINT) - TOINT;
    let n = fnn as i64;
    let exp = |v: f64| ((v.to_bits() >> 52) & 0x7ff) as i64;
    let j = exp(x);
    let mut r = x - fnn * PIO2_1;
    let mut w = fnn * PIO2_1T;
    let mut y0 = r - w;
    // Up to two more rounds of the reduction, each with the next 33 bits of pi/2, while the
    // cancellation lost more than 16 (then 49) bits.
    for (p, pt, lost) in [(PIO2_2, PIO2_2T, 16), (PIO2_3, PIO2_3T, 49)] {
        if j - exp(y0) <= lost {
            break;
        }
        let t = r;
        w = fnn * p;
        r = t - w;
        w = fnn * pt - ((t - r) - w);
        y0 = r - w;
    }
    let y1 = (r - y0) - w;
    let (s, c) = (k_sin(y0, y1), k_cos(y0, y1));
    match n & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// fdlibm `__kernel_sin(x, y, 1)` on |x + y| ≤ π/4 (y the tail of the reduced argument).
#[inline]
#[allow(clippy::excessive_precision)] // fdlibm's coefficients, digit for digit
fn k_sin(x: f64, y: f64) -> f64 {
    const S1: f64 = -1.66666666666666324348e-01;
    const S2: f64 = 8.33333333332248946124e-03;
    const S3: f64 = -1.98412698298579493134e-04;
    const S4: f64 = 2.75573137070700676789e-06;
    const S5: f64 = -2.50507602534068634195e-08;
    const S6: f64 = 1.58969099521155010221e-10;
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// FreeBSD `__kernel_cos(x, y)` on |x + y| ≤ π/4.
#[inline]
#[allow(clippy::excessive_precision)] // FreeBSD's coefficients, digit for digit
fn k_cos(x: f64, y: f64) -> f64 {
    const C1: f64 = 4.16666666666666019037e-02;
    const C2: f64 = -1.38888888888741095749e-03;
    const C3: f64 = 2.48015872894767294178e-05;
    const C4: f64 = -2.75573143513906633035e-07;
    const C5: f64 = 2.08757232129817482790e-09;
    const C6: f64 = -1.13596475577881948265e-11;
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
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

/// The terms of arm `arm` in the rows of φ's derivatives, signed by [`ARM_SIGN`], with the
/// weights `wa` of the actuated and `wt` of the total (actuated + passive) angle:
/// [x, x_p, y, y_p] = ±[a_a cos q_a wa + a_p cos q_t wt, a_p cos q_t wt, the same with sin].
#[inline]
fn arm_terms(geom: &Geometry, tr: &LinkTrig, arm: usize, wa: f64, wt: f64) -> [f64; 4] {
    let (la, lp) = arm_lengths(geom, arm);
    let sg = ARM_SIGN[arm];
    [
        sg * (la * tr.c[arm] * wa + lp * tr.c[2 + arm] * wt),
        sg * (lp * tr.c[2 + arm] * wt),
        sg * (la * tr.s[arm] * wa + lp * tr.s[2 + arm] * wt),
        sg * (lp * tr.s[2 + arm] * wt),
    ]
}

/// Sets the columns (`ia`, `ip`) of an arm in a 2×4 row pair: [row 0 at ia, row 0 at ip, row 1
/// at ia, row 1 at ip].
#[inline]
fn set_arm(m: &mut Mat2x4, ia: usize, ip: usize, [r0a, r0p, r1a, r1p]: [f64; 4]) {
    m[(0, ia)] = r0a;
    m[(0, ip)] = r0p;
    m[(1, ia)] = r1a;
    m[(1, ip)] = r1p;
}

/// φ (2.6) and Φ_q' from shared trigonometry.
#[inline]
pub(crate) fn constraints(geom: &Geometry, tr: &LinkTrig) -> (Vec2, Mat2x4) {
    let mut phi = Vec2::new(-geom.c, 0.0);
    let mut pq = Mat2x4::zeros();
    for (arm, &(ia, ip, _)) in ARMS.iter().enumerate() {
        let [x, xp, y, yp] = arm_terms(geom, tr, arm, 1.0, 1.0);
        phi[0] += x;
        phi[1] += y;
        set_arm(&mut pq, ia, ip, [-y, -yp, x, xp]);
    }
    (phi, pq)
}

/// Φ̇_q'(q', w) = Σ_i ∂Φ_q'/∂q_i w_i, which also equals ∂(Φ_q' w)/∂q'.
#[inline]
pub(crate) fn constraint_jacobian_rate(geom: &Geometry, tr: &LinkTrig, w: &Vec4) -> Mat2x4 {
    let mut m = Mat2x4::zeros();
    for (arm, &(ia, ip, _)) in ARMS.iter().enumerate() {
        let [x, xp, y, yp] = arm_terms(geom, tr, arm, w[ia], w[ia] + w[ip]);
        set_arm(&mut m, ia, ip, [-x, -xp, -y, -yp]);
    }
    m
}

/// D'(q') w + C'(q', v) v + g'(q') of (2.1), (2.3)-(2.5), arm by arm.
#[inline]
pub(crate) fn dynamics(theta: &Theta, tr: &LinkTrig, v: &Vec4, w: &Vec4) -> Vec4 {
    let th = theta;
    let mut f = Vec4::zeros();
    for (arm, &(ia, ip, t)) in ARMS.iter().enumerate() {
        let (ti, tp, tc, tga, tgp) = (th[t[0]], th[t[1]], th[t[2]], th[t[3]], th[t[4]]);
        let cp = tr.cp[arm];
        let h = tc * tr.sp[arm];
        let (va, vp) = (v[ia], v[ip]);
        let dap = tp + tc * cp;
        let gt = tgp * tr.c[2 + arm];
        f[ia] = (ti + tp + 2.0 * tc * cp) * w[ia] + dap * w[ip] - h * (2.0 * va * vp + vp * vp) + tga * tr.c[arm] + gt;
        f[ip] = dap * w[ia] + tp * w[ip] + h * va * va + gt;
    }
    f
}

/// D'(q') (4×4, block-diagonal per arm after permutation).
#[inline]
pub(crate) fn inertia(theta: &Theta, tr: &LinkTrig) -> Mat4 {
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
pub(crate) fn constraint_hessian(geom: &Geometry, tr: &LinkTrig, w: &Vec2) -> Mat4 {
    let mut h = Mat4::zeros();
    for (arm, &(ia, ip, _)) in ARMS.iter().enumerate() {
        let (la, lp) = arm_lengths(geom, arm);
        let sg = ARM_SIGN[arm];
        let ht = -sg * lp * (w[0] * tr.c[2 + arm] + w[1] * tr.s[2 + arm]);
        let ha = -sg * la * (w[0] * tr.c[arm] + w[1] * tr.s[arm]) + ht;
        h[(ia, ia)] = ha;
        h[(ia, ip)] = ht;
        h[(ip, ia)] = ht;
        h[(ip, ip)] = ht;
    }
    h
}

/// ∂/∂q' of D'(q') w + C'(q', v) v + g'(q') for fixed w, v (4×4), and ∂(C'(q', v) v)/∂v.
#[inline]
pub(crate) fn dynamics_partials(theta: &Theta, tr: &LinkTrig, v: &Vec4, w: &Vec4) -> (Mat4, Mat4) {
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
        let gt = -tgp * tr.s[2 + arm];
        dq[(ia, ia)] = -tga * tr.s[arm] + gt;
        dq[(ia, ip)] += gt;
        dq[(ip, ia)] = gt;
        dq[(ip, ip)] += gt;
    }
    (dq, dv)
}

/// ∂/∂q' of Φ̇_q'(q', v) v (2×4): third derivatives of φ.
#[inline]
pub(crate) fn accel_constraint_dq(geom: &Geometry, tr: &LinkTrig, v: &Vec4) -> Mat2x4 {
    let mut m = Mat2x4::zeros();
    for (arm, &(ia, ip, _)) in ARMS.iter().enumerate() {
        let vt = v[ia] + v[ip];
        let [x, xp, y, yp] = arm_terms(geom, tr, arm, v[ia] * v[ia], vt * vt);
        set_arm(&mut m, ia, ip, [y, yp, -x, -xp]);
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

/// The reduced model (2.8)-(2.16) of one robot, borrowed from its owner: the parameters Θ, the
/// geometry and, if the robot has it, the joint friction Q'(q̇') of (DT.1). Its methods evaluate
/// the model at one state from the shared trigonometry of q' ([`LinkTrig`]).
#[derive(Clone, Copy, Debug)]
pub struct ReducedModel<'a> {
    pub theta: &'a Theta,
    pub geom: &'a Geometry,
    pub friction: Option<&'a Friction>,
}

impl ReducedModel<'_> {
    /// q̈ = D⁻¹ (u + ρᵀQ' - C q̇ - g) of the reduced model (2.8)-(2.16), with C q̇ = ρᵀ (C' q̇' +
    /// D' ρ̇ q̇), q̇' = ρ q̇ and ρ̇ q̇ = -B⁻¹ Φ̇_q' q̇' (Q' = 0 without friction). Returns q̈ and q̇'.
    #[inline(always)]
    pub fn acceleration(&self, tr: &LinkTrig, qd: &Vec2, u: &Vec2) -> (Vec2, Vec4) {
        let ReducedModel { theta, geom, friction } = *self;
        let (_, pq) = constraints(geom, tr);
        let (rl, binv) = rho_lower(&pq);
        let low = rl * qd;
        let qpd = Vec4::new(qd[0], qd[1], low[0], low[1]);
        let acc = -(binv * (constraint_jacobian_rate(geom, tr, &qpd) * qpd));
        let mut f = dynamics(theta, tr, &qpd, &Vec4::new(0.0, 0.0, acc[0], acc[1]));
        if let Some(fr) = friction {
            f -= fr.generalized_force(&qpd).0;
        }
        let rhs = u - Vec2::new(f[0], f[1]) - rl.transpose() * Vec2::new(f[2], f[3]);
        let rho = Mat4x2::new(1.0, 0.0, 0.0, 1.0, rl[(0, 0)], rl[(0, 1)], rl[(1, 0)], rl[(1, 1)]);
        let d = rho.transpose() * inertia(theta, tr) * rho;
        let det = d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)];
        let qdd = Vec2::new(d[(1, 1)] * rhs[0] - d[(0, 1)] * rhs[1], -d[(1, 0)] * rhs[0] + d[(0, 0)] * rhs[1]) / det;
        (qdd, qpd)
    }

    /// q̈ of [`ReducedModel::acceleration`] and its exact partial derivatives with respect to q,
    /// q̇ and u.
    ///
    /// q̈ is the independent part of the acceleration a = q̈' = ρ q̈ + ρ̇ q̇ of the index-1 form of
    /// (2.1)-(2.2): with λ the constraint forces,
    ///   E1 = D'(q') a + C'(q', v) v + g'(q') - (u, 0) - Φ_q'ᵀ λ = 0,
    ///   E2 = Φ_q' a + Φ̇_q'(q', v) v = 0,
    /// at q' = σ(q), v = q̇' = ρ q̇ (ρᵀ E1 = 0 is (2.8); E2 is the second derivative of φ = 0).
    /// Implicit differentiation along a direction (δq', δv, δu) gives the same saddle-point system
    /// for (δa, δλ),
    ///   D' δa - Φ_q'ᵀ δλ = r1,   Φ_q' δa = r2,   with
    ///   r1 = (δu, 0) - (∂(D'a + C'v v + g')/∂q' - ∂(Φ_q'ᵀ λ)/∂q') δq' - ∂(C'v v)/∂v δv,
    ///   r2 = -(∂(Φ_q' a)/∂q' + ∂(Φ̇_q' v)/∂q'|_v) δq' - 2 Φ̇_q'(q', v) δv,
    /// where δq' = ρ δq (the loop closure, differentiated: Φ_q' ∂σ/∂q = 0 with upper block I₂) and
    /// δv = ρ̇ δq + ρ δq̇ (differentiating Φ_q' ρ = 0 and using the symmetry of the second derivatives
    /// of φ gives ∂(ρ q̇)/∂q = -[0; B⁻¹ Φ̇_q'(q', v) ρ] = ρ̇ of (2.16)). With Φ_q' = [A B], any
    /// solution is δa = ρ α + (0, B⁻¹ r2), and ρᵀ of the first equation gives the independent part
    /// δq̈ = α = D⁻¹ ρᵀ (r1 - D' (0, B⁻¹ r2)), D = ρᵀ D' ρ (2.11). λ itself is B⁻ᵀ times the lower
    /// rows of D'a + C'v v + g' - (u, 0). No finite differences: every term is an analytic partial
    /// derivative of the fused terms above (the same ones the DAE's IDA Jacobian uses). With joint
    /// friction Q'(v) (DT.1), E1 has -Q'(v) on its left side: it enters λ and, through the diagonal
    /// ∂Q'/∂v, the partials by v.
    #[inline]
    pub fn jacobian(&self, tr: &LinkTrig, qd: &Vec2, u: &Vec2) -> ReducedJacobian {
        let ReducedModel { theta, geom, friction } = *self;
        let (qdd, qpd) = self.acceleration(tr, qd, u);
        let (_, pq) = constraints(geom, tr);
        let (rl, binv) = rho_lower(&pq);
        let rho = Mat4x2::new(1.0, 0.0, 0.0, 1.0, rl[(0, 0)], rl[(0, 1)], rl[(1, 0)], rl[(1, 1)]);
        let rv = constraint_jacobian_rate(geom, tr, &qpd);
        let rd_low = -(binv * (rv * rho));
        let rho_dot = Mat4x2::new(0.0, 0.0, 0.0, 0.0, rd_low[(0, 0)], rd_low[(0, 1)], rd_low[(1, 0)], rd_low[(1, 1)]);
        // a = ρ q̈ + ρ̇ q̇ and λ = B⁻ᵀ (D'a + C'v v + g' - (u, 0))_lower.
        let a = rho * qdd + rho_dot * qd;
        let mut f = dynamics(theta, tr, &qpd, &a);
        let (dyn_dq, mut dyn_dv) = dynamics_partials(theta, tr, &qpd, &a);
        if let Some(fr) = friction {
            let (q_f, dq_f) = fr.generalized_force(&qpd);
            f -= q_f;
            for i in 0..4 {
                dyn_dv[(i, i)] -= dq_f[i];
            }
        }
        let lam = binv.transpose() * Vec2::new(f[2], f[3]);
        let dp = inertia(theta, tr);
        let e1_dq = dyn_dq - constraint_hessian(geom, tr, &lam);
        let e2_dq = constraint_jacobian_rate(geom, tr, &a) + accel_constraint_dq(geom, tr, &qpd);
        // Right-hand sides for the directions δq (δq' = ρ, δv = ρ̇) and δq̇ (δq' = 0, δv = ρ).
        let r1_q = -(e1_dq * rho) - dyn_dv * rho_dot;
        let r2_q = -(e2_dq * rho) - 2.0 * (rv * rho_dot);
        let r1_qd = -(dyn_dv * rho);
        let r2_qd = -2.0 * (rv * rho);
        let d = rho.transpose() * dp * rho;
        let det = d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)];
        let dinv = Mat2::new(d[(1, 1)], -d[(0, 1)], -d[(1, 0)], d[(0, 0)]) / det;
        let solve = |r1: Mat4x2, r2: Mat2| -> Mat2 {
            let p = binv * r2;
            let dpp = dp * Mat4x2::new(0.0, 0.0, 0.0, 0.0, p[(0, 0)], p[(0, 1)], p[(1, 0)], p[(1, 1)]);
            dinv * (rho.transpose() * (r1 - dpp))
        };
        ReducedJacobian {
            qdd,
            qpd,
            rho,
            rho_dot,
            d_prime: dp,
            dqdd_dq: solve(r1_q, r2_q),
            dqdd_dqd: solve(r1_qd, r2_qd),
            dqdd_du: dinv,
        }
    }
}

/// The reduced model (2.8)-(2.16) at one state with its exact first derivatives: the output of
/// [`ReducedModel::jacobian`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReducedJacobian {
    /// q̈, bit-identical to [`ReducedModel::acceleration`].
    pub qdd: Vec2,
    /// q̇' = ρ q̇ (2.9).
    pub qpd: Vec4,
    /// ρ (2.14) = ∂σ/∂q (4×2, upper block I₂).
    pub rho: Mat4x2,
    /// ρ̇ (2.16) = ∂(ρ q̇)/∂q = ∂q̇'/∂q (4×2, upper block 0).
    pub rho_dot: Mat4x2,
    /// D'(q') (2.3).
    pub d_prime: Mat4,
    /// ∂q̈/∂q, ∂q̈/∂q̇ and ∂q̈/∂u = D⁻¹ (2×2 each, entry (i, j) = ∂q̈_i/∂(·)_j).
    pub dqdd_dq: Mat2,
    pub dqdd_dqd: Mat2,
    pub dqdd_du: Mat2,
}

/// ∂(x, y)/∂q' of the end effector along arm 1 ([`Geometry::end_effector`], (2.19)-(2.20)).
#[inline]
pub fn end_effector_gradient(geom: &Geometry, tr: &LinkTrig) -> Mat2x4 {
    let [a1, _, a3, _] = geom.a;
    Mat2x4::new(
        -a1 * tr.s[0] - a3 * tr.s[2],
        0.0,
        -a3 * tr.s[2],
        0.0,
        a1 * tr.c[0] + a3 * tr.c[2],
        0.0,
        a3 * tr.c[2],
        0.0,
    )
}

/// ∂E/∂q' (at fixed q̇') and ∂E/∂q̇' = D' q̇' of the mechanical energy
/// E = ½ q̇'ᵀ D'(q') q̇' + V(q') ([`super::dynamics::mechanical_energy`]): per arm,
/// ∂E/∂q_a = g'_a, ∂E/∂q_p = -θ_coupling sin q_p q̇_a (q̇_a + q̇_p) + g'_p (∂V/∂q' = g', (2.5)).
#[inline]
pub fn energy_gradient(theta: &Theta, tr: &LinkTrig, v: &Vec4) -> (Vec4, Vec4) {
    let mut dq = dynamics(theta, tr, &Vec4::zeros(), &Vec4::zeros());
    for (arm, &(ia, ip, t)) in ARMS.iter().enumerate() {
        dq[ip] -= theta[t[2]] * tr.sp[arm] * v[ia] * (v[ia] + v[ip]);
    }
    (dq, inertia(theta, tr) * v)
}

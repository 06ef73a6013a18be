//! Dynamics of the unreduced model (2.1)-(2.5), derived from the Lagrangian of the two 2-link
//! arms, and the reduced model (2.8)-(2.13) with its linear parameterisation (2.17).
//!
//! Arm 1 (links 1, 3) has kinetic energy ½θ1 q̇1² + ½θ3 (q̇1+q̇3)² + θ5 cos q3 q̇1 (q̇1+q̇3) and
//! potential energy θ7 sin q1 + θ9 sin(q1+q3); arm 2 the same with (q2, q4, θ2, θ4, θ6, θ8, θ10).
//! Deviations from the printed equations (see docs/model.md): d24 = θ4 + θ6 cos q4 (printed
//! cos q3), and row 2 of g' is θ8 cos q2 + θ10 cos(q2+q4) (printed θ8 cos q1 + θ10 cos(q1+q3)).

use super::kinematics::Geometry;
use super::{Mat2, Mat4, Mat4x2, Theta, Vec2, Vec4};

/// Joint indices of the two arms: (actuated, passive) and their parameter indices
/// (θ_inertia_active, θ_inertia_passive, θ_coupling, θ_gravity_active, θ_gravity_passive), 0-based.
const ARMS: [(usize, usize, [usize; 5]); 2] = [(0, 2, [0, 2, 4, 6, 8]), (1, 3, [1, 3, 5, 7, 9])];

/// Inertia matrix D'(q') of (2.3).
#[inline]
pub fn d_prime(theta: &Theta, qp: &Vec4) -> Mat4 {
    let mut d = Mat4::zeros();
    for (ia, ip, t) in ARMS {
        let cp = qp[ip].cos();
        let (ti, tp, tc) = (theta[t[0]], theta[t[1]], theta[t[2]]);
        d[(ia, ia)] = ti + tp + 2.0 * tc * cp;
        d[(ia, ip)] = tp + tc * cp;
        d[(ip, ia)] = tp + tc * cp;
        d[(ip, ip)] = tp;
    }
    d
}

/// Coriolis/centrifugal matrix C'(q', q̇') of (2.4), the Christoffel form of D'.
#[inline]
pub fn c_prime(theta: &Theta, qp: &Vec4, qpd: &Vec4) -> Mat4 {
    let mut c = Mat4::zeros();
    for (ia, ip, t) in ARMS {
        let h = theta[t[2]] * qp[ip].sin();
        c[(ia, ia)] = -h * qpd[ip];
        c[(ia, ip)] = -h * (qpd[ia] + qpd[ip]);
        c[(ip, ia)] = h * qpd[ia];
        c[(ip, ip)] = 0.0;
    }
    c
}

/// Gravity vector g'(q') = ∂V/∂q' of (2.5).
#[inline]
pub fn g_prime(theta: &Theta, qp: &Vec4) -> Vec4 {
    let mut g = Vec4::zeros();
    for (ia, ip, t) in ARMS {
        let ca = qp[ia].cos();
        let cap = (qp[ia] + qp[ip]).cos();
        g[ia] = theta[t[3]] * ca + theta[t[4]] * cap;
        g[ip] = theta[t[4]] * cap;
    }
    g
}

/// Potential energy V(q') (J), zero with all links horizontal.
#[inline]
pub fn potential_energy(theta: &Theta, qp: &Vec4) -> f64 {
    ARMS.iter().map(|&(ia, ip, t)| theta[t[3]] * qp[ia].sin() + theta[t[4]] * (qp[ia] + qp[ip]).sin()).sum()
}

/// Kinetic energy ½ q̇'ᵀ D' q̇' (J).
#[inline]
pub fn kinetic_energy(theta: &Theta, qp: &Vec4, qpd: &Vec4) -> f64 {
    0.5 * qpd.dot(&(d_prime(theta, qp) * qpd))
}

/// Mechanical energy T + V (J).
#[inline]
pub fn mechanical_energy(theta: &Theta, qp: &Vec4, qpd: &Vec4) -> f64 {
    kinetic_energy(theta, qp, qpd) + potential_energy(theta, qp)
}

/// The reduced model (2.8)-(2.16) at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reduced {
    /// D = ρᵀ D' ρ (2.11).
    pub d: Mat2,
    /// C = ρᵀ C' ρ + ρᵀ D' ρ̇ (2.12).
    pub c: Mat2,
    /// g = ρᵀ g' (2.13).
    pub g: Vec2,
    /// ρ (2.14).
    pub rho: Mat4x2,
    /// ρ̇ (2.16).
    pub rho_dot: Mat4x2,
    /// q̇' = ρ q̇ (2.9).
    pub qpd: Vec4,
}

/// Evaluates the reduced model at q' (assembled, regular) and independent rates q̇.
#[inline]
pub fn reduced(geom: &Geometry, theta: &Theta, qp: &Vec4, qdot: &Vec2) -> Reduced {
    let rho0 = geom.rho(qp);
    let qpd = rho0 * qdot;
    let (rho, rho_dot) = geom.rho_and_rho_dot(qp, &qpd);
    let dp = d_prime(theta, qp);
    let rt = rho.transpose();
    let d = rt * dp * rho;
    let c = rt * c_prime(theta, qp, &qpd) * rho + rt * dp * rho_dot;
    let g = rt * g_prime(theta, qp);
    Reduced { d, c, g, rho, rho_dot, qpd }
}

/// Independent accelerations q̈ = D⁻¹ (u - C q̇ - g) of (2.8).
#[inline]
pub fn reduced_acceleration(r: &Reduced, qdot: &Vec2, u: &Vec2) -> Vec2 {
    let rhs = u - r.c * qdot - r.g;
    let d = r.d;
    let det = d[(0, 0)] * d[(1, 1)] - d[(0, 1)] * d[(1, 0)];
    Vec2::new(d[(1, 1)] * rhs[0] - d[(0, 1)] * rhs[1], -d[(1, 0)] * rhs[0] + d[(0, 0)] * rhs[1]) / det
}

/// The regressors D_o, C_o, g_o of (2.17): D_jk = D_ojk Θ, C_jk = C_ojk Θ, g_j = g_oj Θ.
///
/// Built from the per-parameter structure of D', C', g' (each linear in Θ):
/// D_o jk n = (ρᵀ D'_n ρ)_jk, C_o jk n = (ρᵀ C'_n ρ + ρᵀ D'_n ρ̇)_jk, g_o j n = (ρᵀ g'_n)_j,
/// with D'_n = ∂D'/∂θ_n etc. The entries equal the printed list of section 2.1 except where
/// docs/model.md says otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Regressor {
    /// `d[j][k]` is the row vector D_o(j+1)(k+1).
    pub d: [[Theta; 2]; 2],
    /// `c[j][k]` is the row vector C_o(j+1)(k+1).
    pub c: [[Theta; 2]; 2],
    /// `g[j]` is the row vector g_o(j+1).
    pub g: [Theta; 2],
}

impl Regressor {
    /// Regressors at q' with ρ, ρ̇ and q̇' of a [`Reduced`] evaluation (or computed by the caller).
    pub fn new(qp: &Vec4, qpd: &Vec4, rho: &Mat4x2, rho_dot: &Mat4x2) -> Self {
        let mut d = [[Theta::zeros(); 2]; 2];
        let mut c = [[Theta::zeros(); 2]; 2];
        let mut g = [Theta::zeros(); 2];
        for (ia, ip, t) in ARMS {
            // Rows of ρ and ρ̇ belonging to this arm's joints.
            let ra = [rho[(ia, 0)], rho[(ia, 1)]];
            let rp = [rho[(ip, 0)], rho[(ip, 1)]];
            let rpd = [rho_dot[(ip, 0)], rho_dot[(ip, 1)]];
            let w = [ra[0] + rp[0], ra[1] + rp[1]];
            let (sp, cp) = qp[ip].sin_cos();
            let (wa, wp) = (qpd[ia], qpd[ip]);
            let cap = (qp[ia] + qp[ip]).cos();
            let ca = qp[ia].cos();
            for j in 0..2 {
                for k in 0..2 {
                    // θ_inertia_active: D'_n = E_aa; ρ̇ row a is zero.
                    d[j][k][t[0]] = ra[j] * ra[k];
                    // θ_inertia_passive: D'_n = [[1,1],[1,1]] on (a, p).
                    d[j][k][t[1]] = w[j] * w[k];
                    c[j][k][t[1]] = w[j] * rpd[k];
                    // θ_coupling: D'_n = cos q_p [[2,1],[1,0]], C'_n = sin q_p [[-q̇p, -(q̇a+q̇p)],[q̇a, 0]].
                    d[j][k][t[2]] = cp * (2.0 * ra[j] * ra[k] + ra[j] * rp[k] + rp[j] * ra[k]);
                    c[j][k][t[2]] = sp * (-wp * ra[j] * ra[k] - (wa + wp) * ra[j] * rp[k] + wa * rp[j] * ra[k])
                        + cp * ra[j] * rpd[k];
                }
                g[j][t[3]] = ca * ra[j];
                g[j][t[4]] = cap * w[j];
            }
        }
        Regressor { d, c, g }
    }

    /// D = D_o Θ.
    pub fn d_matrix(&self, theta: &Theta) -> Mat2 {
        Mat2::new(self.d[0][0].dot(theta), self.d[0][1].dot(theta), self.d[1][0].dot(theta), self.d[1][1].dot(theta))
    }
    /// C = C_o Θ.
    pub fn c_matrix(&self, theta: &Theta) -> Mat2 {
        Mat2::new(self.c[0][0].dot(theta), self.c[0][1].dot(theta), self.c[1][0].dot(theta), self.c[1][1].dot(theta))
    }
    /// g = g_o Θ.
    pub fn g_vector(&self, theta: &Theta) -> Vec2 {
        Vec2::new(self.g[0].dot(theta), self.g[1].dot(theta))
    }
}

//! The control laws of chapters 3 and 4 as pure step functions on fixed-size state.
//!
//! * ABS / BS: adaptive backstepping (3.10)-(3.11) (set point), (4.11)-(4.12) (tracking), with the
//!   corrected Λ_o of (4.10); BS is the same law with Θ̂ := a nominal Θ and no adaptation.
//! * APD / PD tracking: (4.18)-(4.19) with Λ_pdo = -[q̈_d D_o + q̇_d C_o + g_o] (10 parameters).
//! * APD / PD set point: (3.17)-(3.18) with the 8 parameters Θ_pd = (θ3..θ10) and the corrected
//!   Λ_pdo = [½q̇2(C_o21 - C_o12) - g_o1; ½q̇1(C_o12 - C_o21) - g_o2] (the printed one applies the
//!   ½ to g_o as well).
//!
//! Every function returns the torque u, the Lyapunov value (V2 of (3.5)/(4.6) or V of
//! (3.13)/(4.14)), the parameter derivative Θ̂̇ and the dissipation W ≥ 0 that the theory predicts,
//! V̇ = -W ((3.12), (3.19), (4.13), (4.20)) when the velocities are exact and the Θ used in V is the
//! plant's. The update laws divide by γ: Θ̂̇ = Γ⁻¹ Λᵀ z with Γ = diag(γ), as printed.
//! Derivations: docs/control.md.

use serde::{Deserialize, Serialize};

use crate::physics::{Regressor, Theta, Vec2};

/// Which controller (the four of chapter 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LawKind {
    /// ABS: adaptive backstepping.
    AdaptiveBackstepping,
    /// BS: backstepping with a nominal Θ.
    Backstepping,
    /// APD: adaptive PD with compensation terms.
    AdaptivePd,
    /// PD with compensation terms computed from a nominal Θ.
    Pd,
}

impl LawKind {
    pub const ALL: [LawKind; 4] =
        [LawKind::AdaptiveBackstepping, LawKind::Backstepping, LawKind::AdaptivePd, LawKind::Pd];
    /// Short name used in the thesis tables.
    pub fn short(&self) -> &'static str {
        match self {
            LawKind::AdaptiveBackstepping => "ABS",
            LawKind::Backstepping => "BS",
            LawKind::AdaptivePd => "APD",
            LawKind::Pd => "PD",
        }
    }
    pub fn is_adaptive(&self) -> bool {
        matches!(self, LawKind::AdaptiveBackstepping | LawKind::AdaptivePd)
    }
    pub fn is_backstepping(&self) -> bool {
        matches!(self, LawKind::AdaptiveBackstepping | LawKind::Backstepping)
    }
    /// Integer code 1..4 (ABS, BS, APD, PD).
    pub fn from_code(code: i32) -> Option<Self> {
        match code {
            1 => Some(LawKind::AdaptiveBackstepping),
            2 => Some(LawKind::Backstepping),
            3 => Some(LawKind::AdaptivePd),
            4 => Some(LawKind::Pd),
            _ => None,
        }
    }
}

/// Backstepping gains c1..c4 (α = -diag(c1, c2) e, damping diag(c3, c4) on z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BacksteppingGains {
    pub c: [f64; 4],
}

/// PD gains K_p = diag(kp), K_v = diag(kv).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PdGains {
    pub kp: [f64; 2],
    pub kv: [f64; 2],
}

impl BacksteppingGains {
    /// Section 3.2, set-point ABS Cases 1-3: (3, 3, 10, 10), (30, 30, 1, 1), (2.1, 2.1, 7.2, 7.2).
    pub fn set_point_case(case: u8) -> Self {
        Self::case("set-point", &[(3.0, 10.0), (30.0, 1.0), (2.1, 7.2)], case)
    }
    /// Section 4.2.1, tracking ABS Cases 1-3: (20, 20, 80, 80), (50, 50, 32, 32), (10, 10, 40, 40).
    pub fn tracking_case(case: u8) -> Self {
        Self::case("tracking", &[(20.0, 80.0), (50.0, 32.0), (10.0, 40.0)], case)
    }
    /// Case `case` (1-based) of a table of (c1 = c2, c3 = c4).
    fn case(task: &str, cases: &[(f64, f64); 3], case: u8) -> Self {
        match (case as usize).checked_sub(1).and_then(|i| cases.get(i)) {
            Some(&(a, b)) => BacksteppingGains { c: [a, a, b, b] },
            None => panic!("{task} ABS case {case} does not exist (1..3)"),
        }
    }
    /// Section 5.2 experiments (set point): c = (3, 3, 10, 10).
    pub fn experiment_set_point() -> Self {
        Self::set_point_case(1)
    }
    /// Section 5.3 experiments (tracking): c = (20, 20, 80, 80).
    pub fn experiment_tracking() -> Self {
        Self::tracking_case(1)
    }
}

impl PdGains {
    fn uniform(kp: f64, kv: f64) -> Self {
        PdGains { kp: [kp, kp], kv: [kv, kv] }
    }
    /// Section 3.2, set-point APD Cases 1-3: (kp, kv) = (31, 10), (31, 1), (16, 7.2).
    pub fn set_point_case(case: u8) -> Self {
        match case {
            1 => Self::uniform(31.0, 10.0),
            2 => Self::uniform(31.0, 1.0),
            3 => Self::uniform(16.0, 7.2),
            _ => panic!("set-point APD case {case} does not exist (1..3)"),
        }
    }
    /// Section 4.2.1, tracking APD Cases 1-3: (1600, 80), (1600, 32), (400, 40).
    pub fn tracking_case(case: u8) -> Self {
        match case {
            1 => Self::uniform(1600.0, 80.0),
            2 => Self::uniform(1600.0, 32.0),
            3 => Self::uniform(400.0, 40.0),
            _ => panic!("tracking APD case {case} does not exist (1..3)"),
        }
    }
    /// Section 5.2 experiments (set point): kp = 35, kv = 11.
    pub fn experiment_set_point() -> Self {
        Self::uniform(35.0, 11.0)
    }
    /// Section 5.3 experiments (tracking): kp = 1600, kv = 80.
    pub fn experiment_tracking() -> Self {
        Self::uniform(1600.0, 80.0)
    }
}

/// γ of sections 3.2, 5.2, 5.3: [30 ×7, 60, 150, 150] (ABS; also the tracking APD, section 5.3).
pub const GAMMA: [f64; 10] = [30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 60.0, 150.0, 150.0];
/// γ_pd of sections 3.2, 5.2 (set-point APD): 10 for θ3..θ10; slots θ1, θ2 are unused (set to 10).
pub const GAMMA_PD_SET_POINT: [f64; 10] = [10.0; 10];
/// Θ(0) of the simulations (sections 3.2, 4.2): [0.1 ×6, 1 ×4].
pub const THETA0_SIMULATION: [f64; 10] = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0, 1.0];
/// Θ(0) of the experiments (sections 5.2, 5.3).
pub const THETA0_EXPERIMENT: [f64; 10] = [0.08, 0.08, 0.02, 0.02, 0.03, 0.03, 1.8, 1.8, 0.6, 0.6];
/// First slot (0-based) of Θ_pd = (θ3..θ10) in the 10-vector.
pub const THETA_PD_FIRST: usize = 2;

/// What the laws take from the regressors D_o, C_o, g_o of (2.17) (evaluated at q' and
/// q̇' = ρ q̇). [`Regressor`] is the reference implementation (the full 2×2×10 arrays);
/// [`crate::control::fast::Reduced2`] evaluates the same contractions from per-arm factors.
pub trait RegressorOps {
    /// Λ = -(D_o a + C_o v + g_o), row j = -Σ_k (a_k D_ojk + v_k C_ojk) - g_oj (2 × 10).
    fn lambda(&self, acc: &Vec2, vel: &Vec2) -> [Theta; 2];
    /// Λ Θ for a given Θ (what the non-adaptive laws need).
    fn lambda_theta(&self, acc: &Vec2, vel: &Vec2, theta: &Theta) -> Vec2;
    /// The set-point APD regressor [½q̇2(C_o21 - C_o12) - g_o1; ½q̇1(C_o12 - C_o21) - g_o2] with the
    /// slots θ1, θ2 zero.
    fn lambda_set_point(&self, qdot: &Vec2) -> [Theta; 2];
    /// sᵀ D s with D = D_o Θ.
    fn quad_d(&self, theta: &Theta, s: &Vec2) -> f64;
}

impl RegressorOps for Regressor {
    #[inline]
    fn lambda(&self, acc: &Vec2, vel: &Vec2) -> [Theta; 2] {
        let r = self;
        let mut lam = [Theta::zeros(); 2];
        for (j, row) in lam.iter_mut().enumerate() {
            *row = -(r.d[j][0] * acc[0] + r.d[j][1] * acc[1] + r.c[j][0] * vel[0] + r.c[j][1] * vel[1] + r.g[j]);
        }
        lam
    }
    #[inline]
    fn lambda_theta(&self, acc: &Vec2, vel: &Vec2, theta: &Theta) -> Vec2 {
        let lam = self.lambda(acc, vel);
        Vec2::new(lam[0].dot(theta), lam[1].dot(theta))
    }
    #[inline]
    fn lambda_set_point(&self, q: &Vec2) -> [Theta; 2] {
        let r = self;
        let skew = r.c[1][0] - r.c[0][1];
        let mut lam = [skew * (0.5 * q[1]) - r.g[0], skew * (-0.5 * q[0]) - r.g[1]];
        for row in lam.iter_mut() {
            row[0] = 0.0;
            row[1] = 0.0;
        }
        lam
    }
    #[inline]
    fn quad_d(&self, theta: &Theta, s: &Vec2) -> f64 {
        quad(&self.d_matrix(theta), s)
    }
}

/// What the laws need at one instant. `e = q - q_d`, `edot = q̇ - q̇_d`, `qdot` the velocity used in
/// C_o (the regressor must be evaluated at q' and q̇' = ρ q̇), the estimate Θ̂ the law uses and the
/// Θ its reported Lyapunov value is taken with (`theta_ref`).
#[derive(Clone, Copy, Debug)]
pub struct LawInput<'a, R = Regressor> {
    pub e: Vec2,
    pub edot: Vec2,
    pub qdot: Vec2,
    pub qd_dot: Vec2,
    pub qd_ddot: Vec2,
    pub reg: &'a R,
    pub theta_hat: &'a Theta,
    pub theta_ref: &'a Theta,
}

/// Result of one law evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawOutput {
    /// Joint torques u = (u1, u2) (N·m).
    pub u: Vec2,
    /// Lyapunov function value V2 (3.5)/(4.6) or V (3.13)/(4.14), with the Θ passed as `theta_ref`.
    pub v: f64,
    /// Θ̂̇ (zero for the non-adaptive laws and in the unused slots).
    pub theta_hat_dot: Theta,
    /// Predicted dissipation W: V̇ = -W (3.12), (3.19), (4.13), (4.20).
    pub w: f64,
}

#[inline]
fn quad(d: &nalgebra::Matrix2<f64>, x: &Vec2) -> f64 {
    x.dot(&(d * x))
}

/// Adaptive backstepping (4.11)-(4.12) (set point (3.10)-(3.11) when q̇_d = q̈_d = 0).
///
/// α = -diag(c1, c2) e, α̇ = -diag(c1, c2) ė, z = ė - α,
/// Λ_o row j = -Σ_k [(q̈_dk + α̇_k) D_ojk + (q̇_dk + α_k) C_ojk] - g_oj (corrected (4.10)),
/// u = -diag(c3, c4) z - e - Λ_o Θ̂, Θ̂̇ = Γ⁻¹ Λ_oᵀ z (if `gamma` is given; BS otherwise),
/// V2 = ½|e|² + ½ zᵀ D z + ½ Θ̃ᵀ Γ Θ̃ with D = D_o Θ_ref, Θ̃ = Θ_ref - Θ̂ (Γ term only if adaptive).
#[inline]
pub fn backstepping<R: RegressorOps>(gains: &BacksteppingGains, x: &LawInput<R>, gamma: Option<&Theta>) -> LawOutput {
    let (theta_hat, theta_ref) = (x.theta_hat, x.theta_ref);
    let c = gains.c;
    let alpha = Vec2::new(-c[0] * x.e[0], -c[1] * x.e[1]);
    let alpha_dot = Vec2::new(-c[0] * x.edot[0], -c[1] * x.edot[1]);
    let z = x.edot - alpha;
    let acc = x.qd_ddot + alpha_dot;
    let vel = x.qd_dot + alpha;
    let r = x.reg;
    let mut v = 0.5 * x.e.norm_squared() + 0.5 * r.quad_d(theta_ref, &z);
    let mut theta_hat_dot = Theta::zeros();
    let lam_theta = match gamma {
        Some(gamma) => {
            // One pass over the parameters: Λ Θ̂, Θ̂̇ = Γ⁻¹ Λᵀ z and ½ Θ̃ᵀ Γ Θ̃.
            let lam = r.lambda(&acc, &vel);
            let (mut l0, mut l1, mut vg) = (0.0, 0.0, 0.0);
            for n in 0..10 {
                l0 += lam[0][n] * theta_hat[n];
                l1 += lam[1][n] * theta_hat[n];
                theta_hat_dot[n] = (lam[0][n] * z[0] + lam[1][n] * z[1]) / gamma[n];
                let err = theta_ref[n] - theta_hat[n];
                vg += err * gamma[n] * err;
            }
            v += 0.5 * vg;
            Vec2::new(l0, l1)
        }
        None => r.lambda_theta(&acc, &vel, theta_hat),
    };
    let u = Vec2::new(-c[2] * z[0] - x.e[0], -c[3] * z[1] - x.e[1]) - lam_theta;
    let w = c[0] * x.e[0] * x.e[0] + c[1] * x.e[1] * x.e[1] + c[2] * z[0] * z[0] + c[3] * z[1] * z[1];
    LawOutput { u, v, theta_hat_dot, w }
}

/// Adaptive PD for tracking (4.18)-(4.19): Λ_pdo = -[q̈_d D_o + q̇_d C_o + g_o] (10 parameters),
/// u = -K_v ė - K_p e - Λ_pdo Θ̂, Θ̂̇ = Γ_pd⁻¹ Λ_pdoᵀ ė (if `gamma` is given; PD otherwise),
/// V = ½ eᵀK_p e + ½ ėᵀ D ė + ½ Θ̃ᵀ Γ_pd Θ̃ (4.14), V̇ = -ėᵀ K_v ė (4.20).
#[inline]
pub fn pd_tracking<R: RegressorOps>(gains: &PdGains, x: &LawInput<R>, gamma: Option<&Theta>) -> LawOutput {
    let r = x.reg;
    let (a, w) = (x.qd_ddot, x.qd_dot);
    match gamma {
        Some(_) => {
            let lam = r.lambda(&a, &w);
            pd_common(gains, x, gamma, None, Some(&lam), x.edot, 0)
        }
        None => pd_common(gains, x, None, Some(r.lambda_theta(&a, &w, x.theta_hat)), None, x.edot, 0),
    }
}

/// Adaptive PD for set points (3.17)-(3.18) with Θ_pd = (θ3..θ10) in slots 3..10 of the 10-vector:
/// Λ_pdo = [½q̇2(C_o21 - C_o12) - g_o1; ½q̇1(C_o12 - C_o21) - g_o2] restricted to θ3..θ10
/// (corrected: the printed one has ½ in front of g_o too), u = -K_v q̇ - K_p e - Λ_pdo Θ̂_pd,
/// Θ̂̇_pd = Γ_pd⁻¹ Λ_pdoᵀ q̇, V = ½ eᵀK_p e + ½ q̇ᵀ D q̇ + ½ Θ̃_pdᵀ Γ_pd Θ̃_pd (3.13), V̇ = -q̇ᵀK_v q̇.
/// The columns θ3..θ6 of Λ_pdo are skew in q̇, so Λ_pdoᵀ q̇ vanishes there: θ̂3..θ̂6 never adapt.
/// Slots θ1, θ2 of the result are zero (Λ_pdo has no θ1, θ2 column).
#[inline]
pub fn pd_set_point<R: RegressorOps>(gains: &PdGains, x: &LawInput<R>, gamma: Option<&Theta>) -> LawOutput {
    let lam = x.reg.lambda_set_point(&x.qdot);
    pd_common(gains, x, gamma, None, Some(&lam), x.qdot, THETA_PD_FIRST)
}

#[inline]
#[allow(clippy::too_many_arguments)]
fn pd_common<R: RegressorOps>(
    gains: &PdGains,
    x: &LawInput<R>,
    gamma: Option<&Theta>,
    lam_theta: Option<Vec2>,
    lam: Option<&[Theta; 2]>,
    s: Vec2,
    first: usize,
) -> LawOutput {
    // `lam_theta` given (non-adaptive, Λ Θ evaluated directly) or computed here from `lam`.
    let (theta_hat, theta_ref) = (x.theta_hat, x.theta_ref);
    let (kp, kv) = (gains.kp, gains.kv);
    let mut v = 0.5 * (kp[0] * x.e[0] * x.e[0] + kp[1] * x.e[1] * x.e[1]) + 0.5 * x.reg.quad_d(theta_ref, &s);
    let mut theta_hat_dot = Theta::zeros();
    let (mut l0, mut l1) = (0.0, 0.0);
    if let Some(lam) = lam {
        // One pass: Λ Θ̂ and, if adaptive, Θ̂̇ = Γ⁻¹ Λᵀ s and ½ Θ̃ᵀ Γ Θ̃ over the adapted slots.
        let mut vg = 0.0;
        for n in 0..10 {
            l0 += lam[0][n] * theta_hat[n];
            l1 += lam[1][n] * theta_hat[n];
            if let (Some(gamma), true) = (gamma, n >= first) {
                theta_hat_dot[n] = (lam[0][n] * s[0] + lam[1][n] * s[1]) / gamma[n];
                let err = theta_ref[n] - theta_hat[n];
                vg += gamma[n] * err * err;
            }
        }
        v += 0.5 * vg;
    }
    let lam_theta = lam_theta.unwrap_or(Vec2::new(l0, l1));
    let u = Vec2::new(-kv[0] * x.edot[0] - kp[0] * x.e[0], -kv[1] * x.edot[1] - kp[1] * x.e[1]) - lam_theta;
    let w = kv[0] * s[0] * s[0] + kv[1] * s[1] * s[1];
    LawOutput { u, v, theta_hat_dot, w }
}

//! Drive-train physics between the motors and the links (docs/model.md, "Drive train",
//! (DT.1)-(DT.8)): joint friction and gear play. Both are off by default; off, they add
//! nothing to the rigid model (2.1)-(2.2).
//!
//! * [`Friction`]: per joint Coulomb + viscous friction with an optional Stribeck term, made
//!   event free by the regularisation sgn(ω) ≈ ω / √(ω² + ω_s²). Joints 1, 2 act on the absolute
//!   angles q1, q2 (motor bearings and gearhead at the output shaft), joints 3, 4 on the relative
//!   angles q3, q4 (the passive elbow bearings). It is a generalized force Q'(q̇') on q' and
//!   enters the DAE as D'q̈' + C'q̇' + g' = u' + Q' + Φ_q'ᵀλ and the reduced model as ρᵀQ'.
//! * [`Gear`]: a motor-side inertia J_m,i per actuated joint, coupled to link i through a play
//!   of total width b_i with a smooth contact law of stiffness k and damping d ([`Gear::contact`]).

use serde::{Deserialize, Serialize};

use super::params::ParamError;
use super::{Vec2, Vec4};

/// Per-joint friction torques (all coefficients at the joint, i.e. at the gear output shaft for
/// joints 1, 2). Index i is joint i + 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Friction {
    /// Coulomb torque F_c,i (N·m).
    pub coulomb: [f64; 4],
    /// Viscous coefficient b_i (N·m·s/rad).
    pub viscous: [f64; 4],
    /// Extra static (Stribeck) torque F_s,i (N·m): the breakaway torque is F_c,i + F_s,i.
    pub stribeck: [f64; 4],
    /// Stribeck velocity ω_st (rad/s): the static excess decays as exp(-(ω/ω_st)²).
    pub stribeck_velocity: f64,
    /// Regularisation width ω_s (rad/s) of sgn(ω) ≈ ω / √(ω² + ω_s²).
    pub velocity_scale: f64,
}

impl Default for Friction {
    /// No friction; ω_st = 0.1 rad/s and ω_s = 0.01 rad/s for when coefficients are set.
    fn default() -> Self {
        Friction {
            coulomb: [0.0; 4],
            viscous: [0.0; 4],
            stribeck: [0.0; 4],
            stribeck_velocity: 0.1,
            velocity_scale: 0.01,
        }
    }
}

/// Checks that `value` is finite and positive (or non-negative with `allow_zero`).
fn check(name: String, value: f64, allow_zero: bool) -> Result<(), ParamError> {
    if !value.is_finite() {
        return Err(ParamError::NotFinite { name, value });
    }
    if value < 0.0 || (!allow_zero && value == 0.0) {
        return Err(ParamError::NotPositive { name, value, allow_zero });
    }
    Ok(())
}

impl Friction {
    /// Whether any coefficient is nonzero (an inactive friction is skipped by the plants, which
    /// then evaluate exactly the rigid model).
    pub fn is_active(&self) -> bool {
        self.coulomb.iter().chain(&self.viscous).chain(&self.stribeck).any(|&c| c != 0.0)
    }

    /// Checks every coefficient; the error names the FMU parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..4 {
            check(format!("friction_coulomb{}", i + 1), self.coulomb[i], true)?;
            check(format!("friction_viscous{}", i + 1), self.viscous[i], true)?;
            check(format!("friction_stribeck{}", i + 1), self.stribeck[i], true)?;
        }
        check("friction_stribeck_velocity".into(), self.stribeck_velocity, false)?;
        check("friction_velocity_scale".into(), self.velocity_scale, false)
    }

    /// The friction torque of joint `i` at rate `w` as a generalized force (it opposes the
    /// motion) and its derivative with respect to `w`, (DT.1):
    /// Q_i = -[(F_c,i + F_s,i exp(-(ω/ω_st)²)) ω/√(ω² + ω_s²) + b_i ω].
    #[inline]
    pub fn joint(&self, i: usize, w: f64) -> (f64, f64) {
        let ws2 = self.velocity_scale * self.velocity_scale;
        let r2 = w * w + ws2;
        let r = r2.sqrt();
        let sgn = w / r;
        let dsgn = ws2 / (r2 * r);
        let (mut level, mut dlevel) = (self.coulomb[i], 0.0);
        if self.stribeck[i] != 0.0 {
            let x = w / self.stribeck_velocity;
            let e = self.stribeck[i] * (-x * x).exp();
            level += e;
            dlevel = -2.0 * x / self.stribeck_velocity * e;
        }
        let q = -(level * sgn + self.viscous[i] * w);
        let dq = -(dlevel * sgn + level * dsgn + self.viscous[i]);
        (q, dq)
    }

    /// Q'(q̇') (DT.1) of all four joints and the diagonal of ∂Q'/∂q̇'.
    #[inline]
    pub fn generalized_force(&self, qpd: &Vec4) -> (Vec4, Vec4) {
        let mut q = Vec4::zeros();
        let mut dq = Vec4::zeros();
        for i in 0..4 {
            (q[i], dq[i]) = self.joint(i, qpd[i]);
        }
        (q, dq)
    }

    /// The power of the friction torques Q'ᵀq̇' (W, ≤ 0).
    pub fn power(&self, qpd: &Vec4) -> f64 {
        self.generalized_force(qpd).0.dot(qpd)
    }
}

/// Width of the smooth onset of contact as a fraction of the total play b (see
/// [`Gear::contact`]).
pub const CONTACT_ONSET_FRACTION: f64 = 0.1;

/// Gear play between the motor-side inertias and links 1, 2. All angles and torques are at the
/// link side (reflected through the gear ratio).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gear {
    /// Total play b_i at link i (rad); the model is on when any b_i > 0.
    pub backlash: [f64; 2],
    /// Tooth contact (mesh) stiffness k (N·m/rad).
    pub stiffness: f64,
    /// Contact damping d (N·m·s/rad).
    pub damping: f64,
    /// Motor-side inertia J_m,i reflected to the link side, G² J_rotor + J_gear (kg·m²).
    pub motor_inertia: [f64; 2],
}

impl Default for Gear {
    /// No play; k = 1000 N·m/rad, d = 2 N·m·s/rad, J_m = 0.05 kg·m² for when play is set.
    fn default() -> Self {
        Gear { backlash: [0.0; 2], stiffness: 1000.0, damping: 2.0, motor_inertia: [0.05; 2] }
    }
}

/// The contact torque of one gear and its partial derivatives.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Contact {
    /// τ_c (N·m): on the link +τ_c, on the motor-side inertia -τ_c.
    pub torque: f64,
    /// ∂τ_c/∂δ (N·m/rad), δ = θ_m - q_i.
    pub d_angle: f64,
    /// ∂τ_c/∂δ̇ (N·m·s/rad).
    pub d_rate: f64,
}

impl Gear {
    /// Whether the drive train has play (and with it the motor-side states).
    pub fn is_active(&self) -> bool {
        self.backlash.iter().any(|&b| b != 0.0)
    }

    /// Checks the values; the error names the FMU parameter. Stiffness and motor inertias must
    /// be positive when the play is on.
    pub fn validate(&self) -> Result<(), ParamError> {
        let on = self.is_active();
        for i in 0..2 {
            check(format!("backlash{}", i + 1), self.backlash[i], true)?;
            check(format!("motor_inertia{}", i + 1), self.motor_inertia[i], !on)?;
        }
        check("gear_stiffness".into(), self.stiffness, !on)?;
        check("gear_damping".into(), self.damping, true)
    }

    /// Penetration p(δ) beyond the play, its slope p'(δ) ∈ [0, 1], the curvature d²|p|/dx²
    /// and the stored energy P(δ) = ∫ p dδ of gear `i` (DT.4): with x = |δ| - b/2, the onset
    /// width ε = 0.1 b and s = x/ε, p = 0 for x ≤ 0; in the onset 0 < x < ε the slope rises as the
    /// smooth step p' = 3s² - 2s³, p = sgn(δ) ε (s³ - s⁴/2); beyond p = sgn(δ)(x - ε/2). p is C²,
    /// so the contact torque is C¹ in δ, also its damping part. Without play (b = 0) p = δ.
    #[inline]
    fn penetration(&self, i: usize, delta: f64) -> (f64, f64, f64, f64) {
        let b = self.backlash[i];
        if b == 0.0 {
            return (delta, 1.0, 0.0, 0.5 * delta * delta);
        }
        let eps = CONTACT_ONSET_FRACTION * b;
        let x = delta.abs() - 0.5 * b;
        let sg = delta.signum();
        if x <= 0.0 {
            (0.0, 0.0, 0.0, 0.0)
        } else if x < eps {
            let s = x / eps;
            let (s2, s3) = (s * s, s * s * s);
            let p = eps * (s3 - 0.5 * s3 * s);
            (sg * p, 3.0 * s2 - 2.0 * s3, 6.0 * (s - s2) / eps, eps * eps * (0.25 * s3 * s - 0.1 * s3 * s2))
        } else {
            let y = x - eps;
            (sg * (x - 0.5 * eps), 1.0, 0.0, 0.15 * eps * eps + 0.5 * y * y + 0.5 * eps * y)
        }
    }

    /// The contact torque of gear `i` at δ = θ_m - q_i, δ̇ = ω_m - q̇_i (DT.5). The spring part
    /// is w = k |p|, the damping part D = d p' sgn(δ) δ̇ (it fades in with the contact slope p'),
    /// N = w + D. A separating tooth must not pull (N ≥ 0), and a hard clamp max(N, 0) would
    /// make the torque only C⁰ where it engages, which costs the adaptive solvers accuracy; so
    /// N⁺ = N for N ≥ w and N⁺ = w exp(N/w - 1) below (C¹ at N = w, positive, → 0 as w → 0).
    /// τ_c = sgn(δ) N⁺. The damping then only ever dissipates: N⁺ - w has the sign of D.
    /// Without play the gear is a two-sided spring-damper, τ_c = k δ + d δ̇.
    #[inline]
    pub fn contact(&self, i: usize, delta: f64, rate: f64) -> Contact {
        let (k, d) = (self.stiffness, self.damping);
        if self.backlash[i] == 0.0 {
            return Contact { torque: k * delta + d * rate, d_angle: k, d_rate: d };
        }
        let (p, dp, ddp, _) = self.penetration(i, delta);
        let w = k * p.abs();
        if w == 0.0 {
            return Contact::default();
        }
        let s = delta.signum();
        let normal = w + d * dp * s * rate;
        // ∂w/∂δ = s k p', ∂N/∂δ = s k p' + d δ̇ d²|p|/dx², ∂N/∂δ̇ = s d p'.
        let (w_d, n_d, n_r) = (s * k * dp, s * k * dp + d * rate * ddp, s * d * dp);
        let (torque, dn_d, dn_r) = if normal >= w {
            (normal, n_d, n_r)
        } else {
            let z = normal / w;
            let e = (z - 1.0).exp();
            (w * e, e * n_d + e * (1.0 - z) * w_d, e * n_r)
        };
        Contact { torque: s * torque, d_angle: s * dn_d, d_rate: s * dn_r }
    }

    /// Both contact torques for the motor-side angles and rates and the link rates (q1, q2), (q̇1, q̇2).
    #[inline]
    pub fn contacts(&self, theta_m: &Vec2, omega_m: &Vec2, q: &Vec2, qd: &Vec2) -> [Contact; 2] {
        [0, 1].map(|i| self.contact(i, theta_m[i] - q[i], omega_m[i] - qd[i]))
    }

    /// Energy of the drive train: ½ Σ J_m,i ω_m,i² + k Σ P(δ_i) (J).
    pub fn energy(&self, theta_m: &Vec2, omega_m: &Vec2, q: &Vec2) -> f64 {
        (0..2)
            .map(|i| {
                let (_, _, _, pot) = self.penetration(i, theta_m[i] - q[i]);
                0.5 * self.motor_inertia[i] * omega_m[i] * omega_m[i] + self.stiffness * pot
            })
            .sum()
    }
}

/// The drive train of the plant: friction and gear play, each off by default.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct DriveTrain {
    pub friction: Friction,
    pub gear: Gear,
}

impl DriveTrain {
    pub fn validate(&self) -> Result<(), ParamError> {
        self.friction.validate()?;
        self.gear.validate()
    }

    /// The friction if it is active.
    pub fn active_friction(&self) -> Option<Friction> {
        self.friction.is_active().then_some(self.friction)
    }

    /// The gear if it has play.
    pub fn active_gear(&self) -> Option<Gear> {
        self.gear.is_active().then_some(self.gear)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_derivative_matches_differences_and_opposes_motion() {
        let (coulomb, viscous, stribeck) = ([0.3, 0.2, 0.01, 0.02], [0.05, 0.0, 0.001, 0.0], [0.1, 0.0, 0.0, 0.05]);
        let f = Friction { coulomb, viscous, stribeck, ..Friction::default() };
        for i in 0..4 {
            for &w in &[-1.0, -0.05, -0.003, 0.0, 0.002, 0.03, 0.2, 3.0] {
                let (q, dq) = f.joint(i, w);
                assert!(q * w <= 0.0, "joint {i} at {w}: Q = {q} does not oppose the motion");
                let h = 1e-7;
                let fd = (f.joint(i, w + h).0 - f.joint(i, w - h).0) / (2.0 * h);
                assert!((fd - dq).abs() <= 1e-6 * (1.0 + dq.abs()), "joint {i} at {w}: {dq} vs {fd}");
            }
            // Far from rest the regularised Coulomb law is the Coulomb law.
            let (q, _) = f.joint(i, 10.0);
            let exact = -(f.coulomb[i] + f.viscous[i] * 10.0);
            assert!((q - exact).abs() < 1e-5 * (1.0 + exact.abs()), "{q} vs {exact}");
        }
    }

    #[test]
    fn contact_is_zero_in_the_play_continuous_and_never_pulls() {
        let g = Gear { backlash: [0.02, 0.0], stiffness: 1000.0, damping: 5.0, motor_inertia: [0.05; 2] };
        // Inside the play: nothing, whatever the rate.
        for &d in &[-0.01, -0.005, 0.0, 0.0099] {
            assert_eq!(g.contact(0, d, 3.0), Contact::default());
        }
        // Continuity of p and p' at both ends of the onset band, and the energy's derivative is p.
        for &d in &[0.01, 0.012, 0.0125, 0.02, -0.011, -0.013] {
            let h = 1e-9;
            let (p0, dp0, ddp0, _) = g.penetration(0, d - h);
            let (p1, dp1, ddp1, _) = g.penetration(0, d + h);
            // p'' is at most 1.5/ε = 750 here, so p' changes by up to 1.5e-6 across 2h, and p'' by
            // up to 2h·6/ε² = 3e-3; a jump would be O(1) and O(1/ε).
            assert!((p1 - p0).abs() < 1e-8 && (dp1 - dp0).abs() < 1e-5 && (ddp1 - ddp0).abs() < 1e-2, "at {d}");
            let (p, dp, ddp, _) = g.penetration(0, d);
            let fd = (g.penetration(0, d + 1e-7).3 - g.penetration(0, d - 1e-7).3) / 2e-7;
            assert!((fd - p).abs() < 1e-8, "P' = {fd} vs p = {p} at {d}");
            let fd = (g.penetration(0, d + 1e-7).0 - g.penetration(0, d - 1e-7).0) / 2e-7;
            assert!((fd - dp).abs() < 1e-6, "p' = {fd} vs {dp} at {d}");
            let fd = (g.penetration(0, d + 1e-9).1 - g.penetration(0, d - 1e-9).1) / 2e-9 * d.signum();
            assert!((fd - ddp).abs() < 1e-3 * (1.0 + ddp.abs()), "p'' = {fd} vs {ddp} at {d}");
        }
        // Pushing when the motor leads, never pulling at separation.
        for &(d, r) in &[(0.015, 0.0), (0.015, -100.0), (-0.015, 100.0), (0.0105, -1.0), (0.02, 1.0)] {
            let c = g.contact(0, d, r);
            assert!(c.torque * d >= 0.0, "δ = {d}, δ̇ = {r}: τ = {}", c.torque);
            let h = 1e-8;
            let fa = (g.contact(0, d + h, r).torque - g.contact(0, d - h, r).torque) / (2.0 * h);
            let fr = (g.contact(0, d, r + h).torque - g.contact(0, d, r - h).torque) / (2.0 * h);
            if c.torque != 0.0 {
                assert!((fa - c.d_angle).abs() < 1e-4 * (1.0 + fa.abs()), "{fa} vs {}", c.d_angle);
                assert!((fr - c.d_rate).abs() < 1e-4 * (1.0 + fr.abs()), "{fr} vs {}", c.d_rate);
            }
        }
        // Without play: a linear spring-damper.
        assert_eq!(g.contact(1, 0.001, -0.5).torque, 1000.0 * 0.001 + 5.0 * -0.5);
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut d = DriveTrain::default();
        assert!(d.validate().is_ok() && d.active_friction().is_none() && d.active_gear().is_none());
        d.friction.coulomb[2] = -0.1;
        assert!(d.validate().unwrap_err().to_string().contains("friction_coulomb3"));
        d.friction.coulomb[2] = 0.1;
        d.friction.velocity_scale = 0.0;
        assert!(d.validate().unwrap_err().to_string().contains("friction_velocity_scale"));
        d.friction.velocity_scale = 0.01;
        d.gear.backlash[1] = 0.02;
        d.gear.motor_inertia[0] = 0.0;
        assert!(d.validate().unwrap_err().to_string().contains("motor_inertia1"));
        d.gear.motor_inertia[0] = 0.05;
        d.gear.stiffness = f64::NAN;
        assert!(d.validate().unwrap_err().to_string().contains("gear_stiffness"));
    }
}

//! The reduced equations (2.8)-(2.17): ẋ = f(x) with q' = σ(q) (2.10), ρ, ρ̇ (2.14), (2.16) and
//! q̈ = D⁻¹ (u - C q̇ - g) (2.11)-(2.13), the drive train (DT.2), (DT.5)-(DT.6), and the plant's
//! outputs at a state.

use crate::physics::dynamics::mechanical_energy;
use crate::physics::fast::{LinkTrig, ReducedModel};
use crate::physics::kinematics::Geometry;
use crate::physics::{DriveTrain, Friction, Gear, KinematicsError, RobotParams, Theta, Vec2, Vec4};

use super::super::{DriveOutputs, PlantOutput};

/// Below this |sin(q1+q3-q2-q4)| the right-hand side refuses to evaluate (ρ blows up); the root
/// function stops the integration well before, at `PlantConfig::singularity_threshold`.
pub const RHS_MIN_MEASURE: f64 = 1e-9;

/// The reduced equations with the torque of the current step.
#[derive(Clone, Debug, PartialEq)]
pub struct OdeEquations {
    pub theta: Theta,
    pub geom: Geometry,
    pub u: Vec2,
    pub threshold: f64,
    /// Relative and absolute tolerance of the error weights.
    pub rtol: f64,
    pub atol: f64,
    /// Error-weight factors s_1, s_2 (see `error_weights`), set from the state at the start of
    /// each step; 1 until then.
    pub weight_scale: [f64; 2],
    /// The last kinematic failure inside a callback (cleared at each step).
    pub last_error: Option<KinematicsError>,
    /// Joint friction (DT.1), if active.
    pub friction: Option<Friction>,
    /// Gear play with motor-side states (DT.3)-(DT.6), if active.
    pub gear: Option<Gear>,
}

/// Number of unknowns of the reduced ODE: 4, and 4 motor-side states with gear play.
pub const fn ode_len(gear: bool) -> usize {
    if gear {
        8
    } else {
        4
    }
}

impl OdeEquations {
    /// The equations of `params` with zero torque and unit error-weight factors.
    pub fn new(params: &RobotParams, threshold: f64, rtol: f64, atol: f64) -> Self {
        OdeEquations {
            theta: params.theta(),
            geom: params.geometry(),
            u: Vec2::zeros(),
            threshold,
            rtol,
            atol,
            weight_scale: [1.0, 1.0],
            last_error: None,
            friction: None,
            gear: None,
        }
    }

    /// The same equations with the active parts of the drive train.
    pub fn with_drive(mut self, drive: &DriveTrain) -> Self {
        self.friction = drive.active_friction();
        self.gear = drive.active_gear();
        self
    }

    /// Number of unknowns.
    pub fn len(&self) -> usize {
        ode_len(self.gear.is_some())
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    /// ẋ = f(x) of the links: (q̇, q̈) at x = (q, q̇) under the held torque u; fails where σ does
    /// not exist or ρ is undefined. With gear play the links are driven by the contact torques
    /// instead ([`OdeEquations::derivative_into`]).
    pub fn derivative(&self, x: &[f64]) -> Result<[f64; 4], KinematicsError> {
        self.link_derivative(x, &self.u)
    }

    /// The contact torques (τ_c1, τ_c2) of the gears (DT.5) at x; zero without gear play.
    pub fn contact_torques(&self, x: &[f64]) -> Vec2 {
        match &self.gear {
            Some(g) => {
                let c = g.contacts(
                    &Vec2::new(x[4], x[5]),
                    &Vec2::new(x[6], x[7]),
                    &Vec2::new(x[0], x[1]),
                    &Vec2::new(x[2], x[3]),
                );
                Vec2::new(c[0].torque, c[1].torque)
            }
            None => Vec2::zeros(),
        }
    }

    /// The whole ẋ = f(x) into `out` (length [`OdeEquations::len`]): the links' (q̇, q̈) and,
    /// with gear play, θ̇m = ωm, J_m ω̇m = u - τ_c (DT.6), the links driven by τ_c.
    pub fn derivative_into(&self, x: &[f64], out: &mut [f64]) -> Result<(), KinematicsError> {
        match &self.gear {
            None => out.copy_from_slice(&self.derivative(x)?),
            Some(g) => {
                let tc = self.contact_torques(x);
                out[..4].copy_from_slice(&self.link_derivative(x, &tc)?);
                out[4] = x[6];
                out[5] = x[7];
                out[6] = (self.u[0] - tc[0]) / g.motor_inertia[0];
                out[7] = (self.u[1] - tc[1]) / g.motor_inertia[1];
            }
        }
        Ok(())
    }

    /// [`OdeEquations::derivative_into`] as an array (unused tail entries zero).
    pub fn full_derivative(&self, x: &[f64]) -> Result<[f64; 8], KinematicsError> {
        let mut d = [0.0; 8];
        self.derivative_into(x, &mut d[..self.len()])?;
        Ok(d)
    }

    /// The reduced model of these equations, borrowed for one evaluation.
    #[inline]
    pub(super) fn model(&self) -> ReducedModel<'_> {
        ReducedModel { theta: &self.theta, geom: &self.geom, friction: self.friction.as_ref() }
    }

    fn link_derivative(&self, x: &[f64], u: &Vec2) -> Result<[f64; 4], KinematicsError> {
        let (qd, tr) = self.regular_trig(x)?;
        let (qdd, _) = self.model().acceleration(&tr, &qd, u);
        Ok([qd[0], qd[1], qdd[0], qdd[1]])
    }

    /// q̇ and the link trigonometry of σ(q) at x, refused below [`RHS_MIN_MEASURE`].
    #[inline(always)]
    pub(super) fn regular_trig(&self, x: &[f64]) -> Result<(Vec2, LinkTrig), KinematicsError> {
        let q = Vec2::new(x[0], x[1]);
        let tr = LinkTrig::sigma(&self.geom, &q)?;
        let s = tr.singularity();
        if s.abs() < RHS_MIN_MEASURE || s.is_nan() {
            return Err(self.near_singular(&q, s));
        }
        Ok((Vec2::new(x[2], x[3]), tr))
    }

    fn near_singular(&self, q: &Vec2, measure: f64) -> KinematicsError {
        let qp = self.geom.sigma(q).unwrap_or(Vec4::new(q[0], q[1], f64::NAN, f64::NAN));
        KinematicsError::NearSingular { q: [qp[0], qp[1], qp[2], qp[3]], measure, threshold: RHS_MIN_MEASURE }
    }

    /// The plant outputs at time `t` and state x = `y` (q1, q2, q̇1, q̇2, and with gear play
    /// θm1, θm2, ωm1, ωm2), with ẋ = `xdot` for
    /// the accelerations: q', q̇' (2.9), end effector, residuals, energy, singularity measure, and
    /// q̈' = ρ q̈ + ρ̇ q̇ (2.14), (2.16).
    pub fn output_at(&self, t: f64, y: &[f64], xdot: &[f64]) -> PlantOutput {
        let geom = &self.geom;
        let (q, qd) = match self.dependent(y) {
            Ok(d) => d,
            Err(_) => {
                let q = geom.sigma(&Vec2::new(y[0], y[1])).unwrap_or(Vec4::new(y[0], y[1], f64::NAN, f64::NAN));
                (q, Vec4::new(y[2], y[3], f64::NAN, f64::NAN))
            }
        };
        // q̈' = ρ q̈ + ρ̇ q̇ (2.14), (2.16), with q̈ of `xdot`.
        let (rho, rho_dot) = geom.rho_and_rho_dot(&q, &qd);
        let motor = DriveOutputs::of(self.gear.as_ref(), y.get(4..8), &q, &qd);
        PlantOutput {
            t,
            q,
            qd,
            ee: geom.end_effector(&q),
            phi_norm: geom.phi(&q).norm(),
            phi_dot_norm: (geom.phi_q(&q) * qd).norm(),
            energy: motor.add_energy(mechanical_energy(&self.theta, &q, &qd)),
            singularity: geom.singularity(&q),
            lambda: Vec2::zeros(),
            mu: Vec2::zeros(),
            qdd: rho * Vec2::new(xdot[2], xdot[3]) + rho_dot * Vec2::new(qd[0], qd[1]),
            der_q: qd,
            motor_q: motor.angle,
            motor_qd: motor.rate,
        }
    }

    /// q' = σ(q), q̇' = ρ q̇ at x.
    pub fn dependent(&self, x: &[f64]) -> Result<(Vec4, Vec4), KinematicsError> {
        let q = Vec2::new(x[0], x[1]);
        let qd = Vec2::new(x[2], x[3]);
        let qp = self.geom.sigma(&q)?;
        self.geom.check_regular(&qp, RHS_MIN_MEASURE)?;
        Ok((qp, self.geom.rho(&qp) * qd))
    }
}

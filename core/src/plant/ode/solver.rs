//! The reduced-ODE plant on ARKODE: the ρ-scaled error weights, the root function on the
//! singularity measure, the restart at every communication point under the held torque,
//! snapshots, and the mapping of ARKODE's failures to [`PlantError`].

use crate::physics::fast::{self, LinkTrig};
use crate::physics::{KinematicsError, Vec2, Vec4};
use crate::sundials::{Erk, ErkTable, Integrator, OdeSystem, SolverError, ARK_ROOT_RETURN};

use super::super::dae::ANGLE_SCALE;
use super::super::{
    validate_config, validate_initial, Formulation, Plant, PlantConfig, PlantError, PlantOutput, PlantSnapshot,
    SolverStats, MAX_UNKNOWNS,
};
use super::{OdeEquations, RHS_MIN_MEASURE};

/// Cap of the ρ-based error-weight factor (|ρ| grows without bound at the singularity).
const MAX_WEIGHT_SCALE: f64 = 1e3;

impl OdeEquations {
    /// Sets the error-weight factors from the state x (see `error_weights`).
    pub fn update_weight_scale(&mut self, x: &[f64]) {
        let mut s = [1.0, 1.0];
        if let Ok(tr) = LinkTrig::sigma(&self.geom, &Vec2::new(x[0], x[1])) {
            if tr.singularity().abs() > RHS_MIN_MEASURE {
                let (rl, _) = fast::rho_lower(&fast::constraints(&self.geom, &tr).1);
                for (i, si) in s.iter_mut().enumerate() {
                    *si = (1.0 + rl[(0, i)] * rl[(0, i)] + rl[(1, i)] * rl[(1, i)]).sqrt().min(MAX_WEIGHT_SCALE);
                }
            }
        }
        self.weight_scale = s;
    }
}

impl OdeSystem for OdeEquations {
    fn rhs(&mut self, _t: f64, y: &[f64], ydot: &mut [f64]) -> i32 {
        match self.derivative_into(y, ydot) {
            Ok(()) if ydot.iter().all(|v| v.is_finite()) => 0,
            Ok(()) => 1,
            Err(e) => {
                self.last_error = Some(e);
                1
            }
        }
    }
    fn num_roots(&self) -> usize {
        1
    }
    fn has_error_weights(&self) -> bool {
        true
    }
    /// w_i = s_i / (rtol |x_i| + atol) (for the angles rtol (|q_i| + 1 rad) + atol, as in the DAE,
    /// see [`ANGLE_SCALE`]) with s_i = |column i of ρ| = (1 + ρ3i² + ρ4i²)^½ taken at
    /// the start of the step ([`OdeEquations::update_weight_scale`]): an error in q_i (or q̇_i)
    /// moves all of q' (q̇') by ρ times as much, and the DAE plants control the errors of all
    /// four joints. Without this factor the reduced ODE is up to ten times less accurate than
    /// the DAE at the same tolerance. The motor-side states (gear play) have the plain weights
    /// of an angle and a rate, as in the DAE.
    fn error_weights(&mut self, y: &[f64], ewt: &mut [f64]) -> i32 {
        for i in 0..4 {
            let scale = if i < 2 { y[i].abs() + ANGLE_SCALE } else { y[i].abs() };
            ewt[i] = self.weight_scale[i % 2] / (self.rtol * scale + self.atol);
        }
        for i in 4..y.len() {
            let scale = if i < 6 { y[i].abs() + ANGLE_SCALE } else { y[i].abs() };
            ewt[i] = 1.0 / (self.rtol * scale + self.atol);
        }
        0
    }

    fn roots(&mut self, _t: f64, y: &[f64], g: &mut [f64]) -> i32 {
        match LinkTrig::sigma(&self.geom, &Vec2::new(y[0], y[1])) {
            Ok(tr) => {
                g[0] = tr.singularity().abs() - self.threshold;
                0
            }
            Err(e) => {
                self.last_error = Some(e);
                1
            }
        }
    }
}

/// The five-bar as the reduced ODE plant on ARKODE's explicit Runge-Kutta stepper.
pub struct OdePlant {
    cfg: PlantConfig,
    erk: Erk<OdeEquations>,
    t: f64,
    /// ẋ at t for the last torque (the snapshot's ẏ; unused tail entries zero).
    xdot: [f64; 8],
    /// Set when the integration stopped at the singularity threshold.
    singular: Option<PlantError>,
    stats: SolverStats,
    last: SolverStats,
}

impl OdePlant {
    pub fn new(cfg: PlantConfig, q0: Vec2, qdot0: Vec2) -> Result<Self, PlantError> {
        validate_config(&cfg)?;
        if cfg.formulation != Formulation::ReducedOde {
            return Err(PlantError::BadInput { what: "OdePlant needs formulation ReducedOde (3)".into() });
        }
        let eq = OdeEquations::new(&cfg.params, cfg.singularity_threshold, cfg.rtol, cfg.atol).with_drive(&cfg.drive);
        let n = eq.len();
        let x0 = initial_ode_state(q0, qdot0);
        let erk = Erk::new(eq, 0.0, &x0[..n], cfg.rtol, cfg.atol, ErkTable::DormandPrince745)?;
        let mut plant = OdePlant {
            cfg,
            erk,
            t: 0.0,
            xdot: [0.0; 8],
            singular: None,
            stats: SolverStats::default(),
            last: SolverStats::default(),
        };
        plant.erk.set_root_direction(&[-1])?;
        plant.erk.set_max_num_steps(20_000)?;
        plant.reset(0.0, q0, qdot0)?;
        Ok(plant)
    }

    pub fn equations(&self) -> &OdeEquations {
        self.erk.system()
    }

    /// x = (q1, q2, q̇1, q̇2) (and θm1, θm2, ωm1, ωm2 with gear play; unused entries zero).
    pub fn state(&self) -> [f64; 8] {
        let mut x = [0.0; 8];
        let y = self.erk.y();
        x[..y.len()].copy_from_slice(y);
        x
    }

    pub fn last_step_stats(&self) -> SolverStats {
        self.last
    }

    pub fn last_solver_message(&self) -> String {
        self.erk.context().last_error_message()
    }

    fn singular_error(&self) -> PlantError {
        let eq = self.erk.system();
        let y = self.erk.y();
        let q = eq.geom.sigma(&Vec2::new(y[0], y[1])).unwrap_or(Vec4::new(y[0], y[1], f64::NAN, f64::NAN));
        PlantError::Singular {
            t: self.t,
            q: [q[0], q[1], q[2], q[3]],
            measure: eq.geom.singularity(&q),
            threshold: eq.threshold,
        }
    }
}

/// The ODE state of a start at (q, q̇) with the motor sides at the links: θm = q, ωm = q̇ (the
/// tail is used only with gear play).
fn initial_ode_state(q: Vec2, qdot: Vec2) -> [f64; 8] {
    [q[0], q[1], qdot[0], qdot[1], q[0], q[1], qdot[0], qdot[1]]
}

/// ARKODE flags by which a failing right-hand side (σ or the singularity check) stops the solve.
fn is_rhs_failure(flag_name: &str) -> bool {
    matches!(
        flag_name,
        "ARK_RHSFUNC_FAIL"
            | "ARK_FIRST_RHSFUNC_ERR"
            | "ARK_REPTD_RHSFUNC_ERR"
            | "ARK_UNREC_RHSFUNC_ERR"
            | "ARK_RTFUNC_FAIL"
    )
}

impl Plant for OdePlant {
    fn config(&self) -> &PlantConfig {
        &self.cfg
    }

    fn output(&self) -> PlantOutput {
        self.erk.system().output_at(self.t, self.erk.y(), &self.xdot)
    }

    fn step(&mut self, u: Vec2, h: f64) -> Result<(), PlantError> {
        if !(u[0].is_finite() && u[1].is_finite()) {
            return Err(PlantError::BadInput { what: format!("torque u = ({}, {}) is not finite", u[0], u[1]) });
        }
        if !(h > 0.0 && h.is_finite()) {
            return Err(PlantError::BadInput { what: format!("step h = {h} must be positive and finite") });
        }
        if let Some(e) = &self.singular {
            return Err(e.clone());
        }
        let t1 = self.t + h;
        if t1 <= self.t {
            return Err(PlantError::BadInput { what: format!("step h = {h} vanishes against t = {}", self.t) });
        }
        let x0 = self.state();
        let n = self.erk.y().len();
        let xdot = {
            let eq = self.erk.system_mut();
            eq.u = u;
            eq.last_error = None;
            eq.update_weight_scale(&x0);
            eq.full_derivative(&x0[..n])?
        };
        self.xdot = xdot;
        let result = self.erk.restart_to(self.t, t1, h);
        let c = self.erk.counters();
        self.last = SolverStats::from(c);
        self.stats.accumulate(&self.last);
        match result {
            Ok((tret, flag)) if flag == ARK_ROOT_RETURN => {
                // Stopped at |sin(q1+q3-q2-q4)| = threshold: keep that state, refuse to go on.
                self.t = tret;
                let y = self.erk.y().to_vec();
                self.xdot = self.erk.system().full_derivative(&y).unwrap_or([f64::NAN; 8]);
                let e = self.singular_error();
                self.singular = Some(e.clone());
                Err(e)
            }
            Ok(_) => {
                self.t = t1;
                Ok(())
            }
            Err(e) => {
                let kin = self.erk.system_mut().last_error.take();
                let (y, _) = self.erk.parts_mut();
                y.copy_from_slice(&x0[..n]);
                match (e, kin) {
                    (SolverError { flag_name, t, .. }, Some(k)) if is_rhs_failure(flag_name) => match k {
                        KinematicsError::NearSingular { q, measure, .. } => {
                            Err(PlantError::Singular { t, q, measure, threshold: self.cfg.singularity_threshold })
                        }
                        k => Err(PlantError::Kinematics(k)),
                    },
                    (e, _) => Err(e.into()),
                }
            }
        }
    }

    fn reset(&mut self, t: f64, q: Vec2, qdot: Vec2) -> Result<(), PlantError> {
        if !t.is_finite() {
            return Err(PlantError::BadInput { what: format!("time t = {t} is not finite") });
        }
        validate_initial(q, qdot)?;
        let eq = self.erk.system();
        let qp = eq.geom.sigma(&q)?;
        let s = eq.geom.singularity(&qp);
        if s.abs() <= eq.threshold {
            return Err(PlantError::Singular {
                t,
                q: [qp[0], qp[1], qp[2], qp[3]],
                measure: s,
                threshold: eq.threshold,
            });
        }
        let x = initial_ode_state(q, qdot);
        let (y, eq) = self.erk.parts_mut();
        let n = y.len();
        y.copy_from_slice(&x[..n]);
        eq.u = Vec2::zeros();
        eq.last_error = None;
        self.xdot = eq.full_derivative(&x[..n])?;
        self.t = t;
        self.singular = None;
        Ok(())
    }

    fn snapshot(&self) -> PlantSnapshot {
        let n = self.erk.y().len();
        let mut s = PlantSnapshot {
            formulation: Formulation::ReducedOde,
            t: self.t,
            len: n,
            y: [0.0; MAX_UNKNOWNS],
            yp: [0.0; MAX_UNKNOWNS],
        };
        s.y[..n].copy_from_slice(self.erk.y());
        s.yp[..n].copy_from_slice(&self.xdot[..n]);
        s
    }

    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), PlantError> {
        let n = self.erk.y().len();
        if s.formulation != Formulation::ReducedOde || s.len != n {
            return Err(PlantError::BadInput {
                what: format!(
                    "snapshot of formulation {:?} with {} unknowns does not fit the reduced ODE plant",
                    s.formulation, s.len
                ),
            });
        }
        if !(s.t.is_finite() && s.y[..n].iter().chain(&s.yp[..n]).all(|x| x.is_finite())) {
            return Err(PlantError::BadInput { what: "snapshot contains non-finite values".into() });
        }
        let eq = self.erk.system();
        let qp = eq.geom.sigma(&Vec2::new(s.y[0], s.y[1]))?;
        let measure = eq.geom.singularity(&qp);
        let threshold = eq.threshold;
        let (y, _) = self.erk.parts_mut();
        y.copy_from_slice(&s.y[..n]);
        self.xdot = [0.0; 8];
        self.xdot[..n].copy_from_slice(&s.yp[..n]);
        self.t = s.t;
        self.singular = if measure.abs() <= threshold {
            Some(PlantError::Singular { t: s.t, q: [qp[0], qp[1], qp[2], qp[3]], measure, threshold })
        } else {
            None
        };
        Ok(())
    }

    fn stats(&self) -> SolverStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::RobotParams;

    fn eq() -> OdeEquations {
        OdeEquations::new(&RobotParams::thesis(), 0.01, 1e-8, 1e-10)
    }

    #[test]
    fn rhs_failures_are_recoverable_codes_not_panics() {
        let mut e = eq();
        let mut ydot = [0.0; 4];
        // The loop cannot close: the elbows are 1.344 m apart (> a3 + a4).
        assert_eq!(e.rhs(0.0, &[std::f64::consts::PI, 0.0, 0.0, 0.0], &mut ydot), 1);
        assert!(matches!(e.last_error, Some(KinematicsError::NotAssemblable { .. })));
        // Non-finite state.
        assert_eq!(e.rhs(0.0, &[f64::NAN, 1.0, 0.0, 0.0], &mut ydot), 1);
        assert!(matches!(e.last_error, Some(KinematicsError::NotFinite { .. })));
        // The root function reports the failure as an error code too.
        let mut g = [0.0];
        assert_ne!(e.roots(0.0, &[std::f64::consts::PI, 0.0, 0.0, 0.0], &mut g), 0);
        // A regular state evaluates.
        let q = crate::physics::CONFIG1_Q;
        assert_eq!(e.rhs(0.0, &[q[0], q[1], 0.1, -0.2], &mut ydot), 0);
        assert!(ydot.iter().all(|v| v.is_finite()));
        assert_eq!(e.roots(0.0, &[q[0], q[1], 0.0, 0.0], &mut g), 0);
        assert!((g[0] - (0.818 - 0.01)).abs() < 1e-3, "{}", g[0]);
    }
}

//! Closed loops in Rust: controller → motor → plant at the sample T_s (the chapter-5 interface),
//! and the idealised continuous-time loop (exact state feedback, torque input).
//!
//! Sampled loop, per sample k (the order an FMU master uses, documented in docs/control.md):
//! 1. y_k = plant.output() at t_k;
//! 2. controller.sample(q1, q2 of y_k) → Va_k (the voltage applied at t_k: with the controller's
//!    computation delay d the one computed from the measurement of sample k - d);
//! 3. motor.output(Va_k, (q̇1, q̇2) of y_k) → tau_k (in the motor's state output mode the torque of
//!    its armature current at t_k, independent of these inputs);
//! 4. plant.step(tau_k, T_s) and motor.step(Va_k, w_k, T_s): t_k → t_{k+1}.
//!
//! Ideal loop: classical RK4 with step h on the combined state (q, q̇, Θ̂) of the reduced model
//! (2.8) and the update law, q' = σ(q) at every stage.

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

use crate::control::sampled::SampledController;
use crate::physics::dynamics::{reduced, reduced_acceleration};
use crate::physics::{KinematicsError, RobotParams, Theta, Vec2, Vec4};
use crate::plant::motor::DcMotors;
use crate::plant::{Plant, PlantError};

/// One recorded sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub t: f64,
    /// q1..q4 of the plant (rad).
    pub q: Vec4,
    /// q̇1, q̇2 of the plant (rad/s).
    pub qdot: Vec2,
    /// Reference q1d, q2d (rad).
    pub q_d: Vec2,
    /// End effector (m).
    pub ee: Vec2,
    /// Desired end effector (m).
    pub ee_d: Vec2,
    /// Armature voltages (V) (0 in the ideal loop).
    pub va: Vec2,
    /// Torques asked by the law (N·m).
    pub u: Vec2,
    /// Torques applied to the plant (N·m).
    pub tau: Vec2,
    pub theta_hat: Theta,
    /// Lyapunov value.
    pub v: f64,
    /// Predicted dissipation W = -V̇ of the law (ideal loop; the sampled loop reports it too,
    /// evaluated with the estimated velocities).
    pub w: f64,
}

/// A closed-loop time series.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Series {
    pub rows: Vec<Row>,
}

impl Series {
    /// CSV with a header line.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t,q1,q2,q3,q4,dq1,dq2,q1d,q2d,x,y,xd,yd,Va1,Va2,u1,u2,tau1,tau2");
        for i in 1..=10 {
            let _ = write!(s, ",theta_hat{i}");
        }
        s.push_str(",V\n");
        for r in &self.rows {
            let _ = write!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.t,
                r.q[0],
                r.q[1],
                r.q[2],
                r.q[3],
                r.qdot[0],
                r.qdot[1],
                r.q_d[0],
                r.q_d[1],
                r.ee[0],
                r.ee[1],
                r.ee_d[0],
                r.ee_d[1],
                r.va[0],
                r.va[1],
                r.u[0],
                r.u[1],
                r.tau[0],
                r.tau[1]
            );
            for i in 0..10 {
                let _ = write!(s, ",{}", r.theta_hat[i]);
            }
            let _ = writeln!(s, ",{}", r.v);
        }
        s
    }

    /// The thesis's norm: 2-norm of the sampled joint-error sequence (q_d - q) in degrees over
    /// the rows with t in [t0, t1), per joint.
    pub fn error_norms_deg(&self, t0: f64, t1: f64) -> [f64; 2] {
        let mut s = [0.0; 2];
        for r in self.rows.iter().filter(|r| r.t >= t0 && r.t < t1) {
            for (j, sj) in s.iter_mut().enumerate() {
                *sj += (r.q_d[j] - r.q[j]).to_degrees().powi(2);
            }
        }
        [s[0].sqrt(), s[1].sqrt()]
    }

    /// Joint error q_d - q (degrees) of the last row with t < `t` (rows within 1 µs of `t` count
    /// as at `t`: plant times accumulate round-off).
    pub fn error_before_deg(&self, t: f64) -> [f64; 2] {
        let r = self.rows.iter().rev().find(|r| r.t < t - 1e-6).expect("no row before t");
        [(r.q_d[0] - r.q[0]).to_degrees(), (r.q_d[1] - r.q[1]).to_degrees()]
    }

    /// Largest |q_d - q| (degrees, both joints) over rows with t ≥ t0.
    pub fn max_error_after_deg(&self, t0: f64) -> f64 {
        self.rows
            .iter()
            .filter(|r| r.t >= t0)
            .map(|r| (r.q_d[0] - r.q[0]).abs().max((r.q_d[1] - r.q[1]).abs()).to_degrees())
            .fold(0.0, f64::max)
    }

    /// First time in [t0, t1) after which |q_d - q| stays below `tol_deg` until t1.
    pub fn settling_time(&self, t0: f64, t1: f64, tol_deg: f64) -> Option<f64> {
        let mut settled: Option<f64> = None;
        for r in self.rows.iter().filter(|r| r.t >= t0 && r.t < t1) {
            let e = (r.q_d[0] - r.q[0]).abs().max((r.q_d[1] - r.q[1]).abs()).to_degrees();
            if e < tol_deg {
                settled.get_or_insert(r.t);
            } else {
                settled = None;
            }
        }
        settled.map(|t| t - t0)
    }
}

/// Closed-loop failures.
#[derive(Clone, Debug, PartialEq)]
pub enum LoopError {
    Plant(PlantError),
    Kinematics {
        t: f64,
        source: KinematicsError,
    },
    /// The state became non-finite or left the assembled set.
    Diverged {
        t: f64,
    },
}
impl std::fmt::Display for LoopError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoopError::Plant(e) => write!(f, "plant: {e}"),
            LoopError::Kinematics { t, source } => write!(f, "at t = {t} s: {source}"),
            LoopError::Diverged { t } => write!(f, "closed loop diverged at t = {t} s"),
        }
    }
}
impl std::error::Error for LoopError {}
crate::error_from!(LoopError: Plant(PlantError));

/// Runs the sampled loop for `n` samples (the plant must already be at the initial state).
pub fn run_sampled(
    plant: &mut dyn Plant,
    controller: &mut SampledController,
    motor: &mut DcMotors,
    n: usize,
) -> Result<Series, LoopError> {
    let ts = controller.config.ts;
    let mut rows = Vec::with_capacity(n);
    for _ in 0..n {
        let y = plant.output();
        // The encoders and the back EMF (5.2) are on the motor shafts: the motor-side angle and
        // rate, which are the link's q, q̇ unless the plant has gear play.
        let out = controller.sample(y.motor_q);
        let w = y.motor_qd;
        let m = motor.output(out.va, w);
        rows.push(Row {
            t: y.t,
            q: y.q,
            qdot: Vec2::new(y.qd[0], y.qd[1]),
            q_d: out.q_d,
            ee: y.ee,
            ee_d: out.ee_d,
            va: out.va,
            u: out.u,
            tau: m.tau,
            theta_hat: out.theta_hat,
            v: out.v,
            w: out.w,
        });
        plant.step(m.tau, ts)?;
        motor.step(out.va, w, ts);
        if !y.q.iter().all(|v| v.is_finite()) {
            return Err(LoopError::Diverged { t: y.t });
        }
    }
    Ok(Series { rows })
}

/// Ideal continuous-time loop: RK4 with step `h` on (q, q̇, Θ̂), recording every `record_every`
/// steps, for `duration` seconds. The plant is the reduced model with parameters `params`.
pub fn run_ideal(
    controller: &SampledController,
    params: &RobotParams,
    q0: Vec2,
    qdot0: Vec2,
    duration: f64,
    h: f64,
    record_every: usize,
) -> Result<Series, LoopError> {
    let geom = params.geometry();
    let theta = params.theta();
    let adaptive = controller.config.law.is_adaptive();
    let f = |t: f64, x: &[f64; 14]| -> Result<([f64; 14], crate::control::laws::LawOutput, Vec4), LoopError> {
        let q = Vec2::new(x[0], x[1]);
        let qdot = Vec2::new(x[2], x[3]);
        let th = Theta::from_column_slice(&x[4..14]);
        let (out, _) = controller.ideal(t, &q, &qdot, &th).map_err(|source| LoopError::Kinematics { t, source })?;
        let qp = geom.sigma(&q).map_err(|source| LoopError::Kinematics { t, source })?;
        let red = reduced(&geom, &theta, &qp, &qdot);
        let qdd = reduced_acceleration(&red, &qdot, &out.u);
        let mut dx = [0.0; 14];
        dx[0] = qdot[0];
        dx[1] = qdot[1];
        dx[2] = qdd[0];
        dx[3] = qdd[1];
        if adaptive {
            dx[4..14].copy_from_slice(out.theta_hat_dot.as_slice());
        }
        Ok((dx, out, qp))
    };
    let mut x = [0.0; 14];
    x[0] = q0[0];
    x[1] = q0[1];
    x[2] = qdot0[0];
    x[3] = qdot0[1];
    x[4..14].copy_from_slice(controller.theta_hat().as_slice());
    let steps = (duration / h).round() as usize;
    let mut rows = Vec::with_capacity(steps / record_every.max(1) + 1);
    let add = |a: &[f64; 14], b: &[f64; 14], s: f64| -> [f64; 14] {
        let mut r = [0.0; 14];
        for i in 0..14 {
            r[i] = a[i] + s * b[i];
        }
        r
    };
    for k in 0..=steps {
        let t = k as f64 * h;
        let (k1, out, qp) = f(t, &x)?;
        if k % record_every.max(1) == 0 {
            let (_, r) = controller
                .ideal(t, &Vec2::new(x[0], x[1]), &Vec2::new(x[2], x[3]), &Theta::from_column_slice(&x[4..14]))
                .map_err(|source| LoopError::Kinematics { t, source })?;
            rows.push(Row {
                t,
                q: qp,
                qdot: Vec2::new(x[2], x[3]),
                q_d: r.q,
                ee: geom.end_effector(&qp),
                ee_d: r.ee,
                va: Vec2::zeros(),
                u: out.u,
                tau: out.u,
                theta_hat: Theta::from_column_slice(&x[4..14]),
                v: out.v,
                w: out.w,
            });
        }
        if k == steps {
            break;
        }
        let (k2, _, _) = f(t + 0.5 * h, &add(&x, &k1, 0.5 * h))?;
        let (k3, _, _) = f(t + 0.5 * h, &add(&x, &k2, 0.5 * h))?;
        let (k4, _, _) = f(t + h, &add(&x, &k3, h))?;
        for i in 0..14 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(LoopError::Diverged { t });
        }
    }
    Ok(Series { rows })
}

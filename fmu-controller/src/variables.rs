//! The variables of the controller FMUs, each declared once next to the typed configuration
//! (`ControllerConfig`), measurement or output it binds to: the common block, then the law's own
//! gains.

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, ControllerOutput, Task, MAX_COMPUTATION_DELAY};
use fivebar_core::control::trajectory::Direction;
use fivebar_core::physics::{Vec2, CONFIG1_Q};
use fivebar_fmi::declare::Declaration;

/// |gain| bound of c, kp, kv, gamma, gamma_pd (section 5.3 uses at most 1600).
pub const GAIN_BOUND: f64 = 1e6;
/// |theta| bound of the lumped parameters Theta (section 2.1; each is a sum of m l^2 and I terms,
/// at most about 4 x 100 kg x (10 m)^2 with the mass and length ranges of ParallelRobot).
pub const THETA_BOUND: f64 = 1e5;

/// The measured link angles q1, q2 (rad), held over a communication step.
#[derive(Clone, Debug)]
pub struct Measured {
    pub q: Vec2,
}

pub type Decl = Declaration<ControllerConfig, Measured, ControllerOutput>;

/// The dependencies of the outputs computed from the measurement in the default timing mode
/// (computation_delay ≥ 1): none on the inputs. (FMI 2.0 has no structural parameters, so the
/// ModelStructure describes the default; computation_delay = 0 warns at initialization.)
const DELAYED: &[&str] = &[];
const DIRECTIONS: &[(i32, Direction, &str)] =
    &[(1, Direction::CounterClockwise, "counter-clockwise"), (-1, Direction::Clockwise, "clockwise")];
const TASKS: &[(i32, Task, &str)] = &[
    (1, Task::SetPoint, "set point (Configuration 2 then 1)"),
    (2, Task::Circle, "circle"),
    (3, Task::Line, "line"),
    (4, Task::Square, "square"),
];
const LINE: &[(&str, &str)] = &[
    ("line_x0", "Task 3: start point x"),
    ("line_y0", "Task 3: start point y"),
    ("line_x1", "Task 3: end point x"),
    ("line_y1", "Task 3: end point y"),
];
const SQUARE: &[(&str, &str)] = &[
    ("square_x1", "Task 4: apex 1 x"),
    ("square_y1", "Task 4: apex 1 y"),
    ("square_x2", "Task 4: apex 2 x"),
    ("square_y2", "Task 4: apex 2 y"),
    ("square_x3", "Task 4: apex 3 x"),
    ("square_y3", "Task 4: apex 3 y"),
    ("square_x4", "Task 4: apex 4 x"),
    ("square_y4", "Task 4: apex 4 y"),
];

/// The variables of the controller FMU of `kind`: the common block, then the law's own gains.
#[rustfmt::skip]
pub fn declare(kind: LawKind) -> Decl {
    let mut d: Decl = Declaration::new(ControllerConfig { law: kind, ..Default::default() }, Measured { q: Vec2::from(CONFIG1_Q) });
    d.input("q{i}", 2, "Measured angle of link {i} (the plant's q{i})", |u, i| &mut u.q[i]).unit("rad").range(-1e3, 1e3);
    d.output("Va{i}", 2, "Armature voltage of motor {i}: inverse of (5.2), backlash compensation, +-Vmax; computed from the measurement computation_delay samples earlier", |y, i| y.va[i]).unit("V").depends_on(DELAYED);
    d.output("u{i}", 2, "Joint torque {i} asked by the control law (applied with Va{i})", |y, i| y.u[i]).unit("N.m").depends_on(DELAYED);
    d.output_list(&[("q1d", "Reference angle of link 1 (inverse kinematics (2.19)-(2.31) of the task)"), ("q2d", "Reference angle of link 2")], |y, i| y.q_d[i]).unit("rad").depends_on(&[]);
    d.output_list(&[("xd", "Desired end-effector x"), ("yd", "Desired end-effector y")], |y, i| y.ee_d[i]).unit("m").depends_on(&[]);
    d.output("dq{i}_est", 2, "Velocity estimate of link {i} by the digital filter (5.1), of the computation applied now", |y, i| y.qdot_est[i]).unit("rad/s").depends_on(DELAYED);
    d.output("V", 1, "Lyapunov function value of the law (with theta_lyapunov as the true Theta), of the computation applied now", |y, _| y.v).depends_on(DELAYED);
    d.local("W", 1, "Dissipation W = -dV/dt predicted by the law at this sample", |y, _| y.w);
    d.param("circle_r", 1, "Task 2: circle radius (centre (0, 0.85 - r), section 4.2.1)", |c, _| &mut c.circle.r).unit("m").range(0.0, 10.0);
    d.param("circle_f", 1, "Task 2: tracking frequency", |c, _| &mut c.circle.f).unit("Hz").range(0.0, 100.0);
    d.param_list(&[("q1_first", "Task 1: first set point of q1, held until switch_time (Configuration 2)"), ("q2_first", "Task 1: first set point of q2 (Configuration 2)")], |c, i| &mut c.set_point.first[i]).unit("rad").range(-1e3, 1e3);
    d.param("q{i}_second", 2, "Task 1: second set point of q{i} (Configuration 1)", |c, i| &mut c.set_point.second[i]).unit("rad").range(-1e3, 1e3);
    d.param("switch_time", 1, "Task 1: time of the switch from the first to the second set point", |c, _| &mut c.set_point.switch_time).unit("s").range(0.0, 1e6);
    d.param_list(LINE, |c, i| &mut [&mut c.line.from, &mut c.line.to][i / 2][i % 2]).unit("m").range(-10.0, 10.0);
    d.param("line_speed", 1, "Task 3: speed along the line", |c, _| &mut c.line.speed).unit("m/s").range(0.0, 100.0);
    d.param_list(SQUARE, |c, i| &mut c.square.apexes[i / 2][i % 2]).unit("m").range(-10.0, 10.0);
    d.param("square_speed", 1, "Task 4: speed along the square", |c, _| &mut c.square.speed).unit("m/s").range(0.0, 100.0);
    d.param("Ts", 1, "Sampling period (section 5.1: 0.8 ms)", |c, _| &mut c.ts).unit("s").range(0.0, 1.0);
    d.param("tau", 1, "Time constant of the velocity filter (5.1) (section 5.1: 0.1)", |c, _| &mut c.tau).unit("s").range(0.0, 100.0);
    d.param("counts_per_rev", 1, "Encoder counts per link revolution (0 = no quantization)", |c, _| &mut c.counts_per_rev).unit("1").range(0.0, 1e9);
    d.param("G", 1, "Gear ratio used by the torque-to-voltage conversion (5.2)", |c, _| &mut c.motor.g).unit("1").range(0.0, 1e4);
    d.param("Kt", 1, "Torque constant (5.2)", |c, _| &mut c.motor.kt).unit("N.m/A").range(0.0, 10.0);
    d.param("Ke", 1, "Back-EMF constant (5.2)", |c, _| &mut c.motor.ke).unit("V/(rad/s)").range(0.0, 10.0);
    d.param("R", 1, "Armature resistance (5.2)", |c, _| &mut c.motor.r).unit("Ohm").range(0.0, 1e3);
    d.param("Vmax", 1, "Voltage limit of the driver (15 V)", |c, _| &mut c.motor.vmax).unit("V").range(0.0, 1e9);
    d.param_list(&[("backlash_plus_1", "Backlash compensation added to Va1 above the threshold (section 5.1)"), ("backlash_plus_2", "Backlash compensation added to Va2 above the threshold")], |c, i| &mut c.backlash.plus[i]).unit("V").range(-100.0, 100.0);
    d.param("backlash_minus_{i}", 2, "Backlash compensation added to Va{i} below -threshold", |c, i| &mut c.backlash.minus[i]).unit("V").range(-100.0, 100.0);
    d.param("backlash_threshold", 1, "Voltage threshold of the compensation (0.01 V)", |c, _| &mut c.backlash.threshold).unit("V").range(0.0, 100.0);
    d.param("a1", 1, "Link length a1 used by the controller's kinematics", |c, _| &mut c.a[0]).unit("m").range(0.0, 10.0);
    d.param("a{i}", 2..=4, "Link length a{i}", |c, i| &mut c.a[i]).unit("m").range(0.0, 10.0);
    d.param("base_c", 1, "Distance between the motor shafts used by the controller's kinematics", |c, _| &mut c.base_c).unit("m").range(0.0, 10.0);
    d.param("singularity_threshold", 1, "Trajectories coming closer than this to a singular set are refused at initialization", |c, _| &mut c.singularity_threshold).unit("1").range(0.0, 1.0);
    d.param("theta_lyapunov_{i}", 10, "theta{i} used in the reported Lyapunov value V (default: the plant's Theta, section 2.1)", |c, i| &mut c.theta_lyapunov[i]).unit("1").range(-THETA_BOUND, THETA_BOUND);
    let (adaptive, bs) = (kind.is_adaptive(), kind.is_backstepping());
    if adaptive {
        d.output("theta_hat_{i}", 10, "Estimate of theta{i} used at the current sample", |y, i| y.theta_hat[i]).depends_on(&[]);
    }
    if bs {
        d.param("c{i}", 4, "Backstepping gain c{i} (section 5.3: 20, 20, 80, 80)", |c, i| &mut c.backstepping.c[i]).unit("1").range(0.0, GAIN_BOUND);
    } else {
        d.param("kp{i}", 2, "Proportional gain kp{i} (section 5.3: 1600)", |c, i| &mut c.pd.kp[i]).unit("1").range(0.0, GAIN_BOUND);
        d.param("kv{i}", 2, "Derivative gain kv{i} (section 5.3: 80)", |c, i| &mut c.pd.kv[i]).unit("1").range(0.0, GAIN_BOUND);
    }
    if adaptive {
        d.param("gamma_{i}", 10, "Adaptation gain gamma{i} (section 5.3)", |c, i| &mut c.adaptation.gamma[i]).unit("1").range(0.0, GAIN_BOUND);
    }
    if kind == LawKind::AdaptivePd {
        d.param("gamma_pd_{i}", 10, "Adaptation gain gamma_pd{i} of the set-point APD (3.1.2; slots 3..10 used)", |c, i| &mut c.adaptation.gamma_pd[i]).unit("1").range(0.0, GAIN_BOUND);
    }
    if adaptive {
        d.param("theta0_{i}", 10, "Initial estimate theta{i}(0) (section 5.3)", |c, i| &mut c.adaptation.theta0[i]).unit("1").range(-THETA_BOUND, THETA_BOUND);
    } else {
        d.param("theta_nominal_{i}", 10, "Nominal theta{i} of the non-adaptive law (default: Table 2-1 without load)", |c, i| &mut c.theta_nominal[i]).unit("1").range(-THETA_BOUND, THETA_BOUND);
    }
    d.param_enum("task", "", |c| &mut c.task, TASKS);
    d.param("backlash_compensation", 1, "Voltage compensation of the gear backlash (section 5.1) on/off", |c, _| &mut c.backlash.on);
    d.param("filter_start_on_reference", 1, "The velocity filter (5.1) starts from the reference's dq_d(0) (0 for the set point); false: from dq1_est0, dq2_est0", |c, _| &mut c.filter_start.on_reference);
    d.output("dq{i}d", 2, "Reference rate of link {i} (the time derivative of q{i}d)", |y, i| y.qd_d[i]).unit("rad/s").depends_on(&[]);
    d.param("circle_phase", 1, "Task 2: start angle of the circle from its top point, counter-clockwise (0 = the thesis's start at (0, 0.85))", |c, _| &mut c.circle.phase).unit("rad").range(-1e3, 1e3);
    d.param_enum("direction", "Task 2: sense of the circle", |c| &mut c.circle.direction, DIRECTIONS);
    d.param("computation_delay", 1, "Samples between a measurement and the application of the output computed from it (1 = the real robot: computed at t_k, applied at t_k+1; 0 = direct feedthrough, not declared in ModelStructure, see docs/fmi.md)", |c, _| &mut c.computation_delay).range(0.0, MAX_COMPUTATION_DELAY as f64);
    d.param("dq{i}_est0", 2, "Initial velocity estimate v0 of link {i} for the filter (5.1), used when filter_start_on_reference is false", |c, i| &mut c.filter_start.v0[i]).unit("rad/s").range(-1e3, 1e3);
    d.param("encoder_noise", 1, "Standard deviation of the Gaussian white noise added to each measured angle before the quantization, per joint and sample (0 = off)", |c, _| &mut c.encoder_noise.std).unit("rad").range(0.0, 0.1);
    d.param("noise_seed", 1, "Seed of the encoder-noise generator (SplitMix64); the same seed gives the same noise sequence", |c, _| &mut c.encoder_noise.seed).range(0.0, 2147483647.0);
    d.param("Ts_code", 1, "Sample period the controller's code assumes in the velocity filter (5.1) and in the update law's Euler step (0 = Ts, the ideal implementation); a real loop period Ts longer than Ts_code scales the velocity estimate by Ts/Ts_code (docs/calibration.md)", |c, _| &mut c.implementation.ts_code).unit("s").range(0.0, 1.0);
    d.param("reference_on_code_clock", 1, "The reference is evaluated at the code's clock k*Ts_code (true) or at the real sample time k*Ts (false, the default)", |c, _| &mut c.implementation.reference_on_code_clock);
    d.param("measurement_tau", 1, "Time constant of a first-order low-pass on the measured angles before the quantization (section 5.1: the encoders are read through analog low-pass filters; 0 = off)", |c, _| &mut c.implementation.measurement_tau).unit("s").range(0.0, 10.0);
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Abs, Apd, Bs, Law, Pd};
    use fivebar_fmi::Values;

    /// The typed configuration of the FMU of `kind` from variable values.
    fn config_from(kind: LawKind, v: &Values) -> ControllerConfig {
        let d = match kind {
            LawKind::AdaptiveBackstepping => Abs::declared(),
            LawKind::Backstepping => Bs::declared(),
            LawKind::AdaptivePd => Apd::declared(),
            LawKind::Pd => Pd::declared(),
        };
        d.0.config(v).unwrap()
    }

    #[test]
    fn tables_are_consistent_and_defaults_are_section_5_3() {
        let specs = [Abs::spec(), Bs::spec(), Apd::spec(), Pd::spec()];
        for s in specs {
            s.info.check().unwrap();
            s.info.to_xml().unwrap();
        }
        let mut guids: Vec<&str> = specs.iter().map(|s| s.guid.as_str()).collect();
        guids.sort();
        guids.dedup();
        assert_eq!(guids.len(), 4);
        // The configuration read back from the start values is ControllerConfig's default.
        for (kind, s) in [(LawKind::AdaptiveBackstepping, specs[0]), (LawKind::Pd, specs[3])] {
            let c = config_from(kind, &s.start_values());
            assert_eq!(c, ControllerConfig { law: kind, ..Default::default() });
        }
        assert!(Abs::spec().info.by_name("theta_hat_10").is_some());
        assert!(Pd::spec().info.by_name("theta_hat_1").is_none());
        assert!(Apd::spec().info.by_name("gamma_pd_3").is_some());
    }
}

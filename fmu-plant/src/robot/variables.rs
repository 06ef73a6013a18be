//! The variables of `ParallelRobot`, each declared once next to the start (`RobotStart`),
//! input (`Torques`) or output (`RobotReport`) field it binds to.

use std::f64::consts::FRAC_PI_2;
use std::sync::LazyLock;

use fivebar_core::physics::Vec2;
use fivebar_core::plant::{Formulation, PlantConfig, PlantOutput};
use fivebar_fmi::declare::{Declaration, Report};

use crate::{STOP_TIME, TS};
use fivebar_fmi::{ModelError, ModelSpec, Values};

/// What the importer configures: the plant and its initial actuated state.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotStart {
    pub plant: PlantConfig,
    /// q1, q2 (rad) and q̇1, q̇2 (rad/s) at the start; default Configuration 1 (Fig. 3-1) at rest.
    pub q0: Vec2,
    pub qd0: Vec2,
}

/// The joint torques held over a communication step (N·m).
#[derive(Clone, Debug, Default)]
pub struct Torques {
    pub tau: Vec2,
}

fivebar_fmi::variable_keys! {
    /// The families the Jacobian of the Model Exchange robot tells apart: its known input tau{i}
    /// and the unknowns it has a derivative for (the state derivatives, the outputs of the reduced
    /// ODE's sensitivity, the event indicator, and the outputs identically zero or time alone on
    /// the reduced model).
    pub enum RobotKey {
        Tau, DerQ, DerDq, Q3, Q4, Dq3, Dq4, X, Y, Energy, Singularity, SingularityMargin,
        PhiNorm, Lambda1, Lambda2, Mu, PhiDotNorm, PlantTime,
    }
}

/// The plant's outputs and, as `extra`, the event indicator of Model Exchange
/// |sin(q1+q3-q2-q4)| - singularity_threshold (zero at the set where the reduced ODE stops).
pub type RobotReport = Report<PlantOutput, f64>;
type Decl = Declaration<RobotStart, Torques, RobotReport>;

const GEOMETRY: &[&str] = &["q1", "q2", "a1", "a2", "a3", "a4", "c"];
const VELOCITY: &[&str] = &["q1", "q2", "dq1", "dq2", "a1", "a2", "a3", "a4", "c"];
const FORMULATIONS: &[(i32, Formulation, &str)] = &[
    (1, Formulation::Ggl, "GGL stabilised index-2 DAE (IDA)"),
    (2, Formulation::Index1, "index-1 DAE (IDA)"),
    (3, Formulation::ReducedOde, "reduced ODE (ARKODE)"),
];

/// The Model Exchange states (the reduced ODE's x, in the order of `OdeEquations::derivative`)
/// and the inputs their derivatives depend on.
pub const STATES: [&str; 4] = ["q1", "q2", "dq1", "dq2"];
const DERIVATIVE_DEPS: &[&str] = &["q1", "q2", "dq1", "dq2", "tau1", "tau2"];
/// The states the position-level outputs are functions of (sigma(q1, q2), eq. 2.10).
///
/// The `dependencies` of an output list the knowns it depends on, and for Model Exchange the
/// knowns are the inputs and the continuous states (FMI 2.0 section 2.2.8, FMI 3.0 section
/// 2.4.8); one ModelStructure serves both interfaces, so every output names the states it is a
/// function of (itself, for a state) and no input: none is direct feedthrough.
const ANGLES: &[&str] = &["q1", "q2"];
/// The parameters of the mechanical energy and of the reduced ODE's accelerations without
/// friction: the masses, geometry and inertias of Table 2-1, the base distance, gravity and the
/// load (the FMI 3.0 knowns of energy). The tolerances, the singularity threshold and the
/// gear-play parameters (co-simulation only) are not among them.
const MASS_GEOMETRY: &[&str] = &[
    "m1",
    "m2",
    "m3",
    "m4",
    "a1",
    "a2",
    "a3",
    "a4",
    "l1",
    "l2",
    "l3",
    "l4",
    "I1",
    "I2",
    "I3",
    "I4",
    "c",
    "g",
    "load_mass",
];
/// The joint friction parameters (DT.1).
const FRICTION: &[&str] = &[
    "friction_coulomb1",
    "friction_coulomb2",
    "friction_coulomb3",
    "friction_coulomb4",
    "friction_viscous1",
    "friction_viscous2",
    "friction_viscous3",
    "friction_viscous4",
    "friction_stribeck1",
    "friction_stribeck2",
    "friction_stribeck3",
    "friction_stribeck4",
    "friction_stribeck_velocity",
    "friction_velocity_scale",
];
/// The parameters of the dynamics (2.1)-(2.14) with joint friction (DT.1): the FMI 3.0 knowns of
/// der(dq1), der(dq2).
static DYNAMICS: LazyLock<Vec<&'static str>> = LazyLock::new(|| [MASS_GEOMETRY, FRICTION].concat());

#[rustfmt::skip]
fn declare() -> Decl {
    let start = RobotStart { plant: PlantConfig::default(), q0: Vec2::new(FRAC_PI_2, FRAC_PI_2), qd0: Vec2::zeros() };
    let mut d: Decl = Declaration::new(start, Torques::default());
    d.input("tau{i}", 2, "Joint torque of motor {i} on link {i}, held over the step (N.m)", |u, i| &mut u.tau[i]).unit("N.m").range(-1e9, 1e9).key(RobotKey::Tau);
    d.output("q{i}", 2, "Angle of link {i} from the x axis; its start value is the initial angle (Configuration 1: pi/2)", |y, i| y.q[i]).exact(|c, i| &mut c.q0[i]).unit("rad").range(-1e3, 1e3).depends_on(&["q{i}"]).param_depends_on(&[]);
    d.output("q3", 1, "Angle of link 3 relative to link 1 (passive; initially sigma(q1, q2), eq. 2.10)", |y, _| y.q[2]).unit("rad").depends_on(ANGLES).initial_depends_on(GEOMETRY).key(RobotKey::Q3);
    d.output("q4", 1, "Angle of link 4 relative to link 2 (passive; initially sigma(q1, q2), eq. 2.10)", |y, _| y.q[3]).unit("rad").depends_on(ANGLES).initial_depends_on(GEOMETRY).key(RobotKey::Q4);
    d.output("dq{i}", 2, "Angular velocity of link {i}; its start value is the initial rate", |y, i| y.qd[i]).exact(|c, i| &mut c.qd0[i]).unit("rad/s").range(-1e3, 1e3).depends_on(&["dq{i}"]).param_depends_on(&[]);
    d.output("dq3", 1, "Relative angular velocity of link 3 (initially rho * dq, eq. 2.14)", |y, _| y.qd[2]).unit("rad/s").depends_on(&STATES).initial_depends_on(VELOCITY).key(RobotKey::Dq3);
    d.output("dq4", 1, "Relative angular velocity of link 4 (initially rho * dq, eq. 2.14)", |y, _| y.qd[3]).unit("rad/s").depends_on(&STATES).initial_depends_on(VELOCITY).key(RobotKey::Dq4);
    d.output("x", 1, "End-effector x (tip of link 3; base joints at (-c/2, 0) and (c/2, 0))", |y, _| y.ee[0]).unit("m").depends_on(ANGLES).initial_depends_on(GEOMETRY).key(RobotKey::X);
    d.output("y", 1, "End-effector y (up, against gravity)", |y, _| y.ee[1]).unit("m").depends_on(ANGLES).initial_depends_on(GEOMETRY).key(RobotKey::Y);
    d.output("phi_norm", 1, "Constraint residual |phi(q')| of the loop-closure equations (2.6)", |y, _| y.phi_norm).unit("m").depends_on(ANGLES).initial_depends_on(GEOMETRY).key(RobotKey::PhiNorm);
    d.output("energy", 1, "Mechanical energy T + V", |y, _| y.energy).unit("J").depends_on(&STATES).param_depends_on(MASS_GEOMETRY).key(RobotKey::Energy);
    d.output("singularity", 1, "Singularity measure sin(q1+q3-q2-q4) (0 on the singular set of the reduced model)", |y, _| y.singularity).unit("1").depends_on(ANGLES).initial_depends_on(GEOMETRY).key(RobotKey::Singularity);
    d.param("m{i}", 4, "Mass of link {i} (Table 2-1)", |c, i| &mut c.plant.params.m[i]).unit("kg").range(0.0, 100.0);
    d.param("a{i}", 4, "Length of link {i} (Table 2-1)", |c, i| &mut c.plant.params.a[i]).unit("m").range(0.0, 10.0);
    d.param("l{i}", 4, "Distance from the lower joint of link {i} to its centre of mass (Table 2-1)", |c, i| &mut c.plant.params.l[i]).unit("m").range(0.0, 10.0);
    d.param("I{i}", 4, "Moment of inertia of link {i} about its centre of mass (Table 2-1)", |c, i| &mut c.plant.params.inertia[i]).unit("kg.m2").range(0.0, 1000.0);
    d.param("c", 1, "Distance between the two motor shafts (section 2.1)", |c, _| &mut c.plant.params.c).unit("m").range(0.0, 10.0);
    d.param("g", 1, "Gravitational acceleration", |c, _| &mut c.plant.params.g).unit("m/s2").range(0.0, 100.0);
    d.param("load_mass", 1, "Point mass at the end effector (chapter 5: 0.1, 0.161, 0.261 kg)", |c, _| &mut c.plant.params.load_mass).unit("kg").range(0.0, 100.0);
    d.param("rtol", 1, "Relative tolerance of IDA/ARKODE", |c, _| &mut c.plant.rtol).unit("1").range(0.0, 1.0);
    d.param("atol", 1, "Absolute tolerance of IDA/ARKODE", |c, _| &mut c.plant.atol).unit("1").range(0.0, 1.0);
    d.param("singularity_threshold", 1, "The reduced ODE (formulation 3) stops with fmi2Discard when |sin(q1+q3-q2-q4)| falls below this", |c, _| &mut c.plant.singularity_threshold).unit("1").range(0.0, 1.0);
    // The derivatives of the Model Exchange states carry the derivative attribute; those of the
    // passive joints (functions of the states, not states) are plain locals.
    d.local("der(q{i})", 1..=2, "Time derivative of q{i} (a state derivative of Model Exchange)", |y, i| y.der_q[i]).unit("rad/s").derivative_of("q{i}").depends_on(&["dq{i}"]).param_depends_on(&[]).key(RobotKey::DerQ);
    d.local("der(q{i})", 3..=4, "Time derivative of q{i}", |y, i| y.der_q[i]).unit("rad/s").key(RobotKey::DerQ);
    d.local("der(dq{i})", 1..=2, "Angular acceleration of joint {i} (time derivative of dq{i}; a state derivative of Model Exchange)", |y, i| y.qdd[i]).unit("rad/s2").derivative_of("dq{i}").depends_on(DERIVATIVE_DEPS).param_depends_on(&DYNAMICS).key(RobotKey::DerDq);
    d.local("der(dq{i})", 3..=4, "Angular acceleration of joint {i} (time derivative of dq{i})", |y, i| y.qdd[i]).unit("rad/s2").key(RobotKey::DerDq);
    d.local("lambda1", 1, "Lagrange multiplier of the x loop-closure constraint (DAE formulations; 0 for the reduced ODE)", |y, _| y.lambda[0]).unit("N").key(RobotKey::Lambda1);
    d.local("lambda2", 1, "Lagrange multiplier of the y loop-closure constraint (DAE formulations; 0 for the reduced ODE)", |y, _| y.lambda[1]).unit("N").key(RobotKey::Lambda2);
    d.local("mu{i}", 2, "GGL stabilisation multiplier {i} (formulation 1 only; 0 on the exact solution)", |y, i| y.mu[i]).key(RobotKey::Mu);
    d.local("phi_dot_norm", 1, "Velocity-constraint residual |Phi_q' dq'|", |y, _| y.phi_dot_norm).unit("m/s").key(RobotKey::PhiDotNorm);
    d.local("plant_time", 1, "The integrator's own time (starts at 0 at initialization)", |y, _| y.t).unit("s").key(RobotKey::PlantTime);
    d.param_enum("formulation", "The integrator of a co-simulation instance; a Model Exchange instance integrates the reduced ODE (2.8)-(2.10) with the importer's solver whatever this says (logged at initialization)", |c| &mut c.plant.formulation, FORMULATIONS);
    d.param("friction_coulomb{i}", 4, "Coulomb friction torque of joint {i} (1, 2: at the gear output shaft; 3, 4: elbow bearings, on the relative angle); 0 = off", |c, i| &mut c.plant.drive.friction.coulomb[i]).unit("N.m").range(0.0, 100.0);
    d.param("friction_viscous{i}", 4, "Viscous friction coefficient of joint {i}; 0 = off", |c, i| &mut c.plant.drive.friction.viscous[i]).unit("N.m.s/rad").range(0.0, 100.0);
    d.param("friction_stribeck{i}", 4, "Stribeck (static excess) friction torque of joint {i}: breakaway torque = friction_coulomb{i} + friction_stribeck{i}; 0 = off", |c, i| &mut c.plant.drive.friction.stribeck[i]).unit("N.m").range(0.0, 100.0);
    d.param("friction_stribeck_velocity", 1, "Stribeck velocity: the static excess decays as exp(-(w/friction_stribeck_velocity)^2)", |c, _| &mut c.plant.drive.friction.stribeck_velocity).unit("rad/s").range(1e-6, 100.0);
    d.param("friction_velocity_scale", 1, "Regularisation width w_s of the Coulomb law, sgn(w) ~ w/sqrt(w^2 + w_s^2) (event free)", |c, _| &mut c.plant.drive.friction.velocity_scale).unit("rad/s").range(1e-6, 10.0);
    d.param("backlash{i}", 2, "Total gear play between motor {i} and link {i}, at the link; > 0 adds the motor-side states (co-simulation only: Model Exchange refuses it); 0 = rigid gear", |c, i| &mut c.plant.drive.gear.backlash[i]).unit("rad").range(0.0, 0.5);
    d.param("gear_stiffness", 1, "Tooth contact stiffness of the gears outside the play (used when a backlash is > 0)", |c, _| &mut c.plant.drive.gear.stiffness).unit("N.m/rad").range(0.0, 1e7);
    d.param("gear_damping", 1, "Tooth contact damping of the gears (never pulls at separation; used when a backlash is > 0)", |c, _| &mut c.plant.drive.gear.damping).unit("N.m.s/rad").range(0.0, 1e5);
    d.param("motor_inertia{i}", 2, "Motor-side inertia of drive {i} reflected to the link side, G^2 J_rotor (used when a backlash is > 0)", |c, i| &mut c.plant.drive.gear.motor_inertia[i]).unit("kg.m2").range(0.0, 100.0);
    d.output("motor_angle{i}", 2, "Motor-side angle of drive {i} at the link side, what a motor-shaft encoder measures (the link angle q{i} without backlash)", |y, i| y.motor_q[i]).unit("rad").depends_on(&["q{i}"]).initial_depends_on(&["q{i}"]);
    d.output("motor_rate{i}", 2, "Motor-side angular velocity of drive {i} at the link side, the rate of the back EMF (5.2) (dq{i} without backlash)", |y, i| y.motor_qd[i]).unit("rad/s").depends_on(&["dq{i}"]).initial_depends_on(&["dq{i}"]);
    d.local("singularity_margin", 1, "|sin(q1+q3-q2-q4)| - singularity_threshold: the event indicator of Model Exchange (the reduced ODE stops where it reaches 0)", |y, _| y.extra).unit("1").key(RobotKey::SingularityMargin);
    d
}

const DESCRIPTION: &str = "Planar five-bar parallel robot (2 actuated, 2 passive joints): the DAE (2.1)-(2.2) of the thesis \
                          'Adaptive Control of A Parallel Robot Via Backstepping Technique', solved by SUNDIALS IDA \
                          (GGL or index 1) or reduced to the ODE (2.8)-(2.10) and solved by ARKODE (explicit Runge-Kutta).";

static DECLARED: LazyLock<(Decl, ModelSpec)> = LazyLock::new(|| {
    let h =
        fivebar_fmi::header!("ParallelRobot", DESCRIPTION, include_str!("../robot_doc.html").trim_end(), STOP_TIME, TS);
    declare().finish(h.with_model_exchange(&STATES, &["singularity_margin"]))
});

pub fn spec() -> &'static ModelSpec {
    &DECLARED.1
}

/// The typed configuration from the variable values.
pub fn config_from(v: &Values) -> Result<RobotStart, ModelError> {
    DECLARED.0.config(v)
}

/// Writes the outputs of `out` with the event indicator of the singularity threshold.
pub(crate) fn write_report(out: PlantOutput, threshold: f64, values: &mut Values) {
    DECLARED.0.write(&Report { out, extra: out.singularity.abs() - threshold }, values);
}

/// The joint torques of the inputs in `values`.
pub(crate) fn torques(values: &Values) -> Vec2 {
    DECLARED.0.inputs(values).tau
}

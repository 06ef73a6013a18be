//! The `ParallelRobot` FMU: the five-bar plant of `fivebar_core::solvers` (GGL index-2 DAE or
//! index-1 DAE by IDA, or the reduced ODE by ARKODE (explicit Runge-Kutta)) under zero-order-hold joint torques.

use std::f64::consts::FRAC_PI_2;
use std::sync::OnceLock;

use fivebar_core::physics::{Vec2, Vec4};
use fivebar_core::plant::{new_plant, Formulation, Plant, PlantConfig, PlantError, PlantOutput, PlantSnapshot};
use fivebar_fmi2::declare::Declaration;
use fivebar_fmi2::md::ModelExchange;
use fivebar_fmi2::{ContinuousModel, Experiment, Model, ModelError, ModelSpec, Values};

use crate::robot_me::ContinuousRobot;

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

const GEOMETRY: &[&str] = &["q1", "q2", "a1", "a2", "a3", "a4", "c"];
const VELOCITY: &[&str] = &["q1", "q2", "dq1", "dq2", "a1", "a2", "a3", "a4", "c"];
const FORMULATIONS: &[(i32, Formulation, &str)] = &[
    (1, Formulation::Ggl, "GGL stabilised index-2 DAE (IDA)"),
    (2, Formulation::Index1, "index-1 DAE (IDA)"),
    (3, Formulation::ReducedOde, "reduced ODE (ARKODE)"),
];

/// What the declaration writes: the plant's outputs and the event indicator of Model Exchange.
#[derive(Clone, Copy, Debug, Default)]
pub struct RobotReport {
    pub out: PlantOutput,
    /// |sin(q1+q3-q2-q4)| - singularity_threshold: the event indicator (zero at the set where
    /// the reduced ODE stops).
    pub margin: f64,
}

impl RobotReport {
    pub fn new(out: PlantOutput, threshold: f64) -> Self {
        RobotReport { out, margin: out.singularity.abs() - threshold }
    }
}

impl std::ops::Deref for RobotReport {
    type Target = PlantOutput;
    fn deref(&self) -> &PlantOutput {
        &self.out
    }
}

type Decl = Declaration<RobotStart, Torques, RobotReport>;

/// The Model Exchange states (the reduced ODE's x, in the order of `OdeEquations::derivative`)
/// and the inputs their derivatives depend on.
pub const STATES: [&str; 4] = ["q1", "q2", "dq1", "dq2"];
const DERIVATIVE_DEPS: &[&str] = &["q1", "q2", "dq1", "dq2", "tau1", "tau2"];

#[rustfmt::skip]
fn declare() -> Decl {
    let start = RobotStart { plant: PlantConfig::default(), q0: Vec2::new(FRAC_PI_2, FRAC_PI_2), qd0: Vec2::zeros() };
    let mut d: Decl = Declaration::new(start, Torques::default());
    d.input("tau{i}", 2, "Joint torque of motor {i} on link {i}, held over the step (N.m)", |u, i| &mut u.tau[i]).unit("N.m").range(-1e9, 1e9);
    d.output("q{i}", 2, "Angle of link {i} from the x axis; its start value is the initial angle (Configuration 1: pi/2)", |y, i| y.q[i]).exact(|c, i| &mut c.q0[i]).unit("rad").range(-1e3, 1e3).depends_on(&[]);
    d.output("q3", 1, "Angle of link 3 relative to link 1 (passive; initially sigma(q1, q2), eq. 2.10)", |y, _| y.q[2]).unit("rad").depends_on(&[]).initial_depends_on(GEOMETRY);
    d.output("q4", 1, "Angle of link 4 relative to link 2 (passive; initially sigma(q1, q2), eq. 2.10)", |y, _| y.q[3]).unit("rad").depends_on(&[]).initial_depends_on(GEOMETRY);
    d.output("dq{i}", 2, "Angular velocity of link {i}; its start value is the initial rate", |y, i| y.qd[i]).exact(|c, i| &mut c.qd0[i]).unit("rad/s").range(-1e3, 1e3).depends_on(&[]);
    d.output("dq3", 1, "Relative angular velocity of link 3 (initially rho * dq, eq. 2.14)", |y, _| y.qd[2]).unit("rad/s").depends_on(&[]).initial_depends_on(VELOCITY);
    d.output("dq4", 1, "Relative angular velocity of link 4 (initially rho * dq, eq. 2.14)", |y, _| y.qd[3]).unit("rad/s").depends_on(&[]).initial_depends_on(VELOCITY);
    d.output("x", 1, "End-effector x (tip of link 3; base joints at (-c/2, 0) and (c/2, 0))", |y, _| y.ee[0]).unit("m").depends_on(&[]).initial_depends_on(GEOMETRY);
    d.output("y", 1, "End-effector y (up, against gravity)", |y, _| y.ee[1]).unit("m").depends_on(&[]).initial_depends_on(GEOMETRY);
    d.output("phi_norm", 1, "Constraint residual |phi(q')| of the loop-closure equations (2.6)", |y, _| y.phi_norm).unit("m").depends_on(&[]).initial_depends_on(GEOMETRY);
    d.output("energy", 1, "Mechanical energy T + V", |y, _| y.energy).unit("J").depends_on(&[]);
    d.output("singularity", 1, "Singularity measure sin(q1+q3-q2-q4) (0 on the singular set of the reduced model)", |y, _| y.singularity).unit("1").depends_on(&[]).initial_depends_on(GEOMETRY);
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
    d.local("der(q{i})", 1..=2, "Time derivative of q{i} (a state derivative of Model Exchange)", |y, i| y.der_q[i]).unit("rad/s").derivative_of("q{i}").depends_on(&["dq{i}"]);
    d.local("der(q{i})", 3..=4, "Time derivative of q{i}", |y, i| y.der_q[i]).unit("rad/s");
    d.local("der(dq{i})", 1..=2, "Angular acceleration of joint {i} (time derivative of dq{i}; a state derivative of Model Exchange)", |y, i| y.qdd[i]).unit("rad/s2").derivative_of("dq{i}").depends_on(DERIVATIVE_DEPS);
    d.local("der(dq{i})", 3..=4, "Angular acceleration of joint {i} (time derivative of dq{i})", |y, i| y.qdd[i]).unit("rad/s2");
    d.local("lambda1", 1, "Lagrange multiplier of the x loop-closure constraint (DAE formulations; 0 for the reduced ODE)", |y, _| y.lambda[0]).unit("N");
    d.local("lambda2", 1, "Lagrange multiplier of the y loop-closure constraint (DAE formulations; 0 for the reduced ODE)", |y, _| y.lambda[1]).unit("N");
    d.local("mu{i}", 2, "GGL stabilisation multiplier {i} (formulation 1 only; 0 on the exact solution)", |y, i| y.mu[i]);
    d.local("phi_dot_norm", 1, "Velocity-constraint residual |Phi_q' dq'|", |y, _| y.phi_dot_norm).unit("m/s");
    d.local("plant_time", 1, "The integrator's own time (starts at 0 at initialization)", |y, _| y.t).unit("s");
    d.param_enum("formulation", "Model Exchange integrates the reduced ODE: it needs formulation = 3; the DAE formulations 1 and 2 are co-simulation only", |c| &mut c.plant.formulation, FORMULATIONS);
    d.param("friction_coulomb{i}", 4, "Coulomb friction torque of joint {i} (1, 2: at the gear output shaft; 3, 4: elbow bearings, on the relative angle); 0 = off", |c, i| &mut c.plant.drive.friction.coulomb[i]).unit("N.m").range(0.0, 100.0);
    d.param("friction_viscous{i}", 4, "Viscous friction coefficient of joint {i}; 0 = off", |c, i| &mut c.plant.drive.friction.viscous[i]).unit("N.m.s/rad").range(0.0, 100.0);
    d.param("friction_stribeck{i}", 4, "Stribeck (static excess) friction torque of joint {i}: breakaway torque = friction_coulomb{i} + friction_stribeck{i}; 0 = off", |c, i| &mut c.plant.drive.friction.stribeck[i]).unit("N.m").range(0.0, 100.0);
    d.param("friction_stribeck_velocity", 1, "Stribeck velocity: the static excess decays as exp(-(w/friction_stribeck_velocity)^2)", |c, _| &mut c.plant.drive.friction.stribeck_velocity).unit("rad/s").range(1e-6, 100.0);
    d.param("friction_velocity_scale", 1, "Regularisation width w_s of the Coulomb law, sgn(w) ~ w/sqrt(w^2 + w_s^2) (event free)", |c, _| &mut c.plant.drive.friction.velocity_scale).unit("rad/s").range(1e-6, 10.0);
    d.param("backlash{i}", 2, "Total gear play between motor {i} and link {i}, at the link; > 0 adds the motor-side states (co-simulation only: Model Exchange refuses it); 0 = rigid gear", |c, i| &mut c.plant.drive.gear.backlash[i]).unit("rad").range(0.0, 0.5);
    d.param("gear_stiffness", 1, "Tooth contact stiffness of the gears outside the play (used when a backlash is > 0)", |c, _| &mut c.plant.drive.gear.stiffness).unit("N.m/rad").range(0.0, 1e7);
    d.param("gear_damping", 1, "Tooth contact damping of the gears (never pulls at separation; used when a backlash is > 0)", |c, _| &mut c.plant.drive.gear.damping).unit("N.m.s/rad").range(0.0, 1e5);
    d.param("motor_inertia{i}", 2, "Motor-side inertia of drive {i} reflected to the link side, G^2 J_rotor (used when a backlash is > 0)", |c, i| &mut c.plant.drive.gear.motor_inertia[i]).unit("kg.m2").range(0.0, 100.0);
    d.output("motor_angle{i}", 2, "Motor-side angle of drive {i} at the link side, what a motor-shaft encoder measures (the link angle q{i} without backlash)", |y, i| y.motor_q[i]).unit("rad").depends_on(&[]).initial_depends_on(&["q{i}"]);
    d.output("motor_rate{i}", 2, "Motor-side angular velocity of drive {i} at the link side, the rate of the back EMF (5.2) (dq{i} without backlash)", |y, i| y.motor_qd[i]).unit("rad/s").depends_on(&[]).initial_depends_on(&["dq{i}"]);
    d.local("singularity_margin", 1, "|sin(q1+q3-q2-q4)| - singularity_threshold: the event indicator of Model Exchange (the reduced ODE stops where it reaches 0)", |y, _| y.margin).unit("1");
    d
}

const DESCRIPTION: &str = "Planar five-bar parallel robot (2 actuated, 2 passive joints): the DAE (2.1)-(2.2) of the thesis \
                          'Adaptive Control of A Parallel Robot Via Backstepping Technique', solved by SUNDIALS IDA \
                          (GGL or index 1) or reduced to the ODE (2.8)-(2.10) and solved by ARKODE (explicit Runge-Kutta).";

const DOC: &str = "<h2>Equations and their sources in the thesis</h2>
<ul>
<li>Link parameters: Table 2-1; base distance c = 0.4240 m (sections 2.1, 5.1); lumped parameters Theta (section 2.1), with the end-effector load added to theta1, theta3, theta5, theta7, theta9.</li>
<li>Unreduced model: D'(q') q'' + C'(q', q'') q' + g'(q') = u' + Phi_q'^T lambda (2.1)-(2.2) with the loop-closure constraints phi(q') = 0 (2.6).</li>
<li>formulation = 1: Gear-Gupta-Leimkuhler stabilised index-2 form (q', v, lambda, mu), SUNDIALS IDA. Default.</li>
<li>formulation = 2: index-1 form (acceleration-level constraint), SUNDIALS IDA; phi drifts slowly.</li>
<li>formulation = 3: the reduced ODE (2.8)-(2.17) in (q1, q2), SUNDIALS ARKODE (explicit Runge-Kutta, Dormand-Prince 5(4)); q3, q4 = sigma(q) (2.10), dq3, dq4 = rho dq (2.14); it stops with fmi2Discard at the singular set sin(q1+q3-q2-q4) = 0.</li>
<li>Initial state: q1, q2, dq1, dq2 from the start values (default Configuration 1, Fig. 3-1, at rest); q3, q4 and their rates are computed at initialization in the assembly mode of Configuration 1.</li>
</ul>
<p>Model Exchange: the continuous states are those of the reduced ODE, x = (q1, q2, dq1, dq2), with derivatives der(q1), der(q2), der(dq1), der(dq2); it needs formulation = 3 (the DAE formulations 1 and 2 are co-simulation only, and a Model Exchange instance refuses them at initialization with the reason). The event indicator is singularity_margin = |sin(q1+q3-q2-q4)| - singularity_threshold: at its zero the importer's solver stops and the FMU requests terminateSimulation, because only the DAE formulations (co-simulation) can pass through the singular set. rtol and atol are the co-simulation integrator's; in Model Exchange the importer's solver sets the tolerance.</p>
<p>Inputs tau1, tau2 are held constant over each communication step (zero-order hold); the integrator is re-initialised at every communication point, so FMU states restore bit-identically. Outputs do not depend directly on the inputs at a communication point.</p>";

fn declared() -> &'static (Decl, ModelSpec) {
    static D: OnceLock<(Decl, ModelSpec)> = OnceLock::new();
    D.get_or_init(|| {
        let mut h = fivebar_fmi2::header!("ParallelRobot", DESCRIPTION, DOC);
        h.model_exchange = Some(ModelExchange {
            states: STATES.iter().map(|s| s.to_string()).collect(),
            event_indicators: vec!["singularity_margin".into()],
            provides_directional_derivative: true,
        });
        declare().finish(h)
    })
}

pub fn spec() -> &'static ModelSpec {
    &declared().1
}

/// The typed configuration from the variable values.
pub fn config_from(v: &Values) -> Result<RobotStart, ModelError> {
    declared().0.config(v)
}

/// Loop-closure residual a restored DAE state may have, relative to a1 + a2 + a3 + a4.
pub const LOOP_CLOSURE_TOLERANCE: f64 = 1e-3;

/// The plant of a co-simulation instance (any formulation, its own integrator) or of a Model
/// Exchange one (the reduced ODE's equations; the importer integrates).
pub struct ParallelRobot {
    engine: Engine,
}

enum Engine {
    Cs(Box<dyn Plant>),
    Me(Box<ContinuousRobot>),
}

/// Writes the outputs of `out` with the event indicator of `cfg`'s threshold.
pub(crate) fn write_report(out: PlantOutput, threshold: f64, values: &mut Values) {
    declared().0.write(&RobotReport::new(out, threshold), values);
}

/// The joint torques of the inputs in `values`.
pub(crate) fn torques(values: &Values) -> Vec2 {
    declared().0.inputs(values).tau
}

fn plant_error(e: PlantError) -> ModelError {
    match e {
        PlantError::Singular { .. } | PlantError::Solver { .. } => ModelError::discard(e.to_string()),
        _ => ModelError::error(e.to_string()),
    }
}

impl Model for ParallelRobot {
    type Snapshot = PlantSnapshot;

    fn spec() -> &'static ModelSpec {
        spec()
    }

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let RobotStart { plant: cfg, q0, qd0 } = config_from(values)?;
        // Consistent initial values need q̇' = ρ q̇ (2.9), and ρ (2.14) does not exist on the
        // singular set: refuse a start there for every formulation (the DAE could integrate
        // through the set, but not start on it with defined passive rates).
        if let Ok(qp) = cfg.params.geometry().sigma(&q0) {
            let s = cfg.params.geometry().singularity(&qp);
            if s.abs() < cfg.singularity_threshold {
                return Err(ModelError::error(format!(
                    "cannot initialize at q1 = {}, q2 = {} rad: the configuration is singular, |sin(q1+q3-q2-q4)| = {:.3e} < singularity_threshold = {:.1e}, so the passive joint rates dq3, dq4 = rho * (dq1, dq2) are undefined; start away from the singular set",
                    q0[0], q0[1], s.abs(), cfg.singularity_threshold
                )));
            }
        }
        let failed = |e: &dyn std::fmt::Display| {
            ModelError::error(format!(
                "cannot initialize at q1 = {}, q2 = {} rad, dq1 = {}, dq2 = {} rad/s: {e}",
                q0[0], q0[1], qd0[0], qd0[1]
            ))
        };
        if exp.model_exchange {
            let robot = ContinuousRobot::new(cfg, q0, qd0, torques(values), exp.start_time).map_err(|e| match e {
                crate::robot_me::InitError::Refused(m) => m,
                crate::robot_me::InitError::Plant(e) => failed(&e),
            })?;
            let mut m = ParallelRobot { engine: Engine::Me(Box::new(robot)) };
            m.calculate(values, exp.start_time)?;
            return Ok(m);
        }
        let plant = new_plant(cfg, q0, qd0).map_err(|e| failed(&e))?;
        write_report(plant.output(), cfg.singularity_threshold, values);
        Ok(ParallelRobot { engine: Engine::Cs(plant) })
    }

    /// Model Exchange: the outputs at the importer's (t, x) and the inputs; co-simulation: none
    /// (no output depends directly on the inputs).
    fn calculate(&mut self, values: &mut Values, t: f64) -> Result<(), ModelError> {
        match &mut self.engine {
            Engine::Cs(_) => Ok(()),
            Engine::Me(r) => r.write_outputs(values, t),
        }
    }

    fn do_step(&mut self, values: &mut Values, _t: f64, h: f64) -> Result<(), ModelError> {
        let plant = match &mut self.engine {
            Engine::Cs(p) => p,
            Engine::Me(_) => {
                return Err(ModelError::error(
                    "a Model Exchange instance does not step: the importer integrates its states",
                ))
            }
        };
        plant.step(torques(values), h).map_err(plant_error)?;
        write_report(plant.output(), plant.config().singularity_threshold, values);
        Ok(())
    }

    fn snapshot(&self) -> PlantSnapshot {
        match &self.engine {
            Engine::Cs(p) => p.snapshot(),
            Engine::Me(r) => r.snapshot(),
        }
    }

    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), ModelError> {
        match &mut self.engine {
            Engine::Cs(p) => p.restore(s).map_err(|e| ModelError::error(e.to_string())),
            Engine::Me(r) => r.restore(s),
        }
    }

    fn continuous(&mut self) -> Option<&mut dyn ContinuousModel> {
        match &mut self.engine {
            Engine::Cs(_) => None,
            Engine::Me(r) => Some(r.as_mut()),
        }
    }

    fn validate(init: &Values, s: &PlantSnapshot) -> Result<(), ModelError> {
        let cfg = config_from(init)?.plant;
        // Unknowns: GGL (q', v, lambda, mu) 12, index 1 (q', v, lambda) 10, reduced ODE (q, dq) 4.
        // Gear play adds the motor-side (theta_m1, theta_m2, omega_m1, omega_m2).
        let n = match cfg.formulation {
            Formulation::Ggl => 12,
            Formulation::Index1 => 10,
            Formulation::ReducedOde => 4,
        } + if cfg.drive.gear.is_active() { 4 } else { 0 };
        if s.formulation != cfg.formulation || s.len != n {
            return Err(ModelError::error(format!(
                "the plant snapshot is of formulation {:?} with {} unknowns, the parameter formulation says {:?} with {n}",
                s.formulation, s.len, cfg.formulation
            )));
        }
        if !(s.t.is_finite() && s.y.iter().chain(&s.yp).all(|x| x.is_finite())) {
            return Err(ModelError::error("the plant snapshot holds non-finite values"));
        }
        if cfg.formulation != Formulation::ReducedOde {
            let phi = cfg.params.geometry().phi(&Vec4::new(s.y[0], s.y[1], s.y[2], s.y[3])).norm();
            let tol = LOOP_CLOSURE_TOLERANCE * cfg.params.a.iter().sum::<f64>();
            if phi.is_nan() || phi > tol {
                return Err(ModelError::error(format!(
                    "the plant snapshot violates the loop closure (2.6): |phi(q')| = {phi:e} m > {tol:e} m at q' = ({}, {}, {}, {}) rad",
                    s.y[0], s.y[1], s.y[2], s.y[3]
                )));
            }
        }
        Ok(())
    }
}

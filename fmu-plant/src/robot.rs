//! The `ParallelRobot` FMU: the five-bar plant of `fivebar_core::plant` (GGL index-2 DAE or
//! index-1 DAE by IDA, or the reduced ODE by ARKODE (explicit Runge-Kutta)) under zero-order-hold joint torques.

use std::f64::consts::FRAC_PI_2;
use std::sync::OnceLock;

use fivebar_core::physics::{RobotParams, Vec2};
use fivebar_core::plant::{new_plant, Formulation, Plant, PlantConfig, PlantError, PlantSnapshot};
use fivebar_fmi2::{Experiment, Model, ModelError, ModelSpec, Values};
use model_description::{CoSimFlags, DefaultExperiment, ModelInfo, Start, Variable};

/// Real value references.
pub mod vr {
    fivebar_fmi2::vrs!(
        TAU1,
        TAU2,
        Q1,
        Q2,
        Q3,
        Q4,
        DQ1,
        DQ2,
        DQ3,
        DQ4,
        X,
        Y,
        PHI_NORM,
        ENERGY,
        SINGULARITY,
        M1,
        M2,
        M3,
        M4,
        A1,
        A2,
        A3,
        A4,
        L1,
        L2,
        L3,
        L4,
        I1,
        I2,
        I3,
        I4,
        C,
        G,
        LOAD_MASS,
        RTOL,
        ATOL,
        SINGULARITY_THRESHOLD,
        DER_Q1,
        DER_Q2,
        DER_Q3,
        DER_Q4,
        DER_DQ1,
        DER_DQ2,
        DER_DQ3,
        DER_DQ4,
        LAMBDA1,
        LAMBDA2,
        MU1,
        MU2,
        PHI_DOT_NORM,
        TIME_PLANT,
    );
    /// Integer value references.
    pub const FORMULATION: u32 = 0;
}

const GEOMETRY_DEPS: &[&str] = &["q1", "q2", "a1", "a2", "a3", "a4", "c"];
const VELOCITY_DEPS: &[&str] = &["q1", "q2", "dq1", "dq2", "a1", "a2", "a3", "a4", "c"];

fn table() -> ModelInfo {
    use vr::*;
    let p = RobotParams::thesis();
    let d = PlantConfig::default();
    let r = |name: &str, vr: u32, desc: &str| Variable::real(name, vr, desc);
    let mut v = vec![
        r("tau1", TAU1, "Joint torque of motor 1 on link 1, held over the step (N.m)")
            .input(Start::Real(0.0))
            .unit("N.m"),
        r("tau2", TAU2, "Joint torque of motor 2 on link 2, held over the step (N.m)")
            .input(Start::Real(0.0))
            .unit("N.m"),
        r("q1", Q1, "Angle of link 1 from the x axis; its start value is the initial angle (Configuration 1: pi/2)")
            .output()
            .exact(Start::Real(FRAC_PI_2))
            .unit("rad")
            .depends_on(&[]),
        r("q2", Q2, "Angle of link 2 from the x axis; its start value is the initial angle (Configuration 1: pi/2)")
            .output()
            .exact(Start::Real(FRAC_PI_2))
            .unit("rad")
            .depends_on(&[]),
        r("q3", Q3, "Angle of link 3 relative to link 1 (passive; initially sigma(q1, q2), eq. 2.10)")
            .output()
            .unit("rad")
            .depends_on(&[])
            .initial_depends_on(GEOMETRY_DEPS),
        r("q4", Q4, "Angle of link 4 relative to link 2 (passive; initially sigma(q1, q2), eq. 2.10)")
            .output()
            .unit("rad")
            .depends_on(&[])
            .initial_depends_on(GEOMETRY_DEPS),
        r("dq1", DQ1, "Angular velocity of link 1; its start value is the initial rate")
            .output()
            .exact(Start::Real(0.0))
            .unit("rad/s")
            .depends_on(&[]),
        r("dq2", DQ2, "Angular velocity of link 2; its start value is the initial rate")
            .output()
            .exact(Start::Real(0.0))
            .unit("rad/s")
            .depends_on(&[]),
        r("dq3", DQ3, "Relative angular velocity of link 3 (initially rho * dq, eq. 2.14)")
            .output()
            .unit("rad/s")
            .depends_on(&[])
            .initial_depends_on(VELOCITY_DEPS),
        r("dq4", DQ4, "Relative angular velocity of link 4 (initially rho * dq, eq. 2.14)")
            .output()
            .unit("rad/s")
            .depends_on(&[])
            .initial_depends_on(VELOCITY_DEPS),
        r("x", X, "End-effector x (tip of link 3; base joints at (-c/2, 0) and (c/2, 0))")
            .output()
            .unit("m")
            .depends_on(&[])
            .initial_depends_on(GEOMETRY_DEPS),
        r("y", Y, "End-effector y (up, against gravity)")
            .output()
            .unit("m")
            .depends_on(&[])
            .initial_depends_on(GEOMETRY_DEPS),
        r("phi_norm", PHI_NORM, "Constraint residual |phi(q')| of the loop-closure equations (2.6)")
            .output()
            .unit("m")
            .depends_on(&[])
            .initial_depends_on(GEOMETRY_DEPS),
        r("energy", ENERGY, "Mechanical energy T + V").output().unit("J").depends_on(&[]),
        r(
            "singularity",
            SINGULARITY,
            "Singularity measure sin(q1+q3-q2-q4) (0 on the singular set of the reduced model)",
        )
        .output()
        .unit("1")
        .depends_on(&[])
        .initial_depends_on(GEOMETRY_DEPS),
    ];
    let names = ["m", "a", "l", "I"];
    let descs = [
        "Mass of link {i} (Table 2-1)",
        "Length of link {i} (Table 2-1)",
        "Distance from the lower joint of link {i} to its centre of mass (Table 2-1)",
        "Moment of inertia of link {i} about its centre of mass (Table 2-1)",
    ];
    let units = ["kg", "m", "m", "kg.m2"];
    let values = [p.m, p.a, p.l, p.inertia];
    let base = [M1, A1, L1, I1];
    #[allow(clippy::needless_range_loop)]
    for k in 0..4 {
        for i in 0..4 {
            let name = format!("{}{}", names[k], i + 1);
            let desc = descs[k].replace("{i}", &(i + 1).to_string());
            v.push(r(&name, base[k] + i as u32, &desc).parameter(Start::Real(values[k][i])).unit(units[k]).min(0.0));
        }
    }
    v.extend([
        r("c", C, "Distance between the two motor shafts (section 2.1)").parameter(Start::Real(p.c)).unit("m").min(0.0),
        r("g", G, "Gravitational acceleration").parameter(Start::Real(p.g)).unit("m/s2").min(0.0),
        r("load_mass", LOAD_MASS, "Point mass at the end effector (chapter 5: 0.1, 0.161, 0.261 kg)")
            .parameter(Start::Real(p.load_mass))
            .unit("kg")
            .min(0.0),
        r("rtol", RTOL, "Relative tolerance of IDA/ARKODE").parameter(Start::Real(d.rtol)).unit("1").min(0.0).max(1.0),
        r("atol", ATOL, "Absolute tolerance of IDA/ARKODE").parameter(Start::Real(d.atol)).unit("1").min(0.0),
        r(
            "singularity_threshold",
            SINGULARITY_THRESHOLD,
            "The reduced ODE (formulation 3) stops with fmi2Discard when |sin(q1+q3-q2-q4)| falls below this",
        )
        .parameter(Start::Real(d.singularity_threshold))
        .unit("1")
        .min(0.0)
        .max(1.0),
    ]);
    for i in 0..4 {
        let n = i + 1;
        v.push(
            r(&format!("der(q{n})"), DER_Q1 + i as u32, &format!("Time derivative of q{n}"))
                .unit("rad/s")
                .derivative_of(&format!("q{n}")),
        );
    }
    for i in 0..4 {
        let n = i + 1;
        v.push(
            r(
                &format!("der(dq{n})"),
                DER_DQ1 + i as u32,
                &format!("Angular acceleration of joint {n} (time derivative of dq{n})"),
            )
            .unit("rad/s2")
            .derivative_of(&format!("dq{n}")),
        );
    }
    v.extend([
        r(
            "lambda1",
            LAMBDA1,
            "Lagrange multiplier of the x loop-closure constraint (DAE formulations; 0 for the reduced ODE)",
        )
        .unit("N"),
        r(
            "lambda2",
            LAMBDA2,
            "Lagrange multiplier of the y loop-closure constraint (DAE formulations; 0 for the reduced ODE)",
        )
        .unit("N"),
        r("mu1", MU1, "GGL stabilisation multiplier 1 (formulation 1 only; 0 on the exact solution)"),
        r("mu2", MU2, "GGL stabilisation multiplier 2 (formulation 1 only; 0 on the exact solution)"),
        r("phi_dot_norm", PHI_DOT_NORM, "Velocity-constraint residual |Phi_q' dq'|").unit("m/s"),
        r("plant_time", TIME_PLANT, "The integrator's own time (starts at 0 at initialization)").unit("s"),
    ]);
    v.push(
        Variable::integer(
            "formulation",
            vr::FORMULATION,
            "1 = GGL stabilised index-2 DAE (IDA), 2 = index-1 DAE (IDA), 3 = reduced ODE (ARKODE)",
        )
        .parameter(Start::Integer(1))
        .min(1.0)
        .max(3.0),
    );
    ModelInfo {
        model_identifier: "ParallelRobot",
        description:
            "Planar five-bar parallel robot (2 actuated, 2 passive joints): the DAE (2.1)-(2.2) of the thesis \
                      'Adaptive Control of A Parallel Robot Via Backstepping Technique', solved by SUNDIALS IDA \
                      (GGL or index 1) or reduced to the ODE (2.8)-(2.10) and solved by ARKODE (explicit Runge-Kutta)."
                .into(),
        version: env!("CARGO_PKG_VERSION"),
        generation_tool: format!("fivebar fmu-plant {}", env!("CARGO_PKG_VERSION")),
        variables: v,
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 10.0, tolerance: None, step_size: 0.8e-3 },
        cosim: CoSimFlags::default(),
        documentation_html: DOC.into(),
    }
}

const DOC: &str = "<h2>Equations and their sources in the thesis</h2>
<ul>
<li>Link parameters: Table 2-1; base distance c = 0.4240 m (sections 2.1, 5.1); lumped parameters Theta (section 2.1), with the end-effector load added to theta1, theta3, theta5, theta7, theta9.</li>
<li>Unreduced model: D'(q') q'' + C'(q', q'') q' + g'(q') = u' + Phi_q'^T lambda (2.1)-(2.2) with the loop-closure constraints phi(q') = 0 (2.6).</li>
<li>formulation = 1: Gear-Gupta-Leimkuhler stabilised index-2 form (q', v, lambda, mu), SUNDIALS IDA. Default.</li>
<li>formulation = 2: index-1 form (acceleration-level constraint), SUNDIALS IDA; phi drifts slowly.</li>
<li>formulation = 3: the reduced ODE (2.8)-(2.17) in (q1, q2), SUNDIALS ARKODE (explicit Runge-Kutta, Dormand-Prince 5(4)); q3, q4 = sigma(q) (2.10), dq3, dq4 = rho dq (2.14); it stops with fmi2Discard at the singular set sin(q1+q3-q2-q4) = 0.</li>
<li>Initial state: q1, q2, dq1, dq2 from the start values (default Configuration 1, Fig. 3-1, at rest); q3, q4 and their rates are computed at initialization in the assembly mode of Configuration 1.</li>
</ul>
<p>Inputs tau1, tau2 are held constant over each communication step (zero-order hold); the integrator is re-initialised at every communication point, so FMU states restore bit-identically. Outputs do not depend directly on the inputs at a communication point.</p>";

pub fn spec() -> &'static ModelSpec {
    static SPEC: OnceLock<ModelSpec> = OnceLock::new();
    SPEC.get_or_init(|| ModelSpec::new(table()))
}

pub struct ParallelRobot {
    plant: Box<dyn Plant>,
}

fn plant_error(e: PlantError) -> ModelError {
    match e {
        PlantError::Singular { .. } | PlantError::Solver { .. } => ModelError::discard(e.to_string()),
        _ => ModelError::error(e.to_string()),
    }
}

impl ParallelRobot {
    fn write_outputs(&self, v: &mut Values) {
        use vr::*;
        let y = self.plant.output();
        let r = &mut v.r;
        for i in 0..4 {
            r[(Q1 + i as u32) as usize] = y.q[i];
            r[(DQ1 + i as u32) as usize] = y.qd[i];
        }
        r[X as usize] = y.ee[0];
        r[Y as usize] = y.ee[1];
        r[PHI_NORM as usize] = y.phi_norm;
        r[PHI_DOT_NORM as usize] = y.phi_dot_norm;
        r[ENERGY as usize] = y.energy;
        r[SINGULARITY as usize] = y.singularity;
        r[TIME_PLANT as usize] = y.t;
        for i in 0..4 {
            r[(DER_Q1 + i as u32) as usize] = y.der_q[i];
            r[(DER_DQ1 + i as u32) as usize] = y.qdd[i];
        }
        r[LAMBDA1 as usize] = y.lambda[0];
        r[LAMBDA2 as usize] = y.lambda[1];
        r[MU1 as usize] = y.mu[0];
        r[MU2 as usize] = y.mu[1];
    }
}

/// The plant configuration from the parameter values.
pub fn config_from(v: &Values) -> Result<PlantConfig, ModelError> {
    use vr::*;
    let r = &v.r;
    let code = v.i[FORMULATION as usize];
    let formulation = Formulation::from_code(code).ok_or_else(|| {
        ModelError::error(format!(
            "parameter formulation = {code} is not 1 (GGL DAE), 2 (index-1 DAE) or 3 (reduced ODE)"
        ))
    })?;
    let a4 = |b: u32| [r[b as usize], r[b as usize + 1], r[b as usize + 2], r[b as usize + 3]];
    let params = RobotParams {
        m: a4(M1),
        a: a4(A1),
        l: a4(L1),
        inertia: a4(I1),
        c: r[C as usize],
        g: r[G as usize],
        load_mass: r[LOAD_MASS as usize],
    };
    Ok(PlantConfig {
        params,
        formulation,
        rtol: r[RTOL as usize],
        atol: r[ATOL as usize],
        singularity_threshold: r[SINGULARITY_THRESHOLD as usize],
    })
}

impl Model for ParallelRobot {
    type Snapshot = PlantSnapshot;

    fn spec() -> &'static ModelSpec {
        spec()
    }

    fn initialize(values: &mut Values, _exp: &Experiment) -> Result<Self, ModelError> {
        use vr::*;
        let cfg = config_from(values)?;
        let q0 = Vec2::new(values.r[Q1 as usize], values.r[Q2 as usize]);
        let qd0 = Vec2::new(values.r[DQ1 as usize], values.r[DQ2 as usize]);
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
        let plant = new_plant(cfg, q0, qd0).map_err(|e| {
            ModelError::error(format!(
                "cannot initialize at q1 = {}, q2 = {} rad, dq1 = {}, dq2 = {} rad/s: {e}",
                q0[0], q0[1], qd0[0], qd0[1]
            ))
        })?;
        let m = ParallelRobot { plant };
        m.write_outputs(values);
        Ok(m)
    }

    fn do_step(&mut self, values: &mut Values, _t: f64, h: f64) -> Result<(), ModelError> {
        use vr::*;
        let u = Vec2::new(values.r[TAU1 as usize], values.r[TAU2 as usize]);
        self.plant.step(u, h).map_err(plant_error)?;
        self.write_outputs(values);
        Ok(())
    }

    fn snapshot(&self) -> PlantSnapshot {
        self.plant.snapshot()
    }

    fn restore(&mut self, s: &PlantSnapshot) -> Result<(), ModelError> {
        self.plant.restore(s).map_err(|e| ModelError::error(e.to_string()))
    }
}

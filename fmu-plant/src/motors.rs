//! The `DCMotors` FMU: the DC gear-motor pair of section 5.1, eq. (5.2), from
//! `fivebar_core::plant::motor`, with its optional inductance, friction and backlash dead zone.

use std::sync::OnceLock;

use fivebar_core::physics::Vec2;
use fivebar_core::plant::motor::{DcMotors as Motors, MotorConfig, MotorConstants};
use fivebar_fmi2::{Experiment, Model, ModelError, ModelSpec, Values};
use model_description::{CoSimFlags, DefaultExperiment, ModelInfo, Start, Variable};

pub mod vr {
    fivebar_fmi2::vrs!(
        VA1,
        VA2,
        W1,
        W2,
        TAU1,
        TAU2,
        I1,
        I2,
        G,
        KT,
        KE,
        R,
        L,
        VMAX,
        OUTPUT_STEP,
        B1,
        B2,
        FC1,
        FC2,
        W_C,
        V_PLUS1,
        V_PLUS2,
        V_MINUS1,
        V_MINUS2,
        VA_EFF1,
        VA_EFF2,
    );
    /// Boolean value references.
    pub const BACKLASH: u32 = 0;
}

fn table() -> ModelInfo {
    use vr::*;
    let k = MotorConstants::default();
    let c = MotorConfig::default();
    let r = |name: &str, vr: u32, desc: &str| Variable::real(name, vr, desc);
    let p = |name: &str, vr: u32, desc: &str, x: f64, unit: &'static str| {
        r(name, vr, desc).parameter(Start::Real(x)).unit(unit)
    };
    let variables = vec![
        r("Va1", VA1, "Armature voltage command of motor 1 (saturated at +-Vmax inside)")
            .input(Start::Real(0.0))
            .unit("V"),
        r("Va2", VA2, "Armature voltage command of motor 2 (saturated at +-Vmax inside)")
            .input(Start::Real(0.0))
            .unit("V"),
        r("w1", W1, "Angular velocity of link 1 (the gear output shaft)").input(Start::Real(0.0)).unit("rad/s"),
        r("w2", W2, "Angular velocity of link 2 (the gear output shaft)").input(Start::Real(0.0)).unit("rad/s"),
        r("tau1", TAU1, "Joint torque of motor 1, eq. (5.2): G Kt/R (Va1 - Ke G w1) (minus friction)")
            .output()
            .unit("N.m")
            .depends_on(&["Va1", "w1"])
            .initial_depends_on(&[
                "Va1",
                "w1",
                "G",
                "Kt",
                "Ke",
                "R",
                "L",
                "Vmax",
                "output_step",
                "b1",
                "Fc1",
                "w_c",
                "backlash",
                "v_plus1",
                "v_minus1",
            ]),
        r("tau2", TAU2, "Joint torque of motor 2, eq. (5.2): G Kt/R (Va2 - Ke G w2) (minus friction)")
            .output()
            .unit("N.m")
            .depends_on(&["Va2", "w2"])
            .initial_depends_on(&[
                "Va2",
                "w2",
                "G",
                "Kt",
                "Ke",
                "R",
                "L",
                "Vmax",
                "output_step",
                "b2",
                "Fc2",
                "w_c",
                "backlash",
                "v_plus2",
                "v_minus2",
            ]),
        r("i1", I1, "Armature current of motor 1 (for L > 0: the mean over the next output_step)")
            .output()
            .unit("A")
            .depends_on(&["Va1", "w1"])
            .initial_depends_on(&[
                "Va1",
                "w1",
                "G",
                "Ke",
                "R",
                "L",
                "Vmax",
                "output_step",
                "backlash",
                "v_plus1",
                "v_minus1",
            ]),
        r("i2", I2, "Armature current of motor 2 (for L > 0: the mean over the next output_step)")
            .output()
            .unit("A")
            .depends_on(&["Va2", "w2"])
            .initial_depends_on(&[
                "Va2",
                "w2",
                "G",
                "Ke",
                "R",
                "L",
                "Vmax",
                "output_step",
                "backlash",
                "v_plus2",
                "v_minus2",
            ]),
        p("G", G, "Gear ratio (section 5.1: 99)", k.g, "1").min(0.0),
        p("Kt", KT, "Torque constant (section 5.1)", k.kt, "N.m/A").min(0.0),
        p("Ke", KE, "Back-EMF constant (section 5.1)", k.ke, "V/(rad/s)").min(0.0),
        p("R", R, "Armature resistance (section 5.1)", k.r, "Ohm").min(0.0),
        p("L", L, "Armature inductance; 0 = the algebraic model (5.2) of the thesis", c.inductance, "H").min(0.0),
        p("Vmax", VMAX, "Driver voltage limit (section 5.1: 15 V)", k.vmax, "V").min(0.0),
        p(
            "output_step",
            OUTPUT_STEP,
            "For L > 0: the interval over which the output current is averaged (the communication step)",
            c.output_step,
            "s",
        )
        .min(0.0),
        p("b1", B1, "Viscous friction of joint 1 (not in the thesis; 0 = off)", c.viscous[0], "N.m.s/rad").min(0.0),
        p("b2", B2, "Viscous friction of joint 2 (not in the thesis; 0 = off)", c.viscous[1], "N.m.s/rad").min(0.0),
        p(
            "Fc1",
            FC1,
            "Coulomb friction of joint 1, smoothed by tanh(w/w_c) (not in the thesis; 0 = off)",
            c.coulomb[0],
            "N.m",
        )
        .min(0.0),
        p(
            "Fc2",
            FC2,
            "Coulomb friction of joint 2, smoothed by tanh(w/w_c) (not in the thesis; 0 = off)",
            c.coulomb[1],
            "N.m",
        )
        .min(0.0),
        p("w_c", W_C, "Smoothing speed of the Coulomb friction", c.coulomb_smoothing, "rad/s").min(0.0),
        p(
            "v_plus1",
            V_PLUS1,
            "Backlash dead zone of motor 1: upper edge (section 5.1 compensation: +0.05 V)",
            c.backlash_v_plus[0],
            "V",
        ),
        p(
            "v_plus2",
            V_PLUS2,
            "Backlash dead zone of motor 2: upper edge (section 5.1 compensation: +0.35 V)",
            c.backlash_v_plus[1],
            "V",
        ),
        p(
            "v_minus1",
            V_MINUS1,
            "Backlash dead zone of motor 1: lower edge (section 5.1 compensation: -0.65 V)",
            c.backlash_v_minus[0],
            "V",
        ),
        p(
            "v_minus2",
            V_MINUS2,
            "Backlash dead zone of motor 2: lower edge (section 5.1 compensation: -0.65 V)",
            c.backlash_v_minus[1],
            "V",
        ),
        r("Va_eff1", VA_EFF1, "Voltage reaching armature 1 after saturation and the dead zone").unit("V"),
        r("Va_eff2", VA_EFF2, "Voltage reaching armature 2 after saturation and the dead zone").unit("V"),
        Variable::boolean(
            "backlash",
            BACKLASH,
            "Gear backlash modelled as a voltage dead zone [v_minus, v_plus] (off = the thesis's model)",
        )
        .parameter(Start::Boolean(c.backlash)),
    ];
    ModelInfo {
        model_identifier: "DCMotors",
        description:
            "The two DC gear-head motors of section 5.1: armature voltage and link speed to joint torque, eq. (5.2)"
                .into(),
        version: env!("CARGO_PKG_VERSION"),
        generation_tool: format!("fivebar fmu-plant {}", env!("CARGO_PKG_VERSION")),
        variables,
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 10.0, tolerance: None, step_size: 0.8e-3 },
        cosim: CoSimFlags::default(),
        documentation_html: DOC.into(),
    }
}

const DOC: &str = "<h2>Equations and their sources in the thesis</h2>
<ul>
<li>Torque of each motor, eq. (5.2): u_i = (G Kt / R) (Va_i - Ke G w_i), with G = 99, Kt = 0.02282 N.m/A, Ke = 0.02282 V/(rad/s), R = 0.640 Ohm (section 5.1). The driver limits |Va| to Vmax = 15 V (section 5.1).</li>
<li>Options beyond the thesis (its future work, section 6.2), all off by default: armature inductance L (L di/dt = Va - R i - Ke G w, integrated exactly over each step), viscous and Coulomb friction, gear backlash as a voltage dead zone, the model whose exact inverse is the compensation of section 5.1.</li>
</ul>
<p>The outputs depend directly on the inputs (direct feedthrough): set Va and w at a communication point, then read tau. For L = 0 the model is algebraic.</p>";

pub fn spec() -> &'static ModelSpec {
    static SPEC: OnceLock<ModelSpec> = OnceLock::new();
    SPEC.get_or_init(|| ModelSpec::new(table()))
}

pub struct DcMotorsFmu {
    motors: Motors,
}

fn inputs(v: &Values) -> (Vec2, Vec2) {
    use vr::*;
    let r = &v.r;
    (Vec2::new(r[VA1 as usize], r[VA2 as usize]), Vec2::new(r[W1 as usize], r[W2 as usize]))
}

impl DcMotorsFmu {
    fn write_outputs(&self, v: &mut Values) {
        use vr::*;
        let (va, w) = inputs(v);
        let o = self.motors.output(va, w);
        let r = &mut v.r;
        r[TAU1 as usize] = o.tau[0];
        r[TAU2 as usize] = o.tau[1];
        r[I1 as usize] = o.i[0];
        r[I2 as usize] = o.i[1];
        r[VA_EFF1 as usize] = o.va_effective[0];
        r[VA_EFF2 as usize] = o.va_effective[1];
    }
}

/// The motor configuration from the parameter values; every constant of (5.2) must be > 0.
pub fn config_from(v: &Values) -> Result<MotorConfig, ModelError> {
    use vr::*;
    let r = |k: u32| v.r[k as usize];
    let cfg = MotorConfig {
        constants: MotorConstants { g: r(G), kt: r(KT), ke: r(KE), r: r(R), vmax: r(VMAX) },
        inductance: r(L),
        output_step: r(OUTPUT_STEP),
        viscous: [r(B1), r(B2)],
        coulomb: [r(FC1), r(FC2)],
        coulomb_smoothing: r(W_C),
        backlash: v.b[BACKLASH as usize],
        backlash_v_plus: [r(V_PLUS1), r(V_PLUS2)],
        backlash_v_minus: [r(V_MINUS1), r(V_MINUS2)],
    };
    cfg.validate().map_err(|e| ModelError::error(e.to_string()))?;
    Ok(cfg)
}

impl Model for DcMotorsFmu {
    type Snapshot = Motors;

    fn spec() -> &'static ModelSpec {
        spec()
    }

    fn initialize(values: &mut Values, _exp: &Experiment) -> Result<Self, ModelError> {
        let mut motors = Motors::new(config_from(values)?);
        let (va, w) = inputs(values);
        motors.initialize(va, w);
        let m = DcMotorsFmu { motors };
        m.write_outputs(values);
        Ok(m)
    }

    fn calculate(&mut self, values: &mut Values, _t: f64) -> Result<(), ModelError> {
        self.write_outputs(values);
        Ok(())
    }

    fn do_step(&mut self, values: &mut Values, _t: f64, h: f64) -> Result<(), ModelError> {
        let (va, w) = inputs(values);
        self.motors.step(va, w, h);
        self.write_outputs(values);
        Ok(())
    }

    fn snapshot(&self) -> Motors {
        self.motors
    }

    fn restore(&mut self, s: &Motors) -> Result<(), ModelError> {
        self.motors = *s;
        Ok(())
    }
}

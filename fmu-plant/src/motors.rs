//! The `DCMotors` FMU: the DC gear-motor pair of section 5.1, eq. (5.2), from
//! `fivebar_core::plant::motor`, with its optional inductance, friction and backlash dead zone.

use std::sync::OnceLock;

use fivebar_core::physics::Vec2;
use fivebar_core::plant::motor::{DcMotors as Motors, MotorConfig, MotorOutput, MotorOutputMode};
use fivebar_fmi2::declare::Declaration;
use fivebar_fmi2::md::ModelExchange;
use fivebar_fmi2::{ContinuousModel, Directional, EventUpdate, Experiment, Model, ModelError, ModelSpec, Values};

/// The inputs held over a communication step: armature voltage commands (V) and link speeds (rad/s).
#[derive(Clone, Debug, Default)]
pub struct MotorInputs {
    pub va: Vec2,
    pub w: Vec2,
}

/// What the declaration writes: the motor outputs and the current derivatives (the state
/// derivatives of Model Exchange).
#[derive(Clone, Copy, Debug, Default)]
pub struct MotorReport {
    pub out: MotorOutput,
    /// di/dt (A/s) at the current state and inputs; 0 for L = 0.
    pub di: Vec2,
}

impl std::ops::Deref for MotorReport {
    type Target = MotorOutput;
    fn deref(&self) -> &MotorOutput {
        &self.out
    }
}

type Decl = Declaration<MotorConfig, MotorInputs, MotorReport>;

const TAU_INITIAL: &[&str] = &[
    "Va{i}",
    "w{i}",
    "G",
    "Kt",
    "Ke",
    "R",
    "L",
    "Vmax",
    "output_step",
    "b{i}",
    "Fc{i}",
    "w_c",
    "backlash",
    "v_plus{i}",
    "v_minus{i}",
];
const OUTPUT_MODES: &[(i32, MotorOutputMode, &str)] = &[
    (1, MotorOutputMode::Direct, "direct: from the inputs Va, w present at the communication point (direct feedthrough; eq. (5.2) for L = 0)"),
    (2, MotorOutputMode::State, "state: the armature current at the communication point (no direct feedthrough; for L = 0 the (5.2) current of the inputs held over the previous step)"),
];
const I_INITIAL: &[&str] =
    &["Va{i}", "w{i}", "G", "Ke", "R", "L", "Vmax", "output_step", "backlash", "v_plus{i}", "v_minus{i}"];

#[rustfmt::skip]
fn declare() -> Decl {
    let mut d: Decl = Declaration::new(MotorConfig::default(), MotorInputs::default());
    d.input("Va{i}", 2, "Armature voltage command of motor {i} (saturated at +-Vmax inside)", |u, i| &mut u.va[i]).unit("V").range(-1e9, 1e9);
    d.input("w{i}", 2, "Angular velocity of link {i} (the gear output shaft)", |u, i| &mut u.w[i]).unit("rad/s").range(-1e3, 1e3);
    d.output("tau{i}", 2, "Joint torque of motor {i}, eq. (5.2): G Kt/R (Va{i} - Ke G w{i}) (minus friction)", |y, i| y.tau[i]).unit("N.m").depends_on(&["Va{i}", "w{i}"]).initial_depends_on(TAU_INITIAL);
    d.output("i{i}", 2, "Armature current of motor {i} (for L > 0: the mean over the next output_step)", |y, i| y.i[i]).unit("A").depends_on(&["Va{i}", "w{i}"]).initial_depends_on(I_INITIAL);
    d.param("G", 1, "Gear ratio (section 5.1: 99)", |c, _| &mut c.constants.g).unit("1").range(0.0, 1e4);
    d.param("Kt", 1, "Torque constant (section 5.1)", |c, _| &mut c.constants.kt).unit("N.m/A").range(0.0, 10.0);
    d.param("Ke", 1, "Back-EMF constant (section 5.1)", |c, _| &mut c.constants.ke).unit("V/(rad/s)").range(0.0, 10.0);
    d.param("R", 1, "Armature resistance (section 5.1)", |c, _| &mut c.constants.r).unit("Ohm").range(0.0, 1e3);
    d.param("L", 1, "Armature inductance; 0 = the algebraic model (5.2) of the thesis", |c, _| &mut c.inductance).unit("H").range(0.0, 10.0);
    d.param("Vmax", 1, "Driver voltage limit (section 5.1: 15 V)", |c, _| &mut c.constants.vmax).unit("V").range(0.0, 1e9);
    d.param("output_step", 1, "For L > 0: the interval over which the output current is averaged (the communication step)", |c, _| &mut c.output_step).unit("s").range(0.0, 10.0);
    d.param("b{i}", 2, "Viscous friction of joint {i} (not in the thesis; 0 = off)", |c, i| &mut c.viscous[i]).unit("N.m.s/rad").range(0.0, 1e3);
    d.param("Fc{i}", 2, "Coulomb friction of joint {i}, smoothed by tanh(w/w_c) (not in the thesis; 0 = off)", |c, i| &mut c.coulomb[i]).unit("N.m").range(0.0, 1e3);
    d.param("w_c", 1, "Smoothing speed of the Coulomb friction", |c, _| &mut c.coulomb_smoothing).unit("rad/s").range(0.0, 1e3);
    d.param("v_plus1", 1, "Backlash dead zone of motor 1: upper edge (section 5.1 compensation: +0.05 V)", |c, _| &mut c.backlash_v_plus[0]).unit("V").range(-100.0, 100.0);
    d.param("v_plus2", 1, "Backlash dead zone of motor 2: upper edge (section 5.1 compensation: +0.35 V)", |c, _| &mut c.backlash_v_plus[1]).unit("V").range(-100.0, 100.0);
    d.param("v_minus{i}", 2, "Backlash dead zone of motor {i}: lower edge (section 5.1 compensation: -0.65 V)", |c, i| &mut c.backlash_v_minus[i]).unit("V").range(-100.0, 100.0);
    d.local("Va_eff{i}", 2, "Voltage reaching armature {i} after saturation and the dead zone", |y, i| y.va_effective[i]).unit("V");
    d.param("backlash", 1, "Gear backlash modelled as a voltage dead zone [v_minus, v_plus] (off = the thesis's model)", |c, _| &mut c.backlash);
    d.param_enum("output_mode", "What tau and i report at a communication point (ModelStructure declares the dependencies of mode 1)", |c| &mut c.output_mode, OUTPUT_MODES);
    d.local("der(i{i})", 2, "Time derivative of the armature current i{i}, (Va_eff{i} - R i{i} - Ke G w{i})/L (0 for L = 0): the state derivative of Model Exchange", |y, i| y.di[i]).unit("A/s").derivative_of("i{i}").depends_on(&["i{i}", "Va{i}", "w{i}"]);
    d
}

const DESCRIPTION: &str =
    "The two DC gear-head motors of section 5.1: armature voltage and link speed to joint torque, eq. (5.2)";

const DOC: &str = "<h2>Equations and their sources in the thesis</h2>
<ul>
<li>Torque of each motor, eq. (5.2): u_i = (G Kt / R) (Va_i - Ke G w_i), with G = 99, Kt = 0.02282 N.m/A, Ke = 0.02282 V/(rad/s), R = 0.640 Ohm (section 5.1). The driver limits |Va| to Vmax = 15 V (section 5.1).</li>
<li>Options beyond the thesis (its future work, section 6.2), all off by default: armature inductance L (L di/dt = Va - R i - Ke G w, integrated exactly over each step), viscous and Coulomb friction, gear backlash as a voltage dead zone, the model whose exact inverse is the compensation of section 5.1.</li>
</ul>
<p>output_mode = 1 (the default): the outputs depend directly on the inputs (direct feedthrough): set Va and w at a communication point, then read tau. For L = 0 the model is algebraic. output_mode = 2: tau = G Kt i(t_k) - friction, the armature current of the state at the communication point t_k (integrated exactly over each step with Va and w held; for L = 0 it is the (5.2) current of the inputs of the previous step): the outputs do not depend on the inputs set at t_k, so Gauss-Seidel and Jacobi masters give the same signals (the master-independent loop of docs/control.md). The ModelStructure declares the dependencies of mode 1 (FMI 2.0 has no structural parameters); in mode 2 they are absent, which is safe.</p>
<p>Model Exchange (needs L > 0): the continuous states are the armature currents i1, i2 with derivatives der(i1), der(i2) = (Va_eff - R i - Ke G w)/L; the outputs are those of the state at every instant, tau = G Kt i - b w - Fc tanh(w/w_c), so output_mode and output_step (communication-point conventions) do not apply. With L = 0 the model (5.2) is algebraic, has no state and its outputs are direct feedthrough of Va, w: a Model Exchange instance refuses L = 0 at initialization (use co-simulation, or L > 0).</p>";

fn declared() -> &'static (Decl, ModelSpec) {
    static D: OnceLock<(Decl, ModelSpec)> = OnceLock::new();
    D.get_or_init(|| {
        let mut h = fivebar_fmi2::header!("DCMotors", DESCRIPTION, DOC);
        h.model_exchange = Some(ModelExchange {
            states: vec!["i1".into(), "i2".into()],
            event_indicators: Vec::new(),
            provides_directional_derivative: true,
        });
        declare().finish(h)
    })
}

pub fn spec() -> &'static ModelSpec {
    &declared().1
}

pub struct DcMotorsFmu {
    motors: Motors,
    /// A Model Exchange instance: the currents are the importer's states.
    me: bool,
}

impl DcMotorsFmu {
    /// Co-simulation: the outputs of the output mode at the communication point; Model Exchange:
    /// those of the state at this instant (τ = G Kt i - friction). Both with di/dt.
    fn write_outputs(&self, v: &mut Values) {
        let d = &declared().0;
        let u = d.inputs(v);
        let s = self.motors.sensitivity(u.va, u.w);
        let out = if self.me {
            MotorOutput {
                tau: Vec2::from(s.tau),
                i: Vec2::from(s.current),
                va_effective: Vec2::from_fn(|m, _| self.motors.effective_voltage(u.va[m], m)),
            }
        } else {
            self.motors.output(u.va, u.w)
        };
        d.write(&MotorReport { out, di: Vec2::from(s.didt) }, v);
    }
}

/// The motor configuration from the parameter values, checked by [`MotorConfig::validate`]
/// (every constant of (5.2) > 0, a non-empty dead zone, ...).
pub fn config_from(v: &Values) -> Result<MotorConfig, ModelError> {
    let cfg = declared().0.config(v)?;
    cfg.validate().map_err(|e| ModelError::error(e.to_string()))?;
    Ok(cfg)
}

impl Model for DcMotorsFmu {
    type Snapshot = Motors;

    fn spec() -> &'static ModelSpec {
        spec()
    }

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let cfg = config_from(values)?;
        if exp.model_exchange && cfg.inductance <= 0.0 {
            return Err(ModelError::error(format!(
                "L = {} H: Model Exchange needs L > 0, where the armature currents i1, i2 are the continuous states (L di/dt = Va - R i - Ke G w); with L = 0 the motor (5.2) is algebraic, has no state and its outputs are direct feedthrough of Va, w. Set L > 0, or instantiate as co-simulation for L = 0",
                cfg.inductance
            )));
        }
        let mut motors = Motors::new(cfg);
        let u = declared().0.inputs(values);
        motors.initialize(u.va, u.w);
        let m = DcMotorsFmu { motors, me: exp.model_exchange };
        m.write_outputs(values);
        Ok(m)
    }

    fn calculate(&mut self, values: &mut Values, _t: f64) -> Result<(), ModelError> {
        self.write_outputs(values);
        Ok(())
    }

    fn do_step(&mut self, values: &mut Values, _t: f64, h: f64) -> Result<(), ModelError> {
        if self.me {
            return Err(ModelError::error(
                "a Model Exchange instance does not step: the importer integrates its states",
            ));
        }
        let u = declared().0.inputs(values);
        self.motors.step(u.va, u.w, h);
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

    fn continuous(&mut self) -> Option<&mut dyn ContinuousModel> {
        if self.me {
            Some(self)
        } else {
            None
        }
    }

    /// The snapshot's motor configuration is the one the parameters give (so Vmax > 0 and the
    /// saturation is well defined) and its armature currents are finite.
    fn validate(init: &Values, s: &Motors) -> Result<(), ModelError> {
        let cfg = config_from(init)?;
        if s.config != cfg {
            return Err(ModelError::error(format!(
                "the motor snapshot's configuration (Vmax = {} V, G = {}, R = {} Ohm, ...) differs from the parameters (Vmax = {} V, G = {}, R = {} Ohm, ...)",
                s.config.constants.vmax, s.config.constants.g, s.config.constants.r, cfg.constants.vmax, cfg.constants.g, cfg.constants.r
            )));
        }
        if !s.current.iter().all(|x| x.is_finite()) {
            return Err(ModelError::error(format!(
                "the motor snapshot's currents ({}, {}) A are not finite",
                s.current[0], s.current[1]
            )));
        }
        if !s.held.iter().all(|v| v.iter().all(|x| x.is_finite())) {
            return Err(ModelError::error(format!(
                "the motor snapshot's held inputs (Va = {:?} V, w = {:?} rad/s) are not finite",
                s.held[0], s.held[1]
            )));
        }
        Ok(())
    }
}

impl ContinuousModel for DcMotorsFmu {
    fn continuous_states(&self, x: &mut [f64]) {
        x.copy_from_slice(self.motors.current.as_slice());
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), ModelError> {
        self.motors.current = Vec2::new(x[0], x[1]);
        Ok(())
    }

    /// 1 A.
    fn nominals(&self, nominals: &mut [f64]) {
        nominals.fill(1.0);
    }

    fn derivatives(&mut self, values: &Values, _t: f64, dx: &mut [f64]) -> Result<(), ModelError> {
        let u = declared().0.inputs(values);
        dx.copy_from_slice(&self.motors.sensitivity(u.va, u.w).didt);
        Ok(())
    }

    /// None: the motors have no events.
    fn event_indicators(&mut self, _values: &Values, _t: f64, _z: &mut [f64]) -> Result<(), ModelError> {
        Ok(())
    }

    fn event_update(&mut self, _values: &Values, _t: f64) -> EventUpdate {
        EventUpdate::default()
    }

    /// From [`Motors::sensitivity`]: di/dt, τ and i of each motor by its own current, voltage
    /// and speed (the motors are decoupled: the cross terms are 0).
    fn directional_derivative(&mut self, values: &Values, _t: f64, d: Directional) -> Result<(), ModelError> {
        let u = declared().0.inputs(values);
        let s = self.motors.sensitivity(u.va, u.w);
        let motor_of = |name: &str, prefixes: &[&str]| {
            prefixes.iter().find_map(|p| match name.strip_prefix(p)?.trim_end_matches(')') {
                "1" => Some((p.to_string(), 0)),
                "2" => Some((p.to_string(), 1)),
                _ => None,
            })
        };
        fivebar_fmi2::contract(spec(), d, |un, kn| {
            let (quantity, m) = motor_of(un, &["der(i", "tau", "i"])?;
            let (variable, n) = motor_of(kn, &["i", "Va", "w"])?;
            let p = match quantity.as_str() {
                "der(i" => &s.d_didt,
                "tau" => &s.d_tau,
                _ => &s.d_current,
            };
            let d = match variable.as_str() {
                "i" => p.di[m],
                "Va" => p.dva[m],
                _ => p.dw[m],
            };
            Some(if m == n { d } else { 0.0 })
        })
    }
}

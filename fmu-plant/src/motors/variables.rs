//! The variables of `DCMotors`, each declared once next to the configuration (`MotorConfig`),
//! input (`MotorInputs`) or output (`MotorReport`) field it binds to.

use std::sync::LazyLock;

use fivebar_core::physics::Vec2;
use fivebar_core::plant::motor::{MotorConfig, MotorOutput, MotorOutputMode};
use fivebar_fmi::declare::{Declaration, Report};

use crate::{STOP_TIME, TS};
use fivebar_fmi::{ModelError, ModelSpec, Values};

/// The inputs held over a communication step: armature voltage commands (V) and link speeds (rad/s).
#[derive(Clone, Debug, Default)]
pub struct MotorInputs {
    pub va: Vec2,
    pub w: Vec2,
}

fivebar_fmi::variable_keys! {
    /// The families the Jacobian of the Model Exchange motors tells apart: its knowns (the inputs
    /// Va{i}, w{i}) and unknowns (tau{i}, der(i{i})).
    pub enum MotorKey { Va, W, Tau, DerI }
}

/// The motor outputs and, as `extra`, di/dt (A/s) at the current state and inputs (0 for L = 0):
/// the state derivatives of Model Exchange.
pub type MotorReport = Report<MotorOutput, Vec2>;
type Decl = Declaration<MotorConfig, MotorInputs, MotorReport>;

/// The parameters of tau{i}: (5.2) with saturation and dead zone, the inductance and its
/// averaging step, friction and gear play.
const TAU_MODEL: &[&str] =
    &["G", "Kt", "Ke", "R", "L", "Vmax", "output_step", "b{i}", "Fc{i}", "w_c", "backlash", "v_plus{i}", "v_minus{i}"];
/// The initial unknowns tau{i} depend on: the inputs and [`TAU_MODEL`].
static TAU_INITIAL: LazyLock<Vec<&'static str>> = LazyLock::new(|| [&["Va{i}", "w{i}"][..], TAU_MODEL].concat());
/// The knowns tau{i} and i{i} depend on: the inputs (co-simulation, and (5.2) for L = 0) and,
/// for Model Exchange, the state i{i} (tau = G Kt i - friction(w)). One ModelStructure serves
/// both interfaces and the Model Exchange knowns include the continuous states (FMI 2.0 section
/// 2.2.8, FMI 3.0 section 2.4.8), so the list is the union.
const OUTPUT_DEPS: &[&str] = &["i{i}", "Va{i}", "w{i}"];
/// The parameters tau{i}, i{i} and der(i{i}) depend on after initialization (the FMI 3.0 knowns of
/// Output and ContinuousStateDerivative), the union over the interfaces as OUTPUT_DEPS: (5.2) with
/// saturation and dead zone, the inductance and its averaging step, friction, and the output mode
/// of co-simulation.
static TAU_PARAMS: LazyLock<Vec<&'static str>> = LazyLock::new(|| [TAU_MODEL, &["output_mode"]].concat());
const I_PARAMS: &[&str] =
    &["G", "Ke", "R", "L", "Vmax", "output_step", "backlash", "v_plus{i}", "v_minus{i}", "output_mode"];
const DIDT_PARAMS: &[&str] = &["G", "Ke", "R", "L", "Vmax", "backlash", "v_plus{i}", "v_minus{i}"];
const OUTPUT_MODES: &[(i32, MotorOutputMode, &str)] = &[
    (1, MotorOutputMode::Direct, "direct: from the inputs Va, w present at the communication point (direct feedthrough; eq. (5.2) for L = 0)"),
    (2, MotorOutputMode::State, "state: the armature current at the communication point (no direct feedthrough; for L = 0 the (5.2) current of the inputs held over the previous step)"),
];
const I_INITIAL: &[&str] =
    &["Va{i}", "w{i}", "G", "Ke", "R", "L", "Vmax", "output_step", "backlash", "v_plus{i}", "v_minus{i}"];

#[rustfmt::skip]
fn declare() -> Decl {
    let mut d: Decl = Declaration::new(MotorConfig::default(), MotorInputs::default());
    d.input("Va{i}", 2, "Armature voltage command of motor {i} (saturated at +-Vmax inside)", |u, i| &mut u.va[i]).unit("V").range(-1e9, 1e9).key(MotorKey::Va);
    d.input("w{i}", 2, "Angular velocity of link {i} (the gear output shaft)", |u, i| &mut u.w[i]).unit("rad/s").range(-1e3, 1e3).key(MotorKey::W);
    d.output("tau{i}", 2, "Joint torque of motor {i}, eq. (5.2): G Kt/R (Va{i} - Ke G w{i}) (minus friction)", |y, i| y.tau[i]).unit("N.m").depends_on(OUTPUT_DEPS).param_depends_on(&TAU_PARAMS).initial_depends_on(&TAU_INITIAL).key(MotorKey::Tau);
    d.output("i{i}", 2, "Armature current of motor {i} (co-simulation with L > 0: the mean over the next output_step; Model Exchange: the continuous state, for L = 0 the (5.2) current of the inputs at the last event)", |y, i| y.i[i]).unit("A").depends_on(OUTPUT_DEPS).param_depends_on(I_PARAMS).initial_depends_on(I_INITIAL);
    d.param("G", 1, "Gear ratio (section 5.1: 99)", |c, _| &mut c.constants.g).unit("1").range(0.0, 1e4);
    d.param("Kt", 1, "Torque constant (section 5.1)", |c, _| &mut c.constants.kt).unit("N.m/A").range(0.0, 10.0);
    d.param("Ke", 1, "Back-EMF constant (section 5.1)", |c, _| &mut c.constants.ke).unit("V/(rad/s)").range(0.0, 10.0);
    d.param("R", 1, "Armature resistance (section 5.1)", |c, _| &mut c.constants.r).unit("Ohm").range(0.0, 1e3);
    d.param("L", 1, "Armature inductance; 0 = the algebraic model (5.2) of the thesis (Model Exchange: tau is then (5.2) of the present inputs and the states i1, i2 are held between events)", |c, _| &mut c.inductance).unit("H").range(0.0, 10.0);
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
    d.local("der(i{i})", 2, "Time derivative of the armature current i{i}, (Va_eff{i} - R i{i} - Ke G w{i})/L (0 for L = 0): the state derivative of Model Exchange", |y, i| y.extra[i]).unit("A/s").derivative_of("i{i}").depends_on(&["i{i}", "Va{i}", "w{i}"]).param_depends_on(DIDT_PARAMS).key(MotorKey::DerI);
    d
}

const DESCRIPTION: &str =
    "The two DC gear-head motors of section 5.1: armature voltage and link speed to joint torque, eq. (5.2)";

static DECLARED: LazyLock<(Decl, ModelSpec)> = LazyLock::new(|| {
    let h = fivebar_fmi::header!("DCMotors", DESCRIPTION, include_str!("../motors_doc.html").trim_end(), STOP_TIME, TS);
    declare().finish(h.with_model_exchange(&["i1", "i2"], &[]))
});

pub fn spec() -> &'static ModelSpec {
    &DECLARED.1
}

/// The motor configuration from the parameter values, checked by [`MotorConfig::validate`]
/// (every constant of (5.2) > 0, a non-empty dead zone, ...).
pub fn config_from(v: &Values) -> Result<MotorConfig, ModelError> {
    let cfg = DECLARED.0.config(v)?;
    cfg.validate().map_err(|e| ModelError::error(e.to_string()))?;
    Ok(cfg)
}

pub(crate) fn inputs(v: &Values) -> MotorInputs {
    DECLARED.0.inputs(v)
}

pub(crate) fn write(y: &MotorReport, v: &mut Values) {
    DECLARED.0.write(y, v);
}

//! Model Exchange of ParallelRobot and DCMotors through the raw C API of both FMI versions: the
//! state machine of the one table, the states round trip and their derivatives (the reduced ODE
//! of fivebar-core, computed here independently), the event indicator's sign change at the
//! singularity threshold, the defaults (the plant on the reduced ODE whatever `formulation` says,
//! the motors with L = 0 giving (5.2)), the refusals (co-simulation instances, FMU states of the
//! other interface), bit-identical FMU state save/restore and serialization.

use std::ffi::{c_int, c_void};

use fivebar_core::physics::{RobotParams, Vec2};
use fivebar_core::plant::OdeEquations;
use integration_tests::fmu::*;
use integration_tests::fmu3::*;

type F2Vec = unsafe extern "C" fn(Component, *mut f64, usize) -> c_int;
type F2Set = unsafe extern "C" fn(Component, *const f64, usize) -> c_int;

/// The Model Exchange functions of one version that have the same signature in both, taken from
/// the shared raw bindings (`Api`, `Api3`).
struct MeFns {
    enter_event: unsafe extern "C" fn(Component) -> c_int,
    enter_ct: unsafe extern "C" fn(Component) -> c_int,
    set_time: unsafe extern "C" fn(Component, f64) -> c_int,
    set_x: F2Set,
    get_x: F2Vec,
    get_dx: F2Vec,
    get_z: F2Vec,
    nominals: F2Vec,
}

/// The `MeFns` of a raw binding of either version: the fields have the same names in both, but for
/// the state derivatives (`$get_dx`).
macro_rules! me_fns {
    ($api:expr, $get_dx:ident) => {{
        let a = $api;
        MeFns {
            enter_event: a.enter_event_mode,
            enter_ct: a.enter_continuous_time_mode,
            set_time: a.set_time,
            set_x: a.set_continuous_states,
            get_x: a.get_continuous_states,
            get_dx: a.$get_dx,
            get_z: a.get_event_indicators,
            nominals: a.get_nominals_of_continuous_states,
        }
    }};
}

impl MeFns {
    fn of(model: &str, version: u8) -> MeFns {
        if version == 2 {
            me_fns!(api(model), get_derivatives)
        } else {
            me_fns!(api3(model), get_continuous_state_derivatives)
        }
    }
}

/// A Model Exchange instance of either version with the calls the tests need.
enum Inst {
    V2(Instance),
    V3(Instance3),
}

/// `$body` with `$i` the instance of either version, for the calls both types have under the same
/// name and signature.
macro_rules! either {
    ($me:expr, $i:ident => $body:expr) => {
        match &$me.inst {
            Inst::V2($i) => $body,
            Inst::V3($i) => $body,
        }
    };
}

struct Me {
    inst: Inst,
    f: MeFns,
    version: u8,
}

impl Me {
    fn new(model: &str, version: u8) -> Me {
        let inst = if version == 2 {
            Inst::V2(
                Instance::try_new(model, "me", guid(model), MODEL_EXCHANGE, true)
                    .unwrap_or_else(|(log, _)| panic!("instantiate {model} as ME: {}", log.all())),
            )
        } else {
            let (c, log) = Instance3::try_model_exchange(model);
            assert!(!c.is_null(), "fmi3InstantiateModelExchange {model}: {}", log.all());
            Inst::V3(Instance3 { model: model.to_string(), api: api3(model), c, log })
        };
        Me { inst, f: MeFns::of(model, version), version }
    }
    fn c(&self) -> Component {
        either!(self, i => i.c)
    }
    fn log(&self) -> String {
        either!(self, i => i.log.all())
    }
    fn clear(&self) {
        either!(self, i => i.log.clear())
    }
    fn set_real(&self, name: &str, v: f64) -> c_int {
        either!(self, i => i.set_real(name, v))
    }
    fn set_formulation(&self, v: i32) -> c_int {
        match &self.inst {
            Inst::V2(i) => i.set_integer("formulation", v),
            Inst::V3(i) => i.set_enum("formulation", v as i64),
        }
    }
    fn enter_init(&self) -> c_int {
        match &self.inst {
            Inst::V2(i) => {
                assert_eq!(i.setup(0.0), OK);
                i.enter_init()
            }
            Inst::V3(i) => i.enter_init(0.0),
        }
    }
    fn exit_init(&self) -> c_int {
        either!(self, i => i.exit_init())
    }
    fn reals(&self, names: &[&str]) -> Vec<f64> {
        either!(self, i => i.reals(names))
    }
    fn all_real_bits(&self) -> Vec<u64> {
        either!(self, i => i.all_real_bits())
    }
    fn terminate(&self) -> c_int {
        either!(self, i => i.terminate())
    }
    fn do_step(&self) -> c_int {
        either!(self, i => i.step(0.0, 1e-3))
    }
    fn get_state(&self) -> *mut c_void {
        match &self.inst {
            Inst::V2(i) => i.get_state(),
            Inst::V3(i) => {
                let (st, s) = i.get_state();
                assert_eq!(st, OK, "{}", i.log.all());
                s
            }
        }
    }
    fn set_state(&self, s: *mut c_void) -> c_int {
        either!(self, i => i.set_state(s))
    }
    fn serialize(&self, s: *mut c_void) -> Vec<u8> {
        either!(self, i => i.serialize(s))
    }
    fn deserialize(&self, b: &[u8]) -> (c_int, *mut c_void) {
        match &self.inst {
            Inst::V2(i) => {
                let mut s = std::ptr::null_mut();
                let st = unsafe {
                    (i.api.deserialize_fmu_state)(i.c, b.as_ptr() as *const std::ffi::c_char, b.len(), &mut s)
                };
                (st, s)
            }
            Inst::V3(i) => i.deserialize(b),
        }
    }
    /// The event iteration: (status, terminateSimulation).
    fn update(&self) -> (c_int, bool) {
        let (st, t, _) = self.update_changed();
        (st, t)
    }
    /// The event iteration: (status, terminateSimulation, valuesOfContinuousStatesChanged).
    fn update_changed(&self) -> (c_int, bool, bool) {
        unsafe {
            match &self.inst {
                // FMI 2.0: fmi2NewDiscreteStates(c, fmi2EventInfo*); FMI 3.0: six pointers.
                Inst::V2(i) => {
                    let mut e = EventInfo2::default();
                    let st = (i.api.new_discrete_states)(i.c, &mut e);
                    (st, e.terminate_simulation != 0, e.values_of_continuous_states_changed != 0)
                }
                Inst::V3(i) => {
                    let (mut a, mut t, mut b, mut d, mut e, mut x) = (false, false, false, false, false, 0.0);
                    let st = (i.api.update_discrete_states)(i.c, &mut a, &mut t, &mut b, &mut d, &mut e, &mut x);
                    (st, t, d)
                }
            }
        }
    }
    /// fmi2/3CompletedIntegratorStep: (status, terminateSimulation).
    fn completed(&self) -> (c_int, bool) {
        // fmi2CompletedIntegratorStep(c, noSetFMUStatePriorToCurrentPoint, *enterEventMode,
        // *terminateSimulation) with fmi2Boolean (int) pointers; FMI 3.0 with bool pointers.
        unsafe {
            match &self.inst {
                Inst::V2(i) => {
                    let (mut e, mut t) = (0, 0);
                    let st = (i.api.completed_integrator_step)(i.c, 1, &mut e, &mut t);
                    (st, t != 0)
                }
                Inst::V3(i) => {
                    let (mut e, mut t) = (false, false);
                    let st = (i.api.completed_integrator_step)(i.c, true, &mut e, &mut t);
                    (st, t)
                }
            }
        }
    }
    fn model(&self) -> &str {
        either!(self, i => &i.model)
    }
    /// fmi2GetReal / fmi3GetFloat64 of value reference `vr`: the status.
    fn get_vr(&self, vr: u32) -> c_int {
        let mut x = 0.0;
        unsafe {
            match &self.inst {
                Inst::V2(i) => (i.api.get_real)(i.c, &vr, 1, &mut x),
                Inst::V3(i) => (i.api.get_float64)(i.c, &vr, 1, &mut x, 1),
            }
        }
    }
    /// The messages logged with status Warning or worse.
    fn problems(&self) -> String {
        either!(self, i => i.problems())
    }
    fn enter_ct(&self) -> c_int {
        unsafe { (self.f.enter_ct)(self.c()) }
    }
    fn enter_event(&self) -> c_int {
        unsafe { (self.f.enter_event)(self.c()) }
    }
    fn set_time(&self, t: f64) -> c_int {
        unsafe { (self.f.set_time)(self.c(), t) }
    }
    fn set_x(&self, x: &[f64]) -> c_int {
        unsafe { (self.f.set_x)(self.c(), x.as_ptr(), x.len()) }
    }
    fn vector(&self, f: F2Vec, n: usize) -> (c_int, Vec<f64>) {
        let mut v = vec![f64::NAN; n];
        let st = unsafe { f(self.c(), v.as_mut_ptr(), n) };
        (st, v)
    }
    fn x(&self, n: usize) -> (c_int, Vec<f64>) {
        self.vector(self.f.get_x, n)
    }
    fn dx(&self, n: usize) -> (c_int, Vec<f64>) {
        self.vector(self.f.get_dx, n)
    }
    fn z(&self, n: usize) -> (c_int, Vec<f64>) {
        self.vector(self.f.get_z, n)
    }
    fn name(&self, f: &str) -> String {
        format!("fmi{}{f}", self.version)
    }
    /// In `state` (one of [`STATES`]): initialized as [`Me::ready`] for the states after
    /// initialization, terminated from continuous-time mode.
    fn at(model: &str, version: u8, state: &str) -> Me {
        match state {
            "instantiated" => Me::new(model, version),
            "initializationMode" => {
                let m = Me::new(model, version);
                assert_eq!(m.enter_init(), OK);
                if model == "ParallelRobot" {
                    assert_eq!(m.set_formulation(3), OK, "{}", m.log());
                } else {
                    assert_eq!(m.set_real("L", 1e-3), OK);
                }
                m
            }
            "eventMode" => {
                let m = Me::at(model, version, "initializationMode");
                assert_eq!(m.exit_init(), OK, "{}", m.log());
                m
            }
            "continuousTimeMode" => Me::ready(model, version),
            "terminated" => {
                let m = Me::ready(model, version);
                assert_eq!(m.terminate(), OK);
                m
            }
            _ => panic!("unknown state {state}"),
        }
    }

    /// Initialized (plant: formulation 3, motors: L > 0, as [`Me::at`]) and in continuous-time mode.
    fn ready(model: &str, version: u8) -> Me {
        let m = Me::at(model, version, "eventMode");
        assert_eq!(m.update(), (OK, false), "{}", m.log());
        assert_eq!(m.enter_ct(), OK, "{}", m.log());
        m
    }
}

/// The states of a Model Exchange instance the tests drive it into (besides the error state).
const STATES: [&str; 5] = ["instantiated", "initializationMode", "eventMode", "continuousTimeMode", "terminated"];

fn refused(m: &Me, st: c_int, words: &[&str]) {
    assert_eq!(st, ERROR, "expected an error: {}", m.log());
    let log = m.log();
    for w in words {
        assert!(log.contains(w), "log lacks {w:?}:\n{log}");
    }
    m.clear();
}

fn equations(u: Vec2) -> OdeEquations {
    let p = RobotParams::thesis();
    let mut eq = OdeEquations::new(&p, 1e-2, 1e-8, 1e-10);
    eq.u = u;
    eq
}

#[test]
fn the_state_machine_of_model_exchange_is_the_table_in_both_versions() {
    for v in [2u8, 3] {
        let m = Me::new("ParallelRobot", v);
        refused(&m, m.set_time(0.1), &[&format!("{}: not allowed in state instantiated", m.name("SetTime"))]);
        let m = Me::at("ParallelRobot", v, "initializationMode");
        refused(&m, m.enter_ct(), &["not allowed in state initializationMode"]);
        let m = Me::at("ParallelRobot", v, "initializationMode");
        let (st, x) = m.x(4);
        assert_eq!(st, OK, "{}", m.log());
        assert_eq!(x, [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2, 0.0, 0.0]);
        assert_eq!(m.exit_init(), OK, "{}", m.log());
        // Initialization ends in event mode, where the solver's calls are refused.
        refused(&m, m.set_x(&[1.6, 1.5, 0.0, 0.0]), &["not allowed in state eventMode", "continuousTimeMode"]);
        let m = Me::at("ParallelRobot", v, "eventMode");
        refused(&m, m.set_time(0.01), &["not allowed in state eventMode", "continuousTimeMode"]);
        let m = Me::at("ParallelRobot", v, "eventMode");
        assert_eq!(m.update(), (OK, false));
        assert_eq!(m.enter_ct(), OK, "{}", m.log());
        refused(&m, m.enter_ct(), &["not allowed in state continuousTimeMode"]);
        let m = Me::ready("ParallelRobot", v);
        refused(&m, m.update().0, &["not allowed in state continuousTimeMode"]);
        let m = Me::ready("ParallelRobot", v);
        assert_eq!(m.set_time(0.01), OK);
        assert_eq!(m.set_x(&[1.6, 1.5, 0.1, 0.0]), OK);
        assert_eq!(m.dx(4).0, OK);
        assert_eq!(m.set_real("tau1", 0.2), OK);
        assert_eq!(m.enter_event(), OK);
        assert_eq!(m.terminate(), OK);
        assert_eq!(m.dx(4).0, OK, "derivatives stay readable after terminate: {}", m.log());
        refused(&m, m.set_time(0.02), &["not allowed in state terminated"]);
        // Only continuous inputs and states are set in continuous-time mode.
        let m = Me::ready("ParallelRobot", v);
        refused(&m, m.set_real("m1", 0.3), &["cannot set variable m1", "continuousTimeMode"]);
        // Wrong lengths are refused with the number of states.
        let m = Me::ready("ParallelRobot", v);
        refused(&m, m.dx(3).0, &["array length 3", "(4, modelDescription.xml)"]);
        let m = Me::ready("ParallelRobot", v);
        refused(&m, m.set_x(&[1.0, f64::NAN, 0.0, 0.0]), &["x[1] = NaN is not a finite number"]);
        let m = Me::at("ParallelRobot", v, "eventMode");
        if let Inst::V3(i) = &m.inst {
            let mut k = 0usize;
            assert_eq!(unsafe { (i.api.get_number_of_continuous_states)(i.c, &mut k) }, OK);
            assert_eq!(k, 4);
        }
    }
}

/// fmi2DoStep / fmi3DoStep on a Model Exchange instance: refused by the state table (the call is
/// allowed only in stepComplete / stepMode, which a Model Exchange instance never reaches) with
/// the state named, in every phase the instance goes through, before any model is asked to step.
#[test]
fn model_exchange_instances_never_step_the_state_table_refuses_it() {
    for v in [2u8, 3] {
        let allowed = "(allowed in no state of a Model Exchange instance: a co-simulation function";
        for model in ["ParallelRobot", "DCMotors"] {
            for state in STATES {
                let m = Me::at(model, v, state);
                let st = m.do_step();
                assert!(!m.log().contains("does not step"), "the model was asked to step: {}", m.log());
                refused(&m, st, &[&format!("{}: not allowed in state {state} {allowed}", m.name("DoStep"))]);
            }
        }
    }
}

#[test]
fn states_round_trip_and_derivatives_are_the_reduced_ode() {
    for v in [2u8, 3] {
        let m = Me::ready("ParallelRobot", v);
        let x = [1.7, 1.45, 0.6, -0.9];
        let u = Vec2::new(0.7, -0.4);
        assert_eq!(m.set_real("tau1", u[0]) | m.set_real("tau2", u[1]), OK);
        assert_eq!(m.set_x(&x), OK);
        let (_, back) = m.x(4);
        assert_eq!(back.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), x.map(f64::to_bits));
        let (st, dx) = m.dx(4);
        assert_eq!(st, OK, "{}", m.log());
        let want = equations(u).derivative(&x).unwrap();
        assert_eq!(dx.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), want.map(f64::to_bits), "FMI {v}.0");
        // Outputs follow the states: q1 is the state, der(dq1) the second component of q̈.
        let r = m.reals(&["q1", "dq2", "der(q1)", "der(dq1)", "der(dq2)"]);
        assert_eq!(r, [x[0], x[3], x[2], want[2], want[3]]);
        let (_, nom) = m.vector(m.f.nominals, 4);
        assert_eq!(nom, [1.0; 4]);
    }
}

#[test]
fn the_event_indicator_changes_sign_where_the_measure_crosses_the_threshold() {
    let eq = equations(Vec2::zeros());
    for v in [2u8, 3] {
        let m = Me::ready("ParallelRobot", v);
        let mut signs = Vec::new();
        // Towards the singular set of the free fall (q1 = 2.1402, q2 = 1.0014, where the loop is
        // almost stretched), as far as the loop closes.
        for k in 0..=200 {
            let q1 = 2.13 + k as f64 * 1e-4;
            let x = [q1, 1.0014, 0.0, 0.0];
            let Ok(qp) = eq.geom.sigma(&Vec2::new(x[0], x[1])) else { break };
            assert_eq!(m.set_x(&x), OK);
            let (st, z) = m.z(1);
            assert_eq!(st, OK, "{}", m.log());
            let want = eq.geom.singularity(&qp).abs() - 1e-2;
            assert_eq!(z[0].to_bits(), want.to_bits(), "q1 = {q1}");
            assert_eq!(m.reals(&["singularity_margin"])[0].to_bits(), want.to_bits());
            signs.push(z[0] > 0.0);
        }
        let changes = signs.windows(2).filter(|w| w[0] != w[1]).count();
        assert!(signs[0] && !signs[signs.len() - 1] && changes == 1, "FMI {v}.0: {signs:?}");
    }
}

#[test]
fn at_the_singular_set_the_event_terminates_with_the_reason() {
    for v in [2u8, 3] {
        let m = Me::ready("ParallelRobot", v);
        // |sin(q1+q3-q2-q4)| just below the threshold (the free fall's stop, q1 = 2.1402, q2 = 1.0014).
        assert_eq!(m.set_x(&[2.1402, 1.0014, 1.0, -1.0]), OK);
        assert!(m.z(1).1[0] < 0.0);
        assert_eq!(m.enter_event(), OK);
        let (st, terminate) = m.update();
        assert!(terminate && st == WARNING, "FMI {v}.0: {st} {terminate}: {}", m.log());
        let log = m.log();
        assert!(log.contains("terminateSimulation = true") && log.contains("Only the DAE formulations"), "{log}");
        // Asked again, the request and its reason are logged again.
        m.clear();
        let (st, terminate) = m.update();
        assert!(terminate && st == WARNING && m.log().contains("terminateSimulation = true"), "{}", m.log());
        assert_eq!(m.terminate(), OK);
        // Continuous-time mode is refused after the request.
        let m = Me::ready("ParallelRobot", v);
        assert_eq!(m.set_x(&[2.1402, 1.0014, 1.0, -1.0]), OK);
        assert_eq!(m.enter_event(), OK);
        assert_eq!(m.update().0, WARNING);
        refused(&m, m.enter_ct(), &["asked to terminate", "Terminate"]);
    }
}

/// Debug logging on (every category), so that the status-OK message of initialization reaches
/// the test's logger.
fn logging_on(m: &Me) {
    let st = unsafe {
        match &m.inst {
            Inst::V2(i) => (i.api.set_debug_logging)(i.c, 1, 0, std::ptr::null()),
            Inst::V3(i) => (i.api.set_debug_logging)(i.c, true, 0, std::ptr::null()),
        }
    };
    assert_eq!(st, OK, "{}", m.log());
}

#[test]
fn with_the_defaults_the_plant_integrates_the_reduced_ode_whatever_the_formulation_says() {
    for v in [2u8, 3] {
        // formulation 1 is the default (no call); 2 and 3 set.
        for f in [None, Some(2), Some(3)] {
            let m = Me::new("ParallelRobot", v);
            logging_on(&m);
            assert_eq!(m.enter_init(), OK);
            if let Some(f) = f {
                assert_eq!(m.set_formulation(f), OK);
            }
            assert_eq!(m.exit_init(), OK, "FMI {v}.0, formulation {f:?}: {}", m.log());
            let log = m.log();
            let code = f.unwrap_or(1);
            assert!(
                log.contains("Model Exchange integrates the reduced ODE (2.8)-(2.10)")
                    && log.contains(&format!("formulation = {code} ("))
                    && log.contains("chooses the co-simulation integrator"),
                "FMI {v}.0: {log}"
            );
            assert_eq!(m.update(), (OK, false), "{}", m.log());
            assert_eq!(m.enter_ct(), OK);
            let x = [1.7, 1.45, 0.6, -0.9];
            let u = Vec2::new(0.7, -0.4);
            assert_eq!(m.set_real("tau1", u[0]) | m.set_real("tau2", u[1]) | m.set_x(&x), OK);
            let (st, dx) = m.dx(4);
            assert_eq!(st, OK, "{}", m.log());
            let want = equations(u).derivative(&x).unwrap();
            assert_eq!(dx.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), want.map(f64::to_bits));
            // An FMU state of this instance restores, whatever the formulation parameter.
            let s = m.get_state();
            assert_eq!(m.set_x(&[1.6, 1.5, 0.0, 0.0]), OK);
            assert_eq!(m.set_state(s), OK, "{}", m.log());
            assert_eq!(m.x(4).1, x);
        }
    }
}

#[test]
fn with_the_defaults_the_motors_give_the_algebraic_torque_of_5_2_with_held_current_states() {
    let (r, kt, ke, g) = (0.640, 0.02282, 0.02282, 99.0);
    // (5.2) computed here: i = (Va - Ke G w)/R, tau = G Kt i.
    let current = |va: f64, w: f64| (va - ke * g * w) / r;
    for v in [2u8, 3] {
        let m = Me::new("DCMotors", v);
        logging_on(&m);
        assert_eq!(m.enter_init(), OK);
        assert_eq!(m.set_real("Va1", 2.0) | m.set_real("w1", 0.3) | m.set_real("Va2", -1.0), OK);
        assert_eq!(m.exit_init(), OK, "FMI {v}.0: {}", m.log());
        assert!(m.log().contains("L = 0 H (the algebraic motor (5.2))"), "{}", m.log());
        // Initialization: the states are the (5.2) currents of the initial inputs.
        let i0 = [current(2.0, 0.3), current(-1.0, 0.0)];
        let (_, x) = m.x(2);
        assert!((x[0] - i0[0]).abs() < 1e-12 * i0[0].abs() && (x[1] - i0[1]).abs() < 1e-12 * i0[1].abs(), "{x:?}");
        assert_eq!(m.update(), (OK, false), "{}", m.log());
        assert_eq!(m.enter_ct(), OK);
        // Continuous time: new inputs; the torque follows them at once, the states are held.
        assert_eq!(
            m.set_real("Va1", 5.0) | m.set_real("w1", -0.7) | m.set_real("Va2", 3.0) | m.set_real("w2", 0.2),
            OK
        );
        let (st, dx) = m.dx(2);
        assert_eq!((st, dx), (OK, vec![0.0, 0.0]));
        let tau = m.reals(&["tau1", "tau2"]);
        for (k, (va, w)) in [(5.0, -0.7), (3.0, 0.2)].into_iter().enumerate() {
            let want = g * kt * current(va, w);
            assert!((tau[k] - want).abs() <= 1e-12 * want.abs(), "tau{} = {} != (5.2) {want}", k + 1, tau[k]);
        }
        assert_eq!(m.reals(&["i1", "i2"]), m.x(2).1, "the outputs i are the states");
        // At an event the states become the (5.2) currents of the present inputs.
        assert_eq!(m.enter_event(), OK);
        let (st, terminate, changed) = m.update_changed();
        assert_eq!((st, terminate, changed), (OK, false, true), "{}", m.log());
        let (_, x) = m.x(2);
        let want = [current(5.0, -0.7), current(3.0, 0.2)];
        for k in 0..2 {
            assert!((x[k] - want[k]).abs() <= 1e-12 * want[k].abs(), "{x:?} {want:?}");
        }
        // Nothing changed since: a second event iteration reports no change.
        assert_eq!(m.update_changed(), (OK, false, false));
        assert_eq!(m.enter_ct(), OK);
        assert_eq!(m.terminate(), OK);
    }
}

#[test]
fn with_inductance_the_motor_currents_follow_the_armature_circuit() {
    for v in [2u8, 3] {
        // With L > 0 the currents are the states and their derivative is L di/dt = Va - R i - Ke G w.
        let m = Me::ready("DCMotors", v);
        assert_eq!(m.set_real("Va1", 3.0) | m.set_real("w2", 0.5), OK);
        assert_eq!(m.set_x(&[1.0, -2.0]), OK);
        let (st, dx) = m.dx(2);
        assert_eq!(st, OK);
        let (r, ke, g, l) = (0.640, 0.02282, 99.0, 1e-3);
        assert!((dx[0] - (3.0 - r * 1.0) / l).abs() < 1e-9 * dx[0].abs(), "{dx:?}");
        assert!((dx[1] - (0.0 - r * -2.0 - ke * g * 0.5) / l).abs() < 1e-9 * dx[1].abs(), "{dx:?}");
        assert_eq!(m.reals(&["i1", "der(i2)"]), [1.0, dx[1]]);
        // An event leaves the states of L > 0 to the importer.
        assert_eq!(m.enter_event(), OK);
        assert_eq!(m.update_changed(), (OK, false, false));
        assert_eq!(m.x(2).1, [1.0, -2.0]);
    }
}

#[test]
fn co_simulation_instances_refuse_model_exchange_calls_and_controllers_refuse_model_exchange() {
    let i = Instance::new("ParallelRobot", "cs");
    assert_eq!(i.setup(0.0), OK);
    assert_eq!(i.enter_init(), OK);
    let mut x = [0.0; 4];
    let st = unsafe { (i.api.get_continuous_states)(i.c, x.as_mut_ptr(), 4) };
    assert_fails(&i, st, &["fmi2GetContinuousStates", "a Model Exchange function; this is a co-simulation instance"]);
    let r = Instance::try_new("AdaptiveBackstepping", "x", guid("AdaptiveBackstepping"), MODEL_EXCHANGE, false);
    let Err((log, ())) = r else { panic!("a controller instantiated as Model Exchange") };
    assert!(log.all().contains("Co-Simulation only"), "{}", log.all());
}

#[test]
fn fmu_states_save_and_restore_model_exchange_bit_identically() {
    for v in [2u8, 3] {
        for model in ["ParallelRobot", "DCMotors"] {
            let m = Me::ready(model, v);
            let n = if model == "ParallelRobot" { 4 } else { 2 };
            let x: Vec<f64> = [1.7, 1.45, 0.6, -0.9][..n].to_vec();
            let input = if model == "ParallelRobot" { "tau1" } else { "Va1" };
            assert_eq!(m.set_time(0.25) | m.set_real(input, 0.3) | m.set_x(&x), OK);
            let (_, dx0) = m.dx(n);
            let bits0 = m.all_real_bits();
            let s = m.get_state();
            let bytes = m.serialize(s);
            // Move everything, then restore.
            assert_eq!(m.set_time(0.5) | m.set_real(input, -1.0) | m.set_x(&vec![0.1; n]), OK);
            assert_ne!(m.all_real_bits(), bits0);
            assert_eq!(m.set_state(s), OK, "{}", m.log());
            assert_eq!(m.x(n).1, x);
            assert_eq!(
                m.dx(n).1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                dx0.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(m.all_real_bits(), bits0, "{model} FMI {v}.0");
            // Through serialization, into a fresh Model Exchange instance.
            let other = Me::ready(model, v);
            let (st, s2) = other.deserialize(&bytes);
            assert_eq!(st, OK, "{}", other.log());
            assert_eq!(other.set_state(s2), OK, "{}", other.log());
            assert_eq!(other.all_real_bits(), bits0);
            assert_eq!(other.x(n).1, x);
        }
        // A co-simulation state is refused by a Model Exchange instance, naming the phase.
        let cs = Instance::new("ParallelRobot", "cs");
        assert_eq!(cs.set_integer("formulation", 3), OK);
        cs.init();
        let cs_bytes = cs.serialize(cs.get_state());
        if v == 2 {
            let m = Me::ready("ParallelRobot", 2);
            let (st, _) = m.deserialize(&cs_bytes);
            refused(&m, st, &["stepComplete", "Model Exchange instance cannot be in"]);
        }
    }
}

#[test]
fn the_me_description_lists_the_reduced_states_and_the_event_indicator() {
    let xml = &texts_of("ParallelRobot").xml;
    assert!(xml.contains("numberOfEventIndicators=\"1\""), "{}", &xml[..600]);
    assert!(
        xml.contains("<ModelExchange modelIdentifier=\"ParallelRobot\"")
            && xml.contains("providesDirectionalDerivative=\"true\"")
    );
    let ms = &xml[xml.find("<Derivatives>").unwrap()..xml.find("</Derivatives>").unwrap()];
    assert_eq!(ms.matches("<Unknown").count(), 4, "{ms}");
    let xml3 = &texts3_of("DCMotors").xml;
    let tail = &xml3[xml3.find("<ModelStructure>").unwrap()..];
    assert_eq!(tail.matches("<ContinuousStateDerivative").count(), 2, "{tail}");
    assert!(!tail.contains("<EventIndicator"));
    let xml3 = &texts3_of("ParallelRobot").xml;
    let margin = vr3("ParallelRobot", "singularity_margin");
    assert!(xml3.contains(&format!("<EventIndicator valueReference=\"{margin}\"/>")));
}

/// FMI 3.0 Model Exchange, the table of section 3.2: fmi3EnterEventMode
/// only in Continuous-Time Mode (not in Event Mode), fmi3GetNominalsOfContinuousStates in
/// Initialization Mode (and after) but not in Instantiated. FMI 2.0 allows both where its table
/// does (fmi2EnterEventMode in event mode, the nominals in instantiated).
#[test]
fn fmi3_enter_event_mode_only_from_continuous_time_mode_and_the_nominals_from_initialization_mode() {
    for model in ["ParallelRobot", "DCMotors"] {
        let n = if model == "ParallelRobot" { 4 } else { 2 };
        let m = Me::at(model, 3, "eventMode");
        refused(
            &m,
            m.enter_event(),
            &["fmi3EnterEventMode: not allowed in state eventMode (allowed in: continuousTimeMode)"],
        );
        let m = Me::at(model, 3, "instantiated");
        refused(
            &m,
            m.vector(m.f.nominals, n).0,
            &["fmi3GetNominalsOfContinuousStates: not allowed in state instantiated"],
        );
        let m = Me::at(model, 3, "initializationMode");
        assert_eq!(m.vector(m.f.nominals, n), (OK, vec![1.0; n]), "{}", m.log());
        let m = Me::at(model, 2, "eventMode");
        assert_eq!(m.enter_event(), OK, "{}", m.log());
        let m = Me::at(model, 2, "instantiated");
        assert_eq!(m.vector(m.f.nominals, n), (OK, vec![1.0; n]), "{}", m.log());
        let m = Me::at(model, 2, "initializationMode");
        assert_eq!(m.vector(m.f.nominals, n), (OK, vec![1.0; n]), "{}", m.log());
    }
}

/// fmi2SetTime / fmi3SetTime never go back before the start, the last event mode or the second
/// last completed integrator step (FMI 3.0 section 3.2.1; FMI 2.0 section 3.2.2) (finding 3).
#[test]
fn set_time_never_goes_back_before_an_event_or_the_second_last_completed_step() {
    for v in [2u8, 3] {
        let m = Me::ready("ParallelRobot", v);
        refused(&m, m.set_time(-1.0), &["time = -1 is before the start time (0)"]);
        // Back over the last completed step is allowed, over the second last is not.
        let m = Me::ready("ParallelRobot", v);
        for t in [0.1, 0.2, 0.3] {
            assert_eq!(m.set_time(t), OK);
            assert_eq!(m.completed().0, OK, "{}", m.log());
        }
        assert_eq!(m.set_time(0.25), OK, "{}", m.log());
        assert_eq!(m.set_time(0.2), OK, "the second last completed step at t = 0.2: {}", m.log());
        refused(
            &m,
            m.set_time(0.15),
            &["time = 0.15 is before the time of the second last completed integrator step (0.2)"],
        );
        // Not before the last event mode.
        let m = Me::ready("ParallelRobot", v);
        assert_eq!(m.set_time(0.4), OK);
        assert_eq!(m.enter_event(), OK);
        assert_eq!(m.update(), (OK, false));
        assert_eq!(m.enter_ct(), OK);
        refused(&m, m.set_time(0.3), &["is before the time of the last event mode (0.4)"]);
    }
}

/// A continuous-time state is set with fmi2SetReal / fmi3SetFloat64 in continuous-time mode
/// (FMI 2.0 footnote 5 of the table of section 3.2.3; FMI 3.0 section 3.2.1: "continuous-time
/// states"), and in FMI 3.0 also in Event Mode ("continuous-time states with reinit = false").
/// The state vector, the outputs and the derivatives follow.
#[test]
fn a_continuous_state_is_set_with_set_real_in_continuous_time_mode_and_in_fmi3_event_mode() {
    for v in [2u8, 3] {
        let m = Me::ready("ParallelRobot", v);
        let x = [1.7, 1.45, 0.6, -0.9];
        assert_eq!(m.set_x(&x), OK);
        let dx0 = m.dx(4).1;
        assert_eq!(m.set_real("q2", 1.5), OK, "FMI {v}.0: {}", m.log());
        assert_eq!(m.set_real("dq1", 0.2), OK, "FMI {v}.0: {}", m.log());
        assert_eq!(m.x(4).1, [1.7, 1.5, 0.2, -0.9]);
        assert_eq!(m.reals(&["q2", "dq1"]), [1.5, 0.2]);
        let (st, dx) = m.dx(4);
        assert_eq!(st, OK);
        assert_eq!(dx[0], 0.2, "der(q1) = dq1");
        assert_ne!(dx, dx0);
        // The same derivatives as through fmi2SetContinuousStates.
        let other = Me::ready("ParallelRobot", v);
        assert_eq!(other.set_x(&[1.7, 1.5, 0.2, -0.9]), OK);
        assert_eq!(
            other.dx(4).1.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
            dx.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
        );
        // Event mode: FMI 3.0 sets states there, FMI 2.0 does not (its footnote 4).
        let m = Me::at("ParallelRobot", v, "eventMode");
        let st = m.set_real("q1", 1.6);
        if v == 3 {
            assert_eq!(st, OK, "{}", m.log());
            assert_eq!(m.x(4).1[0], 1.6);
        } else {
            refused(&m, st, &["cannot set variable q1", "in state eventMode"]);
        }
        // A non-finite state is refused as fmi2SetContinuousStates refuses it.
        let m = Me::ready("DCMotors", v);
        refused(&m, m.set_real("i1", f64::NAN), &["i1", "not a finite number"]);
    }
}

/// Every call that returns a Warning logs its reason, also when it repeats one (FMI 3.0 section
/// 2.3.1: "If a function does not return fmi3OK, it must provide the reason by calling
/// logMessage at least once with this status"): a repeated
/// fmi3CompletedIntegratorStep that ends the run, and fmi2NewDiscreteStates after
/// terminateSimulation.
#[test]
fn a_repeated_warning_logs_its_reason_every_time() {
    for v in [2u8, 3] {
        // A state beyond the boundary of the workspace, where a completed step ends the run (the
        // issue's reproducer [pi/2, 1e30, 0, 0] no longer does: the angles are taken modulo 2 pi).
        let m = Me::ready("ParallelRobot", v);
        assert_eq!(m.set_x(&[2.14024157040454, 1.0013510831852546, 0.05, -0.05]), OK);
        for k in 0..3 {
            m.clear();
            let (st, terminate) = m.completed();
            assert!(st == WARNING && terminate, "FMI {v}.0 call {k}: {st}: {}", m.log());
            assert!(m.problems().contains("terminateSimulation = true"), "FMI {v}.0 call {k}: {}", m.log());
        }
        let m = Me::ready("ParallelRobot", v);
        assert_eq!(m.set_x(&[2.1402, 1.0014, 1.0, -1.0]), OK);
        assert_eq!(m.enter_event(), OK);
        for k in 0..3 {
            m.clear();
            let (st, terminate) = m.update();
            assert!(st == WARNING && terminate, "FMI {v}.0 call {k}: {st}: {}", m.log());
            assert!(m.problems().contains("terminateSimulation = true"), "FMI {v}.0 call {k}: {}", m.log());
        }
    }
}

/// fmi2GetDerivatives and fmi2GetNominalsOfContinuousStates in initialization mode: allowed by
/// the table of FMI 2.0 section 3.2.3 ("the function fmi2GetDerivatives may be called in
/// initializationMode", the FMI 2.0.1 clarification).
#[test]
fn fmi2_derivatives_and_nominals_are_read_in_initialization_mode() {
    for model in ["ParallelRobot", "DCMotors"] {
        let n = if model == "ParallelRobot" { 4 } else { 2 };
        let m = Me::at(model, 2, "initializationMode");
        let (st, dx) = m.dx(n);
        assert_eq!(st, OK, "{model}: {}", m.log());
        assert!(dx.iter().all(|d| d.is_finite()));
        assert_eq!(m.vector(m.f.nominals, n), (OK, vec![1.0; n]), "{}", m.log());
        // The same derivatives in event mode right after initialization.
        assert_eq!(m.exit_init(), OK);
        assert_eq!(m.dx(n).1, dx);
    }
}

/// fmi2GetStatus and the other status functions are co-simulation functions (FMI 2.0 section
/// 4.2.4): refused on a Model Exchange instance in every state, terminated included.
#[test]
fn fmi2_status_functions_are_refused_on_a_model_exchange_instance() {
    for model in ["ParallelRobot", "DCMotors"] {
        for state in STATES {
            let m = Me::at(model, 2, state);
            let Inst::V2(i) = &m.inst else { unreachable!() };
            let mut k = 0 as c_int;
            let st = unsafe { (i.api.get_status)(i.c, 0, &mut k) };
            refused(&m, st, &[&format!("fmi2GetStatus: not allowed in state {state}"), "a co-simulation function"]);
            let m = Me::at(model, 2, state);
            let Inst::V2(i) = &m.inst else { unreachable!() };
            let mut t = 0.0;
            let st = unsafe { (i.api.get_real_status)(i.c, 2, &mut t) };
            refused(&m, st, &[&format!("fmi2GetRealStatus: not allowed in state {state}")]);
        }
    }
}

#[test]
fn beyond_the_workspace_the_event_indicator_stays_continuous_and_a_completed_step_ends_the_run() {
    // Free fall from Configuration 1 crosses the boundary of the workspace near q1 = 2.1402,
    // q2 = 1.0014 (the singular set, where links 3 and 4 align); a fixed step can land beyond it
    // (fmusim's Euler at 0.8 ms does: q1 = 2.14024157040454, q2 = 1.0013510831852546).
    let geom = RobotParams::thesis().geometry();
    let (inside, beyond) = ([2.13, 1.011], [2.14024157040454, 1.0013510831852546]);
    assert!(geom.sigma(&Vec2::new(inside[0], inside[1])).is_ok());
    assert!(geom.sigma(&Vec2::new(beyond[0], beyond[1])).is_err(), "the test's far state must not close");
    for v in [2u8, 3] {
        let m = Me::ready("ParallelRobot", v);
        let n = 4000;
        let (mut z, mut closes) = (Vec::new(), Vec::new());
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let q = [inside[0] + s * (beyond[0] - inside[0]), inside[1] + s * (beyond[1] - inside[1])];
            assert_eq!(m.set_x(&[q[0], q[1], 0.05, -0.05]), OK);
            let (st, zk) = m.z(1);
            assert_eq!(st, OK, "FMI {v}.0 at q = {q:?}: {}", m.log());
            z.push(zk[0]);
            closes.push(geom.sigma(&Vec2::new(q[0], q[1])).is_ok());
        }
        let edge = closes.iter().position(|c| !c).expect("the segment leaves the workspace");
        assert!(closes[..edge].iter().all(|&c| c) && closes[edge..].iter().all(|&c| !c));
        // positive inside, one sign change before the boundary, negative beyond, and no jump at it
        let changes = z.windows(2).filter(|w| (w[0] > 0.0) != (w[1] > 0.0)).count();
        assert!(z[0] > 0.0 && z[n] < -1e-2 && changes == 1, "FMI {v}.0");
        assert!(z[edge..].iter().all(|&x| x < -1e-2));
        assert!((z[edge] - z[edge - 1]).abs() < 2e-2, "jump {} -> {} at the boundary", z[edge - 1], z[edge]);
        // a completed step inside goes on; beyond the boundary it ends the run with the reason
        assert_eq!(m.set_x(&[inside[0], inside[1], 0.05, -0.05]), OK);
        assert_eq!(m.completed(), (OK, false), "{}", m.log());
        assert_eq!(m.set_x(&[beyond[0], beyond[1], 0.05, -0.05]), OK);
        let (st, terminate) = m.completed();
        assert!(terminate && st == WARNING, "FMI {v}.0: {st} {terminate}");
        let log = m.log();
        assert!(log.contains("beyond the boundary of the workspace") && log.contains("(no q3, q4)"), "{log}");
    }
    // the descriptions ask for the call: the plant has an event indicator, the motors none
    let xml = &texts_of("ParallelRobot").xml;
    assert!(xml.contains("completedIntegratorStepNotNeeded=\"false\""), "{}", &xml[..800]);
    assert!(texts_of("DCMotors").xml.contains("completedIntegratorStepNotNeeded=\"true\""));
}

/// The bad-input suite of Model Exchange, state by state and in both versions: a NaN input, an
/// unknown value reference, a derivative array of the wrong length and a non-finite time, each in
/// every state of the instance. Where the table allows the call, it is refused for its argument
/// with the reason; elsewhere by the table naming the state; and after each refusal the instance
/// is in the error state (FMI 2.0) / Terminated (FMI 3.0).
#[test]
fn bad_input_in_every_model_exchange_state_is_refused_with_its_reason_and_ends_the_instance() {
    type Case = (&'static str, fn(&Me, usize) -> c_int, &'static str);
    let cases: [Case; 4] = [
        (
            "SetReal",
            |m, _| m.set_real(if m.model() == "ParallelRobot" { "tau1" } else { "Va1" }, f64::NAN),
            "is not a finite number",
        ),
        ("GetReal", |m, _| m.get_vr(9999), "valueReference 9999 is not a"),
        ("GetDerivatives", |m, n| m.dx(n + 1).0, "array length"),
        ("SetTime", |m, _| m.set_time(f64::NAN), "time = NaN is not finite"),
    ];
    let allowed = |v: u8, call: &str, s: &str| match call {
        "SetReal" => s != "terminated",
        "GetReal" => v == 3 || s != "instantiated",
        "GetDerivatives" => s != "instantiated",
        _ => s == "continuousTimeMode",
    };
    for v in [2u8, 3] {
        for model in ["ParallelRobot", "DCMotors"] {
            let n = if model == "ParallelRobot" { 4 } else { 2 };
            for state in STATES {
                for (call, f, reason) in cases {
                    let m = Me::at(model, v, state);
                    m.clear();
                    let st = f(&m, n);
                    let cell = format!("FMI {v}.0 {model} {call} in {state}");
                    assert_eq!(st, ERROR, "{cell}: {}", m.log());
                    let log = m.log();
                    let want = if allowed(v, call, state) { reason.to_string() } else { format!("in state {state}") };
                    assert!(log.contains(&want), "{cell}: no {want:?} in\n{log}");
                    match &m.inst {
                        Inst::V2(i) => assert_error_state(i),
                        Inst::V3(i) => assert_terminated(i),
                    }
                }
            }
        }
    }
}

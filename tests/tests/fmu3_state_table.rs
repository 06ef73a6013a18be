//! Every FMI 3.0 function in every state of all six co-simulation FMUs and of the two Model
//! Exchange interfaces, against the "Allowed Function Calls" lists of the FMI 3.0 standard
//! (v3.0.2: section 2.3, the super states FMUStateSettable and Initialized and the states
//! Instantiated, Initialization Mode, Event Mode and Terminated; section 3.2.1, Continuous-Time
//! Mode; section 4.2.1, Step Mode), transcribed here independently of the FMU's own table
//! (`fivebar_fmi::state_table`). For every cell:
//! * a call the lists allow is not refused by the state table; it returns fmi3OK, or, where it
//!   needs a capability these FMUs do not have (clocks, structural parameters, event mode in
//!   co-simulation, adjoint derivatives, ...), fmi3Error naming that capability (`capability`);
//! * a call the lists do not allow returns fmi3Error with a message naming the function and the
//!   state;
//! * after every fmi3Error the instance is in Terminated ("If any function called in super state
//!   FMUStateSettable returns fmi3Error, the FMU enters state Terminated", section 2.3.1), which
//!   the probe of `assert_terminated` checks.

use std::ffi::c_int;
use std::ptr;

use integration_tests::fmu::*;
use integration_tests::fmu3::*;

#[derive(Clone, Copy, Debug, PartialEq)]
enum S {
    Instantiated,
    InitializationMode,
    StepMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
}

impl S {
    fn name(self) -> &'static str {
        match self {
            S::Instantiated => "instantiated",
            S::InitializationMode => "initializationMode",
            S::StepMode => "stepMode",
            S::EventMode => "eventMode",
            S::ContinuousTimeMode => "continuousTimeMode",
            S::Terminated => "terminated",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum If {
    Cs,
    Me,
}

/// The states a co-simulation instance without event mode and a Model Exchange instance go
/// through.
const CS_STATES: [S; 4] = [S::Instantiated, S::InitializationMode, S::StepMode, S::Terminated];
const ME_STATES: [S; 5] = [S::Instantiated, S::InitializationMode, S::EventMode, S::ContinuousTimeMode, S::Terminated];

/// The standard's lists: whether `call` is allowed in state `s` of an instance of `interface`.
fn standard(call: &str, interface: If, s: S) -> bool {
    use S::*;
    let me = interface == If::Me;
    let cs = !me;
    // The super state Initialized: Step Mode, Event Mode, Continuous-Time Mode.
    let initialized = matches!(s, StepMode | EventMode | ContinuousTimeMode);
    match call {
        // FMUStateSettable: every state.
        "fmi3SetDebugLogging"
        | "fmi3Reset"
        | "fmi3GetFMUState"
        | "fmi3SetFMUState"
        | "fmi3FreeFMUState"
        | "fmi3SerializedFMUStateSize"
        | "fmi3SerializeFMUState"
        | "fmi3DeserializeFMUState" => true,
        // Placed in no state's list: answered everywhere (see `capability`).
        "fmi3GetNumberOfVariableDependencies" => true,
        "fmi3EnterInitializationMode" => s == Instantiated,
        "fmi3ExitInitializationMode" => s == InitializationMode,
        "fmi3Terminate" => initialized,
        // Instantiated (its table of equations: "Get variable start values"), Initialization
        // Mode, Event Mode, Continuous-Time Mode, Step Mode, Terminated.
        "fmi3GetFloat64" | "fmi3GetInt64" | "fmi3GetBoolean" | "fmi3GetUInt16" => true,
        // All but Terminated (whose list has no fmi3Set{VariableType}).
        "fmi3SetFloat64" | "fmi3SetInt64" | "fmi3SetBoolean" => s != Terminated,
        "fmi3GetClock" | "fmi3SetClock" => s == EventMode,
        "fmi3GetDirectionalDerivative" | "fmi3GetAdjointDerivative" => s != Instantiated,
        "fmi3GetOutputDerivatives" => cs && matches!(s, StepMode | Terminated),
        "fmi3DoStep" => cs && s == StepMode,
        // Step Mode lists fmi3EnterEventMode (must not be called with eventModeUsed = false),
        // Continuous-Time Mode lists it for Model Exchange; Event Mode does not.
        "fmi3EnterEventMode" => (cs && s == StepMode) || (me && s == ContinuousTimeMode),
        "fmi3EnterStepMode" => cs && s == EventMode,
        "fmi3EnterConfigurationMode" => matches!(s, Instantiated | StepMode | EventMode),
        "fmi3ExitConfigurationMode" => false,
        "fmi3EvaluateDiscreteStates" | "fmi3UpdateDiscreteStates" => s == EventMode,
        // Initialization Mode lists fmi3Get/SetInterval, Event Mode fmi3GetInterval.
        "fmi3GetIntervalDecimal" => matches!(s, InitializationMode | EventMode),
        "fmi3SetIntervalDecimal" => s == InitializationMode,
        "fmi3ActivateModelPartition" => false,
        // Model Exchange only ("Not allowed in Co-Simulation").
        "fmi3EnterContinuousTimeMode" => me && s == EventMode,
        "fmi3CompletedIntegratorStep" | "fmi3SetTime" | "fmi3SetContinuousStates" => me && s == ContinuousTimeMode,
        "fmi3GetContinuousStateDerivatives" | "fmi3GetContinuousStates" | "fmi3GetEventIndicators" => {
            me && s != Instantiated
        }
        "fmi3GetNominalsOfContinuousStates" => me && s != Instantiated,
        "fmi3GetNumberOfContinuousStates" | "fmi3GetNumberOfEventIndicators" => {
            me && matches!(s, Instantiated | EventMode)
        }
        _ => panic!("unknown call {call}"),
    }
}

/// A call the standard allows that needs a capability these FMUs do not have: words of the
/// reason it is refused with.
fn capability(call: &str, interface: If) -> Option<&'static str> {
    match (call, interface) {
        ("fmi3EnterEventMode", If::Cs) => Some("hasEventMode=\"false\""),
        ("fmi3GetDirectionalDerivative", If::Cs) => Some("providesDirectionalDerivatives=\"false\""),
        ("fmi3GetAdjointDerivative", _) => Some("providesAdjointDerivatives=\"false\""),
        ("fmi3GetOutputDerivatives", _) => Some("maxOutputDerivativeOrder=\"0\""),
        ("fmi3EnterConfigurationMode", _) => Some("no structural parameters"),
        ("fmi3EvaluateDiscreteStates", _) => Some("providesEvaluateDiscreteStates=\"false\""),
        ("fmi3GetIntervalDecimal" | "fmi3SetIntervalDecimal", _) => Some("no clocks"),
        ("fmi3GetNumberOfVariableDependencies", _) => Some("providesPerElementDependencies=\"false\""),
        _ => None,
    }
}

const CALLS: [&str; 37] = [
    "fmi3SetDebugLogging",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat64",
    "fmi3GetInt64",
    "fmi3GetBoolean",
    "fmi3GetUInt16",
    "fmi3GetClock",
    "fmi3SetClock",
    "fmi3SetFloat64",
    "fmi3SetInt64",
    "fmi3SetBoolean",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3GetOutputDerivatives",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3EnterStepMode",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3GetIntervalDecimal",
    "fmi3SetIntervalDecimal",
    "fmi3ActivateModelPartition",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3DoStep",
];

/// The Model Exchange calls (the continuous states and event indicators), checked on both kinds
/// of instance.
const ME_CALLS: [&str; 6] = [
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfContinuousStates",
];

/// The parameters a Model Exchange instance needs (the plant's reduced ODE, the motors with L > 0).
fn me_setup(i: &Instance3) {
    if i.model == "ParallelRobot" {
        assert_eq!(i.set_enum("formulation", 3), OK, "{}", i.log.all());
    } else {
        assert_eq!(i.set_real("L", 1e-3), OK, "{}", i.log.all());
    }
}

fn new(model: &str, interface: If) -> Instance3 {
    match interface {
        If::Cs => Instance3::new(model, "table"),
        If::Me => {
            let (c, log) = Instance3::try_model_exchange(model);
            assert!(!c.is_null(), "{}", log.all());
            Instance3 { model: model.to_string(), api: api3(model), c, log }
        }
    }
}

fn in_state(model: &str, interface: If, s: S) -> Instance3 {
    let i = new(model, interface);
    let reach = |target: S| match target {
        S::Instantiated => {}
        S::InitializationMode => {
            assert_eq!(i.enter_init(0.0), OK);
            if interface == If::Me {
                me_setup(&i);
            }
        }
        _ => unreachable!(),
    };
    match s {
        S::Instantiated | S::InitializationMode => reach(s),
        S::StepMode | S::EventMode => {
            reach(S::InitializationMode);
            assert_eq!(i.exit_init(), OK, "{}", i.log.all());
        }
        S::ContinuousTimeMode | S::Terminated => {
            reach(S::InitializationMode);
            assert_eq!(i.exit_init(), OK, "{}", i.log.all());
            if interface == If::Me {
                assert_eq!(update(&i), OK, "{}", i.log.all());
                assert_eq!(unsafe { (i.api.enter_continuous_time_mode)(i.c) }, OK, "{}", i.log.all());
            }
            if s == S::Terminated {
                assert_eq!(i.terminate(), OK, "{}", i.log.all());
            }
        }
    }
    i.log.clear();
    i
}

fn update(i: &Instance3) -> c_int {
    let (mut a, mut b, mut c, mut d, mut e, mut t) = (false, false, false, false, false, 0.0);
    unsafe { (i.api.update_discrete_states)(i.c, &mut a, &mut b, &mut c, &mut d, &mut e, &mut t) }
}

/// The numbers of continuous states and event indicators, and a (derivative, state) pair of
/// value references for the directional derivative.
fn me_sizes(model: &str) -> (usize, usize, [u32; 2]) {
    match model {
        "ParallelRobot" => (4, 1, [vr3(model, "der(q1)"), vr3(model, "q1")]),
        "DCMotors" => (2, 0, [vr3(model, "der(i1)"), vr3(model, "i1")]),
        _ => (0, 0, [0, 0]),
    }
}

/// Calls `call` on `i` (in state `s`) with well-formed arguments; returns the status.
fn call(i: &Instance3, s: S, call: &str) -> c_int {
    let a = i.api;
    let c = i.c;
    let vr = [0u32];
    let mut r = [0.0f64];
    let mut n = [0i64];
    let mut b = [false];
    let mut u = [0u16];
    let (nx, nz, [der, state]) = me_sizes(&i.model);
    let mut x = vec![0.0; nx.max(1)];
    let mut z = vec![0.0; nz.max(1)];
    unsafe {
        match call {
            "fmi3SetDebugLogging" => (a.set_debug_logging)(c, true, 0, ptr::null()),
            "fmi3Reset" => (a.reset)(c),
            "fmi3GetFMUState" => {
                let (st, mut p) = i.get_state();
                if !p.is_null() {
                    i.free_state(&mut p);
                }
                st
            }
            "fmi3SetFMUState" => {
                let (_, mut p) = i.get_state();
                let st = i.set_state(p);
                i.free_state(&mut p);
                st
            }
            "fmi3FreeFMUState" => {
                let (_, mut p) = i.get_state();
                i.free_state(&mut p)
            }
            "fmi3SerializedFMUStateSize" | "fmi3SerializeFMUState" | "fmi3DeserializeFMUState" => {
                let (_, mut p) = i.get_state();
                let mut size = 0usize;
                let mut st = (a.serialized_fmu_state_size)(c, p, &mut size);
                if call != "fmi3SerializedFMUStateSize" {
                    let mut bytes = vec![0u8; size];
                    st = (a.serialize_fmu_state)(c, p, bytes.as_mut_ptr(), size);
                    if call == "fmi3DeserializeFMUState" {
                        let mut q = ptr::null_mut();
                        st = (a.deserialize_fmu_state)(c, bytes.as_ptr(), size, &mut q);
                        i.free_state(&mut q);
                    }
                }
                i.free_state(&mut p);
                st
            }
            "fmi3EnterInitializationMode" => i.enter_init(0.0),
            "fmi3ExitInitializationMode" => i.exit_init(),
            "fmi3EnterEventMode" => (a.enter_event_mode)(c),
            "fmi3Terminate" => i.terminate(),
            "fmi3GetFloat64" => (a.get_float64)(c, vr.as_ptr(), 1, r.as_mut_ptr(), 1),
            "fmi3GetInt64" => (a.get_int64)(c, vr.as_ptr(), 0, n.as_mut_ptr(), 0),
            "fmi3GetBoolean" => (a.get_boolean)(c, vr.as_ptr(), 0, b.as_mut_ptr(), 0),
            "fmi3GetUInt16" => (a.get_uint16)(c, vr.as_ptr(), 0, u.as_mut_ptr(), 0),
            "fmi3GetClock" => (a.get_clock)(c, vr.as_ptr(), 0, b.as_mut_ptr()),
            "fmi3SetClock" => (a.set_clock)(c, vr.as_ptr(), 0, b.as_ptr()),
            // vr 0 is the first input of every FMU (continuous), settable wherever Set is allowed.
            "fmi3SetFloat64" => (a.set_float64)(c, vr.as_ptr(), 1, &0.0, 1),
            "fmi3SetInt64" => (a.set_int64)(c, vr.as_ptr(), 0, n.as_ptr(), 0),
            "fmi3SetBoolean" => (a.set_boolean)(c, vr.as_ptr(), 0, b.as_ptr(), 0),
            "fmi3GetDirectionalDerivative" | "fmi3GetAdjointDerivative" => {
                let (unk, kn) = if nx > 0 { ([der], [state]) } else { (vr, vr) };
                let f = if call == "fmi3GetDirectionalDerivative" {
                    a.get_directional_derivative
                } else {
                    a.get_adjoint_derivative
                };
                f(c, unk.as_ptr(), 1, kn.as_ptr(), 1, [1.0].as_ptr(), 1, r.as_mut_ptr(), 1)
            }
            "fmi3GetOutputDerivatives" => {
                (a.get_output_derivatives)(c, vr.as_ptr(), 1, [1].as_ptr(), r.as_mut_ptr(), 1)
            }
            "fmi3GetNumberOfVariableDependencies" => {
                let mut k = 0usize;
                (a.get_number_of_variable_dependencies)(c, 0, &mut k)
            }
            "fmi3EnterConfigurationMode" => (a.enter_configuration_mode)(c),
            "fmi3ExitConfigurationMode" => (a.exit_configuration_mode)(c),
            "fmi3EnterStepMode" => (a.enter_step_mode)(c),
            "fmi3EvaluateDiscreteStates" => (a.evaluate_discrete_states)(c),
            "fmi3UpdateDiscreteStates" => update(i),
            "fmi3GetIntervalDecimal" => {
                let mut q = 0 as c_int;
                (a.get_interval_decimal)(c, vr.as_ptr(), 0, r.as_mut_ptr(), &mut q)
            }
            "fmi3SetIntervalDecimal" => (a.set_interval_decimal)(c, vr.as_ptr(), 0, r.as_ptr()),
            "fmi3ActivateModelPartition" => (a.activate_model_partition)(c, 0, 0.0),
            "fmi3EnterContinuousTimeMode" => (a.enter_continuous_time_mode)(c),
            "fmi3CompletedIntegratorStep" => {
                let (mut e, mut t) = (false, false);
                (a.completed_integrator_step)(c, true, &mut e, &mut t)
            }
            // Every state reached through initialization is at t = 0.
            "fmi3SetTime" => (a.set_time)(c, 0.0),
            "fmi3DoStep" => i.step(0.0, 1e-3),
            "fmi3SetContinuousStates" => {
                // The current states where they can be read (continuous-time mode).
                if s == S::ContinuousTimeMode {
                    assert_eq!((a.get_continuous_states)(c, x.as_mut_ptr(), nx), OK, "{}", i.log.all());
                }
                (a.set_continuous_states)(c, x.as_ptr(), nx)
            }
            "fmi3GetContinuousStates" => (a.get_continuous_states)(c, x.as_mut_ptr(), nx),
            "fmi3GetContinuousStateDerivatives" => (a.get_continuous_state_derivatives)(c, x.as_mut_ptr(), nx),
            "fmi3GetEventIndicators" => (a.get_event_indicators)(c, z.as_mut_ptr(), nz),
            "fmi3GetNominalsOfContinuousStates" => (a.get_nominals_of_continuous_states)(c, x.as_mut_ptr(), nx),
            "fmi3GetNumberOfContinuousStates" => {
                let mut k = 0usize;
                let st = (a.get_number_of_continuous_states)(c, &mut k);
                assert!(st != OK || k == nx, "{k} states");
                st
            }
            _ => panic!("unknown call {call}"),
        }
    }
}

/// Checks one cell: the call on a fresh instance in `s`.
fn check_cell(model: &str, interface: If, s: S, name: &str) -> bool {
    let i = in_state(model, interface, s);
    let st = call(&i, s, name);
    let log = i.log.all();
    let refused = log.contains("not allowed in state");
    let allowed = standard(name, interface, s);
    let cell = format!("{model} {interface:?} {name} in {}", s.name());
    match (allowed, capability(name, interface)) {
        (true, None) => assert_eq!(st, OK, "{cell}: allowed, status {st}\n{log}"),
        (true, Some(words)) => {
            assert_eq!(st, ERROR, "{cell}: allowed, but the capability is missing: status {st}\n{log}");
            assert!(!refused && log.contains("not supported") && log.contains(words), "{cell}: {words:?}\n{log}");
        }
        (false, _) => {
            assert_eq!(st, ERROR, "{cell}: not allowed, status {st}\n{log}");
            let named = log.contains(&format!("{name}: not allowed in state {}", s.name()))
                || (name.starts_with("fmi3Set") && log.contains(&format!("in state {}", s.name())));
            assert!(named, "{cell}: no refusal naming the state\n{log}");
        }
    }
    if st == ERROR {
        assert_terminated(&i);
    }
    assert!(!log.contains("fmi2"), "{cell}: an FMI 2.0 name in\n{log}");
    assert!(!log.contains("panic"), "{cell}: a caught panic\n{log}");
    allowed
}

#[test]
fn every_fmi3_co_simulation_call_in_every_state_follows_the_standards_lists_for_all_six_fmus() {
    let (mut checked, mut allowed) = (0, 0);
    for model in all3() {
        for s in CS_STATES {
            for name in CALLS.iter().chain(&ME_CALLS) {
                allowed += usize::from(check_cell(model, If::Cs, s, name));
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 6 * 4 * (CALLS.len() + ME_CALLS.len()));
    assert!(allowed > 0 && allowed < checked);
}

#[test]
fn every_fmi3_model_exchange_call_in_every_state_follows_the_standards_lists() {
    let (mut checked, mut allowed) = (0, 0);
    for model in ["ParallelRobot", "DCMotors"] {
        for s in ME_STATES {
            for name in CALLS.iter().chain(&ME_CALLS) {
                allowed += usize::from(check_cell(model, If::Me, s, name));
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 2 * 5 * (CALLS.len() + ME_CALLS.len()));
    assert!(allowed > 0 && allowed < checked);
}

#[test]
fn start_values_are_readable_in_instantiated_and_calculated_ones_are_refused() {
    let p = Instance3::new("ParallelRobot", "x");
    let q = p.reals(&["q1", "m2", "tau1"]);
    assert_eq!(q[0], std::f64::consts::FRAC_PI_2);
    assert_eq!(q[1], 0.195, "m2 of Table 2-1");
    assert_eq!(p.get_enum("formulation"), (OK, 1));
    let (st, t) = p.get_vrs(&[40_000]);
    assert_eq!((st, t[0]), (OK, 0.0));
    let (st, _) = p.get_vrs(&[p.vr("q3")]);
    assert_fails3(&p, st, &["variable q3", "no value before initialization", "fmi3EnterInitializationMode"]);
}

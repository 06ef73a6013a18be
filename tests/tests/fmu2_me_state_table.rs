//! Every FMI 2.0 function in every state of the Model Exchange interfaces of ParallelRobot and
//! DCMotors, against the table of FMI 2.0 section 3.2.3 ("State Machine of Calling Sequence",
//! v2.0.5) with its footnotes, transcribed here independently of the FMU's own table
//! (`fivebar_fmi::state_table`). For every cell:
//! * a call the table allows is not refused by the state table and returns fmi2OK;
//! * a call the table does not allow returns fmi2Error with a message naming the function and the
//!   state (the co-simulation functions too: fmi2DoStep, fmi2GetStatus, ... are no functions of
//!   a Model Exchange instance);
//! * after every fmi2Error the instance is in the error state (section 2.1.3), which the probe of
//!   `assert_error_state` checks.

use std::ffi::c_int;
use std::ptr;

use integration_tests::fmu::*;

const STATES: [&str; 6] =
    ["instantiated", "initializationMode", "eventMode", "continuousTimeMode", "terminated", "error"];

/// The table of section 3.2.3: whether `call` is allowed in `s`. Footnotes: 1-4 are the
/// per-variable rules of fmi2SetXXX (the call here sets the first input, which every rule
/// allows), 5: fmi2SetReal in continuous-time mode for continuous inputs and states, 7: "always,
/// but retrieved values are usable for debugging only" (error), 8: fmi2SetTime in event mode
/// "only for a Pure Discrete-Time FMU" (these have continuous states: not allowed).
fn table(call: &str, s: &str) -> bool {
    let any = true;
    match call {
        c if fmi2_allowed_in_every_state(c) => any,
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => s == "instantiated",
        "fmi2ExitInitializationMode" => s == "initializationMode",
        "fmi2Terminate" => matches!(s, "eventMode" | "continuousTimeMode"),
        "fmi2GetReal" | "fmi2GetInteger" | "fmi2GetBoolean" | "fmi2GetString" => s != "instantiated",
        "fmi2SetReal" => matches!(s, "instantiated" | "initializationMode" | "eventMode" | "continuousTimeMode"),
        "fmi2SetInteger" | "fmi2SetBoolean" | "fmi2SetString" => {
            matches!(s, "instantiated" | "initializationMode" | "eventMode")
        }
        "fmi2GetDirectionalDerivative" => s != "instantiated",
        "fmi2EnterEventMode" => matches!(s, "eventMode" | "continuousTimeMode"),
        "fmi2NewDiscreteStates" | "fmi2EnterContinuousTimeMode" => s == "eventMode",
        "fmi2CompletedIntegratorStep" | "fmi2SetTime" | "fmi2SetContinuousStates" => s == "continuousTimeMode",
        "fmi2GetEventIndicators" | "fmi2GetContinuousStates" | "fmi2GetDerivatives" => s != "instantiated",
        "fmi2GetNominalsOfContinuousStates" => any,
        // The co-simulation functions (section 4.2.4): none in a Model Exchange instance.
        "fmi2SetRealInputDerivatives"
        | "fmi2GetRealOutputDerivatives"
        | "fmi2DoStep"
        | "fmi2CancelStep"
        | "fmi2GetStatus"
        | "fmi2GetRealStatus"
        | "fmi2GetIntegerStatus"
        | "fmi2GetBooleanStatus"
        | "fmi2GetStringStatus" => false,
        _ => panic!("unknown call {call}"),
    }
}

/// The Model Exchange functions (FMI 2.0 section 3.2), in the standard's order.
const ME_CALLS: [&str; 10] = [
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetNominalsOfContinuousStates",
];

/// (number of states, number of event indicators, a state derivative and its state).
fn sizes(model: &str) -> (usize, usize, [u32; 2]) {
    match model {
        "ParallelRobot" => (4, 1, [vr(model, "der(q1)"), vr(model, "q1")]),
        _ => (2, 0, [vr(model, "der(i1)"), vr(model, "i1")]),
    }
}

fn in_state(model: &str, s: &str) -> Instance {
    let i = Instance::try_new(model, "me-table", guid(model), MODEL_EXCHANGE, false)
        .unwrap_or_else(|(log, _)| panic!("{model}: {}", log.all()));
    if s == "instantiated" {
        return i;
    }
    assert_eq!(i.setup(0.0), OK);
    assert_eq!(i.enter_init(), OK);
    if model == "ParallelRobot" {
        assert_eq!(i.set_integer("formulation", 3), OK, "{}", i.log.all());
    } else {
        assert_eq!(i.set_real("L", 1e-3), OK, "{}", i.log.all());
    }
    if s == "initializationMode" {
        return i;
    }
    assert_eq!(i.exit_init(), OK, "{}", i.log.all());
    if s == "eventMode" {
        return i;
    }
    let mut e = EventInfo2::default();
    assert_eq!(unsafe { (i.api.new_discrete_states)(i.c, &mut e) }, OK, "{}", i.log.all());
    assert_eq!(unsafe { (i.api.enter_continuous_time_mode)(i.c) }, OK, "{}", i.log.all());
    match s {
        "continuousTimeMode" => {}
        "terminated" => assert_eq!(i.terminate(), OK),
        "error" => {
            // An error in continuous-time mode: the model is there, as in a real run.
            assert_eq!(i.set_real(if model == "ParallelRobot" { "tau1" } else { "Va1" }, f64::NAN), ERROR);
        }
        _ => panic!("unknown state {s}"),
    }
    i.log.clear();
    i
}

fn call(i: &Instance, s: &str, call: &str) -> c_int {
    if let Some(st) = call_fmi2(i, call) {
        return st;
    }
    let a = i.api;
    let c = i.c;
    let mut r = [0.0f64];
    let (nx, nz, [der, state]) = sizes(&i.model);
    let mut x = vec![0.0; nx];
    let mut z = vec![0.0; nz.max(1)];
    unsafe {
        match call {
            "fmi2SetDebugLogging" => (a.set_debug_logging)(c, 1, 0, ptr::null()),
            "fmi2GetDirectionalDerivative" => (a.get_directional_derivative)(
                c,
                [der].as_ptr(),
                1,
                [state].as_ptr(),
                1,
                [1.0].as_ptr(),
                r.as_mut_ptr(),
            ),
            "fmi2EnterEventMode" => (a.enter_event_mode)(c),
            "fmi2NewDiscreteStates" => {
                let mut e = EventInfo2::default();
                (a.new_discrete_states)(c, &mut e)
            }
            "fmi2EnterContinuousTimeMode" => (a.enter_continuous_time_mode)(c),
            "fmi2CompletedIntegratorStep" => {
                let (mut e, mut t) = (0, 0);
                (a.completed_integrator_step)(c, 1, &mut e, &mut t)
            }
            // Every state reached through initialization is at t = 0.
            "fmi2SetTime" => (a.set_time)(c, 0.0),
            "fmi2SetContinuousStates" => {
                if s == "continuousTimeMode" {
                    assert_eq!((a.get_continuous_states)(c, x.as_mut_ptr(), nx), OK, "{}", i.log.all());
                }
                (a.set_continuous_states)(c, x.as_ptr(), nx)
            }
            "fmi2GetEventIndicators" => (a.get_event_indicators)(c, z.as_mut_ptr(), nz),
            "fmi2GetContinuousStates" => (a.get_continuous_states)(c, x.as_mut_ptr(), nx),
            "fmi2GetDerivatives" => (a.get_derivatives)(c, x.as_mut_ptr(), nx),
            "fmi2GetNominalsOfContinuousStates" => (a.get_nominals_of_continuous_states)(c, x.as_mut_ptr(), nx),
            _ => panic!("unknown call {call}"),
        }
    }
}

#[test]
fn every_fmi2_model_exchange_call_in_every_state_follows_the_fmi2_table() {
    // Every FMI 2.0 function, the co-simulation ones too.
    let calls = [&FMI2_CALLS_OF_BOTH_TYPES[..], &ME_CALLS, &FMI2_CO_SIMULATION_CALLS].concat();
    let (mut checked, mut allowed) = (0, 0);
    for model in ["ParallelRobot", "DCMotors"] {
        for s in STATES {
            for &name in &calls {
                let i = in_state(model, s);
                let st = call(&i, s, name);
                let log = i.log.all();
                let cell = format!("{model} {name} in {s}");
                if table(name, s) {
                    allowed += 1;
                    assert_eq!(st, OK, "{cell}: allowed, status {st}\n{log}");
                } else {
                    assert_eq!(st, ERROR, "{cell}: not allowed, status {st}\n{log}");
                    let named = log.contains(&format!("{name}: not allowed in state {s}"))
                        || (name.starts_with("fmi2Set") && log.contains(&format!("in state {s}")));
                    assert!(named, "{cell}: no refusal naming the state\n{log}");
                    assert_error_state(&i);
                }
                assert!(!log.contains("panic"), "{cell}: a caught panic\n{log}");
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 2 * STATES.len() * calls.len());
    assert!(allowed > 0 && allowed < checked);
}

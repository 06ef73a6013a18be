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

use std::ffi::{c_char, c_int};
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
        "fmi2SetDebugLogging" | "fmi2Reset" => any,
        "fmi2GetFMUstate"
        | "fmi2SetFMUstate"
        | "fmi2FreeFMUstate"
        | "fmi2SerializedFMUstateSize"
        | "fmi2SerializeFMUstate"
        | "fmi2DeSerializeFMUstate" => any,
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

const CALLS: [&str; 40] = [
    "fmi2SetDebugLogging",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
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
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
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
    let a = i.api;
    let c = i.c;
    let vr = [0u32];
    let mut r = [0.0f64];
    let mut n = [0 as c_int];
    let mut st: *const c_char = ptr::null();
    let mut k = 0 as c_int;
    let (nx, nz, [der, state]) = sizes(&i.model);
    let mut x = vec![0.0; nx];
    let mut z = vec![0.0; nz.max(1)];
    unsafe {
        match call {
            "fmi2SetDebugLogging" => (a.set_debug_logging)(c, 1, 0, ptr::null()),
            "fmi2Reset" => (a.reset)(c),
            "fmi2GetFMUstate" => {
                let mut p = ptr::null_mut();
                let r = (a.get_fmu_state)(c, &mut p);
                if !p.is_null() {
                    (a.free_fmu_state)(c, &mut p);
                }
                r
            }
            "fmi2SetFMUstate" => {
                let mut p = ptr::null_mut();
                (a.get_fmu_state)(c, &mut p);
                let r = (a.set_fmu_state)(c, p);
                (a.free_fmu_state)(c, &mut p);
                r
            }
            "fmi2FreeFMUstate" => {
                let mut p = ptr::null_mut();
                (a.get_fmu_state)(c, &mut p);
                (a.free_fmu_state)(c, &mut p)
            }
            "fmi2SerializedFMUstateSize" | "fmi2SerializeFMUstate" | "fmi2DeSerializeFMUstate" => {
                let mut p = ptr::null_mut();
                (a.get_fmu_state)(c, &mut p);
                let mut size = 0usize;
                let mut r = (a.serialized_fmu_state_size)(c, p, &mut size);
                if call != "fmi2SerializedFMUstateSize" {
                    let mut b = vec![0 as c_char; size];
                    r = (a.serialize_fmu_state)(c, p, b.as_mut_ptr(), size);
                    if call == "fmi2DeSerializeFMUstate" {
                        let mut q = ptr::null_mut();
                        r = (a.deserialize_fmu_state)(c, b.as_ptr(), size, &mut q);
                        (a.free_fmu_state)(c, &mut q);
                    }
                }
                (a.free_fmu_state)(c, &mut p);
                r
            }
            "fmi2SetupExperiment" => (a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0),
            "fmi2EnterInitializationMode" => (a.enter_initialization_mode)(c),
            "fmi2ExitInitializationMode" => (a.exit_initialization_mode)(c),
            "fmi2Terminate" => (a.terminate)(c),
            "fmi2GetReal" => (a.get_real)(c, vr.as_ptr(), 1, r.as_mut_ptr()),
            "fmi2GetInteger" => (a.get_integer)(c, vr.as_ptr(), 0, n.as_mut_ptr()),
            "fmi2GetBoolean" => (a.get_boolean)(c, vr.as_ptr(), 0, n.as_mut_ptr()),
            "fmi2GetString" => (a.get_string)(c, vr.as_ptr(), 0, &mut st),
            // vr 0: the first input (continuous), settable wherever fmi2SetReal is allowed.
            "fmi2SetReal" => (a.set_real)(c, vr.as_ptr(), 1, &0.0),
            "fmi2SetInteger" => (a.set_integer)(c, vr.as_ptr(), 0, n.as_ptr()),
            "fmi2SetBoolean" => (a.set_boolean)(c, vr.as_ptr(), 0, n.as_ptr()),
            "fmi2SetString" => (a.set_string)(c, vr.as_ptr(), 0, &st),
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
            "fmi2SetRealInputDerivatives" => (a.set_real_input_derivatives)(c, vr.as_ptr(), 1, n.as_ptr(), r.as_ptr()),
            "fmi2GetRealOutputDerivatives" => {
                (a.get_real_output_derivatives)(c, vr.as_ptr(), 1, n.as_ptr(), r.as_mut_ptr())
            }
            "fmi2DoStep" => (a.do_step)(c, 0.0, 1e-3, 1),
            "fmi2CancelStep" => (a.cancel_step)(c),
            "fmi2GetStatus" => (a.get_status)(c, 0, &mut k),
            "fmi2GetRealStatus" => (a.get_real_status)(c, 2, r.as_mut_ptr()),
            "fmi2GetIntegerStatus" => (a.get_integer_status)(c, 0, n.as_mut_ptr()),
            "fmi2GetBooleanStatus" => (a.get_boolean_status)(c, 3, n.as_mut_ptr()),
            "fmi2GetStringStatus" => (a.get_string_status)(c, 1, &mut st),
            _ => panic!("unknown call {call}"),
        }
    }
}

#[test]
fn every_fmi2_model_exchange_call_in_every_state_follows_the_fmi2_table() {
    let (mut checked, mut allowed) = (0, 0);
    for model in ["ParallelRobot", "DCMotors"] {
        for s in STATES {
            for name in CALLS {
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
    assert_eq!(checked, 2 * STATES.len() * CALLS.len());
    assert!(allowed > 0 && allowed < checked);
}

//! Every FMI 3.0 function in every state of all six FMUs against the state masks of the FMI 3.0
//! reference implementation (modelica/Reference-FMUs, src/fmi3Functions.c, `MASK_fmi3*`),
//! restricted to the states a co-simulation FMU without event mode can be in. The cells where this
//! FMU's table differs from the reference are listed below with the reason (docs/fmi.md); every
//! other cell must agree, and a refused call must return fmi3Error with a message naming the
//! function and the state.

use std::ffi::c_int;
use std::ptr;

use integration_tests::fmu::*;
use integration_tests::fmu3::*;

#[derive(Clone, Copy, Debug, PartialEq)]
enum S {
    Instantiated,
    InitializationMode,
    StepMode,
    StepDiscarded,
    Terminated,
    Error,
}

impl S {
    fn name(self) -> &'static str {
        match self {
            S::Instantiated => "instantiated",
            S::InitializationMode => "initializationMode",
            S::StepMode => "stepMode",
            S::StepDiscarded => "stepDiscarded",
            S::Terminated => "terminated",
            S::Error => "error",
        }
    }
}

/// The Reference-FMUs' masks for these states.
fn reference(call: &str, s: S) -> bool {
    use S::*;
    match call {
        "fmi3SetDebugLogging"
        | "fmi3Reset"
        | "fmi3GetFMUState"
        | "fmi3SetFMUState"
        | "fmi3FreeFMUState"
        | "fmi3SerializedFMUStateSize"
        | "fmi3SerializeFMUState"
        | "fmi3DeserializeFMUState"
        | "fmi3GetClock" => true,
        "fmi3EnterInitializationMode" => s == Instantiated,
        "fmi3ExitInitializationMode" => s == InitializationMode,
        "fmi3EnterEventMode" => s == StepMode,
        "fmi3Terminate" => matches!(s, StepMode | StepDiscarded),
        // MASK_fmi3GetFloat32 (all getters)
        "fmi3GetFloat64" | "fmi3GetInt64" | "fmi3GetBoolean" | "fmi3GetUInt16" => {
            matches!(s, Instantiated | InitializationMode | StepMode | Terminated)
        }
        // MASK_fmi3SetFloat32 / MASK_fmi3SetInt8
        "fmi3SetFloat64" | "fmi3SetInt64" | "fmi3SetBoolean" => {
            matches!(s, Instantiated | InitializationMode | StepMode | Terminated)
        }
        "fmi3GetDirectionalDerivative" => matches!(s, InitializationMode | StepMode | Terminated),
        "fmi3EnterConfigurationMode" => matches!(s, Instantiated | StepMode),
        "fmi3EnterStepMode" => s == InitializationMode,
        "fmi3SetTime" => false,
        "fmi3DoStep" => s == StepMode,
        _ => panic!("unknown call {call}"),
    }
}

/// Where this FMU's table differs from the reference, and why (docs/fmi.md, section FMI 3.0).
fn deviation(call: &str, s: S) -> Option<&'static str> {
    use S::*;
    match (call, s) {
        ("fmi3EnterEventMode", StepMode) => Some("hasEventMode=\"false\": there is no event mode to enter"),
        ("fmi3EnterConfigurationMode", Instantiated | StepMode) => Some("no structural parameters"),
        ("fmi3EnterStepMode", InitializationMode) => Some("no event mode: exit initialization goes to step mode"),
        ("fmi3SetFloat64" | "fmi3SetInt64" | "fmi3SetBoolean", Terminated) => {
            Some("the FMI 2.0 rule: nothing is set after Terminate (fmi3Reset first)")
        }
        ("fmi3GetFloat64" | "fmi3GetInt64" | "fmi3GetBoolean" | "fmi3GetUInt16", StepDiscarded | Error) => {
            Some("values stay readable for diagnosis after a discarded or failed computation")
        }
        ("fmi3GetDirectionalDerivative", StepDiscarded | Error) => Some("the FMI 2.0 row (the call is unsupported)"),
        _ => None,
    }
}

fn failing_init(model: &str) -> (&'static str, f64) {
    match model {
        "ParallelRobot" => ("c", 2.0),
        "DCMotors" => ("v_minus1", 1.0),
        _ => ("circle_r", 0.6),
    }
}

/// A plant in stepDiscarded: the reduced ODE with its singularity threshold just below the
/// starting measure, pushed by a torque until a step is discarded.
fn plant_step_discarded() -> Instance3 {
    for tau in [5.0, -5.0] {
        let p = Instance3::new("ParallelRobot", "sd");
        assert_eq!(p.set_enum("formulation", 3), OK);
        assert_eq!(p.enter_init(0.0), OK);
        let s0 = p.real("singularity").abs();
        assert_eq!(p.set_real("singularity_threshold", s0 * (1.0 - 1e-9)), OK);
        assert_eq!(p.exit_init(), OK, "{}", p.log.all());
        assert_eq!(p.set_reals(&["tau1", "tau2"], &[tau, -tau]), OK);
        for k in 0..50 {
            match p.step(k as f64 * 1e-3, 1e-3) {
                OK => continue,
                DISCARD => return p,
                st => panic!("status {st}: {}", p.log.all()),
            }
        }
    }
    panic!("no torque drove the plant towards the singular set");
}

fn in_state(model: &str, s: S) -> Option<Instance3> {
    let i = Instance3::new(model, "table");
    match s {
        S::Instantiated => {}
        S::InitializationMode => assert_eq!(i.enter_init(0.0), OK),
        S::StepMode => i.init(),
        S::Terminated => {
            i.init();
            assert_eq!(i.terminate(), OK);
        }
        S::Error => {
            let (name, x) = failing_init(model);
            assert_eq!(i.set_real(name, x), OK);
            assert_eq!(i.enter_init(0.0), OK);
            assert!(i.exit_init() >= ERROR);
        }
        S::StepDiscarded => return (model == "ParallelRobot").then(plant_step_discarded),
    }
    i.log.clear();
    Some(i)
}

/// Calls `call` on `i` with well-formed arguments (value reference 0: the first input of every
/// FMU; zero-length arrays for the types it does not have); returns the status.
fn call(i: &Instance3, call: &str) -> c_int {
    let a = i.api;
    let c = i.c;
    let vr = [0u32];
    let mut r = [0.0f64];
    let mut n = [0i64];
    let mut b = [false];
    let mut u = [0u16];
    unsafe {
        match call {
            "fmi3SetDebugLogging" => (a.set_debug_logging)(c, false, 0, ptr::null()),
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
            "fmi3GetClock" => (a.get_clock)(c, vr.as_ptr(), 0, b.as_mut_ptr()),
            "fmi3EnterInitializationMode" => i.enter_init(0.0),
            "fmi3ExitInitializationMode" => i.exit_init(),
            "fmi3EnterEventMode" => (a.enter_event_mode)(c),
            "fmi3Terminate" => i.terminate(),
            "fmi3GetFloat64" => (a.get_float64)(c, vr.as_ptr(), 1, r.as_mut_ptr(), 1),
            "fmi3GetInt64" => (a.get_int64)(c, vr.as_ptr(), 0, n.as_mut_ptr(), 0),
            "fmi3GetBoolean" => (a.get_boolean)(c, vr.as_ptr(), 0, b.as_mut_ptr(), 0),
            "fmi3GetUInt16" => (a.get_uint16)(c, vr.as_ptr(), 0, u.as_mut_ptr(), 0),
            "fmi3SetFloat64" => (a.set_float64)(c, vr.as_ptr(), 1, &0.0, 1),
            "fmi3SetInt64" => (a.set_int64)(c, vr.as_ptr(), 0, n.as_ptr(), 0),
            "fmi3SetBoolean" => (a.set_boolean)(c, vr.as_ptr(), 0, b.as_ptr(), 0),
            "fmi3GetDirectionalDerivative" => {
                (a.get_directional_derivative)(c, vr.as_ptr(), 1, vr.as_ptr(), 1, r.as_ptr(), 1, r.as_mut_ptr(), 1)
            }
            "fmi3EnterConfigurationMode" => (a.enter_configuration_mode)(c),
            "fmi3EnterStepMode" => (a.enter_step_mode)(c),
            "fmi3SetTime" => (a.set_time)(c, 0.0),
            "fmi3DoStep" => {
                let (_, t) = i.get_vrs(&[40_000]);
                i.step(t[0], 1e-3)
            }
            _ => panic!("unknown call {call}"),
        }
    }
}

const CALLS: [&str; 28] = [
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
    "fmi3EnterConfigurationMode",
    "fmi3EnterStepMode",
    "fmi3SetTime",
    "fmi3DoStep",
    // repeated last: each call runs on a fresh instance in the state, so order does not matter
    "fmi3GetFloat64",
    "fmi3Terminate",
    "fmi3Reset",
];

#[test]
fn every_fmi3_call_in_every_state_follows_the_reference_masks_for_all_six_fmus() {
    let states = [S::Instantiated, S::InitializationMode, S::StepMode, S::StepDiscarded, S::Terminated, S::Error];
    let mut checked = 0;
    let mut deviations = 0;
    for model in all3() {
        for s in states {
            for name in CALLS {
                let Some(i) = in_state(model, s) else { continue };
                let st = call(&i, name);
                let log = i.log.all();
                let refused = log.contains("not allowed in state");
                let expected = reference(name, s) != deviation(name, s).is_some();
                let why = deviation(name, s).map(|w| format!(" (differs from the reference: {w})")).unwrap_or_default();
                deviations += usize::from(!why.is_empty());
                if expected {
                    assert!(!refused, "{model} {name} in {}{why}: refused\n{log}", s.name());
                } else {
                    assert_eq!(st, ERROR, "{model} {name} in {}{why}: status {st}\n{log}", s.name());
                    let named = log.contains(&format!("{name}: not allowed in state {}", s.name()))
                        || (name.starts_with("fmi3Set") && log.contains(&format!("in state {}", s.name())));
                    assert!(named, "{model} {name} in {}{why}: no refusal naming the state\n{log}", s.name());
                }
                assert!(!log.contains("fmi2"), "{model} {name}: an FMI 2.0 name in\n{log}");
                assert!(!log.contains("panic"), "{model} {name}: a caught panic\n{log}");
                checked += 1;
            }
        }
    }
    // 6 FMUs x 5 states x 28 calls, plus stepDiscarded for the plant.
    assert_eq!(checked, 6 * 5 * 28 + 28);
    assert!(deviations > 0);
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

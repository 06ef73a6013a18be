//! Hostile input, each case named after the defect it guards against: extreme values that used to
//! give NaN outputs under fmi2OK, corrupted and crafted FMU states, the FMI 2.0 state table in
//! every state of every FMU, huge counts, long steps, and a binary asked to instantiate another
//! model. Nothing may panic: no logged message may contain "panic". Each class is checked through
//! FMI 2.0 and, in the second half, through FMI 3.0.

use std::ffi::{c_char, c_int, c_void, CString};
use std::ptr;

use integration_tests::fmu::*;
use integration_tests::fmu3::*;

fn initialized(model: &str) -> Instance {
    let i = Instance::new(model, "inst");
    i.init();
    i
}

/// The FMU's communication time (fmi2LastSuccessfulTime; 0 where the status is not allowed).
fn time_now(i: &Instance) -> f64 {
    let mut t = 0.0;
    unsafe { (i.api.get_real_status)(i.c, 2, &mut t) };
    t
}

fn no_panic(i: &Instance) {
    let all = i.log.all();
    assert!(!all.contains("panic"), "[{}] a panic was caught:\n{all}", i.model);
}

// ---- extreme values: refused at set time, naming variable, value and range ---------------------

#[test]
fn extreme_parameters_that_gave_nan_outputs_are_refused_with_their_range() {
    // The reported plant and motor cases, and for every controller of the manifest its
    // theta_lyapunov_1 = +-1e308 and 1e308 on each gain it has (c1, kp1, gamma_1).
    let mut cases: Vec<(&str, &str, f64)> = vec![
        ("ParallelRobot", "m1", 1e308),
        ("ParallelRobot", "l1", 1e300),
        ("ParallelRobot", "g", 1e308),
        ("ParallelRobot", "load_mass", 1e308),
        ("DCMotors", "G", 1e308),
    ];
    for model in controllers() {
        cases.push((model, "theta_lyapunov_1", 1e308));
        cases.push((model, "theta_lyapunov_1", -1e308));
        for gain in ["c1", "kp1", "gamma_1"] {
            if texts_of(model).xml.contains(&format!("name=\"{gain}\"")) {
                cases.push((model, gain, 1e308));
            }
        }
    }
    for (model, name, x) in cases {
        let i = Instance::new(model, "x");
        let shown = format!("{x:e}");
        assert_fails(&i, i.set_real(name, x), &[name, &shown, "allowed range ["]);
        no_panic(&i);
    }
}

#[test]
fn extreme_input_in_initialization_mode_is_refused() {
    for model in ["AdaptiveBackstepping", "PD", "ParallelRobot"] {
        let i = Instance::new(model, "x");
        i.setup(0.0);
        i.enter_init();
        assert_fails(&i, i.set_real("q1", 1e308), &["q1", "1e308", "max = 1000 rad"]);
        // The refused value was not stored: the model initialises from the start values.
        assert_eq!(i.exit_init(), OK, "{}", i.log.all());
    }
}

#[test]
fn in_range_values_whose_result_overflows_give_error_not_ok_with_inf() {
    // R at its smallest positive double: G Kt / R overflows the torque; the layer's finite check
    // turns the would-be -inf output into fmi2Error naming tau1 (never fmi2OK with -inf).
    let m = Instance::new("DCMotors", "m");
    assert_eq!(m.set_reals(&["R", "Ke", "G"], &[f64::MIN_POSITIVE, 10.0, 1e4]), OK, "{}", m.log.all());
    m.init();
    assert_eq!(m.set_real("w1", 1e3), OK);
    let (st, v) = m.get_reals(&["tau1"]);
    assert_fails(&m, st, &["non-finite", "tau1"]);
    assert!(!v[0].is_finite());
    // The instance is in the error state: a step is refused by the state table, reset recovers.
    assert_fails(&m, m.step(0.0, 1e-3), &["fmi2DoStep", "not allowed in state error"]);
    assert_eq!(m.reset(), OK);
    m.init();
    assert_eq!(m.step(0.0, 1e-3), OK, "{}", m.log.all());
    no_panic(&m);
}

// ---- serialized FMU states -------------------------------------------------------------------------

/// FNV-1a 64, the checksum of the serialized format (docs/fmi.md).
fn fnv1a(b: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &x in b {
        h ^= x as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Offset of the body in a serialized state (magic, version, GUID length, GUID, length, checksum).
fn body_at(b: &[u8]) -> usize {
    16 + u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize + 16
}

/// Recomputes length and checksum after the body was changed (a crafted, not a corrupted, state).
fn reseal(b: &mut [u8]) {
    let at = body_at(b);
    let len = (b.len() - at) as u64;
    let sum = fnv1a(&b[at..]);
    b[at - 16..at - 8].copy_from_slice(&len.to_le_bytes());
    b[at - 8..at].copy_from_slice(&sum.to_le_bytes());
}

fn stepped(model: &str) -> (Instance, Vec<u8>) {
    let i = initialized(model);
    for k in 0..3 {
        assert_eq!(i.step(k as f64 * 0.8e-3, 0.8e-3), OK, "{}", i.log.all());
    }
    let s = i.get_state();
    let b = i.serialize(s);
    assert_eq!(i.free_state(s), OK);
    (i, b)
}

#[test]
fn a_changed_byte_an_inserted_byte_or_trailing_bytes_are_refused_by_every_fmu() {
    for model in all() {
        let (i, b) = stepped(model);
        let at = body_at(&b);
        for pos in [at, at + 1, (at + b.len()) / 2, b.len() - 9, b.len() - 1] {
            let mut c = b.clone();
            c[pos] ^= 0x40;
            let (st, s) = i.deserialize(&c);
            assert!(s.is_null());
            assert_fails(&i, st, &["fmi2DeSerializeFMUstate", "checksum"]);
        }
        let mut c = b.clone();
        c.insert((at + b.len()) / 2, 0x11);
        let (st, _) = i.deserialize(&c);
        assert_fails(&i, st, &["fmi2DeSerializeFMUstate", "header says"]);
        let mut c = b.clone();
        c.extend_from_slice(&[0, 0, 0]);
        let (st, _) = i.deserialize(&c);
        assert_fails(&i, st, &["bytes appended"]);
        // The untouched bytes still restore.
        let (st, s) = i.deserialize(&b);
        assert_eq!(st, OK, "{}", i.log.all());
        assert_eq!(i.set_state(s), OK, "{}", i.log.all());
        no_panic(&i);
    }
}

/// Positions in the body where `x`'s 8 bytes occur.
fn occurrences(b: &[u8], x: f64) -> Vec<usize> {
    let pat = x.to_le_bytes();
    (body_at(b)..=b.len() - 8).filter(|&k| b[k..k + 8] == pat).collect()
}

/// Replaces the last occurrence of `from`'s bytes in the body by `to`'s; panics if absent.
fn replace_last(b: &mut [u8], from: f64, to: f64) {
    let k = *occurrences(b, from).last().expect("value in the state");
    b[k..k + 8].copy_from_slice(&to.to_le_bytes());
}

#[test]
fn a_restored_vmax_of_minus_15_or_nan_is_refused_before_it_reaches_clamp() {
    let models: Vec<&str> = std::iter::once("DCMotors").chain(controllers()).collect();
    for model in models {
        for bad in [-15.0, f64::NAN] {
            let (i, b) = stepped(model);
            // Vmax = 15 V is in the values, the initial values and the model snapshot's own
            // configuration; each copy changed alone must be refused. (A controller's saturated
            // output Va = 15 V is another 15.0: changing that output alone is a finite value
            // and may be accepted, it is recomputed at the next sample.)
            let mut refused = 0;
            for k in occurrences(&b, 15.0) {
                let mut c = b.clone();
                c[k..k + 8].copy_from_slice(&bad.to_le_bytes());
                reseal(&mut c);
                i.log.clear();
                let (st, s) = i.deserialize(&c);
                if st == OK {
                    assert!(bad.is_finite(), "{model}: NaN at byte {k} accepted");
                    assert_eq!(i.free_state(s), OK);
                } else if i.problems().contains("Vmax") {
                    refused += 1;
                }
            }
            assert_eq!(refused, 3, "{model}: Vmax = {bad}: {refused} copies refused");
            assert_eq!(i.step(3.0 * 0.8e-3, 0.8e-3), OK, "{model}: {}", i.log.all());
            no_panic(&i);
        }
    }
}

#[test]
fn a_restored_phase_step_complete_without_a_model_is_refused() {
    for model in all() {
        let i = Instance::new(model, "x");
        let s = i.get_state();
        let mut b = i.serialize(s);
        let at = body_at(&b);
        assert_eq!(b[at], 0, "the body starts with the phase (instantiated = 0)");
        b[at] = 2; // stepComplete
        reseal(&mut b);
        let (st, p) = i.deserialize(&b);
        assert!(p.is_null());
        assert_fails(&i, st, &["phase stepComplete", "no model"]);
        no_panic(&i);
    }
}

#[test]
fn a_plant_state_off_the_loop_closure_is_refused() {
    for formulation in [1, 2] {
        let i = Instance::new("ParallelRobot", "p");
        assert_eq!(i.set_integer("formulation", formulation), OK);
        i.init();
        assert_eq!(i.step(0.0, 1e-3), OK);
        let q3 = i.real("q3");
        let s = i.get_state();
        let mut b = i.serialize(s);
        replace_last(&mut b, q3, q3 + 0.1);
        reseal(&mut b);
        let (st, p) = i.deserialize(&b);
        assert!(p.is_null());
        assert_fails(&i, st, &["loop closure", "phi"]);
        no_panic(&i);
    }
}

/// Every single-byte change of a state, resealed so that only the content checks stand between it
/// and the model: refused, or accepted and then stepping without a panic and without a
/// non-finite value under fmi2OK.
#[test]
fn no_crafted_single_byte_state_reaches_a_panic_or_nan_under_ok() {
    for model in all() {
        let (i, b) = stepped(model);
        let at = body_at(&b);
        let n = n_reals(model);
        let vrs: Vec<u32> = (0..n as u32).collect();
        let (mut refused, mut accepted) = (0, 0);
        for pos in at..b.len() {
            for x in [0xffu8, 0x01] {
                let mut c = b.clone();
                c[pos] ^= x;
                reseal(&mut c);
                let (st, s) = i.deserialize(&c);
                if st != OK {
                    refused += 1;
                    continue;
                }
                accepted += 1;
                if i.set_state(s) == OK {
                    let st = i.step(time_now(&i), 0.8e-3);
                    let mut v = vec![0.0; n];
                    let g = unsafe { (i.api.get_real)(i.c, vrs.as_ptr(), n, v.as_mut_ptr()) };
                    if st == OK && g == OK {
                        assert!(v.iter().all(|x| x.is_finite()), "{model}: byte {pos} ^ {x:#x}: NaN under fmi2OK");
                    }
                }
                assert_eq!(i.free_state(s), OK);
                i.log.clear();
                assert_eq!(i.reset(), OK);
                i.init();
            }
        }
        eprintln!("{model}: {refused} crafted states refused, {accepted} accepted");
        assert!(refused > 0);
        no_panic(&i);
    }
}

// ---- the binary instantiates only its own model ---------------------------------------------------

#[test]
fn a_binary_loaded_as_a_model_refuses_the_guids_of_its_other_models() {
    let dir = std::env::temp_dir().join(format!("fivebar-guid-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (own, other) in [("ParallelRobot", "DCMotors"), ("DCMotors", "ParallelRobot"), ("PD", "AdaptivePD")] {
        let so = dir.join(format!("{own}.so"));
        std::fs::copy(lib_path(own), &so).unwrap();
        let api = Box::leak(Box::new(Api::load(&so)));
        let log = Box::<Log>::default();
        let cb = CallbackFunctions {
            logger: Some(recording_logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const Log as *mut c_void,
        };
        let name = CString::new("x").unwrap();
        let inst = |g: &str| {
            let g = CString::new(g).unwrap();
            unsafe { (api.instantiate)(name.as_ptr(), CO_SIMULATION, g.as_ptr(), ptr::null(), &cb, 0, 0) }
        };
        assert!(inst(guid(other)).is_null(), "{own}.so instantiated {other}");
        let msg = log.all();
        assert!(msg.contains(&format!("loaded as {own}")) && msg.contains(guid(own)), "{msg}");
        let c = inst(guid(own));
        assert!(!c.is_null(), "{}", log.all());
        unsafe { (api.free_instance)(c) };
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- huge counts and long steps -----------------------------------------------------------------------

#[test]
fn huge_counts_are_refused_before_anything_is_allocated() {
    const N: usize = 1 << 40;
    let i = initialized("ParallelRobot");
    let cat = CString::new("logAll").unwrap();
    let cats = [cat.as_ptr()];
    let st = unsafe { (i.api.set_debug_logging)(i.c, 1, N, cats.as_ptr()) };
    assert_fails(&i, st, &["nCategories = 1099511627776"]);
    let vr = [0u32];
    let s = [cat.as_ptr()];
    let st = unsafe { (i.api.set_string)(i.c, vr.as_ptr(), N, s.as_ptr()) };
    assert_fails(&i, st, &["fmi2SetString", "nvr = 1099511627776"]);
    let mut v = [0.0];
    let st = unsafe { (i.api.get_real)(i.c, vr.as_ptr(), N, v.as_mut_ptr()) };
    assert_fails(&i, st, &["fmi2GetReal", "nvr = 1099511627776", "Real variables of ParallelRobot (76)"]);
    let st = unsafe { (i.api.set_real)(i.c, vr.as_ptr(), N, v.as_ptr()) };
    assert_fails(&i, st, &["fmi2SetReal", "nvr"]);
    // Refused calls change nothing.
    assert_eq!(i.step(0.0, 1e-3), OK, "{}", i.log.all());
}

#[test]
fn a_controller_step_of_more_than_1e5_samples_warns() {
    let c = initialized("PD");
    // 100 s of Ts = 0.8 ms: 125 000 samples.
    let st = c.step(0.0, 100.0);
    assert_eq!(st, WARNING, "{}", c.log.all());
    let p = c.problems();
    assert!(p.contains("1.25e5 samples") && p.contains("unit mistake"), "{p}");
    assert!(c.real("Va1").is_finite());
    // One sample per step: no warning.
    c.log.clear();
    assert_eq!(c.step(100.0, 0.8e-3), OK);
    assert!(c.problems().is_empty(), "{}", c.problems());
}

// ---- the FMI 2.0 state table in every state, for all six FMUs ----------------------------------------

/// States the test drives an instance into.
#[derive(Clone, Copy, Debug, PartialEq)]
enum S {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

impl S {
    fn name(self) -> &'static str {
        match self {
            S::Instantiated => "instantiated",
            S::InitializationMode => "initializationMode",
            S::StepComplete => "stepComplete",
            S::StepFailed => "stepFailed",
            S::Terminated => "terminated",
            S::Error => "error",
        }
    }
}

/// Parameter values within their ranges that make initialization fail (the way into the error state).
fn failing_init(model: &str) -> (&'static str, f64) {
    match model {
        "ParallelRobot" => ("c", 2.0),
        "DCMotors" => ("v_minus1", 1.0),
        _ => ("circle_r", 0.6),
    }
}

/// A plant in stepFailed: the reduced ODE with its singularity threshold just below the starting
/// measure, pushed by a torque until a step is discarded.
fn plant_step_failed() -> Instance {
    for tau in [5.0, -5.0] {
        let p = Instance::new("ParallelRobot", "sf");
        assert_eq!(p.set_integer("formulation", 3), OK);
        p.setup(0.0);
        p.enter_init();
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

fn in_state(model: &str, s: S) -> Option<Instance> {
    let i = Instance::new(model, "table");
    match s {
        S::Instantiated => {}
        S::InitializationMode => {
            i.setup(0.0);
            i.enter_init();
        }
        S::StepComplete => i.init(),
        S::Terminated => {
            i.init();
            assert_eq!(i.terminate(), OK);
        }
        S::Error => {
            let (name, x) = failing_init(model);
            assert_eq!(i.set_real(name, x), OK);
            i.setup(0.0);
            i.enter_init();
            assert!(i.exit_init() >= ERROR);
        }
        S::StepFailed => return (model == "ParallelRobot").then(plant_step_failed),
    }
    i.log.clear();
    Some(i)
}

/// The standard's table (FMI 2.0, section 4.2.4) for the states above: the functions allowed in `s`.
fn allowed(call: &str, s: S) -> bool {
    use S::*;
    let get = !matches!(s, Instantiated);
    match call {
        "fmi2SetDebugLogging"
        | "fmi2Reset"
        | "fmi2GetFMUstate"
        | "fmi2SetFMUstate"
        | "fmi2FreeFMUstate"
        | "fmi2SerializedFMUstateSize"
        | "fmi2SerializeFMUstate"
        | "fmi2DeSerializeFMUstate" => true,
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => s == Instantiated,
        "fmi2ExitInitializationMode" => s == InitializationMode,
        "fmi2Terminate" => matches!(s, StepComplete | StepFailed),
        "fmi2GetReal" | "fmi2GetInteger" | "fmi2GetBoolean" | "fmi2GetString" | "fmi2GetDirectionalDerivative" => get,
        "fmi2SetReal" | "fmi2SetInteger" | "fmi2SetBoolean" | "fmi2SetString" | "fmi2SetRealInputDerivatives" => {
            matches!(s, Instantiated | InitializationMode | StepComplete)
        }
        "fmi2GetRealOutputDerivatives" => matches!(s, StepComplete | StepFailed | Terminated | Error),
        "fmi2DoStep" => s == StepComplete,
        "fmi2CancelStep" => false,
        "fmi2GetStatus"
        | "fmi2GetRealStatus"
        | "fmi2GetIntegerStatus"
        | "fmi2GetBooleanStatus"
        | "fmi2GetStringStatus" => matches!(s, StepComplete | StepFailed | Terminated),
        _ => panic!("unknown call {call}"),
    }
}

/// Calls `call` on `i` with well-formed arguments; returns the status.
fn call(i: &Instance, call: &str) -> c_int {
    let a = i.api;
    let c = i.c;
    // A variable every state-independent rule allows to set: the first input (vr 0 of every FMU).
    let vr = [0u32];
    let mut r = [0.0f64];
    let mut n = [0 as c_int];
    let mut s: *const c_char = ptr::null();
    let mut k = 0 as c_int;
    unsafe {
        match call {
            "fmi2SetDebugLogging" => (a.set_debug_logging)(c, 0, 0, ptr::null()),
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
                // A state of this instance taken in the same state.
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
            "fmi2GetString" => (a.get_string)(c, vr.as_ptr(), 0, &mut s),
            "fmi2SetReal" => (a.set_real)(c, vr.as_ptr(), 1, &0.0),
            "fmi2SetInteger" => (a.set_integer)(c, vr.as_ptr(), 0, n.as_ptr()),
            "fmi2SetBoolean" => (a.set_boolean)(c, vr.as_ptr(), 0, n.as_ptr()),
            "fmi2SetString" => (a.set_string)(c, vr.as_ptr(), 0, &s),
            "fmi2GetDirectionalDerivative" => {
                (a.get_directional_derivative)(c, vr.as_ptr(), 1, vr.as_ptr(), 1, r.as_ptr(), r.as_mut_ptr())
            }
            "fmi2SetRealInputDerivatives" => (a.set_real_input_derivatives)(c, vr.as_ptr(), 1, n.as_ptr(), r.as_ptr()),
            "fmi2GetRealOutputDerivatives" => {
                (a.get_real_output_derivatives)(c, vr.as_ptr(), 1, n.as_ptr(), r.as_mut_ptr())
            }
            "fmi2DoStep" => (a.do_step)(c, time_now(i), 1e-3, 1),
            "fmi2CancelStep" => (a.cancel_step)(c),
            "fmi2GetStatus" => (a.get_status)(c, 0, &mut k),
            "fmi2GetRealStatus" => (a.get_real_status)(c, 2, r.as_mut_ptr()),
            "fmi2GetIntegerStatus" => (a.get_integer_status)(c, 0, n.as_mut_ptr()),
            "fmi2GetBooleanStatus" => (a.get_boolean_status)(c, 3, n.as_mut_ptr()),
            "fmi2GetStringStatus" => (a.get_string_status)(c, 1, &mut s),
            _ => panic!("unknown call {call}"),
        }
    }
}

const CALLS: [&str; 30] = [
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

#[test]
fn every_call_in_every_state_follows_the_fmi2_table_for_all_six_fmus() {
    let states = [S::Instantiated, S::InitializationMode, S::StepComplete, S::StepFailed, S::Terminated, S::Error];
    let mut checked = 0;
    for model in all() {
        for s in states {
            for name in CALLS {
                let Some(i) = in_state(model, s) else { continue };
                let st = call(&i, name);
                let refusal = format!("{name}: not allowed in state {}", s.name());
                let log = i.log.all();
                if allowed(name, s) {
                    assert!(!log.contains("not allowed in state"), "{model} {name} in {}: refused\n{log}", s.name());
                } else {
                    assert_eq!(st, ERROR, "{model} {name} in {}: status {st}\n{log}", s.name());
                    let named = log.contains(&refusal)
                        || (name.starts_with("fmi2Set") && log.contains(&format!("in state {}", s.name())));
                    assert!(named, "{model} {name} in {}: no refusal naming the state\n{log}", s.name());
                }
                no_panic(&i);
                checked += 1;
            }
        }
    }
    // 6 FMUs x 5 states x 30 calls, plus stepFailed for the plant.
    assert_eq!(checked, 6 * 5 * 30 + 30);
}

// ---- the same classes through FMI 3.0 ---------------------------------------------------------------
//
// One counterpart per class above, on the FMI 3.0 interface of the same libraries (the FMI 3.0
// state table in every state is tests/fmu3_state_table.rs). Every refusal is fmi3Error (or
// fmi3Discard) with a logged reason that names FMI 3.0 functions only (`assert_fails3`).

fn no_panic3(i: &Instance3) {
    let all = i.log.all();
    assert!(!all.contains("panic"), "[{}] a panic was caught:\n{all}", i.model);
}

/// The FMU's communication time: the independent variable `time` (value reference 40000).
fn time_now3(i: &Instance3) -> f64 {
    let (st, t) = i.get_vrs(&[40_000]);
    assert_eq!(st, OK, "{}", i.log.all());
    t[0]
}

fn initialized3(model: &str) -> Instance3 {
    let i = Instance3::new(model, "inst");
    i.init();
    i
}

/// An instance stepped three times and the serialized bytes of its state.
fn stepped3(model: &str) -> (Instance3, Vec<u8>) {
    let i = initialized3(model);
    for k in 0..3 {
        assert_eq!(i.step(k as f64 * 0.8e-3, 0.8e-3), OK, "{}", i.log.all());
    }
    let (st, mut s) = i.get_state();
    assert_eq!(st, OK, "{}", i.log.all());
    let b = i.serialize(s);
    assert_eq!(i.free_state(&mut s), OK);
    (i, b)
}

#[test]
fn fmi3_extreme_parameters_that_gave_nan_outputs_are_refused_with_their_range() {
    let mut cases: Vec<(&str, &str, f64)> = vec![
        ("ParallelRobot", "m1", 1e308),
        ("ParallelRobot", "l1", 1e300),
        ("ParallelRobot", "g", 1e308),
        ("ParallelRobot", "load_mass", 1e308),
        ("DCMotors", "G", 1e308),
    ];
    for model in controllers() {
        cases.push((model, "theta_lyapunov_1", 1e308));
        cases.push((model, "theta_lyapunov_1", -1e308));
        for gain in ["c1", "kp1", "gamma_1"] {
            if texts3_of(model).xml.contains(&format!("name=\"{gain}\"")) {
                cases.push((model, gain, 1e308));
            }
        }
    }
    for (model, name, x) in cases {
        let i = Instance3::new(model, "x");
        let shown = format!("{x:e}");
        assert_fails3(&i, i.set_real(name, x), &["fmi3SetFloat64", name, &shown, "allowed range ["]);
        no_panic3(&i);
    }
}

#[test]
fn fmi3_extreme_input_in_initialization_mode_is_refused() {
    for model in ["AdaptiveBackstepping", "PD", "ParallelRobot"] {
        let i = Instance3::new(model, "x");
        assert_eq!(i.enter_init(0.0), OK);
        assert_fails3(&i, i.set_real("q1", 1e308), &["q1", "1e308", "max = 1000 rad"]);
        assert_eq!(i.exit_init(), OK, "{}", i.log.all());
    }
}

#[test]
fn fmi3_in_range_values_whose_result_overflows_give_error_not_ok_with_inf() {
    let m = Instance3::new("DCMotors", "m");
    assert_eq!(m.set_reals(&["R", "Ke", "G"], &[f64::MIN_POSITIVE, 10.0, 1e4]), OK, "{}", m.log.all());
    m.init();
    assert_eq!(m.set_real("w1", 1e3), OK);
    let (st, v) = m.get_vrs(&[m.vr("tau1")]);
    assert_fails3(&m, st, &["non-finite", "tau1"]);
    assert!(!v[0].is_finite());
    assert_fails3(&m, m.step(0.0, 1e-3), &["fmi3DoStep", "not allowed in state error"]);
    assert_eq!(m.reset(), OK);
    m.init();
    assert_eq!(m.step(0.0, 1e-3), OK, "{}", m.log.all());
    no_panic3(&m);
}

#[test]
fn fmi3_a_changed_byte_an_inserted_byte_or_trailing_bytes_are_refused_by_every_fmu() {
    for model in all3() {
        let (i, b) = stepped3(model);
        let at = body_at(&b);
        for pos in [at, at + 1, (at + b.len()) / 2, b.len() - 9, b.len() - 1] {
            let mut c = b.clone();
            c[pos] ^= 0x40;
            i.log.clear();
            let (st, s) = i.deserialize(&c);
            assert!(s.is_null());
            assert_fails3(&i, st, &["fmi3DeserializeFMUState", "checksum"]);
        }
        let mut c = b.clone();
        c.insert((at + b.len()) / 2, 0x11);
        i.log.clear();
        let (st, _) = i.deserialize(&c);
        assert_fails3(&i, st, &["fmi3DeserializeFMUState", "header says"]);
        let mut c = b.clone();
        c.extend_from_slice(&[0, 0, 0]);
        i.log.clear();
        let (st, _) = i.deserialize(&c);
        assert_fails3(&i, st, &["bytes appended"]);
        // Truncated anywhere, down to nothing: refused, nothing read beyond the given size.
        for len in [0, 1, 8, at - 1, at, b.len() - 1] {
            i.log.clear();
            let (st, s) = i.deserialize(&b[..len]);
            assert!(s.is_null());
            assert_fails3(&i, st, &["fmi3DeserializeFMUState"]);
        }
        let (st, mut s) = i.deserialize(&b);
        assert_eq!(st, OK, "{}", i.log.all());
        assert_eq!(i.set_state(s), OK, "{}", i.log.all());
        assert_eq!(i.free_state(&mut s), OK);
        no_panic3(&i);
    }
}

#[test]
fn fmi3_a_restored_vmax_of_minus_15_or_nan_is_refused_before_it_reaches_clamp() {
    let models: Vec<&str> = std::iter::once("DCMotors").chain(controllers()).collect();
    for model in models {
        for bad in [-15.0, f64::NAN] {
            let (i, b) = stepped3(model);
            let mut refused = 0;
            for k in occurrences(&b, 15.0) {
                let mut c = b.clone();
                c[k..k + 8].copy_from_slice(&bad.to_le_bytes());
                reseal(&mut c);
                i.log.clear();
                let (st, mut s) = i.deserialize(&c);
                if st == OK {
                    assert!(bad.is_finite(), "{model}: NaN at byte {k} accepted");
                    assert_eq!(i.free_state(&mut s), OK);
                } else if i.problems().contains("Vmax") {
                    assert!(!i.problems().contains("fmi2"), "{}", i.problems());
                    refused += 1;
                }
            }
            assert_eq!(refused, 3, "{model}: Vmax = {bad}: {refused} copies refused");
            assert_eq!(i.step(3.0 * 0.8e-3, 0.8e-3), OK, "{model}: {}", i.log.all());
            no_panic3(&i);
        }
    }
}

#[test]
fn fmi3_a_restored_phase_step_mode_without_a_model_is_refused() {
    for model in all3() {
        let i = Instance3::new(model, "x");
        let (st, mut s) = i.get_state();
        assert_eq!(st, OK, "{}", i.log.all());
        let mut b = i.serialize(s);
        assert_eq!(i.free_state(&mut s), OK);
        let at = body_at(&b);
        assert_eq!(b[at], 0, "the body starts with the phase (instantiated = 0)");
        b[at] = 2; // stepMode (FMI 2.0's stepComplete)
        reseal(&mut b);
        let (st, p) = i.deserialize(&b);
        assert!(p.is_null());
        assert_fails3(&i, st, &["fmi3DeserializeFMUState", "no model"]);
        no_panic3(&i);
    }
}

#[test]
fn fmi3_a_plant_state_off_the_loop_closure_is_refused() {
    for formulation in [1, 2] {
        let i = Instance3::new("ParallelRobot", "p");
        assert_eq!(i.set_enum("formulation", formulation), OK);
        i.init();
        assert_eq!(i.step(0.0, 1e-3), OK);
        let q3 = i.real("q3");
        let (_, mut s) = i.get_state();
        let mut b = i.serialize(s);
        assert_eq!(i.free_state(&mut s), OK);
        replace_last(&mut b, q3, q3 + 0.1);
        reseal(&mut b);
        let (st, p) = i.deserialize(&b);
        assert!(p.is_null());
        assert_fails3(&i, st, &["fmi3DeserializeFMUState", "loop closure", "phi"]);
        no_panic3(&i);
    }
}

#[test]
fn fmi3_no_crafted_single_byte_state_reaches_a_panic_or_nan_under_ok() {
    for model in all3() {
        let (i, b) = stepped3(model);
        let at = body_at(&b);
        let vrs = float64_vrs(model);
        let (mut refused, mut accepted) = (0, 0);
        for pos in at..b.len() {
            for x in [0xffu8, 0x01] {
                let mut c = b.clone();
                c[pos] ^= x;
                reseal(&mut c);
                let (st, mut s) = i.deserialize(&c);
                if st != OK {
                    refused += 1;
                    continue;
                }
                accepted += 1;
                if i.set_state(s) == OK {
                    let st = i.step(time_now3(&i), 0.8e-3);
                    let (g, v) = i.get_vrs(&vrs);
                    if st == OK && g == OK {
                        assert!(v.iter().all(|x| x.is_finite()), "{model}: byte {pos} ^ {x:#x}: NaN under fmi3OK");
                    }
                }
                assert_eq!(i.free_state(&mut s), OK);
                i.log.clear();
                assert_eq!(i.reset(), OK);
                i.init();
            }
        }
        eprintln!("{model}: {refused} crafted states refused, {accepted} accepted");
        assert!(refused > 0);
        no_panic3(&i);
    }
}

#[test]
fn fmi3_a_binary_loaded_as_a_model_refuses_the_tokens_of_its_other_models() {
    let dir = std::env::temp_dir().join(format!("fivebar-token-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (own, other) in [("ParallelRobot", "DCMotors"), ("DCMotors", "ParallelRobot"), ("PD", "AdaptivePD")] {
        let so = dir.join(format!("{own}.so"));
        std::fs::copy(lib_path(own), &so).unwrap();
        let api = Box::leak(Box::new(Api3::load(&so)));
        let log = Box::<Log>::default();
        let name = CString::new("x").unwrap();
        let env = &*log as *const Log as *mut c_void;
        let inst = |t: &str| {
            let t = CString::new(t).unwrap();
            unsafe {
                (api.instantiate_cs)(
                    name.as_ptr(),
                    t.as_ptr(),
                    ptr::null(),
                    false,
                    false,
                    false,
                    false,
                    ptr::null(),
                    0,
                    env,
                    Some(record3),
                    ptr::null(),
                )
            }
        };
        assert!(inst(token(other)).is_null(), "{own}.so instantiated {other}");
        let msg = log.all();
        assert!(msg.contains("fmi3InstantiateCoSimulation"), "{msg}");
        assert!(msg.contains(&format!("loaded as {own}")) && msg.contains(token(own)), "{msg}");
        let c = inst(token(own));
        assert!(!c.is_null(), "{}", log.all());
        unsafe { (api.free_instance)(c) };
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fmi3_huge_counts_are_refused_before_anything_is_read() {
    const N: usize = 1 << 40;
    let i = initialized3("ParallelRobot");
    let cat = CString::new("logAll").unwrap();
    let cats = [cat.as_ptr()];
    let st = unsafe { (i.api.set_debug_logging)(i.c, true, N, cats.as_ptr()) };
    assert_fails3(&i, st, &["fmi3SetDebugLogging", "nCategories = 1099511627776"]);
    let vr = [0u32];
    i.log.clear();
    let st = unsafe { (i.api.set_string)(i.c, vr.as_ptr(), N, cats.as_ptr(), N) };
    assert_fails3(&i, st, &["fmi3SetString", "nValueReferences = 1099511627776", "exceeds the number of variables"]);
    let mut v = [0.0];
    i.log.clear();
    let st = unsafe { (i.api.get_float64)(i.c, vr.as_ptr(), N, v.as_mut_ptr(), N) };
    assert_fails3(&i, st, &["fmi3GetFloat64", "nValueReferences = 1099511627776"]);
    i.log.clear();
    let st = unsafe { (i.api.set_float64)(i.c, vr.as_ptr(), N, v.as_ptr(), N) };
    assert_fails3(&i, st, &["fmi3SetFloat64", "nValueReferences = 1099511627776"]);
    // The functions of the types no variable has: the count is refused before the array is
    // taken as a slice (usize::MAX elements would not even fit the address space).
    for n in [N, usize::MAX] {
        let mut u = 0u16;
        i.log.clear();
        let st = unsafe { (i.api.get_uint16)(i.c, vr.as_ptr(), n, &mut u, 1) };
        assert_fails3(&i, st, &["fmi3GetUInt16", &format!("nValueReferences = {n} exceeds")]);
        let mut b = false;
        i.log.clear();
        let st = unsafe { (i.api.get_clock)(i.c, vr.as_ptr(), n, &mut b) };
        assert_fails3(&i, st, &["fmi3GetClock", &format!("nValueReferences = {n} exceeds")]);
        let (mut size, mut p) = (0usize, ptr::null::<u8>());
        i.log.clear();
        let st = unsafe { (i.api.get_binary)(i.c, vr.as_ptr(), n, &mut size, &mut p, 1) };
        assert_fails3(&i, st, &["fmi3GetBinary", &format!("nValueReferences = {n} exceeds")]);
    }
    // Refused calls change nothing.
    assert_eq!(i.step(0.0, 1e-3), OK, "{}", i.log.all());
    no_panic3(&i);
}

#[test]
fn fmi3_a_controller_step_of_more_than_1e5_samples_warns() {
    let c = initialized3("PD");
    let st = c.step(0.0, 100.0);
    assert_eq!(st, WARNING, "{}", c.log.all());
    let p = c.problems();
    assert!(p.contains("1.25e5 samples") && p.contains("unit mistake") && !p.contains("fmi2"), "{p}");
    assert!(c.real("Va1").is_finite());
    c.log.clear();
    assert_eq!(c.step(100.0, 0.8e-3), OK);
    assert!(c.problems().is_empty(), "{}", c.problems());
}

/// A Model Exchange instance (through the FMI 3.0 binding of the co-simulation tests) with the
/// parameters that give the model continuous states: the reduced ODE for the plant, L > 0 for
/// the motors.
fn model_exchange3(model: &str) -> Instance3 {
    let (c, log) = Instance3::try_model_exchange(model);
    assert!(!c.is_null(), "{model}: {}", log.all());
    let i = Instance3 { model: model.to_string(), api: api3(model), c, log };
    let st = match model {
        "ParallelRobot" => i.set_enum("formulation", 3),
        _ => i.set_real("L", 2e-3),
    };
    assert_eq!(st, OK, "{}", i.log.all());
    i
}

#[test]
fn fmi3_directional_derivatives_that_overflow_are_errors_not_ok_with_inf() {
    for (model, unknown, known) in [("ParallelRobot", "der(dq1)", "q1"), ("DCMotors", "der(i1)", "i1")] {
        let i = model_exchange3(model);
        assert_eq!(i.enter_init(0.0), OK, "{}", i.log.all());
        let (u, k) = ([i.vr(unknown)], [i.vr(known)]);
        let derivative = |seed: f64| {
            let mut out = [0.0];
            let st = unsafe {
                (i.api.get_directional_derivative)(i.c, u.as_ptr(), 1, k.as_ptr(), 1, &seed, 1, out.as_mut_ptr(), 1)
            };
            (st, out[0])
        };
        // A finite seed: a finite, nonzero sensitivity (∂der(dq1)/∂q1: the gravity stiffness of
        // the reduced ODE at Configuration 1; ∂der(i1)/∂i1 = -R/L).
        let (st, d) = derivative(1.0);
        assert_eq!(st, OK, "{model}: {}", i.log.all());
        assert!(d.is_finite() && d != 0.0, "{model}: {d}");
        if model == "DCMotors" {
            assert_eq!(d, -0.64 / 2e-3);
        }
        // 1e308 times that overflows: refused with the reason, not fmi3OK with inf.
        i.log.clear();
        let (st, _) = derivative(1e308);
        assert_fails3(&i, st, &["fmi3GetDirectionalDerivative", "sensitivity[0]", "is not finite", "scale the seed"]);
        // The instance is still usable.
        assert_eq!(derivative(1.0).0, OK, "{model}: {}", i.log.all());
        no_panic3(&i);
    }
}

/// The same through fmi2GetDirectionalDerivative of an fmi2ModelExchange instance (the check is
/// in the layer both versions share).
#[test]
fn fmi2_directional_derivatives_that_overflow_are_errors_not_ok_with_inf() {
    for (model, unknown, known) in [("ParallelRobot", "der(dq1)", "q1"), ("DCMotors", "der(i1)", "i1")] {
        let i = Instance::try_new(model, "me", guid(model), MODEL_EXCHANGE, false)
            .unwrap_or_else(|(log, _)| panic!("{model}: {}", log.all()));
        let st = match model {
            "ParallelRobot" => i.set_integer("formulation", 3),
            _ => i.set_real("L", 2e-3),
        };
        assert_eq!(st, OK, "{}", i.log.all());
        assert_eq!(i.setup(0.0), OK);
        assert_eq!(i.enter_init(), OK, "{}", i.log.all());
        let (u, k) = ([i.vr(unknown)], [i.vr(known)]);
        let derivative = |seed: f64| {
            let mut out = [0.0];
            let st = unsafe {
                (i.api.get_directional_derivative)(i.c, u.as_ptr(), 1, k.as_ptr(), 1, &seed, out.as_mut_ptr())
            };
            (st, out[0])
        };
        let (st, d) = derivative(1.0);
        assert_eq!(st, OK, "{model}: {}", i.log.all());
        assert!(d.is_finite() && d != 0.0, "{model}: {d}");
        i.log.clear();
        let (st, _) = derivative(1e308);
        assert_fails(&i, st, &["fmi2GetDirectionalDerivative", "sensitivity[0]", "is not finite", "scale the seed"]);
        assert_eq!(derivative(1.0).0, OK, "{model}: {}", i.log.all());
        no_panic(&i);
    }
}

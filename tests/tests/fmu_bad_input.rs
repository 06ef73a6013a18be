//! Bad input never crashes an FMU: each case returns fmi2Error/fmi2Discard (or NULL from
//! fmi2Instantiate) and logs, through the importer's logger, a reason naming the variable or value.
//! An fmi2Error ends the instance: `assert_fails` checks that it is then in the error state (FMI
//! 2.0 section 2.1.3), from which fmi2Reset starts again.

use std::ffi::{c_char, CString};
use std::ptr;

use integration_tests::fmu::*;

fn plant() -> Instance {
    Instance::new("ParallelRobot", "plant")
}

fn initialized(model: &str) -> Instance {
    let i = Instance::new(model, "inst");
    i.init();
    i
}

// ---- non-finite values -----------------------------------------------------------------------

#[test]
fn nan_torque_input_is_rejected_naming_the_variable() {
    let p = initialized("ParallelRobot");
    assert_fails(&p, p.set_real("tau1", f64::NAN), &["tau1", "NaN", "not a finite number"]);
    // The rejected value was not stored (the error state reads values for diagnosis), and
    // fmi2Reset starts a new run.
    assert_eq!(p.real("tau1"), 0.0);
    assert_eq!(p.reset(), OK);
    p.init();
    assert_eq!(p.step(0.0, 1e-3), OK, "{}", p.log.all());
}

#[test]
fn infinite_inputs_are_rejected_by_every_fmu() {
    for (model, input) in [
        ("ParallelRobot", "tau2"),
        ("DCMotors", "Va1"),
        ("DCMotors", "w2"),
        ("AdaptiveBackstepping", "q1"),
        ("PD", "q2"),
    ] {
        for x in [f64::INFINITY, f64::NEG_INFINITY] {
            let i = initialized(model);
            assert_fails(&i, i.set_real(input, x), &[input, &format!("value {x} ")]);
        }
    }
}

#[test]
fn nan_parameter_is_rejected_before_initialization() {
    let p = plant();
    assert_fails(&p, p.set_real("m1", f64::NAN), &["m1", "NaN"]);
    let c = Instance::new("AdaptivePD", "c");
    assert_fails(&c, c.set_real("kp1", f64::NAN), &["kp1", "NaN"]);
}

// ---- physically meaningless parameters ---------------------------------------------------------

#[test]
fn negative_mass_is_rejected_naming_it() {
    let p = plant();
    assert_fails(&p, p.set_real("m2", -0.195), &["m2", "-0.195", "min"]);
}

#[test]
fn zero_mass_is_rejected_at_initialization() {
    let p = plant();
    assert_eq!(p.set_real("m3", 0.0), OK, "{}", p.log.all());
    assert_eq!(p.setup(0.0), OK);
    assert_eq!(p.enter_init(), OK);
    assert_fails(&p, p.exit_init(), &["m3", "must be > 0"]);
}

#[test]
fn negative_and_zero_lengths_are_rejected() {
    let p = plant();
    assert_fails(&p, p.set_real("a4", -0.46), &["a4", "-0.46"]);
    let p = plant();
    assert_eq!(p.set_real("a1", 0.0), OK);
    p.setup(0.0);
    p.enter_init();
    assert_fails(&p, p.exit_init(), &["a1", "must be > 0"]);
}

#[test]
fn unassemblable_geometry_is_rejected() {
    let p = plant();
    assert_eq!(p.set_real("c", 2.0), OK);
    p.setup(0.0);
    p.enter_init();
    assert_fails(&p, p.exit_init(), &["c = 2", "cannot be assembled"]);
}

#[test]
fn negative_motor_resistance_and_zero_gear_ratio_are_rejected() {
    let m = Instance::new("DCMotors", "m");
    assert_fails(&m, m.set_real("R", -0.64), &["R", "-0.64"]);
    let m = Instance::new("DCMotors", "m");
    assert_eq!(m.set_real("G", 0.0), OK);
    m.setup(0.0);
    m.enter_init();
    assert_fails(&m, m.exit_init(), &["G = 0", "must be > 0"]);
}

#[test]
fn controller_rejects_bad_task_and_a_circle_outside_the_workspace() {
    let c = Instance::new("AdaptiveBackstepping", "c");
    let st = c.set_integer("task", 9);
    assert_fails(&c, st, &["task", "9", "max"]);
    let c = Instance::new("AdaptiveBackstepping", "c");
    assert_eq!(c.set_real("circle_r", 0.6), OK);
    c.setup(0.0);
    c.enter_init();
    assert_fails(&c, c.exit_init(), &["AdaptiveBackstepping"]);
    let p = c.problems();
    assert!(p.contains("workspace") || p.contains("unreachable") || p.contains("singular"), "{p}");
}

#[test]
fn controller_rejects_zero_sampling_period() {
    let c = Instance::new("PD", "c");
    assert_eq!(c.set_real("Ts", 0.0), OK);
    c.setup(0.0);
    c.enter_init();
    assert_fails(&c, c.exit_init(), &["ts = 0", "must be > 0"]);
}

#[test]
fn unknown_formulation_is_rejected() {
    let p = plant();
    let vr = [p.vr("formulation")];
    let v = 7;
    let st = unsafe { (p.api.set_integer)(p.c, vr.as_ptr(), 1, &v) };
    assert_fails(&p, st, &["formulation", "7", "max = 3"]);
}

// ---- impossible start states ---------------------------------------------------------------------

#[test]
fn start_at_an_unreachable_configuration_is_rejected() {
    // Links 1 and 2 pointing outwards: the elbows are 1.344 m apart, more than a3 + a4 = 0.92 m.
    let p = plant();
    assert_eq!(p.set_reals(&["q1", "q2"], &[std::f64::consts::PI, 0.0]), OK);
    p.setup(0.0);
    p.enter_init();
    assert_fails(&p, p.exit_init(), &["cannot initialize at q1 = 3.14159", "q2 = 0"]);
}

/// q1 with the two passive links stretched along one line (elbows a3 + a4 apart) in the
/// mirror-symmetric configuration q2 = pi - q1: the elbows are c - 2 a cos q1 apart, so
/// cos q1 = (c - (a3 + a4)) / (2 a) (Table 2-1: a = 0.46 m, c = 0.424 m).
fn singular_q1() -> f64 {
    let (a, a34, c) = (0.46f64, 0.92f64, 0.424f64);
    ((c - a34) / (2.0 * a)).acos()
}

#[test]
fn start_at_a_singular_configuration_is_rejected_by_the_reduced_ode() {
    let q1 = singular_q1();
    let q2 = std::f64::consts::PI - q1;
    let p = plant();
    assert_eq!(p.set_integer("formulation", 3), OK);
    // Slightly inside the assemblable set, |sin(q1+q3-q2-q4)| far below the 1e-2 threshold.
    assert_eq!(p.set_reals(&["q1", "q2"], &[q1 - 1e-7, q2 + 1e-7]), OK);
    p.setup(0.0);
    p.enter_init();
    let st = p.exit_init();
    assert_fails(&p, st, &["cannot initialize at q1"]);
    let msg = p.problems();
    assert!(msg.contains("singular") || msg.contains("cannot close"), "{msg}");
}

#[test]
fn start_at_a_singular_configuration_is_rejected_by_the_dae_formulations() {
    // The DAE itself is regular on the singular set, but the initial passive rates rho * dq are
    // not defined there: the start is refused with a reason naming the measure.
    let q1 = singular_q1();
    for formulation in [1, 2] {
        let p = plant();
        assert_eq!(p.set_integer("formulation", formulation), OK);
        assert_eq!(p.set_reals(&["q1", "q2", "dq1", "dq2"], &[q1, std::f64::consts::PI - q1, 0.3, -0.3]), OK);
        p.setup(0.0);
        p.enter_init();
        let st = p.exit_init();
        assert_fails(&p, st, &["cannot initialize at q1", "singular", "singularity_threshold"]);
    }
}

// ---- instantiation -------------------------------------------------------------------------------

#[test]
fn wrong_guid_returns_null_and_names_the_expected_guid() {
    for model in ["ParallelRobot", "AdaptiveBackstepping"] {
        let r = Instance::try_new(model, "x", "{00000000-0000-0000-0000-000000000000}", CO_SIMULATION, false);
        let Err((log, ())) = r else { panic!("instantiated with a wrong GUID") };
        let all = log.all();
        assert!(all.contains("{00000000-0000-0000-0000-000000000000}"), "{all}");
        assert!(all.contains(guid(model)) && all.contains(model), "expected GUID of {model} not named: {all}");
    }
}

#[test]
fn model_exchange_is_refused() {
    // A controller is co-simulation only (the plant side's Model Exchange: tests/tests/fmu_me.rs).
    let Err((log, ())) = Instance::try_new("PD", "x", guid("PD"), MODEL_EXCHANGE, false) else {
        panic!("instantiated as model exchange")
    };
    assert!(log.all().contains("fmi2ModelExchange") && log.all().contains("fmi2CoSimulation"), "{}", log.all());
}

#[test]
fn null_callbacks_and_null_logger_return_null_without_crashing() {
    let api = api("ParallelRobot");
    let n = CString::new("x").unwrap();
    let g = CString::new(guid("ParallelRobot")).unwrap();
    let c = unsafe { (api.instantiate)(n.as_ptr(), CO_SIMULATION, g.as_ptr(), ptr::null(), ptr::null(), 0, 0) };
    assert!(c.is_null());
    let cb = CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: ptr::null_mut(),
    };
    let c = unsafe { (api.instantiate)(n.as_ptr(), CO_SIMULATION, g.as_ptr(), ptr::null(), &cb, 0, 0) };
    assert!(c.is_null());
    // NULL instance name and NULL GUID: logged.
    let log = Box::<Log>::default();
    let cb = CallbackFunctions {
        logger: Some(recording_logger()),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: &*log as *const Log as *mut _,
    };
    let c = unsafe { (api.instantiate)(ptr::null(), CO_SIMULATION, g.as_ptr(), ptr::null(), &cb, 0, 0) };
    assert!(c.is_null());
    assert!(log.all().contains("instanceName is NULL"), "{}", log.all());
    let c = unsafe { (api.instantiate)(n.as_ptr(), CO_SIMULATION, ptr::null(), ptr::null(), &cb, 0, 0) };
    assert!(c.is_null());
    assert!(log.all().contains("fmuGUID is NULL"), "{}", log.all());
}

#[test]
fn null_component_and_null_arrays_are_errors() {
    let api = api("DCMotors");
    unsafe {
        assert_eq!((api.do_step)(ptr::null_mut(), 0.0, 1e-3, 1), ERROR);
        assert_eq!((api.enter_initialization_mode)(ptr::null_mut()), ERROR);
        (api.free_instance)(ptr::null_mut());
    }
    let m = initialized("DCMotors");
    let st = unsafe { (api.get_real)(m.c, ptr::null(), 2, ptr::null_mut()) };
    assert_fails(&m, st, &["vr", "NULL"]);
}

// ---- calls out of order ----------------------------------------------------------------------------

#[test]
fn do_step_before_initialization_is_an_error() {
    let p = plant();
    assert_fails(&p, p.step(0.0, 1e-3), &["fmi2DoStep", "instantiated", "fmi2EnterInitializationMode"]);
    let p = plant();
    p.setup(0.0);
    p.enter_init();
    assert_fails(&p, p.step(0.0, 1e-3), &["fmi2DoStep", "initializationMode"]);
}

#[test]
fn set_after_terminate_is_an_error() {
    let p = initialized("ParallelRobot");
    assert_eq!(p.step(0.0, 1e-3), OK);
    assert_eq!(p.terminate(), OK);
    assert_fails(&p, p.set_real("tau1", 1.0), &["tau1", "terminated", "fmi2Reset"]);
    assert_fails(&p, p.step(1e-3, 1e-3), &["fmi2DoStep", "terminated"]);
    // Final values stay readable, and fmi2Reset allows a new run.
    assert!(p.real("q1").is_finite());
    assert_eq!(p.reset(), OK);
    p.init();
    assert_eq!(p.step(0.0, 1e-3), OK, "{}", p.log.all());
}

#[test]
fn other_calls_out_of_order_are_errors() {
    let m = || Instance::new("DCMotors", "m");
    let i = m();
    assert_fails(&i, i.exit_init(), &["fmi2ExitInitializationMode", "instantiated"]);
    let i = m();
    assert_fails(&i, i.terminate(), &["fmi2Terminate", "instantiated"]);
    let i = m();
    let (st, _) = i.get_reals(&["tau1"]);
    assert_fails(&i, st, &["fmi2GetReal", "instantiated"]);
    let i = initialized("DCMotors");
    assert_fails(&i, i.setup(0.0), &["fmi2SetupExperiment", "stepComplete"]);
    let i = initialized("DCMotors");
    assert_fails(&i, i.enter_init(), &["fmi2EnterInitializationMode", "stepComplete"]);
}

#[test]
fn fixed_parameter_after_initialization_is_an_error() {
    let p = initialized("ParallelRobot");
    assert_fails(&p, p.set_real("m1", 0.3), &["m1", "fixed", "stepComplete"]);
    let p = initialized("ParallelRobot");
    assert_fails(&p, p.set_real("q1", 1.0), &["q1", "output"]);
    let c = initialized("Backstepping");
    assert_fails(&c, c.set_real("c1", 5.0), &["c1", "fixed"]);
}

#[test]
fn unknown_value_reference_is_an_error() {
    let p = initialized("ParallelRobot");
    let vr = [9999u32];
    let mut v = [0.0];
    let st = unsafe { (p.api.get_real)(p.c, vr.as_ptr(), 1, v.as_mut_ptr()) };
    assert_fails(&p, st, &["valueReference 9999", "Real"]);
    let p = initialized("ParallelRobot");
    let st = unsafe { (p.api.set_real)(p.c, vr.as_ptr(), 1, v.as_ptr()) };
    assert_fails(&p, st, &["valueReference 9999"]);
}

// ---- step sizes and time ----------------------------------------------------------------------------

#[test]
fn zero_and_negative_step_sizes_are_errors() {
    for model in all() {
        for (h, words) in [
            (0.0, "communicationStepSize = 0"),
            (-1e-3, "communicationStepSize = -0.001"),
            (f64::NAN, "communicationStepSize = NaN"),
        ] {
            let i = initialized(model);
            assert_fails(&i, i.step(0.0, h), &[words]);
            // fmi2Reset starts again.
            assert_eq!(i.reset(), OK);
            i.init();
            assert_eq!(i.step(0.0, 0.8e-3), OK, "{model}: {}", i.log.all());
        }
    }
}

#[test]
fn huge_step_sizes_are_refused() {
    let p = initialized("ParallelRobot");
    let st = p.step(0.0, 1e10);
    assert_fails(&p, st, &["fmi2DoStep"]);
    for model in controllers() {
        let c = initialized(model);
        assert_fails(&c, c.step(0.0, 1e10), &["communicationStepSize = 10000000000", "samples"]);
    }
    // The motor model is exact for any step length, so a huge step is refused only beyond stopTime.
    let m = Instance::new("DCMotors", "m");
    unsafe { (m.api.setup_experiment)(m.c, 0, 0.0, 0.0, 1, 10.0) };
    m.enter_init();
    m.exit_init();
    assert_fails(&m, m.step(0.0, 1e10), &["stopTime = 10"]);
    // Restarted, the step to the stop time is taken.
    assert_eq!(m.reset(), OK);
    unsafe { (m.api.setup_experiment)(m.c, 0, 0.0, 0.0, 1, 10.0) };
    m.enter_init();
    m.exit_init();
    assert_eq!(m.step(0.0, 10.0), OK, "{}", m.log.all());
}

#[test]
fn skipping_or_repeating_time_is_an_error() {
    let m = initialized("DCMotors");
    assert_eq!(m.step(0.0, 1e-3), OK);
    // An FMU state to go back to.
    let s = m.get_state();
    assert_fails(
        &m,
        m.step(5.0, 1e-3),
        &["currentCommunicationPoint = 5", "does not continue from the FMU time 0.001"],
    );
    assert_eq!(m.set_state(s), OK, "{}", m.log.all());
    assert_fails(&m, m.step(0.0, 1e-3), &["currentCommunicationPoint = 0"]);
    // Restoring the state saved at t = 0.001 leaves the error state and continues from there.
    assert_eq!(m.set_state(s), OK, "{}", m.log.all());
    assert_eq!(m.step(1e-3, 1e-3), OK, "{}", m.log.all());
    assert_eq!(m.free_state(s), OK);
}

// ---- unsupported functions and FMU states ----------------------------------------------------------

#[test]
fn unsupported_functions_return_error_with_reason() {
    let vr = [0u32];
    let mut dz = [0.0];
    let p = initialized("ParallelRobot");
    let st = unsafe {
        (p.api.get_directional_derivative)(p.c, vr.as_ptr(), 1, vr.as_ptr(), 1, dz.as_ptr(), dz.as_mut_ptr())
    };
    assert_fails(&p, st, &["fmi2GetDirectionalDerivative", "not supported"]);
    let order = [1];
    let p = initialized("ParallelRobot");
    let st = unsafe { (p.api.set_real_input_derivatives)(p.c, vr.as_ptr(), 1, order.as_ptr(), dz.as_ptr()) };
    assert_fails(&p, st, &["fmi2SetRealInputDerivatives", "canInterpolateInputs"]);
    let p = initialized("ParallelRobot");
    let st = unsafe { (p.api.get_real_output_derivatives)(p.c, vr.as_ptr(), 1, order.as_ptr(), dz.as_mut_ptr()) };
    assert_fails(&p, st, &["fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder"]);
    let p = initialized("ParallelRobot");
    assert_fails(&p, unsafe { (p.api.cancel_step)(p.c) }, &["fmi2CancelStep"]);
    // A status the FMU cannot give: fmi2Discard, the instance stays in stepComplete.
    let p = initialized("ParallelRobot");
    let mut s: *const c_char = ptr::null();
    assert_fails(&p, unsafe { (p.api.get_string_status)(p.c, 1, &mut s) }, &["fmi2GetStringStatus"]);
    assert_eq!(p.step(0.0, 1e-3), OK, "{}", p.log.all());
}

#[test]
fn unknown_log_category_is_an_error() {
    let p = plant();
    let cat = CString::new("logNonsense").unwrap();
    let cats = [cat.as_ptr()];
    let st = unsafe { (p.api.set_debug_logging)(p.c, 1, 1, cats.as_ptr()) };
    assert_fails(&p, st, &["logNonsense", "logStatusError"]);
}

#[test]
fn corrupt_or_foreign_serialized_states_are_rejected() {
    let p = initialized("ParallelRobot");
    let (st, s) = p.deserialize(b"definitely not an FMU state");
    assert!(s.is_null());
    assert_fails(&p, st, &["fmi2DeSerializeFMUstate", "bad header"]);
    let m = initialized("DCMotors");
    let ms = m.get_state();
    let bytes = m.serialize(ms);
    let (st, s) = p.deserialize(&bytes);
    assert!(s.is_null());
    assert_fails(&p, st, &[guid("DCMotors"), guid("ParallelRobot")]);
    // Truncated state of the right model.
    let ps = p.get_state();
    let mut b = p.serialize(ps);
    b.truncate(b.len() / 2);
    let (st, _) = p.deserialize(&b);
    assert_fails(&p, st, &["fmi2DeSerializeFMUstate"]);
    // A state pointer of another instance is refused.
    assert_fails(&p, p.set_state(ms), &["fmi2SetFMUstate", "not created"]);
    assert_eq!(m.free_state(ms), OK);
    assert_eq!(p.free_state(ps), OK);
}

// ---- names, enumeration items, repeated references ------------------------------------------------------------------------

/// "this string must be non-empty (in other words, must have at least one character that is no
/// white space)" (FMI 2.0 section 2.1.5, fmi2Instantiate): "" and blanks are refused, for
/// co-simulation and Model Exchange.
#[test]
fn an_empty_or_blank_instance_name_is_refused() {
    for name in ["", " ", "\t \n"] {
        for (model, kind) in [("PD", CO_SIMULATION), ("ParallelRobot", CO_SIMULATION), ("DCMotors", MODEL_EXCHANGE)] {
            let Err((log, ())) = Instance::try_new(model, name, guid(model), kind, false) else {
                panic!("{model}: instance name {name:?} accepted")
            };
            assert!(log.all().contains("instanceName") && log.all().contains("white space"), "{}", log.all());
        }
    }
}

/// An enumeration's code must be one of its items: the controllers' `direction` has the items
/// 1 and -1 within min/max [-1, 1], so 0 passes the range and is refused as no item.
#[test]
fn an_enumeration_code_that_is_no_item_is_refused_when_it_is_set() {
    for model in controllers() {
        let c = Instance::new(model, "c");
        assert_fails(
            &c,
            c.set_integer("direction", 0),
            &["value 0 of variable direction is not an item", "1 = ", "-1 = "],
        );
        let c = Instance::new(model, "c");
        assert_eq!(c.set_integer("direction", -1), OK, "{}", c.log.all());
        c.init();
    }
}

/// Neither standard forbids repeated value references or log categories: a call with more of
/// them than the model has variables or categories is accepted (the reproducers: 1 000 000
/// references of PD's Reals, fmi2SetDebugLogging with the six categories each twice); the bound
/// is on the work of one call (2^24 elements), not on the number of variables.
#[test]
fn repeated_value_references_and_log_categories_are_accepted() {
    let c = initialized("PD");
    let n = 1_000_000;
    let reals = n_reals("PD");
    let vrs: Vec<u32> = (0..n).map(|k| (k % reals) as u32).collect();
    let mut v = vec![f64::NAN; n];
    assert_eq!(unsafe { (c.api.get_real)(c.c, vrs.as_ptr(), n, v.as_mut_ptr()) }, OK, "{}", c.log.all());
    let once = c.all_real_bits();
    assert!(v.iter().zip(&vrs).all(|(x, &r)| x.to_bits() == once[r as usize]));
    // The same input set twice in one call: the last value is taken.
    let q1 = c.vr("q1");
    assert_eq!(unsafe { (c.api.set_real)(c.c, [q1, q1].as_ptr(), 2, [1.0, 1.25].as_ptr()) }, OK, "{}", c.log.all());
    assert_eq!(c.real("q1"), 1.25);
    let six = ["logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"];
    let names: Vec<CString> = six.iter().chain(&six).map(|n| CString::new(*n).unwrap()).collect();
    let p: Vec<*const c_char> = names.iter().map(|s| s.as_ptr()).collect();
    assert_eq!(p.len(), 12);
    assert_eq!(unsafe { (c.api.set_debug_logging)(c.c, 0, p.len(), p.as_ptr()) }, OK, "{}", c.log.all());
    assert_eq!(c.step(0.0, 0.8e-3), OK);
}

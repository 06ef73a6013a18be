//! The FMI 3.0 co-simulation interface of the six FMUs: the same results as FMI 2.0 bit for bit
//! (closed loop, FMU states), the enumerations through Int64, the state machine, and bad input
//! (wrong token, calls in the wrong state, NaN, bad value references, corrupt states): no crash,
//! fmi3Error with a logged reason that names FMI 3.0 functions only, delivered to the logger with
//! the instanceEnvironment given at instantiation.

use std::ffi::{c_int, c_void};

use integration_tests::fmu::*;
use integration_tests::fmu3::*;

/// Defines `$name`, which configures `task`/`formulation` through the interface's own call
/// (`$set_enum`), then steps the closed loop controller -> DCMotors -> ParallelRobot at
/// Ts = 0.8 ms through `$t` (into initialization mode by `$enter`, each step by `$step`); per step
/// every Real of the three FMUs, as bits.
macro_rules! closed_loop {
    ($name:ident, $t:ty, set_enum: $set_enum:expr, enter: $enter:expr, step: $step:expr) => {
        fn $name(controller: &str, task: i32, formulation: i32, load: f64, steps: usize) -> Vec<Vec<u64>> {
            let set_enum: fn(&$t, &str, i32) -> c_int = $set_enum;
            let enter: fn(&$t) = $enter;
            let step: fn(&$t, f64, f64) = $step;
            let ctl = <$t>::new(controller, "controller");
            let mot = <$t>::new("DCMotors", "motor");
            let pla = <$t>::new("ParallelRobot", "plant");
            assert_eq!(set_enum(&ctl, "task", task), OK, "{}", ctl.log.all());
            assert_eq!(set_enum(&pla, "formulation", formulation), OK);
            assert_eq!(pla.set_real("load_mass", load), OK);
            for i in [&ctl, &mot, &pla] {
                enter(i);
            }
            let q0 = ctl.reals(&["q1d", "q2d"]);
            assert_eq!(pla.set_reals(&["q1", "q2"], &q0), OK);
            for i in [&ctl, &mot, &pla] {
                assert_eq!(i.exit_init(), OK, "{}", i.log.all());
            }
            let ts = 0.8e-3;
            let mut rows = Vec::with_capacity(steps);
            for k in 0..steps {
                let t = k as f64 * ts;
                let y = pla.reals(&["q1", "q2", "dq1", "dq2"]);
                assert_eq!(ctl.set_reals(&["q1", "q2"], &y[0..2]), OK);
                let va = ctl.reals(&["Va1", "Va2"]);
                assert_eq!(mot.set_reals(&["Va1", "Va2", "w1", "w2"], &[va[0], va[1], y[2], y[3]]), OK);
                let tau = mot.reals(&["tau1", "tau2"]);
                assert_eq!(pla.set_reals(&["tau1", "tau2"], &tau), OK);
                for i in [&ctl, &mot, &pla] {
                    step(i, t, ts);
                }
                rows.push([&ctl, &mot, &pla].iter().flat_map(|i| i.all_real_bits()).collect());
            }
            rows
        }
    };
}

closed_loop!(
    loop2,
    Instance,
    set_enum: |i, name, v| i.set_integer(name, v),
    enter: |i| {
        assert_eq!(i.setup(0.0), OK);
        assert_eq!(i.enter_init(), OK);
    },
    step: |i, t, ts| assert_eq!(i.step(t, ts), OK, "{} at t = {t}: {}", i.model, i.log.all())
);

closed_loop!(
    loop3,
    Instance3,
    set_enum: |i, name, v| i.set_enum(name, v as i64),
    enter: |i| assert_eq!(i.enter_init(0.0), OK, "{}", i.log.all()),
    step: |i, t, ts| {
        let (s, info) = i.step_info(t, ts);
        assert_eq!(s, OK, "{} at t = {t}: {}", i.model, i.log.all());
        assert!(!info.event_handling_needed && !info.early_return && !info.terminate_simulation);
        assert_eq!(info.last_successful_time, t + ts);
    }
);

#[test]
fn closed_loop_through_fmi3_is_bit_identical_to_fmi2_for_every_controller() {
    // Each controller of the manifest with another (task, formulation, load): the four tasks and
    // the three formulations are all covered.
    let settings = [(2, 1, 0.1), (1, 2, 0.161), (3, 3, 0.261), (4, 1, 0.1)];
    let cases: Vec<(&str, i32, i32, f64)> =
        controllers().into_iter().zip(settings.iter().cycle()).map(|(c, &(t, f, l))| (c, t, f, l)).collect();
    assert_eq!(cases.len(), 4, "the four control laws");
    for (ctl, task, form, load) in cases {
        let a = loop2(ctl, task, form, load, 400);
        let b = loop3(ctl, task, form, load, 400);
        assert_eq!(a.len(), b.len());
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!(x == y, "{ctl} task {task} formulation {form}: FMI 3.0 differs from FMI 2.0 at step {k}");
        }
        // The loop moved: a constant signal would make the comparison vacuous.
        assert_ne!(a[0], a[a.len() - 1], "{ctl}: nothing changed over the run");
    }
}

#[test]
fn the_value_references_of_fmi3_are_the_fmi2_reals_and_the_offset_integers() {
    for model in all3() {
        let xml2 = &texts_of(model).xml;
        let xml3 = &texts3_of(model).xml;
        assert_eq!(token(model), guid(model), "{model}: the instantiation token is the FMI 2.0 GUID");
        for part in xml2.split("<ScalarVariable name=\"").skip(1) {
            let name = &part[..part.find('"').unwrap()];
            let v2 = vr(model, name);
            let v3 = vr3(model, name);
            if part[..part.find("</ScalarVariable>").unwrap()].contains("<Real") {
                assert_eq!(v3, v2, "{model}: Float64 {name}");
            } else if part.contains("<Integer") {
                assert_eq!(v3, 10_000 + v2, "{model}: Integer {name}");
            } else if part.contains("<Boolean") {
                assert_eq!(v3, 20_000 + v2, "{model}: Boolean {name}");
            }
        }
        assert!(xml3.contains("name=\"time\" valueReference=\"40000\""), "{model}");
        assert!(
            xml3.contains("hasEventMode=\"false\"") && xml3.contains("canReturnEarlyAfterIntermediateUpdate=\"false\"")
        );
    }
}

#[test]
fn enumerations_are_int64_with_their_items_and_refuse_other_codes() {
    let p = Instance3::new("ParallelRobot", "plant");
    let xml = &texts3_of("ParallelRobot").xml;
    assert!(xml.contains("<EnumerationType name=\"Formulation\">"), "{xml}");
    assert!(xml.contains("<Item name=\"ReducedOde\" value=\"3\""));
    assert!(xml.contains("declaredType=\"Formulation\""));
    assert_eq!(p.set_enum("formulation", 3), OK, "{}", p.log.all());
    p.init();
    assert_eq!(p.get_enum("formulation"), (OK, 3));
    let q = Instance3::new("ParallelRobot", "plant2");
    assert_fails3(&q, q.set_enum("formulation", 7), &["formulation", "7", "max = 3", "fmi3SetInt64"]);
    let q = Instance3::new("ParallelRobot", "plant2");
    assert_fails3(&q, q.set_enum("formulation", 1 << 40), &["formulation", "1099511627776"]);
    // An enumeration is not an Int32 and not a Float64.
    let q = Instance3::new("ParallelRobot", "plant2");
    q.init();
    let vr = [q.vr("formulation")];
    let mut x = 0i32;
    let st = unsafe { (q.api.get_int32)(q.c, vr.as_ptr(), 1, &mut x, 1) };
    assert_fails3(&q, st, &["valueReference 10000 is the Enumeration variable formulation", "not of type Int32"]);
    let q = Instance3::new("ParallelRobot", "plant2");
    q.init();
    let (st, _) = q.get_vrs(&vr);
    assert_fails3(&q, st, &["Enumeration variable formulation", "not of type Float64"]);
    let c = Instance3::new("AdaptiveBackstepping", "c");
    assert!(texts3_of("AdaptiveBackstepping").xml.contains("<EnumerationType name=\"Task\">"));
    assert_eq!(c.set_enum("task", 3), OK);
    c.init();
    assert_eq!(c.get_enum("task"), (OK, 3));
}

#[test]
fn units_type_definitions_log_categories_and_model_structure_are_declared() {
    let xml = &texts3_of("ParallelRobot").xml;
    for s in [
        "<Float64Type name=\"Torque\" quantity=\"Torque\" unit=\"N.m\"/>",
        "<Unit name=\"N.m\">",
        "<Category name=\"logStatusError\"",
        "name=\"tau1\" valueReference=\"0\"",
        "declaredType=\"Torque\"",
    ] {
        assert!(xml.contains(s), "ParallelRobot FMI 3.0 description lacks {s}");
    }
    // Every output is an <Output>, q3 (calculated) an InitialUnknown with its geometry
    // dependencies as value references, q1 (exact start value) none. The Output dependencies are
    // the knowns of Model Exchange, which include the continuous states (FMI 3.0 section 2.4.8:
    // "Knowns ... in Event Mode and Continuous-Time Mode (ME) and at communication points (CS
    // and SE) for Output and ContinuousStateDerivative elements are: inputs, continuous states
    // ..., parameters ...", and a known not listed has an identically zero partial derivative):
    // the state q1 is its own dependency, q3 = sigma(q1, q2) (2.10) depends on q1, q2 and the
    // geometry a1..a4, c.
    let ms = &xml[xml.find("<ModelStructure>").unwrap()..];
    let q1 = vr3("ParallelRobot", "q1");
    let q2 = vr3("ParallelRobot", "q2");
    let q3 = vr3("ParallelRobot", "q3");
    assert!(ms.contains(&format!("<Output valueReference=\"{q1}\" dependencies=\"{q1}\"/>")), "{ms}");
    assert!(!ms.contains(&format!("<InitialUnknown valueReference=\"{q1}\"")));
    let c = vr3("ParallelRobot", "c");
    let a1 = vr3("ParallelRobot", "a1");
    let want = {
        let mut d = [q1, q2, a1, a1 + 1, a1 + 2, a1 + 3, c];
        d.sort_unstable();
        d.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ")
    };
    assert!(ms.contains(&format!("<Output valueReference=\"{q3}\" dependencies=\"{want}\"/>")), "{ms}");
    assert!(ms.contains(&format!("<InitialUnknown valueReference=\"{q3}\" dependencies=\"{want}\"/>")), "{ms}");
    // The controllers' outputs depend directly on q1, q2 (the controller samples them).
    let cx = &texts3_of("PD").xml;
    let va1 = vr3("PD", "Va1");
    assert!(cx.contains(&format!("<Output valueReference=\"{va1}\" dependencies=\"")), "{cx}");
}

/// The inputs of step `k` of the state tests (a different drive per role).
fn drive_inputs(model: &str, k: usize) -> (&'static [&'static str], [f64; 2]) {
    let s = (k as f64 * 0.03).sin();
    match model {
        "ParallelRobot" => (&["tau1", "tau2"], [0.8 * s, 0.3]),
        "DCMotors" => (&["Va1", "w1"], [3.0 * s, 0.5]),
        _ => (&["q1", "q2"], [1.6 + 0.01 * s, 1.5]),
    }
}

/// Defines `$name`, which drives `i` (a `$t`) from step `k0` to `k1` with [`drive_inputs`]: every
/// Real after each step, as bits.
macro_rules! drive {
    ($name:ident, $t:ty) => {
        fn $name(i: &$t, k0: usize, k1: usize) -> Vec<Vec<u64>> {
            (k0..k1)
                .map(|k| {
                    let (names, v) = drive_inputs(&i.model, k);
                    assert_eq!(i.set_reals(names, &v), OK, "{}", i.log.all());
                    assert_eq!(i.step(k as f64 * 0.8e-3, 0.8e-3), OK, "{}: {}", i.model, i.log.all());
                    i.all_real_bits()
                })
                .collect()
        }
    };
}

drive!(drive2, Instance);
drive!(drive3, Instance3);

#[test]
fn fmu_state_get_set_serialize_is_bit_identical_and_the_bytes_are_those_of_fmi2() {
    for model in all3() {
        let i = Instance3::new(model, "s");
        i.init();
        drive3(&i, 0, 50);
        let (st, mut s) = i.get_state();
        assert_eq!(st, OK, "{}", i.log.all());
        let bytes = i.serialize(s);
        let reference = drive3(&i, 50, 150);
        assert_eq!(i.set_state(s), OK, "{}", i.log.all());
        assert!(drive3(&i, 50, 150) == reference, "{model}: after fmi3SetFMUState");
        let (st, mut s2) = i.deserialize(&bytes);
        assert_eq!(st, OK, "{}", i.log.all());
        assert_eq!(i.set_state(s2), OK);
        assert!(drive3(&i, 50, 150) == reference, "{model}: after fmi3DeserializeFMUState");
        // The serialized format is the FMI 2.0 one: an FMI 2.0 instance continues from it alike.
        let j = Instance::new(model, "s2");
        let mut s3 = std::ptr::null_mut::<c_void>();
        let st = unsafe {
            (j.api.deserialize_fmu_state)(j.c, bytes.as_ptr() as *const std::ffi::c_char, bytes.len(), &mut s3)
        };
        assert_eq!(st, OK, "{}", j.log.all());
        assert_eq!(unsafe { (j.api.set_fmu_state)(j.c, s3) }, OK, "{}", j.log.all());
        assert!(drive2(&j, 50, 150) == reference, "{model}: FMI 2.0 from the FMI 3.0 bytes");
        assert_eq!(i.free_state(&mut s), OK);
        assert_eq!(i.free_state(&mut s2), OK);
        assert!(s.is_null() && s2.is_null());
    }
}

#[test]
fn corrupt_serialized_states_are_refused_with_a_reason() {
    let i = Instance3::new("ParallelRobot", "s");
    i.init();
    assert_eq!(i.step(0.0, 0.8e-3), OK);
    let (_, s) = i.get_state();
    let bytes = i.serialize(s);
    let mut bad = bytes.clone();
    let last = bad.len() - 1;
    bad[last] ^= 0x55;
    let (st, _) = i.deserialize(&bad);
    assert_fails3(&i, st, &["fmi3DeserializeFMUState", "checksum"]);
    // The FMU state functions stay allowed in Terminated, where the refusal left the instance.
    let (st, _) = i.deserialize(&bytes[..bytes.len() - 3]);
    assert_fails3(&i, st, &["fmi3DeserializeFMUState"]);
    // A state of another model (the motors) is refused by its GUID.
    let m = Instance3::new("DCMotors", "m");
    m.init();
    let (_, ms) = m.get_state();
    let mbytes = m.serialize(ms);
    let (st, _) = i.deserialize(&mbytes);
    assert_fails3(&i, st, &["belongs to GUID"]);
    // A pointer that is no state of this instance.
    let mut junk = [0u64; 8];
    assert_fails3(
        &i,
        i.set_state(junk.as_mut_ptr() as *mut c_void),
        &["fmi3SetFMUState", "not created by fmi3GetFMUState"],
    );
}

#[test]
fn a_wrong_instantiation_token_or_event_mode_or_model_exchange_is_refused_with_a_reason() {
    let log = Instance3::try_new("ParallelRobot", "x", "{00000000-0000-0000-0000-000000000000}", false, false)
        .err()
        .expect("a wrong token gives NULL");
    let all = log.all();
    assert!(all.contains("fmi3InstantiateCoSimulation") && all.contains("instantiationToken"), "{all}");
    assert!(all.contains("does not match this binary"), "{all}");
    // The plant's library serves the motors too (cargo's lib*.so, not loaded as <model>.so): the
    // motors' token instantiates the motors; the controllers' library does not know the plant.
    assert!(Instance3::try_new("ParallelRobot", "x", token("DCMotors"), false, false).is_ok());
    let log = Instance3::try_new("PD", "x", token("ParallelRobot"), false, false).err().expect("foreign token");
    assert!(log.all().contains(token("ParallelRobot")) && log.all().contains("different builds"), "{}", log.all());
    let log = Instance3::try_new("ParallelRobot", "x", token("ParallelRobot"), false, true).err().expect("event mode");
    assert!(log.all().contains("hasEventMode=\"false\""), "{}", log.all());
    // Model Exchange is the plant side's (tests/tests/fmu_me.rs); a controller is co-simulation only.
    let (c, log) = Instance3::try_model_exchange("PD");
    assert!(c.is_null());
    assert!(log.all().contains("Co-Simulation only"), "{}", log.all());
}

/// A co-simulation instance in `state` ("instantiated", "initializationMode", "stepMode",
/// "terminated"), initialized at t = 0.
fn in_state(model: &str, state: &str) -> Instance3 {
    let i = Instance3::new(model, "x");
    match state {
        "instantiated" => {}
        "initializationMode" => assert_eq!(i.enter_init(0.0), OK),
        "stepMode" => i.init(),
        "terminated" => {
            i.init();
            assert_eq!(i.terminate(), OK);
        }
        _ => panic!("unknown state {state}"),
    }
    i
}

#[test]
fn calls_in_the_wrong_state_are_refused_with_the_state_and_the_remedy() {
    let at = |s| in_state("ParallelRobot", s);
    let i = at("instantiated");
    assert_fails3(&i, i.step(0.0, 1e-3), &["fmi3DoStep: not allowed in state instantiated", "allowed in: stepMode"]);
    let i = at("instantiated");
    assert_fails3(&i, i.exit_init(), &["fmi3ExitInitializationMode", "instantiated"]);
    let i = at("instantiated");
    assert_fails3(&i, i.terminate(), &["fmi3Terminate"]);
    let i = at("initializationMode");
    assert_fails3(&i, i.enter_init(0.0), &["fmi3EnterInitializationMode", "initializationMode"]);
    let i = at("stepMode");
    assert_fails3(&i, unsafe { (i.api.enter_event_mode)(i.c) }, &["fmi3EnterEventMode", "hasEventMode"]);
    let i = at("stepMode");
    assert_fails3(&i, unsafe { (i.api.enter_step_mode)(i.c) }, &["fmi3EnterStepMode", "no event mode"]);
    let i = at("stepMode");
    assert_fails3(&i, unsafe { (i.api.set_time)(i.c, 0.0) }, &["fmi3SetTime", "co-simulation instance"]);
    let i = at("stepMode");
    assert_fails3(&i, i.set_real("m1", 0.3), &["cannot set variable m1", "stepMode", "fmi3Reset"]);
    let i = at("stepMode");
    assert_eq!(i.step(0.0, 1e-3), OK);
    assert_fails3(&i, i.step(0.5, 1e-3), &["currentCommunicationPoint = 0.5 does not continue"]);
    let i = at("terminated");
    assert_fails3(&i, i.step(1e-3, 1e-3), &["terminated", "fmi3Reset"]);
    // Terminated (by fmi3Terminate or by the error): fmi3Reset starts again.
    assert_eq!(i.reset(), OK);
    i.init();
    assert_eq!(i.step(0.0, 1e-3), OK, "{}", i.log.all());
}

/// FMI 3.0 section 2.3.1: "If any function called in super state FMUStateSettable returns
/// fmi3Error, the FMU enters state Terminated": the reproducer, a wrong
/// call in instantiated, then the calls that used to succeed.
#[test]
fn an_fmi3_error_ends_the_instance_in_terminated_for_all_six_fmus() {
    for model in all3() {
        let i = Instance3::new(model, "x");
        assert_fails3(&i, i.exit_init(), &["fmi3ExitInitializationMode: not allowed in state instantiated"]);
        assert_fails3(&i, i.enter_init(0.0), &["fmi3EnterInitializationMode: not allowed in state terminated"]);
        assert_fails3(&i, i.set_real(first_input(model), 0.0), &["in state terminated"]);
        assert_fails3(&i, i.step(0.0, 1e-3), &["fmi3DoStep: not allowed in state terminated"]);
        // Reading (start values) and fmi3Reset stay allowed.
        assert_eq!(i.get_vrs(&[40_000]).0, OK, "{}", i.log.all());
        assert_eq!(i.reset(), OK);
        i.init();
        assert_eq!(i.step(0.0, 1e-3), OK, "{model}: {}", i.log.all());
        // A failed computation ends it too (an initialization the model refuses).
        let i = Instance3::new(model, "x");
        let (name, x) = failing_init(model);
        assert_eq!(i.set_real(name, x), OK);
        assert_eq!(i.enter_init(0.0), OK);
        assert_fails3(&i, i.exit_init(), &[]);
    }
}

#[test]
fn nan_inputs_and_bad_value_references_are_refused_naming_them() {
    let stepping = |model| {
        let i = Instance3::new(model, "x");
        i.init();
        i
    };
    let i = stepping("ParallelRobot");
    assert_fails3(&i, i.set_real("tau1", f64::NAN), &["tau1", "valueReference 0", "NaN", "not a finite number"]);
    let m = stepping("DCMotors");
    assert_fails3(&m, m.set_real("Va2", f64::INFINITY), &["Va2", "inf"]);
    // Unknown value references of each block, and time, which is read-only.
    for (vr, words) in [
        (9_999u32, &["valueReference 9999 is not a Float64 variable of ParallelRobot"][..]),
        (10_050, &["valueReference 10050 is no variable"][..]),
        (40_000, &["fmi3SetFloat64", "independent variable time (read-only)"][..]),
        (u32::MAX, &["valueReference 4294967295 is no variable"][..]),
    ] {
        let i = stepping("ParallelRobot");
        let st = unsafe { (i.api.set_float64)(i.c, &vr, 1, &1.0, 1) };
        assert_fails3(&i, st, words);
    }
    // time is readable and is the communication point.
    let i = stepping("ParallelRobot");
    assert_eq!(i.step(0.0, 0.5e-3), OK);
    let (st, t) = i.get_vrs(&[40_000, 0]);
    assert_eq!(st, OK, "{}", i.log.all());
    assert_eq!(t[0], 0.5e-3);
    // nValues must match nValueReferences (all variables are scalars).
    let vrs = [0u32, 1];
    let mut out = [0.0; 3];
    let st = unsafe { (i.api.get_float64)(i.c, vrs.as_ptr(), 2, out.as_mut_ptr(), 3) };
    assert_fails3(&i, st, &["nValues = 3 differs from nValueReferences = 2"]);
    // A type no variable has.
    let i = stepping("ParallelRobot");
    let mut u = 0u16;
    let st = unsafe { (i.api.get_uint16)(i.c, vrs.as_ptr(), 1, &mut u, 1) };
    assert_fails3(&i, st, &["fmi3GetUInt16", "no UInt16 variables"]);
    // Clocks: fmi3GetClock is an Event Mode function.
    let i = stepping("ParallelRobot");
    let mut b = false;
    let st = unsafe { (i.api.get_clock)(i.c, vrs.as_ptr(), 1, &mut b) };
    assert_fails3(&i, st, &["fmi3GetClock: not allowed in state stepMode"]);
    // NULL arrays with a nonzero length, and a NULL instance.
    let i = stepping("ParallelRobot");
    let st = unsafe { (i.api.get_float64)(i.c, std::ptr::null(), 2, out.as_mut_ptr(), 2) };
    assert_fails3(&i, st, &["valueReferences is NULL"]);
    assert_eq!(unsafe { (i.api.get_float64)(std::ptr::null_mut(), vrs.as_ptr(), 2, out.as_mut_ptr(), 2) }, ERROR);
    // A huge count is refused before anything is read.
    let i = stepping("ParallelRobot");
    let st = unsafe { (i.api.get_float64)(i.c, vrs.as_ptr(), usize::MAX / 16, out.as_mut_ptr(), usize::MAX / 16) };
    assert_fails3(&i, st, &["exceeds 16777216"]);
}

/// FMI 3.0 has no stepDiscarded state: fmi3Discard means "the FMU is in the same state as before
/// the call ... the computation may continue" (section 2.2.3; fmi3DoStep, section 4.2.1: "the
/// function can return with fmi3Discard, if the FMU is in the same state as before the call").
/// The reproducer: fmi3DoStep discarded, then fmi3DoStep and
/// fmi3SetFloat64, which used to be refused in "stepDiscarded".
#[test]
fn after_fmi3_discard_the_fmu_is_as_before_the_call_and_stays_in_step_mode() {
    // The reduced ODE stops at the singular set: free fall from Configuration 1 reaches it.
    let p = Instance3::new("ParallelRobot", "x");
    assert_eq!(p.set_enum("formulation", 3), OK);
    p.init();
    let (_, s) = p.get_state();
    let h = 1e-2;
    let mut k = 0;
    let (st, info, before) = loop {
        let before = p.all_real_bits();
        let (st, info) = p.step_info(k as f64 * h, h);
        if st != OK || k > 2000 {
            break (st, info, before);
        }
        k += 1;
    };
    let t = k as f64 * h;
    assert_eq!(st, DISCARD, "{}", p.log.all());
    assert!(info.terminate_simulation);
    assert_eq!(info.last_successful_time, t);
    assert!(p.problems().contains("singular"), "{}", p.problems());
    // As before the call: the same values and time, still in stepMode.
    assert_eq!(p.all_real_bits(), before);
    assert_eq!(p.get_vrs(&[40_000]).1[0], t);
    // The same step again is discarded again, for the same reason; a shorter one that stops
    // before the singular set (t = 0.4393826 s) is taken, and the inputs can be set.
    p.log.clear();
    assert_eq!(p.step(t, h), DISCARD, "{}", p.log.all());
    assert!(p.problems().contains("singular"), "{}", p.problems());
    assert_eq!(p.set_real("tau1", 0.0), OK, "{}", p.log.all());
    let (st, info) = p.step_info(t, 0.5 * (0.4393 - t));
    assert_eq!(st, OK, "{}", p.log.all());
    assert!(!info.terminate_simulation);
    // A state saved earlier restores as before.
    assert_eq!(p.set_state(s), OK, "{}", p.log.all());
    assert_eq!(p.step(0.0, h), OK, "{}", p.log.all());
    // The same run after restoring reaches the same discard at the same time, bit for bit.
    let q = Instance3::new("ParallelRobot", "y");
    assert_eq!(q.set_enum("formulation", 3), OK);
    q.init();
    for j in 0..k {
        assert_eq!(q.step(j as f64 * h, h), OK);
    }
    assert_eq!(q.all_real_bits(), before);
}

#[test]
fn debug_logging_reaches_the_instance_environment_and_unknown_categories_are_refused() {
    let i =
        Instance3::try_new("DCMotors", "dbg", token("DCMotors"), true, false).unwrap_or_else(|l| panic!("{}", l.all()));
    i.init();
    let all = i.log.all();
    assert!(
        all.contains("fmi3InstantiateCoSimulation: DCMotors") && all.contains("fmi3ExitInitializationMode"),
        "{all}"
    );
    assert!(!all.contains("fmi2"), "{all}");
    let cat = std::ffi::CString::new("logNothing").unwrap();
    let p = [cat.as_ptr()];
    let st = unsafe { (i.api.set_debug_logging)(i.c, true, 1, p.as_ptr()) };
    assert_fails3(&i, st, &["fmi3SetDebugLogging", "unknown log category \"logNothing\"", "logEvents"]);
    let v = unsafe { std::ffi::CStr::from_ptr((i.api.get_version)()) };
    assert_eq!(v.to_str().unwrap(), "3.0");
}

/// FMI 3.0: "The argument instanceName must be a non empty string (in
/// other words, must have at least one character that is not a white space)" (section 2.3.1),
/// for both instantiation functions.
#[test]
fn fmi3_an_empty_or_blank_instance_name_is_refused() {
    for name in ["", "  "] {
        let log = Instance3::try_new("PD", name, token("PD"), false, false).err().expect("blank name accepted");
        assert!(log.all().contains("instanceName") && log.all().contains("white space"), "{}", log.all());
        let api = api3("DCMotors");
        let log = Box::<integration_tests::fmu::Log>::default();
        let (n, t) = (std::ffi::CString::new(name).unwrap(), std::ffi::CString::new(token("DCMotors")).unwrap());
        let env = &*log as *const _ as *mut c_void;
        let c =
            unsafe { (api.instantiate_me)(n.as_ptr(), t.as_ptr(), std::ptr::null(), false, false, env, Some(record3)) };
        assert!(c.is_null());
        assert!(log.all().contains("white space"), "{}", log.all());
    }
}

/// Finding 6, FMI 3.0: an Enumeration value that is none of its items (the controllers'
/// direction: items 1 and -1, min/max -1..1) is refused; repeated value references and log
/// categories are accepted.
#[test]
fn fmi3_enumeration_items_are_enforced_and_repeated_value_references_are_accepted() {
    for model in controllers() {
        let c = Instance3::new(model, "c");
        assert_fails3(&c, c.set_enum("direction", 0), &["value 0 of variable direction is not an item", "Direction"]);
        let c = Instance3::new(model, "c");
        assert_eq!(c.set_enum("direction", -1), OK);
        c.init();
    }
    let c = Instance3::new("PD", "c");
    c.init();
    let floats = float64_vrs("PD");
    let vrs: Vec<u32> = (0..1_000_000).map(|k| floats[k % floats.len()]).chain([40_000]).collect();
    let (st, v) = c.get_vrs(&vrs);
    assert_eq!(st, OK, "{}", c.log.all());
    let once = c.all_real_bits();
    assert!(v[..floats.len()].iter().zip(&once).all(|(x, &b)| x.to_bits() == b));
    let six = ["logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"];
    let names: Vec<std::ffi::CString> = six.iter().chain(&six).map(|n| std::ffi::CString::new(*n).unwrap()).collect();
    let p: Vec<*const std::ffi::c_char> = names.iter().map(|s| s.as_ptr()).collect();
    assert_eq!(unsafe { (c.api.set_debug_logging)(c.c, false, p.len(), p.as_ptr()) }, OK);
    assert_eq!(c.step(0.0, 0.8e-3), OK, "{}", c.log.all());
}

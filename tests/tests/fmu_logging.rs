//! Logging honours instantiation's loggingOn and fmi2SetDebugLogging / fmi3SetDebugLogging per
//! declared category: with logging off the importer's callback is never called (FMI 3.0 section
//! 2.3.1: "If loggingOn = fmi3False, then any logging is disabled and the logMessage callback
//! function must not be called by the FMU"; FMI 2.0 section 2.1.5: "logger should only be called
//! for log categories that were enabled"), and the reason of a failed call stays available through
//! the non-FMI function fivebar_fmi2_last_message / fivebar_fmi3_last_message.

use std::ffi::{c_int, CString};

use integration_tests::fmu::*;
use integration_tests::fmu3::*;

fn set_logging(i: &Instance, on: bool, cats: &[&str]) -> i32 {
    let c: Vec<CString> = cats.iter().map(|s| CString::new(*s).unwrap()).collect();
    let p: Vec<_> = c.iter().map(|s| s.as_ptr()).collect();
    unsafe { (i.api.set_debug_logging)(i.c, on as i32, p.len(), p.as_ptr()) }
}

fn set_logging3(i: &Instance3, on: bool, cats: &[&str]) -> i32 {
    let c: Vec<CString> = cats.iter().map(|s| CString::new(*s).unwrap()).collect();
    let p: Vec<_> = c.iter().map(|s| s.as_ptr()).collect();
    unsafe { (i.api.set_debug_logging)(i.c, on, p.len(), if p.is_empty() { std::ptr::null() } else { p.as_ptr() }) }
}

fn categories(i: &Instance) -> Vec<String> {
    i.log.entries.lock().unwrap().iter().map(|e| e.category.clone()).collect()
}

#[test]
fn debug_messages_only_when_enabled_per_category() {
    // Instance::new: loggingOn = true, then logEvents and logAll off.
    let i = Instance::new("DCMotors", "quiet");
    i.init();
    assert_eq!(i.step(0.0, 1e-3), OK);
    assert!(i.log.is_empty(), "debug categories off: nothing expected, got {}", i.log.all());

    assert_eq!(set_logging(&i, true, &["logEvents"]), OK);
    assert_eq!(i.step(1e-3, 1e-3), OK);
    assert!(i.log.is_empty(), "logEvents only: a step logs nothing, got {}", i.log.all());
    assert_eq!(i.reset(), OK);
    i.init();
    let c = categories(&i);
    assert!(!c.is_empty() && c.iter().all(|c| c == "logEvents"), "{c:?}");

    i.log.clear();
    assert_eq!(set_logging(&i, true, &["logAll"]), OK);
    assert_eq!(i.step(0.0, 1e-3), OK);
    assert!(i.log.all().contains("fmi2DoStep: t = 0 -> 0.001"), "{}", i.log.all());

    // Errors are logged in logStatusError, with the instance name, while that category is on.
    i.log.clear();
    assert_eq!(set_logging(&i, false, &["logAll", "logEvents"]), OK);
    assert_eq!(i.step(1e-3, 1e-3), OK);
    assert!(i.log.is_empty(), "{}", i.log.all());
    assert_fails(&i, i.step(1.0, 1e-3), &["currentCommunicationPoint = 1"]);
    let e = i.log.entries.lock().unwrap()[0].clone();
    assert_eq!((e.status, e.category.as_str(), e.instance.as_str()), (ERROR, "logStatusError", "quiet"));

    // Everything off (nCategories = 0): not even an error reaches the callback; its reason is the
    // instance's last message.
    assert_eq!(i.reset(), OK);
    i.init();
    i.log.clear();
    assert_eq!(set_logging(&i, false, &[]), OK);
    assert_eq!(i.step(1.0, 1e-3), ERROR);
    assert!(i.log.is_empty(), "logging off: {}", i.log.all());
    let (st, m) = i.last_message();
    assert_eq!(st, ERROR);
    assert!(m.starts_with("fmi2DoStep: currentCommunicationPoint = 1 does not continue"), "{m}");
    // Only logStatusError on again (the standard's example of two calls).
    assert_eq!(i.reset(), OK);
    assert_eq!(set_logging(&i, true, &["logStatusError", "logStatusError"]), OK);
    i.init();
    assert_eq!(i.step(1.0, 1e-3), ERROR);
    assert_eq!(categories(&i), ["logStatusError"]);
}

#[test]
fn logging_on_at_instantiation_logs_events_and_percent_signs_survive() {
    let Ok(i) = Instance::try_new("ParallelRobot", "100% loud", guid("ParallelRobot"), CO_SIMULATION, true) else {
        panic!("instantiate")
    };
    i.init();
    let all = i.log.all();
    assert!(all.contains("fmi2Instantiate: ParallelRobot") && all.contains("fmi2ExitInitializationMode"), "{all}");
    assert_eq!(i.log.entries.lock().unwrap()[0].instance, "100% loud");
}

/// Calls that fail on a fresh instance of `model` (from `new`), each refused or failed for
/// another reason: out of order (a step in instantiated), a bad value (a NaN input), a failed
/// initialization (parameter values the model refuses, then `init`: into initialization mode and
/// out), an unknown debug category (`bad_category`). `step` and `set_real` are the version's calls.
/// Returns the statuses with their instances.
fn failing_calls<I>(
    model: &str,
    new: impl Fn() -> I,
    step: fn(&I, f64, f64) -> c_int,
    set_real: fn(&I, &str, f64) -> c_int,
    init: fn(&I) -> c_int,
    bad_category: fn(&I) -> c_int,
) -> Vec<(c_int, I)> {
    let mut out = Vec::new();
    let i = new();
    out.push((step(&i, 0.0, 1e-3), i));
    let i = new();
    out.push((set_real(&i, first_input(model), f64::NAN), i));
    let i = new();
    let (name, x) = failing_init(model);
    assert_eq!(set_real(&i, name, x), OK);
    out.push((init(&i), i));
    let i = new();
    out.push((bad_category(&i), i));
    out
}

fn failing_calls2(model: &str, logging_on: bool) -> Vec<(c_int, Instance)> {
    let new = || {
        Instance::try_new_logging(model, "off", guid(model), CO_SIMULATION, logging_on)
            .unwrap_or_else(|_| panic!("instantiate"))
    };
    let init = |i: &Instance| {
        i.setup(0.0);
        i.enter_init();
        i.exit_init()
    };
    let bad_category = |i: &Instance| {
        let cat = CString::new("#nonsense").unwrap_or_else(|_| panic!("instantiate"));
        unsafe { (i.api.set_debug_logging)(i.c, 1, 1, [cat.as_ptr()].as_ptr()) }
    };
    failing_calls(model, new, Instance::step, Instance::set_real, init, bad_category)
}

fn failing_calls3(model: &str, logging_on: bool) -> Vec<(c_int, Instance3)> {
    let new = || {
        Instance3::try_new_logging(model, "off", token(model), logging_on, false)
            .unwrap_or_else(|_| panic!("instantiate"))
    };
    let init = |i: &Instance3| {
        i.enter_init(0.0);
        i.exit_init()
    };
    failing_calls(model, new, Instance3::step, Instance3::set_real, init, |i| set_logging3(i, true, &["#nonsense"]))
}

#[test]
fn logging_off_calls_no_callback_in_any_refused_or_failed_call_for_every_fmu_and_both_versions() {
    for model in all() {
        for (k, (st, i)) in failing_calls2(model, false).into_iter().enumerate() {
            assert_eq!(st, ERROR, "{model} call {k}");
            assert!(i.log.is_empty(), "{model} FMI 2.0, loggingOn = false, call {k}: {}", i.log.all());
            let (last, m) = i.last_message();
            assert_eq!(last, ERROR, "{model}: {m}");
            assert!(m.starts_with("fmi2"), "{model}: the reason names the function: {m}");
        }
        // The same calls with logging on log the same reasons.
        for (st, i) in failing_calls2(model, true) {
            assert_eq!(st, ERROR);
            let (_, m) = i.last_message();
            assert!(i.problems().contains(&m), "{model}: {m} not logged:\n{}", i.log.all());
        }
    }
    for model in all3() {
        for (k, (st, i)) in failing_calls3(model, false).into_iter().enumerate() {
            assert_eq!(st, ERROR, "{model} call {k}");
            assert!(i.log.is_empty(), "{model} FMI 3.0, loggingOn = false, call {k}: {}", i.log.all());
            let (last, m) = i.last_message();
            assert_eq!(last, ERROR, "{model}: {m}");
            assert!(m.starts_with("fmi3"), "{model}: {m}");
        }
        // Logging on at instantiation, then off with fmi3SetDebugLogging(false, 0, NULL).
        let i = Instance3::try_new_logging(model, "on-off", token(model), true, false)
            .unwrap_or_else(|_| panic!("instantiate"));
        assert_eq!(set_logging3(&i, false, &[]), OK);
        i.log.clear();
        assert_eq!(i.step(0.0, 1e-3), ERROR);
        assert!(i.log.is_empty(), "{model}: {}", i.log.all());
        assert!(i.last_message().1.contains("fmi3DoStep: not allowed in state instantiated"));
    }
    // Model Exchange, both versions: a refused solver call with logging off.
    for model in ["ParallelRobot", "DCMotors"] {
        let i = Instance::try_new_logging(model, "me", guid(model), MODEL_EXCHANGE, false)
            .unwrap_or_else(|_| panic!("instantiate"));
        assert_eq!(i.exit_init(), ERROR);
        assert!(i.log.is_empty(), "{}", i.log.all());
        let (c, log) = Instance3::try_model_exchange_logging(model, false);
        let i = Instance3 { model: model.to_string(), api: api3(model), c, log };
        assert_eq!(i.exit_init(), ERROR);
        assert!(i.log.is_empty(), "{}", i.log.all());
        assert_eq!(i.last_message().0, ERROR);
    }
}

/// FMI 2.0 section 2.1.5, FMI 3.0 section 2.3.1: "#" is the escape character of variable
/// references in messages, so a "#" of the text is passed as "##".
#[test]
fn a_hash_in_a_message_is_escaped_as_two() {
    let i = Instance::new("PD", "hash");
    let cat = CString::new("#5#").unwrap_or_else(|_| panic!("instantiate"));
    let st = unsafe { (i.api.set_debug_logging)(i.c, 1, 1, [cat.as_ptr()].as_ptr()) };
    assert_eq!(st, ERROR);
    let e = i.log.entries.lock().unwrap()[0].clone();
    assert!(e.raw.contains("\"##5##\"") && !e.raw.replace("##", "").contains('#'), "{}", e.raw);
    let i = Instance3::new("PD", "hash");
    assert_eq!(set_logging3(&i, true, &["#5#"]), ERROR);
    let e = i.log.entries.lock().unwrap()[0].clone();
    assert!(e.raw.contains("\"##5##\"") && !e.raw.replace("##", "").contains('#'), "{}", e.raw);
    // The last message is plain text.
    assert!(i.last_message().1.contains("\"#5#\""));
}

//! Logging honours fmi2SetDebugLogging and the declared categories; errors are always logged.

use std::ffi::CString;

use integration_tests::fmu::*;

fn set_logging(i: &Instance, on: bool, cats: &[&str]) -> i32 {
    let c: Vec<CString> = cats.iter().map(|s| CString::new(*s).unwrap()).collect();
    let p: Vec<_> = c.iter().map(|s| s.as_ptr()).collect();
    unsafe { (i.api.set_debug_logging)(i.c, on as i32, p.len(), p.as_ptr()) }
}

fn categories(i: &Instance) -> Vec<String> {
    i.log.entries.lock().unwrap().iter().map(|e| e.category.clone()).collect()
}

#[test]
fn debug_messages_only_when_enabled_per_category() {
    let i = Instance::new("DCMotors", "quiet");
    i.init();
    assert_eq!(i.step(0.0, 1e-3), OK);
    assert!(i.log.is_empty(), "logging off: nothing expected, got {}", i.log.all());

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

    i.log.clear();
    assert_eq!(set_logging(&i, false, &[]), OK);
    assert_eq!(i.step(1e-3, 1e-3), OK);
    assert!(i.log.is_empty(), "{}", i.log.all());
    // Errors are logged with debug logging off, in logStatusError, with the instance name.
    assert_fails(&i, i.step(1.0, 1e-3), &["currentCommunicationPoint = 1"]);
    let e = i.log.entries.lock().unwrap()[0].clone();
    assert_eq!((e.status, e.category.as_str(), e.instance.as_str()), (ERROR, "logStatusError", "quiet"));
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

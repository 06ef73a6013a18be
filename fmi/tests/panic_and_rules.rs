//! The generic layer with a tiny test model, called through the same `ffi` functions the
//! exported symbols call: a panic inside a model never crosses the boundary (fmi2Error, logged,
//! instance in the error state, fmi2Reset recovers), and direct feedthrough is recomputed after
//! inputs change.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::sync::{Mutex, OnceLock};

use fivebar_fmi::abi::{common, fmi2};
use fivebar_fmi::md::{CoSimFlags, DefaultExperiment, ModelInfo, Start, Variable};
use fivebar_fmi::types::*;
use fivebar_fmi::{entry, Experiment, Model, ModelError, ModelSpec, Status, Values};

/// y = k * u (direct feedthrough), x' = u (integrated by do_step); panics when u > 100.
struct Gain {
    x: f64,
}

fn spec() -> &'static ModelSpec {
    static S: OnceLock<ModelSpec> = OnceLock::new();
    S.get_or_init(|| {
        ModelSpec::new(ModelInfo {
            model_identifier: "Gain",
            description: "test".into(),
            version: "0",
            generation_tool: "test".into(),
            variables: vec![
                Variable::real("u", 0, "input").input(Start::Real(0.0)),
                Variable::real("y", 1, "k u").output().depends_on(&["u"]),
                Variable::real("x", 2, "integral of u").output().depends_on(&[]),
                Variable::real("k", 3, "gain").parameter(Start::Real(2.0)).min(0.0).max(10.0),
            ],
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, tolerance: None, step_size: 0.1 },
            cosim: CoSimFlags::default(),
            model_exchange: None,
            documentation_html: String::new(),
        })
    })
}

impl Model for Gain {
    type Snapshot = f64;
    fn spec() -> &'static ModelSpec {
        spec()
    }
    fn initialize(v: &mut Values, _e: &Experiment) -> Result<Self, ModelError> {
        v.r[1] = v.r[3] * v.r[0];
        v.r[2] = 0.0;
        Ok(Gain { x: 0.0 })
    }
    fn calculate(&mut self, v: &mut Values, _t: f64) -> Result<(), ModelError> {
        v.r[1] = v.r[3] * v.r[0];
        Ok(())
    }
    fn do_step(&mut self, v: &mut Values, _t: f64, h: f64) -> Result<(), ModelError> {
        if v.r[0] > 100.0 {
            panic!("test model asked to panic at u = {}", v.r[0]);
        }
        self.x += h * v.r[0];
        v.r[2] = self.x;
        v.r[1] = v.r[3] * v.r[0];
        Ok(())
    }
    fn snapshot(&self) -> f64 {
        self.x
    }
    fn restore(&mut self, s: &f64) -> Result<(), ModelError> {
        self.x = *s;
        Ok(())
    }
}

static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

unsafe extern "C" fn record(
    _env: *mut c_void,
    _n: *const c_char,
    status: c_int,
    cat: *const c_char,
    msg: *const c_char,
) {
    let s = |p: *const c_char| CStr::from_ptr(p).to_string_lossy().into_owned();
    LOG.lock().unwrap().push(format!("{status} {} {}", s(cat), s(msg)));
}

fn logged() -> String {
    LOG.lock().unwrap().join("\n")
}

fn instance() -> Fmi2Component {
    let c = instantiate(FMI2_CO_SIMULATION);
    assert!(!c.is_null(), "{}", logged());
    c
}

/// fmi2Instantiate of the test model with `fmu_type`, logging into [`LOG`].
fn instantiate(fmu_type: c_int) -> Fmi2Component {
    let logger: Fmi2CallbackLogger = Some(unsafe {
        std::mem::transmute::<
            unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char),
            unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...),
        >(record)
    });
    let cb = Box::leak(Box::new(Fmi2CallbackFunctions {
        logger,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    }));
    let name = CString::new("gain").unwrap();
    let guid = CString::new(spec().guid.clone()).unwrap();
    unsafe {
        fmi2::instantiate(
            &[entry::<Gain>()],
            name.as_ptr(),
            fmu_type,
            guid.as_ptr(),
            std::ptr::null(),
            cb,
            0,
            // loggingOn: with logging off the logger is never called
            1,
        )
    }
}

unsafe fn init(c: Fmi2Component) {
    assert_eq!(fmi2::setup_experiment(c, 0, 0.0, 0.0, 0, 0.0), Status::Ok);
    assert_eq!(fmi2::enter_initialization_mode(c), Status::Ok);
    assert_eq!(fmi2::exit_initialization_mode(c), Status::Ok);
}

unsafe fn set(c: Fmi2Component, vr: u32, v: f64) -> Status {
    fmi2::set_real(c, &vr, 1, &v)
}

unsafe fn get(c: Fmi2Component, vr: u32) -> f64 {
    let mut v = f64::NAN;
    assert_eq!(fmi2::get_real(c, &vr, 1, &mut v), Status::Ok, "{}", logged());
    v
}

#[test]
fn a_panicking_model_returns_error_logs_it_and_recovers_after_reset() {
    unsafe {
        let c = instance();
        init(c);
        assert_eq!(set(c, 0, 1.0), Status::Ok);
        assert_eq!(fmi2::do_step(c, 0.0, 0.5, 1), Status::Ok);
        assert_eq!(get(c, 2), 0.5);
        assert_eq!(set(c, 0, 1000.0), Status::Ok);
        assert_eq!(fmi2::do_step(c, 0.5, 0.5, 1), Status::Error);
        let log = logged();
        assert!(log.contains("fmi2DoStep: internal error (panic): test model asked to panic at u = 1000"), "{log}");
        // The instance is in the error state, still answers, and fmi2Reset recovers it.
        assert_eq!(fmi2::do_step(c, 0.5, 0.5, 1), Status::Error);
        assert!(logged().contains("not allowed in state error"), "{}", logged());
        assert_eq!(fmi2::reset(c), Status::Ok);
        init(c);
        assert_eq!(fmi2::do_step(c, 0.0, 0.5, 1), Status::Ok);
        common::free_instance(c);
    }
}

#[test]
fn direct_feedthrough_is_recomputed_after_an_input_changes() {
    unsafe {
        let c = instance();
        init(c);
        assert_eq!(get(c, 1), 0.0);
        assert_eq!(set(c, 0, 3.0), Status::Ok);
        assert_eq!(get(c, 1), 6.0, "y = k u right after setting u, without a step");
        // k is a fixed parameter with max = 10: refused after initialization.
        assert_eq!(set(c, 3, 5.0), Status::Error);
        common::free_instance(c);
        // Before initialization, k above its max is refused naming the bound.
        let c = instance();
        assert_eq!(set(c, 3, 11.0), Status::Error);
        assert!(logged().contains("value 11 of variable k is above its max = 10"), "{}", logged());
        common::free_instance(c);
    }
}

#[test]
fn a_model_registered_without_a_model_exchange_model_refuses_model_exchange_with_the_reason() {
    assert!(instantiate(FMI2_MODEL_EXCHANGE).is_null());
    let want = "fmi2Instantiate: fmuType = fmi2ModelExchange: Gain implements Co-Simulation only (its modelDescription.xml has no <ModelExchange>); use fmuType = fmi2CoSimulation";
    assert!(logged().contains(want), "{}", logged());
}

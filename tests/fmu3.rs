//! Test support for the FMI 3.0 interface of the FMUs: the FMI 3.0 texts of each model (asked from
//! its library, as packaging does), .fmu files in the FMI 3.0 layout, and a raw FMI 3.0 binding
//! (libloading) whose fmi3LogMessageCallback records every message in the Log passed as the
//! instanceEnvironment.

#![allow(clippy::not_unsafe_ptr_arg_deref)]

use std::collections::HashMap;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::PathBuf;
use std::sync::OnceLock;

use crate::fmu::{
    assert_probe_refused, fmu_file_of, lib_dir, lib_of, lib_path, manifest, raw_api, texts_for, vr_in, Log, ModelTexts,
    OK,
};

/// The models built for FMI 3.0 (their crates' `export!` lines name it), in manifest order.
pub fn all3() -> Vec<&'static str> {
    manifest().names().into_iter().filter(|n| texts_for(3).contains_key(*n)).collect()
}

/// The FMI 3.0 texts of a model (modelDescription.xml, instantiation token, documentation).
pub fn texts3_of(model: &str) -> &'static ModelTexts {
    texts_for(3).get(model).unwrap_or_else(|| panic!("no FMI 3.0 model {model}"))
}

pub fn token(model: &str) -> &'static str {
    &texts3_of(model).guid
}

/// The FMI 3.0 value reference of variable `name`, read from the FMI 3.0 modelDescription.xml.
pub fn vr3(model: &str, name: &str) -> u32 {
    vr_in(model, &texts3_of(model).xml, name)
}

/// The value references of the `<Float64>` variables of a model other than `time`, in order.
pub fn float64_vrs(model: &str) -> Vec<u32> {
    let xml = &texts3_of(model).xml;
    let mut out = Vec::new();
    for part in xml.split("<Float64 name=\"").skip(1) {
        if part.starts_with("time\"") {
            continue;
        }
        let key = "valueReference=\"";
        let i = part.find(key).unwrap() + key.len();
        let j = part[i..].find('"').unwrap() + i;
        out.push(part[i..j].parse().unwrap());
    }
    out
}

/// The FMI 3.0 .fmu of a model, written once per test process into
/// `<temp dir>/fivebar-fmu-test-<pid>/fmi3/`.
pub fn fmu3_file(model: &str) -> PathBuf {
    fmu_file_of(model, texts3_of(model))
}

// ---------------------------------------------------------------------------------------------
// Raw binding.
// ---------------------------------------------------------------------------------------------

pub type Inst = *mut c_void;
type LogFn = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

/// fmi3LogMessageCallback: records into the Log behind `env` (the instanceEnvironment).
///
/// # Safety
/// `env` is NULL or a `Log` that outlives the instance; `category` and `message` are NULL or
/// NUL-terminated strings (the FMU calls it so).
pub unsafe extern "C" fn record3(env: *mut c_void, status: c_int, category: *const c_char, message: *const c_char) {
    let s =
        |p: *const c_char| if p.is_null() { String::new() } else { CStr::from_ptr(p).to_string_lossy().into_owned() };
    if env.is_null() {
        return;
    }
    let log = &*(env as *const Log);
    log.entries.lock().unwrap().push(crate::fmu::Entry {
        instance: String::new(),
        status,
        category: s(category),
        message: s(message).replace("##", "#"),
        raw: s(message),
    });
}

type Vr = u32;
raw_api! {
    /// The fmi3* functions of one library.
    Api3 {
        get_version: b"fmi3GetVersion": unsafe extern "C" fn() -> *const c_char,
        set_debug_logging: b"fmi3SetDebugLogging": unsafe extern "C" fn(Inst, bool, usize, *const *const c_char) -> c_int,
        instantiate_me: b"fmi3InstantiateModelExchange": unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, bool, bool, *mut c_void, Option<LogFn>) -> Inst,
        instantiate_cs: b"fmi3InstantiateCoSimulation": unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, bool, bool, bool, bool, *const Vr, usize, *mut c_void, Option<LogFn>, *const c_void) -> Inst,
        free_instance: b"fmi3FreeInstance": unsafe extern "C" fn(Inst),
        enter_initialization_mode: b"fmi3EnterInitializationMode": unsafe extern "C" fn(Inst, bool, f64, f64, bool, f64) -> c_int,
        exit_initialization_mode: b"fmi3ExitInitializationMode": unsafe extern "C" fn(Inst) -> c_int,
        enter_event_mode: b"fmi3EnterEventMode": unsafe extern "C" fn(Inst) -> c_int,
        enter_step_mode: b"fmi3EnterStepMode": unsafe extern "C" fn(Inst) -> c_int,
        enter_configuration_mode: b"fmi3EnterConfigurationMode": unsafe extern "C" fn(Inst) -> c_int,
        get_directional_derivative: b"fmi3GetDirectionalDerivative": unsafe extern "C" fn(Inst, *const Vr, usize, *const Vr, usize, *const f64, usize, *mut f64, usize) -> c_int,
        terminate: b"fmi3Terminate": unsafe extern "C" fn(Inst) -> c_int,
        reset: b"fmi3Reset": unsafe extern "C" fn(Inst) -> c_int,
        get_float64: b"fmi3GetFloat64": unsafe extern "C" fn(Inst, *const Vr, usize, *mut f64, usize) -> c_int,
        set_float64: b"fmi3SetFloat64": unsafe extern "C" fn(Inst, *const Vr, usize, *const f64, usize) -> c_int,
        get_int32: b"fmi3GetInt32": unsafe extern "C" fn(Inst, *const Vr, usize, *mut i32, usize) -> c_int,
        get_int64: b"fmi3GetInt64": unsafe extern "C" fn(Inst, *const Vr, usize, *mut i64, usize) -> c_int,
        set_int64: b"fmi3SetInt64": unsafe extern "C" fn(Inst, *const Vr, usize, *const i64, usize) -> c_int,
        get_boolean: b"fmi3GetBoolean": unsafe extern "C" fn(Inst, *const Vr, usize, *mut bool, usize) -> c_int,
        set_boolean: b"fmi3SetBoolean": unsafe extern "C" fn(Inst, *const Vr, usize, *const bool, usize) -> c_int,
        get_uint16: b"fmi3GetUInt16": unsafe extern "C" fn(Inst, *const Vr, usize, *mut u16, usize) -> c_int,
        get_fmu_state: b"fmi3GetFMUState": unsafe extern "C" fn(Inst, *mut *mut c_void) -> c_int,
        set_fmu_state: b"fmi3SetFMUState": unsafe extern "C" fn(Inst, *mut c_void) -> c_int,
        free_fmu_state: b"fmi3FreeFMUState": unsafe extern "C" fn(Inst, *mut *mut c_void) -> c_int,
        serialized_fmu_state_size: b"fmi3SerializedFMUStateSize": unsafe extern "C" fn(Inst, *mut c_void, *mut usize) -> c_int,
        serialize_fmu_state: b"fmi3SerializeFMUState": unsafe extern "C" fn(Inst, *mut c_void, *mut u8, usize) -> c_int,
        deserialize_fmu_state: b"fmi3DeserializeFMUState": unsafe extern "C" fn(Inst, *const u8, usize, *mut *mut c_void) -> c_int,
        do_step: b"fmi3DoStep": unsafe extern "C" fn(Inst, f64, f64, bool, *mut bool, *mut bool, *mut bool, *mut f64) -> c_int,
        set_time: b"fmi3SetTime": unsafe extern "C" fn(Inst, f64) -> c_int,
        get_clock: b"fmi3GetClock": unsafe extern "C" fn(Inst, *const Vr, usize, *mut bool) -> c_int,
        set_string: b"fmi3SetString": unsafe extern "C" fn(Inst, *const Vr, usize, *const *const c_char, usize) -> c_int,
        get_binary: b"fmi3GetBinary": unsafe extern "C" fn(Inst, *const Vr, usize, *mut usize, *mut *const u8, usize) -> c_int,
        set_clock: b"fmi3SetClock": unsafe extern "C" fn(Inst, *const Vr, usize, *const bool) -> c_int,
        get_adjoint_derivative: b"fmi3GetAdjointDerivative": unsafe extern "C" fn(Inst, *const Vr, usize, *const Vr, usize, *const f64, usize, *mut f64, usize) -> c_int,
        get_output_derivatives: b"fmi3GetOutputDerivatives": unsafe extern "C" fn(Inst, *const Vr, usize, *const i32, *mut f64, usize) -> c_int,
        get_number_of_variable_dependencies: b"fmi3GetNumberOfVariableDependencies": unsafe extern "C" fn(Inst, Vr, *mut usize) -> c_int,
        exit_configuration_mode: b"fmi3ExitConfigurationMode": unsafe extern "C" fn(Inst) -> c_int,
        evaluate_discrete_states: b"fmi3EvaluateDiscreteStates": unsafe extern "C" fn(Inst) -> c_int,
        get_interval_decimal: b"fmi3GetIntervalDecimal": unsafe extern "C" fn(Inst, *const Vr, usize, *mut f64, *mut c_int) -> c_int,
        set_interval_decimal: b"fmi3SetIntervalDecimal": unsafe extern "C" fn(Inst, *const Vr, usize, *const f64) -> c_int,
        activate_model_partition: b"fmi3ActivateModelPartition": unsafe extern "C" fn(Inst, Vr, f64) -> c_int,
        update_discrete_states: b"fmi3UpdateDiscreteStates": unsafe extern "C" fn(Inst, *mut bool, *mut bool, *mut bool, *mut bool, *mut bool, *mut f64) -> c_int,
        enter_continuous_time_mode: b"fmi3EnterContinuousTimeMode": unsafe extern "C" fn(Inst) -> c_int,
        completed_integrator_step: b"fmi3CompletedIntegratorStep": unsafe extern "C" fn(Inst, bool, *mut bool, *mut bool) -> c_int,
        set_continuous_states: b"fmi3SetContinuousStates": unsafe extern "C" fn(Inst, *const f64, usize) -> c_int,
        get_continuous_states: b"fmi3GetContinuousStates": unsafe extern "C" fn(Inst, *mut f64, usize) -> c_int,
        get_continuous_state_derivatives: b"fmi3GetContinuousStateDerivatives": unsafe extern "C" fn(Inst, *mut f64, usize) -> c_int,
        get_event_indicators: b"fmi3GetEventIndicators": unsafe extern "C" fn(Inst, *mut f64, usize) -> c_int,
        get_nominals_of_continuous_states: b"fmi3GetNominalsOfContinuousStates": unsafe extern "C" fn(Inst, *mut f64, usize) -> c_int,
        get_number_of_continuous_states: b"fmi3GetNumberOfContinuousStates": unsafe extern "C" fn(Inst, *mut usize) -> c_int,
        get_number_of_event_indicators: b"fmi3GetNumberOfEventIndicators": unsafe extern "C" fn(Inst, *mut usize) -> c_int,
    }
}

/// The raw FMI 3.0 API of the library serving `model` (each library loaded once per process).
pub fn api3(model: &str) -> &'static Api3 {
    static APIS: OnceLock<HashMap<&'static str, Api3>> = OnceLock::new();
    let apis = APIS
        .get_or_init(|| manifest().libraries().into_iter().map(|(l, _)| (l, Api3::load(&lib_dir().join(l)))).collect());
    &apis[lib_of(model)]
}

/// The outputs of fmi3DoStep besides its status.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    pub event_handling_needed: bool,
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

/// An FMI 3.0 co-simulation instance created through the raw API, with its own message log
/// (the instanceEnvironment); freed on drop.
pub struct Instance3 {
    pub model: String,
    pub api: &'static Api3,
    pub c: Inst,
    pub log: Box<Log>,
}

unsafe impl Send for Instance3 {}

impl Instance3 {
    /// Instantiates `model` for co-simulation with its token and a recording logger.
    pub fn new(model: &str, name: &str) -> Instance3 {
        Self::try_new(model, name, token(model), false, false)
            .unwrap_or_else(|log| panic!("instantiate {model}: {}", log.all()))
    }

    /// fmi3InstantiateCoSimulation with the given token, the status categories logged and the
    /// debug categories (logEvents, logAll) only with `debug` (instantiated with loggingOn =
    /// true, then logEvents and logAll switched off unless `debug`); on NULL returns the log.
    pub fn try_new(
        model: &str,
        name: &str,
        token: &str,
        debug: bool,
        event_mode_used: bool,
    ) -> Result<Instance3, Box<Log>> {
        let i = Self::try_new_logging(model, name, token, true, event_mode_used)?;
        if !debug {
            i.quiet_debug();
        }
        Ok(i)
    }

    /// Switches the debug categories logEvents and logAll off and clears the log.
    pub fn quiet_debug(&self) {
        let cats = [c"logEvents".as_ptr(), c"logAll".as_ptr()];
        assert_eq!(unsafe { (self.api.set_debug_logging)(self.c, false, 2, cats.as_ptr()) }, OK);
        self.log.clear();
    }

    /// fmi3InstantiateCoSimulation with `logging_on` as the FMI loggingOn (false: no message).
    pub fn try_new_logging(
        model: &str,
        name: &str,
        token: &str,
        logging_on: bool,
        event_mode_used: bool,
    ) -> Result<Instance3, Box<Log>> {
        let api = api3(model);
        let log = Box::<Log>::default();
        let n = CString::new(name).unwrap();
        let t = CString::new(token).unwrap();
        let env = &*log as *const Log as *mut c_void;
        let c = unsafe {
            (api.instantiate_cs)(
                n.as_ptr(),
                t.as_ptr(),
                std::ptr::null(),
                false,
                logging_on,
                event_mode_used,
                false,
                std::ptr::null(),
                0,
                env,
                Some(record3),
                std::ptr::null(),
            )
        };
        if c.is_null() {
            return Err(log);
        }
        Ok(Instance3 { model: model.to_string(), api, c, log })
    }

    /// fmi3InstantiateModelExchange with the model's token and a recording logger, the status
    /// categories on and the debug ones off: the instance (NULL for a co-simulation-only FMU) and
    /// the log.
    pub fn try_model_exchange(model: &str) -> (Inst, Box<Log>) {
        let (c, log) = Self::try_model_exchange_logging(model, true);
        if !c.is_null() {
            let cats = [c"logEvents".as_ptr(), c"logAll".as_ptr()];
            assert_eq!(unsafe { (api3(model).set_debug_logging)(c, false, 2, cats.as_ptr()) }, OK);
            log.clear();
        }
        (c, log)
    }

    /// fmi3InstantiateModelExchange with `logging_on` as the FMI loggingOn.
    pub fn try_model_exchange_logging(model: &str, logging_on: bool) -> (Inst, Box<Log>) {
        let api = api3(model);
        let log = Box::<Log>::default();
        let n = CString::new("me").unwrap();
        let t = CString::new(token(model)).unwrap();
        let env = &*log as *const Log as *mut c_void;
        let c = unsafe {
            (api.instantiate_me)(n.as_ptr(), t.as_ptr(), std::ptr::null(), false, logging_on, env, Some(record3))
        };
        (c, log)
    }

    pub fn vr(&self, name: &str) -> u32 {
        vr3(&self.model, name)
    }
    pub fn enter_init(&self, start: f64) -> c_int {
        unsafe { (self.api.enter_initialization_mode)(self.c, false, 0.0, start, false, 0.0) }
    }
    pub fn exit_init(&self) -> c_int {
        unsafe { (self.api.exit_initialization_mode)(self.c) }
    }
    /// Enter and exit initialization at t = 0; panics with the log if either fails.
    pub fn init(&self) {
        assert_eq!(self.enter_init(0.0), OK, "{}", self.log.all());
        assert_eq!(self.exit_init(), OK, "{}", self.log.all());
    }
    pub fn set_reals(&self, names: &[&str], values: &[f64]) -> c_int {
        let vrs: Vec<u32> = names.iter().map(|n| self.vr(n)).collect();
        unsafe { (self.api.set_float64)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr(), values.len()) }
    }
    pub fn set_real(&self, name: &str, value: f64) -> c_int {
        self.set_reals(&[name], &[value])
    }
    pub fn set_enum(&self, name: &str, value: i64) -> c_int {
        let vr = [self.vr(name)];
        unsafe { (self.api.set_int64)(self.c, vr.as_ptr(), 1, &value, 1) }
    }
    pub fn get_enum(&self, name: &str) -> (c_int, i64) {
        let vr = [self.vr(name)];
        let mut v = -1i64;
        let s = unsafe { (self.api.get_int64)(self.c, vr.as_ptr(), 1, &mut v, 1) };
        (s, v)
    }
    pub fn set_boolean(&self, name: &str, value: bool) -> c_int {
        let vr = [self.vr(name)];
        unsafe { (self.api.set_boolean)(self.c, vr.as_ptr(), 1, &value, 1) }
    }
    pub fn get_vrs(&self, vrs: &[u32]) -> (c_int, Vec<f64>) {
        let mut v = vec![f64::NAN; vrs.len()];
        let s = unsafe { (self.api.get_float64)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr(), v.len()) };
        (s, v)
    }
    /// Gets Float64 values by name, panicking with the log unless fmi3OK.
    pub fn reals(&self, names: &[&str]) -> Vec<f64> {
        let vrs: Vec<u32> = names.iter().map(|n| self.vr(n)).collect();
        let (s, v) = self.get_vrs(&vrs);
        assert_eq!(s, OK, "fmi3GetFloat64 {names:?}: {}", self.log.all());
        v
    }
    pub fn real(&self, name: &str) -> f64 {
        self.reals(&[name])[0]
    }
    /// Every Float64 variable but time (value references 0..n: the FMI 2.0 Real ones), as bits.
    pub fn all_real_bits(&self) -> Vec<u64> {
        let vrs = float64_vrs(&self.model);
        let (s, v) = self.get_vrs(&vrs);
        assert_eq!(s, OK, "{}", self.log.all());
        v.iter().map(|x| x.to_bits()).collect()
    }
    pub fn step_info(&self, t: f64, h: f64) -> (c_int, StepInfo) {
        let mut i = StepInfo { last_successful_time: f64::NAN, ..Default::default() };
        let s = unsafe {
            (self.api.do_step)(
                self.c,
                t,
                h,
                true,
                &mut i.event_handling_needed,
                &mut i.terminate_simulation,
                &mut i.early_return,
                &mut i.last_successful_time,
            )
        };
        (s, i)
    }
    pub fn step(&self, t: f64, h: f64) -> c_int {
        self.step_info(t, h).0
    }
    pub fn terminate(&self) -> c_int {
        unsafe { (self.api.terminate)(self.c) }
    }
    pub fn reset(&self) -> c_int {
        unsafe { (self.api.reset)(self.c) }
    }
    /// `fivebar_fmi3_last_message`: the status and reason of the last call that did not return OK.
    pub fn last_message(&self) -> (c_int, String) {
        crate::fmu::last_message_of(&lib_path(&self.model), b"fivebar_fmi3_last_message", self.c)
    }
    pub fn get_state(&self) -> (c_int, *mut c_void) {
        let mut s = std::ptr::null_mut();
        let st = unsafe { (self.api.get_fmu_state)(self.c, &mut s) };
        (st, s)
    }
    pub fn set_state(&self, s: *mut c_void) -> c_int {
        unsafe { (self.api.set_fmu_state)(self.c, s) }
    }
    pub fn free_state(&self, s: &mut *mut c_void) -> c_int {
        unsafe { (self.api.free_fmu_state)(self.c, s) }
    }
    /// The serialized bytes of FMU state `s`.
    pub fn serialize(&self, s: *mut c_void) -> Vec<u8> {
        let mut n = 0usize;
        assert_eq!(unsafe { (self.api.serialized_fmu_state_size)(self.c, s, &mut n) }, OK, "{}", self.log.all());
        let mut b = vec![0u8; n];
        assert_eq!(unsafe { (self.api.serialize_fmu_state)(self.c, s, b.as_mut_ptr(), n) }, OK, "{}", self.log.all());
        b
    }
    pub fn deserialize(&self, bytes: &[u8]) -> (c_int, *mut c_void) {
        let mut s = std::ptr::null_mut();
        let st = unsafe { (self.api.deserialize_fmu_state)(self.c, bytes.as_ptr(), bytes.len(), &mut s) };
        (st, s)
    }
    /// The messages logged with status Warning or worse.
    pub fn problems(&self) -> String {
        self.log.problems(|e| e.message.clone())
    }
}

impl Drop for Instance3 {
    fn drop(&mut self) {
        unsafe { (self.api.free_instance)(self.c) }
    }
}

/// Asserts that `status` is fmi3Error or fmi3Discard and that the log says every word of `words`.
pub fn assert_fails3(i: &Instance3, status: c_int, words: &[&str]) {
    assert!(status > crate::fmu::WARNING, "expected a failure, got {status}: {}", i.log.all());
    let p = i.problems();
    for w in words {
        assert!(p.contains(w), "log lacks {w:?}:\n{p}");
    }
    assert!(!p.contains("fmi2"), "an FMI 3.0 message names an FMI 2.0 function:\n{p}");
    if status == crate::fmu::ERROR {
        assert_terminated(i);
    }
}

/// Asserts that the instance is in Terminated (FMI 3.0 section 2.3.1: "If any function called in
/// super state FMUStateSettable returns fmi3Error, the FMU enters state Terminated"):
/// fmi3ExitInitializationMode, allowed in initializationMode only, is refused naming the state.
/// The probe's messages are removed from the log.
#[track_caller]
pub fn assert_terminated(i: &Instance3) {
    assert_probe_refused(
        &i.log,
        || i.exit_init(),
        "fmi3ExitInitializationMode: not allowed in state terminated",
        "after fmi3Error the instance is not in Terminated",
    );
}

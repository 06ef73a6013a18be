//! Test support for the FMUs: where the built libraries are, .fmu files for importers, and a raw
//! FMI 2.0 binding (libloading) whose logger records every message per instance.
//!
//! The FMUs and the libraries that serve them are those of the workspace manifest `fmus.toml`
//! (read through `fmu_packaging::Manifest`): cdylibs that cargo builds for the workspace members
//! `fmu-plant` and `fmu-controller` (this crate depends on both so that they are built before the
//! tests run, e.g. by `cargo test --workspace --release`). They are looked up in
//! `$FIVEBAR_FMU_LIB_DIR`, else next to the running test executable (`<target>/<profile>/deps/`,
//! then `<target>/<profile>/`; this honours `CARGO_TARGET_DIR`).

// The helpers pass FMU state pointers through to the FMU, which checks them.
#![allow(clippy::not_unsafe_ptr_arg_deref)]

use std::collections::{BTreeMap, HashMap};
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

pub use fmu_packaging::{Manifest, ModelTexts, Role};

/// The workspace manifest `fmus.toml`.
pub fn manifest() -> &'static Manifest {
    Manifest::workspace().unwrap_or_else(|e| panic!("{e}"))
}

/// Every FMU of the project, in manifest order.
pub fn all() -> Vec<&'static str> {
    manifest().names()
}

/// The controller FMUs, in manifest order.
pub fn controllers() -> Vec<&'static str> {
    manifest().with_role(Role::Controller).into_iter().map(|f| f.name.as_str()).collect()
}

/// The library file of a model.
pub fn lib_of(model: &str) -> &'static str {
    &manifest().get(model).unwrap_or_else(|| panic!("{model} is not in fmus.toml (have {:?})", all())).library
}

/// The library files of the manifest, in order of first appearance.
fn libraries() -> Vec<&'static str> {
    manifest().libraries().into_iter().map(|(l, _)| l).collect()
}

pub const OK: c_int = 0;
pub const WARNING: c_int = 1;
pub const DISCARD: c_int = 2;
pub const ERROR: c_int = 3;
pub const CO_SIMULATION: c_int = 1;
pub const MODEL_EXCHANGE: c_int = 0;

/// The directory of the FMU libraries (see the module documentation).
pub fn lib_dir() -> PathBuf {
    if let Ok(d) = std::env::var("FIVEBAR_FMU_LIB_DIR") {
        return PathBuf::from(d);
    }
    let exe = std::env::current_exe().expect("current_exe");
    // The test binary is <target>/<profile>/deps/<name>; cargo builds the cdylibs of this crate's
    // dependencies fmu-plant and fmu-controller into the same deps/ directory (and uplifts them
    // to <target>/<profile>/ when they are built as workspace members).
    let deps = exe.parent().expect("deps directory").to_path_buf();
    let candidates = [deps.clone(), deps.parent().expect("profile directory").to_path_buf()];
    for d in &candidates {
        if libraries().iter().all(|l| d.join(l).exists()) {
            return d.clone();
        }
    }
    panic!(
        "{:?} not found in {} or {}: build the workspace (cargo test --workspace [--release]) or set FIVEBAR_FMU_LIB_DIR",
        libraries(),
        candidates[0].display(),
        candidates[1].display()
    );
}

pub fn lib_path(model: &str) -> PathBuf {
    lib_dir().join(lib_of(model))
}

/// The texts of the models built for FMI version `fmi` (2 or 3), by model identifier, asked from
/// their libraries as packaging does (once per process and version).
pub(crate) fn texts_for(fmi: u8) -> &'static HashMap<String, ModelTexts> {
    static T: [OnceLock<HashMap<String, ModelTexts>>; 2] = [OnceLock::new(), OnceLock::new()];
    T[usize::from(fmi - 2)].get_or_init(|| {
        let mut m = HashMap::new();
        for (lib, names) in manifest().libraries() {
            for t in
                fmu_packaging::models_as_listed_for(&lib_dir().join(lib), &names, fmi).unwrap_or_else(|e| panic!("{e}"))
            {
                m.insert(t.identifier.clone(), t);
            }
        }
        m
    })
}

/// modelIdentifier, GUID, modelDescription.xml and documentation of a model, asked from its library.
pub fn texts_of(model: &str) -> &'static ModelTexts {
    texts_for(2).get(model).unwrap_or_else(|| panic!("no model {model}"))
}

pub fn guid(model: &str) -> &'static str {
    &texts_of(model).guid
}

/// The value reference of variable `name` in `xml`, the modelDescription.xml (either version) of
/// `model`.
pub(crate) fn vr_in(model: &str, xml: &str, name: &str) -> u32 {
    let key = format!("name=\"{}\" valueReference=\"", name.replace('&', "&amp;"));
    let i = xml.find(&key).unwrap_or_else(|| panic!("{model} has no variable {name}")) + key.len();
    let j = xml[i..].find('"').unwrap() + i;
    xml[i..j].parse().unwrap()
}

/// The value reference of variable `name` of `model`, read from its modelDescription.xml.
pub fn vr(model: &str, name: &str) -> u32 {
    vr_in(model, &texts_of(model).xml, name)
}

/// Number of Real variables of a model (their value references are 0..n).
pub fn n_reals(model: &str) -> usize {
    texts_of(model).xml.matches("<Real").count()
}

/// The first input of a model: the plant's tau1, the motors' Va1, a controller's q1.
pub fn first_input(model: &str) -> &'static str {
    match model {
        "ParallelRobot" => "tau1",
        "DCMotors" => "Va1",
        _ => "q1",
    }
}

/// Parameter values within their ranges that make initialization fail (the way into the error
/// state).
pub fn failing_init(model: &str) -> (&'static str, f64) {
    match model {
        "ParallelRobot" => ("c", 2.0),
        "DCMotors" => ("v_minus1", 1.0),
        _ => ("circle_r", 0.6),
    }
}

/// The .fmu file of a model for importers, written once per test process into
/// `<temp dir>/fivebar-fmu-test-<pid>/`.
pub fn fmu_file(model: &str) -> PathBuf {
    fmu_file_of(model, texts_of(model))
}

/// The .fmu file of `model` with the texts `texts` (either FMI version), written once per test
/// process into `<temp dir>/fivebar-fmu-test-<pid>/` in packaging's layout (FMI 3.0 in `fmi3/`).
pub(crate) fn fmu_file_of(model: &str, texts: &ModelTexts) -> PathBuf {
    static WRITTEN: Mutex<BTreeMap<(u8, String), PathBuf>> = Mutex::new(BTreeMap::new());
    let mut written = WRITTEN.lock().unwrap();
    let path = written.entry((texts.fmi, model.to_string())).or_insert_with(|| {
        let dir = std::env::temp_dir().join(format!("fivebar-fmu-test-{}", std::process::id()));
        let so = std::fs::read(lib_path(model)).expect("read library");
        fmu_packaging::write_fmu(&dir, &so, texts).expect("write fmu")
    });
    path.clone()
}

// ---------------------------------------------------------------------------------------------
// Raw binding.
// ---------------------------------------------------------------------------------------------

pub type Component = *mut c_void;
type LoggerFn = unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<LoggerFn>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub component_environment: *mut c_void,
}

/// One logged message.
#[derive(Clone, Debug)]
pub struct Entry {
    pub instance: String,
    pub status: c_int,
    pub category: String,
    /// The message as plain text ('%%' and '##' unescaped).
    pub message: String,
    /// The message as the FMU passed it.
    pub raw: String,
}

/// A message store, passed as the componentEnvironment.
#[derive(Default)]
pub struct Log {
    pub entries: Mutex<Vec<Entry>>,
}

impl Log {
    /// Every entry as "[status category] message", one a line.
    pub fn all(&self) -> String {
        self.lines(|_| true, |e| format!("[{} {}] {}", e.status, e.category, e.message))
    }
    /// The entries logged with status Warning or worse, each as `show` writes it, one a line.
    pub fn problems(&self, show: impl Fn(&Entry) -> String) -> String {
        self.lines(|e| e.status >= WARNING, show)
    }
    fn lines(&self, keep: impl Fn(&Entry) -> bool, show: impl Fn(&Entry) -> String) -> String {
        self.entries.lock().unwrap().iter().filter(|e| keep(e)).map(show).collect::<Vec<_>>().join("\n")
    }
    pub fn len(&self) -> usize {
        self.entries.lock().unwrap().len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn clear(&self) {
        self.entries.lock().unwrap().clear();
    }
}

/// The FMU passes its message as the format string with '%' doubled and no varargs, so this
/// logger reads the five fixed arguments only. (Called through the variadic fmi2CallbackLogger
/// type: on the System V ABIs a non-variadic callee receives the fixed arguments unchanged.)
unsafe extern "C" fn record(
    env: *mut c_void,
    name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let s =
        |p: *const c_char| if p.is_null() { String::new() } else { CStr::from_ptr(p).to_string_lossy().into_owned() };
    if env.is_null() {
        return;
    }
    let log = &*(env as *const Log);
    log.entries.lock().unwrap().push(Entry {
        instance: s(name),
        status,
        category: s(category),
        message: s(message).replace("%%", "%").replace("##", "#"),
        raw: s(message),
    });
}

pub fn recording_logger() -> LoggerFn {
    unsafe {
        std::mem::transmute::<
            unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char),
            LoggerFn,
        >(record)
    }
}

/// Declares the struct `$api` of the functions `$field` (symbol `$sym`, type `$ty`) of one library,
/// with `load`, which looks them all up (the raw bindings of both FMI versions).
macro_rules! raw_api {
    ($(#[$doc:meta])* $api:ident { $($field:ident : $sym:literal : $ty:ty),* $(,)? }) => {
        $(#[$doc])*
        pub struct $api {
            _lib: libloading::Library,
            $(pub $field: $ty,)*
        }
        impl $api {
            /// Loads the functions of the library at `path`.
            pub fn load(path: &std::path::Path) -> $api {
                unsafe {
                    let lib = libloading::Library::new(path).unwrap_or_else(|e| panic!("load {}: {e}", path.display()));
                    $(let $field: $ty = *lib.get::<$ty>($sym).unwrap_or_else(|e| panic!("{}: {e}", stringify!($sym)));)*
                    $api { _lib: lib, $($field,)* }
                }
            }
        }
    };
}
pub(crate) use raw_api;

type Vr = c_uint;
raw_api! {
    /// The fmi2* functions of one library.
    Api {
        get_types_platform: b"fmi2GetTypesPlatform": unsafe extern "C" fn() -> *const c_char,
        get_version: b"fmi2GetVersion": unsafe extern "C" fn() -> *const c_char,
        set_debug_logging: b"fmi2SetDebugLogging": unsafe extern "C" fn(Component, c_int, usize, *const *const c_char) -> c_int,
        instantiate: b"fmi2Instantiate": unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, c_int, c_int) -> Component,
        free_instance: b"fmi2FreeInstance": unsafe extern "C" fn(Component),
        setup_experiment: b"fmi2SetupExperiment": unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> c_int,
        enter_initialization_mode: b"fmi2EnterInitializationMode": unsafe extern "C" fn(Component) -> c_int,
        exit_initialization_mode: b"fmi2ExitInitializationMode": unsafe extern "C" fn(Component) -> c_int,
        terminate: b"fmi2Terminate": unsafe extern "C" fn(Component) -> c_int,
        reset: b"fmi2Reset": unsafe extern "C" fn(Component) -> c_int,
        get_real: b"fmi2GetReal": unsafe extern "C" fn(Component, *const Vr, usize, *mut f64) -> c_int,
        get_integer: b"fmi2GetInteger": unsafe extern "C" fn(Component, *const Vr, usize, *mut c_int) -> c_int,
        get_boolean: b"fmi2GetBoolean": unsafe extern "C" fn(Component, *const Vr, usize, *mut c_int) -> c_int,
        get_string: b"fmi2GetString": unsafe extern "C" fn(Component, *const Vr, usize, *mut *const c_char) -> c_int,
        set_real: b"fmi2SetReal": unsafe extern "C" fn(Component, *const Vr, usize, *const f64) -> c_int,
        set_integer: b"fmi2SetInteger": unsafe extern "C" fn(Component, *const Vr, usize, *const c_int) -> c_int,
        set_boolean: b"fmi2SetBoolean": unsafe extern "C" fn(Component, *const Vr, usize, *const c_int) -> c_int,
        set_string: b"fmi2SetString": unsafe extern "C" fn(Component, *const Vr, usize, *const *const c_char) -> c_int,
        get_fmu_state: b"fmi2GetFMUstate": unsafe extern "C" fn(Component, *mut *mut c_void) -> c_int,
        set_fmu_state: b"fmi2SetFMUstate": unsafe extern "C" fn(Component, *mut c_void) -> c_int,
        free_fmu_state: b"fmi2FreeFMUstate": unsafe extern "C" fn(Component, *mut *mut c_void) -> c_int,
        serialized_fmu_state_size: b"fmi2SerializedFMUstateSize": unsafe extern "C" fn(Component, *mut c_void, *mut usize) -> c_int,
        serialize_fmu_state: b"fmi2SerializeFMUstate": unsafe extern "C" fn(Component, *mut c_void, *mut c_char, usize) -> c_int,
        deserialize_fmu_state: b"fmi2DeSerializeFMUstate": unsafe extern "C" fn(Component, *const c_char, usize, *mut *mut c_void) -> c_int,
        get_directional_derivative: b"fmi2GetDirectionalDerivative": unsafe extern "C" fn(Component, *const Vr, usize, *const Vr, usize, *const f64, *mut f64) -> c_int,
        set_real_input_derivatives: b"fmi2SetRealInputDerivatives": unsafe extern "C" fn(Component, *const Vr, usize, *const c_int, *const f64) -> c_int,
        get_real_output_derivatives: b"fmi2GetRealOutputDerivatives": unsafe extern "C" fn(Component, *const Vr, usize, *const c_int, *mut f64) -> c_int,
        do_step: b"fmi2DoStep": unsafe extern "C" fn(Component, f64, f64, c_int) -> c_int,
        cancel_step: b"fmi2CancelStep": unsafe extern "C" fn(Component) -> c_int,
        get_status: b"fmi2GetStatus": unsafe extern "C" fn(Component, c_int, *mut c_int) -> c_int,
        get_real_status: b"fmi2GetRealStatus": unsafe extern "C" fn(Component, c_int, *mut f64) -> c_int,
        get_integer_status: b"fmi2GetIntegerStatus": unsafe extern "C" fn(Component, c_int, *mut c_int) -> c_int,
        get_boolean_status: b"fmi2GetBooleanStatus": unsafe extern "C" fn(Component, c_int, *mut c_int) -> c_int,
        get_string_status: b"fmi2GetStringStatus": unsafe extern "C" fn(Component, c_int, *mut *const c_char) -> c_int,
        enter_event_mode: b"fmi2EnterEventMode": unsafe extern "C" fn(Component) -> c_int,
        new_discrete_states: b"fmi2NewDiscreteStates": unsafe extern "C" fn(Component, *mut EventInfo2) -> c_int,
        enter_continuous_time_mode: b"fmi2EnterContinuousTimeMode": unsafe extern "C" fn(Component) -> c_int,
        completed_integrator_step: b"fmi2CompletedIntegratorStep": unsafe extern "C" fn(Component, c_int, *mut c_int, *mut c_int) -> c_int,
        set_time: b"fmi2SetTime": unsafe extern "C" fn(Component, f64) -> c_int,
        set_continuous_states: b"fmi2SetContinuousStates": unsafe extern "C" fn(Component, *const f64, usize) -> c_int,
        get_derivatives: b"fmi2GetDerivatives": unsafe extern "C" fn(Component, *mut f64, usize) -> c_int,
        get_event_indicators: b"fmi2GetEventIndicators": unsafe extern "C" fn(Component, *mut f64, usize) -> c_int,
        get_continuous_states: b"fmi2GetContinuousStates": unsafe extern "C" fn(Component, *mut f64, usize) -> c_int,
        get_nominals_of_continuous_states: b"fmi2GetNominalsOfContinuousStates": unsafe extern "C" fn(Component, *mut f64, usize) -> c_int,
    }
}

/// fmi2EventInfo.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct EventInfo2 {
    pub new_discrete_states_needed: c_int,
    pub terminate_simulation: c_int,
    pub nominals_of_continuous_states_changed: c_int,
    pub values_of_continuous_states_changed: c_int,
    pub next_event_time_defined: c_int,
    pub next_event_time: f64,
}

/// `fivebar_fmiN_last_message` (`symbol`) of the library at `path` for instance `c`.
pub fn last_message_of(path: &std::path::Path, symbol: &[u8], c: *mut c_void) -> (c_int, String) {
    type F = unsafe extern "C" fn(*mut c_void, *mut c_int) -> *const c_char;
    static LIBS: Mutex<Vec<(PathBuf, &'static libloading::Library)>> = Mutex::new(Vec::new());
    let lib = {
        let mut libs = LIBS.lock().unwrap();
        match libs.iter().find(|(p, _)| p == path) {
            Some((_, l)) => *l,
            None => {
                let l: &'static libloading::Library =
                    Box::leak(Box::new(unsafe { libloading::Library::new(path).unwrap() }));
                libs.push((path.to_path_buf(), l));
                l
            }
        }
    };
    unsafe {
        let f: libloading::Symbol<F> = lib.get(symbol).expect("fivebar_fmiN_last_message");
        let mut st: c_int = -1;
        let p = f(c, &mut st);
        assert!(!p.is_null(), "no last message for a live instance");
        (st, CStr::from_ptr(p).to_string_lossy().into_owned())
    }
}

/// The raw API of the library serving `model` (each library loaded once per process).
pub fn api(model: &str) -> &'static Api {
    static APIS: OnceLock<HashMap<&'static str, Api>> = OnceLock::new();
    let apis = APIS.get_or_init(|| libraries().into_iter().map(|l| (l, Api::load(&lib_dir().join(l)))).collect());
    &apis[lib_of(model)]
}

/// An instance created through the raw API, with its own message log; freed on drop.
pub struct Instance {
    pub model: String,
    pub api: &'static Api,
    pub c: Component,
    pub log: Box<Log>,
    _callbacks: Box<CallbackFunctions>,
}

// FMI allows moving an instance between threads (one thread at a time).
unsafe impl Send for Instance {}

impl Instance {
    /// Instantiates `model` with its GUID, co-simulation, a recording logger.
    pub fn new(model: &str, name: &str) -> Instance {
        Self::try_new(model, name, guid(model), CO_SIMULATION, false)
            .unwrap_or_else(|(log, _)| panic!("instantiate {model}: {}", log.all()))
    }

    /// Instantiates with the given GUID and type, with the status categories (warnings, discards,
    /// errors) logged and the debug categories (logEvents, logAll) only with `debug`: instantiated
    /// with loggingOn = true, then logEvents and logAll switched off unless `debug`. On NULL
    /// returns the log and the callbacks.
    pub fn try_new(
        model: &str,
        name: &str,
        guid: &str,
        fmu_type: c_int,
        debug: bool,
    ) -> Result<Instance, (Box<Log>, ())> {
        let i = Self::try_new_logging(model, name, guid, fmu_type, true)?;
        if !debug {
            let cats = [c"logEvents".as_ptr(), c"logAll".as_ptr()];
            assert_eq!(unsafe { (i.api.set_debug_logging)(i.c, 0, 2, cats.as_ptr()) }, OK);
            i.log.clear();
        }
        Ok(i)
    }

    /// fmi2Instantiate with `logging_on` as the FMI loggingOn (false: no message at all).
    pub fn try_new_logging(
        model: &str,
        name: &str,
        guid: &str,
        fmu_type: c_int,
        logging_on: bool,
    ) -> Result<Instance, (Box<Log>, ())> {
        let api = api(model);
        let log = Box::<Log>::default();
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(recording_logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const Log as *mut c_void,
        });
        let n = CString::new(name).unwrap();
        let g = CString::new(guid).unwrap();
        let c = unsafe {
            (api.instantiate)(n.as_ptr(), fmu_type, g.as_ptr(), std::ptr::null(), &*callbacks, 0, logging_on as c_int)
        };
        if c.is_null() {
            return Err((log, ()));
        }
        Ok(Instance { model: model.to_string(), api, c, log, _callbacks: callbacks })
    }

    pub fn vr(&self, name: &str) -> u32 {
        vr(&self.model, name)
    }

    pub fn setup(&self, start: f64) -> c_int {
        unsafe { (self.api.setup_experiment)(self.c, 0, 0.0, start, 0, 0.0) }
    }
    pub fn enter_init(&self) -> c_int {
        unsafe { (self.api.enter_initialization_mode)(self.c) }
    }
    pub fn exit_init(&self) -> c_int {
        unsafe { (self.api.exit_initialization_mode)(self.c) }
    }
    /// setup(0), enter and exit initialization; panics with the log if any fails.
    pub fn init(&self) {
        assert_eq!(self.setup(0.0), OK, "{}", self.log.all());
        assert_eq!(self.enter_init(), OK, "{}", self.log.all());
        assert_eq!(self.exit_init(), OK, "{}", self.log.all());
    }
    pub fn set_reals(&self, names: &[&str], values: &[f64]) -> c_int {
        let vrs: Vec<u32> = names.iter().map(|n| self.vr(n)).collect();
        unsafe { (self.api.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }
    pub fn set_real(&self, name: &str, value: f64) -> c_int {
        self.set_reals(&[name], &[value])
    }
    pub fn set_integer(&self, name: &str, value: i32) -> c_int {
        let vr = [self.vr(name)];
        unsafe { (self.api.set_integer)(self.c, vr.as_ptr(), 1, &value) }
    }
    pub fn set_boolean(&self, name: &str, value: bool) -> c_int {
        let vr = [self.vr(name)];
        let v = value as c_int;
        unsafe { (self.api.set_boolean)(self.c, vr.as_ptr(), 1, &v) }
    }
    pub fn get_reals(&self, names: &[&str]) -> (c_int, Vec<f64>) {
        let vrs: Vec<u32> = names.iter().map(|n| self.vr(n)).collect();
        let mut v = vec![f64::NAN; vrs.len()];
        let s = unsafe { (self.api.get_real)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }
    /// Gets Reals, panicking with the log unless fmi2OK.
    pub fn reals(&self, names: &[&str]) -> Vec<f64> {
        let (s, v) = self.get_reals(names);
        assert_eq!(s, OK, "fmi2GetReal {names:?}: {}", self.log.all());
        v
    }
    /// Every Real variable (value references 0..n), as bits for exact comparisons.
    pub fn all_real_bits(&self) -> Vec<u64> {
        let n = n_reals(&self.model);
        let vrs: Vec<u32> = (0..n as u32).collect();
        let mut v = vec![0.0; n];
        let s = unsafe { (self.api.get_real)(self.c, vrs.as_ptr(), n, v.as_mut_ptr()) };
        assert_eq!(s, OK, "{}", self.log.all());
        v.iter().map(|x| x.to_bits()).collect()
    }
    pub fn real(&self, name: &str) -> f64 {
        self.reals(&[name])[0]
    }
    pub fn step(&self, t: f64, h: f64) -> c_int {
        unsafe { (self.api.do_step)(self.c, t, h, 1) }
    }
    pub fn terminate(&self) -> c_int {
        unsafe { (self.api.terminate)(self.c) }
    }
    pub fn reset(&self) -> c_int {
        unsafe { (self.api.reset)(self.c) }
    }
    /// `fivebar_fmi2_last_message`: the status and reason of the last call that did not return OK.
    pub fn last_message(&self) -> (c_int, String) {
        last_message_of(&lib_path(&self.model), b"fivebar_fmi2_last_message", self.c)
    }
    pub fn get_state(&self) -> *mut c_void {
        let mut s = std::ptr::null_mut();
        assert_eq!(unsafe { (self.api.get_fmu_state)(self.c, &mut s) }, OK, "{}", self.log.all());
        s
    }
    pub fn set_state(&self, s: *mut c_void) -> c_int {
        unsafe { (self.api.set_fmu_state)(self.c, s) }
    }
    pub fn free_state(&self, mut s: *mut c_void) -> c_int {
        unsafe { (self.api.free_fmu_state)(self.c, &mut s) }
    }
    pub fn serialize(&self, s: *mut c_void) -> Vec<u8> {
        let mut n = 0usize;
        assert_eq!(unsafe { (self.api.serialized_fmu_state_size)(self.c, s, &mut n) }, OK, "{}", self.log.all());
        let mut b = vec![0u8; n];
        assert_eq!(
            unsafe { (self.api.serialize_fmu_state)(self.c, s, b.as_mut_ptr() as *mut c_char, n) },
            OK,
            "{}",
            self.log.all()
        );
        b
    }
    pub fn deserialize(&self, b: &[u8]) -> (c_int, *mut c_void) {
        let mut s = std::ptr::null_mut();
        let st = unsafe { (self.api.deserialize_fmu_state)(self.c, b.as_ptr() as *const c_char, b.len(), &mut s) };
        (st, s)
    }
    /// The messages logged with status >= fmi2Warning.
    pub fn problems(&self) -> String {
        self.log.problems(|e| format!("[{}] {}", e.category, e.message))
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        unsafe { (self.api.free_instance)(self.c) };
    }
}

/// The FMI 2.0 functions of both interface types (FMI 2.0 section 2.1), in the standard's order.
pub const FMI2_CALLS_OF_BOTH_TYPES: [&str; 21] = [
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
];

/// The FMI 2.0 functions of co-simulation only (FMI 2.0 section 4.2), in the standard's order.
pub const FMI2_CO_SIMULATION_CALLS: [&str; 9] = [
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

/// Whether `call` is allowed in every state by the tables of both interface types (FMI 2.0
/// sections 3.2.3 and 4.2.4): fmi2SetDebugLogging, fmi2Reset and the FMU state functions.
pub fn fmi2_allowed_in_every_state(call: &str) -> bool {
    matches!(
        call,
        "fmi2SetDebugLogging"
            | "fmi2Reset"
            | "fmi2GetFMUstate"
            | "fmi2SetFMUstate"
            | "fmi2FreeFMUstate"
            | "fmi2SerializedFMUstateSize"
            | "fmi2SerializeFMUstate"
            | "fmi2DeSerializeFMUstate"
    )
}

/// Calls the FMI 2.0 function named `call` on `i` with well-formed arguments whatever the
/// interface type (the state tables' probe): arrays of one element at value reference 0, the
/// first input of every FMU (continuous, so settable wherever fmi2SetReal is allowed); the FMU
/// state functions on a state of the instance taken in the state it is in. Returns the status, or
/// None for a function these arguments do not cover (fmi2SetDebugLogging,
/// fmi2GetDirectionalDerivative and the Model Exchange functions, which the tables call their own
/// way).
pub fn call_fmi2(i: &Instance, call: &str) -> Option<c_int> {
    let a = i.api;
    let c = i.c;
    let vr = [0u32];
    let mut r = [0.0f64];
    let mut n = [0 as c_int];
    let mut s: *const c_char = std::ptr::null();
    let mut k = 0 as c_int;
    let st = unsafe {
        match call {
            "fmi2Reset" => (a.reset)(c),
            "fmi2GetFMUstate" => {
                let mut p = std::ptr::null_mut();
                let r = (a.get_fmu_state)(c, &mut p);
                if !p.is_null() {
                    (a.free_fmu_state)(c, &mut p);
                }
                r
            }
            "fmi2SetFMUstate" => {
                let mut p = std::ptr::null_mut();
                (a.get_fmu_state)(c, &mut p);
                let r = (a.set_fmu_state)(c, p);
                (a.free_fmu_state)(c, &mut p);
                r
            }
            "fmi2FreeFMUstate" => {
                let mut p = std::ptr::null_mut();
                (a.get_fmu_state)(c, &mut p);
                (a.free_fmu_state)(c, &mut p)
            }
            "fmi2SerializedFMUstateSize" | "fmi2SerializeFMUstate" | "fmi2DeSerializeFMUstate" => {
                let mut p = std::ptr::null_mut();
                (a.get_fmu_state)(c, &mut p);
                let mut size = 0usize;
                let mut r = (a.serialized_fmu_state_size)(c, p, &mut size);
                if call != "fmi2SerializedFMUstateSize" {
                    let mut b = vec![0 as c_char; size];
                    r = (a.serialize_fmu_state)(c, p, b.as_mut_ptr(), size);
                    if call == "fmi2DeSerializeFMUstate" {
                        let mut q = std::ptr::null_mut();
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
            "fmi2SetRealInputDerivatives" => (a.set_real_input_derivatives)(c, vr.as_ptr(), 1, n.as_ptr(), r.as_ptr()),
            "fmi2GetRealOutputDerivatives" => {
                (a.get_real_output_derivatives)(c, vr.as_ptr(), 1, n.as_ptr(), r.as_mut_ptr())
            }
            // Every state reached through initialization is at t = 0.
            "fmi2DoStep" => (a.do_step)(c, 0.0, 1e-3, 1),
            "fmi2CancelStep" => (a.cancel_step)(c),
            "fmi2GetStatus" => (a.get_status)(c, 0, &mut k),
            "fmi2GetRealStatus" => (a.get_real_status)(c, 2, r.as_mut_ptr()),
            "fmi2GetIntegerStatus" => (a.get_integer_status)(c, 0, n.as_mut_ptr()),
            "fmi2GetBooleanStatus" => (a.get_boolean_status)(c, 3, n.as_mut_ptr()),
            "fmi2GetStringStatus" => (a.get_string_status)(c, 1, &mut s),
            _ => return None,
        }
    };
    Some(st)
}

/// Asserts that `status` is fmi2Error or fmi2Discard and that a message logged at >= fmi2Warning
/// contains every one of `words`.
#[track_caller]
pub fn assert_fails(inst: &Instance, status: c_int, words: &[&str]) {
    assert!(
        status == ERROR || status == DISCARD,
        "expected fmi2Error/fmi2Discard, got {status}; log:\n{}",
        inst.log.all()
    );
    let p = inst.problems();
    eprintln!("[{}] status {status}: {p}", inst.model);
    for w in words {
        assert!(p.contains(w), "no logged message mentions {w:?}; log:\n{}", inst.log.all());
    }
    if status == ERROR {
        assert_error_state(inst);
    }
}

/// Asserts that the instance is in the error state (FMI 2.0 section 2.1.3: after fmi2Error "the
/// simulation cannot be continued with this FMU instance"): fmi2EnterInitializationMode, allowed
/// in instantiated only, is refused naming the state error. The probe's messages are removed
/// from the log.
#[track_caller]
pub fn assert_error_state(inst: &Instance) {
    assert_probe_refused(
        &inst.log,
        || inst.enter_init(),
        "fmi2EnterInitializationMode: not allowed in state error",
        "after fmi2Error the instance is not in the error state",
    );
}

/// Asserts that `probe`, a call into the instance logging into `log`, returns the error status
/// (fmi2Error = fmi3Error) with a logged `refusal`; else panics with `failure`, the probe's status
/// and the log. The probe's messages are removed from the log.
#[track_caller]
pub(crate) fn assert_probe_refused(log: &Log, probe: impl FnOnce() -> c_int, refusal: &str, failure: &str) {
    let n = log.len();
    let st = probe();
    let all = log.all();
    log.entries.lock().unwrap().truncate(n);
    assert!(st == ERROR && all.contains(refusal), "{failure} (probe: status {st}):\n{all}");
}

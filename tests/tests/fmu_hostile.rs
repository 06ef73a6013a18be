//! Hostile input, each case named after the defect it guards against: extreme values that used to
//! give NaN outputs under fmi2OK, corrupted and crafted FMU states, the FMI 2.0 state table in
//! every state of every FMU, huge counts, long steps, and a binary asked to instantiate another
//! model. Nothing may panic: no logged message may contain "panic".
//!
//! Each class is one generic body over `Fmi`, run by two tests (`both_versions!`): through FMI 2.0
//! (`Instance`) and through FMI 3.0 (`Instance3`, the test name with `fmi3_`). Refusals name the
//! function of their own version; an FMI 3.0 refusal names no FMI 2.0 function (`assert_fails3`).
//! The FMI 2.0 state table is FMI 2.0 only (the FMI 3.0 one is tests/fmu3_state_table.rs).

use std::ffi::{c_char, c_int, c_void, CString};
use std::path::Path;
use std::ptr;

use integration_tests::fmu::*;
use integration_tests::fmu3::*;

/// The names and message texts that differ between the versions: `[FMI 2.0, FMI 3.0]`, taken by
/// `Fmi::V`.
type Both = [&'static str; 2];
/// The prefix of function and status names ("fmi2OK"); no message of one version may contain the
/// other's.
const FMI: Both = ["fmi2", "fmi3"];
const SET_REAL: Both = ["fmi2SetReal", "fmi3SetFloat64"];
const GET_REAL: Both = ["fmi2GetReal", "fmi3GetFloat64"];
const SET_STRING: Both = ["fmi2SetString", "fmi3SetString"];
const SET_DEBUG_LOGGING: Both = ["fmi2SetDebugLogging", "fmi3SetDebugLogging"];
const DO_STEP: Both = ["fmi2DoStep", "fmi3DoStep"];
const DESERIALIZE: Both = ["fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"];
const GET_DIRECTIONAL_DERIVATIVE: Both = ["fmi2GetDirectionalDerivative", "fmi3GetDirectionalDerivative"];
const INSTANTIATE: Both = ["fmi2Instantiate", "fmi3InstantiateCoSimulation"];
/// The name of the value-reference count argument.
const NVR: Both = ["nvr", "nValueReferences"];
/// The phase a state saved after a step is in.
const STEP_PHASE: Both = ["stepComplete", "stepMode"];
/// The state a call returning an error leaves an instance in (FMI 2.0 error, FMI 3.0 Terminated).
const AFTER_ERROR: Both = ["error", "terminated"];

/// An instance of either FMI version, as the tests use it: the calls (by the instance types' own
/// functions) and the raw calls with huge counts.
trait Fmi: Sized {
    /// 0 for FMI 2.0, 1 for FMI 3.0: the column of `Both`.
    const V: usize;
    /// The other version's prefix of names, which no message of this version may contain.
    const OTHER: &'static str = FMI[1 - Self::V];

    /// A co-simulation instance with a recording logger.
    fn new(model: &str, name: &str) -> Self;
    /// A Model Exchange instance with a recording logger (`with_continuous_states` applied).
    fn model_exchange(model: &str) -> Self;
    fn model(&self) -> &str;
    fn log(&self) -> &Log;
    /// Into initialization mode with start time `start` (FMI 2.0: fmi2SetupExperiment, then
    /// fmi2EnterInitializationMode; the first status that is not OK, or OK).
    fn enter_init_at(&self, start: f64) -> c_int;
    fn exit_init(&self) -> c_int;
    fn init(&self);
    fn set_real(&self, name: &str, value: f64) -> c_int;
    fn set_reals(&self, names: &[&str], values: &[f64]) -> c_int;
    /// Sets the plant's parameter `formulation` (an FMI 2.0 Integer, an FMI 3.0 Enumeration).
    fn set_formulation(&self, value: i64) -> c_int;
    fn get_reals(&self, names: &[&str]) -> (c_int, Vec<f64>);
    fn real(&self, name: &str) -> f64;
    /// The status of the version's get function over every Real/Float64 variable but time, and
    /// the values.
    fn all_reals(&self) -> (c_int, Vec<f64>);
    /// The FMU's communication time.
    fn time_now(&self) -> f64;
    fn step(&self, t: f64, h: f64) -> c_int;
    fn reset(&self) -> c_int;
    /// The FMU state now; panics with the log unless OK.
    fn get_state(&self) -> *mut c_void;
    fn set_state(&self, s: *mut c_void) -> c_int;
    fn free_state(&self, s: *mut c_void) -> c_int;
    fn serialize(&self, s: *mut c_void) -> Vec<u8>;
    fn deserialize(&self, b: &[u8]) -> (c_int, *mut c_void);
    fn problems(&self) -> String;
    /// The version's assertion of a refusal (`assert_fails`, `assert_fails3`).
    fn assert_fails(&self, status: c_int, words: &[&str]);
    fn vr(&self, name: &str) -> u32;
    /// The version's get directional derivative of one unknown `u` with respect to one known `k`.
    fn raw_directional_derivative(&self, u: &[u32; 1], k: &[u32; 1], seed: &f64, out: &mut [f64; 1]) -> c_int;
    /// Calls `function` (SET_DEBUG_LOGGING with the categories `cats`, SET_STRING with the
    /// strings `cats`, GET_REAL or SET_REAL) with the count `n` for arrays of one element.
    fn raw_with_count(&self, function: &str, n: usize, cats: &[*const c_char; 1]) -> c_int;
    /// Asserts the refusal of huge counts by the get functions of the FMI 3.0 types no variable
    /// has (UInt16, Clock, Binary); FMI 2.0 has no such types.
    fn huge_counts_of_unused_types(&self);
    /// Loads the library at `so` (leaked: instances outlive the call) and returns its instantiate
    /// (co-simulation, with a token, logging into `log`) and free functions.
    #[allow(clippy::type_complexity)]
    fn raw_binding<'a>(so: &Path, log: &'a Log) -> (Box<dyn Fn(&str) -> *mut c_void + 'a>, Box<dyn Fn(*mut c_void)>);

    /// Sets the parameters that give the model continuous states in Model Exchange: the reduced
    /// ODE for the plant, L > 0 for the motors.
    fn with_continuous_states(self) -> Self {
        let st = match self.model() {
            "ParallelRobot" => self.set_formulation(3),
            _ => self.set_real("L", 2e-3),
        };
        assert_eq!(st, OK, "{}", self.log().all());
        self
    }

    /// The directional derivative of the variable `unknown` with respect to `known` for `seed`.
    fn directional_derivative(&self, unknown: &str, known: &str, seed: f64) -> (c_int, f64) {
        let mut out = [0.0];
        let st = self.raw_directional_derivative(&[self.vr(unknown)], &[self.vr(known)], &seed, &mut out);
        (st, out[0])
    }

    /// Calls `function` (SET_DEBUG_LOGGING, SET_STRING, GET_REAL or SET_REAL) with `n` value
    /// references (categories for debug logging) on arrays of one element.
    fn with_count(&self, function: &str, n: usize) -> c_int {
        let cat = CString::new("logAll").unwrap();
        self.raw_with_count(function, n, &[cat.as_ptr()])
    }
}

/// The methods of `Fmi` that `Instance` and `Instance3` have under the same name and signature.
macro_rules! same_named {
    ($t:ty) => {
        fn new(model: &str, name: &str) -> Self {
            <$t>::new(model, name)
        }
        fn model(&self) -> &str {
            &self.model
        }
        fn log(&self) -> &Log {
            &self.log
        }
        fn exit_init(&self) -> c_int {
            <$t>::exit_init(self)
        }
        fn init(&self) {
            <$t>::init(self)
        }
        fn set_real(&self, name: &str, value: f64) -> c_int {
            <$t>::set_real(self, name, value)
        }
        fn set_reals(&self, names: &[&str], values: &[f64]) -> c_int {
            <$t>::set_reals(self, names, values)
        }
        fn real(&self, name: &str) -> f64 {
            <$t>::real(self, name)
        }
        fn step(&self, t: f64, h: f64) -> c_int {
            <$t>::step(self, t, h)
        }
        fn reset(&self) -> c_int {
            <$t>::reset(self)
        }
        fn set_state(&self, s: *mut c_void) -> c_int {
            <$t>::set_state(self, s)
        }
        fn serialize(&self, s: *mut c_void) -> Vec<u8> {
            <$t>::serialize(self, s)
        }
        fn deserialize(&self, b: &[u8]) -> (c_int, *mut c_void) {
            <$t>::deserialize(self, b)
        }
        fn problems(&self) -> String {
            <$t>::problems(self)
        }
    };
}

impl Fmi for Instance {
    const V: usize = 0;
    same_named!(Instance);

    fn model_exchange(model: &str) -> Self {
        Instance::try_new(model, "me", guid(model), MODEL_EXCHANGE, false)
            .unwrap_or_else(|(log, _)| panic!("{model}: {}", log.all()))
            .with_continuous_states()
    }
    fn enter_init_at(&self, start: f64) -> c_int {
        match self.setup(start) {
            OK => self.enter_init(),
            st => st,
        }
    }
    fn set_formulation(&self, value: i64) -> c_int {
        self.set_integer("formulation", value as i32)
    }
    fn get_reals(&self, names: &[&str]) -> (c_int, Vec<f64>) {
        Instance::get_reals(self, names)
    }
    fn all_reals(&self) -> (c_int, Vec<f64>) {
        let n = n_reals(&self.model);
        let vrs: Vec<u32> = (0..n as u32).collect();
        let mut v = vec![0.0; n];
        let st = unsafe { (self.api.get_real)(self.c, vrs.as_ptr(), n, v.as_mut_ptr()) };
        (st, v)
    }
    /// fmi2LastSuccessfulTime; 0 where the status is not allowed.
    fn time_now(&self) -> f64 {
        let mut t = 0.0;
        unsafe { (self.api.get_real_status)(self.c, 2, &mut t) };
        t
    }
    fn get_state(&self) -> *mut c_void {
        Instance::get_state(self)
    }
    fn free_state(&self, s: *mut c_void) -> c_int {
        Instance::free_state(self, s)
    }
    fn assert_fails(&self, status: c_int, words: &[&str]) {
        assert_fails(self, status, words)
    }
    fn vr(&self, name: &str) -> u32 {
        Instance::vr(self, name)
    }
    fn raw_directional_derivative(&self, u: &[u32; 1], k: &[u32; 1], seed: &f64, out: &mut [f64; 1]) -> c_int {
        unsafe { (self.api.get_directional_derivative)(self.c, u.as_ptr(), 1, k.as_ptr(), 1, seed, out.as_mut_ptr()) }
    }
    fn raw_with_count(&self, function: &str, n: usize, cats: &[*const c_char; 1]) -> c_int {
        let (a, c, vr, mut v) = (self.api, self.c, [0u32], [0.0]);
        unsafe {
            match function {
                "fmi2SetDebugLogging" => (a.set_debug_logging)(c, 1, n, cats.as_ptr()),
                "fmi2SetString" => (a.set_string)(c, vr.as_ptr(), n, cats.as_ptr()),
                "fmi2GetReal" => (a.get_real)(c, vr.as_ptr(), n, v.as_mut_ptr()),
                "fmi2SetReal" => (a.set_real)(c, vr.as_ptr(), n, v.as_ptr()),
                _ => panic!("unknown call {function}"),
            }
        }
    }
    fn huge_counts_of_unused_types(&self) {}
    fn raw_binding<'a>(so: &Path, log: &'a Log) -> (Box<dyn Fn(&str) -> *mut c_void + 'a>, Box<dyn Fn(*mut c_void)>) {
        let api: &'static Api = Box::leak(Box::new(Api::load(so)));
        let cb = CallbackFunctions {
            logger: Some(recording_logger()),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: log as *const Log as *mut c_void,
        };
        let name = CString::new("x").unwrap();
        let inst = move |g: &str| {
            let g = CString::new(g).unwrap();
            unsafe { (api.instantiate)(name.as_ptr(), CO_SIMULATION, g.as_ptr(), ptr::null(), &cb, 0, 0) }
        };
        (Box::new(inst), Box::new(move |c| unsafe { (api.free_instance)(c) }))
    }
}

impl Fmi for Instance3 {
    const V: usize = 1;
    same_named!(Instance3);

    fn model_exchange(model: &str) -> Self {
        let (c, log) = Instance3::try_model_exchange(model);
        assert!(!c.is_null(), "{model}: {}", log.all());
        Instance3 { model: model.to_string(), api: api3(model), c, log }.with_continuous_states()
    }
    fn enter_init_at(&self, start: f64) -> c_int {
        self.enter_init(start)
    }
    fn set_formulation(&self, value: i64) -> c_int {
        self.set_enum("formulation", value)
    }
    fn get_reals(&self, names: &[&str]) -> (c_int, Vec<f64>) {
        let vrs: Vec<u32> = names.iter().map(|n| self.vr(n)).collect();
        self.get_vrs(&vrs)
    }
    fn all_reals(&self) -> (c_int, Vec<f64>) {
        self.get_vrs(&float64_vrs(&self.model))
    }
    /// The independent variable `time` (value reference 40000).
    fn time_now(&self) -> f64 {
        let (st, t) = self.get_vrs(&[40_000]);
        assert_eq!(st, OK, "{}", self.log.all());
        t[0]
    }
    fn get_state(&self) -> *mut c_void {
        let (st, s) = Instance3::get_state(self);
        assert_eq!(st, OK, "{}", self.log.all());
        s
    }
    fn free_state(&self, mut s: *mut c_void) -> c_int {
        Instance3::free_state(self, &mut s)
    }
    fn assert_fails(&self, status: c_int, words: &[&str]) {
        assert_fails3(self, status, words)
    }
    fn vr(&self, name: &str) -> u32 {
        Instance3::vr(self, name)
    }
    fn raw_directional_derivative(&self, u: &[u32; 1], k: &[u32; 1], seed: &f64, out: &mut [f64; 1]) -> c_int {
        unsafe {
            (self.api.get_directional_derivative)(self.c, u.as_ptr(), 1, k.as_ptr(), 1, seed, 1, out.as_mut_ptr(), 1)
        }
    }
    fn raw_with_count(&self, function: &str, n: usize, cats: &[*const c_char; 1]) -> c_int {
        let (a, c, vr, mut v) = (self.api, self.c, [0u32], [0.0]);
        unsafe {
            match function {
                "fmi3SetDebugLogging" => (a.set_debug_logging)(c, true, n, cats.as_ptr()),
                "fmi3SetString" => (a.set_string)(c, vr.as_ptr(), n, cats.as_ptr(), n),
                "fmi3GetFloat64" => (a.get_float64)(c, vr.as_ptr(), n, v.as_mut_ptr(), n),
                "fmi3SetFloat64" => (a.set_float64)(c, vr.as_ptr(), n, v.as_ptr(), n),
                _ => panic!("unknown call {function}"),
            }
        }
    }
    /// UInt16, Clock and Binary: the count (or the call) is refused before the array is taken as a slice
    /// (usize::MAX elements would not even fit the address space).
    fn huge_counts_of_unused_types(&self) {
        let vr = [0u32];
        for n in [1usize << 40, usize::MAX] {
            let mut u = 0u16;
            self.log.clear();
            let st = unsafe { (self.api.get_uint16)(self.c, vr.as_ptr(), n, &mut u, 1) };
            assert_fails3(self, st, &["fmi3GetUInt16", &format!("nValueReferences = {n} exceeds")]);
            let mut b = false;
            self.log.clear();
            let st = unsafe { (self.api.get_clock)(self.c, vr.as_ptr(), n, &mut b) };
            // fmi3GetClock is allowed in Event Mode only: refused by the state table before the
            // count is looked at.
            assert_fails3(self, st, &["fmi3GetClock: not allowed in state"]);
            let (mut size, mut p) = (0usize, ptr::null::<u8>());
            self.log.clear();
            let st = unsafe { (self.api.get_binary)(self.c, vr.as_ptr(), n, &mut size, &mut p, 1) };
            assert_fails3(self, st, &["fmi3GetBinary", &format!("nValueReferences = {n} exceeds")]);
        }
    }
    fn raw_binding<'a>(so: &Path, log: &'a Log) -> (Box<dyn Fn(&str) -> *mut c_void + 'a>, Box<dyn Fn(*mut c_void)>) {
        let api: &'static Api3 = Box::leak(Box::new(Api3::load(so)));
        let name = CString::new("x").unwrap();
        let env = log as *const Log as *mut c_void;
        let inst = move |t: &str| {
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
        (Box::new(inst), Box::new(move |c| unsafe { (api.free_instance)(c) }))
    }
}

/// Two tests per generic body: `body: fmi2_test, fmi3_test;` runs `body` through FMI 2.0 in the
/// first test and through FMI 3.0 in the second.
macro_rules! both_versions {
    ($($body:ident: $fmi2:ident, $fmi3:ident;)*) => {
        $(
            #[test]
            fn $fmi2() {
                $body::<Instance>();
            }
            #[test]
            fn $fmi3() {
                $body::<Instance3>();
            }
        )*
    };
}

/// The models of the version, in manifest order.
fn models<I: Fmi>() -> Vec<&'static str> {
    [all, all3][I::V]()
}

/// The texts of a model for the version: modelDescription.xml, GUID (FMI 2.0) or instantiation
/// token (FMI 3.0).
fn texts<I: Fmi>(model: &str) -> &'static ModelTexts {
    [texts_of, texts3_of][I::V](model)
}

fn no_panic<I: Fmi>(i: &I) {
    let all = i.log().all();
    assert!(!all.contains("panic"), "[{}] a panic was caught:\n{all}", i.model());
}

fn initialized<I: Fmi>(model: &str) -> I {
    let i = I::new(model, "inst");
    i.init();
    i
}

// ---- extreme values: refused at set time, naming variable, value and range ---------------------

/// The reported plant and motor cases, and for every controller of the manifest its
/// theta_lyapunov_1 = +-1e308 and 1e308 on each gain it has (c1, kp1, gamma_1).
fn extreme_parameters<I: Fmi>() {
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
            if texts::<I>(model).xml.contains(&format!("name=\"{gain}\"")) {
                cases.push((model, gain, 1e308));
            }
        }
    }
    for (model, name, x) in cases {
        let i = I::new(model, "x");
        let shown = format!("{x:e}");
        i.assert_fails(i.set_real(name, x), &[SET_REAL[I::V], name, &shown, "allowed range ["]);
        no_panic(&i);
    }
}

fn extreme_input_in_initialization_mode<I: Fmi>() {
    for model in ["AdaptiveBackstepping", "PD", "ParallelRobot"] {
        let i = I::new(model, "x");
        assert_eq!(i.enter_init_at(0.0), OK, "{}", i.log().all());
        i.assert_fails(i.set_real("q1", 1e308), &["q1", "1e308", "max = 1000 rad"]);
        // The refused value was not stored (values stay readable after the error), and after a
        // reset the model initialises from the start values.
        assert_eq!(i.real("q1"), std::f64::consts::FRAC_PI_2);
        assert_eq!(i.reset(), OK);
        assert_eq!(i.enter_init_at(0.0), OK, "{}", i.log().all());
        assert_eq!(i.exit_init(), OK, "{}", i.log().all());
    }
}

/// R at its smallest positive double: G Kt / R overflows the torque; the layer's finite check
/// turns the would-be -inf output into an error naming tau1 (never OK with -inf).
fn in_range_values_whose_result_overflows<I: Fmi>() {
    let m = I::new("DCMotors", "m");
    assert_eq!(m.set_reals(&["R", "Ke", "G"], &[f64::MIN_POSITIVE, 10.0, 1e4]), OK, "{}", m.log().all());
    m.init();
    assert_eq!(m.set_real("w1", 1e3), OK);
    let (st, v) = m.get_reals(&["tau1"]);
    m.assert_fails(st, &["non-finite", "tau1"]);
    assert!(!v[0].is_finite());
    // The instance is in the error state (FMI 3.0: Terminated): a step is refused by the state
    // table, reset recovers.
    let state = format!("not allowed in state {}", AFTER_ERROR[I::V]);
    m.assert_fails(m.step(0.0, 1e-3), &[DO_STEP[I::V], &state]);
    assert_eq!(m.reset(), OK);
    m.init();
    assert_eq!(m.step(0.0, 1e-3), OK, "{}", m.log().all());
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

/// An instance stepped three times and the serialized bytes of its state.
fn stepped<I: Fmi>(model: &str) -> (I, Vec<u8>) {
    let i = initialized::<I>(model);
    for k in 0..3 {
        assert_eq!(i.step(k as f64 * 0.8e-3, 0.8e-3), OK, "{}", i.log().all());
    }
    let s = i.get_state();
    let b = i.serialize(s);
    assert_eq!(i.free_state(s), OK);
    (i, b)
}

fn changed_inserted_or_trailing_bytes<I: Fmi>() {
    for model in models::<I>() {
        let (i, b) = stepped::<I>(model);
        let at = body_at(&b);
        for pos in [at, at + 1, (at + b.len()) / 2, b.len() - 9, b.len() - 1] {
            let mut c = b.clone();
            c[pos] ^= 0x40;
            i.log().clear();
            let (st, s) = i.deserialize(&c);
            assert!(s.is_null());
            i.assert_fails(st, &[DESERIALIZE[I::V], "checksum"]);
        }
        let mut c = b.clone();
        c.insert((at + b.len()) / 2, 0x11);
        i.log().clear();
        let (st, _) = i.deserialize(&c);
        i.assert_fails(st, &[DESERIALIZE[I::V], "header says"]);
        let mut c = b.clone();
        c.extend_from_slice(&[0, 0, 0]);
        i.log().clear();
        let (st, _) = i.deserialize(&c);
        i.assert_fails(st, &["bytes appended"]);
        // Truncated anywhere, down to nothing: refused, nothing read beyond the given size.
        for len in [0, 1, 8, at - 1, at, b.len() - 1] {
            i.log().clear();
            let (st, s) = i.deserialize(&b[..len]);
            assert!(s.is_null());
            i.assert_fails(st, &[DESERIALIZE[I::V]]);
        }
        // The untouched bytes still restore.
        let (st, s) = i.deserialize(&b);
        assert_eq!(st, OK, "{}", i.log().all());
        assert_eq!(i.set_state(s), OK, "{}", i.log().all());
        assert_eq!(i.free_state(s), OK);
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

fn restored_vmax_of_minus_15_or_nan<I: Fmi>() {
    let models: Vec<&str> = std::iter::once("DCMotors").chain(controllers()).collect();
    for model in models {
        for bad in [-15.0, f64::NAN] {
            let (i, b) = stepped::<I>(model);
            // Vmax = 15 V is in the values, the initial values and the model snapshot's own
            // configuration; each copy changed alone must be refused. (A controller's saturated
            // output Va = 15 V is another 15.0: changing that output alone is a finite value
            // and may be accepted, it is recomputed at the next sample.)
            let mut refused = 0;
            for k in occurrences(&b, 15.0) {
                let mut c = b.clone();
                c[k..k + 8].copy_from_slice(&bad.to_le_bytes());
                reseal(&mut c);
                i.log().clear();
                let (st, s) = i.deserialize(&c);
                if st == OK {
                    assert!(bad.is_finite(), "{model}: NaN at byte {k} accepted");
                    assert_eq!(i.free_state(s), OK);
                } else if i.problems().contains("Vmax") {
                    assert!(!i.problems().contains(I::OTHER), "{}", i.problems());
                    refused += 1;
                }
            }
            assert_eq!(refused, 3, "{model}: Vmax = {bad}: {refused} copies refused");
            // The refusals ended the instance; the intact state restores it and it goes on.
            let (st, s) = i.deserialize(&b);
            assert_eq!(st, OK, "{model}: {}", i.log().all());
            assert_eq!(i.set_state(s), OK, "{model}: {}", i.log().all());
            assert_eq!(i.free_state(s), OK);
            assert_eq!(i.step(3.0 * 0.8e-3, 0.8e-3), OK, "{model}: {}", i.log().all());
            no_panic(&i);
        }
    }
}

/// A state saved right after instantiation, its phase byte changed to the phase after a step
/// (FMI 2.0 stepComplete, FMI 3.0 stepMode): the state holds no model.
fn restored_step_phase_without_a_model<I: Fmi>() {
    for model in models::<I>() {
        let i = I::new(model, "x");
        let s = i.get_state();
        let mut b = i.serialize(s);
        assert_eq!(i.free_state(s), OK);
        let at = body_at(&b);
        assert_eq!(b[at], 0, "the body starts with the phase (instantiated = 0)");
        b[at] = 2;
        reseal(&mut b);
        let (st, p) = i.deserialize(&b);
        assert!(p.is_null());
        i.assert_fails(st, &[DESERIALIZE[I::V], &format!("phase {}", STEP_PHASE[I::V]), "no model"]);
        no_panic(&i);
    }
}

fn plant_state_off_the_loop_closure<I: Fmi>() {
    for formulation in [1, 2] {
        let i = I::new("ParallelRobot", "p");
        assert_eq!(i.set_formulation(formulation), OK);
        i.init();
        assert_eq!(i.step(0.0, 1e-3), OK);
        let q3 = i.real("q3");
        let s = i.get_state();
        let mut b = i.serialize(s);
        assert_eq!(i.free_state(s), OK);
        replace_last(&mut b, q3, q3 + 0.1);
        reseal(&mut b);
        let (st, p) = i.deserialize(&b);
        assert!(p.is_null());
        i.assert_fails(st, &[DESERIALIZE[I::V], "loop closure", "phi"]);
        no_panic(&i);
    }
}

/// Every single-byte change of a state, resealed so that only the content checks stand between it
/// and the model: refused, or accepted and then stepping without a panic and without a
/// non-finite value under OK.
fn no_crafted_single_byte_state_reaches_a_panic_or_nan<I: Fmi>() {
    for model in models::<I>() {
        let (i, b) = stepped::<I>(model);
        let at = body_at(&b);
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
                    let st = i.step(i.time_now(), 0.8e-3);
                    let (g, v) = i.all_reals();
                    if st == OK && g == OK {
                        assert!(
                            v.iter().all(|x| x.is_finite()),
                            "{model}: byte {pos} ^ {x:#x}: NaN under {}OK",
                            FMI[I::V]
                        );
                    }
                }
                assert_eq!(i.free_state(s), OK);
                i.log().clear();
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

/// A model's library copied alone (as an FMU's binary is): it refuses the GUID/token of the other
/// models it was built with, naming the model it was loaded as, and accepts its own.
fn binary_refuses_the_tokens_of_its_other_models<I: Fmi>() {
    let dir = std::env::temp_dir().join(format!("fivebar-{}-token-test-{}", FMI[I::V], std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (own, other) in [("ParallelRobot", "DCMotors"), ("DCMotors", "ParallelRobot"), ("PD", "AdaptivePD")] {
        let so = dir.join(format!("{own}.so"));
        std::fs::copy(lib_path(own), &so).unwrap();
        let log = Box::<Log>::default();
        let (inst, free) = I::raw_binding(&so, &log);
        assert!(inst(&texts::<I>(other).guid).is_null(), "{own}.so instantiated {other}");
        let msg = log.all();
        assert!(msg.contains(INSTANTIATE[I::V]), "{msg}");
        assert!(msg.contains(&format!("loaded as {own}")) && msg.contains(&texts::<I>(own).guid), "{msg}");
        let c = inst(&texts::<I>(own).guid);
        assert!(!c.is_null(), "{}", log.all());
        free(c);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- huge counts and long steps -----------------------------------------------------------------------

/// A count of 2^40 in set debug logging, set string, get real and set real is refused before
/// anything is allocated or read, each refusal naming its function, the count and the limit.
fn huge_counts_are_refused<I: Fmi>() {
    let nvr = format!("{} = 1099511627776", NVR[I::V]);
    let limit = "exceeds 16777216, the most elements one call of this FMU takes";
    for (function, words) in [
        (SET_DEBUG_LOGGING[I::V], vec!["nCategories = 1099511627776", limit]),
        (SET_STRING[I::V], vec![&nvr, limit]),
        (GET_REAL[I::V], vec![&nvr, limit]),
        (SET_REAL[I::V], vec![&nvr, limit]),
    ] {
        let i = initialized::<I>("ParallelRobot");
        i.assert_fails(i.with_count(function, 1 << 40), &[&[function][..], &words].concat());
        no_panic(&i);
    }
    initialized::<I>("ParallelRobot").huge_counts_of_unused_types();
}

fn controller_step_of_more_than_1e5_samples<I: Fmi>() {
    let c = initialized::<I>("PD");
    // 100 s of Ts = 0.8 ms: 125 000 samples.
    let st = c.step(0.0, 100.0);
    assert_eq!(st, WARNING, "{}", c.log().all());
    let p = c.problems();
    assert!(p.contains("1.25e5 samples") && p.contains("unit mistake") && !p.contains(I::OTHER), "{p}");
    assert!(c.real("Va1").is_finite());
    // One sample per step: no warning.
    c.log().clear();
    assert_eq!(c.step(100.0, 0.8e-3), OK);
    assert!(c.problems().is_empty(), "{}", c.problems());
}

// ---- directional derivatives (Model Exchange; the check is in the layer both versions share) -----

fn directional_derivatives_that_overflow<I: Fmi>() {
    for (model, unknown, known) in [("ParallelRobot", "der(dq1)", "q1"), ("DCMotors", "der(i1)", "i1")] {
        let i = I::model_exchange(model);
        assert_eq!(i.enter_init_at(0.0), OK, "{}", i.log().all());
        let derivative = |seed: f64| i.directional_derivative(unknown, known, seed);
        // A finite seed: a finite, nonzero sensitivity (∂der(dq1)/∂q1: the gravity stiffness of
        // the reduced ODE at Configuration 1; ∂der(i1)/∂i1 = -R/L).
        let (st, d) = derivative(1.0);
        assert_eq!(st, OK, "{model}: {}", i.log().all());
        assert!(d.is_finite() && d != 0.0, "{model}: {d}");
        if model == "DCMotors" {
            assert_eq!(d, -0.64 / 2e-3);
        }
        // 1e308 times that overflows: refused with the reason, not OK with inf.
        i.log().clear();
        let (st, _) = derivative(1e308);
        i.assert_fails(st, &[GET_DIRECTIONAL_DERIVATIVE[I::V], "sensitivity[0]", "is not finite", "scale the seed"]);
        // The instance is still usable.
        assert_eq!(derivative(1.0).0, OK, "{model}: {}", i.log().all());
        no_panic(&i);
    }
}

// ---- the tests ------------------------------------------------------------------------------------

both_versions! {
    extreme_parameters:
        extreme_parameters_that_gave_nan_outputs_are_refused_with_their_range,
        fmi3_extreme_parameters_that_gave_nan_outputs_are_refused_with_their_range;
    extreme_input_in_initialization_mode:
        extreme_input_in_initialization_mode_is_refused,
        fmi3_extreme_input_in_initialization_mode_is_refused;
    in_range_values_whose_result_overflows:
        in_range_values_whose_result_overflows_give_error_not_ok_with_inf,
        fmi3_in_range_values_whose_result_overflows_give_error_not_ok_with_inf;
    changed_inserted_or_trailing_bytes:
        a_changed_byte_an_inserted_byte_or_trailing_bytes_are_refused_by_every_fmu,
        fmi3_a_changed_byte_an_inserted_byte_or_trailing_bytes_are_refused_by_every_fmu;
    restored_vmax_of_minus_15_or_nan:
        a_restored_vmax_of_minus_15_or_nan_is_refused_before_it_reaches_clamp,
        fmi3_a_restored_vmax_of_minus_15_or_nan_is_refused_before_it_reaches_clamp;
    restored_step_phase_without_a_model:
        a_restored_phase_step_complete_without_a_model_is_refused,
        fmi3_a_restored_phase_step_mode_without_a_model_is_refused;
    plant_state_off_the_loop_closure:
        a_plant_state_off_the_loop_closure_is_refused,
        fmi3_a_plant_state_off_the_loop_closure_is_refused;
    no_crafted_single_byte_state_reaches_a_panic_or_nan:
        no_crafted_single_byte_state_reaches_a_panic_or_nan_under_ok,
        fmi3_no_crafted_single_byte_state_reaches_a_panic_or_nan_under_ok;
    binary_refuses_the_tokens_of_its_other_models:
        a_binary_loaded_as_a_model_refuses_the_guids_of_its_other_models,
        fmi3_a_binary_loaded_as_a_model_refuses_the_tokens_of_its_other_models;
    huge_counts_are_refused:
        huge_counts_are_refused_before_anything_is_allocated,
        fmi3_huge_counts_are_refused_before_anything_is_read;
    controller_step_of_more_than_1e5_samples:
        a_controller_step_of_more_than_1e5_samples_warns,
        fmi3_a_controller_step_of_more_than_1e5_samples_warns;
    directional_derivatives_that_overflow:
        fmi2_directional_derivatives_that_overflow_are_errors_not_ok_with_inf,
        fmi3_directional_derivatives_that_overflow_are_errors_not_ok_with_inf;
}

// ---- the FMI 2.0 state table in every state, for all six FMUs ----------------------------------------

/// The states the test drives an instance into, by their names in the standard (section 4.2.4),
/// which are also the names the refusals give.
const STATES: [&str; 6] = ["instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "error"];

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

fn in_state(model: &str, s: &str) -> Option<Instance> {
    let i = Instance::new(model, "table");
    match s {
        "instantiated" => {}
        "initializationMode" => {
            i.setup(0.0);
            i.enter_init();
        }
        "stepComplete" => i.init(),
        "terminated" => {
            i.init();
            assert_eq!(i.terminate(), OK);
        }
        "error" => {
            let (name, x) = failing_init(model);
            assert_eq!(i.set_real(name, x), OK);
            i.setup(0.0);
            i.enter_init();
            assert!(i.exit_init() >= ERROR);
        }
        "stepFailed" => return (model == "ParallelRobot").then(plant_step_failed),
        _ => panic!("unknown state {s}"),
    }
    i.log.clear();
    Some(i)
}

/// The standard's table (FMI 2.0, section 4.2.4) for the states above: the functions allowed in `s`.
fn allowed(call: &str, s: &str) -> bool {
    let get = s != "instantiated";
    match call {
        c if fmi2_allowed_in_every_state(c) => true,
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => s == "instantiated",
        "fmi2ExitInitializationMode" => s == "initializationMode",
        "fmi2Terminate" => matches!(s, "stepComplete" | "stepFailed"),
        "fmi2GetReal" | "fmi2GetInteger" | "fmi2GetBoolean" | "fmi2GetString" | "fmi2GetDirectionalDerivative" => get,
        "fmi2SetReal" | "fmi2SetInteger" | "fmi2SetBoolean" | "fmi2SetString" | "fmi2SetRealInputDerivatives" => {
            matches!(s, "instantiated" | "initializationMode" | "stepComplete")
        }
        "fmi2GetRealOutputDerivatives" => matches!(s, "stepComplete" | "stepFailed" | "terminated" | "error"),
        "fmi2DoStep" => s == "stepComplete",
        "fmi2CancelStep" => false,
        "fmi2GetStatus"
        | "fmi2GetRealStatus"
        | "fmi2GetIntegerStatus"
        | "fmi2GetBooleanStatus"
        | "fmi2GetStringStatus" => matches!(s, "stepComplete" | "stepFailed" | "terminated"),
        _ => panic!("unknown call {call}"),
    }
}

/// The functions the table allows that these FMUs do not provide (or whose status they cannot
/// give): the status and words of the reason.
fn capability(call: &str) -> Option<(c_int, &'static str)> {
    match call {
        "fmi2GetDirectionalDerivative" => Some((ERROR, "providesDirectionalDerivative=\"false\"")),
        "fmi2SetRealInputDerivatives" => Some((ERROR, "canInterpolateInputs=\"false\"")),
        "fmi2GetRealOutputDerivatives" => Some((ERROR, "maxOutputDerivativeOrder=\"0\"")),
        "fmi2GetIntegerStatus" => Some((DISCARD, "FMI 2.0 defines no integer status")),
        "fmi2GetStringStatus" => Some((DISCARD, "there is no string status")),
        _ => None,
    }
}

/// Calls `call` on `i` with well-formed arguments ([`call_fmi2`], vr 0 for the directional
/// derivative); returns the status.
fn call(i: &Instance, call: &str) -> c_int {
    if let Some(st) = call_fmi2(i, call) {
        return st;
    }
    let a = i.api;
    let c = i.c;
    let vr = [0u32];
    let mut r = [0.0f64];
    unsafe {
        match call {
            "fmi2SetDebugLogging" => (a.set_debug_logging)(c, 0, 0, ptr::null()),
            "fmi2GetDirectionalDerivative" => {
                (a.get_directional_derivative)(c, vr.as_ptr(), 1, vr.as_ptr(), 1, r.as_ptr(), r.as_mut_ptr())
            }
            _ => panic!("unknown call {call}"),
        }
    }
}

#[test]
fn every_call_in_every_state_follows_the_fmi2_table_for_all_six_fmus() {
    let calls = [&FMI2_CALLS_OF_BOTH_TYPES[..], &FMI2_CO_SIMULATION_CALLS].concat();
    let mut checked = 0;
    for model in all() {
        for s in STATES {
            for &name in &calls {
                let Some(i) = in_state(model, s) else { continue };
                let st = call(&i, name);
                let refusal = format!("{name}: not allowed in state {s}");
                let log = i.log.all();
                if allowed(name, s) {
                    assert!(!log.contains("not allowed in state"), "{model} {name} in {s}: refused\n{log}");
                    // Allowed: fmi2OK, or the status of a function these FMUs do not provide.
                    match capability(name) {
                        None => assert_eq!(st, OK, "{model} {name} in {s}: allowed, status {st}\n{log}"),
                        Some((want, words)) => {
                            assert_eq!(st, want, "{model} {name} in {s}\n{log}");
                            assert!(log.contains(words), "{model} {name} in {s}: {words:?}\n{log}");
                        }
                    }
                } else {
                    assert_eq!(st, ERROR, "{model} {name} in {s}: status {st}\n{log}");
                    let named = log.contains(&refusal)
                        || (name.starts_with("fmi2Set") && log.contains(&format!("in state {s}")));
                    assert!(named, "{model} {name} in {s}: no refusal naming the state\n{log}");
                }
                // Every fmi2Error leaves the instance in the error state.
                if st == ERROR {
                    assert_error_state(&i);
                }
                no_panic(&i);
                checked += 1;
            }
        }
    }
    // 6 FMUs x 5 states x 30 calls, plus stepFailed for the plant.
    assert_eq!(checked, 6 * 5 * 30 + 30);
}

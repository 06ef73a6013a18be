//! `fmu-cycles [--lib-dir DIR] [--cycles N] [--only NAME,...] [--fmi 2|3] [--steps N]`: for each
//! FMU, N times fmi2Instantiate, SetupExperiment, Enter/ExitInitializationMode, 20 DoSteps with
//! inputs set, Get/Serialize/DeSerialize/Set/FreeFMUstate, Terminate, FreeInstance, through the
//! shared libraries; with `--fmi 3` the same cycle through the FMI 3.0 functions
//! (fmi3InstantiateCoSimulation, fmi3EnterInitializationMode, fmi3SetFloat64, fmi3DoStep,
//! fmi3GetFMUState, ...). An FMU with `<ModelExchange>` then runs as many Model Exchange cycles
//! through FMI 2.0 (fmi2Instantiate(fmi2ModelExchange), event mode, continuous-time mode, SetTime,
//! SetContinuousStates, GetDerivatives, GetEventIndicators, FMU states; [`me_cycles`]). Run under
//! `valgrind --leak-check=full` by `scripts/valgrind-fmus` (every cycle must leave 0 bytes
//! definitely lost).
//!
//! `--steps N` instead runs one instance of each FMU for N communication steps (set the first
//! input, step, get every output), for the per-step instruction counts of docs/fmi.md
//! (`valgrind --tool=callgrind` at two N; the difference cancels the set-up).

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::PathBuf;

use fmu_packaging::Manifest;

type Comp = *mut c_void;
type LoggerFn = unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

#[repr(C)]
struct Callbacks {
    logger: Option<LoggerFn>,
    allocate: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    env: *mut c_void,
}

/// Prints warnings and errors. The FMUs pass the message as the (escaped) format string without
/// varargs, so a non-variadic callee is enough (System V ABI).
unsafe extern "C" fn logger(
    _env: *mut c_void,
    name: *const c_char,
    status: c_int,
    _cat: *const c_char,
    msg: *const c_char,
) {
    if status >= 1 {
        eprintln!(
            "[{}] status {status}: {}",
            CStr::from_ptr(name).to_string_lossy(),
            CStr::from_ptr(msg).to_string_lossy()
        );
    }
}

/// The library at `path` and its models' (identifier, GUID, modelDescription.xml) of FMI
/// version `fmi`, from the texts packaging reads ([`fmu_packaging::models_of_version`]).
///
/// # Safety
/// Loads and calls into the library.
unsafe fn load(path: &std::path::Path, fmi: u8) -> (libloading::Library, Vec<(String, String, String)>) {
    let l = libloading::Library::new(path).expect("load");
    let texts = fmu_packaging::models_of_version(path, fmi).expect("model texts");
    (l, texts.into_iter().map(|m| (m.identifier, m.guid, m.xml)).collect())
}

/// The value references of the outputs of a modelDescription.xml (of either version: the
/// valueReference attribute precedes causality in the element).
fn outputs(xml: &str) -> Vec<u32> {
    let key = "valueReference=\"";
    xml.split('<')
        .filter(|tag| tag.contains("causality=\"output\""))
        .filter_map(|tag| {
            let i = tag.find(key)? + key.len();
            let j = tag[i..].find('"')? + i;
            tag[i..j].parse().ok()
        })
        .collect()
}

/// The value reference of the first input of a modelDescription.xml.
fn first_input(xml: &str) -> Option<u32> {
    let c = xml.find("causality=\"input\"")?;
    let key = "valueReference=\"";
    let i = xml[..c].rfind(key)? + key.len();
    let j = xml[i..].find('"')? + i;
    xml[i..j].parse().ok()
}

/// Declares `Fmi2`, the functions `$field` (symbol `$sym`, type `$ty`) of one library, and
/// `Fmi2::load`, which looks them all up.
macro_rules! fmi2_functions {
    ($($field:ident: $sym:literal: $ty:ty),* $(,)?) => {
        /// The FMI 2.0 functions both cycles (co-simulation and Model Exchange) call, in the order
        /// a cycle calls them.
        #[derive(Clone, Copy)]
        struct Fmi2 {
            $($field: $ty,)*
        }

        impl Fmi2 {
            /// # Safety
            /// The symbols must have the declared types (the FMI 2.0 functions do).
            unsafe fn load(l: &libloading::Library) -> Fmi2 {
                Fmi2 { $($field: *l.get::<$ty>($sym).expect(stringify!($sym)),)* }
            }
        }
    };
}

fmi2_functions! {
    inst: b"fmi2Instantiate": unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const Callbacks, c_int, c_int) -> Comp,
    setup: b"fmi2SetupExperiment": unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> c_int,
    enter: b"fmi2EnterInitializationMode": unsafe extern "C" fn(Comp) -> c_int,
    exit: b"fmi2ExitInitializationMode": unsafe extern "C" fn(Comp) -> c_int,
    set_real: b"fmi2SetReal": unsafe extern "C" fn(Comp, *const c_uint, usize, *const f64) -> c_int,
    get_state: b"fmi2GetFMUstate": unsafe extern "C" fn(Comp, *mut *mut c_void) -> c_int,
    ser_size: b"fmi2SerializedFMUstateSize": unsafe extern "C" fn(Comp, *mut c_void, *mut usize) -> c_int,
    ser: b"fmi2SerializeFMUstate": unsafe extern "C" fn(Comp, *mut c_void, *mut c_char, usize) -> c_int,
    deser: b"fmi2DeSerializeFMUstate": unsafe extern "C" fn(Comp, *const c_char, usize, *mut *mut c_void) -> c_int,
    set_state: b"fmi2SetFMUstate": unsafe extern "C" fn(Comp, *mut c_void) -> c_int,
    free_state: b"fmi2FreeFMUstate": unsafe extern "C" fn(Comp, *mut *mut c_void) -> c_int,
    term: b"fmi2Terminate": unsafe extern "C" fn(Comp) -> c_int,
    free: b"fmi2FreeInstance": unsafe extern "C" fn(Comp),
}

impl Fmi2 {
    /// Get, serialize, deserialize and set an FMU state; the deserialized one is left to
    /// fmi2FreeInstance, which frees every live state. The statuses or-ed.
    unsafe fn state_round_trip(&self, c: Comp) -> c_int {
        let mut s = std::ptr::null_mut();
        let mut st = (self.get_state)(c, &mut s);
        let mut n = 0usize;
        st |= (self.ser_size)(c, s, &mut n);
        let mut b = vec![0 as c_char; n];
        st |= (self.ser)(c, s, b.as_mut_ptr(), n);
        let mut s2 = std::ptr::null_mut();
        st | (self.deser)(c, b.as_ptr(), n, &mut s2) | (self.set_state)(c, s2) | (self.free_state)(c, &mut s)
    }
}

/// The value reference of the variable `name` of an FMI 2.0 modelDescription.xml.
fn vr_of(xml: &str, name: &str) -> Option<u32> {
    let at = xml.find(&format!("name=\"{name}\" valueReference=\""))? + name.len() + 24;
    let j = xml[at..].find('"')? + at;
    xml[at..j].parse().ok()
}

mod fmi3;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut lib_dir = PathBuf::from("target/release");
    let mut cycles = 1000usize;
    let mut only: Option<Vec<String>> = None;
    let mut fmi = 2u8;
    let mut steps: Option<usize> = None;
    let mut i = 1;
    while i + 1 < args.len() {
        match args[i].as_str() {
            "--lib-dir" => lib_dir = PathBuf::from(&args[i + 1]),
            "--cycles" => cycles = args[i + 1].parse().expect("--cycles N"),
            "--only" => only = Some(args[i + 1].split(',').map(str::to_string).collect()),
            "--fmi" => fmi = args[i + 1].parse().expect("--fmi 2|3"),
            "--steps" => steps = Some(args[i + 1].parse().expect("--steps N")),
            a => panic!("unknown argument {a}"),
        }
        i += 2;
    }
    if fmi == 3 {
        std::process::exit(fmi3::run(&lib_dir, cycles, only.as_deref(), steps));
    }
    let log: LoggerFn = unsafe { std::mem::transmute(logger as unsafe extern "C" fn(_, _, _, _, _)) };
    let cb =
        Callbacks { logger: Some(log), allocate: None, free: None, step_finished: None, env: std::ptr::null_mut() };
    let mut failures = 0;
    let manifest = Manifest::workspace().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    for (lib, _) in manifest.libraries() {
        let path = lib_dir.join(lib);
        unsafe {
            // Loaded once and never unloaded: memory the libraries keep in statics (their
            // variable tables) stays reachable, so valgrind's "definitely lost" counts only
            // real leaks of the instances.
            let (l, models) = load(&path, 2);
            macro_rules! f {
                ($n:literal, $t:ty) => {
                    *l.get::<$t>($n).expect(stringify!($n))
                };
            }
            let fns = Fmi2::load(&l);
            let Fmi2 { inst, free, setup, enter, exit, term, set_real, .. } = fns;
            let step = f!(b"fmi2DoStep", unsafe extern "C" fn(Comp, f64, f64, c_int) -> c_int);
            let get_real = f!(b"fmi2GetReal", unsafe extern "C" fn(Comp, *const c_uint, usize, *mut f64) -> c_int);
            for (identifier, guid, xml) in &models {
                if let Some(o) = &only {
                    if !o.contains(identifier) {
                        continue;
                    }
                }
                let input = [first_input(xml).expect("an input")];
                let guid = CString::new(guid.clone()).unwrap();
                let name = CString::new("cycle").unwrap();
                if let Some(n) = steps {
                    let outs = outputs(xml);
                    let mut y = vec![0.0; outs.len()];
                    let c = inst(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
                    assert!(!c.is_null(), "{identifier}: instantiate failed");
                    let mut st = setup(c, 0, 0.0, 0.0, 0, 0.0) | enter(c) | exit(c);
                    let mut start = [0.0];
                    st |= get_real(c, input.as_ptr(), 1, start.as_mut_ptr());
                    let h = 0.8e-3;
                    for k in 0..n {
                        let v = start[0] + 1e-6 * (k % 100) as f64;
                        st |= set_real(c, input.as_ptr(), 1, &v);
                        st |= step(c, k as f64 * h, h, 1);
                        st |= get_real(c, outs.as_ptr(), outs.len(), y.as_mut_ptr());
                    }
                    st |= term(c);
                    free(c);
                    failures += (st != 0) as usize;
                    println!("{identifier}: {n} steps (FMI 2.0)");
                    continue;
                }
                let t0 = std::time::Instant::now();
                for _ in 0..cycles {
                    let c = inst(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
                    assert!(!c.is_null(), "{identifier}: instantiate failed");
                    let mut st = setup(c, 0, 0.0, 0.0, 0, 0.0) | enter(c) | exit(c);
                    let h = 0.8e-3;
                    let mut start = [0.0];
                    st |= get_real(c, input.as_ptr(), 1, start.as_mut_ptr());
                    for k in 0..20 {
                        let v = start[0] + 1e-3 * k as f64;
                        st |= set_real(c, input.as_ptr(), 1, &v);
                        st |= step(c, k as f64 * h, h, 1);
                        if k == 10 {
                            st |= fns.state_round_trip(c);
                        }
                    }
                    st |= term(c);
                    free(c);
                    if st != 0 {
                        failures += 1;
                    }
                }
                println!("{identifier}: {cycles} cycles in {:.2} s", t0.elapsed().as_secs_f64());
                if xml.contains("<ModelExchange ") {
                    failures += me_cycles(&l, identifier, &guid, xml, cycles, &cb);
                }
            }
            std::mem::forget(l);
        }
    }
    if failures > 0 {
        eprintln!("{failures} cycles returned a status other than fmi2OK");
        std::process::exit(1);
    }
}

/// The Model Exchange cycle of an FMU with `<ModelExchange>` (FMI 2.0): instantiate as
/// fmi2ModelExchange, initialize (the plant on the reduced ODE, the motors with L > 0), event
/// mode, 20 integrator steps of explicit Euler through SetTime/SetContinuousStates/GetDerivatives/
/// GetEventIndicators, an FMU state saved, serialized, deserialized and restored, terminate, free.
/// Returns the number of cycles with a status other than fmi2OK.
unsafe fn me_cycles(
    l: &libloading::Library,
    identifier: &str,
    guid: &CString,
    xml: &str,
    cycles: usize,
    cb: &Callbacks,
) -> usize {
    macro_rules! f {
        ($n:literal, $t:ty) => {
            *l.get::<$t>($n).expect(stringify!($n))
        };
    }
    type V = unsafe extern "C" fn(Comp, *mut f64, usize) -> c_int;
    let fns = Fmi2::load(l);
    let Fmi2 { inst, free, setup, enter, exit, term, set_real, .. } = fns;
    let set_int = f!(b"fmi2SetInteger", unsafe extern "C" fn(Comp, *const c_uint, usize, *const c_int) -> c_int);
    let new_states = f!(b"fmi2NewDiscreteStates", unsafe extern "C" fn(Comp, *mut [f64; 4]) -> c_int);
    let ct = f!(b"fmi2EnterContinuousTimeMode", unsafe extern "C" fn(Comp) -> c_int);
    let set_time = f!(b"fmi2SetTime", unsafe extern "C" fn(Comp, f64) -> c_int);
    let set_x = f!(b"fmi2SetContinuousStates", unsafe extern "C" fn(Comp, *const f64, usize) -> c_int);
    let get_x: V = f!(b"fmi2GetContinuousStates", V);
    let get_dx: V = f!(b"fmi2GetDerivatives", V);
    let get_z: V = f!(b"fmi2GetEventIndicators", V);
    let nx = xml.matches("derivative=\"").count();
    let nz: usize = xml
        .split("numberOfEventIndicators=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    let name = CString::new("me_cycle").unwrap();
    let mut failures = 0;
    let t0 = std::time::Instant::now();
    for _ in 0..cycles {
        let c = inst(name.as_ptr(), 0, guid.as_ptr(), std::ptr::null(), cb, 0, 0);
        assert!(!c.is_null(), "{identifier}: fmi2Instantiate(fmi2ModelExchange) failed");
        let mut st = setup(c, 0, 0.0, 0.0, 0, 0.0) | enter(c);
        if let Some(vr) = vr_of(xml, "formulation") {
            st |= set_int(c, &vr, 1, &3);
        }
        if let Some(vr) = vr_of(xml, "L") {
            st |= set_real(c, &vr, 1, &1e-3);
        }
        // fmi2EventInfo: five fmi2Booleans and a double, 32 bytes.
        let mut info = [0.0f64; 4];
        st |= exit(c) | new_states(c, &mut info) | ct(c);
        let (mut x, mut dx, mut z) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nz]);
        st |= get_x(c, x.as_mut_ptr(), nx);
        let h = 1e-4;
        for k in 0..20 {
            st |= set_time(c, k as f64 * h) | set_x(c, x.as_ptr(), nx);
            st |= get_dx(c, dx.as_mut_ptr(), nx) | get_z(c, z.as_mut_ptr(), nz);
            for (xi, di) in x.iter_mut().zip(&dx) {
                *xi += h * di;
            }
            if k == 10 {
                st |= fns.state_round_trip(c);
            }
        }
        st |= term(c);
        free(c);
        failures += (st != 0) as usize;
    }
    println!("{identifier}: {cycles} Model Exchange cycles in {:.2} s", t0.elapsed().as_secs_f64());
    failures
}

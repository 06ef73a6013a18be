//! The cycles of `fmu-cycles` through the FMI 3.0 functions of the libraries.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::Path;

use fmu_packaging::Manifest;

use super::{first_input, load, outputs};

type Inst = *mut c_void;
type LogFn = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

/// fmi3LogMessageCallback printing warnings and errors; `env` is the model identifier.
unsafe extern "C" fn log_message(env: *mut c_void, status: c_int, _cat: *const c_char, msg: *const c_char) {
    if status >= 1 {
        let model = if env.is_null() { "?".into() } else { CStr::from_ptr(env as *const c_char).to_string_lossy() };
        eprintln!("[{model}] status {status}: {}", CStr::from_ptr(msg).to_string_lossy());
    }
}

/// Runs the cycles (or, with `steps`, the per-step workload) of every FMU through FMI 3.0; the
/// process exit code.
pub fn run(lib_dir: &Path, cycles: usize, only: Option<&[String]>, steps: Option<usize>) -> i32 {
    let manifest = match Manifest::workspace() {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{e}");
            return 2;
        }
    };
    let mut failures = 0usize;
    for (lib, names) in manifest.libraries() {
        let path = lib_dir.join(lib);
        unsafe {
            // Loaded once and never unloaded (see main.rs), before its texts are asked: a library
            // loaded and closed only for its texts would take its statics with it, which valgrind
            // counts as lost.
            let (l, models) = load(&path, 3);
            // a library whose crate does not export FMI 3.0 serves no model through it
            if models.is_empty() {
                std::mem::forget(l);
                continue;
            }
            macro_rules! f {
                ($n:literal, $t:ty) => {
                    *l.get::<$t>($n).expect(stringify!($n))
                };
            }
            let inst = f!(
                b"fmi3InstantiateCoSimulation",
                unsafe extern "C" fn(
                    *const c_char,
                    *const c_char,
                    *const c_char,
                    bool,
                    bool,
                    bool,
                    bool,
                    *const u32,
                    usize,
                    *mut c_void,
                    Option<LogFn>,
                    *const c_void,
                ) -> Inst
            );
            let free = f!(b"fmi3FreeInstance", unsafe extern "C" fn(Inst));
            let enter =
                f!(b"fmi3EnterInitializationMode", unsafe extern "C" fn(Inst, bool, f64, f64, bool, f64) -> c_int);
            let exit = f!(b"fmi3ExitInitializationMode", unsafe extern "C" fn(Inst) -> c_int);
            let step = f!(
                b"fmi3DoStep",
                unsafe extern "C" fn(Inst, f64, f64, bool, *mut bool, *mut bool, *mut bool, *mut f64) -> c_int
            );
            let term = f!(b"fmi3Terminate", unsafe extern "C" fn(Inst) -> c_int);
            let set_f64 =
                f!(b"fmi3SetFloat64", unsafe extern "C" fn(Inst, *const u32, usize, *const f64, usize) -> c_int);
            let get_f64 =
                f!(b"fmi3GetFloat64", unsafe extern "C" fn(Inst, *const u32, usize, *mut f64, usize) -> c_int);
            let get_state = f!(b"fmi3GetFMUState", unsafe extern "C" fn(Inst, *mut *mut c_void) -> c_int);
            let set_state = f!(b"fmi3SetFMUState", unsafe extern "C" fn(Inst, *mut c_void) -> c_int);
            let free_state = f!(b"fmi3FreeFMUState", unsafe extern "C" fn(Inst, *mut *mut c_void) -> c_int);
            let ser_size =
                f!(b"fmi3SerializedFMUStateSize", unsafe extern "C" fn(Inst, *mut c_void, *mut usize) -> c_int);
            let ser = f!(b"fmi3SerializeFMUState", unsafe extern "C" fn(Inst, *mut c_void, *mut u8, usize) -> c_int);
            let deser =
                f!(b"fmi3DeserializeFMUState", unsafe extern "C" fn(Inst, *const u8, usize, *mut *mut c_void) -> c_int);
            for (identifier, token, xml) in &models {
                if only.is_some_and(|o| !o.contains(identifier)) || !names.contains(&identifier.as_str()) {
                    continue;
                }
                let input = [first_input(xml).expect("an input")];
                let token = CString::new(token.clone()).unwrap();
                let name = CString::new("cycle").unwrap();
                let env = CString::new(identifier.clone()).unwrap();
                let new = || {
                    let c = inst(
                        name.as_ptr(),
                        token.as_ptr(),
                        std::ptr::null(),
                        false,
                        false,
                        false,
                        false,
                        std::ptr::null(),
                        0,
                        env.as_ptr() as *mut c_void,
                        Some(log_message),
                        std::ptr::null(),
                    );
                    assert!(!c.is_null(), "{identifier}: fmi3InstantiateCoSimulation failed");
                    c
                };
                let (mut ev, mut term_sim, mut early, mut last) = (false, false, false, 0.0);
                let h = 0.8e-3;
                if let Some(n) = steps {
                    let outs = outputs(xml);
                    let mut y = vec![0.0; outs.len()];
                    let c = new();
                    let mut st = enter(c, false, 0.0, 0.0, false, 0.0) | exit(c);
                    let mut start = [0.0];
                    st |= get_f64(c, input.as_ptr(), 1, start.as_mut_ptr(), 1);
                    for k in 0..n {
                        let v = start[0] + 1e-6 * (k % 100) as f64;
                        st |= set_f64(c, input.as_ptr(), 1, &v, 1);
                        st |= step(c, k as f64 * h, h, true, &mut ev, &mut term_sim, &mut early, &mut last);
                        st |= get_f64(c, outs.as_ptr(), outs.len(), y.as_mut_ptr(), outs.len());
                    }
                    st |= term(c);
                    free(c);
                    failures += (st != 0) as usize;
                    println!("{identifier}: {n} steps (FMI 3.0)");
                    continue;
                }
                let t0 = std::time::Instant::now();
                for _ in 0..cycles {
                    let c = new();
                    let mut st = enter(c, false, 0.0, 0.0, false, 0.0) | exit(c);
                    let mut start = [0.0];
                    st |= get_f64(c, input.as_ptr(), 1, start.as_mut_ptr(), 1);
                    for k in 0..20 {
                        let v = start[0] + 1e-3 * k as f64;
                        st |= set_f64(c, input.as_ptr(), 1, &v, 1);
                        st |= step(c, k as f64 * h, h, true, &mut ev, &mut term_sim, &mut early, &mut last);
                        if k == 10 {
                            let mut s = std::ptr::null_mut();
                            st |= get_state(c, &mut s);
                            let mut n = 0usize;
                            st |= ser_size(c, s, &mut n);
                            let mut b = vec![0u8; n];
                            st |= ser(c, s, b.as_mut_ptr(), n);
                            let mut s2 = std::ptr::null_mut();
                            st |= deser(c, b.as_ptr(), n, &mut s2);
                            st |= set_state(c, s2);
                            st |= free_state(c, &mut s);
                            // s2 is left to fmi3FreeInstance, which frees every live state.
                        }
                    }
                    st |= term(c);
                    free(c);
                    if st != 0 {
                        failures += 1;
                    }
                }
                println!("{identifier}: {cycles} FMI 3.0 cycles in {:.2} s", t0.elapsed().as_secs_f64());
            }
            std::mem::forget(l);
        }
    }
    if failures > 0 {
        eprintln!("{failures} cycles returned a status other than fmi3OK");
        return 1;
    }
    0
}

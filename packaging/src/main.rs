//! `fmu-packaging [--lib-dir DIR] [--out DIR] [--only NAME,...] [--list]`: writes one
//! `<Name>.fmu` per model served by the FMU libraries (`libfmu_plant.so`: ParallelRobot,
//! DCMotors; `libfmu_controller.so`: AdaptiveBackstepping, Backstepping, AdaptivePD, PD):
//! `modelDescription.xml`, `binaries/linux64/<Name>.so` (the library, which serves all models of
//! its crate and picks one by GUID) and `documentation/index.html`.
//!
//! The XML and the HTML are asked from the very library that goes into the FMU
//! (`fivebar_fmi2_model_text`, generated from the variable table the FMI functions use), so the
//! GUID in modelDescription.xml is by construction the one the binary checks.
//! `scripts/build-fmus` builds the libraries in release mode and calls this.

use std::ffi::{c_char, c_int, CStr};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;

const LIBRARIES: &[&str] = &["libfmu_plant.so", "libfmu_controller.so"];

struct ModelTexts {
    identifier: String,
    guid: String,
    xml: String,
    html: String,
}

fn models_of(lib: &Path) -> Result<Vec<ModelTexts>, String> {
    unsafe {
        let l = libloading::Library::new(lib).map_err(|e| format!("cannot load {}: {e}", lib.display()))?;
        let count: libloading::Symbol<unsafe extern "C" fn() -> c_int> =
            l.get(b"fivebar_fmi2_model_count").map_err(|e| format!("{}: {e}", lib.display()))?;
        let text: libloading::Symbol<unsafe extern "C" fn(c_int, c_int) -> *const c_char> =
            l.get(b"fivebar_fmi2_model_text").map_err(|e| format!("{}: {e}", lib.display()))?;
        let get = |i: c_int, w: c_int| -> Result<String, String> {
            let p = text(i, w);
            if p.is_null() {
                return Err(format!("{}: model {i} has no text {w}", lib.display()));
            }
            Ok(CStr::from_ptr(p).to_string_lossy().into_owned())
        };
        let mut out = Vec::new();
        for i in 0..count() {
            let xml = get(i, 2)?;
            if xml.starts_with("<!--") {
                return Err(format!("{}: model {i}: {xml}", lib.display()));
            }
            out.push(ModelTexts { identifier: get(i, 0)?, guid: get(i, 1)?, xml, html: get(i, 3)? });
        }
        Ok(out)
    }
}

fn write_fmu(out: &Path, so: &[u8], m: &ModelTexts) -> Result<PathBuf, String> {
    let name = &m.identifier;
    let path = out.join(format!("{name}.fmu"));
    let file = fs::File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut z = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let exec = opts.unix_permissions(0o755);
    for (n, b, o) in [
        ("modelDescription.xml".to_string(), m.xml.as_bytes(), opts),
        (format!("binaries/linux64/{name}.so"), so, exec),
        ("documentation/index.html".to_string(), m.html.as_bytes(), opts),
    ] {
        z.start_file(n.as_str(), o).map_err(|e| format!("{name}: zip: {e}"))?;
        z.write_all(b).map_err(|e| format!("{name}: zip: {e}"))?;
    }
    z.finish().map_err(|e| format!("{name}: zip: {e}"))?;
    Ok(path)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut lib_dir = PathBuf::from("target/release");
    let mut out = PathBuf::from("target/fmu");
    let mut only: Option<Vec<String>> = None;
    let mut list = false;
    let mut i = 1;
    while i < args.len() {
        match args[i].as_str() {
            "--lib-dir" if i + 1 < args.len() => {
                lib_dir = PathBuf::from(&args[i + 1]);
                i += 1;
            }
            "--out" if i + 1 < args.len() => {
                out = PathBuf::from(&args[i + 1]);
                i += 1;
            }
            "--only" if i + 1 < args.len() => {
                only = Some(args[i + 1].split(',').map(str::to_string).collect());
                i += 1;
            }
            "--list" => list = true,
            a => {
                eprintln!("usage: fmu-packaging [--lib-dir DIR] [--out DIR] [--only NAME,...] [--list] (unknown argument {a})");
                std::process::exit(2);
            }
        }
        i += 1;
    }
    if !list {
        if let Err(e) = fs::create_dir_all(&out) {
            eprintln!("cannot create {}: {e}", out.display());
            std::process::exit(1);
        }
    }
    let mut failed = false;
    for lib in LIBRARIES {
        let lib_path = lib_dir.join(lib);
        let models = match models_of(&lib_path) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("[build-fmus] {e}");
                failed = true;
                continue;
            }
        };
        let so = match fs::read(&lib_path) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("[build-fmus] cannot read {}: {e}", lib_path.display());
                failed = true;
                continue;
            }
        };
        for m in models {
            if list {
                println!("{} {}", m.identifier, m.guid);
                continue;
            }
            if let Some(o) = &only {
                if !o.iter().any(|n| *n == m.identifier) {
                    continue;
                }
            }
            match write_fmu(&out, &so, &m) {
                Ok(p) => println!("[build-fmus] wrote {} (GUID {})", p.display(), m.guid),
                Err(e) => {
                    eprintln!("[build-fmus] {e}");
                    failed = true;
                }
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
}

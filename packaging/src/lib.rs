//! `fmu-packaging [--lib-dir DIR] [--out DIR] [--only NAME,...] [--list]`: writes one
//! `<Name>.fmu` per FMU of the workspace manifest `fmus.toml` ([`manifest`]):
//! `modelDescription.xml`, `binaries/linux64/<Name>.so` (the manifest's library, which serves all
//! models of its crate and picks one by GUID) and `documentation/index.html`.
//!
//! The XML and the HTML are asked from the very library that goes into the FMU
//! (`fivebar_fmi2_model_text`, generated from the variable table the FMI functions use), so the
//! GUID in modelDescription.xml is by construction the one the binary checks.
//! `scripts/build-fmus` builds the libraries in release mode and calls the binary.

use std::ffi::{c_char, c_int, CStr};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;

pub mod manifest;

pub use manifest::{FmuEntry, Manifest, Role};

pub struct ModelTexts {
    pub identifier: String,
    pub guid: String,
    pub xml: String,
    pub html: String,
    pub markdown: String,
}

/// The models a library serves, with their texts (from `fivebar_fmi2_model_text`).
pub fn models_of(lib: &Path) -> Result<Vec<ModelTexts>, String> {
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
            out.push(ModelTexts {
                identifier: get(i, 0)?,
                guid: get(i, 1)?,
                xml,
                html: get(i, 3)?,
                markdown: get(i, 4)?,
            });
        }
        Ok(out)
    }
}

/// The texts of the models `expected` (manifest order) from library `lib`, which must serve
/// exactly these models: one the library serves but the manifest does not list, or one the
/// manifest lists but the library does not serve, is an error naming both lists.
pub fn models_as_listed(lib: &Path, expected: &[&str]) -> Result<Vec<ModelTexts>, String> {
    let mut served = models_of(lib)?;
    let mut have: Vec<String> = served.iter().map(|m| m.identifier.clone()).collect();
    let mut want: Vec<String> = expected.iter().map(|s| s.to_string()).collect();
    have.sort();
    want.sort();
    if have != want {
        return Err(format!(
            "{} serves the models {have:?} but fmus.toml lists {want:?} for it; make fmus.toml and the crate agree",
            lib.display()
        ));
    }
    let mut out = Vec::with_capacity(expected.len());
    for name in expected {
        let i = served.iter().position(|m| m.identifier == *name).expect("checked above");
        out.push(served.swap_remove(i));
    }
    Ok(out)
}

/// Writes `<out>/<identifier>.fmu` with the library bytes `so`.
pub fn write_fmu(out: &Path, so: &[u8], m: &ModelTexts) -> Result<PathBuf, String> {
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

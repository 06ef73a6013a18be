//! `fmu-packaging [--lib-dir DIR] [--out DIR] [--only NAME,...] [--list]`: writes one
//! `<Name>.fmu` per FMU of the workspace manifest `fmus.toml` ([`manifest`]) and FMI version:
//! FMI 2.0 `<out>/<Name>.fmu` with `binaries/linux64/<Name>.so`, FMI 3.0 `<out>/fmi3/<Name>.fmu`
//! with `binaries/x86_64-linux/<Name>.so` (the manifest's library, which serves all models of its
//! crate in both versions and picks one by GUID/instantiation token), each with its version's
//! `modelDescription.xml` and `documentation/index.html`.
//!
//! The XML and the HTML are asked from the very library that goes into the FMU
//! (`fivebar_model_text`, generated from the variable table the FMI functions use), so the GUID in modelDescription.xml is by construction the one the binary
//! checks.
//! `scripts/build-fmus` builds the libraries in release mode and calls the binary.

use std::ffi::{c_char, c_int, CStr};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;

pub mod manifest;

pub use manifest::{FmuEntry, Interface, Manifest, Role, Served};

pub struct ModelTexts {
    /// The FMI version (2 or 3) of the texts.
    pub fmi: u8,
    pub identifier: String,
    pub guid: String,
    pub xml: String,
    pub html: String,
    pub markdown: String,
}

/// The models a library serves through FMI `fmi` (2 or 3), with their texts, from its
/// `fivebar_model_text` (models 0, 1, ... until the first without a modelIdentifier). A library
/// that does not export version `fmi` serves no model through it.
pub fn models_of_version(lib: &Path, fmi: u8) -> Result<Vec<ModelTexts>, String> {
    if !matches!(fmi, 2 | 3) {
        return Err(format!("FMI version {fmi} is not built; use 2 or 3"));
    }
    unsafe {
        let l = libloading::Library::new(lib).map_err(|e| format!("cannot load {}: {e}", lib.display()))?;
        type Text = unsafe extern "C" fn(c_int, c_int, *const c_char) -> *const c_char;
        let text: libloading::Symbol<Text> = l
            .get(b"fivebar_model_text")
            .map_err(|e| format!("{}: {e}; the library was not built with fivebar_fmi::export!", lib.display()))?;
        let get = |i: c_int, key: &CStr| -> Option<String> {
            let p = text(fmi as c_int, i, key.as_ptr());
            (!p.is_null()).then(|| CStr::from_ptr(p).to_string_lossy().into_owned())
        };
        let need = |i: c_int, key: &CStr| -> Result<String, String> {
            get(i, key).ok_or_else(|| format!("{}: model {i} has no text {}", lib.display(), key.to_string_lossy()))
        };
        let mut out = Vec::new();
        for i in 0.. {
            let Some(identifier) = get(i, c"modelIdentifier") else { break };
            let xml = need(i, c"modelDescription.xml")?;
            if xml.starts_with("<!--") {
                return Err(format!("{}: model {i}: {xml}", lib.display()));
            }
            out.push(ModelTexts {
                fmi,
                identifier,
                guid: need(i, c"guid")?,
                xml,
                html: need(i, c"documentation/index.html")?,
                // The variable table of docs/fmi.md is the FMI 2.0 one.
                markdown: if fmi == 2 { need(i, c"variables.md")? } else { String::new() },
            });
        }
        Ok(out)
    }
}

/// The texts of the models `expected` (manifest order) from library `lib`, which must serve
/// exactly these models: one the library serves but the manifest does not list, or one the
/// manifest lists but the library does not serve, is an error naming both lists.
pub fn models_as_listed(lib: &Path, expected: &[&str]) -> Result<Vec<ModelTexts>, String> {
    models_as_listed_for(lib, expected, 2)
}

/// [`models_as_listed`] for FMI version `fmi`: a library that exports the version must serve
/// exactly `expected` through it; one that does not export it (its crate's `export!` line does
/// not name the version) serves nothing through it, and the answer is empty. An empty `expected`
/// asks nothing of the library.
pub fn models_as_listed_for(lib: &Path, expected: &[&str], fmi: u8) -> Result<Vec<ModelTexts>, String> {
    if expected.is_empty() {
        return Ok(Vec::new());
    }
    let mut served = models_of_version(lib, fmi)?;
    if served.is_empty() {
        return Ok(served);
    }
    let mut have: Vec<String> = served.iter().map(|m| m.identifier.clone()).collect();
    let mut want: Vec<String> = expected.iter().map(|s| s.to_string()).collect();
    have.sort();
    want.sort();
    if have != want {
        return Err(format!(
            "{} serves the models {have:?} through FMI {fmi} but fmus.toml lists {want:?} for it; make fmus.toml and the crate agree",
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

/// The texts of the models `names` (its manifest entries) in every FMI version library `lib`
/// exports, FMI 2.0 first: each version it exports must serve exactly these models
/// ([`models_as_listed_for`]), and a model served through no version is an error naming the remedy.
pub fn models_of_library(lib: &Path, names: &[&str]) -> Result<Vec<ModelTexts>, String> {
    let mut texts = models_as_listed_for(lib, names, 2)?;
    texts.extend(models_as_listed_for(lib, names, 3)?);
    if let Some(missing) = names.iter().find(|n| !texts.iter().any(|m| m.identifier == **n)) {
        return Err(format!(
            "{}: fmus.toml lists {missing}, but the library serves it through no FMI version; add it to its crate's fivebar_fmi::export! line",
            lib.display()
        ));
    }
    Ok(texts)
}

/// What the libraries in `lib_dir` serve of each model of `manifest`, in manifest order: the FMI
/// versions its library exports it for and its interfaces (Model Exchange when its description
/// has `<ModelExchange>`), from [`models_of_library`].
pub fn served(manifest: &Manifest, lib_dir: &Path) -> Result<Vec<(String, Served)>, String> {
    let mut by_name = Vec::new();
    for (lib, names) in manifest.libraries() {
        let texts = models_of_library(&lib_dir.join(lib), &names)?;
        for name in names {
            let of = texts.iter().filter(|m| m.identifier == name);
            let fmi = of.clone().map(|m| m.fmi).collect();
            let mut interfaces = vec![Interface::CoSimulation];
            if of.clone().any(|m| m.xml.contains("<ModelExchange ")) {
                interfaces.push(Interface::ModelExchange);
            }
            by_name.push((name.to_string(), Served { fmi, interfaces }));
        }
    }
    Ok(manifest.names().into_iter().filter_map(|n| by_name.iter().find(|(m, _)| m == n).cloned()).collect())
}

/// Writes `<out>/<identifier>.fmu` (FMI 2.0) or `<out>/fmi3/<identifier>.fmu` (FMI 3.0) with the
/// library bytes `so`.
pub fn write_fmu(out: &Path, so: &[u8], m: &ModelTexts) -> Result<PathBuf, String> {
    let name = &m.identifier;
    let (dir, platform) = match m.fmi {
        3 => (out.join("fmi3"), "x86_64-linux"),
        _ => (out.to_path_buf(), "linux64"),
    };
    fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let path = dir.join(format!("{name}.fmu"));
    let file = fs::File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut z = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let exec = opts.unix_permissions(0o755);
    for (n, b, o) in [
        ("modelDescription.xml".to_string(), m.xml.as_bytes(), opts),
        (format!("binaries/{platform}/{name}.so"), so, exec),
        ("documentation/index.html".to_string(), m.html.as_bytes(), opts),
    ] {
        z.start_file(n.as_str(), o).map_err(|e| format!("{name}: zip: {e}"))?;
        z.write_all(b).map_err(|e| format!("{name}: zip: {e}"))?;
    }
    z.finish().map_err(|e| format!("{name}: zip: {e}"))?;
    Ok(path)
}

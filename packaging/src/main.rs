//! `fmu-packaging --lib-dir DIR --out DIR [--only NAME,...]`: writes one `<Name>.fmu` per model:
//! `modelDescription.xml` (from the model's variable table), `binaries/linux64/<Name>.so` (the
//! crate's cdylib, which serves all models of its crate and picks one by GUID) and
//! `documentation/index.html`.
//!
//! `scripts/build-fmus` builds the cdylibs in release mode and calls this.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use fivebar_fmi2::ModelEntry;
use zip::write::SimpleFileOptions;

/// Every FMU: (the cdylib file name, the models it serves).
fn fmus() -> Vec<(&'static str, Vec<ModelEntry>)> {
    vec![("libfmu_plant.so", fmu_plant::fmi2_models())]
}

fn write_fmu(out: &Path, lib: &Path, e: &ModelEntry) -> Result<PathBuf, String> {
    let spec = (e.spec)();
    let info = &spec.info;
    let name = info.model_identifier;
    let xml = info.to_xml().map_err(|e| format!("{name}: {e}"))?;
    let html = info.to_html();
    let so = fs::read(lib).map_err(|e| format!("cannot read {}: {e}", lib.display()))?;
    let path = out.join(format!("{name}.fmu"));
    let file = fs::File::create(&path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut z = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let exec = opts.unix_permissions(0o755);
    let so_name = format!("binaries/linux64/{name}.so");
    for (n, b, o) in [
        ("modelDescription.xml".to_string(), xml.as_bytes(), opts),
        (so_name, so.as_slice(), exec),
        ("documentation/index.html".to_string(), html.as_bytes(), opts),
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
            "--list" => {
                for (_, models) in fmus() {
                    for m in models {
                        let s = (m.spec)();
                        println!("{} {}", s.info.model_identifier, s.guid);
                    }
                }
                return;
            }
            a => {
                eprintln!("usage: fmu-packaging [--lib-dir DIR] [--out DIR] [--only NAME,...] [--list] (unknown argument {a})");
                std::process::exit(2);
            }
        }
        i += 1;
    }
    if let Err(e) = fs::create_dir_all(&out) {
        eprintln!("cannot create {}: {e}", out.display());
        std::process::exit(1);
    }
    let mut failed = false;
    for (lib, models) in fmus() {
        let lib_path = lib_dir.join(lib);
        for m in models {
            let name = (m.spec)().info.model_identifier;
            if let Some(o) = &only {
                if !o.iter().any(|n| n == name) {
                    continue;
                }
            }
            match write_fmu(&out, &lib_path, &m) {
                Ok(p) => println!("[build-fmus] wrote {}", p.display()),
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

//! The `fmu-packaging` command: see the library documentation.
//!
//! `--list --json` prints the checked manifest's entries as JSON without reading any library:
//! the Python package's reading of `fmus.toml` (`fivebar.manifest`), so that the manifest is
//! parsed and checked here only. With `--resolve` each entry also carries the FMI versions and
//! interfaces its library in `--lib-dir` serves it in ([`fmu_packaging::served`]), which the
//! manifest does not repeat. `--manifest FILE` reads FILE instead of the `fmus.toml` compiled in.

use std::borrow::Cow;
use std::fs;
use std::path::PathBuf;

use fmu_packaging::{models_of_library, served, write_fmu, Manifest};

const USAGE: &str = "usage: fmu-packaging [--lib-dir DIR] [--out DIR] [--only NAME,...] [--list [--json [--resolve]]] [--markdown] [--manifest FILE]";

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut lib_dir = PathBuf::from("target/release");
    let mut out = PathBuf::from("target/fmu");
    let mut only: Option<Vec<String>> = None;
    let mut list = false;
    let mut json = false;
    let mut resolve = false;
    let mut markdown = false;
    let mut manifest_file: Option<PathBuf> = None;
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
            "--manifest" if i + 1 < args.len() => {
                manifest_file = Some(PathBuf::from(&args[i + 1]));
                i += 1;
            }
            "--list" => list = true,
            "--json" => json = true,
            "--resolve" => resolve = true,
            "--markdown" => markdown = true,
            a => {
                eprintln!("{USAGE} (unknown argument {a})");
                std::process::exit(2);
            }
        }
        i += 1;
    }
    if (json && !list) || (resolve && !json) {
        eprintln!("{USAGE} (--json goes with --list, --resolve with --json)");
        std::process::exit(2);
    }
    if !list && !markdown {
        if let Err(e) = fs::create_dir_all(&out) {
            eprintln!("cannot create {}: {e}", out.display());
            std::process::exit(1);
        }
    }
    let read = match &manifest_file {
        Some(path) => match fs::read_to_string(path) {
            Ok(text) => Manifest::parse(&text).map(Cow::Owned),
            Err(e) => Err(format!("cannot read {}: {e}", path.display())),
        },
        None => Manifest::workspace().map(Cow::Borrowed),
    };
    let manifest = match read {
        Ok(m) => m,
        Err(e) => {
            eprintln!("[build-fmus] {e}");
            std::process::exit(1);
        }
    };
    // the manifest's entries alone: no library is read, so this works before the crates are built
    if json && !resolve {
        print!("{}", manifest.to_json(None));
        return;
    }
    if json {
        match served(&manifest, &lib_dir) {
            Ok(s) => print!("{}", manifest.to_json(Some(&s))),
            Err(e) => {
                eprintln!("[build-fmus] {e}; build the libraries with scripts/build-fmus");
                std::process::exit(1);
            }
        }
        return;
    }
    if let Some(o) = &only {
        if let Some(bad) = o.iter().find(|n| manifest.get(n).is_none()) {
            eprintln!("[build-fmus] --only {bad}: no such FMU in fmus.toml (have {:?})", manifest.names());
            std::process::exit(2);
        }
    }
    let mut failed = false;
    for (lib, names) in manifest.libraries() {
        let lib_path = lib_dir.join(lib);
        let models = match models_of_library(&lib_path, &names) {
            // --list and --markdown describe the FMI 2.0 interface (the GUIDs are the same in both).
            Ok(m) => m.into_iter().filter(|m| !(list || markdown) || m.fmi == 2).collect(),
            Err(e) => {
                eprintln!("[build-fmus] {e}");
                failed = true;
                Vec::new()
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
            if markdown {
                println!("{}", m.markdown);
                continue;
            }
            if let Some(o) = &only {
                if !o.contains(&m.identifier) {
                    continue;
                }
            }
            match write_fmu(&out, &so, &m) {
                Ok(p) => println!(
                    "[build-fmus] wrote {} (FMI {}.0{}, GUID {})",
                    p.display(),
                    m.fmi,
                    if m.xml.contains("<ModelExchange ") { ", co-simulation and model exchange" } else { "" },
                    m.guid
                ),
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

//! The workspace manifest `fmus.toml` agrees with cargo and with the built libraries: each
//! listed crate is a workspace member that builds the listed cdylib and that this crate depends
//! on (so cargo builds it before the tests), and each library serves exactly the models the
//! manifest lists for it.

use std::path::{Path, PathBuf};

use integration_tests::fmu::*;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn cargo_toml(dir: &Path) -> toml::Table {
    let p = dir.join("Cargo.toml");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    text.parse().unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn each_listed_crate_is_a_member_that_builds_the_listed_cdylib() {
    let ws = cargo_toml(&root());
    let members: Vec<&str> =
        ws["workspace"]["members"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    let this = cargo_toml(&root().join("tests"));
    for f in &manifest().fmu {
        let member = members
            .iter()
            .map(|m| (m, cargo_toml(&root().join(m))))
            .find(|(_, t)| t["package"]["name"].as_str() == Some(f.krate.as_str()));
        let Some((dir, t)) = member else { panic!("{}: crate {} is not a workspace member", f.name, f.krate) };
        let lib = t.get("lib").and_then(|l| l.as_table()).unwrap_or_else(|| panic!("{dir}/Cargo.toml has no [lib]"));
        let types: Vec<&str> = lib["crate-type"].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect();
        assert!(types.contains(&"cdylib"), "{dir}: crate-type {types:?} has no cdylib");
        let stem = lib.get("name").and_then(|n| n.as_str()).map(str::to_string).unwrap_or(f.krate.replace('-', "_"));
        assert_eq!(
            f.library,
            format!("lib{stem}.so"),
            "{}: fmus.toml's library is not the cdylib of {}",
            f.name,
            f.krate
        );
        assert!(
            this["dependencies"].as_table().unwrap().contains_key(&f.krate),
            "tests/Cargo.toml does not depend on {} (needed so that cargo builds {} before the tests)",
            f.krate,
            f.library
        );
    }
}

#[test]
fn each_library_serves_exactly_its_listed_models() {
    let mut seen = Vec::new();
    for (lib, names) in manifest().libraries() {
        let texts = fmu_packaging::models_as_listed(&lib_dir().join(lib), &names).unwrap();
        for (t, n) in texts.iter().zip(&names) {
            assert_eq!(&t.identifier, n);
            assert!(
                t.xml.contains(&format!("modelIdentifier=\"{n}\"")),
                "{n}: modelDescription.xml names another model"
            );
        }
        seen.extend(names);
    }
    assert_eq!(seen.len(), all().len());
    // A list that differs from what a library serves is refused, naming both lists.
    let (lib, names) = &manifest().libraries()[0];
    let err = fmu_packaging::models_as_listed(&lib_dir().join(lib), &names[1..]).map(|_| ()).unwrap_err();
    assert!(err.contains("fmus.toml lists") && err.contains(names[0]), "{err}");
}

//! The oracles are test support: none of them is defined in the library's sources (core/src),
//! so no build of fivebar-core compiles them.

use std::path::Path;

const ORACLES: [&str; 4] = ["residual_reference", "derivative_reference", "sample_reference", "law_at_reference"];

fn rust_files(dir: &Path, out: &mut Vec<(String, String)>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push((p.display().to_string(), std::fs::read_to_string(&p).unwrap()));
        }
    }
}

#[test]
fn no_oracle_is_defined_in_the_library() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 20, "read only {} files under {}", files.len(), src.display());
    let found: Vec<String> = files
        .iter()
        .flat_map(|(path, text)| {
            ORACLES.iter().filter(|o| text.contains(&format!("fn {o}("))).map(move |o| format!("{path}: fn {o}"))
        })
        .collect();
    assert!(found.is_empty(), "oracles in the library (they belong in core/oracles):\n{}", found.join("\n"));
}

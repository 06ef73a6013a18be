//! The floors check: every module of a crate lives on one floor (a top-level module of its
//! `src/`), and code on a floor uses only its own floor and the floors below it. The check reads
//! the paths in the code of every file (`crate::floor::...`, `$crate::floor::...` in macros, and
//! `super::...` resolved against the file's module; comments are skipped), so an arrow running
//! back up fails it. Each crate's own test names its floors and calls [`assert_floors`].

use std::path::{Path, PathBuf};

fn floor_of(floors: &[&str], name: &str) -> Option<usize> {
    floors.iter().position(|f| *f == name)
}

/// The module path of a file relative to src/ ("plant/dae.rs" → [plant, dae], "plant/mod.rs" →
/// [plant], "lib.rs" → []).
fn module_path(rel: &str) -> Vec<String> {
    let mut parts: Vec<String> = rel.trim_end_matches(".rs").split('/').map(str::to_string).collect();
    if matches!(parts.last().map(String::as_str), Some("mod") | Some("lib")) {
        parts.pop();
    }
    parts
}

/// The code of a line without its `//` comment (doc comments included).
fn code_of(line: &str) -> &str {
    match line.find("//") {
        Some(i) => &line[..i],
        None => line,
    }
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The floors that the paths of one line of code in the module `module` name, with the path as
/// written: `crate::x::...` names x; `super::...` is resolved against `module`; a group
/// `crate::{x::..., y::...}` names each of x, y.
fn named_floors(floors: &[&str], module: &[String], code: &str) -> Vec<(String, String)> {
    let c: Vec<char> = code.chars().collect();
    let at = |i: usize, kw: &str| c[i..].iter().take(kw.len()).copied().eq(kw.chars());
    let ident_at = |i: usize| -> String { c[i..].iter().take_while(|ch| is_ident_char(**ch)).collect() };
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        let starts_word = i == 0 || !(is_ident_char(c[i - 1]) || c[i - 1] == ':');
        let mut base: Vec<String> = if starts_word && at(i, "crate::") {
            Vec::new()
        } else if starts_word && at(i, "super::") {
            module.to_vec()
        } else {
            i += 1;
            continue;
        };
        let start = i;
        // Leading `super::` segments pop the base; then one segment or a `{...}` group.
        let mut j = if at(i, "crate::") { i + "crate::".len() } else { i };
        while at(j, "super::") {
            base.pop();
            j += "super::".len();
        }
        let mut firsts = Vec::new();
        if c.get(j) == Some(&'{') {
            let (mut depth, mut item_start) = (0usize, true);
            let mut k = j;
            while k < c.len() {
                match c[k] {
                    '{' => {
                        depth += 1;
                        item_start = depth == 1;
                    }
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    ',' if depth == 1 => item_start = true,
                    ch if item_start && is_ident_char(ch) => {
                        firsts.push(ident_at(k));
                        item_start = false;
                    }
                    _ => {}
                }
                k += 1;
            }
            j = k;
        } else {
            let id = ident_at(j);
            j += id.chars().count();
            firsts.push(id);
        }
        for id in firsts {
            let mut target = base.clone();
            target.push(id);
            if floor_of(floors, &target[0]).is_some() {
                out.push((target[0].clone(), c[start..j.min(c.len())].iter().collect()));
            }
        }
        i = j.max(i + 1);
    }
    out
}

/// Every use of a higher floor of `floors` (lowest first) in `files` (path relative to src/,
/// text), as readable lines.
pub fn violations(floors: &[&str], files: &[(String, String)]) -> Vec<String> {
    let mut found = Vec::new();
    for (rel, text) in files {
        let module = module_path(rel);
        let Some(own) = module.first().and_then(|m| floor_of(floors, m)) else {
            continue; // lib.rs: the crate root declares the floors
        };
        for (n, line) in text.lines().enumerate() {
            for (target, path) in named_floors(floors, &module, code_of(line)) {
                let to = floor_of(floors, &target).unwrap();
                if to > own {
                    found.push(format!(
                        "src/{rel}:{}: `{path}` runs from floor {} ({}) up to floor {} ({})",
                        n + 1,
                        own + 1,
                        floors[own],
                        to + 1,
                        floors[to]
                    ));
                }
            }
        }
    }
    found
}

/// Every .rs file under `dir`, as (path relative to `root`, text), in path order.
pub fn rust_files(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, root, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
            out.push((rel, std::fs::read_to_string(&p).unwrap()));
        }
    }
}

/// Asserts the floors of the crate whose sources are `src`: every module under it lives on one
/// of `floors` (lowest first; the crate root only declares them), at least `min_files` files were
/// read, and no path in the code runs from a floor up to a higher one.
pub fn assert_floors(src: &Path, floors: &[&str], min_files: usize) {
    let mut files = Vec::new();
    rust_files(src, src, &mut files);
    for (rel, _) in &files {
        let m = module_path(rel);
        assert!(
            m.is_empty() || floor_of(floors, &m[0]).is_some(),
            "src/{rel} is on no floor; put it under one of {floors:?}"
        );
    }
    assert!(files.len() >= min_files, "read only {} files under {}", files.len(), src.display());
    let v = violations(floors, &files);
    assert!(v.is_empty(), "arrows running back up:\n{}", v.join("\n"));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The floors of fivebar-core, as the example of the detection test.
    const CORE: [&str; 5] = ["sundials", "physics", "plant", "control", "sim"];

    #[test]
    fn the_check_detects_arrows_running_up() {
        let file = |rel: &str, text: &str| vec![(rel.to_string(), text.to_string())];
        // The arrow this layout removed: the fused physics importing the controller's trigonometry.
        let v = violations(&CORE, &file("physics/fast.rs", "use crate::control::fast::{sin_cos, LinkTrig};\n"));
        assert_eq!(v.len(), 1, "{v:?}");
        assert!(v[0].contains("floor 2 (physics) up to floor 4 (control)"), "{v:?}");
        // `super::super::` out of a floor, a path inside an expression, a nested group.
        assert_eq!(violations(&CORE, &file("sundials/ida.rs", "use super::super::plant::PlantError;")).len(), 1);
        assert_eq!(violations(&CORE, &file("plant/dae.rs", "    let x = crate::sim::closed_loop::run(1);")).len(), 1);
        assert_eq!(violations(&CORE, &file("control/laws.rs", "use crate::{physics::Vec2, sim::Series};")).len(), 1);
        // Downward and sideways arrows, comments and other crates pass.
        let ok = "use crate::physics::fast::LinkTrig;\nuse super::dae::ANGLE_SCALE;\n\
                  // see crate::sim::closed_loop\nuse other::sim::X; let y = my_crate::sim::z;\n";
        assert!(violations(&CORE, &file("plant/ode.rs", ok)).is_empty());
        // `super::` from a floor's mod.rs leaves the floor: super::sim from plant/mod.rs is upward.
        assert_eq!(violations(&CORE, &file("plant/mod.rs", "use super::sim::closed_loop;")).len(), 1);
        assert_eq!(violations(&CORE, &file("plant/mod.rs", "use super::physics::Vec2;")).len(), 0);
        // Modules nested in a floor's folder (plant/dae/, plant/ode/, control/sampled/): their
        // `super::` paths resolve inside the floor, and one `super::` per level leaves it.
        assert_eq!(module_path("plant/dae/solver.rs"), ["plant", "dae", "solver"]);
        assert_eq!(module_path("control/sampled/mod.rs"), ["control", "sampled"]);
        let inside = "use super::super::block_lu::GglBlockLu;\nuse super::{put4, DaeEquations};\n\
                      use super::super::super::physics::Vec2;\n";
        assert!(violations(&CORE, &file("plant/dae/solver.rs", inside)).is_empty());
        assert_eq!(violations(&CORE, &file("plant/dae/solver.rs", "use super::super::super::sim::Series;")).len(), 1);
        assert_eq!(
            violations(&CORE, &file("control/sampled/config.rs", "let x = crate::sim::closed_loop::run(1);")).len(),
            1
        );
        assert_eq!(violations(&CORE, &file("control/sampled/mod.rs", "use super::super::sim::closed_loop;")).len(), 1);
        assert!(violations(&CORE, &file("control/sampled/mod.rs", "use super::super::plant::motor::MotorConstants;"))
            .is_empty());
    }
}

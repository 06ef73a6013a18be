//! The floors of `fivebar-fmi`: every module under fmi/src lives on one floor, and code on a
//! floor uses only its own floor and the floors below it. From the bottom up:
//!
//! 1. `state_table` (the FMI versions, interfaces, states and the table of allowed calls),
//! 2. `types` (the C types of FMI 2.0 and 3.0, the status),
//! 3. `model` (what a model implements: the traits, the variable table, the declaration),
//! 4. `logger` (the importer's callback and the log categories),
//! 5. `instance` (the generic instance, by concern),
//! 6. `abi` (the C functions per version and interface, and the export macro).
//!
//! The crate root only declares the floors and re-exports the names a model crate uses.

use std::path::Path;

/// The floors, lowest first.
const FLOORS: [&str; 6] = ["state_table", "types", "model", "logger", "instance", "abi"];

#[test]
fn no_import_runs_from_a_lower_floor_to_a_higher_one() {
    fivebar_floors::assert_floors(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), &FLOORS, 20);
}

//! The floors of `fivebar-core`: every module under core/src lives on one floor, and code on a
//! floor uses only its own floor and the floors below it. From the bottom up:
//!
//! 1. `sundials` (the SUNDIALS layer, numerics only),
//! 2. `physics` (parameters, kinematics, dynamics, the fast trigonometry),
//! 3. `plant` (the DAE and ODE plants, each its equations and its solver in plant/dae/ and
//!    plant/ode/, the RK4 plant, the DC motors),
//! 4. `control` (laws, trajectories, the sampled controller with its configuration and sampling
//!    schedule in control/sampled/),
//! 5. `sim` (the closed loops).
//!
//! The check itself is the crate fivebar-floors (tests/floors), shared with the FMI layer.

use std::path::Path;

/// The floors, lowest first.
const FLOORS: [&str; 5] = ["sundials", "physics", "plant", "control", "sim"];

#[test]
fn no_import_runs_from_a_lower_floor_to_a_higher_one() {
    fivebar_floors::assert_floors(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), &FLOORS, 21);
}

//! The GGL DAE keeps the position and velocity constraints, |φ| ≤ 1e-10 m and
//! |Φ_q' v| ≤ 1e-10 m/s, over 2 s of scenario (b); the index-1 DAE, which only enforces the
//! acceleration-level constraint, drifts off both (printed next to it, and required to be
//! visibly larger, since that is the point of GGL).
mod plant_common;

use fivebar_core::physics::RobotParams;
use fivebar_core::plant::{Formulation, PlantConfig};
use plant_common::*;

#[test]
fn ggl_keeps_constraints_index1_drifts() {
    let d = PlantConfig::default();
    for (rtol, atol) in [(d.rtol, d.atol), (1e-10, 1e-12)] {
        let ggl = run(config(Formulation::Ggl, RobotParams::thesis(), rtol, atol), Scenario::Sine, 2.0, 0.0);
        let idx1 = run(config(Formulation::Index1, RobotParams::thesis(), rtol, atol), Scenario::Sine, 2.0, 0.0);
        assert!(ggl.error.is_none() && idx1.error.is_none(), "{:?} {:?}", ggl.error, idx1.error);
        assert!((ggl.last().t - 2.0).abs() < 1e-9);
        println!(
            "(b) over 2 s at rtol {rtol:e}, atol {atol:e}:\n  GGL     max |φ| = {:.2e} m, max |Φ_q' v| = {:.2e} m/s\n  index 1 max |φ| = {:.2e} m, max |Φ_q' v| = {:.2e} m/s (final {:.2e} m, {:.2e} m/s)",
            ggl.max_phi(),
            ggl.max_phi_dot(),
            idx1.max_phi(),
            idx1.max_phi_dot(),
            idx1.last().phi_norm,
            idx1.last().phi_dot_norm
        );
        assert!(ggl.max_phi() <= 1e-10, "GGL |φ| = {:e} m", ggl.max_phi());
        assert!(ggl.max_phi_dot() <= 1e-10, "GGL |Φ_q' v| = {:e} m/s", ggl.max_phi_dot());
        assert!(idx1.max_phi() > 10.0 * ggl.max_phi(), "index 1 should drift in position");
        assert!(idx1.max_phi_dot() > 10.0 * ggl.max_phi_dot(), "index 1 should drift in velocity");
    }
}

//! Energy. In free fall (d) the mechanical energy is conserved to a relative
//! 1e-8 by every formulation at tight tolerance; in (a)-(c) the change of energy equals the work
//! of the joint torques, ∫ (q̇1 u1 + q̇2 u2) dt, to the same order. Under zero-order hold the work
//! of one step is exactly u·(q(t+h) - q(t)), so it is integrated without quadrature error.
mod plant_common;

use fivebar_core::physics::dynamics::kinetic_energy;
use fivebar_core::physics::RobotParams;
use fivebar_core::plant::Formulation;
use plant_common::*;

/// Tight tolerances (rtol, atol). atol must be small against the velocities of the damped runs
/// (a)-(c) (~0.1 rad/s): BDF's numerical dissipation is controlled by the velocity weights.
const TIGHT: (f64, f64) = (1e-12, 1e-14);
const FORMS: [Formulation; 3] = [Formulation::Ggl, Formulation::Index1, Formulation::ReducedOde];

#[test]
fn free_fall_conserves_energy() {
    let theta = RobotParams::thesis().theta();
    for f in FORMS {
        let tr = run(config(f, RobotParams::thesis(), TIGHT.0, TIGHT.1), Scenario::FreeFall, 2.0, 0.2);
        assert!(tr.error.is_none(), "{f:?}: {:?}", tr.error);
        assert!(tr.last().singularity.abs() <= 0.2 && tr.last().t > 0.3, "{f:?} did not fall: {:?}", tr.last());
        let e0 = tr.out[0].energy;
        let drift = tr.out.iter().map(|o| (o.energy - e0).abs()).fold(0.0, f64::max) / e0.abs();
        let tmax = tr.out.iter().map(|o| kinetic_energy(&theta, &o.q, &o.qd)).fold(0.0, f64::max);
        println!(
            "(d) {f:?}: fell for {:.4} s, kinetic energy up to {tmax:.3} J of E0 = {e0:.4} J, relative energy drift {drift:.2e}",
            tr.last().t
        );
        assert!(tmax > 1.0, "the fall converts energy");
        assert!(drift <= 1e-8, "{f:?}: relative energy drift {drift:e}");
    }
}

#[test]
fn energy_change_equals_motor_work() {
    for s in &ALL[..3] {
        for f in FORMS {
            let tr = run(config(f, RobotParams::thesis(), TIGHT.0, TIGHT.1), *s, 2.0, 0.0);
            assert!(tr.error.is_none(), "{} {f:?}: {:?}", s.name(), tr.error);
            let e0 = tr.out[0].energy;
            let wmax = tr.work.iter().map(|w| w.abs()).fold(0.0, f64::max);
            let err = tr.max_energy_balance_error();
            let rel = err / e0.abs();
            println!(
                "{:<20} {f:<10}: |W| up to {wmax:.3} J, max |E - E0 - W| = {err:.2e} J (relative to E0 {rel:.2e}, to max |W| {:.2e})",
                s.name(),
                err / wmax,
                f = format!("{f:?}")
            );
            assert!(wmax > 0.1, "{}: the motors do work", s.name());
            assert!(rel <= 1e-8, "{} {f:?}: energy balance error {err:e} J", s.name());
        }
    }
}

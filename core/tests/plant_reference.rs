//! Each formulation against an independent tight reference: the GGL DAE at rtol 1e-13, over
//! scenarios (a)-(d) of `plant_common` (2 s, 0.8 ms zero-order-hold steps, (d) stopped at
//! |sin(q1+q3-q2-q4)| = 0.2 as in `plant_dae_vs_ode.rs`).
//!
//! The reduced ODE (ARKODE, Dormand-Prince) must stay within its own relative tolerance of the
//! reference at the default tolerances (rtol 1e-8): a one-step method loses nothing at the
//! 2500 restarts. The errors of the DAE plants, which do, are printed for the record
//! (docs/model.md quotes them).
mod plant_common;

use fivebar_core::physics::RobotParams;
use fivebar_core::plant::Formulation;
use plant_common::*;

fn stop(s: Scenario) -> f64 {
    if s == Scenario::FreeFall {
        0.2
    } else {
        0.0
    }
}

#[test]
fn reduced_ode_is_within_its_tolerance_of_a_tight_reference() {
    let p = RobotParams::thesis();
    for s in ALL {
        let reference = run(config(Formulation::Ggl, p, 1e-13, 1e-15), s, 2.0, stop(s));
        assert!(reference.error.is_none(), "{}: reference {:?}", s.name(), reference.error);
        let mut line = String::new();
        for (name, f, rtol) in [
            ("ODE", Formulation::ReducedOde, 1e-8),
            ("ODE", Formulation::ReducedOde, 1e-10),
            ("GGL", Formulation::Ggl, 1e-8),
            ("GGL", Formulation::Ggl, 1e-10),
            ("index 1", Formulation::Index1, 1e-8),
        ] {
            let r = run(config(f, p, rtol, rtol * 1e-2), s, 2.0, stop(s));
            assert!(r.error.is_none(), "{} {name} at rtol {rtol:e}: {:?}", s.name(), r.error);
            assert_eq!(r.out.len(), reference.out.len(), "{} {name}: both must run equally long", s.name());
            let d = max_q_diff(&r, &reference);
            line += &format!("  {name} rtol {rtol:.0e}: {d:.2e}");
            if f == Formulation::ReducedOde {
                assert!(d <= rtol.max(1e-9), "{}: the ODE at rtol {rtol:e} is {d:e} rad off the reference", s.name());
            }
        }
        println!("{:<20} max |q - q_ref| (rad):{line}", s.name());
    }
}

/// With a constant torque the motion does not depend on the communication step, so a plant
/// stepped in 40 ms steps must land where the same plant stepped in 0.8 ms steps is at the same
/// instants (free fall from Configuration 1 for 0.4 s, before the singular set at 0.437 s). For
/// the ODE this also covers the rejected first trial steps: its trial step is the whole 40 ms.
#[test]
fn the_communication_step_does_not_change_a_constant_torque_motion() {
    use fivebar_core::physics::Vec2;
    use fivebar_core::plant::new_plant;
    let p = RobotParams::thesis();
    for f in [Formulation::ReducedOde, Formulation::Ggl, Formulation::Index1] {
        let cfg = config(f, p, 1e-10, 1e-12);
        let mut fine = new_plant(cfg, config1(), Vec2::zeros()).unwrap();
        let mut coarse = new_plant(cfg, config1(), Vec2::zeros()).unwrap();
        let mut d: f64 = 0.0;
        let mut moved: f64 = 0.0;
        for _ in 0..10 {
            for _ in 0..50 {
                fine.step(Vec2::zeros(), H).unwrap();
            }
            coarse.step(Vec2::zeros(), 50.0 * H).unwrap();
            let (a, b) = (fine.output(), coarse.output());
            assert!((a.t - b.t).abs() < 1e-12, "{f:?}: t {} vs {}", a.t, b.t);
            d = d.max((a.q - b.q).abs().max());
            moved = moved.max((a.q - q_of(&new_plant(cfg, config1(), Vec2::zeros()).unwrap().output())).abs().max());
        }
        let s = coarse.stats();
        println!(
            "{f:?}: 40 ms vs 0.8 ms steps over 0.4 s: max |Δq| = {d:.2e} rad (moved {moved:.2} rad); 40 ms run: {} steps, {} error-test failures",
            s.steps, s.error_test_failures
        );
        assert!(moved > 0.1, "{f:?}: the robot barely moved");
        assert!(d <= 1e-7, "{f:?}: the communication step changed the motion by {d:e} rad");
    }
}

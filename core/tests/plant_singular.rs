//! Left falling from Configuration 1 for 1 s, the DAE passes through the
//! singular set sin(q1+q3-q2-q4) = 0 without error, conserving energy, and reports the
//! singularity measure; the reduced ODE refuses with the typed singularity error.
mod plant_common;

use fivebar_core::physics::dynamics::kinetic_energy;
use fivebar_core::physics::{RobotParams, Vec2};
use fivebar_core::plant::{new_plant, Formulation, PlantError};
use plant_common::*;

#[test]
fn dae_falls_through_the_singular_set_conserving_energy() {
    for f in [Formulation::Ggl, Formulation::Index1] {
        let tr = run(config(f, RobotParams::thesis(), 1e-12, 1e-12), Scenario::FreeFall, 1.0, -1.0);
        assert!(tr.error.is_none(), "{f:?} failed: {:?}", tr.error);
        assert!((tr.last().t - 1.0).abs() < 1e-9, "{f:?} stopped at t = {}", tr.last().t);
        // The measure is reported, equals sin(q1+q3-q2-q4) of the reported q, and changes sign.
        let mut crossings = vec![];
        for w in tr.out.windows(2) {
            for o in w {
                let s = (o.q[0] + o.q[2] - o.q[1] - o.q[3]).sin();
                assert_eq!(o.singularity, s);
            }
            if w[0].singularity.signum() != w[1].singularity.signum() {
                crossings.push(w[1].t);
            }
        }
        assert!(!crossings.is_empty(), "{f:?}: never crossed the singular set (min |measure| {})", tr.min_measure());
        let e0 = tr.out[0].energy;
        let drift = tr.out.iter().map(|o| (o.energy - e0).abs()).fold(0.0, f64::max) / e0.abs();
        let theta = RobotParams::thesis().theta();
        let tmax = tr.out.iter().map(|o| kinetic_energy(&theta, &o.q, &o.qd)).fold(0.0, f64::max);
        println!(
            "{f:?}: crossed the singular set at t = {crossings:?} s, min |measure| {:.2e}, max kinetic energy {tmax:.3} J, relative energy drift {drift:.2e}, max |φ| {:.1e} m, max |Φ_q' v| {:.1e} m/s",
            tr.min_measure(),
            tr.max_phi(),
            tr.max_phi_dot()
        );
        assert!(drift <= 1e-8, "{f:?}: relative energy drift {drift:e} through the singularity");
        if f == Formulation::Ggl {
            assert!(tr.max_phi() <= 1e-10 && tr.max_phi_dot() <= 1e-10);
        }
    }
}

#[test]
fn reduced_ode_refuses_with_typed_singularity_error() {
    let threshold = 0.05;
    let mut cfg = config(Formulation::ReducedOde, RobotParams::thesis(), 1e-10, 1e-12);
    cfg.singularity_threshold = threshold;
    let mut plant = new_plant(cfg, config1(), Vec2::zeros()).unwrap();
    let tr = run_plant(plant.as_mut(), Scenario::FreeFall, 1.0, -1.0);
    let err = tr.error.clone().expect("the reduced ODE must stop before the singular set");
    match err {
        PlantError::Singular { t, q, measure, threshold: th } => {
            println!("reduced ODE stopped: {err}");
            assert_eq!(th, threshold);
            assert!(
                (measure.abs() - threshold).abs() < 1e-6,
                "stopped at |measure| = {} instead of {threshold}",
                measure.abs()
            );
            assert!(t > 0.3 && t < 0.8, "t = {t}");
            // The plant stays at the stopping point and keeps refusing.
            let o = plant.output();
            assert_eq!(o.t, t);
            assert_eq!([o.q[0], o.q[1], o.q[2], o.q[3]], q);
            assert!(matches!(plant.step(Vec2::zeros(), H), Err(PlantError::Singular { .. })));
            // Up to there it agrees with the DAE.
            let dae = run(config(Formulation::Ggl, RobotParams::thesis(), 1e-10, 1e-12), Scenario::FreeFall, 1.0, -1.0);
            let d = max_q_diff(&dae, &tr);
            println!("GGL vs ODE up to the stop: max |Δq| = {d:.2e} rad");
            assert!(d < 1e-6);
        }
        e => panic!("expected PlantError::Singular, got {e:?}"),
    }
}

//! Snapshot / restore and input validation of the three plants.
//!
//! Every step re-initialises the integrator at the communication point, so the state is the
//! snapshot (t, y, ẏ): restoring it mid-run (into the same plant or a fresh one) and stepping on
//! reproduces the uninterrupted run bit for bit.
mod plant_common;

use fivebar_core::physics::{RobotParams, Vec2};
use fivebar_core::plant::{new_plant, Formulation, Plant, PlantConfig, PlantError, PlantOutput};
use plant_common::*;

const FORMS: [Formulation; 3] = [Formulation::Ggl, Formulation::Index1, Formulation::ReducedOde];

fn bits(o: &PlantOutput) -> Vec<u64> {
    let mut v = vec![o.t.to_bits()];
    v.extend(o.q.iter().chain(o.qd.iter()).map(|x| x.to_bits()));
    v.extend([o.energy.to_bits(), o.phi_norm.to_bits(), o.singularity.to_bits()]);
    v
}

fn continue_run(p: &mut dyn Plant, inputs: &mut Inputs, n: usize) -> Vec<Vec<u64>> {
    let mut out = vec![];
    for _ in 0..n {
        let u = inputs.torque(&p.output());
        p.step(u, H).unwrap();
        out.push(bits(&p.output()));
    }
    out
}

#[test]
fn snapshot_restore_is_bit_identical() {
    for f in FORMS {
        let cfg = PlantConfig { formulation: f, ..PlantConfig::default() };
        let scenario = Scenario::Random { seed: 99, amp: 3.0 };
        let mut p = new_plant(cfg, config1(), Vec2::zeros()).unwrap();
        let mut inputs = Inputs::new(scenario);
        continue_run(p.as_mut(), &mut inputs, 150);
        let snap = p.snapshot();
        let rng_state = Inputs::new(scenario);
        // The input sequence must restart identically too: replay the generator to the same point.
        let mut inputs_a = rng_state;
        for _ in 0..150 {
            inputs_a.torque(&PlantOutput::default());
        }
        let mut inputs_b = Inputs::new(scenario);
        for _ in 0..150 {
            inputs_b.torque(&PlantOutput::default());
        }
        let reference = continue_run(p.as_mut(), &mut inputs_a, 200);
        // Same plant, restored.
        p.restore(&snap).unwrap();
        let again = continue_run(p.as_mut(), &mut inputs_b, 200);
        assert_eq!(reference, again, "{f:?}: restored run differs");
        // A fresh plant, restored.
        let mut q = new_plant(cfg, Vec2::new(1.0, 2.0), Vec2::new(0.1, 0.0)).unwrap();
        q.restore(&snap).unwrap();
        let mut inputs_c = Inputs::new(scenario);
        for _ in 0..150 {
            inputs_c.torque(&PlantOutput::default());
        }
        let fresh = continue_run(q.as_mut(), &mut inputs_c, 200);
        assert_eq!(reference, fresh, "{f:?}: run restored into a fresh plant differs");
        println!("{f:?}: 200 steps after restore bit-identical (snapshot at t = {} s, {} unknowns)", snap.t, snap.len);
    }
}

#[test]
fn snapshots_do_not_cross_formulations() {
    let a =
        new_plant(PlantConfig { formulation: Formulation::Ggl, ..PlantConfig::default() }, config1(), Vec2::zeros())
            .unwrap();
    for f in [Formulation::Index1, Formulation::ReducedOde] {
        let mut b =
            new_plant(PlantConfig { formulation: f, ..PlantConfig::default() }, config1(), Vec2::zeros()).unwrap();
        assert!(matches!(b.restore(&a.snapshot()), Err(PlantError::BadInput { .. })), "{f:?}");
    }
    let mut bad = a.snapshot();
    bad.y[0] = f64::NAN;
    let mut c = new_plant(PlantConfig::default(), config1(), Vec2::zeros()).unwrap();
    assert!(matches!(c.restore(&bad), Err(PlantError::BadInput { .. })));
}

#[test]
fn reset_restarts_from_the_independent_coordinates() {
    for f in FORMS {
        let cfg = PlantConfig { formulation: f, ..PlantConfig::default() };
        let mut p = new_plant(cfg, config1(), Vec2::zeros()).unwrap();
        let first: Vec<_> = (0..50)
            .map(|_| {
                p.step(Vec2::new(0.3, -0.2), H).unwrap();
                bits(&p.output())
            })
            .collect();
        p.reset(0.0, config1(), Vec2::zeros()).unwrap();
        let second: Vec<_> = (0..50)
            .map(|_| {
                p.step(Vec2::new(0.3, -0.2), H).unwrap();
                bits(&p.output())
            })
            .collect();
        assert_eq!(first, second, "{f:?}");
        // A moving start: q̇' = ρ q̇ satisfies the velocity constraint.
        p.reset(1.5, config1(), Vec2::new(0.4, -0.3)).unwrap();
        let o = p.output();
        assert_eq!(o.t, 1.5);
        assert!(o.phi_norm < 1e-14 && o.phi_dot_norm < 1e-14, "{f:?}: {o:?}");
        assert_eq!((o.qd[0], o.qd[1]), (0.4, -0.3));
    }
}

#[test]
fn stats_count_integrator_work() {
    for f in FORMS {
        let mut p =
            new_plant(PlantConfig { formulation: f, ..PlantConfig::default() }, config1(), Vec2::zeros()).unwrap();
        assert_eq!(p.stats().steps, 0);
        for _ in 0..10 {
            p.step(Vec2::new(0.5, 0.5), H).unwrap();
        }
        let s = p.stats();
        println!("{f:?}: 10 steps of 0.8 ms: {s:?}");
        assert!(s.steps >= 10 && s.rhs_evals >= s.steps, "{f:?}: {s:?}");
        if f == Formulation::ReducedOde {
            // Explicit Runge-Kutta (Dormand-Prince, 7 stages, the first one recomputed after
            // every restart): no Newton iteration, no Jacobian.
            assert!(s.jac_evals == 0 && s.rhs_evals >= 7 * s.steps, "{f:?}: {s:?}");
        } else {
            assert!(s.jac_evals >= 1, "{f:?}: {s:?}");
        }
    }
}

#[test]
fn invalid_inputs_are_typed_errors() {
    let good = PlantConfig::default();
    // Tolerances and threshold.
    for cfg in [
        PlantConfig { rtol: 0.0, ..good },
        PlantConfig { rtol: f64::NAN, ..good },
        PlantConfig { rtol: 1.5, ..good },
        PlantConfig { atol: -1e-9, ..good },
        PlantConfig { atol: f64::INFINITY, ..good },
        PlantConfig { singularity_threshold: 1.0, ..good },
        PlantConfig { singularity_threshold: -0.1, ..good },
    ] {
        for f in FORMS {
            let r = new_plant(PlantConfig { formulation: f, ..cfg }, config1(), Vec2::zeros());
            assert!(matches!(r, Err(PlantError::BadInput { .. })), "{f:?} {cfg:?}");
        }
    }
    // Parameters.
    let mut params = RobotParams::thesis();
    params.m[2] = -0.1;
    for f in FORMS {
        let r = new_plant(PlantConfig { params, formulation: f, ..good }, config1(), Vec2::zeros());
        assert!(matches!(r, Err(PlantError::Param(_))), "{f:?}");
    }
    // Initial state: non-finite, or a pose where the loop cannot close.
    for f in FORMS {
        let cfg = PlantConfig { formulation: f, ..good };
        assert!(matches!(new_plant(cfg, Vec2::new(f64::NAN, 1.0), Vec2::zeros()), Err(PlantError::BadInput { .. })));
        let r = new_plant(cfg, Vec2::new(std::f64::consts::PI, 0.0), Vec2::zeros());
        assert!(matches!(r, Err(PlantError::Kinematics(_))), "{f:?}: {:?}", r.err());
    }
    // Steps.
    for f in FORMS {
        let mut p = new_plant(PlantConfig { formulation: f, ..good }, config1(), Vec2::zeros()).unwrap();
        let before = bits(&p.output());
        for (u, h) in [
            (Vec2::zeros(), 0.0),
            (Vec2::zeros(), -1e-3),
            (Vec2::zeros(), f64::NAN),
            (Vec2::new(f64::NAN, 0.0), H),
            (Vec2::new(0.0, f64::INFINITY), H),
        ] {
            assert!(matches!(p.step(u, h), Err(PlantError::BadInput { .. })), "{f:?} u = {u:?} h = {h}");
        }
        assert_eq!(before, bits(&p.output()), "{f:?}: a rejected step must not change the state");
        p.step(Vec2::zeros(), H).unwrap();
    }
    // The reduced ODE refuses to start in the singular set.
    let cfg = PlantConfig { formulation: Formulation::ReducedOde, singularity_threshold: 0.3, ..good };
    let mut p = new_plant(cfg, config1(), Vec2::zeros()).unwrap();
    // Where the free fall from Configuration 1 meets |sin(q1+q3-q2-q4)| = 0.05.
    let near = Vec2::new(122.603f64.to_radians(), 57.397f64.to_radians());
    let g = RobotParams::thesis().geometry();
    assert!(g.singularity(&g.sigma(&near).unwrap()).abs() < 0.1);
    assert!(matches!(p.reset(0.0, near, Vec2::zeros()), Err(PlantError::Singular { .. })));
}

#[test]
fn errors_carry_sundials_flag_names() {
    // A torque of 1e7 N·m spins the links at absurd rates within milliseconds; IDA gives up
    // (IDA_CONV_FAIL at t ≈ 5 ms here), and the failure must be typed and named, the plant left
    // at the start of the failed step.
    let cfg = PlantConfig { formulation: Formulation::Ggl, rtol: 1e-8, atol: 1e-10, ..PlantConfig::default() };
    let mut p = new_plant(cfg, config1(), Vec2::zeros()).unwrap();
    let mut last = p.output();
    let r = (0..2000).try_for_each(|_| {
        last = p.output();
        p.step(Vec2::new(1e7, -1e7), H)
    });
    match r {
        Err(PlantError::Solver { function, flag, flag_name, t }) => {
            println!("typed solver error: {function} {flag_name} ({flag}) at t = {t}");
            assert!(flag < 0 && flag_name.starts_with("IDA_"), "{flag_name}");
            assert_eq!(bits(&last), bits(&p.output()), "the failed step must be rolled back");
        }
        other => panic!("expected a typed solver error, got {other:?}"),
    }
}

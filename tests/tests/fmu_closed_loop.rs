//! The closed loop through the FMUs (controller -> DCMotors -> ParallelRobot at Ts = 0.8 ms)
//! gives the trajectory of the Rust closed loop `fivebar_core::sim::closed_loop::run_sampled`
//! with the same settings, to 1e-9.

use fivebar_core::control::laws::LawKind;
use fivebar_core::control::sampled::{ControllerConfig, SampledController, Task};
use fivebar_core::physics::{RobotParams, Vec2};
use fivebar_core::plant::motor::{DcMotors, MotorConfig};
use fivebar_core::plant::{new_plant, Formulation, PlantConfig};
use fivebar_core::sim::closed_loop::run_sampled;
use integration_tests::fmu::*;

struct Case {
    fmu: &'static str,
    law: LawKind,
    task: i32,
    load: f64,
    formulation: i32,
    steps: usize,
}

/// Per sample: q1..q4, Va1, Va2, tau1, tau2, theta_hat_1.
fn fmu_loop(c: &Case) -> Vec<[f64; 9]> {
    let ctl = Instance::new(c.fmu, "controller");
    let mot = Instance::new("DCMotors", "motor");
    let pla = Instance::new("ParallelRobot", "plant");
    assert_eq!(ctl.set_integer("task", c.task), OK, "{}", ctl.log.all());
    assert_eq!(pla.set_real("load_mass", c.load), OK);
    assert_eq!(pla.set_integer("formulation", c.formulation), OK);
    for i in [&ctl, &mot, &pla] {
        assert_eq!(i.setup(0.0), OK);
        assert_eq!(i.enter_init(), OK);
    }
    // Start at rest at the reference of t = 0.
    let q0 = ctl.reals(&["q1d", "q2d"]);
    assert_eq!(pla.set_reals(&["q1", "q2"], &q0), OK, "{}", pla.log.all());
    for i in [&ctl, &mot, &pla] {
        assert_eq!(i.exit_init(), OK, "{}", i.log.all());
    }
    let adaptive = c.law.is_adaptive();
    let ts = 0.8e-3;
    let mut rows = Vec::with_capacity(c.steps);
    for k in 0..c.steps {
        let t = k as f64 * ts;
        let y = pla.reals(&["q1", "q2", "q3", "q4", "dq1", "dq2"]);
        assert_eq!(ctl.set_reals(&["q1", "q2"], &y[0..2]), OK);
        let va = ctl.reals(&["Va1", "Va2"]);
        let th = if adaptive { ctl.real("theta_hat_1") } else { 0.0 };
        assert_eq!(mot.set_reals(&["Va1", "Va2", "w1", "w2"], &[va[0], va[1], y[4], y[5]]), OK);
        let tau = mot.reals(&["tau1", "tau2"]);
        assert_eq!(pla.set_reals(&["tau1", "tau2"], &tau), OK);
        rows.push([y[0], y[1], y[2], y[3], va[0], va[1], tau[0], tau[1], th]);
        for i in [&ctl, &mot, &pla] {
            assert_eq!(i.step(t, ts), OK, "{} at t = {t}: {}", i.model, i.log.all());
        }
    }
    rows
}

fn rust_loop(c: &Case) -> Vec<[f64; 9]> {
    let mut cfg = ControllerConfig { law: c.law, ..Default::default() };
    cfg.task = [Task::SetPoint, Task::Circle, Task::Line, Task::Square][c.task as usize - 1];
    let mut ctl = SampledController::new(cfg).expect("controller");
    let q0 = ctl.trajectory().reference(&ctl.config.geometry(), 0.0).expect("reference").q;
    let pc = PlantConfig {
        params: RobotParams::thesis().with_load(c.load),
        formulation: Formulation::from_code(c.formulation).unwrap(),
        ..Default::default()
    };
    let mut plant = new_plant(pc, q0, Vec2::zeros()).expect("plant");
    let mut motor = DcMotors::new(MotorConfig::default());
    let s = run_sampled(plant.as_mut(), &mut ctl, &mut motor, c.steps).expect("loop");
    let adaptive = c.law.is_adaptive();
    s.rows
        .iter()
        .map(|r| {
            [
                r.q[0],
                r.q[1],
                r.q[2],
                r.q[3],
                r.va[0],
                r.va[1],
                r.tau[0],
                r.tau[1],
                if adaptive { r.theta_hat[0] } else { 0.0 },
            ]
        })
        .collect()
}

fn compare(c: &Case) {
    let a = fmu_loop(c);
    let b = rust_loop(c);
    assert_eq!(a.len(), b.len());
    let mut worst = 0.0f64;
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        for j in 0..9 {
            let d = (x[j] - y[j]).abs();
            assert!(
                d <= 1e-9,
                "{} task {} formulation {}: sample {k}, signal {j}: FMU {} vs Rust {}",
                c.fmu,
                c.task,
                c.formulation,
                x[j],
                y[j]
            );
            worst = worst.max(d);
        }
    }
    // The loop must actually have moved (the comparison is not between two constant series).
    let moved = a.iter().map(|r| (r[0] - a[0][0]).abs()).fold(0.0, f64::max);
    assert!(moved > 1e-3, "{}: q1 barely moved ({moved})", c.fmu);
    eprintln!(
        "{} task {} load {} formulation {}: {} samples, max |FMU - Rust| = {worst:e}",
        c.fmu,
        c.task,
        c.load,
        c.formulation,
        a.len()
    );
}

#[test]
fn fmu_closed_loop_matches_the_rust_closed_loop_for_every_law() {
    // the controllers of fmus.toml, each with the Rust law of its law key
    for f in manifest().with_role(Role::Controller) {
        let key = f.law.as_deref().expect("fmus.toml gives every controller a law key");
        let law = LawKind::ALL
            .into_iter()
            .find(|l| l.short() == key)
            .unwrap_or_else(|| panic!("{}: fmus.toml's law = \"{key}\" is not a LawKind", f.name));
        compare(&Case { fmu: &f.name, law, task: 2, load: 0.1, formulation: 1, steps: 1500 });
    }
}

#[test]
fn fmu_closed_loop_matches_with_the_reduced_ode_and_the_square() {
    compare(&Case {
        fmu: "AdaptiveBackstepping",
        law: LawKind::AdaptiveBackstepping,
        task: 4,
        load: 0.0,
        formulation: 3,
        steps: 1500,
    });
    compare(&Case { fmu: "PD", law: LawKind::Pd, task: 3, load: 0.161, formulation: 2, steps: 1500 });
}

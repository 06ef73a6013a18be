//! Every FMU loaded, initialised, stepped and terminated by a third-party importer: the Rust
//! `fmi` crate (FMI 2.0 co-simulation), from the .fmu archive; FMU state get/set and
//! serialization through its API.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::traits::{FmiImport, FmiStatus};
use integration_tests::fmu::*;

fn import(model: &str) -> Fmi2Import {
    fmi::import::from_path(fmu_file(model)).unwrap_or_else(|e| panic!("{model}: {e}"))
}

#[test]
fn every_fmu_runs_in_the_fmi_crate() {
    for model in all() {
        let imp = import(model);
        assert_eq!(imp.model_description().guid, guid(model));
        let mut inst = imp.instantiate_cs("fmi-crate", false, true).unwrap_or_else(|e| panic!("{model}: {e}"));
        assert_eq!(inst.get_version(), "2.0");
        inst.setup_experiment(None, 0.0, None).unwrap();
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
        let n = n_reals(model);
        let vrs: Vec<u32> = (0..n as u32).collect();
        let mut v0 = vec![0.0; n];
        inst.get_real(&vrs, &mut v0).unwrap();
        let h = 0.8e-3;
        for k in 0..200 {
            if model == "DCMotors" {
                inst.set_real(&[vr(model, "Va1")], &[2.0]).unwrap();
            }
            inst.do_step(k as f64 * h, h, true).unwrap_or_else(|e| panic!("{model} step {k}: {e:?}"));
        }
        let mut v = vec![0.0; n];
        inst.get_real(&vrs, &mut v).unwrap();
        assert!(v.iter().all(|x| x.is_finite()), "{model}: non-finite output {v:?}");
        match model {
            // Configuration 1 at rest without torque is not an equilibrium: the robot falls.
            "ParallelRobot" => assert!((v[vr(model, "q1") as usize] - v0[vr(model, "q1") as usize]).abs() > 1e-4),
            // (5.2) at w = 0: tau = G Kt / R * Va = 99 * 0.02282 / 0.640 * 2 V.
            "DCMotors" => {
                let tau = v[vr(model, "tau1") as usize];
                assert!((tau - 99.0 * 0.02282 / 0.640 * 2.0).abs() < 1e-12, "tau1 = {tau}");
            }
            // The controller holding q at its start value commands a nonzero voltage (gravity).
            _ => assert!(v[vr(model, "Va1") as usize].abs() > 1e-6),
        }
        assert!(inst.last_successful_time().unwrap() > 0.15);
        inst.terminate().unwrap();
    }
}

#[test]
fn fmu_state_through_the_fmi_crate_is_bit_identical() {
    let imp = import("ParallelRobot");
    let mut inst = imp.instantiate_cs("state", false, false).unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    let h = 0.8e-3;
    let tau = [vr("ParallelRobot", "tau1"), vr("ParallelRobot", "tau2")];
    let outs: Vec<u32> = (0..n_reals("ParallelRobot") as u32).collect();
    let go = |inst: &mut fmi::fmi2::instance::InstanceCS, k0: usize, k1: usize| -> Vec<u64> {
        let mut bits = Vec::new();
        for k in k0..k1 {
            let s = (k as f64 * 0.03).sin();
            inst.set_real(&tau, &[0.8 * s, 0.3]).unwrap();
            inst.do_step(k as f64 * h, h, true).unwrap();
            let mut v = vec![0.0; outs.len()];
            inst.get_real(&outs, &mut v).unwrap();
            bits.extend(v.iter().map(|x| x.to_bits()));
        }
        bits
    };
    go(&mut inst, 0, 100);
    let st = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&st).unwrap();
    let reference = go(&mut inst, 100, 300);
    inst.set_fmu_state(&st).ok().unwrap();
    assert!(go(&mut inst, 100, 300) == reference, "after set_fmu_state");
    let st2 = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.set_fmu_state(&st2).ok().unwrap();
    assert!(go(&mut inst, 100, 300) == reference, "after deserialize_fmu_state");
}

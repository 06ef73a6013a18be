//! Every FMI 3.0 FMU loaded, initialised, stepped and terminated by a third-party importer: the
//! Rust `fmi` crate with its `fmi3` feature, from the FMI 3.0 .fmu archive (binaries/x86_64-linux).
//! (The crate's FMI 3.0 FMU-state functions are not available in its version 0.8; the FMU states
//! are tested through the raw binding in fmu3_cs.rs.)
//!
//! fmi-schema 0.8.0, which the crate reads modelDescription.xml with, spells the ampere and kelvin
//! exponents of `<BaseUnit>` `a` and `k`, where the FMI 3.0 schema (fmi3Unit.xsd) has `A` and `K`,
//! and refuses the standard spelling. The FMUs keep the standard one (fmpy validates them against
//! the schema); this test hands the crate a copy of each FMU whose only change is that spelling.

use fmi::fmi3::import::Fmi3Import;
use fmi::fmi3::{CoSimulation, Common, Fmi3Model, GetSet};
use fmi::traits::FmiImport;
use integration_tests::fmu::ModelTexts;
use integration_tests::fmu3::*;

/// The FMI 3.0 .fmu of `model` with `<BaseUnit A=...>` spelled `a=` (see the module documentation).
fn fmu_for_fmi_schema(model: &str) -> std::path::PathBuf {
    let t = texts3_of(model);
    let xml = t.xml.replace(" A=\"", " a=\"").replace(" K=\"", " k=\"");
    let changed: Vec<(&str, &str)> = t.xml.lines().zip(xml.lines()).filter(|(a, b)| a != b).collect();
    assert!(changed.iter().all(|(a, _)| a.trim_start().starts_with("<BaseUnit")), "{changed:?}");
    let dir = std::env::temp_dir().join(format!("fivebar-fmi-schema-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let m = ModelTexts {
        fmi: 3,
        identifier: t.identifier.clone(),
        guid: t.guid.clone(),
        xml,
        html: t.html.clone(),
        markdown: String::new(),
    };
    let so = std::fs::read(integration_tests::fmu::lib_path(model)).unwrap();
    fmu_packaging::write_fmu(&dir, &so, &m).unwrap()
}

#[test]
fn every_fmi3_fmu_runs_in_the_fmi_crate() {
    for model in all3() {
        let imp: Fmi3Import =
            fmi::import::from_path(fmu_for_fmi_schema(model)).unwrap_or_else(|e| panic!("{model}: {e}"));
        assert_eq!(imp.model_description().instantiation_token, token(model));
        let mut inst =
            imp.instantiate_cs("fmi-crate", false, true, false, false, &[]).unwrap_or_else(|e| panic!("{model}: {e}"));
        assert_eq!(inst.get_version(), "3.0");
        inst.enter_initialization_mode(None, 0.0, None).unwrap();
        inst.exit_initialization_mode().unwrap();
        let vrs = float64_vrs(model);
        let mut v0 = vec![0.0; vrs.len()];
        inst.get_float64(&vrs, &mut v0).unwrap();
        let h = 0.8e-3;
        let (mut ev, mut term, mut early, mut last) = (false, false, false, 0.0);
        for k in 0..200 {
            if model == "DCMotors" {
                inst.set_float64(&[vr3(model, "Va1")], &[2.0]).unwrap();
            }
            inst.do_step(k as f64 * h, h, true, &mut ev, &mut term, &mut early, &mut last)
                .unwrap_or_else(|e| panic!("{model} step {k}: {e:?}"));
            assert!(!ev && !term && !early);
            assert_eq!(
                last,
                k as f64 * h + h,
                "lastSuccessfulTime is currentCommunicationPoint + communicationStepSize"
            );
        }
        let mut v = vec![0.0; vrs.len()];
        inst.get_float64(&vrs, &mut v).unwrap();
        assert!(v.iter().all(|x| x.is_finite()), "{model}: non-finite output {v:?}");
        let at = |name: &str| vrs.iter().position(|&r| r == vr3(model, name)).unwrap();
        match model {
            "ParallelRobot" => assert!((v[at("q1")] - v0[at("q1")]).abs() > 1e-4),
            // (5.2) at w = 0: tau = G Kt / R * Va = 99 * 0.02282 / 0.640 * 2 V.
            "DCMotors" => assert!((v[at("tau1")] - 99.0 * 0.02282 / 0.640 * 2.0).abs() < 1e-12),
            _ => assert!(v[at("Va1")].abs() > 1e-6),
        }
        if texts3_of(model).xml.contains("name=\"task\"") {
            let mut task = [0i64];
            inst.get_int64(&[vr3(model, "task")], &mut task).unwrap();
            assert_eq!(task[0], 2, "{model}: the default task is the circle (section 5.3)");
        }
        inst.terminate().unwrap();
    }
}

use super::*;
use crate::run::steps_of;

/// The modelIdentifier of the one model of `role` (the plant, the motor) or of the `k`-th
/// controller, found by the interface they declare (not by name).
fn id(role: Role, k: usize) -> &'static str {
    (models_for(role)[k].spec)().info.model_identifier
}

fn job(controller: &str, formulation: i64, duration: f64) -> Job {
    let mut j = Job::new(id(Role::Plant, 0), id(Role::Motor, 0), controller);
    j.duration = duration;
    j.params.plant.push(("formulation".into(), Value::Integer(formulation)));
    j.params.controller.push(("task".into(), Value::Integer(2)));
    j
}

#[test]
fn the_record_starts_with_the_interface_columns_and_is_finite() {
    let out = run(&job(id(Role::Controller, 0), 3, 0.02)).unwrap();
    assert_eq!(out.steps, 25);
    assert_eq!(&out.columns[..4], ["plant.q1", "plant.q2", "plant.dq1", "plant.dq2"]);
    let c = out.columns.iter().position(|c| c == "controller.Va1").unwrap();
    assert_eq!(out.columns[c + 1], "controller.Va2");
    let m = out.columns.iter().position(|c| c == "motor.tau1").unwrap();
    assert_eq!(out.columns[m + 1], "motor.tau2");
    assert_eq!(out.data.len(), out.steps * out.columns.len());
    assert!(out.data.iter().all(|x| x.is_finite()));
    // row 0 holds the initial state: the robot at rest on the circle's start
    let dq1 = out.data[2];
    assert_eq!(dq1, 0.0);
}

#[test]
fn kept_columns_are_the_same_numbers_as_in_the_full_record() {
    let full = run(&job(id(Role::Controller, 3), 1, 0.02)).unwrap();
    let mut j = job(id(Role::Controller, 3), 1, 0.02);
    let keep = vec!["controller.q1d".to_string(), "plant.q2".to_string()];
    j.keep = Some(keep.clone());
    let part = run(&j).unwrap();
    assert_eq!(part.columns, keep);
    for (k, name) in keep.iter().enumerate() {
        let i = full.columns.iter().position(|c| c == name).unwrap();
        for s in 0..full.steps {
            assert_eq!(part.data[s * 2 + k].to_bits(), full.data[s * full.columns.len() + i].to_bits());
        }
    }
}

#[test]
fn a_batch_gives_each_job_the_result_of_a_single_run_whatever_the_threads() {
    let laws = models_for(Role::Controller).len();
    assert_eq!(laws, 4);
    let jobs: Vec<Job> = (0..laws)
        .map(|k| job(id(Role::Controller, k), [3, 2, 1, 3][k], 0.016))
        .chain(std::iter::once({
            let mut j = job(id(Role::Controller, 3), 3, 0.016);
            j.order = Order::Jacobi;
            j
        }))
        .collect();
    let single: Vec<Output> = jobs.iter().map(|j| run(j).unwrap()).collect();
    for threads in [1, 2, 4] {
        let batch = run_batch(&jobs, threads);
        for (b, s) in batch.into_iter().zip(&single) {
            let b = b.unwrap();
            assert_eq!(b.columns, s.columns);
            let bits = |d: &[f64]| d.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&b.data), bits(&s.data), "threads = {threads}");
        }
    }
}

#[test]
fn a_parameter_out_of_range_fails_with_the_fmu_message() {
    let mut j = job(id(Role::Controller, 0), 3, 0.01);
    j.params.plant.push(("load_mass".into(), Value::Real(-1.0)));
    let e = run(&j).unwrap_err();
    assert!(e.contains("load_mass"), "{e}");
    assert!(e.contains("value -1 of variable load_mass is below its min"), "{e}");
    assert!(e.contains("allowed range"), "{e}");
    assert!(e.contains(&format!("[Error] {}: fmi2SetReal", id(Role::Plant, 0))), "{e}");
}

#[test]
fn an_unknown_name_fails_listing_the_declared_parameters() {
    let mut j = job(id(Role::Controller, 0), 3, 0.01);
    j.params.motor.push(("no_such".into(), Value::Real(1.0)));
    let e = run(&j).unwrap_err();
    let motor = id(Role::Motor, 0);
    assert!(e.starts_with(&format!("{motor} declares no variable 'no_such' (parameters: ")), "{e}");
    let spec = (model(motor).unwrap().spec)();
    for v in spec.info.variables.iter().filter(|v| v.causality == Causality::Parameter) {
        assert!(e.contains(&v.name), "{} missing from {e}", v.name);
    }
}

#[test]
fn a_wrongly_typed_value_and_a_bad_order_are_refused() {
    let mut j = job(id(Role::Controller, 3), 3, 0.01);
    j.params.plant.push(("formulation".into(), Value::Real(1.5)));
    let e = run(&j).unwrap_err();
    assert!(e.contains(&format!("{}.formulation is Integer, got 1.5", id(Role::Plant, 0))), "{e}");
    assert!(Order::parse("sideways").is_err());
    let mut j = job(id(Role::Controller, 3), 3, 0.0001);
    j.duration = 0.0001;
    assert_eq!(run(&j).unwrap_err(), "duration shorter than one step");
    assert!(model("Nope").err().unwrap().contains(id(Role::Plant, 0)));
}

#[test]
fn each_role_is_served_by_the_models_that_declare_its_interface() {
    assert_eq!(models_for(Role::Plant).len(), 1);
    assert_eq!(models_for(Role::Motor).len(), 1);
    let n = models_for(Role::Plant).len() + models_for(Role::Motor).len() + models_for(Role::Controller).len();
    assert_eq!(n, models().len());
}

#[test]
fn steps_round_half_to_even_as_python() {
    assert_eq!(steps_of(2.5 * H, H).unwrap(), (2.5f64 * H / H).round_ties_even() as usize);
    assert_eq!(steps_of(0.02, H).unwrap(), 25);
}

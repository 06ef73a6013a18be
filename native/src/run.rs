//! The run: initialization in the order of loop.py, then at each communication point the
//! exchange (Gauss-Seidel or Jacobi) and the three steps; a batch runs on threads.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use fivebar_fmi::md::{self};
use fivebar_fmi::{ModelEntry, ModelSpec, Status};

use crate::fmu::{Fmu, R};
use crate::job::{Job, Order, Output, Timing, Value};
use crate::{model, Role, SENSORS};

/// loop.py `sensor_columns`: the index in the plant's columns of the sensor pair `which`.
fn sensor_column(columns: &[&str], which: &str) -> R<usize> {
    let (_, pairs) = SENSORS.iter().find(|(w, _)| *w == which).expect("a SENSORS key");
    for pair in pairs {
        if let Some(i) = columns.iter().position(|c| *c == pair[0]) {
            if columns.get(i + 1) == Some(&pair[1]) {
                return Ok(i);
            }
        }
    }
    let alts: Vec<String> = pairs.iter().map(|p| p.join("/")).collect();
    Err(format!("the plant declares neither {} as adjacent Real outputs", alts.join(" nor ")))
}

/// Python's `round` (half to even), as loop.py computes the number of steps.
pub(crate) fn steps_of(duration: f64, h: f64) -> R<usize> {
    let n = (duration / h).round_ties_even();
    if n.is_nan() || n < 1.0 {
        return Err("duration shorter than one step".into());
    }
    if !n.is_finite() || n > 1e12 {
        return Err(format!("duration = {duration} s with h = {h} s is not a number of steps this engine runs"));
    }
    Ok(n as usize)
}

/// The value `task` of the controller (given, else its start value), as loop.py
/// `reference_start` reads it: `int(float(task))`.
fn task_of(ctrl_spec: &ModelSpec, cparams: &[(String, Value)]) -> Option<i64> {
    if let Some((_, v)) = cparams.iter().rev().find(|(k, _)| k == "task") {
        return v.as_f64().map(|x| x.trunc() as i64);
    }
    let v = ctrl_spec.info.by_name("task")?;
    match v.start {
        Some(md::Start::Integer(i)) => Some(i as i64),
        Some(md::Start::Real(x)) => Some(x.trunc() as i64),
        _ => None,
    }
}

/// loop.py `reference_start`: q_d(0) (and with `rates` q'_d(0)) of a tracking task from the
/// controller's outputs after its initialization with `cparams`; `None` for the set point.
fn reference_start(
    entry: &ModelEntry,
    cparams: &[(String, Value)],
    stop: f64,
    tolerance: Option<f64>,
    rates: bool,
) -> R<Option<Vec<f64>>> {
    let spec = (entry.spec)();
    match task_of(spec, cparams) {
        None | Some(1) => return Ok(None),
        Some(_) => {}
    }
    let mut names = vec!["q1d", "q2d"];
    if rates {
        names.extend(["dq1d", "dq2d"]);
    }
    let missing: Vec<&str> = names.iter().copied().filter(|n| spec.info.by_name(n).is_none()).collect();
    if !missing.is_empty() {
        return Err(format!(
            "{} declares no output {missing:?}: start_on_trajectory needs the reference and its rate at t = 0 (outputs {names:?}); use start_on_reference (q1d, q2d only)",
            spec.info.model_identifier
        ));
    }
    let mut ctrl = Fmu::new(entry)?;
    ctrl.initialize(cparams, 0.0, stop, tolerance)?;
    Ok(Some(ctrl.get_reals(&names)?))
}

/// One run (loop.py `ClosedLoop.run`).
pub fn run(job: &Job) -> R<Output> {
    match catch_unwind(AssertUnwindSafe(|| run_inner(job))) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic payload".into());
            Err(format!("internal error of the native loop (panic): {msg}"))
        }
    }
}

fn run_inner(job: &Job) -> R<Output> {
    let (pe, me, ce) = (model(&job.plant)?, model(&job.motor)?, model(&job.controller)?);
    if !(job.h.is_finite() && job.h > 0.0) {
        return Err(format!("h = {} s must be finite and > 0", job.h));
    }
    let n = steps_of(job.duration, job.h)?;
    let h = job.h;
    let stop = n as f64 * h;
    let mut plant = Fmu::new(&pe)?;
    let mut motor = Fmu::new(&me)?;
    let mut ctrl = Fmu::new(&ce)?;
    for (f, role) in [(&plant, Role::Plant), (&motor, Role::Motor), (&ctrl, Role::Controller)] {
        f.check_interface(role)?;
    }
    // every name is looked up in its model's table before anything runs
    for (f, role) in [(&plant, Role::Plant), (&motor, Role::Motor), (&ctrl, Role::Controller)] {
        for (k, _) in job.params.of(role) {
            f.var(k)?;
        }
    }
    let t_init0 = Instant::now();
    let mut plant_params = job.params.plant.clone();
    let given = |ks: [&str; 2]| plant_params.iter().any(|(k, _)| ks.contains(&k.as_str()));
    let want_q = (job.start_on_reference || job.start_on_trajectory) && !given(["q1", "q2"]);
    let want_dq = job.start_on_trajectory && !given(["dq1", "dq2"]);
    if want_q || want_dq {
        if let Some(r) = reference_start(&ce, &job.params.controller, stop, job.tolerance, want_dq)? {
            let mut put = |k: &str, x: f64| match plant_params.iter_mut().find(|(n, _)| n == k) {
                Some(e) => e.1 = Value::Real(x),
                None => plant_params.push((k.to_string(), Value::Real(x))),
            };
            if want_q {
                put("q1", r[0]);
                put("q2", r[1]);
            }
            if want_dq {
                put("dq1", r[2]);
                put("dq2", r[3]);
            }
        }
    }
    // -- initialization: plant, then controller (inputs = the plant's encoder angles), then motor
    //    (inputs = the controller's Va and the plant's motor-shaft rates)
    plant.initialize(&plant_params, 0.0, stop, job.tolerance)?;
    let pcols = plant.columns(Role::Plant, job.record_locals);
    let ccols = ctrl.columns(Role::Controller, job.record_locals);
    let mcols = motor.columns(Role::Motor, job.record_locals);
    let y0 = plant.get_reals(&pcols)?;
    let iq = sensor_column(&pcols, "angle")?;
    let iw = sensor_column(&pcols, "rate")?;
    for (k, v) in &job.params.controller {
        ctrl.set_value(k, v)?;
    }
    ctrl.enter_initialization(0.0, stop, job.tolerance)?;
    ctrl.set_reals(&["q1", "q2"], &y0[iq..iq + 2])?;
    ctrl.exit_initialization()?;
    let va0 = ctrl.get_reals(&["Va1", "Va2"])?;
    for (k, v) in &job.params.motor {
        motor.set_value(k, v)?;
    }
    motor.enter_initialization(0.0, stop, job.tolerance)?;
    motor.set_reals(&["Va1", "Va2", "w1", "w2"], &[va0[0], va0[1], y0[iw], y0[iw + 1]])?;
    motor.exit_initialization()?;
    let init_s = t_init0.elapsed().as_secs_f64();

    // -- the record: row k = [plant | controller | motor] (loop.py's hstack of P, C, M)
    let (np, nc, nm) = (pcols.len(), ccols.len(), mcols.len());
    let all: Vec<String> = pcols
        .iter()
        .map(|c| format!("plant.{c}"))
        .chain(ccols.iter().map(|c| format!("controller.{c}")))
        .chain(mcols.iter().map(|c| format!("motor.{c}")))
        .collect();
    let kept: Option<Vec<usize>> = match &job.keep {
        None => None,
        Some(names) => Some(
            names
                .iter()
                .map(|k| {
                    all.iter()
                        .position(|c| c == k)
                        .ok_or_else(|| format!("keep: the loop records no column '{k}' (columns: {})", all.join(", ")))
                })
                .collect::<R<_>>()?,
        ),
    };
    let columns: Vec<String> = match &kept {
        None => all.clone(),
        Some(ix) => ix.iter().map(|&i| all[i].clone()).collect(),
    };
    let width = columns.len();
    let mut data = vec![0.0; n * width];
    let mut row = vec![0.0; np + nc + nm];
    let vr_p_out = plant.real_vrs(&pcols)?;
    let vr_c_out = ctrl.real_vrs(&ccols)?;
    let vr_m_out = motor.real_vrs(&mcols)?;
    let vr_c_in = ctrl.real_vrs(&["q1", "q2"])?;
    let vr_m_va = motor.real_vrs(&["Va1", "Va2"])?;
    let vr_m_w = motor.real_vrs(&["w1", "w2"])?;
    let vr_p_in = plant.real_vrs(&["tau1", "tau2"])?;
    let jacobi = job.order == Order::Jacobi;
    let oc = np;
    let mut t_step = [0.0f64; 3];
    let mut t_getset = 0.0f64;
    let t0 = Instant::now();
    for k in 0..n {
        let t = k as f64 * h;
        let a = job.profile.then(Instant::now);
        let mut s;
        {
            let (p, rest) = row.split_at_mut(oc);
            let (c, m) = rest.split_at_mut(nc);
            if jacobi {
                s = plant.get_real(&vr_p_out, p) as i32;
                s |= ctrl.get_real(&vr_c_out, c) as i32;
                s |= motor.get_real(&vr_m_out, m) as i32;
                s |= ctrl.set_real(&vr_c_in, &p[iq..iq + 2]) as i32;
                s |= motor.set_real(&vr_m_va, &c[..2]) as i32;
                s |= motor.set_real(&vr_m_w, &p[iw..iw + 2]) as i32;
                s |= plant.set_real(&vr_p_in, &m[..2]) as i32;
            } else {
                s = plant.get_real(&vr_p_out, p) as i32;
                s |= ctrl.set_real(&vr_c_in, &p[iq..iq + 2]) as i32;
                s |= ctrl.get_real(&vr_c_out, c) as i32;
                s |= motor.set_real(&vr_m_va, &c[..2]) as i32;
                s |= motor.set_real(&vr_m_w, &p[iw..iw + 2]) as i32;
                s |= motor.get_real(&vr_m_out, m) as i32;
                s |= plant.set_real(&vr_p_in, &m[..2]) as i32;
            }
        }
        if let Some(a) = a {
            let b = Instant::now();
            s |= ctrl.do_step(t, h) as i32;
            let c = Instant::now();
            s |= motor.do_step(t, h) as i32;
            let d = Instant::now();
            s |= plant.do_step(t, h) as i32;
            let e = Instant::now();
            t_getset += (b - a).as_secs_f64();
            t_step[0] += (c - b).as_secs_f64();
            t_step[1] += (d - c).as_secs_f64();
            t_step[2] += (e - d).as_secs_f64();
        } else {
            s |= ctrl.do_step(t, h) as i32;
            s |= motor.do_step(t, h) as i32;
            s |= plant.do_step(t, h) as i32;
        }
        if s > Status::Warning as i32 {
            return Err(which_failed(k, t, [&ctrl, &motor, &plant]));
        }
        let out = &mut data[k * width..(k + 1) * width];
        match &kept {
            None => out.copy_from_slice(&row),
            Some(ix) => {
                for (o, &i) in out.iter_mut().zip(ix) {
                    *o = row[i];
                }
            }
        }
        // The FMI layer hands out no NaN under fmi2OK; the record is checked all the same, so
        // that a run never succeeds with a non-finite signal.
        if let Some(i) = out.iter().position(|x| !x.is_finite()) {
            return Err(format!(
                "internal error: {} = {} at step {k} (t = {t:.6} s) of a run whose FMI calls all succeeded",
                columns[i], out[i]
            ));
        }
    }
    let loop_wall_s = t0.elapsed().as_secs_f64();
    let timing = Timing {
        init_s,
        loop_wall_s,
        do_step_s: job.profile.then_some(t_step),
        getset_s: job.profile.then_some(t_getset),
    };
    Ok(Output { columns, steps: n, data, timing })
}

/// loop.py `_which_failed`: the last messages of each instance, the refusing one's first.
fn which_failed(k: usize, t: f64, fmus: [&Fmu; 3]) -> String {
    let mut msgs: Vec<String> = fmus.iter().map(|f| f.last_messages(3)).filter(|m| !m.is_empty()).collect();
    let refused = |m: &String| ["[Error]", "[Discard]", "[Fatal]"].iter().any(|s| m.contains(s));
    msgs.sort_by_key(|m| if refused(m) { 0 } else { 1 });
    let why = if msgs.is_empty() { "no message logged".to_string() } else { msgs.join("; ") };
    format!("an FMI call failed at step {k} (t = {t:.6} s): {why}")
}

/// Runs every job on `threads` threads (at least one, at most one per job), each taking the next
/// job when it is done with one. Every run has its own instances, so a job's result does not
/// depend on the thread count or on which other jobs run: result i is `run(&jobs[i])`.
pub fn run_batch(jobs: &[Job], threads: usize) -> Vec<R<Output>> {
    let n = jobs.len();
    let threads = threads.clamp(1, n.max(1));
    let slots: Vec<Mutex<Option<R<Output>>>> = (0..n).map(|_| Mutex::new(None)).collect();
    if threads == 1 {
        for (job, slot) in jobs.iter().zip(&slots) {
            *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some(run(job));
        }
    } else {
        let next = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for w in 0..threads {
                let (next, slots) = (&next, &slots);
                let worker = move || loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let r = run(&jobs[i]);
                    *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                };
                // the plant's solvers get the stack of a main thread
                let spawned = std::thread::Builder::new()
                    .name(format!("fivebar-native-{w}"))
                    .stack_size(16 << 20)
                    .spawn_scoped(s, worker);
                if spawned.is_err() {
                    // no thread: the jobs it would have taken are left to the others (or below)
                    continue;
                }
            }
        });
    }
    slots
        .into_iter()
        .zip(jobs)
        .map(|(slot, job)| slot.into_inner().unwrap_or_else(|e| e.into_inner()).unwrap_or_else(|| run(job)))
        .collect()
}

//! The Python module `fivebar._native`: the native closed loop of [`fivebar_native`] behind
//! PyO3. The Python API is python/fivebar/native.py, which builds the job dictionaries from
//! fivebar's parameter mapping and turns the results into `fivebar.loop.Result`; this module only
//! converts. Each run's record comes back as one float64 array (steps x kept columns) that owns
//! the engine's buffer: no per-step Python objects. The runs execute with the interpreter released
//! (`Python::detach`), a batch on several threads.
//!
//! A job: {"plant", "motor", "controller": modelIdentifier, "params": {role: {name: value}} (or
//! lists of (name, value) pairs), "duration", "h", "tolerance" (None), "start_on_reference",
//! "start_on_trajectory", "record_locals", "order" ("gauss-seidel" | "jacobi"), "keep" (None or
//! column names), "profile"}. A result: {"columns", "data", "steps", "timing"} or {"error": text}.

use fivebar_fmi::md::{self, Start};
use fivebar_native::{Job, Order, Output, Params, Role, Value};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyList, PyString};

fn value(ob: &Bound<'_, PyAny>) -> PyResult<Value> {
    // bool before int (a Python bool is an int)
    if ob.is_instance_of::<PyBool>() {
        Ok(Value::Boolean(ob.extract()?))
    } else if ob.is_instance_of::<PyInt>() {
        Ok(Value::Integer(ob.extract()?))
    } else if ob.is_instance_of::<PyString>() {
        Ok(Value::String(ob.extract()?))
    } else {
        match ob.extract::<f64>() {
            Ok(x) => Ok(Value::Real(x)),
            Err(_) => Err(PyTypeError::new_err(format!(
                "a parameter value must be a float, int, bool or str, got {}",
                ob.get_type().name()?
            ))),
        }
    }
}

fn pairs(ob: &Bound<'_, PyAny>) -> PyResult<Vec<(String, Value)>> {
    let mut out = Vec::new();
    if let Ok(d) = ob.cast::<PyDict>() {
        for (k, v) in d.iter() {
            out.push((k.extract()?, value(&v)?));
        }
    } else {
        for item in ob.try_iter()? {
            let (k, v): (String, Bound<'_, PyAny>) = item?.extract()?;
            out.push((k, value(&v)?));
        }
    }
    Ok(out)
}

fn get<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str, default: T) -> PyResult<T> {
    match d.get_item(key)? {
        Some(v) if !v.is_none() => {
            v.extract().map_err(|e| PyTypeError::new_err(format!("job['{key}']: {}", Into::<PyErr>::into(e))))
        }
        _ => Ok(default),
    }
}

fn job(ob: &Bound<'_, PyAny>) -> PyResult<Job> {
    let d = ob.cast::<PyDict>().map_err(|_| PyTypeError::new_err("a job is a dict"))?;
    let name = |k: &str| -> PyResult<String> {
        get::<Option<String>>(d, k, None)?
            .ok_or_else(|| PyValueError::new_err(format!("job['{k}'] (a modelIdentifier) is missing")))
    };
    let mut j = Job::new(&name("plant")?, &name("motor")?, &name("controller")?);
    if let Some(p) = d.get_item("params")? {
        if !p.is_none() {
            let p = p
                .cast::<PyDict>()
                .map_err(|_| PyTypeError::new_err("job['params'] is a dict {role: {name: value}}"))?;
            let mut params = Params::default();
            for (role, vals) in p.iter() {
                let role: String = role.extract()?;
                let Some(r) = Role::ALL.into_iter().find(|r| r.name() == role) else {
                    return Err(PyValueError::new_err(format!("unknown role {role} (plant, motor, controller)")));
                };
                *params.of_mut(r) = pairs(&vals)?;
            }
            j.params = params;
        }
    }
    j.duration = get(d, "duration", j.duration)?;
    j.h = get(d, "h", j.h)?;
    j.tolerance = get(d, "tolerance", None)?;
    j.start_on_reference = get(d, "start_on_reference", j.start_on_reference)?;
    j.start_on_trajectory = get(d, "start_on_trajectory", j.start_on_trajectory)?;
    j.record_locals = get(d, "record_locals", j.record_locals)?;
    j.order = Order::parse(&get(d, "order", "gauss-seidel".to_string())?).map_err(PyValueError::new_err)?;
    j.keep = get(d, "keep", None)?;
    j.profile = get(d, "profile", j.profile)?;
    Ok(j)
}

fn result(py: Python<'_>, r: Result<Output, String>) -> PyResult<Py<PyAny>> {
    let d = PyDict::new(py);
    match r {
        Err(e) => d.set_item("error", e)?,
        Ok(o) => {
            let width = o.columns.len();
            // the array takes over the engine's buffer (no copy)
            let data = PyArray1::from_vec(py, o.data).reshape([o.steps, width])?;
            d.set_item("columns", o.columns)?;
            d.set_item("data", data)?;
            d.set_item("steps", o.steps)?;
            let t = PyDict::new(py);
            t.set_item("steps", o.steps)?;
            t.set_item("init_s", o.timing.init_s)?;
            t.set_item("loop_wall_s", o.timing.loop_wall_s)?;
            if let (Some([c, m, p]), Some(g)) = (o.timing.do_step_s, o.timing.getset_s) {
                t.set_item("doStep_controller_s", c)?;
                t.set_item("doStep_motor_s", m)?;
                t.set_item("doStep_plant_s", p)?;
                t.set_item("getset_s", g)?;
                t.set_item("doStep_total_s", c + m + p)?;
            }
            d.set_item("timing", t)?;
        }
    }
    Ok(d.into_any().unbind())
}

/// One run (a job dict) with the interpreter released; the result dict.
#[pyfunction]
fn run(py: Python<'_>, job_dict: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    let j = job(job_dict)?;
    let r = py.detach(|| fivebar_native::run(&j));
    result(py, r)
}

/// Many runs on `threads` threads with the interpreter released; the result dicts in the order
/// of `jobs`, each the one `run` gives for its job.
#[pyfunction]
fn run_batch(py: Python<'_>, jobs: &Bound<'_, PyList>, threads: usize) -> PyResult<Py<PyAny>> {
    let js: Vec<Job> = jobs.iter().map(|j| job(&j)).collect::<PyResult<_>>()?;
    let rs = py.detach(|| fivebar_native::run_batch(&js, threads));
    let out = PyList::empty(py);
    for r in rs {
        out.append(result(py, r)?)?;
    }
    Ok(out.into_any().unbind())
}

/// The modelIdentifiers this module serves.
#[pyfunction]
fn models() -> Vec<&'static str> {
    fivebar_native::models().iter().map(|m| (m.spec)().info.model_identifier).collect()
}

/// The variable table of a model (its modelDescription.xml's ModelVariables, from the same
/// declaration): name, vr, type, causality, variability, initial, start (the XML's text), min,
/// max, unit, description.
#[pyfunction]
fn variables(py: Python<'_>, model: &str) -> PyResult<Py<PyAny>> {
    let entry = fivebar_native::model(model).map_err(PyValueError::new_err)?;
    let out = PyList::empty(py);
    for v in &(entry.spec)().info.variables {
        let d = PyDict::new(py);
        d.set_item("name", &v.name)?;
        d.set_item("vr", v.vr)?;
        d.set_item("type", v.ty.as_str())?;
        d.set_item("causality", v.causality.as_str())?;
        d.set_item("variability", v.variability.as_str())?;
        d.set_item("initial", v.initial.map(|i| i.as_str()))?;
        let start = v.start.as_ref().map(|s| match s {
            Start::Real(x) => md::fmt_real(*x),
            Start::Integer(i) => i.to_string(),
            Start::Boolean(b) => b.to_string(),
            Start::String(s) => s.clone(),
        });
        d.set_item("start", start)?;
        d.set_item("min", v.min)?;
        d.set_item("max", v.max)?;
        d.set_item("unit", v.unit)?;
        d.set_item("description", &v.description)?;
        out.append(d)?;
    }
    Ok(out.into_any().unbind())
}

/// The loop's wiring as the engine has it: {"interface": {role: {"inputs", "outputs"}},
/// "sensors": {which: [[name, name], ...]}} (fivebar.loop's INTERFACE and SENSORS).
#[pyfunction]
fn wiring(py: Python<'_>) -> PyResult<Py<PyAny>> {
    let iface = PyDict::new(py);
    for (role, ins, outs) in fivebar_native::INTERFACE {
        let d = PyDict::new(py);
        d.set_item("inputs", ins.to_vec())?;
        d.set_item("outputs", outs.to_vec())?;
        iface.set_item(role.name(), d)?;
    }
    let sensors = PyDict::new(py);
    for (which, pairs) in fivebar_native::SENSORS {
        sensors.set_item(which, pairs.iter().map(|p| p.to_vec()).collect::<Vec<_>>())?;
    }
    let d = PyDict::new(py);
    d.set_item("interface", iface)?;
    d.set_item("sensors", sensors)?;
    Ok(d.into_any().unbind())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(variables, m)?)?;
    m.add_function(wrap_pyfunction!(wiring, m)?)?;
    m.add("H", fivebar_native::H)?;
    Ok(())
}

//! The sampled closed loop controller → motor → plant (docs/control.md), run in this process over
//! the FMUs' own models and FMI layer: the engine of the Python module `fivebar._native`
//! (python/fivebar/native.py, docs/python.md).
//!
//! It is the master of `python/fivebar/loop.py` (`ClosedLoop.run`) written in Rust, not a second
//! model of the loop: each of the three roles is an FMI 2.0 co-simulation instance of the model
//! the FMU binary serves (`fmu_plant::fmi2_models()`, `fmu_controller::fmi2_models()`), created by
//! [`ffi::instantiate_in_process`] and driven through the bodies of the exported fmi2* functions
//! ([`ffi::get_real`], [`ffi::set_real`], [`ffi::do_step`], ...) with the same calls in the same
//! order as the ctypes master makes through the shared library. The signals are therefore the FMU
//! loop's bit for bit (python/tests/test_native.py checks it); what is saved is the per-call cost
//! of Python and ctypes.
//!
//! The order of calls (module documentation of loop.py): initialization of the plant, then of the
//! controller with the plant's encoder angles, then of the motor with the controller's voltages and
//! the plant's motor-shaft rates; at each communication point t_k = k h either Gauss-Seidel (plant
//! outputs, controller inputs, controller outputs, motor inputs, motor outputs, plant inputs) or
//! Jacobi (all outputs, then all inputs), then doStep controller, motor, plant.
//!
//! Parameters are named as the FMUs declare them and looked up in each model's own variable table
//! (`Model::spec()`, the table modelDescription.xml is written from). The FMUs' messages (a value
//! out of its range, a failed step) are collected by an in-process logger and become the error
//! text.

use std::ffi::{c_void, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use fivebar_fmi::logger::{Callback, Logger};
use fivebar_fmi::md::{self, Causality, VarType};
use fivebar_fmi::types::{Fmi2Component, Fmi2String, FMI2_FALSE, FMI2_TRUE};
use fivebar_fmi::{ffi, ModelEntry, ModelSpec, Status};

/// The communication step of the loop: the thesis's sampling period T_s = 0.8 ms (loop.py `H`).
pub const H: f64 = 0.0008;

/// A role of the loop, in the order of [`Params`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Plant,
    Motor,
    Controller,
}

impl Role {
    pub const ALL: [Role; 3] = [Role::Plant, Role::Motor, Role::Controller];
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Motor => "motor",
            Role::Controller => "controller",
        }
    }
}

/// What each FMU of the loop must declare (all Real): loop.py `INTERFACE`, (role, inputs,
/// outputs). The record of a role holds these outputs first, then its other Real outputs.
pub const INTERFACE: [(Role, &[&str], &[&str]); 3] = [
    (Role::Plant, &["tau1", "tau2"], &["q1", "q2", "dq1", "dq2"]),
    (Role::Controller, &["q1", "q2"], &["Va1", "Va2"]),
    (Role::Motor, &["Va1", "Va2", "w1", "w2"], &["tau1", "tau2"]),
];

/// Where the controller's encoders and the motors' back EMF read the plant: loop.py `SENSORS`,
/// (which, candidate pairs in order of preference). The motor-side angle and rate when the plant
/// declares them, else the link's.
pub const SENSORS: [(&str, [[&str; 2]; 2]); 2] = [
    ("angle", [["motor_angle1", "motor_angle2"], ["q1", "q2"]]),
    ("rate", [["motor_rate1", "motor_rate2"], ["dq1", "dq2"]]),
];

fn interface(role: Role) -> (&'static [&'static str], &'static [&'static str]) {
    let (_, i, o) = INTERFACE.iter().find(|(r, _, _)| *r == role).expect("every role is in INTERFACE");
    (i, o)
}

/// Every model the workspace's FMU libraries serve (the plant side's, then the controllers').
pub fn models() -> Vec<ModelEntry> {
    let mut v = fmu_plant::fmi2_models();
    v.extend(fmu_controller::fmi2_models());
    v
}

/// The models that declare the interface of `role` (what [`INTERFACE`] asks of it), in the
/// order of [`models`].
pub fn models_for(role: Role) -> Vec<ModelEntry> {
    let (ins, outs) = interface(role);
    let real = |spec: &ModelSpec, n: &str, c: Causality| {
        spec.info.by_name(n).is_some_and(|v| v.causality == c && v.ty == VarType::Real)
    };
    models()
        .into_iter()
        .filter(|m| {
            let spec = (m.spec)();
            ins.iter().all(|n| real(spec, n, Causality::Input)) && outs.iter().all(|n| real(spec, n, Causality::Output))
        })
        .collect()
}

/// The model with this modelIdentifier, or an error naming the ones there are.
pub fn model(identifier: &str) -> Result<ModelEntry, String> {
    let all = models();
    match all.iter().find(|m| (m.spec)().info.model_identifier == identifier) {
        Some(m) => Ok(*m),
        None => {
            let names: Vec<&str> = all.iter().map(|m| (m.spec)().info.model_identifier).collect();
            Err(format!("no model '{identifier}' in this module (models: {})", names.join(", ")))
        }
    }
}

/// A parameter or start value as given by the caller; it is set through the fmi2SetXXX of the
/// variable's declared type.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    String(String),
}

impl Value {
    fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::Real(x) => Some(x),
            Value::Integer(i) => Some(i as f64),
            _ => None,
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x:?}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Boolean(b) => write!(f, "{b}"),
            Value::String(s) => write!(f, "{s:?}"),
        }
    }
}

/// The parameters of one run per role, each in the order given (loop.py `params`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Params {
    pub plant: Vec<(String, Value)>,
    pub motor: Vec<(String, Value)>,
    pub controller: Vec<(String, Value)>,
}

impl Params {
    pub fn of(&self, role: Role) -> &Vec<(String, Value)> {
        match role {
            Role::Plant => &self.plant,
            Role::Motor => &self.motor,
            Role::Controller => &self.controller,
        }
    }
    pub fn of_mut(&mut self, role: Role) -> &mut Vec<(String, Value)> {
        match role {
            Role::Plant => &mut self.plant,
            Role::Motor => &mut self.motor,
            Role::Controller => &mut self.controller,
        }
    }
}

/// The master's order of calls at a communication point (loop.py `ORDERS`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    GaussSeidel,
    Jacobi,
}

impl Order {
    pub fn parse(s: &str) -> Result<Order, String> {
        match s {
            "gauss-seidel" => Ok(Order::GaussSeidel),
            "jacobi" => Ok(Order::Jacobi),
            _ => Err(format!("order must be one of ('gauss-seidel', 'jacobi'), got '{s}'")),
        }
    }
}

/// One closed-loop run: the arguments of loop.py `ClosedLoop.run` and the three models.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// modelIdentifiers of the three roles (fmus.toml).
    pub plant: String,
    pub motor: String,
    pub controller: String,
    pub params: Params,
    pub duration: f64,
    pub h: f64,
    pub tolerance: Option<f64>,
    pub start_on_reference: bool,
    pub start_on_trajectory: bool,
    pub record_locals: bool,
    pub order: Order,
    /// The record's columns to keep ("plant.q1", ...; `None`: all). The loop computes every
    /// column at every step; only these are stored, so the memory of a run is steps x kept.
    pub keep: Option<Vec<String>>,
    /// Time each group of FMI calls (controller, motor and plant doStep, the get/set calls): a
    /// clock read per group per step, off by default.
    pub profile: bool,
}

impl Job {
    /// A run of the given models with loop.py's defaults (20 s, h = 0.8 ms, start on the
    /// reference, Gauss-Seidel).
    pub fn new(plant: &str, motor: &str, controller: &str) -> Job {
        Job {
            plant: plant.into(),
            motor: motor.into(),
            controller: controller.into(),
            params: Params::default(),
            duration: 20.0,
            h: H,
            tolerance: None,
            start_on_reference: true,
            start_on_trajectory: false,
            record_locals: false,
            order: Order::GaussSeidel,
            keep: None,
            profile: false,
        }
    }
}

/// Wall times of a run (loop.py `Result.timing`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timing {
    /// Reference start and the three initializations.
    pub init_s: f64,
    pub loop_wall_s: f64,
    /// With [`Job::profile`]: doStep of controller, motor, plant, and all get/set calls.
    pub do_step_s: Option<[f64; 3]>,
    pub getset_s: Option<f64>,
}

/// The record of a run: `steps` rows of `columns` (row-major), row k at t_k = k h holding the
/// plant outputs at t_k, the controller's sample k and the motor outputs applied over
/// [t_k, t_k + h] (loop.py).
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub columns: Vec<String>,
    pub steps: usize,
    pub data: Vec<f64>,
    pub timing: Timing,
}

// -- one FMU instance ---------------------------------------------------------------------------

/// The messages an instance logged (what fivebar.fmu keeps in its log deque), labelled as there:
/// "[Error] ParallelRobot: fmi2SetReal: ...".
struct Sink {
    messages: Mutex<Vec<String>>,
}

fn label(s: Status) -> &'static str {
    match s {
        Status::Ok => "OK",
        Status::Warning => "Warning",
        Status::Discard => "Discard",
        Status::Error => "Error",
        Status::Fatal => "Fatal",
        Status::Pending => "Pending",
    }
}

fn record_message(env: *mut c_void, instance: &str, status: Status, _category: &str, message: &str) {
    // env is the Sink boxed by the Fmu that owns the instance (and outlives it)
    let sink = unsafe { &*(env as *const Sink) };
    if let Ok(mut m) = sink.messages.lock() {
        m.push(format!("[{}] {instance}: {message}", label(status)));
    }
}

/// One FMI 2.0 co-simulation instance of a model, freed on drop.
struct Fmu {
    c: Fmi2Component,
    spec: &'static ModelSpec,
    // declared after `c` so that it outlives the instance whose logger points to it
    sink: Box<Sink>,
}

// The instance is owned by this value and used by one thread at a time (FMI 2.0's rule); the
// FMI layer's instances are Send.
unsafe impl Send for Fmu {}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { ffi::free_instance(self.c) };
    }
}

type R<T> = Result<T, String>;

impl Fmu {
    /// A fresh instance: the state fmi2Reset returns an instance to (the FMI layer's reset is
    /// `Run::start` and no model, as a new instance), named by its model as fivebar.fmu names them.
    fn new(entry: &ModelEntry) -> R<Fmu> {
        let spec = (entry.spec)();
        let sink = Box::new(Sink { messages: Mutex::new(Vec::new()) });
        let env = &*sink as *const Sink as *mut c_void;
        // Logging on, the debug categories off: the FMU calls the logger only for the categories
        // that are on (FMI 3.0 section 2.3.1, docs/fmi.md "Logging"), and the sink wants the
        // reasons of warnings and errors, not the per-step debug output.
        let mut log = Logger::with_callback(Callback::InProcess(record_message), env, spec.info.model_identifier, true);
        log.set_categories(false, [true, false, false, false, false, true]);
        let c = ffi::instantiate_in_process(entry, log);
        if c.is_null() {
            return Err(format!("{}: the instance could not be created", spec.info.model_identifier));
        }
        Ok(Fmu { c, spec, sink })
    }

    fn name(&self) -> &'static str {
        self.spec.info.model_identifier
    }

    fn var(&self, name: &str) -> R<&'static md::Variable> {
        self.spec.info.by_name(name).ok_or_else(|| {
            let params: Vec<&str> = self
                .spec
                .info
                .variables
                .iter()
                .filter(|v| v.causality == Causality::Parameter)
                .map(|v| v.name.as_str())
                .collect();
            format!("{} declares no variable '{name}' (parameters: {})", self.name(), params.join(", "))
        })
    }

    /// Value references of Real variables.
    fn real_vrs(&self, names: &[&str]) -> R<Vec<u32>> {
        names
            .iter()
            .map(|n| {
                let v = self.var(n)?;
                if v.ty != VarType::Real {
                    return Err(format!("{}.{n} is not Real", self.name()));
                }
                Ok(v.vr)
            })
            .collect()
    }

    /// The last `n` messages, " | "-joined (fivebar.fmu `FMU.last_messages`).
    fn last_messages(&self, n: usize) -> String {
        let m = self.sink.messages.lock().map(|m| m.clone()).unwrap_or_default();
        m[m.len().saturating_sub(n)..].join(" | ")
    }

    /// `Err` with the instance's last messages for a refused call (fmpy raises on a status
    /// above fmi2Warning).
    fn check(&self, status: Status, what: &str) -> R<()> {
        if status > Status::Warning {
            let msgs = self.last_messages(3);
            let why = if msgs.is_empty() { "no message logged".to_string() } else { msgs };
            return Err(format!("{}: {what} returned {}: {why}", self.name(), status.name()));
        }
        Ok(())
    }

    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status {
        debug_assert_eq!(vr.len(), out.len());
        unsafe { ffi::get_real(self.c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) }
    }

    fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status {
        debug_assert_eq!(vr.len(), v.len());
        unsafe { ffi::set_real(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }

    fn do_step(&mut self, t: f64, h: f64) -> Status {
        unsafe { ffi::do_step(self.c, t, h, FMI2_TRUE) }
    }

    fn get_reals(&mut self, names: &[&str]) -> R<Vec<f64>> {
        let vr = self.real_vrs(names)?;
        let mut out = vec![0.0; vr.len()];
        let s = self.get_real(&vr, &mut out);
        self.check(s, "fmi2GetReal")?;
        Ok(out)
    }

    fn set_reals(&mut self, names: &[&str], v: &[f64]) -> R<()> {
        let vr = self.real_vrs(names)?;
        let s = self.set_real(&vr, v);
        self.check(s, "fmi2SetReal")
    }

    /// A parameter or start value by name, through the fmi2SetXXX of its declared type (fivebar.fmu
    /// `FMU.set_value`); the FMU's own checks (range, causality, state) decide and say why.
    fn set_value(&mut self, name: &str, value: &Value) -> R<()> {
        let v = self.var(name)?;
        let wrong = || format!("{}.{name} is {}, got {value}", self.name(), v.ty.as_str());
        let vr = [v.vr];
        let s = match v.ty {
            VarType::Real => {
                let x = value.as_f64().ok_or_else(wrong)?;
                self.set_real(&vr, &[x])
            }
            VarType::Integer => {
                let i = match *value {
                    Value::Integer(i) => i,
                    Value::Real(x) if x.fract() == 0.0 && x.is_finite() => x as i64,
                    _ => return Err(wrong()),
                };
                let i = i32::try_from(i)
                    .map_err(|_| format!("{}.{name} = {i} does not fit an fmi2Integer", self.name()))?;
                unsafe { ffi::set_integer(self.c, vr.as_ptr(), 1, &i) }
            }
            VarType::Boolean => {
                let b = match *value {
                    Value::Boolean(b) => b,
                    Value::Integer(i) => i != 0,
                    _ => return Err(wrong()),
                };
                let b = if b { FMI2_TRUE } else { FMI2_FALSE };
                unsafe { ffi::set_boolean(self.c, vr.as_ptr(), 1, &b) }
            }
            VarType::String => {
                let Value::String(s) = value else { return Err(wrong()) };
                let cs = CString::new(s.replace('\0', "")).unwrap_or_default();
                let p: Fmi2String = cs.as_ptr();
                unsafe { ffi::set_string(self.c, vr.as_ptr(), 1, &p) }
            }
        };
        self.check(s, &format!("setting {name} = {value}"))
    }

    /// fmi2SetupExperiment + fmi2EnterInitializationMode (fivebar.fmu `enter_initialization`, as
    /// fmpy calls them).
    fn enter_initialization(&mut self, start: f64, stop: f64, tolerance: Option<f64>) -> R<()> {
        let (td, tol) = match tolerance {
            Some(t) => (FMI2_TRUE, t),
            None => (FMI2_FALSE, 0.0),
        };
        let s = unsafe { ffi::setup_experiment(self.c, td, tol, start, FMI2_TRUE, stop) };
        self.check(s, "fmi2SetupExperiment")?;
        let s = unsafe { ffi::enter_initialization_mode(self.c) };
        self.check(s, "fmi2EnterInitializationMode")
    }

    fn exit_initialization(&mut self) -> R<()> {
        let s = unsafe { ffi::exit_initialization_mode(self.c) };
        self.check(s, "fmi2ExitInitializationMode")
    }

    /// fivebar.fmu `FMU.initialize`: the values, then initialization mode and its end.
    fn initialize(&mut self, params: &[(String, Value)], start: f64, stop: f64, tolerance: Option<f64>) -> R<()> {
        for (k, v) in params {
            self.set_value(k, v)?;
        }
        self.enter_initialization(start, stop, tolerance)?;
        self.exit_initialization()
    }

    /// loop.py `_order`: the interface outputs of `role` first, then the other Real outputs (and
    /// with `locals` every Real local), in the order of the variable table.
    fn columns(&self, role: Role, locals: bool) -> Vec<&'static str> {
        let first = interface(role).1;
        let vars = &self.spec.info.variables;
        let mut out: Vec<&'static str> = first.to_vec();
        let real = |v: &&md::Variable| v.ty == VarType::Real;
        out.extend(
            vars.iter()
                .filter(|v| v.causality == Causality::Output && !first.contains(&v.name.as_str()))
                .filter(real)
                .map(|v| v.name.as_str()),
        );
        if locals {
            out.extend(vars.iter().filter(|v| v.causality == Causality::Local).filter(real).map(|v| v.name.as_str()));
        }
        out
    }

    /// Raises what loop.py `check_interface` raises for an instance that cannot serve `role`.
    fn check_interface(&self, role: Role) -> R<()> {
        let (ins, outs) = interface(role);
        for (causality, names) in [(Causality::Input, ins), (Causality::Output, outs)] {
            for n in names {
                let Some(v) = self.spec.info.by_name(n) else {
                    return Err(format!(
                        "{} cannot be the {} of the loop: it declares no {} '{n}' (the {} needs inputs {ins:?} and outputs {outs:?})",
                        self.name(),
                        role.name(),
                        causality.as_str(),
                        role.name()
                    ));
                };
                if v.causality != causality || v.ty != VarType::Real {
                    return Err(format!(
                        "{}.{n} is a {} {}; the {} of the loop needs a Real {} '{n}'",
                        self.name(),
                        v.ty.as_str(),
                        v.causality.as_str(),
                        role.name(),
                        causality.as_str()
                    ));
                }
            }
        }
        Ok(())
    }
}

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
fn steps_of(duration: f64, h: f64) -> R<usize> {
    let n = (duration / h).round_ties_even();
    if n.is_nan() || n < 1.0 {
        return Err("duration shorter than one step".into());
    }
    if !n.is_finite() || n > 1e12 {
        return Err(format!("duration = {duration} s with h = {h} s is not a number of steps this engine runs"));
    }
    Ok(n as usize)
}

// -- the run ------------------------------------------------------------------------------------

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

#[cfg(test)]
mod tests;

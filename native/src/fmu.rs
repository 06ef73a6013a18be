//! One FMU instance of the loop: created in process through the FMI 2.0 functions of the layer,
//! its parameters set by name from the model's own table, its messages collected for the error text.

use std::ffi::{c_void, CString};
use std::sync::Mutex;

use fivebar_fmi::abi::{common, fmi2};
use fivebar_fmi::logger::{Callback, Logger};
use fivebar_fmi::md::{self, Causality, VarType};
use fivebar_fmi::types::{Fmi2Component, Fmi2String, FMI2_FALSE, FMI2_TRUE};
use fivebar_fmi::{ModelEntry, ModelSpec, Status};

use crate::job::Value;
use crate::{interface, Role};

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
pub(crate) struct Fmu {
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
        unsafe { common::free_instance(self.c) };
    }
}

pub(crate) type R<T> = Result<T, String>;

impl Fmu {
    /// A fresh instance: the state fmi2Reset returns an instance to (the FMI layer's reset is
    /// `Run::start` and no model, as a new instance), named by its model as fivebar.fmu names them.
    pub(crate) fn new(entry: &ModelEntry) -> R<Fmu> {
        let spec = (entry.spec)();
        let sink = Box::new(Sink { messages: Mutex::new(Vec::new()) });
        let env = &*sink as *const Sink as *mut c_void;
        // Logging on, the debug categories off: the FMU calls the logger only for the categories
        // that are on (FMI 3.0 section 2.3.1, docs/fmi.md "Logging"), and the sink wants the
        // reasons of warnings and errors, not the per-step debug output.
        let mut log = Logger::with_callback(Callback::InProcess(record_message), env, spec.info.model_identifier, true);
        log.set_categories(false, [true, false, false, false, false, true]);
        let c = fmi2::instantiate_in_process(entry, log);
        if c.is_null() {
            return Err(format!("{}: the instance could not be created", spec.info.model_identifier));
        }
        Ok(Fmu { c, spec, sink })
    }

    pub(crate) fn name(&self) -> &'static str {
        self.spec.info.model_identifier
    }

    pub(crate) fn var(&self, name: &str) -> R<&'static md::Variable> {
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
    pub(crate) fn real_vrs(&self, names: &[&str]) -> R<Vec<u32>> {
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
    pub(crate) fn last_messages(&self, n: usize) -> String {
        let m = self.sink.messages.lock().map(|m| m.clone()).unwrap_or_default();
        m[m.len().saturating_sub(n)..].join(" | ")
    }

    /// `Err` with the instance's last messages for a refused call (fmpy raises on a status
    /// above fmi2Warning).
    pub(crate) fn check(&self, status: Status, what: &str) -> R<()> {
        if status > Status::Warning {
            let msgs = self.last_messages(3);
            let why = if msgs.is_empty() { "no message logged".to_string() } else { msgs };
            return Err(format!("{}: {what} returned {}: {why}", self.name(), status.name()));
        }
        Ok(())
    }

    pub(crate) fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status {
        debug_assert_eq!(vr.len(), out.len());
        unsafe { fmi2::get_real(self.c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) }
    }

    pub(crate) fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status {
        debug_assert_eq!(vr.len(), v.len());
        unsafe { fmi2::set_real(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }

    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> Status {
        unsafe { fmi2::do_step(self.c, t, h, FMI2_TRUE) }
    }

    pub(crate) fn get_reals(&mut self, names: &[&str]) -> R<Vec<f64>> {
        let vr = self.real_vrs(names)?;
        let mut out = vec![0.0; vr.len()];
        let s = self.get_real(&vr, &mut out);
        self.check(s, "fmi2GetReal")?;
        Ok(out)
    }

    pub(crate) fn set_reals(&mut self, names: &[&str], v: &[f64]) -> R<()> {
        let vr = self.real_vrs(names)?;
        let s = self.set_real(&vr, v);
        self.check(s, "fmi2SetReal")
    }

    /// A parameter or start value by name, through the fmi2SetXXX of its declared type (fivebar.fmu
    /// `FMU.set_value`); the FMU's own checks (range, causality, state) decide and say why.
    pub(crate) fn set_value(&mut self, name: &str, value: &Value) -> R<()> {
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
                unsafe { fmi2::set_integer(self.c, vr.as_ptr(), 1, &i) }
            }
            VarType::Boolean => {
                let b = match *value {
                    Value::Boolean(b) => b,
                    Value::Integer(i) => i != 0,
                    _ => return Err(wrong()),
                };
                let b = if b { FMI2_TRUE } else { FMI2_FALSE };
                unsafe { fmi2::set_boolean(self.c, vr.as_ptr(), 1, &b) }
            }
            VarType::String => {
                let Value::String(s) = value else { return Err(wrong()) };
                let cs = CString::new(s.replace('\0', "")).unwrap_or_default();
                let p: Fmi2String = cs.as_ptr();
                unsafe { fmi2::set_string(self.c, vr.as_ptr(), 1, &p) }
            }
        };
        self.check(s, &format!("setting {name} = {value}"))
    }

    /// fmi2SetupExperiment + fmi2EnterInitializationMode (fivebar.fmu `enter_initialization`, as
    /// fmpy calls them).
    pub(crate) fn enter_initialization(&mut self, start: f64, stop: f64, tolerance: Option<f64>) -> R<()> {
        let (td, tol) = match tolerance {
            Some(t) => (FMI2_TRUE, t),
            None => (FMI2_FALSE, 0.0),
        };
        let s = unsafe { fmi2::setup_experiment(self.c, td, tol, start, FMI2_TRUE, stop) };
        self.check(s, "fmi2SetupExperiment")?;
        let s = unsafe { fmi2::enter_initialization_mode(self.c) };
        self.check(s, "fmi2EnterInitializationMode")
    }

    pub(crate) fn exit_initialization(&mut self) -> R<()> {
        let s = unsafe { fmi2::exit_initialization_mode(self.c) };
        self.check(s, "fmi2ExitInitializationMode")
    }

    /// fivebar.fmu `FMU.initialize`: the values, then initialization mode and its end.
    pub(crate) fn initialize(
        &mut self,
        params: &[(String, Value)],
        start: f64,
        stop: f64,
        tolerance: Option<f64>,
    ) -> R<()> {
        for (k, v) in params {
            self.set_value(k, v)?;
        }
        self.enter_initialization(start, stop, tolerance)?;
        self.exit_initialization()
    }

    /// loop.py `_order`: the interface outputs of `role` first, then the other Real outputs (and
    /// with `locals` every Real local), in the order of the variable table.
    pub(crate) fn columns(&self, role: Role, locals: bool) -> Vec<&'static str> {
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
    pub(crate) fn check_interface(&self, role: Role) -> R<()> {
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

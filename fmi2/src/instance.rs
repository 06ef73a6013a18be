//! The generic FMU instance: state machine, variable access rules, time bookkeeping, FMU state.

use std::ffi::{c_void, CString};

use model_description::{Causality, Initial, VarType, Variability, Variable};
use serde::{Deserialize, Serialize};

use crate::logger::Logger;
use crate::{Experiment, Model, ModelError, ModelSpec, Status, Values};

/// The FMI 2.0 co-simulation states this implementation can be in (steps are synchronous, so
/// stepInProgress and stepCanceled never occur).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FmuState {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

impl FmuState {
    pub fn name(self) -> &'static str {
        match self {
            FmuState::Instantiated => "instantiated",
            FmuState::InitializationMode => "initializationMode",
            FmuState::StepComplete => "stepComplete",
            FmuState::StepFailed => "stepFailed",
            FmuState::Terminated => "terminated",
            FmuState::Error => "error",
        }
    }
}

/// A model a library serves: its table and a constructor of type-erased instances.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    pub spec: fn() -> &'static ModelSpec,
    pub create: fn(Logger, &'static ModelSpec) -> Box<dyn Erased>,
}

pub(crate) fn create<M: Model>(log: Logger, spec: &'static ModelSpec) -> Box<dyn Erased> {
    Box::new(Instance::<M>::new(log, spec))
}

/// Object-safe interface the C functions call; implemented by [`Instance<M>`].
#[allow(clippy::too_many_arguments)]
pub trait Erased: Send {
    fn logger(&self) -> &Logger;
    fn spec(&self) -> &'static ModelSpec;
    fn state(&self) -> FmuState;
    /// Puts the instance into the error state after a panic was caught.
    fn poison(&mut self);
    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status;
    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status;
    fn enter_initialization_mode(&mut self) -> Status;
    fn exit_initialization_mode(&mut self) -> Status;
    fn terminate(&mut self) -> Status;
    fn reset(&mut self) -> Status;
    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status;
    fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> Status;
    fn get_boolean(&mut self, vr: &[u32], out: &mut [i32]) -> Status;
    fn get_string(&mut self, vr: &[u32], out: &mut [*const std::ffi::c_char]) -> Status;
    fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status;
    fn set_integer(&mut self, vr: &[u32], v: &[i32]) -> Status;
    fn set_boolean(&mut self, vr: &[u32], v: &[i32]) -> Status;
    fn set_string(&mut self, vr: &[u32], v: &[String]) -> Status;
    fn get_fmu_state(&mut self, state: &mut *mut c_void) -> Status;
    fn set_fmu_state(&mut self, state: *mut c_void) -> Status;
    fn free_fmu_state(&mut self, state: &mut *mut c_void) -> Status;
    fn serialized_size(&mut self, state: *mut c_void) -> Result<usize, Status>;
    fn serialize(&mut self, state: *mut c_void, out: &mut [u8]) -> Status;
    fn deserialize(&mut self, bytes: &[u8], state: &mut *mut c_void) -> Status;
    fn do_step(&mut self, t: f64, h: f64) -> Status;
    fn last_step_status(&self) -> Status;
    fn last_successful_time(&self) -> f64;
    fn terminated_requested(&self) -> bool;
    /// Logs and returns `status` for `function`.
    fn fail(&self, status: Status, function: &str, message: &str) -> Status {
        self.logger().log(status, &format!("{function}: {message}"));
        status
    }
}

const STATE_MAGIC: u64 = 0x4642_5354_4154_4532; // "FBSTATE2"
const SER_MAGIC: &[u8; 8] = b"FIVEBAR2";
const SER_VERSION: u32 = 1;

/// What an FMU state holds: everything needed to continue bit-identically.
#[derive(Clone, Serialize, Deserialize)]
struct Saved<S> {
    state: FmuState,
    values: Values,
    /// The values the model was initialised from (to rebuild it on fmi2SetFMUstate).
    init_values: Option<Values>,
    model: Option<S>,
    exp: (Option<f64>, f64, Option<f64>),
    time: f64,
    last_h: f64,
    dirty: bool,
    last_status: Status,
    last_successful_time: f64,
    terminate_requested: bool,
}

/// An fmi2FMUstate: a header checked before the cast, then the saved state.
#[repr(C)]
struct StateBox<S> {
    magic: u64,
    guid_hash: u64,
    saved: Saved<S>,
}

fn hash_str(s: &str) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

pub struct Instance<M: Model> {
    spec: &'static ModelSpec,
    log: Logger,
    state: FmuState,
    values: Values,
    init_values: Option<Values>,
    model: Option<M>,
    /// Inputs or parameters changed since the model last computed its outputs.
    dirty: bool,
    tolerance: Option<f64>,
    start_time: f64,
    stop_time: Option<f64>,
    /// The current communication point: start time, then t_c + h of the last successful step.
    time: f64,
    last_h: f64,
    last_status: Status,
    last_successful_time: f64,
    terminate_requested: bool,
    string_cache: Vec<CString>,
    /// FMU states handed out and not yet freed (freed with the instance).
    live_states: Vec<*mut StateBox<M::Snapshot>>,
}

// The raw pointers in `live_states` are owned by this instance.
unsafe impl<M: Model> Send for Instance<M> {}

impl<M: Model> Drop for Instance<M> {
    fn drop(&mut self) {
        for p in self.live_states.drain(..) {
            unsafe { drop(Box::from_raw(p)) };
        }
    }
}

fn describe(v: &Variable) -> String {
    format!(
        "variable {} (valueReference {}, causality={}, variability={})",
        v.name,
        v.vr,
        v.causality.as_str(),
        v.variability.as_str()
    )
}

impl<M: Model> Instance<M> {
    pub fn new(log: Logger, spec: &'static ModelSpec) -> Self {
        Instance {
            spec,
            log,
            state: FmuState::Instantiated,
            values: spec.start_values(),
            init_values: None,
            model: None,
            dirty: true,
            tolerance: None,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            last_h: 0.0,
            last_status: Status::Ok,
            last_successful_time: 0.0,
            terminate_requested: false,
            string_cache: Vec::new(),
            live_states: Vec::new(),
        }
    }

    fn experiment(&self) -> Experiment {
        Experiment { start_time: self.start_time, stop_time: self.stop_time, tolerance: self.tolerance }
    }

    fn model_failed(&mut self, function: &str, e: ModelError) -> Status {
        let status = if e.status <= Status::Warning { Status::Error } else { e.status };
        self.state = match status {
            Status::Discard => FmuState::StepFailed,
            _ => FmuState::Error,
        };
        self.log.log(status, &format!("{function}: {}", e.message));
        status
    }

    /// In initialization mode: (re)builds the model when parameters or start values changed.
    fn ensure_initialized(&mut self, function: &str) -> Status {
        if self.model.is_some() && !self.dirty {
            return Status::Ok;
        }
        let mut vals = self.values.clone();
        let init_snapshot = self.values.clone();
        match M::initialize(&mut vals, &self.experiment()) {
            Ok(m) => {
                self.model = Some(m);
                self.values = vals;
                self.init_values = Some(init_snapshot);
                self.dirty = false;
                Status::Ok
            }
            Err(e) => {
                self.model = None;
                self.model_failed(function, e)
            }
        }
    }

    /// Before a get: make outputs consistent with the inputs set since the last computation.
    fn refresh(&mut self, function: &str) -> Status {
        match self.state {
            FmuState::InitializationMode => self.ensure_initialized(function),
            FmuState::StepComplete if self.dirty => {
                let t = self.time;
                if let Some(m) = self.model.as_mut() {
                    if let Err(e) = m.calculate(&mut self.values, t) {
                        return self.model_failed(function, e);
                    }
                }
                self.dirty = false;
                Status::Ok
            }
            _ => Status::Ok,
        }
    }

    fn check_get_state(&self, function: &str) -> Result<(), Status> {
        match self.state {
            FmuState::Instantiated => Err(self.fail(
                Status::Error,
                function,
                "values can be read only after fmi2EnterInitializationMode (state is instantiated)",
            )),
            _ => Ok(()),
        }
    }

    fn lookup(&self, function: &str, ty: VarType, vr: u32) -> Result<&'static Variable, Status> {
        match self.spec.info.variable(ty, vr) {
            Some(v) => Ok(v),
            None => {
                let n = self.spec.info.count(ty);
                Err(self.fail(
                    Status::Error,
                    function,
                    &format!(
                        "valueReference {vr} is not a {} variable of {} (valid: 0..{})",
                        ty.as_str(),
                        self.spec.info.model_identifier,
                        n.saturating_sub(1)
                    ),
                ))
            }
        }
    }

    /// The FMI 2.0 rules on which variables fmi2SetXXX may change in which state.
    fn check_settable(&self, function: &str, v: &Variable) -> Result<(), Status> {
        let ok = match self.state {
            FmuState::Instantiated => {
                v.variability != Variability::Constant
                    && (matches!(v.initial, Some(Initial::Exact | Initial::Approx)) || v.causality == Causality::Input)
            }
            FmuState::InitializationMode => {
                v.variability != Variability::Constant
                    && (v.initial == Some(Initial::Exact) || v.causality == Causality::Input)
            }
            FmuState::StepComplete => {
                v.causality == Causality::Input
                    || (v.causality == Causality::Parameter && v.variability == Variability::Tunable)
            }
            _ => false,
        };
        if ok {
            return Ok(());
        }
        let why = match self.state {
            FmuState::Instantiated | FmuState::InitializationMode => {
                "only inputs, parameters and variables with initial=\"exact\" may be set before initialization ends"
            }
            FmuState::StepComplete => {
                "after initialization only inputs and tunable parameters may be set; fixed parameters and start values need fmi2Reset"
            }
            FmuState::Terminated => "the instance is terminated; call fmi2Reset to simulate again",
            FmuState::Error => "the instance is in the error state; call fmi2Reset or fmi2SetFMUstate",
            FmuState::StepFailed => "the last step failed; call fmi2SetFMUstate, fmi2Terminate or fmi2Reset",
        };
        Err(self.fail(
            Status::Error,
            function,
            &format!("cannot set {} in state {}: {why}", describe(v), self.state.name()),
        ))
    }

    fn check_range(&self, function: &str, v: &Variable, x: f64) -> Result<(), Status> {
        if let Some(lo) = v.min {
            if x < lo {
                return Err(self.fail(
                    Status::Error,
                    function,
                    &format!("value {x} of variable {} is below its min = {lo}{}", v.name, unit_suffix(v)),
                ));
            }
        }
        if let Some(hi) = v.max {
            if x > hi {
                return Err(self.fail(
                    Status::Error,
                    function,
                    &format!("value {x} of variable {} is above its max = {hi}{}", v.name, unit_suffix(v)),
                ));
            }
        }
        Ok(())
    }

    fn validate_set<T: Copy>(
        &self,
        function: &str,
        ty: VarType,
        vr: &[u32],
        values: &[T],
        check: impl Fn(&Self, &Variable, T) -> Result<(), Status>,
    ) -> Result<(), Status> {
        for (k, &r) in vr.iter().enumerate() {
            let v = self.lookup(function, ty, r)?;
            self.check_settable(function, v)?;
            check(self, v, values[k])?;
        }
        Ok(())
    }

    fn after_set(&mut self) {
        self.dirty = true;
    }

    fn to_box(&self) -> Box<StateBox<M::Snapshot>> {
        Box::new(StateBox {
            magic: STATE_MAGIC,
            guid_hash: hash_str(&self.spec.guid),
            saved: Saved {
                state: self.state,
                values: self.values.clone(),
                init_values: self.init_values.clone(),
                model: self.model.as_ref().map(|m| m.snapshot()),
                exp: (self.tolerance, self.start_time, self.stop_time),
                time: self.time,
                last_h: self.last_h,
                dirty: self.dirty,
                last_status: self.last_status,
                last_successful_time: self.last_successful_time,
                terminate_requested: self.terminate_requested,
            },
        })
    }

    /// Checks that `p` is a live FMU state of this instance.
    fn check_state_ptr(&self, function: &str, p: *mut c_void) -> Result<*mut StateBox<M::Snapshot>, Status> {
        if p.is_null() {
            return Err(self.fail(Status::Error, function, "the FMU state pointer is NULL"));
        }
        let sp = p as *mut StateBox<M::Snapshot>;
        if !self.live_states.contains(&sp) {
            return Err(self.fail(
                Status::Error,
                function,
                "the FMU state was not created by fmi2GetFMUstate/fmi2DeSerializeFMUstate of this instance, or was already freed",
            ));
        }
        let b = unsafe { &*sp };
        if b.magic != STATE_MAGIC || b.guid_hash != hash_str(&self.spec.guid) {
            return Err(self.fail(Status::Error, function, "the FMU state is corrupt"));
        }
        Ok(sp)
    }

    fn apply_saved(&mut self, s: &Saved<M::Snapshot>) -> Status {
        const F: &str = "fmi2SetFMUstate";
        // Rebuild the model unless the current one was initialised from the same values.
        match (&s.model, &s.init_values) {
            (Some(snap), Some(init)) => {
                let same = self.model.is_some() && self.init_values.as_ref() == Some(init);
                if !same {
                    let mut vals = init.clone();
                    let exp = Experiment { tolerance: s.exp.0, start_time: s.exp.1, stop_time: s.exp.2 };
                    match M::initialize(&mut vals, &exp) {
                        Ok(m) => self.model = Some(m),
                        Err(e) => {
                            return self.fail(
                                Status::Error,
                                F,
                                &format!("cannot rebuild the model of the saved state: {}", e.message),
                            )
                        }
                    }
                }
                if let Err(e) = self.model.as_mut().expect("model").restore(snap) {
                    return self.fail(Status::Error, F, &format!("cannot restore the saved state: {}", e.message));
                }
            }
            _ => self.model = None,
        }
        self.state = s.state;
        self.values = s.values.clone();
        self.init_values = s.init_values.clone();
        self.tolerance = s.exp.0;
        self.start_time = s.exp.1;
        self.stop_time = s.exp.2;
        self.time = s.time;
        self.last_h = s.last_h;
        self.dirty = s.dirty;
        self.last_status = s.last_status;
        self.last_successful_time = s.last_successful_time;
        self.terminate_requested = s.terminate_requested;
        self.log
            .debug("logEvents", &format!("fmi2SetFMUstate: restored state {} at t = {}", self.state.name(), self.time));
        Status::Ok
    }
}

fn unit_suffix(v: &Variable) -> String {
    v.unit.map(|u| format!(" {u}")).unwrap_or_default()
}

macro_rules! require_state {
    ($self:ident, $f:expr, [$($s:ident),+]) => {
        if !matches!($self.state, $(FmuState::$s)|+) {
            let allowed: &[&str] = &[$(FmuState::$s.name()),+];
            return $self.fail(Status::Error, $f, &format!("not allowed in state {} (allowed in: {})", $self.state.name(), allowed.join(", ")));
        }
    };
}

impl<M: Model> Erased for Instance<M> {
    fn logger(&self) -> &Logger {
        &self.log
    }
    fn spec(&self) -> &'static ModelSpec {
        self.spec
    }
    fn state(&self) -> FmuState {
        self.state
    }
    fn poison(&mut self) {
        self.state = FmuState::Error;
    }

    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        match self.log.set_debug_logging(on, categories) {
            Ok(()) => Status::Ok,
            Err(e) => self.fail(Status::Error, "fmi2SetDebugLogging", &e),
        }
    }

    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        const F: &str = "fmi2SetupExperiment";
        require_state!(self, F, [Instantiated]);
        if !start.is_finite() {
            return self.fail(Status::Error, F, &format!("startTime = {start} is not finite"));
        }
        if let Some(s) = stop {
            if !s.is_finite() || s < start {
                return self.fail(
                    Status::Error,
                    F,
                    &format!("stopTime = {s} must be finite and >= startTime = {start}"),
                );
            }
        }
        if let Some(t) = tolerance {
            if !(t.is_finite() && t > 0.0) {
                return self.fail(Status::Error, F, &format!("tolerance = {t} must be finite and > 0"));
            }
        }
        self.tolerance = tolerance;
        self.start_time = start;
        self.stop_time = stop;
        self.time = start;
        self.log
            .debug("logEvents", &format!("{F}: startTime = {start}, stopTime = {stop:?}, tolerance = {tolerance:?}"));
        Status::Ok
    }

    fn enter_initialization_mode(&mut self) -> Status {
        require_state!(self, "fmi2EnterInitializationMode", [Instantiated]);
        self.state = FmuState::InitializationMode;
        self.time = self.start_time;
        self.dirty = true;
        self.log.debug("logEvents", "fmi2EnterInitializationMode");
        Status::Ok
    }

    fn exit_initialization_mode(&mut self) -> Status {
        const F: &str = "fmi2ExitInitializationMode";
        require_state!(self, F, [InitializationMode]);
        let st = self.ensure_initialized(F);
        if st != Status::Ok {
            return st;
        }
        self.state = FmuState::StepComplete;
        self.time = self.start_time;
        self.last_successful_time = self.start_time;
        self.last_status = Status::Ok;
        self.log.debug("logEvents", &format!("{F}: initialized at t = {}", self.time));
        Status::Ok
    }

    fn terminate(&mut self) -> Status {
        require_state!(self, "fmi2Terminate", [StepComplete, StepFailed]);
        self.state = FmuState::Terminated;
        self.log.debug("logEvents", "fmi2Terminate");
        Status::Ok
    }

    fn reset(&mut self) -> Status {
        require_state!(
            self,
            "fmi2Reset",
            [Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error]
        );
        self.state = FmuState::Instantiated;
        self.values = self.spec.start_values();
        self.init_values = None;
        self.model = None;
        self.dirty = true;
        self.tolerance = None;
        self.start_time = 0.0;
        self.stop_time = None;
        self.time = 0.0;
        self.last_h = 0.0;
        self.last_status = Status::Ok;
        self.last_successful_time = 0.0;
        self.terminate_requested = false;
        self.log.debug("logEvents", "fmi2Reset: back to the instantiated state with start values");
        Status::Ok
    }

    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status {
        const F: &str = "fmi2GetReal";
        if let Err(s) = self.check_get_state(F) {
            return s;
        }
        for &r in vr {
            if let Err(s) = self.lookup(F, VarType::Real, r) {
                return s;
            }
        }
        let st = self.refresh(F);
        if st > Status::Warning {
            return st;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.values.r[r as usize];
        }
        Status::Ok
    }

    fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> Status {
        const F: &str = "fmi2GetInteger";
        if let Err(s) = self.check_get_state(F) {
            return s;
        }
        for &r in vr {
            if let Err(s) = self.lookup(F, VarType::Integer, r) {
                return s;
            }
        }
        let st = self.refresh(F);
        if st > Status::Warning {
            return st;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.values.i[r as usize];
        }
        Status::Ok
    }

    fn get_boolean(&mut self, vr: &[u32], out: &mut [i32]) -> Status {
        const F: &str = "fmi2GetBoolean";
        if let Err(s) = self.check_get_state(F) {
            return s;
        }
        for &r in vr {
            if let Err(s) = self.lookup(F, VarType::Boolean, r) {
                return s;
            }
        }
        let st = self.refresh(F);
        if st > Status::Warning {
            return st;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.values.b[r as usize] as i32;
        }
        Status::Ok
    }

    fn get_string(&mut self, vr: &[u32], out: &mut [*const std::ffi::c_char]) -> Status {
        const F: &str = "fmi2GetString";
        if let Err(s) = self.check_get_state(F) {
            return s;
        }
        for &r in vr {
            if let Err(s) = self.lookup(F, VarType::String, r) {
                return s;
            }
        }
        let st = self.refresh(F);
        if st > Status::Warning {
            return st;
        }
        // The returned pointers stay valid until the next fmi2GetString call.
        self.string_cache.clear();
        for &r in vr {
            self.string_cache.push(CString::new(self.values.s[r as usize].replace('\0', "")).unwrap_or_default());
        }
        for (k, c) in self.string_cache.iter().enumerate() {
            out[k] = c.as_ptr();
        }
        Status::Ok
    }

    fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status {
        const F: &str = "fmi2SetReal";
        let r = self.validate_set(F, VarType::Real, vr, v, |s, var, x| {
            if !x.is_finite() {
                return Err(s.fail(
                    Status::Error,
                    F,
                    &format!("value {x} for variable {} (valueReference {}) is not a finite number", var.name, var.vr),
                ));
            }
            s.check_range(F, var, x)
        });
        if let Err(s) = r {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.values.r[r as usize] = v[k];
        }
        self.after_set();
        Status::Ok
    }

    fn set_integer(&mut self, vr: &[u32], v: &[i32]) -> Status {
        const F: &str = "fmi2SetInteger";
        if let Err(s) = self.validate_set(F, VarType::Integer, vr, v, |s, var, x| s.check_range(F, var, x as f64)) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.values.i[r as usize] = v[k];
        }
        self.after_set();
        Status::Ok
    }

    fn set_boolean(&mut self, vr: &[u32], v: &[i32]) -> Status {
        const F: &str = "fmi2SetBoolean";
        if let Err(s) = self.validate_set(F, VarType::Boolean, vr, v, |_, _, _| Ok(())) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.values.b[r as usize] = v[k] != 0;
        }
        self.after_set();
        Status::Ok
    }

    fn set_string(&mut self, vr: &[u32], v: &[String]) -> Status {
        const F: &str = "fmi2SetString";
        let idx: Vec<usize> = (0..vr.len()).collect();
        if let Err(s) = self.validate_set(F, VarType::String, vr, &idx, |_, _, _| Ok(())) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.values.s[r as usize] = v[k].clone();
        }
        self.after_set();
        Status::Ok
    }

    fn get_fmu_state(&mut self, state: &mut *mut c_void) -> Status {
        const F: &str = "fmi2GetFMUstate";
        if !state.is_null() {
            // Overwrite an existing state of this instance in place (FMI 2.0 allows reuse).
            let sp = match self.check_state_ptr(F, *state) {
                Ok(p) => p,
                Err(s) => return s,
            };
            let b = self.to_box();
            unsafe { (*sp).saved = b.saved };
            return Status::Ok;
        }
        let p = Box::into_raw(self.to_box());
        self.live_states.push(p);
        *state = p as *mut c_void;
        self.log.debug("logEvents", &format!("{F}: saved state {} at t = {}", self.state.name(), self.time));
        Status::Ok
    }

    fn set_fmu_state(&mut self, state: *mut c_void) -> Status {
        let sp = match self.check_state_ptr("fmi2SetFMUstate", state) {
            Ok(p) => p,
            Err(s) => return s,
        };
        let saved = unsafe { (*sp).saved.clone() };
        self.apply_saved(&saved)
    }

    fn free_fmu_state(&mut self, state: &mut *mut c_void) -> Status {
        if state.is_null() {
            return Status::Ok;
        }
        let sp = match self.check_state_ptr("fmi2FreeFMUstate", *state) {
            Ok(p) => p,
            Err(s) => return s,
        };
        self.live_states.retain(|&p| p != sp);
        unsafe { drop(Box::from_raw(sp)) };
        *state = std::ptr::null_mut();
        Status::Ok
    }

    fn serialized_size(&mut self, state: *mut c_void) -> Result<usize, Status> {
        let sp = self.check_state_ptr("fmi2SerializedFMUstateSize", state)?;
        let bytes = encode(&self.spec.guid, unsafe { &(*sp).saved });
        match bytes {
            Ok(b) => Ok(b.len()),
            Err(e) => Err(self.fail(Status::Error, "fmi2SerializedFMUstateSize", &e)),
        }
    }

    fn serialize(&mut self, state: *mut c_void, out: &mut [u8]) -> Status {
        const F: &str = "fmi2SerializeFMUstate";
        let sp = match self.check_state_ptr(F, state) {
            Ok(p) => p,
            Err(s) => return s,
        };
        let bytes = match encode(&self.spec.guid, unsafe { &(*sp).saved }) {
            Ok(b) => b,
            Err(e) => return self.fail(Status::Error, F, &e),
        };
        if out.len() != bytes.len() {
            return self.fail(
                Status::Error,
                F,
                &format!("size = {} does not match fmi2SerializedFMUstateSize = {}", out.len(), bytes.len()),
            );
        }
        out.copy_from_slice(&bytes);
        Status::Ok
    }

    fn deserialize(&mut self, bytes: &[u8], state: &mut *mut c_void) -> Status {
        const F: &str = "fmi2DeSerializeFMUstate";
        let saved: Saved<M::Snapshot> = match decode(&self.spec.guid, self.spec.info.model_identifier, bytes) {
            Ok(s) => s,
            Err(e) => return self.fail(Status::Error, F, &e),
        };
        if saved.values.r.len() != self.values.r.len()
            || saved.values.i.len() != self.values.i.len()
            || saved.values.b.len() != self.values.b.len()
            || saved.values.s.len() != self.values.s.len()
        {
            return self.fail(Status::Error, F, "the serialized state has a different variable table");
        }
        if !state.is_null() {
            if let Ok(sp) = self.check_state_ptr(F, *state) {
                unsafe { (*sp).saved = saved };
                return Status::Ok;
            }
            return Status::Error;
        }
        let b = Box::new(StateBox { magic: STATE_MAGIC, guid_hash: hash_str(&self.spec.guid), saved });
        let p = Box::into_raw(b);
        self.live_states.push(p);
        *state = p as *mut c_void;
        Status::Ok
    }

    fn do_step(&mut self, t: f64, h: f64) -> Status {
        const F: &str = "fmi2DoStep";
        if self.state != FmuState::StepComplete {
            let hint = match self.state {
                FmuState::Instantiated | FmuState::InitializationMode => {
                    "call fmi2EnterInitializationMode and fmi2ExitInitializationMode first"
                }
                FmuState::StepFailed => "the last step failed; restore a state with fmi2SetFMUstate or terminate",
                FmuState::Terminated => "the instance is terminated; call fmi2Reset to simulate again",
                _ => "the instance is in the error state; call fmi2Reset or fmi2SetFMUstate",
            };
            return self.fail(Status::Error, F, &format!("not allowed in state {}: {hint}", self.state.name()));
        }
        if !t.is_finite() {
            return self.fail(Status::Error, F, &format!("currentCommunicationPoint = {t} is not finite"));
        }
        if !(h.is_finite() && h > 0.0) {
            return self.fail(Status::Error, F, &format!("communicationStepSize = {h} must be finite and > 0"));
        }
        if t + h <= t {
            return self.fail(
                Status::Error,
                F,
                &format!("communicationStepSize = {h:e} is below the resolution of the time t = {t}"),
            );
        }
        // Consecutive steps: t must be the end of the previous step (or the start time).
        let tol = 1e-6 * h.max(self.last_h) + 16.0 * f64::EPSILON * t.abs().max(self.time.abs());
        if (t - self.time).abs() > tol {
            return self.fail(
                Status::Error,
                F,
                &format!(
                    "currentCommunicationPoint = {t} does not continue from the FMU time {} (difference {:e} > tolerance {tol:e}): the importer skipped or repeated time; restore an FMU state to go back",
                    self.time,
                    t - self.time
                ),
            );
        }
        if let Some(stop) = self.stop_time {
            let end = t + h;
            if end > stop + 1e-6 * h + 16.0 * f64::EPSILON * stop.abs() {
                return self.fail(
                    Status::Error,
                    F,
                    &format!("the step to t = {end} goes beyond stopTime = {stop} set by fmi2SetupExperiment"),
                );
            }
        }
        let model = self.model.as_mut().expect("a model exists in stepComplete");
        match model.do_step(&mut self.values, t, h) {
            Ok(()) => {
                self.time = t + h;
                self.last_h = h;
                self.dirty = false;
                self.last_status = Status::Ok;
                self.last_successful_time = self.time;
                if self.log.debug_enabled("logAll") {
                    self.log.debug("logAll", &format!("{F}: t = {t} -> {}", self.time));
                }
                Status::Ok
            }
            Err(e) => {
                let st = self.model_failed(F, e);
                self.last_status = st;
                if st == Status::Discard {
                    self.terminate_requested = true;
                }
                st
            }
        }
    }

    fn last_step_status(&self) -> Status {
        self.last_status
    }
    fn last_successful_time(&self) -> f64 {
        self.last_successful_time
    }
    fn terminated_requested(&self) -> bool {
        self.terminate_requested
    }
}

fn encode<S: Serialize>(guid: &str, s: &Saved<S>) -> Result<Vec<u8>, String> {
    let body = postcard::to_allocvec(s).map_err(|e| format!("serialisation failed: {e}"))?;
    let mut out = Vec::with_capacity(body.len() + 64);
    out.extend_from_slice(SER_MAGIC);
    out.extend_from_slice(&SER_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

fn decode<S: for<'de> Deserialize<'de>>(guid: &str, model: &str, b: &[u8]) -> Result<Saved<S>, String> {
    if b.len() < 16 || &b[0..8] != SER_MAGIC {
        return Err(format!("the {} bytes are not a serialized FMU state of this project (bad header)", b.len()));
    }
    let version = u32::from_le_bytes(b[8..12].try_into().unwrap());
    if version != SER_VERSION {
        return Err(format!("serialized state format version {version} is not supported (expected {SER_VERSION})"));
    }
    let n = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    if b.len() < 16 + n {
        return Err("the serialized state is truncated".into());
    }
    let g = std::str::from_utf8(&b[16..16 + n]).unwrap_or("?");
    if g != guid {
        return Err(format!("the serialized state belongs to GUID {g}, not to this {model} FMU (GUID {guid})"));
    }
    postcard::from_bytes(&b[16 + n..]).map_err(|e| format!("the serialized state is corrupt: {e}"))
}

//! The generic FMU instance: variable access rules, time bookkeeping, finite-output checks, FMU
//! state (get/set/serialize, validated before use). Which call is allowed in which state is the
//! table of [`crate::state_table`].

use std::ffi::{c_void, CString};

use model_description::{Causality, Initial, VarType, Variability, Variable};
use serde::{Deserialize, Serialize};

use crate::logger::Logger;
use crate::state_table::reachable;
pub use crate::state_table::{Api, Call, FmuState, Interface};
use crate::{Experiment, Model, ModelError, ModelSpec, Status, Values};

/// A model a library serves: its table and a constructor of type-erased instances.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    pub spec: fn() -> &'static ModelSpec,
    pub create: fn(Logger, &'static ModelSpec) -> Box<dyn Erased>,
    /// A Model Exchange instance (only for a model whose description has `<ModelExchange>`).
    pub create_me: fn(Logger, &'static ModelSpec) -> Box<dyn Erased>,
}

pub(crate) fn create<M: Model>(log: Logger, spec: &'static ModelSpec) -> Box<dyn Erased> {
    Box::new(Instance::<M>::new(log, spec))
}

pub(crate) fn create_me<M: Model>(log: Logger, spec: &'static ModelSpec) -> Box<dyn Erased> {
    let mut i = Instance::<M>::new(log, spec);
    i.me = true;
    Box::new(i)
}

/// Object-safe interface the C functions call; implemented by [`Instance<M>`].
#[allow(clippy::too_many_arguments)]
pub trait Erased: Send {
    fn logger(&self) -> &Logger;
    fn spec(&self) -> &'static ModelSpec;
    fn state(&self) -> FmuState;
    /// The interface the instance was created for (its column of the state table).
    fn interface(&self) -> Interface;
    /// Puts the instance into the state a call that returned fmi2Error / fmi3Error (or a caught
    /// panic) leaves it in: FMI 2.0's error state, FMI 3.0's Terminated ([`FmuState::after_error`]).
    fn poison(&mut self);
    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status;
    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status;
    fn enter_initialization_mode(&mut self) -> Status;
    fn exit_initialization_mode(&mut self) -> Status;
    fn terminate(&mut self) -> Status;
    fn reset(&mut self) -> Status;
    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status;
    fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> Status {
        self.get_integer_as(Call::GetInteger, vr, out)
    }
    /// fmi2GetInteger under the name (and state-table row) of `call` (fmi3GetInt64 reads the
    /// enumerations).
    fn get_integer_as(&mut self, call: Call, vr: &[u32], out: &mut [i32]) -> Status;
    fn get_boolean(&mut self, vr: &[u32], out: &mut [i32]) -> Status;
    fn get_string(&mut self, vr: &[u32], out: &mut [*const std::ffi::c_char]) -> Status;
    fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status;
    fn set_integer(&mut self, vr: &[u32], v: &[i32]) -> Status {
        self.set_integer_as(Call::SetInteger, vr, v)
    }
    /// fmi2SetInteger under the name (and state-table row) of `call`.
    fn set_integer_as(&mut self, call: Call, vr: &[u32], v: &[i32]) -> Status;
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
    /// The current communication point (the independent variable).
    fn time(&self) -> f64;
    fn last_successful_time(&self) -> f64;
    fn terminated_requested(&self) -> bool;
    /// The Model Exchange functions of a Model Exchange instance; `None` for a co-simulation one.
    fn model_exchange(&mut self) -> Option<&mut dyn crate::me::ErasedMe> {
        None
    }
    /// The FMI version the instance is driven through.
    fn api(&self) -> Api {
        self.logger().api()
    }
    /// Logs and returns `status` for `function`.
    fn fail(&self, status: Status, function: &str, message: &str) -> Status {
        self.logger().log(status, &format!("{function}: {message}"));
        status
    }
    /// Consults the state table: `Err(fmi2Error)`, logged with the state and what to do, when
    /// `call` is not allowed in the current state (the caller then moves the instance to the
    /// error state, [`Erased::poison`]).
    fn check_call(&self, call: Call) -> Result<(), Status> {
        self.check_call_as(call, call.name_in(self.api()))
    }
    /// [`Erased::check_call`] for `function`, one of several functions sharing the row `call`.
    fn check_call_as(&self, call: Call, function: &str) -> Result<(), Status> {
        let (api, interface, state) = (self.api(), self.interface(), self.state());
        if call.allowed(api, interface, state) {
            Ok(())
        } else {
            let msg = call.refusal_for(api, interface, state).replacen(call.name_in(api), function, 1);
            self.logger().log(Status::Error, &msg);
            Err(Status::Error)
        }
    }
    /// Refuses a count `n` of value references (of variables of type `ty`) larger than
    /// [`MAX_COUNT`], before anything is allocated or read from the caller's arrays. A value
    /// reference may be repeated (neither standard forbids it), so the count is not bounded by
    /// the number of variables; the bound guards the work and the memory of one call.
    fn check_count(&self, function: &str, ty: VarType, n: usize) -> Result<(), Status> {
        let _ = ty;
        self.check_len(function, "nvr", n)
    }
    /// Refuses a length `n` (the argument `arg`) larger than [`MAX_COUNT`].
    fn check_len(&self, function: &str, arg: &str, n: usize) -> Result<(), Status> {
        if n <= MAX_COUNT {
            return Ok(());
        }
        let msg = format!(
            "{arg} = {n} exceeds {MAX_COUNT}, the most elements one call of this FMU takes (a bound on the work and memory of a call; value references may repeat); pass the length of the array, or split the call"
        );
        Err(self.fail(Status::Error, function, &msg))
    }
}

/// The most elements (value references, values, log categories, the products of directional
/// derivatives) one call takes: 2^24. Bounds the work and the memory of a call; the arrays are
/// not read before the count is checked.
pub const MAX_COUNT: usize = 1 << 24;

const STATE_MAGIC: u64 = 0x4642_5354_4154_4532; // "FBSTATE2"
const SER_MAGIC: &[u8; 8] = b"FIVEBAR2";
/// Version 2: the body carries its length and an FNV-1a 64 checksum. Version 3: the run carries
/// the time bounds of Model Exchange ([`Run::event_time`], [`Run::completed`]).
const SER_VERSION: u32 = 3;
/// Longest GUID accepted in a serialized state header (ours are 35 characters).
const MAX_GUID_LEN: usize = 256;

/// Everything of an instance that an FMU state saves and fmi2Reset starts again: declared once,
/// so a field cannot be forgotten by the state copy, the restore or the reset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Run {
    pub(crate) state: FmuState,
    pub(crate) values: Values,
    /// The values the model was initialised from (to rebuild it on fmi2SetFMUstate).
    init_values: Option<Values>,
    /// Inputs or parameters (or, in Model Exchange, the time or the states) changed since the
    /// model last computed its outputs.
    pub(crate) dirty: bool,
    tolerance: Option<f64>,
    pub(crate) start_time: f64,
    stop_time: Option<f64>,
    /// The current communication point: start time, then t_c + h of the last successful step
    /// (Model Exchange: the time of fmi2SetTime).
    pub(crate) time: f64,
    last_h: f64,
    last_status: Status,
    last_successful_time: f64,
    pub(crate) terminate_requested: bool,
    /// Model Exchange: the time of the last fmi2EnterEventMode / fmi3EnterEventMode (and of the
    /// event mode after initialization); fmi2SetTime / fmi3SetTime may not go before it.
    pub(crate) event_time: f64,
    /// Model Exchange: the times of the last two CompletedIntegratorStep calls (the last first);
    /// the time may not go back before the second last (FMI 2.0 section 3.2.2, FMI 3.0 section 3.2.1).
    pub(crate) completed: [Option<f64>; 2],
}

impl Run {
    /// The state after fmi2Instantiate and after fmi2Reset.
    fn start(spec: &ModelSpec) -> Self {
        Run {
            state: FmuState::Instantiated,
            values: spec.start_values(),
            init_values: None,
            dirty: true,
            tolerance: None,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            last_h: 0.0,
            last_status: Status::Ok,
            last_successful_time: 0.0,
            terminate_requested: false,
            event_time: 0.0,
            completed: [None, None],
        }
    }

    fn experiment(&self, model_exchange: bool) -> Experiment {
        Experiment { start_time: self.start_time, stop_time: self.stop_time, tolerance: self.tolerance, model_exchange }
    }
}

/// What an FMU state holds: the run and the model's snapshot.
#[derive(Clone, Serialize, Deserialize)]
struct Saved<S> {
    run: Run,
    model: Option<S>,
}

/// An fmi2FMUstate: a header checked before the cast, then the saved state.
#[repr(C)]
struct StateBox<S> {
    magic: u64,
    guid_hash: u64,
    saved: Saved<S>,
}

/// FNV-1a 64-bit hash (GUID tag of in-memory states, checksum of serialized ones).
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

pub struct Instance<M: Model> {
    pub(crate) spec: &'static ModelSpec,
    pub(crate) log: Logger,
    pub(crate) run: Run,
    pub(crate) model: Option<M>,
    /// A Model Exchange instance (its states after initialization are eventMode and
    /// continuousTimeMode instead of stepComplete).
    pub(crate) me: bool,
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

/// The name of a variable type in the messages of `api`.
pub(crate) fn type_name(api: Api, ty: VarType) -> &'static str {
    match (api, ty) {
        (Api::Fmi2, t) => t.as_str(),
        (Api::Fmi3, VarType::Real) => "Float64",
        (Api::Fmi3, VarType::Integer) => "Int32/Enumeration",
        (Api::Fmi3, t) => t.as_str(),
    }
}

/// The value reference of a variable as the importer of `api` knows it.
pub(crate) fn api_vr(api: Api, v: &Variable) -> u32 {
    match api {
        Api::Fmi2 => v.vr,
        Api::Fmi3 => model_description::fmi3::vr(v),
    }
}

fn describe(api: Api, v: &Variable) -> String {
    format!(
        "variable {} (valueReference {}, causality={}, variability={})",
        v.name,
        api_vr(api, v),
        v.causality.as_str(),
        v.variability.as_str()
    )
}

fn unit_suffix(v: &Variable) -> String {
    v.unit.map(|u| format!(" {u}")).unwrap_or_default()
}

/// A number as written in messages: plain for everyday magnitudes, with an exponent otherwise
/// (1e308, not 309 digits).
fn fmt_num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn fmt_bound(b: Option<f64>, neg: bool) -> String {
    match b {
        Some(x) => fmt_num(x),
        None if neg => "-inf".into(),
        None => "inf".into(),
    }
}

/// The range check of a value: `Err(message)` naming the variable, the value and its range.
fn range_error(v: &Variable, x: f64) -> Option<String> {
    let below = v.min.is_some_and(|lo| x < lo);
    let above = v.max.is_some_and(|hi| x > hi);
    if !(below || above) {
        return None;
    }
    let (side, bound) = if below { ("below its min", v.min) } else { ("above its max", v.max) };
    Some(format!(
        "value {} of variable {} is {side} = {}{u} (allowed range [{}, {}]{u})",
        fmt_num(x),
        v.name,
        fmt_bound(bound, below),
        fmt_bound(v.min, true),
        fmt_bound(v.max, false),
        u = unit_suffix(v)
    ))
}

/// Variables whose values the importer sets (so their ranges hold in every valid state).
fn importer_set(v: &Variable) -> bool {
    matches!(v.causality, Causality::Parameter | Causality::Input)
}

/// The first variable of `spec` whose value in `values` violates its declared type range, if
/// `which` selects it; `Err(message)`.
fn check_values(api: Api, spec: &ModelSpec, values: &Values, which: impl Fn(&Variable) -> bool) -> Result<(), String> {
    for v in spec.info.variables.iter().filter(|v| which(v)) {
        let x = match v.ty {
            VarType::Real => values.r[v.vr as usize],
            VarType::Integer => values.i[v.vr as usize] as f64,
            _ => continue,
        };
        if !x.is_finite() {
            return Err(format!("{} = {x} is not finite", describe(api, v)));
        }
        if let Some(e) = range_error(v, x) {
            return Err(e);
        }
    }
    Ok(())
}

fn same_shape(spec: &ModelSpec, v: &Values) -> bool {
    v.r.len() == spec.count(VarType::Real)
        && v.i.len() == spec.count(VarType::Integer)
        && v.b.len() == spec.count(VarType::Boolean)
        && v.s.len() == spec.count(VarType::String)
}

impl<M: Model> Instance<M> {
    pub fn new(log: Logger, spec: &'static ModelSpec) -> Self {
        Instance {
            spec,
            log,
            run: Run::start(spec),
            model: None,
            me: false,
            string_cache: Vec::new(),
            live_states: Vec::new(),
        }
    }

    /// The C name of `call` in the FMI version of this instance.
    fn name(&self, call: Call) -> &'static str {
        call.name_in(self.log.api())
    }

    /// The interface of this instance.
    pub(crate) fn iface(&self) -> Interface {
        if self.me {
            Interface::ModelExchange
        } else {
            Interface::CoSimulation
        }
    }

    /// A failed computation: logged, and the state it leaves. fmi2Discard of an FMI 2.0
    /// co-simulation step is stepFailed (section 4.2.4); any other discard leaves the state as it
    /// was (FMI 3.0 section 2.2.3: "the FMU is in the same state as before the call"; FMI 2.0
    /// Model Exchange: the importer retries with other arguments). An error: [`FmuState::after_error`]
    /// (the C wrapper does that for every call returning fmi2Error / fmi3Error).
    pub(crate) fn model_failed(&mut self, function: &str, e: ModelError) -> Status {
        let status = if e.status <= Status::Warning { Status::Error } else { e.status };
        match status {
            Status::Discard if self.api() == Api::Fmi2 && !self.me => self.run.state = FmuState::StepFailed,
            Status::Discard => {}
            _ => self.run.state = FmuState::after_error(self.api()),
        }
        self.log.log(status, &format!("{function}: {}", e.message));
        status
    }

    /// `Err` naming the first output or local Real that is not finite after `what`: the FMU
    /// never hands out NaN or Inf under fmi2OK.
    pub(crate) fn check_finite(&self, what: impl FnOnce() -> String) -> Result<(), ModelError> {
        let r = &self.run.values.r;
        let bad = self.spec.computed_reals().iter().find(|&&vr| !r[vr as usize].is_finite());
        match bad.and_then(|&vr| self.spec.variable(VarType::Real, vr)) {
            None => Ok(()),
            Some(v) => Err(ModelError::error(format!(
                "{} produced a non-finite value: {} = {}{}; the parameters or inputs are outside what the model can compute (see the ranges in modelDescription.xml); the instance is now in state {}",
                what(),
                v.name,
                self.run.values.r[v.vr as usize],
                unit_suffix(v),
                FmuState::after_error(self.api()).name_in(self.api())
            ))),
        }
    }

    /// In initialization mode: (re)builds the model when parameters or start values changed.
    fn ensure_initialized(&mut self, function: &str) -> Status {
        if self.model.is_some() && !self.run.dirty {
            return Status::Ok;
        }
        let mut vals = self.run.values.clone();
        let init_snapshot = self.run.values.clone();
        match M::initialize(&mut vals, &self.run.experiment(self.me)) {
            Ok(m) => {
                self.model = Some(m);
                self.run.values = vals;
                self.run.init_values = Some(init_snapshot);
                self.run.dirty = false;
                if let Err(e) = self.check_finite(|| "initialization".to_string()) {
                    self.model = None;
                    return self.model_failed(function, e);
                }
                Status::Ok
            }
            Err(e) => {
                self.model = None;
                self.model_failed(function, e)
            }
        }
    }

    /// Before a get: make outputs consistent with the inputs set since the last computation.
    pub(crate) fn refresh(&mut self, function: &str) -> Status {
        match self.run.state {
            FmuState::InitializationMode => self.ensure_initialized(function),
            FmuState::StepComplete | FmuState::EventMode | FmuState::ContinuousTimeMode if self.run.dirty => {
                let t = self.run.time;
                if let Some(m) = self.model.as_mut() {
                    if let Err(e) = m.calculate(&mut self.run.values, t) {
                        return self.model_failed(function, e);
                    }
                }
                self.run.dirty = false;
                if let Err(e) = self.check_finite(|| format!("the outputs at t = {t} with the inputs set")) {
                    return self.model_failed(function, e);
                }
                Status::Ok
            }
            _ => Status::Ok,
        }
    }

    fn lookup(&self, function: &str, ty: VarType, vr: u32) -> Result<&'static Variable, Status> {
        match self.spec.variable(ty, vr) {
            Some(v) => Ok(v),
            None => {
                let n = self.spec.count(ty);
                Err(self.fail(
                    Status::Error,
                    function,
                    &format!(
                        "valueReference {vr} is not a {} variable of {} (valid: 0..{})",
                        type_name(self.api(), ty),
                        self.spec.info.model_identifier,
                        n.saturating_sub(1)
                    ),
                ))
            }
        }
    }

    /// The index in the state vector of the continuous-time state `v` (Model Exchange), if it is one.
    pub(crate) fn state_index(&self, v: &Variable) -> Option<usize> {
        let me = self.spec.info.model_exchange.as_ref()?;
        (v.ty == VarType::Real).then(|| me.states.iter().position(|s| *s == v.name)).flatten()
    }

    /// The rules on which variables fmi2SetXXX / fmi3SetXXX may change in which state (FMI 2.0
    /// sections 3.2.3 and 4.2.4 with their footnotes, FMI 3.0 sections 2.3, 3.2 and 4.2); the
    /// state table has already allowed the call itself. Continuous-time states of a Model
    /// Exchange instance: in continuous-time mode in both versions (FMI 2.0 footnote 5), in event
    /// mode in FMI 3.0 ("continuous-time states with reinit = false": these FMUs declare no reinit).
    fn check_settable(&self, function: &str, v: &Variable) -> Result<(), Status> {
        let state_var = self.me && self.state_index(v).is_some();
        let ok = match self.run.state {
            FmuState::Instantiated => {
                v.variability != Variability::Constant
                    && (matches!(v.initial, Some(Initial::Exact | Initial::Approx)) || v.causality == Causality::Input)
            }
            FmuState::InitializationMode => {
                v.variability != Variability::Constant
                    && (v.initial == Some(Initial::Exact) || v.causality == Causality::Input)
            }
            FmuState::StepComplete | FmuState::EventMode => {
                v.causality == Causality::Input
                    || (v.causality == Causality::Parameter && v.variability == Variability::Tunable)
                    || (self.run.state == FmuState::EventMode && self.api() == Api::Fmi3 && state_var)
            }
            FmuState::ContinuousTimeMode => {
                (v.causality == Causality::Input && v.variability == Variability::Continuous) || state_var
            }
            _ => false,
        };
        if ok {
            return Ok(());
        }
        let why = match self.run.state {
            FmuState::Instantiated | FmuState::InitializationMode => {
                "only inputs, parameters and variables with initial=\"exact\" may be set before initialization ends"
            }
            FmuState::ContinuousTimeMode => {
                "in continuous-time mode only continuous inputs and continuous-time states may be set; tunable parameters in event mode"
            }
            FmuState::StepComplete | FmuState::EventMode => {
                match self.api() {
                    Api::Fmi2 => "after initialization only inputs and tunable parameters may be set; fixed parameters and start values need fmi2Reset",
                    Api::Fmi3 => "after initialization only inputs and tunable parameters may be set; fixed parameters and start values need fmi3Reset",
                }
            }
            s => s.hint_in(self.api()),
        };
        Err(self.fail(
            Status::Error,
            function,
            &format!("cannot set {} in state {}: {why}", describe(self.api(), v), self.run.state.name_in(self.api())),
        ))
    }

    /// An enumeration's value must be one of its items (FMI 3.0 section 2.4.4, min/max of an
    /// Enumeration: of the items, those within [min, max] "are allowed"). FMI 2.0 keeps the
    /// variable an Integer with min/max; the model accepts the same codes only, so the value is
    /// refused when it is set, with the items, rather than at initialization.
    fn check_item(&self, function: &str, v: &Variable, x: i32) -> Result<(), Status> {
        let Some(e) = v.enumeration.as_ref() else { return Ok(()) };
        if e.items.iter().any(|it| it.value == x) {
            return Ok(());
        }
        let items: Vec<String> = e.items.iter().map(|it| format!("{} = {}", it.value, it.name)).collect();
        Err(self.fail(
            Status::Error,
            function,
            &format!(
                "value {x} of variable {} is not an item of its enumeration {} ({}); set one of these values",
                v.name,
                e.type_name,
                items.join(", ")
            ),
        ))
    }

    fn check_range(&self, function: &str, v: &Variable, x: f64) -> Result<(), Status> {
        match range_error(v, x) {
            Some(e) => Err(self.fail(Status::Error, function, &e)),
            None => Ok(()),
        }
    }

    /// Checks a whole fmi2SetXXX call (state table, each value reference, settable, value) before
    /// anything is stored, so a refused call changes nothing.
    fn validate_set<T: Copy>(
        &self,
        call: Call,
        ty: VarType,
        vr: &[u32],
        values: &[T],
        check: impl Fn(&Self, &Variable, T) -> Result<(), Status>,
    ) -> Result<(), Status> {
        let function = self.name(call);
        self.check_count(function, ty, vr.len())?;
        if !call.allowed(self.api(), self.iface(), self.run.state) {
            // Name the first variable, so the message says what could not be set.
            if let Some(&r) = vr.first() {
                self.check_settable(function, self.lookup(function, ty, r)?)?;
            }
            return self.check_call(call);
        }
        for (k, &r) in vr.iter().enumerate() {
            let v = self.lookup(function, ty, r)?;
            self.check_settable(function, v)?;
            check(self, v, values[k])?;
        }
        Ok(())
    }

    /// Reads with the state table, value references and the refresh of direct feedthrough.
    fn prepare_get(&mut self, call: Call, ty: VarType, vr: &[u32]) -> Result<(), Status> {
        let function = self.name(call);
        self.check_call(call)?;
        self.check_count(function, ty, vr.len())?;
        for &r in vr {
            let v = self.lookup(function, ty, r)?;
            // Without a model only start values exist (FMI 3.0 reads them in instantiated; after
            // an error before initialization ended the others have no value).
            if self.model.is_none() && v.start.is_none() && self.run.state != FmuState::InitializationMode {
                return Err(self.fail(
                    Status::Error,
                    function,
                    &format!(
                        "{} has no value before initialization (initial=\"{}\", no start value); call {} first",
                        describe(self.api(), v),
                        v.initial.map_or("", |i| i.as_str()),
                        self.name(Call::EnterInitializationMode)
                    ),
                ));
            }
        }
        let st = self.refresh(function);
        if st > Status::Warning {
            return Err(st);
        }
        Ok(())
    }

    fn to_box(&self) -> Box<StateBox<M::Snapshot>> {
        Box::new(StateBox {
            magic: STATE_MAGIC,
            guid_hash: fnv1a(self.spec.guid.as_bytes()),
            saved: Saved { run: self.run.clone(), model: self.model.as_ref().map(|m| m.snapshot()) },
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
                &format!(
                    "the FMU state was not created by {}/{} of this instance, or was already freed",
                    self.name(Call::GetFmuState),
                    self.name(Call::DeSerializeFmuState)
                ),
            ));
        }
        let b = unsafe { &*sp };
        if b.magic != STATE_MAGIC || b.guid_hash != fnv1a(self.spec.guid.as_bytes()) {
            return Err(self.fail(Status::Error, function, "the FMU state is corrupt"));
        }
        Ok(sp)
    }

    /// Everything a saved state must satisfy before it is used: shapes of the value vectors,
    /// finite values, parameters and inputs within their ranges, a phase consistent with the
    /// presence of a model, a finite time bookkeeping, and the model's own checks.
    fn validate_saved(&self, s: &Saved<M::Snapshot>) -> Result<(), String> {
        let r = &s.run;
        let spec = self.spec;
        if !same_shape(spec, &r.values) || !r.init_values.as_ref().is_none_or(|v| same_shape(spec, v)) {
            return Err(format!(
                "the state's value vectors do not match the variable table of {} (Real {}, Integer {}, Boolean {}, String {})",
                spec.info.model_identifier,
                spec.count(VarType::Real),
                spec.count(VarType::Integer),
                spec.count(VarType::Boolean),
                spec.count(VarType::String)
            ));
        }
        if reachable(self.api(), self.iface()) & (1 << r.state as u8) == 0 {
            return Err(format!(
                "the state is in phase {}, which an FMI {} {} instance cannot be in; restore it into an instance of the interface (and, for the error and stepFailed phases, of the FMI version) it was saved from",
                r.state.name_in(self.api()),
                if self.api() == Api::Fmi2 { "2.0" } else { "3.0" },
                self.iface().name()
            ));
        }
        // FMI 3.0 also terminates an instance without a model (an error before initialization).
        let with_model = match r.state {
            FmuState::StepComplete | FmuState::StepFailed | FmuState::EventMode | FmuState::ContinuousTimeMode => true,
            FmuState::Terminated => self.api() == Api::Fmi2,
            _ => false,
        };
        if with_model && s.model.is_none() {
            return Err(format!("the state is in phase {} but holds no model", r.state.name_in(self.api())));
        }
        if s.model.is_some() && (r.init_values.is_none() || r.state == FmuState::Instantiated) {
            return Err(format!(
                "the state holds a model but {}",
                if r.state == FmuState::Instantiated {
                    "is in phase instantiated".to_string()
                } else {
                    "not the values it was initialised from".to_string()
                }
            ));
        }
        let times = [("time", r.time), ("startTime", r.start_time), ("last step size", r.last_h)];
        let more = [("last successful time", r.last_successful_time), ("event time", r.event_time)];
        let completed = r.completed.iter().flatten().map(|&t| ("time of a completed integrator step", t));
        for (name, x) in times.into_iter().chain(more).chain(completed) {
            if !x.is_finite() {
                return Err(format!("the state's {name} = {x} is not finite"));
            }
        }
        if r.last_h < 0.0 || r.stop_time.is_some_and(|t| !(t.is_finite() && t >= r.start_time)) {
            return Err(format!("the state's step size {} or stopTime {:?} is invalid", r.last_h, r.stop_time));
        }
        if r.tolerance.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
            return Err(format!("the state's tolerance {:?} is invalid", r.tolerance));
        }
        // Every Real must be finite (outputs included: a restored state is read under fmi2OK).
        if let Some(k) = r.values.r.iter().position(|x| !x.is_finite()) {
            let name = spec.variable(VarType::Real, k as u32).map_or("?", |v| v.name.as_str());
            return Err(format!("{name} = {} in the state is not finite", r.values.r[k]));
        }
        check_values(self.api(), spec, &r.values, importer_set)?;
        if let Some(init) = &r.init_values {
            // Parameters, inputs and the exact start values the model was built from.
            check_values(self.api(), spec, init, |v| importer_set(v) || v.initial == Some(Initial::Exact))?;
        }
        if let (Some(snap), Some(init)) = (&s.model, &r.init_values) {
            M::validate_in(init, snap, self.me).map_err(|e| e.message)?;
        }
        Ok(())
    }

    /// Restores `s`; a state that fails validation, or whose model cannot be rebuilt or restored,
    /// is refused with the instance left exactly as it was.
    fn apply_saved(&mut self, s: &Saved<M::Snapshot>) -> Status {
        let f = self.name(Call::SetFmuState);
        if let Err(e) = self.validate_saved(s) {
            return self.fail(Status::Error, f, &format!("the FMU state is refused: {e}"));
        }
        // Rebuild the model unless the current one was initialised from the same values.
        let model = match (&s.model, &s.run.init_values) {
            (Some(snap), Some(init)) => {
                let same = self.model.is_some() && self.run.init_values.as_ref() == Some(init);
                let mut fresh = None;
                if !same {
                    let mut vals = init.clone();
                    match M::initialize(&mut vals, &s.run.experiment(self.me)) {
                        Ok(m) => fresh = Some(m),
                        Err(e) => {
                            return self.fail(
                                Status::Error,
                                f,
                                &format!("cannot rebuild the model of the saved state: {}", e.message),
                            )
                        }
                    }
                }
                let target = match fresh.as_mut() {
                    Some(m) => m,
                    None => self.model.as_mut().expect("same initial values imply a model"),
                };
                let backup = target.snapshot();
                if let Err(e) = target.restore(snap) {
                    // Restores validate before they change anything; put back the old snapshot
                    // anyway so a refused state leaves the instance as it was.
                    let _ = target.restore(&backup);
                    return self.fail(Status::Error, f, &format!("cannot restore the saved state: {}", e.message));
                }
                fresh.or_else(|| self.model.take())
            }
            _ => None,
        };
        self.model = model;
        self.run = s.run.clone();
        self.log.debug(
            "logEvents",
            &format!("{f}: restored state {} at t = {}", self.run.state.name_in(self.api()), self.run.time),
        );
        Status::Ok
    }

    /// An FMI 3.0 step the model discarded: the model is put back to `before` (its snapshot at
    /// the start of the step), the values and the time were not changed, the instance stays in
    /// stepMode and reports terminateSimulation (the reduced ODE cannot pass the singular set
    /// the step reached: the only discard of these FMUs). A model that cannot be put back is an
    /// error.
    fn discarded(&mut self, f: &str, e: ModelError, before: Option<M::Snapshot>, t: f64) -> Status {
        let restored = match (before, self.model.as_mut()) {
            (Some(snap), Some(m)) => m.restore(&snap).map_err(|r| r.message),
            _ => Err("the model keeps no snapshot of the step's start".to_string()),
        };
        if let Err(why) = restored {
            return self
                .model_failed(f, ModelError::error(format!("{}; the step could not be undone ({why})", e.message)));
        }
        self.run.terminate_requested = true;
        self.run.last_status = Status::Discard;
        self.log.log(
            Status::Discard,
            &format!(
                "{f}: {}; the step is discarded and the FMU is as before the call (stepMode at t = {t}), terminateSimulation = true",
                e.message
            ),
        );
        Status::Discard
    }

    fn decode(&self, b: &[u8]) -> Result<Saved<M::Snapshot>, String> {
        decode(&self.spec.guid, self.spec.info.model_identifier, b)
    }
}

impl<M: Model> Erased for Instance<M> {
    fn logger(&self) -> &Logger {
        &self.log
    }
    fn spec(&self) -> &'static ModelSpec {
        self.spec
    }
    fn state(&self) -> FmuState {
        self.run.state
    }
    fn interface(&self) -> Interface {
        self.iface()
    }
    fn poison(&mut self) {
        self.run.state = FmuState::after_error(self.api());
    }

    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        match self.log.set_debug_logging(on, categories) {
            Ok(()) => Status::Ok,
            Err(e) => self.fail(Status::Error, self.name(Call::SetDebugLogging), &e),
        }
    }

    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        let f = self.name(Call::SetupExperiment);
        if !start.is_finite() {
            return self.fail(Status::Error, f, &format!("startTime = {start} is not finite"));
        }
        if let Some(s) = stop {
            if !s.is_finite() || s < start {
                return self.fail(
                    Status::Error,
                    f,
                    &format!("stopTime = {s} must be finite and >= startTime = {start}"),
                );
            }
        }
        if let Some(t) = tolerance {
            if !(t.is_finite() && t > 0.0) {
                return self.fail(Status::Error, f, &format!("tolerance = {t} must be finite and > 0"));
            }
        }
        self.run.tolerance = tolerance;
        self.run.start_time = start;
        self.run.stop_time = stop;
        self.run.time = start;
        self.log
            .debug("logEvents", &format!("{f}: startTime = {start}, stopTime = {stop:?}, tolerance = {tolerance:?}"));
        Status::Ok
    }

    fn enter_initialization_mode(&mut self) -> Status {
        self.run.state = FmuState::InitializationMode;
        self.run.time = self.run.start_time;
        self.run.dirty = true;
        self.log.debug("logEvents", self.name(Call::EnterInitializationMode));
        Status::Ok
    }

    fn exit_initialization_mode(&mut self) -> Status {
        let f = self.name(Call::ExitInitializationMode);
        let st = self.ensure_initialized(f);
        if st != Status::Ok {
            return st;
        }
        let warning = self.model.as_ref().and_then(|m| m.init_warning());
        if let Some(w) = &warning {
            self.log.log(Status::Warning, &format!("{f}: {w}"));
        }
        if let Some(i) = self.model.as_ref().and_then(|m| m.init_info()) {
            self.log.debug("logEvents", &format!("{f}: {i}"));
        }
        let status = if warning.is_some() { Status::Warning } else { Status::Ok };
        let r = &mut self.run;
        // Model Exchange leaves initialization into event mode (FMI 2.0 section 3.2.3).
        r.state = if self.me { FmuState::EventMode } else { FmuState::StepComplete };
        r.time = r.start_time;
        r.last_successful_time = r.start_time;
        r.last_status = Status::Ok;
        r.event_time = r.start_time;
        r.completed = [None, None];
        self.log.debug("logEvents", &format!("{f}: initialized at t = {}", self.run.time));
        status
    }

    fn terminate(&mut self) -> Status {
        self.run.state = FmuState::Terminated;
        self.log.debug("logEvents", self.name(Call::Terminate));
        Status::Ok
    }

    fn reset(&mut self) -> Status {
        self.run = Run::start(self.spec);
        self.model = None;
        self.log.debug(
            "logEvents",
            &format!("{}: back to the instantiated state with start values", self.name(Call::Reset)),
        );
        Status::Ok
    }

    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status {
        if let Err(s) = self.prepare_get(Call::GetReal, VarType::Real, vr) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.run.values.r[r as usize];
        }
        // Only the error state can hold non-finite values (for diagnosis): never under fmi2OK.
        if let Some(k) = out.iter().position(|x| !x.is_finite()) {
            let name = self.spec.variable(VarType::Real, vr[k]).map_or("?", |v| v.name.as_str());
            return self.fail(
                Status::Error,
                self.name(Call::GetReal),
                &format!(
                    "{name} = {} is not finite (state {}): {}",
                    out[k],
                    self.run.state.name_in(self.api()),
                    self.run.state.hint_in(self.api())
                ),
            );
        }
        Status::Ok
    }

    fn get_integer_as(&mut self, call: Call, vr: &[u32], out: &mut [i32]) -> Status {
        if let Err(s) = self.prepare_get(call, VarType::Integer, vr) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.run.values.i[r as usize];
        }
        Status::Ok
    }

    fn get_boolean(&mut self, vr: &[u32], out: &mut [i32]) -> Status {
        if let Err(s) = self.prepare_get(Call::GetBoolean, VarType::Boolean, vr) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            out[k] = self.run.values.b[r as usize] as i32;
        }
        Status::Ok
    }

    fn get_string(&mut self, vr: &[u32], out: &mut [*const std::ffi::c_char]) -> Status {
        if let Err(s) = self.prepare_get(Call::GetString, VarType::String, vr) {
            return s;
        }
        // The returned pointers stay valid until the next fmi2GetString call.
        self.string_cache.clear();
        for &r in vr {
            self.string_cache.push(CString::new(self.run.values.s[r as usize].replace('\0', "")).unwrap_or_default());
        }
        for (k, c) in self.string_cache.iter().enumerate() {
            out[k] = c.as_ptr();
        }
        Status::Ok
    }

    fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status {
        let f = self.name(Call::SetReal);
        let r = self.validate_set(Call::SetReal, VarType::Real, vr, v, |s, var, x| {
            if !x.is_finite() {
                return Err(s.fail(
                    Status::Error,
                    f,
                    &format!(
                        "value {x} for variable {} (valueReference {}) is not a finite number",
                        var.name,
                        api_vr(s.api(), var)
                    ),
                ));
            }
            // A continuous-time state set after initialization is checked as fmi2SetContinuousStates
            // checks it (finite); its start value has the declared range.
            if s.model.is_some() && s.state_index(var).is_some() {
                return Ok(());
            }
            s.check_range(f, var, x)
        });
        if let Err(s) = r {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.run.values.r[r as usize] = v[k];
        }
        // Model Exchange after initialization: a state is set in the model's state vector (the
        // importer's x), from which the outputs are computed.
        if self.me && matches!(self.run.state, FmuState::EventMode | FmuState::ContinuousTimeMode) {
            for (k, &r) in vr.iter().enumerate() {
                let j = self.spec.variable(VarType::Real, r).and_then(|var| self.state_index(var));
                if let (Some(j), Some(cm)) = (j, self.model.as_mut().and_then(|m| m.continuous())) {
                    cm.states()[j] = v[k];
                }
            }
        }
        self.run.dirty = true;
        Status::Ok
    }

    fn set_integer_as(&mut self, call: Call, vr: &[u32], v: &[i32]) -> Status {
        let f = self.name(call);
        let check = |s: &Self, var: &Variable, x: i32| {
            s.check_range(f, var, x as f64)?;
            s.check_item(f, var, x)
        };
        if let Err(s) = self.validate_set(call, VarType::Integer, vr, v, check) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.run.values.i[r as usize] = v[k];
        }
        self.run.dirty = true;
        Status::Ok
    }

    fn set_boolean(&mut self, vr: &[u32], v: &[i32]) -> Status {
        if let Err(s) = self.validate_set(Call::SetBoolean, VarType::Boolean, vr, v, |_, _, _| Ok(())) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.run.values.b[r as usize] = v[k] != 0;
        }
        self.run.dirty = true;
        Status::Ok
    }

    fn set_string(&mut self, vr: &[u32], v: &[String]) -> Status {
        let idx: Vec<usize> = (0..vr.len()).collect();
        if let Err(s) = self.validate_set(Call::SetString, VarType::String, vr, &idx, |_, _, _| Ok(())) {
            return s;
        }
        for (k, &r) in vr.iter().enumerate() {
            self.run.values.s[r as usize] = v[k].clone();
        }
        self.run.dirty = true;
        Status::Ok
    }

    fn get_fmu_state(&mut self, state: &mut *mut c_void) -> Status {
        let f = self.name(Call::GetFmuState);
        if !state.is_null() {
            // Overwrite an existing state of this instance in place (FMI 2.0 allows reuse).
            let sp = match self.check_state_ptr(f, *state) {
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
        self.log.debug(
            "logEvents",
            &format!("{f}: saved state {} at t = {}", self.run.state.name_in(self.api()), self.run.time),
        );
        Status::Ok
    }

    fn set_fmu_state(&mut self, state: *mut c_void) -> Status {
        let sp = match self.check_state_ptr(self.name(Call::SetFmuState), state) {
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
        let sp = match self.check_state_ptr(self.name(Call::FreeFmuState), *state) {
            Ok(p) => p,
            Err(s) => return s,
        };
        self.live_states.retain(|&p| p != sp);
        unsafe { drop(Box::from_raw(sp)) };
        *state = std::ptr::null_mut();
        Status::Ok
    }

    fn serialized_size(&mut self, state: *mut c_void) -> Result<usize, Status> {
        let f = self.name(Call::SerializedFmuStateSize);
        let sp = self.check_state_ptr(f, state)?;
        let bytes = encode(&self.spec.guid, unsafe { &(*sp).saved });
        match bytes {
            Ok(b) => Ok(b.len()),
            Err(e) => Err(self.fail(Status::Error, f, &e)),
        }
    }

    fn serialize(&mut self, state: *mut c_void, out: &mut [u8]) -> Status {
        let f = self.name(Call::SerializeFmuState);
        let sp = match self.check_state_ptr(f, state) {
            Ok(p) => p,
            Err(s) => return s,
        };
        let bytes = match encode(&self.spec.guid, unsafe { &(*sp).saved }) {
            Ok(b) => b,
            Err(e) => return self.fail(Status::Error, f, &e),
        };
        if out.len() != bytes.len() {
            return self.fail(
                Status::Error,
                f,
                &format!(
                    "size = {} does not match {} = {}",
                    out.len(),
                    self.name(Call::SerializedFmuStateSize),
                    bytes.len()
                ),
            );
        }
        out.copy_from_slice(&bytes);
        Status::Ok
    }

    fn deserialize(&mut self, bytes: &[u8], state: &mut *mut c_void) -> Status {
        let f = self.name(Call::DeSerializeFmuState);
        let saved = match self.decode(bytes) {
            Ok(s) => s,
            Err(e) => return self.fail(Status::Error, f, &e),
        };
        if let Err(e) = self.validate_saved(&saved) {
            return self.fail(Status::Error, f, &format!("the serialized state is refused: {e}"));
        }
        if !state.is_null() {
            let sp = match self.check_state_ptr(f, *state) {
                Ok(p) => p,
                Err(s) => return s,
            };
            unsafe { (*sp).saved = saved };
            return Status::Ok;
        }
        let b = Box::new(StateBox { magic: STATE_MAGIC, guid_hash: fnv1a(self.spec.guid.as_bytes()), saved });
        let p = Box::into_raw(b);
        self.live_states.push(p);
        *state = p as *mut c_void;
        Status::Ok
    }

    fn do_step(&mut self, t: f64, h: f64) -> Status {
        let f = self.name(Call::DoStep);
        if !t.is_finite() {
            return self.fail(Status::Error, f, &format!("currentCommunicationPoint = {t} is not finite"));
        }
        if !(h.is_finite() && h > 0.0) {
            return self.fail(Status::Error, f, &format!("communicationStepSize = {h} must be finite and > 0"));
        }
        if t + h <= t {
            return self.fail(
                Status::Error,
                f,
                &format!("communicationStepSize = {h:e} is below the resolution of the time t = {t}"),
            );
        }
        // Consecutive steps: t must be the end of the previous step (or the start time).
        let now = self.run.time;
        let tol = 1e-6 * h.max(self.run.last_h) + 16.0 * f64::EPSILON * t.abs().max(now.abs());
        if (t - now).abs() > tol {
            return self.fail(
                Status::Error,
                f,
                &format!(
                    "currentCommunicationPoint = {t} does not continue from the FMU time {now} (difference {:e} > tolerance {tol:e}): the importer skipped or repeated time; restore an FMU state to go back",
                    t - now
                ),
            );
        }
        if let Some(stop) = self.run.stop_time {
            let end = t + h;
            if end > stop + 1e-6 * h + 16.0 * f64::EPSILON * stop.abs() {
                return self.fail(
                    Status::Error,
                    f,
                    &format!(
                        "the step to t = {end} goes beyond stopTime = {stop} set by {}",
                        self.name(Call::SetupExperiment)
                    ),
                );
            }
        }
        let Some(model) = self.model.as_mut() else {
            // Unreachable through the state table and validated FMU states; refuse, never panic.
            return self.fail(
                Status::Error,
                f,
                &format!("no model is initialised; call {} and initialize again", self.name(Call::Reset)),
            );
        };
        let warning = model.step_warning(t, h);
        if let Some(w) = &warning {
            self.log.log(Status::Warning, &format!("{f}: {w}"));
        }
        // FMI 3.0: a discarded step leaves the FMU as before the call (section 2.2.3).
        let fmi3 = self.log.api() == Api::Fmi3;
        let before = (fmi3 && model.may_discard()).then(|| model.snapshot());
        if fmi3 {
            self.run.terminate_requested = false;
        }
        let result = model.do_step(&mut self.run.values, t, h);
        let result = result.and_then(|()| self.check_finite(|| format!("the step from t = {t} to {}", t + h)));
        match result {
            Ok(()) => {
                let r = &mut self.run;
                r.time = t + h;
                r.last_h = h;
                r.dirty = false;
                r.last_status = if warning.is_some() { Status::Warning } else { Status::Ok };
                r.last_successful_time = r.time;
                if self.log.debug_enabled("logAll") {
                    self.log.debug("logAll", &format!("{f}: t = {t} -> {}", self.run.time));
                }
                self.run.last_status
            }
            Err(e) if fmi3 && e.status == Status::Discard => self.discarded(f, e, before, t),
            Err(e) => {
                let st = self.model_failed(f, e);
                self.run.last_status = st;
                if st == Status::Discard {
                    self.run.terminate_requested = true;
                }
                st
            }
        }
    }

    fn last_step_status(&self) -> Status {
        self.run.last_status
    }
    fn time(&self) -> f64 {
        self.run.time
    }
    fn last_successful_time(&self) -> f64 {
        self.run.last_successful_time
    }
    fn terminated_requested(&self) -> bool {
        self.run.terminate_requested
    }
    fn model_exchange(&mut self) -> Option<&mut dyn crate::me::ErasedMe> {
        if self.me {
            Some(self)
        } else {
            None
        }
    }
}

/// Serialized layout: magic `FIVEBAR2` | format version (u32 LE) | GUID length (u32 LE) | GUID |
/// body length (u64 LE) | FNV-1a 64 checksum of the body (u64 LE) | body (serde + postcard).
fn encode<S: Serialize>(guid: &str, s: &Saved<S>) -> Result<Vec<u8>, String> {
    let body = postcard::to_allocvec(s).map_err(|e| format!("serialisation failed: {e}"))?;
    let mut out = Vec::with_capacity(body.len() + 32 + guid.len());
    out.extend_from_slice(SER_MAGIC);
    out.extend_from_slice(&SER_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a(&body).to_le_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

fn le_u32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn le_u64(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

/// Checks header, version, GUID, length and checksum (every length before it is used to index),
/// then decodes the body, refusing bytes left over.
fn decode<S: for<'de> Deserialize<'de>>(guid: &str, model: &str, b: &[u8]) -> Result<Saved<S>, String> {
    if b.len() < 16 || &b[0..8] != SER_MAGIC {
        return Err(format!("the {} bytes are not a serialized FMU state of this project (bad header)", b.len()));
    }
    let version = le_u32(b, 8);
    if version != SER_VERSION {
        return Err(format!("serialized state format version {version} is not supported (expected {SER_VERSION})"));
    }
    let n = le_u32(b, 12) as usize;
    if n > MAX_GUID_LEN || b.len() < 16 + n + 16 {
        return Err(format!(
            "the serialized state is truncated or its header is corrupt ({} bytes, GUID length {n})",
            b.len()
        ));
    }
    let g = std::str::from_utf8(&b[16..16 + n]).unwrap_or("?");
    if g != guid {
        return Err(format!("the serialized state belongs to GUID {g}, not to this {model} FMU (GUID {guid})"));
    }
    let at = 16 + n;
    let body_len = le_u64(b, at);
    let body = &b[at + 16..];
    if body_len != body.len() as u64 {
        return Err(format!(
            "the serialized state's body has {} bytes but its header says {body_len} (truncated, or bytes appended)",
            body.len()
        ));
    }
    let sum = le_u64(b, at + 8);
    if fnv1a(body) != sum {
        return Err(format!(
            "the serialized state is corrupt: checksum {:016x} of the body does not match {sum:016x} in the header",
            fnv1a(body)
        ));
    }
    match postcard::take_from_bytes(body) {
        Ok((s, [])) => Ok(s),
        Ok((_, rest)) => Err(format!("the serialized state is corrupt: {} bytes after its end", rest.len())),
        Err(e) => Err(format!("the serialized state is corrupt: {e}")),
    }
}

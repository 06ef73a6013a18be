//! The generic FMU instance, one per fmi2Instantiate / fmi3Instantiate*: the variable values and
//! the run (`Run`: state, time bookkeeping), the model, and the rules every call is checked
//! against before the model sees it. The C ABI ([`crate::abi`]) drives it through the
//! object-safe traits of [`erased`]; which call is allowed in which state is the table of
//! [`crate::state_table`].
//!
//! An instance serves one interface ([`served`]): a co-simulation instance holds the
//! co-simulation [`Model`], a Model Exchange one the [`MeModel`]; the interface is part of the
//! instance's type.
//!
//! By concern: [`checks`] (value references, causality/variability, ranges, the messages naming
//! the variable), [`lifecycle`] (experiment, initialization, steps, reset), [`access`] (the
//! getters and setters), [`fmu_state`] (FMU states: get/set/free, serialization, validation) and
//! [`me`] (Model Exchange).

use std::ffi::CString;

use model_description::VarType;
use serde::{Deserialize, Serialize};

use crate::logger::Logger;
use crate::model::{Experiment, MeModel, Model, ModelError, ModelSpec, Values};
use crate::state_table::{Api, Call, FmuState, Interface};
use crate::types::Status;

pub mod access;
pub mod checks;
pub mod erased;
pub mod fmu_state;
pub mod lifecycle;
pub mod me;
pub mod served;

use checks::unit_suffix;
pub use erased::{Access, Erased, ErasedMe, EventInfo, FmuStates};
use fmu_state::StateBox;
pub use served::{Cs, Me, Served};

/// A constructor of type-erased instances of one interface of a model.
pub type Create = fn(Logger, &'static ModelSpec) -> Box<dyn Erased>;

/// A model a library serves: its table and the constructors of its instances, per interface.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    pub spec: fn() -> &'static ModelSpec,
    /// A co-simulation instance.
    pub create: Create,
    /// A Model Exchange instance; `None` for a co-simulation-only model.
    pub create_me: Option<Create>,
}

fn create<S: Served>(log: Logger, spec: &'static ModelSpec) -> Box<dyn Erased> {
    Box::new(Instance::<S>::new(log, spec))
}

/// The `ModelEntry` of a co-simulation-only model, for [`crate::export!`].
pub fn entry<M: Model>() -> ModelEntry {
    ModelEntry { spec: M::spec, create: create::<Cs<M>>, create_me: None }
}

/// The `ModelEntry` of a model with a co-simulation model `C` and a Model Exchange model `E`
/// (whose description declares `<ModelExchange>`), for [`crate::export!`].
pub fn entry_me<C: Model, E: MeModel<Cs = C>>() -> ModelEntry {
    ModelEntry { spec: C::spec, create: create::<Cs<C>>, create_me: Some(create::<Me<E>>) }
}

/// The most elements (value references, values, log categories, the products of directional
/// derivatives) one call takes: 2^24. Bounds the work and the memory of a call; the arrays are
/// not read before the count is checked.
pub const MAX_COUNT: usize = 1 << 24;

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
    pub(super) fn start(spec: &ModelSpec) -> Self {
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

    pub(super) fn experiment(&self) -> Experiment {
        Experiment { start_time: self.start_time, stop_time: self.stop_time, tolerance: self.tolerance }
    }
}

/// An instance of the interface `S` ([`Cs`] or [`Me`]) of a model: it holds that interface's
/// model.
pub struct Instance<S: Served> {
    pub(crate) spec: &'static ModelSpec,
    pub(crate) log: Logger,
    pub(crate) run: Run,
    pub(crate) model: Option<S::Model>,
    string_cache: Vec<CString>,
    /// FMU states handed out and not yet freed (freed with the instance).
    live_states: Vec<*mut StateBox<S::Snapshot>>,
}

// The raw pointers in `live_states` are owned by this instance.
unsafe impl<S: Served> Send for Instance<S> {}

impl<S: Served> Drop for Instance<S> {
    fn drop(&mut self) {
        for p in self.live_states.drain(..) {
            unsafe { drop(Box::from_raw(p)) };
        }
    }
}

impl<S: Served> Instance<S> {
    /// A Model Exchange instance (its states after initialization are eventMode and
    /// continuousTimeMode instead of stepComplete): a constant of the instance's type.
    pub(crate) const ME: bool = matches!(S::INTERFACE, Interface::ModelExchange);

    pub fn new(log: Logger, spec: &'static ModelSpec) -> Self {
        Instance { spec, log, run: Run::start(spec), model: None, string_cache: Vec::new(), live_states: Vec::new() }
    }

    /// The C name of `call` in the FMI version of this instance.
    pub(super) fn name(&self, call: Call) -> &'static str {
        call.name_in(self.log.api())
    }

    /// The interface of this instance.
    pub(crate) fn iface(&self) -> Interface {
        S::INTERFACE
    }

    /// A failed computation: logged, and the state it leaves. fmi2Discard of an FMI 2.0
    /// co-simulation step is stepFailed (section 4.2.4); any other discard leaves the state as it
    /// was (FMI 3.0 section 2.2.3: "the FMU is in the same state as before the call"; FMI 2.0
    /// Model Exchange: the importer retries with other arguments). An error: [`FmuState::after_error`]
    /// (the C wrapper does that for every call returning fmi2Error / fmi3Error).
    pub(crate) fn model_failed(&mut self, function: &str, e: ModelError) -> Status {
        let status = if e.status <= Status::Warning { Status::Error } else { e.status };
        match status {
            Status::Discard if self.api() == Api::Fmi2 && !Self::ME => self.run.state = FmuState::StepFailed,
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
    pub(super) fn ensure_initialized(&mut self, function: &str) -> Status {
        if self.model.is_some() && !self.run.dirty {
            return Status::Ok;
        }
        let mut vals = self.run.values.clone();
        let init_snapshot = self.run.values.clone();
        match S::initialize(&mut vals, &self.run.experiment()) {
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
                    if let Err(e) = S::calculate(m, &mut self.run.values, t) {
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
}

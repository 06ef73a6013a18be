//! Model Exchange, written once for FMI 2.0 and FMI 3.0: the model side ([`ContinuousModel`]) and
//! the instance side ([`ErasedMe`], implemented by every [`Instance`] created as a Model Exchange
//! one). The C entry points are [`crate::me_ffi`].
//!
//! The importer's solver owns the continuous states x and the time t: it sets them
//! (fmi2SetTime/fmi2SetContinuousStates), reads ẋ (fmi2GetDerivatives) and the event indicators
//! z, and calls event mode at each zero crossing of z. The FMU keeps x and t in its model, so FMU
//! states (get/set/serialize, the co-simulation machinery) save and restore them bit-identically.
//! Which call is allowed in which state is the one table of [`crate::state_table`]: eventMode and
//! continuousTimeMode are rows of it like stepComplete.

use crate::instance::{Erased, Instance};
use crate::state_table::{Call, FmuState};
use crate::{Experiment, Model, ModelError, ModelSpec, Status, Values};

/// What happens at an event (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates, and
/// fmi2CompletedIntegratorStep): these models have no discrete states; an event can only end the
/// simulation (and, in event mode, re-initialize x: [`ContinuousModel::update_states_at_event`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EventUpdate {
    /// `Some(reason)`: the simulation cannot go on (terminateSimulation = true, the reason logged).
    pub terminate: Option<String>,
}

/// The Model Exchange extension of a [`Model`]: the continuous states, their derivatives, the
/// event indicators and the Jacobian. Implemented by the Model Exchange variant ([`MeModel`]) of
/// the models whose description has a `<ModelExchange>` ([`crate::declare::Header::model_exchange`]);
/// [`Model::continuous`] of [`CsOrMe`] returns it for a Model Exchange instance
/// ([`crate::Experiment::model_exchange`]). The layer has checked the lengths (the number of
/// states and event indicators of the description), the finiteness of x and t, and the state
/// machine. Outputs and locals at (t, x, inputs) are [`MeModel::calculate`].
pub trait ContinuousModel {
    /// x, in the order of the description's states: the layer reads it and writes the
    /// importer's x into it (of the description's length, finite).
    fn states(&mut self) -> &mut [f64];
    /// Nominal magnitudes of the states (for the importer's error weights); by default 1 for
    /// every state (states of order one in their units).
    fn nominals(&self, nominals: &mut [f64]) {
        nominals.fill(1.0);
    }
    /// ẋ at time `t`, the current x and the inputs in `values`.
    fn derivatives(&mut self, values: &Values, t: f64, dx: &mut [f64]) -> Result<(), ModelError>;
    /// The event indicators z at `t`, x, the inputs in `values`; by default none (a model without
    /// event indicators in its description).
    fn event_indicators(&mut self, _values: &Values, _t: f64, _z: &mut [f64]) -> Result<(), ModelError> {
        Ok(())
    }
    /// At an event: whether the simulation can go on; by default it always can (a model without
    /// events).
    fn event_update(&mut self, _values: &Values, _t: f64) -> EventUpdate {
        EventUpdate::default()
    }
    /// After an accepted integrator step (fmi2CompletedIntegratorStep /
    /// fmi3CompletedIntegratorStep, before the importer reads the outputs there): whether the
    /// simulation can go on at the step's state; by default it always can. A model whose state
    /// can leave its domain within one fixed step (past an event an adaptive solver would have
    /// located) ends the run here, where the outputs cannot be computed.
    fn step_update(&mut self, _values: &Values, _t: f64) -> EventUpdate {
        EventUpdate::default()
    }
    /// In event mode only (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates, where FMI allows
    /// the FMU to change its continuous states): re-initializes x from the inputs in `values`
    /// and returns whether it changed (valuesOfContinuousStatesChanged). By default x is the
    /// importer's alone.
    fn update_states_at_event(&mut self, _values: &Values, _t: f64) -> bool {
        false
    }
    /// `d.out[i]` = Σ_j ∂unknown_i/∂known_j `d.seed[j]` from the analytic Jacobian at `t`, the
    /// current x and the inputs in `values` (usually through [`contract`]). An unknown or known
    /// the model has no derivative for is an error naming it.
    fn directional_derivative(&mut self, values: &Values, t: f64, d: Directional) -> Result<(), ModelError>;
}

/// The arguments of a directional derivative: the unknowns and knowns as Real value references
/// (state derivatives and outputs; states and inputs), one seed per known, one result per unknown.
pub struct Directional<'a> {
    pub unknowns: &'a [u32],
    pub knowns: &'a [u32],
    pub seed: &'a [f64],
    pub out: &'a mut [f64],
}

/// A known of a directional derivative: a continuous state (its index in x) or an input (its
/// declared family and 0-based index, [`ModelSpec::member`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Known<'a> {
    State(usize),
    Input(&'a str, usize),
}

/// A directional derivative from a model's partial derivatives: `out[i]` = Σ_j
/// partial(unknown_i, known_j) seed_j, the unknown given as its declared family and 0-based
/// index ([`ModelSpec::member`], e.g. `("der(i{i})", 0)` for der(i1)). The rows of the unknowns
/// that are continuous states are the layer's (∂x_i/∂x_j = δ_ij, ∂x/∂u = 0); `partial` gives the
/// others, and `None` for a pair the model has no analytic derivative for, as a known that is
/// neither a state nor an input has none: the error names it. For
/// [`ContinuousModel::directional_derivative`].
pub fn contract(
    spec: &ModelSpec,
    d: Directional,
    partial: impl Fn((&str, usize), Known) -> Option<f64>,
) -> Result<(), ModelError> {
    let real = model_description::VarType::Real;
    let name = |vr: u32| spec.variable(real, vr).map_or("?", |v| v.name.as_str());
    let member = |vr: u32| spec.member(real, vr).unwrap_or(("?", 0));
    let states = spec.info.model_exchange.as_ref().map_or(&[][..], |m| &m.states[..]);
    let state = |vr: u32| states.iter().position(|s| s == name(vr));
    let input = |vr: u32| spec.variable(real, vr).is_some_and(|v| v.causality == model_description::Causality::Input);
    let known = |vr: u32| match (state(vr), member(vr)) {
        (Some(j), _) => Some(Known::State(j)),
        (None, (family, i)) if input(vr) => Some(Known::Input(family, i)),
        _ => None,
    };
    for (o, &u) in d.out.iter_mut().zip(d.unknowns) {
        let mut sum = 0.0;
        for (&k, &s) in d.knowns.iter().zip(d.seed) {
            let (un, kn) = (name(u), name(k));
            let p = match (known(k), state(u)) {
                (None, _) => None,
                (Some(kn), Some(i)) => Some(if kn == Known::State(i) { 1.0 } else { 0.0 }),
                (Some(kn), None) => partial(member(u), kn),
            };
            match p {
                Some(d) => sum += d * s,
                None => {
                    return Err(ModelError::error(format!(
                        "no analytic derivative of {un} (valueReference {u}) with respect to {kn} (valueReference {k}): the knowns are the continuous states and the inputs, the unknowns the state derivatives and the outputs (docs/fmi.md lists them)"
                    )))
                }
            }
        }
        *o = sum;
    }
    Ok(())
}

/// The Model Exchange variant of a model whose co-simulation variant is [`MeModel::Cs`]: the two
/// share the variable table, the snapshot type and its validation, and [`CsOrMe`] serves both.
pub trait MeModel: ContinuousModel + Sized + Send + 'static {
    type Cs: Model;
    /// As [`Model::initialize`], for a Model Exchange instance.
    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError>;
    /// The outputs and locals at `t`, the current x and the inputs in `values`.
    fn calculate(&mut self, values: &mut Values, t: f64) -> Result<(), ModelError>;
    fn snapshot(&self) -> <Self::Cs as Model>::Snapshot;
    /// Restores a snapshot that [`MeModel::validate`] has accepted.
    fn restore(&mut self, s: &<Self::Cs as Model>::Snapshot) -> Result<(), ModelError>;
    /// Checks a snapshot of a Model Exchange instance before it is restored (as
    /// [`Model::validate`]); by default the co-simulation variant's check.
    fn validate(init: &Values, s: &<Self::Cs as Model>::Snapshot) -> Result<(), ModelError> {
        <Self::Cs as Model>::validate(init, s)
    }
    /// As [`Model::init_info`]; by default none.
    fn init_info(&self) -> Option<String> {
        None
    }
}

/// A model with a co-simulation variant `C` and a Model Exchange variant `E`: the instance holds
/// the one of the interface it was instantiated with ([`Experiment::model_exchange`]), so neither
/// variant handles the other's calls.
pub enum CsOrMe<C, E> {
    Cs(C),
    Me(E),
}

impl<C: Model, E: MeModel<Cs = C>> Model for CsOrMe<C, E> {
    type Snapshot = C::Snapshot;

    fn spec() -> &'static ModelSpec {
        C::spec()
    }

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        match exp.model_exchange {
            true => E::initialize(values, exp).map(CsOrMe::Me),
            false => C::initialize(values, exp).map(CsOrMe::Cs),
        }
    }

    fn calculate(&mut self, values: &mut Values, t: f64) -> Result<(), ModelError> {
        match self {
            CsOrMe::Cs(c) => c.calculate(values, t),
            CsOrMe::Me(e) => e.calculate(values, t),
        }
    }

    /// A Model Exchange instance never reaches stepComplete, the only state the state table
    /// allows fmi2DoStep/fmi3DoStep in; refused all the same, never a panic.
    fn do_step(&mut self, values: &mut Values, t: f64, h: f64) -> Result<(), ModelError> {
        match self {
            CsOrMe::Cs(c) => c.do_step(values, t, h),
            CsOrMe::Me(_) => {
                Err(ModelError::error("a Model Exchange instance does not step: the importer integrates its states"))
            }
        }
    }

    fn may_discard(&self) -> bool {
        match self {
            CsOrMe::Cs(c) => c.may_discard(),
            CsOrMe::Me(_) => false,
        }
    }

    fn snapshot(&self) -> C::Snapshot {
        match self {
            CsOrMe::Cs(c) => c.snapshot(),
            CsOrMe::Me(e) => e.snapshot(),
        }
    }

    fn restore(&mut self, s: &C::Snapshot) -> Result<(), ModelError> {
        match self {
            CsOrMe::Cs(c) => c.restore(s),
            CsOrMe::Me(e) => e.restore(s),
        }
    }

    fn validate(init: &Values, s: &C::Snapshot) -> Result<(), ModelError> {
        C::validate(init, s)
    }

    fn validate_in(init: &Values, s: &C::Snapshot, model_exchange: bool) -> Result<(), ModelError> {
        match model_exchange {
            true => <E as MeModel>::validate(init, s),
            false => C::validate(init, s),
        }
    }

    fn init_info(&self) -> Option<String> {
        match self {
            CsOrMe::Cs(c) => c.init_info(),
            CsOrMe::Me(e) => e.init_info(),
        }
    }

    fn step_warning(&self, t: f64, h: f64) -> Option<String> {
        match self {
            CsOrMe::Cs(c) => c.step_warning(t, h),
            CsOrMe::Me(_) => None,
        }
    }

    fn init_warning(&self) -> Option<String> {
        match self {
            CsOrMe::Cs(c) => c.init_warning(),
            CsOrMe::Me(_) => None,
        }
    }

    fn continuous(&mut self) -> Option<&mut dyn ContinuousModel> {
        match self {
            CsOrMe::Cs(_) => None,
            CsOrMe::Me(e) => Some(e),
        }
    }
}

/// The event information of fmi2NewDiscreteStates / fmi3UpdateDiscreteStates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_changed: bool,
    pub values_changed: bool,
    pub next_event_time: Option<f64>,
}

/// The Model Exchange functions of an instance (object-safe; [`Erased::model_exchange`]).
pub trait ErasedMe: Erased {
    fn n_states(&self) -> usize;
    fn n_event_indicators(&self) -> usize;
    fn enter_event_mode(&mut self) -> Status;
    fn new_discrete_states(&mut self, info: &mut EventInfo) -> Status;
    fn enter_continuous_time_mode(&mut self) -> Status;
    /// (enterEventMode, terminateSimulation).
    fn completed_integrator_step(&mut self) -> (Status, bool, bool);
    fn set_time(&mut self, t: f64) -> Status;
    fn set_continuous_states(&mut self, x: &[f64]) -> Status;
    fn get_derivatives(&mut self, dx: &mut [f64]) -> Status;
    fn get_event_indicators(&mut self, z: &mut [f64]) -> Status;
    fn get_continuous_states(&mut self, x: &mut [f64]) -> Status;
    fn get_nominals(&mut self, x: &mut [f64]) -> Status;
    fn directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], seed: &[f64], out: &mut [f64]) -> Status;
}

impl<M: Model> Instance<M> {
    fn fname(&self, call: Call) -> &'static str {
        call.name_in(self.log.api())
    }

    fn me_counts(&self) -> (usize, usize) {
        let me = self.spec.info.model_exchange.as_ref();
        (me.map_or(0, |m| m.states.len()), me.map_or(0, |m| m.event_indicators.len()))
    }

    /// `n` must be the number of states (`what` = "continuous states") or event indicators.
    fn check_len(&self, call: Call, what: &str, n: usize, want: usize) -> Result<(), Status> {
        if n == want {
            return Ok(());
        }
        Err(self.fail(
            Status::Error,
            self.fname(call),
            &format!(
                "the array length {n} differs from the number of {what} of {} ({want}, modelDescription.xml); pass {want}",
                self.spec.info.model_identifier
            ),
        ))
    }

    /// Checks that the model has a Model Exchange view, building it in initialization mode first.
    fn continuous_model(&mut self, call: Call) -> Result<(), Status> {
        let f = self.fname(call);
        // In initialization mode the model is built from the values set so far; afterwards the
        // outputs are recomputed only when they are read (the solver's calls need x and u only).
        if self.run.state == FmuState::InitializationMode {
            let st = self.refresh(f);
            if st > Status::Warning {
                return Err(st);
            }
        }
        let ok = self.model.as_mut().is_some_and(|m| m.continuous().is_some());
        if ok {
            return Ok(());
        }
        Err(self.fail(
            Status::Error,
            f,
            &format!(
                "{} has no Model Exchange model in state {} (instantiate it with fmi2ModelExchange / fmi3InstantiateModelExchange and initialize it first)",
                self.spec.info.model_identifier,
                self.run.state.name_in(self.api())
            ),
        ))
    }

    /// Runs `body` on the model's Model Exchange view with the current values and time. A failed
    /// computation puts the instance into the error state (`computation`), a refused argument
    /// does not; both log the message.
    fn with_continuous<T>(
        &mut self,
        call: Call,
        computation: bool,
        body: impl FnOnce(&mut dyn crate::ContinuousModel, &Values, f64) -> Result<T, ModelError>,
    ) -> Result<T, Status> {
        self.continuous_model(call)?;
        let t = self.run.time;
        let Some(cm) = self.model.as_mut().and_then(|m| m.continuous()) else { return Err(Status::Error) };
        match body(cm, &self.run.values, t) {
            Ok(v) => Ok(v),
            Err(e) if computation => Err(self.model_failed(self.fname(call), e)),
            Err(e) => Err(self.fail(e.status.max(Status::Error), self.fname(call), &e.message)),
        }
    }

    fn not_finite(&self, call: Call, what: &str, k: usize, x: f64) -> Status {
        self.fail(Status::Error, self.fname(call), &format!("{what}[{k}] = {x} is not a finite number"))
    }

    /// Logs the reason the simulation must end and remembers it. Every call that returns the
    /// request (with fmi2Warning / fmi3Warning) logs it: a status other than OK comes with its
    /// reason (FMI 3.0 section 2.3.1, logMessage).
    fn request_termination(&mut self, call: Call, why: &str) {
        self.log.log(Status::Warning, &format!("{}: terminateSimulation = true: {why}", self.fname(call)));
        self.run.terminate_requested = true;
    }

    /// A per-state read (the states, the nominals) of `x.len()` values.
    fn read_states(
        &mut self,
        call: Call,
        x: &mut [f64],
        read: impl FnOnce(&mut dyn crate::ContinuousModel, &mut [f64]),
    ) -> Status {
        if let Err(s) = self.check_len(call, "continuous states", x.len(), self.n_states()) {
            return s;
        }
        match self.with_continuous(call, false, |m, _, _| {
            read(m, x);
            Ok(())
        }) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    fn event(&mut self, call: Call) -> Result<bool, Status> {
        let update = self.with_continuous(call, true, |m, v, t| {
            Ok(if call == Call::CompletedIntegratorStep { m.step_update(v, t) } else { m.event_update(v, t) })
        })?;
        if let Some(why) = &update.terminate {
            self.request_termination(call, why);
        }
        Ok(update.terminate.is_some())
    }
}

impl<M: Model> ErasedMe for Instance<M> {
    fn n_states(&self) -> usize {
        self.me_counts().0
    }

    fn n_event_indicators(&self) -> usize {
        self.me_counts().1
    }

    fn enter_event_mode(&mut self) -> Status {
        self.run.state = FmuState::EventMode;
        // The time cannot go back before an event (FMI 2.0 section 3.2.3, FMI 3.0 section 3.2.1).
        self.run.event_time = self.run.time;
        self.log.debug("logEvents", &format!("{}: t = {}", self.fname(Call::EnterEventMode), self.run.time));
        Status::Ok
    }

    fn new_discrete_states(&mut self, info: &mut EventInfo) -> Status {
        *info = EventInfo::default();
        match self.with_continuous(Call::UpdateDiscreteStates, true, |m, v, t| Ok(m.update_states_at_event(v, t))) {
            Ok(changed) => {
                if changed {
                    info.values_changed = true;
                    self.run.dirty = true;
                }
            }
            Err(s) => return s,
        }
        match self.event(Call::UpdateDiscreteStates) {
            Ok(terminate) => {
                info.terminate_simulation = terminate || self.run.terminate_requested;
                if !info.terminate_simulation {
                    return Status::Ok;
                }
                if !terminate {
                    // Asked for earlier (the model's event update no longer says why): the reason
                    // of this call's warning all the same.
                    let msg = format!(
                        "{}: terminateSimulation = true: the simulation was asked to terminate before (reason logged then); call {}",
                        self.fname(Call::UpdateDiscreteStates),
                        self.fname(Call::Terminate)
                    );
                    self.log.log(Status::Warning, &msg);
                }
                Status::Warning
            }
            Err(s) => s,
        }
    }

    fn enter_continuous_time_mode(&mut self) -> Status {
        if self.run.terminate_requested {
            return self.fail(
                Status::Error,
                self.fname(Call::EnterContinuousTimeMode),
                &format!(
                    "the simulation was asked to terminate at t = {} (terminateSimulation = true, reason logged before); call {} (or {} to start again)",
                    self.run.time,
                    self.fname(Call::Terminate),
                    self.fname(Call::Reset)
                ),
            );
        }
        self.run.state = FmuState::ContinuousTimeMode;
        Status::Ok
    }

    fn completed_integrator_step(&mut self) -> (Status, bool, bool) {
        // The time may later go back to this step's start, not before it.
        self.run.completed = [Some(self.run.time), self.run.completed[0]];
        match self.event(Call::CompletedIntegratorStep) {
            Ok(terminate) => (if terminate { Status::Warning } else { Status::Ok }, false, terminate),
            Err(s) => (s, false, false),
        }
    }

    fn set_time(&mut self, t: f64) -> Status {
        let f = self.fname(Call::SetTime);
        if !t.is_finite() {
            return self.fail(Status::Error, f, &format!("time = {t} is not finite"));
        }
        // FMI 3.0 section 3.2.1 (fmi3SetTime): the time "must be larger or equal to startTime, the
        // time at the second last call to fmi3CompletedIntegratorStep, the time at the last call
        // to fmi3EnterEventMode"; FMI 2.0 section 3.2.2: "it is not allowed to go back in time over
        // the previous fmi2CompletedIntegratorStep or the previous fmi2EnterEventMode call".
        let r = &self.run;
        let bounds = [
            (r.start_time, "the start time"),
            (r.event_time, "the time of the last event mode"),
            (r.completed[1].unwrap_or(f64::NEG_INFINITY), "the time of the second last completed integrator step"),
        ];
        // The tightest bound (the first named of equal ones).
        if let Some((floor, what)) = bounds.iter().rev().filter(|(b, _)| t < *b).max_by(|a, b| a.0.total_cmp(&b.0)) {
            let msg = format!(
                "time = {t} is before {what} ({floor}): the time may go back over the last completed integrator step only, never before an event; restore an FMU state to go back further"
            );
            return self.fail(Status::Error, f, &msg);
        }
        self.run.time = t;
        self.run.dirty = true;
        Status::Ok
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Status {
        let call = Call::SetContinuousStates;
        if let Err(s) = self.check_len(call, "continuous states", x.len(), self.n_states()) {
            return s;
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return self.not_finite(call, "x", k, x[k]);
        }
        match self.with_continuous(call, false, |m, _, _| {
            m.states().copy_from_slice(x);
            Ok(())
        }) {
            Ok(()) => {
                self.run.dirty = true;
                Status::Ok
            }
            Err(s) => s,
        }
    }

    fn get_derivatives(&mut self, dx: &mut [f64]) -> Status {
        let call = Call::GetDerivatives;
        if let Err(s) = self.check_len(call, "continuous states", dx.len(), self.n_states()) {
            return s;
        }
        if let Err(s) = self.with_continuous(call, true, |m, v, t| m.derivatives(v, t, dx)) {
            return s;
        }
        match dx.iter().position(|v| !v.is_finite()) {
            None => Status::Ok,
            Some(k) => {
                let e = ModelError::error(format!(
                    "the derivative dx[{k}] = {} at t = {} is not finite",
                    dx[k], self.run.time
                ));
                self.model_failed(self.fname(call), e)
            }
        }
    }

    fn get_event_indicators(&mut self, z: &mut [f64]) -> Status {
        let call = Call::GetEventIndicators;
        if let Err(s) = self.check_len(call, "event indicators", z.len(), self.n_event_indicators()) {
            return s;
        }
        match self.with_continuous(call, true, |m, v, t| m.event_indicators(v, t, z)) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    fn get_continuous_states(&mut self, x: &mut [f64]) -> Status {
        self.read_states(Call::GetContinuousStates, x, |m, x| x.copy_from_slice(m.states()))
    }

    fn get_nominals(&mut self, x: &mut [f64]) -> Status {
        // Before initialization there is no model: the FMI default nominal 1.
        if self.run.state == FmuState::Instantiated && x.len() == self.n_states() {
            x.fill(1.0);
            return Status::Ok;
        }
        self.read_states(Call::GetNominals, x, |m, x| m.nominals(x))
    }

    fn directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], seed: &[f64], out: &mut [f64]) -> Status {
        let call = Call::GetDirectionalDerivative;
        for (what, list) in [("unknown", unknowns), ("known", knowns)] {
            if let Some(&r) = list.iter().find(|&&r| self.spec.variable(model_description::VarType::Real, r).is_none())
            {
                return self.fail(
                    Status::Error,
                    self.fname(call),
                    &format!(
                        "{what} valueReference {r} is not a Real (Float64) variable of {}; directional derivatives are of state derivatives and outputs with respect to states and inputs",
                        self.spec.info.model_identifier
                    ),
                );
            }
        }
        if let Err(s) = self.with_continuous(call, false, |m, v, t| {
            m.directional_derivative(v, t, Directional { unknowns, knowns, seed, out: &mut *out })
        }) {
            return s;
        }
        // A finite seed times a finite Jacobian can still overflow (a seed of 1e308, or a state
        // so large that the Jacobian itself is not finite): never fmi3OK with inf or NaN.
        match out.iter().position(|v| !v.is_finite()) {
            None => Status::Ok,
            Some(i) => self.fail(
                Status::Error,
                self.fname(call),
                &format!(
                    "sensitivity[{i}] (unknown valueReference {}) = {} is not finite at t = {} for the seed {seed:?}: the seed or the state is too large; scale the seed down",
                    unknowns[i], out[i], self.run.time
                ),
            ),
        }
    }
}

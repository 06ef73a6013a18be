//! The Model Exchange extension of a model ([`ContinuousModel`], [`MeModel`]): its continuous
//! states, derivatives, event indicators and analytic Jacobian. The instance side is
//! [`crate::instance::me`], the C entry points [`crate::abi::me`].

use super::{Experiment, Model, ModelError, ModelSpec, Values, VariableKey};

/// What happens at an event (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates, and
/// fmi2CompletedIntegratorStep): these models have no discrete states; an event can only end the
/// simulation (and, in event mode, re-initialize x: [`ContinuousModel::update_states_at_event`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EventUpdate {
    /// `Some(reason)`: the simulation cannot go on (terminateSimulation = true, the reason logged).
    pub terminate: Option<String>,
}

/// The Model Exchange extension of a [`Model`]: the continuous states, their derivatives, the
/// event indicators and the Jacobian. Implemented by the Model Exchange model ([`MeModel`]) of
/// the models whose description has a `<ModelExchange>` ([`crate::declare::Header::model_exchange`]),
/// which a Model Exchange instance holds. The layer has checked the lengths (the number of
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
/// family's key `K` and 0-based index, [`ModelSpec::member`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Known<K> {
    State(usize),
    Input(K, usize),
}

/// A directional derivative from a model's partial derivatives: `out[i]` = Σ_j
/// partial(unknown_i, known_j) seed_j, the unknown given as its family's key and 0-based index
/// ([`ModelSpec::member`], e.g. `(MotorKey::DerI, 0)` for der(i1)). The rows of the unknowns that
/// are continuous states are the layer's (∂x_i/∂x_j = δ_ij, ∂x/∂u = 0); `partial` gives the
/// others, and `None` for a pair the model has no analytic derivative for, as an unknown declared
/// without a key and a known that is neither a state nor an input with a key have none: the
/// error names it. For [`ContinuousModel::directional_derivative`].
pub fn contract<K: VariableKey>(
    spec: &ModelSpec,
    d: Directional,
    partial: impl Fn((K, usize), Known<K>) -> Option<f64>,
) -> Result<(), ModelError> {
    let real = model_description::VarType::Real;
    let name = |vr: u32| spec.variable(real, vr).map_or("?", |v| v.name.as_str());
    let member = |vr: u32| spec.member::<K>(real, vr);
    let states = spec.info.model_exchange.as_ref().map_or(&[][..], |m| &m.states[..]);
    let state = |vr: u32| states.iter().position(|s| s == name(vr));
    let input = |vr: u32| spec.variable(real, vr).is_some_and(|v| v.causality == model_description::Causality::Input);
    let known = |vr: u32| match (state(vr), member(vr)) {
        (Some(j), _) => Some(Known::State(j)),
        (None, Some((key, i))) if input(vr) => Some(Known::Input(key, i)),
        _ => None,
    };
    for (o, &u) in d.out.iter_mut().zip(d.unknowns) {
        let mut sum = 0.0;
        for (&k, &s) in d.knowns.iter().zip(d.seed) {
            let (un, kn) = (name(u), name(k));
            let p = match (known(k), state(u)) {
                (None, _) => None,
                (Some(kn), Some(i)) => Some(if kn == Known::State(i) { 1.0 } else { 0.0 }),
                (Some(kn), None) => member(u).and_then(|un| partial(un, kn)),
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

/// The Model Exchange model of a model whose co-simulation model is [`MeModel::Cs`]: the two share
/// the variable table, the snapshot type and (by default) its validation. A Model Exchange
/// instance holds it ([`crate::instance::Me`]); the model registers both with
/// [`crate::entry_me`] (in [`crate::export!`]: `Cs + Me`).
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

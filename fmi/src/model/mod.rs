//! What a model implements and what it is given: the [`Model`] trait, the variable values
//! ([`Values`]), the experiment ([`Experiment`]) and the failures ([`ModelError`]); the variable
//! table ([`spec`]), the one declaration of each variable ([`declare`]) with the typed keys of its
//! families ([`key`]) and the Model Exchange extension ([`continuous`]). Nothing here knows the
//! C ABI or the instance.

use serde::{de::DeserializeOwned, Deserialize, Serialize};

use crate::types::Status;

pub mod continuous;
pub mod declare;
pub mod key;
pub mod spec;

pub use continuous::{contract, ContinuousModel, Directional, EventUpdate, Known, MeModel};
pub use key::VariableKey;
pub use spec::ModelSpec;

/// The values of all variables, per type, indexed by value reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Values {
    pub r: Vec<f64>,
    pub i: Vec<i32>,
    pub b: Vec<bool>,
    pub s: Vec<String>,
}

/// A failure of a model function: the status to return and a message for the importer's logger.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    /// fmi2Discard (the step could not be completed; the instance stays usable for
    /// fmi2SetFMUstate/fmi2Terminate), fmi2Error or fmi2Fatal.
    pub status: Status,
    pub message: String,
}

impl ModelError {
    pub fn error(message: impl Into<String>) -> Self {
        ModelError { status: Status::Error, message: message.into() }
    }
    pub fn discard(message: impl Into<String>) -> Self {
        ModelError { status: Status::Discard, message: message.into() }
    }
}

/// Context passed to [`Model::initialize`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Experiment {
    /// fmi2SetupExperiment's startTime (0 when not called).
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
}

/// One FMU model. The layer has already checked every value a model reads: value references,
/// finiteness of Reals, min/max, and which variables may change in which state.
pub trait Model: Sized + Send + 'static {
    /// The model's internal state (beyond the variable values) for fmi2Get/SetFMUstate.
    type Snapshot: Serialize + DeserializeOwned + Clone + Send + 'static;

    /// The variable table (a `static OnceLock<ModelSpec>` in the implementation).
    fn spec() -> &'static ModelSpec;

    /// Builds the model from the parameters and start values in `values` at the end of
    /// initialization mode (and whenever an initial unknown is read in initialization mode), and
    /// writes every calculated variable (outputs, locals) into `values`. Errors name the
    /// offending variable or value.
    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError>;

    /// Recomputes outputs that depend directly on inputs (direct feedthrough) after inputs changed
    /// at the current communication point `t`. The default does nothing.
    fn calculate(&mut self, _values: &mut Values, _t: f64) -> Result<(), ModelError> {
        Ok(())
    }

    /// Advances from communication point `t` to `t + h` with the inputs in `values` and writes the
    /// outputs at `t + h` into `values`. `h > 0` and finite, `t + h > t` (checked by the layer).
    fn do_step(&mut self, values: &mut Values, t: f64, h: f64) -> Result<(), ModelError>;

    /// Whether [`Model::do_step`] can fail with fmi2Discard. FMI 3.0 requires a discarded call
    /// to leave the FMU "in the same state as before the call" (section 2.2.3), so for such a
    /// model the layer keeps the snapshot from before each FMI 3.0 step and restores it on a
    /// discard; `do_step` must leave `values` unchanged when it fails. The default: never.
    fn may_discard(&self) -> bool {
        false
    }

    fn snapshot(&self) -> Self::Snapshot;

    /// Restores a snapshot taken from a model initialised with the same values.
    fn restore(&mut self, s: &Self::Snapshot) -> Result<(), ModelError>;

    /// Checks a snapshot from an FMU state before it is restored: `init` are the values the model
    /// is rebuilt from (already checked by the layer: shapes, finite, within min/max). A snapshot
    /// that is not one this model can have produced from `init` (non-finite or wrongly sized
    /// vectors, a configuration that differs from `init`, a violated invariant) is an error naming
    /// what is wrong. The default accepts every snapshot.
    fn validate(_init: &Values, _snapshot: &Self::Snapshot) -> Result<(), ModelError> {
        Ok(())
    }

    /// A warning to log before the step from `t` to `t + h` is taken (the step still runs and
    /// returns fmi2Warning), e.g. a step spanning an implausible number of samples. The default
    /// has none.
    fn step_warning(&self, _t: f64, _h: f64) -> Option<String> {
        None
    }

    /// A warning to log at the end of initialization (fmi2ExitInitializationMode then returns
    /// fmi2Warning), e.g. a parameter combination that the static ModelStructure does not
    /// describe. The default has none.
    fn init_warning(&self) -> Option<String> {
        None
    }

    /// An information message to log at the end of initialization (status OK, category
    /// logEvents: passed when debug logging is on), e.g. which equations a Model Exchange instance
    /// hands the importer. The default has none.
    fn init_info(&self) -> Option<String> {
        None
    }
}

//! The FMI layer of the five-bar FMUs, written once (the Reference-FMUs idea: the API once, each
//! model small): FMI 2.0 and FMI 3.0, co-simulation and Model Exchange, driving the same [`Model`]
//! implementations through the same instance, state table, checks and FMU states. The versions
//! differ only in signatures and names ([`Api`]).
//!
//! The modules are floors, each using only the ones below it (`tests/floors.rs` checks it):
//! * [`state_table`]: the versions, interfaces and states, and the one table of allowed calls;
//! * [`types`]: the C types of FMI 2.0 and 3.0 and the status;
//! * [`model`]: what a model implements ([`Model`], and [`ContinuousModel`] / [`MeModel`] for Model
//!   Exchange), its variable table ([`ModelSpec`], from the `model-description` crate that writes
//!   modelDescription.xml from the same table) and the one declaration of each variable
//!   ([`declare`]) with the typed keys of its families ([`model::key`]);
//! * [`logger`]: the importer's callback and the log categories;
//! * [`instance`]: the generic instance, by concern (checks, lifecycle, access, FMU states, Model
//!   Exchange);
//! * [`abi`]: the C functions per version and interface on top, what they share in
//!   [`abi::common`], and the one export macro [`export!`].
//!
//! A model crate declares its variables ([`declare::Declaration`]: one line each), implements
//! [`Model`] (how it initialises from the variable values, how it advances one communication step,
//! its serialisable internal state) and calls [`export!`] with the FMI versions and its models;
//! the macro emits every C function as `#[no_mangle] extern "C"`, and instantiation picks the model
//! by GUID. A model whose header declares a Model Exchange interface
//! ([`declare::Header::with_model_exchange`]) also implements its Model Exchange model
//! ([`MeModel`]) and is exported as the pair `Cs + Me` ([`entry_me`]): a Model Exchange instance
//! holds the [`MeModel`], a co-simulation one the [`Model`], with the same instance code and state
//! table. docs/architecture.md is the map.
//!
//! The layer owns everything FMI-specific, so no model repeats it:
//! * the state machines as one table of allowed calls ([`state_table`]) with a logged reason for
//!   every call out of order;
//! * value-reference, type, causality/variability and min/max checks, NaN/Inf rejection, each
//!   error message naming the variable;
//! * logging through the importer's callback ([`logger`]);
//! * communication-time bookkeeping: the FMU's time after a step is the importer's
//!   `currentCommunicationPoint + communicationStepSize` (never an accumulated `t += h`) and each
//!   step must start where the previous one ended, within a tolerance relative to the step;
//! * the check that no output or local Real is NaN or infinite after a computation;
//! * FMU state get/set/free and serialisation (serde + postcard, with a header, the GUID, the
//!   body length and a checksum), every state validated before it is used;
//! * `catch_unwind` around every exported function: a panic becomes an error with a logged message.

pub use model_description::{self as md, ModelInfo, VarType};

pub mod abi;
pub mod instance;
pub mod logger;
pub mod model;
pub mod state_table;
pub mod types;

pub use instance::{Instance, ModelEntry, MAX_COUNT};
pub use model::declare;
pub use model::{
    contract, ContinuousModel, Directional, EventUpdate, Experiment, Known, MeModel, Model, ModelError, ModelSpec,
    Values, VariableKey,
};
pub use state_table::{Api, Call, FmuState, Interface};
pub use types::Status;

pub use instance::{entry, entry_me};

//! One generic co-simulation layer for FMI 2.0 and FMI 3.0 (the Reference-FMUs idea: the API once,
//! each model small). [`export_fmi2!`] emits the FMI 2.0 functions, [`export_fmi3!`] the FMI 3.0
//! ones ([`fmi3`]); both drive the same [`Model`] implementations through the same instance, state
//! table, checks and FMU states, and differ only in signatures and names ([`Api`]).
//!
//! A model implements [`Model`]: its variable table ([`ModelSpec`], from the `model-description`
//! crate, the same table the modelDescription.xml is written from), how it initialises from the
//! variable values, how it advances one communication step, and its serialisable internal state.
//! A cdylib crate then calls [`export_fmi2!`] with one or more models: the macro emits every FMI 2.0
//! co-simulation function as `#[no_mangle] extern "C"`, and `fmi2Instantiate` picks the model by
//! GUID. A model with a Model Exchange variant ([`MeModel`] and [`ContinuousModel`], declared by
//! [`declare::Header::with_model_exchange`]) is exported as [`CsOrMe`] of its two variants and
//! served through Model Exchange too, by the same instances and state table ([`me`], [`me_ffi`]).
//!
//! The layer owns everything FMI-specific, so no model repeats it:
//! * the state machine (instantiated, initializationMode, stepComplete, stepFailed, terminated,
//!   error) as one table of allowed calls ([`state_table`]) with a logged reason for every call
//!   out of order;
//! * value-reference, type, causality/variability and min/max checks, NaN/Inf rejection, each
//!   error message naming the variable;
//! * logging through the importer's callback ([`logger`]);
//! * communication-time bookkeeping: the FMU's time after a step is the importer's
//!   `currentCommunicationPoint + communicationStepSize` (never an accumulated `t += h`) and each
//!   step must start where the previous one ended, within a tolerance relative to the step;
//! * the check that no output or local Real is NaN or infinite after a computation;
//! * FMU state get/set/free and serialisation (serde + postcard, with a header, the GUID, the
//!   body length and a checksum), every state validated before it is used;
//! * `catch_unwind` around every exported function: a panic becomes fmi2Error with a logged message.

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
    contract, ContinuousModel, CsOrMe, Directional, EventUpdate, Experiment, Known, MeModel, Model, ModelError,
    ModelSpec, Values,
};
pub use state_table::{Api, Call, FmuState, Interface};
pub use types::Status;

pub use instance::entry;

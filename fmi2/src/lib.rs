//! One generic FMI 2.0 co-simulation layer (the Reference-FMUs idea: the API once, each model small).
//!
//! A model implements [`Model`]: its variable table ([`ModelSpec`], from the `model-description`
//! crate, the same table the modelDescription.xml is written from), how it initialises from the
//! variable values, how it advances one communication step, and its serialisable internal state.
//! A cdylib crate then calls [`export_fmi2!`] with one or more models: the macro emits every FMI 2.0
//! co-simulation function as `#[no_mangle] extern "C"`, and `fmi2Instantiate` picks the model by
//! GUID.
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

use serde::{de::DeserializeOwned, Deserialize, Serialize};

pub use model_description::{self as md, ModelInfo, VarType};

pub mod declare;
pub mod ffi;
mod instance;
pub mod logger;
pub mod state_table;
pub mod types;

pub use instance::{Instance, ModelEntry};
pub use state_table::{Call, FmuState};
pub use types::Status;

/// A model's variable table plus its GUID and the lookups the C layer needs at every call,
/// computed once.
pub struct ModelSpec {
    pub info: ModelInfo,
    pub guid: String,
    /// Per type (Real, Integer, Boolean, String): the index in `info.variables` of each value
    /// reference.
    by_vr: [Vec<usize>; 4],
    /// The value references of the Real outputs and locals (checked finite after each computation).
    computed_reals: Vec<u32>,
}

fn type_slot(ty: VarType) -> usize {
    match ty {
        VarType::Real => 0,
        VarType::Integer => 1,
        VarType::Boolean => 2,
        VarType::String => 3,
    }
}

impl ModelSpec {
    /// Checks the table (panics on an inconsistent table: a programming error caught by the
    /// crates' unit tests, and inside the FFI caught by catch_unwind) and computes the GUID.
    pub fn new(info: ModelInfo) -> Self {
        if let Err(e) = info.check() {
            panic!("variable table of {} is inconsistent: {e}", info.model_identifier);
        }
        let guid = info.guid();
        let mut by_vr: [Vec<usize>; 4] = Default::default();
        for ty in [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String] {
            by_vr[type_slot(ty)] = vec![0; info.count(ty)];
        }
        for (k, v) in info.variables.iter().enumerate() {
            by_vr[type_slot(v.ty)][v.vr as usize] = k;
        }
        let computed_reals = info
            .variables
            .iter()
            .filter(|v| v.ty == VarType::Real && matches!(v.causality, md::Causality::Output | md::Causality::Local))
            .map(|v| v.vr)
            .collect();
        ModelSpec { info, guid, by_vr, computed_reals }
    }

    /// The variable of type `ty` with value reference `vr` (constant time).
    pub fn variable(&self, ty: VarType, vr: u32) -> Option<&md::Variable> {
        self.by_vr[type_slot(ty)].get(vr as usize).map(|&k| &self.info.variables[k])
    }

    /// Number of variables of type `ty`.
    pub fn count(&self, ty: VarType) -> usize {
        self.by_vr[type_slot(ty)].len()
    }

    /// The value references of the Real outputs and locals.
    pub fn computed_reals(&self) -> &[u32] {
        &self.computed_reals
    }

    /// Values holding every start value.
    pub fn start_values(&self) -> Values {
        let info = &self.info;
        let mut v = Values {
            r: vec![0.0; self.count(VarType::Real)],
            i: vec![0; self.count(VarType::Integer)],
            b: vec![false; self.count(VarType::Boolean)],
            s: vec![String::new(); self.count(VarType::String)],
        };
        for var in &info.variables {
            let k = var.vr as usize;
            match var.ty {
                VarType::Real => v.r[k] = var.start_real(),
                VarType::Integer => v.i[k] = var.start_integer(),
                VarType::Boolean => v.b[k] = var.start_boolean(),
                VarType::String => v.s[k] = var.start_string(),
            }
        }
        v
    }
}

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
}

/// The `ModelEntry` of a model type, for [`export_fmi2!`].
pub fn entry<M: Model>() -> ModelEntry {
    ModelEntry { spec: M::spec, create: instance::create::<M> }
}

/// Emits every FMI 2.0 co-simulation function for the given models; `fmi2Instantiate` selects
/// the model by GUID.
///
/// ```ignore
/// fivebar_fmi2::export_fmi2!(ParallelRobot, DcMotors);
/// ```
#[macro_export]
macro_rules! export_fmi2 {
    ($($model:ty),+ $(,)?) => {
        /// The models this library serves (selected by GUID in fmi2Instantiate).
        pub fn fmi2_models() -> ::std::vec::Vec<$crate::ModelEntry> {
            ::std::vec![$($crate::entry::<$model>()),+]
        }
        mod __fmi2_exports {
            use $crate::types::*;
            use ::std::ffi::{c_char, c_int, c_void};
            #[no_mangle] pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char { $crate::ffi::get_types_platform() }
            #[no_mangle] pub extern "C" fn fmi2GetVersion() -> *const c_char { $crate::ffi::get_version() }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetDebugLogging(c: Fmi2Component, on: Fmi2Boolean, n: usize, cats: *const Fmi2String) -> Status { $crate::ffi::set_debug_logging(c, on, n, cats) }
            #[no_mangle] pub unsafe extern "C" fn fmi2Instantiate(name: Fmi2String, ty: c_int, guid: Fmi2String, res: Fmi2String, f: *const Fmi2CallbackFunctions, visible: Fmi2Boolean, logging_on: Fmi2Boolean) -> Fmi2Component {
                $crate::ffi::instantiate(&super::fmi2_models(), name, ty, guid, res, f, visible, logging_on)
            }
            #[no_mangle] pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) { $crate::ffi::free_instance(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetupExperiment(c: Fmi2Component, tol_def: Fmi2Boolean, tol: f64, start: f64, stop_def: Fmi2Boolean, stop: f64) -> Status { $crate::ffi::setup_experiment(c, tol_def, tol, start, stop_def, stop) }
            #[no_mangle] pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Status { $crate::ffi::enter_initialization_mode(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Status { $crate::ffi::exit_initialization_mode(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Status { $crate::ffi::terminate(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Status { $crate::ffi::reset(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut f64) -> Status { $crate::ffi::get_real(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2Integer) -> Status { $crate::ffi::get_integer(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2Boolean) -> Status { $crate::ffi::get_boolean(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetString(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2String) -> Status { $crate::ffi::get_string(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const f64) -> Status { $crate::ffi::set_real(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2Integer) -> Status { $crate::ffi::set_integer(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2Boolean) -> Status { $crate::ffi::set_boolean(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetString(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2String) -> Status { $crate::ffi::set_string(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, s: *mut Fmi2FmuState) -> Status { $crate::ffi::get_fmu_state(c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, s: Fmi2FmuState) -> Status { $crate::ffi::set_fmu_state(c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, s: *mut Fmi2FmuState) -> Status { $crate::ffi::free_fmu_state(c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Fmi2Component, s: Fmi2FmuState, size: *mut usize) -> Status { $crate::ffi::serialized_fmu_state_size(c, s, size) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SerializeFMUstate(c: Fmi2Component, s: Fmi2FmuState, bytes: *mut Fmi2Byte, size: usize) -> Status { $crate::ffi::serialize_fmu_state(c, s, bytes, size) }
            #[no_mangle] pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: Fmi2Component, bytes: *const Fmi2Byte, size: usize, s: *mut Fmi2FmuState) -> Status { $crate::ffi::deserialize_fmu_state(c, bytes, size, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetDirectionalDerivative(c: Fmi2Component, _u: *const Fmi2ValueReference, _nu: usize, _z: *const Fmi2ValueReference, _nz: usize, _dv: *const f64, _dz: *mut f64) -> Status { $crate::ffi::unsupported(c, $crate::Call::GetDirectionalDerivative, "directional derivatives are not provided (providesDirectionalDerivative=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetRealInputDerivatives(c: Fmi2Component, _vr: *const Fmi2ValueReference, _n: usize, _order: *const Fmi2Integer, _v: *const f64) -> Status { $crate::ffi::unsupported(c, $crate::Call::SetRealInputDerivatives, "inputs are held constant over a communication step (canInterpolateInputs=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(c: Fmi2Component, _vr: *const Fmi2ValueReference, _n: usize, _order: *const Fmi2Integer, _v: *mut f64) -> Status { $crate::ffi::unsupported(c, $crate::Call::GetRealOutputDerivatives, "output derivatives are not provided (maxOutputDerivativeOrder=\"0\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi2DoStep(c: Fmi2Component, t: f64, h: f64, no_prior: Fmi2Boolean) -> Status { $crate::ffi::do_step(c, t, h, no_prior) }
            #[no_mangle] pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Status { $crate::ffi::cancel_step(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, k: c_int, v: *mut Status) -> Status { $crate::ffi::get_status(c, k, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, k: c_int, v: *mut f64) -> Status { $crate::ffi::get_real_status(c, k, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, k: c_int, v: *mut Fmi2Integer) -> Status { $crate::ffi::get_integer_status(c, k, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, k: c_int, v: *mut Fmi2Boolean) -> Status { $crate::ffi::get_boolean_status(c, k, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, k: c_int, v: *mut Fmi2String) -> Status { $crate::ffi::get_string_status(c, k, v) }
            /// Not FMI: the number of models this library serves (for the packaging tool).
            #[no_mangle] pub extern "C" fn fivebar_fmi2_model_count() -> c_int { $crate::ffi::model_count(&super::fmi2_models()) }
            /// Not FMI: text `what` (0 modelIdentifier, 1 GUID, 2 modelDescription.xml, 3 documentation
            /// HTML, 4 Markdown variable table) of model `index`, from the same table the FMI functions use; NULL if out of range.
            #[no_mangle] pub extern "C" fn fivebar_fmi2_model_text(index: c_int, what: c_int) -> *const c_char { $crate::ffi::model_text(&super::fmi2_models(), index, what) }
            #[allow(dead_code)]
            fn _unused(_: *mut c_void) {}
        }
    };
}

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

use serde::{de::DeserializeOwned, Deserialize, Serialize};

pub use model_description::{self as md, ModelInfo, VarType};

pub mod declare;
pub mod ffi;
pub mod fmi3;
mod instance;
pub mod logger;
pub mod me;
pub mod me_ffi;
pub mod state_table;
pub mod types;
pub mod types3;

pub use instance::{Instance, ModelEntry, MAX_COUNT};
pub use state_table::{Api, Call, FmuState, Interface};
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
    /// Per index in `info.variables`: the declared family name (with `{i}`) and the member's
    /// 0-based index ([`declare::Declaration`]; the name and 0 for a table not declared there).
    members: Vec<(String, usize)>,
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
        let members = info.variables.iter().map(|v| (v.name.clone(), 0)).collect();
        ModelSpec { info, guid, by_vr, computed_reals, members }
    }

    /// The variable of type `ty` with value reference `vr` (constant time).
    pub fn variable(&self, ty: VarType, vr: u32) -> Option<&md::Variable> {
        self.by_vr[type_slot(ty)].get(vr as usize).map(|&k| &self.info.variables[k])
    }

    /// The declared family (its name with `{i}`, e.g. `"tau{i}"`) and the 0-based index in it of
    /// the variable of type `ty` with value reference `vr`: what a model matches instead of names.
    pub fn member(&self, ty: VarType, vr: u32) -> Option<(&str, usize)> {
        self.by_vr[type_slot(ty)].get(vr as usize).map(|&k| (self.members[k].0.as_str(), self.members[k].1))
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
    /// The instance is a Model Exchange one (fmi2Instantiate with fmi2ModelExchange,
    /// fmi3InstantiateModelExchange): the model must be one whose [`Model::continuous`] is `Some`
    /// ([`CsOrMe`] builds its Model Exchange variant then), or refuse with the reason.
    pub model_exchange: bool,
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

    /// [`Model::validate`] for an instance of the given interface (`model_exchange`); a model
    /// whose variants keep different snapshots of the same type ([`CsOrMe`]) checks each against
    /// its own variant. The default is [`Model::validate`].
    fn validate_in(init: &Values, snapshot: &Self::Snapshot, _model_exchange: bool) -> Result<(), ModelError> {
        Self::validate(init, snapshot)
    }

    /// The Model Exchange view of a model initialised for a Model Exchange instance
    /// ([`Experiment::model_exchange`]); `None` (the default) for a co-simulation-only model.
    fn continuous(&mut self) -> Option<&mut dyn ContinuousModel> {
        None
    }
}

pub use me::{contract, ContinuousModel, CsOrMe, Directional, EventUpdate, Known, MeModel};

/// The `ModelEntry` of a model type, for [`export_fmi2!`].
pub fn entry<M: Model>() -> ModelEntry {
    ModelEntry { spec: M::spec, create: instance::create::<M>, create_me: instance::create_me::<M> }
}

/// Emits every FMI 2.0 co-simulation function for the given models; `fmi2Instantiate` selects
/// the model by GUID.
///
/// ```ignore
/// fivebar_fmi::export_fmi2!(ParallelRobot, DcMotors);
/// ```
#[macro_export]
macro_rules! export_fmi2 {
    ($($model:ty),+ $(,)?) => {
        $crate::__model_list!(fmi2_models, "The models this library serves (selected by GUID in fmi2Instantiate).", $($model),+);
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
            #[no_mangle] pub unsafe extern "C" fn fmi2GetDirectionalDerivative(c: Fmi2Component, u: *const Fmi2ValueReference, nu: usize, z: *const Fmi2ValueReference, nz: usize, dv: *const f64, dz: *mut f64) -> Status { $crate::me_ffi::directional_derivative($crate::Api::Fmi2, c, u, nu, z, nz, dv, nz, dz, nu, "directional derivatives are not provided (providesDirectionalDerivative=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> Status { $crate::me_ffi::enter_event_mode($crate::Api::Fmi2, c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2NewDiscreteStates(c: Fmi2Component, info: *mut $crate::me_ffi::Fmi2EventInfo) -> Status { $crate::me_ffi::new_discrete_states2(c, info) }
            #[no_mangle] pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Status { $crate::me_ffi::enter_continuous_time_mode($crate::Api::Fmi2, c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2CompletedIntegratorStep(c: Fmi2Component, _no_prior: Fmi2Boolean, e: *mut Fmi2Boolean, t: *mut Fmi2Boolean) -> Status { $crate::me_ffi::completed_integrator_step($crate::Api::Fmi2, c, e, t) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetTime(c: Fmi2Component, t: f64) -> Status { $crate::me_ffi::set_time($crate::Api::Fmi2, c, t) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetContinuousStates(c: Fmi2Component, x: *const f64, n: usize) -> Status { $crate::me_ffi::vector($crate::Api::Fmi2, c, $crate::me_ffi::Vector::SetStates, x as *mut f64, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetDerivatives(c: Fmi2Component, x: *mut f64, n: usize) -> Status { $crate::me_ffi::vector($crate::Api::Fmi2, c, $crate::me_ffi::Vector::Derivatives, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetEventIndicators(c: Fmi2Component, x: *mut f64, n: usize) -> Status { $crate::me_ffi::vector($crate::Api::Fmi2, c, $crate::me_ffi::Vector::EventIndicators, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetContinuousStates(c: Fmi2Component, x: *mut f64, n: usize) -> Status { $crate::me_ffi::vector($crate::Api::Fmi2, c, $crate::me_ffi::Vector::GetStates, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: Fmi2Component, x: *mut f64, n: usize) -> Status { $crate::me_ffi::vector($crate::Api::Fmi2, c, $crate::me_ffi::Vector::Nominals, x, n) }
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
            /// Not FMI: the reason of the last call on the instance that did not return fmi2OK
            /// (logged or not, whatever the log categories; "" if none), its status into `*status`
            /// when `status` is not NULL; NULL for a NULL or foreign instance. Valid until the
            /// next call on the instance.
            #[no_mangle] pub unsafe extern "C" fn fivebar_fmi2_last_message(c: Fmi2Component, status: *mut c_int) -> *const c_char { $crate::ffi::last_message(c, status) }
            #[allow(dead_code)]
            fn _unused(_: *mut c_void) {}
        }
    };
}

/// Emits every FMI 3.0 function for the given models (co-simulation, and Model Exchange for the
/// models whose description has `<ModelExchange>`; Scheduled Execution is refused with the reason); `fmi3InstantiateCoSimulation` selects
/// the model by instantiation token. The same library may also call [`export_fmi2!`]: the two
/// versions share the models, the instances and the state table.
///
/// ```ignore
/// fivebar_fmi::export_fmi3!(ParallelRobot, DcMotors);
/// ```
#[macro_export]
macro_rules! export_fmi3 {
    ($($model:ty),+ $(,)?) => {
        $crate::__model_list!(fmi3_models, "The models this library serves through FMI 3.0 (selected by instantiation token).", $($model),+);
        mod __fmi3_exports {
            use $crate::fmi3 as f3;
            use $crate::me_ffi as me;
            use $crate::types3::*;
            use $crate::{Api, Call, Status};
            use ::std::ffi::{c_char, c_int, c_void};
            type I = Fmi3Instance;
            type Vr = *const Fmi3ValueReference;
            #[no_mangle] pub extern "C" fn fmi3GetVersion() -> *const c_char { f3::get_version() }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetDebugLogging(c: I, on: bool, n: usize, cats: *const Fmi3String) -> Status { f3::set_debug_logging(c, on, n, cats) }
            #[no_mangle] pub unsafe extern "C" fn fmi3InstantiateModelExchange(name: Fmi3String, token: Fmi3String, _res: Fmi3String, _visible: bool, logging_on: bool, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback) -> I {
                $crate::me_ffi::instantiate_model_exchange3(&super::fmi3_models(), name, token, logging_on, env, log)
            }
            #[no_mangle] pub unsafe extern "C" fn fmi3InstantiateCoSimulation(name: Fmi3String, token: Fmi3String, res: Fmi3String, visible: bool, logging_on: bool, event_mode_used: bool, early_return_allowed: bool, required: Vr, n_required: usize, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback, update: Fmi3IntermediateUpdateCallback) -> I {
                f3::instantiate_co_simulation(&super::fmi3_models(), name, token, res, visible, logging_on, event_mode_used, early_return_allowed, required, n_required, env, log, update)
            }
            #[no_mangle] pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(name: Fmi3String, _token: Fmi3String, _res: Fmi3String, _visible: bool, _logging_on: bool, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback, _clock: Fmi3ClockUpdateCallback, _lock: Fmi3PreemptionCallback, _unlock: Fmi3PreemptionCallback) -> I {
                f3::instantiate_refused("fmi3InstantiateScheduledExecution", "ScheduledExecution", name, env, log)
            }
            #[no_mangle] pub unsafe extern "C" fn fmi3FreeInstance(c: I) { f3::free_instance(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi3EnterInitializationMode(c: I, tol_def: bool, tol: f64, start: f64, stop_def: bool, stop: f64) -> Status { f3::enter_initialization_mode(c, tol_def, tol, start, stop_def, stop) }
            #[no_mangle] pub unsafe extern "C" fn fmi3ExitInitializationMode(c: I) -> Status { f3::exit_initialization_mode(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi3EnterEventMode(c: I) -> Status { me::enter_event_mode(Api::Fmi3, c) }
            #[no_mangle] pub unsafe extern "C" fn fmi3Terminate(c: I) -> Status { f3::terminate(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi3Reset(c: I) -> Status { f3::reset(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetFloat64(c: I, vr: Vr, n: usize, v: *mut f64, nv: usize) -> Status { f3::get::<f64>(c, vr, n, v, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetFloat64(c: I, vr: Vr, n: usize, v: *const f64, nv: usize) -> Status { f3::set::<f64>(c, vr, n, v, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetInt32(c: I, vr: Vr, n: usize, v: *mut i32, nv: usize) -> Status { f3::get::<i32>(c, vr, n, v, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetInt32(c: I, vr: Vr, n: usize, v: *const i32, nv: usize) -> Status { f3::set::<i32>(c, vr, n, v, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetInt64(c: I, vr: Vr, n: usize, v: *mut i64, nv: usize) -> Status { f3::get::<i64>(c, vr, n, v, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetInt64(c: I, vr: Vr, n: usize, v: *const i64, nv: usize) -> Status { f3::set::<i64>(c, vr, n, v, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetBoolean(c: I, vr: Vr, n: usize, v: *mut bool, nv: usize) -> Status { f3::get::<bool>(c, vr, n, v, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetBoolean(c: I, vr: Vr, n: usize, v: *const bool, nv: usize) -> Status { f3::set::<bool>(c, vr, n, v as *const u8, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetString(c: I, vr: Vr, n: usize, v: *mut Fmi3String, nv: usize) -> Status { f3::get::<Fmi3String>(c, vr, n, v, nv) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetString(c: I, vr: Vr, n: usize, v: *const Fmi3String, nv: usize) -> Status { f3::set::<Fmi3String>(c, vr, n, v, nv) }
            $crate::__fmi3_no_such_type! {
                fmi3GetFloat32 Get "Float32" f32, fmi3SetFloat32 Set "Float32" f32,
                fmi3GetInt8 Get "Int8" i8, fmi3SetInt8 Set "Int8" i8,
                fmi3GetUInt8 Get "UInt8" u8, fmi3SetUInt8 Set "UInt8" u8,
                fmi3GetInt16 Get "Int16" i16, fmi3SetInt16 Set "Int16" i16,
                fmi3GetUInt16 Get "UInt16" u16, fmi3SetUInt16 Set "UInt16" u16,
                fmi3GetUInt32 Get "UInt32" u32, fmi3SetUInt32 Set "UInt32" u32,
                fmi3GetUInt64 Get "UInt64" u64, fmi3SetUInt64 Set "UInt64" u64,
            }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetBinary(c: I, vr: Vr, n: usize, _sizes: *mut usize, _v: *mut *const u8, _nv: usize) -> Status { f3::no_such_type(c, Call::GetOtherType, "fmi3GetBinary", "Binary", vr, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetBinary(c: I, vr: Vr, n: usize, _sizes: *const usize, _v: *const *const u8, _nv: usize) -> Status { f3::no_such_type(c, Call::SetOtherType, "fmi3SetBinary", "Binary", vr, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetClock(c: I, vr: Vr, n: usize, _v: *mut bool) -> Status { f3::no_such_type(c, Call::GetClock, "fmi3GetClock", "Clock", vr, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetClock(c: I, vr: Vr, n: usize, _v: *const bool) -> Status { f3::no_such_type(c, Call::SetClock, "fmi3SetClock", "Clock", vr, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(c: I, _vr: Fmi3ValueReference, _n: *mut usize) -> Status { f3::unsupported_as(c, Call::GetVariableDependencies, "fmi3GetNumberOfVariableDependencies", "the dependencies are those of ModelStructure in modelDescription.xml (providesPerElementDependencies=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetVariableDependencies(c: I, _dep: Fmi3ValueReference, _ei: *mut usize, _ind: *mut Fmi3ValueReference, _eii: *mut usize, _kinds: *mut c_int, _n: usize) -> Status { f3::unsupported_as(c, Call::GetVariableDependencies, "fmi3GetVariableDependencies", "the dependencies are those of ModelStructure in modelDescription.xml (providesPerElementDependencies=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetFMUState(c: I, s: *mut Fmi3FmuState) -> Status { f3::get_fmu_state(c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetFMUState(c: I, s: Fmi3FmuState) -> Status { f3::set_fmu_state(c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi3FreeFMUState(c: I, s: *mut Fmi3FmuState) -> Status { f3::free_fmu_state(c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SerializedFMUStateSize(c: I, s: Fmi3FmuState, size: *mut usize) -> Status { f3::serialized_fmu_state_size(c, s, size) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SerializeFMUState(c: I, s: Fmi3FmuState, bytes: *mut u8, size: usize) -> Status { f3::serialize_fmu_state(c, s, bytes, size) }
            #[no_mangle] pub unsafe extern "C" fn fmi3DeserializeFMUState(c: I, bytes: *const u8, size: usize, s: *mut Fmi3FmuState) -> Status { f3::deserialize_fmu_state(c, bytes, size, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetDirectionalDerivative(c: I, u: Vr, nu: usize, k: Vr, nk: usize, seed: *const f64, ns: usize, sens: *mut f64, nsens: usize) -> Status { me::directional_derivative(Api::Fmi3, c, u, nu, k, nk, seed, ns, sens, nsens, "directional derivatives are not provided (providesDirectionalDerivatives=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetAdjointDerivative(c: I, _u: Vr, _nu: usize, _k: Vr, _nk: usize, _seed: *const f64, _ns: usize, _sens: *mut f64, _nsens: usize) -> Status { f3::unsupported(c, Call::GetAdjointDerivative, "adjoint derivatives are not provided (providesAdjointDerivatives=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: I) -> Status { f3::refused(c, Call::EnterConfigurationMode) }
            #[no_mangle] pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: I) -> Status { f3::refused(c, Call::ExitConfigurationMode) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetIntervalDecimal(c: I, _vr: Vr, _n: usize, _i: *mut f64, _q: *mut c_int) -> Status { f3::refused_as(c, Call::GetInterval, "fmi3GetIntervalDecimal") }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetIntervalFraction(c: I, _vr: Vr, _n: usize, _cn: *mut u64, _r: *mut u64, _q: *mut c_int) -> Status { f3::refused_as(c, Call::GetInterval, "fmi3GetIntervalFraction") }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetShiftDecimal(c: I, _vr: Vr, _n: usize, _s: *mut f64) -> Status { f3::refused_as(c, Call::ClockIntervals, "fmi3GetShiftDecimal") }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetShiftFraction(c: I, _vr: Vr, _n: usize, _cn: *mut u64, _r: *mut u64) -> Status { f3::refused_as(c, Call::ClockIntervals, "fmi3GetShiftFraction") }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetIntervalDecimal(c: I, _vr: Vr, _n: usize, _i: *const f64) -> Status { f3::refused_as(c, Call::ClockIntervals, "fmi3SetIntervalDecimal") }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetIntervalFraction(c: I, _vr: Vr, _n: usize, _cn: *const u64, _r: *const u64) -> Status { f3::refused_as(c, Call::ClockIntervals, "fmi3SetIntervalFraction") }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetShiftDecimal(c: I, _vr: Vr, _n: usize, _s: *const f64) -> Status { f3::refused_as(c, Call::ClockIntervals, "fmi3SetShiftDecimal") }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetShiftFraction(c: I, _vr: Vr, _n: usize, _cn: *const u64, _r: *const u64) -> Status { f3::refused_as(c, Call::ClockIntervals, "fmi3SetShiftFraction") }
            #[no_mangle] pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: I) -> Status { f3::refused(c, Call::EvaluateDiscreteStates) }
            #[no_mangle] pub unsafe extern "C" fn fmi3UpdateDiscreteStates(c: I, a: *mut bool, b: *mut bool, cc: *mut bool, d: *mut bool, e: *mut bool, t: *mut f64) -> Status { me::update_discrete_states3(c, a, b, cc, d, e, t) }
            #[no_mangle] pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: I) -> Status { me::enter_continuous_time_mode(Api::Fmi3, c) }
            #[no_mangle] pub unsafe extern "C" fn fmi3CompletedIntegratorStep(c: I, _np: bool, e: *mut bool, t: *mut bool) -> Status { me::completed_integrator_step(Api::Fmi3, c, e, t) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetTime(c: I, t: f64) -> Status { me::set_time(Api::Fmi3, c, t) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetContinuousStates(c: I, x: *const f64, n: usize) -> Status { me::vector(Api::Fmi3, c, me::Vector::SetStates, x as *mut f64, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(c: I, x: *mut f64, n: usize) -> Status { me::vector(Api::Fmi3, c, me::Vector::Derivatives, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetEventIndicators(c: I, x: *mut f64, n: usize) -> Status { me::vector(Api::Fmi3, c, me::Vector::EventIndicators, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetContinuousStates(c: I, x: *mut f64, n: usize) -> Status { me::vector(Api::Fmi3, c, me::Vector::GetStates, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(c: I, x: *mut f64, n: usize) -> Status { me::vector(Api::Fmi3, c, me::Vector::Nominals, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: I, n: *mut usize) -> Status { me::number_of(c, false, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: I, n: *mut usize) -> Status { me::number_of(c, true, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi3EnterStepMode(c: I) -> Status { f3::refused(c, Call::EnterStepMode) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetOutputDerivatives(c: I, _vr: Vr, _n: usize, _o: *const i32, _v: *mut f64, _nv: usize) -> Status { f3::unsupported(c, Call::GetRealOutputDerivatives, "output derivatives are not provided (maxOutputDerivativeOrder=\"0\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi3DoStep(c: I, t: f64, h: f64, no_prior: bool, ev: *mut bool, term: *mut bool, early: *mut bool, last: *mut f64) -> Status { f3::do_step(c, t, h, no_prior, ev, term, early, last) }
            #[no_mangle] pub unsafe extern "C" fn fmi3ActivateModelPartition(c: I, _clock: Fmi3ValueReference, _t: f64) -> Status { f3::refused(c, Call::ActivateModelPartition) }
            /// Not FMI: the number of models this library serves through FMI 3.0.
            #[no_mangle] pub extern "C" fn fivebar_fmi3_model_count() -> c_int { super::fmi3_models().len() as c_int }
            /// Not FMI: texts of model `index` (what: 0 modelIdentifier, 1 instantiationToken,
            /// 2 FMI 3.0 modelDescription.xml, 3 documentation/index.html), from the same table the FMI functions use; NULL
            /// if out of range.
            #[no_mangle] pub extern "C" fn fivebar_fmi3_model_text(index: c_int, what: c_int) -> *const c_char { f3::model_text(&super::fmi3_models(), index, what) }
            /// Not FMI: the reason of the last call on the instance that did not return fmi3OK
            /// (logged or not, whatever the log categories; "" if none), its status into `*status`
            /// when `status` is not NULL; NULL for a NULL or foreign instance. Valid until the
            /// next call on the instance.
            #[no_mangle] pub unsafe extern "C" fn fivebar_fmi3_last_message(c: I, status: *mut c_int) -> *const c_char { $crate::ffi::last_message(c, status) }
            #[allow(dead_code)]
            fn _unused(_: *mut c_void) {}
        }
    };
}

/// The function `$name` (documented `$doc`) that lists the models of [`export_fmi2!`] or [`export_fmi3!`].
#[doc(hidden)]
#[macro_export]
macro_rules! __model_list {
    ($name:ident, $doc:literal, $($model:ty),+) => {
        #[doc = $doc]
        pub fn $name() -> ::std::vec::Vec<$crate::ModelEntry> {
            ::std::vec![$($crate::entry::<$model>()),+]
        }
    };
}

/// The fmi3Get/SetXXX functions of the types no variable has (one line each in [`export_fmi3!`]).
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_no_such_type {
    ($($name:ident $dir:ident $ty:literal $t:ty),* $(,)?) => {
        $($crate::__fmi3_no_such_type!(@one $name $dir $ty $t);)*
    };
    (@one $name:ident Get $ty:literal $t:ty) => {
        #[no_mangle] pub unsafe extern "C" fn $name(c: I, vr: Vr, n: usize, _v: *mut $t, _nv: usize) -> Status { f3::no_such_type(c, Call::GetOtherType, stringify!($name), $ty, vr, n) }
    };
    (@one $name:ident Set $ty:literal $t:ty) => {
        #[no_mangle] pub unsafe extern "C" fn $name(c: I, vr: Vr, n: usize, _v: *const $t, _nv: usize) -> Status { f3::no_such_type(c, Call::SetOtherType, stringify!($name), $ty, vr, n) }
    };
}

//! The export macro: the one place the C symbols of a library are written. [`crate::export!`]
//! takes the FMI versions and the models, each a co-simulation model or a pair of the
//! co-simulation and the Model Exchange model (`Cs + Me`).

/// Emits the C functions of the given FMI versions (`fmi2`, `fmi3`, or both) for the given
/// models, and the non-FMI entry point `fivebar_model_text` that packaging asks for each model's
/// texts. Each model is a co-simulation [`crate::Model`] (`Cs`, [`crate::entry`]) or, for a model
/// whose declaration has a Model Exchange interface, the pair `Cs + Me` of it and its
/// [`crate::MeModel`] ([`crate::entry_me`]); the models are named by identifiers in scope.
/// Instantiation picks the model by GUID (FMI 2.0) or instantiation token (FMI 3.0); a model
/// without a Model Exchange model refuses Model Exchange instantiation with the reason. Both
/// versions share the models, the instances and the state table.
///
/// ```ignore
/// fivebar_fmi::export!(fmi2, fmi3: RobotCs + ContinuousRobot, MotorsCs + MotorsMe);
/// ```
#[macro_export]
macro_rules! export {
    ($($version:ident),+ : $($model:ident $(+ $me:ident)?),+ $(,)?) => {
        /// The models this library serves (selected by GUID or instantiation token).
        pub fn served_models() -> ::std::vec::Vec<$crate::ModelEntry> {
            ::std::vec![$($crate::__entry!($model $(+ $me)?)),+]
        }
        $($crate::__export_version!($version);)+
        /// Not FMI: the text `key` of model `index` in FMI version `fmi` (keys: modelIdentifier,
        /// guid, modelDescription.xml, documentation/index.html, and for FMI 2.0 variables.md),
        /// from the same table the FMI functions use; NULL for an index past the last model, a
        /// version this library does not export, or an unknown key.
        #[no_mangle]
        pub unsafe extern "C" fn fivebar_model_text(
            fmi: ::std::ffi::c_int,
            index: ::std::ffi::c_int,
            key: *const ::std::ffi::c_char,
        ) -> *const ::std::ffi::c_char {
            $crate::abi::common::model_text(&[$($crate::__version_number!($version)),+], &served_models(), fmi, index, key)
        }
    };
}

/// The [`crate::ModelEntry`] of a model of [`export!`]: `Cs` or `Cs + Me`.
#[doc(hidden)]
#[macro_export]
macro_rules! __entry {
    ($model:ident) => {
        $crate::entry::<$model>()
    };
    ($model:ident + $me:ident) => {
        $crate::entry_me::<$model, $me>()
    };
}

/// The version number of a version name of [`export!`].
#[doc(hidden)]
#[macro_export]
macro_rules! __version_number {
    (fmi2) => {
        2
    };
    (fmi3) => {
        3
    };
}

/// The C functions of one FMI version, for [`export!`].
#[doc(hidden)]
#[macro_export]
macro_rules! __export_version {
    (fmi2) => {
        mod __fmi2_exports {
            use $crate::abi::{common as c2, fmi2 as f2, me};
            use $crate::types::*;
            use $crate::{Api, Call};
            use ::std::ffi::{c_char, c_int};
            #[no_mangle] pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char { f2::get_types_platform() }
            #[no_mangle] pub extern "C" fn fmi2GetVersion() -> *const c_char { f2::get_version() }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetDebugLogging(c: Fmi2Component, on: Fmi2Boolean, n: usize, cats: *const Fmi2String) -> Status { c2::set_debug_logging(Api::Fmi2, c, on != 0, n, cats) }
            #[no_mangle] pub unsafe extern "C" fn fmi2Instantiate(name: Fmi2String, ty: c_int, guid: Fmi2String, res: Fmi2String, f: *const Fmi2CallbackFunctions, visible: Fmi2Boolean, logging_on: Fmi2Boolean) -> Fmi2Component {
                f2::instantiate(&super::served_models(), name, ty, guid, res, f, visible, logging_on)
            }
            #[no_mangle] pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) { c2::free_instance(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetupExperiment(c: Fmi2Component, tol_def: Fmi2Boolean, tol: f64, start: f64, stop_def: Fmi2Boolean, stop: f64) -> Status { f2::setup_experiment(c, tol_def, tol, start, stop_def, stop) }
            #[no_mangle] pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Status { f2::enter_initialization_mode(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Status { f2::exit_initialization_mode(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Status { f2::terminate(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Status { f2::reset(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut f64) -> Status { f2::get_real(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2Integer) -> Status { f2::get_integer(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2Boolean) -> Status { f2::get_boolean(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetString(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2String) -> Status { f2::get_string(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const f64) -> Status { f2::set_real(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2Integer) -> Status { f2::set_integer(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2Boolean) -> Status { f2::set_boolean(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetString(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2String) -> Status { f2::set_string(c, vr, n, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, s: *mut Fmi2FmuState) -> Status { c2::get_fmu_state(Api::Fmi2, c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, s: Fmi2FmuState) -> Status { c2::set_fmu_state(Api::Fmi2, c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, s: *mut Fmi2FmuState) -> Status { c2::free_fmu_state(Api::Fmi2, c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Fmi2Component, s: Fmi2FmuState, size: *mut usize) -> Status { c2::serialized_fmu_state_size(Api::Fmi2, c, s, size) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SerializeFMUstate(c: Fmi2Component, s: Fmi2FmuState, bytes: *mut Fmi2Byte, size: usize) -> Status { c2::serialize_fmu_state(Api::Fmi2, c, s, bytes as *mut u8, size) }
            #[no_mangle] pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: Fmi2Component, bytes: *const Fmi2Byte, size: usize, s: *mut Fmi2FmuState) -> Status { c2::deserialize_fmu_state(Api::Fmi2, c, bytes as *const u8, size, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetDirectionalDerivative(c: Fmi2Component, u: *const Fmi2ValueReference, nu: usize, z: *const Fmi2ValueReference, nz: usize, dv: *const f64, dz: *mut f64) -> Status { me::directional_derivative(Api::Fmi2, c, u, nu, z, nz, dv, nz, dz, nu, "directional derivatives are not provided (providesDirectionalDerivative=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> Status { me::enter_event_mode(Api::Fmi2, c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2NewDiscreteStates(c: Fmi2Component, info: *mut f2::Fmi2EventInfo) -> Status { f2::new_discrete_states2(c, info) }
            #[no_mangle] pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Status { me::enter_continuous_time_mode(Api::Fmi2, c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2CompletedIntegratorStep(c: Fmi2Component, _no_prior: Fmi2Boolean, e: *mut Fmi2Boolean, t: *mut Fmi2Boolean) -> Status { me::completed_integrator_step(Api::Fmi2, c, e, t) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetTime(c: Fmi2Component, t: f64) -> Status { me::set_time(Api::Fmi2, c, t) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetContinuousStates(c: Fmi2Component, x: *const f64, n: usize) -> Status { me::vector(Api::Fmi2, c, me::Vector::SetStates, x as *mut f64, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetDerivatives(c: Fmi2Component, x: *mut f64, n: usize) -> Status { me::vector(Api::Fmi2, c, me::Vector::Derivatives, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetEventIndicators(c: Fmi2Component, x: *mut f64, n: usize) -> Status { me::vector(Api::Fmi2, c, me::Vector::EventIndicators, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetContinuousStates(c: Fmi2Component, x: *mut f64, n: usize) -> Status { me::vector(Api::Fmi2, c, me::Vector::GetStates, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: Fmi2Component, x: *mut f64, n: usize) -> Status { me::vector(Api::Fmi2, c, me::Vector::Nominals, x, n) }
            #[no_mangle] pub unsafe extern "C" fn fmi2SetRealInputDerivatives(c: Fmi2Component, _vr: *const Fmi2ValueReference, _n: usize, _order: *const Fmi2Integer, _v: *const f64) -> Status { c2::unsupported(Api::Fmi2, c, Call::SetRealInputDerivatives, "inputs are held constant over a communication step (canInterpolateInputs=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(c: Fmi2Component, _vr: *const Fmi2ValueReference, _n: usize, _order: *const Fmi2Integer, _v: *mut f64) -> Status { c2::unsupported(Api::Fmi2, c, Call::GetRealOutputDerivatives, "output derivatives are not provided (maxOutputDerivativeOrder=\"0\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi2DoStep(c: Fmi2Component, t: f64, h: f64, no_prior: Fmi2Boolean) -> Status { f2::do_step(c, t, h, no_prior) }
            #[no_mangle] pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Status { f2::cancel_step(c) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, k: c_int, v: *mut Status) -> Status { f2::get_status(c, k, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, k: c_int, v: *mut f64) -> Status { f2::get_real_status(c, k, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, k: c_int, v: *mut Fmi2Integer) -> Status { f2::get_integer_status(c, k, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, k: c_int, v: *mut Fmi2Boolean) -> Status { f2::get_boolean_status(c, k, v) }
            #[no_mangle] pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, k: c_int, v: *mut Fmi2String) -> Status { f2::get_string_status(c, k, v) }
            /// Not FMI: the reason of the last call on the instance that did not return fmi2OK
            /// (logged or not, whatever the log categories; "" if none), its status into `*status`
            /// when `status` is not NULL; NULL for a NULL or foreign instance. Valid until the
            /// next call on the instance.
            #[no_mangle] pub unsafe extern "C" fn fivebar_fmi2_last_message(c: Fmi2Component, status: *mut c_int) -> *const c_char { c2::last_message(c, status) }
        }
    };
    (fmi3) => {
        mod __fmi3_exports {
            use $crate::abi::{common as c2, fmi3 as f3, me};
            use $crate::types::fmi3::*;
            use $crate::{Api, Call, Status};
            use ::std::ffi::{c_char, c_int};
            type I = Fmi3Instance;
            type Vr = *const Fmi3ValueReference;
            #[no_mangle] pub extern "C" fn fmi3GetVersion() -> *const c_char { f3::get_version() }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetDebugLogging(c: I, on: bool, n: usize, cats: *const Fmi3String) -> Status { c2::set_debug_logging(Api::Fmi3, c, on, n, cats) }
            #[no_mangle] pub unsafe extern "C" fn fmi3InstantiateModelExchange(name: Fmi3String, token: Fmi3String, _res: Fmi3String, _visible: bool, logging_on: bool, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback) -> I {
                f3::instantiate_model_exchange3(&super::served_models(), name, token, logging_on, env, log)
            }
            #[no_mangle] pub unsafe extern "C" fn fmi3InstantiateCoSimulation(name: Fmi3String, token: Fmi3String, res: Fmi3String, visible: bool, logging_on: bool, event_mode_used: bool, early_return_allowed: bool, required: Vr, n_required: usize, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback, update: Fmi3IntermediateUpdateCallback) -> I {
                f3::instantiate_co_simulation(&super::served_models(), name, token, res, visible, logging_on, event_mode_used, early_return_allowed, required, n_required, env, log, update)
            }
            #[no_mangle] pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(name: Fmi3String, _token: Fmi3String, _res: Fmi3String, _visible: bool, _logging_on: bool, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback, _clock: Fmi3ClockUpdateCallback, _lock: Fmi3PreemptionCallback, _unlock: Fmi3PreemptionCallback) -> I {
                f3::instantiate_refused("fmi3InstantiateScheduledExecution", "ScheduledExecution", name, env, log)
            }
            #[no_mangle] pub unsafe extern "C" fn fmi3FreeInstance(c: I) { c2::free_instance(c) }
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
            #[no_mangle] pub unsafe extern "C" fn fmi3GetFMUState(c: I, s: *mut Fmi3FmuState) -> Status { c2::get_fmu_state(Api::Fmi3, c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SetFMUState(c: I, s: Fmi3FmuState) -> Status { c2::set_fmu_state(Api::Fmi3, c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi3FreeFMUState(c: I, s: *mut Fmi3FmuState) -> Status { c2::free_fmu_state(Api::Fmi3, c, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SerializedFMUStateSize(c: I, s: Fmi3FmuState, size: *mut usize) -> Status { c2::serialized_fmu_state_size(Api::Fmi3, c, s, size) }
            #[no_mangle] pub unsafe extern "C" fn fmi3SerializeFMUState(c: I, s: Fmi3FmuState, bytes: *mut u8, size: usize) -> Status { c2::serialize_fmu_state(Api::Fmi3, c, s, bytes, size) }
            #[no_mangle] pub unsafe extern "C" fn fmi3DeserializeFMUState(c: I, bytes: *const u8, size: usize, s: *mut Fmi3FmuState) -> Status { c2::deserialize_fmu_state(Api::Fmi3, c, bytes, size, s) }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetDirectionalDerivative(c: I, u: Vr, nu: usize, k: Vr, nk: usize, seed: *const f64, ns: usize, sens: *mut f64, nsens: usize) -> Status { me::directional_derivative(Api::Fmi3, c, u, nu, k, nk, seed, ns, sens, nsens, "directional derivatives are not provided (providesDirectionalDerivatives=\"false\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi3GetAdjointDerivative(c: I, _u: Vr, _nu: usize, _k: Vr, _nk: usize, _seed: *const f64, _ns: usize, _sens: *mut f64, _nsens: usize) -> Status { c2::unsupported(Api::Fmi3, c, Call::GetAdjointDerivative, "adjoint derivatives are not provided (providesAdjointDerivatives=\"false\")") }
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
            #[no_mangle] pub unsafe extern "C" fn fmi3UpdateDiscreteStates(c: I, a: *mut bool, b: *mut bool, cc: *mut bool, d: *mut bool, e: *mut bool, t: *mut f64) -> Status { f3::update_discrete_states3(c, a, b, cc, d, e, t) }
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
            #[no_mangle] pub unsafe extern "C" fn fmi3GetOutputDerivatives(c: I, _vr: Vr, _n: usize, _o: *const i32, _v: *mut f64, _nv: usize) -> Status { c2::unsupported(Api::Fmi3, c, Call::GetRealOutputDerivatives, "output derivatives are not provided (maxOutputDerivativeOrder=\"0\")") }
            #[no_mangle] pub unsafe extern "C" fn fmi3DoStep(c: I, t: f64, h: f64, no_prior: bool, ev: *mut bool, term: *mut bool, early: *mut bool, last: *mut f64) -> Status { f3::do_step(c, t, h, no_prior, ev, term, early, last) }
            #[no_mangle] pub unsafe extern "C" fn fmi3ActivateModelPartition(c: I, _clock: Fmi3ValueReference, _t: f64) -> Status { f3::refused(c, Call::ActivateModelPartition) }
            /// Not FMI: the reason of the last call on the instance that did not return fmi3OK
            /// (logged or not, whatever the log categories; "" if none), its status into `*status`
            /// when `status` is not NULL; NULL for a NULL or foreign instance. Valid until the
            /// next call on the instance.
            #[no_mangle] pub unsafe extern "C" fn fivebar_fmi3_last_message(c: I, status: *mut c_int) -> *const c_char { c2::last_message(c, status) }
        }
    };
}

/// The fmi3Get/SetXXX functions of the types no variable has (one line each in the FMI 3.0 functions of [`export!`]).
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

//! The bodies of the FMI 2.0 functions that FMI 3.0 does not share (co-simulation and Model
//! Exchange): fmi2Instantiate, the getters and setters with FMI 2.0's C types, fmi2DoStep and
//! the status functions, fmi2NewDiscreteStates. The export macro ([`crate::export!`]) wraps each
//! in a `#[no_mangle] extern "C"` function; the shared bodies are [`super::common`]'s.
//!
//! # Safety
//! Every `unsafe fn` here has the contract of the FMI 2.0 function of the same name: pointer
//! arguments are NULL or valid for the given lengths, and an `fmi2Component` is used by one
//! thread at a time. NULL and foreign components are detected and refused.
#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_int, c_void, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use model_description::VarType;

use super::common::{
    check_instance_name, cstr, null_arg, panic_text, plain_calls, select_model, slice, unsupported, with_api,
    Component, ValuesArg,
};
use super::me::{select_me, update_discrete_states, with_me};
use crate::instance::{Erased, ModelEntry};
use crate::logger::{emit_raw, Callback, Logger};
use crate::state_table::{Api, Call};
use crate::types::*;

/// Runs `body` on the instance behind `c` if the state table allows `call` in its state,
/// catching panics (logged as fmi2Error). A call that returns fmi2Error (a refusal of the state
/// table, a bad argument, a failed computation, a caught panic) moves the instance to the error
/// state (FMI 3.0: Terminated). A NULL or foreign component returns fmi2Error (nothing to log to).
unsafe fn with<F>(c: Fmi2Component, call: Call, body: F) -> Status
where
    F: FnOnce(&mut dyn Erased) -> Status,
{
    with_checked(c, call, true, body)
}

/// [`with`], with the state-table check left to `body` when `check` is false (the fmi2SetXXX
/// functions, whose refusal names the variable that could not be set).
unsafe fn with_checked<F>(c: Fmi2Component, call: Call, check: bool, body: F) -> Status
where
    F: FnOnce(&mut dyn Erased) -> Status,
{
    with_api(Api::Fmi2, c, call, check, body)
}

pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate(
    models: &[ModelEntry],
    name: Fmi2String,
    fmu_type: c_int,
    guid: Fmi2String,
    _resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    const F: &str = "fmi2Instantiate";
    let r = catch_unwind(AssertUnwindSafe(|| -> Fmi2Component {
        if functions.is_null() {
            eprintln!("{F}: functions (fmi2CallbackFunctions*) is NULL; no instance created");
            return std::ptr::null_mut();
        }
        let f = &*functions;
        let instance_name = cstr(name);
        let iname = CString::new(instance_name.clone().unwrap_or_default()).unwrap_or_default();
        if f.logger.is_none() {
            eprintln!(
                "{F}: instance \"{}\": functions->logger is NULL; FMI 2.0 requires a logger callback; no instance created",
                iname.to_string_lossy()
            );
            return std::ptr::null_mut();
        }
        let fail = |msg: &str| -> Fmi2Component {
            emit_raw(
                Callback::Fmi2(f.logger),
                f.component_environment,
                &iname,
                Status::Error,
                "logStatusError",
                &format!("{F}: {msg}"),
            );
            std::ptr::null_mut()
        };
        let Some(instance_name) = instance_name else {
            return fail("instanceName is NULL");
        };
        if let Err(msg) = check_instance_name(&instance_name) {
            return fail(&msg);
        }
        let me = match fmi2_interface(fmu_type) {
            Ok(me) => me,
            Err(msg) => return fail(&msg),
        };
        let Some(guid) = cstr(guid) else {
            return fail("fmuGUID is NULL");
        };
        let entry = if me {
            select_me(models, &guid, "fmuGUID", "fmuType = fmi2CoSimulation")
                .map_err(|m| format!("fmuType = fmi2ModelExchange: {m}"))
        } else {
            select_model(models, &guid, "fmuGUID").map(|e| (e, e.create))
        };
        let (entry, create) = match entry {
            Ok(e) => e,
            Err(msg) => return fail(&msg),
        };
        let spec = (entry.spec)();
        let log = Logger::new(f.logger, f.component_environment, &instance_name, logging_on != 0);
        log.debug("logEvents", &format!("{F}: {} (GUID {})", spec.info.model_identifier, spec.guid));
        Component::into_raw(create(log, spec))
    }));
    match r {
        Ok(c) => c,
        Err(p) => {
            eprintln!("{F}: internal error (panic): {}", panic_text(p.as_ref()));
            std::ptr::null_mut()
        }
    }
}

/// An FMI 2.0 co-simulation instance of `entry` for an importer in this process: the instance
/// fmi2Instantiate creates, logging through `log` (e.g. a [`Callback::InProcess`] logger), to be
/// driven through the functions of this module (the bodies of the exported fmi2* functions) and
/// freed with [`super::common::free_instance`]. NULL if the model's table cannot be built (a panic, reported on
/// stderr).
pub fn instantiate_in_process(entry: &ModelEntry, log: Logger) -> Fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let spec = (entry.spec)();
        log.debug("logEvents", &format!("fmi2Instantiate: {} (GUID {})", spec.info.model_identifier, spec.guid));
        Component::into_raw((entry.create)(log, spec))
    }));
    match r {
        Ok(c) => c,
        Err(p) => {
            eprintln!("fmi2Instantiate: internal error (panic): {}", panic_text(p.as_ref()));
            std::ptr::null_mut()
        }
    }
}

pub unsafe fn setup_experiment(
    c: Fmi2Component,
    tol_def: Fmi2Boolean,
    tol: f64,
    start: f64,
    stop_def: Fmi2Boolean,
    stop: f64,
) -> Status {
    with(c, Call::SetupExperiment, |inst| {
        inst.setup_experiment((tol_def != 0).then_some(tol), start, (stop_def != 0).then_some(stop))
    })
}

plain_calls! { Api::Fmi2;
    enter_initialization_mode: EnterInitializationMode;
    exit_initialization_mode: ExitInitializationMode;
    terminate: Terminate;
    reset: Reset;
}

/// The body of every fmi2Get/SetXXX: the state table, no more value references than `ty` has
/// variables, the arrays; then `body`.
unsafe fn access<'v, A: ValuesArg + 'v>(
    c: Fmi2Component,
    call: Call,
    ty: VarType,
    vr: *const Fmi2ValueReference,
    n: usize,
    v: A,
    body: impl FnOnce(&mut dyn Erased, &[u32], A::View<'v>) -> Status,
) -> Status {
    with_checked(c, call, A::GET, |inst| {
        if let Err(s) = inst.check_count(call.name(), ty, n) {
            return s;
        }
        let Some(vr) = slice(vr, n) else { return null_arg(inst, call.name(), "vr") };
        let Some(v) = v.view(n) else { return null_arg(inst, call.name(), "value") };
        body(inst, vr, v)
    })
}

/// One line per fmi2Get/SetXXX: `function(state-table row, type, values argument) => layer call`.
macro_rules! accessors {
    ($($fname:ident($call:ident, $ty:ident, $arg:ty) => $method:ident;)*) => {$(
        pub unsafe fn $fname(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: $arg) -> Status {
            access(c, Call::$call, VarType::$ty, vr, n, v, |inst, vr, v| inst.$method(vr, v))
        }
    )*};
}

accessors! {
    get_real(GetReal, Real, *mut f64) => get_real;
    get_integer(GetInteger, Integer, *mut Fmi2Integer) => get_integer;
    get_boolean(GetBoolean, Boolean, *mut Fmi2Boolean) => get_boolean;
    get_string(GetString, String, *mut Fmi2String) => get_string;
    set_real(SetReal, Real, *const f64) => set_real;
    set_integer(SetInteger, Integer, *const Fmi2Integer) => set_integer;
    set_boolean(SetBoolean, Boolean, *const Fmi2Boolean) => set_boolean;
}

pub unsafe fn set_string(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2String) -> Status {
    access(c, Call::SetString, VarType::String, vr, n, v, |inst, vr, v| {
        let mut s = Vec::with_capacity(n);
        for (k, &p) in v.iter().enumerate() {
            match cstr(p) {
                Some(x) => s.push(x),
                None => {
                    let msg = format!("value[{k}] (valueReference {}) is NULL", vr[k]);
                    return inst.fail(Status::Error, Call::SetString.name(), &msg);
                }
            }
        }
        inst.set_string(vr, &s)
    })
}

pub unsafe fn do_step(c: Fmi2Component, t: f64, h: f64, _no_prior: Fmi2Boolean) -> Status {
    with(c, Call::DoStep, |inst| inst.do_step(t, h))
}

pub unsafe fn cancel_step(c: Fmi2Component) -> Status {
    unsupported(
        Api::Fmi2,
        c,
        Call::CancelStep,
        "steps are synchronous (canRunAsynchronuously=\"false\"), there is no step in progress to cancel",
    )
}

pub unsafe fn get_status(c: Fmi2Component, kind: c_int, v: *mut Status) -> Status {
    const F: &str = "fmi2GetStatus";
    with(c, Call::GetStatus, |inst| {
        if v.is_null() {
            return inst.fail(Status::Error, F, "argument value is NULL");
        }
        match StatusKind::of(kind) {
            Some(StatusKind::DoStepStatus) => {
                *v = inst.last_step_status();
                Status::Ok
            }
            Some(StatusKind::PendingStatus) => {
                inst.fail(Status::Discard, F, "fmi2PendingStatus: no asynchronous step is pending")
            }
            _ => inst.fail(Status::Discard, F, &format!("status kind {kind} is not defined for fmi2GetStatus")),
        }
    })
}

/// fmi2GetRealStatus and fmi2GetBooleanStatus: the one status kind `known` FMI 2.0 defines for
/// the type, read by `read`.
unsafe fn status_of<T>(
    c: Fmi2Component,
    call: Call,
    kind: c_int,
    v: *mut T,
    known: StatusKind,
    read: fn(&dyn Erased) -> T,
) -> Status {
    let f = call.name();
    with(c, call, |inst| {
        if v.is_null() {
            return inst.fail(Status::Error, f, "argument value is NULL");
        }
        if StatusKind::of(kind) != Some(known) {
            let msg = format!("status kind {kind} is not defined for {f} (only {})", known.name());
            return inst.fail(Status::Discard, f, &msg);
        }
        *v = read(inst);
        Status::Ok
    })
}

pub unsafe fn get_real_status(c: Fmi2Component, kind: c_int, v: *mut f64) -> Status {
    status_of(c, Call::GetRealStatus, kind, v, StatusKind::LastSuccessfulTime, |inst| inst.last_successful_time())
}

pub unsafe fn get_integer_status(c: Fmi2Component, kind: c_int, _v: *mut Fmi2Integer) -> Status {
    const F: &str = "fmi2GetIntegerStatus";
    with(c, Call::GetIntegerStatus, |inst| {
        inst.fail(Status::Discard, F, &format!("status kind {kind}: FMI 2.0 defines no integer status"))
    })
}

pub unsafe fn get_boolean_status(c: Fmi2Component, kind: c_int, v: *mut Fmi2Boolean) -> Status {
    let read = |inst: &dyn Erased| inst.terminated_requested() as Fmi2Boolean;
    status_of(c, Call::GetBooleanStatus, kind, v, StatusKind::Terminated, read)
}

pub unsafe fn get_string_status(c: Fmi2Component, kind: c_int, _v: *mut Fmi2String) -> Status {
    const F: &str = "fmi2GetStringStatus";
    with(c, Call::GetStringStatus, |inst| {
        inst.fail(
            Status::Discard,
            F,
            &format!("status kind {kind}: no asynchronous step is pending, there is no string status"),
        )
    })
}

/// The fmi2EventInfo struct of fmi2NewDiscreteStates.
#[repr(C)]
pub struct Fmi2EventInfo {
    pub new_discrete_states_needed: Fmi2Boolean,
    pub terminate_simulation: Fmi2Boolean,
    pub nominals_of_continuous_states_changed: Fmi2Boolean,
    pub values_of_continuous_states_changed: Fmi2Boolean,
    pub next_event_time_defined: Fmi2Boolean,
    pub next_event_time: f64,
}

pub unsafe fn new_discrete_states2(c: *mut c_void, info: *mut Fmi2EventInfo) -> Status {
    if info.is_null() {
        return with_me(Api::Fmi2, c, Call::UpdateDiscreteStates, |me| {
            me.fail(Status::Error, "fmi2NewDiscreteStates", "argument fmi2EventInfo* is NULL")
        });
    }
    update_discrete_states(Api::Fmi2, c, |e| {
        *info = Fmi2EventInfo {
            new_discrete_states_needed: e.new_discrete_states_needed as Fmi2Boolean,
            terminate_simulation: e.terminate_simulation as Fmi2Boolean,
            nominals_of_continuous_states_changed: e.nominals_changed as Fmi2Boolean,
            values_of_continuous_states_changed: e.values_changed as Fmi2Boolean,
            next_event_time_defined: e.next_event_time.is_some() as Fmi2Boolean,
            next_event_time: e.next_event_time.unwrap_or(0.0),
        }
    })
}

/// Whether fmi2Instantiate's fmuType asks for Model Exchange (0) or co-simulation (1); `Err`
/// names a value that is neither.
pub fn fmi2_interface(fmu_type: c_int) -> Result<bool, String> {
    match fmu_type {
        crate::types::FMI2_MODEL_EXCHANGE => Ok(true),
        crate::types::FMI2_CO_SIMULATION => Ok(false),
        t => Err(format!("fmuType = {t} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)")),
    }
}

//! The bodies of the exported fmi2* functions: pointer checks, `catch_unwind`, dispatch to the
//! type-erased instance. [`crate::export_fmi2!`] wraps each in a `#[no_mangle] extern "C"` function.
//!
//! # Safety
//! Every `unsafe fn` here has the contract of the FMI 2.0 function of the same name: pointer
//! arguments are NULL or valid for the given lengths, and an `fmi2Component` is used by one
//! thread at a time. NULL and foreign components are detected and refused.
#![allow(clippy::missing_safety_doc)]

use std::any::Any;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::OnceLock;

use crate::instance::{Erased, ModelEntry};
use crate::logger::{emit_raw, Callback, Logger};
use crate::state_table::{Api, Call};
use crate::types::*;
use crate::ModelSpec;
use model_description::VarType;

const COMPONENT_MAGIC: u64 = 0x4642_4d55_3230_4332; // "FBMU20C2"

/// What an fmi2Component (and an fmi3Instance) points to.
#[repr(C)]
pub(crate) struct Component {
    pub(crate) magic: u64,
    pub(crate) inner: Box<dyn Erased>,
}

impl Component {
    /// A new instance behind a C pointer, freed by [`free_instance`].
    pub(crate) fn into_raw(inner: Box<dyn Erased>) -> *mut c_void {
        Box::into_raw(Box::new(Component { magic: COMPONENT_MAGIC, inner })) as *mut c_void
    }
}

pub(crate) fn panic_text(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

pub(crate) unsafe fn component<'a>(c: Fmi2Component) -> Option<&'a mut Component> {
    if c.is_null() {
        return None;
    }
    let comp = &mut *(c as *mut Component);
    if comp.magic != COMPONENT_MAGIC {
        return None;
    }
    Some(comp)
}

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

/// [`with_checked`] for the functions of `api` (the name in the messages without an instance).
pub(crate) unsafe fn with_api<F>(api: Api, c: *mut c_void, call: Call, check: bool, body: F) -> Status
where
    F: FnOnce(&mut dyn Erased) -> Status,
{
    with_api_as(api, c, call, call.name_in(api), check, body)
}

/// [`with_api`] for `function`, one of several functions sharing the row `call` (the messages
/// name `function`).
pub(crate) unsafe fn with_api_as<F>(
    api: Api,
    c: *mut c_void,
    call: Call,
    function: &str,
    check: bool,
    body: F,
) -> Status
where
    F: FnOnce(&mut dyn Erased) -> Status,
{
    let Some(comp) = component(c) else {
        let what = if api == Api::Fmi2 { "fmi2Component" } else { "fmi3Instance" };
        eprintln!("{function}: the {what} is NULL or not an instance of this FMU");
        return Status::Error;
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let inst = comp.inner.as_mut();
        inst.logger().begin_call();
        let status = match check.then(|| inst.check_call_as(call, function)) {
            Some(Err(s)) => s,
            _ => body(inst),
        };
        end_call(inst, function, status);
        status
    }));
    match r {
        Ok(s) => s,
        Err(p) => {
            let msg = panic_text(p.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(|| {
                comp.inner.logger().log(Status::Error, &format!("{function}: internal error (panic): {msg}"));
                end_call(comp.inner.as_mut(), function, Status::Error);
            }));
            Status::Error
        }
    }
}

/// After a call of `function` that returns `status`: an error ends the instance (FMI 2.0 section
/// 2.1.3, the error state; FMI 3.0 section 2.3.1, Terminated), and the reason of a non-OK status
/// becomes the instance's last message.
fn end_call(inst: &mut dyn Erased, function: &str, status: Status) {
    if status >= Status::Error {
        inst.poison();
    }
    inst.logger().end_call(function, status);
}

/// `fivebar_fmi2_last_message` / `fivebar_fmi3_last_message`: the reason of the last call on the
/// instance behind `c` that did not return OK, and its status into `*status` (if not NULL).
pub unsafe fn last_message(c: *mut c_void, status: *mut c_int) -> *const c_char {
    let Some(comp) = component(c) else { return std::ptr::null() };
    let r = catch_unwind(AssertUnwindSafe(|| {
        let (st, msg) = comp.inner.logger().last_message();
        if !status.is_null() {
            *status = st as c_int;
        }
        msg
    }));
    r.unwrap_or(std::ptr::null())
}

pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

pub(crate) fn null_arg(inst: &dyn Erased, function: &str, what: &str) -> Status {
    inst.fail(Status::Error, function, &format!("argument {what} is NULL while its length is > 0"))
}

pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

pub(crate) unsafe fn cstr(p: Fmi2String) -> Option<String> {
    if p.is_null() {
        None
    } else {
        Some(CStr::from_ptr(p).to_string_lossy().into_owned())
    }
}

/// The file name (without extension) of the shared library this code is in: the FMU's
/// modelIdentifier when loaded from an FMU.
pub fn own_library_stem() -> Option<String> {
    #[cfg(unix)]
    unsafe {
        let mut info: libc::Dl_info = std::mem::zeroed();
        let addr = own_library_stem as *const c_void;
        if libc::dladdr(addr, &mut info) != 0 && !info.dli_fname.is_null() {
            let path = CStr::from_ptr(info.dli_fname).to_string_lossy().into_owned();
            let file = path.rsplit('/').next().unwrap_or(&path).to_string();
            return Some(file.split('.').next().unwrap_or(&file).to_string());
        }
    }
    None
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
        let me = match crate::me_ffi::fmi2_interface(fmu_type) {
            Ok(me) => me,
            Err(msg) => return fail(&msg),
        };
        let Some(guid) = cstr(guid) else {
            return fail("fmuGUID is NULL");
        };
        let entry = if me {
            crate::me_ffi::select_me(models, &guid, "fmuGUID", "fmuType = fmi2CoSimulation")
                .map_err(|m| format!("fmuType = fmi2ModelExchange: {m}"))
        } else {
            select_model(models, &guid, "fmuGUID")
        };
        let entry = match entry {
            Ok(e) => e,
            Err(msg) => return fail(&msg),
        };
        let spec = (entry.spec)();
        let log = Logger::new(f.logger, f.component_environment, &instance_name, logging_on != 0);
        log.debug("logEvents", &format!("{F}: {} (GUID {})", spec.info.model_identifier, spec.guid));
        let inner = if me { (entry.create_me)(log, spec) } else { (entry.create)(log, spec) };
        Component::into_raw(inner)
    }));
    match r {
        Ok(c) => c,
        Err(p) => {
            eprintln!("{F}: internal error (panic): {}", panic_text(p.as_ref()));
            std::ptr::null_mut()
        }
    }
}

/// `instanceName` "must be non-empty (in other words, must have at least one character that is no
/// white space)" (FMI 2.0 section 2.1.5; FMI 3.0 section 2.3.1 alike).
pub(crate) fn check_instance_name(name: &str) -> Result<(), String> {
    if name.trim().is_empty() {
        return Err(format!(
            "instanceName = \"{name}\" is empty or only white space; it must have at least one character that is not white space"
        ));
    }
    Ok(())
}

/// An FMI 2.0 co-simulation instance of `entry` for an importer in this process: the instance
/// fmi2Instantiate creates, logging through `log` (e.g. a [`Callback::InProcess`] logger), to be
/// driven through the functions of this module (the bodies of the exported fmi2* functions) and
/// freed with [`free_instance`]. NULL if the model's table cannot be built (a panic, reported on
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

/// The model of `models` whose GUID is `guid` (`what` names the argument in messages: fmuGUID,
/// instantiationToken), or why there is none.
pub(crate) fn select_model<'a>(models: &'a [ModelEntry], guid: &str, what: &str) -> Result<&'a ModelEntry, String> {
    // Loaded as <modelIdentifier>.so (from an FMU), the binary instantiates that model only;
    // loaded under another name (the cargo build's lib*.so) it serves all of its models.
    let stem = own_library_stem();
    let own = models.iter().find(|m| Some((m.spec)().info.model_identifier) == stem.as_deref());
    if let (Some(own), Some(other)) = (own, models.iter().find(|m| (m.spec)().guid == guid)) {
        let (o, x) = ((own.spec)(), (other.spec)());
        if o.guid != x.guid {
            return Err(format!(
                "{what} {guid} is the GUID of {}, but this binary was loaded as {} and instantiates only {} (GUID {}); use the {}.fmu",
                x.info.model_identifier, o.info.model_identifier, o.info.model_identifier, o.guid, x.info.model_identifier
            ));
        }
    }
    let Some(entry) = models.iter().find(|m| (m.spec)().guid == guid) else {
        let expected: Vec<String> =
            match models.iter().find(|m| Some((m.spec)().info.model_identifier) == stem.as_deref()) {
                Some(m) => vec![format!("{} expects GUID {}", (m.spec)().info.model_identifier, (m.spec)().guid)],
                None => models
                    .iter()
                    .map(|m| format!("{}: {}", (m.spec)().info.model_identifier, (m.spec)().guid))
                    .collect(),
            };
        return Err(format!(
            "{what} {guid} does not match this binary ({}); the modelDescription.xml and the binary come from different builds",
            expected.join("; ")
        ));
    };
    Ok(entry)
}

pub unsafe fn free_instance(c: Fmi2Component) {
    if component(c).is_none() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let comp = c as *mut Component;
        (*comp).magic = 0;
        drop(Box::from_raw(comp));
    }));
}

pub unsafe fn set_debug_logging(c: Fmi2Component, on: Fmi2Boolean, n: usize, cats: *const Fmi2String) -> Status {
    set_debug_logging_in(Api::Fmi2, c, on != 0, n, cats)
}

/// The body of the function of `api`.
pub(crate) unsafe fn set_debug_logging_in(
    api: Api,
    c: *mut c_void,
    on: bool,
    n: usize,
    cats: *const Fmi2String,
) -> Status {
    let f = Call::SetDebugLogging.name_in(api);
    with_api(api, c, Call::SetDebugLogging, true, |inst| {
        if let Err(s) = inst.check_len(f, "nCategories", n) {
            return s;
        }
        let Some(cats) = slice(cats, n) else { return null_arg(inst, f, "categories") };
        // Each category once (a category may be named repeatedly): no more than the six names
        // are kept, whatever the count.
        let mut names: Vec<String> = Vec::new();
        for (k, &p) in cats.iter().enumerate() {
            if p.is_null() {
                return inst.fail(Status::Error, f, &format!("categories[{k}] is NULL"));
            }
            let name = CStr::from_ptr(p).to_string_lossy();
            if let Err(e) = crate::logger::category_index(&name) {
                return inst.fail(Status::Error, f, &e);
            }
            if !names.iter().any(|x| *x == name) {
                names.push(name.into_owned());
            }
        }
        inst.set_debug_logging(on, &names)
    })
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

/// The functions that are the same call of the instance in FMI 2.0 and 3.0 (`api`): one line
/// each, `function: state-table row`.
macro_rules! plain_calls {
    ($api:expr; $($fname:ident: $call:ident;)*) => {$(
        pub unsafe fn $fname(c: *mut std::ffi::c_void) -> Status {
            $crate::ffi::with_api($api, c, Call::$call, true, |inst| inst.$fname())
        }
    )*};
}
pub(crate) use plain_calls;

plain_calls! { Api::Fmi2;
    enter_initialization_mode: EnterInitializationMode;
    exit_initialization_mode: ExitInitializationMode;
    terminate: Terminate;
    reset: Reset;
}

/// The values argument of a get (`*mut T`, written) or of a set (`*const T`, read).
pub(crate) trait ValuesArg: Copy {
    type View<'a>
    where
        Self: 'a;
    /// A get is checked against the state table first; a set leaves that to the layer, whose
    /// refusal names the variable that could not be set.
    const GET: bool;
    /// The `n` values, `None` for a NULL pointer with `n > 0`.
    unsafe fn view<'a>(self, n: usize) -> Option<Self::View<'a>>;
}

impl<T> ValuesArg for *mut T {
    type View<'a>
        = &'a mut [T]
    where
        T: 'a;
    const GET: bool = true;
    unsafe fn view<'a>(self, n: usize) -> Option<&'a mut [T]> {
        slice_mut(self, n)
    }
}

impl<T> ValuesArg for *const T {
    type View<'a>
        = &'a [T]
    where
        T: 'a;
    const GET: bool = false;
    unsafe fn view<'a>(self, n: usize) -> Option<&'a [T]> {
        slice(self, n)
    }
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

pub unsafe fn get_fmu_state(c: Fmi2Component, s: *mut Fmi2FmuState) -> Status {
    get_fmu_state_in(Api::Fmi2, c, s)
}

/// The body of the function of `api`.
pub(crate) unsafe fn get_fmu_state_in(api: Api, c: *mut c_void, s: *mut Fmi2FmuState) -> Status {
    state_arg_in(api, c, Call::GetFmuState, s, |inst, s| inst.get_fmu_state(s))
}

/// GetFMUstate, FreeFMUstate and DeSerializeFMUstate of `api`: `body` on the state behind the
/// non-NULL `s`.
unsafe fn state_arg_in(
    api: Api,
    c: *mut c_void,
    call: Call,
    s: *mut Fmi2FmuState,
    body: impl FnOnce(&mut dyn Erased, &mut Fmi2FmuState) -> Status,
) -> Status {
    let f = call.name_in(api);
    with_api(api, c, call, true, |inst| {
        if s.is_null() {
            return inst.fail(Status::Error, f, "argument FMUstate is NULL");
        }
        body(inst, &mut *s)
    })
}

pub unsafe fn set_fmu_state(c: Fmi2Component, s: Fmi2FmuState) -> Status {
    set_fmu_state_in(Api::Fmi2, c, s)
}

/// The body of the function of `api`.
pub(crate) unsafe fn set_fmu_state_in(api: Api, c: *mut c_void, s: Fmi2FmuState) -> Status {
    with_api(api, c, Call::SetFmuState, true, |inst| inst.set_fmu_state(s))
}

pub unsafe fn free_fmu_state(c: Fmi2Component, s: *mut Fmi2FmuState) -> Status {
    free_fmu_state_in(Api::Fmi2, c, s)
}

/// The body of the function of `api`.
pub(crate) unsafe fn free_fmu_state_in(api: Api, c: *mut c_void, s: *mut Fmi2FmuState) -> Status {
    state_arg_in(api, c, Call::FreeFmuState, s, |inst, s| inst.free_fmu_state(s))
}

pub unsafe fn serialized_fmu_state_size(c: Fmi2Component, s: Fmi2FmuState, size: *mut usize) -> Status {
    serialized_fmu_state_size_in(Api::Fmi2, c, s, size)
}

/// The body of the function of `api`.
pub(crate) unsafe fn serialized_fmu_state_size_in(
    api: Api,
    c: *mut c_void,
    s: Fmi2FmuState,
    size: *mut usize,
) -> Status {
    let f = Call::SerializedFmuStateSize.name_in(api);
    with_api(api, c, Call::SerializedFmuStateSize, true, |inst| {
        if size.is_null() {
            return inst.fail(Status::Error, f, "argument size is NULL");
        }
        match inst.serialized_size(s) {
            Ok(n) => {
                *size = n;
                Status::Ok
            }
            Err(st) => st,
        }
    })
}

pub unsafe fn serialize_fmu_state(c: Fmi2Component, s: Fmi2FmuState, bytes: *mut Fmi2Byte, size: usize) -> Status {
    serialize_fmu_state_in(Api::Fmi2, c, s, bytes as *mut u8, size)
}

/// The body of the function of `api`.
pub(crate) unsafe fn serialize_fmu_state_in(
    api: Api,
    c: *mut c_void,
    s: Fmi2FmuState,
    bytes: *mut u8,
    size: usize,
) -> Status {
    let f = Call::SerializeFmuState.name_in(api);
    with_api(api, c, Call::SerializeFmuState, true, |inst| {
        let Some(out) = slice_mut(bytes, size) else { return null_arg(inst, f, "serializedState") };
        inst.serialize(s, out)
    })
}

pub unsafe fn deserialize_fmu_state(
    c: Fmi2Component,
    bytes: *const Fmi2Byte,
    size: usize,
    s: *mut Fmi2FmuState,
) -> Status {
    deserialize_fmu_state_in(Api::Fmi2, c, bytes as *const u8, size, s)
}

/// The body of the function of `api`.
pub(crate) unsafe fn deserialize_fmu_state_in(
    api: Api,
    c: *mut c_void,
    bytes: *const u8,
    size: usize,
    s: *mut Fmi2FmuState,
) -> Status {
    let f = Call::DeSerializeFmuState.name_in(api);
    state_arg_in(api, c, Call::DeSerializeFmuState, s, |inst, s| match slice(bytes, size) {
        Some(b) => inst.deserialize(b, s),
        None => null_arg(inst, f, "serializedState"),
    })
}

/// A function this FMU does not provide: fmi2Error with the reason (or the state-table refusal).
pub unsafe fn unsupported(c: Fmi2Component, call: Call, why: &str) -> Status {
    unsupported_in(Api::Fmi2, c, call, why)
}

/// [`unsupported`] for the functions of `api`.
pub(crate) unsafe fn unsupported_in(api: Api, c: *mut c_void, call: Call, why: &str) -> Status {
    with_api(api, c, call, true, |inst| inst.fail(Status::Error, call.name_in(api), &format!("not supported: {why}")))
}

pub unsafe fn do_step(c: Fmi2Component, t: f64, h: f64, _no_prior: Fmi2Boolean) -> Status {
    with(c, Call::DoStep, |inst| inst.do_step(t, h))
}

pub unsafe fn cancel_step(c: Fmi2Component) -> Status {
    unsupported(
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

/// Number of models (for `fivebar_fmi2_model_count`).
pub fn model_count(models: &[ModelEntry]) -> c_int {
    models.len() as c_int
}

/// Texts of the models served by this library (for `fivebar_fmi2_model_text`): 0 the model
/// identifier, 1 the GUID, 2 modelDescription.xml, 3 documentation HTML, 4 the Markdown variable
/// table.
pub fn model_text(models: &[ModelEntry], index: c_int, what: c_int) -> *const c_char {
    static TEXTS: OnceLock<Vec<Vec<CString>>> = OnceLock::new();
    model_text_of(&TEXTS, models, index, what, |s| {
        let xml = s.info.to_xml().unwrap_or_else(|e| format!("<!-- {e} -->"));
        vec![s.info.model_identifier.to_string(), s.guid.clone(), xml, s.info.to_html(), s.info.to_markdown()]
    })
}

/// Text `what` of model `index`, from the texts `texts` makes of each model, made once into
/// `cache` (the functions fivebar_fmi2_model_text, fivebar_fmi3_model_text); NULL if out of range.
pub(crate) fn model_text_of(
    cache: &'static OnceLock<Vec<Vec<CString>>>,
    models: &[ModelEntry],
    index: c_int,
    what: c_int,
    texts: fn(&ModelSpec) -> Vec<String>,
) -> *const c_char {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let all = cache.get_or_init(|| {
            let c = |x: String| CString::new(x.replace('\0', "")).unwrap_or_default();
            models.iter().map(|m| texts((m.spec)()).into_iter().map(c).collect()).collect()
        });
        let text = usize::try_from(index).ok().and_then(|i| all.get(i)).zip(usize::try_from(what).ok());
        text.and_then(|(t, w)| t.get(w)).map_or(std::ptr::null(), |c| c.as_ptr())
    }));
    r.unwrap_or(std::ptr::null())
}

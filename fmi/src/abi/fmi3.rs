//! The bodies of the exported fmi3* functions (FMI 3.0 co-simulation): the same instances, state
//! table, checks, FMU states and logging as FMI 2.0, reached through the FMI 3.0 signatures.
//! [`crate::export!`] wraps each in a `#[no_mangle] extern "C"` function.
//!
//! What differs from FMI 2.0 is only the interface:
//! * one value-reference space ([`model_description::fmi3`]): a Float64 value reference is the
//!   Real one, the others are translated (and their FMI 3.0 type checked) before the instance sees
//!   them; `time` (the independent variable) can be read;
//! * the enumerations (`formulation`, `task`) are read and written as Int64;
//! * fmi3EnterInitializationMode carries fmi2SetupExperiment's arguments;
//! * fmi3DoStep reports eventHandlingNeeded, terminateSimulation, earlyReturn and
//!   lastSuccessfulTime through pointers instead of fmi2GetStatus;
//! * the logger is fmi3LogMessageCallback with the instanceEnvironment of fmi3Instantiate*;
//! * the functions of configuration mode and clocks are refused by the state table with the
//!   reason; those of Model Exchange are [`super::me`]'s, shared with FMI 2.0.
//!
//! # Safety
//! Every `unsafe fn` here has the contract of the FMI 3.0 function of the same name: pointer
//! arguments are NULL or valid for the given lengths, and an `fmi3Instance` is used by one thread
//! at a time. NULL and foreign instances are detected and refused.
#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::borrow::Cow;
use std::convert::identity;
use std::ffi::{c_char, c_void, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use model_description::fmi3::{self as map, Fmi3Type};

use super::common::{
    check_instance_name, cstr, null_arg, panic_text, plain_calls, select_model, slice, with_api, with_api_as,
    Component, ValuesArg,
};
use super::me::{select_me, update_discrete_states, with_me};
use crate::instance::{Erased, ModelEntry};
use crate::logger::{emit_raw, Callback, Logger};
use crate::state_table::{Api, Call};
use crate::types::fmi3::*;
use crate::types::Status;

const API: Api = Api::Fmi3;

unsafe fn with<F>(c: Fmi3Instance, call: Call, body: F) -> Status
where
    F: FnOnce(&mut dyn Erased) -> Status,
{
    with_api(API, c, call, true, body)
}

pub fn get_version() -> *const c_char {
    c"3.0".as_ptr()
}

pub unsafe fn instantiate_co_simulation(
    models: &[ModelEntry],
    name: Fmi3String,
    token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    _early_return_allowed: Fmi3Boolean,
    _required_intermediate: *const Fmi3ValueReference,
    n_required_intermediate: usize,
    env: Fmi3InstanceEnvironment,
    log_message: Fmi3LogMessageCallback,
    _intermediate_update: Fmi3IntermediateUpdateCallback,
) -> Fmi3Instance {
    const F: &str = "fmi3InstantiateCoSimulation";
    let r = catch_unwind(AssertUnwindSafe(|| -> Fmi3Instance {
        let instance_name = cstr(name);
        let iname = CString::new(instance_name.clone().unwrap_or_default()).unwrap_or_default();
        let fail = |msg: &str| -> Fmi3Instance {
            emit_raw(Callback::Fmi3(log_message), env, &iname, Status::Error, "logStatusError", &format!("{F}: {msg}"));
            std::ptr::null_mut()
        };
        let Some(instance_name) = instance_name else {
            return fail("instanceName is NULL");
        };
        if let Err(msg) = check_instance_name(&instance_name) {
            return fail(&msg);
        }
        let Some(token) = cstr(token) else {
            return fail("instantiationToken is NULL");
        };
        if event_mode_used {
            return fail(
                "eventModeUsed = true, but this FMU has no event mode (hasEventMode=\"false\"); instantiate with eventModeUsed = false",
            );
        }
        if n_required_intermediate > 0 {
            return fail(&format!(
                "nRequiredIntermediateVariables = {n_required_intermediate}, but this FMU provides no intermediate update (providesIntermediateUpdate=\"false\"); pass 0"
            ));
        }
        let entry = match select_model(models, &token, "instantiationToken") {
            Ok(e) => e,
            Err(msg) => return fail(&msg),
        };
        let spec = (entry.spec)();
        let log = Logger::with_callback(Callback::Fmi3(log_message), env, &instance_name, logging_on);
        log.debug("logEvents", &format!("{F}: {} (instantiationToken {})", spec.info.model_identifier, spec.guid));
        Component::into_raw((entry.create)(log, spec))
    }));
    r.unwrap_or_else(|p| {
        eprintln!("{F}: internal error (panic): {}", panic_text(p.as_ref()));
        std::ptr::null_mut()
    })
}

/// fmi3InstantiateScheduledExecution: refused with the reason (no model of this layer has
/// Scheduled Execution; Model Exchange is [`instantiate_model_exchange3`]).
pub unsafe fn instantiate_refused(
    function: &str,
    interface: &str,
    name: Fmi3String,
    env: Fmi3InstanceEnvironment,
    log_message: Fmi3LogMessageCallback,
) -> Fmi3Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let iname = CString::new(cstr(name).unwrap_or_default()).unwrap_or_default();
        emit_raw(
            Callback::Fmi3(log_message),
            env,
            &iname,
            Status::Error,
            "logStatusError",
            &format!(
                "{function}: this FMU implements Co-Simulation only (its modelDescription.xml has no <{interface}>); use fmi3InstantiateCoSimulation"
            ),
        );
    }));
    std::ptr::null_mut()
}

pub unsafe fn enter_initialization_mode(
    c: Fmi3Instance,
    tol_def: Fmi3Boolean,
    tol: f64,
    start: f64,
    stop_def: Fmi3Boolean,
    stop: f64,
) -> Status {
    with(c, Call::EnterInitializationMode, |inst| {
        let st = inst.setup_experiment(tol_def.then_some(tol), start, stop_def.then_some(stop));
        if st != Status::Ok {
            return st;
        }
        inst.enter_initialization_mode()
    })
}

plain_calls! { API;
    exit_initialization_mode: ExitInitializationMode;
    terminate: Terminate;
    reset: Reset;
}

/// A function of a capability these FMUs do not have: refused by the state table where the
/// standard does not allow it, and with the missing capability where it does.
pub unsafe fn refused(c: Fmi3Instance, call: Call) -> Status {
    refused_as(c, call, call.name_in(API))
}

/// Why these FMUs do not provide `call` (in the states where the standard allows it).
fn missing_capability(call: Call) -> &'static str {
    match call {
        Call::EnterConfigurationMode | Call::ExitConfigurationMode => {
            "the FMU has no structural parameters, and then fmi3EnterConfigurationMode must not be called"
        }
        Call::GetInterval | Call::ClockIntervals | Call::ActivateModelPartition => "the FMU has no clocks",
        Call::EvaluateDiscreteStates => "the FMU has no discrete states (providesEvaluateDiscreteStates=\"false\")",
        Call::EnterStepMode => "the FMU has no event mode (hasEventMode=\"false\")",
        _ => "not provided by this FMU",
    }
}

/// [`refused`] for `function`, one of several functions sharing the row `call`: the refusal
/// names `function`.
pub unsafe fn refused_as(c: Fmi3Instance, call: Call, function: &str) -> Status {
    with_api(API, c, call, false, |inst| {
        let (interface, state) = (inst.interface(), inst.state());
        if call.allowed(API, interface, state) {
            return inst.fail(Status::Error, function, &format!("not supported: {}", missing_capability(call)));
        }
        let msg = call.refusal_for(API, interface, state);
        let msg = msg.replacen(call.name_in(API), function, 1);
        inst.logger().log(Status::Error, &msg);
        Status::Error
    })
}

/// A buffer of `n` elements for the translation of a call's arrays, or the error that the memory
/// is not there (never an abort of the importer's process).
pub(crate) fn buffer<T: Clone>(inst: &dyn Erased, function: &str, n: usize, fill: T) -> Result<Vec<T>, Status> {
    let mut v = Vec::new();
    if v.try_reserve_exact(n).is_err() {
        return Err(inst.fail(
            Status::Error,
            function,
            &format!("cannot allocate the {n} elements this call needs; split the call"),
        ));
    }
    v.resize(n, fill);
    Ok(v)
}

/// fmi3Get/SetXXX of a type no variable of these FMUs has. The count is checked first, as in
/// every get and set: a slice of more elements than fit the address space is undefined behaviour.
pub unsafe fn no_such_type(c: Fmi3Instance, call: Call, function: &str, ty: &str, vr: *const u32, n: usize) -> Status {
    with_api_as(API, c, call, function, true, |inst| {
        if let Err(s) = inst.check_len(function, "nValueReferences", n) {
            return s;
        }
        let Some(vr) = slice(vr, n) else { return null_arg(inst, function, "valueReferences") };
        match vr.first() {
            None => Status::Ok,
            Some(r) => inst.fail(
                Status::Error,
                function,
                &format!(
                    "valueReference {r} is not a {ty} variable of {}: it has no {ty} variables (its variables are Float64, Enumeration and Boolean; see modelDescription.xml)",
                    inst.spec().info.model_identifier
                ),
            ),
        }
    })
}

/// The layer's per-type value references of the FMI 3.0 ones of type `want`; `None` after logging
/// the first that is of another type or of no variable (the call then returns fmi3Error). With
/// `time`, the independent variable `time` is accepted and left out (a Float64 get reads it from
/// the instance). A Float64 value reference is the Real one: below the Integer block, `vr` is
/// returned as it is and the layer checks it.
fn translate<'a>(
    inst: &dyn Erased,
    function: &str,
    want: Fmi3Type,
    time: bool,
    vr: &'a [u32],
) -> Option<Cow<'a, [u32]>> {
    if want == Fmi3Type::Float64 && vr.iter().all(|&r| r < map::INTEGER_BASE) {
        return Some(Cow::Borrowed(vr));
    }
    let info = &inst.spec().info;
    let mut out = buffer(inst, function, vr.len(), 0u32).ok()?;
    out.clear();
    for &r in vr {
        match map::variable(info, r) {
            Some(v) if map::type_of(v) == want => out.push(v.vr),
            None if time && r == map::TIME_VR => {}
            found => {
                let what = match found {
                    Some(v) => format!("the {} variable {}", map::type_of(v).as_str(), v.name),
                    None if r == map::TIME_VR => "the independent variable time (read-only)".to_string(),
                    None => "no variable".to_string(),
                };
                inst.fail(
                    Status::Error,
                    function,
                    &format!(
                        "valueReference {r} is {what} of {}, not of type {}; the {} value references are listed in modelDescription.xml",
                        info.model_identifier,
                        want.as_str(),
                        want.as_str()
                    ),
                );
                return None;
            }
        }
    }
    Some(Cow::Owned(out))
}

/// nValues must equal nValueReferences: every variable of these FMUs is a scalar.
fn check_scalar(inst: &dyn Erased, function: &str, nvr: usize, nvalues: usize) -> Result<(), Status> {
    if nvr == nvalues {
        return Ok(());
    }
    Err(inst.fail(
        Status::Error,
        function,
        &format!("nValues = {nvalues} differs from nValueReferences = {nvr}: every variable of this FMU is a scalar"),
    ))
}

/// An FMI 3.0 type of the variables of these FMUs, as the C type of its values: the variables it
/// reaches, the state-table rows of its get and set, and how its values pass to and from the
/// layer's per-type calls. [`get`] and [`set`] serve every type; each is one line of
/// `value_types!`.
pub trait Value3: Copy {
    const TYPE: Fmi3Type;
    const GET: Call;
    const SET: Call;
    /// `time` as a value of this type, for the one type it can be read as (Float64).
    const TIME: Option<fn(f64) -> Self>;
    /// The element an fmi3SetXXX reads: the type itself, except Boolean, read as bytes (any
    /// non-zero byte is true: a C bool holding another value is not undefined behaviour here).
    type In: Copy;
    /// What the layer's set takes (Real f64; Integer, enumeration and Boolean i32; String).
    type Layer;
    /// Reads the layer's variables `vr` (per-type value references) into `out`.
    fn read(inst: &mut dyn Erased, call: Call, vr: &[u32], out: &mut [Self]) -> Status;
    /// Sets the layer's variables `vr` to `v`.
    fn write(inst: &mut dyn Erased, call: Call, vr: &[u32], v: &[Self::Layer]) -> Status;
    /// The value as the layer takes it, or what is wrong with it.
    unsafe fn to_layer(x: Self::In) -> Result<Self::Layer, String>;
}

/// Reads the layer's i32 values into `out` through `conv` (the types the layer stores as i32).
fn read_i32<T>(
    inst: &mut dyn Erased,
    call: Call,
    out: &mut [T],
    read: impl FnOnce(&mut dyn Erased, &mut [i32]) -> Status,
    conv: fn(i32) -> T,
) -> Status {
    let mut vals = match buffer(inst, call.name_in(API), out.len(), 0i32) {
        Ok(v) => v,
        Err(s) => return s,
    };
    let st = read(inst, &mut vals);
    if st <= Status::Warning {
        for (o, x) in out.iter_mut().zip(vals) {
            *o = conv(x);
        }
    }
    st
}

/// One line per FMI 3.0 type: `C type: FMI 3.0 type, get/set rows, time, set element => layer
/// type, read, write, to_layer`.
macro_rules! value_types {
    ($($t:ty: $ty:ident, $get:ident/$set:ident, $time:expr, $in:ty => $layer:ty,
       |$i:ident, $c:tt, $vr:ident, $o:ident| $read:expr, |$v:ident| $write:expr, |$x:ident| $to:expr;)*) => {$(
        impl Value3 for $t {
            const TYPE: Fmi3Type = Fmi3Type::$ty;
            const GET: Call = Call::$get;
            const SET: Call = Call::$set;
            const TIME: Option<fn(f64) -> Self> = $time;
            type In = $in;
            type Layer = $layer;
            fn read($i: &mut dyn Erased, $c: Call, $vr: &[u32], $o: &mut [Self]) -> Status {
                $read
            }
            fn write($i: &mut dyn Erased, $c: Call, $vr: &[u32], $v: &[$layer]) -> Status {
                $write
            }
            unsafe fn to_layer($x: $in) -> Result<$layer, String> {
                $to
            }
        }
    )*};
}

value_types! {
    f64: Float64, GetReal/SetReal, Some(identity), f64 => f64,
        |i, _, vr, o| i.get_real(vr, o), |v| i.set_real(vr, v), |x| Ok(x);
    i32: Int32, GetInteger/SetInteger, None, i32 => i32,
        |i, c, vr, o| i.get_integer_as(c, vr, o), |v| i.set_integer_as(c, vr, v), |x| Ok(x);
    i64: Enumeration, GetInt64/SetInt64, None, i64 => i32,
        |i, c, vr, o| read_i32(i, c, o, |i, b| i.get_integer_as(c, vr, b), i64::from), |v| i.set_integer_as(c, vr, v),
        |x| i32::try_from(x).map_err(|_| format!("= {x} is not one of its items"));
    bool: Boolean, GetBoolean/SetBoolean, None, u8 => i32,
        |i, _, vr, o| read_i32(i, Call::GetBoolean, o, |i, b| i.get_boolean(vr, b), |x| x != 0), |v| i.set_boolean(vr, v), |x| Ok((x != 0) as i32);
    Fmi3String: String, GetString/SetString, None, Fmi3String => String,
        |i, _, vr, o| i.get_string(vr, o), |v| i.set_string(vr, v), |x| cstr(x).ok_or_else(|| "is NULL".to_string());
}

/// The prologue of every get and set: the state table (for a set left to the layer, whose refusal
/// names the variable), the counts (no more value references than variables, one value per
/// scalar), the arrays, and the value references translated to the layer's; then `body` with the
/// FMI 3.0 value references, the translated ones and the values.
unsafe fn access<'v, T: Value3, A: ValuesArg + 'v>(
    c: Fmi3Instance,
    call: Call,
    vr: *const u32,
    nvr: usize,
    v: A,
    nv: usize,
    body: impl FnOnce(&mut dyn Erased, &str, &[u32], &[u32], A::View<'v>) -> Status,
) -> Status {
    let f = call.name_in(API);
    with_api(API, c, call, A::GET, |inst| {
        let counts = inst.check_len(f, "nValueReferences", nvr);
        if let Err(s) = counts.and_then(|()| check_scalar(inst, f, nvr, nv)) {
            return s;
        }
        let Some(vr) = slice(vr, nvr) else { return null_arg(inst, f, "valueReferences") };
        let Some(v) = v.view(nvr) else { return null_arg(inst, f, "values") };
        let time = A::GET && T::TIME.is_some();
        match translate(inst, f, T::TYPE, time, vr) {
            Some(refs) => body(inst, f, vr, &refs, v),
            None => Status::Error,
        }
    })
}

/// fmi3GetXXX of every type with variables.
pub unsafe fn get<T: Value3>(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *mut T, nv: usize) -> Status {
    access::<T, _>(c, T::GET, vr, nvr, v, nv, |inst, _, vr, refs, out| {
        let (Some(time), true) = (T::TIME, refs.len() < vr.len()) else { return T::read(inst, T::GET, refs, out) };
        // `time` asked for: the variables go to the first slots of `out`, then out to their own
        // from the back (each slot's variable stands at or before it), `time` into the rest.
        let st = T::read(inst, T::GET, refs, &mut out[..refs.len()]);
        if st > Status::Warning {
            return st;
        }
        let mut j = refs.len();
        for k in (0..vr.len()).rev() {
            if vr[k] == map::TIME_VR {
                out[k] = time(inst.time());
            } else {
                j -= 1;
                out[k] = out[j];
            }
        }
        st
    })
}

/// fmi3SetXXX of every type with variables.
pub unsafe fn set<T: Value3>(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *const T::In, nv: usize) -> Status {
    access::<T, _>(c, T::SET, vr, nvr, v, nv, |inst, f, vr, refs, v| {
        let mut vals = Vec::new();
        if vals.try_reserve_exact(v.len()).is_err() {
            return inst.fail(
                Status::Error,
                f,
                &format!("cannot allocate the {} values of this call; split the call", v.len()),
            );
        }
        for (k, &x) in v.iter().enumerate() {
            match T::to_layer(x) {
                Ok(y) => vals.push(y),
                Err(why) => {
                    let name = map::variable(&inst.spec().info, vr[k]).map_or("?", |v| v.name.as_str());
                    let msg = format!("values[{k}] for variable {name} (valueReference {}) {why}", vr[k]);
                    return inst.fail(Status::Error, f, &msg);
                }
            }
        }
        T::write(inst, T::SET, refs, &vals)
    })
}

/// [`super::common::unsupported`] for `function`, one of several functions sharing the row `call`.
pub unsafe fn unsupported_as(c: Fmi3Instance, call: Call, function: &str, why: &str) -> Status {
    with_api_as(API, c, call, function, true, |inst| {
        inst.fail(Status::Error, function, &format!("not supported: {why}"))
    })
}

pub unsafe fn do_step(
    c: Fmi3Instance,
    t: f64,
    h: f64,
    _no_set_state_prior: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut f64,
) -> Status {
    let f = Call::DoStep.name_in(API);
    with(c, Call::DoStep, |inst| {
        for (p, what) in [
            (event_handling_needed.is_null(), "eventHandlingNeeded"),
            (terminate_simulation.is_null(), "terminateSimulation"),
            (early_return.is_null(), "earlyReturn"),
            (last_successful_time.is_null(), "lastSuccessfulTime"),
        ] {
            if p {
                return inst.fail(Status::Error, f, &format!("argument {what} is NULL"));
            }
        }
        let st = inst.do_step(t, h);
        *event_handling_needed = false;
        *early_return = false;
        *terminate_simulation = inst.terminated_requested();
        *last_successful_time = inst.last_successful_time();
        st
    })
}

pub unsafe fn update_discrete_states3(
    c: *mut c_void,
    need_update: *mut bool,
    terminate: *mut bool,
    nominals_changed: *mut bool,
    values_changed: *mut bool,
    next_defined: *mut bool,
    next_time: *mut f64,
) -> Status {
    let f = "fmi3UpdateDiscreteStates";
    let ptrs = [
        (need_update.is_null(), "discreteStatesNeedUpdate"),
        (terminate.is_null(), "terminateSimulation"),
        (nominals_changed.is_null(), "nominalsOfContinuousStatesChanged"),
        (values_changed.is_null(), "valuesOfContinuousStatesChanged"),
        (next_defined.is_null(), "nextEventTimeDefined"),
        (next_time.is_null(), "nextEventTime"),
    ];
    if let Some((_, what)) = ptrs.iter().find(|(null, _)| *null) {
        return with_me(Api::Fmi3, c, Call::UpdateDiscreteStates, |me| {
            me.fail(Status::Error, f, &format!("argument {what} is NULL"))
        });
    }
    update_discrete_states(Api::Fmi3, c, |e| {
        *need_update = e.new_discrete_states_needed;
        *terminate = e.terminate_simulation;
        *nominals_changed = e.nominals_changed;
        *values_changed = e.values_changed;
        *next_defined = e.next_event_time.is_some();
        *next_time = e.next_event_time.unwrap_or(0.0);
    })
}

/// fmi3InstantiateModelExchange: the model of `token` if its description has `<ModelExchange>`.
pub unsafe fn instantiate_model_exchange3(
    models: &[ModelEntry],
    name: Fmi3String,
    token: Fmi3String,
    logging_on: bool,
    env: Fmi3InstanceEnvironment,
    log_message: Fmi3LogMessageCallback,
) -> *mut c_void {
    const F: &str = "fmi3InstantiateModelExchange";
    let r = catch_unwind(AssertUnwindSafe(|| -> *mut c_void {
        let instance_name = cstr(name);
        let iname = CString::new(instance_name.clone().unwrap_or_default()).unwrap_or_default();
        let fail = |msg: &str| -> *mut c_void {
            emit_raw(Callback::Fmi3(log_message), env, &iname, Status::Error, "logStatusError", &format!("{F}: {msg}"));
            std::ptr::null_mut()
        };
        let (Some(instance_name), Some(token)) = (instance_name, cstr(token)) else {
            return fail("instanceName or instantiationToken is NULL");
        };
        if let Err(msg) = check_instance_name(&instance_name) {
            return fail(&msg);
        }
        let (entry, create) = match select_me(models, &token, "instantiationToken", "fmi3InstantiateCoSimulation") {
            Ok(e) => e,
            Err(msg) => return fail(&msg),
        };
        let spec = (entry.spec)();
        let log = Logger::with_callback(Callback::Fmi3(log_message), env, &instance_name, logging_on);
        log.debug(
            "logEvents",
            &format!("{F}: {} (Model Exchange, instantiationToken {})", spec.info.model_identifier, spec.guid),
        );
        Component::into_raw(create(log, spec))
    }));
    r.unwrap_or_else(|p| {
        eprintln!("{F}: internal error (panic): {}", panic_text(p.as_ref()));
        std::ptr::null_mut()
    })
}

//! The bodies of the exported fmi3* functions (FMI 3.0 co-simulation): the same instances, state
//! table, checks, FMU states and logging as FMI 2.0, reached through the FMI 3.0 signatures.
//! [`crate::export_fmi3!`] wraps each in a `#[no_mangle] extern "C"` function.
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
//! * the functions of event mode, configuration mode, clocks and Model Exchange are refused by the
//!   state table with the reason.
//!
//! # Safety
//! Every `unsafe fn` here has the contract of the FMI 3.0 function of the same name: pointer
//! arguments are NULL or valid for the given lengths, and an `fmi3Instance` is used by one thread
//! at a time. NULL and foreign instances are detected and refused.
#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::ffi::{c_char, c_int, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use model_description::fmi3::{self as map, Fmi3Type};
use model_description::VarType;

use crate::ffi::{
    cstr, deserialize_fmu_state_in, free_fmu_state_in, get_fmu_state_in, null_arg, panic_text, select_model,
    serialize_fmu_state_in, serialized_fmu_state_size_in, set_debug_logging_in, set_fmu_state_in, slice, slice_mut,
    unsupported_in, with_api, Component,
};
use crate::instance::{Erased, ModelEntry};
use crate::logger::{emit_raw, Callback, Logger};
use crate::state_table::{Api, Call};
use crate::types3::*;
use crate::Status;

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

/// fmi3InstantiateModelExchange / fmi3InstantiateScheduledExecution: refused with the reason.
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

pub unsafe fn free_instance(c: Fmi3Instance) {
    crate::ffi::free_instance(c)
}

pub unsafe fn set_debug_logging(c: Fmi3Instance, on: Fmi3Boolean, n: usize, cats: *const Fmi3String) -> Status {
    set_debug_logging_in(API, c, on, n, cats)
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

pub unsafe fn exit_initialization_mode(c: Fmi3Instance) -> Status {
    with(c, Call::ExitInitializationMode, |inst| inst.exit_initialization_mode())
}

pub unsafe fn terminate(c: Fmi3Instance) -> Status {
    with(c, Call::Terminate, |inst| inst.terminate())
}

pub unsafe fn reset(c: Fmi3Instance) -> Status {
    with(c, Call::Reset, |inst| inst.reset())
}

/// A function the state table never allows (its row says why).
pub unsafe fn refused(c: Fmi3Instance, call: Call) -> Status {
    refused_as(c, call, call.name_in(API))
}

/// [`refused`] for `function`, one of several functions sharing the row `call`: the refusal
/// names `function`.
pub unsafe fn refused_as(c: Fmi3Instance, call: Call, function: &str) -> Status {
    with_api(API, c, call, false, |inst| {
        if call.allowed_in_api(API, inst.state()) {
            return inst.fail(Status::Error, function, "not supported");
        }
        let msg = call.refusal_in(API, inst.state());
        let msg = msg.replacen(call.name_in(API), function, 1);
        inst.logger().log(Status::Error, &msg);
        Status::Error
    })
}

/// fmi3Get/SetXXX of a type no variable of these FMUs has. The count is checked first, as in
/// every get and set: a slice of more elements than fit the address space is undefined behaviour.
pub unsafe fn no_such_type(c: Fmi3Instance, call: Call, function: &str, ty: &str, vr: *const u32, n: usize) -> Status {
    with(c, call, |inst| {
        if let Err(s) = check_count3(inst, function, n) {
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

/// The internal (per-type) value references of `vr`, each checked to be a variable of FMI 3.0
/// type `want`; `Err` logs the first that is not, naming what it is.
/// The layer's per-type value references of the FMI 3.0 ones of type `want`; `None` after logging
/// the first that is of another type or of no variable (the call then returns fmi3Error).
fn translate(inst: &dyn Erased, function: &str, want: Fmi3Type, vr: &[u32]) -> Option<Vec<u32>> {
    let info = &inst.spec().info;
    let mut out = Vec::with_capacity(vr.len());
    for &r in vr {
        match map::variable(info, r) {
            Some(v) if map::type_of(v) == want => out.push(v.vr),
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
    Some(out)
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

/// Refuses more value references than the model has variables (before anything is read).
/// The checks every get and set starts with: the counts (no more value references than
/// variables, one value per scalar) and a non-NULL value-reference array.
unsafe fn value_refs<'a>(
    inst: &dyn Erased,
    f: &str,
    vr: *const u32,
    nvr: usize,
    nv: usize,
) -> Result<&'a [u32], Status> {
    check_count3(inst, f, nvr).and_then(|()| check_scalar(inst, f, nvr, nv))?;
    slice(vr, nvr).ok_or_else(|| null_arg(inst, f, "valueReferences"))
}

fn check_count3(inst: &dyn Erased, function: &str, n: usize) -> Result<(), Status> {
    let max = inst.spec().info.variables.len() + 1;
    if n > max {
        return Err(inst.fail(
            Status::Error,
            function,
            &format!(
                "nValueReferences = {n} exceeds the number of variables of {} ({max}); pass the length of the value-reference array",
                inst.spec().info.model_identifier
            ),
        ));
    }
    Ok(())
}

pub unsafe fn get_float64(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *mut f64, nv: usize) -> Status {
    let call = Call::GetReal;
    let f = call.name_in(API);
    with(c, call, |inst| {
        let vr = match value_refs(inst, f, vr, nvr, nv) {
            Ok(vr) => vr,
            Err(s) => return s,
        };
        let Some(out) = slice_mut(v, nvr) else { return null_arg(inst, f, "values") };
        // A Float64 value reference is the Real one: no translation unless `time` is asked for.
        if vr.iter().all(|&r| r < map::INTEGER_BASE) {
            return inst.get_real(vr, out);
        }
        let time_at: Vec<usize> = (0..vr.len()).filter(|&k| vr[k] == map::TIME_VR).collect();
        let rest: Vec<u32> = vr.iter().copied().filter(|&r| r != map::TIME_VR).collect();
        let Some(internal) = translate(inst, f, Fmi3Type::Float64, &rest) else { return Status::Error };
        let mut vals = vec![0.0; internal.len()];
        let st = inst.get_real(&internal, &mut vals);
        if st > Status::Warning {
            return st;
        }
        let mut it = vals.into_iter();
        for (k, o) in out.iter_mut().enumerate() {
            *o = if time_at.contains(&k) { inst.time() } else { it.next().unwrap_or(f64::NAN) };
        }
        st
    })
}

pub unsafe fn set_float64(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *const f64, nv: usize) -> Status {
    let call = Call::SetReal;
    let f = call.name_in(API);
    with_api(API, c, call, false, |inst| {
        let vr = match value_refs(inst, f, vr, nvr, nv) {
            Ok(vr) => vr,
            Err(s) => return s,
        };
        let Some(v) = slice(v, nvr) else { return null_arg(inst, f, "values") };
        if vr.iter().all(|&r| r < map::INTEGER_BASE) {
            return inst.set_real(vr, v);
        }
        match translate(inst, f, Fmi3Type::Float64, vr) {
            Some(internal) => inst.set_real(&internal, v),
            None => Status::Error,
        }
    })
}

/// Reads Int32 (`Fmi3Type::Int32`) or enumeration (`Fmi3Type::Enumeration`, as Int64) values.
unsafe fn get_ints<T: From<i32>>(
    c: Fmi3Instance,
    call: Call,
    want: Fmi3Type,
    vr: *const u32,
    nvr: usize,
    v: *mut T,
    nv: usize,
) -> Status {
    let f = call.name_in(API);
    with(c, call, |inst| {
        let vr = match value_refs(inst, f, vr, nvr, nv) {
            Ok(vr) => vr,
            Err(s) => return s,
        };
        let Some(out) = slice_mut(v, nvr) else { return null_arg(inst, f, "values") };
        let Some(internal) = translate(inst, f, want, vr) else { return Status::Error };
        let mut vals = vec![0i32; internal.len()];
        let st = inst.get_integer_as(call, &internal, &mut vals);
        if st <= Status::Warning {
            for (o, x) in out.iter_mut().zip(vals) {
                *o = T::from(x);
            }
        }
        st
    })
}

pub unsafe fn get_int32(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *mut i32, nv: usize) -> Status {
    get_ints(c, Call::GetInteger, Fmi3Type::Int32, vr, nvr, v, nv)
}

pub unsafe fn get_int64(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *mut i64, nv: usize) -> Status {
    get_ints(c, Call::GetInt64, Fmi3Type::Enumeration, vr, nvr, v, nv)
}

unsafe fn set_ints<T: Copy + Into<i64>>(
    c: Fmi3Instance,
    call: Call,
    want: Fmi3Type,
    vr: *const u32,
    nvr: usize,
    v: *const T,
    nv: usize,
) -> Status {
    let f = call.name_in(API);
    with_api(API, c, call, false, |inst| {
        let vr = match value_refs(inst, f, vr, nvr, nv) {
            Ok(vr) => vr,
            Err(s) => return s,
        };
        let Some(v) = slice(v, nvr) else { return null_arg(inst, f, "values") };
        let Some(internal) = translate(inst, f, want, vr) else { return Status::Error };
        let mut vals = Vec::with_capacity(v.len());
        for (k, &x) in v.iter().enumerate() {
            let x: i64 = x.into();
            match i32::try_from(x) {
                Ok(y) => vals.push(y),
                Err(_) => {
                    let name = inst.spec().variable(VarType::Integer, internal[k]).map_or("?", |v| v.name.as_str());
                    return inst.fail(
                        Status::Error,
                        f,
                        &format!("value {x} for variable {name} (valueReference {}) is not one of its items", vr[k]),
                    );
                }
            }
        }
        inst.set_integer_as(call, &internal, &vals)
    })
}

pub unsafe fn set_int32(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *const i32, nv: usize) -> Status {
    set_ints(c, Call::SetInteger, Fmi3Type::Int32, vr, nvr, v, nv)
}

pub unsafe fn set_int64(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *const i64, nv: usize) -> Status {
    set_ints(c, Call::SetInt64, Fmi3Type::Enumeration, vr, nvr, v, nv)
}

pub unsafe fn get_boolean(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *mut Fmi3Boolean, nv: usize) -> Status {
    let call = Call::GetBoolean;
    let f = call.name_in(API);
    with(c, call, |inst| {
        let vr = match value_refs(inst, f, vr, nvr, nv) {
            Ok(vr) => vr,
            Err(s) => return s,
        };
        let Some(out) = slice_mut(v, nvr) else { return null_arg(inst, f, "values") };
        let Some(internal) = translate(inst, f, Fmi3Type::Boolean, vr) else { return Status::Error };
        let mut vals = vec![0i32; internal.len()];
        let st = inst.get_boolean(&internal, &mut vals);
        if st <= Status::Warning {
            for (o, x) in out.iter_mut().zip(vals) {
                *o = x != 0;
            }
        }
        st
    })
}

pub unsafe fn set_boolean(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *const u8, nv: usize) -> Status {
    let call = Call::SetBoolean;
    let f = call.name_in(API);
    with_api(API, c, call, false, |inst| {
        let vr = match value_refs(inst, f, vr, nvr, nv) {
            Ok(vr) => vr,
            Err(s) => return s,
        };
        // Read as bytes: any non-zero byte is true (a C bool holding another value is not UB here).
        let Some(v) = slice(v, nvr) else { return null_arg(inst, f, "values") };
        match translate(inst, f, Fmi3Type::Boolean, vr) {
            Some(internal) => {
                let vals: Vec<i32> = v.iter().map(|&b| (b != 0) as i32).collect();
                inst.set_boolean(&internal, &vals)
            }
            None => Status::Error,
        }
    })
}

pub unsafe fn get_string(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *mut Fmi3String, nv: usize) -> Status {
    let call = Call::GetString;
    let f = call.name_in(API);
    with(c, call, |inst| {
        let vr = match value_refs(inst, f, vr, nvr, nv) {
            Ok(vr) => vr,
            Err(s) => return s,
        };
        let Some(out) = slice_mut(v, nvr) else { return null_arg(inst, f, "values") };
        match translate(inst, f, Fmi3Type::String, vr) {
            Some(internal) => inst.get_string(&internal, out),
            None => Status::Error,
        }
    })
}

pub unsafe fn set_string(c: Fmi3Instance, vr: *const u32, nvr: usize, v: *const Fmi3String, nv: usize) -> Status {
    let call = Call::SetString;
    let f = call.name_in(API);
    with_api(API, c, call, false, |inst| {
        let vr = match value_refs(inst, f, vr, nvr, nv) {
            Ok(vr) => vr,
            Err(s) => return s,
        };
        let Some(v) = slice(v, nvr) else { return null_arg(inst, f, "values") };
        let Some(internal) = translate(inst, f, Fmi3Type::String, vr) else { return Status::Error };
        let mut s = Vec::with_capacity(nvr);
        for (k, &p) in v.iter().enumerate() {
            match cstr(p) {
                Some(x) => s.push(x),
                None => return inst.fail(Status::Error, f, &format!("values[{k}] (valueReference {}) is NULL", vr[k])),
            }
        }
        inst.set_string(&internal, &s)
    })
}

pub unsafe fn get_fmu_state(c: Fmi3Instance, s: *mut Fmi3FmuState) -> Status {
    get_fmu_state_in(API, c, s)
}

pub unsafe fn set_fmu_state(c: Fmi3Instance, s: Fmi3FmuState) -> Status {
    set_fmu_state_in(API, c, s)
}

pub unsafe fn free_fmu_state(c: Fmi3Instance, s: *mut Fmi3FmuState) -> Status {
    free_fmu_state_in(API, c, s)
}

pub unsafe fn serialized_fmu_state_size(c: Fmi3Instance, s: Fmi3FmuState, size: *mut usize) -> Status {
    serialized_fmu_state_size_in(API, c, s, size)
}

pub unsafe fn serialize_fmu_state(c: Fmi3Instance, s: Fmi3FmuState, bytes: *mut u8, size: usize) -> Status {
    serialize_fmu_state_in(API, c, s, bytes, size)
}

pub unsafe fn deserialize_fmu_state(c: Fmi3Instance, bytes: *const u8, size: usize, s: *mut Fmi3FmuState) -> Status {
    deserialize_fmu_state_in(API, c, bytes, size, s)
}

/// A function whose row allows it, but which these FMUs do not provide: fmi3Error with the reason.
pub unsafe fn unsupported(c: Fmi3Instance, call: Call, why: &str) -> Status {
    unsupported_in(API, c, call, why)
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

/// Texts of the models served by this library (for `fivebar_fmi3_model_text`): 0 the model
/// identifier, 1 the instantiation token, 2 the FMI 3.0 modelDescription.xml, 3 the
/// documentation/index.html of the FMI 3.0 FMU; built once.
pub fn model_text(models: &[ModelEntry], index: c_int, what: c_int) -> *const c_char {
    use std::sync::OnceLock;
    static TEXTS: OnceLock<Vec<[CString; 4]>> = OnceLock::new();
    let r = catch_unwind(AssertUnwindSafe(|| {
        let texts = TEXTS.get_or_init(|| {
            models
                .iter()
                .map(|m| {
                    let s = (m.spec)();
                    let xml = s.info.to_xml3().unwrap_or_else(|e| format!("<!-- {e} -->"));
                    let c = |x: String| CString::new(x.replace('\0', "")).unwrap_or_default();
                    [c(s.info.model_identifier.to_string()), c(s.guid.clone()), c(xml), c(s.info.to_html_for(3))]
                })
                .collect()
        });
        match (usize::try_from(index).ok().and_then(|i| texts.get(i)), usize::try_from(what)) {
            (Some(t), Ok(w)) if w < 4 => t[w].as_ptr(),
            _ => std::ptr::null(),
        }
    }));
    r.unwrap_or(std::ptr::null())
}

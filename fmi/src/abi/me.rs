//! The bodies of the exported Model Exchange functions of FMI 2.0 and FMI 3.0: pointer checks,
//! `catch_unwind` and the state table (through `with_api`), dispatch to the
//! instance's [`ErasedMe`]. [`crate::export!`] wraps each in a
//! `#[no_mangle] extern "C"` function; the two versions differ only in names and pointer types.
//!
//! # Safety
//! Every `unsafe fn` here has the contract of the FMI function of the same name: pointer
//! arguments are NULL or valid for the given lengths, and an instance is used by one thread at a
//! time. NULL and foreign instances are detected and refused.
#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::ffi::c_void;

use super::common::{null_arg, select_model, slice, slice_mut, with_api, with_api_as};
use crate::instance::{Create, ErasedMe, EventInfo, ModelEntry, MAX_COUNT};
use crate::state_table::{Api, Call};
use crate::types::Status;

/// Runs `body` on the Model Exchange view of the instance behind `c` after the state table
/// allowed `call`; a co-simulation instance is refused with the remedy.
pub(crate) unsafe fn with_me<F>(api: Api, c: *mut c_void, call: Call, body: F) -> Status
where
    F: FnOnce(&mut dyn ErasedMe) -> Status,
{
    with_api(api, c, call, true, |inst| {
        let f = call.name_in(api);
        let model = inst.spec().info.model_identifier;
        match inst.model_exchange() {
            Some(me) => body(me),
            // FMI 3.0 lists fmi3EnterEventMode in Step Mode, for importers that instantiated with
            // eventModeUsed = true, which these FMUs refuse.
            None if call == Call::EnterEventMode && api == Api::Fmi3 => inst.fail(
                Status::Error,
                f,
                "not supported: this co-simulation FMU has no event mode (hasEventMode=\"false\", so eventModeUsed is false, and then fmi3EnterEventMode must not be called)",
            ),
            None => inst.fail(
                Status::Error,
                f,
                &format!(
                    "a Model Exchange function, but this {model} instance is a co-simulation one; instantiate it with {}",
                    match api {
                        Api::Fmi2 => "fmi2Instantiate(..., fmi2ModelExchange, ...)",
                        Api::Fmi3 => "fmi3InstantiateModelExchange",
                    }
                ),
            ),
        }
    })
}

pub unsafe fn enter_event_mode(api: Api, c: *mut c_void) -> Status {
    with_me(api, c, Call::EnterEventMode, |me| me.enter_event_mode())
}

pub unsafe fn enter_continuous_time_mode(api: Api, c: *mut c_void) -> Status {
    with_me(api, c, Call::EnterContinuousTimeMode, |me| me.enter_continuous_time_mode())
}

pub unsafe fn set_time(api: Api, c: *mut c_void, t: f64) -> Status {
    with_me(api, c, Call::SetTime, |me| me.set_time(t))
}

/// fmi2NewDiscreteStates / fmi3UpdateDiscreteStates: the event information, or `None` on failure.
pub unsafe fn update_discrete_states(api: Api, c: *mut c_void, out: impl FnOnce(&EventInfo)) -> Status {
    with_me(api, c, Call::UpdateDiscreteStates, |me| {
        let mut info = EventInfo::default();
        let st = me.new_discrete_states(&mut info);
        if st <= Status::Warning {
            out(&info);
        }
        st
    })
}

/// fmi2CompletedIntegratorStep (`B` = fmi2Boolean) / fmi3CompletedIntegratorStep (`B` = bool):
/// enterEventMode and terminateSimulation.
pub unsafe fn completed_integrator_step<B: From<bool>>(
    api: Api,
    c: *mut c_void,
    enter: *mut B,
    terminate: *mut B,
) -> Status {
    with_me(api, c, Call::CompletedIntegratorStep, |me| {
        if enter.is_null() || terminate.is_null() {
            let f = Call::CompletedIntegratorStep.name_in(api);
            return me.fail(Status::Error, f, "argument enterEventMode or terminateSimulation is NULL");
        }
        let (st, e, t) = me.completed_integrator_step();
        if st <= Status::Warning {
            *enter = B::from(e);
            *terminate = B::from(t);
        }
        st
    })
}

/// The array functions of Model Exchange (states, derivatives, event indicators, nominals).
#[derive(Clone, Copy)]
pub enum Vector {
    SetStates,
    GetStates,
    Derivatives,
    EventIndicators,
    Nominals,
}

impl Vector {
    fn call(self) -> Call {
        match self {
            Vector::SetStates => Call::SetContinuousStates,
            Vector::GetStates => Call::GetContinuousStates,
            Vector::Derivatives => Call::GetDerivatives,
            Vector::EventIndicators => Call::GetEventIndicators,
            Vector::Nominals => Call::GetNominals,
        }
    }
}

/// fmi2SetContinuousStates (`x` read) and the getters (`x` written) of `which`, `n` values.
pub unsafe fn vector(api: Api, c: *mut c_void, which: Vector, x: *mut f64, n: usize) -> Status {
    let call = which.call();
    with_me(api, c, call, |me| {
        let f = call.name_in(api);
        if n > 1 << 20 {
            return me.fail(
                Status::Error,
                f,
                &format!("the array length {n} is implausible; pass the number of states or event indicators"),
            );
        }
        if let Vector::SetStates = which {
            let Some(v) = slice(x as *const f64, n) else { return null_arg(me, f, "x") };
            return me.set_continuous_states(v);
        }
        let Some(v) = slice_mut(x, n) else { return null_arg(me, f, "the output array") };
        match which {
            Vector::GetStates => me.get_continuous_states(v),
            Vector::Derivatives => me.get_derivatives(v),
            Vector::EventIndicators => me.get_event_indicators(v),
            _ => me.get_nominals(v),
        }
    })
}

/// fmi3GetNumberOfContinuousStates (`states`) / fmi3GetNumberOfEventIndicators.
pub unsafe fn number_of(c: *mut c_void, states: bool, n: *mut usize) -> Status {
    let f = if states { "fmi3GetNumberOfContinuousStates" } else { "fmi3GetNumberOfEventIndicators" };
    with_api_as(Api::Fmi3, c, Call::GetNumberOf, f, true, |inst| {
        let Some(me) = inst.model_exchange() else {
            return inst.fail(Status::Error, f, "a Model Exchange function; this is a co-simulation instance");
        };
        if n.is_null() {
            return me.fail(Status::Error, f, "argument n is NULL");
        }
        *n = if states { me.n_states() } else { me.n_event_indicators() };
        Status::Ok
    })
}

/// fmi2GetDirectionalDerivative / fmi3GetDirectionalDerivative. A co-simulation instance refuses
/// with `cs_reason` (its `<CoSimulation>` declares providesDirectionalDerivative="false").
pub unsafe fn directional_derivative(
    api: Api,
    c: *mut c_void,
    unknowns: *const u32,
    n_unknowns: usize,
    knowns: *const u32,
    n_knowns: usize,
    seed: *const f64,
    n_seed: usize,
    sensitivity: *mut f64,
    n_sensitivity: usize,
    cs_reason: &str,
) -> Status {
    let call = Call::GetDirectionalDerivative;
    let f = call.name_in(api);
    with_api(api, c, call, true, |inst| {
        let Some(me) = inst.model_exchange() else {
            return inst.fail(Status::Error, f, &format!("not supported: {cs_reason}"));
        };
        if n_seed != n_knowns || n_sensitivity != n_unknowns {
            return me.fail(
                Status::Error,
                f,
                &format!(
                    "nUnknown = {n_unknowns}, nKnown = {n_knowns}, nSeed = {n_seed}, nSensitivity = {n_sensitivity}: the seed must have one value per known and the sensitivity one per unknown"
                ),
            );
        }
        // The work is nUnknown x nKnown products: bounded, not the counts (value references may
        // repeat).
        let work = n_unknowns.checked_mul(n_knowns.max(1));
        if work.is_none_or(|w| w > MAX_COUNT) {
            return me.fail(
                Status::Error,
                f,
                &format!(
                    "nUnknown x nKnown = {n_unknowns} x {n_knowns} exceeds {MAX_COUNT}, the most products one call computes; split the call"
                ),
            );
        }
        let (Some(u), Some(k), Some(s)) = (slice(unknowns, n_unknowns), slice(knowns, n_knowns), slice(seed, n_seed))
        else {
            return null_arg(me, f, "unknowns, knowns or seed");
        };
        let Some(out) = slice_mut(sensitivity, n_sensitivity) else { return null_arg(me, f, "sensitivity") };
        if let Some(j) = s.iter().position(|x| !x.is_finite()) {
            return me.fail(Status::Error, f, &format!("seed[{j}] = {} is not a finite number", s[j]));
        }
        me.directional_derivative(u, k, s, out)
    })
}

/// The model of `guid` and the constructor of its Model Exchange instances, or why it cannot
/// have one (`cs` names the co-simulation instantiation to use instead).
pub(crate) fn select_me<'a>(
    models: &'a [ModelEntry],
    guid: &str,
    what: &str,
    cs: &str,
) -> Result<(&'a ModelEntry, Create), String> {
    let entry = select_model(models, guid, what)?;
    let spec = (entry.spec)();
    match entry.create_me {
        Some(create) if spec.info.model_exchange.is_some() => Ok((entry, create)),
        _ => Err(format!(
            "{} implements Co-Simulation only (its modelDescription.xml has no <ModelExchange>); use {cs}",
            spec.info.model_identifier
        )),
    }
}

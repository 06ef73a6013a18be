//! Model Exchange on an instance of a Model Exchange model ([`super::Me`]): the event and continuous-time
//! modes, the states, derivatives, event indicators and directional derivatives, written once for
//! FMI 2.0 and FMI 3.0 ([`super::ErasedMe`]).
//!
//! The importer's solver owns the continuous states x and the time t: it sets them
//! (fmi2SetTime/fmi2SetContinuousStates), reads ẋ (fmi2GetDerivatives) and the event indicators
//! z, and calls event mode at each zero crossing of z. The FMU keeps x and t in its model, so FMU
//! states (get/set/serialize, the co-simulation machinery) save and restore them bit-identically.
//! Which call is allowed in which state is the one table of [`crate::state_table`]: eventMode and
//! continuousTimeMode are rows of it like stepComplete.

use super::{Erased, ErasedMe, EventInfo, Instance, Me};
use crate::model::{Directional, MeModel, ModelError, Values};
use crate::state_table::{Call, FmuState};
use crate::types::Status;

impl<E: MeModel> Instance<Me<E>> {
    fn fname(&self, call: Call) -> &'static str {
        call.name_in(self.log.api())
    }

    fn me_counts(&self) -> (usize, usize) {
        let me = self.spec.info.model_exchange.as_ref();
        (me.map_or(0, |m| m.states.len()), me.map_or(0, |m| m.event_indicators.len()))
    }

    /// `n` must be the number of states (`what` = "continuous states") or event indicators.
    fn check_len(&self, call: Call, what: &str, n: usize, want: usize) -> Result<(), Status> {
        if n == want {
            return Ok(());
        }
        Err(self.fail(
            Status::Error,
            self.fname(call),
            &format!(
                "the array length {n} differs from the number of {what} of {} ({want}, modelDescription.xml); pass {want}",
                self.spec.info.model_identifier
            ),
        ))
    }

    /// Checks that the instance has its model, building it in initialization mode first.
    fn continuous_model(&mut self, call: Call) -> Result<(), Status> {
        let f = self.fname(call);
        // In initialization mode the model is built from the values set so far; afterwards the
        // outputs are recomputed only when they are read (the solver's calls need x and u only).
        if self.run.state == FmuState::InitializationMode {
            let st = self.refresh(f);
            if st > Status::Warning {
                return Err(st);
            }
        }
        if self.model.is_some() {
            return Ok(());
        }
        Err(self.fail(
            Status::Error,
            f,
            &format!(
                "{} has no Model Exchange model in state {} (instantiate it with fmi2ModelExchange / fmi3InstantiateModelExchange and initialize it first)",
                self.spec.info.model_identifier,
                self.run.state.name_in(self.api())
            ),
        ))
    }

    /// Runs `body` on the model with the current values and time. A failed
    /// computation puts the instance into the error state (`computation`), a refused argument
    /// does not; both log the message.
    fn with_continuous<T>(
        &mut self,
        call: Call,
        computation: bool,
        body: impl FnOnce(&mut E, &Values, f64) -> Result<T, ModelError>,
    ) -> Result<T, Status> {
        self.continuous_model(call)?;
        let t = self.run.time;
        let Some(cm) = self.model.as_mut() else { return Err(Status::Error) };
        match body(cm, &self.run.values, t) {
            Ok(v) => Ok(v),
            Err(e) if computation => Err(self.model_failed(self.fname(call), e)),
            Err(e) => Err(self.fail(e.status.max(Status::Error), self.fname(call), &e.message)),
        }
    }

    fn not_finite(&self, call: Call, what: &str, k: usize, x: f64) -> Status {
        self.fail(Status::Error, self.fname(call), &format!("{what}[{k}] = {x} is not a finite number"))
    }

    /// Logs the reason the simulation must end and remembers it. Every call that returns the
    /// request (with fmi2Warning / fmi3Warning) logs it: a status other than OK comes with its
    /// reason (FMI 3.0 section 2.3.1, logMessage).
    fn request_termination(&mut self, call: Call, why: &str) {
        self.log.log(Status::Warning, &format!("{}: terminateSimulation = true: {why}", self.fname(call)));
        self.run.terminate_requested = true;
    }

    /// A per-state read (the states, the nominals) of `x.len()` values.
    fn read_states(&mut self, call: Call, x: &mut [f64], read: impl FnOnce(&mut E, &mut [f64])) -> Status {
        if let Err(s) = self.check_len(call, "continuous states", x.len(), self.n_states()) {
            return s;
        }
        match self.with_continuous(call, false, |m, _, _| {
            read(m, x);
            Ok(())
        }) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    fn event(&mut self, call: Call) -> Result<bool, Status> {
        let update = self.with_continuous(call, true, |m, v, t| {
            Ok(if call == Call::CompletedIntegratorStep { m.step_update(v, t) } else { m.event_update(v, t) })
        })?;
        if let Some(why) = &update.terminate {
            self.request_termination(call, why);
        }
        Ok(update.terminate.is_some())
    }
}

impl<E: MeModel> ErasedMe for Instance<Me<E>> {
    fn n_states(&self) -> usize {
        self.me_counts().0
    }

    fn n_event_indicators(&self) -> usize {
        self.me_counts().1
    }

    fn enter_event_mode(&mut self) -> Status {
        self.run.state = FmuState::EventMode;
        // The time cannot go back before an event (FMI 2.0 section 3.2.3, FMI 3.0 section 3.2.1).
        self.run.event_time = self.run.time;
        self.log.debug("logEvents", &format!("{}: t = {}", self.fname(Call::EnterEventMode), self.run.time));
        Status::Ok
    }

    fn new_discrete_states(&mut self, info: &mut EventInfo) -> Status {
        *info = EventInfo::default();
        match self.with_continuous(Call::UpdateDiscreteStates, true, |m, v, t| Ok(m.update_states_at_event(v, t))) {
            Ok(changed) => {
                if changed {
                    info.values_changed = true;
                    self.run.dirty = true;
                }
            }
            Err(s) => return s,
        }
        match self.event(Call::UpdateDiscreteStates) {
            Ok(terminate) => {
                info.terminate_simulation = terminate || self.run.terminate_requested;
                if !info.terminate_simulation {
                    return Status::Ok;
                }
                if !terminate {
                    // Asked for earlier (the model's event update no longer says why): the reason
                    // of this call's warning all the same.
                    let msg = format!(
                        "{}: terminateSimulation = true: the simulation was asked to terminate before (reason logged then); call {}",
                        self.fname(Call::UpdateDiscreteStates),
                        self.fname(Call::Terminate)
                    );
                    self.log.log(Status::Warning, &msg);
                }
                Status::Warning
            }
            Err(s) => s,
        }
    }

    fn enter_continuous_time_mode(&mut self) -> Status {
        if self.run.terminate_requested {
            return self.fail(
                Status::Error,
                self.fname(Call::EnterContinuousTimeMode),
                &format!(
                    "the simulation was asked to terminate at t = {} (terminateSimulation = true, reason logged before); call {} (or {} to start again)",
                    self.run.time,
                    self.fname(Call::Terminate),
                    self.fname(Call::Reset)
                ),
            );
        }
        self.run.state = FmuState::ContinuousTimeMode;
        Status::Ok
    }

    fn completed_integrator_step(&mut self) -> (Status, bool, bool) {
        // The time may later go back to this step's start, not before it.
        self.run.completed = [Some(self.run.time), self.run.completed[0]];
        match self.event(Call::CompletedIntegratorStep) {
            Ok(terminate) => (if terminate { Status::Warning } else { Status::Ok }, false, terminate),
            Err(s) => (s, false, false),
        }
    }

    fn set_time(&mut self, t: f64) -> Status {
        let f = self.fname(Call::SetTime);
        if !t.is_finite() {
            return self.fail(Status::Error, f, &format!("time = {t} is not finite"));
        }
        // FMI 3.0 section 3.2.1 (fmi3SetTime): the time "must be larger or equal to startTime, the
        // time at the second last call to fmi3CompletedIntegratorStep, the time at the last call
        // to fmi3EnterEventMode"; FMI 2.0 section 3.2.2: "it is not allowed to go back in time over
        // the previous fmi2CompletedIntegratorStep or the previous fmi2EnterEventMode call".
        let r = &self.run;
        let bounds = [
            (r.start_time, "the start time"),
            (r.event_time, "the time of the last event mode"),
            (r.completed[1].unwrap_or(f64::NEG_INFINITY), "the time of the second last completed integrator step"),
        ];
        // The tightest bound (the first named of equal ones).
        if let Some((floor, what)) = bounds.iter().rev().filter(|(b, _)| t < *b).max_by(|a, b| a.0.total_cmp(&b.0)) {
            let msg = format!(
                "time = {t} is before {what} ({floor}): the time may go back over the last completed integrator step only, never before an event; restore an FMU state to go back further"
            );
            return self.fail(Status::Error, f, &msg);
        }
        self.run.time = t;
        self.run.dirty = true;
        Status::Ok
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Status {
        let call = Call::SetContinuousStates;
        if let Err(s) = self.check_len(call, "continuous states", x.len(), self.n_states()) {
            return s;
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return self.not_finite(call, "x", k, x[k]);
        }
        match self.with_continuous(call, false, |m, _, _| {
            m.states().copy_from_slice(x);
            Ok(())
        }) {
            Ok(()) => {
                self.run.dirty = true;
                Status::Ok
            }
            Err(s) => s,
        }
    }

    fn get_derivatives(&mut self, dx: &mut [f64]) -> Status {
        let call = Call::GetDerivatives;
        if let Err(s) = self.check_len(call, "continuous states", dx.len(), self.n_states()) {
            return s;
        }
        if let Err(s) = self.with_continuous(call, true, |m, v, t| m.derivatives(v, t, dx)) {
            return s;
        }
        match dx.iter().position(|v| !v.is_finite()) {
            None => Status::Ok,
            Some(k) => {
                let e = ModelError::error(format!(
                    "the derivative dx[{k}] = {} at t = {} is not finite",
                    dx[k], self.run.time
                ));
                self.model_failed(self.fname(call), e)
            }
        }
    }

    fn get_event_indicators(&mut self, z: &mut [f64]) -> Status {
        let call = Call::GetEventIndicators;
        if let Err(s) = self.check_len(call, "event indicators", z.len(), self.n_event_indicators()) {
            return s;
        }
        match self.with_continuous(call, true, |m, v, t| m.event_indicators(v, t, z)) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    fn get_continuous_states(&mut self, x: &mut [f64]) -> Status {
        self.read_states(Call::GetContinuousStates, x, |m, x| x.copy_from_slice(m.states()))
    }

    fn get_nominals(&mut self, x: &mut [f64]) -> Status {
        // Before initialization there is no model: the FMI default nominal 1.
        if self.run.state == FmuState::Instantiated && x.len() == self.n_states() {
            x.fill(1.0);
            return Status::Ok;
        }
        self.read_states(Call::GetNominals, x, |m, x| m.nominals(x))
    }

    fn directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], seed: &[f64], out: &mut [f64]) -> Status {
        let call = Call::GetDirectionalDerivative;
        for (what, list) in [("unknown", unknowns), ("known", knowns)] {
            if let Some(&r) = list.iter().find(|&&r| self.spec.variable(model_description::VarType::Real, r).is_none())
            {
                return self.fail(
                    Status::Error,
                    self.fname(call),
                    &format!(
                        "{what} valueReference {r} is not a Real (Float64) variable of {}; directional derivatives are of state derivatives and outputs with respect to states and inputs",
                        self.spec.info.model_identifier
                    ),
                );
            }
        }
        if let Err(s) = self.with_continuous(call, false, |m, v, t| {
            m.directional_derivative(v, t, Directional { unknowns, knowns, seed, out: &mut *out })
        }) {
            return s;
        }
        // A finite seed times a finite Jacobian can still overflow (a seed of 1e308, or a state
        // so large that the Jacobian itself is not finite): never fmi3OK with inf or NaN.
        match out.iter().position(|v| !v.is_finite()) {
            None => Status::Ok,
            Some(i) => self.fail(
                Status::Error,
                self.fname(call),
                &format!(
                    "sensitivity[{i}] (unknown valueReference {}) = {} is not finite at t = {} for the seed {seed:?}: the seed or the state is too large; scale the seed down",
                    unknowns[i], out[i], self.run.time
                ),
            ),
        }
    }
}

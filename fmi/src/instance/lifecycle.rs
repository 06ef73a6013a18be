//! The life of an instance: the experiment, initialization, the communication steps (with the
//! time bookkeeping and the FMI 3.0 discard), termination and reset.

use super::{Cs, Erased, ErasedMe, Instance, Run, Served};
use crate::logger::Logger;
use crate::model::{Model, ModelError, ModelSpec};
use crate::state_table::{Api, Call, FmuState, Interface};
use crate::types::Status;

impl<M: Model> Instance<Cs<M>> {
    /// An FMI 3.0 step the model discarded: the model is put back to `before` (its snapshot at
    /// the start of the step), the values and the time were not changed, the instance stays in
    /// stepMode and reports terminateSimulation (the reduced ODE cannot pass the singular set
    /// the step reached: the only discard of these FMUs). A model that cannot be put back is an
    /// error.
    fn discarded(&mut self, f: &str, e: ModelError, before: Option<M::Snapshot>, t: f64) -> Status {
        let restored = match (before, self.model.as_mut()) {
            (Some(snap), Some(m)) => m.restore(&snap).map_err(|r| r.message),
            _ => Err("the model keeps no snapshot of the step's start".to_string()),
        };
        if let Err(why) = restored {
            return self
                .model_failed(f, ModelError::error(format!("{}; the step could not be undone ({why})", e.message)));
        }
        self.run.terminate_requested = true;
        self.run.last_status = Status::Discard;
        self.log.log(
            Status::Discard,
            &format!(
                "{f}: {}; the step is discarded and the FMU is as before the call (stepMode at t = {t}), terminateSimulation = true",
                e.message
            ),
        );
        Status::Discard
    }

    /// fmi2DoStep / fmi3DoStep of a co-simulation instance: the time bookkeeping, the step, the
    /// check of its outputs and the FMI 3.0 discard.
    pub(super) fn step(&mut self, t: f64, h: f64) -> Status {
        let f = self.name(Call::DoStep);
        if !t.is_finite() {
            return self.fail(Status::Error, f, &format!("currentCommunicationPoint = {t} is not finite"));
        }
        if !(h.is_finite() && h > 0.0) {
            return self.fail(Status::Error, f, &format!("communicationStepSize = {h} must be finite and > 0"));
        }
        if t + h <= t {
            return self.fail(
                Status::Error,
                f,
                &format!("communicationStepSize = {h:e} is below the resolution of the time t = {t}"),
            );
        }
        // Consecutive steps: t must be the end of the previous step (or the start time).
        let now = self.run.time;
        let tol = 1e-6 * h.max(self.run.last_h) + 16.0 * f64::EPSILON * t.abs().max(now.abs());
        if (t - now).abs() > tol {
            return self.fail(
                Status::Error,
                f,
                &format!(
                    "currentCommunicationPoint = {t} does not continue from the FMU time {now} (difference {:e} > tolerance {tol:e}): the importer skipped or repeated time; restore an FMU state to go back",
                    t - now
                ),
            );
        }
        if let Some(stop) = self.run.stop_time {
            let end = t + h;
            if end > stop + 1e-6 * h + 16.0 * f64::EPSILON * stop.abs() {
                return self.fail(
                    Status::Error,
                    f,
                    &format!(
                        "the step to t = {end} goes beyond stopTime = {stop} set by {}",
                        self.name(Call::SetupExperiment)
                    ),
                );
            }
        }
        let Some(model) = self.model.as_mut() else {
            // Unreachable through the state table and validated FMU states; refuse, never panic.
            return self.fail(
                Status::Error,
                f,
                &format!("no model is initialised; call {} and initialize again", self.name(Call::Reset)),
            );
        };
        let warning = model.step_warning(t, h);
        if let Some(w) = &warning {
            self.log.log(Status::Warning, &format!("{f}: {w}"));
        }
        // FMI 3.0: a discarded step leaves the FMU as before the call (section 2.2.3).
        let fmi3 = self.log.api() == Api::Fmi3;
        let before = (fmi3 && model.may_discard()).then(|| model.snapshot());
        if fmi3 {
            self.run.terminate_requested = false;
        }
        let result = model.do_step(&mut self.run.values, t, h);
        let result = result.and_then(|()| self.check_finite(|| format!("the step from t = {t} to {}", t + h)));
        match result {
            Ok(()) => {
                let r = &mut self.run;
                r.time = t + h;
                r.last_h = h;
                r.dirty = false;
                r.last_status = if warning.is_some() { Status::Warning } else { Status::Ok };
                r.last_successful_time = r.time;
                if self.log.debug_enabled("logAll") {
                    self.log.debug("logAll", &format!("{f}: t = {t} -> {}", self.run.time));
                }
                self.run.last_status
            }
            Err(e) if fmi3 && e.status == Status::Discard => self.discarded(f, e, before, t),
            Err(e) => {
                let st = self.model_failed(f, e);
                self.run.last_status = st;
                if st == Status::Discard {
                    self.run.terminate_requested = true;
                }
                st
            }
        }
    }
}

impl<S: Served> Erased for Instance<S> {
    fn logger(&self) -> &Logger {
        &self.log
    }
    fn spec(&self) -> &'static ModelSpec {
        self.spec
    }
    fn state(&self) -> FmuState {
        self.run.state
    }
    fn interface(&self) -> Interface {
        self.iface()
    }
    fn poison(&mut self) {
        self.run.state = FmuState::after_error(self.api());
    }

    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        match self.log.set_debug_logging(on, categories) {
            Ok(()) => Status::Ok,
            Err(e) => self.fail(Status::Error, self.name(Call::SetDebugLogging), &e),
        }
    }

    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        let f = self.name(Call::SetupExperiment);
        if !start.is_finite() {
            return self.fail(Status::Error, f, &format!("startTime = {start} is not finite"));
        }
        if let Some(s) = stop {
            if !s.is_finite() || s < start {
                return self.fail(
                    Status::Error,
                    f,
                    &format!("stopTime = {s} must be finite and >= startTime = {start}"),
                );
            }
        }
        if let Some(t) = tolerance {
            if !(t.is_finite() && t > 0.0) {
                return self.fail(Status::Error, f, &format!("tolerance = {t} must be finite and > 0"));
            }
        }
        self.run.tolerance = tolerance;
        self.run.start_time = start;
        self.run.stop_time = stop;
        self.run.time = start;
        self.log
            .debug("logEvents", &format!("{f}: startTime = {start}, stopTime = {stop:?}, tolerance = {tolerance:?}"));
        Status::Ok
    }

    fn enter_initialization_mode(&mut self) -> Status {
        self.run.state = FmuState::InitializationMode;
        self.run.time = self.run.start_time;
        self.run.dirty = true;
        self.log.debug("logEvents", self.name(Call::EnterInitializationMode));
        Status::Ok
    }

    fn exit_initialization_mode(&mut self) -> Status {
        let f = self.name(Call::ExitInitializationMode);
        let st = self.ensure_initialized(f);
        if st != Status::Ok {
            return st;
        }
        let warning = self.model.as_ref().and_then(S::init_warning);
        if let Some(w) = &warning {
            self.log.log(Status::Warning, &format!("{f}: {w}"));
        }
        if let Some(i) = self.model.as_ref().and_then(S::init_info) {
            self.log.debug("logEvents", &format!("{f}: {i}"));
        }
        let status = if warning.is_some() { Status::Warning } else { Status::Ok };
        let r = &mut self.run;
        // Model Exchange leaves initialization into event mode (FMI 2.0 section 3.2.3).
        r.state = if Self::ME { FmuState::EventMode } else { FmuState::StepComplete };
        r.time = r.start_time;
        r.last_successful_time = r.start_time;
        r.last_status = Status::Ok;
        r.event_time = r.start_time;
        r.completed = [None, None];
        self.log.debug("logEvents", &format!("{f}: initialized at t = {}", self.run.time));
        status
    }

    fn terminate(&mut self) -> Status {
        self.run.state = FmuState::Terminated;
        self.log.debug("logEvents", self.name(Call::Terminate));
        Status::Ok
    }

    fn reset(&mut self) -> Status {
        self.run = Run::start(self.spec);
        self.model = None;
        self.log.debug(
            "logEvents",
            &format!("{}: back to the instantiated state with start values", self.name(Call::Reset)),
        );
        Status::Ok
    }

    #[inline]
    fn do_step(&mut self, t: f64, h: f64) -> Status {
        S::do_step(self, t, h)
    }

    fn last_step_status(&self) -> Status {
        self.run.last_status
    }
    fn time(&self) -> f64 {
        self.run.time
    }
    fn last_successful_time(&self) -> f64 {
        self.run.last_successful_time
    }
    fn terminated_requested(&self) -> bool {
        self.run.terminate_requested
    }
    fn model_exchange(&mut self) -> Option<&mut dyn ErasedMe> {
        S::model_exchange(self)
    }
}

//! The object-safe interface the C ABI calls on an instance ([`Erased`] with its getters and
//! setters [`Access`] and FMU states [`FmuStates`], and the Model Exchange functions
//! [`ErasedMe`]); implemented by [`super::Instance`] in the files of [`super`].

use std::ffi::c_void;

use model_description::VarType;

use super::MAX_COUNT;
use crate::logger::Logger;
use crate::model::ModelSpec;
use crate::state_table::{Api, Call, FmuState, Interface};
use crate::types::Status;

/// Object-safe interface the C functions call; implemented by [`super::Instance`].
pub trait Erased: Access + FmuStates + Send {
    fn logger(&self) -> &Logger;
    fn spec(&self) -> &'static ModelSpec;
    fn state(&self) -> FmuState;
    /// The interface the instance was created for (its column of the state table).
    fn interface(&self) -> Interface;
    /// Puts the instance into the state a call that returned fmi2Error / fmi3Error (or a caught
    /// panic) leaves it in: FMI 2.0's error state, FMI 3.0's Terminated ([`FmuState::after_error`]).
    fn poison(&mut self);
    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status;
    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status;
    fn enter_initialization_mode(&mut self) -> Status;
    fn exit_initialization_mode(&mut self) -> Status;
    fn terminate(&mut self) -> Status;
    fn reset(&mut self) -> Status;
    fn do_step(&mut self, t: f64, h: f64) -> Status;
    fn last_step_status(&self) -> Status;
    /// The current communication point (the independent variable).
    fn time(&self) -> f64;
    fn last_successful_time(&self) -> f64;
    fn terminated_requested(&self) -> bool;
    /// The Model Exchange functions of a Model Exchange instance; `None` for a co-simulation one.
    fn model_exchange(&mut self) -> Option<&mut dyn ErasedMe> {
        None
    }
    /// The FMI version the instance is driven through.
    fn api(&self) -> Api {
        self.logger().api()
    }
    /// Logs and returns `status` for `function`.
    fn fail(&self, status: Status, function: &str, message: &str) -> Status {
        self.logger().log(status, &format!("{function}: {message}"));
        status
    }
    /// Consults the state table: `Err(fmi2Error)`, logged with the state and what to do, when
    /// `call` is not allowed in the current state (the caller then moves the instance to the
    /// error state, [`Erased::poison`]).
    fn check_call(&self, call: Call) -> Result<(), Status> {
        self.check_call_as(call, call.name_in(self.api()))
    }
    /// [`Erased::check_call`] for `function`, one of several functions sharing the row `call`.
    fn check_call_as(&self, call: Call, function: &str) -> Result<(), Status> {
        let (api, interface, state) = (self.api(), self.interface(), self.state());
        if call.allowed(api, interface, state) {
            Ok(())
        } else {
            let msg = call.refusal_for(api, interface, state).replacen(call.name_in(api), function, 1);
            self.logger().log(Status::Error, &msg);
            Err(Status::Error)
        }
    }
    /// Refuses a count `n` of value references (of variables of type `ty`) larger than
    /// [`MAX_COUNT`], before anything is allocated or read from the caller's arrays. A value
    /// reference may be repeated (neither standard forbids it), so the count is not bounded by
    /// the number of variables; the bound guards the work and the memory of one call.
    fn check_count(&self, function: &str, ty: VarType, n: usize) -> Result<(), Status> {
        let _ = ty;
        self.check_len(function, "nvr", n)
    }
    /// Refuses a length `n` (the argument `arg`) larger than [`MAX_COUNT`].
    fn check_len(&self, function: &str, arg: &str, n: usize) -> Result<(), Status> {
        if n <= MAX_COUNT {
            return Ok(());
        }
        let msg = format!(
            "{arg} = {n} exceeds {MAX_COUNT}, the most elements one call of this FMU takes (a bound on the work and memory of a call; value references may repeat); pass the length of the array, or split the call"
        );
        Err(self.fail(Status::Error, function, &msg))
    }
}

/// The getters and setters of an instance (values by value reference of one type).
pub trait Access {
    fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Status;
    fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> Status {
        self.get_integer_as(Call::GetInteger, vr, out)
    }
    /// fmi2GetInteger under the name (and state-table row) of `call` (fmi3GetInt64 reads the
    /// enumerations).
    fn get_integer_as(&mut self, call: Call, vr: &[u32], out: &mut [i32]) -> Status;
    fn get_boolean(&mut self, vr: &[u32], out: &mut [i32]) -> Status;
    fn get_string(&mut self, vr: &[u32], out: &mut [*const std::ffi::c_char]) -> Status;
    fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Status;
    fn set_integer(&mut self, vr: &[u32], v: &[i32]) -> Status {
        self.set_integer_as(Call::SetInteger, vr, v)
    }
    /// fmi2SetInteger under the name (and state-table row) of `call`.
    fn set_integer_as(&mut self, call: Call, vr: &[u32], v: &[i32]) -> Status;
    fn set_boolean(&mut self, vr: &[u32], v: &[i32]) -> Status;
    fn set_string(&mut self, vr: &[u32], v: &[String]) -> Status;
}

/// The FMU states of an instance (fmi2GetFMUstate ... fmi2DeSerializeFMUstate and their FMI 3.0
/// namesakes).
pub trait FmuStates {
    fn get_fmu_state(&mut self, state: &mut *mut c_void) -> Status;
    fn set_fmu_state(&mut self, state: *mut c_void) -> Status;
    fn free_fmu_state(&mut self, state: &mut *mut c_void) -> Status;
    fn serialized_size(&mut self, state: *mut c_void) -> Result<usize, Status>;
    fn serialize(&mut self, state: *mut c_void, out: &mut [u8]) -> Status;
    fn deserialize(&mut self, bytes: &[u8], state: &mut *mut c_void) -> Status;
}

/// The event information of fmi2NewDiscreteStates / fmi3UpdateDiscreteStates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_changed: bool,
    pub values_changed: bool,
    pub next_event_time: Option<f64>,
}

/// The Model Exchange functions of an instance (object-safe; [`Erased::model_exchange`]).
pub trait ErasedMe: Erased {
    fn n_states(&self) -> usize;
    fn n_event_indicators(&self) -> usize;
    fn enter_event_mode(&mut self) -> Status;
    fn new_discrete_states(&mut self, info: &mut EventInfo) -> Status;
    fn enter_continuous_time_mode(&mut self) -> Status;
    /// (enterEventMode, terminateSimulation).
    fn completed_integrator_step(&mut self) -> (Status, bool, bool);
    fn set_time(&mut self, t: f64) -> Status;
    fn set_continuous_states(&mut self, x: &[f64]) -> Status;
    fn get_derivatives(&mut self, dx: &mut [f64]) -> Status;
    fn get_event_indicators(&mut self, z: &mut [f64]) -> Status;
    fn get_continuous_states(&mut self, x: &mut [f64]) -> Status;
    fn get_nominals(&mut self, x: &mut [f64]) -> Status;
    fn directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], seed: &[f64], out: &mut [f64]) -> Status;
}

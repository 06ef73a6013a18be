//! The state machines of FMI 2.0 and FMI 3.0, co-simulation and Model Exchange, written once as
//! four tables of the calls allowed in each state (one column per version and interface, in the
//! style of the Reference-FMUs' `MASK_fmi2*`/`MASK_fmi3*` masks). Every exported function consults
//! [`Call::allowed`] before it does anything else.
//!
//! The columns follow the standards' text:
//! * FMI 2.0 co-simulation: the table of section 4.2.4 ("State Machine of Calling Sequence from
//!   Master to Slave");
//! * FMI 2.0 Model Exchange: the table of section 3.2.3 ("State Machine of Calling Sequence"),
//!   with its footnotes: fmi2SetReal in continuous-time mode for continuous inputs and
//!   continuous-time states (5), fmi2SetTime in event mode only for a pure discrete-time FMU (8;
//!   these FMUs have continuous states), fmi2GetDerivatives and fmi2GetEventIndicators in
//!   initialization mode (the FMI 2.0.1 clarification);
//! * FMI 3.0 (both interfaces): the "Allowed Function Calls" lists of the states of section 2.3
//!   (super states FMUStateSettable and Initialized, Instantiated, Initialization Mode, Event
//!   Mode, Terminated), 3.2 (Continuous-Time Mode) and 4.2 (Step Mode). A function is allowed in a
//!   state when the list of the state or of a super state containing it names it. Two places
//!   where the lists are silent: fmi3Get{VariableType} in Instantiated is in that state's table of
//!   equations ("Get variable start values ..."), not in its list, and is allowed;
//!   fmi3GetNumberOfVariableDependencies / fmi3GetVariableDependencies are placed in no state and
//!   answered in every state (with "not provided").
//!
//! The FMI 2.0 states are those of the standard's tables; steps are synchronous, so stepInProgress
//! and stepCanceled never occur and `fmi2CancelStep` (allowed only in stepInProgress) is never
//! allowed. An fmi2Error moves an instance to the error state (FMI 2.0 section 2.1.3: "the
//! simulation cannot be continued with this FMU instance"). FMI 3.0 has no error state: "If any
//! function called in super state FMUStateSettable returns fmi3Error, the FMU enters state
//! Terminated" (section 2.3.1), and no stepDiscarded state: a discarded call leaves "the FMU in the
//! same state as before the call" (section 2.2.3, fmi3Discard). [`FmuState::after_error`] is the
//! state an error leads to, [`reachable`] the states each version and interface has.
//!
//! A call that one interface has and the other does not (fmi2DoStep, the status functions, the
//! Model Exchange functions) is never allowed in an instance of the other interface. Where the
//! standard allows a call that needs a capability these FMUs do not have (clocks, structural
//! parameters, event mode in co-simulation, adjoint derivatives, ...), the table allows it and the
//! function itself refuses with the reason ("not supported: ...").

use serde::{Deserialize, Serialize};

/// Which FMI version an instance is driven through: the names of functions, states and types in
/// its messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Api {
    Fmi2,
    Fmi3,
}

/// The interface an instance was created for: its own column of the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    CoSimulation,
    ModelExchange,
}

/// The states an instance of `api` and `interface` can be in (bits of [`FmuState`]).
pub const fn reachable(api: Api, interface: Interface) -> u8 {
    match (api, interface) {
        (Api::Fmi2, Interface::CoSimulation) => I | IM | SC | SF | T | E,
        (Api::Fmi2, Interface::ModelExchange) => I | IM | EM | CT | T | E,
        (Api::Fmi3, Interface::CoSimulation) => I | IM | SC | T,
        (Api::Fmi3, Interface::ModelExchange) => I | IM | EM | CT | T,
    }
}

/// The states of an instance (FMI 2.0 names; [`FmuState::name_in`] for FMI 3.0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FmuState {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    /// FMI 2.0, after a call returned fmi2Error (or a panic was caught): only reading values (for
    /// diagnosis), restoring an FMU state, fmi2Reset and fmi2FreeInstance are allowed. FMI 3.0
    /// has no such state: an error ends in Terminated.
    Error,
    /// Model Exchange: event mode (after initialization and at every event).
    EventMode,
    /// Model Exchange: continuous-time mode (the importer's solver integrates the states).
    ContinuousTimeMode,
}

impl FmuState {
    pub const ALL: [FmuState; 8] = [
        FmuState::Instantiated,
        FmuState::InitializationMode,
        FmuState::StepComplete,
        FmuState::StepFailed,
        FmuState::Terminated,
        FmuState::Error,
        FmuState::EventMode,
        FmuState::ContinuousTimeMode,
    ];

    /// The states only a Model Exchange instance has.
    pub fn is_model_exchange(self) -> bool {
        matches!(self, FmuState::EventMode | FmuState::ContinuousTimeMode)
    }

    /// The states only a co-simulation instance has.
    pub fn is_co_simulation(self) -> bool {
        matches!(self, FmuState::StepComplete | FmuState::StepFailed)
    }

    pub fn name(self) -> &'static str {
        match self {
            FmuState::Instantiated => "instantiated",
            FmuState::InitializationMode => "initializationMode",
            FmuState::StepComplete => "stepComplete",
            FmuState::StepFailed => "stepFailed",
            FmuState::Terminated => "terminated",
            FmuState::Error => "error",
            FmuState::EventMode => "eventMode",
            FmuState::ContinuousTimeMode => "continuousTimeMode",
        }
    }

    /// The state's name in the messages of `api`.
    pub fn name_in(self, api: Api) -> &'static str {
        match (api, self) {
            (Api::Fmi2, s) => s.name(),
            (Api::Fmi3, FmuState::StepComplete) => "stepMode",
            (Api::Fmi3, FmuState::StepFailed) => "stepDiscarded",
            (Api::Fmi3, s) => s.name(),
        }
    }

    const fn bit(self) -> u8 {
        1 << self as u8
    }

    /// The state a call returning fmi2Error / fmi3Error leaves the instance in: FMI 2.0's error
    /// state, FMI 3.0's Terminated (section 2.3.1).
    pub fn after_error(api: Api) -> FmuState {
        match api {
            Api::Fmi2 => FmuState::Error,
            Api::Fmi3 => FmuState::Terminated,
        }
    }

    /// What the importer can do in this state, in the function names of `api` (appended to a
    /// refused call's message). The versions differ in their names, in what a discarded step and
    /// an error lead to (FMI 3.0: Terminated, section 2.3.1), and nowhere else.
    pub fn hint_in(self, api: Api) -> String {
        let fmi2 = api == Api::Fmi2;
        let text = match self {
            FmuState::Instantiated => "call {EnterInitializationMode} and {ExitInitializationMode} first",
            FmuState::InitializationMode => "call {ExitInitializationMode} first",
            FmuState::StepComplete => "initialization is over; call {Reset} to start a new run",
            FmuState::StepFailed if fmi2 => {
                "the last step failed; restore a state with {SetFmuState}, or call {Terminate} or {Reset}"
            }
            FmuState::StepFailed => {
                "the last step was discarded; restore a state with {SetFmuState}, or call {Terminate} or {Reset}"
            }
            FmuState::Terminated if fmi2 => "the instance is terminated; call {Reset} to simulate again",
            FmuState::Terminated => {
                "the instance is terminated (by {Terminate}, or by a call that returned fmi3Error); call {Reset} to simulate again, or restore a state saved earlier with {SetFmuState}"
            }
            FmuState::Error if fmi2 => {
                "the instance is in the error state after a call returned fmi2Error; call {Reset}, restore a state saved earlier with {SetFmuState}, or {FreeInstance}"
            }
            FmuState::Error => {
                "the instance is in the error state; call {Reset}, restore a state saved earlier with {SetFmuState}, or {FreeInstance}"
            }
            FmuState::EventMode => "in event mode call {UpdateDiscreteStates}, then {EnterContinuousTimeMode}",
            FmuState::ContinuousTimeMode => {
                "in continuous-time mode call {SetTime}, {SetContinuousStates}, {GetDerivatives}, {GetEventIndicators}, {CompletedIntegratorStep}, or {EnterEventMode}"
            }
        };
        HINT_CALLS.iter().fold(text.to_string(), |t, (key, call)| t.replace(key, call.name_in(api)))
    }
}

/// The functions [`FmuState::hint_in`] names, by their placeholder in its texts.
const HINT_CALLS: [(&str, Call); 14] = [
    ("{EnterInitializationMode}", Call::EnterInitializationMode),
    ("{ExitInitializationMode}", Call::ExitInitializationMode),
    ("{Reset}", Call::Reset),
    ("{SetFmuState}", Call::SetFmuState),
    ("{Terminate}", Call::Terminate),
    ("{FreeInstance}", Call::FreeInstance),
    ("{UpdateDiscreteStates}", Call::UpdateDiscreteStates),
    ("{EnterContinuousTimeMode}", Call::EnterContinuousTimeMode),
    ("{SetTime}", Call::SetTime),
    ("{SetContinuousStates}", Call::SetContinuousStates),
    ("{GetDerivatives}", Call::GetDerivatives),
    ("{GetEventIndicators}", Call::GetEventIndicators),
    ("{CompletedIntegratorStep}", Call::CompletedIntegratorStep),
    ("{EnterEventMode}", Call::EnterEventMode),
];

const I: u8 = FmuState::Instantiated.bit();
const IM: u8 = FmuState::InitializationMode.bit();
const SC: u8 = FmuState::StepComplete.bit();
const SF: u8 = FmuState::StepFailed.bit();
const T: u8 = FmuState::Terminated.bit();
const E: u8 = FmuState::Error.bit();
const EM: u8 = FmuState::EventMode.bit();
const CT: u8 = FmuState::ContinuousTimeMode.bit();
/// Every state (FMI 3.0: the super state FMUStateSettable).
const ANY: u8 = I | IM | SC | SF | T | E | EM | CT;
/// FMI 3.0, super state Initialized (section 2.3): Step Mode, Event Mode, Continuous-Time Mode.
const INITIALIZED: u8 = SC | EM | CT;

/// One row: `Call = "FMI 2.0 name", "FMI 3.0 name": [FMI 2.0 co-simulation, FMI 2.0 Model
/// Exchange, FMI 3.0 co-simulation, FMI 3.0 Model Exchange]`, each the states of the standard's
/// table or lists (bits outside [`reachable`] do not matter).
macro_rules! calls {
    ($($call:ident = $name:literal, $name3:literal : [$cs2:expr, $me2:expr, $cs3:expr, $me3:expr]),* $(,)?) => {
        /// A function of FMI 2.0 or FMI 3.0 that runs on an instance (one row per function, or
        /// per pair of functions that do the same in both versions).
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Call { $($call),* }
        impl Call {
            pub const ALL: &'static [Call] = &[$(Call::$call),*];
            /// The C name of the FMI 2.0 function ("" for a function only FMI 3.0 has).
            pub fn name(self) -> &'static str {
                match self { $(Call::$call => $name),* }
            }
            /// The C name of the function in `api` ("" where that version has none).
            pub fn name_in(self, api: Api) -> &'static str {
                match api {
                    Api::Fmi2 => self.name(),
                    Api::Fmi3 => match self { $(Call::$call => $name3),* },
                }
            }
            /// The row: the states of each column (the table, indexed by the call).
            fn masks(self) -> [u8; 4] {
                const ROWS: &[[u8; 4]] = &[$([$cs2, $me2, $cs3, $me3]),*];
                ROWS[self as usize]
            }
        }
    };
}

calls! {
    // Every state: FMI 2.0 tables; FMI 3.0 super state FMUStateSettable.
    SetDebugLogging = "fmi2SetDebugLogging", "fmi3SetDebugLogging": [ANY, ANY, ANY, ANY],
    FreeInstance = "fmi2FreeInstance", "fmi3FreeInstance": [ANY, ANY, ANY, ANY],
    Reset = "fmi2Reset", "fmi3Reset": [ANY, ANY, ANY, ANY],
    GetFmuState = "fmi2GetFMUstate", "fmi3GetFMUState": [ANY, ANY, ANY, ANY],
    SetFmuState = "fmi2SetFMUstate", "fmi3SetFMUState": [ANY, ANY, ANY, ANY],
    FreeFmuState = "fmi2FreeFMUstate", "fmi3FreeFMUState": [ANY, ANY, ANY, ANY],
    SerializedFmuStateSize = "fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize": [ANY, ANY, ANY, ANY],
    SerializeFmuState = "fmi2SerializeFMUstate", "fmi3SerializeFMUState": [ANY, ANY, ANY, ANY],
    DeSerializeFmuState = "fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState": [ANY, ANY, ANY, ANY],
    // FMI 3.0 carries fmi2SetupExperiment's arguments in fmi3EnterInitializationMode.
    SetupExperiment = "fmi2SetupExperiment", "fmi3EnterInitializationMode": [I, I, I, I],
    EnterInitializationMode = "fmi2EnterInitializationMode", "fmi3EnterInitializationMode": [I, I, I, I],
    ExitInitializationMode = "fmi2ExitInitializationMode", "fmi3ExitInitializationMode": [IM, IM, IM, IM],
    // FMI 3.0: super state Initialized.
    Terminate = "fmi2Terminate", "fmi3Terminate": [SC | SF, EM | CT, INITIALIZED, INITIALIZED],
    // Which variables may be set or read in which state is [`crate::Instance`]'s per-variable
    // rule (the footnotes of the FMI 2.0 tables, the FMI 3.0 lists' conditions).
    GetReal = "fmi2GetReal", "fmi3GetFloat64": [IM | SC | SF | T | E, IM | EM | CT | T | E, I | IM | INITIALIZED | T, I | IM | INITIALIZED | T],
    GetInteger = "fmi2GetInteger", "fmi3GetInt32": [IM | SC | SF | T | E, IM | EM | CT | T | E, I | IM | INITIALIZED | T, I | IM | INITIALIZED | T],
    GetBoolean = "fmi2GetBoolean", "fmi3GetBoolean": [IM | SC | SF | T | E, IM | EM | CT | T | E, I | IM | INITIALIZED | T, I | IM | INITIALIZED | T],
    GetString = "fmi2GetString", "fmi3GetString": [IM | SC | SF | T | E, IM | EM | CT | T | E, I | IM | INITIALIZED | T, I | IM | INITIALIZED | T],
    // FMI 2.0 Model Exchange: fmi2SetReal also in continuous-time mode (footnote 5), the other
    // types not; FMI 3.0: in continuous-time mode for continuous inputs and states, which only
    // Float64 variables are (the per-variable rule).
    SetReal = "fmi2SetReal", "fmi3SetFloat64": [I | IM | SC, I | IM | EM | CT, I | IM | INITIALIZED, I | IM | INITIALIZED],
    SetInteger = "fmi2SetInteger", "fmi3SetInt32": [I | IM | SC, I | IM | EM, I | IM | INITIALIZED, I | IM | INITIALIZED],
    SetBoolean = "fmi2SetBoolean", "fmi3SetBoolean": [I | IM | SC, I | IM | EM, I | IM | INITIALIZED, I | IM | INITIALIZED],
    SetString = "fmi2SetString", "fmi3SetString": [I | IM | SC, I | IM | EM, I | IM | INITIALIZED, I | IM | INITIALIZED],
    GetDirectionalDerivative = "fmi2GetDirectionalDerivative", "fmi3GetDirectionalDerivative": [IM | SC | SF | T | E, IM | EM | CT | T | E, IM | INITIALIZED | T, IM | INITIALIZED | T],
    // Co-simulation only.
    SetRealInputDerivatives = "fmi2SetRealInputDerivatives", "": [I | IM | SC, 0, 0, 0],
    GetRealOutputDerivatives = "fmi2GetRealOutputDerivatives", "fmi3GetOutputDerivatives": [SC | SF | T | E, 0, SC | T, 0],
    DoStep = "fmi2DoStep", "fmi3DoStep": [SC, 0, SC, 0],
    CancelStep = "fmi2CancelStep", "": [0, 0, 0, 0],
    GetStatus = "fmi2GetStatus", "": [SC | SF | T, 0, 0, 0],
    GetRealStatus = "fmi2GetRealStatus", "": [SC | SF | T, 0, 0, 0],
    GetIntegerStatus = "fmi2GetIntegerStatus", "": [SC | SF | T, 0, 0, 0],
    GetBooleanStatus = "fmi2GetBooleanStatus", "": [SC | SF | T, 0, 0, 0],
    GetStringStatus = "fmi2GetStringStatus", "": [SC | SF | T, 0, 0, 0],
    // FMI 3.0 only. The enumerations are read and written as Int64.
    GetInt64 = "", "fmi3GetInt64": [0, 0, I | IM | INITIALIZED | T, I | IM | INITIALIZED | T],
    SetInt64 = "", "fmi3SetInt64": [0, 0, I | IM | INITIALIZED, I | IM | INITIALIZED],
    // The types no variable of these FMUs has: a call names its value references as unknown.
    GetOtherType = "", "fmi3Get<Float32|Int8|UInt8|Int16|UInt16|UInt32|UInt64|Binary>": [0, 0, I | IM | INITIALIZED | T, I | IM | INITIALIZED | T],
    SetOtherType = "", "fmi3Set<Float32|Int8|UInt8|Int16|UInt16|UInt32|UInt64|Binary>": [0, 0, I | IM | INITIALIZED, I | IM | INITIALIZED],
    // Clocks: fmi3GetClock and fmi3SetClock in Event Mode (the FMUs have no Clock variables).
    GetClock = "", "fmi3GetClock": [0, 0, EM, EM],
    SetClock = "", "fmi3SetClock": [0, 0, EM, EM],
    GetAdjointDerivative = "", "fmi3GetAdjointDerivative": [0, 0, IM | INITIALIZED | T, IM | INITIALIZED | T],
    GetVariableDependencies = "", "fmi3GetNumberOfVariableDependencies/fmi3GetVariableDependencies": [0, 0, ANY, ANY],
    // Model Exchange (FMI 2.0 section 3.2.3, FMI 3.0 sections 2.3 and 3.2). FMI 2.0 enters event
    // mode from event mode too, FMI 3.0 from Continuous-Time Mode only (and in co-simulation from
    // Step Mode, when eventModeUsed, which these FMUs never allow).
    EnterEventMode = "fmi2EnterEventMode", "fmi3EnterEventMode": [0, EM | CT, SC, CT],
    UpdateDiscreteStates = "fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates": [0, EM, EM, EM],
    EnterContinuousTimeMode = "fmi2EnterContinuousTimeMode", "fmi3EnterContinuousTimeMode": [0, EM, 0, EM],
    CompletedIntegratorStep = "fmi2CompletedIntegratorStep", "fmi3CompletedIntegratorStep": [0, CT, 0, CT],
    SetTime = "fmi2SetTime", "fmi3SetTime": [0, CT, 0, CT],
    SetContinuousStates = "fmi2SetContinuousStates", "fmi3SetContinuousStates": [0, CT, 0, CT],
    GetDerivatives = "fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives": [0, IM | EM | CT | T | E, 0, IM | EM | CT | T],
    GetEventIndicators = "fmi2GetEventIndicators", "fmi3GetEventIndicators": [0, IM | EM | CT | T | E, 0, IM | EM | CT | T],
    GetContinuousStates = "fmi2GetContinuousStates", "fmi3GetContinuousStates": [0, IM | EM | CT | T | E, 0, IM | EM | CT | T],
    // FMI 3.0: the lists of Initialization Mode, the super state Initialized and Terminated.
    GetNominals = "fmi2GetNominalsOfContinuousStates", "fmi3GetNominalsOfContinuousStates": [0, I | IM | EM | CT | T | E, 0, IM | INITIALIZED | T],
    // FMI 3.0: the lists of Instantiated and Event Mode ("Not allowed in Co-Simulation").
    GetNumberOf = "", "fmi3GetNumberOfContinuousStates/fmi3GetNumberOfEventIndicators": [0, 0, 0, I | EM],
    // Step mode of an event-mode co-simulation (from Event Mode, which a co-simulation instance of
    // these FMUs never reaches).
    EnterStepMode = "", "fmi3EnterStepMode": [0, 0, EM, 0],
    // Capabilities these FMUs do not have: providesEvaluateDiscreteStates="false", no structural
    // parameters, no clocks, no Scheduled Execution.
    EvaluateDiscreteStates = "", "fmi3EvaluateDiscreteStates": [0, 0, EM, EM],
    EnterConfigurationMode = "", "fmi3EnterConfigurationMode": [0, 0, I | SC | EM, I | EM],
    ExitConfigurationMode = "", "fmi3ExitConfigurationMode": [0, 0, 0, 0],
    // Initialization Mode lists fmi3Get/SetShift and fmi3Get/SetInterval, Event Mode fmi3GetInterval.
    GetInterval = "", "fmi3GetInterval<Decimal|Fraction>": [0, 0, IM | EM, IM | EM],
    ClockIntervals = "", "fmi3<GetShift|SetShift|SetInterval><Decimal|Fraction>": [0, 0, IM, IM],
    ActivateModelPartition = "", "fmi3ActivateModelPartition": [0, 0, 0, 0],
}

fn column(api: Api, interface: Interface) -> usize {
    match (api, interface) {
        (Api::Fmi2, Interface::CoSimulation) => 0,
        (Api::Fmi2, Interface::ModelExchange) => 1,
        (Api::Fmi3, Interface::CoSimulation) => 2,
        (Api::Fmi3, Interface::ModelExchange) => 3,
    }
}

impl Interface {
    pub fn name(self) -> &'static str {
        match self {
            Interface::CoSimulation => "co-simulation",
            Interface::ModelExchange => "Model Exchange",
        }
    }

    fn other(self) -> Interface {
        match self {
            Interface::CoSimulation => Interface::ModelExchange,
            Interface::ModelExchange => Interface::CoSimulation,
        }
    }
}

impl Call {
    /// The states of `api` and `interface` this call is allowed in (bits of [`FmuState`]).
    pub fn mask(self, api: Api, interface: Interface) -> u8 {
        self.masks()[column(api, interface)] & reachable(api, interface)
    }

    /// Whether the standard of `api` allows this call in `state` of an instance of `interface`.
    pub fn allowed(self, api: Api, interface: Interface, state: FmuState) -> bool {
        self.mask(api, interface) & state.bit() != 0
    }

    /// Whether FMI 2.0 co-simulation allows this call in `state`.
    pub fn allowed_in(self, state: FmuState) -> bool {
        self.allowed(Api::Fmi2, Interface::CoSimulation, state)
    }

    /// Whether `api`'s standard allows this call in `state` of a co-simulation instance, or of a
    /// Model Exchange instance for the states only Model Exchange has.
    pub fn allowed_in_api(self, api: Api, state: FmuState) -> bool {
        let interface = if state.is_model_exchange() { Interface::ModelExchange } else { Interface::CoSimulation };
        self.allowed(api, interface, state)
    }

    /// The states this call is allowed in (FMI 2.0 co-simulation), for messages and tests.
    pub fn allowed_states(self) -> Vec<FmuState> {
        self.allowed_states_for(Api::Fmi2, Interface::CoSimulation)
    }

    /// The states of a co-simulation instance of `api` this call is allowed in.
    pub fn allowed_states_in(self, api: Api) -> Vec<FmuState> {
        self.allowed_states_for(api, Interface::CoSimulation)
    }

    /// The states of an instance of `api` and `interface` this call is allowed in.
    pub fn allowed_states_for(self, api: Api, interface: Interface) -> Vec<FmuState> {
        FmuState::ALL.iter().copied().filter(|&s| self.allowed(api, interface, s)).collect()
    }

    /// The message of a call refused in `state` of an instance of `api` and `interface`: the
    /// function, the state, where it is allowed, and what to do instead.
    pub fn refusal_for(self, api: Api, interface: Interface, state: FmuState) -> String {
        let allowed: Vec<&str> = self.allowed_states_for(api, interface).iter().map(|s| s.name_in(api)).collect();
        let other = self.mask(api, interface.other()) != 0;
        let allowed = if !allowed.is_empty() {
            format!("in: {}", allowed.join(", "))
        } else if other {
            // A function of the other interface.
            match (self, interface) {
                (Call::EnterEventMode | Call::UpdateDiscreteStates, Interface::CoSimulation) => {
                    "in no state of a co-simulation instance: a Model Exchange function; this co-simulation instance has no event mode (hasEventMode=\"false\")".to_string()
                }
                _ => format!(
                    "in no state of a {} instance: a {} function; this is a {} instance",
                    interface.name(),
                    interface.other().name(),
                    interface.name()
                ),
            }
        } else {
            match self {
                Call::CancelStep => "in no state of this FMU: steps are synchronous, no step is ever in progress",
                Call::EnterStepMode => {
                    "in no state of this FMU: its co-simulation has no event mode (hasEventMode=\"false\"), so there is no step mode to return to, and Model Exchange has no step mode"
                }
                Call::ExitConfigurationMode => "in no state of this FMU: it has no structural parameters",
                Call::ActivateModelPartition => "in no state of this FMU: it has no clocks (no Scheduled Execution)",
                _ => "in no state of this instance",
            }
            .to_string()
        };
        format!(
            "{}: not allowed in state {} (allowed {allowed}); {}",
            self.name_in(api),
            state.name_in(api),
            state.hint_in(api)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_hint_names_its_functions_in_the_version_of_the_message() {
        for api in [Api::Fmi2, Api::Fmi3] {
            let (own, other) = if api == Api::Fmi2 { ("fmi2", "fmi3") } else { ("fmi3", "fmi2") };
            for s in FmuState::ALL {
                let h = s.hint_in(api);
                assert!(!h.contains('{'), "{}: a placeholder is left in {h}", s.name());
                assert!(h.contains(own) && !h.contains(other), "{}: {h}", s.name());
            }
        }
    }

    #[test]
    fn error_state_allows_only_reading_restoring_reset_and_free() {
        let in_error: Vec<&str> = Call::ALL
            .iter()
            .filter(|c| c.allowed_in(FmuState::Error))
            .map(|c| c.name())
            .filter(|n| !n.is_empty())
            .collect();
        // The rule of FmuState::Error, one group a line, in the table's order.
        #[rustfmt::skip]
        let rule = [
            // Logging and leaving the instance.
            "fmi2SetDebugLogging", "fmi2FreeInstance", "fmi2Reset",
            // Restoring an FMU state.
            "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
            // Reading values and derivatives (for diagnosis).
            "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString",
            "fmi2GetDirectionalDerivative", "fmi2GetRealOutputDerivatives",
        ];
        assert_eq!(in_error, rule);
        assert!(!Call::GetStatus.allowed_in(FmuState::Instantiated));
        assert!(!Call::GetStatus.allowed_in(FmuState::InitializationMode));
        assert!(Call::GetBooleanStatus.allowed_in(FmuState::StepFailed));
        assert!(Call::CancelStep.allowed_states().is_empty());
    }

    #[test]
    fn an_error_ends_the_instance_in_each_version_and_each_interface_has_its_own_states() {
        assert_eq!(FmuState::after_error(Api::Fmi2), FmuState::Error);
        assert_eq!(FmuState::after_error(Api::Fmi3), FmuState::Terminated);
        for interface in [Interface::CoSimulation, Interface::ModelExchange] {
            // FMI 3.0 has neither an error state nor stepDiscarded.
            let r = reachable(Api::Fmi3, interface);
            assert_eq!(r & (FmuState::Error.bit() | FmuState::StepFailed.bit()), 0);
            // Every call's row stays within the states of its column.
            for c in Call::ALL {
                for api in [Api::Fmi2, Api::Fmi3] {
                    assert_eq!(c.mask(api, interface) & !reachable(api, interface), 0, "{c:?}");
                }
            }
        }
        // A function of the other interface says so.
        let m = Call::GetStatus.refusal_for(Api::Fmi2, Interface::ModelExchange, FmuState::Terminated);
        assert!(m.contains("allowed in no state of a Model Exchange instance: a co-simulation function"), "{m}");
        let m = Call::DoStep.refusal_for(Api::Fmi3, Interface::ModelExchange, FmuState::EventMode);
        assert!(m.starts_with("fmi3DoStep: not allowed in state eventMode"), "{m}");
        // FMI 3.0 Model Exchange enters event mode from continuous-time mode only, FMI 2.0 from
        // event mode too.
        assert!(!Call::EnterEventMode.allowed(Api::Fmi3, Interface::ModelExchange, FmuState::EventMode));
        assert!(Call::EnterEventMode.allowed(Api::Fmi2, Interface::ModelExchange, FmuState::EventMode));
    }

    #[test]
    fn fmi3_rows_name_fmi3_functions_and_states() {
        assert_eq!(Call::GetReal.name_in(Api::Fmi3), "fmi3GetFloat64");
        assert_eq!(FmuState::StepComplete.name_in(Api::Fmi3), "stepMode");
        let m = Call::DoStep.refusal_for(Api::Fmi3, Interface::CoSimulation, FmuState::Instantiated);
        assert!(m.starts_with("fmi3DoStep: not allowed in state instantiated (allowed in: stepMode)"), "{m}");
        assert!(!m.contains("fmi2"), "{m}");
        // FMI 3.0 reads start values in instantiated, FMI 2.0 does not.
        assert!(Call::GetReal.allowed_in_api(Api::Fmi3, FmuState::Instantiated));
        assert!(!Call::GetReal.allowed_in(FmuState::Instantiated));
        let e = Call::EnterEventMode.refusal_for(Api::Fmi2, Interface::CoSimulation, FmuState::StepComplete);
        assert!(e.contains("hasEventMode"), "{e}");
        // Every FMI 3.0 name is an FMI 3.0 function, every FMI 2.0 name an FMI 2.0 one.
        for c in Call::ALL {
            assert!(c.name().is_empty() || c.name().starts_with("fmi2"));
            assert!(c.name_in(Api::Fmi3).is_empty() || c.name_in(Api::Fmi3).starts_with("fmi3"));
        }
    }
}

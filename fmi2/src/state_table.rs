//! The co-simulation state machine of FMI 2.0 and FMI 3.0, written once as a table of the calls
//! allowed in each state (in the style of the Reference-FMUs' `MASK_fmi2*`/`MASK_fmi3*` masks).
//! Every exported function consults [`Call::allowed_in`] before it does anything else.
//!
//! The states are those of the FMI 2.0 standard, section 4.2.4, and of the FMI 3.0 standard,
//! section 4.2.1 (co-simulation without event mode), for the states this implementation can be
//! in; the two standards differ only in names ([`Api`]): FMI 2.0's stepComplete is FMI 3.0's Step
//! Mode, fmi2SetupExperiment's arguments are fmi3EnterInitializationMode's. Steps are synchronous,
//! so stepInProgress and stepCanceled never occur, and `fmi2CancelStep` (allowed only in
//! stepInProgress) is never allowed. The functions FMI 3.0 adds (configuration mode, clocks, the
//! other integer and float types) have their rows here too. Model Exchange (FMI 2.0 section
//! 3.2.3, FMI 3.0 section 3.2) adds its states, eventMode and continuousTimeMode, and its rows:
//! a Model Exchange instance leaves initialization into eventMode and never reaches stepComplete,
//! a co-simulation instance never reaches the Model Exchange states.

use serde::{Deserialize, Serialize};

/// Which FMI version an instance is driven through: the names of functions, states and types in
/// its messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Api {
    Fmi2,
    Fmi3,
}

/// The co-simulation states of an instance (FMI 2.0 names; [`FmuState::name_in`] for FMI 3.0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FmuState {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    /// After a computation failed with fmi2Error (or a panic was caught): only reading values (for
    /// diagnosis), restoring an FMU state, fmi2Reset and fmi2FreeInstance are allowed.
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

    /// What the importer can do in this state, in the function names of `api`.
    pub fn hint_in(self, api: Api) -> &'static str {
        match api {
            Api::Fmi2 => self.hint(),
            Api::Fmi3 => match self {
                FmuState::Instantiated => "call fmi3EnterInitializationMode and fmi3ExitInitializationMode first",
                FmuState::InitializationMode => "call fmi3ExitInitializationMode first",
                FmuState::StepComplete => "initialization is over; call fmi3Reset to start a new run",
                FmuState::StepFailed => {
                    "the last step was discarded; restore a state with fmi3SetFMUState, or call fmi3Terminate or fmi3Reset"
                }
                FmuState::Terminated => "the instance is terminated; call fmi3Reset to simulate again",
                FmuState::Error => {
                    "the instance is in the error state after a failed computation; call fmi3Reset, restore a state saved earlier with fmi3SetFMUState, or fmi3FreeInstance"
                }
                FmuState::EventMode => "in event mode call fmi3UpdateDiscreteStates, then fmi3EnterContinuousTimeMode",
                FmuState::ContinuousTimeMode => {
                    "in continuous-time mode call fmi3SetTime, fmi3SetContinuousStates, fmi3GetContinuousStateDerivatives, fmi3GetEventIndicators, fmi3CompletedIntegratorStep, or fmi3EnterEventMode"
                }
            },
        }
    }

    /// What the importer can do in this state (appended to a refused call's message).
    pub fn hint(self) -> &'static str {
        match self {
            FmuState::Instantiated => "call fmi2EnterInitializationMode and fmi2ExitInitializationMode first",
            FmuState::InitializationMode => "call fmi2ExitInitializationMode first",
            FmuState::StepComplete => "initialization is over; call fmi2Reset to start a new run",
            FmuState::StepFailed => {
                "the last step failed; restore a state with fmi2SetFMUstate, or call fmi2Terminate or fmi2Reset"
            }
            FmuState::Terminated => "the instance is terminated; call fmi2Reset to simulate again",
            FmuState::Error => {
                "the instance is in the error state after a failed computation; call fmi2Reset, restore a state saved earlier with fmi2SetFMUstate, or fmi2FreeInstance"
            }
            FmuState::EventMode => "in event mode call fmi2NewDiscreteStates, then fmi2EnterContinuousTimeMode",
            FmuState::ContinuousTimeMode => {
                "in continuous-time mode call fmi2SetTime, fmi2SetContinuousStates, fmi2GetDerivatives, fmi2GetEventIndicators, fmi2CompletedIntegratorStep, or fmi2EnterEventMode"
            }
        }
    }
}

const I: u8 = FmuState::Instantiated.bit();
const IM: u8 = FmuState::InitializationMode.bit();
const SC: u8 = FmuState::StepComplete.bit();
const SF: u8 = FmuState::StepFailed.bit();
const T: u8 = FmuState::Terminated.bit();
const E: u8 = FmuState::Error.bit();
const EM: u8 = FmuState::EventMode.bit();
const CT: u8 = FmuState::ContinuousTimeMode.bit();
const ANY: u8 = I | IM | SC | SF | T | E | EM | CT;
/// Reading values: from initialization mode on; after a failure for diagnosis only.
const GET: u8 = IM | SC | SF | T | E | EM | CT;
/// Setting values (which variables: [`crate::Instance`]'s per-variable rules, FMI 2.0 sections
/// 3.2.3 and 4.2.4).
const SET: u8 = I | IM | SC | EM | CT;
/// Reading the continuous states and event indicators (Model Exchange, section 3.2.3; not in the
/// error state, where only values are read for diagnosis).
const ME_GET: u8 = IM | EM | CT | T;
/// The status functions: after a step (stepComplete, stepFailed, terminated).
const STATUS: u8 = SC | SF | T;

macro_rules! calls {
    ($($call:ident = $name:literal, $name3:literal : $mask:expr),* $(,)?) => {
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
            fn mask(self) -> u8 {
                match self { $(Call::$call => $mask),* }
            }
        }
    };
}

calls! {
    SetDebugLogging = "fmi2SetDebugLogging", "fmi3SetDebugLogging": ANY,
    FreeInstance = "fmi2FreeInstance", "fmi3FreeInstance": ANY,
    SetupExperiment = "fmi2SetupExperiment", "fmi3EnterInitializationMode": I,
    EnterInitializationMode = "fmi2EnterInitializationMode", "fmi3EnterInitializationMode": I,
    ExitInitializationMode = "fmi2ExitInitializationMode", "fmi3ExitInitializationMode": IM,
    Terminate = "fmi2Terminate", "fmi3Terminate": SC | SF | EM | CT,
    Reset = "fmi2Reset", "fmi3Reset": ANY,
    GetReal = "fmi2GetReal", "fmi3GetFloat64": GET,
    GetInteger = "fmi2GetInteger", "fmi3GetInt32": GET,
    GetBoolean = "fmi2GetBoolean", "fmi3GetBoolean": GET,
    GetString = "fmi2GetString", "fmi3GetString": GET,
    SetReal = "fmi2SetReal", "fmi3SetFloat64": SET,
    SetInteger = "fmi2SetInteger", "fmi3SetInt32": SET,
    SetBoolean = "fmi2SetBoolean", "fmi3SetBoolean": SET,
    SetString = "fmi2SetString", "fmi3SetString": SET,
    GetFmuState = "fmi2GetFMUstate", "fmi3GetFMUState": ANY,
    SetFmuState = "fmi2SetFMUstate", "fmi3SetFMUState": ANY,
    FreeFmuState = "fmi2FreeFMUstate", "fmi3FreeFMUState": ANY,
    SerializedFmuStateSize = "fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize": ANY,
    SerializeFmuState = "fmi2SerializeFMUstate", "fmi3SerializeFMUState": ANY,
    DeSerializeFmuState = "fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState": ANY,
    GetDirectionalDerivative = "fmi2GetDirectionalDerivative", "fmi3GetDirectionalDerivative": GET,
    SetRealInputDerivatives = "fmi2SetRealInputDerivatives", "": I | IM | SC,
    GetRealOutputDerivatives = "fmi2GetRealOutputDerivatives", "fmi3GetOutputDerivatives": SC | SF | T | E,
    DoStep = "fmi2DoStep", "fmi3DoStep": SC,
    CancelStep = "fmi2CancelStep", "": 0,
    GetStatus = "fmi2GetStatus", "": STATUS,
    GetRealStatus = "fmi2GetRealStatus", "": STATUS,
    GetIntegerStatus = "fmi2GetIntegerStatus", "": STATUS,
    GetBooleanStatus = "fmi2GetBooleanStatus", "": STATUS,
    GetStringStatus = "fmi2GetStringStatus", "": STATUS,
    // FMI 3.0 only. The enumerations are read and written as Int64.
    GetInt64 = "", "fmi3GetInt64": GET,
    SetInt64 = "", "fmi3SetInt64": SET,
    // The types no variable of these FMUs has: a call names its value references as unknown.
    GetOtherType = "", "fmi3Get<Float32|Int8|UInt8|Int16|UInt16|UInt32|UInt64|Binary|Clock>": GET,
    SetOtherType = "", "fmi3Set<Float32|Int8|UInt8|Int16|UInt16|UInt32|UInt64|Binary|Clock>": SET,
    GetAdjointDerivative = "", "fmi3GetAdjointDerivative": GET,
    GetVariableDependencies = "", "fmi3GetNumberOfVariableDependencies/fmi3GetVariableDependencies": GET,
    // Model Exchange (FMI 2.0 section 3.2.3, FMI 3.0 section 3.2; the Reference-FMUs' masks except
    // the error state): event mode and continuous-time mode exist only in a Model Exchange
    // instance, so a co-simulation instance (hasEventMode="false") never reaches them.
    EnterEventMode = "fmi2EnterEventMode", "fmi3EnterEventMode": EM | CT,
    UpdateDiscreteStates = "fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates": EM,
    EnterContinuousTimeMode = "fmi2EnterContinuousTimeMode", "fmi3EnterContinuousTimeMode": EM,
    CompletedIntegratorStep = "fmi2CompletedIntegratorStep", "fmi3CompletedIntegratorStep": CT,
    SetTime = "fmi2SetTime", "fmi3SetTime": EM | CT,
    SetContinuousStates = "fmi2SetContinuousStates", "fmi3SetContinuousStates": CT,
    GetDerivatives = "fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives": EM | CT | T,
    GetEventIndicators = "fmi2GetEventIndicators", "fmi3GetEventIndicators": ME_GET,
    GetContinuousStates = "fmi2GetContinuousStates", "fmi3GetContinuousStates": ME_GET,
    GetNominals = "fmi2GetNominalsOfContinuousStates", "fmi3GetNominalsOfContinuousStates": I | EM | CT | T,
    GetNumberOf = "", "fmi3GetNumberOfContinuousStates/fmi3GetNumberOfEventIndicators": I | IM | EM | CT | T | E,
    // Step mode of an event-mode co-simulation, configuration mode (no structural parameters),
    // clocks and discrete-state evaluation (none): never allowed.
    EnterStepMode = "", "fmi3EnterStepMode": 0,
    EvaluateDiscreteStates = "", "fmi3EvaluateDiscreteStates": 0,
    EnterConfigurationMode = "", "fmi3EnterConfigurationMode": 0,
    ExitConfigurationMode = "", "fmi3ExitConfigurationMode": 0,
    ClockIntervals = "", "fmi3<Get|Set><Interval|Shift><Decimal|Fraction>": 0,
    ActivateModelPartition = "", "fmi3ActivateModelPartition": 0,
}

impl Call {
    /// Whether the FMI 2.0 standard allows this call in `state`.
    pub fn allowed_in(self, state: FmuState) -> bool {
        self.allowed_in_api(Api::Fmi2, state)
    }

    /// The row of this call for `api`: the FMI 2.0 mask, except that FMI 3.0 reads values in
    /// instantiated too (the start values; section 3.2 of FMI 3.0, as the Reference-FMUs'
    /// `MASK_fmi3GetFloat64`). Which variables may be read there is [`crate::Instance`]'s rule.
    fn mask_in(self, api: Api) -> u8 {
        match (api, self) {
            // FMI 3.0 reads the derivatives in initialization mode too (MASK_fmi3GetContinuousStateDerivatives).
            (Api::Fmi3, Call::GetDerivatives) => ME_GET,
            (
                Api::Fmi3,
                Call::GetReal
                | Call::GetInteger
                | Call::GetBoolean
                | Call::GetString
                | Call::GetInt64
                | Call::GetOtherType,
            ) => GET | I,
            _ => self.mask(),
        }
    }

    /// Whether `api`'s standard allows this call in `state`.
    pub fn allowed_in_api(self, api: Api, state: FmuState) -> bool {
        self.mask_in(api) & state.bit() != 0
    }

    /// The states this call is allowed in (FMI 2.0), for messages and tests.
    pub fn allowed_states(self) -> Vec<FmuState> {
        self.allowed_states_in(Api::Fmi2)
    }

    /// The states this call is allowed in under `api`.
    pub fn allowed_states_in(self, api: Api) -> Vec<FmuState> {
        FmuState::ALL.iter().copied().filter(|&s| self.allowed_in_api(api, s)).collect()
    }

    /// The message of a call refused in `state`: the function, the state, where it is allowed, and
    /// what to do instead.
    pub fn refusal(self, state: FmuState) -> String {
        self.refusal_in(Api::Fmi2, state)
    }

    /// [`Call::refusal`] in the names of `api`.
    pub fn refusal_in(self, api: Api, state: FmuState) -> String {
        let allowed: Vec<&str> = self.allowed_states_in(api).iter().map(|s| s.name_in(api)).collect();
        let allowed = if allowed.is_empty() {
            match self {
                Call::CancelStep => "in no state of this FMU: steps are synchronous, no step is ever in progress",
                Call::EnterStepMode => {
                    "in no state of this FMU: its co-simulation has no event mode (hasEventMode=\"false\"), so there is no step mode to return to, and Model Exchange has no step mode"
                }
                Call::EnterConfigurationMode | Call::ExitConfigurationMode => {
                    "in no state of this FMU: it has no structural parameters"
                }
                Call::EvaluateDiscreteStates | Call::ClockIntervals | Call::ActivateModelPartition => {
                    "in no state of this FMU: it has no clocks and no discrete states"
                }
                _ => "in no state of this instance",
            }
            .to_string()
        } else {
            format!("in: {}", allowed.join(", "))
        };
        // A Model Exchange function called in a state only a co-simulation instance has.
        let only_me = self.allowed_states_in(api).iter().any(|s| s.is_model_exchange())
            && !self.allowed_states_in(api).iter().any(|s| s.is_co_simulation());
        let allowed = if only_me && state.is_co_simulation() {
            match self {
                Call::EnterEventMode | Call::UpdateDiscreteStates => format!(
                    "{allowed}: a Model Exchange function; this co-simulation instance has no event mode (hasEventMode=\"false\")"
                ),
                _ => format!("{allowed}: a Model Exchange function; this is a co-simulation instance"),
            }
        } else {
            allowed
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
            // Reading values (for diagnosis).
            "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString",
            // Restoring an FMU state.
            "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
            // Reading derivatives (for diagnosis).
            "fmi2GetDirectionalDerivative", "fmi2GetRealOutputDerivatives",
        ];
        assert_eq!(in_error, rule);
        assert!(!Call::GetStatus.allowed_in(FmuState::Instantiated));
        assert!(!Call::GetStatus.allowed_in(FmuState::InitializationMode));
        assert!(Call::GetBooleanStatus.allowed_in(FmuState::StepFailed));
        assert!(Call::CancelStep.allowed_states().is_empty());
    }

    #[test]
    fn fmi3_rows_name_fmi3_functions_and_states() {
        assert_eq!(Call::GetReal.name_in(Api::Fmi3), "fmi3GetFloat64");
        assert_eq!(FmuState::StepComplete.name_in(Api::Fmi3), "stepMode");
        let m = Call::DoStep.refusal_in(Api::Fmi3, FmuState::Instantiated);
        assert!(m.starts_with("fmi3DoStep: not allowed in state instantiated (allowed in: stepMode)"), "{m}");
        assert!(!m.contains("fmi2"), "{m}");
        // FMI 3.0 reads start values in instantiated, FMI 2.0 does not.
        assert!(Call::GetReal.allowed_in_api(Api::Fmi3, FmuState::Instantiated));
        assert!(!Call::GetReal.allowed_in(FmuState::Instantiated));
        let e = Call::EnterEventMode.refusal_in(Api::Fmi3, FmuState::StepComplete);
        assert!(e.contains("hasEventMode"), "{e}");
        // Every FMI 3.0 name is an FMI 3.0 function, every FMI 2.0 name an FMI 2.0 one.
        for c in Call::ALL {
            assert!(c.name().is_empty() || c.name().starts_with("fmi2"));
            assert!(c.name_in(Api::Fmi3).is_empty() || c.name_in(Api::Fmi3).starts_with("fmi3"));
        }
    }
}

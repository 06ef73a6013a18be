//! The FMI 2.0 co-simulation state machine, written once as a table of the calls allowed in each
//! state (in the style of the Reference-FMUs' `MASK_fmi2*` masks). Every exported function consults
//! [`Call::allowed_in`] before it does anything else.
//!
//! The table is that of the FMI 2.0 standard, section 4.2.4, for the states this implementation can
//! be in. Steps are synchronous, so stepInProgress and stepCanceled never occur, and
//! `fmi2CancelStep` (allowed only in stepInProgress) is never allowed.

use serde::{Deserialize, Serialize};

/// The FMI 2.0 co-simulation states of an instance.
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
}

impl FmuState {
    pub const ALL: [FmuState; 6] = [
        FmuState::Instantiated,
        FmuState::InitializationMode,
        FmuState::StepComplete,
        FmuState::StepFailed,
        FmuState::Terminated,
        FmuState::Error,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FmuState::Instantiated => "instantiated",
            FmuState::InitializationMode => "initializationMode",
            FmuState::StepComplete => "stepComplete",
            FmuState::StepFailed => "stepFailed",
            FmuState::Terminated => "terminated",
            FmuState::Error => "error",
        }
    }

    const fn bit(self) -> u8 {
        1 << self as u8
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
        }
    }
}

const I: u8 = FmuState::Instantiated.bit();
const IM: u8 = FmuState::InitializationMode.bit();
const SC: u8 = FmuState::StepComplete.bit();
const SF: u8 = FmuState::StepFailed.bit();
const T: u8 = FmuState::Terminated.bit();
const E: u8 = FmuState::Error.bit();
const ANY: u8 = I | IM | SC | SF | T | E;
/// Reading values: from initialization mode on; after a failure for diagnosis only.
const GET: u8 = IM | SC | SF | T | E;
/// Setting values (which variables: [`crate::Instance`]'s per-variable rules, section 4.2.4).
const SET: u8 = I | IM | SC;
/// The status functions: after a step (stepComplete, stepFailed, terminated).
const STATUS: u8 = SC | SF | T;

macro_rules! calls {
    ($($call:ident = $name:literal : $mask:expr),* $(,)?) => {
        /// An FMI 2.0 co-simulation function that runs on an instance.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Call { $($call),* }
        impl Call {
            pub const ALL: &'static [Call] = &[$(Call::$call),*];
            /// The C name of the function.
            pub fn name(self) -> &'static str {
                match self { $(Call::$call => $name),* }
            }
            fn mask(self) -> u8 {
                match self { $(Call::$call => $mask),* }
            }
        }
    };
}

calls! {
    SetDebugLogging = "fmi2SetDebugLogging": ANY,
    FreeInstance = "fmi2FreeInstance": ANY,
    SetupExperiment = "fmi2SetupExperiment": I,
    EnterInitializationMode = "fmi2EnterInitializationMode": I,
    ExitInitializationMode = "fmi2ExitInitializationMode": IM,
    Terminate = "fmi2Terminate": SC | SF,
    Reset = "fmi2Reset": ANY,
    GetReal = "fmi2GetReal": GET,
    GetInteger = "fmi2GetInteger": GET,
    GetBoolean = "fmi2GetBoolean": GET,
    GetString = "fmi2GetString": GET,
    SetReal = "fmi2SetReal": SET,
    SetInteger = "fmi2SetInteger": SET,
    SetBoolean = "fmi2SetBoolean": SET,
    SetString = "fmi2SetString": SET,
    GetFmuState = "fmi2GetFMUstate": ANY,
    SetFmuState = "fmi2SetFMUstate": ANY,
    FreeFmuState = "fmi2FreeFMUstate": ANY,
    SerializedFmuStateSize = "fmi2SerializedFMUstateSize": ANY,
    SerializeFmuState = "fmi2SerializeFMUstate": ANY,
    DeSerializeFmuState = "fmi2DeSerializeFMUstate": ANY,
    GetDirectionalDerivative = "fmi2GetDirectionalDerivative": GET,
    SetRealInputDerivatives = "fmi2SetRealInputDerivatives": SET,
    GetRealOutputDerivatives = "fmi2GetRealOutputDerivatives": SC | SF | T | E,
    DoStep = "fmi2DoStep": SC,
    CancelStep = "fmi2CancelStep": 0,
    GetStatus = "fmi2GetStatus": STATUS,
    GetRealStatus = "fmi2GetRealStatus": STATUS,
    GetIntegerStatus = "fmi2GetIntegerStatus": STATUS,
    GetBooleanStatus = "fmi2GetBooleanStatus": STATUS,
    GetStringStatus = "fmi2GetStringStatus": STATUS,
}

impl Call {
    /// Whether the standard allows this call in `state`.
    pub fn allowed_in(self, state: FmuState) -> bool {
        self.mask() & state.bit() != 0
    }

    /// The states this call is allowed in, for messages and tests.
    pub fn allowed_states(self) -> Vec<FmuState> {
        FmuState::ALL.iter().copied().filter(|&s| self.allowed_in(s)).collect()
    }

    /// The message of a call refused in `state`: the function, the state, where it is allowed, and
    /// what to do instead.
    pub fn refusal(self, state: FmuState) -> String {
        let allowed: Vec<&str> = self.allowed_states().iter().map(|s| s.name()).collect();
        let allowed = if allowed.is_empty() {
            "in no state of this FMU: steps are synchronous, no step is ever in progress".to_string()
        } else {
            format!("in: {}", allowed.join(", "))
        };
        format!("{}: not allowed in state {} (allowed {allowed}); {}", self.name(), state.name(), state.hint())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_state_allows_only_reading_restoring_reset_and_free() {
        let in_error: Vec<&str> =
            Call::ALL.iter().filter(|c| c.allowed_in(FmuState::Error)).map(|c| c.name()).collect();
        assert_eq!(
            in_error,
            [
                "fmi2SetDebugLogging",
                "fmi2FreeInstance",
                "fmi2Reset",
                "fmi2GetReal",
                "fmi2GetInteger",
                "fmi2GetBoolean",
                "fmi2GetString",
                "fmi2GetFMUstate",
                "fmi2SetFMUstate",
                "fmi2FreeFMUstate",
                "fmi2SerializedFMUstateSize",
                "fmi2SerializeFMUstate",
                "fmi2DeSerializeFMUstate",
                "fmi2GetDirectionalDerivative",
                "fmi2GetRealOutputDerivatives",
            ]
        );
        assert!(!Call::GetStatus.allowed_in(FmuState::Instantiated));
        assert!(!Call::GetStatus.allowed_in(FmuState::InitializationMode));
        assert!(Call::GetBooleanStatus.allowed_in(FmuState::StepFailed));
        assert!(Call::CancelStep.allowed_states().is_empty());
    }
}

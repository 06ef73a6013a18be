//! The FMI 2.0 C types (fmi2TypesPlatform.h, fmi2FunctionTypes.h), declared by hand.

pub mod fmi3;

use std::ffi::{c_char, c_int, c_uint, c_void};

pub type Fmi2Component = *mut c_void;
pub type Fmi2ComponentEnvironment = *mut c_void;
pub type Fmi2FmuState = *mut c_void;
pub type Fmi2ValueReference = c_uint;
pub type Fmi2Real = f64;
pub type Fmi2Integer = c_int;
pub type Fmi2Boolean = c_int;
pub type Fmi2Char = c_char;
pub type Fmi2String = *const c_char;
pub type Fmi2Byte = c_char;

pub const FMI2_TRUE: Fmi2Boolean = 1;
pub const FMI2_FALSE: Fmi2Boolean = 0;

/// fmi2Status.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "fmi2OK",
            Status::Warning => "fmi2Warning",
            Status::Discard => "fmi2Discard",
            Status::Error => "fmi2Error",
            Status::Fatal => "fmi2Fatal",
            Status::Pending => "fmi2Pending",
        }
    }
    /// The status's C name in `api` (fmi3OK, ...).
    pub fn name_in(self, api: crate::state_table::Api) -> &'static str {
        match api {
            crate::state_table::Api::Fmi2 => self.name(),
            crate::state_table::Api::Fmi3 => match self {
                Status::Ok => "fmi3OK",
                Status::Warning => "fmi3Warning",
                Status::Discard => "fmi3Discard",
                Status::Error => "fmi3Error",
                Status::Fatal | Status::Pending => "fmi3Fatal",
            },
        }
    }
    /// The log category a message of this status belongs to.
    pub fn category(self) -> &'static str {
        match self {
            Status::Ok | Status::Pending => "logEvents",
            Status::Warning => "logStatusWarning",
            Status::Discard => "logStatusDiscard",
            Status::Error => "logStatusError",
            Status::Fatal => "logStatusFatal",
        }
    }
}

/// fmi2Type.
pub const FMI2_MODEL_EXCHANGE: c_int = 0;
pub const FMI2_CO_SIMULATION: c_int = 1;

/// fmi2StatusKind: what fmi2GetStatus, fmi2GetRealStatus, ... are asked for. The importer passes
/// a C int, which may be any value; [`StatusKind::of`] is the kind of the code, if any.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatusKind {
    DoStepStatus = 0,
    PendingStatus = 1,
    LastSuccessfulTime = 2,
    Terminated = 3,
}

impl StatusKind {
    /// The kinds in the order of their codes 0, 1, 2, 3.
    const BY_CODE: [StatusKind; 4] =
        [StatusKind::DoStepStatus, StatusKind::PendingStatus, StatusKind::LastSuccessfulTime, StatusKind::Terminated];

    /// The kind whose code is `kind` (None for a code FMI 2.0 does not define).
    pub fn of(kind: c_int) -> Option<StatusKind> {
        usize::try_from(kind).ok().and_then(|k| StatusKind::BY_CODE.get(k)).copied()
    }

    /// The kind's C name (fmi2DoStepStatus, ...).
    pub fn name(self) -> &'static str {
        match self {
            StatusKind::DoStepStatus => "fmi2DoStepStatus",
            StatusKind::PendingStatus => "fmi2PendingStatus",
            StatusKind::LastSuccessfulTime => "fmi2LastSuccessfulTime",
            StatusKind::Terminated => "fmi2Terminated",
        }
    }
}

/// fmi2CallbackLogger: `void logger(env, instanceName, status, category, message, ...)`.
pub type Fmi2CallbackLogger =
    Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2String, c_int, Fmi2String, Fmi2String, ...)>;
pub type Fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
pub type Fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
pub type Fmi2StepFinished = Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, c_int)>;

/// fmi2CallbackFunctions.
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    pub logger: Fmi2CallbackLogger,
    pub allocate_memory: Fmi2CallbackAllocateMemory,
    pub free_memory: Fmi2CallbackFreeMemory,
    pub step_finished: Fmi2StepFinished,
    pub component_environment: Fmi2ComponentEnvironment,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_status_kind_is_found_by_its_code_and_only_by_it() {
        for code in [-1, 0, 1, 2, 3, 4, c_int::MIN, c_int::MAX] {
            assert_eq!(StatusKind::of(code).map(|k| k as c_int), (0..=3).contains(&code).then_some(code));
        }
        assert_eq!(StatusKind::of(2).map(StatusKind::name), Some("fmi2LastSuccessfulTime"));
    }
}

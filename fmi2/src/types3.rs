//! The FMI 3.0 C types (fmi3PlatformTypes.h, fmi3FunctionTypes.h) this layer uses, declared by
//! hand like the FMI 2.0 ones (see docs/fmi.md for why not from fmi-sys).

use std::ffi::{c_char, c_int, c_void};

pub type Fmi3Instance = *mut c_void;
pub type Fmi3InstanceEnvironment = *mut c_void;
pub type Fmi3FmuState = *mut c_void;
pub type Fmi3ValueReference = u32;
pub type Fmi3Float64 = f64;
pub type Fmi3Int32 = i32;
pub type Fmi3Int64 = i64;
/// fmi3Boolean is C `bool` (one byte).
pub type Fmi3Boolean = bool;
pub type Fmi3String = *const c_char;
pub type Fmi3Byte = u8;
/// fmi3Status: the values of fmi2Status without fmi2Pending, so [`crate::Status`] serves both.
pub type Fmi3Status = crate::Status;

/// fmi3LogMessageCallback: `void logMessage(instanceEnvironment, status, category, message)`.
pub type Fmi3LogMessageCallback = Option<unsafe extern "C" fn(Fmi3InstanceEnvironment, c_int, Fmi3String, Fmi3String)>;

/// fmi3IntermediateUpdateCallback (never called: providesIntermediateUpdate="false").
pub type Fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        Fmi3InstanceEnvironment,
        f64,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        Fmi3Boolean,
        *mut Fmi3Boolean,
        *mut f64,
    ),
>;

/// fmi3ClockUpdateCallback (Scheduled Execution; never called).
pub type Fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(Fmi3InstanceEnvironment)>;
/// fmi3LockPreemptionCallback / fmi3UnlockPreemptionCallback (Scheduled Execution; never called).
pub type Fmi3PreemptionCallback = Option<unsafe extern "C" fn()>;

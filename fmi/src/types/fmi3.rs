//! The FMI 3.0 C types (fmi3PlatformTypes.h, fmi3FunctionTypes.h) this layer uses, declared by
//! hand like the FMI 2.0 ones (see docs/fmi.md for why not from fmi-sys).

use std::ffi::c_int;

/// The C types FMI 3.0 shares with FMI 2.0 under new names: one instance pointer (the layer's
/// `Component` serves both versions), the same value references, Float64 as Real, Int32 as
/// Integer, the same strings.
pub use crate::types::{
    Fmi2Component as Fmi3Instance, Fmi2ComponentEnvironment as Fmi3InstanceEnvironment, Fmi2FmuState as Fmi3FmuState,
    Fmi2Integer as Fmi3Int32, Fmi2Real as Fmi3Float64, Fmi2String as Fmi3String,
    Fmi2ValueReference as Fmi3ValueReference,
};
pub type Fmi3Int64 = i64;
/// fmi3Boolean is C `bool` (one byte).
pub type Fmi3Boolean = bool;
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

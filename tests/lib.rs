//! Shared helpers of the integration tests.
//!
//! [`fmu`]: locating the built FMU libraries, packaging them into .fmu files for importers,
//! a raw FMI 2.0 binding through libloading with a capturing logger.
//! [`fmu3`]: the same for the FMI 3.0 interface of the FMUs.
pub mod fmu;
pub mod fmu3;

//! Shared helpers of the integration tests.
//!
//! [`fmu`]: locating the built FMU libraries, packaging them into .fmu files for importers,
//! a raw FMI 2.0 binding through libloading with a capturing logger.
pub mod fmu;

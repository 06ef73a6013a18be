//! The C ABI on top of the instance: [`common`] holds what every version and interface shares,
//! [`fmi2`] and [`fmi3`] the functions of one version, [`me`] the Model Exchange functions of both,
//! and [`export`] the macro that writes the `#[no_mangle]` symbols.
//!
//! Imports run one way: `fmi2` and `fmi3` use `me` and `common`, `me` uses `common`.

pub mod common;
#[macro_use]
pub mod export;
pub mod fmi2;
pub mod fmi3;
pub mod me;

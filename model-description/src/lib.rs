//! The one source of truth of every FMU's interface: its variable table ([`ModelInfo`]), declared
//! once in Rust and used by
//! * the FMI 2.0 and 3.0 C layer (`fivebar-fmi`: value references, causality/variability rules,
//!   start values, min/max checks, the GUID that `fmi2Instantiate` and, as the instantiation
//!   token, `fmi3Instantiate*` check), and
//! * the `modelDescription.xml` writers ([`ModelInfo::to_xml`] for FMI 2.0, [`ModelInfo::to_xml3`]
//!   for FMI 3.0; serde + quick-xml) and the HTML documentation ([`ModelInfo::to_html_for`])
//!   written by the packaging tool.
//!
//! The GUID is a deterministic hash of the model name, the crate version and the whole variable
//! table ([`ModelInfo::guid`]): any change of the interface or a new version gives a new GUID, and
//! the binary and the XML can never disagree because both call the same function.
//!
//! The modules: [`Variable`] and its attribute types (`variable`), [`ModelInfo`] and its lookups
//! (`info`), the checks of a table (`check`), the GUID (`guid`), the unit table [`UNITS`]
//! (`units`), the FMI 3.0 value-reference and type mapping ([`fmi3`]), the HTML and Markdown
//! documentation (`docs`) and the two modelDescription.xml writers (`xml`, `xml3`, sharing
//! `xml_common`). Every public item is re-exported here.

mod check;
mod docs;
pub mod fmi3;
mod guid;
mod info;
mod units;
mod variable;
mod xml;
mod xml3;
mod xml_common;

#[cfg(test)]
mod test_info;

pub use guid::{fnv1a64, FNV1A64_OFFSET_BASIS, GUID_PREFIX};
pub use info::{CoSimFlags, DefaultExperiment, ModelExchange, ModelInfo, LOG_CATEGORIES};
pub use units::{UnitDef, UNITS};
pub use variable::{Causality, EnumItem, Enumeration, Initial, Start, VarType, Variability, Variable};

/// Formats a Real exactly (shortest round-trip representation).
pub fn fmt_real(x: f64) -> String {
    format!("{x:?}")
}

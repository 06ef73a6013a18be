//! What the FMI 2.0 ([`super::xml`]) and FMI 3.0 ([`super::xml3`]) writers of
//! modelDescription.xml share: the UnitDefinitions, LogCategories and DefaultExperiment elements
//! (the same in both standards), the dependency lists of ModelStructure and the serialisation.

use serde::Serialize;

use crate::{fmt_real, ModelInfo, LOG_CATEGORIES};

#[derive(Serialize)]
pub(crate) struct Units {
    #[serde(rename = "Unit")]
    units: Vec<Unit>,
}
#[derive(Serialize)]
struct Unit {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "BaseUnit")]
    base: BaseUnit,
}
#[derive(Serialize)]
struct BaseUnit {
    #[serde(rename = "@kg", skip_serializing_if = "is_zero")]
    kg: i32,
    #[serde(rename = "@m", skip_serializing_if = "is_zero")]
    m: i32,
    #[serde(rename = "@s", skip_serializing_if = "is_zero")]
    s: i32,
    #[serde(rename = "@A", skip_serializing_if = "is_zero")]
    a: i32,
    #[serde(rename = "@rad", skip_serializing_if = "is_zero")]
    rad: i32,
}
fn is_zero(x: &i32) -> bool {
    *x == 0
}

#[derive(Serialize)]
pub(crate) struct LogCategories {
    #[serde(rename = "Category")]
    categories: Vec<Category>,
}
#[derive(Serialize)]
struct Category {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
pub(crate) struct DefExp {
    #[serde(rename = "@startTime")]
    start: String,
    #[serde(rename = "@stopTime")]
    stop: String,
    #[serde(rename = "@tolerance", skip_serializing_if = "Option::is_none")]
    tolerance: Option<String>,
    #[serde(rename = "@stepSize")]
    step: String,
}

/// The units the variables use, with their SI base-unit exponents; none if no variable has one.
pub(crate) fn units(info: &ModelInfo) -> Option<Units> {
    let used = info.used_units();
    if used.is_empty() {
        return None;
    }
    let units = used
        .iter()
        .map(|u| Unit { name: u.name, base: BaseUnit { kg: u.kg, m: u.m, s: u.s, a: u.a, rad: u.rad } })
        .collect();
    Some(Units { units })
}

/// The log categories every model of the workspace has ([`LOG_CATEGORIES`]).
pub(crate) fn log_categories() -> LogCategories {
    LogCategories { categories: LOG_CATEGORIES.iter().map(|(n, d)| Category { name: n, description: d }).collect() }
}

pub(crate) fn default_experiment(info: &ModelInfo) -> DefExp {
    let e = &info.default_experiment;
    DefExp {
        start: fmt_real(e.start_time),
        stop: fmt_real(e.stop_time),
        tolerance: e.tolerance.map(fmt_real),
        step: fmt_real(e.step_size),
    }
}

/// A ModelStructure dependency list: the sorted, distinct `key`s (the FMI 2.0 index or the FMI
/// 3.0 value reference) of the named variables, space-separated; `None` where the model does not
/// declare the dependencies.
pub(crate) fn dependency_list<K: Ord + ToString>(
    names: &Option<Vec<String>>,
    key: impl Fn(&str) -> Option<K>,
) -> Option<String> {
    names.as_ref().map(|n| {
        let mut keys: Vec<K> = n.iter().filter_map(|s| key(s)).collect();
        keys.sort_unstable();
        keys.dedup();
        keys.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(" ")
    })
}

/// The document with its XML declaration, indented by two spaces.
pub(crate) fn to_xml(doc: &impl Serialize) -> Result<String, String> {
    let mut body = String::new();
    let mut ser = quick_xml::se::Serializer::new(&mut body);
    ser.indent(' ', 2);
    doc.serialize(ser).map_err(|e| format!("XML serialisation failed: {e}"))?;
    Ok(format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n"))
}

//! What the FMI 2.0 ([`super::xml`]) and FMI 3.0 ([`super::xml3`]) writers of
//! modelDescription.xml share: the `<fmiModelDescription>` element ([`ModelDescription`], with what
//! one standard alone writes in its [`Standard`]), the attributes that open `<ModelExchange>` and
//! `<CoSimulation>` ([`Interface`]) and every variable element ([`VariableHead`]), the
//! UnitDefinitions, LogCategories and DefaultExperiment elements (the same in both standards), the
//! start values, the membership of InitialUnknowns, the dependency lists of ModelStructure and
//! the serialisation.

use serde::Serialize;

use crate::{fmt_real, Causality, Initial, ModelInfo, Start, Variable, LOG_CATEGORIES};

/// What one standard writes in its own way in `<fmiModelDescription>` ([`ModelDescription`]).
pub(crate) trait Standard {
    /// The `fmiVersion` attribute.
    const FMI_VERSION: &'static str;
    /// The attribute that carries [`ModelInfo::guid`]: `guid` (FMI 2.0) or `instantiationToken`
    /// (FMI 3.0).
    type Token: Serialize;
    /// The attributes after `variableNamingConvention` (FMI 2.0: `numberOfEventIndicators`).
    type Attributes: Serialize;
    /// `<ModelExchange>`.
    type ModelExchange: Serialize;
    /// `<CoSimulation>`.
    type CoSimulation: Serialize;
    /// `<TypeDefinitions>` (FMI 3.0 only).
    type TypeDefinitions: Serialize;
    /// The content of `<ModelVariables>`.
    type ModelVariables: Serialize;
    /// The content of `<ModelStructure>`.
    type ModelStructure: Serialize;
    /// The token attribute that carries `guid`.
    fn token(guid: String) -> Self::Token;
}

/// `<fmiModelDescription>`: its attributes and elements in the order both schemas give them, the
/// parts one standard writes in its own way of the types of its [`Standard`] `S`. Serialised by
/// [`to_xml`], which names the element (a struct with flattened fields serialises as a map, which
/// has no name).
#[derive(Serialize)]
#[serde(bound = "")]
pub(crate) struct ModelDescription<S: Standard> {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: String,
    #[serde(flatten)]
    token: S::Token,
    #[serde(rename = "@description")]
    description: String,
    #[serde(rename = "@version")]
    version: String,
    #[serde(rename = "@license")]
    license: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "@variableNamingConvention")]
    naming: &'static str,
    #[serde(flatten)]
    attributes: S::Attributes,
    #[serde(rename = "ModelExchange", skip_serializing_if = "Option::is_none")]
    model_exchange: Option<S::ModelExchange>,
    #[serde(rename = "CoSimulation")]
    cosim: S::CoSimulation,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none")]
    units: Option<Units>,
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Option::is_none")]
    types: Option<S::TypeDefinitions>,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefExp,
    #[serde(rename = "ModelVariables")]
    model_variables: S::ModelVariables,
    #[serde(rename = "ModelStructure")]
    model_structure: S::ModelStructure,
}

impl<S: Standard> ModelDescription<S> {
    /// The description of `info` in the standard `S`, with the parts `S` writes in its own way;
    /// the rest (name, GUID, version, units, log categories, default experiment) is `info`'s.
    pub(crate) fn new(
        info: &ModelInfo,
        attributes: S::Attributes,
        model_exchange: Option<S::ModelExchange>,
        cosim: S::CoSimulation,
        types: Option<S::TypeDefinitions>,
        model_variables: S::ModelVariables,
        model_structure: S::ModelStructure,
    ) -> Self {
        ModelDescription {
            fmi_version: S::FMI_VERSION,
            model_name: info.model_identifier.to_string(),
            token: S::token(info.guid()),
            description: info.description.clone(),
            version: info.version.to_string(),
            license: "MIT OR Apache-2.0",
            generation_tool: info.generation_tool.clone(),
            naming: "structured",
            attributes,
            model_exchange,
            cosim,
            units: units(info),
            types,
            log_categories: log_categories(),
            default_experiment: default_experiment(info),
            model_variables,
            model_structure,
        }
    }
}

/// `<ModelExchange>` or `<CoSimulation>`: the modelIdentifier and needsExecutionTool every
/// interface of both standards opens with, then `capabilities`, the flags in the spelling and
/// order of the standard and the interface.
#[derive(Serialize)]
pub(crate) struct Interface<C> {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: String,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(flatten)]
    capabilities: C,
}

impl<C> Interface<C> {
    /// The interface of `info` with its `capabilities`.
    pub(crate) fn new(info: &ModelInfo, capabilities: C) -> Self {
        Interface { model_identifier: info.model_identifier.to_string(), needs_execution_tool: false, capabilities }
    }
}

/// The attributes every variable element of both standards opens with (FMI 2.0's
/// `<ScalarVariable>`, FMI 3.0's typed elements); the description is absent only on FMI 3.0's
/// independent variable.
#[derive(Serialize)]
pub(crate) struct VariableHead {
    #[serde(rename = "@name")]
    pub(crate) name: String,
    #[serde(rename = "@valueReference")]
    pub(crate) vr: u32,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    pub(crate) description: Option<String>,
    #[serde(rename = "@causality")]
    pub(crate) causality: &'static str,
    #[serde(rename = "@variability")]
    pub(crate) variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    pub(crate) initial: Option<&'static str>,
}

impl VariableHead {
    /// The head of `v` with the value reference `vr` of the standard.
    pub(crate) fn of(v: &Variable, vr: u32) -> Self {
        VariableHead {
            name: v.name.clone(),
            vr,
            description: Some(v.description.clone()),
            causality: v.causality.as_str(),
            variability: v.variability.as_str(),
            initial: v.initial.map(Initial::as_str),
        }
    }
}

/// The start value of `v` as both standards write it (a Real exactly, [`fmt_real`]).
pub(crate) fn start(v: &Variable) -> Option<String> {
    v.start.as_ref().map(|s| match s {
        Start::Real(x) => fmt_real(*x),
        Start::Integer(x) => x.to_string(),
        Start::Boolean(x) => x.to_string(),
        Start::String(x) => x.clone(),
    })
}

/// Whether `v` is an initial unknown of ModelStructure by the rules of FMI 2.0 (section 2.2.8),
/// which FMI 3.0 (section 2.4.8) keeps: a calculated parameter, or an output, state or state
/// derivative whose initial is approx or calculated.
pub(crate) fn is_initial_unknown(info: &ModelInfo, v: &Variable) -> bool {
    let calc = matches!(v.initial, Some(Initial::Approx | Initial::Calculated));
    let is_state_or_der = info.is_state_or_derivative(v);
    (v.causality == Causality::Output && calc)
        || v.causality == Causality::CalculatedParameter
        || (is_state_or_der && calc)
}

#[derive(Serialize)]
struct Units {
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
struct LogCategories {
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
struct DefExp {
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
fn units(info: &ModelInfo) -> Option<Units> {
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
fn log_categories() -> LogCategories {
    LogCategories { categories: LOG_CATEGORIES.iter().map(|(n, d)| Category { name: n, description: d }).collect() }
}

fn default_experiment(info: &ModelInfo) -> DefExp {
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
pub(crate) fn to_xml<S: Standard>(doc: &ModelDescription<S>) -> Result<String, String> {
    let mut body = String::new();
    let mut ser = quick_xml::se::Serializer::with_root(&mut body, Some("fmiModelDescription"))
        .map_err(|e| format!("XML serialisation failed: {e}"))?;
    ser.indent(' ', 2);
    doc.serialize(ser).map_err(|e| format!("XML serialisation failed: {e}"))?;
    Ok(format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n"))
}

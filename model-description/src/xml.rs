//! serde mirror of the FMI 2.0 modelDescription.xml schema subset we write, serialised by quick-xml.

use serde::Serialize;

use crate::xml_common::{
    default_experiment, dependency_list, log_categories, to_xml, units, DefExp, LogCategories, Units,
};
use crate::{fmt_real, Causality, Initial, ModelInfo, Start, VarType};

#[derive(Serialize)]
#[serde(rename = "fmiModelDescription")]
struct Fmd {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: String,
    #[serde(rename = "@guid")]
    guid: String,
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
    #[serde(rename = "@numberOfEventIndicators")]
    n_event_indicators: u32,
    #[serde(rename = "ModelExchange", skip_serializing_if = "Option::is_none")]
    model_exchange: Option<Interface<MeOwn>>,
    #[serde(rename = "CoSimulation")]
    cosim: Interface<CoSimOwn>,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none")]
    units: Option<Units>,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefExp,
    #[serde(rename = "ModelVariables")]
    model_variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    model_structure: ModelStructure,
}

/// `<ModelExchange>` or `<CoSimulation>`: modelIdentifier and needsExecutionTool, `own`, the flags
/// of the interface (`MeOwn`, `CoSimOwn`), then the capability flags both have.
#[derive(Serialize)]
struct Interface<T> {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: String,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(flatten)]
    own: T,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    once: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    no_mem: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    get_set: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    serialize: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    dir_der: bool,
}

impl<T> Interface<T> {
    /// The interface of `info` with its capabilities, directional derivatives as `dir_der`.
    fn new(info: &ModelInfo, dir_der: bool, own: T) -> Self {
        let c = info.cosim;
        Interface {
            model_identifier: info.model_identifier.to_string(),
            needs_execution_tool: false,
            own,
            once: c.can_be_instantiated_only_once_per_process,
            no_mem: c.can_not_use_memory_management_functions,
            get_set: c.can_get_and_set_fmu_state,
            serialize: c.can_serialize_fmu_state,
            dir_der,
        }
    }
}

#[derive(Serialize)]
struct CoSimOwn {
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@canInterpolateInputs")]
    interpolate: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_der: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    asynchronous: bool,
}

/// The flag of the Model Exchange interface of `fivebar-fmi` that co-simulation does not have.
#[derive(Serialize)]
struct MeOwn {
    #[serde(rename = "@completedIntegratorStepNotNeeded")]
    completed_step_not_needed: bool,
}

#[derive(Serialize)]
struct ModelVariables {
    #[serde(rename = "ScalarVariable")]
    vars: Vec<ScalarVariable>,
}

#[derive(Serialize)]
struct ScalarVariable {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@valueReference")]
    vr: u32,
    #[serde(rename = "@description")]
    description: String,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    initial: Option<&'static str>,
    #[serde(rename = "$value")]
    ty: TypeElem,
}

#[derive(Serialize)]
enum TypeElem {
    Real(RealAttrs),
    Integer(OtherAttrs),
    Boolean(OtherAttrs),
    String(OtherAttrs),
}

#[derive(Serialize)]
struct RealAttrs {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<usize>,
}
#[derive(Serialize)]
struct OtherAttrs {
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "Outputs", skip_serializing_if = "Option::is_none")]
    outputs: Option<Unknowns>,
    #[serde(rename = "Derivatives", skip_serializing_if = "Option::is_none")]
    derivatives: Option<Unknowns>,
    #[serde(rename = "InitialUnknowns", skip_serializing_if = "Option::is_none")]
    initial_unknowns: Option<Unknowns>,
}
#[derive(Serialize)]
struct Unknowns {
    #[serde(rename = "Unknown")]
    unknowns: Vec<Unknown>,
}
#[derive(Serialize)]
struct Unknown {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
}

fn deps(info: &ModelInfo, names: &Option<Vec<String>>) -> Option<String> {
    dependency_list(names, |s| info.index_of(s))
}

fn some_if_nonempty(v: Vec<Unknown>) -> Option<Unknowns> {
    if v.is_empty() {
        None
    } else {
        Some(Unknowns { unknowns: v })
    }
}

impl ModelInfo {
    /// The modelDescription.xml text (FMI 2.0 co-simulation).
    pub fn to_xml(&self) -> Result<String, String> {
        self.check()?;
        write(self)
    }
}

fn write(info: &ModelInfo) -> Result<String, String> {
    let c = info.cosim;
    let vars = info
        .variables
        .iter()
        .map(|v| {
            let start = v.start.as_ref().map(|s| match s {
                Start::Real(x) => fmt_real(*x),
                Start::Integer(x) => x.to_string(),
                Start::Boolean(x) => x.to_string(),
                Start::String(x) => x.clone(),
            });
            let ty = match v.ty {
                VarType::Real => TypeElem::Real(RealAttrs {
                    unit: v.unit,
                    start,
                    min: v.min.map(fmt_real),
                    max: v.max.map(fmt_real),
                    derivative: v.derivative_of.as_ref().and_then(|s| info.index_of(s)),
                }),
                VarType::Integer => TypeElem::Integer(OtherAttrs {
                    start,
                    min: v.min.map(|x| (x as i64).to_string()),
                    max: v.max.map(|x| (x as i64).to_string()),
                }),
                VarType::Boolean => TypeElem::Boolean(OtherAttrs { start, min: None, max: None }),
                VarType::String => TypeElem::String(OtherAttrs { start, min: None, max: None }),
            };
            ScalarVariable {
                name: v.name.clone(),
                vr: v.vr,
                description: v.description.clone(),
                causality: v.causality.as_str(),
                variability: v.variability.as_str(),
                initial: v.initial.map(Initial::as_str),
                ty,
            }
        })
        .collect();

    let mut outputs = Vec::new();
    let mut derivatives = Vec::new();
    let mut initial = Vec::new();
    // In state-vector order; with Model Exchange each lists the states and inputs it depends on.
    for (d, _) in info.state_derivatives() {
        let deps = if info.model_exchange.is_some() { deps(info, &d.depends_on) } else { None };
        derivatives.push(Unknown { index: info.index_of(&d.name).unwrap_or(0), dependencies: deps });
    }
    for (i, v) in info.variables.iter().enumerate() {
        let index = i + 1;
        if v.causality == Causality::Output {
            outputs.push(Unknown { index, dependencies: deps(info, &v.depends_on) });
        }
        let calc = matches!(v.initial, Some(Initial::Approx | Initial::Calculated));
        let is_state_or_der = info.is_state_or_derivative(v);
        if (v.causality == Causality::Output && calc)
            || v.causality == Causality::CalculatedParameter
            || (is_state_or_der && calc)
        {
            initial.push(Unknown { index, dependencies: deps(info, &v.initial_depends_on) });
        }
    }

    let doc = Fmd {
        fmi_version: "2.0",
        model_name: info.model_identifier.to_string(),
        guid: info.guid(),
        description: info.description.clone(),
        version: info.version.to_string(),
        license: "MIT OR Apache-2.0",
        generation_tool: info.generation_tool.clone(),
        naming: "structured",
        n_event_indicators: info.number_of_event_indicators() as u32,
        model_exchange: info.model_exchange.as_ref().map(|me| {
            Interface::new(
                info,
                me.provides_directional_derivative,
                MeOwn { completed_step_not_needed: me.event_indicators.is_empty() },
            )
        }),
        cosim: Interface::new(
            info,
            c.provides_directional_derivative,
            CoSimOwn {
                variable_step: c.can_handle_variable_communication_step_size,
                interpolate: c.can_interpolate_inputs,
                max_der: c.max_output_derivative_order,
                asynchronous: c.can_run_asynchronuously,
            },
        ),
        units: units(info),
        log_categories: log_categories(),
        default_experiment: default_experiment(info),
        model_variables: ModelVariables { vars },
        model_structure: ModelStructure {
            outputs: some_if_nonempty(outputs),
            derivatives: some_if_nonempty(derivatives),
            initial_unknowns: some_if_nonempty(initial),
        },
    };
    to_xml(&doc)
}

#[cfg(test)]
mod tests {
    use crate::test_info::info;

    #[test]
    fn xml_has_the_structure_fmi2_requires() {
        let i = info();
        let x = i.to_xml().unwrap();
        assert!(x.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"2.0\""));
        assert!(x.contains(&format!("guid=\"{}\"", i.guid())));
        // Element order of the schema.
        let pos = |s: &str| x.find(s).unwrap_or_else(|| panic!("{s} missing"));
        assert!(pos("<CoSimulation") < pos("<UnitDefinitions") && pos("<UnitDefinitions") < pos("<LogCategories"));
        assert!(
            pos("<LogCategories") < pos("<DefaultExperiment") && pos("<DefaultExperiment") < pos("<ModelVariables")
        );
        assert!(pos("<ModelVariables") < pos("<ModelStructure"));
        // N.m = kg m2 s-2; only used units are defined.
        assert!(x.contains("<Unit name=\"N.m\">") && x.contains("<BaseUnit kg=\"1\" m=\"2\" s=\"-2\"/>"));
        assert!(!x.contains("name=\"Ohm\""));
        // der(x) (index 3) is the derivative of x (index 2).
        assert!(x.contains("derivative=\"2\""));
        // Outputs: x (2) with no dependencies, y (4) depending on u (1).
        assert!(x.contains("<Unknown index=\"2\" dependencies=\"\"/>"));
        assert!(x.contains("<Unknown index=\"4\" dependencies=\"1\"/>"));
        // Initial unknowns: der(x) (3, calculated derivative) and y (4, calculated output) but not x (exact).
        let iu = &x[pos("<InitialUnknowns>")..];
        assert!(iu.contains("index=\"3\"") && iu.contains("<Unknown index=\"4\" dependencies=\"1 5\"/>"));
        assert!(!iu.contains("index=\"2\""));
        // Integer min/max written as integers, inputs without initial.
        assert!(x.contains("<Integer start=\"1\" min=\"1\" max=\"3\"/>"));
        let u = &x[pos("name=\"u\"")..];
        assert!(!u[..u.find('>').unwrap()].contains("initial="));
        assert!(x.contains("canGetAndSetFMUstate=\"true\"") && x.contains("providesDirectionalDerivative=\"false\""));
    }
}

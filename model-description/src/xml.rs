//! serde mirror of the FMI 2.0 modelDescription.xml schema subset we write, serialised by quick-xml.

use serde::Serialize;

use crate::xml_common::{
    dependency_list, is_initial_unknown, start, to_xml, Interface, ModelDescription, Standard, VariableHead,
};
use crate::{fmt_real, Causality, ModelInfo, VarType};

/// FMI 2.0's own parts of `<fmiModelDescription>`.
struct Fmi2;

impl Standard for Fmi2 {
    const FMI_VERSION: &'static str = "2.0";
    type Token = Guid;
    type Attributes = EventIndicators;
    type ModelExchange = Interface<Capabilities<MeOwn>>;
    type CoSimulation = Interface<Capabilities<CoSimOwn>>;
    /// None: the FMI 2.0 description declares its units on the variables.
    type TypeDefinitions = ();
    type ModelVariables = ModelVariables;
    type ModelStructure = ModelStructure;
    fn token(guid: String) -> Guid {
        Guid { guid }
    }
}

#[derive(Serialize)]
struct Guid {
    #[serde(rename = "@guid")]
    guid: String,
}

#[derive(Serialize)]
struct EventIndicators {
    #[serde(rename = "@numberOfEventIndicators")]
    n_event_indicators: u32,
}

/// The flags of `<ModelExchange>` or `<CoSimulation>` after modelIdentifier and
/// needsExecutionTool: `own`, the flags of the interface (`MeOwn`, `CoSimOwn`), then the
/// capability flags both have.
#[derive(Serialize)]
struct Capabilities<T> {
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

/// The interface of `info` with its capabilities, directional derivatives as `dir_der`.
fn interface<T>(info: &ModelInfo, dir_der: bool, own: T) -> Interface<Capabilities<T>> {
    let c = info.cosim;
    Interface::new(
        info,
        Capabilities {
            own,
            once: c.can_be_instantiated_only_once_per_process,
            no_mem: c.can_not_use_memory_management_functions,
            get_set: c.can_get_and_set_fmu_state,
            serialize: c.can_serialize_fmu_state,
            dir_der,
        },
    )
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
    #[serde(flatten)]
    head: VariableHead,
    #[serde(rename = "$value")]
    ty: TypeElem,
}

#[derive(Serialize)]
enum TypeElem {
    Real(RealAttrs),
    Integer(Values),
    Boolean(Values),
    String(Values),
}

/// `<Real>`: the unit, the values of every type and the index of the variable it is the
/// derivative of.
#[derive(Serialize)]
struct RealAttrs {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(flatten)]
    values: Values,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<usize>,
}
/// The start, min and max of a type element.
#[derive(Serialize)]
struct Values {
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
            let start = start(v);
            let ty = match v.ty {
                VarType::Real => TypeElem::Real(RealAttrs {
                    unit: v.unit,
                    values: Values { start, min: v.min.map(fmt_real), max: v.max.map(fmt_real) },
                    derivative: v.derivative_of.as_ref().and_then(|s| info.index_of(s)),
                }),
                VarType::Integer => TypeElem::Integer(Values {
                    start,
                    min: v.min.map(|x| (x as i64).to_string()),
                    max: v.max.map(|x| (x as i64).to_string()),
                }),
                VarType::Boolean => TypeElem::Boolean(Values { start, min: None, max: None }),
                VarType::String => TypeElem::String(Values { start, min: None, max: None }),
            };
            ScalarVariable { head: VariableHead::of(v, v.vr), ty }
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
        if is_initial_unknown(info, v) {
            initial.push(Unknown { index, dependencies: deps(info, &v.initial_depends_on) });
        }
    }

    let model_exchange = info.model_exchange.as_ref().map(|me| {
        interface(
            info,
            me.provides_directional_derivative,
            MeOwn { completed_step_not_needed: me.event_indicators.is_empty() },
        )
    });
    let cosim = interface(
        info,
        c.provides_directional_derivative,
        CoSimOwn {
            variable_step: c.can_handle_variable_communication_step_size,
            interpolate: c.can_interpolate_inputs,
            max_der: c.max_output_derivative_order,
            asynchronous: c.can_run_asynchronuously,
        },
    );
    let structure = ModelStructure {
        outputs: some_if_nonempty(outputs),
        derivatives: some_if_nonempty(derivatives),
        initial_unknowns: some_if_nonempty(initial),
    };
    let doc = ModelDescription::<Fmi2>::new(
        info,
        EventIndicators { n_event_indicators: info.number_of_event_indicators() as u32 },
        model_exchange,
        cosim,
        None,
        ModelVariables { vars },
        structure,
    );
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

//! serde mirror of the FMI 3.0 modelDescription.xml schema subset we write (co-simulation),
//! serialised by quick-xml. The variable table is the one of the FMI 2.0 description; only the
//! FMI 3.0 spelling differs: one value-reference space ([`crate::fmi3`]), typed elements
//! (`<Float64>`, `<Enumeration>`, ...), `<TypeDefinitions>` with one `Float64Type` per unit and one
//! `EnumerationType` per enumeration, the independent variable `time`, and a ModelStructure whose
//! dependencies are value references.

use serde::Serialize;

use crate::fmi3::{self, Fmi3Type};
use crate::xml_common::{
    dependency_list, is_initial_unknown, start, to_xml, Interface, ModelDescription, Standard, VariableHead,
};
use crate::{fmt_real, Causality, ModelInfo, Variable};

/// FMI 3.0's own parts of `<fmiModelDescription>`.
struct Fmi3;

impl Standard for Fmi3 {
    const FMI_VERSION: &'static str = "3.0";
    type Token = InstantiationToken;
    /// None: numberOfEventIndicators is gone from FMI 3.0 (the event indicators are elements of
    /// ModelStructure).
    type Attributes = ();
    type ModelExchange = Interface<Capabilities<MeOwn>>;
    type CoSimulation = Interface<Capabilities<CoSimOwn>>;
    type TypeDefinitions = TypeDefinitions;
    type ModelVariables = ModelVariables;
    type ModelStructure = ModelStructure;
    fn token(guid: String) -> InstantiationToken {
        InstantiationToken { token: guid }
    }
}

#[derive(Serialize)]
struct InstantiationToken {
    #[serde(rename = "@instantiationToken")]
    token: String,
}

/// The flags of `<ModelExchange>` or `<CoSimulation>` of FMI 3.0 after modelIdentifier and
/// needsExecutionTool: those both have, then `own`, those of the interface (`MeOwn`, `CoSimOwn`).
#[derive(Serialize)]
struct Capabilities<T> {
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    once: bool,
    #[serde(rename = "@canGetAndSetFMUState")]
    get_set: bool,
    #[serde(rename = "@canSerializeFMUState")]
    serialize: bool,
    #[serde(rename = "@providesDirectionalDerivatives")]
    dir_der: bool,
    #[serde(rename = "@providesAdjointDerivatives")]
    adj_der: bool,
    #[serde(flatten)]
    own: T,
}

/// The interface of `info` with its capabilities, directional derivatives as `dir_der`.
fn interface<T>(info: &ModelInfo, dir_der: bool, own: T) -> Interface<Capabilities<T>> {
    let c = info.cosim;
    Interface::new(
        info,
        Capabilities {
            once: c.can_be_instantiated_only_once_per_process,
            get_set: c.can_get_and_set_fmu_state,
            serialize: c.can_serialize_fmu_state,
            dir_der,
            adj_der: false,
            own,
        },
    )
}

#[derive(Serialize)]
struct CoSimOwn {
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_der: u32,
    #[serde(rename = "@providesIntermediateUpdate")]
    intermediate_update: bool,
    #[serde(rename = "@mightReturnEarlyFromDoStep")]
    might_return_early: bool,
    #[serde(rename = "@canReturnEarlyAfterIntermediateUpdate")]
    return_early: bool,
    #[serde(rename = "@hasEventMode")]
    event_mode: bool,
    #[serde(rename = "@providesEvaluateDiscreteStates")]
    evaluate_discrete: bool,
}

#[derive(Serialize)]
struct MeOwn {
    #[serde(rename = "@providesPerElementDependencies")]
    per_element: bool,
    #[serde(rename = "@needsCompletedIntegratorStep")]
    needs_completed_step: bool,
    #[serde(rename = "@providesEvaluateDiscreteStates")]
    evaluate_discrete: bool,
}

#[derive(Serialize)]
struct TypeDefinitions {
    #[serde(rename = "$value")]
    types: Vec<TypeDef>,
}
#[derive(Serialize)]
enum TypeDef {
    Float64Type(Float64Type),
    EnumerationType(EnumerationType),
}
#[derive(Serialize)]
struct Float64Type {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@quantity")]
    quantity: &'static str,
    #[serde(rename = "@unit")]
    unit: &'static str,
}
#[derive(Serialize)]
struct EnumerationType {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "Item")]
    items: Vec<Item>,
}
#[derive(Serialize)]
struct Item {
    #[serde(rename = "@name")]
    name: String,
    #[serde(rename = "@value")]
    value: i32,
    #[serde(rename = "@description")]
    description: String,
}

#[derive(Serialize)]
struct ModelVariables {
    #[serde(rename = "$value")]
    vars: Vec<Var>,
}

#[derive(Serialize)]
enum Var {
    Float64(Attrs),
    Int32(Attrs),
    Enumeration(Attrs),
    Boolean(Attrs),
    String(StringVar),
}

/// The attributes of a typed variable element (FMI 3.0 puts them all on the element).
#[derive(Serialize)]
struct Attrs {
    #[serde(flatten)]
    head: VariableHead,
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none")]
    declared_type: Option<String>,
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    unit: Option<&'static str>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<u32>,
}

#[derive(Serialize)]
struct StringVar {
    #[serde(flatten)]
    head: VariableHead,
    #[serde(rename = "Start", skip_serializing_if = "Option::is_none")]
    start: Option<StringStart>,
}
#[derive(Serialize)]
struct StringStart {
    #[serde(rename = "@value")]
    value: String,
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "$value")]
    unknowns: Vec<Element>,
}
#[derive(Serialize)]
enum Element {
    Output(UnknownAttrs),
    ContinuousStateDerivative(UnknownAttrs),
    InitialUnknown(UnknownAttrs),
    EventIndicator(UnknownAttrs),
}
#[derive(Serialize)]
struct UnknownAttrs {
    #[serde(rename = "@valueReference")]
    vr: u32,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
}

/// Dependencies as FMI 3.0 value references, ascending.
fn deps(info: &ModelInfo, names: &Option<Vec<String>>) -> Option<String> {
    dependency_list(names, |s| info.by_name(s).map(fmi3::vr))
}

impl ModelInfo {
    /// The FMI 3.0 co-simulation modelDescription.xml text of the same table (value references
    /// mapped by [`fmi3`]). Checks in addition that every type fits its value-reference block and
    /// that each enumeration lists its start value.
    pub fn to_xml3(&self) -> Result<String, String> {
        self.check_fmi3()?;
        write(self)
    }
}

fn write(info: &ModelInfo) -> Result<String, String> {
    let c = info.cosim;
    let mut types: Vec<TypeDef> = info
        .used_units()
        .iter()
        .map(|u| TypeDef::Float64Type(Float64Type { name: u.type_name, quantity: u.quantity, unit: u.name }))
        .collect();
    let mut enums_seen: Vec<&str> = Vec::new();
    for e in info.variables.iter().filter_map(|v| v.enumeration.as_ref()) {
        if enums_seen.contains(&e.type_name.as_str()) {
            continue;
        }
        enums_seen.push(&e.type_name);
        types.push(TypeDef::EnumerationType(EnumerationType {
            name: e.type_name.clone(),
            items: e
                .items
                .iter()
                .map(|i| Item { name: i.name.clone(), value: i.value, description: i.description.clone() })
                .collect(),
        }));
    }

    let mut vars = vec![Var::Float64(Attrs {
        head: VariableHead {
            name: "time".into(),
            vr: fmi3::TIME_VR,
            description: Some("Simulation time".into()),
            causality: "independent",
            variability: "continuous",
            initial: None,
        },
        declared_type: None,
        unit: None,
        min: None,
        max: None,
        start: None,
        derivative: None,
    })];
    for v in &info.variables {
        let start = start(v);
        let ty = fmi3::type_of(v);
        if ty == Fmi3Type::String {
            vars.push(Var::String(StringVar {
                head: VariableHead::of(v, fmi3::vr(v)),
                start: start.map(|value| StringStart { value }),
            }));
            continue;
        }
        let integer = |x: f64| (x as i64).to_string();
        let (declared_type, min, max) = match ty {
            Fmi3Type::Float64 => {
                (v.unit.map(|u| fmi3::float64_type(u).0.to_string()), v.min.map(fmt_real), v.max.map(fmt_real))
            }
            Fmi3Type::Enumeration => {
                (v.enumeration.as_ref().map(|e| e.type_name.clone()), v.min.map(integer), v.max.map(integer))
            }
            _ => (None, v.min.map(integer), v.max.map(integer)),
        };
        let a = Attrs {
            head: VariableHead::of(v, fmi3::vr(v)),
            declared_type,
            // The unit comes with the declared type (its Float64Type): FMI 3.0 inherits it.
            unit: None,
            min,
            max,
            start,
            derivative: v.derivative_of.as_ref().and_then(|s| info.by_name(s)).map(fmi3::vr),
        };
        vars.push(match ty {
            Fmi3Type::Float64 => Var::Float64(a),
            Fmi3Type::Int32 => Var::Int32(a),
            Fmi3Type::Enumeration => Var::Enumeration(a),
            Fmi3Type::Boolean => Var::Boolean(a),
            Fmi3Type::String => unreachable!("handled above"),
        });
    }

    // The order of the schema: Output*, ContinuousStateDerivative*, InitialUnknown*.
    let mut outputs = Vec::new();
    let mut derivatives = Vec::new();
    let mut initial = Vec::new();
    // In state-vector order; with Model Exchange each lists the states and inputs it depends on.
    // FMI 3.0 adds the parameters to the knowns of Output and ContinuousStateDerivative (section
    // 2.4.8): each lists the parameters it depends on ([`ModelInfo::runtime_parameters`]) beside
    // its states and inputs.
    let runtime = |v: &Variable| {
        v.depends_on.as_ref().map(|d| {
            let mut all = d.clone();
            all.extend(info.runtime_parameters(v).into_iter().map(str::to_string));
            all
        })
    };
    for (d, _) in info.state_derivatives() {
        let dependencies = if info.model_exchange.is_some() { deps(info, &runtime(d)) } else { None };
        derivatives.push(Element::ContinuousStateDerivative(UnknownAttrs { vr: fmi3::vr(d), dependencies }));
    }
    for v in &info.variables {
        let vr = fmi3::vr(v);
        if v.causality == Causality::Output {
            outputs.push(Element::Output(UnknownAttrs { vr, dependencies: deps(info, &runtime(v)) }));
        }
        if is_initial_unknown(info, v) {
            initial.push(Element::InitialUnknown(UnknownAttrs { vr, dependencies: deps(info, &v.initial_depends_on) }));
        }
    }
    let mut unknowns = outputs;
    unknowns.extend(derivatives);
    unknowns.extend(initial);
    for z in info.model_exchange.iter().flat_map(|me| &me.event_indicators) {
        if let Some(v) = info.by_name(z) {
            unknowns.push(Element::EventIndicator(UnknownAttrs { vr: fmi3::vr(v), dependencies: None }));
        }
    }

    let model_exchange = info.model_exchange.as_ref().map(|me| {
        // A model with event indicators ends a run that a fixed step carried past its
        // domain in fmi3CompletedIntegratorStep ([`crate::ModelExchange`]).
        let own = MeOwn {
            per_element: false,
            needs_completed_step: !me.event_indicators.is_empty(),
            evaluate_discrete: false,
        };
        interface(info, me.provides_directional_derivative, own)
    });
    let cosim = interface(
        info,
        c.provides_directional_derivative,
        CoSimOwn {
            variable_step: c.can_handle_variable_communication_step_size,
            max_der: c.max_output_derivative_order,
            intermediate_update: false,
            might_return_early: false,
            return_early: false,
            event_mode: false,
            evaluate_discrete: false,
        },
    );
    let types = if types.is_empty() { None } else { Some(TypeDefinitions { types }) };
    let doc = ModelDescription::<Fmi3>::new(
        info,
        (),
        model_exchange,
        cosim,
        types,
        ModelVariables { vars },
        ModelStructure { unknowns },
    );
    to_xml(&doc)
}

#[cfg(test)]
mod tests {
    use crate::test_info::info;
    use crate::ModelExchange;

    #[test]
    fn fmi3_lists_the_parameters_among_the_knowns_of_outputs_and_derivatives_and_fmi2_does_not() {
        let mut a = info();
        a.model_exchange = Some(ModelExchange {
            states: vec!["x".into()],
            event_indicators: vec![],
            provides_directional_derivative: false,
        });
        // a Model Exchange description must say which parameters its derivative depends on
        a.variables[2] = a.variables[2].clone().depends_on(&["x", "u"]);
        a.variables[1] = a.variables[1].clone().depends_on(&["x"]);
        let e = a.check().unwrap_err();
        assert!(e.contains("x: a Model Exchange FMU's output or state derivative needs param_depends_on"), "{e}");
        a.variables[1] = a.variables[1].clone().param_depends_on(&[]);
        a.variables[2] = a.variables[2].clone().param_depends_on(&["k"]);
        a.check().unwrap();
        // y takes its parameter k from initial_depends_on
        assert_eq!(a.runtime_parameters(&a.variables[3]), ["k"]);
        let x3 = a.to_xml3().unwrap();
        // FMI 3.0 value references: u 0, x 1, der(x) 2, y 3, k 4
        assert!(x3.contains(r#"<ContinuousStateDerivative valueReference="2" dependencies="0 1 4"/>"#), "{x3}");
        assert!(x3.contains(r#"<Output valueReference="3" dependencies="0 4"/>"#), "{x3}");
        assert!(x3.contains(r#"<Output valueReference="1" dependencies="1"/>"#), "{x3}");
        let x2 = a.to_xml().unwrap();
        assert!(x2.contains(r#"<Unknown index="4" dependencies="1"/>"#), "FMI 2.0 lists no parameter: {x2}");
        let mut bad = a.clone();
        bad.variables[3] = bad.variables[3].clone().param_depends_on(&["u"]);
        assert!(bad.check().unwrap_err().contains("y: param_depends_on names u, which is no parameter"));
    }
}

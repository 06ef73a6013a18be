//! One scalar variable of an FMU ([`Variable`]) with its FMI 2.0 base type, causality,
//! variability, `initial` attribute and start value, and the builder the FMU crates declare their
//! tables with.

/// FMI 2.0 base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

/// FMI 2.0 causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// FMI 2.0 variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// A start value.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}
impl Variability {
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}
impl Initial {
    pub fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}
impl VarType {
    pub fn as_str(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }
}

/// One scalar variable of an FMU.
///
/// Value references are numbered per type from 0 without gaps (Real 0..n_real, Integer
/// 0..n_int, ...), so the C layer stores values in plain per-type arrays indexed by value reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub vr: u32,
    pub ty: VarType,
    pub description: String,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub unit: Option<&'static str>,
    pub start: Option<Start>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// For a state derivative: the name of its state (FMI `derivative` attribute).
    pub derivative_of: Option<String>,
    /// ModelStructure/Outputs dependencies (names of inputs the output depends on directly at a
    /// communication point). `None` omits the attribute (= depends on every known).
    pub depends_on: Option<Vec<String>>,
    /// ModelStructure/InitialUnknowns dependencies (names of parameters, inputs and exact start
    /// values). `None` omits the attribute (= depends on every known).
    pub initial_depends_on: Option<Vec<String>>,
    /// The parameters an output or a state derivative depends on after initialization: FMI 3.0
    /// counts them among the knowns of Output and ContinuousStateDerivative (section 2.4.8),
    /// FMI 2.0 does not (section 2.2.8). `None`: the parameters of `initial_depends_on` (an
    /// output that is a function of states, inputs and parameters depends on the same parameters
    /// at initialization and after); see [`crate::ModelInfo::runtime_parameters`].
    pub param_depends_on: Option<Vec<String>>,
    /// For an Integer that selects one of a fixed set of variants: the FMI 3.0 enumeration type
    /// it is declared as (FMI 2.0 keeps it an Integer with min/max; not part of the GUID).
    pub enumeration: Option<Enumeration>,
}

/// An FMI 3.0 `<EnumerationType>`: its name and (name, value, description) items.
#[derive(Clone, Debug, PartialEq)]
pub struct Enumeration {
    pub type_name: String,
    pub items: Vec<EnumItem>,
}

/// One `<Item>` of an enumeration type.
#[derive(Clone, Debug, PartialEq)]
pub struct EnumItem {
    pub name: String,
    pub value: i32,
    pub description: String,
}

impl Variable {
    fn new(ty: VarType, name: &str, vr: u32, description: &str) -> Self {
        Variable {
            name: name.to_string(),
            vr,
            ty,
            description: description.to_string(),
            causality: Causality::Local,
            variability: if ty == VarType::Real { Variability::Continuous } else { Variability::Discrete },
            initial: Some(Initial::Calculated),
            unit: None,
            start: None,
            min: None,
            max: None,
            derivative_of: None,
            depends_on: None,
            initial_depends_on: None,
            param_depends_on: None,
            enumeration: None,
        }
    }
    /// A Real; by default a calculated continuous local.
    pub fn real(name: &str, vr: u32, description: &str) -> Self {
        Self::new(VarType::Real, name, vr, description)
    }
    pub fn integer(name: &str, vr: u32, description: &str) -> Self {
        Self::new(VarType::Integer, name, vr, description)
    }
    pub fn boolean(name: &str, vr: u32, description: &str) -> Self {
        Self::new(VarType::Boolean, name, vr, description)
    }
    pub fn string(name: &str, vr: u32, description: &str) -> Self {
        Self::new(VarType::String, name, vr, description)
    }
    /// causality="parameter" variability="fixed" initial="exact" with a start value.
    pub fn parameter(mut self, start: Start) -> Self {
        self.causality = Causality::Parameter;
        self.variability = Variability::Fixed;
        self.initial = Some(Initial::Exact);
        self.start = Some(start);
        self
    }
    /// variability="tunable" (a parameter that may be changed between communication points).
    pub fn tunable(mut self) -> Self {
        self.variability = Variability::Tunable;
        self
    }
    /// causality="input" (no initial attribute) with a start value.
    pub fn input(mut self, start: Start) -> Self {
        self.causality = Causality::Input;
        self.variability = if self.ty == VarType::Real { Variability::Continuous } else { Variability::Discrete };
        self.initial = None;
        self.start = Some(start);
        self
    }
    /// causality="output" initial="calculated".
    pub fn output(mut self) -> Self {
        self.causality = Causality::Output;
        self.initial = Some(Initial::Calculated);
        self.start = None;
        self
    }
    /// initial="exact" with a start value (an output or local whose start value is set by the importer).
    pub fn exact(mut self, start: Start) -> Self {
        self.initial = Some(Initial::Exact);
        self.start = Some(start);
        self
    }
    pub fn unit(mut self, unit: &'static str) -> Self {
        self.unit = Some(unit);
        self
    }
    pub fn min(mut self, v: f64) -> Self {
        self.min = Some(v);
        self
    }
    pub fn max(mut self, v: f64) -> Self {
        self.max = Some(v);
        self
    }
    pub fn derivative_of(mut self, state: &str) -> Self {
        self.derivative_of = Some(state.to_string());
        self
    }
    /// Direct dependencies of an output on inputs at a communication point (`&[]`: none).
    pub fn depends_on(mut self, names: &[&str]) -> Self {
        self.depends_on = Some(names.iter().map(|s| s.to_string()).collect());
        self
    }
    /// The parameters the output or state derivative depends on after initialization (FMI 3.0).
    pub fn param_depends_on(mut self, names: &[&str]) -> Self {
        self.param_depends_on = Some(names.iter().map(|s| s.to_string()).collect());
        self
    }
    /// Dependencies of an initial unknown on the knowns of initialization mode.
    pub fn initial_depends_on(mut self, names: &[&str]) -> Self {
        self.initial_depends_on = Some(names.iter().map(|s| s.to_string()).collect());
        self
    }
    /// Declares an Integer as an FMI 3.0 enumeration of the given type.
    pub fn enumeration(mut self, e: Enumeration) -> Self {
        self.enumeration = Some(e);
        self
    }

    pub fn start_real(&self) -> f64 {
        match self.start {
            Some(Start::Real(v)) => v,
            _ => 0.0,
        }
    }
    pub fn start_integer(&self) -> i32 {
        match self.start {
            Some(Start::Integer(v)) => v,
            _ => 0,
        }
    }
    pub fn start_boolean(&self) -> bool {
        matches!(self.start, Some(Start::Boolean(true)))
    }
    pub fn start_string(&self) -> String {
        match &self.start {
            Some(Start::String(s)) => s.clone(),
            _ => String::new(),
        }
    }
}

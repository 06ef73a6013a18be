//! The one source of truth of every FMU's interface: its variable table ([`ModelInfo`]), declared
//! once in Rust and used by
//! * the FMI 2.0 C layer (`fivebar-fmi`: value references, causality/variability rules, start
//!   values, min/max checks, the GUID checked by `fmi2Instantiate`), and
//! * the `modelDescription.xml` writer ([`ModelInfo::to_xml`], serde + quick-xml) and the HTML
//!   documentation ([`ModelInfo::to_html`]) written by the packaging tool.
//!
//! The GUID is a deterministic hash of the model name, the crate version and the whole variable
//! table ([`ModelInfo::guid`]): any change of the interface or a new version gives a new GUID, and
//! the binary and the XML can never disagree because both call the same function.

use std::collections::BTreeSet;
use std::fmt::Write as _;

mod xml;
mod xml3;
mod xml_common;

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
    /// at initialization and after); see [`ModelInfo::runtime_parameters`].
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
    /// causality="calculatedParameter" variability="fixed" initial="calculated".
    pub fn calculated_parameter(mut self) -> Self {
        self.causality = Causality::CalculatedParameter;
        self.variability = Variability::Fixed;
        self.initial = Some(Initial::Calculated);
        self
    }
    /// initial="exact" with a start value (an output or local whose start value is set by the importer).
    pub fn exact(mut self, start: Start) -> Self {
        self.initial = Some(Initial::Exact);
        self.start = Some(start);
        self
    }
    pub fn discrete(mut self) -> Self {
        self.variability = Variability::Discrete;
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
    /// Dependencies of an initial unknown on the knowns of initialization mode.
    /// The parameters the output or state derivative depends on after initialization (FMI 3.0).
    pub fn param_depends_on(mut self, names: &[&str]) -> Self {
        self.param_depends_on = Some(names.iter().map(|s| s.to_string()).collect());
        self
    }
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

/// DefaultExperiment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub tolerance: Option<f64>,
    pub step_size: f64,
}

/// The fixed start of [`ModelInfo::canonical_text`].
pub const GUID_PREFIX: &str = "fivebar-fmi2|";

/// The CoSimulation capability flags, true to the implementation of `fivebar-fmi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoSimFlags {
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    pub can_run_asynchronuously: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
}

impl Default for CoSimFlags {
    /// What the `fivebar-fmi` layer implements: variable step sizes, FMU state get/set and
    /// serialization, several instances per process, Rust's allocator (the importer's memory
    /// callbacks are never used); no input interpolation, no output derivatives, no asynchronous
    /// steps, no directional derivatives.
    fn default() -> Self {
        CoSimFlags {
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            can_run_asynchronuously: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
        }
    }
}

/// The Model Exchange interface of an FMU (`<ModelExchange>` beside `<CoSimulation>`): which
/// variables are its continuous states and its event indicators. The state derivatives are the
/// variables whose `derivative_of` names a state; ModelStructure lists them (`<Derivatives>`,
/// `<ContinuousStateDerivative>`) in the order of `states`, which is the order of the state vector
/// of fmi2GetContinuousStates / fmi3GetContinuousStates. A `derivative_of` that names a variable
/// which is not a state (e.g. der(q3) of an output q3) stays a plain derivative attribute.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelExchange {
    /// Names of the continuous-state variables, in state-vector order.
    pub states: Vec<String>,
    /// Names of the variables whose values are the event indicators, in order.
    pub event_indicators: Vec<String>,
    /// providesDirectionalDerivative(s) of the Model Exchange interface.
    pub provides_directional_derivative: bool,
}

impl ModelInfo {
    /// The state derivatives in state-vector order: (derivative, state) for each state of the
    /// Model Exchange interface; without one, every variable with a `derivative_of` (the
    /// co-simulation-only description).
    pub fn state_derivatives(&self) -> Vec<(&Variable, &Variable)> {
        let with_state = |d: &'_ Variable| d.derivative_of.as_deref().and_then(|s| self.by_name(s));
        match &self.model_exchange {
            Some(me) => me
                .states
                .iter()
                .filter_map(|s| {
                    self.variables
                        .iter()
                        .find(|d| d.derivative_of.as_deref() == Some(s.as_str()))
                        .map(|d| (d, with_state(d)))
                })
                .filter_map(|(d, s)| s.map(|s| (d, s)))
                .collect(),
            None => self.variables.iter().filter_map(|d| with_state(d).map(|s| (d, s))).collect(),
        }
    }

    /// Whether `v` is a continuous state or a state derivative (for the InitialUnknowns rule).
    pub fn is_state_or_derivative(&self, v: &Variable) -> bool {
        self.state_derivatives().iter().any(|(d, s)| d.name == v.name || s.name == v.name)
    }

    /// Number of event indicators (0 without Model Exchange).
    pub fn number_of_event_indicators(&self) -> usize {
        self.model_exchange.as_ref().map_or(0, |m| m.event_indicators.len())
    }
}

/// The log categories every FMU of this project declares (and `fmi2SetDebugLogging` accepts).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "Life-cycle events: instantiation, initialization, resets, FMU state handling"),
    ("logStatusWarning", "Messages returned with fmi2Warning"),
    ("logStatusDiscard", "Messages returned with fmi2Discard"),
    ("logStatusError", "Messages returned with fmi2Error"),
    ("logStatusFatal", "Messages returned with fmi2Fatal"),
    ("logAll", "Every message, including per-step debug output"),
];

/// A unit with its SI base-unit exponents (kg, m, s, A, K, mol, cd, rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitDef {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub rad: i32,
}

/// Every unit the FMUs of this project may use.
pub const UNITS: &[UnitDef] = &[
    UnitDef { name: "rad", kg: 0, m: 0, s: 0, a: 0, rad: 1 },
    UnitDef { name: "rad/s", kg: 0, m: 0, s: -1, a: 0, rad: 1 },
    UnitDef { name: "rad/s2", kg: 0, m: 0, s: -2, a: 0, rad: 1 },
    UnitDef { name: "N.m", kg: 1, m: 2, s: -2, a: 0, rad: 0 },
    UnitDef { name: "N", kg: 1, m: 1, s: -2, a: 0, rad: 0 },
    UnitDef { name: "J", kg: 1, m: 2, s: -2, a: 0, rad: 0 },
    UnitDef { name: "V", kg: 1, m: 2, s: -3, a: -1, rad: 0 },
    UnitDef { name: "A", kg: 0, m: 0, s: 0, a: 1, rad: 0 },
    UnitDef { name: "A/s", kg: 0, m: 0, s: -1, a: 1, rad: 0 },
    UnitDef { name: "kg", kg: 1, m: 0, s: 0, a: 0, rad: 0 },
    UnitDef { name: "m", kg: 0, m: 1, s: 0, a: 0, rad: 0 },
    UnitDef { name: "m/s", kg: 0, m: 1, s: -1, a: 0, rad: 0 },
    UnitDef { name: "m/s2", kg: 0, m: 1, s: -2, a: 0, rad: 0 },
    UnitDef { name: "kg.m2", kg: 1, m: 2, s: 0, a: 0, rad: 0 },
    UnitDef { name: "s", kg: 0, m: 0, s: 1, a: 0, rad: 0 },
    UnitDef { name: "Hz", kg: 0, m: 0, s: -1, a: 0, rad: 0 },
    UnitDef { name: "Ohm", kg: 1, m: 2, s: -3, a: -2, rad: 0 },
    UnitDef { name: "H", kg: 1, m: 2, s: -2, a: -2, rad: 0 },
    UnitDef { name: "V/(rad/s)", kg: 1, m: 2, s: -2, a: -1, rad: -1 },
    UnitDef { name: "N.m/A", kg: 1, m: 2, s: -2, a: -1, rad: 0 },
    UnitDef { name: "N.m.s/rad", kg: 1, m: 2, s: -1, a: 0, rad: -1 },
    UnitDef { name: "N.m/rad", kg: 1, m: 2, s: -2, a: 0, rad: -1 },
    UnitDef { name: "1", kg: 0, m: 0, s: 0, a: 0, rad: 0 },
];

/// One FMU's complete interface.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    /// modelName = modelIdentifier (the .so name and the FMU file name).
    pub model_identifier: &'static str,
    pub description: String,
    /// Crate version, part of the GUID.
    pub version: &'static str,
    pub generation_tool: String,
    pub variables: Vec<Variable>,
    pub default_experiment: DefaultExperiment,
    pub cosim: CoSimFlags,
    /// The Model Exchange interface, if the FMU has one.
    pub model_exchange: Option<ModelExchange>,
    /// HTML fragment for documentation/index.html: the model and its equations' sources in the thesis.
    pub documentation_html: String,
}

/// FNV-1a, 64 bit, with a given offset basis.
fn fnv1a64(bytes: &[u8], basis: u64) -> u64 {
    let mut h = basis;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

impl ModelInfo {
    /// Number of variables of one type (= 1 + the largest value reference of that type).
    pub fn count(&self, ty: VarType) -> usize {
        self.variables.iter().filter(|v| v.ty == ty).count()
    }

    /// The variable of type `ty` with value reference `vr`.
    pub fn variable(&self, ty: VarType, vr: u32) -> Option<&Variable> {
        self.variables.iter().find(|v| v.ty == ty && v.vr == vr)
    }

    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// 1-based index in ModelVariables.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name).map(|i| i + 1)
    }

    /// The text the GUID is a hash of: model identifier, version and every attribute of every
    /// variable, after the fixed prefix `fivebar-fmi2|`. The prefix is part of the GUID rule (it
    /// names the layer as it was first published), so it stays whatever the crate is called: the
    /// same table keeps the same GUID.
    pub fn canonical_text(&self) -> String {
        let mut s = format!("{GUID_PREFIX}{}|{}|", self.model_identifier, self.version);
        for v in &self.variables {
            let _ = write!(
                s,
                "{}|{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?};",
                v.name,
                v.vr,
                v.ty,
                v.causality,
                v.variability,
                v.initial,
                v.unit,
                v.start,
                v.min,
                v.max,
                v.derivative_of
            );
        }
        if let Some(me) = &self.model_exchange {
            let _ = write!(s, "me|{:?}|{:?}|{}", me.states, me.event_indicators, me.provides_directional_derivative);
        }
        s
    }

    /// Deterministic GUID `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`: two FNV-1a 64-bit hashes of
    /// [`ModelInfo::canonical_text`] with different offset bases.
    pub fn guid(&self) -> String {
        let text = self.canonical_text();
        let h1 = fnv1a64(text.as_bytes(), 0xcbf2_9ce4_8422_2325);
        let h2 = fnv1a64(text.as_bytes(), 0x6c62_272e_07bb_0142);
        let hex = format!("{h1:016x}{h2:016x}");
        format!("{{{}-{}-{}-{}-{}}}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
    }

    /// Checks the table: unique names, per-type value references 0..n without gaps, legal
    /// causality/variability/initial combinations (FMI 2.0 section 2.2.7), start values where
    /// required and forbidden, start type matching the variable type, known units, derivative
    /// and dependency names that exist.
    pub fn check(&self) -> Result<(), String> {
        let mut names = BTreeSet::new();
        for v in &self.variables {
            if !names.insert(v.name.as_str()) {
                return Err(format!("variable name {} is not unique", v.name));
            }
        }
        for ty in [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String] {
            let mut vrs: Vec<u32> = self.variables.iter().filter(|v| v.ty == ty).map(|v| v.vr).collect();
            vrs.sort_unstable();
            for (i, vr) in vrs.iter().enumerate() {
                if *vr as usize != i {
                    return Err(format!(
                        "{} value references must be 0..{} without gaps or duplicates",
                        ty.as_str(),
                        vrs.len()
                    ));
                }
            }
        }
        use Causality as C;
        use Initial as I;
        use Variability as V;
        for v in &self.variables {
            let legal = matches!(
                (v.causality, v.variability, v.initial),
                (C::Parameter, V::Fixed | V::Tunable, Some(I::Exact))
                    | (C::CalculatedParameter, V::Fixed | V::Tunable, Some(I::Calculated | I::Approx))
                    | (C::Input, V::Discrete | V::Continuous, None)
                    | (C::Output, V::Constant, Some(I::Exact))
                    | (C::Output, V::Discrete | V::Continuous, Some(_))
                    | (C::Local, V::Constant, Some(I::Exact))
                    | (C::Local, V::Fixed | V::Tunable, Some(I::Calculated | I::Approx))
                    | (C::Local, V::Discrete | V::Continuous, Some(_))
                    | (C::Independent, V::Continuous, None)
            );
            if !legal {
                return Err(format!("{}: illegal causality/variability/initial combination", v.name));
            }
            if v.ty != VarType::Real && v.variability == V::Continuous {
                return Err(format!("{}: only Real variables may be continuous", v.name));
            }
            let needs_start = matches!(v.initial, Some(I::Exact | I::Approx)) || v.causality == C::Input;
            if needs_start != v.start.is_some() {
                return Err(format!("{}: start value {}", v.name, if needs_start { "missing" } else { "not allowed" }));
            }
            let type_ok = match (&v.start, v.ty) {
                (None, _) => true,
                (Some(Start::Real(x)), VarType::Real) => x.is_finite(),
                (Some(Start::Integer(_)), VarType::Integer) => true,
                (Some(Start::Boolean(_)), VarType::Boolean) => true,
                (Some(Start::String(_)), VarType::String) => true,
                _ => false,
            };
            if !type_ok {
                return Err(format!("{}: start value of the wrong type or not finite", v.name));
            }
            if let Some(u) = v.unit {
                if !UNITS.iter().any(|d| d.name == u) {
                    return Err(format!("{}: unit {u} has no definition", v.name));
                }
            }
            if let Some(s) = &v.derivative_of {
                if self.by_name(s).is_none() {
                    return Err(format!("{}: derivative of unknown state {s}", v.name));
                }
            }
            for d in v.depends_on.iter().chain(v.initial_depends_on.iter()).flatten() {
                if self.by_name(d).is_none() {
                    return Err(format!("{}: dependency on unknown variable {d}", v.name));
                }
            }
            if let (Some(lo), Some(Start::Real(x))) = (v.min, &v.start) {
                if *x < lo {
                    return Err(format!("{}: start below min", v.name));
                }
            }
            if let (Some(hi), Some(Start::Real(x))) = (v.max, &v.start) {
                if *x > hi {
                    return Err(format!("{}: start above max", v.name));
                }
            }
        }
        if let Some(me) = &self.model_exchange {
            for s in &me.states {
                let state = self.by_name(s).ok_or_else(|| format!("Model Exchange state {s} is no variable"))?;
                if state.ty != VarType::Real || state.variability != Variability::Continuous {
                    return Err(format!("Model Exchange state {s} must be a continuous Real"));
                }
                let n = self.variables.iter().filter(|d| d.derivative_of.as_deref() == Some(s.as_str())).count();
                if n != 1 {
                    return Err(format!("Model Exchange state {s} has {n} derivative variables (needs exactly one)"));
                }
            }
            for z in &me.event_indicators {
                let v = self.by_name(z).ok_or_else(|| format!("event indicator {z} is no variable"))?;
                if v.ty != VarType::Real || v.variability != Variability::Continuous {
                    return Err(format!("event indicator {z} must be a continuous Real"));
                }
            }
        }
        // The knowns of ModelStructure Outputs and Derivatives: inputs, the continuous states
        // (Model Exchange) and the independent variable (FMI 2.0 section 2.2.8, FMI 3.0 section
        // 2.4.8); a parameter or another output is no known there.
        let states = self.model_exchange.iter().flat_map(|me| &me.states).collect::<Vec<_>>();
        for v in &self.variables {
            for d in v.depends_on.iter().flatten() {
                let known = self.by_name(d).is_some_and(|k| {
                    matches!(k.causality, Causality::Input | Causality::Independent) || states.contains(&d)
                });
                if !known {
                    return Err(format!(
                        "{}: dependency on {d}, which is neither an input nor a Model Exchange state \
                         (the knowns of ModelStructure Outputs and Derivatives); move it to \
                         initial_depends_on or declare {d} a state",
                        v.name
                    ));
                }
            }
        }
        // FMI 3.0's parameter knowns: every name a parameter; a Model Exchange FMU says which
        // parameters each output and state derivative depends on (explicitly or through its
        // initial_depends_on), so that no FMI 3.0 list omits one.
        for v in &self.variables {
            for d in v.param_depends_on.iter().flatten() {
                if !self.by_name(d).is_some_and(|k| k.causality == Causality::Parameter) {
                    return Err(format!("{}: param_depends_on names {d}, which is no parameter", v.name));
                }
            }
            let unknown = v.causality == Causality::Output || v.derivative_of.is_some();
            if self.model_exchange.is_some()
                && unknown
                && v.param_depends_on.is_none()
                && v.initial_depends_on.is_none()
            {
                return Err(format!(
                    "{}: a Model Exchange FMU's output or state derivative needs param_depends_on (the parameters it \
                     depends on, FMI 3.0 knowns) or initial_depends_on",
                    v.name
                ));
            }
        }
        Ok(())
    }

    /// The parameters `v` depends on after initialization, the FMI 3.0 knowns of its Output or
    /// ContinuousStateDerivative element: [`Variable::param_depends_on`], else the parameters of
    /// its `initial_depends_on`, else none (a co-simulation output that reports an internal state
    /// at a communication point, such as a controller's held sample).
    pub fn runtime_parameters<'a>(&'a self, v: &'a Variable) -> Vec<&'a str> {
        match (&v.param_depends_on, &v.initial_depends_on) {
            (Some(p), _) => p.iter().map(String::as_str).collect(),
            (None, Some(init)) => init
                .iter()
                .filter(|d| self.by_name(d).is_some_and(|k| k.causality == Causality::Parameter))
                .map(String::as_str)
                .collect(),
            (None, None) => Vec::new(),
        }
    }

    /// The modelDescription.xml text (FMI 2.0 co-simulation).
    pub fn to_xml(&self) -> Result<String, String> {
        self.check()?;
        xml::write(self)
    }

    /// The FMI 3.0 co-simulation modelDescription.xml text of the same table (value references
    /// mapped by [`fmi3`]). Checks in addition that every type fits its value-reference block and
    /// that each enumeration lists its start value.
    pub fn to_xml3(&self) -> Result<String, String> {
        self.check()?;
        for ty in [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String] {
            if self.count(ty) as u32 > fmi3::BLOCK {
                return Err(format!(
                    "more than {} {} variables do not fit the FMI 3.0 value references",
                    fmi3::BLOCK,
                    ty.as_str()
                ));
            }
        }
        for v in &self.variables {
            if let Some(e) = &v.enumeration {
                if v.ty != VarType::Integer {
                    return Err(format!("{}: only an Integer can be an enumeration", v.name));
                }
                let start = v.start_integer();
                if v.start.is_some() && !e.items.iter().any(|i| i.value == start) {
                    return Err(format!("{}: start value {start} is no item of {}", v.name, e.type_name));
                }
            }
            if let Some(u) = v.unit {
                if fmi3::float64_type(u).0 == "Float64" {
                    return Err(format!("{}: unit {u} has no FMI 3.0 Float64Type", v.name));
                }
            }
        }
        xml3::write(self)
    }

    /// documentation/index.html: the description, the equations' sources and the variable table.
    pub fn to_html(&self) -> String {
        self.to_html_for(2)
    }

    /// documentation/index.html of the FMI `version` (2 or 3) FMU: the value references and type
    /// names are those of that version.
    pub fn to_html_for(&self, version: u8) -> String {
        fn esc(s: &str) -> String {
            s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
        }
        let mut h = String::new();
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{0}</title>\n<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:2px 6px;text-align:left}}</style></head><body>\n<h1>{0}</h1>\n<p>{1}</p>\n<p>{6} <code>{2}</code>, version {3}, generated by {4}.</p>\n{5}\n<h2>Variables</h2>\n<table><tr><th>name</th><th>type</th><th>vr</th><th>causality</th><th>variability</th><th>initial</th><th>start</th><th>unit</th><th>min</th><th>max</th><th>description</th></tr>\n",
            esc(self.model_identifier),
            esc(&self.description),
            self.guid(),
            self.version,
            esc(&self.generation_tool),
            self.documentation_html,
            match (version == 3, self.model_exchange.is_some()) {
                (true, false) => "FMI 3.0 co-simulation, instantiationToken",
                (true, true) => "FMI 3.0 co-simulation and model exchange, instantiationToken",
                (false, false) => "FMI 2.0 co-simulation, GUID",
                (false, true) => "FMI 2.0 co-simulation and model exchange, GUID",
            }
        );
        for v in &self.variables {
            let start = match &v.start {
                None => String::new(),
                Some(Start::Real(x)) => format!("{x}"),
                Some(Start::Integer(x)) => format!("{x}"),
                Some(Start::Boolean(x)) => format!("{x}"),
                Some(Start::String(x)) => esc(x),
            };
            let _ = writeln!(
                h,
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(&v.name),
                if version == 3 { fmi3::type_of(v).as_str() } else { v.ty.as_str() },
                if version == 3 { fmi3::vr(v) } else { v.vr },
                v.causality.as_str(),
                v.variability.as_str(),
                v.initial.map(|i| i.as_str()).unwrap_or(""),
                start,
                v.unit.unwrap_or(""),
                v.min.map(|x| x.to_string()).unwrap_or_default(),
                v.max.map(|x| x.to_string()).unwrap_or_default(),
                esc(&v.description)
            );
        }
        h.push_str("</table>\n</body></html>\n");
        h
    }

    /// The variable table as Markdown (for docs/fmi.md).
    pub fn to_markdown(&self) -> String {
        let mut m = format!(
            "### {}\n\n{}\n\n| name | type | vr | causality | variability | initial | start | unit | description |\n|---|---|---|---|---|---|---|---|---|\n",
            self.model_identifier, self.description
        );
        for v in &self.variables {
            let start = match &v.start {
                None => String::new(),
                Some(Start::Real(x)) => format!("{x}"),
                Some(Start::Integer(x)) => format!("{x}"),
                Some(Start::Boolean(x)) => format!("{x}"),
                Some(Start::String(x)) => x.clone(),
            };
            let _ = writeln!(
                m,
                "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} |",
                v.name,
                v.ty.as_str(),
                v.vr,
                v.causality.as_str(),
                v.variability.as_str(),
                v.initial.map(|i| i.as_str()).unwrap_or(""),
                start,
                v.unit.unwrap_or(""),
                v.description.replace('|', "/")
            );
        }
        m
    }

    /// The units used by the variables, in the order of [`UNITS`].
    pub fn used_units(&self) -> Vec<UnitDef> {
        UNITS.iter().filter(|u| self.variables.iter().any(|v| v.unit == Some(u.name))).copied().collect()
    }
}

/// The FMI 3.0 view of a variable table: one value-reference space for all types, derived from
/// the per-type value references of the declaration (so an FMI 2.0 Real keeps its number):
///
/// | FMI 2.0 type | FMI 3.0 type | FMI 3.0 value reference |
/// |---|---|---|
/// | Real | Float64 | the Real value reference (0, 1, ...) |
/// | Integer with an enumeration | Enumeration (fmi3Get/SetInt64) | [`fmi3::INTEGER_BASE`] + the Integer value reference |
/// | other Integer | Int32 | [`fmi3::INTEGER_BASE`] + the Integer value reference |
/// | Boolean | Boolean | [`fmi3::BOOLEAN_BASE`] + the Boolean value reference |
/// | String | String | [`fmi3::STRING_BASE`] + the String value reference |
/// | (none) | Float64 `time`, causality="independent" | [`fmi3::TIME_VR`] |
pub mod fmi3 {
    use crate::{ModelInfo, VarType, Variable};

    /// First FMI 3.0 value reference of the Integer (Int32 and Enumeration) variables.
    pub const INTEGER_BASE: u32 = 10_000;
    /// First FMI 3.0 value reference of the Boolean variables.
    pub const BOOLEAN_BASE: u32 = 20_000;
    /// First FMI 3.0 value reference of the String variables.
    pub const STRING_BASE: u32 = 30_000;
    /// The value reference of the independent variable `time`.
    pub const TIME_VR: u32 = 40_000;
    /// Most variables of one type the mapping has room for.
    pub const BLOCK: u32 = 10_000;

    /// The FMI 3.0 type of a variable.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Fmi3Type {
        Float64,
        Int32,
        Enumeration,
        Boolean,
        String,
    }

    impl Fmi3Type {
        pub fn as_str(self) -> &'static str {
            match self {
                Fmi3Type::Float64 => "Float64",
                Fmi3Type::Int32 => "Int32",
                Fmi3Type::Enumeration => "Enumeration",
                Fmi3Type::Boolean => "Boolean",
                Fmi3Type::String => "String",
            }
        }
    }

    pub fn type_of(v: &Variable) -> Fmi3Type {
        match v.ty {
            VarType::Real => Fmi3Type::Float64,
            VarType::Integer if v.enumeration.is_some() => Fmi3Type::Enumeration,
            VarType::Integer => Fmi3Type::Int32,
            VarType::Boolean => Fmi3Type::Boolean,
            VarType::String => Fmi3Type::String,
        }
    }

    /// The base of the FMI 3.0 value references of the FMI 2.0 type `ty`.
    pub fn base(ty: VarType) -> u32 {
        match ty {
            VarType::Real => 0,
            VarType::Integer => INTEGER_BASE,
            VarType::Boolean => BOOLEAN_BASE,
            VarType::String => STRING_BASE,
        }
    }

    /// The FMI 3.0 value reference of a variable.
    pub fn vr(v: &Variable) -> u32 {
        base(v.ty) + v.vr
    }

    /// The FMI 2.0 type and per-type value reference behind an FMI 3.0 value reference (`None`
    /// for `time` and for numbers outside the four blocks; the variable may still not exist).
    pub fn split(vr: u32) -> Option<(VarType, u32)> {
        match vr {
            0..INTEGER_BASE => Some((VarType::Real, vr)),
            INTEGER_BASE..BOOLEAN_BASE => Some((VarType::Integer, vr - INTEGER_BASE)),
            BOOLEAN_BASE..STRING_BASE => Some((VarType::Boolean, vr - BOOLEAN_BASE)),
            STRING_BASE..TIME_VR => Some((VarType::String, vr - STRING_BASE)),
            _ => None,
        }
    }

    /// The variable with FMI 3.0 value reference `vr`.
    pub fn variable(info: &ModelInfo, vr: u32) -> Option<&Variable> {
        split(vr).and_then(|(ty, k)| info.variable(ty, k))
    }

    /// The `Float64Type` (name, quantity) the variables of a unit are declared with.
    pub fn float64_type(unit: &str) -> (&'static str, &'static str) {
        match unit {
            "rad" => ("Angle", "Angle"),
            "rad/s" => ("AngularVelocity", "AngularVelocity"),
            "rad/s2" => ("AngularAcceleration", "AngularAcceleration"),
            "N.m" => ("Torque", "Torque"),
            "N" => ("Force", "Force"),
            "J" => ("Energy", "Energy"),
            "V" => ("Voltage", "ElectricPotential"),
            "A" => ("Current", "ElectricCurrent"),
            "A/s" => ("CurrentRate", "ElectricCurrentRate"),
            "kg" => ("Mass", "Mass"),
            "m" => ("Length", "Length"),
            "m/s" => ("Velocity", "Velocity"),
            "m/s2" => ("Acceleration", "Acceleration"),
            "kg.m2" => ("MomentOfInertia", "MomentOfInertia"),
            "s" => ("Time", "Time"),
            "Hz" => ("Frequency", "Frequency"),
            "Ohm" => ("Resistance", "Resistance"),
            "H" => ("Inductance", "Inductance"),
            "V/(rad/s)" => ("BackEmfConstant", "BackEmfConstant"),
            "N.m/A" => ("TorqueConstant", "TorqueConstant"),
            "N.m.s/rad" => ("RotationalDamping", "RotationalDampingConstant"),
            "N.m/rad" => ("RotationalStiffness", "RotationalSpringConstant"),
            "1" => ("Dimensionless", "Dimensionless"),
            _ => ("Float64", "Float64"),
        }
    }
}

/// Formats a Real exactly (shortest round-trip representation).
pub fn fmt_real(x: f64) -> String {
    format!("{x:?}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> ModelInfo {
        ModelInfo {
            model_identifier: "Demo",
            description: "demo".into(),
            version: "1.2.3",
            generation_tool: "test".into(),
            variables: vec![
                Variable::real("u", 0, "input").input(Start::Real(0.0)).unit("N.m"),
                Variable::real("x", 1, "state").output().exact(Start::Real(1.0)).unit("rad").depends_on(&[]),
                Variable::real("der(x)", 2, "rate").unit("rad/s").derivative_of("x"),
                Variable::real("y", 3, "output")
                    .output()
                    .unit("rad")
                    .depends_on(&["u"])
                    .initial_depends_on(&["u", "k"]),
                Variable::real("k", 4, "gain").parameter(Start::Real(2.0)).min(0.0),
                Variable::integer("mode", 0, "mode").parameter(Start::Integer(1)).min(1.0).max(3.0),
            ],
            default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 1.0, tolerance: None, step_size: 1e-3 },
            cosim: CoSimFlags::default(),
            model_exchange: None,
            documentation_html: String::new(),
        }
    }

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

    #[test]
    fn guid_is_deterministic_and_changes_with_the_table_and_the_version() {
        let a = info();
        assert_eq!(a.guid(), info().guid());
        let g = a.guid();
        assert_eq!(g.len(), 38);
        assert!(g.starts_with('{') && g.ends_with('}'));
        let mut b = info();
        b.variables[4].start = Some(Start::Real(2.5));
        assert_ne!(b.guid(), g, "a changed start value must change the GUID");
        let mut c = info();
        c.version = "1.2.4";
        assert_ne!(c.guid(), g, "a new version must change the GUID");
        let mut d = info();
        d.variables[1].unit = Some("m");
        assert_ne!(d.guid(), g);
    }

    #[test]
    fn check_rejects_inconsistent_tables() {
        info().check().unwrap();
        let mut a = info();
        a.variables[3].vr = 7;
        assert!(a.check().unwrap_err().contains("without gaps"));
        let mut b = info();
        b.variables[0].start = None;
        assert!(b.check().unwrap_err().contains("start value missing"));
        let mut c = info();
        c.variables[1].name = "u".into();
        assert!(c.check().unwrap_err().contains("not unique"));
        let mut d = info();
        d.variables[4].variability = Variability::Continuous;
        assert!(d.check().unwrap_err().contains("illegal"));
        let mut e = info();
        e.variables[0].unit = Some("furlong");
        assert!(e.check().unwrap_err().contains("furlong"));
        let mut f = info();
        f.variables[3].depends_on = Some(vec!["nothing".into()]);
        assert!(f.check().unwrap_err().contains("nothing"));
        // A parameter is a known of InitialUnknowns only, not of Outputs (FMI 2.0 section 2.2.8).
        let mut g = info();
        g.variables[3].depends_on = Some(vec!["k".into()]);
        let e = g.check().unwrap_err();
        assert!(e.contains("y: dependency on k") && e.contains("neither an input"), "{e}");
    }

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

//! One FMU's interface ([`ModelInfo`]): its variable table, default experiment, co-simulation
//! flags and Model Exchange interface, and the lookups the writers and the FMI layer share.

use crate::{Causality, VarType, Variable};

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

/// DefaultExperiment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: f64,
    pub stop_time: f64,
    pub tolerance: Option<f64>,
    pub step_size: f64,
}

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

/// The log categories every FMU of this project declares (and `fmi2SetDebugLogging` accepts).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "Life-cycle events: instantiation, initialization, resets, FMU state handling"),
    ("logStatusWarning", "Messages returned with fmi2Warning"),
    ("logStatusDiscard", "Messages returned with fmi2Discard"),
    ("logStatusError", "Messages returned with fmi2Error"),
    ("logStatusFatal", "Messages returned with fmi2Fatal"),
    ("logAll", "Every message, including per-step debug output"),
];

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

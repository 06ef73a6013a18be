//! What a run is asked (the models, their parameters, the duration, the exchange order) and what
//! it returns (the record of every column at every step, the timing).

use crate::{Role, H};

/// A parameter or start value as given by the caller; it is set through the fmi2SetXXX of the
/// variable's declared type.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    String(String),
}

impl Value {
    pub(crate) fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::Real(x) => Some(x),
            Value::Integer(i) => Some(i as f64),
            _ => None,
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x:?}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Boolean(b) => write!(f, "{b}"),
            Value::String(s) => write!(f, "{s:?}"),
        }
    }
}

/// The parameters of one run per role, each in the order given (loop.py `params`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Params {
    pub plant: Vec<(String, Value)>,
    pub motor: Vec<(String, Value)>,
    pub controller: Vec<(String, Value)>,
}

impl Params {
    pub fn of(&self, role: Role) -> &Vec<(String, Value)> {
        match role {
            Role::Plant => &self.plant,
            Role::Motor => &self.motor,
            Role::Controller => &self.controller,
        }
    }
    pub fn of_mut(&mut self, role: Role) -> &mut Vec<(String, Value)> {
        match role {
            Role::Plant => &mut self.plant,
            Role::Motor => &mut self.motor,
            Role::Controller => &mut self.controller,
        }
    }
}

/// The master's order of calls at a communication point (loop.py `ORDERS`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    GaussSeidel,
    Jacobi,
}

impl Order {
    pub fn parse(s: &str) -> Result<Order, String> {
        match s {
            "gauss-seidel" => Ok(Order::GaussSeidel),
            "jacobi" => Ok(Order::Jacobi),
            _ => Err(format!("order must be one of ('gauss-seidel', 'jacobi'), got '{s}'")),
        }
    }
}

/// One closed-loop run: the arguments of loop.py `ClosedLoop.run` and the three models.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// modelIdentifiers of the three roles (fmus.toml).
    pub plant: String,
    pub motor: String,
    pub controller: String,
    pub params: Params,
    pub duration: f64,
    pub h: f64,
    pub tolerance: Option<f64>,
    pub start_on_reference: bool,
    pub start_on_trajectory: bool,
    pub record_locals: bool,
    pub order: Order,
    /// The record's columns to keep ("plant.q1", ...; `None`: all). The loop computes every
    /// column at every step; only these are stored, so the memory of a run is steps x kept.
    pub keep: Option<Vec<String>>,
    /// Time each group of FMI calls (controller, motor and plant doStep, the get/set calls): a
    /// clock read per group per step, off by default.
    pub profile: bool,
}

impl Job {
    /// A run of the given models with loop.py's defaults (20 s, h = 0.8 ms, start on the
    /// reference, Gauss-Seidel).
    pub fn new(plant: &str, motor: &str, controller: &str) -> Job {
        Job {
            plant: plant.into(),
            motor: motor.into(),
            controller: controller.into(),
            params: Params::default(),
            duration: 20.0,
            h: H,
            tolerance: None,
            start_on_reference: true,
            start_on_trajectory: false,
            record_locals: false,
            order: Order::GaussSeidel,
            keep: None,
            profile: false,
        }
    }
}

/// Wall times of a run (loop.py `Result.timing`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timing {
    /// Reference start and the three initializations.
    pub init_s: f64,
    pub loop_wall_s: f64,
    /// With [`Job::profile`]: doStep of controller, motor, plant, and all get/set calls.
    pub do_step_s: Option<[f64; 3]>,
    pub getset_s: Option<f64>,
}

/// The record of a run: `steps` rows of `columns` (row-major), row k at t_k = k h holding the
/// plant outputs at t_k, the controller's sample k and the motor outputs applied over
/// [t_k, t_k + h] (loop.py).
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub columns: Vec<String>,
    pub steps: usize,
    pub data: Vec<f64>,
    pub timing: Timing,
}

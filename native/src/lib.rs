//! The sampled closed loop controller → motor → plant (docs/control.md), run in this process over
//! the FMUs' own models and FMI layer: the engine of the Python module `fivebar._native`
//! (python/fivebar/native.py, docs/python.md).
//!
//! It is the master of `python/fivebar/loop.py` (`ClosedLoop.run`) written in Rust, not a second
//! model of the loop: each of the three roles is an FMI 2.0 co-simulation instance of the model
//! the FMU binary serves (`fmu_plant::served_models()`, `fmu_controller::served_models()`), created by
//! [`fmi2::instantiate_in_process`] and driven through the bodies of the exported fmi2* functions
//! ([`fmi2::get_real`], [`fmi2::set_real`], [`fmi2::do_step`], ...) with the same calls in the same
//! order as the ctypes master makes through the shared library. The signals are therefore the FMU
//! loop's bit for bit (python/tests/test_native.py checks it); what is saved is the per-call cost
//! of Python and ctypes.
//!
//! The order of calls (module documentation of loop.py): initialization of the plant, then of the
//! controller with the plant's encoder angles, then of the motor with the controller's voltages and
//! the plant's motor-shaft rates; at each communication point t_k = k h either Gauss-Seidel (plant
//! outputs, controller inputs, controller outputs, motor inputs, motor outputs, plant inputs) or
//! Jacobi (all outputs, then all inputs), then doStep controller, motor, plant.
//!
//! Parameters are named as the FMUs declare them and looked up in each model's own variable table
//! (`Model::spec()`, the table modelDescription.xml is written from). The FMUs' messages (a value
//! out of its range, a failed step) are collected by an in-process logger and become the error
//! text.

use fivebar_fmi::md::{Causality, VarType};
use fivebar_fmi::{ModelEntry, ModelSpec};

mod fmu;
mod job;
mod run;

pub use job::{Job, Order, Output, Params, Timing, Value};
pub use run::{run, run_batch};

/// The communication step of the loop: the thesis's sampling period T_s = 0.8 ms (loop.py `H`).
pub const H: f64 = 0.0008;

/// A role of the loop, in the order of [`Params`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Plant,
    Motor,
    Controller,
}

impl Role {
    pub const ALL: [Role; 3] = [Role::Plant, Role::Motor, Role::Controller];
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Motor => "motor",
            Role::Controller => "controller",
        }
    }
}

/// What each FMU of the loop must declare (all Real): loop.py `INTERFACE`, (role, inputs,
/// outputs). The record of a role holds these outputs first, then its other Real outputs.
pub const INTERFACE: [(Role, &[&str], &[&str]); 3] = [
    (Role::Plant, &["tau1", "tau2"], &["q1", "q2", "dq1", "dq2"]),
    (Role::Controller, &["q1", "q2"], &["Va1", "Va2"]),
    (Role::Motor, &["Va1", "Va2", "w1", "w2"], &["tau1", "tau2"]),
];

/// Where the controller's encoders and the motors' back EMF read the plant: loop.py `SENSORS`,
/// (which, candidate pairs in order of preference). The motor-side angle and rate when the plant
/// declares them, else the link's.
pub const SENSORS: [(&str, [[&str; 2]; 2]); 2] = [
    ("angle", [["motor_angle1", "motor_angle2"], ["q1", "q2"]]),
    ("rate", [["motor_rate1", "motor_rate2"], ["dq1", "dq2"]]),
];

fn interface(role: Role) -> (&'static [&'static str], &'static [&'static str]) {
    let (_, i, o) = INTERFACE.iter().find(|(r, _, _)| *r == role).expect("every role is in INTERFACE");
    (i, o)
}

/// Every model the workspace's FMU libraries serve (the plant side's, then the controllers').
pub fn models() -> Vec<ModelEntry> {
    let mut v = fmu_plant::served_models();
    v.extend(fmu_controller::served_models());
    v
}

/// The models that declare the interface of `role` (what [`INTERFACE`] asks of it), in the
/// order of [`models`].
pub fn models_for(role: Role) -> Vec<ModelEntry> {
    let (ins, outs) = interface(role);
    let real = |spec: &ModelSpec, n: &str, c: Causality| {
        spec.info.by_name(n).is_some_and(|v| v.causality == c && v.ty == VarType::Real)
    };
    models()
        .into_iter()
        .filter(|m| {
            let spec = (m.spec)();
            ins.iter().all(|n| real(spec, n, Causality::Input)) && outs.iter().all(|n| real(spec, n, Causality::Output))
        })
        .collect()
}

/// The model with this modelIdentifier, or an error naming the ones there are.
pub fn model(identifier: &str) -> Result<ModelEntry, String> {
    let all = models();
    match all.iter().find(|m| (m.spec)().info.model_identifier == identifier) {
        Some(m) => Ok(*m),
        None => {
            let names: Vec<&str> = all.iter().map(|m| (m.spec)().info.model_identifier).collect();
            Err(format!("no model '{identifier}' in this module (models: {})", names.join(", ")))
        }
    }
}

#[cfg(test)]
mod tests;

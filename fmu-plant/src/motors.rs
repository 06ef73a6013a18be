//! The `DCMotors` FMU: the DC gear-motor pair of section 5.1, eq. (5.2), from
//! `fivebar_core::plant::motor`, with its optional inductance, friction and backlash dead zone:
//! [`MotorsCs`] for co-simulation, [`MotorsMe`] (in `me.rs`, any L) for Model Exchange.

mod me;
mod variables;

use fivebar_core::physics::Vec2;
use fivebar_core::plant::motor::{DcMotors as Motors, MotorConfig, MotorOutput, MotorSensitivity};
use fivebar_fmi::declare::Report;
use fivebar_fmi::{Experiment, Model, ModelError, ModelSpec, Values};

pub use me::MotorsMe;
pub use variables::{config_from, spec, MotorInputs, MotorKey, MotorReport};
use variables::{inputs, write};

/// Co-simulation: the outputs of the output mode at each communication point.
pub struct MotorsCs(Motors);

/// The motors of `cfg` initialised with the inputs in `values`.
fn start(cfg: MotorConfig, values: &Values) -> Motors {
    let mut motors = Motors::new(cfg);
    let u = inputs(values);
    motors.initialize(u.va, u.w);
    motors
}

/// Writes the outputs `out(u, s)` of the inputs `u` in `v` and the sensitivity `s` at them, with di/dt.
fn write_outputs(m: &Motors, v: &mut Values, out: impl FnOnce(&MotorInputs, &MotorSensitivity) -> MotorOutput) {
    let u = inputs(v);
    let s = m.sensitivity(u.va, u.w);
    write(&Report { out: out(&u, &s), extra: Vec2::from(s.didt) }, v);
}

impl Model for MotorsCs {
    type Snapshot = Motors;

    fn spec() -> &'static ModelSpec {
        spec()
    }

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let mut m = MotorsCs(start(config_from(values)?, values));
        m.calculate(values, exp.start_time)?;
        Ok(m)
    }

    fn calculate(&mut self, values: &mut Values, _t: f64) -> Result<(), ModelError> {
        write_outputs(&self.0, values, |u, _| self.0.output(u.va, u.w));
        Ok(())
    }

    fn do_step(&mut self, values: &mut Values, t: f64, h: f64) -> Result<(), ModelError> {
        let u = inputs(values);
        self.0.step(u.va, u.w, h);
        self.calculate(values, t + h)
    }

    fn snapshot(&self) -> Motors {
        self.0
    }

    fn restore(&mut self, s: &Motors) -> Result<(), ModelError> {
        self.0 = *s;
        Ok(())
    }

    /// The snapshot's motor configuration is the one the parameters give, its currents and
    /// held inputs are finite ([`Motors::validate`]).
    fn validate(init: &Values, s: &Motors) -> Result<(), ModelError> {
        s.validate(&config_from(init)?).map_err(|e| ModelError::error(e.to_string()))
    }
}

//! The `DCMotors` of a Model Exchange instance: the armature currents i1, i2 are the importer's
//! states (L di/dt = Va_eff - R i - Ke G w), which needs L > 0.

use fivebar_core::physics::Vec2;
use fivebar_core::plant::motor::{DcMotors as Motors, MotorOutput};
use fivebar_fmi2::{ContinuousModel, Directional, Experiment, Known, MeModel, ModelError, Values};

use super::{config_from, inputs, spec, start, write_outputs, MotorsCs};

/// The motors with the importer's currents.
pub struct MotorsMe(Motors);

impl MeModel for MotorsMe {
    type Cs = MotorsCs;

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let cfg = config_from(values)?;
        if cfg.inductance <= 0.0 {
            return Err(ModelError::error(format!(
                "L = {} H: Model Exchange needs L > 0, where the armature currents i1, i2 are the continuous states (L di/dt = Va - R i - Ke G w); with L = 0 the motor (5.2) is algebraic, has no state and its outputs are direct feedthrough of Va, w. Set L > 0, or instantiate as co-simulation for L = 0",
                cfg.inductance
            )));
        }
        let mut m = MotorsMe(start(cfg, values));
        m.calculate(values, exp.start_time)?;
        Ok(m)
    }

    /// The outputs of the state at this instant (τ = G Kt i - friction).
    fn calculate(&mut self, values: &mut Values, _t: f64) -> Result<(), ModelError> {
        write_outputs(&self.0, values, |u, s| MotorOutput {
            tau: Vec2::from(s.tau),
            i: Vec2::from(s.current),
            va_effective: Vec2::from_fn(|m, _| self.0.effective_voltage(u.va[m], m)),
        });
        Ok(())
    }

    fn snapshot(&self) -> Motors {
        self.0
    }

    fn restore(&mut self, s: &Motors) -> Result<(), ModelError> {
        self.0 = *s;
        Ok(())
    }
}

/// The armature currents (nominal 1 A) are the states; the motors have no events.
impl ContinuousModel for MotorsMe {
    fn states(&mut self) -> &mut [f64] {
        self.0.current.as_mut_slice()
    }

    fn derivatives(&mut self, values: &Values, _t: f64, dx: &mut [f64]) -> Result<(), ModelError> {
        let u = inputs(values);
        dx.copy_from_slice(&self.0.sensitivity(u.va, u.w).didt);
        Ok(())
    }

    /// From [`Motors::sensitivity`]: di/dt and τ of each motor by its own current, voltage and
    /// speed (the motors are decoupled: the cross terms are 0; the rows of the states i are the
    /// layer's).
    fn directional_derivative(&mut self, values: &Values, _t: f64, d: Directional) -> Result<(), ModelError> {
        let u = inputs(values);
        let s = self.0.sensitivity(u.va, u.w);
        fivebar_fmi2::contract(spec(), d, |(un, m), kn| {
            let p = match un {
                "der(i{i})" => &s.d_didt,
                "tau{i}" => &s.d_tau,
                _ => return None,
            };
            let (d, n) = match kn {
                Known::State(n) => (p.di[m], n),
                Known::Input("Va{i}", n) => (p.dva[m], n),
                Known::Input(_, n) => (p.dw[m], n), // w{i}, the other input
            };
            Some(if m == n { d } else { 0.0 })
        })
    }
}

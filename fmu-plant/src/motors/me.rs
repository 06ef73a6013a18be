//! The `DCMotors` of a Model Exchange instance. The armature currents i1, i2 are the importer's
//! states, for every L:
//! * L > 0: the armature circuit L di/dt = Va_eff - R i - Ke G w, and τ = G Kt i - friction(w)
//!   of the state;
//! * L = 0 (the thesis's algebraic (5.2), the default): the currents have no dynamics of their
//!   own, so the states are held constant by the importer's solver (di/dt = 0, exact for every
//!   solver) and set by the FMU to the (5.2) current (Va_eff - Ke G w)/R of the present inputs at
//!   initialization and at every event (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates, with
//!   valuesOfContinuousStatesChanged); τ is (5.2) of the present inputs at every instant (direct
//!   feedthrough of Va, w, as the ModelStructure declares), the co-simulation default's torque
//!   bit for bit. docs/fmi.md (Model Exchange, the motors) argues the form.

use fivebar_core::physics::Vec2;
use fivebar_core::plant::motor::{DcMotors as Motors, MotorOutput};
use fivebar_fmi::{ContinuousModel, Directional, Experiment, Known, MeModel, ModelError, Values};

use super::{config_from, inputs, spec, start, write_outputs, MotorKey, MotorsCs};

/// The motors with the importer's currents.
pub struct MotorsMe(Motors);

impl MotorsMe {
    /// The algebraic model (5.2): L = 0.
    fn algebraic(&self) -> bool {
        self.0.config.inductance <= 0.0
    }
}

impl MeModel for MotorsMe {
    type Cs = MotorsCs;

    fn initialize(values: &mut Values, exp: &Experiment) -> Result<Self, ModelError> {
        let mut m = MotorsMe(start(config_from(values)?, values));
        m.calculate(values, exp.start_time)?;
        Ok(m)
    }

    /// The outputs at this instant: τ of the state current for L > 0, (5.2) of the present
    /// inputs for L = 0 ([`Motors::sensitivity`] gives both); i is the state.
    fn calculate(&mut self, values: &mut Values, _t: f64) -> Result<(), ModelError> {
        write_outputs(&self.0, values, |u, s| MotorOutput {
            tau: Vec2::from(s.tau),
            i: self.0.current,
            va_effective: Vec2::from_fn(|m, _| self.0.effective_voltage(u.va[m], m)),
        });
        Ok(())
    }

    fn init_info(&self) -> Option<String> {
        self.algebraic().then(|| {
            "L = 0 H (the algebraic motor (5.2)): the continuous states i1, i2 are held (di/dt = 0) and set to the (5.2) current (Va_eff - Ke G w)/R of the present inputs at initialization and at every event; tau is (5.2) of the present inputs Va, w at every instant".to_string()
        })
    }

    fn snapshot(&self) -> Motors {
        self.0
    }

    fn restore(&mut self, s: &Motors) -> Result<(), ModelError> {
        self.0 = *s;
        Ok(())
    }
}

/// The armature currents (nominal 1 A) are the states; the motors have no event indicators.
impl ContinuousModel for MotorsMe {
    fn states(&mut self) -> &mut [f64] {
        self.0.current.as_mut_slice()
    }

    /// (Va_eff - R i - Ke G w)/L for L > 0; 0 for L = 0 ([`Motors::sensitivity`]).
    fn derivatives(&mut self, values: &Values, _t: f64, dx: &mut [f64]) -> Result<(), ModelError> {
        let u = inputs(values);
        dx.copy_from_slice(&self.0.sensitivity(u.va, u.w).didt);
        Ok(())
    }

    /// For L = 0: the states become the (5.2) current of the present inputs (and the inputs are
    /// held, as [`Motors::initialize`] does at initialization).
    fn update_states_at_event(&mut self, values: &Values, _t: f64) -> bool {
        if !self.algebraic() {
            return false;
        }
        let before = self.0.current;
        let u = inputs(values);
        self.0.initialize(u.va, u.w);
        self.0.current != before
    }

    /// From [`Motors::sensitivity`]: di/dt and τ of each motor by its own current, voltage and
    /// speed (the motors are decoupled: the cross terms are 0; the rows of the states i are the
    /// layer's). For L = 0, di/dt is 0 and τ = (5.2) depends on Va, w and not on the state.
    fn directional_derivative(&mut self, values: &Values, _t: f64, d: Directional) -> Result<(), ModelError> {
        let u = inputs(values);
        let s = self.0.sensitivity(u.va, u.w);
        fivebar_fmi::contract(spec(), d, |(un, m), kn| {
            let p = match un {
                MotorKey::DerI => &s.d_didt,
                MotorKey::Tau => &s.d_tau,
                MotorKey::Va | MotorKey::W => return None,
            };
            let (d, n) = match kn {
                Known::State(n) => (p.di[m], n),
                Known::Input(MotorKey::Va, n) => (p.dva[m], n),
                Known::Input(MotorKey::W, n) => (p.dw[m], n),
                Known::Input(MotorKey::Tau | MotorKey::DerI, _) => return None,
            };
            Some(if m == n { d } else { 0.0 })
        })
    }
}

//! The FMUs of the plant side (FMI 2.0 and 3.0, co-simulation and Model Exchange), in one shared
//! library that serves both models (instantiation picks the model by GUID / instantiation token;
//! the packaging copies the library under each modelIdentifier), each a co-simulation model and a
//! Model Exchange model:
//! * `ParallelRobot` ([`robot`]): the five-bar DAE/ODE plant ([`RobotCs`], [`ContinuousRobot`]);
//! * `DCMotors` ([`motors`]): the DC motor pair of eq. (5.2) ([`MotorsCs`], [`MotorsMe`]).
pub mod motors;
pub mod robot;

pub use motors::{MotorsCs, MotorsMe};

/// The default experiment of both models (DefaultExperiment in modelDescription.xml): 10 s at the
/// 0.8 ms sampling period of the real robot's loop (section 5.1).
pub const STOP_TIME: f64 = 10.0;
/// See [`STOP_TIME`].
pub const TS: f64 = 0.8e-3;
pub use robot::{ContinuousRobot, RobotCs};

fivebar_fmi::export!(fmi2, fmi3: RobotCs + ContinuousRobot, MotorsCs + MotorsMe);

#[cfg(test)]
mod tests {
    #[test]
    fn tables_are_consistent_and_guids_differ() {
        let a = crate::robot::spec();
        let b = crate::motors::spec();
        a.info.check().unwrap();
        b.info.check().unwrap();
        assert_ne!(a.guid, b.guid);
        assert!(a.info.to_xml().unwrap().contains(&a.guid));
    }

    #[test]
    fn each_model_with_a_model_exchange_interface_is_served_with_its_model_exchange_model() {
        for m in crate::served_models() {
            let spec = (m.spec)();
            assert!(m.create_me.is_some(), "{}", spec.info.model_identifier);
            assert!(spec.info.model_exchange.is_some(), "{}", spec.info.model_identifier);
        }
    }
}

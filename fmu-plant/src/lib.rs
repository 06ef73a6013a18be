//! The FMUs of the plant side (FMI 2.0 and 3.0, co-simulation and Model Exchange), in one shared
//! library that serves both models (instantiation picks the model by GUID / instantiation token;
//! the packaging copies the library under each modelIdentifier):
//! * `ParallelRobot` ([`robot`]): the five-bar DAE/ODE plant;
//! * `DCMotors` ([`motors`]): the DC motor pair of eq. (5.2).
pub mod motors;
pub mod robot;

pub use motors::DcMotorsFmu;

/// The default experiment of both models (DefaultExperiment in modelDescription.xml): 10 s at the
/// 0.8 ms sampling period of the real robot's loop (section 5.1).
pub const STOP_TIME: f64 = 10.0;
/// See [`STOP_TIME`].
pub const TS: f64 = 0.8e-3;
pub use robot::ParallelRobot;

fivebar_fmi::export!(fmi2, fmi3: ParallelRobot, DcMotorsFmu);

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
}

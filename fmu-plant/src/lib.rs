//! FMI 2.0 co-simulation FMUs of the plant side, in one shared library that serves both models
//! (fmi2Instantiate picks the model by GUID; the packaging copies the library under each
//! modelIdentifier):
//! * `ParallelRobot` ([`robot`]): the five-bar DAE/ODE plant;
//! * `DCMotors` ([`motors`]): the DC motor pair of eq. (5.2).
pub mod motors;
pub mod robot;

pub use motors::DcMotorsFmu;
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

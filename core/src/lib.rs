//! Physics core of the planar five-bar parallel robot of the thesis
//! "Adaptive Control of A Parallel Robot Via Backstepping Technique" (chapters 2 to 5).
//!
//! Five floors, each using only the floors below it (core/tests/floors.rs enforces the order):
//!
//! 1. [`sundials`]: a safe layer over SUNDIALS (IDA, ARKODE, linear solvers); numerics only.
//! 2. [`physics`]: Table 2-1 parameters, lumped parameters Θ, kinematics, the DAE model
//!    (2.1)-(2.6), its reduction (2.8)-(2.17), and the fast trigonometry every floor above shares.
//! 3. [`plant`]: the plants: the GGL and index-1 DAEs (IDA), the reduced ODE (ARKODE), a
//!    fixed-step RK4 reduced plant, and the DC motor model (5.2).
//! 4. [`control`]: set-point and tracking control laws, trajectories, the chapter-5 sampled
//!    controller.
//! 5. [`sim`]: the closed loops (controller → motors → plant).

/// `impl From<Source> for Error` for each error variant that wraps a source error of another
/// floor: `error_from!(PlantError: Param(ParamError), Kinematics(KinematicsError))`.
macro_rules! error_from {
    ($error:ty: $($variant:ident($source:ty)),+ $(,)?) => {$(
        impl From<$source> for $error {
            fn from(e: $source) -> Self {
                Self::$variant(e)
            }
        }
    )+};
}
pub(crate) use error_from;

pub mod control;
pub mod physics;
pub mod plant;
pub mod sim;
pub mod sundials;

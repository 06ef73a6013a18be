//! Physics of the five-bar: parameters, kinematics, dynamics (chapter 2 of the thesis).
pub mod drivetrain;
pub mod dynamics;
pub mod fast;
pub mod kinematics;
pub mod params;

pub use drivetrain::{DriveTrain, Friction, Gear};
pub use dynamics::{Reduced, Regressor};
pub use kinematics::{Geometry, JointMotion, KinematicsError, WorkingMode};
pub use params::{ParamError, RobotParams, GRAVITY};

pub type Vec2 = nalgebra::Vector2<f64>;
pub type Vec4 = nalgebra::Vector4<f64>;
pub type Mat2 = nalgebra::Matrix2<f64>;
pub type Mat4 = nalgebra::Matrix4<f64>;
pub type Mat2x4 = nalgebra::Matrix2x4<f64>;
pub type Mat4x2 = nalgebra::Matrix4x2<f64>;
/// The ten lumped parameters Θ = [θ1 .. θ10] of section 2.1.
pub type Theta = nalgebra::SVector<f64, 10>;

/// Configuration 1 of Fig. 3-1: q1 = q2 = 90° (q3, q4 follow from σ).
pub const CONFIG1_Q: [f64; 2] = [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2];
/// Configuration 2 of Fig. 3-1: q1 = 150°, q2 = 160° (q3 ≈ -96°, q4 ≈ -55° from σ).
pub const CONFIG2_Q: [f64; 2] = [150.0 * std::f64::consts::PI / 180.0, 160.0 * std::f64::consts::PI / 180.0];

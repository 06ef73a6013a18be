//! The reference implementations ("oracles") that the fast paths of `fivebar-core` are tested
//! against, kept out of the library: the tests, benchmarks and examples of `fivebar-core` use them
//! as a dev-dependency.
//!
//! Each oracle evaluates the same equations as its fast path from the physics module's terms,
//! which recompute the sines and cosines in each term ([`fivebar_core::physics::dynamics`],
//! [`fivebar_core::physics::kinematics`]), instead of the shared link trigonometry of
//! [`fivebar_core::physics::fast`]:
//!
//! * [`DaeReference::residual_reference`]: the DAE residual F(y, ẏ) (2.1)-(2.2) from D', C', g',
//!   φ, Φ_q', Φ̇_q' (fast path: `DaeEquations::residual`);
//! * [`OdeReference::derivative_reference`]: ẋ of the reduced ODE (2.8)-(2.10) through σ and
//!   `dynamics::reduced` (fast path: `OdeEquations::derivative`);
//! * [`SampledReference::law_at_reference`] and [`SampledReference::sample_reference`]: the
//!   chapter-5 control law and whole controller samples with the IK through
//!   `Geometry::inverse_kinematics_motion`, σ through arctangents and the full regressor
//!   `Regressor::new` (fast path: `SampledController::law_at`, `SampledController::sample`).
//!
//! The traits give the oracles the method syntax of the types they check.

mod control;
mod plant;

pub use control::SampledReference;
pub use plant::{DaeReference, OdeReference};

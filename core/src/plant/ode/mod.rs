//! The reduced model (2.8)-(2.10) as an ODE in x = (q1, q2, q̇1, q̇2), solved by SUNDIALS ARKODE
//! (ERKStep, the Dormand-Prince 5(4) pair, adaptive steps, error weights below).
//!
//! At every right-hand side evaluation q3, q4 come from σ(q) (assembly mode of Configuration 1),
//! then ρ, ρ̇ and D, C, g (2.11)-(2.16) give q̈ = D⁻¹ (u - C q̇ - g). The model does not exist on
//! the singular set sin(q1+q3-q2-q4) = 0: an ARKODE root function on
//! |sin(q1+q3-q2-q4)| - threshold stops the integration there with [`PlantError::Singular`](super::PlantError::Singular),
//! before the solver diverges. σ failures (the loop cannot close) are recoverable right-hand
//! side failures for ARKODE (it retries with a smaller step) and become
//! [`PlantError::Kinematics`](super::PlantError::Kinematics) if they persist.
//!
//! Why an explicit one-step method: under zero-order hold the torque jumps at every
//! communication point, so a multistep method (BDF, Adams) restarts at order 1 there and climbs
//! back with small steps. A Runge-Kutta method has no history: after a restart its first step is
//! as accurate as any other, and one step of the Dormand-Prince 5(4) pair covers a 0.8 ms (and a
//! 5 ms) communication step (docs/performance.md has the costs, `tests/plant_reference.rs`
//! checks the accuracy against a tight reference). The reduced ODE is not stiff away from the
//! singular set, which the plant refuses to cross anyway. Each step starts with the
//! communication step itself as the trial step; a rejected trial costs one step and is counted.
//!
//! Drive train (docs/model.md, "Drive train"): joint friction enters as ρᵀQ'(q̇') (DT.2); with
//! gear play the state grows to x = (q1, q2, q̇1, q̇2, θm1, θm2, ωm1, ωm2), the links are driven by
//! the contact torques τ_c and the input torques act on the motor-side inertias (DT.6).
//!
//! `equations` holds ẋ = f(x) and the outputs at a state, `sensitivity` the exact Jacobians
//! of ẋ and of the outputs, `solver` the ARKODE plant: error weights, the root function on the
//! singularity measure, the restart at each communication point, snapshots and the mapping of
//! ARKODE's failures to [`PlantError`](super::PlantError).

mod equations;
mod sensitivity;
mod solver;

pub use equations::{ode_len, OdeEquations, RHS_MIN_MEASURE};
pub use sensitivity::{OdeOutput, ReducedSensitivity};
pub use solver::OdePlant;

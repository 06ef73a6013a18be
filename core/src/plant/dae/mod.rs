//! The unreduced five-bar DAE (2.1)-(2.2), index-reduced, solved by SUNDIALS IDA.
//!
//! Two forms ([`DaeForm`]):
//!
//! * **GGL** (Gear-Gupta-Leimkuhler stabilised index 2), unknowns y = (q' (4), v (4), λ (2), μ (2)):
//!   ```text
//!   F1 = q̇' - v - Φ_q'ᵀ μ                       (4)
//!   F2 = D'(q') v̇ + C'(q', v) v + g'(q') - u' - Φ_q'ᵀ λ   (4)
//!   F3 = Φ_q'(q') v                             (2)
//!   F4 = φ(q')                                  (2)
//!   ```
//!   with u' = (u1, u2, 0, 0). λ, μ are algebraic (IDASetId 0, error test suppressed); μ = 0
//!   on the exact solution. Position and velocity constraints are equations of the system, so
//!   they hold to the accuracy of each Newton solve and do not drift.
//! * **Index 1**, unknowns y = (q', v, λ): F1 = q̇' - v, F2 as above, F3 = Φ_q' v̇ + Φ̇_q' v
//!   (the acceleration-level constraint). φ and Φ_q' v are only invariants and drift.
//!
//! Drive train (docs/model.md, "Drive train"): joint friction adds Q'(v) to the right-hand side
//! of F2 (DT.1); gear play appends the motor-side unknowns (θm1, θm2, ωm1, ωm2) with
//! F5 = θ̇m - ωm, F6 = J_m ω̇m - u + τ_c and replaces u' in F2 by the contact torques
//! (τ_c1, τ_c2, 0, 0) (DT.3)-(DT.6); their Newton matrices (16 or 14 unknowns) are solved by
//! eliminating the motor-side unknowns first ([`super::block_lu::GearBlockLu`]).
//!
//! Both are regular through the singular set sin(q1+q3-q2-q4) = 0 of the reduced model: the
//! saddle-point matrix [D' -Φ_q'ᵀ; Φ_q' 0] stays invertible because Φ_q' keeps rank 2.
//!
//! The Jacobian ∂F/∂y + c_j ∂F/∂ẏ is analytic ([`DaeEquations::jacobian`]; a test compares it
//! with finite differences) and IDA's Newton systems with it are solved by block elimination
//! ([`super::block_lu::BlockLu`], falling back to a dense LU). Error weights: angles on a 1 rad
//! scale ([`ANGLE_SCALE`]), λ and μ only in the Newton test ([`ALG_ATOL`]).
//!
//! Each [`Plant::step`](super::Plant::step) re-initialises IDA at the communication point
//! with values made consistent for the new torque (λ, μ, v̇ from the index-1 saddle-point
//! system, [`DaeEquations::make_consistent`]; computed exactly, so IDACalcIC is not needed),
//! so a snapshot of (t, y, ẏ) restores bit-identically.
//!
//! `equations` holds the residual F, its Jacobian and the consistent initial values as the
//! formulas above read; `solver` the IDA plant: tolerances, error weights, the restart at each
//! communication point, snapshots and the mapping of IDA's failures to [`super::PlantError`].

mod equations;
mod solver;

pub use equations::{DaeEquations, DaeForm};
pub use solver::{DaePlant, GglPlant, Index1Plant, ALG_ATOL, ANGLE_SCALE};

use crate::physics::{Vec2, Vec4};

// The 4- and 2-vectors at offset `o` of a slice of unknowns (y = (q', v, λ, ...) or ẏ), and back.
#[inline]
fn v4(s: &[f64], o: usize) -> Vec4 {
    Vec4::new(s[o], s[o + 1], s[o + 2], s[o + 3])
}
#[inline]
fn v2(s: &[f64], o: usize) -> Vec2 {
    Vec2::new(s[o], s[o + 1])
}
#[inline]
fn put4(s: &mut [f64], o: usize, v: &Vec4) {
    s[o..o + 4].copy_from_slice(v.as_slice());
}
#[inline]
fn put2(s: &mut [f64], o: usize, v: &Vec2) {
    s[o..o + 2].copy_from_slice(v.as_slice());
}

//! Physics core of the planar five-bar parallel robot of the thesis
//! "Adaptive Control of A Parallel Robot Via Backstepping Technique" (chapters 2 to 5).
//!
//! * [`physics`]: Table 2-1 parameters, lumped parameters Θ, kinematics, the DAE model
//!   (2.1)-(2.6) and its reduction (2.8)-(2.17).
//! * [`solvers`]: SUNDIALS IDA (GGL index-2 and index-1 DAE) and ARKODE (reduced ODE) plants.
//! * [`control`]: set-point and tracking control laws, trajectories, the chapter-5 interface.
pub mod control;
pub mod physics;
pub mod solvers;

//! The lowest floor: a thin safe layer over `sundials-sys` 0.6 (SUNDIALS 7.1, vendored and
//! statically linked). Numerics only; nothing here knows the five-bar.
//!
//! * [`context`]: RAII owners of a `SUNContext`, serial `N_Vector`s and a dense `SUNMatrix`.
//! * [`flags`]: flag-to-name tables, so that a failure surfaces as a [`SolverError`] carrying
//!   e.g. `"IDA_CONV_FAIL"`.
//! * [`callbacks`]: the residual / right-hand side / Jacobian / root / error-weight callbacks,
//!   generic `extern "C"` trampolines into a Rust system ([`DaeSystem`], [`OdeSystem`]) reached
//!   through the integrator's `user_data`; a panic inside a callback becomes an unrecoverable
//!   error code and never unwinds into C.
//! * [`ida`]: IDA ([`Ida`]); [`arkode`]: ARKODE's explicit Runge-Kutta stepper ([`Erk`]).
//! * [`linear`]: direct linear solvers behind SUNDIALS' custom `SUNLinearSolver` interface
//!   ([`DirectSolver`], the fixed-size dense [`FixedLu`]).
//!
//! Ownership and drop order: every SUNDIALS object keeps a pointer to its context, so each
//! wrapper holds an `Rc<Context>` and the context is freed last. The composite owners [`Ida`]
//! and [`Erk`] hold every `Rc` clone of their context and never hand one out, which makes moving
//! the whole solver to another thread sound (`unsafe impl Send`).

pub mod arkode;
pub mod callbacks;
pub mod context;
pub mod flags;
pub mod ida;
pub mod linear;

pub use arkode::{ark_flag_name, Erk, ErkTable, ARK_ROOT_RETURN};
pub use callbacks::{Counters, DaeSystem, Integrator, OdeSystem, SolverCore};
pub use context::{Context, DenseMatrix, DenseMut, NVector};
pub use flags::{ida_flag_name, ls_flag_name, SolverError};
pub use ida::{Ida, Tolerances};
pub use linear::{DenseLinearSolver, DirectSolver, FixedLu};

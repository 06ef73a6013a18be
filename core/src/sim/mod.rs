//! The top floor: closed loops of the controller, the DC motors and a plant.
pub mod closed_loop;

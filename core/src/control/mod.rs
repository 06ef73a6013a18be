//! Control of the five-bar (chapters 3-5 of the thesis): reference trajectories, the ABS, BS,
//! APD and PD laws (set point and tracking), the chapter-5 sampled controller with the velocity
//! filter (5.1), quantization, torque → voltage by inverting (5.2), backlash compensation and
//! saturation, the DC motor model (5.2), and the closed loops. Derivations: docs/control.md.
pub mod closed_loop;
pub mod fast;
pub mod laws;
pub mod motor;
pub mod sampled;
pub mod trajectory;

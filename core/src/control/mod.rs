//! Control of the five-bar (chapters 3-5 of the thesis): reference trajectories, the ABS, BS,
//! APD and PD laws (set point and tracking), and the chapter-5 sampled controller with the
//! velocity filter (5.1), quantization, torque → voltage by inverting (5.2), backlash
//! compensation and saturation. Derivations: docs/control.md.
pub mod fast;
pub mod laws;
pub mod noise;
pub mod sampled;
pub mod trajectory;

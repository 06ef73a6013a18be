//! Encoder noise of the sampled controller: a seeded Gaussian white-noise process added to the
//! measured link angles before the quantization of section 5.1.
//!
//! The thesis names sensor effects among the causes of its measured errors (sections 5.1, 6.2)
//! without modelling them. This is the simplest stationary model of them: independent
//! N(0, σ²) samples per joint and sample, σ = [`EncoderNoise::std`] (rad). The generator is
//! SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA
//! 2014), whose whole state is one `u64`; the normal pair of each sample comes from one
//! Box-Muller transform of two uniforms, one normal per joint. The state is serialized with the
//! controller, so an FMU state saved and restored continues the same sequence, and the same seed
//! gives the same signals on every run.

use serde::{Deserialize, Serialize};

/// The noise setting of [`super::sampled::ControllerConfig`]: standard deviation `std` (rad,
/// 0 = off, the default) and the generator's `seed`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct EncoderNoise {
    pub std: f64,
    pub seed: i32,
}

impl EncoderNoise {
    /// Whether noise is added at all (off: no draw, the measurement is used as it is).
    #[inline]
    pub fn is_on(&self) -> bool {
        self.std > 0.0
    }
}

/// SplitMix64's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct NoiseState(u64);

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

impl NoiseState {
    /// The state of the sequence of `seed` (distinct seeds give distinct, uncorrelated sequences:
    /// the seed is scrambled by one SplitMix64 output step).
    pub fn new(seed: i32) -> Self {
        let mut s = NoiseState(seed as u32 as u64);
        NoiseState(s.next_u64())
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GOLDEN);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Two independent standard normal numbers (Box-Muller: u1 in (0, 1], u2 in [0, 1), both
    /// with 53 random bits).
    #[inline]
    pub fn normal_pair(&mut self) -> (f64, f64) {
        const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
        let u1 = ((self.next_u64() >> 11) + 1) as f64 * SCALE;
        let u2 = (self.next_u64() >> 11) as f64 * SCALE;
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        (r * c, r * s)
    }
}

//! Counter-based random numbers: every draw is a pure function of
//! `(seed, step, stream, stable id)`, so results do not depend on thread count,
//! iteration order or restarts, and a checkpoint needs no generator state.

use rand_core::{RngCore, impls};
use rand_distr::{Distribution, StandardNormal};

/// Independent random streams. Never renumber: the numbers are part of the results.
#[repr(u64)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Motility noise on vertex coordinates.
    VertexNoise = 1,
    /// Second stage of two-stage integrators, if they need fresh noise.
    VertexNoiseStage2 = 2,
    /// Brownian-bridge draws that split a step's noise between sub-steps.
    Bridge = 3,
}

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
#[inline]
const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// The hashed `(seed, step, stream)` part of a key, computed once per step.
#[derive(Debug, Clone, Copy)]
pub struct StepKey(u64);

impl StepKey {
    /// Key of `(seed, step, stream)`.
    #[inline]
    #[must_use]
    pub fn new(seed: u64, step: u64, stream: Stream) -> Self {
        let h = mix64(seed ^ GOLDEN);
        let h = mix64(h ^ step.wrapping_mul(GOLDEN));
        Self(mix64(h ^ (stream as u64).wrapping_mul(0xD1B5_4A32_D192_ED03)))
    }

    /// The generator of stable id `id` under this key.
    #[inline]
    #[must_use]
    pub fn rng(self, id: u64) -> CounterRng {
        CounterRng { state: mix64(self.0 ^ id.wrapping_mul(0x8CB9_2BA7_2F3D_8DD7)) }
    }
}

/// A small generator whose state is derived by hashing its key; the stream itself is
/// SplitMix64 (passes BigCrush), started at the hashed key.
#[derive(Debug, Clone)]
pub struct CounterRng {
    state: u64,
}

impl CounterRng {
    /// The generator for `(seed, step, stream, id)`.
    #[inline]
    #[must_use]
    pub fn new(seed: u64, step: u64, stream: Stream, id: u64) -> Self {
        StepKey::new(seed, step, stream).rng(id)
    }

    /// One standard normal deviate (ziggurat of `rand_distr`).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(self)
    }
}

impl RngCore for CounterRng {
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN);
        mix64(self.state)
    }
    #[inline]
    fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }
    fn fill_bytes(&mut self, dst: &mut [u8]) {
        impls::fill_bytes_via_next(self, dst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_values_of_the_noise_stream() {
        // A change of these numbers changes every stochastic result: bump deliberately.
        let mut r = CounterRng::new(42, 7, Stream::VertexNoise, 3);
        let got: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        let mut r = CounterRng::new(42, 7, Stream::VertexNoise, 3);
        let normals: Vec<f64> = (0..3).map(|_| r.normal()).collect();
        assert_eq!(got, GOLDEN_U64);
        for (a, b) in normals.iter().zip(GOLDEN_NORMAL) {
            assert_eq!(*a, b, "normal stream changed: {normals:?}");
        }
    }

    const GOLDEN_U64: [u64; 3] = [9_802_059_393_763_153_012, 6_393_600_385_872_049_346, 3_702_230_749_114_140_016];
    const GOLDEN_NORMAL: [f64; 3] = [0.101_494_071_202_582_83, -0.331_690_719_599_128_8, -0.985_079_322_324_911_6];

    #[test]
    fn streams_are_independent_and_normal() {
        let n = 200_000;
        let (mut s, mut s2, mut cross) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let a = CounterRng::new(1, i, Stream::VertexNoise, 5).normal();
            let b = CounterRng::new(1, i, Stream::VertexNoise, 6).normal();
            s += a;
            s2 += a * a;
            cross += a * b;
        }
        let nf = n as f64;
        assert!((s / nf).abs() < 0.01);
        assert!((s2 / nf - 1.0).abs() < 0.01);
        assert!((cross / nf).abs() < 0.01);
    }
}

//! Counter-based random numbers: every draw is a pure function of
//! `(seed, step, stream, stable id)`, so results do not depend on thread count,
//! iteration order or restarts, and a checkpoint needs no generator state.

use std::sync::LazyLock;

use rand::Rng;
use rand_core::{RngCore, impls};
use rand_distr::{Distribution, Open01, StandardNormal};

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
    /// Draws of the T1 detector between the ends of a move (crossing of the threshold).
    T1Crossing = 4,
}

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
#[inline]
const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// The hashed `(seed, step, stream)` part of a key, computed once per step (with the
/// ziggurat's tables at hand).
#[derive(Debug, Clone, Copy)]
pub struct StepKey {
    hash: u64,
    zig: &'static Ziggurat,
}

impl StepKey {
    /// Key of `(seed, step, stream)`.
    #[inline]
    #[must_use]
    pub fn new(seed: u64, step: u64, stream: Stream) -> Self {
        let h = mix64(seed ^ GOLDEN);
        let h = mix64(h ^ step.wrapping_mul(GOLDEN));
        Self { hash: mix64(h ^ (stream as u64).wrapping_mul(0xD1B5_4A32_D192_ED03)), zig: &ZIGGURAT }
    }

    /// The generator of stable id `id` under this key.
    #[inline]
    #[must_use]
    pub fn rng(self, id: u64) -> CounterRng {
        CounterRng { state: self.id_hash(id) }
    }

    /// Two independent standard normal deviates of stable id `id` under this key, from one
    /// 64-bit hash: each half of it makes one ziggurat draw (see [`zig_normal`]).
    #[inline(always)] // once per vertex and step
    #[must_use]
    pub fn normal_pair(self, id: u64) -> (f64, f64) {
        let h = self.id_hash(id);
        (zig_normal(h as u32, self.zig, h), zig_normal((h >> 32) as u32, self.zig, !h))
    }

    /// The 64-bit hash of stable id `id` under this key.
    #[inline(always)]
    fn id_hash(self, id: u64) -> u64 {
        mix64(self.hash ^ id.wrapping_mul(0x8CB9_2BA7_2F3D_8DD7))
    }
}

/// The ziggurat of the standard normal density `f(x) = exp(−x²/2)` (Marsaglia & Tsang 2000):
/// 256 layers of equal area `V`, with abscissae `x_0 = V/f(R) > x_1 = R > … > x_256 = 0`
/// (`x_{i+1} = sqrt(−2 ln(V/x_i + f(x_i)))`) and `f(x_i)`. Layer `i ≥ 1` is the rectangle
/// `[0, x_i] × [f(x_i), f(x_{i+1})]`; layer 0 is `[0, x_0] × [0, f(R)]`, which holds the tail `x > R`.
#[derive(Debug)]
struct Ziggurat {
    x: [f64; 257],
    f: [f64; 257],
    /// `x_i 2⁻²³`: the step of layer `i`'s abscissae.
    step: [f64; 256],
}

const ZIG_R: f64 = 3.654_152_885_361_009;
const ZIG_V: f64 = 0.004_928_673_233_99;
/// `u`'s granularity: 24 bits over [−1, 1).
const U_STEP: f64 = 1.0 / (1u32 << 23) as f64;

static ZIGGURAT: LazyLock<Ziggurat> = LazyLock::new(|| {
    let pdf = |x: f64| (-0.5 * x * x).exp();
    let mut x = [0.0; 257];
    x[0] = ZIG_V / pdf(ZIG_R);
    x[1] = ZIG_R;
    for i in 1..256 {
        x[i + 1] = (-2.0 * (ZIG_V / x[i] + pdf(x[i])).ln()).max(0.0).sqrt();
    }
    x[256] = 0.0;
    Ziggurat { x, f: x.map(pdf), step: std::array::from_fn(|i| x[i] * U_STEP) }
});

/// One standard normal deviate by the ziggurat, from 32 random `bits`: the low 8 pick the
/// layer `i`, the high 24 (as a signed integer `k`) a point `x = u x_i` with `u = k 2⁻²³ ∈
/// [−1, 1)` (granularity `2⁻²³ x_i`, below 5 × 10⁻⁷). `|x| < x_{i+1}` lies under the density:
/// accepted at once (98.5 % of draws). Otherwise the rest of the method runs on a SplitMix64
/// stream started at `seed` ([`zig_rest`]).
#[inline(always)]
fn zig_normal(bits: u32, zig: &Ziggurat, seed: u64) -> f64 {
    let i = (bits & 0xff) as usize;
    let k = f64::from(bits.cast_signed() >> 8);
    let x = k * zig.step[i];
    if x.abs() < zig.x[i + 1] { x } else { zig_rest(i, k * U_STEP, x, zig, seed) }
}

/// The rare end of [`zig_normal`]: the tail `|x| > R` from layer 0 (Marsaglia 1964), or the
/// wedge test of layer `i` (accept `x` if a uniform height in the layer lies under `f(x)`),
/// else a fresh draw (the ziggurat restarted, by `rand_distr`'s own).
#[cold]
#[inline(never)]
fn zig_rest(i: usize, u: f64, x: f64, zig: &Ziggurat, seed: u64) -> f64 {
    let mut rng = CounterRng { state: seed };
    if i == 0 {
        loop {
            let a: f64 = rng.sample(Open01);
            let b: f64 = rng.sample(Open01);
            let (t, y) = (a.ln() / ZIG_R, b.ln());
            if -2.0 * y >= t * t {
                return if u < 0.0 { t - ZIG_R } else { ZIG_R - t };
            }
        }
    }
    if zig.f[i + 1] + (zig.f[i] - zig.f[i + 1]) * rng.random::<f64>() < (-0.5 * x * x).exp() {
        return x;
    }
    rng.normal()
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

    #[test]
    fn golden_values_of_the_normal_pairs() {
        // The vertex noise: a change of these numbers changes every stochastic result.
        let key = StepKey::new(42, 7, Stream::VertexNoise);
        let got: Vec<(f64, f64)> = (3..6).map(|id| key.normal_pair(id)).collect();
        assert_eq!(got, GOLDEN_PAIRS, "normal pairs changed");
    }

    const GOLDEN_PAIRS: [(f64, f64); 3] = [
        (0.308_733_800_229_434_14, 0.246_567_304_738_781_05),
        (-1.091_222_043_484_53, 0.501_130_163_801_635_7),
        (0.793_296_389_187_817_1, -1.238_431_913_242_142_4),
    ];

    /// Every layer of the ziggurat has the same area `V` (the top one under `f` up to 1, the
    /// base one with the tail `∫_R^∞ f`), and the abscissae decrease to 0.
    #[test]
    fn ziggurat_layers_have_equal_areas() {
        let z = &*ZIGGURAT;
        let tail = (std::f64::consts::PI / 2.0).sqrt() * two_sided_tail(ZIG_R); // ∫_R^∞ exp(−x²/2) dx
        assert!((ZIG_R * z.f[1] + tail - ZIG_V).abs() < 1e-9 * ZIG_V, "base layer");
        assert!((z.x[0] * z.f[1] - ZIG_V).abs() < 1e-12);
        for i in 1..255 {
            assert!(z.x[i + 1] < z.x[i] && z.x[i + 1] > 0.0);
            assert!((z.x[i] * (z.f[i + 1] - z.f[i]) - ZIG_V).abs() < 1e-9 * ZIG_V, "layer {i}");
        }
        assert!((z.x[255] * (1.0 - z.f[255]) - ZIG_V).abs() < 1e-6 * ZIG_V, "top layer");
    }

    /// `erfc` by its continued fraction (x > 2: converged far below 1e-12).
    fn erfc(x: f64) -> f64 {
        let mut t = 0.0;
        for k in (1..200).rev() {
            t = (k as f64 / 2.0) / (x + t);
        }
        (-x * x).exp() / std::f64::consts::PI.sqrt() / (x + t)
    }

    /// The pairs are standard normal: moments, the distribution function at 13 points
    /// (Kolmogorov distance of 2 × 10⁶ draws), the far tail beyond the ziggurat's R, and no
    /// correlation between the two of a pair, nor between ids or steps.
    #[test]
    fn normal_pairs_are_standard_normal_and_independent() {
        let n = 1_000_000u64;
        let (mut m1, mut m2, mut m4, mut cross, mut ids, mut steps) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut all = Vec::with_capacity(2 * n as usize);
        let mut far = 0usize;
        for i in 0..n {
            let key = StepKey::new(9, i / 1000, Stream::VertexNoise);
            let (a, b) = key.normal_pair(i % 1000);
            let (c, _) = key.normal_pair(i % 1000 + 1);
            let (d, _) = StepKey::new(9, i / 1000 + 1, Stream::VertexNoise).normal_pair(i % 1000);
            for x in [a, b] {
                m1 += x;
                m2 += x * x;
                m4 += x * x * x * x;
                far += usize::from(x.abs() > ZIG_R);
                all.push(x);
            }
            cross += a * b;
            ids += a * c;
            steps += a * d;
        }
        let nf = 2.0 * n as f64;
        let se = (1.0 / nf).sqrt();
        assert!((m1 / nf).abs() < 5.0 * se, "mean {}", m1 / nf);
        assert!((m2 / nf - 1.0).abs() < 5.0 * 2f64.sqrt() * se, "variance {}", m2 / nf);
        assert!((m4 / nf - 3.0).abs() < 5.0 * 96f64.sqrt() * se, "fourth moment {}", m4 / nf);
        for c in [cross, ids, steps] {
            assert!((c / (nf / 2.0)).abs() < 5.0 * (2.0 / nf).sqrt(), "correlation {}", c / (nf / 2.0));
        }
        // P(|x| > R) ≈ 2.58e-4: about 516 of 2e6, all from the tail draw.
        let p = two_sided_tail(ZIG_R);
        assert!((far as f64 - p * nf).abs() < 5.0 * (p * nf).sqrt(), "{far} draws beyond R, expected {}", p * nf);
        all.sort_by(f64::total_cmp);
        let phi = |x: f64| if x < 0.0 { 0.5 * two_sided_tail(-x) } else { 1.0 - 0.5 * two_sided_tail(x) };
        for q in [-3.0, -2.0, -1.5, -1.0, -0.5, -0.1, 0.0, 0.1, 0.5, 1.0, 1.5, 2.0, 3.0] {
            let below = all.partition_point(|&x| x < q) as f64 / nf;
            assert!((below - phi(q)).abs() < 1.63 / nf.sqrt(), "P(x < {q}) = {below}, expected {}", phi(q));
        }
    }

    /// `P(|X| > x) = erfc(x/√2)` of a standard normal `X`, `x ≥ 0` (the series of erf below
    /// `x/√2 = 2`, [`erfc`] above).
    fn two_sided_tail(x: f64) -> f64 {
        let z = x / std::f64::consts::SQRT_2;
        if z > 2.0 {
            return erfc(z);
        }
        // erf(z) = 2/√π Σ (−1)^k z^(2k+1) / (k! (2k+1))
        let (mut term, mut sum) = (z, z);
        for k in 1..60 {
            term *= -z * z / k as f64;
            sum += term / (2 * k + 1) as f64;
        }
        1.0 - 2.0 / std::f64::consts::PI.sqrt() * sum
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

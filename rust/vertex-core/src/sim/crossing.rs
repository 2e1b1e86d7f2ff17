//! T1 detection that does not depend on dt: an edge whose length dips below the threshold ℓ
//! within a move, and is above it at both ends, is found from the move's ends.
//!
//! Under Euler–Maruyama the drift is frozen over a move, so given its ends the edge vector
//! `e(t) = r_b − r_a` is a 2-D Brownian bridge from `e0` to `e1` with per-component variance
//! `s² = (a_a² + a_b²) h` over the move (`a_v² = 2 M_v dt / η`, `h` the move's fraction of the
//! step). The edge is shorter than ℓ at some time of the move when the bridge enters the disk
//! `|e| < ℓ`. [`crosses`] decides it with one draw:
//!
//! - If the straight path from `e0` to `e1` enters the disk (an edge swinging through zero
//!   length), it does.
//! - Else the disk is replaced by the half-plane tangent to it at the direction `n` of the
//!   path's closest approach, where a bridge with end distances `d0 = e0·n − ℓ`,
//!   `d1 = e1·n − ℓ` crosses with probability `exp(−2 d0 d1 / s²)` (exact for a half-plane:
//!   the 1-D bridge's maximum). The half-plane contains the disk, so this overestimates by a
//!   term of order `s/ℓ` (the disk's curvature).
//! - Where `s > ℓ/10` the bridge's midpoint is drawn (mean `(e0 + e1)/2`, variance `s²/4` per
//!   component) and each half decided the same way (exact: given its midpoint, the halves are
//!   independent bridges), down to six halvings, so the curvature error stays small. A
//!   (sub-)bridge whose half-plane probability is below 10⁻¹⁰ is decided at once: it does not
//!   cross.
//!
//! Edges more than `DELTA_SIGMAS · s_max` above ℓ at both ends cross with probability below
//! `exp(−2 · 3.3²) ≈ 3 × 10⁻¹⁰` and are not tested. As dt → 0 the detector's extra T1s vanish:
//! the model's dt → 0 limit is unchanged.

use rand_core::RngCore;

use crate::geometry::{PeriodicBox, Vec2};
use crate::rng::{CounterRng, StepKey};

/// What the detector needs while a move settles: the draws' key and the move's node in the
/// step (so sub-steps draw afresh), its fraction `h` of the step, the box before it, and the
/// cells whose shortest edge was near the threshold at its start.
#[derive(Debug)]
pub(super) struct CrossingMove {
    pub(super) key: StepKey,
    pub(super) node: u64,
    pub(super) h: f64,
    pub(super) box_before: Option<PeriodicBox>,
    pub(super) start_cells: Vec<u32>,
}

/// The stable key of the draws of edge `(ia, ib)` (ids, `ia < ib`) in move `node`.
pub(super) fn edge_key(ia: u64, ib: u64, node: u64) -> u64 {
    ia.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ ib.rotate_left(29).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ node.wrapping_mul(0x1656_67B1_9E37_79F9)
}

/// Edges within this many `s_max` of the threshold at an end of a move are tested.
pub(super) const DELTA_SIGMAS: f64 = 3.3;

/// The bridge is halved while its spread exceeds this fraction of the threshold.
const FLAT_FRACTION: f64 = 0.1;

/// Most halvings of a bridge.
const MAX_HALVINGS: u32 = 6;

/// Below this half-plane probability a (sub-)bridge does not cross (the half-plane contains
/// the disk, so its probability bounds the disk's from above).
const NEGLIGIBLE: f64 = 1e-10;

/// The half-plane approximation of the probability that the bridge from `e0` to `e1` with
/// per-component variance `s2` enters the disk `|e| < l` (1 if its straight path does).
pub(super) fn half_plane_probability(e0: Vec2, e1: Vec2, s2: f64, l: f64) -> f64 {
    let d = e1 - e0;
    let len2 = d.norm_squared();
    let t = if len2 > 0.0 { (-e0.dot(&d) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let c = e0 + d * t;
    let rc = c.norm();
    if rc <= l {
        return 1.0;
    }
    let n = c / rc;
    let (d0, d1) = (e0.dot(&n) - l, e1.dot(&n) - l);
    if d0 <= 0.0 || d1 <= 0.0 {
        return 1.0;
    }
    if s2 > 0.0 { (-2.0 * d0 * d1 / s2).exp() } else { 0.0 }
}

/// Whether the bridge from `e0` to `e1` (per-component variance `s2`) enters the disk
/// `|e| < l`, drawn with `rng` (see the module's documentation).
pub(super) fn crosses(e0: Vec2, e1: Vec2, s2: f64, l: f64, rng: &mut CounterRng) -> bool {
    crosses_at(e0, e1, s2, l, rng, 0)
}

fn crosses_at(e0: Vec2, e1: Vec2, s2: f64, l: f64, rng: &mut CounterRng, level: u32) -> bool {
    let p = half_plane_probability(e0, e1, s2, l);
    if p < NEGLIGIBLE {
        return false;
    }
    if level < MAX_HALVINGS && s2 > (FLAT_FRACTION * l).powi(2) {
        let mid = (e0 + e1) * 0.5 + Vec2::new(rng.normal(), rng.normal()) * (0.25 * s2).sqrt();
        return crosses_at(e0, mid, 0.5 * s2, l, rng, level + 1) || crosses_at(mid, e1, 0.5 * s2, l, rng, level + 1);
    }
    p >= 1.0 || uniform(rng) < p
}

/// A uniform deviate in [0, 1).
fn uniform(rng: &mut CounterRng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Stream;

    /// Along the normal of the boundary the probability is the 1-D bridge's exact
    /// `exp(−2 d0 d1 / s²)` (the half-plane's).
    #[test]
    fn a_flat_boundary_gives_the_exact_one_dimensional_formula() {
        let l = 1.0;
        for &(d0, d1, s2) in &[(0.01, 0.02, 1e-4), (0.005, 0.03, 4e-4), (0.02, 0.02, 1e-3)] {
            let (e0, e1) = (Vec2::new(l + d0, 0.0), Vec2::new(l + d1, 0.0));
            let p = half_plane_probability(e0, e1, s2, l);
            let exact = (-2.0 * d0 * d1 / s2).exp();
            assert!((p - exact).abs() < 1e-9 * exact.max(1e-300) + 1e-12, "{p} vs {exact}");
        }
        // A path through the disk always crosses; one far from it never does without noise.
        assert_eq!(half_plane_probability(Vec2::new(-1.0, 0.01), Vec2::new(1.0, 0.01), 1e-4, 0.04), 1.0);
        assert_eq!(half_plane_probability(Vec2::new(1.0, 0.0), Vec2::new(1.0, 0.5), 0.0, 0.04), 0.0);
    }

    /// Against a fine-step simulation of the bridge (each fine step itself bridge-corrected
    /// with the exact half-plane formula at its own scale, so its own step bias is negligible):
    /// the decision's frequency matches the bridge's hitting probability of the disk to 2 %
    /// (plus three standard errors of the two estimates).
    #[test]
    fn the_decision_matches_a_fine_step_bridge() {
        let l = 0.04;
        let cases = [
            (Vec2::new(0.05, 0.0), Vec2::new(0.045, 0.01), 1e-4),
            (Vec2::new(0.06, -0.02), Vec2::new(0.0, 0.07), 1e-4),
            (Vec2::new(0.055, 0.0), Vec2::new(0.07, 0.0), 4e-4),
            (Vec2::new(0.08, 0.01), Vec2::new(0.05, 0.03), 1.6e-3),
        ];
        let trials = 20_000u64;
        let fine = 400usize;
        for (k, &(e0, e1, s2)) in cases.iter().enumerate() {
            let mut hits = 0u64;
            let mut reference = 0u64;
            for i in 0..trials {
                let mut rng = CounterRng::new(5, k as u64, Stream::T1Crossing, i);
                hits += u64::from(crosses(e0, e1, s2, l, &mut rng));
                // The reference: the bridge built point by point (Lévy's construction from the
                // start), each fine piece tested with the half-plane formula at its scale.
                let mut rng = CounterRng::new(9, k as u64, Stream::T1Crossing, i);
                let (mut x, ds2) = (e0, s2 / fine as f64);
                let mut hit = false;
                for j in 0..fine {
                    let left = (fine - j) as f64;
                    let mean = x + (e1 - x) / left;
                    let var = ds2 * (left - 1.0) / left;
                    let next = if j + 1 == fine { e1 } else { mean + Vec2::new(rng.normal(), rng.normal()) * var.sqrt() };
                    let p = half_plane_probability(x, next, ds2, l);
                    if p >= 1.0 || uniform(&mut rng) < p {
                        hit = true;
                        break;
                    }
                    x = next;
                }
                reference += u64::from(hit);
            }
            let (p, q) = (hits as f64 / trials as f64, reference as f64 / trials as f64);
            let se = (p * (1.0 - p) / trials as f64 + q * (1.0 - q) / trials as f64).sqrt();
            assert!((p - q).abs() <= 0.02 * q + 3.0 * se, "case {k}: detector {p:.4}, fine-step bridge {q:.4} (±{se:.4})");
        }
    }
}

//! The one shared pass over a cell's unwrapped ring: its geometry (area, perimeter, shortest
//! edge, the fold and convexity flags of the guards), the corner forces of the cell terms
//! composed over it, and their derivative along a displacement.

use super::terms::{CellTerm, CellTerms, EdgeTermList, EdgeTerms};
use super::{CellGeometry, Model};
use crate::geometry::Vec2;

/// Indices of the set bits of `mask`, ascending (corner and edge masks of a ring).
#[inline]
pub(crate) fn set_bits(mask: u64) -> impl Iterator<Item = usize> {
    let mut bits = mask;
    std::iter::from_fn(move || {
        (bits != 0).then(|| {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            i
        })
    })
}

/// Geometry of a cell from its unwrapped ring `r`, and the force each of its corners
/// receives from the cell terms of the energy ([`terms::CellTerms`]), written to `out` (same
/// order as `r`): `F_i = −U_A ∂A/∂r_i − U_P ∂P/∂r_i` (for the study's energy
/// `U_A = 2λ(A − A0)`, `U_P = 2βP + γ`), with
/// `∂A/∂r_i = ½ (y_{i+1} − y_{i−1}, x_{i−1} − x_{i+1})` and `∂P/∂r_i = û_{i−1,i} − û_{i,i+1}`.
/// A zero-length edge contributes no perimeter force.
#[inline]
pub fn cell_corner_forces(model: &Model, r: &[Vec2], out: &mut [Vec2]) -> CellGeometry {
    // The usual ring sizes get their own copy of the code, with the loops unrolled: a loop of
    // varying length mispredicts its exit, and a tissue's rings vary from cell to cell.
    match r.len() {
        5 => corner_forces_of::<5>(model, r, out),
        6 => corner_forces_of::<6>(model, r, out),
        7 => corner_forces_of::<7>(model, r, out),
        _ => corner_forces_any(model, r, out),
    }
}

/// [`cell_corner_forces`] for rings of `N` corners.
#[inline(always)] // into each ring size's copy of the cell pass
pub(crate) fn corner_forces_of<const N: usize>(model: &Model, r: &[Vec2], out: &mut [Vec2]) -> CellGeometry {
    match (<&[Vec2; N]>::try_from(r), out.get_mut(..N).map(<&mut [Vec2; N]>::try_from)) {
        (Ok(r), Some(Ok(out))) => corner_forces_any(model, r, out),
        _ => corner_forces_any(model, r, out),
    }
}

#[inline(always)] // into each ring size's copy
pub(super) fn corner_forces_any(model: &Model, r: &[Vec2], out: &mut [Vec2]) -> CellGeometry {
    let n = r.len();
    let out = &mut out[..n];
    let (mut area2, mut perimeter, mut min_edge) = (0.0, 0.0, f64::INFINITY);
    // Unit vectors of edges i → i+1 are stored temporarily in `out`.
    let mut edge = |a: &Vec2, b: &Vec2| {
        let e = b - a;
        let l = e.norm();
        area2 += a.perp(b);
        perimeter += l;
        min_edge = min_edge.min(l);
        e * l.max(f64::MIN_POSITIVE).recip() // a zero edge gives a zero vector
    };
    for (o, w) in out.iter_mut().zip(r.windows(2)) {
        *o = edge(&w[0], &w[1]);
    }
    out[n - 1] = edge(&r[n - 1], &r[0]);
    let area = 0.5 * area2;
    let (u_a, u_p) = CellTerms::gradient(model, area, perimeter);
    let ka = -0.5 * u_a; // the corner formula's ∂A/∂r_i is ½ g_i
    let kp = -u_p;
    // Rings longer than FOLD_RING flag their sharp corners in the loop; shorter ones only if
    // they may not be simple, from the cosines afterwards.
    let (mut sharp, mut convex, mut cos_min) = (0u64, true, f64::INFINITY);
    // Cosines of the turns at the corners, for the fold masks (rings up to FOLD_RING only).
    let mut cos = [0.0f64; FOLD_RING];
    let corner = |p: Vec2, q: Vec2, u_prev: Vec2, u_next: Vec2| Vec2::new(q.y - p.y, p.x - q.x) * ka + (u_prev - u_next) * kp;
    let u_last = out[n - 1];
    let mut u_prev = u_last;
    for i in 0..n {
        let u_next = if i + 1 == n { u_last } else { out[i] };
        let c = u_prev.dot(&u_next);
        cos[i % FOLD_RING] = c;
        if n > FOLD_RING && c < 0.0 {
            sharp |= 1 << i.min(63);
        }
        cos_min = cos_min.min(c);
        convex &= u_prev.perp(&u_next) > 0.0;
        let (p, q) = (if i == 0 { r[n - 1] } else { r[i - 1] }, if i + 1 == n { r[0] } else { r[i + 1] });
        out[i] = corner(p, q, u_prev, u_next);
        u_prev = u_next;
    }
    let maybe_not_simple = !convex || may_wind_twice(n, cos_min) && winding(r) > 1;
    if !maybe_not_simple {
        // A convex polygon: no edge can have folded over.
        return CellGeometry { area, perimeter, min_edge, sharp: 0, fold_edges: 0, fold_tips: 0, maybe_not_simple };
    }
    if n <= FOLD_RING {
        sharp = cos[..n].iter().enumerate().fold(0, |m, (i, &c)| m | u64::from(c < 0.0) << i);
    }
    let (fold_edges, fold_tips) = fold_masks(n, sharp, &cos, min_edge > 0.0);
    CellGeometry { area, perimeter, min_edge, sharp, fold_edges, fold_tips, maybe_not_simple }
}

/// Whether a ring of `n` corners that turns left at every corner, with `cos_min` the cosine of
/// its sharpest turn, can wind around more than once. Its turns `θ_i ∈ (0, π)` add up to
/// `2π w` (`w` windings), so `w ≥ 2` needs `n ≥ 5` and a turn of at least `4π/n`, i.e.
/// `cos_min ≤ cos(4π/n)` (a margin far above rounding; rings of more than 8 always count).
#[inline(always)]
fn may_wind_twice(n: usize, cos_min: f64) -> bool {
    // cos(4π/n) for n = 5, 6, 7, 8.
    const COS_4PI_OVER: [f64; 4] = [-0.809_016_994_374_947_5, -0.5, -0.222_520_933_956_314_4, 0.0];
    n >= 5 && (n > 8 || cos_min <= COS_4PI_OVER[n - 5] + 1e-9)
}

/// How often the edge direction of ring `r` passes angle 0 from below (`y_i − y_{i−1} < 0 ≤
/// y_{i+1} − y_i`): its number of windings when every corner turns left by less than π.
fn winding(r: &[Vec2]) -> u32 {
    let n = r.len();
    let dy = |i: usize| r[if i + 1 == n { 0 } else { i + 1 }].y - r[i].y;
    let mut prev = dy(n - 1);
    let mut winds = 0;
    for i in 0..n {
        let next = dy(i);
        winds += u32::from(prev < 0.0 && next >= 0.0);
        prev = next;
    }
    winds
}

/// Margin of the fold masks' angle tests (on sums of cosines, far above their rounding).
const FOLD_MARGIN: f64 = 1e-6;

/// Longest ring whose fold candidates are filtered by angle (longer ones test every
/// candidate next to a sharp corner).
const FOLD_RING: usize = 16;

/// The fold masks of [`CellGeometry`] from the sharp corners and the turns' cosines.
#[inline]
fn fold_masks(n: usize, sharp: u64, cos: &[f64; FOLD_RING], nonzero_edges: bool) -> (u64, u64) {
    if sharp == 0 || n < 4 {
        return (0, 0);
    }
    if n > FOLD_RING || !nonzero_edges {
        // Candidates without the angle filter: edges next to a sharp corner; sharp corners.
        let all = if n >= 64 { u64::MAX } else { (1u64 << n) - 1 };
        return ((sharp | sharp >> 1 | (sharp & 1) << (n - 1).min(63)) & all, sharp);
    }
    let (mut fe, mut ft) = (0u64, 0u64);
    for j in set_bits(sharp) {
        let (jm, jp) = (if j == 0 { n - 1 } else { j - 1 }, if j + 1 == n { 0 } else { j + 1 });
        let (cm, cj, cp) = (cos[jm], cos[j], cos[jp]);
        // Edges j−1 and j (either side of the sharp corner j).
        fe |= u64::from(cm + cj <= FOLD_MARGIN) << jm | u64::from(cj + cp <= FOLD_MARGIN) << j;
        // Tip j: α + β + γ ≥ π with γ the tip's turn: α + β ≥ π (cos α + cos β ≤ 0), or
        // cos(α + β) = cα cβ − sα sβ ≤ cos(π − γ) = −cγ, i.e. x = cα cβ + cγ − margin ≤ sα sβ:
        // true for x ≤ 0, else x² ≤ (1 − cα²)(1 − cβ²) (both sides ≥ 0; no square roots).
        if n >= 5 {
            let x = cm * cp + cj - FOLD_MARGIN;
            if cm + cp <= FOLD_MARGIN || x <= 0.0 || x * x <= (1.0 - cm * cm).max(0.0) * (1.0 - cp * cp).max(0.0) {
                ft |= 1 << j;
            }
        }
    }
    (fe, ft)
}

/// Directional derivative of a cell's corner forces: given the unwrapped ring `r` and a
/// displacement `w` of each of its corners, writes `out_i = Σ_j (∂F_i/∂r_j) w_j` (the
/// negative Hessian of the cell's energy applied to `w`), including the edge terms on the
/// free-boundary edges flagged in `boundary` (bit `i`: edge `i → i+1`). With `δA = ½ Σ g_i·w_i`,
/// `δP = Σ û_i·(w_{i+1} − w_i)`, `δû_i = (I − û_i û_iᵀ)(w_{i+1} − w_i)/|l_i|`,
/// `δU_A = U_AA δA + U_AP δP`, `δU_P = U_AP δA + U_PP δP`:
/// `δF_i = −½ δU_A g_i − ½ U_A δg_i − δU_P (û_{i−1} − û_i) − U_P (δû_{i−1} − δû_i)`,
/// where `g_i = (y_{i+1} − y_{i−1}, x_{i−1} − x_{i+1})` and `δg_i` is the same form of `w`.
/// A zero-length edge contributes nothing (as in [`cell_corner_forces`]). `scratch` needs no
/// particular content; it is resized to hold the ring's unit vectors and their derivatives.
#[inline]
pub fn cell_corner_force_jvp(model: &Model, boundary: u64, r: &[Vec2], w: &[Vec2], scratch: &mut Vec<Vec2>, out: &mut [Vec2]) {
    let n = r.len();
    let out = &mut out[..n];
    scratch.clear();
    scratch.resize(2 * n, Vec2::zeros());
    let (u, du) = scratch.split_at_mut(n);
    let (mut area2, mut perimeter, mut d_area2, mut d_perimeter) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let e = r[j] - r[i];
        let de = w[j] - w[i];
        let l = e.norm();
        area2 += r[i].perp(&r[j]);
        d_area2 += w[i].perp(&r[j]) + r[i].perp(&w[j]);
        perimeter += l;
        if l > 0.0 {
            let ui = e / l;
            u[i] = ui;
            du[i] = (de - ui * ui.dot(&de)) / l;
            d_perimeter += ui.dot(&de);
        } else {
            u[i] = Vec2::zeros();
            du[i] = Vec2::zeros();
        }
    }
    let (area, d_area) = (0.5 * area2, 0.5 * d_area2);
    let (u_a, u_p) = CellTerms::gradient(model, area, perimeter);
    let [u_aa, u_ap, u_pp] = CellTerms::hessian(model, area, perimeter);
    let (ka, kp) = (-0.5 * u_a, -u_p);
    let dka = -0.5 * (u_aa * d_area + u_ap * d_perimeter);
    let dkp = -(u_ap * d_area + u_pp * d_perimeter);
    for i in 0..n {
        let (p, q) = (if i == 0 { n - 1 } else { i - 1 }, if i + 1 == n { 0 } else { i + 1 });
        let g = Vec2::new(r[q].y - r[p].y, r[p].x - r[q].x);
        let dg = Vec2::new(w[q].y - w[p].y, w[p].x - w[q].x);
        out[i] = g * dka + dg * ka + (u[p] - u[i]) * dkp + (du[p] - du[i]) * kp;
    }
    if boundary != 0 {
        EdgeTerms::add_force_jvp(model, boundary, r, w, u, du, out);
    }
}

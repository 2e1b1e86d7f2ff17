//! Energy, forces and stress of `U = Σ_c λ (A_c − A0)² + β P_c² + γ P_c`.

use crate::error::{Result, check};
use crate::geometry::{Mat2, Vec2};
use crate::mesh::Mesh;

/// Mechanical parameters (dimensionless: length √A0, energy λ A0², time η/(λ A0)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Area modulus λ.
    pub lam: f64,
    /// Preferred area A0.
    pub a0: f64,
    /// Contractility β (> 0 for a perimeter modulus, ≥ 0 allowed).
    pub beta: f64,
    /// Line tension γ (negative: adhesion dominates).
    pub gamma: f64,
    /// Extra line tension Λ_b of free-boundary edges (≥ 0; 0 in the study's model):
    /// `U += Λ_b Σ_{e ∈ free boundary} |l_e|`, the surface tension of an explant.
    pub boundary_tension: f64,
}

/// Per-cell result of [`cell_corner_forces`].
#[derive(Debug, Clone, Copy)]
pub struct CellGeometry {
    /// Signed area.
    pub area: f64,
    /// Perimeter.
    pub perimeter: f64,
    /// Shortest edge length.
    pub min_edge: f64,
    /// Corners where the boundary turns back (`û_{i−1} · û_i < 0`), bit `i` for corner `i`
    /// (a ring has at most [`crate::mesh::MAX_CORNERS`] = 64): the precondition of a folded
    /// edge. Like the fold masks, 0 for a ring that is a convex polygon (`maybe_not_simple`
    /// false): it cannot fold.
    pub sharp: u64,
    /// Edges `i → i+1` that can have folded (bit `i`): their neighbours `i−1` and `i+1` can
    /// cross only if the turns at corners `i` and `i+1` add up to at least π (the crossing
    /// closes a triangle with them, whose absolute turns sum to 2π, the third one at most π),
    /// i.e. `cos θ_i + cos θ_{i+1} ≤ 0`. Conservative (a small margin); every edge next to a
    /// sharp corner in rings longer than 16 or with a zero-length edge.
    pub fold_edges: u64,
    /// Sharp corners `i` that can be the tip of a two-edge spike (bit `i`): edges `i−2` and
    /// `i+1` can cross only if the absolute turns at corners `i−1, i, i+1` add up to at least π
    /// (Fenchel: a closed polygon turns by at least 2π in total). Conservative like `fold_edges`.
    pub fold_tips: u64,
    /// Whether the ring can fail to be a simple polygon: it has a corner that does not turn
    /// left (`û_{i−1} × û_i ≤ 0`, a zero-length edge included), or its edge directions wind
    /// around more than once. A closed ring whose every corner turns left and whose edge
    /// direction turns once in total is a convex polygon, hence simple. The winding is the
    /// number of times the edge direction passes angle 0 from below (`û_{i−1}.y < 0 ≤ û_i.y`),
    /// exact when every turn is a left turn of less than π; it is counted only for such rings
    /// with a turn that allows a second winding (`may_wind_twice`).
    pub maybe_not_simple: bool,
}

impl Model {
    /// Checked parameters: `λ > 0`, `A0 > 0`, `β ≥ 0`, all finite.
    pub fn new(lam: f64, a0: f64, beta: f64, gamma: f64) -> Result<Self> {
        check("lam", lam, lam > 0.0, "positive")?;
        check("A0", a0, a0 > 0.0, "positive")?;
        check("beta", beta, beta >= 0.0, "non-negative")?;
        check("gamma", gamma, true, "finite")?;
        Ok(Self { lam, a0, beta, gamma, boundary_tension: 0.0 })
    }

    /// The same model with a free-boundary line tension `Λ_b ≥ 0`.
    pub fn with_boundary_tension(self, boundary_tension: f64) -> Result<Self> {
        check("boundary_tension", boundary_tension, boundary_tension >= 0.0, "non-negative")?;
        Ok(Self { boundary_tension, ..self })
    }

    /// Preferred shape index `p0 = −γ / (2β √A0)` (infinite if β = 0).
    #[must_use]
    pub fn p0(&self) -> f64 {
        -self.gamma / (2.0 * self.beta * self.a0.sqrt())
    }

    /// Energy of one cell.
    #[inline]
    #[must_use]
    pub fn cell_energy(&self, area: f64, perimeter: f64) -> f64 {
        self.lam * (area - self.a0).powi(2) + self.beta * perimeter * perimeter + self.gamma * perimeter
    }

    /// Total energy `U` (with the free-boundary tension, if any).
    #[must_use]
    pub fn energy(&self, mesh: &Mesh) -> f64 {
        let cells: f64 = (0..mesh.n_cells()).map(|c| self.cell_energy(mesh.signed_area(c), mesh.perimeter(c))).sum();
        cells + self.boundary_tension * boundary_edges(mesh).iter().map(|&(_, a, b)| mesh.delta(a as usize, b as usize).norm()).sum::<f64>()
    }

    /// Forces `−∇_v U` on every vertex (slot order). A reference implementation, serial;
    /// the simulation's parallel kernel evaluates the same [`cell_corner_forces`].
    #[must_use]
    pub fn forces(&self, mesh: &Mesh) -> Vec<Vec2> {
        let mut f = vec![Vec2::zeros(); mesh.n_vertices()];
        let mut corner = Vec::new();
        for (c, ring) in mesh.cells().iter().enumerate() {
            let r = mesh.ring_positions(c);
            corner.resize(ring.len(), Vec2::zeros());
            cell_corner_forces(self, &r, &mut corner);
            for (&v, fc) in ring.iter().zip(&corner) {
                f[v as usize] += fc;
            }
        }
        for (_, a, b) in boundary_edges(mesh) {
            let d = mesh.delta(a as usize, b as usize);
            let u = d / d.norm();
            f[a as usize] += u * self.boundary_tension;
            f[b as usize] -= u * self.boundary_tension;
        }
        f
    }

    /// Stress of one cell, `σ_c = (1/A_c) ∂U_c/∂ε = 2λ(A_c − A0) I + ((2βP_c + γ)/A_c) Σ_e l_e ⊗ l_e / |l_e|`,
    /// the sum over the cell's own edges, each once, plus `(Λ_b/A_c) Σ l⊗l/|l|` over its
    /// free-boundary edges. Tensile positive.
    #[must_use]
    pub fn cell_stress(&self, mesh: &Mesh, c: usize) -> Mat2 {
        let r = mesh.ring_positions(c);
        let (a, p) = (crate::geometry::signed_area(&r), mesh.perimeter(c));
        let n = r.len();
        let mut t = Mat2::zeros();
        for i in 0..n {
            let l = r[(i + 1) % n] - r[i];
            t += l * l.transpose() / l.norm();
        }
        let mut tb = Mat2::zeros();
        if self.boundary_tension > 0.0 {
            for (cell, a_, b_) in boundary_edges(mesh) {
                if cell as usize == c {
                    let l = mesh.delta(a_ as usize, b_ as usize);
                    tb += l * l.transpose() / l.norm();
                }
            }
        }
        Mat2::identity() * (2.0 * self.lam * (a - self.a0))
            + t * ((2.0 * self.beta * p + self.gamma) / a)
            + tb * (self.boundary_tension / a)
    }

    /// Tissue (virial) stress `σ = (1/A) ∂U/∂ε = Σ_c A_c σ_c / A`, with `A` the box area if
    /// periodic and the total cell area if free.
    #[must_use]
    pub fn stress(&self, mesh: &Mesh) -> Mat2 {
        let mut s = Mat2::zeros();
        let mut area = 0.0;
        for c in 0..mesh.n_cells() {
            let a = mesh.signed_area(c);
            s += self.cell_stress(mesh, c) * a;
            area += a;
        }
        let a = mesh.periodic_box().map_or(area, |b| b.area());
        s / a
    }
}

/// Free-boundary edges `(cell, a, b)` as directed in their cell (vertex slots).
#[must_use]
pub fn boundary_edges(mesh: &Mesh) -> Vec<(u32, u32, u32)> {
    if mesh.periodic_box().is_some() {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (c, ring) in mesh.cells().iter().enumerate() {
        let n = ring.len();
        for i in 0..n {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            if mesh.is_free_edge(a, b) {
                out.push((c as u32, a, b));
            }
        }
    }
    out
}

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

/// Add the free-boundary tension to a cell's corner forces: for each boundary edge `i`
/// (bit `i` of `boundary`), `F_i += Λ_b û_i`, `F_{i+1} −= Λ_b û_i`.
#[inline]
pub fn add_boundary_tension(tension: f64, boundary: u64, r: &[Vec2], out: &mut [Vec2]) {
    let n = r.len();
    for i in set_bits(boundary).take_while(|&i| i < n) {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let e = r[j] - r[i];
        let u = e * (tension / e.norm().max(f64::MIN_POSITIVE));
        out[i] += u;
        out[j] -= u;
    }
}

/// Geometry of a cell from its unwrapped ring `r`, and the force each of its corners
/// receives from this cell's energy, written to `out` (same order as `r`):
/// `F_i = −2λ(A − A0) ∂A/∂r_i − (2βP + γ) ∂P/∂r_i`, with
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
fn corner_forces_any(model: &Model, r: &[Vec2], out: &mut [Vec2]) -> CellGeometry {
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
    let ka = -model.lam * (area - model.a0); // −2λ(A−A0) · ½
    let kp = -(2.0 * model.beta * perimeter + model.gamma);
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
/// negative Hessian of the cell's energy applied to `w`), including the free-boundary tension
/// of the edges flagged in `boundary` (bit `i`: edge `i → i+1`). With `δA = ½ Σ g_i·w_i`,
/// `δP = Σ û_i·(w_{i+1} − w_i)`, `δû_i = (I − û_i û_iᵀ)(w_{i+1} − w_i)/|l_i|`:
/// `δF_i = −λ δA g_i − λ(A − A0) δg_i − 2β δP (û_{i−1} − û_i) − (2βP + γ)(δû_{i−1} − δû_i)`,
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
    let ka = -model.lam * (area - model.a0);
    let dka = -model.lam * d_area;
    let kp = -(2.0 * model.beta * perimeter + model.gamma);
    let dkp = -2.0 * model.beta * d_perimeter;
    for i in 0..n {
        let (p, q) = (if i == 0 { n - 1 } else { i - 1 }, if i + 1 == n { 0 } else { i + 1 });
        let g = Vec2::new(r[q].y - r[p].y, r[p].x - r[q].x);
        let dg = Vec2::new(w[q].y - w[p].y, w[p].x - w[q].x);
        out[i] = g * dka + dg * ka + (u[p] - u[i]) * dkp + (du[p] - du[i]) * kp;
    }
    if boundary != 0 && model.boundary_tension > 0.0 {
        for i in set_bits(boundary).take_while(|&i| i < n) {
            let j = if i + 1 == n { 0 } else { i + 1 };
            out[i] += du[i] * model.boundary_tension;
            out[j] -= du[i] * model.boundary_tension;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The copies for rings of 5, 6 and 7 corners give bitwise what the general code gives.
    #[test]
    fn ring_size_copies_match_the_general_code_bitwise() {
        use crate::rng::{CounterRng, Stream};
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        for n in 3..=9 {
            for case in 0..500u64 {
                let mut rng = CounterRng::new(11, case, Stream::VertexNoise, n as u64);
                let r: Vec<Vec2> = (0..n)
                    .map(|i| {
                        let a = i as f64 * std::f64::consts::TAU / n as f64;
                        Vec2::new(a.cos() + 0.3 * rng.normal(), a.sin() + 0.3 * rng.normal())
                    })
                    .collect();
                let (mut a, mut b) = (vec![Vec2::zeros(); n], vec![Vec2::zeros(); n]);
                let (ga, gb) = (cell_corner_forces(&model, &r, &mut a), corner_forces_any(&model, &r, &mut b));
                let bits = |g: &CellGeometry, f: &[Vec2]| {
                    let mut v = vec![g.area.to_bits(), g.perimeter.to_bits(), g.min_edge.to_bits(), g.sharp, g.fold_edges, g.fold_tips];
                    v.push(u64::from(g.maybe_not_simple));
                    v.extend(f.iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits()]));
                    v
                };
                assert_eq!(bits(&ga, &a), bits(&gb, &b), "ring {r:?}");
            }
        }
    }

    /// The winding is counted only where a second winding is possible, and every ring that
    /// turns left everywhere but winds more than once is still flagged: star polygons `{n/k}`
    /// (n = 5…12, k = 1…3, jittered) against a full count of the edge direction's passes.
    #[test]
    fn rings_that_wind_twice_are_flagged() {
        use crate::rng::{CounterRng, Stream};
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        let (mut twice, mut convex) = (0, 0);
        for n in 5..=12usize {
            for k in 1..=3usize {
                for case in 0..400u64 {
                    let mut rng = CounterRng::new(5, case, Stream::VertexNoise, (n * 4 + k) as u64);
                    let jitter = [0.0, 0.01, 0.05][case as usize % 3];
                    let r: Vec<Vec2> = (0..n)
                        .map(|i| {
                            let a = (i * k) as f64 * std::f64::consts::TAU / n as f64;
                            Vec2::new(a.cos() + jitter * rng.normal(), a.sin() + jitter * rng.normal())
                        })
                        .collect();
                    let u: Vec<Vec2> = (0..n).map(|i| (r[(i + 1) % n] - r[i]).normalize()).collect();
                    let left = (0..n).all(|i| u[(i + n - 1) % n].perp(&u[i]) > 0.0);
                    let winds = (0..n).filter(|&i| u[(i + n - 1) % n].y < 0.0 && u[i].y >= 0.0).count();
                    let g = cell_corner_forces(&model, &r, &mut vec![Vec2::zeros(); n]);
                    assert_eq!(g.maybe_not_simple, !left || winds > 1, "ring {r:?}");
                    twice += usize::from(left && winds > 1);
                    convex += usize::from(left && winds == 1);
                }
            }
        }
        assert!(twice > 2000 && convex > 2000, "too few rings of each kind: {twice} winding twice, {convex} convex");
    }

    /// The analytic force derivative matches a central finite difference of the forces.
    #[test]
    fn force_jvp_matches_finite_difference() {
        let model = Model::new(1.3, 1.1, 0.2, -0.9).unwrap().with_boundary_tension(0.3).unwrap();
        // An irregular convex-ish hexagon and an arbitrary direction.
        let r: Vec<Vec2> = (0..6)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 6.0 + 0.1 * (i as f64).sin();
                Vec2::new((0.7 + 0.05 * i as f64) * a.cos(), (0.6 + 0.03 * (i * i) as f64 % 0.2) * a.sin())
            })
            .collect();
        let w: Vec<Vec2> = (0..6).map(|i| Vec2::new((1.7 * i as f64).cos(), (0.9 * i as f64 + 0.3).sin())).collect();
        for boundary in [0u64, 0b101001] {
            let forces = |x: &[Vec2]| {
                let mut f = vec![Vec2::zeros(); x.len()];
                cell_corner_forces(&model, x, &mut f);
                add_boundary_tension(model.boundary_tension, boundary, x, &mut f);
                f
            };
            let h = 1e-6;
            let plus: Vec<Vec2> = r.iter().zip(&w).map(|(a, b)| a + b * h).collect();
            let minus: Vec<Vec2> = r.iter().zip(&w).map(|(a, b)| a - b * h).collect();
            let (fp, fm) = (forces(&plus), forces(&minus));
            let mut out = vec![Vec2::zeros(); 6];
            let mut scratch = Vec::new();
            cell_corner_force_jvp(&model, boundary, &r, &w, &mut scratch, &mut out);
            for i in 0..6 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!((fd - out[i]).norm() < 1e-7, "corner {i}: analytic {:?} vs finite difference {:?}", out[i], fd);
            }
            // The Hessian is symmetric: w·(H z) = z·(H w).
            let z: Vec<Vec2> = (0..6).map(|i| Vec2::new((0.4 * i as f64).sin(), 1.0 - 0.2 * i as f64)).collect();
            let mut out_z = vec![Vec2::zeros(); 6];
            cell_corner_force_jvp(&model, boundary, &r, &z, &mut scratch, &mut out_z);
            let a: f64 = w.iter().zip(&out_z).map(|(p, q)| p.dot(q)).sum();
            let b: f64 = z.iter().zip(&out).map(|(p, q)| p.dot(q)).sum();
            assert!((a - b).abs() < 1e-12 * (1.0 + a.abs()));
        }
    }
}

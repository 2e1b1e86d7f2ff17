//! Energy, forces and stress of `U = Σ_c λ (A_c − A0)² + β P_c² + γ P_c` (plus an optional
//! free-boundary tension). Each term of the energy is in its own file under [`terms`]; the
//! shared pass over a ring that turns them into corner forces is [`ring`].

mod ring;
pub mod terms;

pub use ring::{cell_corner_force_jvp, cell_corner_forces};
pub(crate) use ring::{corner_forces_of, set_bits};
use terms::{CellTerm, CellTerms, EdgeTermList, EdgeTerms};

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

    /// Energy of one cell's cell terms, from its area and perimeter.
    #[inline]
    #[must_use]
    pub fn cell_energy(&self, area: f64, perimeter: f64) -> f64 {
        CellTerms::energy(self, area, perimeter)
    }

    /// Total energy `U`: the cell terms of every cell and the edge terms of its edges.
    #[must_use]
    pub fn energy(&self, mesh: &Mesh) -> f64 {
        let cells: f64 = (0..mesh.n_cells()).map(|c| self.cell_energy(mesh.signed_area(c), mesh.perimeter(c))).sum();
        let edges: f64 = (0..mesh.n_cells()).map(|c| EdgeTerms::energy(self, mesh.free_edges_of(c), &mesh.ring_positions(c))).sum();
        cells + edges
    }

    /// Forces `−∇_v U` on every vertex (slot order). A reference implementation, serial;
    /// the simulation's parallel kernel evaluates the same [`cell_corner_forces`] and edge terms.
    #[must_use]
    pub fn forces(&self, mesh: &Mesh) -> Vec<Vec2> {
        let mut f = vec![Vec2::zeros(); mesh.n_vertices()];
        let mut corner = Vec::new();
        for (c, ring) in mesh.cells().iter().enumerate() {
            let r = mesh.ring_positions(c);
            corner.resize(ring.len(), Vec2::zeros());
            cell_corner_forces(self, &r, &mut corner);
            EdgeTerms::add_forces(self, mesh.free_edges_of(c), &r, &mut corner);
            for (&v, fc) in ring.iter().zip(&corner) {
                f[v as usize] += fc;
            }
        }
        f
    }

    /// Stress of one cell, `σ_c = (1/A_c) ∂U_c/∂ε = U_A I + (U_P / A_c) Σ_e l_e ⊗ l_e / |l_e|`
    /// (for the study's energy `U_A = 2λ(A_c − A0)`, `U_P = 2βP_c + γ`), the sum over the
    /// cell's own edges, each once, plus `(1/A_c) Σ_e (dU_e/dl) l_e ⊗ l_e / |l_e|` of the edge
    /// terms on its edges. Tensile positive.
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
        let (u_a, u_p) = CellTerms::gradient(self, a, p);
        let free = mesh.free_edges_of(c);
        let edges = if free == 0 { Mat2::zeros() } else { EdgeTerms::stress(self, free, &r) / a };
        Mat2::identity() * u_a + t * (u_p / a) + edges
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
                let (ga, gb) = (cell_corner_forces(&model, &r, &mut a), ring::corner_forces_any(&model, &r, &mut b));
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
                EdgeTerms::add_forces(&model, boundary, x, &mut f);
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

//! The terms of the energy, one file each, and the two lists that compose them.
//!
//! A **cell term** depends on a cell's area `A` and perimeter `P` only. It gives its energy
//! `U(A, P)`, its gradient `(∂U/∂A, ∂U/∂P)` and its Hessian; from these the one shared pass
//! over each ring ([`crate::model::cell_corner_forces`]) forms the corner forces
//! `F_i = −U_A ∂A/∂r_i − U_P ∂P/∂r_i`, their derivative (the Jacobian–vector product of the
//! implicit integrator) and the cell's stress `σ_c = U_A I + (U_P / A) Σ_e l_e ⊗ l_e / |l_e|`.
//!
//! An **edge term** acts on a set of a cell's edges (for example those on the free boundary)
//! through their lengths `l`: energy `U(l)`, tension `dU/dl`, stiffness `d²U/dl²`, giving the
//! forces `±(dU/dl) û` on the edge's ends, their derivative, and the stress
//! `(1/A) Σ_e (dU/dl) l_e ⊗ l_e / |l_e|`.
//!
//! To add a term: write its file beside these, add it to [`CellTerms`] or [`EdgeTerms`] (the
//! order is the order of summation), add its parameter to [`crate::model::Model`], and its
//! NumPy energy to `activevertex.testing`. The tests of this module and of the Python package
//! check every listed term against finite differences of the energy.

mod area_elasticity;
mod boundary_tension;
mod contractility;
mod line_tension;

pub use area_elasticity::AreaElasticity;
pub use boundary_tension::BoundaryTension;
pub use contractility::Contractility;
pub use line_tension::LineTension;

use super::{Model, set_bits};
use crate::geometry::{Mat2, Vec2};

/// What a term returns for a derivative it does not depend on: −0.0, the identity of
/// floating-point addition (`x + (−0.0) = x` for every `x`, −0.0 included, where `+0.0` would
/// turn a −0.0 into +0.0), so the composed sums are exactly those of the nonzero parts and the
/// compiler drops the rest.
pub const NONE: f64 = -0.0;

/// The cell terms of the energy, in the order they are summed.
pub type CellTerms = (AreaElasticity, Contractility, LineTension);

/// The edge terms of the energy, in the order they are added.
pub type EdgeTerms = (BoundaryTension,);

/// A term of a cell's energy that depends on its area `A` and perimeter `P`.
pub trait CellTerm {
    /// `U(A, P)`.
    fn energy(m: &Model, a: f64, p: f64) -> f64;
    /// `(∂U/∂A, ∂U/∂P)`.
    fn gradient(m: &Model, a: f64, p: f64) -> (f64, f64);
    /// `(∂²U/∂A², ∂²U/∂A∂P, ∂²U/∂P²)`.
    fn hessian(m: &Model, a: f64, p: f64) -> [f64; 3];
}

/// A term of the energy on a set of a cell's edges, through their lengths `l`.
pub trait EdgeTerm {
    /// The edges of a cell (bit `i`: edge `i → i+1`) it acts on, given those on the free
    /// boundary, `free`.
    fn edges(m: &Model, free: u64) -> u64;
    /// `U(l)` of one edge.
    fn energy(m: &Model, l: f64) -> f64;
    /// The tension `dU/dl`.
    fn tension(m: &Model, l: f64) -> f64;
    /// The stiffness `d²U/dl²`.
    fn stiffness(m: &Model, l: f64) -> f64;
}

impl<A: CellTerm, B: CellTerm, C: CellTerm> CellTerm for (A, B, C) {
    #[inline(always)]
    fn energy(m: &Model, a: f64, p: f64) -> f64 {
        A::energy(m, a, p) + B::energy(m, a, p) + C::energy(m, a, p)
    }
    #[inline(always)]
    fn gradient(m: &Model, a: f64, p: f64) -> (f64, f64) {
        let ((a1, p1), (a2, p2), (a3, p3)) = (A::gradient(m, a, p), B::gradient(m, a, p), C::gradient(m, a, p));
        (a1 + a2 + a3, p1 + p2 + p3)
    }
    #[inline(always)]
    fn hessian(m: &Model, a: f64, p: f64) -> [f64; 3] {
        let (h1, h2, h3) = (A::hessian(m, a, p), B::hessian(m, a, p), C::hessian(m, a, p));
        [h1[0] + h2[0] + h3[0], h1[1] + h2[1] + h3[1], h1[2] + h2[2] + h3[2]]
    }
}

/// A list of edge terms on a cell's unwrapped ring `r`, given its free-boundary edges `free`.
pub trait EdgeTermList {
    /// The terms' energy.
    fn energy(m: &Model, free: u64, r: &[Vec2]) -> f64;
    /// Add the terms' corner forces to `out`.
    fn add_forces(m: &Model, free: u64, r: &[Vec2], out: &mut [Vec2]);
    /// Add the derivative of the terms' corner forces along `w` to `out`, given the unit edge
    /// vectors `u` and their derivatives `du` along `w` (zero for a zero-length edge).
    fn add_force_jvp(m: &Model, free: u64, r: &[Vec2], w: &[Vec2], u: &[Vec2], du: &[Vec2], out: &mut [Vec2]);
    /// `Σ_e (dU/dl) l_e ⊗ l_e / |l_e|` (the terms' stress times the cell's area).
    fn stress(m: &Model, free: u64, r: &[Vec2]) -> Mat2;
}

impl<A: EdgeTerm> EdgeTermList for (A,) {
    #[inline(always)]
    fn energy(m: &Model, free: u64, r: &[Vec2]) -> f64 {
        edge_energy::<A>(m, free, r)
    }
    #[inline(always)]
    fn add_forces(m: &Model, free: u64, r: &[Vec2], out: &mut [Vec2]) {
        add_edge_forces::<A>(m, free, r, out);
    }
    #[inline(always)]
    fn add_force_jvp(m: &Model, free: u64, r: &[Vec2], w: &[Vec2], u: &[Vec2], du: &[Vec2], out: &mut [Vec2]) {
        add_edge_force_jvp::<A>(m, free, r, w, u, du, out);
    }
    #[inline(always)]
    fn stress(m: &Model, free: u64, r: &[Vec2]) -> Mat2 {
        edge_stress::<A>(m, free, r)
    }
}

/// The edges `(i, i + 1)` of a ring of `n` corners that term `T` acts on.
#[inline(always)]
fn edges_of<T: EdgeTerm>(m: &Model, free: u64, n: usize) -> impl Iterator<Item = (usize, usize)> {
    set_bits(T::edges(m, free)).take_while(move |&i| i < n).map(move |i| (i, if i + 1 == n { 0 } else { i + 1 }))
}

fn edge_energy<T: EdgeTerm>(m: &Model, free: u64, r: &[Vec2]) -> f64 {
    edges_of::<T>(m, free, r.len()).map(|(i, j)| T::energy(m, (r[j] - r[i]).norm())).sum()
}

/// `F_i += T û`, `F_j −= T û` for each edge `i → j`, `T = dU/dl`.
#[inline(always)]
fn add_edge_forces<T: EdgeTerm>(m: &Model, free: u64, r: &[Vec2], out: &mut [Vec2]) {
    for (i, j) in edges_of::<T>(m, free, r.len()) {
        let e = r[j] - r[i];
        let l = e.norm();
        let f = e * (T::tension(m, l) / l.max(f64::MIN_POSITIVE));
        out[i] += f;
        out[j] -= f;
    }
}

/// `δF_i = T δû + (d²U/dl²)(û · δl) û`, `δF_j = −δF_i`.
#[inline(always)]
fn add_edge_force_jvp<T: EdgeTerm>(m: &Model, free: u64, r: &[Vec2], w: &[Vec2], u: &[Vec2], du: &[Vec2], out: &mut [Vec2]) {
    for (i, j) in edges_of::<T>(m, free, r.len()) {
        let l = (r[j] - r[i]).norm();
        let mut d = du[i] * T::tension(m, l);
        let k = T::stiffness(m, l);
        if k != 0.0 {
            d += u[i] * (k * u[i].dot(&(w[j] - w[i])));
        }
        out[i] += d;
        out[j] -= d;
    }
}

fn edge_stress<T: EdgeTerm>(m: &Model, free: u64, r: &[Vec2]) -> Mat2 {
    let mut s = Mat2::zeros();
    for (i, j) in edges_of::<T>(m, free, r.len()) {
        let e = r[j] - r[i];
        let l = e.norm();
        s += e * e.transpose() * (T::tension(m, l) / l);
    }
    s
}

/// Every listed term is checked here through the lists: a new term is tested by adding it to
/// [`CellTerms`] or [`EdgeTerms`].
#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    fn model() -> Model {
        Model::new(1.3, 1.1, 0.2, -0.9).unwrap().with_boundary_tension(0.3).unwrap()
    }

    /// The cell terms' gradient and Hessian are the derivatives of their energy.
    #[test]
    fn cell_term_derivatives_match_finite_differences() {
        let m = model();
        let h = 1e-5;
        for &(a, p) in &[(0.8, 3.9), (1.1, 4.2), (1.5, 3.5)] {
            let (u_a, u_p) = CellTerms::gradient(&m, a, p);
            let e = |a: f64, p: f64| CellTerms::energy(&m, a, p);
            assert!((u_a - (e(a + h, p) - e(a - h, p)) / (2.0 * h)).abs() < 1e-8);
            assert!((u_p - (e(a, p + h) - e(a, p - h)) / (2.0 * h)).abs() < 1e-8);
            let [u_aa, u_ap, u_pp] = CellTerms::hessian(&m, a, p);
            let g = |a: f64, p: f64| CellTerms::gradient(&m, a, p);
            assert!((u_aa - (g(a + h, p).0 - g(a - h, p).0) / (2.0 * h)).abs() < 1e-7);
            assert!((u_ap - (g(a, p + h).0 - g(a, p - h).0) / (2.0 * h)).abs() < 1e-7);
            assert!((u_ap - (g(a + h, p).1 - g(a - h, p).1) / (2.0 * h)).abs() < 1e-7);
            assert!((u_pp - (g(a, p + h).1 - g(a, p - h).1) / (2.0 * h)).abs() < 1e-7);
        }
    }

    /// A jittered free honeycomb (every vertex moved off the lattice).
    fn tissue() -> Mesh {
        let mut mesh = Mesh::hexagonal(4, 3, false).unwrap();
        let pos: Vec<Vec2> = mesh
            .positions()
            .iter()
            .enumerate()
            .map(|(i, p)| p + Vec2::new(0.07 * (i as f64 * 1.3).sin(), 0.05 * (i as f64 * 0.7).cos()))
            .collect();
        mesh.set_positions(&pos).unwrap();
        mesh
    }

    /// The model's forces (cell and edge terms) are `−∇U` of its energy, by central
    /// differences of every coordinate.
    #[test]
    fn forces_are_minus_the_energy_gradient() {
        let (m, mesh) = (model(), tissue());
        let f = m.forces(&mesh);
        let h = 1e-6;
        for v in 0..mesh.n_vertices() {
            for k in 0..2 {
                let moved = |d: f64| {
                    let mut pos = mesh.positions().to_vec();
                    pos[v][k] += d;
                    let mut t = mesh.clone();
                    t.set_positions(&pos).unwrap();
                    m.energy(&t)
                };
                let fd = -(moved(h) - moved(-h)) / (2.0 * h);
                assert!((f[v][k] - fd).abs() < 1e-6, "vertex {v}, axis {k}: {} vs {fd}", f[v][k]);
            }
        }
    }

    /// The virial stress is `(1/A) ∂U/∂F` at `F = I` under the affine map `r → F r`.
    #[test]
    fn stress_is_the_affine_strain_derivative() {
        let (m, mesh) = (model(), tissue());
        let s = m.stress(&mesh);
        let area: f64 = (0..mesh.n_cells()).map(|c| mesh.signed_area(c)).sum();
        let h = 1e-6;
        for i in 0..2 {
            for j in 0..2 {
                let strained = |d: f64| {
                    let mut f = Mat2::identity();
                    f[(i, j)] += d;
                    let pos: Vec<Vec2> = mesh.positions().iter().map(|p| f * p).collect();
                    let mut t = mesh.clone();
                    t.set_positions(&pos).unwrap();
                    m.energy(&t)
                };
                let fd = (strained(h) - strained(-h)) / (2.0 * h) / area;
                assert!((s[(i, j)] - fd).abs() < 1e-6, "σ[{i}{j}] = {} vs {fd}", s[(i, j)]);
            }
        }
    }

    /// The edge terms act only where their parameter is on: the study's model (no boundary
    /// tension) has none.
    #[test]
    fn edge_terms_are_skipped_when_off() {
        let study = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        let r = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        let mut out = [Vec2::zeros(); 3];
        EdgeTerms::add_forces(&study, 0b111, &r, &mut out);
        assert_eq!(out, [Vec2::zeros(); 3]);
        assert_eq!(EdgeTerms::energy(&study, 0b111, &r), 0.0);
        assert!(EdgeTerms::energy(&model(), 0b001, &r) > 0.0);
    }
}

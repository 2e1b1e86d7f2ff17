//! The polygon mesh: vertex positions, cells as counter-clockwise vertex rings,
//! stable ids, and the free or periodic space they live in.
//!
//! Vertices and cells are stored in slots (dense arrays); each also carries a stable id
//! that never changes and is never reused within a run, so noise and analysis can key
//! on it across topology changes.

use std::collections::HashMap;

mod boundary;
mod build;
mod validate;

pub use boundary::{crossing_edges, crossing_edges_where};

use smallvec::SmallVec;

use crate::error::{Error, Result, invalid};
use crate::geometry::{PeriodicBox, Plane, Space, Vec2, is_simple, segments_intersect, signed_area};

/// A cell's ring of vertex slots, counter-clockwise: up to 8 corners stored inline (no heap
/// allocation; most cells of a tissue have 5 to 7).
pub type Ring = SmallVec<[u32; 8]>;

/// Most corners a cell may have: the step keeps per-cell bit masks of free-boundary edges
/// (64 bits). Far beyond any cell of a tissue; a T1 that would exceed it is refused.
pub const MAX_CORNERS: usize = 64;

/// The cell slots around a vertex, ascending: up to 4 stored inline (a vertex usually has 1
/// to 3).
pub type VertexCells = SmallVec<[u32; 4]>;

/// A vertex mesh of polygonal cells.
#[derive(Debug, Clone)]
pub struct Mesh {
    pub(crate) pos: Vec<Vec2>,
    pub(crate) vertex_ids: Vec<u64>,
    pub(crate) cells: Vec<Ring>,
    pub(crate) cell_ids: Vec<u64>,
    /// Cells containing each vertex (slots), kept in ascending order.
    pub(crate) vcells: Vec<VertexCells>,
    pub(crate) space: Option<PeriodicBox>,
    pub(crate) next_vertex_id: u64,
    pub(crate) next_cell_id: u64,
}

/// A mesh without its vertex-to-cell adjacency, which [`MeshCopy::into_mesh`] rebuilds from
/// the rings: the undo copies a simulation keeps (a third smaller than the mesh). A copy
/// made into another's allocations ([`MeshCopy::of`]'s `reuse`) keeps them (none in steady state).
#[derive(Debug, Clone)]
pub(crate) struct MeshCopy(Mesh);

impl MeshCopy {
    /// A copy of `mesh`, into `reuse`'s allocations if given.
    pub(crate) fn of(mesh: &Mesh, reuse: Option<MeshCopy>) -> Self {
        let mut copy = reuse.unwrap_or_else(Self::empty);
        // The positions and the rings are the bulk of it: copied side by side.
        rayon::join(
            || {
                copy.0.pos.clone_from(&mesh.pos);
                copy.0.vertex_ids.clone_from(&mesh.vertex_ids);
            },
            || copy_rings(&mut copy.0.cells, &mesh.cells),
        );
        copy.copy_rest(mesh);
        copy
    }

    fn empty() -> Self {
        Self(Mesh {
            pos: Vec::new(),
            vertex_ids: Vec::new(),
            cells: Vec::new(),
            cell_ids: Vec::new(),
            vcells: Vec::new(),
            space: None,
            next_vertex_id: 0,
            next_cell_id: 0,
        })
    }

    fn copy_rest(&mut self, mesh: &Mesh) {
        let c = &mut self.0;
        c.cell_ids.clone_from(&mesh.cell_ids);
        c.space = mesh.space;
        c.next_vertex_id = mesh.next_vertex_id;
        c.next_cell_id = mesh.next_cell_id;
    }

    /// A mesh as a copy (its adjacency is dropped).
    pub(crate) fn from_mesh(mut mesh: Mesh) -> Self {
        mesh.vcells = Vec::new();
        Self(mesh)
    }

    /// The copy's vertex ids by slot.
    pub(crate) fn vertex_ids(&self) -> &[u64] {
        &self.0.vertex_ids
    }

    /// The mesh again, with its adjacency rebuilt.
    pub(crate) fn into_mesh(self) -> Mesh {
        let mut mesh = self.0;
        mesh.rebuild_adjacency();
        mesh
    }
}

/// `dst = src`, ring by ring, keeping `dst`'s allocations (a ring of the same length is
/// overwritten in place: faster than `clone_from`, which empties and refills each ring).
fn copy_rings(dst: &mut Vec<Ring>, src: &[Ring]) {
    dst.truncate(src.len());
    for (d, s) in dst.iter_mut().zip(src) {
        if d.len() == s.len() {
            d.copy_from_slice(s);
        } else {
            d.clear();
            d.extend_from_slice(s);
        }
    }
    let have = dst.len();
    dst.extend_from_slice(&src[have..]);
}

fn mesh_err(msg: String) -> Error {
    Error::InvalidMesh(msg)
}

impl Mesh {
    pub(crate) fn rebuild_adjacency(&mut self) {
        let mut vc = vec![VertexCells::new(); self.pos.len()];
        for (c, ring) in self.cells.iter().enumerate() {
            for &v in ring {
                vc[v as usize].push(c as u32);
            }
        }
        self.vcells = vc;
    }

    /// Number of vertices.
    #[must_use]
    pub fn n_vertices(&self) -> usize {
        self.pos.len()
    }
    /// Number of cells.
    #[must_use]
    pub fn n_cells(&self) -> usize {
        self.cells.len()
    }
    /// Vertex positions (wrapped into the box if periodic).
    #[must_use]
    pub fn positions(&self) -> &[Vec2] {
        &self.pos
    }
    /// Cell rings as vertex slots, counter-clockwise.
    #[must_use]
    pub fn cells(&self) -> &[Ring] {
        &self.cells
    }
    /// Stable vertex ids by slot.
    #[must_use]
    pub fn vertex_ids(&self) -> &[u64] {
        &self.vertex_ids
    }
    /// Stable cell ids by slot.
    #[must_use]
    pub fn cell_ids(&self) -> &[u64] {
        &self.cell_ids
    }
    /// Cells containing vertex slot `v`.
    #[must_use]
    pub fn vertex_cells(&self, v: usize) -> &[u32] {
        &self.vcells[v]
    }
    /// The periodic box, or `None` for a free boundary.
    #[must_use]
    pub fn periodic_box(&self) -> Option<PeriodicBox> {
        self.space
    }

    /// The id the next new vertex (T2) will get: above every id in use, and above every id
    /// this mesh's history handed out (ids are never reused, so it can exceed the largest id
    /// in use by more than one, e.g. after a T2 merged the highest-id vertex away).
    #[must_use]
    pub fn next_vertex_id(&self) -> u64 {
        self.next_vertex_id
    }

    /// Replace all positions (must be finite; wrapped if periodic). Topology is unchanged.
    pub fn set_positions(&mut self, positions: &[Vec2]) -> Result<()> {
        if positions.len() != self.pos.len() {
            return Err(invalid("vertices", format!("expected {} positions, got {}", self.pos.len(), positions.len())));
        }
        if positions.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(invalid("vertices", "positions must be finite"));
        }
        for (d, s) in self.pos.iter_mut().zip(positions) {
            *d = self.space.map_or(*s, |b| b.wrap(*s));
        }
        Ok(())
    }

    /// Swap the positions with `other` (same length; the caller's positions are already
    /// wrapped into the box): the step's move and its undo.
    pub(crate) fn swap_positions(&mut self, other: &mut Vec<Vec2>) {
        debug_assert_eq!(other.len(), self.pos.len());
        std::mem::swap(&mut self.pos, other);
    }

    /// Put vertex slot `v` at `p` (already wrapped): the fold guard's local undo of a move.
    pub(crate) fn move_vertex(&mut self, v: u32, p: Vec2) {
        self.pos[v as usize] = p;
    }

    /// Set the box without moving the vertices (a box shear's move has wrapped them into it).
    pub(crate) fn set_box_unchecked(&mut self, space: Option<PeriodicBox>) {
        self.space = space;
    }

    /// Put back cell slot `c`'s ring as it was before a logged topology change.
    pub(crate) fn restore_ring(&mut self, c: u32, ring: Ring) {
        self.cells[c as usize] = ring;
    }

    /// Put back vertex slot `v`'s cell list as it was before a logged topology change.
    pub(crate) fn restore_vertex_cells(&mut self, v: u32, cells: VertexCells) {
        self.vcells[v as usize] = cells;
    }

    /// Change the periodic box; with `affine`, positions follow the affine map between the boxes.
    pub fn set_box(&mut self, new: PeriodicBox, affine: bool) -> Result<()> {
        let Some(old) = self.space else {
            return Err(invalid("box", "a free mesh has no box; build a periodic mesh instead"));
        };
        if affine {
            // r = s1 a1 + s2 a2 in fractional coordinates, kept fixed.
            for p in &mut self.pos {
                let s2 = p.y / old.ly;
                let s1 = (p.x - s2 * old.tilt) / old.lx;
                *p = new.wrap(Vec2::new(s1 * new.lx + s2 * new.tilt, s2 * new.ly));
            }
        } else {
            for p in &mut self.pos {
                *p = new.wrap(*p);
            }
        }
        self.space = Some(new);
        Ok(())
    }

    /// Vector from vertex slot `a` to `b` (minimum image if periodic).
    #[inline]
    #[must_use]
    pub fn delta(&self, a: usize, b: usize) -> Vec2 {
        match &self.space {
            None => Plane.delta(self.pos[a], self.pos[b]),
            Some(bx) => bx.delta(self.pos[a], self.pos[b]),
        }
    }

    /// Vector from point `p` to vertex slot `v` (minimum image if periodic).
    #[inline]
    #[must_use]
    pub fn delta_to(&self, p: Vec2, v: usize) -> Vec2 {
        match &self.space {
            None => Plane.delta(p, self.pos[v]),
            Some(bx) => bx.delta(p, self.pos[v]),
        }
    }

    /// Wrap a position into the space.
    #[inline]
    #[must_use]
    pub fn wrap(&self, p: Vec2) -> Vec2 {
        self.space.map_or(p, |b| b.wrap(p))
    }

    /// Positions of cell `c`'s ring, unwrapped so consecutive vertices are minimum images,
    /// starting at the stored position of its first vertex.
    #[must_use]
    pub fn ring_positions(&self, c: usize) -> Vec<Vec2> {
        let ring = &self.cells[c];
        let mut out = Vec::with_capacity(ring.len());
        let mut r = self.pos[ring[0] as usize];
        out.push(r);
        for w in ring.windows(2) {
            r += self.delta(w[0] as usize, w[1] as usize);
            out.push(r);
        }
        out
    }

    /// Whether cell `c`'s ring closes: unwrapped by minimum images it returns to its start.
    /// Always true without a box; false when the cell spans more than half the box, so
    /// that an edge's minimum image jumps to the other side (its area is then wrong).
    #[must_use]
    pub fn ring_closes(&self, c: usize) -> bool {
        let ring = &self.cells[c];
        let r = self.ring_positions(c);
        let n = ring.len();
        self.space.is_none() || (r[n - 1] + self.delta(ring[n - 1] as usize, ring[0] as usize) - r[0]).norm() < 1e-9
    }

    /// Signed area of cell `c` (positive when counter-clockwise).
    #[must_use]
    pub fn signed_area(&self, c: usize) -> f64 {
        signed_area(&self.ring_positions(c))
    }

    /// Perimeter of cell `c`.
    #[must_use]
    pub fn perimeter(&self, c: usize) -> f64 {
        let ring = &self.cells[c];
        let n = ring.len();
        (0..n).map(|i| self.delta(ring[i] as usize, ring[(i + 1) % n] as usize).norm()).sum()
    }

    /// Area centroid of cell `c` (wrapped into the box if periodic).
    #[must_use]
    pub fn centroid(&self, c: usize) -> Vec2 {
        let r = self.ring_positions(c);
        let n = r.len();
        let (mut a, mut m) = (0.0, Vec2::zeros());
        for i in 0..n {
            let (p, q) = (r[i] - r[0], r[(i + 1) % n] - r[0]);
            let w = p.perp(&q);
            a += w;
            m += (p + q) * w;
        }
        self.wrap(r[0] + m / (3.0 * a))
    }

    /// Slot of the cell whose ring contains the directed edge `a → b`, if any.
    #[must_use]
    pub fn cell_with_directed_edge(&self, a: u32, b: u32) -> Option<u32> {
        self.vcells[a as usize].iter().copied().find(|&c| {
            let ring = &self.cells[c as usize];
            let n = ring.len();
            ring.iter().enumerate().any(|(i, &v)| v == a && ring[(i + 1) % n] == b)
        })
    }

    /// Undirected edges `(a, b)` with `a < b` (slots), each once, in a fixed order.
    #[must_use]
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut e: Vec<(u32, u32)> = self
            .cells
            .iter()
            .flat_map(|ring| (0..ring.len()).map(move |i| (ring[i], ring[(i + 1) % ring.len()])))
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        e.sort_unstable();
        e.dedup();
        e
    }

    /// A fingerprint of the state's bits: FNV-1a over every position's bit pattern and vertex
    /// id (by slot) and every cell ring. Equal fingerprints mean bitwise-equal runs (for checks
    /// of determinism across threads, restarts and optimisations of the step).
    #[must_use]
    pub fn fingerprint(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
            }
        };
        for (p, &id) in self.pos.iter().zip(&self.vertex_ids) {
            eat(p.x.to_bits());
            eat(p.y.to_bits());
            eat(id);
        }
        for ring in &self.cells {
            ring.iter().for_each(|&v| eat(u64::from(v)));
        }
        h
    }

    /// Neighbouring vertex slots of `v`, sorted.
    #[must_use]
    pub fn neighbours(&self, v: u32) -> SmallVec<[u32; 8]> {
        let mut out = SmallVec::new();
        for &c in &self.vcells[v as usize] {
            let ring = &self.cells[c as usize];
            let n = ring.len();
            if let Some(i) = ring.iter().position(|&x| x == v) {
                out.push(ring[(i + 1) % n]);
                out.push(ring[(i + n - 1) % n]);
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn honeycomb_counts_areas_and_perimeters() {
        let m = Mesh::hexagonal(5, 4, false).unwrap();
        assert_eq!(m.n_cells(), 20);
        let s = (2.0 / (3.0 * 3f64.sqrt())).sqrt();
        for c in 0..m.n_cells() {
            assert!((m.signed_area(c) - 1.0).abs() < 1e-12);
            assert!((m.perimeter(c) - 6.0 * s).abs() < 1e-12);
        }
        // V − E + F = 1 for a disc; (2nx+1)(ny+1)+... vertices: check via the validator.
        assert!(m.validate().is_ok());
        let p = Mesh::hexagonal(4, 6, true).unwrap();
        assert_eq!(p.n_vertices(), 2 * 24);
        assert!((p.periodic_box().unwrap().area() - 24.0).abs() < 1e-9);
        for c in 0..p.n_cells() {
            assert!((p.signed_area(c) - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn square_and_centroid_by_hand() {
        let pos = vec![Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(2.0, 1.0), Vec2::new(0.0, 1.0), Vec2::new(3.0, 0.5)];
        let m = Mesh::from_parts(pos, vec![vec![0, 1, 2, 3], vec![1, 4, 2]], None).unwrap();
        assert_eq!(m.signed_area(0), 2.0);
        assert!((m.perimeter(0) - 6.0).abs() < 1e-15);
        assert!((m.centroid(0) - Vec2::new(1.0, 0.5)).norm() < 1e-15);
        assert!((m.signed_area(1) - 0.5).abs() < 1e-15);
        assert!((m.perimeter(1) - (1.0 + 2.0 * 1.25f64.sqrt())).abs() < 1e-14);
        assert!((m.centroid(1) - Vec2::new(7.0 / 3.0, 0.5)).norm() < 1e-14);
    }

    #[test]
    fn bad_input_is_rejected_with_a_reason() {
        let sq = vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)];
        let e = Mesh::from_parts(sq.clone(), vec![vec![0, 3, 2, 1]], None).unwrap_err();
        assert!(e.to_string().contains("clockwise"), "{e}");
        let e = Mesh::from_parts(sq.clone(), vec![vec![0, 1, 7]], None).unwrap_err();
        assert!(e.to_string().contains("vertex 7"), "{e}");
        let e = Mesh::from_parts(sq.clone(), vec![vec![0, 2, 1, 3]], None).unwrap_err();
        assert!(e.to_string().contains("cells"), "{e}");
        let mut nan = sq.clone();
        nan[1].x = f64::NAN;
        assert!(Mesh::from_parts(nan, vec![vec![0, 1, 2, 3]], None).is_err());
        // Two cells overlapping.
        let pos = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(0.5, 0.5),
            Vec2::new(1.5, 0.5),
            Vec2::new(1.5, 1.5),
            Vec2::new(0.5, 1.5),
        ];
        assert!(Mesh::from_parts(pos, vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7]], None).is_err());
    }
}

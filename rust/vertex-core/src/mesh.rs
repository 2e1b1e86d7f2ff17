//! The polygon mesh: vertex positions, cells as counter-clockwise vertex rings,
//! stable ids, and the free or periodic space they live in.
//!
//! Vertices and cells are stored in slots (dense arrays); each also carries a stable id
//! that never changes and is never reused within a run, so noise and analysis can key
//! on it across topology changes.

use std::collections::HashMap;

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
    /// Build a mesh from positions and counter-clockwise cell rings, checking every invariant
    /// (see [`Mesh::validate`]). Positions in a periodic box are wrapped into it.
    pub fn from_parts(positions: Vec<Vec2>, cells: Vec<Vec<u32>>, space: Option<PeriodicBox>) -> Result<Self> {
        let nv = positions.len();
        if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(invalid("vertices", format!("vertex {i} has a non-finite position ({}, {})", p.x, p.y)));
        }
        if cells.is_empty() {
            return Err(invalid("cells", "at least one cell is needed"));
        }
        for (c, ring) in cells.iter().enumerate() {
            if ring.len() < 3 {
                return Err(invalid("cells", format!("cell {c} has {} vertices; a cell needs at least 3", ring.len())));
            }
            if ring.len() > MAX_CORNERS {
                return Err(invalid(
                    "cells",
                    format!("cell {c} has {} vertices; at most {MAX_CORNERS} are supported (split it)", ring.len()),
                ));
            }
            if let Some(&v) = ring.iter().find(|&&v| v as usize >= nv) {
                return Err(invalid("cells", format!("cell {c} refers to vertex {v}, but there are only {nv} vertices")));
            }
        }
        let pos = match space {
            Some(b) => positions.into_iter().map(|p| b.wrap(p)).collect(),
            None => positions,
        };
        let nc = cells.len();
        let mut mesh = Mesh {
            pos,
            vertex_ids: (0..nv as u64).collect(),
            cells: cells.iter().map(|r| Ring::from_slice(r)).collect(),
            cell_ids: (0..nc as u64).collect(),
            vcells: Vec::new(),
            space,
            next_vertex_id: nv as u64,
            next_cell_id: nc as u64,
        };
        mesh.rebuild_adjacency();
        if let Some(v) = mesh.vcells.iter().position(SmallVec::is_empty) {
            return Err(invalid("vertices", format!("vertex {v} belongs to no cell; remove unused vertices")));
        }
        for c in 0..nc {
            if mesh.signed_area(c) <= 0.0 {
                return Err(invalid(
                    "cells",
                    format!(
                        "cell {c} is clockwise or degenerate (signed area {:.3e}); list its vertices counter-clockwise",
                        mesh.signed_area(c)
                    ),
                ));
            }
        }
        mesh.validate().map_err(|e| match e {
            Error::InvalidMesh(m) => invalid("cells", m),
            other => other,
        })?;
        Ok(mesh)
    }

    /// A regular honeycomb of `nx × ny` hexagonal cells of area 1 (pointy-top hexagons,
    /// rows offset by half a cell). Periodic meshes need `nx ≥ 3` and an even `ny ≥ 4`;
    /// the box is `(nx √3 s, 1.5 ny s)` with side `s = sqrt(2 / (3√3))`.
    pub fn hexagonal(nx: usize, ny: usize, periodic: bool) -> Result<Self> {
        if nx == 0 || ny == 0 {
            return Err(invalid("nx, ny", "need at least one cell in each direction"));
        }
        if periodic && (nx < 3 || ny < 4 || ny % 2 == 1) {
            return Err(invalid("nx, ny", format!("a periodic honeycomb needs nx ≥ 3 and an even ny ≥ 4, got ({nx}, {ny})")));
        }
        let s = (2.0 / (3.0 * 3f64.sqrt())).sqrt();
        let (ux, uy) = (0.5 * 3f64.sqrt() * s, 0.5 * s); // lattice units of corner coordinates
        let corners: [(i64, i64); 6] = [(1, 1), (0, 2), (-1, 1), (-1, -1), (0, -2), (1, -1)];
        let (mx, my) = (2 * nx as i64, 3 * ny as i64);
        let mut index: HashMap<(i64, i64), u32> = HashMap::new();
        let mut pos = Vec::new();
        let mut cells = Vec::with_capacity(nx * ny);
        for j in 0..ny as i64 {
            for i in 0..nx as i64 {
                let (cx, cy) = (2 * i + (j & 1) + 1, 3 * j + 2);
                let ring = corners
                    .iter()
                    .map(|&(dx, dy)| {
                        let (mut x, mut y) = (cx + dx, cy + dy);
                        if periodic {
                            x = x.rem_euclid(mx);
                            y = y.rem_euclid(my);
                        }
                        *index.entry((x, y)).or_insert_with(|| {
                            pos.push(Vec2::new(x as f64 * ux, y as f64 * uy));
                            (pos.len() - 1) as u32
                        })
                    })
                    .collect();
                cells.push(ring);
            }
        }
        let space = if periodic { Some(PeriodicBox::new(mx as f64 * ux, my as f64 * uy, 0.0)?) } else { None };
        Self::from_parts(pos, cells, space)
    }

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
    /// Restore stable ids (e.g. from a saved trajectory); ids must be unique.
    pub fn set_ids(&mut self, vertex_ids: Vec<u64>, cell_ids: Vec<u64>) -> Result<()> {
        if vertex_ids.len() != self.pos.len() || cell_ids.len() != self.cells.len() {
            return Err(invalid("ids", "need one id per vertex and one per cell"));
        }
        for (name, ids) in [("vertex_ids", &vertex_ids), ("cell_ids", &cell_ids)] {
            let mut s = ids.clone();
            s.sort_unstable();
            if s.windows(2).any(|w| w[0] == w[1]) {
                return Err(invalid(name, "ids must be unique"));
            }
        }
        self.next_vertex_id = vertex_ids.iter().max().map_or(0, |m| m + 1).max(self.next_vertex_id);
        self.next_cell_id = cell_ids.iter().max().map_or(0, |m| m + 1).max(self.next_cell_id);
        self.vertex_ids = vertex_ids;
        self.cell_ids = cell_ids;
        Ok(())
    }

    /// The id the next new vertex (T2) will get: above every id in use, and above every id
    /// this mesh's history handed out (ids are never reused, so it can exceed the largest id
    /// in use by more than one, e.g. after a T2 merged the highest-id vertex away).
    #[must_use]
    pub fn next_vertex_id(&self) -> u64 {
        self.next_vertex_id
    }

    /// Set the counter of new vertex ids (restoring a saved state exactly); it must exceed every
    /// vertex id in use.
    pub fn set_next_vertex_id(&mut self, next: u64) -> Result<()> {
        if let Some(&m) = self.vertex_ids.iter().max()
            && next <= m
        {
            return Err(invalid("next_vertex_id", format!("{next} does not exceed the largest vertex id in use, {m}")));
        }
        self.next_vertex_id = next;
        Ok(())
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

    /// The cell to name when the cells' areas do not add up to the box area (overlapping
    /// cells): the first whose ring does not close, else the one with the largest area.
    #[must_use]
    pub fn overlap_culprit(&self) -> usize {
        (0..self.cells.len())
            .find(|&c| !self.ring_closes(c))
            .unwrap_or_else(|| (0..self.cells.len()).max_by(|&a, &b| self.signed_area(a).total_cmp(&self.signed_area(b))).unwrap_or(0))
    }

    /// What to say about cell slot `c` when the cells overlap.
    #[must_use]
    pub fn overlap_message(&self, c: usize) -> String {
        let id = self.cell_ids[c];
        if self.ring_closes(c) {
            format!("cell {id} (area {:.4}) is the largest", self.signed_area(c))
        } else {
            format!("cell {id} spans more than half the box (its ring does not close under the minimum image); use a larger box")
        }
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

    /// Whether the edge `a → b` of a cell lies on the free boundary: no cell holds `b → a`.
    /// The one rule of what the free boundary is.
    #[must_use]
    pub fn is_free_edge(&self, a: u32, b: u32) -> bool {
        self.cell_with_directed_edge(b, a).is_none()
    }

    /// The free-boundary edges of cell slot `c` as a bit mask (bit `i`: its edge `i → i+1`; a
    /// ring has at most [`MAX_CORNERS`] = 64); 0 in a periodic box.
    #[must_use]
    pub fn free_edges_of(&self, c: usize) -> u64 {
        if self.space.is_some() {
            return 0;
        }
        let ring = &self.cells[c];
        let n = ring.len();
        (0..n.min(64)).filter(|&i| self.is_free_edge(ring[i], ring[(i + 1) % n])).fold(0, |mask, i| mask | 1 << i)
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

    /// Check every invariant; the first violation is returned with the ids involved.
    ///
    /// - each cell has ≥ 3 distinct vertices, is counter-clockwise and simple;
    /// - each directed edge is in at most one cell, so each edge is in at most two cells;
    /// - every vertex is in a cell and its cells form one fan (a manifold vertex);
    /// - Euler characteristic `V − E + F` is 0 on the torus, and on a free mesh equals the
    ///   number of boundary loops (each connected piece a disc);
    /// - no overlaps: cell areas sum to the box area (periodic) or to the area enclosed by the
    ///   boundary, and the boundary does not cross itself (free).
    pub fn validate(&self) -> Result<()> {
        let nv = self.pos.len();
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for (c, ring) in self.cells.iter().enumerate() {
            let id = self.cell_ids[c];
            let n = ring.len();
            if !(3..=MAX_CORNERS).contains(&n) {
                return Err(mesh_err(format!("cell {id} has {n} vertices (3 to {MAX_CORNERS} are allowed)")));
            }
            let mut sorted = ring.clone();
            sorted.sort_unstable();
            if sorted.windows(2).any(|w| w[0] == w[1]) {
                return Err(mesh_err(format!("cell {id} repeats a vertex")));
            }
            if let Some(&v) = ring.iter().find(|&&v| v as usize >= nv) {
                return Err(mesh_err(format!("cell {id} refers to missing vertex slot {v}")));
            }
            let r = self.ring_positions(c);
            if signed_area(&r) <= 0.0 {
                return Err(mesh_err(format!("cell {id} is inverted (signed area {:.3e})", signed_area(&r))));
            }
            if !is_simple(&r) {
                return Err(mesh_err(format!("cell {id} crosses itself")));
            }
            for i in 0..n {
                if let Some(other) = directed.insert((ring[i], ring[(i + 1) % n]), c as u32) {
                    return Err(mesh_err(format!(
                        "edge ({}, {}) has the same orientation in cells {} and {id}",
                        self.vertex_ids[ring[i] as usize],
                        self.vertex_ids[ring[(i + 1) % n] as usize],
                        self.cell_ids[other as usize]
                    )));
                }
            }
        }
        // Adjacency lists agree with the rings.
        let mut vc = vec![VertexCells::new(); nv];
        for (c, ring) in self.cells.iter().enumerate() {
            for &v in ring {
                vc[v as usize].push(c as u32);
            }
        }
        if vc != self.vcells {
            return Err(mesh_err("vertex-to-cell adjacency is stale".into()));
        }
        // Boundary edges: directed edges without their reverse.
        let boundary: Vec<(u32, u32)> = directed.keys().copied().filter(|&(a, b)| !directed.contains_key(&(b, a))).collect();
        let mut bdeg = vec![0u32; nv];
        let mut edeg = vec![0u32; nv];
        for &(a, b) in directed.keys() {
            if a < b || !directed.contains_key(&(b, a)) {
                edeg[a as usize] += 1;
                edeg[b as usize] += 1;
            }
        }
        for &(a, b) in &boundary {
            bdeg[a as usize] += 1;
            bdeg[b as usize] += 1;
        }
        for v in 0..nv {
            let id = self.vertex_ids[v];
            let (k, e, bd) = (vc[v].len() as u32, edeg[v], bdeg[v]);
            if k == 0 {
                return Err(mesh_err(format!("vertex {id} belongs to no cell")));
            }
            let fan = (bd == 0 && e == k) || (bd == 2 && e == k + 1);
            if !fan {
                return Err(mesh_err(format!("vertex {id} is not manifold ({k} cells, {e} edges, {bd} boundary edges)")));
            }
        }
        let n_edges = directed.len() - (directed.len() - boundary.len()) / 2;
        let chi = nv as i64 - n_edges as i64 + self.cells.len() as i64;
        let total_area: f64 = (0..self.cells.len()).map(|c| self.signed_area(c)).sum();
        match self.space {
            Some(b) => {
                if !boundary.is_empty() {
                    return Err(mesh_err(format!("periodic mesh has {} boundary edges", boundary.len())));
                }
                if chi != 0 {
                    return Err(mesh_err(format!("Euler characteristic V − E + F = {chi}, expected 0 on the torus")));
                }
                if (total_area - b.area()).abs() > 1e-8 * b.area() {
                    let culprit = self.overlap_message(self.overlap_culprit());
                    return Err(mesh_err(format!("cell areas sum to {total_area}, box area is {}: cells overlap ({culprit})", b.area())));
                }
            }
            None => self.validate_free_boundary(&boundary, chi, total_area)?,
        }
        Ok(())
    }

    fn validate_free_boundary(&self, boundary: &[(u32, u32)], chi: i64, total_area: f64) -> Result<()> {
        let next: HashMap<u32, u32> = boundary.iter().copied().collect();
        let mut seen: HashMap<u32, bool> = HashMap::new();
        let mut loops = 0i64;
        let mut enclosed = 0.0;
        let mut starts: Vec<u32> = next.keys().copied().collect();
        starts.sort_unstable();
        for s in starts {
            if seen.contains_key(&s) {
                continue;
            }
            loops += 1;
            let mut ring = Vec::new();
            let mut v = s;
            loop {
                seen.insert(v, true);
                ring.push(self.pos[v as usize]);
                v = next[&v];
                if v == s {
                    break;
                }
            }
            enclosed += signed_area(&ring);
        }
        if chi != loops {
            return Err(mesh_err(format!("Euler characteristic V − E + F = {chi} with {loops} boundary loops: the tissue has a hole")));
        }
        if (total_area - enclosed).abs() > 1e-8 * enclosed.abs().max(1.0) {
            let culprit = self.overlap_message(self.overlap_culprit());
            return Err(mesh_err(format!("cell areas sum to {total_area}, the boundary encloses {enclosed}: cells overlap ({culprit})")));
        }
        if let Some((p, q)) = crossing_edges(&self.pos, boundary) {
            let id = |v: u32| self.vertex_ids[v as usize];
            return Err(mesh_err(format!("the boundary crosses itself: edges ({}, {}) and ({}, {})", id(p.0), id(p.1), id(q.0), id(q.1))));
        }
        Ok(())
    }

    /// Boundary loops of a free mesh as vertex slots, each traversed with the tissue on the
    /// left (counter-clockwise for the outer boundary), each starting at its smallest slot.
    #[must_use]
    pub fn boundary_loops(&self) -> Vec<Vec<u32>> {
        let on_boundary: Vec<bool> = (0..self.pos.len() as u32).map(|v| self.is_boundary_vertex(v)).collect();
        self.boundary_loops_from(&on_boundary)
    }

    /// [`Mesh::boundary_loops`] given which vertices are on the boundary: the successor of a
    /// boundary vertex `u` is the neighbour `v` with `u → v` in a cell and `v → u` in none.
    #[must_use]
    pub fn boundary_loops_from(&self, on_boundary: &[bool]) -> Vec<Vec<u32>> {
        let successor = |u: u32| -> Option<u32> {
            self.vcells[u as usize].iter().find_map(|&c| {
                let ring = &self.cells[c as usize];
                let i = ring.iter().position(|&x| x == u)?;
                let v = ring[(i + 1) % ring.len()];
                self.is_free_edge(u, v).then_some(v)
            })
        };
        let mut seen = vec![false; on_boundary.len()];
        let mut loops = Vec::new();
        for s in (0..on_boundary.len() as u32).filter(|&v| on_boundary[v as usize]) {
            if seen[s as usize] {
                continue;
            }
            let mut lp = Vec::new();
            let mut v = s;
            while !seen[v as usize] {
                seen[v as usize] = true;
                lp.push(v);
                match successor(v) {
                    Some(n) => v = n,
                    None => break,
                }
            }
            loops.push(lp);
        }
        loops
    }

    /// Whether vertex slot `v` lies on the free boundary.
    #[must_use]
    pub fn is_boundary_vertex(&self, v: u32) -> bool {
        let nbrs = self.neighbours(v);
        nbrs.len() > self.vcells[v as usize].len()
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

/// The first pair of segments `(a, b)` (vertex slots into `pos`, open plane) that cross without
/// sharing an end point, found with a uniform grid of cell size twice the longest segment, so
/// the cost stays near-linear in the number of segments.
#[must_use]
pub fn crossing_edges(pos: &[Vec2], segments: &[(u32, u32)]) -> Option<((u32, u32), (u32, u32))> {
    crossing_edges_where(pos, segments, |_, _| true)
}

/// [`crossing_edges`] among the pairs of segments (by index) that `counts` accepts.
pub fn crossing_edges_where(
    pos: &[Vec2],
    segments: &[(u32, u32)],
    counts: impl Fn(usize, usize) -> bool,
) -> Option<((u32, u32), (u32, u32))> {
    let h = segments.iter().map(|&(a, b)| (pos[b as usize] - pos[a as usize]).norm()).fold(0.0, f64::max).max(1e-9) * 2.0;
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (k, &(a, b)) in segments.iter().enumerate() {
        let (p, q) = (pos[a as usize], pos[b as usize]);
        let (lo, hi) = (p.inf(&q) / h, p.sup(&q) / h);
        for gx in (lo.x.floor() as i64)..=(hi.x.floor() as i64) {
            for gy in (lo.y.floor() as i64)..=(hi.y.floor() as i64) {
                grid.entry((gx, gy)).or_default().push(k);
            }
        }
    }
    let mut keys: Vec<&(i64, i64)> = grid.keys().collect();
    keys.sort_unstable();
    for key in keys {
        let bucket = &grid[key];
        for (x, &i) in bucket.iter().enumerate() {
            for &j in &bucket[x + 1..] {
                let (p, q) = (segments[i], segments[j]);
                if p.0 == q.0 || p.0 == q.1 || p.1 == q.0 || p.1 == q.1 {
                    continue;
                }
                if segments_intersect(pos[p.0 as usize], pos[p.1 as usize], pos[q.0 as usize], pos[q.1 as usize]) && counts(i, j) {
                    return Some((p, q));
                }
            }
        }
    }
    None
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

//! The compiled flat arrays of the hot loop (padded rings, corner lists, noise amplitudes,
//! boundary masks, per-integrator buffers, the parts of the fused move): built from the mesh
//! and the drivers, patched in place after T1s, rebuilt after anything that shifts slots.
//! Touches only the kernel; reads the mesh.

use std::collections::HashMap;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use smallvec::SmallVec;

use crate::geometry::Vec2;
use crate::motility::{Field, Frame};

use super::Simulation;
use super::config::Integrator;
use super::crossing;
use super::driving::{PulsedShearForce, ShearState};
use super::parallel::Part;
use super::scan::CellScan;

/// Compiled flat arrays for the hot loop, rebuilt after each topology change.
#[derive(Debug, Default)]
pub(super) struct Kernel {
    /// Cell rings, padded: cell `c` owns `cell_off[c]..cell_off[c+1]`, of which the first
    /// `cell_len[c]` are used, so a T1 can grow or shrink a ring in place.
    pub(super) cell_off: Vec<usize>,
    pub(super) cell_len: Vec<u32>,
    pub(super) cell_vtx: Vec<u32>,
    /// Corner indices of each vertex, padded the same way, in ascending cell order (the
    /// summation order of the force gather, identical after a full or a partial rebuild).
    pub(super) vtx_off: Vec<usize>,
    pub(super) vtx_len: Vec<u32>,
    pub(super) vtx_corner: Vec<u32>,
    /// Whether each vertex is on the free boundary.
    pub(super) on_boundary: Vec<bool>,
    /// Free-boundary edges of each cell: bit `i` for its edge `i → i+1` (rings ≤ 64).
    pub(super) cell_bnd: Vec<u64>,
    pub(super) corner: Vec<Vec2>,
    pub(super) chunks: Vec<(usize, usize)>,
    /// The fused move's scan of each chunk, kept from step to step for its allocations.
    pub(super) chunk_scans: Vec<Mutex<CellScan>>,
    /// Noise amplitude sqrt(2 M dt / η) per vertex (empty: no noise, or lab frame).
    pub(super) amp: Vec<f64>,
    pub(super) clamped: Vec<bool>,
    pub(super) external: Vec<Vec2>,
    pub(super) force1: Vec<Vec2>,
    pub(super) predictor: Vec<Vec2>,
    /// Whether `corner` holds the forces at the current positions.
    pub(super) fresh: bool,
    /// Free-boundary loops (vertex slots, interior on the left).
    pub(super) boundary_loops: Vec<Vec<u32>>,
    /// Reference positions of clamped vertices under a clamped shear (by slot).
    pub(super) clamp_ref: Vec<Vec2>,
    /// Slot of each vertex id at the last full rebuild.
    pub(super) slot_of: SlotIndex,
    /// Motility of each cell slot (material frame) and the cell ids it was built for.
    pub(super) cell_m: Vec<f64>,
    pub(super) cell_m_ids: Vec<u64>,
    pub(super) trial: Vec<Vec2>,
    /// Work arrays of the implicit integrator.
    pub(super) implicit: super::integrate::implicit::Work,
    /// The fused Euler pass (see [`Part`]): one part per worker thread; the local index of each
    /// ring corner's vertex (same layout as `cell_vtx`: below the part's own vertex count an own
    /// vertex, else a halo entry); the vertices whose cells span parts (every halo entry), their
    /// index there per slot (`u32::MAX`: none) and their forces, gathered before the parallel
    /// region (each part then overwrites only its own cells' corner forces).
    pub(super) parts: Vec<Part>,
    pub(super) cell_loc: Vec<u32>,
    pub(super) seam: Vec<u32>,
    pub(super) seam_idx: Vec<u32>,
    pub(super) seam_force: Vec<Vec2>,
    /// Set to release the jobs that keep the other workers awake between fused moves; how
    /// many to start (none on one thread, or with more threads than cores).
    pub(super) warm: Option<Arc<AtomicBool>>,
    pub(super) warm_jobs: usize,
    /// Wall seconds inside parallel regions, if the step timers are on (see `StepTimes`).
    pub(super) region_seconds: Option<f64>,
}

/// The slot of each vertex id: a table by id while the ids are dense (as a mesh hands them
/// out: 4 bytes per id), else a map (ids set by the caller, e.g. restored from a file).
#[derive(Debug, Default)]
pub(super) enum SlotIndex {
    #[default]
    Empty,
    Dense(Vec<u32>),
    Sparse(HashMap<u64, u32>),
}

impl SlotIndex {
    pub(super) fn new(ids: &[u64], next_id: u64) -> Self {
        if next_id <= 4 * ids.len() as u64 + 64 {
            let mut table = vec![u32::MAX; next_id as usize];
            for (s, &id) in ids.iter().enumerate() {
                if let Some(t) = table.get_mut(id as usize) {
                    *t = s as u32; // every id is below the mesh's next id
                }
            }
            Self::Dense(table)
        } else {
            Self::Sparse(ids.iter().enumerate().map(|(s, &id)| (id, s as u32)).collect())
        }
    }

    pub(super) fn get(&self, id: u64) -> Option<u32> {
        match self {
            Self::Empty => None,
            Self::Dense(table) => table.get(usize::try_from(id).ok()?).copied().filter(|&s| s != u32::MAX),
            Self::Sparse(map) => map.get(&id).copied(),
        }
    }
}

/// Cells per chunk of a cell pass: the unit of its parallel work and of its area sum's grouping
/// (the same for any number of threads). Small, so the threads of a fused move finish within
/// a few µs of each other (a chunk of a tissue of hexagon-like cells is about 3 µs of work).
pub(super) const CELL_CHUNK: usize = 64;
/// Fewest cells of a part of the fused Euler pass (see [`Part`]).
pub(super) const MIN_PART_CELLS: usize = 512;
/// Spare ring slots per cell and corner slots per vertex, for in-place T1 updates.
pub(super) const CELL_SLACK: usize = 3;
pub(super) const VERTEX_SLACK: usize = 2;
pub(super) const VERTEX_CHUNK: usize = 512;

impl Simulation {
    /// Update the kernel in place for cells whose rings changed in a T1: their padded rings,
    /// and the corner lists, noise amplitudes and boundary flags of their vertices. `false`
    /// if a ring or a list outgrew its padding (then the caller rebuilds everything).
    pub(super) fn patch(&mut self, cells: &[u32]) -> bool {
        let m = &self.mesh;
        let k = &mut self.kernel;
        for &c in cells {
            let (c, ring) = (c as usize, &m.cells()[c as usize]);
            let start = k.cell_off[c];
            if ring.len() > k.cell_off[c + 1] - start {
                return false;
            }
            // The corners the ring had, with their local indices (a T1 adds or drops one), so
            // that only a new corner searches a halo (none on one part).
            let old_len = if k.parts.len() > 1 { k.cell_len[c] as usize } else { 0 };
            let old: SmallVec<[(u32, u32); 16]> = (start..start + old_len).map(|i| (k.cell_vtx[i], k.cell_loc[i])).collect();
            k.cell_vtx[start..start + ring.len()].copy_from_slice(ring);
            k.cell_len[c] = ring.len() as u32;
            k.cell_bnd[c] = m.free_edges_of(c);
            locate_ring_reusing(k, c, &old);
        }
        let mut verts: Vec<u32> = cells.iter().flat_map(|&c| m.cells()[c as usize].iter().copied()).collect();
        verts.sort_unstable();
        verts.dedup();
        let scale = 2.0 * self.cfg.dt / self.cfg.eta;
        for &v in &verts {
            let v = v as usize;
            let cs = m.vertex_cells(v);
            let start = k.vtx_off[v];
            if cs.len() > k.vtx_off[v + 1] - start {
                return false;
            }
            for (j, &c) in cs.iter().enumerate() {
                let i = m.cells()[c as usize].iter().position(|&x| x as usize == v).expect("vertex in its cell");
                k.vtx_corner[start + j] = (k.cell_off[c as usize] + i) as u32;
            }
            k.vtx_len[v] = cs.len() as u32;
            if !k.amp.is_empty() && self.cfg.frame == Frame::Material {
                k.amp[v] = (scale * cs.iter().map(|&c| k.cell_m[c as usize]).sum::<f64>() / cs.len() as f64).sqrt();
            }
            if !k.on_boundary.is_empty() {
                k.on_boundary[v] = m.is_boundary_vertex(v as u32);
            }
        }
        if !k.on_boundary.is_empty() {
            k.boundary_loops = m.boundary_loops_from(&k.on_boundary);
        }
        // Drop stale halo entries once they have doubled a halo (T1s add entries, none leave).
        if k.parts.iter().any(|p| p.halo.len() > 2 * p.halo_built + 64) {
            let n = k.parts.len();
            build_parts(k, m.n_cells(), m.n_vertices(), n);
        }
        true
    }

    pub(super) fn compile(&mut self) {
        let m = &self.mesh;
        let k = &mut self.kernel;
        k.cell_off.clear();
        k.cell_vtx.clear();
        k.cell_off.push(0);
        for ring in m.cells() {
            k.cell_vtx.extend_from_slice(ring);
            k.cell_vtx.extend(std::iter::repeat_n(u32::MAX, CELL_SLACK));
            k.cell_off.push(k.cell_vtx.len());
        }
        k.cell_len = m.cells().iter().map(|r| r.len() as u32).collect();
        k.cell_bnd = (0..m.n_cells()).map(|c| m.free_edges_of(c)).collect();
        let nv = m.n_vertices();
        k.vtx_off.clear();
        k.vtx_off.push(0);
        for v in 0..nv {
            k.vtx_off.push(k.vtx_off[v] + m.vertex_cells(v).len() + VERTEX_SLACK);
        }
        k.vtx_corner = vec![u32::MAX; k.vtx_off[nv]];
        k.vtx_len = vec![0; nv];
        for (c, ring) in m.cells().iter().enumerate() {
            for (i, &v) in ring.iter().enumerate() {
                let v = v as usize;
                k.vtx_corner[k.vtx_off[v] + k.vtx_len[v] as usize] = (k.cell_off[c] + i) as u32;
                k.vtx_len[v] += 1;
            }
        }
        k.corner = vec![Vec2::zeros(); k.cell_vtx.len()];
        k.chunks = (0..m.n_cells()).step_by(CELL_CHUNK).map(|s| (s, (s + CELL_CHUNK).min(m.n_cells()))).collect();
        k.chunk_scans.resize_with(k.chunks.len(), Mutex::default);
        k.slot_of = SlotIndex::new(m.vertex_ids(), m.next_vertex_id());
        k.on_boundary = if m.periodic_box().is_none() { (0..nv as u32).map(|v| m.is_boundary_vertex(v)).collect() } else { Vec::new() };
        k.boundary_loops = m.boundary_loops_from(&k.on_boundary);
        let noise = !self.cfg.motility.is_zero();
        k.amp = if noise && self.cfg.frame == Frame::Material {
            // Per-slot cell motilities; only T2 (or a restore) changes the cells.
            if k.cell_m.len() != m.n_cells() || k.cell_m_ids.as_slice() != m.cell_ids() {
                k.cell_m = m.cell_ids().iter().map(|id| self.cell_motility.get(id).copied().unwrap_or(0.0)).collect();
                k.cell_m_ids = m.cell_ids().to_vec();
            }
            let scale = 2.0 * self.cfg.dt / self.cfg.eta;
            (0..nv)
                .map(|v| {
                    let cs = m.vertex_cells(v);
                    let mean = cs.iter().map(|&c| k.cell_m[c as usize]).sum::<f64>() / cs.len() as f64;
                    (scale * mean).sqrt()
                })
                .collect()
        } else if let (true, Field::Uniform(m)) = (noise, &self.cfg.motility) {
            // Lab frame, uniform field: the same amplitude everywhere (as the look-up gives).
            vec![(2.0 * m * self.cfg.dt / self.cfg.eta).sqrt(); nv]
        } else {
            Vec::new()
        };
        k.clamp_ref = match &self.shear {
            Some(ShearState { reference, .. }) if !reference.is_empty() => {
                m.vertex_ids().iter().zip(m.positions()).map(|(id, p)| reference.get(id).copied().unwrap_or(*p)).collect()
            }
            _ => Vec::new(),
        };
        k.clamped = if self.clamped.is_empty() { Vec::new() } else { m.vertex_ids().iter().map(|id| self.clamped.contains(id)).collect() };
        k.external = if self.external.is_empty() {
            Vec::new()
        } else {
            m.vertex_ids().iter().map(|id| self.external.get(id).copied().unwrap_or_else(Vec2::zeros)).collect()
        };
        k.fresh = false;
        // Only Heun's two stages need these.
        let heun = self.cfg.integrator == Integrator::Heun;
        for buf in [&mut k.force1, &mut k.predictor] {
            buf.clear();
            buf.resize(if heun { nv } else { 0 }, Vec2::zeros());
        }
        // `trial` keeps the positions before the last move (the fold guard reads them);
        // only its length follows the mesh.
        k.trial.resize(nv, Vec2::zeros());
        // A part per thread, of at least MIN_PART_CELLS cells: a smaller tissue's step is too
        // short to pay for the hand-offs (100 cells ran 0.6x as fast on two threads as on one).
        // The crossing detector tests the edges within DELTA_SIGMAS · s_max of the threshold,
        // s_max² = 2 · 2 M_max dt / η the largest per-component variance of an edge vector.
        self.t1_flag = self.cfg.t1_length;
        if self.cfg.t1_crossing && self.cfg.t1_length > 0.0 {
            let m_max = match &self.cfg.motility {
                Field::Uniform(m) => *m,
                _ => k.cell_m.iter().fold(0.0, |a: f64, &b| a.max(b)),
            };
            self.t1_flag += crossing::DELTA_SIGMAS * (4.0 * m_max * self.cfg.dt / self.cfg.eta).sqrt();
        }
        let threads = self.pool.as_ref().map_or(1, |p| p.current_num_threads());
        let n_parts = threads.clamp(1, (m.n_cells() / MIN_PART_CELLS).max(1));
        build_parts(k, m.n_cells(), nv, n_parts);
    }

    /// Slot of a vertex id: by the id map built at the last full rebuild, checked, else a search.
    pub(super) fn slot_of(&self, id: u64) -> Option<u32> {
        let ids = self.mesh.vertex_ids();
        match self.kernel.slot_of.get(id) {
            Some(s) if ids.get(s as usize) == Some(&id) => Some(s),
            _ => ids.iter().position(|&x| x == id).map(|s| s as u32),
        }
    }
}

/// Split cells and vertex slots into `n` consecutive ranges ([`Part`]s) and locate every ring
/// corner in its part's positions (own vertices first, then the halo).
pub(super) fn build_parts(k: &mut Kernel, nc: usize, nv: usize, n: usize) {
    k.parts = (0..n)
        .map(|p| Part {
            // Whole chunks of CELL_CHUNK cells, so the scans (area sums) group as in `cell_pass`.
            cells: (chunk_start(p * nc / n, nc), chunk_start((p + 1) * nc / n, nc)),
            verts: (p * nv / n, (p + 1) * nv / n),
            halo: Vec::new(),
            halo_pos: Vec::new(),
            halo_built: 0,
        })
        .collect();
    k.cell_loc = vec![u32::MAX; k.cell_vtx.len()];
    k.seam.clear();
    k.seam_idx = vec![u32::MAX; nv];
    for c in 0..nc {
        locate_ring(k, c);
    }
    for part in &mut k.parts {
        part.halo_built = part.halo.len();
    }
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    k.warm_jobs = if n > 1 && n <= cores { n - 1 } else { 0 };
}

/// The start of the chunk of CELL_CHUNK cells nearest to cell `c` (at most `nc`).
pub(super) fn chunk_start(c: usize, nc: usize) -> usize {
    if c >= nc { nc } else { ((c + CELL_CHUNK / 2) / CELL_CHUNK * CELL_CHUNK).min(nc) }
}

/// Local indices of cell `c`'s ring corners in its part's positions; vertices new to the part
/// join its halo and the seam (both only grow until the next full rebuild).
pub(super) fn locate_ring(k: &mut Kernel, c: usize) {
    locate_ring_reusing(k, c, &[]);
}

/// [`locate_ring`], taking the local index of a corner vertex found in `known` (vertex, local
/// index pairs of the same cell, located since the last rebuild of the parts) instead of
/// searching the halo: the same indices (a located vertex is in the halo once), found faster.
pub(super) fn locate_ring_reusing(k: &mut Kernel, c: usize, known: &[(u32, u32)]) {
    let Some(p) = k.parts.iter().position(|part| c >= part.cells.0 && c < part.cells.1) else { return };
    let part = &mut k.parts[p];
    let (vs, ve) = part.verts;
    let (s, n) = (k.cell_off[c], k.cell_len[c] as usize);
    for i in s..s + n {
        let v = k.cell_vtx[i] as usize;
        if let Some(&(_, loc)) = known.iter().find(|&&(x, loc)| x as usize == v && loc != u32::MAX) {
            k.cell_loc[i] = loc;
            continue;
        }
        k.cell_loc[i] = if v >= vs && v < ve {
            (v - vs) as u32
        } else {
            let h = match part.halo.iter().position(|&x| x as usize == v) {
                Some(h) => h,
                None => {
                    part.halo.push(v as u32);
                    if k.seam_idx[v] == u32::MAX {
                        k.seam_idx[v] = k.seam.len() as u32;
                        k.seam.push(v as u32);
                    }
                    part.halo.len() - 1
                }
            };
            (ve - vs + h) as u32
        };
    }
}

/// The per-vertex force gather over the kernel's corner forces.
#[derive(Clone, Copy)]
pub(super) struct Gather<'a> {
    pub(super) off: &'a [usize],
    pub(super) len: &'a [u32],
    pub(super) idx: &'a [u32],
    pub(super) corner: &'a [Vec2],
    pub(super) ext: &'a [Vec2],
    pub(super) body: Option<PulsedShearForce>,
}

impl<'a> Gather<'a> {
    pub(super) fn new(k: &'a Kernel, body: Option<PulsedShearForce>) -> Self {
        Self { off: &k.vtx_off, len: &k.vtx_len, idx: &k.vtx_corner, corner: &k.corner, ext: &k.external, body }
    }

    /// `Σ corner[k − base]` over the corner indices `idx` (ascending cell order).
    #[inline(always)]
    pub(super) fn sum(idx: &[u32], corner: &[Vec2], base: usize) -> Vec2 {
        let mut f = Vec2::zeros();
        for &k in idx {
            f += corner[k as usize - base];
        }
        f
    }

    /// `f` plus the external force on vertex `v` and the body force at `pos[v]`.
    #[inline(always)]
    pub(super) fn add_applied(mut f: Vec2, ext: &[Vec2], body: Option<PulsedShearForce>, pos: &[Vec2], v: usize) -> Vec2 {
        if !ext.is_empty() {
            f += ext[v];
        }
        if let Some(b) = body {
            f.x += b.f0 * (b.k0 * pos[v].y + b.phase).sin();
        }
        f
    }

    /// `F_v = Σ corner forces (ascending cell order) + external + body force at `pos[v]`.
    #[inline(always)] // once per vertex and step
    pub(super) fn force(&self, pos: &[Vec2], v: usize) -> Vec2 {
        let s = self.off[v];
        let f = Self::sum(&self.idx[s..s + self.len[v] as usize], self.corner, 0);
        Self::add_applied(f, self.ext, self.body, pos, v)
    }
}

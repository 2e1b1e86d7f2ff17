//! The cell pass: for each cell, its ring unwrapped, its geometry and corner forces (the
//! model's terms over one shared pass), and the flags of a [`CellScan`]: an inverted cell,
//! short edges (T1 candidates), small triangles (T2), folded edges and self-crossings.
//! Writes only corner forces and scans.

use rayon::prelude::*;

use crate::error::Result;
use crate::geometry::{Space, Vec2};
use crate::model::terms::{EdgeTermList, EdgeTerms};
use crate::model::{CellGeometry, Model, cell_corner_force_jvp, cell_corner_forces, corner_forces_of};

use super::Simulation;
use super::guard::{check_simple, folded_edges};
use super::kernel::Kernel;

/// What a cell pass found (cell and vertex slots).
#[derive(Debug, Default)]
pub(super) struct CellScan {
    pub(super) inverted: Option<(usize, f64)>,
    pub(super) t1: Vec<u32>,
    pub(super) t2: Vec<u32>,
    /// Edges that have folded over (vertex slots), in cells or along the free boundary,
    /// each with the vertices of the crossing it resolves (for the fold guard).
    pub(super) folded: Vec<(u32, u32)>,
    pub(super) fold_spans: Vec<Vec<u32>>,
    /// A cell (slot) whose ring crosses itself beyond the local folds, with the ring
    /// indices of two crossing edges: the move that made it fails.
    pub(super) crossed: Option<(usize, usize, usize)>,
    /// Sum of the cells' signed areas (whole passes only; the overlap guard of a box).
    pub(super) area_sum: f64,
}

impl CellScan {
    /// Whether it flags nothing (only its area sum counts).
    pub(super) fn is_quiet(&self) -> bool {
        self.inverted.is_none() && self.crossed.is_none() && self.t1.is_empty() && self.t2.is_empty() && self.folded.is_empty()
    }

    /// Empty again, keeping its allocations.
    pub(super) fn clear(&mut self) {
        self.inverted = None;
        self.t1.clear();
        self.t2.clear();
        self.folded.clear();
        self.fold_spans.clear();
        self.crossed = None;
        self.area_sum = 0.0;
    }
}

impl Simulation {
    /// [`Self::scan`] restricted to `cells` (sorted, distinct; the others' corner forces are
    /// still current). Many cells on two or more threads: in parallel, in groups of
    /// [`RESCAN_GROUP`] cells whose scans are merged in cell order (the same flags, in the same
    /// order, as one pass; only the area sum, which a rescan does not use, groups otherwise).
    pub(super) fn scan_cells<S: Space>(&mut self, space: S, cells: &[u32]) -> Result<CellScan> {
        if self.kernel.parts.len() > 1 && cells.len() >= MIN_PARALLEL_RESCAN {
            let scan = self.scan_cells_parallel(space, cells);
            return self.finish_scan(scan);
        }
        let (model, k, pos) = (&self.model, &mut self.kernel, self.mesh.positions());
        let mut scan = CellScan::default();
        let mut ring = Vec::with_capacity(16);
        for &c in cells {
            let c = c as usize;
            let start = k.cell_off[c];
            let vs = &k.cell_vtx[start..start + k.cell_len[c] as usize];
            scan_cell(
                k.cell_bnd[c],
                space,
                model,
                vs,
                pos,
                &mut ring,
                &mut k.corner[start..start + vs.len()],
                c,
                self.t1_flag,
                self.cfg.t2_area,
                &mut scan,
            );
        }
        self.finish_scan(scan)
    }

    /// The rescan of `cells` (sorted, distinct) on the pool's threads (see [`Self::scan_cells`]).
    fn scan_cells_parallel<S: Space>(&mut self, space: S, cells: &[u32]) -> CellScan {
        let (model, k, pos) = (&self.model, &mut self.kernel, self.mesh.positions());
        let (t1, t2) = (self.t1_flag, self.cfg.t2_area);
        // Each cell's corner forces, as disjoint slices of the kernel's.
        let mut outs: Vec<&mut [Vec2]> = Vec::with_capacity(cells.len());
        let (mut rest, mut at) = (k.corner.as_mut_slice(), 0);
        for &c in cells {
            let (s, n) = (k.cell_off[c as usize], k.cell_len[c as usize] as usize);
            let (_, tail) = std::mem::take(&mut rest).split_at_mut(s - at);
            let (mine, tail) = tail.split_at_mut(n);
            outs.push(mine);
            rest = tail;
            at = s + n;
        }
        let (cell_off, cell_len, cell_vtx, cell_bnd) = (&k.cell_off, &k.cell_len, &k.cell_vtx, &k.cell_bnd);
        if let Some(flag) = k.warm.take() {
            flag.store(true, std::sync::atomic::Ordering::Release); // the kept-awake workers take the groups
        }
        let t0 = k.region_seconds.is_some().then(std::time::Instant::now);
        let scans: Vec<CellScan> = cells
            .par_chunks(RESCAN_GROUP)
            .zip(outs.par_chunks_mut(RESCAN_GROUP))
            .map(|(group, outs)| {
                let (mut scan, mut ring) = (CellScan::default(), Vec::with_capacity(16));
                for (&c, out) in group.iter().zip(outs.iter_mut()) {
                    let c = c as usize;
                    let vs = &cell_vtx[cell_off[c]..cell_off[c] + cell_len[c] as usize];
                    scan_cell(cell_bnd[c], space, model, vs, pos, &mut ring, out, c, t1, t2, &mut scan);
                }
                scan
            })
            .collect();
        if let (Some(acc), Some(t0)) = (k.region_seconds.as_mut(), t0) {
            *acc += t0.elapsed().as_secs_f64();
        }
        if k.warm_jobs > 0 {
            k.warm = Some(super::parallel::keep_warm(k.warm_jobs));
        }
        merge_scans(&scans)
    }

    /// Cell pass at the current positions into the kernel; a divergence if a cell is inverted.
    pub(super) fn scan<S: Space>(&mut self, space: S) -> Result<CellScan> {
        let t0 = self.kernel.region_seconds.is_some().then(std::time::Instant::now);
        let scan = cell_pass(space, &self.model, &mut self.kernel, self.mesh.positions(), self.t1_flag, self.cfg.t2_area);
        if let (Some(acc), Some(t0)) = (self.kernel.region_seconds.as_mut(), t0) {
            *acc += t0.elapsed().as_secs_f64();
        }
        self.finish_scan(scan)
    }
}

/// Fewest touched cells rescanned in parallel, and the cells per group of such a rescan.
pub(super) const MIN_PARALLEL_RESCAN: usize = 48;
pub(super) const RESCAN_GROUP: usize = 16;

/// Cell pass: corner forces at `pos`, plus the scan for inverted cells and candidates.
pub(super) fn cell_pass<S: Space>(space: S, model: &Model, k: &mut Kernel, pos: &[Vec2], t1: f64, t2: f64) -> CellScan {
    let slices = chunk_slices(&k.chunks, &k.cell_off, &mut k.corner);
    let (cell_off, cell_len, cell_vtx, cell_bnd) = (&k.cell_off, &k.cell_len, &k.cell_vtx, &k.cell_bnd);
    let scans: Vec<CellScan> = k
        .chunks
        .par_iter()
        .zip(slices)
        .map(|(&(s, e), out)| {
            let mut scan = CellScan::default();
            let mut ring = Vec::with_capacity(16);
            let base = cell_off[s];
            for c in s..e {
                let vs = &cell_vtx[cell_off[c]..cell_off[c] + cell_len[c] as usize];
                let o = cell_off[c] - base;
                scan_cell(cell_bnd[c], space, model, vs, pos, &mut ring, &mut out[o..o + vs.len()], c, t1, t2, &mut scan);
            }
            scan
        })
        .collect();
    merge_scans(&scans)
}

/// One cell of the cell pass: unwrap its ring, write its corner forces to `out`, and flag
/// it in `scan` (inverted; short edge; small triangle; folded edges).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn scan_cell<S: Space>(
    bnd: u64,
    space: S,
    model: &Model,
    vs: &[u32],
    pos: &[Vec2],
    ring: &mut Vec<Vec2>,
    out: &mut [Vec2],
    c: usize,
    t1: f64,
    t2: f64,
    scan: &mut CellScan,
) {
    scan_cell_at(bnd, space, model, vs, vs, |v| pos[v as usize], ring, out, c, t1, t2, scan);
}

/// [`scan_cell`] with the corner positions `at(loc[i])` (a part's own and halo positions).
/// The usual ring sizes unwrap into a fixed array, with the loops unrolled (a loop of varying
/// length mispredicts its exit; a tissue's ring sizes vary from cell to cell).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn scan_cell_at<S: Space>(
    bnd: u64,
    space: S,
    model: &Model,
    vs: &[u32],
    loc: &[u32],
    at: impl Fn(u32) -> Vec2,
    ring: &mut Vec<Vec2>,
    out: &mut [Vec2],
    c: usize,
    t1: f64,
    t2: f64,
    scan: &mut CellScan,
) {
    match loc.len() {
        5 => scan_fixed::<S, 5>(bnd, space, model, vs, loc, &at, out, c, t1, t2, scan),
        6 => scan_fixed::<S, 6>(bnd, space, model, vs, loc, &at, out, c, t1, t2, scan),
        7 => scan_fixed::<S, 7>(bnd, space, model, vs, loc, &at, out, c, t1, t2, scan),
        _ => {
            ring.clear();
            let mut prev = at(loc[0]);
            let mut r = prev;
            ring.push(r);
            for &l in &loc[1..] {
                let next = at(l);
                r += space.delta(prev, next);
                ring.push(r);
                prev = next;
            }
            let g = cell_corner_forces(model, ring, out);
            scan_ring(bnd, model, vs, ring, g, out, c, t1, t2, scan);
        }
    }
}

/// [`scan_cell_at`] for a ring of `N` corners, unwrapped into a fixed array.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn scan_fixed<S: Space, const N: usize>(
    bnd: u64,
    space: S,
    model: &Model,
    vs: &[u32],
    loc: &[u32],
    at: &impl Fn(u32) -> Vec2,
    out: &mut [Vec2],
    c: usize,
    t1: f64,
    t2: f64,
    scan: &mut CellScan,
) {
    let r = unwrap_ring::<S, N>(space, loc, at);
    let g = corner_forces_of::<N>(model, &r, out);
    scan_ring(bnd, model, vs, &r, g, out, c, t1, t2, scan);
}

/// The ring of `N` corners `at(loc[i])` unwrapped from its first corner (`loc.len() == N`).
#[inline(always)]
pub(super) fn unwrap_ring<S: Space, const N: usize>(space: S, loc: &[u32], at: &impl Fn(u32) -> Vec2) -> [Vec2; N] {
    let mut ring = [Vec2::zeros(); N];
    let mut prev = at(loc[0]);
    ring[0] = prev;
    for i in 1..N {
        let next = at(loc[i]);
        ring[i] = ring[i - 1] + space.delta(prev, next);
        prev = next;
    }
    ring
}

/// The rest of the cell pass of one unwrapped ring, whose geometry `g` and corner forces
/// (in `out`) are computed: the edge terms of its free-boundary edges, and the flags in `scan`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn scan_ring(
    bnd: u64,
    model: &Model,
    vs: &[u32],
    ring: &[Vec2],
    g: CellGeometry,
    out: &mut [Vec2],
    c: usize,
    t1: f64,
    t2: f64,
    scan: &mut CellScan,
) {
    if bnd != 0 {
        EdgeTerms::add_forces(model, bnd, ring, out);
    }
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // also catches a NaN area
    if !(g.area > 0.0) && scan.inverted.is_none() {
        scan.inverted = Some((c, g.area));
    }
    if g.min_edge < t1 {
        scan.t1.push(c as u32);
    }
    if vs.len() == 3 && g.area < t2 {
        scan.t2.push(c as u32);
    }
    let n = vs.len();
    let folds = scan.folded.len();
    folded_edges(ring, &g, |i, first, count| {
        scan.folded.push((vs[i], vs[(i + 1) % n]));
        scan.fold_spans.push((0..count).map(|d| vs[(first + d) % n]).collect());
    });
    scan.area_sum += g.area;
    if g.maybe_not_simple && scan.folded.len() == folds {
        check_simple(ring, c, scan);
    }
}

/// The scans of consecutive cell ranges as one (in cell order).
pub(super) fn merge_scans(scans: impl IntoIterator<Item = impl std::ops::Deref<Target = CellScan>>) -> CellScan {
    let mut all = CellScan::default();
    for s in scans {
        if s.is_quiet() {
            all.area_sum += s.area_sum; // the common case
            continue;
        }
        all.inverted = all.inverted.or(s.inverted);
        all.t1.extend_from_slice(&s.t1);
        all.t2.extend_from_slice(&s.t2);
        all.folded.extend_from_slice(&s.folded);
        all.fold_spans.extend(s.fold_spans.iter().cloned());
        all.crossed = all.crossed.or(s.crossed);
        all.area_sum += s.area_sum;
    }
    all
}

/// The force derivative's cell pass: `corner_jv` gets, for every cell, the derivative of its
/// corner forces along the displacement `z` at positions `p` ([`cell_corner_force_jvp`],
/// edge terms included), in the kernel's corner layout; the caller gathers it per vertex.
pub(super) fn jvp_pass<S: Space>(space: S, model: &Model, k: &Kernel, p: &[Vec2], z: &[Vec2], corner_jv: &mut [Vec2]) {
    let slices = chunk_slices(&k.chunks, &k.cell_off, corner_jv);
    k.chunks.par_iter().zip(slices).for_each(|(&(s, e), out)| {
        let (mut ring, mut dir, mut scratch) = (Vec::with_capacity(16), Vec::with_capacity(16), Vec::with_capacity(32));
        let base = k.cell_off[s];
        for c in s..e {
            let vs = &k.cell_vtx[k.cell_off[c]..k.cell_off[c] + k.cell_len[c] as usize];
            ring.clear();
            dir.clear();
            let mut r = p[vs[0] as usize];
            ring.push(r);
            for w in vs.windows(2) {
                r += space.delta(p[w[0] as usize], p[w[1] as usize]);
                ring.push(r);
            }
            dir.extend(vs.iter().map(|&v| z[v as usize]));
            let o = k.cell_off[c] - base;
            cell_corner_force_jvp(model, k.cell_bnd[c], &ring, &dir, &mut scratch, &mut out[o..o + vs.len()]);
        }
    });
}

/// A buffer in the kernel's corner layout split into the cell chunks' parts (chunk `i` holds
/// the corners of cells `chunks[i].0..chunks[i].1`).
fn chunk_slices<'a>(chunks: &[(usize, usize)], cell_off: &[usize], buf: &'a mut [Vec2]) -> Vec<&'a mut [Vec2]> {
    let mut slices = Vec::with_capacity(chunks.len());
    let mut rest = buf;
    for &(s, e) in chunks {
        let (head, tail) = rest.split_at_mut(cell_off[e] - cell_off[s]);
        slices.push(head);
        rest = tail;
    }
    slices
}

//! The simulation: the step loop, its parallel kernel, noise keying, topology and counters.
//!
//! One step (Euler–Maruyama), in this order:
//!
//! ```text
//! for each cell (parallel):   geometry A_c, P_c; corner forces −∂U_c/∂r; flag short edges,
//!                              small triangles; stop if a cell is inverted or non-finite
//! for each vertex (parallel): F_v = Σ corner forces (fixed order) + body force
//!                              r_v += dt F_v / η + sqrt(2 M_v dt / η) ξ,  ξ ~ N(0, I) keyed by
//!                              (seed, step, vertex id); clamped vertices stay; wrap into box
//! stop if any position is non-finite (the state stays at the last valid step)
//! T1 on flagged edges still shorter than t1_length, sorted by stable vertex ids
//! T2 on flagged triangles still smaller than t2_area, sorted by stable cell id
//! step += 1
//! ```
//!
//! Heun (stochastic predictor–corrector, same noise in both stages):
//! `r* = r + dt F(r)/η + ξ`, `r' = r + dt (F(r) + F(r*)) / (2η) + ξ`.
//!
//! Leimkuhler–Matthews (Euler's move with the mean of this step's and the next step's draws):
//! `r' = r + dt F(r)/η + sqrt(2 M dt / η) (ξ_n + ξ_{n+1}) / 2`.
//!
//! Implicit (backward Euler on the deterministic part, the study's scheme, same noise):
//! `r' = r + dt F(r')/η + ξ`, solved by Newton–Krylov (see `implicit.rs`).

mod implicit;

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock, PoisonError};

use rayon::prelude::*;

use crate::error::{Error, Result, check, invalid};
use crate::geometry::{PeriodicBox, Plane, Space, Vec2, segments_intersect, star_shaped};
use crate::mesh::{Mesh, MeshCopy};
use crate::model::{CellGeometry, Model, add_boundary_tension, cell_corner_forces, corner_forces_of};
use crate::motility::{Field, Frame};
use crate::rng::{StepKey, Stream};
use crate::topology::{Rejected, apply_t1_at, apply_t2, detach_cell, locally_valid, merge_corner, star_edges_cross};

/// Time integrators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Euler–Maruyama: one force evaluation per step, strong order 1/2 (1 without noise).
    #[default]
    Euler,
    /// Stochastic Heun: two force evaluations per step, deterministic order 2.
    Heun,
    /// Leimkuhler–Matthews (the overdamped limit of BAOAB): Euler's move with the noise
    /// `(ξ_n + ξ_{n+1})/2`, the mean of this step's draw and the next step's (the counter-based
    /// generator gives the next draw without state). One force evaluation and two draws per
    /// step. Stationary (configurational) averages are second order in dt, and exact for a
    /// harmonic well, where Euler's are first order; trajectories are order 1/2 like Euler's,
    /// and successive increments are correlated, so short-time dynamics (MSD over a few steps)
    /// are not those of Euler: over `n` steps the noise sums to `ξ_0/2 + ξ_1 + … + ξ_{n−1} +
    /// ξ_n/2`, i.e. the free-vertex MSD is `4 (M/η)(t − dt/2)`. Without noise it is Euler.
    LeimkuhlerMatthews,
    /// Backward Euler on the deterministic part (Euler's noise), solved by Newton–Krylov:
    /// order 1 like Euler, stable at much larger steps; each step costs a few Newton
    /// iterations, each one force evaluation plus one force-derivative pass per GMRES
    /// iteration (see [`Counters::newton_iterations`], [`Counters::linear_iterations`]).
    Implicit,
}

impl Integrator {
    /// Parse a name (`"euler"`, `"heun"`, `"leimkuhler_matthews"`, `"implicit"`).
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "euler" => Ok(Self::Euler),
            "heun" => Ok(Self::Heun),
            "leimkuhler_matthews" => Ok(Self::LeimkuhlerMatthews),
            "implicit" => Ok(Self::Implicit),
            other => Err(invalid(
                "integrator",
                format!("unknown integrator {other:?}; choose \"euler\", \"heun\", \"leimkuhler_matthews\" or \"implicit\""),
            )),
        }
    }
}

/// A body force `f(r, t) = f0 sin(k0 y + phase) x̂ Θ(t)`, with `Θ = 1` during the first
/// `tau_on` of every period `tau_on + tau_off` after `t_start`, else 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PulsedShearForce {
    /// Amplitude (force per vertex).
    pub f0: f64,
    /// Wavenumber.
    pub k0: f64,
    /// Phase.
    pub phase: f64,
    /// Duration of each on-phase (> 0).
    pub tau_on: f64,
    /// Duration of each off-phase (≥ 0; 0 means always on).
    pub tau_off: f64,
    /// Time of the first pulse.
    pub t_start: f64,
}

impl PulsedShearForce {
    /// Checked parameters.
    pub fn new(f0: f64, k0: f64, phase: f64, tau_on: f64, tau_off: f64, t_start: f64) -> Result<Self> {
        check("f0", f0, true, "finite")?;
        check("k0", k0, true, "finite")?;
        check("phase", phase, true, "finite")?;
        check("tau_on", tau_on, tau_on > 0.0, "positive")?;
        check("tau_off", tau_off, tau_off >= 0.0, "non-negative")?;
        check("t_start", t_start, true, "finite")?;
        Ok(Self { f0, k0, phase, tau_on, tau_off, t_start })
    }

    /// `Θ(t)`.
    #[must_use]
    pub fn is_on(&self, t: f64) -> bool {
        t >= self.t_start && (t - self.t_start).rem_euclid(self.tau_on + self.tau_off) < self.tau_on
    }
}

/// How an imposed shear strain enters the tissue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShearMode {
    /// Periodic box (Lees–Edwards): the box tilt follows `ε L_y` and every free vertex
    /// streams affinely, `Δx = Δε y`, in each step.
    Box,
    /// Clamped vertices follow `x = x_ref + ε (y_ref − y0)`, `y = y_ref` (their positions
    /// when the shear was set); the other vertices respond freely.
    Clamped {
        /// Height of the shear's fixed line.
        y0: f64,
    },
}

/// An imposed simple shear `ε(t) = base + amplitude · sin(ω (t − t0))` for `t ≥ t0` (and
/// `base` before), the strain relative to the state when it is set (so `base` is a step strain,
/// applied by the first move).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearProtocol {
    /// Constant part of the strain (a step strain).
    pub base: f64,
    /// Oscillation amplitude ε0.
    pub amplitude: f64,
    /// Angular frequency ω.
    pub omega: f64,
    /// Start time of the oscillation.
    pub t0: f64,
    /// Where the strain enters.
    pub mode: ShearMode,
}

impl ShearProtocol {
    /// Checked settings.
    pub fn new(base: f64, amplitude: f64, omega: f64, t0: f64, mode: ShearMode) -> Result<Self> {
        check("base", base, true, "finite")?;
        check("amplitude", amplitude, true, "finite")?;
        check("omega", omega, omega >= 0.0, "non-negative")?;
        check("t0", t0, true, "finite")?;
        if let ShearMode::Clamped { y0 } = mode {
            check("y0", y0, true, "finite")?;
        }
        Ok(Self { base, amplitude, omega, t0, mode })
    }

    /// `ε(t)`.
    #[must_use]
    pub fn strain(&self, t: f64) -> f64 {
        self.base + if t >= self.t0 { self.amplitude * (self.omega * (t - self.t0)).sin() } else { 0.0 }
    }
}

/// An imposed shear in progress: the protocol, the strain applied so far, and the state it
/// is applied relative to.
#[derive(Debug, Clone)]
struct ShearState {
    protocol: ShearProtocol,
    /// `ε` of the protocol when it was set (the reference state's strain).
    at_set: f64,
    /// `ε` of the protocol at the end of the last move.
    applied: f64,
    /// Box tilt of the reference state (box mode).
    tilt0: f64,
    /// Clamped vertices' reference positions by id (clamped mode).
    reference: HashMap<u64, Vec2>,
}

/// Settings of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Time step (> 0).
    pub dt: f64,
    /// Friction η (> 0).
    pub eta: f64,
    /// Motility field.
    pub motility: Field,
    /// Frame of the motility field.
    pub frame: Frame,
    /// Seed of the noise.
    pub seed: u64,
    /// Edges shorter than this undergo T1 (0 disables T1).
    pub t1_length: f64,
    /// A new T1 edge gets length `t1_reset_factor · t1_length` (> 1: hysteresis).
    pub t1_reset_factor: f64,
    /// Triangles smaller than this undergo T2 (0 disables T2).
    pub t2_area: f64,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Integrator.
    pub integrator: Integrator,
    /// Newton tolerance of the implicit integrator, in (0, 1): a move is solved when
    /// `‖R‖∞ ≤ implicit_tol · (dt/η) · max(‖F(x0)‖∞, λ A0^{3/2})`, i.e. this fraction of the
    /// length an Euler step would move the fastest vertex (at least the model's force scale).
    pub implicit_tol: f64,
    /// Check every mesh invariant after every step (slow; for debugging).
    pub validate_every_step: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt: 2.5e-3,
            eta: 1.0,
            motility: Field::Uniform(0.0),
            frame: Frame::Material,
            seed: 0,
            t1_length: 0.02,
            t1_reset_factor: 1.5,
            t2_area: 0.05,
            threads: None,
            integrator: Integrator::Euler,
            implicit_tol: 1e-10,
            validate_every_step: false,
        }
    }
}

/// A topology event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// T1 on the edge between two vertices (stable ids); `boundary` if it touched the free boundary.
    T1 {
        /// Step.
        step: u64,
        /// Vertex ids.
        vertices: (u64, u64),
        /// Whether an end point was on the free boundary.
        boundary: bool,
    },
    /// A 2-fold boundary corner `removed` merged into its neighbour `into` (stable ids).
    Merge {
        /// Step.
        step: u64,
        /// Removed vertex id.
        removed: u64,
        /// Vertex it merged into.
        into: u64,
    },
    /// A cell (stable id) hanging on one vanished edge left the free boundary.
    Detach {
        /// Step.
        step: u64,
        /// Detached cell id.
        cell: u64,
    },
    /// T2 removal of a cell (stable id); its vertices merged into `new_vertex`.
    T2 {
        /// Step.
        step: u64,
        /// Removed cell id.
        cell: u64,
        /// Id of the merged vertex.
        new_vertex: u64,
    },
}

/// Event counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// T1 transitions applied.
    pub t1: u64,
    /// Folds whose T1 was refused, resolved by undoing this step's move of the vertices of
    /// the crossing and, if needed, of up to three rings around it (a hard-core guard
    /// against self-intersection).
    pub folds_reverted: u64,
    /// Of which touched the free boundary.
    pub t1_boundary: u64,
    /// T1 attempts refused (counted each step an edge is tried).
    pub t1_rejected: u64,
    /// 2-fold corners of the free boundary merged into a neighbour.
    pub merges: u64,
    /// Failed moves retaken as two half-moves (adaptive sub-steps).
    pub substeps: u64,
    /// Moves that stayed invalid down to 1/8 of a step and were rejected (the state kept
    /// as before them): a hard-core constraint against self-intersection.
    pub moves_rejected: u64,
    /// Cells that detached from the free boundary (hanging on one vanished edge).
    pub detached: u64,
    /// T2 transitions applied.
    pub t2: u64,
    /// T2 attempts refused.
    pub t2_rejected: u64,
    /// Newton iterations of the implicit integrator (each: one force evaluation, one linear
    /// solve, and one more force evaluation per line-search trial).
    pub newton_iterations: u64,
    /// Products with the Jacobian in the implicit integrator's linear solves (each: one pass
    /// of the force derivative over the cells and a gather).
    pub linear_iterations: u64,
}

/// Compiled flat arrays for the hot loop, rebuilt after each topology change.
#[derive(Debug, Default)]
struct Kernel {
    /// Cell rings, padded: cell `c` owns `cell_off[c]..cell_off[c+1]`, of which the first
    /// `cell_len[c]` are used, so a T1 can grow or shrink a ring in place.
    cell_off: Vec<usize>,
    cell_len: Vec<u32>,
    cell_vtx: Vec<u32>,
    /// Corner indices of each vertex, padded the same way, in ascending cell order (the
    /// summation order of the force gather, identical after a full or a partial rebuild).
    vtx_off: Vec<usize>,
    vtx_len: Vec<u32>,
    vtx_corner: Vec<u32>,
    /// Whether each vertex is on the free boundary.
    on_boundary: Vec<bool>,
    /// Free-boundary edges of each cell: bit `i` for its edge `i → i+1` (rings ≤ 64).
    cell_bnd: Vec<u64>,
    corner: Vec<Vec2>,
    chunks: Vec<(usize, usize)>,
    /// The fused move's scan of each chunk, kept from step to step for its allocations.
    chunk_scans: Vec<Mutex<CellScan>>,
    /// Noise amplitude sqrt(2 M dt / η) per vertex (empty: no noise, or lab frame).
    amp: Vec<f64>,
    clamped: Vec<bool>,
    external: Vec<Vec2>,
    force1: Vec<Vec2>,
    predictor: Vec<Vec2>,
    /// Whether `corner` holds the forces at the current positions.
    fresh: bool,
    /// Free-boundary loops (vertex slots, interior on the left).
    boundary_loops: Vec<Vec<u32>>,
    /// Reference positions of clamped vertices under a clamped shear (by slot).
    clamp_ref: Vec<Vec2>,
    /// Slot of each vertex id at the last full rebuild.
    slot_of: SlotIndex,
    /// Motility of each cell slot (material frame) and the cell ids it was built for.
    cell_m: Vec<f64>,
    cell_m_ids: Vec<u64>,
    trial: Vec<Vec2>,
    /// Work arrays of the implicit integrator.
    implicit: implicit::Work,
    /// The fused Euler pass (see [`Part`]): one part per worker thread; the local index of each
    /// ring corner's vertex (same layout as `cell_vtx`: below the part's own vertex count an own
    /// vertex, else a halo entry); the vertices whose cells span parts (every halo entry), their
    /// index there per slot (`u32::MAX`: none) and their forces, gathered before the parallel
    /// region (each part then overwrites only its own cells' corner forces).
    parts: Vec<Part>,
    cell_loc: Vec<u32>,
    seam: Vec<u32>,
    seam_idx: Vec<u32>,
    seam_force: Vec<Vec2>,
    /// Set to release the jobs that keep the other workers awake between fused moves; how
    /// many to start (none on one thread, or with more threads than cores).
    warm: Option<Arc<AtomicBool>>,
    warm_jobs: usize,
}

/// A fixed share of one Euler move (one per thread): one thread moves the vertex slots `verts`
/// (its own, written to the new positions) and the `halo` (vertices of its cells owned by
/// another part, recomputed — the update is a pure function of the old state, so bitwise the
/// same); then the cell pass of its cells `cells` runs on those positions, writing their
/// corner forces in place, in chunks that any free thread takes ([`PartJob`]). One parallel
/// region per move instead of two (vertex pass, then cell pass), for any split the same
/// result. A vertex whose cells all lie in its part gathers its force from the part's own
/// corners (before the part overwrites them); the others' forces are gathered before the
/// region.
#[derive(Debug, Default, Clone)]
struct Part {
    cells: (usize, usize),
    verts: (usize, usize),
    halo: Vec<u32>,
    /// New positions of the halo.
    halo_pos: Vec<Vec2>,
    /// Halo size at the last rebuild (entries only join it in between, some go stale).
    halo_built: usize,
}

/// The slot of each vertex id: a table by id while the ids are dense (as a mesh hands them
/// out: 4 bytes per id), else a map (ids set by the caller, e.g. restored from a file).
#[derive(Debug, Default)]
enum SlotIndex {
    #[default]
    Empty,
    Dense(Vec<u32>),
    Sparse(HashMap<u64, u32>),
}

impl SlotIndex {
    fn new(ids: &[u64], next_id: u64) -> Self {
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

    fn get(&self, id: u64) -> Option<u32> {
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
const CELL_CHUNK: usize = 64;
/// Fewest cells of a part of the fused Euler pass (see [`Part`]).
const MIN_PART_CELLS: usize = 512;
/// Spare ring slots per cell and corner slots per vertex, for in-place T1 updates.
const CELL_SLACK: usize = 3;
const VERTEX_SLACK: usize = 2;
const VERTEX_CHUNK: usize = 512;

#[derive(Debug, Default)]
struct CellScan {
    inverted: Option<(usize, f64)>,
    t1: Vec<u32>,
    t2: Vec<u32>,
    /// Edges that have folded over (vertex slots), in cells or along the free boundary,
    /// each with the vertices of the crossing it resolves (for the fold guard).
    folded: Vec<(u32, u32)>,
    fold_spans: Vec<Vec<u32>>,
    /// A cell (slot) whose ring crosses itself beyond the local folds, with the ring
    /// indices of two crossing edges: the move that made it fails.
    crossed: Option<(usize, usize, usize)>,
    /// Sum of the cells' signed areas (whole passes only; the overlap guard of a box).
    area_sum: f64,
}

impl CellScan {
    /// Whether it flags nothing (only its area sum counts).
    fn is_quiet(&self) -> bool {
        self.inverted.is_none() && self.crossed.is_none() && self.t1.is_empty() && self.t2.is_empty() && self.folded.is_empty()
    }

    /// Empty again, keeping its allocations.
    fn clear(&mut self) {
        self.inverted = None;
        self.t1.clear();
        self.t2.clear();
        self.folded.clear();
        self.fold_spans.clear();
        self.crossed = None;
        self.area_sum = 0.0;
    }
}

/// Two non-adjacent edges `(i, j)` (edge `i` is `r[i] → r[i+1]`) of ring `r` that meet, if any.
fn ring_crossing(r: &[Vec2]) -> Option<(usize, usize)> {
    let n = r.len();
    for i in 0..n.saturating_sub(2) {
        let (p, q) = (r[i], r[i + 1]);
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            if segments_intersect(p, q, r[j], r[(j + 1) % n]) {
                return Some((i, j));
            }
        }
    }
    None
}

/// The simple-polygon guard of one cell's ring, for a ring that is not convex
/// ([`CellGeometry::maybe_not_simple`]; skipped when the local fold tests found a fold in it:
/// the fold is resolved first and the cell scanned again).
#[inline]
fn check_simple(r: &[Vec2], c: usize, scan: &mut CellScan) {
    if scan.crossed.is_none()
        && !star_shaped(r)
        && let Some((i, j)) = ring_crossing(r)
    {
        scan.crossed = Some((c, i, j));
    }
}

/// Local folds of a ring, reported as `(edge to flip, first vertex of the crossing, number of
/// its vertices)`: an edge `j → j+1` whose neighbours `j−1 → j` and `j+1 → j+2` cross (it
/// passed through zero length within one step), and a two-edge spike whose sides' outer
/// neighbours cross. Only the candidates of the cell's fold masks are tested
/// ([`CellGeometry::fold_edges`], [`CellGeometry::fold_tips`]: both need a corner that turns
/// back, and turns that add up to at least π; none in a convex ring); rings longer than 63
/// with a sharp corner test every edge and corner.
fn folded_edges(r: &[Vec2], g: &CellGeometry, mut found: impl FnMut(usize, usize, usize)) {
    let n = r.len();
    if n < 4 || g.sharp == 0 {
        return;
    }
    if n > 63 {
        // Long rings: test every edge and corner.
        (0..n).for_each(|j| fold_tests(r, j, true, true, &mut found));
        return;
    }
    let (edges, tips) = (g.fold_edges, g.fold_tips);
    for j in crate::model::set_bits(edges | tips) {
        fold_tests(r, j, edges >> j & 1 == 1, tips >> j & 1 == 1, &mut found);
    }
}

/// The two fold tests at index `j` of ring `r` (see [`folded_edges`]).
#[inline]
fn fold_tests(r: &[Vec2], j: usize, edge: bool, tip: bool, found: &mut impl FnMut(usize, usize, usize)) {
    let n = r.len();
    let wrap = |i: usize| if i >= n { i - n } else { i };
    let (j0, j1, j2) = (wrap(j + n - 1), wrap(j + 1), wrap(j + 2));
    if edge && segments_intersect(r[j0], r[j], r[j1], r[j2]) {
        found(j, j0, 4);
    }
    if tip && n >= 5 {
        let jm2 = wrap(j + n - 2);
        if segments_intersect(r[jm2], r[j0], r[j1], r[j2]) {
            let len = |k: usize| (r[wrap(k + 1)] - r[k]).norm();
            found(if len(j0) < len(j) { j0 } else { j }, jm2, 5);
        }
    }
}

/// Folds of a free-boundary loop spanning up to [`BOUNDARY_FOLD_WINDOW`] edges: boundary
/// edges `i−1` and `i+k` cross. Reports the shortest edge in between (the one to flip) and
/// the range of loop positions `first..=last` of the crossing (indices taken modulo `n`).
fn boundary_folds(r: &[Vec2], mut found: impl FnMut(usize, usize, usize)) {
    let n = r.len();
    if n < 6 {
        return;
    }
    for i in 0..n {
        let (p0, p1) = (r[(i + n - 1) % n], r[i]);
        for k in 1..=BOUNDARY_FOLD_WINDOW.min(n - 3) {
            if segments_intersect(p0, p1, r[(i + k) % n], r[(i + k + 1) % n]) {
                let len = |j: usize| (r[(j + 1) % n] - r[j % n]).norm();
                let j = (i..i + k).min_by(|&a, &b| len(a).total_cmp(&len(b))).unwrap_or(i);
                found(j % n, i + n - 1, i + k + 1 + n);
            }
        }
    }
}

const BOUNDARY_FOLD_WINDOW: usize = 4;

/// Whether boundary edges `p` and `q` lie within `window` edges of each other on a loop
/// (then a boundary fold handles their crossing).
fn edges_near_on_loop(loops: &[Vec<u32>], p: (u32, u32), q: (u32, u32), window: usize) -> bool {
    loops.iter().any(|lp| {
        let n = lp.len();
        let (Some(i), Some(j)) = (lp.iter().position(|&v| v == p.0), lp.iter().position(|&v| v == q.0)) else { return false };
        let d = i.abs_diff(j);
        d.min(n - d) <= window
    })
}

/// An active vertex simulation.
#[derive(Debug)]
pub struct Simulation {
    mesh: Mesh,
    model: Model,
    cfg: SimConfig,
    step: u64,
    counters: Counters,
    events: Vec<Event>,
    clamped: HashSet<u64>,
    external: HashMap<u64, Vec2>,
    body: Option<PulsedShearForce>,
    shear: Option<ShearState>,
    cell_motility: HashMap<u64, f64>,
    kernel: Kernel,
    pool: Arc<rayon::ThreadPool>,
    /// Cells whose rings or vertices a topology change touched since the last scan.
    touched: Vec<u32>,
    /// Whether slots shifted (T2, corner merge), so the kernel must be rebuilt whole.
    slots_shifted: bool,
    /// What undoes the current move while its topology changes are made.
    undo: Option<MoveUndo>,
    /// The last undo copy of the mesh, kept for its allocations.
    spare: Option<MeshCopy>,
    /// What returns the state to the start of the step in progress, if it fails.
    step_start: Option<Snapshot>,
    /// The last step-start copy of the mesh, kept likewise.
    step_copy: Option<MeshCopy>,
    /// Moves rejected since the last accepted one.
    rejected_in_a_row: u64,
}

impl Simulation {
    /// Set up a run; checks every setting.
    pub fn new(mesh: Mesh, model: Model, cfg: SimConfig) -> Result<Self> {
        check("dt", cfg.dt, cfg.dt > 0.0, "positive")?;
        check("eta", cfg.eta, cfg.eta > 0.0, "positive")?;
        check("t1_length", cfg.t1_length, cfg.t1_length >= 0.0, "≥ 0 (0 disables T1)")?;
        check("t1_reset_factor", cfg.t1_reset_factor, cfg.t1_reset_factor > 1.0, "> 1 so a new edge starts longer than the threshold")?;
        check("t2_area", cfg.t2_area, cfg.t2_area >= 0.0, "≥ 0 (0 disables T2)")?;
        check("implicit_tol", cfg.implicit_tol, cfg.implicit_tol > 0.0 && cfg.implicit_tol < 1.0, "in (0, 1)")?;
        if cfg.t1_length > 0.0 {
            let typical = (mesh.n_cells() as f64).recip()
                * (0..mesh.n_cells()).map(|c| mesh.perimeter(c) / mesh.cells()[c].len() as f64).sum::<f64>();
            if cfg.t1_length * cfg.t1_reset_factor >= typical {
                return Err(invalid(
                    "t1_length",
                    format!(
                        "{} times t1_reset_factor is not below the mean edge length {typical:.3}; use a threshold well below it",
                        cfg.t1_length
                    ),
                ));
            }
        }
        if cfg.t2_area >= model.a0 {
            return Err(invalid("t2_area", format!("{} is not below A0 = {}; use a small fraction of A0", cfg.t2_area, model.a0)));
        }
        cfg.motility.validate(cfg.frame)?;
        if let Some(0) = cfg.threads {
            return Err(invalid("threads", "must be ≥ 1 (or None for all cores)"));
        }
        let mut builder = rayon::ThreadPoolBuilder::new();
        if let Some(n) = cfg.threads {
            builder = builder.num_threads(n);
        }
        let pool = Arc::new(builder.build().map_err(|e| invalid("threads", e.to_string()))?);
        let cell_motility = match &cfg.motility {
            Field::PerCell(values) => {
                if let Some(id) = mesh.cell_ids().iter().find(|id| !values.contains_key(id)) {
                    return Err(invalid("motility", format!("no motility given for cell {id}")));
                }
                values.clone()
            }
            f => (0..mesh.n_cells()).map(|c| (mesh.cell_ids()[c], f.at(mesh.centroid(c)).unwrap_or(0.0))).collect(),
        };
        let mut sim = Self {
            mesh,
            model,
            cfg,
            step: 0,
            counters: Counters::default(),
            events: Vec::new(),
            clamped: HashSet::new(),
            external: HashMap::new(),
            body: None,
            shear: None,
            cell_motility,
            kernel: Kernel::default(),
            pool,
            touched: Vec::new(),
            slots_shifted: false,
            undo: None,
            spare: None,
            step_start: None,
            step_copy: None,
            rejected_in_a_row: 0,
        };
        sim.compile();
        Ok(sim)
    }

    /// The mesh now.
    #[must_use]
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
    /// The model.
    #[must_use]
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// The settings.
    #[must_use]
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }
    /// Steps taken.
    #[must_use]
    pub fn step(&self) -> u64 {
        self.step
    }
    /// Simulated time `step · dt`.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.step as f64 * self.cfg.dt
    }
    /// Event counters.
    #[must_use]
    pub fn counters(&self) -> Counters {
        self.counters
    }
    /// Events since the last call (and forget them).
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }
    /// Motility of each cell (slot order), as used in the material frame.
    #[must_use]
    pub fn cell_motilities(&self) -> Vec<f64> {
        self.mesh.cell_ids().iter().map(|id| self.cell_motility.get(id).copied().unwrap_or(0.0)).collect()
    }

    /// Restart from a saved state: a mesh with its stable ids, the step and the counters.
    pub fn restore(&mut self, mesh: Mesh, step: u64, counters: Counters) -> Result<()> {
        if mesh.cell_ids().iter().any(|id| !self.cell_motility.contains_key(id)) && self.cfg.frame == Frame::Material {
            return Err(invalid("mesh", "the restored mesh has cells this simulation has no motility for"));
        }
        self.mesh = mesh;
        self.step = step;
        self.counters = counters;
        self.compile();
        Ok(())
    }

    /// Hold the vertices with these stable ids fixed (replaces any previous set). Clamped
    /// vertices take part in no T1 or T2.
    pub fn set_clamped(&mut self, ids: &[u64]) -> Result<()> {
        let known: HashSet<u64> = self.mesh.vertex_ids().iter().copied().collect();
        if let Some(id) = ids.iter().find(|id| !known.contains(id)) {
            return Err(invalid("clamped", format!("no vertex with id {id}")));
        }
        self.clamped = ids.iter().copied().collect();
        self.compile();
        Ok(())
    }

    /// Constant external forces on vertices by stable id (replaces any previous set).
    pub fn set_external_forces(&mut self, forces: &[(u64, Vec2)]) -> Result<()> {
        let known: HashSet<u64> = self.mesh.vertex_ids().iter().copied().collect();
        for (id, f) in forces {
            if !known.contains(id) {
                return Err(invalid("forces", format!("no vertex with id {id}")));
            }
            if !(f.x.is_finite() && f.y.is_finite()) {
                return Err(invalid("forces", format!("force on vertex {id} is not finite")));
            }
        }
        self.external = forces.iter().copied().collect();
        self.compile();
        Ok(())
    }

    /// Impose a shear protocol (replacing any previous one), relative to the current state;
    /// `None` stops imposing it (the tissue keeps its deformation).
    pub fn set_shear(&mut self, protocol: Option<ShearProtocol>) -> Result<()> {
        let Some(p) = protocol else {
            self.shear = None;
            self.compile();
            return Ok(());
        };
        let (tilt0, reference) = match p.mode {
            ShearMode::Box => {
                let b = self
                    .mesh
                    .periodic_box()
                    .ok_or_else(|| invalid("mode", "box shear needs a periodic tissue; use clamped shear for a free one"))?;
                (b.tilt, HashMap::new())
            }
            ShearMode::Clamped { .. } => {
                if self.clamped.is_empty() {
                    return Err(invalid("mode", "clamped shear needs clamped vertices; call clamp(...) first"));
                }
                let m = &self.mesh;
                (
                    0.0,
                    m.vertex_ids().iter().zip(m.positions()).filter(|(id, _)| self.clamped.contains(id)).map(|(&id, &p)| (id, p)).collect(),
                )
            }
        };
        // The state now is the reference, at zero strain; the first move applies ε(t).
        self.shear = Some(ShearState { protocol: p, at_set: 0.0, applied: 0.0, tilt0, reference });
        self.compile();
        Ok(())
    }

    /// The strain imposed so far by the shear protocol (relative to when it was set).
    #[must_use]
    pub fn imposed_strain(&self) -> Option<f64> {
        self.shear.as_ref().map(|s| s.applied - s.at_set)
    }

    /// Set or remove the pulsed sinusoidal body force.
    pub fn set_body_force(&mut self, body: Option<PulsedShearForce>) {
        self.body = body;
    }

    /// Move vertices (e.g. an affine strain applied by a protocol). Topology is unchanged;
    /// the result must be a valid mesh.
    pub fn set_positions(&mut self, positions: &[Vec2]) -> Result<()> {
        let mut trial = self.mesh.clone();
        trial.set_positions(positions)?;
        trial.validate().map_err(|e| invalid("vertices", e.to_string()))?;
        self.mesh = trial;
        self.compile();
        Ok(())
    }

    /// Change the periodic box (e.g. shear it); positions follow affinely if `affine`.
    pub fn set_box(&mut self, new: PeriodicBox, affine: bool) -> Result<()> {
        self.mesh.set_box(new, affine)?;
        self.compile();
        Ok(())
    }

    /// Update the kernel in place for cells whose rings changed in a T1: their padded rings,
    /// and the corner lists, noise amplitudes and boundary flags of their vertices. `false`
    /// if a ring or a list outgrew its padding (then the caller rebuilds everything).
    fn patch(&mut self, cells: &[u32]) -> bool {
        let m = &self.mesh;
        let k = &mut self.kernel;
        for &c in cells {
            let (c, ring) = (c as usize, &m.cells()[c as usize]);
            let start = k.cell_off[c];
            if ring.len() > k.cell_off[c + 1] - start {
                return false;
            }
            k.cell_vtx[start..start + ring.len()].copy_from_slice(ring);
            k.cell_len[c] = ring.len() as u32;
            k.cell_bnd[c] = boundary_mask(m, c);
            locate_ring(k, c);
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

    /// [`Self::scan`] restricted to `cells` (the others' corner forces are still current).
    fn scan_cells<S: Space>(&mut self, space: S, cells: &[u32]) -> Result<CellScan> {
        let (model, k, pos) = (&self.model, &mut self.kernel, &self.mesh.pos);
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
                self.cfg.t1_length,
                self.cfg.t2_area,
                &mut scan,
            );
        }
        self.finish_scan(scan)
    }

    fn compile(&mut self) {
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
        k.cell_bnd = (0..m.n_cells()).map(|c| boundary_mask(m, c)).collect();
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
        let n_parts = self.pool.current_num_threads().clamp(1, (m.n_cells() / MIN_PART_CELLS).max(1));
        build_parts(k, m.n_cells(), nv, n_parts);
    }

    /// Advance `n` steps. On a divergence the state is that of the last valid step, even when
    /// the failed step had already made some of its half-moves.
    pub fn run_steps(&mut self, n: u64) -> Result<()> {
        let pool = Arc::clone(&self.pool);
        pool.install(|| (0..n).try_for_each(|_| self.step_any()))
    }

    fn step_any(&mut self) -> Result<()> {
        match self.mesh.periodic_box() {
            None => self.step_once(Plane),
            Some(b) => self.step_once(b),
        }
    }

    fn diverged(&self, what: String) -> Error {
        Error::Diverged { step: self.step, time: self.time(), what }
    }

    /// Cell pass: corner forces at `pos`, plus the scan for inverted cells and candidates.
    fn cell_pass<S: Space>(space: S, model: &Model, k: &mut Kernel, pos: &[Vec2], t1: f64, t2: f64) -> CellScan {
        let mut slices = Vec::with_capacity(k.chunks.len());
        let mut rest = k.corner.as_mut_slice();
        for &(s, e) in &k.chunks {
            let (head, tail) = rest.split_at_mut(k.cell_off[e] - k.cell_off[s]);
            slices.push(head);
            rest = tail;
        }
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

    /// One Euler move fused with the cell pass at the moved positions, one [`Part`] per thread:
    /// new positions into `k.trial`, corner forces in place into `k.corner`. Returns the first
    /// vertex with a non-finite position, and the scan.
    fn fused_euler<S: Space>(
        space: S,
        model: &Model,
        k: &mut Kernel,
        pos: &[Vec2],
        ctx: &VertexCtx<'_>,
        t1: f64,
        t2: f64,
    ) -> (Option<usize>, CellScan) {
        if let Some(flag) = k.warm.take() {
            flag.store(true, Ordering::Release);
        }
        let spin = k.warm_jobs > 0; // a thread per core at most: waiting threads may spin
        // Forces of the vertices whose cells span parts, from the corner forces before the move.
        let mut seam_force = std::mem::take(&mut k.seam_force);
        {
            let g = Gather::new(k, ctx.body);
            seam_force.clear();
            seam_force.extend(k.seam.iter().map(|&v| g.force(pos, v as usize)));
        }
        let mut trial = std::mem::take(&mut k.trial);
        let mut parts = std::mem::take(&mut k.parts);
        let (mut trial_parts, mut corner_parts) = (Vec::with_capacity(parts.len()), Vec::with_capacity(parts.len()));
        let (mut tr, mut co) = (trial.as_mut_slice(), k.corner.as_mut_slice());
        for part in &parts {
            let (a, b) = tr.split_at_mut(part.verts.1 - part.verts.0);
            trial_parts.push(a);
            tr = b;
            let (a, b) = co.split_at_mut(k.cell_off[part.cells.1] - k.cell_off[part.cells.0]);
            corner_parts.push(a);
            co = b;
        }
        let (amp, clamped, seam_idx, seam_f) = (&k.amp, &k.clamped, &k.seam_idx, &seam_force);
        let (vtx_off, vtx_len, vtx_corner, ext) = (&k.vtx_off, &k.vtx_len, &k.vtx_corner, &k.external);
        let (cell_off, cell_len, cell_vtx, cell_bnd, cell_loc) = (&k.cell_off, &k.cell_len, &k.cell_vtx, &k.cell_bnd, &k.cell_loc);
        // The move of a part's own vertices and its halo's (into `part.halo_pos`), with the
        // corner forces `out` from before it; the first vertex with a non-finite position.
        let move_part = |part: &mut Part, own: &mut [Vec2], out: &[Vec2]| {
            let base = cell_off[part.cells.0];
            let (v0, n) = (part.verts.0, own.len());
            let (pos_p, seam_p, off_p, len_p) = (&pos[v0..v0 + n], &seam_idx[v0..v0 + n], &vtx_off[v0..v0 + n], &vtx_len[v0..v0 + n]);
            // The force on own vertex `i` (slot v0 + i): from this part's own corners (as
            // `Gather::force`, before the part overwrites them), else gathered before the region.
            #[inline(always)] // once per vertex and step
            fn own_force(seam: u32, corners: &[u32], out: &[Vec2], base: usize, seam_f: &[Vec2], applied: impl Fn(Vec2) -> Vec2) -> Vec2 {
                match seam {
                    u32::MAX => applied(Gather::sum(corners, out, base)),
                    j => seam_f[j as usize],
                }
            }
            let corners = |i: usize| &vtx_corner[off_p[i]..off_p[i] + len_p[i] as usize];
            // A sum that flags a non-finite position without a branch per vertex (the first
            // is looked up only then).
            let mut nonfinite = Vec2::zeros();
            if ctx.is_plain(ext) {
                let (ids_p, amp_p, held) = (&ctx.ids[v0..v0 + n], amp.get(v0..v0 + n), clamped.get(v0..v0 + n));
                for (i, slot) in own.iter_mut().enumerate() {
                    // A clamped vertex of a plain move is held where it is.
                    let r = if held.is_some_and(|h| h[i]) {
                        pos_p[i]
                    } else {
                        let a = amp_p.map_or(0.0, |a| a[i]);
                        let f = own_force(seam_p[i], corners(i), out, base, seam_f, |f| f);
                        ctx.advance_plain(space, pos_p[i], f, a, ids_p[i])
                    };
                    nonfinite += nan_unless_finite(r);
                    *slot = r;
                }
            } else {
                for (i, slot) in own.iter_mut().enumerate() {
                    let f = own_force(seam_p[i], corners(i), out, base, seam_f, |f| Gather::add_applied(f, ext, ctx.body, pos, v0 + i));
                    let r = ctx.advance(space, pos_p[i], f, v0 + i, amp, clamped);
                    nonfinite += nan_unless_finite(r);
                    *slot = r;
                }
            }
            let bad = if nonfinite == Vec2::zeros() {
                None
            } else {
                own.iter().position(|r| !(r.x.is_finite() && r.y.is_finite())).map(|i| v0 + i)
            };
            part.halo_pos.clear();
            part.halo_pos.extend(part.halo.iter().map(|&h| {
                let v = h as usize;
                ctx.advance(space, pos[v], seam_f[seam_idx[v] as usize], v, amp, clamped)
            }));
            bad
        };
        // The cell pass over cells `cells` (a chunk) at the moved positions of their part
        // (own, then halo), with corner forces into `out` (the chunk's); `ring` is scratch.
        // `scan` is a cleared scan, for its allocations.
        let scan_chunk =
            |cells: (usize, usize), own: &[Vec2], halo: &[Vec2], out: &mut [Vec2], ring: &mut Vec<Vec2>, mut scan: CellScan| {
                let (base, n_own) = (cell_off[cells.0], own.len());
                let at = |i: u32| if (i as usize) < n_own { own[i as usize] } else { halo[i as usize - n_own] };
                for c in cells.0..cells.1 {
                    let (s, n) = (cell_off[c], cell_len[c] as usize);
                    let o = s - base;
                    scan_cell_at(
                        cell_bnd[c],
                        space,
                        model,
                        &cell_vtx[s..s + n],
                        &cell_loc[s..s + n],
                        at,
                        ring,
                        &mut out[o..o + n],
                        c,
                        t1,
                        t2,
                        &mut scan,
                    );
                }
                scan
            };
        let jobs: Vec<PartJob<'_>> =
            parts.iter_mut().zip(trial_parts).zip(corner_parts).map(|((p, own), out)| PartJob::new(p, own, out)).collect();
        let (cell_off, scans) = (&k.cell_off, &k.chunk_scans);
        let work = |first: usize| share_parts(&jobs, first, cell_off, scans, &move_part, &scan_chunk);
        if jobs.len() == 1 {
            work(0);
        } else {
            let remaining = || jobs.iter().any(|j| !j.done());
            rayon::scope(|s| {
                for p in 1..jobs.len() {
                    let work = &work;
                    s.spawn(move |_| work(p));
                }
                work(0);
                // Wait awake for the chunks that others still scan: rayon's own wait would put
                // this thread to sleep after about 30 µs, and waking it costs as much again (a
                // tenth of a 4096-cell step on two threads).
                if spin {
                    wait_awake(|| !remaining());
                }
            });
        }
        // Each chunk's scan in cell order: the same grouping of the area sum for any number
        // of threads (so the tiling guard does not depend on them).
        let bad = jobs.iter().filter_map(PartJob::bad).min();
        drop(jobs);
        // (Scans of a part whose move failed are stale, but then the move fails.)
        let scan = if bad.is_none() {
            merge_scans(k.chunk_scans.iter_mut().map(|m| m.get_mut().unwrap_or_else(PoisonError::into_inner)))
        } else {
            CellScan::default()
        };
        k.trial = trial;
        k.parts = parts;
        k.seam_force = seam_force;
        if k.warm_jobs > 0 {
            k.warm = Some(keep_warm(k.warm_jobs));
        }
        (bad, scan)
    }

    /// Cell pass at the current positions into the kernel; a divergence if a cell is inverted.
    fn scan<S: Space>(&mut self, space: S) -> Result<CellScan> {
        let scan = Self::cell_pass(space, &self.model, &mut self.kernel, &self.mesh.pos, self.cfg.t1_length, self.cfg.t2_area);
        self.finish_scan(scan)
    }

    /// Add the folds along the free boundary; a divergence if a cell is inverted.
    fn finish_scan(&mut self, mut scan: CellScan) -> Result<CellScan> {
        self.kernel.fresh = true;
        if let Some((c, a)) = scan.inverted {
            self.kernel.fresh = false;
            return Err(self.diverged(format!(
                "cell {} is inverted or degenerate (area {a:.3e}); reduce dt or the motility",
                self.mesh.cell_ids()[c]
            )));
        }
        if let Some((c, i, j)) = scan.crossed {
            self.kernel.fresh = false;
            let ring = &self.mesh.cells()[c];
            let (n, ids) = (ring.len(), self.mesh.vertex_ids());
            let edge = |k: usize| (ids[ring[k] as usize], ids[ring[(k + 1) % n] as usize]);
            let ((a, b), (p, q)) = (edge(i), edge(j));
            return Err(self.diverged(format!(
                "cell {} crosses itself: its edges ({a}, {b}) and ({p}, {q}) cross; reduce dt or the motility",
                self.mesh.cell_ids()[c]
            )));
        }
        // The free boundary must not cross itself anywhere (contacts beyond the fold window
        // make the move fail, so it is retaken in halves or rejected).
        if !self.kernel.boundary_loops.is_empty() {
            let edges: Vec<(u32, u32)> =
                self.kernel.boundary_loops.iter().flat_map(|lp| (0..lp.len()).map(move |i| (lp[i], lp[(i + 1) % lp.len()]))).collect();
            // Look past near crossings (folds) so that they cannot hide a far one.
            let (loops, seg) = (&self.kernel.boundary_loops, &edges);
            let far = |i: usize, j: usize| !edges_near_on_loop(loops, seg[i], seg[j], BOUNDARY_FOLD_WINDOW + 1);
            if let Some((p, q)) = crate::mesh::crossing_edges_where(&self.mesh.pos, &edges, far) {
                let ids = self.mesh.vertex_ids();
                self.kernel.fresh = false;
                return Err(self.diverged(format!(
                    "the free boundary touches itself: edges ({}, {}) and ({}, {}) cross",
                    ids[p.0 as usize], ids[p.1 as usize], ids[q.0 as usize], ids[q.1 as usize]
                )));
            }
        }
        let mut ring = Vec::new();
        for lp in &self.kernel.boundary_loops {
            ring.clear();
            ring.extend(lp.iter().map(|&v| self.mesh.pos[v as usize]));
            let n = lp.len();
            boundary_folds(&ring, |i, first, last| {
                scan.folded.push((lp[i], lp[(i + 1) % n]));
                scan.fold_spans.push((first..=last).map(|j| lp[j % n]).collect());
            });
        }
        Ok(scan)
    }

    /// The overlap guard of a periodic box, after a whole cell pass: the cells tile the
    /// torus, so their signed areas sum to the box area (to [`TILING_TOLERANCE`]); they do
    /// not when a cell outgrows half the box (its ring no longer closes) or cells overlap.
    fn check_tiling(&mut self, scan: CellScan) -> Result<CellScan> {
        let Some(b) = self.mesh.space else { return Ok(scan) };
        if (scan.area_sum - b.area()).abs() <= TILING_TOLERANCE * b.area() {
            return Ok(scan);
        }
        self.kernel.fresh = false;
        let culprit = self.mesh.overlap_message(self.mesh.overlap_culprit());
        Err(self.diverged(format!("cell areas sum to {}, box area is {}: cells overlap ({culprit})", scan.area_sum, b.area())))
    }

    /// Topology changes for a scan, then a fresh cell pass if the mesh changed; repeated
    /// while folds remain (a change can uncover another fold), at most a few rounds.
    fn settle<S: Space>(&mut self, space: S, first: CellScan) -> Result<()> {
        let mut scan = first;
        if scan.t1.is_empty() && scan.t2.is_empty() && scan.folded.is_empty() {
            return Ok(());
        }
        for _ in 0..8 {
            if !self.topology(&scan)? {
                return if scan.folded.is_empty() {
                    Ok(())
                } else {
                    Err(self.diverged("a fold could not be resolved; reduce dt or the motility".into()))
                };
            }
            let mut cells = std::mem::take(&mut self.touched);
            cells.sort_unstable();
            cells.dedup();
            let rescanned = if std::mem::take(&mut self.slots_shifted) || !self.patch(&cells) {
                self.compile();
                self.scan(space)
            } else {
                self.scan_cells(space, &cells)
            };
            cells.clear();
            self.touched = cells; // kept for its allocation
            scan = rescanned?;
            if scan.folded.is_empty() {
                return Ok(());
            }
            scan.t1.clear();
            scan.t2.clear();
        }
        Err(self.diverged("folded edges remain after repeated T1s; reduce dt or the motility".into()))
    }

    /// One step; if it fails, the state is as at its start. A failed move undoes itself, so
    /// the mesh is copied only before what a move's undo does not cover: the settling of a
    /// stale scan, and the half-moves of a split step (in debug mode, before every step).
    fn step_once<S: Space>(&mut self, space: S) -> Result<()> {
        let copy = self.cfg.validate_every_step || !self.kernel.fresh;
        let mesh = copy.then(|| MeshCopy::of(&self.mesh, self.step_copy.take()));
        self.step_start = Some(self.snapshot_with(mesh));
        let result = self.take_step(space);
        let start = self.step_start.take().expect("kept through the step");
        match result {
            Ok(()) => {
                self.step_copy = start.mesh.or(self.step_copy.take());
                self.step += 1;
                Ok(())
            }
            Err(e) => {
                self.roll_back(start);
                Err(e)
            }
        }
    }

    fn take_step<S: Space>(&mut self, space: S) -> Result<()> {
        if !self.kernel.fresh {
            let scan = self.scan(space)?;
            self.settle(space, scan)?;
        }
        self.advance_interval(space, Interval::WHOLE)?;
        // Debug mode: the step is committed (and counted) only if the mesh it leaves is valid.
        if self.cfg.validate_every_step {
            self.mesh.validate().map_err(|e| self.diverged(e.to_string()))?;
        }
        Ok(())
    }

    /// What [`Self::roll_back`] needs to return to the current state.
    #[cfg(test)]
    fn snapshot(&self) -> Snapshot {
        self.snapshot_with(Some(MeshCopy::of(&self.mesh, None)))
    }

    fn snapshot_with(&self, mesh: Option<MeshCopy>) -> Snapshot {
        Snapshot {
            mesh,
            counters: self.counters,
            n_events: self.events.len(),
            applied: self.shear.as_ref().map(|s| s.applied),
            rejected_in_a_row: self.rejected_in_a_row,
        }
    }

    /// Before a step's first half-move: copy the mesh into the step's snapshot, if it has none
    /// yet (the failed whole move has undone itself, so the mesh is the step's start).
    fn keep_step_start(&mut self) {
        if let Some(start) = self.step_start.as_mut().filter(|s| s.mesh.is_none()) {
            start.mesh = Some(MeshCopy::of(&self.mesh, self.step_copy.take()));
        }
    }

    fn roll_back(&mut self, s: Snapshot) {
        if let Some(mesh) = s.mesh {
            let after = std::mem::replace(&mut self.mesh, mesh.into_mesh());
            self.step_copy = Some(MeshCopy::from_mesh(after));
        }
        self.counters = s.counters;
        self.events.truncate(s.n_events);
        if let (Some(shear), Some(applied)) = (self.shear.as_mut(), s.applied) {
            shear.applied = applied;
        }
        self.rejected_in_a_row = s.rejected_in_a_row;
        self.touched.clear();
        self.slots_shifted = false;
        self.undo = None;
        self.compile();
    }

    /// Move through one interval of the step; if that fails (a fold that cannot be resolved,
    /// an inverted cell, a non-finite position), undo it and take its two halves instead, with
    /// the noise split by a Brownian bridge (so the step's total noise is unchanged), down to
    /// [`MAX_SUBSTEP_LEVEL`] halvings.
    fn advance_interval<S: Space>(&mut self, space: S, iv: Interval) -> Result<()> {
        match self.try_move(space, iv) {
            Ok(()) => {
                self.rejected_in_a_row = 0;
                Ok(())
            }
            Err(Error::Diverged { .. }) if iv.level < MAX_SUBSTEP_LEVEL => {
                self.keep_step_start();
                self.counters.substeps += 1;
                self.advance_interval(space, iv.half(0))?;
                self.advance_interval(space, iv.half(1))
            }
            // Even the smallest part cannot be made valid: reject this part's move (a hard-core
            // constraint; the state is as before it), unless that keeps happening.
            Err(Error::Diverged { step, time, what }) => {
                self.counters.moves_rejected += 1;
                self.rejected_in_a_row += 1;
                if self.rejected_in_a_row > MAX_REJECTED_IN_A_ROW {
                    return Err(Error::Diverged { step, time, what: format!("{what} ({MAX_REJECTED_IN_A_ROW} moves in a row rejected)") });
                }
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    /// One move over interval `iv` and the topology it calls for; on failure the state
    /// (positions, topology, counters, events) is as before the call.
    fn try_move<S: Space>(&mut self, space: S, iv: Interval) -> Result<()> {
        if !self.kernel.fresh {
            let scan = self.scan(space)?;
            self.settle(space, scan)?;
        }
        let t = self.time() + iv.start * self.cfg.dt;
        let body = self.body.filter(|b| b.is_on(t));
        // A uniform field needs no look-up: its amplitude is precomputed per vertex.
        let lab = (self.cfg.frame == Frame::Lab && !self.cfg.motility.is_zero() && !matches!(self.cfg.motility, Field::Uniform(_)))
            .then_some(&self.cfg.motility);
        let strain_end = self.shear.as_ref().map(|s| s.protocol.strain(t + iv.length() * self.cfg.dt));
        let (stream, clamp_shift) = match (&self.shear, strain_end) {
            (Some(s), Some(e)) => match s.protocol.mode {
                ShearMode::Box => (e - s.applied, None),
                ShearMode::Clamped { y0 } => (0.0, Some((e - s.at_set, y0))),
            },
            _ => (0.0, None),
        };
        // A box shear tilts the box with the strain the vertices stream by; positions are
        // wrapped into the tilted box.
        let box_before = self.mesh.space;
        let box_after = match (&self.shear, strain_end, box_before) {
            (Some(s), Some(e), Some(mut b)) if s.protocol.mode == ShearMode::Box => {
                let tilt = s.tilt0 + (e - s.at_set) * b.ly;
                b.tilt = tilt - (tilt / b.lx).round() * b.lx; // an equivalent Lees–Edwards image
                Some(b)
            }
            _ => box_before,
        };
        let wrap_space = space.refreshed(box_after);
        let clamp_ref = self.kernel.clamp_ref.clone(); // empty unless a clamped shear runs
        let ctx = VertexCtx {
            key: StepKey::new(self.cfg.seed, self.step, Stream::VertexNoise),
            bridge: StepKey::new(self.cfg.seed, self.step, Stream::Bridge),
            next_key: (self.cfg.integrator == Integrator::LeimkuhlerMatthews)
                .then(|| StepKey::new(self.cfg.seed, self.step + 1, Stream::VertexNoise)),
            iv,
            stream,
            clamp_shift,
            clamp_ref: &clamp_ref,
            dt: self.cfg.dt * iv.length(),
            eta: self.cfg.eta,
            body,
            lab,
            ids: self.mesh.vertex_ids(),
        };
        let k = &mut self.kernel;
        let pos = self.mesh.pos.as_slice();
        // The Euler move also runs the cell pass at the new positions.
        let mut fused = None;
        let bad = match self.cfg.integrator {
            Integrator::Euler | Integrator::LeimkuhlerMatthews => {
                let (bad, scan) = Self::fused_euler(wrap_space, &self.model, k, pos, &ctx, self.cfg.t1_length, self.cfg.t2_area);
                fused = Some(scan);
                bad
            }
            Integrator::Heun => {
                let mut force1 = std::mem::take(&mut k.force1);
                let g = Gather::new(k, ctx.body);
                force1.par_iter_mut().enumerate().for_each(|(v, f)| *f = g.force(pos, v));
                k.force1 = force1;
                let (force1, amp, clamped) = (&k.force1, &k.amp, &k.clamped);
                let predictor_bad = par_vertices(&mut k.predictor, |v| ctx.advance(wrap_space, pos[v], force1[v], v, amp, clamped));
                if predictor_bad.is_none() {
                    let predictor = std::mem::take(&mut k.predictor);
                    let scan2 = Self::cell_pass(wrap_space, &self.model, k, &predictor, 0.0, 0.0);
                    if let Some((c, a)) = scan2.inverted {
                        k.predictor = predictor;
                        k.fresh = false; // the corner forces are the predictor's now
                        let id = self.mesh.cell_ids()[c];
                        return Err(self.diverged(format!("cell {id} inverts in the predictor stage (area {a:.3e}); reduce dt")));
                    }
                    let mut trial = std::mem::take(&mut k.trial);
                    let (g, amp, clamped, force1) = (Gather::new(k, ctx.body), &k.amp, &k.clamped, &k.force1);
                    let bad = par_vertices(&mut trial, |v| {
                        let f2 = g.force(&predictor, v);
                        ctx.advance(wrap_space, pos[v], (force1[v] + f2) * 0.5, v, amp, clamped)
                    });
                    k.trial = trial;
                    k.predictor = predictor;
                    bad
                } else {
                    predictor_bad
                }
            }
            Integrator::Implicit => {
                let solved = implicit::solve(wrap_space, &self.model, self.cfg.implicit_tol, k, pos, &ctx, &mut self.counters);
                if let Err(what) = solved {
                    k.fresh = false; // the corner forces are those of the last iterate
                    return Err(self.diverged(what));
                }
                None
            }
        };
        if let Some(v) = bad {
            let id = self.mesh.vertex_ids()[v];
            return Err(self.diverged(format!("vertex {id} moved to a non-finite position; reduce dt or the forces")));
        }
        std::mem::swap(&mut self.mesh.pos, &mut self.kernel.trial);
        self.mesh.space = box_after;
        let space = wrap_space;
        let scanned = match fused {
            Some(scan) => self.finish_scan(scan),
            None => self.scan(space),
        };
        let scan = match scanned.and_then(|scan| self.check_tiling(scan)) {
            Ok(scan) => scan,
            Err(e) => {
                std::mem::swap(&mut self.mesh.pos, &mut self.kernel.trial);
                self.mesh.space = box_before;
                self.kernel.fresh = false;
                return Err(e);
            }
        };
        // The topology changes can fail (a fold that cannot be resolved, even one that the T1s
        // of a move without folds create): keep what undoes this move, so that it can be
        // retaken in halves (the positions before it are also the fold guard's).
        let (counters, n_events) = (self.counters, self.events.len());
        self.undo = Some(MoveUndo { pos: std::mem::take(&mut self.kernel.trial), log: Vec::new(), copy: None });
        let settled = self.settle(space, scan);
        let mut undo = self.undo.take().expect("kept through settle");
        match settled {
            Ok(()) => {
                self.kernel.trial = undo.pos; // the next move's output
                self.kernel.trial.resize(self.mesh.n_vertices(), Vec2::zeros());
                if let Some((copy, _)) = undo.copy {
                    self.spare = Some(copy);
                }
                if let (Some(s), Some(e)) = (self.shear.as_mut(), strain_end) {
                    s.applied = e;
                }
                Ok(())
            }
            Err(e) => {
                if let Some((copy, logged)) = undo.copy.take() {
                    let after = std::mem::replace(&mut self.mesh, copy.into_mesh());
                    self.spare = Some(MeshCopy::from_mesh(after));
                    undo.log.truncate(logged);
                }
                undo.restore(&mut self.mesh);
                self.kernel.trial = undo.pos;
                self.mesh.space = box_before;
                let c = self.counters;
                // The cost of the failed attempt stays counted.
                self.counters = Counters {
                    substeps: c.substeps,
                    newton_iterations: c.newton_iterations,
                    linear_iterations: c.linear_iterations,
                    ..counters
                };
                self.events.truncate(n_events);
                self.touched.clear();
                self.slots_shifted = false;
                self.compile();
                Err(e)
            }
        }
    }

    /// T1 and T2 on the flagged candidates, in sorted stable-id order. Returns whether the mesh changed.
    /// T1 (or a corner merge) on the edge between stable ids `e`. `Ok(changed)`; an `Err`
    /// only for a fold that could not be resolved (ordinary refusals are counted).
    fn t1_on(&mut self, e: (u64, u64), is_fold: bool) -> std::result::Result<bool, String> {
        let (ia, ib) = e;
        let (Some(a), Some(b)) = (self.slot_of(ia), self.slot_of(ib)) else { return Ok(false) };
        if self.clamped.contains(&ia) || self.clamped.contains(&ib) {
            return if is_fold { Err("clamped vertices".into()) } else { Ok(false) };
        }
        // An earlier change this step may have moved or reconnected these vertices.
        if !self.mesh.neighbours(a).contains(&b) || (!is_fold && self.mesh.delta(a as usize, b as usize).norm() >= self.cfg.t1_length) {
            return Ok(false);
        }
        let boundary = self.mesh.space.is_none() && (self.mesh.is_boundary_vertex(a) || self.mesh.is_boundary_vertex(b));
        // A 2-fold corner of the free boundary has no junction to exchange: it merges.
        let corner = [(a, b), (b, a)]
            .into_iter()
            .find(|&(p, _)| self.mesh.vertex_cells(p as usize).len() == 1 && self.mesh.neighbours(p).len() == 2);
        let result = if let Some((p, q)) = corner {
            self.before_slots_shift();
            let (removed, into) = (self.mesh.vertex_ids()[p as usize], self.mesh.vertex_ids()[q as usize]);
            merge_corner(&mut self.mesh, p, q).map(|()| {
                self.slots_shifted = true;
                self.counters.merges += 1;
                self.events.push(Event::Merge { step: self.step, removed, into });
            })
        } else {
            self.log_topology_at(a, b);
            let new_length = self.cfg.t1_length * self.cfg.t1_reset_factor;
            let attempts: &[(bool, f64)] = if is_fold { &[(false, 1.0), (true, 1.0), (true, 0.5), (true, 0.25)] } else { &[(false, 1.0)] };
            let mut r = Err(Rejected::Geometry);
            for &(centred, scale) in attempts {
                r = apply_t1_at(&mut self.mesh, a, b, new_length * scale, centred);
                if r.is_ok() {
                    break;
                }
            }
            r.map(|()| {
                self.touched.extend_from_slice(self.mesh.vertex_cells(a as usize));
                self.touched.extend_from_slice(self.mesh.vertex_cells(b as usize));
                self.counters.t1 += 1;
                self.counters.t1_boundary += u64::from(boundary);
                self.events.push(Event::T1 { step: self.step, vertices: (ia, ib), boundary });
            })
        };
        // A folded edge of a small triangle cannot flip (the triangle would lose a side): the
        // triangle is collapsing, so it is extruded (T2) if its area is below
        // `FOLDED_TRIANGLE_AREA` T2 thresholds; a larger one is left to the fold guard.
        let result = match result {
            Err(Rejected::TooFewSides) if is_fold && self.cfg.t2_area > 0.0 => {
                let m = &self.mesh;
                let tri = m.vertex_cells(a as usize).iter().copied().find(|&c| {
                    let ring = &m.cells()[c as usize];
                    ring.len() == 3 && ring.contains(&b) && m.signed_area(c as usize) < FOLDED_TRIANGLE_AREA * self.cfg.t2_area
                });
                match tri {
                    Some(c) => self.t2_on(c as usize),
                    None => Err(Rejected::TooFewSides),
                }
            }
            // Both tips on the free boundary with no cell to exchange: one side's cell hangs on
            // this edge alone, so it detaches.
            Err(Rejected::Degenerate) if self.mesh.periodic_box().is_none() => {
                let hanging = self
                    .mesh
                    .vertex_cells(a as usize)
                    .iter()
                    .copied()
                    .find(|&c| self.mesh.cells()[c as usize].contains(&b) && self.hangs_on_one_edge(c as usize));
                match hanging {
                    Some(c) => self.detach_on(c as usize),
                    None => Err(Rejected::Degenerate),
                }
            }
            r => r,
        };
        match result {
            Ok(()) => Ok(true),
            Err(why) if is_fold => Err(format!("{why:?}")),
            Err(_) => {
                self.counters.t1_rejected += 1;
                Ok(false)
            }
        }
    }

    /// Put vertices (stable ids) back where they were before this step's move, if that leaves
    /// their neighbourhood valid (only while the move can be undone).
    fn revert_move(&mut self, ids: &[u64]) -> bool {
        let Some(undo) = self.undo.take() else { return false };
        let done = self.revert_to(ids, &undo);
        self.undo = Some(undo);
        done
    }

    fn revert_to(&mut self, ids: &[u64], undo: &MoveUndo) -> bool {
        // The position of slot `s` (vertex `id`) before the move.
        let before = |s: u32, id: u64| match &undo.copy {
            // Slots shifted after the copy: the copy's slots are those of the move.
            Some((copy, _)) => copy.vertex_ids().iter().position(|&x| x == id).map(|p| undo.pos[p]),
            None => Some(undo.pos[s as usize]),
        };
        let mut slots: Vec<u32> = ids.iter().filter_map(|&id| self.slot_of(id)).collect();
        if slots.len() != ids.len() {
            return false;
        }
        // Undo the crossing's vertices, then grow the undone region ring by ring.
        for _ in 0..=REVERT_RINGS {
            slots.sort_unstable();
            slots.dedup();
            let old: Option<Vec<Vec2>> = slots.iter().map(|&s| before(s, self.mesh.vertex_ids()[s as usize])).collect();
            let Some(old) = old else { return false };
            let now: Vec<Vec2> = slots.iter().map(|&s| self.mesh.pos[s as usize]).collect();
            for (&s, p) in slots.iter().zip(old) {
                self.mesh.pos[s as usize] = p;
            }
            let mut cells: Vec<u32> = slots.iter().flat_map(|&s| self.mesh.vertex_cells(s as usize).to_vec()).collect();
            cells.sort_unstable();
            cells.dedup();
            if locally_valid(&self.mesh, &cells, &slots) && !star_edges_cross(&self.mesh, &slots) {
                self.touched.extend(cells);
                return true;
            }
            for (&s, p) in slots.iter().zip(now) {
                self.mesh.pos[s as usize] = p;
            }
            let ring: Vec<u32> = slots.iter().flat_map(|&s| self.mesh.neighbours(s)).collect();
            slots.extend(ring);
        }
        false
    }

    /// While a move can be undone: log the rings of the cells at vertex slots `a` and `b`, and
    /// their cell lists (all that a T1 of edge `a`–`b` can change but their positions).
    fn log_topology_at(&mut self, a: u32, b: u32) {
        let Some(undo) = self.undo.as_mut() else { return };
        let m = &self.mesh;
        for v in [a, b] {
            undo.log.push(Undone::Cells(v, m.vcells[v as usize].clone()));
            undo.log.extend(m.vcells[v as usize].iter().map(|&c| Undone::Ring(c, m.cells[c as usize].clone())));
        }
    }

    /// While a move can be undone, before the first change this move that shifts slots: keep
    /// the whole mesh (the log then covers only what came before).
    fn before_slots_shift(&mut self) {
        let Some(undo) = self.undo.as_mut() else { return };
        if undo.copy.is_none() {
            undo.copy = Some((MeshCopy::of(&self.mesh, self.spare.take()), undo.log.len()));
        }
    }

    /// Whether free-boundary cell slot `c` shares exactly one edge with other cells.
    fn hangs_on_one_edge(&self, c: usize) -> bool {
        let ring = &self.mesh.cells()[c];
        let n = ring.len();
        (0..n).filter(|&i| self.mesh.cell_with_directed_edge(ring[(i + 1) % n], ring[i]).is_some()).count() == 1
    }

    /// Detach cell slot `c` (see [`detach_cell`]), with its bookkeeping.
    fn detach_on(&mut self, c: usize) -> std::result::Result<(), Rejected> {
        self.before_slots_shift();
        let id = self.mesh.cell_ids()[c];
        detach_cell(&mut self.mesh, c)?;
        self.slots_shifted = true;
        self.counters.detached += 1;
        self.events.push(Event::Detach { step: self.step, cell: id });
        Ok(())
    }

    /// T2 on cell slot `c`, with its bookkeeping.
    fn t2_on(&mut self, c: usize) -> std::result::Result<(), Rejected> {
        self.before_slots_shift();
        let id = self.mesh.cell_ids()[c];
        apply_t2(&mut self.mesh, c)?;
        self.slots_shifted = true;
        self.counters.t2 += 1;
        let new_vertex = self.mesh.next_vertex_id - 1;
        self.events.push(Event::T2 { step: self.step, cell: id, new_vertex });
        Ok(())
    }

    /// Slot of a vertex id: by the id map built at the last full rebuild, checked, else a search.
    fn slot_of(&self, id: u64) -> Option<u32> {
        let ids = self.mesh.vertex_ids();
        match self.kernel.slot_of.get(id) {
            Some(s) if ids.get(s as usize) == Some(&id) => Some(s),
            _ => ids.iter().position(|&x| x == id).map(|s| s as u32),
        }
    }

    fn topology(&mut self, scan: &CellScan) -> Result<bool> {
        let mut changed = false;
        let ids = self.mesh.vertex_ids();
        let key = |a: u32, b: u32| {
            let (ia, ib) = (ids[a as usize], ids[b as usize]);
            (ia.min(ib), ia.max(ib))
        };
        // Folded edges must flip whatever their length: a fold is an edge that shrank
        // through zero within one step.
        let mut folded: Vec<(u64, u64)> = scan.folded.iter().map(|&(a, b)| key(a, b)).collect();
        let spans: HashMap<(u64, u64), Vec<u64>> =
            folded.iter().zip(&scan.fold_spans).map(|(&k, span)| (k, span.iter().map(|&v| ids[v as usize]).collect())).collect();
        folded.sort_unstable();
        folded.dedup();
        if self.cfg.t1_length == 0.0 {
            if let Some(&(ia, ib)) = folded.first() {
                return Err(self.diverged(format!("edge ({ia}, {ib}) folded over with T1 disabled; reduce dt or the motility")));
            }
        } else if !(scan.t1.is_empty() && folded.is_empty()) {
            let mut edges = folded.clone();
            for &c in &scan.t1 {
                let ring = &self.mesh.cells()[c as usize];
                let n = ring.len();
                for i in 0..n {
                    let (a, b) = (ring[i], ring[(i + 1) % n]);
                    if self.mesh.delta(a as usize, b as usize).norm() < self.cfg.t1_length {
                        edges.push(key(a, b));
                    }
                }
            }
            edges.sort_unstable();
            edges.dedup();
            let mut pending = Vec::new();
            for e in edges {
                let is_fold = folded.binary_search(&e).is_ok();
                match self.t1_on(e, is_fold) {
                    Ok(c) => changed |= c,
                    Err(why) => pending.push((e, why)),
                }
            }
            // A fold can block another (they share a cell): retry until no progress.
            while !pending.is_empty() {
                let before = pending.len();
                let mut still = Vec::new();
                for (e, _) in pending {
                    match self.t1_on(e, true) {
                        Ok(c) => changed |= c,
                        Err(why) => still.push((e, why)),
                    }
                }
                pending = still;
                if pending.len() == before {
                    // Last resort: undo this step's move of the vertices of the crossing.
                    for ((ia, ib), why) in std::mem::take(&mut pending) {
                        let span = spans.get(&(ia, ib)).cloned().unwrap_or_else(|| vec![ia, ib]);
                        if !self.revert_move(&span) {
                            return Err(self.diverged(format!("edge ({ia}, {ib}) folded over and the T1 that would resolve it was refused ({why}); reduce dt or the motility")));
                        }
                        changed = true;
                        self.counters.folds_reverted += 1;
                    }
                }
            }
        }
        if self.cfg.t2_area > 0.0 && !scan.t2.is_empty() {
            let mut cells: Vec<u64> = scan.t2.iter().map(|&c| self.mesh.cell_ids()[c as usize]).collect();
            cells.sort_unstable();
            for id in cells {
                let Some(c) = self.mesh.cell_ids().iter().position(|&x| x == id) else { continue };
                let ring = &self.mesh.cells()[c];
                if ring.len() != 3
                    || self.mesh.signed_area(c) >= self.cfg.t2_area
                    || ring.iter().any(|&v| self.clamped.contains(&self.mesh.vertex_ids()[v as usize]))
                {
                    continue;
                }
                match self.t2_on(c) {
                    Ok(()) => changed = true,
                    Err(_) => self.counters.t2_rejected += 1,
                }
            }
        }
        Ok(changed)
    }
}

/// Relative tolerance of the overlap guard (tighter than `Mesh::validate`'s 1e-8; rounding
/// of the area sum is far below it).
const TILING_TOLERANCE: f64 = 1e-9;

/// What undoes a move while its topology changes are made: the positions before it (by slot), the
/// rings and vertex cell lists its topology changes overwrote (in order), and from the first
/// change that shifts slots on, a copy of the whole mesh as it was then (with the length of
/// the log at that point; its slots are still those of the move).
#[derive(Debug)]
struct MoveUndo {
    pos: Vec<Vec2>,
    log: Vec<Undone>,
    copy: Option<(MeshCopy, usize)>,
}

/// An overwritten ring of a cell, or cell list of a vertex (slots).
#[derive(Debug)]
enum Undone {
    Ring(u32, crate::mesh::Ring),
    Cells(u32, crate::mesh::VertexCells),
}

impl MoveUndo {
    /// Put back the logged rings and cell lists (latest first) and the positions before the
    /// move; the mesh's positions take their place in `self.pos`.
    fn restore(&mut self, mesh: &mut Mesh) {
        for entry in self.log.drain(..).rev() {
            match entry {
                Undone::Ring(c, ring) => mesh.cells[c as usize] = ring,
                Undone::Cells(v, cells) => mesh.vcells[v as usize] = cells,
            }
        }
        std::mem::swap(&mut mesh.pos, &mut self.pos);
    }
}

/// The state at the start of a step, to return to if the step fails. The mesh is copied only
/// once the step changes what a failed move does not undo itself (else it is `None`: the mesh
/// is already the step's start).
#[derive(Debug)]
struct Snapshot {
    mesh: Option<MeshCopy>,
    counters: Counters,
    n_events: usize,
    /// The imposed shear's applied strain (all of the shear a step changes).
    applied: Option<f64>,
    rejected_in_a_row: u64,
}

/// A triangle with a folded edge is extruded if its area is below this many T2 thresholds.
const FOLDED_TRIANGLE_AREA: f64 = 4.0;

/// How many rings of neighbours the fold guard may add around a crossing it undoes.
const REVERT_RINGS: usize = 3;

/// Deepest halving of a step when a move fails (a step can end up as 2^3 = 8 moves).
const MAX_SUBSTEP_LEVEL: u32 = 3;

/// Consecutive rejected moves after which the run stops with a divergence error.
const MAX_REJECTED_IN_A_ROW: u64 = 200;

/// A dyadic part of a step: node `index` at halving `level`, covering
/// `[index, index + 1] / 2^level` of the step.
#[derive(Debug, Clone, Copy)]
struct Interval {
    level: u32,
    index: u64,
    start: f64,
}

impl Interval {
    const WHOLE: Interval = Interval { level: 0, index: 0, start: 0.0 };

    fn length(self) -> f64 {
        0.5f64.powi(self.level as i32)
    }

    fn half(self, which: u64) -> Interval {
        let h = 0.5 * self.length();
        Interval { level: self.level + 1, index: 2 * self.index + which, start: self.start + which as f64 * h }
    }
}

/// Everything a vertex update needs besides its force.
struct VertexCtx<'a> {
    key: StepKey,
    bridge: StepKey,
    /// The next step's noise key (Leimkuhler–Matthews), else None.
    next_key: Option<StepKey>,
    iv: Interval,
    /// Affine streaming `Δx = stream · y` of free vertices (box shear), 0 if none.
    stream: f64,
    /// Clamped vertices' target strain and fixed line `(ε, y0)` (clamped shear).
    clamp_shift: Option<(f64, f64)>,
    clamp_ref: &'a [Vec2],
    dt: f64,
    eta: f64,
    body: Option<PulsedShearForce>,
    lab: Option<&'a Field>,
    ids: &'a [u64],
}

impl VertexCtx<'_> {
    /// Noise displacement of vertex `id` over the interval, in units of the whole step's
    /// amplitude `sqrt(2 M dt / η)`: the step's draw `ξ`, split along the interval's path of
    /// halvings by a Brownian bridge — a half of an interval of length `h` with increment
    /// `W` gets `W/2 ± sqrt(h/4) ζ`, `ζ` keyed by (step, level, node, id). Leimkuhler–Matthews
    /// replaces the step's draw by `(ξ_n + ξ_{n+1})/2` before the split.
    #[inline(always)] // called once per vertex and step: no call overhead
    fn noise(&self, id: u64) -> Vec2 {
        let mut w = normals(self.key, id);
        if let Some(next) = self.next_key {
            w = (w + normals(next, id)) * 0.5;
        }
        let mut h = 1.0;
        for level in 0..self.iv.level {
            let node = self.iv.index >> (self.iv.level - level);
            let zeta = normals(self.bridge, id ^ ((u64::from(level) << 58) | (node << 32)).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let sign = if (self.iv.index >> (self.iv.level - level - 1)) & 1 == 0 { 1.0 } else { -1.0 };
            w = w * 0.5 + zeta * (sign * (h * 0.25f64).sqrt());
            h *= 0.5;
        }
        w
    }

    /// Whether [`Self::advance_plain`] moves every vertex that is not clamped as
    /// [`Self::advance`] does, and clamped vertices stay: no clamped shear, no streaming, no
    /// lab-frame field, no second noise key or sub-step, and no external or body force (none to
    /// add to a vertex's corner forces).
    fn is_plain(&self, ext: &[Vec2]) -> bool {
        self.clamp_shift.is_none()
            && self.stream == 0.0
            && self.lab.is_none()
            && self.next_key.is_none()
            && self.iv.level == 0
            && self.body.is_none()
            && ext.is_empty()
    }

    /// [`Self::advance`] of vertex `id` with noise amplitude `a`, in a plain move ([`Self::is_plain`]).
    #[inline(always)] // called once per vertex and step: no call overhead
    fn advance_plain<S: Space>(&self, space: S, r: Vec2, f: Vec2, a: f64, id: u64) -> Vec2 {
        let mut dr = f * (self.dt / self.eta);
        if a > 0.0 {
            dr += normals(self.key, id) * a; // `noise` of a whole step without a second key
        }
        space.wrap(r + dr)
    }

    /// `r + dt f / η + sqrt(2 M dt / η) ξ`, wrapped; clamped vertices stay.
    #[inline(always)] // called once per vertex and step: no call overhead
    fn advance<S: Space>(&self, space: S, r: Vec2, f: Vec2, v: usize, amp: &[f64], clamped: &[bool]) -> Vec2 {
        if !clamped.is_empty() && clamped[v] {
            return match self.clamp_shift {
                Some((e, y0)) => {
                    let q = self.clamp_ref[v];
                    space.wrap(Vec2::new(q.x + e * (q.y - y0), q.y))
                }
                None => r,
            };
        }
        let mut dr = f * (self.dt / self.eta);
        dr.x += self.stream * r.y;
        let a = match self.lab {
            Some(field) => (2.0 * field.at(r).unwrap_or(0.0) * self.dt / self.iv.length() / self.eta).sqrt(),
            None if amp.is_empty() => 0.0,
            None => amp[v],
        };
        if a > 0.0 {
            dr += self.noise(self.ids[v]) * a;
        }
        space.wrap(r + dr)
    }
}

/// The pair of standard normals of vertex `id` under `key`, as a vector.
#[inline(always)]
fn normals(key: StepKey, id: u64) -> Vec2 {
    let (x, y) = key.normal_pair(id);
    Vec2::new(x, y)
}

/// `r − r`: zero for a finite position, NaN in a non-finite coordinate.
#[allow(clippy::eq_op)] // on purpose: inf − inf and NaN − NaN are NaN
#[inline(always)]
fn nan_unless_finite(r: Vec2) -> Vec2 {
    r - r
}

/// One cell of the cell pass: unwrap its ring, write its corner forces to `out`, and flag
/// it in `scan` (inverted; short edge; small triangle; folded edges).
#[allow(clippy::too_many_arguments)]
#[inline]
fn scan_cell<S: Space>(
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
fn scan_cell_at<S: Space>(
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
fn scan_fixed<S: Space, const N: usize>(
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
fn unwrap_ring<S: Space, const N: usize>(space: S, loc: &[u32], at: &impl Fn(u32) -> Vec2) -> [Vec2; N] {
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
/// (in `out`) are computed: the boundary tension, and the flags in `scan`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn scan_ring(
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
    if bnd != 0 && model.boundary_tension > 0.0 {
        add_boundary_tension(model.boundary_tension, bnd, ring, out);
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
fn merge_scans(scans: impl IntoIterator<Item = impl std::ops::Deref<Target = CellScan>>) -> CellScan {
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

/// Split cells and vertex slots into `n` consecutive ranges ([`Part`]s) and locate every ring
/// corner in its part's positions (own vertices first, then the halo).
fn build_parts(k: &mut Kernel, nc: usize, nv: usize, n: usize) {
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
fn chunk_start(c: usize, nc: usize) -> usize {
    if c >= nc { nc } else { ((c + CELL_CHUNK / 2) / CELL_CHUNK * CELL_CHUNK).min(nc) }
}

/// Local indices of cell `c`'s ring corners in its part's positions; vertices new to the part
/// join its halo and the seam (both only grow until the next full rebuild).
fn locate_ring(k: &mut Kernel, c: usize) {
    let Some(p) = k.parts.iter().position(|part| c >= part.cells.0 && c < part.cells.1) else { return };
    let part = &mut k.parts[p];
    let (vs, ve) = part.verts;
    let (s, n) = (k.cell_off[c], k.cell_len[c] as usize);
    for i in s..s + n {
        let v = k.cell_vtx[i] as usize;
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

/// Free-boundary edges of cell slot `c` as a bit mask (bit `i`: edge `i → i+1`; none in a box).
fn boundary_mask(m: &Mesh, c: usize) -> u64 {
    if m.periodic_box().is_some() {
        return 0;
    }
    let ring = &m.cells()[c];
    let n = ring.len();
    (0..n.min(64)).filter(|&i| m.cell_with_directed_edge(ring[(i + 1) % n], ring[i]).is_none()).fold(0, |mask, i| mask | 1 << i)
}

/// The per-vertex force gather over the kernel's corner forces.
#[derive(Clone, Copy)]
struct Gather<'a> {
    off: &'a [usize],
    len: &'a [u32],
    idx: &'a [u32],
    corner: &'a [Vec2],
    ext: &'a [Vec2],
    body: Option<PulsedShearForce>,
}

impl<'a> Gather<'a> {
    fn new(k: &'a Kernel, body: Option<PulsedShearForce>) -> Self {
        Self { off: &k.vtx_off, len: &k.vtx_len, idx: &k.vtx_corner, corner: &k.corner, ext: &k.external, body }
    }

    /// `Σ corner[k − base]` over the corner indices `idx` (ascending cell order).
    #[inline(always)]
    fn sum(idx: &[u32], corner: &[Vec2], base: usize) -> Vec2 {
        let mut f = Vec2::zeros();
        for &k in idx {
            f += corner[k as usize - base];
        }
        f
    }

    /// `f` plus the external force on vertex `v` and the body force at `pos[v]`.
    #[inline(always)]
    fn add_applied(mut f: Vec2, ext: &[Vec2], body: Option<PulsedShearForce>, pos: &[Vec2], v: usize) -> Vec2 {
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
    fn force(&self, pos: &[Vec2], v: usize) -> Vec2 {
        let s = self.off[v];
        let f = Self::sum(&self.idx[s..s + self.len[v] as usize], self.corner, 0);
        Self::add_applied(f, self.ext, self.body, pos, v)
    }
}

/// One part of a fused move, shared by the threads: one takes its move, then any free one
/// scans its cells, a chunk of [`CELL_CHUNK`] cells at a time, so a part that runs late (its
/// thread started late, or shares its core with another process) is finished by the others.
struct PartJob<'a> {
    /// The part, its own new positions and its corner forces, until a thread takes its move.
    todo: Mutex<Option<PartSlices<'a>>>,
    /// What its move left, set by the thread that made it.
    moved: OnceLock<Moved<'a>>,
    /// The next chunk to claim.
    next: AtomicUsize,
    /// How many chunks are scanned.
    scanned: AtomicUsize,
}

/// A part, the new positions of its own vertices and its cells' corner forces.
type PartSlices<'a> = (&'a mut Part, &'a mut [Vec2], &'a mut [Vec2]);

/// A part after its move: its own and halo positions, the first vertex with a non-finite
/// position, and (if none) its chunks to scan.
struct Moved<'a> {
    own: &'a [Vec2],
    halo: &'a [Vec2],
    bad: Option<usize>,
    chunks: Vec<Chunk<'a>>,
}

/// A chunk of a part's cells: their range (from a multiple of [`CELL_CHUNK`]: its scan is
/// `Kernel::chunk_scans[cells.0 / CELL_CHUNK]`) and their corner forces (until a thread
/// claims them).
struct Chunk<'a> {
    cells: (usize, usize),
    out: Mutex<Option<&'a mut [Vec2]>>,
}

impl<'a> PartJob<'a> {
    fn new(part: &'a mut Part, own: &'a mut [Vec2], out: &'a mut [Vec2]) -> Self {
        Self { todo: Mutex::new(Some((part, own, out))), moved: OnceLock::new(), next: AtomicUsize::new(0), scanned: AtomicUsize::new(0) }
    }

    /// Whether its move and every chunk's scan are done.
    fn done(&self) -> bool {
        self.moved.get().is_some_and(|m| self.scanned.load(Ordering::Acquire) == m.chunks.len())
    }

    fn bad(&self) -> Option<usize> {
        self.moved.get().and_then(|m| m.bad)
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// One thread's share of the parts' jobs, from part `first` round the others: take a part's
/// move if no thread has (wait for it if one has), then scan its chunks that no thread has
/// claimed. Every thread of the move runs this; when all have returned, all is done. Which
/// thread does what changes no result: each move and each chunk's scan depends only on the
/// positions before the move.
fn share_parts<'a>(
    jobs: &[PartJob<'a>],
    first: usize,
    cell_off: &[usize],
    scans: &[Mutex<CellScan>],
    move_part: &(impl Fn(&mut Part, &mut [Vec2], &[Vec2]) -> Option<usize> + Sync),
    scan_chunk: &(impl Fn((usize, usize), &[Vec2], &[Vec2], &mut [Vec2], &mut Vec<Vec2>, CellScan) -> CellScan + Sync),
) {
    let n = jobs.len();
    let mut ring = Vec::with_capacity(16);
    for job in (0..n).map(|i| &jobs[(first + i) % n]) {
        let todo = lock(&job.todo).take();
        if let Some((part, own, out)) = todo {
            let bad = move_part(part, own, out);
            let mut chunks = Vec::new();
            if bad.is_none() {
                let (c0, c1) = part.cells;
                let mut rest = out;
                let mut c = c0;
                while c < c1 {
                    let e = ((c / CELL_CHUNK + 1) * CELL_CHUNK).min(c1);
                    let (head, tail) = std::mem::take(&mut rest).split_at_mut(cell_off[e] - cell_off[c]);
                    chunks.push(Chunk { cells: (c, e), out: Mutex::new(Some(head)) });
                    rest = tail;
                    c = e;
                }
            }
            let part: &'a Part = part;
            let _ = job.moved.set(Moved { own, halo: &part.halo_pos, bad, chunks });
        }
        let moved = loop {
            match job.moved.get() {
                Some(m) => break m,
                None => std::thread::yield_now(), // another thread is moving it
            }
        };
        while let Some(chunk) = moved.chunks.get(job.next.fetch_add(1, Ordering::AcqRel)) {
            if let Some(out) = lock(&chunk.out).take() {
                let mut slot = lock(&scans[chunk.cells.0 / CELL_CHUNK]);
                let mut scan = std::mem::take(&mut *slot);
                scan.clear();
                *slot = scan_chunk(chunk.cells, moved.own, moved.halo, out, &mut ring, scan);
                drop(slot);
                job.scanned.fetch_add(1, Ordering::Release);
            }
        }
    }
}

/// How long a thread waits awake at most ([`wait_awake`]).
const WARM_LIMIT: std::time::Duration = std::time::Duration::from_micros(500);

/// Wait until `done()`, at most [`WARM_LIMIT`], without sleeping: the thread yields in a loop,
/// so it gives way to any other runnable thread (two 2-thread runs on two cores gave the same
/// summed throughput as a pure spin, 3.19 against 3.20 × 10⁷).
fn wait_awake(done: impl Fn() -> bool) {
    let t0 = std::time::Instant::now();
    while !done() && t0.elapsed() < WARM_LIMIT {
        std::thread::yield_now();
    }
}

/// `jobs` jobs that keep workers of the current pool awake ([`wait_awake`]) until the returned
/// flag is set: rayon puts an idle worker to sleep after about 30 µs, and waking
/// it for the next move costs tens of µs on a virtual machine, longer than the serial part
/// (topology, scans) between two moves of a 4096-cell tissue. Timing only: no result changes.
fn keep_warm(jobs: usize) -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for _ in 0..jobs {
        let f = Arc::clone(&flag);
        rayon::spawn(move || wait_awake(|| f.load(Ordering::Acquire)));
    }
    flag
}

/// Fill `out[v] = update(v)` in parallel; returns the first vertex with a non-finite result.
fn par_vertices(out: &mut [Vec2], update: impl Fn(usize) -> Vec2 + Sync) -> Option<usize> {
    out.par_chunks_mut(VERTEX_CHUNK)
        .enumerate()
        .map(|(ci, chunk)| {
            let mut bad = None;
            for (i, slot) in chunk.iter_mut().enumerate() {
                let v = ci * VERTEX_CHUNK + i;
                let r = update(v);
                if !(r.x.is_finite() && r.y.is_finite()) && bad.is_none() {
                    bad = Some(v);
                }
                *slot = r;
            }
            bad
        })
        .reduce(
            || None,
            |a, b| match (a, b) {
                (Some(x), Some(y)) => Some(x.min(y)),
                (x, None) => x,
                (None, y) => y,
            },
        )
}

#[cfg(test)]
mod guard_tests {
    use super::*;

    fn ring(pts: &[(f64, f64)]) -> Vec<Vec2> {
        pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect()
    }

    fn may_self_intersect(r: &[Vec2]) -> bool {
        let model = Model::new(1.0, 1.0, 0.1, -0.74).expect("model");
        cell_corner_forces(&model, r, &mut vec![Vec2::zeros(); r.len()]).maybe_not_simple
    }

    /// The star test is sufficient: on random rings (5–8 corners jittered about a circle, many
    /// of them reflex, some crossing), no star-shaped ring has two edges that meet, and it
    /// spares most simple non-convex rings the O(n²) test.
    #[test]
    fn star_shaped_rings_never_cross() {
        use crate::rng::{CounterRng, Stream};
        let (mut star, mut simple, mut crossing) = (0, 0, 0);
        for k in 0..200_000u64 {
            let mut rng = CounterRng::new(11, k, Stream::VertexNoise, 0);
            let n = 5 + (k % 4) as usize;
            let jitter = 0.2 + 0.6 * ((k / 4) % 5) as f64 / 4.0;
            let r: Vec<Vec2> = (0..n)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    Vec2::new(a.cos() + jitter * rng.normal(), a.sin() + jitter * rng.normal())
                })
                .collect();
            let crosses = ring_crossing(&r).is_some();
            crossing += usize::from(crosses);
            if !crosses && may_self_intersect(&r) {
                simple += 1;
                star += usize::from(star_shaped(&r));
            }
            assert!(!(star_shaped(&r) && crosses), "star-shaped ring {k} crosses: {r:?}");
        }
        assert!(crossing > 10_000, "too few crossing rings to test: {crossing}");
        assert!(star * 2 > simple, "the star test spares only {star} of {simple} simple non-convex rings");
    }

    #[test]
    fn convex_rings_skip_the_simple_polygon_test() {
        let hex: Vec<Vec2> = (0..6).map(|i| Vec2::new((i as f64 * 1.047).cos(), (i as f64 * 1.047).sin())).collect();
        assert!(!may_self_intersect(&hex));
        assert!(ring_crossing(&hex).is_none());
        let tri = ring(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        assert!(!may_self_intersect(&tri));
    }

    #[test]
    fn a_pentagram_turns_left_everywhere_but_winds_twice() {
        let star: Vec<Vec2> = (0..5)
            .map(|i| Vec2::new((i as f64 * 4.0 * std::f64::consts::PI / 5.0).cos(), (i as f64 * 4.0 * std::f64::consts::PI / 5.0).sin()))
            .collect();
        assert!(star.windows(3).all(|w| (w[1] - w[0]).perp(&(w[2] - w[1])) > 0.0));
        assert!(may_self_intersect(&star));
        assert!(ring_crossing(&star).is_some());
    }

    #[test]
    fn reflex_rings_are_tested_and_only_crossings_count() {
        // A simple L-shaped hexagon (one reflex corner): tested, no crossing.
        let l = ring(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]);
        assert!(may_self_intersect(&l));
        assert!(ring_crossing(&l).is_none());
        // The notch pushed through the far side: edges 2 and 5 (non-adjacent, three apart) cross.
        let bad = ring(&[(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (-0.5, 1.2), (1.0, 2.0), (0.0, 2.0)]);
        assert!(may_self_intersect(&bad));
        let (i, j) = ring_crossing(&bad).expect("crossing");
        assert!(j >= i + 2 && !(i == 0 && j == 5));
        assert!(!star_shaped(&bad));
        let mut scan = CellScan::default();
        check_simple(&bad, 7, &mut scan);
        assert_eq!(scan.crossed.map(|(c, _, _)| c), Some(7));
    }

    #[test]
    fn the_tiling_guard_fails_a_cell_wider_than_half_the_box() {
        let mesh = Mesh::hexagonal(3, 4, true).expect("mesh");
        let cfg = SimConfig { threads: Some(1), ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, Model::new(1.0, 1.0, 0.1, -0.74).expect("model"), cfg).expect("sim");
        let b = sim.mesh.periodic_box().expect("box");
        let scan = sim.scan(b).expect("scan");
        assert!((scan.area_sum - b.area()).abs() < 1e-12 * b.area());
        assert!(sim.check_tiling(scan).is_ok());
        // A fake scan whose areas do not add up is a failed move naming a cell.
        let bad = CellScan { area_sum: b.area() * (1.0 + 1e-6), ..CellScan::default() };
        let e = sim.check_tiling(bad).expect_err("overlap").to_string();
        assert!(e.contains("cells overlap (cell "), "{e}");
    }

    #[test]
    fn validate_mode_rolls_back_to_the_step_before() {
        let mesh = Mesh::hexagonal(4, 4, false).expect("mesh");
        let cfg =
            SimConfig { threads: Some(1), validate_every_step: true, motility: Field::Uniform(0.01), seed: 3, ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, Model::new(1.0, 1.0, 0.1, -0.74).expect("model"), cfg).expect("sim");
        sim.run_steps(3).expect("steps");
        let (pos, counters) = (sim.mesh.pos.clone(), sim.counters());
        let snap = sim.snapshot();
        sim.run_steps(1).expect("step");
        let after = sim.mesh.pos.clone();
        sim.step -= 1;
        sim.roll_back(snap);
        assert_eq!((sim.step(), &sim.mesh.pos, sim.counters()), (3, &pos, counters));
        // The kernel is rebuilt: the same step again gives the same result.
        sim.run_steps(1).expect("step");
        assert_eq!(sim.mesh.pos, after);
    }

    /// Cost of the simple-polygon guard beside the corner forces, on the bench's fluid tissue
    /// (run with `cargo test --release -p vertex-core guard_cost -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn guard_cost() {
        let mesh = Mesh::hexagonal(64, 64, true).expect("mesh");
        let model = Model::new(1.0, 1.0, 0.1, -2.0 * 0.1 * 3.7).expect("model");
        let cfg = SimConfig { motility: Field::Uniform(0.01), t1_length: 0.04, threads: Some(1), seed: 1, ..SimConfig::default() };
        let mut sim = Simulation::new(mesh, model, cfg).expect("sim");
        sim.run_steps(3000).expect("warm-up");
        let rings: Vec<Vec<Vec2>> = (0..sim.mesh.n_cells()).map(|c| sim.mesh.ring_positions(c)).collect();
        let flags: Vec<bool> = rings.iter().map(|r| may_self_intersect(r)).collect();
        let flagged = flags.iter().filter(|&&f| f).count();
        let mut out = vec![Vec2::zeros(); 64];
        let (mut t_forces, mut t_guard, mut sink) = (0.0, 0.0, 0.0);
        for _ in 0..50 {
            let t = std::time::Instant::now();
            for r in &rings {
                sink += cell_corner_forces(&sim.model, r, &mut out).area;
            }
            t_forces += t.elapsed().as_secs_f64();
            let t = std::time::Instant::now();
            for (c, r) in rings.iter().enumerate() {
                let mut scan = CellScan::default();
                if flags[c] {
                    check_simple(r, c, &mut scan);
                }
                sink += scan.crossed.map_or(0.0, |x| x.1 as f64);
            }
            t_guard += t.elapsed().as_secs_f64();
        }
        let t = std::time::Instant::now();
        for _ in 0..20 {
            sim.run_steps(1).expect("step");
        }
        let t_step = t.elapsed().as_secs_f64() / 20.0;
        eprintln!(
            "cells {}, flagged {} ({:.1} %), corner forces {:.3} ms/pass, guard {:.3} ms/pass ({:.1} % of the forces, {:.2} % of a step of {:.3} ms) [{sink:.1}]",
            rings.len(),
            flagged,
            100.0 * flagged as f64 / rings.len() as f64,
            t_forces * 20.0,
            t_guard * 20.0,
            100.0 * t_guard / t_forces,
            100.0 * t_guard / 50.0 / t_step,
            t_step * 1e3
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use crate::rng::{CounterRng, Stream};
    use rand_core::RngCore;

    /// The id→slot index finds every id, as a table (dense ids) or a map (sparse ones).
    #[test]
    fn slot_index_finds_every_id() {
        let dense: Vec<u64> = (0..100).rev().collect();
        let sparse: Vec<u64> = (0..100).map(|i| i * 1_000_003 + 7).collect();
        for (ids, next, is_table) in [(dense, 100, true), (sparse, 99_000_305, false)] {
            let index = SlotIndex::new(&ids, next);
            assert_eq!(matches!(index, SlotIndex::Dense(_)), is_table);
            for (s, &id) in ids.iter().enumerate() {
                assert_eq!(index.get(id), Some(s as u32));
            }
            assert_eq!(index.get(next + 5), None);
        }
    }

    /// An undo copy gives back the mesh, adjacency included, also when refreshed in place.
    #[test]
    fn mesh_copies_give_the_mesh_back() {
        let mut sim = Simulation::new(
            Mesh::hexagonal(8, 8, false).unwrap(),
            Model::new(1.0, 1.0, 0.1, -0.74).unwrap(),
            SimConfig { threads: Some(1), motility: Field::Uniform(0.05), seed: 2, ..SimConfig::default() },
        )
        .unwrap();
        let first = sim.mesh.clone();
        sim.run_steps(2000).unwrap();
        assert!(sim.counters().t1 > 0);
        let copy = MeshCopy::of(&first, None);
        let refreshed = MeshCopy::of(&sim.mesh, Some(copy.clone()));
        for (back, mesh) in [(copy.into_mesh(), &first), (refreshed.into_mesh(), &sim.mesh)] {
            assert_eq!(back.fingerprint(), mesh.fingerprint());
            assert_eq!(back.vcells, mesh.vcells);
            assert_eq!(
                (back.next_vertex_id, back.next_cell_id, back.cell_ids()),
                (mesh.next_vertex_id, mesh.next_cell_id, mesh.cell_ids())
            );
            back.validate().unwrap();
        }
    }

    /// The fused Euler pass (one part per thread, halos recomputed) gives the bitwise-same
    /// trajectory for 1, 2 and 3 threads: a periodic fluid with T1s (4096 cells: 16 chunks, parts
    /// of 8 / 5–6 chunks) and a free explant with boundary T1s (1600 cells: 3 parts on 3 threads).
    #[test]
    fn fused_parts_are_thread_independent() {
        use crate::mesh::Mesh;
        use crate::motility::Field;
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        let run = |periodic: bool, threads: usize| {
            let (mesh, m, t1, steps) = if periodic {
                (Mesh::hexagonal(64, 64, true).unwrap(), 0.01, 0.04, 1500)
            } else {
                (Mesh::hexagonal(40, 40, false).unwrap(), 0.04, 0.08, 3000) // 3 parts on 3 or 4 threads
            };
            let cfg = SimConfig { motility: Field::Uniform(m), t1_length: t1, threads: Some(threads), seed: 5, ..SimConfig::default() };
            let mut sim = Simulation::new(mesh, model, cfg).unwrap();
            sim.run_steps(steps).unwrap();
            let bits: Vec<(u64, u64)> = sim.mesh().positions().iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect();
            (bits, sim.mesh().vertex_ids().to_vec(), sim.mesh().cells().to_vec(), sim.counters())
        };
        for periodic in [true, false] {
            let one = run(periodic, 1);
            assert!(one.3.t1 > 10 && (periodic || one.3.t1_boundary > 0), "{:?}", one.3);
            for threads in [2, 3, 4] {
                assert!(run(periodic, threads) == one, "periodic {periodic}: {threads} threads differ from 1");
            }
        }
    }

    /// Leimkuhler–Matthews is Euler's move with the noise `(ξ_n + ξ_{n+1})/2`: one step from
    /// the same state differs from Euler's by exactly `a ((ξ_n + ξ_{n+1})/2 − ξ_n)` per vertex
    /// (`a = sqrt(2 M dt / η)`), and without noise the two trajectories are bitwise the same.
    #[test]
    fn leimkuhler_matthews_is_euler_with_averaged_noise() {
        use crate::mesh::Mesh;
        use crate::motility::Field;
        use crate::rng::StepKey;
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        let cfg =
            |integrator, m: f64| SimConfig { motility: Field::Uniform(m), integrator, seed: 3, t1_length: 0.0, ..SimConfig::default() };
        let mesh = Mesh::hexagonal(6, 6, true).unwrap();
        let step = |integrator, m, steps| {
            let mut sim = Simulation::new(mesh.clone(), model, cfg(integrator, m)).unwrap();
            sim.run_steps(steps).unwrap();
            sim
        };
        let (e, l) = (step(Integrator::Euler, 0.0, 200), step(Integrator::LeimkuhlerMatthews, 0.0, 200));
        assert_eq!(e.mesh().positions(), l.mesh().positions());
        let (m, n) = (0.01, 7);
        let (e, l) = (step(Integrator::Euler, m, n), step(Integrator::LeimkuhlerMatthews, m, n));
        // The accumulated difference after n steps is the drift's response to a different
        // noise, so compare single steps from one state instead.
        let (mut e1, mut l1) = (
            Simulation::new(e.mesh().clone(), model, cfg(Integrator::Euler, m)).unwrap(),
            Simulation::new(e.mesh().clone(), model, cfg(Integrator::LeimkuhlerMatthews, m)).unwrap(),
        );
        assert!(l.mesh().positions() != e.mesh().positions());
        e1.run_steps(1).unwrap();
        l1.run_steps(1).unwrap();
        let a = (2.0 * m * SimConfig::default().dt / SimConfig::default().eta).sqrt();
        let (k0, k1) = (StepKey::new(3, 0, Stream::VertexNoise), StepKey::new(3, 1, Stream::VertexNoise));
        let pbox = e.mesh().space.unwrap();
        for (v, &id) in e1.mesh().vertex_ids().iter().enumerate() {
            let (x0, x1) = (normals(k0, id), normals(k1, id));
            let expected = ((x0 + x1) * 0.5 - x0) * a;
            let got = pbox.minimum_image(l1.mesh().positions()[v] - e1.mesh().positions()[v]);
            assert!((got - expected).norm() < 1e-12, "vertex {id}: {got:?} vs {expected:?}");
        }
        assert_eq!(Integrator::from_name("leimkuhler_matthews").unwrap(), Integrator::LeimkuhlerMatthews);
    }

    /// A plain move (no shear, lab field, sub-step or applied force; clamped vertices held)
    /// skips the general update's checks and gives bitwise what the general update gives: the
    /// same noisy fluid run, with every 10th vertex clamped, and a zero external force on every
    /// vertex (which takes the general update).
    #[test]
    fn plain_moves_match_the_general_update_bitwise() {
        use crate::mesh::Mesh;
        use crate::motility::Field;
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        for threads in [1, 2] {
            let cfg =
                SimConfig { motility: Field::Uniform(0.02), t1_length: 0.04, seed: 5, threads: Some(threads), ..SimConfig::default() };
            let mut plain = Simulation::new(Mesh::hexagonal(40, 40, true).unwrap(), model, cfg.clone()).unwrap();
            let mut general = Simulation::new(Mesh::hexagonal(40, 40, true).unwrap(), model, cfg).unwrap();
            let zero: Vec<(u64, Vec2)> = general.mesh().vertex_ids().iter().map(|&id| (id, Vec2::zeros())).collect();
            general.set_external_forces(&zero).unwrap();
            // Every 10th vertex held (a plain move holds them without the general update).
            let held: Vec<u64> = general.mesh().vertex_ids().iter().copied().step_by(10).collect();
            plain.set_clamped(&held).unwrap();
            general.set_clamped(&held).unwrap();
            plain.run_steps(400).unwrap();
            general.run_steps(400).unwrap();
            assert!(plain.counters().t1 > 20, "{:?}", plain.counters());
            assert_eq!(plain.mesh().fingerprint(), general.mesh().fingerprint(), "{threads} threads");
        }
    }

    /// The fold masks only skip tests that cannot succeed: on random rings (convex, bent,
    /// spiky and folded, with short edges), the masked tests (none for a convex ring) find
    /// exactly the folds that testing every edge and corner next to a sharp corner finds, in
    /// the same order.
    #[test]
    fn fold_masks_skip_no_fold() {
        let model = Model::new(1.0, 1.0, 0.1, -0.74).unwrap();
        let (mut rings, mut with_folds) = (0, 0);
        for case in 0..200_000u64 {
            let mut rng = CounterRng::new(7, case, Stream::VertexNoise, 0);
            let n = 4 + (rng.next_u64() % 7) as usize;
            let jitter = [0.0, 0.05, 0.3, 1.0][(rng.next_u64() % 4) as usize];
            let r: Vec<Vec2> = (0..n)
                .map(|i| {
                    let a = i as f64 * std::f64::consts::TAU / n as f64;
                    Vec2::new(a.cos() + jitter * rng.normal(), a.sin() + jitter * rng.normal())
                })
                .collect();
            let mut out = vec![Vec2::zeros(); n];
            let g = cell_corner_forces(&model, &r, &mut out);
            let mut filtered = Vec::new();
            folded_edges(&r, &g, |i, first, count| filtered.push((i, first, count)));
            // Every edge and corner next to a sharp corner, whether the ring is convex or not.
            let unit = |i: usize| (r[(i + 1) % n] - r[i]).normalize();
            let sharp = (0..n).fold(0u64, |m, i| m | u64::from(unit((i + n - 1) % n).dot(&unit(i)) < 0.0) << i);
            let mut all = Vec::new();
            if sharp != 0 {
                let edges = (sharp | sharp >> 1 | (sharp & 1) << (n - 1)) & ((1 << n) - 1);
                for j in crate::model::set_bits(edges | sharp) {
                    fold_tests(&r, j, edges >> j & 1 == 1, sharp >> j & 1 == 1, &mut |i, first, count| all.push((i, first, count)));
                }
            }
            assert_eq!(filtered, all, "ring {r:?}");
            rings += 1;
            with_folds += usize::from(!all.is_empty());
        }
        assert!(with_folds > rings / 20, "too few folded rings to be a test: {with_folds} of {rings}");
    }
}

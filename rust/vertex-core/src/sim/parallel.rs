//! How a fused move's work is shared by the threads: parts, halos, chunks, waiting and keeping
//! workers awake. Timing only: which thread does what changes no result (tested bitwise
//! against one thread).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock, PoisonError};

use rayon::prelude::*;

use crate::geometry::Vec2;

use super::kernel::{CELL_CHUNK, VERTEX_CHUNK};
use super::scan::CellScan;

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
pub(super) struct Part {
    pub(super) cells: (usize, usize),
    pub(super) verts: (usize, usize),
    pub(super) halo: Vec<u32>,
    /// New positions of the halo.
    pub(super) halo_pos: Vec<Vec2>,
    /// Halo size at the last rebuild (entries only join it in between, some go stale).
    pub(super) halo_built: usize,
}

/// One part of a fused move, shared by the threads: one takes its move, then any free one
/// scans its cells, a chunk of [`CELL_CHUNK`] cells at a time, so a part that runs late (its
/// thread started late, or shares its core with another process) is finished by the others.
pub(super) struct PartJob<'a> {
    /// The part, its own new positions and its corner forces, until a thread takes its move.
    pub(super) todo: Mutex<Option<PartSlices<'a>>>,
    /// What its move left, set by the thread that made it.
    pub(super) moved: OnceLock<Moved<'a>>,
    /// The next chunk to claim.
    pub(super) next: AtomicUsize,
    /// How many chunks are scanned.
    pub(super) scanned: AtomicUsize,
}

/// A part, the new positions of its own vertices and its cells' corner forces.
pub(super) type PartSlices<'a> = (&'a mut Part, &'a mut [Vec2], &'a mut [Vec2]);

/// A part after its move: its own and halo positions, the first vertex with a non-finite
/// position, and (if none) its chunks to scan.
pub(super) struct Moved<'a> {
    pub(super) own: &'a [Vec2],
    pub(super) halo: &'a [Vec2],
    pub(super) bad: Option<usize>,
    pub(super) chunks: Vec<Chunk<'a>>,
}

/// A chunk of a part's cells: their range (from a multiple of [`CELL_CHUNK`]: its scan is
/// `Kernel::chunk_scans[cells.0 / CELL_CHUNK]`) and their corner forces (until a thread
/// claims them).
pub(super) struct Chunk<'a> {
    pub(super) cells: (usize, usize),
    pub(super) out: Mutex<Option<&'a mut [Vec2]>>,
}

impl<'a> PartJob<'a> {
    pub(super) fn new(part: &'a mut Part, own: &'a mut [Vec2], out: &'a mut [Vec2]) -> Self {
        Self { todo: Mutex::new(Some((part, own, out))), moved: OnceLock::new(), next: AtomicUsize::new(0), scanned: AtomicUsize::new(0) }
    }

    /// Whether its move and every chunk's scan are done.
    pub(super) fn done(&self) -> bool {
        self.moved.get().is_some_and(|m| self.scanned.load(Ordering::Acquire) == m.chunks.len())
    }

    pub(super) fn bad(&self) -> Option<usize> {
        self.moved.get().and_then(|m| m.bad)
    }
}

pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// One thread's share of the parts' jobs, from part `first` round the others: take a part's
/// move if no thread has (wait for it if one has), then scan its chunks that no thread has
/// claimed. Every thread of the move runs this; when all have returned, all is done. Which
/// thread does what changes no result: each move and each chunk's scan depends only on the
/// positions before the move.
pub(super) fn share_parts<'a>(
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
pub(super) const WARM_LIMIT: std::time::Duration = std::time::Duration::from_micros(500);

/// Wait until `done()`, at most [`WARM_LIMIT`], without sleeping: the thread yields in a loop,
/// so it gives way to any other runnable thread (two 2-thread runs on two cores gave the same
/// summed throughput as a pure spin, 3.19 against 3.20 × 10⁷).
pub(super) fn wait_awake(done: impl Fn() -> bool) {
    let t0 = std::time::Instant::now();
    while !done() && t0.elapsed() < WARM_LIMIT {
        std::thread::yield_now();
    }
}

thread_local! {
    /// A one-thread pool whose only worker is this thread itself (None if the thread already
    /// works for another pool).
    static CALLING_THREAD: Option<rayon::ThreadPool> =
        rayon::ThreadPoolBuilder::new().num_threads(1).use_current_thread().build().ok();
}

/// Run `f` on the calling thread as the only worker of its own one-thread pool, so that the
/// parallel iterators inside run inline. `ThreadPool::install` instead hands `f` to a pool's
/// sleeping worker and sleeps until it is done: about 260 µs per call on a virtual machine
/// (`benchmarks/call_overhead.py`), the time of ten steps of a 100-cell tissue, paid by every
/// short `run_steps` of a protocol that samples between them. Where the thread works for another pool, `f` runs in that one.
pub(super) fn on_calling_thread<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    CALLING_THREAD.with(|pool| match pool {
        Some(p) => p.install(f),
        None => f(),
    })
}

/// `jobs` jobs that keep workers of the current pool awake ([`wait_awake`]) until the returned
/// flag is set: rayon puts an idle worker to sleep after about 30 µs, and waking
/// it for the next move costs tens of µs on a virtual machine, longer than the serial part
/// (topology, scans) between two moves of a 4096-cell tissue. Timing only: no result changes.
pub(super) fn keep_warm(jobs: usize) -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for _ in 0..jobs {
        let f = Arc::clone(&flag);
        rayon::spawn(move || wait_awake(|| f.load(Ordering::Acquire)));
    }
    flag
}

/// Fill `out[v] = update(v)` in parallel; returns the first vertex with a non-finite result.
pub(super) fn par_vertices(out: &mut [Vec2], update: impl Fn(usize) -> Vec2 + Sync) -> Option<usize> {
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

//! T1s computed side by side: the candidates of a settling round whose neighbourhoods (the
//! cells a T1 reads or writes, [`t1_neighbourhood`]) meet no other candidate's are computed
//! in parallel on copies of their neighbourhoods, read-only on the mesh ([`t1_in_copy`]), and
//! committed in id order among the others. A T1's outcome depends only on its neighbourhood,
//! which no other candidate writes, so the mesh, undo log, counters and events are bitwise
//! those of applying every candidate in id order on one thread, for any number of threads.
//! The rest (changes that touch the free boundary or shift slots, a fold's fallbacks when
//! none of its T1s is accepted, candidates whose neighbourhoods meet) stay on the serial
//! path. Reads the mesh; the commit writes it.

use std::sync::atomic::Ordering;

use rayon::prelude::*;

use crate::topology::{Rejected, T1Change, commit_t1, t1_in_copy, t1_neighbourhood};

use super::Simulation;
use super::config::Event;
use super::flip_flops;
use super::parallel::keep_warm;
use super::settle::{Candidate, FOLD_ATTEMPTS, PLAIN_ATTEMPT};

/// What a candidate computed side by side comes to.
#[derive(Debug)]
pub(super) enum Apart {
    /// Nothing to do (no longer an edge, not short, clamped).
    Nothing,
    /// The T1 is refused (counted), at vertex slots `a`, `b`.
    Refused(u32, u32),
    /// The T1's change (boxed: the other outcomes are small).
    Changed(Box<T1Change>),
}

/// Fewest candidates in a round for which they are computed side by side.
const MIN_APART: usize = 2;

impl Simulation {
    /// For each candidate edge (stable ids, sorted, with why it is one), its outcome if it is
    /// computed side by side, else `None`; empty on one thread (or with too few candidates).
    pub(super) fn t1s_apart(&mut self, edges: &[(u64, u64)], whys: &[Candidate]) -> Vec<Option<Apart>> {
        if self.kernel.parts.len() < 2 || edges.len() < MIN_APART || self.cfg.t1_length == 0.0 {
            return Vec::new();
        }
        let m = &self.mesh;
        let free = m.periodic_box().is_none();
        // Each candidate's neighbourhood, and the candidates that share a cell of theirs.
        let mut hoods: Vec<Option<(u32, u32, Vec<u32>)>> = Vec::with_capacity(edges.len());
        let mut seen: Vec<(u32, u32)> = Vec::new();
        for (i, &(ia, ib)) in edges.iter().enumerate() {
            // (A vertex gone from the mesh: the serial path does nothing, and writes nothing.)
            let (Some(a), Some(b)) = (self.slot_of(ia), self.slot_of(ib)) else {
                hoods.push(None);
                continue;
            };
            let mut cells = Vec::new();
            t1_neighbourhood(m, a, b, &mut cells);
            seen.extend(cells.iter().map(|&c| (c, i as u32)));
            hoods.push(Some((a, b, cells)));
        }
        seen.sort_unstable();
        let mut shared = vec![false; edges.len()];
        for w in seen.windows(2) {
            if w[0].0 == w[1].0 {
                shared[w[0].1 as usize] = true;
                shared[w[1].1 as usize] = true;
            }
        }
        // Side by side: alone in its neighbourhood and away from the free boundary (whose T1s
        // need a test of the whole boundary, and whose corner merges and detachments shift
        // slots).
        let work: Vec<(usize, u32, u32, Vec<u32>)> = hoods
            .into_iter()
            .enumerate()
            .filter_map(|(i, h)| {
                let (a, b, cells) = h?;
                let at_boundary =
                    free && [a, b].iter().any(|&v| m.vertex_cells(v as usize).iter().any(|&c| m.free_edges_of(c as usize) != 0));
                let ok = !shared[i] && !at_boundary;
                ok.then_some((i, a, b, cells))
            })
            .collect();
        if work.len() < MIN_APART {
            return Vec::new();
        }
        let (clamped, t1_length, new_length) = (&self.clamped, self.cfg.t1_length, self.cfg.t1_length * self.cfg.t1_reset_factor);
        let ids = m.vertex_ids();
        // As `t1_on`, on a copy of the candidate's neighbourhood; `None` where `t1_on` goes on
        // to what a copy does not cover (a fold's fallbacks and retries, a detachment).
        let outcome = |&(i, a, b, ref cells): &(usize, u32, u32, Vec<u32>)| -> (usize, Option<Apart>) {
            let fold = whys[i] == Candidate::Fold;
            if clamped.contains(&ids[a as usize]) || clamped.contains(&ids[b as usize]) {
                return (i, (!fold).then_some(Apart::Nothing));
            }
            if !m.neighbours(a).contains(&b) || (whys[i] == Candidate::Short && m.delta(a as usize, b as usize).norm() >= t1_length) {
                return (i, Some(Apart::Nothing));
            }
            let attempts = if fold { FOLD_ATTEMPTS } else { PLAIN_ATTEMPT };
            let done = match t1_in_copy(m, a, b, cells, new_length, attempts) {
                Ok(change) => Some(Apart::Changed(Box::new(change))),
                Err(_) if fold => None,
                // On a free boundary the serial path may detach a cell instead.
                Err(Rejected::Degenerate) if free => None,
                Err(_) => Some(Apart::Refused(a, b)),
            };
            (i, done)
        };
        // Release the workers kept awake since the last move, so that they take this work.
        if let Some(flag) = self.kernel.warm.take() {
            flag.store(true, Ordering::Release);
        }
        let t0 = self.kernel.region_seconds.is_some().then(std::time::Instant::now);
        let done: Vec<(usize, Option<Apart>)> = work.par_iter().with_max_len(1).map(outcome).collect();
        if let (Some(acc), Some(t0)) = (self.kernel.region_seconds.as_mut(), t0) {
            *acc += t0.elapsed().as_secs_f64();
        }
        if self.kernel.warm_jobs > 0 {
            self.kernel.warm = Some(keep_warm(self.kernel.warm_jobs));
        }
        let mut out: Vec<Option<Apart>> = (0..edges.len()).map(|_| None).collect();
        for (i, a) in done {
            out[i] = a;
        }
        out
    }

    /// Commit the outcome of candidate `e` computed side by side, with the bookkeeping of
    /// `t1_on`; whether the mesh changed.
    pub(super) fn commit_apart(&mut self, e: (u64, u64), t1: Apart) -> bool {
        match t1 {
            Apart::Nothing => false,
            Apart::Refused(a, b) => {
                self.log_topology_at(a, b);
                self.counters.t1_rejected += 1;
                false
            }
            Apart::Changed(change) => {
                let (a, b) = (change.a, change.b);
                let boundary = self.mesh.periodic_box().is_none() && (self.mesh.is_boundary_vertex(a) || self.mesh.is_boundary_vertex(b));
                self.log_topology_at(a, b);
                let lost = flip_flops::sides(&self.mesh, a, b);
                commit_t1(&mut self.mesh, &change);
                self.touched.extend_from_slice(self.mesh.vertex_cells(a as usize));
                self.touched.extend_from_slice(self.mesh.vertex_cells(b as usize));
                self.counters.t1 += 1;
                self.counters.t1_boundary += u64::from(boundary);
                let gained = flip_flops::sides(&self.mesh, a, b);
                self.events.push(Event::T1 { step: self.step, vertices: e, boundary, lost, gained });
                true
            }
        }
    }
}

//! The topology policy after a move: T1 on short and folded edges (or a corner merge, or a
//! detachment at the free boundary), T2 on small triangles, in stable-id order; the fold
//! guard's last resorts; rescans of the touched cells until no fold remains. Changes the mesh
//! and logs what its changes overwrite in the move's undo.

use std::collections::HashMap;

use crate::error::Result;
use crate::geometry::Space;
use crate::topology::{Rejected, apply_t1_at, apply_t2, detach_cell, merge_corner};

use super::Simulation;
use super::config::Event;
use super::crossing;
use super::flip_flops;
use super::scan::CellScan;
use crate::error::Divergence;

/// The T1 of an edge that is not a fold: centred on the edge, at the reset length.
pub(super) const PLAIN_ATTEMPT: &[(bool, f64)] = &[(false, 1.0)];
/// The T1s tried in turn on a folded edge (whose end points are out of place): centred on the
/// edge, then on its four neighbours at the reset length, a half and a quarter of it.
pub(super) const FOLD_ATTEMPTS: &[(bool, f64)] = &[(false, 1.0), (true, 1.0), (true, 0.5), (true, 0.25)];

/// A fold whose T1 was refused (stable ids of its edge), and why: retried after the pass.
pub(super) type RefusedFold = ((u64, u64), Rejected);

/// Why an edge is a T1 candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Candidate {
    /// Shorter than the threshold (checked again before its T1).
    Short,
    /// Its length dipped below the threshold within the move (the crossing detector).
    Crossed,
    /// Folded over: it must flip, whatever its length.
    Fold,
}

impl Simulation {
    /// Topology changes for a scan, then a fresh cell pass if the mesh changed; repeated
    /// while folds remain (a change can uncover another fold), at most a few rounds.
    pub(super) fn settle<S: Space>(&mut self, space: S, first: CellScan) -> Result<()> {
        let mut scan = first;
        if self.cfg.t1_crossing {
            self.near_cells.clone_from(&scan.t1);
        }
        let crossing_candidates = self.crossing.as_ref().is_some_and(|c| !c.start_cells.is_empty());
        if scan.t1.is_empty() && scan.t2.is_empty() && scan.folded.is_empty() && !crossing_candidates {
            self.crossing = None;
            return Ok(());
        }
        for _ in 0..8 {
            if !self.topology(&scan)? {
                return if scan.folded.is_empty() { Ok(()) } else { Err(self.diverged(Divergence::FoldUnresolved)) };
            }
            let mut cells = std::mem::take(&mut self.touched);
            cells.sort_unstable();
            cells.dedup();
            let full = std::mem::take(&mut self.slots_shifted) || !self.patch(&cells);
            let rescanned = if full {
                self.compile();
                self.scan(space)
            } else {
                self.scan_cells(space, &cells)
            };
            scan = rescanned?;
            if self.cfg.t1_crossing {
                // The cells near the threshold now: the rescanned ones' flags replace theirs.
                if full {
                    self.near_cells.clone_from(&scan.t1);
                } else {
                    self.near_cells.retain(|c| cells.binary_search(c).is_err());
                    self.near_cells.extend_from_slice(&scan.t1);
                    self.near_cells.sort_unstable();
                }
            }
            cells.clear();
            self.touched = cells; // kept for its allocation
            if scan.folded.is_empty() {
                return Ok(());
            }
            scan.t1.clear();
            scan.t2.clear();
        }
        Err(self.diverged(Divergence::FoldsRemain))
    }

    /// T1 (or a corner merge) on the edge between stable ids `e`. `Ok(changed)`; an `Err`
    /// only for a fold that could not be resolved (ordinary refusals are counted).
    pub(super) fn t1_on(&mut self, e: (u64, u64), why: Candidate) -> std::result::Result<bool, Rejected> {
        let is_fold = why == Candidate::Fold;
        let (ia, ib) = e;
        let (Some(a), Some(b)) = (self.slot_of(ia), self.slot_of(ib)) else { return Ok(false) };
        if self.clamped.contains(&ia) || self.clamped.contains(&ib) {
            return if is_fold { Err(Rejected::Clamped) } else { Ok(false) };
        }
        // An earlier change this step may have moved or reconnected these vertices.
        if !self.mesh.neighbours(a).contains(&b)
            || (why == Candidate::Short && self.mesh.delta(a as usize, b as usize).norm() >= self.cfg.t1_length)
        {
            return Ok(false);
        }
        let boundary = self.mesh.periodic_box().is_none() && (self.mesh.is_boundary_vertex(a) || self.mesh.is_boundary_vertex(b));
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
            let lost = flip_flops::sides(&self.mesh, a, b);
            let new_length = self.cfg.t1_length * self.cfg.t1_reset_factor;
            let attempts = if is_fold { FOLD_ATTEMPTS } else { PLAIN_ATTEMPT };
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
                let gained = flip_flops::sides(&self.mesh, a, b);
                self.events.push(Event::T1 { step: self.step, vertices: (ia, ib), boundary, lost, gained });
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
            Err(why) if is_fold => Err(why),
            Err(_) => {
                self.counters.t1_rejected += 1;
                Ok(false)
            }
        }
    }

    /// Whether free-boundary cell slot `c` shares exactly one edge with other cells.
    pub(super) fn hangs_on_one_edge(&self, c: usize) -> bool {
        self.mesh.cells()[c].len() - self.mesh.free_edges_of(c).count_ones() as usize == 1
    }

    /// Detach cell slot `c` (see [`detach_cell`]), with its bookkeeping.
    pub(super) fn detach_on(&mut self, c: usize) -> std::result::Result<(), Rejected> {
        self.before_slots_shift();
        let id = self.mesh.cell_ids()[c];
        detach_cell(&mut self.mesh, c)?;
        self.slots_shifted = true;
        self.counters.detached += 1;
        self.events.push(Event::Detach { step: self.step, cell: id });
        Ok(())
    }

    /// T2 on cell slot `c`, with its bookkeeping.
    pub(super) fn t2_on(&mut self, c: usize) -> std::result::Result<(), Rejected> {
        self.before_slots_shift();
        let id = self.mesh.cell_ids()[c];
        apply_t2(&mut self.mesh, c)?;
        self.slots_shifted = true;
        self.counters.t2 += 1;
        let new_vertex = self.mesh.next_vertex_id - 1;
        self.events.push(Event::T2 { step: self.step, cell: id, new_vertex });
        Ok(())
    }

    /// One pass of T1s over the candidate `edges` (stable ids, sorted) with why each is one, in
    /// id order: those whose neighbourhoods are disjoint from every other candidate's are
    /// computed side by side (on two or more threads), the rest as they come. Whether the mesh
    /// changed, and the folds refused (to retry).
    pub(super) fn t1_pass(&mut self, edges: Vec<(u64, u64)>, whys: Vec<Candidate>) -> (bool, Vec<RefusedFold>) {
        let mut changed = false;
        let mut apart = self.t1s_apart(&edges, &whys);
        let (nv, nc) = (self.mesh.n_vertices(), self.mesh.n_cells());
        let mut pending = Vec::new();
        for (i, (e, why)) in edges.into_iter().zip(whys).enumerate() {
            // (Slots computed before a change that shifted them are stale.)
            let done = apart.get_mut(i).and_then(Option::take).filter(|_| (nv, nc) == (self.mesh.n_vertices(), self.mesh.n_cells()));
            if let Some(t) = self.timers.as_mut() {
                *(if done.is_some() { &mut t.t1_apart } else { &mut t.t1_serial }) += 1;
            }
            let result = match done {
                Some(t1) => Ok(self.commit_apart(e, t1)),
                None => self.t1_on(e, why),
            };
            match result {
                Ok(c) => changed |= c,
                Err(why) => pending.push((e, why)),
            }
        }
        (changed, pending)
    }

    /// T1 and T2 on the flagged candidates, in sorted stable-id order. Returns whether the mesh
    /// changed.
    pub(super) fn topology(&mut self, scan: &CellScan) -> Result<bool> {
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
                return Err(self.diverged(Divergence::FoldWithT1Disabled { edge: (ia, ib) }));
            }
        } else if !(scan.t1.is_empty() && folded.is_empty() && self.crossing.is_none()) {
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
            let crossed = self.crossed_edges();
            edges.extend_from_slice(&crossed);
            edges.sort_unstable();
            edges.dedup();
            let whys: Vec<Candidate> = edges
                .iter()
                .map(|e| {
                    if folded.binary_search(e).is_ok() {
                        Candidate::Fold
                    } else if crossed.binary_search(e).is_ok() {
                        Candidate::Crossed
                    } else {
                        Candidate::Short
                    }
                })
                .collect();
            let (c, mut pending) = self.t1_pass(edges, whys);
            changed |= c;
            // A fold can block another (they share a cell): retry until no progress.
            while !pending.is_empty() {
                let before = pending.len();
                let mut still = Vec::new();
                for (e, _) in pending {
                    match self.t1_on(e, Candidate::Fold) {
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
                            return Err(self.diverged(Divergence::FoldRefused { edge: (ia, ib), why }));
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

    /// The crossing detector's T1s of this move (see [`crossing`]): the edges of the cells near
    /// the threshold at either end of the move that are above it at the end and whose bridge
    /// entered it, sorted by stable ids. Only in a move's first round of changes (the slots
    /// are still those of the move; its undo holds the positions before it).
    fn crossed_edges(&mut self) -> Vec<(u64, u64)> {
        let Some(cm) = self.crossing.take() else { return Vec::new() };
        let Some(undo) = self.undo.as_ref() else { return Vec::new() };
        let (m, k, l) = (&self.mesh, &self.kernel, self.cfg.t1_length);
        let delta = self.t1_flag - l;
        let mut cells = cm.start_cells;
        cells.extend_from_slice(&self.near_cells);
        cells.sort_unstable();
        cells.dedup();
        let ids = m.vertex_ids();
        let before = |a: u32, b: u32| {
            let d = undo.pos[b as usize] - undo.pos[a as usize];
            cm.box_before.map_or(d, |bx| bx.minimum_image(d))
        };
        // Per-component variance of a vertex's noise over the move (0 if clamped).
        let var = |v: u32| {
            let held = !k.clamped.is_empty() && k.clamped[v as usize];
            if held || k.amp.is_empty() { 0.0 } else { k.amp[v as usize].powi(2) * cm.h }
        };
        // Each edge once, from its lower id to its higher (the draws, midpoints included, are
        // those of one orientation).
        let mut edges = Vec::new();
        for &c in &cells {
            let ring = &m.cells()[c as usize];
            let n = ring.len();
            for i in 0..n {
                let (a, b) = (ring[i], ring[(i + 1) % n]);
                let (ia, ib) = (ids[a as usize], ids[b as usize]);
                edges.push(if ia < ib { (ia, ib, a, b) } else { (ib, ia, b, a) });
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mut out = Vec::new();
        for (lo, hi, a, b) in edges {
            let e1 = m.delta(a as usize, b as usize);
            let e0 = before(a, b);
            let (d0, d1) = (e0.norm() - l, e1.norm() - l);
            if d1 < 0.0 || (d0 > delta && d1 > delta) {
                continue; // short already, or too far at both ends to have crossed
            }
            let mut rng = cm.key.rng(crossing::edge_key(lo, hi, cm.node));
            if crossing::crosses(e0, e1, var(a) + var(b), l, &mut rng) {
                out.push((lo, hi));
            }
        }
        out
    }
}

/// A triangle with a folded edge is extruded if its area is below this many T2 thresholds.
pub(super) const FOLDED_TRIANGLE_AREA: f64 = 4.0;

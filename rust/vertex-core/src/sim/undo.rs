//! What returns a failed move or step to its start: a move's undo log (the positions before
//! it, the rings and cell lists its topology changes overwrote, a whole copy only from the
//! first change that shifts slots), the step's snapshot, and the fold guard's local undo of a
//! move around a crossing. Writes the mesh only through its undo API.

use crate::geometry::{PeriodicBox, Vec2};
use crate::mesh::{Mesh, MeshCopy};
use crate::topology::{locally_valid, star_edges_cross};

use super::Simulation;
use super::config::Counters;

/// What undoes a move while its topology changes are made: the positions before it (by slot), the
/// rings and vertex cell lists its topology changes overwrote (in order), and from the first
/// change that shifts slots on, a copy of the whole mesh as it was then (with the length of
/// the log at that point; its slots are still those of the move).
#[derive(Debug)]
pub(super) struct MoveUndo {
    pub(super) pos: Vec<Vec2>,
    pub(super) log: Vec<Undone>,
    pub(super) copy: Option<(MeshCopy, usize)>,
}

/// An overwritten ring of a cell, or cell list of a vertex (slots).
#[derive(Debug)]
pub(super) enum Undone {
    Ring(u32, crate::mesh::Ring),
    Cells(u32, crate::mesh::VertexCells),
}

impl MoveUndo {
    /// The undo of a move whose input positions are `pos` (by slot), before any change.
    pub(super) fn new(pos: Vec<Vec2>) -> Self {
        Self { pos, log: Vec::new(), copy: None }
    }

    /// Put back the logged rings and cell lists (latest first) and the positions before the
    /// move; the mesh's positions take their place in `self.pos`.
    pub(super) fn restore(&mut self, mesh: &mut Mesh) {
        for entry in self.log.drain(..).rev() {
            match entry {
                Undone::Ring(c, ring) => mesh.restore_ring(c, ring),
                Undone::Cells(v, cells) => mesh.restore_vertex_cells(v, cells),
            }
        }
        mesh.swap_positions(&mut self.pos);
    }
}

/// The state at the start of a step, to return to if the step fails. The mesh is copied only
/// once the step changes what a failed move does not undo itself (else it is `None`: the mesh
/// is already the step's start).
#[derive(Debug)]
pub(super) struct Snapshot {
    pub(super) mesh: Option<MeshCopy>,
    pub(super) counters: Counters,
    pub(super) n_events: usize,
    /// The imposed shear's applied strain (all of the shear a step changes).
    pub(super) applied: Option<f64>,
    pub(super) rejected_in_a_row: u64,
}

impl Simulation {
    /// A move and its topology changes are kept: the undo's buffers go back to the kernel.
    pub(super) fn keep_move(&mut self, undo: MoveUndo) {
        self.kernel.trial = undo.pos; // the next move's output
        self.kernel.trial.resize(self.mesh.n_vertices(), Vec2::zeros());
        if let Some((copy, _)) = undo.copy {
            self.spare = Some(copy);
        }
    }

    /// A move's topology changes failed: the mesh, box, counters (but the cost of the attempt)
    /// and events as before the move, `counters` and `n_events` being those of then.
    pub(super) fn undo_move(&mut self, mut undo: MoveUndo, box_before: Option<PeriodicBox>, counters: Counters, n_events: usize) {
        if let Some((copy, logged)) = undo.copy.take() {
            let after = std::mem::replace(&mut self.mesh, copy.into_mesh());
            self.spare = Some(MeshCopy::from_mesh(after));
            undo.log.truncate(logged);
        }
        undo.restore(&mut self.mesh);
        self.kernel.trial = undo.pos;
        self.mesh.set_box_unchecked(box_before);
        let c = self.counters;
        // The cost of the failed attempt stays counted.
        self.counters =
            Counters { substeps: c.substeps, newton_iterations: c.newton_iterations, linear_iterations: c.linear_iterations, ..counters };
        self.events.truncate(n_events);
        self.touched.clear();
        self.slots_shifted = false;
        self.compile();
    }

    /// What [`Self::roll_back`] needs to return to the current state.
    #[cfg(test)]
    pub(super) fn snapshot(&self) -> Snapshot {
        self.snapshot_with(Some(MeshCopy::of(&self.mesh, None)))
    }

    pub(super) fn snapshot_with(&self, mesh: Option<MeshCopy>) -> Snapshot {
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
    pub(super) fn keep_step_start(&mut self) {
        if let Some(start) = self.step_start.as_mut().filter(|s| s.mesh.is_none()) {
            start.mesh = Some(MeshCopy::of(&self.mesh, self.step_copy.take()));
        }
    }

    pub(super) fn roll_back(&mut self, s: Snapshot) {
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

    /// Put vertices (stable ids) back where they were before this step's move, if that leaves
    /// their neighbourhood valid (only while the move can be undone).
    pub(super) fn revert_move(&mut self, ids: &[u64]) -> bool {
        let Some(undo) = self.undo.take() else { return false };
        let done = self.revert_to(ids, &undo);
        self.undo = Some(undo);
        done
    }

    pub(super) fn revert_to(&mut self, ids: &[u64], undo: &MoveUndo) -> bool {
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
            let now: Vec<Vec2> = slots.iter().map(|&s| self.mesh.positions()[s as usize]).collect();
            for (&s, p) in slots.iter().zip(old) {
                self.mesh.move_vertex(s, p);
            }
            let mut cells: Vec<u32> = slots.iter().flat_map(|&s| self.mesh.vertex_cells(s as usize).to_vec()).collect();
            cells.sort_unstable();
            cells.dedup();
            if locally_valid(&self.mesh, &cells, &slots) && !star_edges_cross(&self.mesh, &slots) {
                self.touched.extend(cells);
                return true;
            }
            for (&s, p) in slots.iter().zip(now) {
                self.mesh.move_vertex(s, p);
            }
            let ring: Vec<u32> = slots.iter().flat_map(|&s| self.mesh.neighbours(s)).collect();
            slots.extend(ring);
        }
        false
    }

    /// While a move can be undone: log the rings of the cells at vertex slots `a` and `b`, and
    /// their cell lists (all that a T1 of edge `a`–`b` can change but their positions).
    pub(super) fn log_topology_at(&mut self, a: u32, b: u32) {
        let Some(undo) = self.undo.as_mut() else { return };
        let m = &self.mesh;
        for v in [a, b] {
            undo.log.push(Undone::Cells(v, m.vertex_cells(v as usize).into()));
            undo.log.extend(m.vertex_cells(v as usize).iter().map(|&c| Undone::Ring(c, m.cells()[c as usize].clone())));
        }
    }

    /// While a move can be undone, before the first change this move that shifts slots: keep
    /// the whole mesh (the log then covers only what came before).
    pub(super) fn before_slots_shift(&mut self) {
        let Some(undo) = self.undo.as_mut() else { return };
        if undo.copy.is_none() {
            undo.copy = Some((MeshCopy::of(&self.mesh, self.spare.take()), undo.log.len()));
        }
    }
}

/// How many rings of neighbours the fold guard may add around a crossing it undoes.
pub(super) const REVERT_RINGS: usize = 3;

//! One step, and what happens when a move fails: the recovery ladder.
//!
//! ```text
//! run_steps(n):   n × one_step()
//! one_step:       step_in(the mesh's space: plane or periodic box)
//! step_in:        keep the step's start (a mesh copy only where a move's undo does not
//!                 cover it); if the kernel is stale: cell pass, settle;
//!                 advance_interval(whole step); debug mode: validate the mesh;
//!                 on failure: roll back to the step's start (nothing recorded is lost)
//! advance_interval(iv):
//!                 move_and_settle(iv); if it diverges: the two halves of iv, the noise
//!                 split by a Brownian bridge, down to 1/8 of a step; a 1/8 part that still
//!                 fails is rejected (the state as before it), at most 200 in a row
//! move_and_settle(iv):
//!   drive:        body force if on, lab-frame field, shear streaming or clamp targets, box
//!   move:         integrate::advance (Euler / Leimkuhler–Matthews fused with the cell pass;
//!                 Heun; implicit) → new positions; a non-finite one fails the move
//!   cell pass:    corner forces at the new positions; inverted cells, short edges, small
//!                 triangles, folds, self-crossings; boundary contacts; the box's tiling
//!   settle:       T1 (and corner merges, detachments) on short and folded edges, T2 on small
//!                 triangles, in stable-id order; rescan the touched cells; repeat while folds
//!                 remain; a fold no T1 resolves is undone locally (the fold guard)
//!   on failure:   undo the move from its log (positions, rings, cell lists)
//! step += 1
//! ```

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::geometry::{Plane, Space};
use crate::mesh::MeshCopy;

use super::Simulation;
use super::crossing::CrossingMove;
use super::driving::Drive;
use super::integrate::{self, Interval, MoveFailure, VertexCtx};
use super::parallel;
use super::undo::MoveUndo;
use crate::error::Divergence;
use crate::rng::{StepKey, Stream};

/// Deepest halving of a step when a move fails (a step can end up as 2^3 = 8 moves).
const MAX_SUBSTEP_LEVEL: u32 = 3;

/// Consecutive rejected moves after which the run stops with a divergence error.
const MAX_REJECTED_IN_A_ROW: u64 = 200;

impl Simulation {
    /// Advance `n` steps. On a divergence the state is that of the last valid step, even when
    /// the failed step had already made some of its half-moves.
    pub fn run_steps(&mut self, n: u64) -> Result<()> {
        let t0 = self.timers.is_some().then(std::time::Instant::now);
        let result = self.on_threads(|sim| (0..n).try_for_each(|_| sim.one_step()));
        if let (Some(t), Some(t0)) = (self.timers.as_mut(), t0) {
            t.step += t0.elapsed().as_secs_f64();
            t.steps += n;
        }
        result
    }

    /// Run `f` on this simulation's threads: in its pool, or (one thread) on the calling thread.
    pub(super) fn on_threads<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        match self.pool.as_ref().map(Arc::clone) {
            Some(pool) => pool.install(|| f(self)),
            None => parallel::on_calling_thread(|| f(self)),
        }
    }

    fn one_step(&mut self) -> Result<()> {
        match self.mesh.periodic_box() {
            None => self.step_in(Plane),
            Some(b) => self.step_in(b),
        }
    }

    /// The divergence error of `cause` at the current step.
    pub(super) fn diverged(&self, cause: Divergence) -> Error {
        Error::Diverged { step: self.step, time: self.time(), cell: cause.cell(), cause }
    }

    /// One step; if it fails, the state is as at its start. A failed move undoes itself, so
    /// the mesh is copied only before what a move's undo does not cover: the settling of a
    /// stale scan, and the half-moves of a split step (in debug mode, before every step).
    fn step_in<S: Space>(&mut self, space: S) -> Result<()> {
        let copy = self.cfg.validate_every_step || !self.kernel.fresh;
        let mesh = copy.then(|| MeshCopy::of(&self.mesh, self.step_copy.take()));
        self.step_start = Some(self.snapshot_with(mesh));
        let result = self.settle_stale(space).and_then(|()| self.advance_interval(space, Interval::WHOLE)).and_then(|()| {
            // Debug mode: the step is committed (and counted) only if the mesh it leaves is valid.
            if self.cfg.validate_every_step {
                self.mesh.validate().map_err(|e| self.diverged(Divergence::InvalidMesh(e.to_string())))?;
            }
            Ok(())
        });
        let start = self.step_start.take().expect("kept through the step");
        match result {
            Ok(()) => {
                self.step_copy = start.mesh.or(self.step_copy.take());
                self.step += 1;
                self.count_flip_flops(start.n_events);
                Ok(())
            }
            Err(e) => {
                self.roll_back(start);
                Err(e)
            }
        }
    }

    /// If the kernel's corner forces are stale (after a rebuild), a cell pass and the topology
    /// changes it calls for.
    fn settle_stale<S: Space>(&mut self, space: S) -> Result<()> {
        if self.kernel.fresh {
            return Ok(());
        }
        let scan = self.scan(space)?;
        self.settle(space, scan)
    }

    /// Move through one interval of the step; if that fails (a fold that cannot be resolved,
    /// an inverted cell, a non-finite position), undo it and take its two halves instead, with
    /// the noise split by a Brownian bridge (so the step's total noise is unchanged), down to
    /// [`MAX_SUBSTEP_LEVEL`] halvings.
    fn advance_interval<S: Space>(&mut self, space: S, iv: Interval) -> Result<()> {
        match self.move_and_settle(space, iv) {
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
            Err(Error::Diverged { step, time, cell, cause }) => {
                self.counters.moves_rejected += 1;
                self.rejected_in_a_row += 1;
                if self.rejected_in_a_row > MAX_REJECTED_IN_A_ROW {
                    let cause = Divergence::RejectedInARow { cause: Box::new(cause), moves: MAX_REJECTED_IN_A_ROW };
                    return Err(Error::Diverged { step, time, cell, cause });
                }
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    /// One move over interval `iv` and the topology it calls for; on failure the state
    /// (positions, topology, counters, events) is as before the call.
    fn move_and_settle<S: Space>(&mut self, space: S, iv: Interval) -> Result<()> {
        self.settle_stale(space)?;
        let t = self.time() + iv.start * self.cfg.dt;
        let box_before = self.mesh.periodic_box();
        let drive = Drive::new(&self.cfg, self.shear.as_ref(), self.body, t, iv.length(), box_before);
        let strain_end = drive.strain_end;
        let space = space.refreshed(drive.box_after);
        let clamp_ref = self.kernel.clamp_ref.clone(); // empty unless a clamped shear runs
        let ctx = VertexCtx::new(&self.cfg, self.step, iv, &drive, &clamp_ref, self.mesh.vertex_ids());
        let moved = integrate::advance(
            self.cfg.integrator,
            space,
            &self.model,
            &self.cfg,
            &mut self.kernel,
            self.mesh.positions(),
            &ctx,
            self.t1_flag,
            &mut self.counters,
        );
        let fused = match moved {
            Ok(fused) => fused,
            Err(failure) => {
                let cause = match failure {
                    MoveFailure::NonFinite(v) => Divergence::NonFinite { vertex: self.mesh.vertex_ids()[v] },
                    MoveFailure::PredictorInverted(c, area) => Divergence::PredictorInverted { cell: self.mesh.cell_ids()[c], area },
                    MoveFailure::Implicit(e) => Divergence::Implicit(e),
                };
                return Err(self.diverged(cause));
            }
        };
        self.mesh.swap_positions(&mut self.kernel.trial);
        self.mesh.set_box_unchecked(drive.box_after);
        let scanned = match fused {
            Some(scan) => self.finish_scan(scan),
            None => self.scan(space),
        };
        let scan = match scanned.and_then(|scan| self.check_tiling(scan)) {
            Ok(scan) => scan,
            Err(e) => {
                self.mesh.swap_positions(&mut self.kernel.trial);
                self.mesh.set_box_unchecked(box_before);
                self.kernel.fresh = false;
                return Err(e);
            }
        };
        // The topology changes can fail (a fold that cannot be resolved, even one that the T1s
        // of a move without folds create): keep what undoes this move, so that it can be
        // retaken in halves (the positions before it are also the fold guard's).
        let (counters, n_events) = (self.counters, self.events.len());
        self.undo = Some(MoveUndo::new(std::mem::take(&mut self.kernel.trial)));
        if self.cfg.t1_crossing {
            self.crossing = Some(CrossingMove {
                key: StepKey::new(self.cfg.seed, self.step, Stream::T1Crossing),
                node: (u64::from(iv.level) << 40) | iv.index,
                h: iv.length(),
                box_before,
                start_cells: self.near_cells.clone(),
            });
        }
        let t0 = self.timers.is_some().then(std::time::Instant::now);
        let region0 = self.kernel.region_seconds.unwrap_or(0.0);
        let settled = self.settle(space, scan);
        if let (Some(t), Some(t0)) = (self.timers.as_mut(), t0) {
            // The settling's own parallel regions are not serial.
            t.settle += t0.elapsed().as_secs_f64() - (self.kernel.region_seconds.unwrap_or(0.0) - region0);
        }
        self.crossing = None;
        let undo = self.undo.take().expect("kept through settle");
        match settled {
            Ok(()) => {
                self.keep_move(undo);
                if let (Some(s), Some(e)) = (self.shear.as_mut(), strain_end) {
                    s.applied = e;
                }
                Ok(())
            }
            Err(e) => {
                // (The kernel is rebuilt, so the next move's full scan finds the near cells again.)
                self.undo_move(undo, box_before, counters, n_events);
                Err(e)
            }
        }
    }
}

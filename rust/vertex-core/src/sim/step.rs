use super::*;

impl Simulation {
    /// Advance `n` steps. On a divergence the state is that of the last valid step, even when
    /// the failed step had already made some of its half-moves.
    pub fn run_steps(&mut self, n: u64) -> Result<()> {
        let pool = Arc::clone(&self.pool);
        pool.install(|| (0..n).try_for_each(|_| self.step_any()))
    }

    pub(super) fn step_any(&mut self) -> Result<()> {
        match self.mesh.periodic_box() {
            None => self.step_once(Plane),
            Some(b) => self.step_once(b),
        }
    }

    pub(super) fn diverged(&self, what: String) -> Error {
        Error::Diverged { step: self.step, time: self.time(), what }
    }

    /// One step; if it fails, the state is as at its start. A failed move undoes itself, so
    /// the mesh is copied only before what a move's undo does not cover: the settling of a
    /// stale scan, and the half-moves of a split step (in debug mode, before every step).
    pub(super) fn step_once<S: Space>(&mut self, space: S) -> Result<()> {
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

    pub(super) fn take_step<S: Space>(&mut self, space: S) -> Result<()> {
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

    /// Move through one interval of the step; if that fails (a fold that cannot be resolved,
    /// an inverted cell, a non-finite position), undo it and take its two halves instead, with
    /// the noise split by a Brownian bridge (so the step's total noise is unchanged), down to
    /// [`MAX_SUBSTEP_LEVEL`] halvings.
    pub(super) fn advance_interval<S: Space>(&mut self, space: S, iv: Interval) -> Result<()> {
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
    pub(super) fn try_move<S: Space>(&mut self, space: S, iv: Interval) -> Result<()> {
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
}

/// Deepest halving of a step when a move fails (a step can end up as 2^3 = 8 moves).
pub(super) const MAX_SUBSTEP_LEVEL: u32 = 3;

/// Consecutive rejected moves after which the run stops with a divergence error.
pub(super) const MAX_REJECTED_IN_A_ROW: u64 = 200;

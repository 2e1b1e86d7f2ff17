//! The settings of a run and their validation, and what a run reports: counters and events.

use crate::error::{Result, check, invalid};
use crate::mesh::Mesh;
use crate::model::Model;
use crate::motility::{Field, Frame};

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
    /// Also detect the T1s of edges that dip below `t1_length` within a move and are above it
    /// at both ends (the Brownian-bridge crossing of the threshold, see `sim/crossing.rs`), so
    /// the T1 rate does not depend on dt; needs a material-frame or uniform motility. `false`:
    /// an edge undergoes T1 only if it is below the threshold at the end of a move.
    pub t1_crossing: bool,
    /// A T1 reversed on the same four cells within this time is a flip-flop and counts for
    /// nothing in the net count `Counters::t1_net` (0: no T1 is paired).
    pub t1_flip_flop_window: f64,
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
            t1_crossing: false,
            t1_flip_flop_window: 1.0,
            t1_reset_factor: 1.5,
            t2_area: 0.05,
            threads: None,
            integrator: Integrator::Euler,
            implicit_tol: 1e-10,
            validate_every_step: false,
        }
    }
}

impl SimConfig {
    /// Check every setting against the mesh and model it will run: an error names the
    /// setting and what is allowed.
    pub(super) fn check(&self, mesh: &Mesh, model: &Model) -> Result<()> {
        check("dt", self.dt, self.dt > 0.0, "positive")?;
        check("eta", self.eta, self.eta > 0.0, "positive")?;
        check("t1_length", self.t1_length, self.t1_length >= 0.0, "≥ 0 (0 disables T1)")?;
        check("t1_reset_factor", self.t1_reset_factor, self.t1_reset_factor > 1.0, "> 1 so a new edge starts longer than the threshold")?;
        check(
            "t1_flip_flop_window",
            self.t1_flip_flop_window,
            self.t1_flip_flop_window >= 0.0 && self.t1_flip_flop_window.is_finite(),
            "finite and ≥ 0 (0: no T1 is paired)",
        )?;
        check("t2_area", self.t2_area, self.t2_area >= 0.0, "≥ 0 (0 disables T2)")?;
        check("implicit_tol", self.implicit_tol, self.implicit_tol > 0.0 && self.implicit_tol < 1.0, "in (0, 1)")?;
        if self.t1_length > 0.0 {
            let typical = (mesh.n_cells() as f64).recip()
                * (0..mesh.n_cells()).map(|c| mesh.perimeter(c) / mesh.cells()[c].len() as f64).sum::<f64>();
            if self.t1_length * self.t1_reset_factor >= typical {
                return Err(invalid(
                    "t1_length",
                    format!(
                        "{} times t1_reset_factor is not below the mean edge length {typical:.3}; use a threshold well below it",
                        self.t1_length
                    ),
                ));
            }
        }
        if self.t2_area >= model.a0 {
            return Err(invalid("t2_area", format!("{} is not below A0 = {}; use a small fraction of A0", self.t2_area, model.a0)));
        }
        self.motility.validate(self.frame)?;
        if self.t1_crossing && self.frame == Frame::Lab && !matches!(self.motility, Field::Uniform(_)) {
            return Err(invalid("t1_crossing", "needs a material-frame or uniform motility field; use frame=\"material\""));
        }
        if let Some(0) = self.threads {
            return Err(invalid("threads", "must be ≥ 1 (or None for all cores)"));
        }
        Ok(())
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
        /// The two cells (stable ids, sorted) that shared the edge before it, and lost that
        /// contact; [`NO_CELL`](super::flip_flops::NO_CELL) for the void at a free boundary.
        lost: [u64; 2],
        /// The two cells (likewise) at the edge's ends before, that share it after.
        gained: [u64; 2],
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
    /// Pairs of a T1 and the reverse T1 on the same four cells within
    /// `t1_flip_flop_window` (see `sim/flip_flops.rs`).
    pub t1_flip_flops: u64,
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

impl Counters {
    /// Net T1s: those not undone by a flip-flop, `t1 − 2 · t1_flip_flops`.
    #[must_use]
    pub fn t1_net(&self) -> u64 {
        self.t1.saturating_sub(2 * self.t1_flip_flops)
    }
}

/// Where the wall time of the steps went (opt-in, [`super::Simulation::set_timers`]): the serial
/// fraction of a step, measured, not inferred from a speed-up.
///
/// Method: `step` is the wall time of the `run_steps` calls; `parallel` the wall time, taken on
/// the calling thread, from the start to the end of each parallel region of a move (the fused
/// Euler move and cell pass, the parallel application of topology changes and its rescans):
/// threads waiting for one another inside a region count there, not as serial. `serial` is the
/// rest (`step − parallel`): the settling of topology changes on one thread, gathers and merges
/// between regions, undo bookkeeping, kernel patches and rebuilds. `settle` is the part of it
/// spent in the settling (topology changes, patches, rescans, rebuilds). A process that loses
/// its core to another one during the serial region counts that time as serial: on a shared
/// host take the median of several runs. The timers cost two clock reads per region.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimes {
    /// Steps timed.
    pub steps: u64,
    /// Wall seconds of the timed steps.
    pub step: f64,
    /// Of which inside parallel regions (waits for other threads included).
    pub parallel: f64,
    /// Of which serial and in the settling of topology changes.
    pub settle: f64,
    /// T1 candidates computed side by side (on two or more threads, see `sim/apart.rs`).
    pub t1_apart: u64,
    /// T1 candidates on the serial path (one thread; folds; the free boundary; neighbourhoods
    /// that meet; after a change that shifted slots).
    pub t1_serial: u64,
}

impl StepTimes {
    /// Wall seconds outside the parallel regions: `step − parallel`.
    #[must_use]
    pub fn serial(&self) -> f64 {
        self.step - self.parallel
    }

    /// `serial / step` (0 before any step).
    #[must_use]
    pub fn serial_fraction(&self) -> f64 {
        if self.step > 0.0 { self.serial() / self.step } else { 0.0 }
    }
}

//! The simulation: the [`Simulation`] type and its public API. The step itself is in
//! [`step`] (the step order is written there), and each concern in its own module:
//!
//! | module | owns | may touch |
//! |---|---|---|
//! | `config` | settings, counters, events, and their validation | nothing |
//! | `driving` | shear protocols, the body force, what a move streams and clamps | the shear state |
//! | `kernel` | the flat arrays of the hot loop, rebuilt or patched after topology changes | the kernel |
//! | `scan` | the cell pass: corner forces and the flags of one ring | corner forces, scans |
//! | `guard` | fold, self-crossing, boundary-contact and tiling tests | scans (read-only mesh) |
//! | `parallel` | parts, halos, chunks and waiting: timing only, no result depends on it | its jobs |
//! | `integrate` | the vertex update, noise, and each integrator's move | trial positions |
//! | `step` | the recovery ladder of a step (sub-steps, rejected moves) | the whole state |
//! | `undo` | what returns a failed move or step to its start | the mesh, counters, events |
//! | `flip_flops` | the net T1 count: T1s undone within a window, paired | its record, counters |
//! | `apart` | T1s with disjoint neighbourhoods computed side by side, committed in id order | the mesh (commit) |
//! | `settle` | the topology policy: T1, corner merges, detachment, T2, in id order | the mesh |
//! | `stability` | the stiffness `λ_max` and the explicit step limit `2η/λ_max` | nothing |

mod apart;
#[cfg(test)]
mod apart_tests;
mod config;
mod crossing;
mod driving;
mod flip_flops;
mod guard;
mod integrate;
mod kernel;
mod parallel;
mod scan;
mod settle;
mod stability;
mod step;
#[cfg(test)]
mod tests;
mod undo;

pub use config::{Counters, Event, Integrator, SimConfig, StepTimes};
pub use driving::{PulsedShearForce, ShearMode, ShearProtocol};
pub use flip_flops::NO_CELL;

use driving::ShearState;
use kernel::Kernel;
use undo::{MoveUndo, Snapshot};

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use crate::error::{Result, invalid};
use crate::geometry::{PeriodicBox, Vec2};
use crate::mesh::{Mesh, MeshCopy};
use crate::model::Model;
use crate::motility::{Field, Frame};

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
    /// The simulation's own worker pool; `None` for one thread: it runs on the calling thread
    /// ([`parallel::on_calling_thread`]).
    pool: Option<Arc<rayon::ThreadPool>>,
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
    /// Cells are flagged for T1 tests when their shortest edge is below this: `t1_length`,
    /// plus the crossing detector's margin when it is on.
    t1_flag: f64,
    /// Cells (slots) whose shortest edge is below `t1_flag` at the current positions (the
    /// crossing detector's candidates at the start of a move; a function of the mesh).
    near_cells: Vec<u32>,
    /// The crossing detector's context during a move's settling, if it is on.
    crossing: Option<crossing::CrossingMove>,
    /// The T1s of the last `t1_flip_flop_window` not yet undone (the net count's record).
    recent_t1: flip_flops::RecentT1,
    /// The step timers, if on ([`Self::set_timers`]).
    timers: Option<StepTimes>,
}

impl Simulation {
    /// Set up a run; checks every setting.
    pub fn new(mesh: Mesh, model: Model, cfg: SimConfig) -> Result<Self> {
        cfg.check(&mesh, &model)?;
        let pool = match cfg.threads {
            Some(1) => None,
            n => {
                let builder = rayon::ThreadPoolBuilder::new().num_threads(n.unwrap_or(0));
                Some(Arc::new(builder.build().map_err(|e| invalid("threads", e.to_string()))?))
            }
        };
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
            t1_flag: 0.0,
            near_cells: Vec::new(),
            crossing: None,
            recent_t1: flip_flops::RecentT1::new(),
            timers: None,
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
    /// Turn the step timers on (from zero) or off ([`StepTimes`] says what they measure).
    pub fn set_timers(&mut self, on: bool) {
        self.timers = on.then(StepTimes::default);
        self.kernel.region_seconds = on.then_some(0.0);
    }
    /// The step timers since they were turned on (`None` if off).
    #[must_use]
    pub fn timers(&self) -> Option<StepTimes> {
        self.timers.map(|t| StepTimes { parallel: self.kernel.region_seconds.unwrap_or(0.0), ..t })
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

    /// Restart from a saved state: a mesh with its stable ids, the step and the counters (the
    /// record of recent T1s is cleared; [`Self::set_recent_t1`] gives it back).
    pub fn restore(&mut self, mesh: Mesh, step: u64, counters: Counters) -> Result<()> {
        if mesh.cell_ids().iter().any(|id| !self.cell_motility.contains_key(id)) && self.cfg.frame == Frame::Material {
            return Err(invalid("mesh", "the restored mesh has cells this simulation has no motility for"));
        }
        self.mesh = mesh;
        self.step = step;
        self.counters = counters;
        self.recent_t1.clear();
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
}

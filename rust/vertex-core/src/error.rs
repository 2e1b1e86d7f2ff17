//! One error type for the core; every variant carries the context a user needs.

/// Errors of the core. Caller mistakes are `InvalidParameter`/`InvalidMesh`; a run that
/// goes unstable is `Diverged`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is out of range; `reason` says what is allowed.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Name of the argument.
        name: &'static str,
        /// What is wrong and how to fix it.
        reason: String,
    },
    /// The mesh violates an invariant.
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// The run went unstable: a position became non-finite, a cell inverted, or a guard
    /// against self-intersection could not be satisfied. The state is that of the last valid
    /// step.
    #[error("simulation diverged at step {step} (time {time}): {cause}")]
    Diverged {
        /// Step at which the problem was found.
        step: u64,
        /// Simulated time of that step.
        time: f64,
        /// The cell it names (stable id), if one.
        cell: Option<u64>,
        /// What went wrong.
        cause: Divergence,
    },
}

/// What made a run diverge. Vertex and cell numbers are stable ids.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Divergence {
    /// A cell's signed area is not positive (or not finite) after a move.
    #[error("cell {cell} is inverted or degenerate (area {area:.3e}); reduce dt or the motility")]
    Inverted {
        /// The cell.
        cell: u64,
        /// Its signed area.
        area: f64,
    },
    /// A cell inverts at Heun's predictor positions.
    #[error("cell {cell} inverts in the predictor stage (area {area:.3e}); reduce dt")]
    PredictorInverted {
        /// The cell.
        cell: u64,
        /// Its signed area at the predictor.
        area: f64,
    },
    /// Two non-adjacent edges of a cell cross, beyond the local folds a T1 resolves.
    #[error("cell {cell} crosses itself: its edges ({}, {}) and ({}, {}) cross; reduce dt or the motility", edges[0].0, edges[0].1, edges[1].0, edges[1].1)]
    SelfCrossing {
        /// The cell.
        cell: u64,
        /// The two crossing edges, as pairs of vertex ids.
        edges: [(u64, u64); 2],
    },
    /// Two edges of the free boundary far apart along it cross.
    #[error("the free boundary touches itself: edges ({}, {}) and ({}, {}) cross", edges[0].0, edges[0].1, edges[1].0, edges[1].1)]
    BoundaryContact {
        /// The two crossing edges, as pairs of vertex ids.
        edges: [(u64, u64); 2],
    },
    /// The cells of a periodic box no longer tile it.
    #[error("cell areas sum to {area_sum}, box area is {box_area}: cells overlap ({detail})")]
    Overlap {
        /// Sum of the cells' signed areas.
        area_sum: f64,
        /// Area of the box.
        box_area: f64,
        /// The cell most likely at fault.
        cell: u64,
        /// What is wrong with it.
        detail: String,
    },
    /// A vertex moved to a non-finite position.
    #[error("vertex {vertex} moved to a non-finite position; reduce dt or the forces")]
    NonFinite {
        /// The vertex.
        vertex: u64,
    },
    /// The implicit solve failed.
    #[error("{0}")]
    Implicit(ImplicitFailure),
    /// An edge folded over (shrank through zero length within a step) while T1 is off.
    #[error("edge ({}, {}) folded over with T1 disabled; reduce dt or the motility", edge.0, edge.1)]
    FoldWithT1Disabled {
        /// The edge, as a pair of vertex ids.
        edge: (u64, u64),
    },
    /// An edge folded over, its T1 was refused, and undoing the move around it did not help.
    #[error("edge ({}, {}) folded over and the T1 that would resolve it was refused ({why:?}); reduce dt or the motility", edge.0, edge.1)]
    FoldRefused {
        /// The edge, as a pair of vertex ids.
        edge: (u64, u64),
        /// Why its T1 was refused.
        why: crate::topology::Rejected,
    },
    /// The topology changes of a move left a fold.
    #[error("a fold could not be resolved; reduce dt or the motility")]
    FoldUnresolved,
    /// Folds kept appearing through repeated rounds of T1s.
    #[error("folded edges remain after repeated T1s; reduce dt or the motility")]
    FoldsRemain,
    /// Debug mode: the mesh after a step violates an invariant.
    #[error("{0}")]
    InvalidMesh(String),
    /// Moves kept failing even at the smallest sub-step.
    #[error("{cause} ({moves} moves in a row rejected)")]
    RejectedInARow {
        /// Why the last move failed.
        cause: Box<Divergence>,
        /// How many moves in a row were rejected.
        moves: u64,
    },
}

impl Divergence {
    /// The cell it names (stable id), if one.
    #[must_use]
    pub fn cell(&self) -> Option<u64> {
        match self {
            Self::Inverted { cell, .. }
            | Self::PredictorInverted { cell, .. }
            | Self::SelfCrossing { cell, .. }
            | Self::Overlap { cell, .. } => Some(*cell),
            Self::RejectedInARow { cause, .. } => cause.cell(),
            _ => None,
        }
    }
}

/// Why the implicit integrator's Newton–Krylov solve failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ImplicitFailure {
    /// The force at the start of the move is not finite.
    #[error("non-finite force at the start of the implicit step")]
    NonFiniteForce,
    /// Neither the Euler predictor nor the noise-only base point is a valid start.
    #[error("the implicit step's starting point inverts a cell; reduce dt or the motility")]
    StartInverts,
    /// The residual stayed above the tolerance for the allowed Newton iterations.
    #[error(
        "the implicit solve did not converge in {iterations} Newton iterations (‖R‖∞ = {residual:.2e}, tolerance {tolerance:.2e}); reduce dt"
    )]
    NotConverged {
        /// Newton iterations made.
        iterations: u32,
        /// `‖R‖∞` at the end.
        residual: f64,
        /// The tolerance on `‖R‖∞`.
        tolerance: f64,
    },
    /// The line search found no step that lowers the residual.
    #[error("the implicit Newton step made no progress (‖R‖∞ = {residual:.2e}, tolerance {tolerance:.2e}); reduce dt")]
    NoProgress {
        /// `‖R‖∞` now.
        residual: f64,
        /// The tolerance on `‖R‖∞`.
        tolerance: f64,
    },
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

pub(crate) fn invalid(name: &'static str, reason: impl Into<String>) -> Error {
    Error::InvalidParameter { name, reason: reason.into() }
}

/// Check that `value` is finite and satisfies `ok`, else an `InvalidParameter` error.
pub(crate) fn check(name: &'static str, value: f64, ok: bool, what: &str) -> Result<f64> {
    if !value.is_finite() {
        return Err(invalid(name, format!("must be a finite number, got {value}")));
    }
    if !ok {
        return Err(invalid(name, format!("must be {what}, got {value}")));
    }
    Ok(value)
}

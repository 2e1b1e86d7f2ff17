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
    /// The state became non-finite or a cell inverted.
    #[error("simulation diverged at step {step} (time {time}): {what}")]
    Diverged {
        /// Step at which the problem was found.
        step: u64,
        /// Simulated time of that step.
        time: f64,
        /// Description naming the cell or vertex (stable id).
        what: String,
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

//! Motility fields `M(r)` and the rule that gives each vertex its motility.
//!
//! Rule: in the **material** frame each cell carries a motility fixed when the simulation
//! starts (the field at the cell's centroid, or a per-cell value) and keeps it as it moves;
//! a vertex's motility is the arithmetic mean over the cells it belongs to, recomputed after
//! topology changes. In the **lab** frame the field is attached to space and evaluated at
//! the vertex position every step.

use std::collections::HashMap;

use crate::error::{Result, check, invalid};
use crate::geometry::Vec2;

/// A Gaussian hotspot `a exp(−|r − c|² / (2 s²))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hotspot {
    /// Centre `c`.
    pub center: Vec2,
    /// Peak added motility `a` (≥ 0).
    pub amplitude: f64,
    /// Width `s` (> 0).
    pub sigma: f64,
}

/// A motility field (units of energy: M is an effective temperature).
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    /// `M(r) = m`.
    Uniform(f64),
    /// `M(r) = m0 exp(−((r − origin)·direction) / length)`, `direction` a unit vector:
    /// highest at `origin` (posterior), decaying along `direction` (towards anterior).
    Exponential {
        /// Motility at the origin.
        m0: f64,
        /// Where `M = m0`.
        origin: Vec2,
        /// Unit vector of decay.
        direction: Vec2,
        /// Decay length (> 0).
        length: f64,
    },
    /// `M(r) = background + Σ_k hotspot_k(r)`.
    Hotspots {
        /// Motility far from the hotspots.
        background: f64,
        /// The hotspots.
        spots: Vec<Hotspot>,
    },
    /// Per-cell motility keyed by stable cell id (material frame only).
    PerCell(HashMap<u64, f64>),
}

/// Whether motility moves with the cells or stays in space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Frame {
    /// Attached to cells (the natural reading for an explant).
    #[default]
    Material,
    /// Attached to space.
    Lab,
}

impl Field {
    /// Check ranges: motilities ≥ 0, positive lengths, unit direction.
    pub fn validate(&self, frame: Frame) -> Result<()> {
        match self {
            Field::Uniform(m) => {
                check("motility", *m, *m >= 0.0, "non-negative")?;
            }
            Field::Exponential { m0, origin, direction, length } => {
                check("motility.m0", *m0, *m0 >= 0.0, "non-negative")?;
                check("motility.length", *length, *length > 0.0, "positive")?;
                if !(origin.x.is_finite() && origin.y.is_finite()) {
                    return Err(invalid("motility.origin", "must be finite"));
                }
                let n = direction.norm();
                if !n.is_finite() || (n - 1.0).abs() > 1e-9 {
                    return Err(invalid("motility.direction", format!("must be a unit vector, got norm {n}")));
                }
            }
            Field::Hotspots { background, spots } => {
                check("motility.background", *background, *background >= 0.0, "non-negative")?;
                for s in spots {
                    check("motility.hotspot amplitude", s.amplitude, s.amplitude >= 0.0, "non-negative")?;
                    check("motility.hotspot sigma", s.sigma, s.sigma > 0.0, "positive")?;
                    if !(s.center.x.is_finite() && s.center.y.is_finite()) {
                        return Err(invalid("motility.hotspot center", "must be finite"));
                    }
                }
            }
            Field::PerCell(values) => {
                if frame == Frame::Lab {
                    return Err(invalid("motility", "per-cell motility lives on cells: use the material frame"));
                }
                for (&id, &m) in values {
                    if !(m.is_finite() && m >= 0.0) {
                        return Err(invalid("motility", format!("cell {id} has motility {m}; must be finite and ≥ 0")));
                    }
                }
            }
        }
        Ok(())
    }

    /// `M` at point `r` (per-cell fields have no value in space: `None`).
    #[inline]
    #[must_use]
    pub fn at(&self, r: Vec2) -> Option<f64> {
        match self {
            Field::Uniform(m) => Some(*m),
            Field::Exponential { m0, origin, direction, length } => Some(m0 * (-(r - origin).dot(direction) / length).exp()),
            Field::Hotspots { background, spots } => Some(
                background
                    + spots.iter().map(|s| s.amplitude * (-(r - s.center).norm_squared() / (2.0 * s.sigma * s.sigma)).exp()).sum::<f64>(),
            ),
            Field::PerCell(_) => None,
        }
    }

    /// Whether the field is zero everywhere (then no random numbers are drawn).
    #[must_use]
    pub fn is_zero(&self) -> bool {
        match self {
            Field::Uniform(m) => *m == 0.0,
            Field::Exponential { m0, .. } => *m0 == 0.0,
            Field::Hotspots { background, spots } => *background == 0.0 && spots.iter().all(|s| s.amplitude == 0.0),
            Field::PerCell(v) => v.values().all(|&m| m == 0.0),
        }
    }
}

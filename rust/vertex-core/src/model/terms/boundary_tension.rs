//! Boundary tension `U = Λ_b Σ_{e ∈ free boundary} |l_e|`: the surface tension of an explant,
//! an extra line tension on the edges that face no other cell (0 in the study's model).

use super::EdgeTerm;
use crate::model::Model;

/// `Λ_b |l|` on each free-boundary edge, with `Λ_b` = [`Model::boundary_tension`].
pub struct BoundaryTension;

impl EdgeTerm for BoundaryTension {
    #[inline(always)]
    fn edges(m: &Model, free: u64) -> u64 {
        if m.boundary_tension > 0.0 { free } else { 0 }
    }
    #[inline(always)]
    fn energy(m: &Model, l: f64) -> f64 {
        m.boundary_tension * l
    }
    #[inline(always)]
    fn tension(m: &Model, _l: f64) -> f64 {
        m.boundary_tension
    }
    #[inline(always)]
    fn stiffness(_m: &Model, _l: f64) -> f64 {
        0.0
    }
}

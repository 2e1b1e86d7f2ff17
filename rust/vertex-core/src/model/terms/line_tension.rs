//! Line tension `U = γ P`: adhesion (γ < 0) lengthens the cell–cell contacts, cortical
//! tension (γ > 0) shortens them. With contractility, the preferred shape index is
//! `p0 = −γ / (2β √A0)`.

use super::{CellTerm, NONE};
use crate::model::Model;

/// `γ P`, with `γ` = [`Model::gamma`].
pub struct LineTension;

impl CellTerm for LineTension {
    #[inline(always)]
    fn energy(m: &Model, _a: f64, p: f64) -> f64 {
        m.gamma * p
    }
    #[inline(always)]
    fn gradient(m: &Model, _a: f64, _p: f64) -> (f64, f64) {
        (NONE, m.gamma)
    }
    #[inline(always)]
    fn hessian(_m: &Model, _a: f64, _p: f64) -> [f64; 3] {
        [NONE; 3]
    }
}

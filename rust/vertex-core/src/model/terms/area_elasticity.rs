//! Area elasticity `U = λ (A − A0)²`: each cell resists a change of its area.

use super::{CellTerm, NONE};
use crate::model::Model;

/// `λ (A − A0)²`, with `λ` = [`Model::lam`], `A0` = [`Model::a0`].
pub struct AreaElasticity;

impl CellTerm for AreaElasticity {
    #[inline(always)]
    fn energy(m: &Model, a: f64, _p: f64) -> f64 {
        m.lam * (a - m.a0).powi(2)
    }
    #[inline(always)]
    fn gradient(m: &Model, a: f64, _p: f64) -> (f64, f64) {
        (2.0 * m.lam * (a - m.a0), NONE)
    }
    #[inline(always)]
    fn hessian(m: &Model, _a: f64, _p: f64) -> [f64; 3] {
        [2.0 * m.lam, NONE, NONE]
    }
}

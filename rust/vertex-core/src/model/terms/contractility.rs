//! Contractility `U = β P²`: the actomyosin ring of each cell pulls its perimeter in.

use super::{CellTerm, NONE};
use crate::model::Model;

/// `β P²`, with `β` = [`Model::beta`].
pub struct Contractility;

impl CellTerm for Contractility {
    #[inline(always)]
    fn energy(m: &Model, _a: f64, p: f64) -> f64 {
        m.beta * p * p
    }
    #[inline(always)]
    fn gradient(m: &Model, _a: f64, p: f64) -> (f64, f64) {
        (NONE, 2.0 * m.beta * p)
    }
    #[inline(always)]
    fn hessian(m: &Model, _a: f64, _p: f64) -> [f64; 3] {
        [NONE, NONE, 2.0 * m.beta]
    }
}

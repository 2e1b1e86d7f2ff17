//! Stochastic Heun (predictor–corrector, the same noise in both stages):
//! `r* = r + dt F(r)/η + ξ`, `r' = r + dt (F(r) + F(r*))/(2η) + ξ`.

use rayon::prelude::*;

use crate::geometry::{Space, Vec2};
use crate::model::Model;
use crate::sim::integrate::{MoveFailure, VertexCtx};
use crate::sim::kernel::{Gather, Kernel};
use crate::sim::parallel::par_vertices;
use crate::sim::scan::cell_pass;

/// One Heun move from `pos` into `k.trial`: the first vertex slot with a non-finite position,
/// or a failure if a cell inverts at the predictor (then the corner forces are the predictor's
/// and `k.fresh` is false).
pub(super) fn move_heun<S: Space>(
    space: S,
    model: &Model,
    k: &mut Kernel,
    pos: &[Vec2],
    ctx: &VertexCtx<'_>,
) -> std::result::Result<Option<usize>, MoveFailure> {
    let mut force1 = std::mem::take(&mut k.force1);
    let g = Gather::new(k, ctx.body);
    force1.par_iter_mut().enumerate().for_each(|(v, f)| *f = g.force(pos, v));
    k.force1 = force1;
    let (force1, amp, clamped) = (&k.force1, &k.amp, &k.clamped);
    let predictor_bad = par_vertices(&mut k.predictor, |v| ctx.advance(space, pos[v], force1[v], v, amp, clamped));
    if predictor_bad.is_some() {
        return Ok(predictor_bad);
    }
    let predictor = std::mem::take(&mut k.predictor);
    let scan = cell_pass(space, model, k, &predictor, 0.0, 0.0);
    if let Some((c, a)) = scan.inverted {
        k.predictor = predictor;
        k.fresh = false; // the corner forces are the predictor's now
        return Err(MoveFailure::PredictorInverted(c, a));
    }
    let mut trial = std::mem::take(&mut k.trial);
    let (g, amp, clamped, force1) = (Gather::new(k, ctx.body), &k.amp, &k.clamped, &k.force1);
    let bad = par_vertices(&mut trial, |v| {
        let f2 = g.force(&predictor, v);
        ctx.advance(space, pos[v], (force1[v] + f2) * 0.5, v, amp, clamped)
    });
    k.trial = trial;
    k.predictor = predictor;
    Ok(bad)
}

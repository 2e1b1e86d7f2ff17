//! The vertex update and the integrators. Every integrator advances through one narrow
//! interface, [`advance`]: from the positions `pos` (whose corner forces the kernel holds) to
//! new positions in `k.trial`, over the interval and with the noise and drive of a
//! [`VertexCtx`]; it touches no mesh, counters but its own, or topology.
//!
//! - Euler–Maruyama: `r' = r + dt F(r)/η + sqrt(2 M dt/η) ξ` ([`euler`], fused with the cell
//!   pass at the new positions).
//! - Leimkuhler–Matthews: Euler's move with the noise `(ξ_n + ξ_{n+1})/2`
//!   ([`VertexCtx::noise`] with a second key; [`euler`]'s move).
//! - Heun: `r* = r + dt F(r)/η + ξ`, `r' = r + dt (F(r) + F(r*))/(2η) + ξ` ([`heun`]).
//! - Implicit (backward Euler on the deterministic part): `r' = r + dt F(r')/η + ξ`, by
//!   Newton–Krylov ([`implicit`]).

mod euler;
mod heun;
pub(in crate::sim) mod implicit;

use crate::error::ImplicitFailure;
use crate::geometry::{Space, Vec2};
use crate::model::Model;
use crate::motility::Field;
use crate::rng::{StepKey, Stream};
use crate::sim::config::{Counters, Integrator, SimConfig};
use crate::sim::driving::{Drive, PulsedShearForce};
use crate::sim::kernel::Kernel;
use crate::sim::scan::CellScan;

/// Why an integrator's move failed (slots; the caller names them by id).
pub(in crate::sim) enum MoveFailure {
    /// A vertex slot moved to a non-finite position.
    NonFinite(usize),
    /// A cell slot inverts at Heun's predictor, with its area.
    PredictorInverted(usize, f64),
    /// The implicit solve failed.
    Implicit(ImplicitFailure),
}

/// One move of `integrator` from `pos` into `k.trial` (cells whose shortest edge ends below
/// `t1_flag` are flagged in the fused cell pass). The Euler moves return the cell pass
/// at the new positions (fused with the move); the others leave it to the caller. On failure
/// `k.fresh` says whether the kernel's corner forces are still those at `pos`.
#[allow(clippy::too_many_arguments)]
pub(in crate::sim) fn advance<S: Space>(
    integrator: Integrator,
    space: S,
    model: &Model,
    cfg: &SimConfig,
    k: &mut Kernel,
    pos: &[Vec2],
    ctx: &VertexCtx<'_>,
    t1_flag: f64,
    counters: &mut Counters,
) -> std::result::Result<Option<CellScan>, MoveFailure> {
    let bad = match integrator {
        Integrator::Euler | Integrator::LeimkuhlerMatthews => {
            let (bad, scan) = euler::fused_move(space, model, k, pos, ctx, t1_flag, cfg.t2_area);
            if bad.is_none() {
                return Ok(Some(scan));
            }
            k.fresh = false; // the parts that moved have overwritten their cells' corner forces
            bad
        }
        Integrator::Heun => heun::move_heun(space, model, k, pos, ctx)?,
        Integrator::Implicit => {
            implicit::solve(space, model, cfg.implicit_tol, k, pos, ctx, counters).map_err(|e| {
                k.fresh = false; // the corner forces are those of the last iterate
                MoveFailure::Implicit(e)
            })?;
            None
        }
    };
    match bad {
        Some(v) => Err(MoveFailure::NonFinite(v)),
        None => Ok(None),
    }
}

/// A dyadic part of a step: node `index` at halving `level`, covering
/// `[index, index + 1] / 2^level` of the step.
#[derive(Debug, Clone, Copy)]
pub(in crate::sim) struct Interval {
    pub(in crate::sim) level: u32,
    pub(in crate::sim) index: u64,
    pub(in crate::sim) start: f64,
}

impl Interval {
    pub(in crate::sim) const WHOLE: Interval = Interval { level: 0, index: 0, start: 0.0 };

    pub(in crate::sim) fn length(self) -> f64 {
        0.5f64.powi(self.level as i32)
    }

    pub(in crate::sim) fn half(self, which: u64) -> Interval {
        let h = 0.5 * self.length();
        Interval { level: self.level + 1, index: 2 * self.index + which, start: self.start + which as f64 * h }
    }
}

/// Everything a vertex update needs besides its force.
pub(in crate::sim) struct VertexCtx<'a> {
    pub(in crate::sim) key: StepKey,
    pub(in crate::sim) bridge: StepKey,
    /// The next step's noise key (Leimkuhler–Matthews), else None.
    pub(in crate::sim) next_key: Option<StepKey>,
    pub(in crate::sim) iv: Interval,
    /// Affine streaming `Δx = stream · y` of free vertices (box shear), 0 if none.
    pub(in crate::sim) stream: f64,
    /// Clamped vertices' target strain and fixed line `(ε, y0)` (clamped shear).
    pub(in crate::sim) clamp_shift: Option<(f64, f64)>,
    pub(in crate::sim) clamp_ref: &'a [Vec2],
    pub(in crate::sim) dt: f64,
    pub(in crate::sim) eta: f64,
    pub(in crate::sim) body: Option<PulsedShearForce>,
    pub(in crate::sim) lab: Option<&'a Field>,
    pub(in crate::sim) ids: &'a [u64],
}

impl<'a> VertexCtx<'a> {
    /// The context of step `step`'s move over `iv`, driven by `drive`; `clamp_ref` the
    /// clamped vertices' reference positions (by slot), `ids` the vertex ids by slot.
    pub(in crate::sim) fn new(cfg: &SimConfig, step: u64, iv: Interval, drive: &Drive<'a>, clamp_ref: &'a [Vec2], ids: &'a [u64]) -> Self {
        Self {
            key: StepKey::new(cfg.seed, step, Stream::VertexNoise),
            bridge: StepKey::new(cfg.seed, step, Stream::Bridge),
            next_key: (cfg.integrator == Integrator::LeimkuhlerMatthews).then(|| StepKey::new(cfg.seed, step + 1, Stream::VertexNoise)),
            iv,
            stream: drive.stream,
            clamp_shift: drive.clamp_shift,
            clamp_ref,
            dt: cfg.dt * iv.length(),
            eta: cfg.eta,
            body: drive.body,
            lab: drive.lab,
            ids,
        }
    }

    /// Noise displacement of vertex `id` over the interval, in units of the whole step's
    /// amplitude `sqrt(2 M dt / η)`: the step's draw `ξ`, split along the interval's path of
    /// halvings by a Brownian bridge — a half of an interval of length `h` with increment
    /// `W` gets `W/2 ± sqrt(h/4) ζ`, `ζ` keyed by (step, level, node, id). Leimkuhler–Matthews
    /// replaces the step's draw by `(ξ_n + ξ_{n+1})/2` before the split.
    #[inline(always)] // called once per vertex and step: no call overhead
    pub(in crate::sim) fn noise(&self, id: u64) -> Vec2 {
        let mut w = normals(self.key, id);
        if let Some(next) = self.next_key {
            w = (w + normals(next, id)) * 0.5;
        }
        let mut h = 1.0;
        for level in 0..self.iv.level {
            let node = self.iv.index >> (self.iv.level - level);
            let zeta = normals(self.bridge, id ^ ((u64::from(level) << 58) | (node << 32)).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let sign = if (self.iv.index >> (self.iv.level - level - 1)) & 1 == 0 { 1.0 } else { -1.0 };
            w = w * 0.5 + zeta * (sign * (h * 0.25f64).sqrt());
            h *= 0.5;
        }
        w
    }

    /// Whether [`Self::advance_plain`] moves every vertex that is not clamped as
    /// [`Self::advance`] does, and clamped vertices stay: no clamped shear, no streaming, no
    /// lab-frame field, no second noise key or sub-step, and no external or body force (none to
    /// add to a vertex's corner forces).
    pub(in crate::sim) fn is_plain(&self, ext: &[Vec2]) -> bool {
        self.clamp_shift.is_none()
            && self.stream == 0.0
            && self.lab.is_none()
            && self.next_key.is_none()
            && self.iv.level == 0
            && self.body.is_none()
            && ext.is_empty()
    }

    /// [`Self::advance`] of vertex `id` with noise amplitude `a`, in a plain move ([`Self::is_plain`]).
    #[inline(always)] // called once per vertex and step: no call overhead
    pub(in crate::sim) fn advance_plain<S: Space>(&self, space: S, r: Vec2, f: Vec2, a: f64, id: u64) -> Vec2 {
        let mut dr = f * (self.dt / self.eta);
        if a > 0.0 {
            dr += normals(self.key, id) * a; // `noise` of a whole step without a second key
        }
        space.wrap(r + dr)
    }

    /// `r + dt f / η + sqrt(2 M dt / η) ξ`, wrapped; clamped vertices stay.
    #[inline(always)] // called once per vertex and step: no call overhead
    pub(in crate::sim) fn advance<S: Space>(&self, space: S, r: Vec2, f: Vec2, v: usize, amp: &[f64], clamped: &[bool]) -> Vec2 {
        if !clamped.is_empty() && clamped[v] {
            return match self.clamp_shift {
                Some((e, y0)) => {
                    let q = self.clamp_ref[v];
                    space.wrap(Vec2::new(q.x + e * (q.y - y0), q.y))
                }
                None => r,
            };
        }
        let mut dr = f * (self.dt / self.eta);
        dr.x += self.stream * r.y;
        let a = match self.lab {
            Some(field) => (2.0 * field.at(r).unwrap_or(0.0) * self.dt / self.iv.length() / self.eta).sqrt(),
            None if amp.is_empty() => 0.0,
            None => amp[v],
        };
        if a > 0.0 {
            dr += self.noise(self.ids[v]) * a;
        }
        space.wrap(r + dr)
    }
}

/// The pair of standard normals of vertex `id` under `key`, as a vector.
#[inline(always)]
pub(in crate::sim) fn normals(key: StepKey, id: u64) -> Vec2 {
    let (x, y) = key.normal_pair(id);
    Vec2::new(x, y)
}

/// `r − r`: zero for a finite position, NaN in a non-finite coordinate.
#[allow(clippy::eq_op)] // on purpose: inf − inf and NaN − NaN are NaN
#[inline(always)]
pub(in crate::sim) fn nan_unless_finite(r: Vec2) -> Vec2 {
    r - r
}

//! What drives a run besides its energy: the pulsed body force, imposed shear protocols
//! (Lees–Edwards box or clamped layers) and their state, and the drive of one move (streaming,
//! clamp targets, the box after it). Touches only the shear state.

use std::collections::HashMap;

use crate::error::{Result, check};
use crate::geometry::{PeriodicBox, Vec2};
use crate::motility::{Field, Frame};

use super::config::SimConfig;

/// A body force `f(r, t) = f0 sin(k0 y + phase) x̂ Θ(t)`, with `Θ = 1` during the first
/// `tau_on` of every period `tau_on + tau_off` after `t_start`, else 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PulsedShearForce {
    /// Amplitude (force per vertex).
    pub f0: f64,
    /// Wavenumber.
    pub k0: f64,
    /// Phase.
    pub phase: f64,
    /// Duration of each on-phase (> 0).
    pub tau_on: f64,
    /// Duration of each off-phase (≥ 0; 0 means always on).
    pub tau_off: f64,
    /// Time of the first pulse.
    pub t_start: f64,
}

impl PulsedShearForce {
    /// Checked parameters.
    pub fn new(f0: f64, k0: f64, phase: f64, tau_on: f64, tau_off: f64, t_start: f64) -> Result<Self> {
        check("f0", f0, true, "finite")?;
        check("k0", k0, true, "finite")?;
        check("phase", phase, true, "finite")?;
        check("tau_on", tau_on, tau_on > 0.0, "positive")?;
        check("tau_off", tau_off, tau_off >= 0.0, "non-negative")?;
        check("t_start", t_start, true, "finite")?;
        Ok(Self { f0, k0, phase, tau_on, tau_off, t_start })
    }

    /// `Θ(t)`.
    #[must_use]
    pub fn is_on(&self, t: f64) -> bool {
        t >= self.t_start && (t - self.t_start).rem_euclid(self.tau_on + self.tau_off) < self.tau_on
    }
}

/// How an imposed shear strain enters the tissue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShearMode {
    /// Periodic box (Lees–Edwards): the box tilt follows `ε L_y` and every free vertex
    /// streams affinely, `Δx = Δε y`, in each step.
    Box,
    /// Clamped vertices follow `x = x_ref + ε (y_ref − y0)`, `y = y_ref` (their positions
    /// when the shear was set); the other vertices respond freely.
    Clamped {
        /// Height of the shear's fixed line.
        y0: f64,
    },
}

/// An imposed simple shear `ε(t) = base + amplitude · sin(ω (t − t0))` for `t ≥ t0` (and
/// `base` before), the strain relative to the state when it is set (so `base` is a step strain,
/// applied by the first move).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearProtocol {
    /// Constant part of the strain (a step strain).
    pub base: f64,
    /// Oscillation amplitude ε0.
    pub amplitude: f64,
    /// Angular frequency ω.
    pub omega: f64,
    /// Start time of the oscillation.
    pub t0: f64,
    /// Where the strain enters.
    pub mode: ShearMode,
}

impl ShearProtocol {
    /// Checked settings.
    pub fn new(base: f64, amplitude: f64, omega: f64, t0: f64, mode: ShearMode) -> Result<Self> {
        check("base", base, true, "finite")?;
        check("amplitude", amplitude, true, "finite")?;
        check("omega", omega, omega >= 0.0, "non-negative")?;
        check("t0", t0, true, "finite")?;
        if let ShearMode::Clamped { y0 } = mode {
            check("y0", y0, true, "finite")?;
        }
        Ok(Self { base, amplitude, omega, t0, mode })
    }

    /// `ε(t)`.
    #[must_use]
    pub fn strain(&self, t: f64) -> f64 {
        self.base + if t >= self.t0 { self.amplitude * (self.omega * (t - self.t0)).sin() } else { 0.0 }
    }
}

/// An imposed shear in progress: the protocol, the strain applied so far, and the state it
/// is applied relative to.
#[derive(Debug, Clone)]
pub(super) struct ShearState {
    pub(super) protocol: ShearProtocol,
    /// `ε` of the protocol when it was set (the reference state's strain).
    pub(super) at_set: f64,
    /// `ε` of the protocol at the end of the last move.
    pub(super) applied: f64,
    /// Box tilt of the reference state (box mode).
    pub(super) tilt0: f64,
    /// Clamped vertices' reference positions by id (clamped mode).
    pub(super) reference: HashMap<u64, Vec2>,
}

/// What drives one move besides the forces: the body force if it is on, the lab-frame field to
/// look up at each vertex, the imposed strain at the move's end, the affine streaming
/// `Δx = stream · y` of a box shear or the clamped vertices' `(ε, y0)`, and the box after it.
pub(super) struct Drive<'a> {
    pub(super) body: Option<PulsedShearForce>,
    pub(super) lab: Option<&'a Field>,
    pub(super) strain_end: Option<f64>,
    pub(super) stream: f64,
    pub(super) clamp_shift: Option<(f64, f64)>,
    pub(super) box_after: Option<PeriodicBox>,
}

impl<'a> Drive<'a> {
    /// The drive of a move over `[t, t + len · dt]` from box `box_before`.
    pub(super) fn new(
        cfg: &'a SimConfig,
        shear: Option<&ShearState>,
        body: Option<PulsedShearForce>,
        t: f64,
        len: f64,
        box_before: Option<PeriodicBox>,
    ) -> Self {
        let body = body.filter(|b| b.is_on(t));
        // A uniform field needs no look-up: its amplitude is precomputed per vertex.
        let lab =
            (cfg.frame == Frame::Lab && !cfg.motility.is_zero() && !matches!(cfg.motility, Field::Uniform(_))).then_some(&cfg.motility);
        let strain_end = shear.map(|s| s.protocol.strain(t + len * cfg.dt));
        let (stream, clamp_shift) = match (shear, strain_end) {
            (Some(s), Some(e)) => match s.protocol.mode {
                ShearMode::Box => (e - s.applied, None),
                ShearMode::Clamped { y0 } => (0.0, Some((e - s.at_set, y0))),
            },
            _ => (0.0, None),
        };
        // A box shear tilts the box with the strain the vertices stream by; positions are
        // wrapped into the tilted box.
        let box_after = match (shear, strain_end, box_before) {
            (Some(s), Some(e), Some(mut b)) if s.protocol.mode == ShearMode::Box => {
                let tilt = s.tilt0 + (e - s.at_set) * b.ly;
                b.tilt = tilt - (tilt / b.lx).round() * b.lx; // an equivalent Lees–Edwards image
                Some(b)
            }
            _ => box_before,
        };
        Self { body, lab, strain_end, stream, clamp_shift, box_after }
    }
}

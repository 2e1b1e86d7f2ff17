use super::*;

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

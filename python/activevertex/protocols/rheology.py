r"""Shear rheology of active vertex tissues: step-strain stress relaxation and oscillatory shear.

These are the protocols of the study's "Cell motility controls tissue viscoelasticity"
(its Fig. 2): a step shear followed by the relaxation of the bulk shear stress
:math:`\sigma_{xy}(t)` (panels a–c), and a small-amplitude oscillatory shear sweep giving
the storage and loss moduli :math:`G'(\omega)`, :math:`G''(\omega)`, the loss tangent and
the crossover time :math:`\tau_V` (panels d–f).

Geometries
----------
``"lees_edwards"`` (default)
    A periodic tissue in a sheared box (Lees–Edwards): the strain :math:`\varepsilon` is the
    box tilt divided by :math:`L_y`. There are no walls, every cell is "bulk", and the stress
    is the tissue virial stress.
``"clamped"``
    The study's method: a free rectangular explant whose outermost cell layers at the top
    and bottom are clamped, and held at the imposed strain,
    :math:`x = x_\mathrm{ref} + \varepsilon\,(y_\mathrm{ref} - y_\mathrm{mid})`. The stress is
    the area-weighted mean of the cell stresses of the bulk cells (those whose centroid lies
    in the central ``bulk_fraction`` of the unclamped height and of the width at the time of
    the step).

Imposed strain (evaluated every step, in Rust)
----------------------------------------------
Both protocols hand the strain history to :meth:`Simulation.set_shear`, which evaluates
:math:`\varepsilon(t) = \varepsilon_\mathrm{base} + \varepsilon_0 \sin(\omega (t - t_0))` at the
end of every step, so the strain is exact at every step (no staircase) and Python only
samples the stress between chunks of steps (:attr:`Simulation.imposed_strain` is the strain
applied so far, and is tested against :math:`\varepsilon(t)`).

* ``"lees_edwards"`` → ``mode="box"``: each step the box tilt is set to
  :math:`\varepsilon(t + dt) L_y` and every vertex streams affinely,
  :math:`\Delta x = [\varepsilon(t + dt) - \varepsilon(t)]\, y` (SLLOD-like: the substrate frame
  follows the imposed shear, so the bulk is sheared at any frequency).
* ``"clamped"`` → ``mode="clamped"``: the clamped vertices follow
  :math:`x_\mathrm{ref} + \varepsilon(t)(y_\mathrm{ref} - y_\mathrm{mid})`; the other vertices
  are *not* streamed, they follow through the tissue's forces. For the step strain the
  protocol first deforms the whole tissue affinely (:meth:`Simulation.set_positions`), as the
  study did, so the bulk starts at the imposed strain. For the oscillatory shear the bulk is
  driven from the clamped layers only: with vertex friction η against a substrate a
  deformation imposed at the boundary penetrates only
  :math:`\ell \sim \sqrt{G / (\eta n_v \omega)}` (:math:`n_v \approx 2` vertices per unit area;
  with the disordered tissue's :math:`G \approx 0.05`, ℓ ≈ 1.6 at ω = 0.01 and 0.5 at ω = 0.1,
  in units of a cell's size), so in a tissue several cells tall the bulk strain is well below
  ε0 and the clamped oscillatory moduli are *not* the material's (use ``"lees_edwards"``; the
  moduli are still computed with the imposed ε0). Streaming the free vertices in clamped mode would
  need an option of the Rust ``set_shear``.

*Step strain: a jump, not a ramp.* ``set_shear(base=ε)`` applies the whole of ``base`` in the
first move after it is set (``ShearProtocol`` is relative to the state when set, and the first
move goes from 0 to ε(t + dt) = ε). In box mode that first move streams every vertex by
:math:`\varepsilon y` and tilts the box by :math:`\varepsilon L_y` in one step: an affine jump
(the forces of that one step are those of the unstrained state, an O(dt/τ) effect), so the
record's :math:`t = 0` is the end of that step. In clamped mode the affine jump is the
``set_positions`` call before the first step, which is :math:`t = 0`; from the first move on,
the clamped layers are held at ε.

Sign convention: :math:`\sigma` is the virial stress :math:`(1/A)\,\partial U/\partial\varepsilon`
(tensile positive), so a positive shear strain gives a positive elastic shear stress.

Noise reduction
---------------
*Antisymmetric pairs* (``antisymmetric=True``, default). Each ensemble member is a pair of
runs from the same prepared tissue with the same noise seed, one strained by
:math:`+\varepsilon`, one by :math:`-\varepsilon`, and the member's response is
:math:`[\sigma(+\varepsilon) - \sigma(-\varepsilon)]/2`. This removes the tissue's own
(frozen-in and slowly ageing) shear stress and every even order of the response, and, as
long as the two runs stay correlated (before rearrangements decorrelate them), most of the
active noise; once they have decorrelated it is as good as two independent runs. It is a
common-random-numbers estimator and costs two runs per member.

*Ensembles.* ``members`` can grow with motility (a sequence, one entry per motility), as in
the study ("higher motility required a higher ensemble average").

*Low-pass filtering* (oscillatory shear, ``lowpass``). The study low-pass filtered the stress
before the projection at high motility. Over whole periods the 3×3 least-squares projection
is itself a narrow-band filter at ω, so any zero-phase low-pass filter with unit gain at ω
cannot change it except through end effects; the filtered estimate is therefore reported as
a cross-check (``storage_filtered``, ``loss_filtered``) next to the unfiltered projection and
the lock-in estimate.

Analytic reference: the regular honeycomb
-----------------------------------------
For :math:`U = \sum_c \lambda (A_c - A_0)^2 + \beta P_c^2 + \gamma P_c` on a regular
honeycomb of cell area :math:`A`, edge :math:`a` (:math:`A = \tfrac{3\sqrt3}{2} a^2`,
:math:`P_0 = 6a`) in a periodic box, simple shear :math:`F = I + \varepsilon\,\hat x\hat y`
preserves every cell area, so only the perimeter term changes and
:math:`\sigma_{xy} = (1/A)\,dU_c/d\varepsilon = (T/A)\,dP/d\varepsilon`, with the cell tension
:math:`T = 2\beta P + \gamma`.

*Affine.* An edge :math:`\mathbf l = l(\cos\theta, \sin\theta)` becomes
:math:`|F\mathbf l| = l\,[1 + \varepsilon\cos\theta\sin\theta + \tfrac12\varepsilon^2\sin^4\theta + O(\varepsilon^3)]`.
Summed over the six edges (angles :math:`\theta_0 + k\pi/3`): the linear term vanishes and
:math:`\sum\sin^4\theta = 9/4` for any :math:`\theta_0`, so :math:`P'' = \tfrac94 a` and

.. math:: G_\mathrm{aff} = \frac{T P''}{A} = \frac{3}{8}\,\frac{T P_0}{A}.

*Relaxed.* Non-affinely, the honeycomb relaxes by a uniform shift of one vertex
sublattice (all cells stay identical, so their areas stay :math:`A`). The three neighbours
of each such vertex form the affinely sheared equilateral triangle of side
:math:`s = \sqrt3 a`, and minimising the perimeter puts the vertex at the triangle's Fermat
point, where the three edges meet at 120° (Plateau's rule, force balance under uniform
tension). The Fermat distance sum is :math:`L^2 = \tfrac12\sum s_i^2 + 2\sqrt3\,S`; with
:math:`\sum |F\mathbf s_i|^2 = \tfrac32 s^2 \operatorname{tr}(F^TF) = \tfrac32 s^2 (2 + \varepsilon^2)`
and the area :math:`S` unchanged, :math:`P(\varepsilon) = 2L = P_0\sqrt{1 + \varepsilon^2/4}`
exactly, so :math:`P'' = P_0/4` and

.. math:: G_\mathrm{rel} = \frac{T P_0}{4A} = \frac{2}{3}\,G_\mathrm{aff},
   \qquad \sigma_{xy}^\mathrm{rel}(\varepsilon) = \frac{2\beta P(\varepsilon) + \gamma}{A}\,
   \frac{P_0\,\varepsilon/4}{\sqrt{1 + \varepsilon^2/4}}.

(:math:`T/(\sqrt3 a)` per unit area with :math:`T` the cell tension, i.e. an edge tension
:math:`2T` over :math:`2\sqrt3 a`.) Neither depends on :math:`\lambda` or :math:`A_0` or on the
orientation of the honeycomb, and both vanish with :math:`T`: at the default
:math:`p_0 = 3.7`, :math:`T = 2\beta(P_0 - p_0\sqrt{A_0}) = 0.0045` (at :math:`A = A_0 = 1`) is tiny because the
hexagon's shape index :math:`\sqrt{8\sqrt3} = 3.7224` is just above :math:`p_0` (cf. Staple et
al. 2010, Farhadifar et al. 2007: the honeycomb is a solid for
:math:`p_0 < 3.7224`, with a modulus set by the tension).

*Relaxation.* The sublattice shift :math:`\mathbf u` has stiffness
:math:`\partial^2 U_c/\partial \mathbf u^2 = T\,\partial^2 P/\partial\mathbf u^2 = (3T/a)\,I`
per cell and relative friction η/2, so after a small step strain

.. math:: \sigma_{xy}(t) = \varepsilon\,[G_\mathrm{rel} + (G_\mathrm{aff} - G_\mathrm{rel})\,e^{-t/\tau_0}],
   \qquad \tau_0 = \frac{\eta a}{6T},

and under oscillatory shear the honeycomb is a standard linear solid,
:math:`G^* = G_\mathrm{rel} + (G_\mathrm{aff} - G_\mathrm{rel})\, i\omega\tau_0/(1 + i\omega\tau_0)`.
:func:`honeycomb_moduli` returns these numbers.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activevertex import _progress, analysis
from activevertex._json import jsonable
from activevertex._tasks import map_tasks
from activevertex.exceptions import SimulationDivergedError
from activevertex.model import Model
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue

__all__ = [
    "GEOMETRIES",
    "HoneycombModuli",
    "OscillatoryShear",
    "StressRelaxation",
    "honeycomb_moduli",
    "oscillatory_shear",
    "prepare_tissue",
    "stress_relaxation",
]

GEOMETRIES = ("lees_edwards", "clamped")


# --------------------------------------------------------------------------------------
# analytic reference
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HoneycombModuli:
    r"""Shear response of a regular honeycomb (see the module docstring for the derivation).

    Attributes
    ----------
    tension : float
        Cell tension :math:`T = 2\beta P_0 + \gamma` [energy/length].
    perimeter : float
        Hexagon perimeter :math:`P_0 = \sqrt{8\sqrt3 A}` [length].
    affine : float
        :math:`G_\mathrm{aff} = \tfrac38 T P_0 / A` [stress].
    relaxed : float
        :math:`G_\mathrm{rel} = \tfrac14 T P_0 / A` [stress].
    tau : float
        Non-affine relaxation time :math:`\tau_0 = \eta a / (6T)`, :math:`a = P_0/6` [time].
    cell_area : float
        :math:`A` [length²].
    """

    tension: float
    perimeter: float
    affine: float
    relaxed: float
    tau: float
    cell_area: float
    beta: float = field(repr=False, default=0.0)
    gamma: float = field(repr=False, default=0.0)

    def relaxed_stress(self, strain: Any) -> np.ndarray:
        r"""Exact :math:`\sigma_{xy}` of the relaxed honeycomb at finite strain [stress]."""
        e = np.asarray(strain, dtype=float)
        p = self.perimeter * np.sqrt(1.0 + e**2 / 4.0)
        return (2.0 * self.beta * p + self.gamma) * self.perimeter * (e / 4.0) / np.sqrt(1.0 + e**2 / 4.0) \
            / self.cell_area

    def step_response(self, t: Any, strain: float) -> np.ndarray:
        r""":math:`\sigma_{xy}(t)` after a small step strain at :math:`t = 0` [stress]."""
        t = np.asarray(t, dtype=float)
        return strain * (self.relaxed + (self.affine - self.relaxed) * np.exp(-t / self.tau))

    def complex_modulus(self, omega: Any) -> np.ndarray:
        r""":math:`G^*(\omega) = G' + iG''` (standard linear solid) [stress]."""
        w = np.asarray(omega, dtype=float)
        x = 1j * w * self.tau
        return self.relaxed + (self.affine - self.relaxed) * x / (1.0 + x)


def honeycomb_moduli(model: Model, cell_area: float = 1.0) -> HoneycombModuli:
    r"""Affine and relaxed shear moduli and relaxation time of a regular honeycomb.

    Valid while the cell tension :math:`T = 2\beta P_0 + \gamma` is positive (the honeycomb
    is then a solid; :math:`p_0 < \sqrt{8\sqrt3} = 3.7224`). The honeycomb must fill a
    periodic box at cell area ``cell_area`` (``Tissue.hexagonal(..., periodic=True)`` has
    area 1).

    Examples
    --------
    >>> import activevertex as av
    >>> h = honeycomb_moduli(av.Model(beta=0.1, gamma=-0.74))
    >>> round(h.affine, 6), round(h.relaxed, 6), round(h.tau, 3)
    (0.006259, 0.004173, 23.06)
    """
    if not isinstance(model, Model):
        raise TypeError(f"model must be a Model, got {type(model).__name__}")
    if not (isinstance(cell_area, (int, float)) and math.isfinite(cell_area) and cell_area > 0):
        raise ValueError(f"cell_area must be a finite number > 0, got {cell_area!r}")
    p0 = math.sqrt(8.0 * math.sqrt(3.0) * cell_area)
    tension = 2.0 * model.beta * p0 + model.gamma
    if tension <= 0:
        raise ValueError(f"the honeycomb has cell tension T = 2 beta P + gamma = {tension:.3g} <= 0 with this "
                         f"model (p0 = {model.p0:.4g} >= 3.7224): it is not a tensed solid, so these moduli "
                         "do not apply; lower p0")
    return HoneycombModuli(tension=tension, perimeter=p0, affine=3.0 / 8.0 * tension * p0 / cell_area,
                           relaxed=0.25 * tension * p0 / cell_area, tau=model.eta * (p0 / 6.0) / (6.0 * tension),
                           cell_area=float(cell_area), beta=model.beta, gamma=model.gamma)


# --------------------------------------------------------------------------------------
# shared machinery
# --------------------------------------------------------------------------------------


def _seed(*parts: int) -> int:
    """A 63-bit seed derived from integers (independent streams for members/purposes)."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(2, dtype=np.uint64)[0] >> np.uint64(1))


def _motilities(motility: Any) -> np.ndarray:
    m = np.atleast_1d(np.asarray(motility, dtype=float))
    if m.ndim != 1 or m.size == 0 or not np.all(np.isfinite(m)) or np.any(m < 0):
        raise ValueError(f"motility must be a number >= 0 or a non-empty sequence of them, got {motility!r}")
    if np.unique(m).size != m.size:
        raise ValueError("motility: values must be distinct")
    return m


def _members(members: Any, n: int) -> list[int]:
    if isinstance(members, (int, np.integer)) and not isinstance(members, bool):
        out = [int(members)] * n
    else:
        out = [int(x) for x in members]
        if len(out) != n:
            raise ValueError(f"members: give one integer or one per motility ({n}), got {len(out)}")
    if any(x < 1 for x in out):
        raise ValueError(f"members must be >= 1, got {members!r}")
    return out


def _positive(name: str, x: Any, *, allow_zero: bool = False) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)) or not math.isfinite(x) \
            or x < 0 or (x == 0 and not allow_zero):
        raise ValueError(f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {x!r}")
    return float(x)


def _steps(duration: float, dt: float) -> int:
    return max(1, round(duration / dt))


def prepare_tissue(geometry: str = "lees_edwards", n_cells: int = 100, *, aspect: float | None = None,
                   model: Model | None = None, seed: int = 0, relax_time: float = 100.0, dt: float = 2.5e-3,
                   t1_length: float = 0.04, threads: int | None = 1) -> Tissue:
    """A disordered tissue relaxed at zero motility, ready for a shear protocol.

    A Lloyd-relaxed Voronoi tissue (periodic for ``"lees_edwards"``, a free rectangle for
    ``"clamped"``) is relaxed deterministically (M = 0, T1 on) for ``relax_time``. Default
    aspect: 1 (periodic) or 2 (clamped: a wide rectangle, so that the bulk is far from the
    free left and right edges, where the shear traction must vanish).
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    model = Model() if model is None else model
    if aspect is None:
        aspect = 1.0 if geometry == "lees_edwards" else 2.0
    t = Tissue.voronoi(n_cells, aspect=aspect, periodic=geometry == "lees_edwards", seed=int(seed))
    if relax_time > 0:
        sim = Simulation(t, model, dt=dt, motility=0.0, seed=_seed(seed, 1), t1_length=t1_length, threads=threads)
        sim.run(_steps(relax_time, dt) * dt)
        t = sim.tissue
    return t


class _Cell:
    """The shear cell: how strain is applied and which stress is measured."""

    def __init__(self, tissue: Tissue, geometry: str, model: Model, clamp_depth: float, bulk_fraction: float):
        self.geometry = geometry
        self.model = model
        if geometry == "lees_edwards":
            if not tissue.periodic:
                raise ValueError("geometry 'lees_edwards' needs a periodic tissue (Tissue.voronoi(..., periodic=True))")
            self.box0 = tissue.box
            self.clamped: np.ndarray = np.empty(0, dtype=np.int64)
            self.bulk_ids = None
            self.y_mid = 0.0
            return
        if tissue.periodic:
            raise ValueError("geometry 'clamped' needs a free tissue (Tissue.voronoi(..., periodic=False))")
        c = tissue.centroids()
        y0, y1 = c[:, 1].min(), c[:, 1].max()
        x0, x1 = c[:, 0].min(), c[:, 0].max()
        if y1 - y0 < 2 * clamp_depth + 2.0:
            raise ValueError(f"clamp_depth {clamp_depth} leaves no bulk in a tissue {y1 - y0:.3g} tall; use a taller "
                             "tissue (more cells or a smaller aspect) or a smaller clamp_depth")
        top = c[:, 1] >= y1 - clamp_depth
        bottom = c[:, 1] <= y0 + clamp_depth
        cells = tissue.cells
        vid = tissue.vertex_ids
        self.clamped = np.unique(np.concatenate([vid[cells[i]] for i in np.flatnonzero(top | bottom)]))
        inner_lo, inner_hi = y0 + clamp_depth, y1 - clamp_depth
        self.y_mid = 0.5 * (inner_lo + inner_hi)
        x_mid = 0.5 * (x0 + x1)
        half_h = 0.5 * bulk_fraction * (inner_hi - inner_lo)
        half_w = 0.5 * bulk_fraction * (x1 - x0)
        bulk = (np.abs(c[:, 1] - self.y_mid) <= half_h) & (np.abs(c[:, 0] - x_mid) <= half_w)
        if bulk.sum() < 3:
            raise ValueError(f"bulk_fraction {bulk_fraction} selects {int(bulk.sum())} bulk cells; need at least 3 "
                             "(use a bigger tissue or a larger bulk_fraction)")
        self.bulk_ids = {int(i) for i in tissue.cell_ids[bulk]}

    @property
    def n_bulk(self) -> int:
        return -1 if self.bulk_ids is None else len(self.bulk_ids)

    def simulation(self, tissue: Tissue, motility: float, seed: int, dt: float, t1_length: float,
                   threads: int | None) -> Simulation:
        sim = Simulation(tissue, self.model, dt=dt, motility=motility, seed=seed, t1_length=t1_length,
                         threads=threads)
        if self.clamped.size:
            sim.clamp(self.clamped)
        return sim

    def aged(self, tissue: Tissue, motility: float, noise_seed: int, age_time: float, dt: float,
             t1_length: float, threads: int | None) -> Tissue:
        """``tissue`` after ``age_time`` at ``motility`` (unchanged if either is 0), seeded by
        ``noise_seed``: the state a protocol starts its strain from."""
        if age_time <= 0 or motility <= 0:
            return tissue
        pre = self.simulation(tissue, motility, _seed(noise_seed, 2), dt, t1_length, threads)
        pre.run(_steps(age_time, dt) * dt)
        return pre.tissue

    @property
    def mode(self) -> str:
        """The :meth:`Simulation.set_shear` mode of this geometry."""
        return "box" if self.geometry == "lees_edwards" else "clamped"

    def impose_step(self, sim: Simulation, strain: float) -> int:
        """Impose a step strain ``strain`` from now on (held by the engine every step).

        Returns the step at which the tissue is at the strained state (the record's t = 0):
        box mode applies the whole strain affinely in the first move (step 1); clamped mode
        deforms every vertex affinely now (step 0) and holds the clamped layers at it."""
        sim.set_shear(self.mode, base=float(strain), y0=self.y_mid)
        if self.geometry == "lees_edwards":
            return sim.step + 1
        v = sim.tissue.vertices
        v[:, 0] += strain * (v[:, 1] - self.y_mid)
        sim.set_positions(v)
        return sim.step

    def impose_oscillation(self, sim: Simulation, amplitude: float, omega: float) -> None:
        """Impose ε(t) = amplitude · sin(ω (t − now)) from now on (evaluated every step)."""
        sim.set_shear(self.mode, amplitude=float(amplitude), omega=float(omega), t0=sim.time, y0=self.y_mid)

    def stress(self, sim: Simulation) -> float:
        t = sim.tissue
        if self.bulk_ids is None:
            return float(self.model.stress(t)[0, 1])
        ids = t.cell_ids
        sel = np.fromiter((int(i) in self.bulk_ids for i in ids), dtype=bool, count=len(ids))
        a = t.areas()[sel]
        s = self.model.cell_stresses(t)[sel, 0, 1]
        return float(np.sum(a * s) / np.sum(a))


def _run_with_retries(fn: Callable[[int], Any], seed: int, retries: int) -> tuple[Any, int]:
    """Run ``fn(seed)``; on divergence retry with a fresh seed (returns result, failures)."""
    failures = 0
    while True:
        try:
            return fn(_seed(seed, 7919, failures) if failures else seed), failures
        except SimulationDivergedError:
            failures += 1
            if failures > retries:
                raise


def _axes(ax: Any):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(4.5, 3.5))
    return ax


def _colors(n: int):
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("viridis")
    return [cmap(0.1 + 0.8 * i / max(n - 1, 1)) for i in range(n)]


def _binned(t: np.ndarray, y: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``y`` (last axis) over the samples in each bin of ``t`` (empty bins dropped)."""
    idx = np.digitize(t, edges) - 1
    keep = [b for b in range(edges.size - 1) if np.any(idx == b)]
    tb = np.array([t[idx == b].mean() for b in keep])
    yb = np.stack([y[..., idx == b].mean(axis=-1) for b in keep], axis=-1)
    return tb, yb


def _stderr(x: np.ndarray, axis: int = 0) -> np.ndarray:
    n = x.shape[axis]
    if n < 2:
        return np.full(np.delete(x.shape, axis), np.nan)
    return np.std(x, axis=axis, ddof=1) / math.sqrt(n)


def _jackknife(values: Sequence[float], full: float) -> float:
    """Jackknife standard error from leave-one-out estimates (NaN if < 2 or any NaN)."""
    v = np.asarray(values, dtype=float)
    n = v.size
    if n < 2 or not np.all(np.isfinite(v)) or not math.isfinite(full):
        return math.nan
    return float(math.sqrt((n - 1) / n * np.sum((v - v.mean()) ** 2)))


# --------------------------------------------------------------------------------------
# stress relaxation
# --------------------------------------------------------------------------------------

FIT_MODELS = ("two_phase", "biexponential", "stretched")


def _single_exponential(t, residual, amplitude, tau):
    return residual + amplitude * np.exp(-t / tau)


@dataclass(frozen=True, eq=False)
class StressRelaxation:
    r"""Result of :func:`stress_relaxation`.

    Attributes
    ----------
    motility : ndarray, shape (n_m,)
        Motilities, ascending.
    strain : float
        Step strain :math:`\varepsilon`.
    time : ndarray, shape (n_t,)
        Time since the step [time]; ``time[0] = 0`` is just after the affine step.
    stress, stress_err : ndarray, shape (n_m, n_t)
        Ensemble-mean bulk shear stress :math:`\sigma_{xy}(t)` [stress] and its standard error
        over members (NaN with one member).
    fit_curve : ndarray, shape (n_m, n_t)
        The fitted curve of ``fit_model``.
    tau_s, tau_s_err : ndarray, shape (n_m,)
        Stress-relaxation time [time]: the time at which the stress falls to
        :math:`\sigma_{xy}(0)/e`, read off the fitted curve (which smooths the noise and
        continues the slow exponential beyond the record, up to ten records); NaN for a solid
        whose plateau stays above :math:`\sigma(0)/e`.
    tau_slow, tau_slow_err : ndarray, shape (n_m,)
        Time of the slow exponential phase of the fit [time] (inf if the tail after
        ``split_time`` is flat, i.e. a plateau, within the fit bounds) and its error (errors: jackknife
        over members with at least three, else the fit covariance for ``tau_slow`` and
        ``residual_stress`` and NaN for ``tau_s``; ``tau_s_err`` is also NaN when a
        leave-one-out estimate has no 1/e crossing, i.e. only a lower bound is known).
    residual_stress, residual_stress_err : ndarray, shape (n_m,)
        Fitted plateau :math:`\sigma_{res}` [stress] and its error (never smaller than
        ``late_stress_err``).
    tau_fast, amp_fast, amp_slow : ndarray, shape (n_m,)
        Fast phase: its 1/e time [time] and amplitude :math:`A_f`; amplitude :math:`A_s` of
        the slow phase [stress].
    late_stress, late_stress_err : ndarray, shape (n_m,)
        Model-free cross-check of the plateau: mean stress over the last ``late_window`` of
        the record.
    rms_single, rms_fit : ndarray, shape (n_m,)
        RMS misfit of a single exponential with plateau, and of ``fit_model``.
    biphasic : ndarray of bool, shape (n_m,)
        Two phases resolved (``two_phase`` and ``biexponential``): a fast phase carrying at
        least 10 % of σ(0), a slow phase or plateau carrying at least 10 %, and
        τ_s ≥ 3 τ_fast.
    t1_rate : ndarray, shape (n_m,)
        T1 transitions per cell per unit time after the step (mean over runs).
    fit_model : str
    geometry : str
    members : tuple of int
        Members (± pairs if antisymmetric) per motility.
    params : dict
        Every setting of the run.
    """

    motility: np.ndarray
    strain: float
    time: np.ndarray
    stress: np.ndarray
    stress_err: np.ndarray
    fit_curve: np.ndarray
    tau_s: np.ndarray
    tau_s_err: np.ndarray
    tau_slow: np.ndarray
    tau_slow_err: np.ndarray
    residual_stress: np.ndarray
    residual_stress_err: np.ndarray
    tau_fast: np.ndarray
    amp_fast: np.ndarray
    amp_slow: np.ndarray
    late_stress: np.ndarray
    late_stress_err: np.ndarray
    rms_single: np.ndarray
    rms_fit: np.ndarray
    biphasic: np.ndarray
    t1_rate: np.ndarray
    fit_model: str
    geometry: str
    members: tuple
    params: dict = field(repr=False)
    member_stress: tuple = field(repr=False)

    @property
    def modulus(self) -> np.ndarray:
        r"""Relaxation modulus :math:`G(t) = \sigma_{xy}(t)/\varepsilon`, shape (n_m, n_t)."""
        return self.stress / self.strain

    def plot(self, ax: Any = None, *, kind: str = "curves", normalized: bool = True):
        """Plot ``kind="curves"`` (σ_xy(t), normalised by σ_xy(0) unless ``normalized=False``,
        log-binned, with the fits dashed, log time: Fig. 2a), ``"tau_s"``
        (2b) or ``"residual"`` (2c). Returns the axes."""
        ax = _axes(ax)
        m = self.motility
        if kind == "curves":
            # Log-binned for display (40 bins per record): the raw series is in ``stress``.
            t = self.time
            t0 = max(t[t > 0].min(), 1e-3 * t[-1])
            edges = np.concatenate([[-1.0], np.geomspace(t0, t[-1] * 1.0001, 41)])
            for i, c in enumerate(_colors(m.size)):
                norm = self.stress[i, 0] if normalized else 1.0
                tb, members = _binned(t, np.asarray(self.member_stress[i]) / norm, edges)
                tb = np.maximum(tb, 0.5 * t0)
                y = members.mean(axis=0)
                ax.plot(tb, y, color=c, lw=1.2, label=f"M = {m[i]:g}")
                if members.shape[0] >= 2:
                    e = _stderr(members)
                    ax.fill_between(tb, y - e, y + e, color=c, alpha=0.2, lw=0)
                ax.plot(np.maximum(t, 0.5 * t0), self.fit_curve[i] / norm, color=c, lw=0.8, ls="--")
            ax.set_xscale("log")
            ax.set_xlabel("time since step")
            ax.set_ylabel(r"$\sigma_{xy}(t)/\sigma_{xy}(0)$" if normalized else r"bulk $\sigma_{xy}$")
            ax.legend(fontsize=7, frameon=False, loc="lower left")
        elif kind in ("tau_s", "residual"):
            y, e = (self.tau_s, self.tau_s_err) if kind == "tau_s" else (self.residual_stress, self.residual_stress_err)
            ax.errorbar(m, y, yerr=np.where(np.isfinite(e), e, 0), marker="o", capsize=3,
                        label=r"fall to $\sigma(0)/e$" if kind == "tau_s" else "fitted plateau")
            if kind == "tau_s":
                ax.plot(m, self.tau_slow, "s", mfc="none", color="grey", label="slow-phase time")
                ax.set_yscale("log")
                ax.set_ylabel(r"$\tau_s$")
            else:
                ax.plot(m, self.late_stress, "s", mfc="none", color="grey", label="late-time mean")
                ax.axhline(0, color="k", lw=0.5)
                ax.set_ylabel("residual stress")
            ax.legend(fontsize=7, frameon=False)
            ax.set_xlabel("motility M")
        else:
            raise ValueError(f"kind must be 'curves', 'tau_s' or 'residual', got {kind!r}")
        return ax

    def to_dict(self) -> dict:
        """JSON-ready summary (NaN and inf → None)."""
        return jsonable({
            "motility": self.motility, "strain": self.strain, "geometry": self.geometry,
            "fit_model": self.fit_model, "members": list(self.members),
            "time": self.time, "stress": self.stress, "stress_err": self.stress_err,
            "fit_curve": self.fit_curve, "tau_s": self.tau_s, "tau_s_err": self.tau_s_err,
            "tau_slow": self.tau_slow, "tau_slow_err": self.tau_slow_err,
            "residual_stress": self.residual_stress, "residual_stress_err": self.residual_stress_err,
            "tau_fast": self.tau_fast, "amp_fast": self.amp_fast, "amp_slow": self.amp_slow,
            "late_stress": self.late_stress, "late_stress_err": self.late_stress_err,
            "rms_single": self.rms_single, "rms_fit": self.rms_fit,
            "biphasic": [bool(b) for b in self.biphasic], "t1_rate": self.t1_rate, "params": self.params,
        })


class _Fit:
    """One fit of a relaxation curve: the curve, τ_s, the plateau and the fast phase."""

    def __init__(self, t: np.ndarray, s: np.ndarray, model: str, t_split: float):
        from scipy import optimize

        self.ok = True
        self.curve = np.full_like(s, np.nan)
        self.tau_slow = self.tau_slow_err = self.residual = self.residual_err = math.nan
        self.tau_fast = self.amp_fast = self.amp_slow = self.rms = math.nan
        self.degenerate = False
        if model == "two_phase":
            tail = t >= t_split
            if tail.sum() < 5:
                raise ValueError(f"split_time {t_split} leaves fewer than 5 samples for the slow phase; "
                                 "lower it or record longer")
            tt, ss = t[tail], s[tail]
            res0 = float(ss[-max(1, ss.size // 10):].mean())
            tau0 = max(0.3 * (t[-1] - t_split), t_split)
            a0 = float(ss[0] - res0) * math.exp(t_split / tau0)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    # Bounded so that a flat, noisy tail cannot run off to a degenerate
                    # "slow exponential against plateau" pair: |σ_res|, |A_s| ≤ 2|σ(0)|, and
                    # τ_slow ≤ 3 records (at the bound: slower than the record resolves).
                    # The fit works in units of |σ(0)| (bounded trust-region steps stall on raw
                    # stresses of order 1e-4).
                    unit = abs(float(s[0])) or 1.0
                    p, cov = optimize.curve_fit(
                        _single_exponential, tt, ss / unit,
                        p0=[float(np.clip(res0 / unit, -1.9, 1.9)), float(np.clip(a0 / unit, -1.9, 1.9)),
                            min(tau0, 2 * t[-1])],
                        bounds=([-2.0, -2.0, 1e-3 * t_split], [2.0, 2.0, 3 * t[-1]]), x_scale=[1.0, 1.0, tau0],
                        max_nfev=20000)
                    p, cov = p * [unit, unit, 1.0], cov * np.outer([unit, unit, 1.0], [unit, unit, 1.0])
                    self.degenerate = bool(p[2] >= 0.99 * 3 * t[-1] or max(abs(p[0]), abs(p[1])) >= 1.98 * unit)
            except (RuntimeError, ValueError):
                self.ok = False
                return
            err = np.sqrt(np.abs(np.diag(cov)))
            if self.degenerate:
                # A flat tail: no slow exponential is resolved after t_split (it has decayed
                # already, or is slower than three records); the plateau is the mean of the
                # second half of the tail.
                late = ss[tt >= 0.5 * (tt[0] + tt[-1])]
                p = np.array([float(late.mean()), 0.0, math.inf])
                err = np.array([float(late.std(ddof=1) / math.sqrt(late.size)), 0.0, math.nan])
            self.residual, self.amp_slow, self.tau_slow = map(float, p)
            self.residual_err, self.tau_slow_err = float(err[0]), float(err[2])
            slow = _single_exponential(t, *p) if math.isfinite(p[2]) else np.full_like(t, p[0])
            fast = s - slow
            self.amp_fast = float(fast[0])
            head = np.flatnonzero(t < t_split)
            target = self.amp_fast / math.e
            cross: Any = head[np.flatnonzero((fast[head] - target) * np.sign(self.amp_fast) <= 0)] if self.amp_fast else []
            if len(cross) and cross[0] > 0:
                i = int(cross[0])
                self.tau_fast = float(t[i - 1] + (target - fast[i - 1]) * (t[i] - t[i - 1]) / (fast[i] - fast[i - 1]))
            self.curve = slow + (self.amp_fast * np.exp(-t / self.tau_fast) if math.isfinite(self.tau_fast) else 0.0)
        else:
            fit = _fit(t, s, model)
            if fit is None:
                self.ok = False
                return
            key = "tau_slow" if model == "biexponential" else "tau"
            self.tau_slow, self.tau_slow_err = float(fit.params[key]), float(fit.param_errors[key])
            self.residual, self.residual_err = fit.residual_stress, fit.residual_stress_err
            if model == "biexponential":
                self.tau_fast, self.amp_fast = fit.params["tau_fast"], fit.params["a_fast"]
                self.amp_slow = fit.params["a_slow"]
            self.curve = fit(t)
        self.rms = float(np.sqrt(np.mean((self.curve - s) ** 2)))

    def biphasic(self, s0: float) -> bool:
        if not (self.ok and math.isfinite(self.tau_fast) and not math.isnan(self.tau_slow)):
            return False            # (tau_slow = inf: the second phase is a plateau)
        return bool(self.amp_fast >= 0.1 * s0 and self.amp_slow + self.residual >= 0.1 * s0
                    and self.tau_slow >= 3 * self.tau_fast)

    def tau_e(self, t: np.ndarray) -> float:
        """Time at which the fitted curve falls to σ(0)/e (linear interpolation; beyond the
        record the slow exponential of the fit is extrapolated, up to ten records)."""
        if not self.ok:
            return math.nan
        c = self.curve
        target = c[0] / math.e
        below = np.flatnonzero(c <= target) if c[0] > 0 else np.flatnonzero(c >= target)
        if below.size:
            i = int(below[0])
            return float(t[i - 1] + (target - c[i - 1]) * (t[i] - t[i - 1]) / (c[i] - c[i - 1])) if i else 0.0
        if math.isfinite(self.tau_slow) and math.isfinite(self.residual):
            a = c[-1] - self.residual
            q = (target - self.residual) / a if a else -1.0
            if 0 < q < 1:
                x = t[-1] - self.tau_slow * math.log(q)
                return float(x) if x < 10 * t[-1] else math.nan
        return math.nan


def _fit(t: np.ndarray, s: np.ndarray, model: str):
    """analysis.fit_stress_relaxation, quietly; ``None`` if it fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return analysis.fit_stress_relaxation(t, s, model=model)
        except ValueError:
            return None


def _single_fit_rms(t: np.ndarray, s: np.ndarray) -> float:
    from scipy import optimize

    res0 = float(s[-max(1, s.size // 10):].mean())
    amp0 = float(s[0] - res0)
    crossed = np.flatnonzero(np.abs(s - res0) < abs(amp0) / math.e)
    tau0 = float(t[crossed[0]]) if crossed.size and t[crossed[0]] > 0 else 0.3 * t[-1]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p, _ = optimize.curve_fit(_single_exponential, t, s, p0=[res0, amp0, tau0],
                                      bounds=([-np.inf, -np.inf, 1e-9 * t[-1]], [np.inf, np.inf, 1e3 * t[-1]]),
                                      max_nfev=20000)
    except (RuntimeError, ValueError):
        return math.nan
    return float(np.sqrt(np.mean((_single_exponential(t, *p) - s) ** 2)))


def stress_relaxation(motility: Any = (0.001, 0.003, 0.01), *, strain: float = 0.1, duration: float = 300.0,
                      geometry: str = "lees_edwards", n_cells: int = 100, aspect: float | None = None,
                      members: Any = 2, model: Model | None = None, dt: float = 2.5e-3, t1_length: float = 0.04,
                      relax_time: float = 100.0, age_time: float = 50.0, split_time: float = 20.0,
                      n_samples: int = 100, sample_every: float = 1.0, antisymmetric: bool = True,
                      fit_model: str = "two_phase", late_window: float = 0.2,
                      clamp_depth: float = 1.0, bulk_fraction: float = 0.5, seed: int = 0,
                      threads: int | None = 1, retries: int = 2, tissues: Sequence[Tissue] | None = None,
                      ) -> StressRelaxation:
    r"""Step shear and relaxation of the bulk shear stress (the study's Fig. 2a–c).

    For each motility and member: a prepared tissue (:func:`prepare_tissue`, one per member,
    shared by the motilities) is aged at the motility for ``age_time`` (clamped layers held
    in the clamped geometry), sheared affinely by ``strain`` at :math:`t = 0` and held there
    by the engine every step (``set_shear(base=strain)``: a jump, see the module docstring);
    :math:`\sigma_{xy}` of the bulk is sampled at ``n_samples`` log-spaced times and every
    ``sample_every`` up to ``duration``. With ``antisymmetric`` each member is a ± pair
    (module docstring).

    Fit (documented model), ``fit_model="two_phase"`` (default): the classic peeling of a
    biphasic decay into two exponentials and a plateau (the dashed curve of the plot is
    :math:`\sigma_{res} + A_s e^{-t/\tau_{slow}} + A_f e^{-t/\tau_{fast}}`). The slow phase is fitted on :math:`t \ge t_{split}` (``split_time``) by

    .. math:: \sigma(t) = \sigma_{res} + A_s\, e^{-t/\tau_{slow}},

    which gives the slow time ``tau_slow``, the plateau ``residual_stress`` =
    :math:`\sigma_{res}` and :math:`A_s`; the fast phase is what remains at early times,
    :math:`\sigma(t) - \sigma_{res} - A_s e^{-t/\tau_{slow}}`, with amplitude
    :math:`A_f = \sigma(0) - \sigma_{res} - A_s` and 1/e time ``tau_fast``. The fast phase
    is the deterministic, non-affine elastic relaxation of the vertices (it is there at M = 0,
    see :func:`honeycomb_moduli`; at the default mechanics it is about 90 % complete after
    20 time units, hence the default split); the slow phase is the motility-driven relaxation
    by rearrangements. A full five-parameter biexponential fit is offered too
    (``"biexponential"``, ``tau_slow`` = its slow time), as is a stretched exponential
    (``"stretched"``, :math:`\sigma_{res} + \Delta e^{-(t/\tau)^b}`, ``tau_slow`` = τ), both by
    :func:`activevertex.analysis.fit_stress_relaxation`; on noisy records the biexponential
    becomes degenerate, which is why the peeling is the default. When ``tau_slow`` exceeds
    the record the plateau is an extrapolation (large error bar); the fit is bounded
    (:math:`|\sigma_{res}|, |A_s| \le 2|\sigma(0)|`, ``tau_slow`` ≤ three records).

    The relaxation time ``tau_s`` is the time at which the fitted curve falls to
    :math:`\sigma_{xy}(0)/e` — the usual definition for a stress-relaxation test, which
    needs no separation of phases: at the default mechanics the elastic phase alone only
    reaches :math:`G_\mathrm{rel}/G_\mathrm{aff} \approx 0.5`, so the fall to 1/e requires
    the motility-driven phase, and a solid (plateau above 1/e) has ``tau_s`` = NaN. The slow
    exponential time ``tau_slow`` is not used for it: at low motility the slow phase that
    is visible within the record is a small creep (≈ 10 % of σ(0)) on top of a plateau, so
    its time says little about how fast the stress relaxes.

    Cross-check of the plateau: ``late_stress`` (mean over the last ``late_window`` of the
    record, model-free).

    Parameters
    ----------
    motility : float or sequence of float
        Motilities M (sorted ascending in the result).
    strain : float
        Step strain ε (> 0).
    duration : float
        Record length after the step [time].
    geometry : {"lees_edwards", "clamped"}
    n_cells, aspect
        Tissue size and aspect (see :func:`prepare_tissue`).
    members : int or sequence of int
        Ensemble members per motility.
    model : Model, optional
        Default ``Model()`` (p0 = 3.7).
    dt, t1_length
        Integration step and T1 threshold.
    relax_time, age_time : float
        Deterministic relaxation of each prepared tissue, and ageing at the motility before
        the step [time].
    split_time : float
        ``two_phase``: start of the slow-phase fit [time].
    n_samples, sample_every
        Log-spaced sample times (plus t = 0), and a uniform grid of this spacing [time].
    antisymmetric : bool
        ± pairs with common noise (see the module docstring).
    fit_model : {"two_phase", "biexponential", "stretched"}
    late_window : float
        Fraction of the record (in time) averaged for ``late_stress``.
    clamp_depth, bulk_fraction : float
        Clamped geometry only: thickness (in units of length, about one cell diameter) of the
        clamped top/bottom layers, measured on cell centroids; central fraction of the
        unclamped height and of the width whose cells make the bulk.
    seed : int
        Master seed; members, motilities and purposes get independent derived seeds.
    threads : int or None
        Engine threads per run (default 1).
    retries : int
        A member that diverges is re-run with a fresh seed up to this many times.
    tissues : sequence of Tissue, optional
        Prepared tissues to use instead of :func:`prepare_tissue` (one per member; at least
        ``max(members)``).

    Returns
    -------
    StressRelaxation
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    if fit_model not in FIT_MODELS:
        raise ValueError(f"fit_model must be one of {FIT_MODELS}, got {fit_model!r}")
    strain = _positive("strain", strain)
    duration = _positive("duration", duration)
    age_time = _positive("age_time", age_time, allow_zero=True)
    split_time = _positive("split_time", split_time)
    sample_every = _positive("sample_every", sample_every)
    if not 0 < late_window < 1:
        raise ValueError(f"late_window must be in (0, 1), got {late_window!r}")
    if not 0 < bulk_fraction <= 1:
        raise ValueError(f"bulk_fraction must be in (0, 1], got {bulk_fraction!r}")
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 8:
        raise ValueError(f"n_samples must be an integer >= 8, got {n_samples!r}")
    model = Model() if model is None else model
    raw = _motilities(motility)
    order = np.argsort(raw)
    mot = raw[order]
    nmem = _members(members, mot.size)
    nmem = [nmem[i] for i in order]
    if tissues is None:
        tissues = [prepare_tissue(geometry, n_cells, aspect=aspect, model=model, seed=_seed(seed, 11, k),
                                  relax_time=relax_time, dt=dt, t1_length=t1_length, threads=threads)
                   for k in range(max(nmem))]
    elif len(tissues) < max(nmem):
        raise ValueError(f"tissues: need at least max(members) = {max(nmem)} prepared tissues, got {len(tissues)}")

    grid = np.concatenate([[0.0], np.geomspace(dt, duration, n_samples), np.arange(0.0, duration, sample_every),
                           [duration]])
    steps = np.unique(np.round(grid / dt).astype(np.int64))
    steps = steps[steps <= _steps(duration, dt)]
    t = steps * dt
    signs = (1.0, -1.0) if antisymmetric else (1.0,)

    def record(sim: Simulation, cell: _Cell, start: int) -> np.ndarray:
        # The engine holds the strain every step; Python only samples between chunks.
        rec = np.empty(steps.size)
        for j, s in enumerate(steps):
            ahead = int(start + s) - sim.step
            if ahead > 0:
                sim.run_steps(ahead)
            rec[j] = cell.stress(sim)
        return rec

    curves, t1 = [], []
    failures = 0
    bar = _progress.bar(sum(nmem), "stress relaxation", unit="run")
    for i, m in enumerate(mot):
        member_curves, t1_m = [], []
        for k in range(nmem[i]):
            base = tissues[k]

            def one(noise_seed: int, base=base, m=float(m)):
                cell = _Cell(base, geometry, model, clamp_depth, bulk_fraction)
                aged = cell.aged(base, m, noise_seed, age_time, dt, t1_length, threads)
                out, t1c = [], 0
                for sgn in signs:
                    sim = cell.simulation(aged, m, _seed(noise_seed, 3), dt, t1_length, threads)
                    n0 = sim.t1_count
                    out.append(sgn * record(sim, cell, cell.impose_step(sim, sgn * strain)))
                    t1c += sim.t1_count - n0
                return np.mean(out, axis=0), t1c / len(signs) / max(base.n_cells, 1) / (steps[-1] * dt)

            (curve, rate), f = _run_with_retries(one, _seed(seed, 13, i, k), retries)
            failures += f
            member_curves.append(curve)
            t1_m.append(rate)
            bar.update()
        curves.append(np.array(member_curves))
        t1.append(float(np.mean(t1_m)))
    bar.close()

    late = t >= t[-1] * (1.0 - late_window)
    rows = []
    for mc in curves:
        mean = mc.mean(axis=0)
        fit = _Fit(t, mean, fit_model, split_time)
        n = mc.shape[0]
        if n >= 3 and fit.ok:
            loo = [_Fit(t, np.delete(mc, j, axis=0).mean(axis=0), fit_model, split_time) for j in range(n)]
            slow_err = _jackknife([f.tau_slow if f.ok else math.nan for f in loo], fit.tau_slow)
            res_err = _jackknife([f.residual if f.ok else math.nan for f in loo], fit.residual)
            tau_err = _jackknife([f.tau_e(t) for f in loo], fit.tau_e(t))
        else:
            slow_err, res_err, tau_err = fit.tau_slow_err, fit.residual_err, math.nan
        late_members = mc[:, late].mean(axis=1)
        late_err = float(_stderr(late_members[:, None])[0])
        if math.isfinite(late_err):
            # The plateau cannot be known better than the late-time stress it is fitted to.
            res_err = max(res_err, late_err) if math.isfinite(res_err) else late_err
        rows.append({
            "tau_s": fit.tau_e(t), "tau_s_err": tau_err, "tau_slow": fit.tau_slow, "tau_slow_err": slow_err,
            "residual": fit.residual, "residual_err": res_err,
            "tau_fast": fit.tau_fast, "amp_fast": fit.amp_fast, "amp_slow": fit.amp_slow,
            "late": float(late_members.mean()), "late_err": late_err,
            "rms_single": _single_fit_rms(t, mean), "rms_fit": fit.rms, "curve": fit.curve,
            "biphasic": fit.biphasic(float(mean[0]))})

    def col(key: str) -> np.ndarray:
        return np.array([r[key] for r in rows], dtype=float)

    params = {"n_cells": n_cells, "aspect": aspect, "duration": duration, "dt": dt, "t1_length": t1_length,
                  "relax_time": relax_time, "age_time": age_time, "split_time": split_time, "antisymmetric": antisymmetric,
                  "seed": seed, "clamp_depth": clamp_depth if geometry == "clamped" else None,
                  "bulk_fraction": bulk_fraction if geometry == "clamped" else None,
                  "model": repr(model), "diverged_and_rerun": failures, "late_window": late_window}
    return StressRelaxation(
        motility=mot, strain=strain, time=t, stress=np.array([c.mean(axis=0) for c in curves]),
        stress_err=np.array([_stderr(c) for c in curves]),
        fit_curve=np.array([r["curve"] for r in rows]), tau_s=col("tau_s"), tau_s_err=col("tau_s_err"),
        tau_slow=col("tau_slow"), tau_slow_err=col("tau_slow_err"),
        residual_stress=col("residual"), residual_stress_err=col("residual_err"),
        tau_fast=col("tau_fast"), amp_fast=col("amp_fast"), amp_slow=col("amp_slow"),
        late_stress=col("late"), late_stress_err=col("late_err"), rms_single=col("rms_single"),
        rms_fit=col("rms_fit"), biphasic=np.array([r["biphasic"] for r in rows]), t1_rate=np.array(t1),
        fit_model=fit_model, geometry=geometry, members=tuple(nmem), params=params,
        member_stress=tuple(curves))


# --------------------------------------------------------------------------------------
# oscillatory shear
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Schedule:
    """Sampling of one frequency: ``samples`` stress samples per period, ``sample_steps``
    steps apart (a whole number of steps per period, so the analysed window is whole periods
    of samples)."""

    omega: float          # realised angular frequency 2π/(samples·sample_steps·dt)
    samples: int          # samples per period
    sample_steps: int
    transient_samples: int
    periods: int


def _schedule(omega: float, dt: float, periods: int, transient: float | None, sample_every: float,
              min_samples: int, window: float | None = None) -> _Schedule:
    period = 2.0 * math.pi / omega
    if window is not None:
        periods = max(periods, math.floor(window / period + 0.5))
    n = max(min_samples, math.ceil(period / sample_every))
    k = max(1, round(period / n / dt))
    n = max(min_samples, round(period / (k * dt)))
    w = 2.0 * math.pi / (n * k * dt)
    tr = period if transient is None else transient
    return _Schedule(omega=w, samples=n, sample_steps=k, transient_samples=math.ceil(tr / (k * dt) - 1e-9),
                     periods=periods)


def _oscillate(cell: _Cell, sim: Simulation, eps0: float, sch: _Schedule) -> tuple[np.ndarray, np.ndarray]:
    """Impose ε0 sin(ω t) (in the engine, every step) and sample the stress every
    ``sample_steps`` steps from t = 0 (the moment the shear is set) on; returns (times, stress)."""
    total = sch.transient_samples + sch.samples * sch.periods
    cell.impose_oscillation(sim, eps0, sch.omega)
    times = np.arange(total + 1) * (sch.sample_steps * sim.dt)
    stress = np.empty(total + 1)
    stress[0] = cell.stress(sim)
    for k in range(1, total + 1):
        sim.run_steps(sch.sample_steps)
        stress[k] = cell.stress(sim)
    return times, stress


def _lowpass_moduli(t: np.ndarray, s: np.ndarray, eps0: float, omega: float, periods: int, cutoff: float):
    """Study-style filtered estimate: zero-phase Butterworth (order 2, forward–backward) at
    ``cutoff``·ω on the uniformly sampled series, gain at ω divided out, then the 3×3 projection."""
    from scipy import signal

    fs = 1.0 / (t[1] - t[0])
    wc = cutoff * omega / (2 * math.pi)
    if wc >= 0.5 * fs:
        return analysis.storage_loss_moduli(t, s, eps0, omega, periods=periods)
    sos = signal.butter(2, wc, fs=fs, output="sos")
    filt = signal.sosfiltfilt(sos, s)
    _, h = signal.sosfreqz(sos, worN=[omega / (2 * math.pi)], fs=fs)
    g = float(np.abs(h[0]) ** 2)
    return analysis.storage_loss_moduli(t, filt, eps0 * g, omega, periods=periods)


@dataclass(frozen=True, eq=False)
class OscillatoryShear:
    r"""Result of :func:`oscillatory_shear`.

    Attributes
    ----------
    motility : ndarray, shape (n_m,)
        Motilities, ascending.
    omega : ndarray, shape (n_w,)
        Realised angular frequencies (a whole number of steps between samples and of samples
        per period), ascending.
    strain_amplitude : float
        :math:`\varepsilon_0`.
    storage, loss : ndarray, shape (n_m, n_w)
        :math:`G'`, :math:`G''` by the study's 3×3 projection of the ensemble-mean stress.
    storage_err, loss_err : ndarray, shape (n_m, n_w)
        Standard errors: over members when there are at least three; with two, the larger of
        that and ``noise`` (two members give one degree of freedom); with one, ``noise``.
    noise : ndarray, shape (n_m, n_w)
        Noise estimate from the symmetric halves of the ± pairs (their projection at ω is
        pure noise, and at least as large as that of the antisymmetric halves), as a standard
        error of the ensemble-mean moduli; NaN if not antisymmetric. It is conservative: the
        symmetric half also carries the tissue's slowly ageing own stress, which the ± pair
        removes from the response, so at the lowest frequencies it can exceed the spread of
        the members several times.
    storage_lockin, loss_lockin : ndarray, shape (n_m, n_w)
        Lock-in (Hann-window) cross-check on the same data.
    storage_filtered, loss_filtered : ndarray, shape (n_m, n_w)
        The projection after the study's zero-phase low-pass filter (NaN if ``lowpass`` is None).
    omega_c, tau_V, tau_V_err : ndarray, shape (n_m,)
        :math:`G' = G''` crossover (see ``crossing``), :math:`\tau_V = 1/\omega_c` (NaN if no crossing in
        the swept range) and its error: the standard deviation of :math:`\tau_V` over a
        parametric bootstrap (G′, G″ redrawn from normal distributions with the errors above).
    crossing_fraction : ndarray, shape (n_m,)
        Fraction of bootstrap draws with a crossing in the swept range.
    linear : dict or None
        Linear-regime check: for each motility, :math:`G'` and :math:`G''` at ``omega_linear``
        for amplitudes ε0 and ``linear_factor``·ε0, and the relative change of :math:`|G^*|`.
    t1_rate : ndarray, shape (n_m, n_w)
        T1 transitions per cell per unit time during the runs.
    members : tuple of int
    params : dict
    """

    motility: np.ndarray
    omega: np.ndarray
    strain_amplitude: float
    storage: np.ndarray
    loss: np.ndarray
    storage_err: np.ndarray
    loss_err: np.ndarray
    storage_lockin: np.ndarray
    loss_lockin: np.ndarray
    storage_filtered: np.ndarray
    loss_filtered: np.ndarray
    omega_c: np.ndarray
    tau_V: np.ndarray
    tau_V_err: np.ndarray
    crossing_fraction: np.ndarray
    noise: np.ndarray
    t1_rate: np.ndarray
    geometry: str
    members: tuple
    linear: dict | None = field(repr=False)
    params: dict = field(repr=False)
    member_storage: np.ndarray = field(repr=False)
    member_loss: np.ndarray = field(repr=False)

    @property
    def tan_delta(self) -> np.ndarray:
        r"""Loss tangent :math:`G''/G'`, shape (n_m, n_w)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.loss / self.storage

    def plot(self, ax: Any = None, *, kind: str = "moduli"):
        """Plot ``kind="moduli"`` (G′ solid, G″ dashed vs ω: Fig. 2d), ``"tan_delta"`` (2e) or
        ``"tau_V"`` (2f). Returns the axes."""
        ax = _axes(ax)
        m, w = self.motility, self.omega
        cols = _colors(m.size)
        if kind == "moduli":
            for i, c in enumerate(cols):
                for y, e, ls, name in ((self.storage[i], self.storage_err[i], "-", "G'"),
                                       (self.loss[i], self.loss_err[i], "--", "G''")):
                    ok = y > 0
                    ax.errorbar(w[ok], y[ok], yerr=np.where(np.isfinite(e), e, 0)[ok], color=c, ls=ls,
                                marker="o" if ls == "-" else "s", ms=3, capsize=2,
                                label=f"{name}, M = {m[i]:g}")
                if math.isfinite(self.omega_c[i]):
                    ax.axvline(self.omega_c[i], color=c, lw=0.6, ls=":")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(r"$\omega$")
            ax.set_ylabel(r"$G'$ (solid), $G''$ (dashed)")
            ax.legend(fontsize=6, frameon=False, ncol=2)
        elif kind == "tan_delta":
            td = self.tan_delta
            for i, c in enumerate(cols):
                ok = np.isfinite(td[i]) & (td[i] > 0)
                ax.plot(w[ok], td[i][ok], "o-", color=c, ms=3, label=f"M = {m[i]:g}")
            ax.axhline(1.0, color="k", lw=0.5)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(r"$\omega$")
            ax.set_ylabel(r"$\tan\delta = G''/G'$")
            ax.legend(fontsize=7, frameon=False)
        elif kind == "tau_V":
            e = np.where(np.isfinite(self.tau_V_err), self.tau_V_err, 0)
            ax.errorbar(m, self.tau_V, yerr=e, marker="o", capsize=3)
            ax.set_yscale("log")
            ax.set_xlabel("motility M")
            ax.set_ylabel(r"$\tau_V = 1/\omega_c$")
        else:
            raise ValueError(f"kind must be 'moduli', 'tan_delta' or 'tau_V', got {kind!r}")
        return ax

    def to_dict(self) -> dict:
        """JSON-ready summary (NaN → None)."""
        return jsonable({
            "motility": self.motility, "omega": self.omega, "strain_amplitude": self.strain_amplitude,
            "geometry": self.geometry, "members": list(self.members),
            "storage": self.storage, "storage_err": self.storage_err, "loss": self.loss, "loss_err": self.loss_err,
            "storage_lockin": self.storage_lockin, "loss_lockin": self.loss_lockin,
            "storage_filtered": self.storage_filtered, "loss_filtered": self.loss_filtered,
            "tan_delta": self.tan_delta, "omega_c": self.omega_c, "tau_V": self.tau_V,
            "tau_V_err": self.tau_V_err, "crossing_fraction": self.crossing_fraction, "noise": self.noise,
            "t1_rate": self.t1_rate, "linear": self.linear, "params": self.params,
        })


def _sweep_member(*, i: int, k: int, m: float, scheds: list[_Schedule], tissue: Tissue, geometry: str,
                  model: Model, clamp_depth: float, bulk_fraction: float, dt: float, t1_length: float,
                  threads: int | None, age_time: float, antisymmetric: bool, eps0: float, seed: int,
                  retries: int, swept: list[bool], linear: tuple[int, float] | None) -> dict[str, Any]:
    """Member ``k`` of motility ``i`` of :func:`oscillatory_shear` (a task: module level,
    picklable arguments): the stress at every frequency, ``(t, antisymmetric half, symmetric
    half or None, T1 rate)`` each (None where not ``swept``), and at the linear-regime check
    ``(j, ε)`` if given. The
    tissue is aged once per noise seed; the seeds depend on ``(i, k)``, not on where it runs."""
    signs = (1.0, -1.0) if antisymmetric else (1.0,)
    aged_cache: dict[int, tuple[_Cell, Tissue]] = {}

    def aged_tissue(noise_seed: int) -> tuple[_Cell, Tissue]:
        if noise_seed not in aged_cache:
            cell = _Cell(tissue, geometry, model, clamp_depth, bulk_fraction)
            aged_cache[noise_seed] = (cell, cell.aged(tissue, m, noise_seed, age_time, dt, t1_length, threads))
        return aged_cache[noise_seed]

    def one(sch: _Schedule, amp: float, noise_seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, float]:
        cell, aged = aged_tissue(noise_seed)
        out: list[np.ndarray] = []
        t1c, tt = 0, np.empty(0)
        for sgn in signs:
            sim = cell.simulation(aged, m, _seed(noise_seed, 3), dt, t1_length, threads)
            n0 = sim.t1_count
            tt, ss = _oscillate(cell, sim, sgn * amp, sch)
            out.append(ss)
            t1c += sim.t1_count - n0
        anti = 0.5 * (out[0] - out[1]) if antisymmetric else out[0]
        sym = 0.5 * (out[0] + out[1]) if antisymmetric else None
        return tt, anti, sym, t1c / len(signs) / tissue.n_cells / tt[-1]

    base, failures = _seed(seed, 17, i, k), 0
    series: list[Any] = []
    for sch, run in zip(scheds, swept):
        if not run:
            series.append(None)
            continue

        def at_schedule(s: int, sch: _Schedule = sch) -> Any:
            return one(sch, eps0, s)

        r, f = _run_with_retries(at_schedule, base, retries)
        series.append(r)
        failures += f
    at_linear = None
    if linear is not None:
        at_linear, f = _run_with_retries(lambda s: one(scheds[linear[0]], linear[1], s), base, retries)
        failures += f
    return {"series": series, "linear": at_linear, "failures": failures}


def oscillatory_shear(motility: Any = (0.005, 0.0075, 0.01), omega: Any = (0.01, 0.03, 0.1, 0.3), *,
                      strain_amplitude: float = 0.05, periods: int = 1, window: float | None = None,
                      transient: float | None = 150.0,
                      geometry: str = "lees_edwards", n_cells: int = 100, aspect: float | None = None,
                      members: Any = 1, model: Model | None = None, dt: float = 2.5e-3,
                      t1_length: float = 0.04, relax_time: float = 100.0, age_time: float = 50.0,
                      sample_every: float = 0.25, min_samples: int = 40,
                      antisymmetric: bool = True, lowpass: float | None = 4.0,
                      linear_check: bool = True, linear_factor: float = 0.5, omega_linear: float | None = None,
                      linear_motility: Any = None, min_omega: Any = None,
                      crossing: str = "last", clamp_depth: float = 1.0, bulk_fraction: float = 0.5,
                      seed: int = 0, threads: int | None = 1, retries: int = 2,
                      tissues: Sequence[Tissue] | None = None, workers: int | None = None) -> OscillatoryShear:
    r"""Small-amplitude oscillatory shear sweep (the study's Fig. 2d–f).

    For each motility, member and frequency, a prepared tissue (shared by all motilities and
    frequencies of a member) is aged at the motility for ``age_time`` and then sheared with
    :math:`\varepsilon(t) = \varepsilon_0 \sin\omega t` (imposed by the engine every step, see the
    module docstring; the stress is sampled every ``sample_every`` or less)
    for ``transient`` + ``periods`` whole periods. On the last ``periods`` periods of the
    ensemble-mean stress: :math:`G'`, :math:`G''` by the study's 3×3 projection
    (:func:`activevertex.analysis.storage_loss_moduli`), the lock-in cross-check
    (:func:`activevertex.analysis.lockin_moduli`) and, if ``lowpass``, the projection after
    the study's low-pass filter. Then :math:`\tan\delta`, the crossover :math:`\omega_c`
    (:func:`activevertex.analysis.crossover_frequency`) and :math:`\tau_V = 1/\omega_c`.

    Linear-regime check (``linear_check``): at ``omega_linear`` (default: the swept
    frequency nearest the geometric middle of the sweep, near the crossovers) each motility
    in ``linear_motility`` (default: all) is also run at amplitude ``linear_factor``·ε0 with
    the same seeds (common noise, so the comparison is sharper than either error bar);
    ``linear["rows"][i]["rel_change"]`` is
    :math:`|G^*(f\varepsilon_0) - G^*(\varepsilon_0)|/|G^*(\varepsilon_0)|`.

    Parameters
    ----------
    motility : float or sequence of float
    omega : float or sequence of float
        Requested angular frequencies; each is realised as 2π/(N·k·dt) with N samples k
        steps per period (``result.omega``).
    strain_amplitude : float
        ε0 (keep it small: linear response).
    periods : int
        Whole periods analysed after the transient (at least).
    window : float or None
        If given, analyse ``round(window / period)`` whole periods when that is more than
        ``periods``: a similar analysed time, hence a similar noise, at every frequency.
    transient : float or None
        Time discarded before the analysed periods [time]; None: one period. Should exceed a
        few τ_V.
    geometry, n_cells, aspect, model, dt, t1_length, relax_time, age_time, clamp_depth, bulk_fraction, seed,
    threads, retries, tissues
        As in :func:`stress_relaxation`. With ``geometry="clamped"`` only the clamped layers
        follow ε(t) and the bulk is driven through the tissue (module docstring: its strain is
        below ε0 except at the lowest frequencies).
    members : int or sequence of int
        Members per motility (raise it with motility, as the study did).
    sample_every : float
        Longest interval between stress samples [time] (the strain itself is exact at every
        step; finer sampling only averages more of the fast stress noise).
    min_samples : int
        At least this many stress samples per period.
    antisymmetric : bool
        ± pairs with common noise.
    lowpass : float or None
        Cut-off of the study's low-pass filter as a multiple of ω (None: skip).
    linear_check, linear_factor, omega_linear, linear_motility
        See above.
    min_omega : float or sequence of float, optional
        Per motility (same order as ``motility``): requested frequencies below it are not run
        for that motility, and its moduli there are NaN (a fluid's lowest frequencies add
        nothing once its crossover is well inside the sweep). The crossover and its error use
        the frequencies swept.
    crossing : {"last", "first"}
        Which G' = G'' crossing defines ω_c when noise makes several: the highest upward
        crossing (default; the onset of the elastic regime, bracketed by the best-measured
        points) or the lowest one.
    workers : int, optional
        Worker processes for the members (one task per motility and member); the result does
        not depend on it.

    Returns
    -------
    OscillatoryShear
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    if crossing not in ("last", "first"):
        raise ValueError(f"crossing must be 'last' or 'first', got {crossing!r}")
    eps0 = _positive("strain_amplitude", strain_amplitude)
    age_time = _positive("age_time", age_time, allow_zero=True)
    sample_every = _positive("sample_every", sample_every)
    if isinstance(periods, bool) or not isinstance(periods, (int, np.integer)) or periods < 1:
        raise ValueError(f"periods must be an integer >= 1, got {periods!r}")
    if transient is not None:
        transient = _positive("transient", transient, allow_zero=True)
    if lowpass is not None:
        lowpass = _positive("lowpass", lowpass)
        if lowpass <= 1:
            raise ValueError(f"lowpass is the cut-off in units of omega and must exceed 1, got {lowpass!r}")
    if isinstance(min_samples, bool) or not isinstance(min_samples, (int, np.integer)) or min_samples < 8:
        raise ValueError(f"min_samples must be an integer >= 8, got {min_samples!r}")
    w_req = np.atleast_1d(np.asarray(omega, dtype=float))
    if w_req.ndim != 1 or w_req.size == 0 or not np.all(np.isfinite(w_req)) or np.any(w_req <= 0):
        raise ValueError(f"omega must be a number > 0 or a sequence of them, got {omega!r}")
    w_req = np.sort(w_req)
    model = Model() if model is None else model
    raw = _motilities(motility)
    order = np.argsort(raw)
    mot = raw[order]
    nmem = _members(members, mot.size)
    nmem = [nmem[i] for i in order]
    w_min: np.ndarray | None
    if min_omega is None:
        w_min = np.zeros(mot.size)
    else:
        w_min = np.broadcast_to(np.asarray(min_omega, dtype=float), raw.shape)[order] if np.ndim(min_omega) == 0 \
            or np.shape(min_omega) == raw.shape else None
        if w_min is None or not np.all(np.isfinite(w_min)):
            raise ValueError(f"min_omega must be a number or one per motility ({raw.size}), got {min_omega!r}")
        if np.any(w_min > w_req.max() * (1 + 1e-12)):
            raise ValueError(f"min_omega: every motility needs a requested frequency >= its min_omega, got "
                             f"{min_omega!r} for omega up to {w_req.max():g}")
    swept = w_req[None, :] >= w_min[:, None] * (1 - 1e-12)   # (n_m, n_w)
    if window is not None:
        window = _positive("window", window)
    scheds = [_schedule(float(w), dt, int(periods), transient, sample_every, int(min_samples),
                        window) for w in w_req]
    if len({s.omega for s in scheds}) != len(scheds):
        raise ValueError("omega: two requested frequencies map to the same realised frequency; space them further")
    if tissues is None:
        tissues = [prepare_tissue(geometry, n_cells, aspect=aspect, model=model, seed=_seed(seed, 11, k),
                                  relax_time=relax_time, dt=dt, t1_length=t1_length, threads=threads)
                   for k in range(max(nmem))]
    elif len(tissues) < max(nmem):
        raise ValueError(f"tissues: need at least max(members) = {max(nmem)} prepared tissues, got {len(tissues)}")
    nm, nw = mot.size, len(scheds)
    linear_at = None
    if linear_check:
        if omega_linear is None:
            target = math.exp(0.5 * (math.log(w_req[0]) + math.log(w_req[-1])))
            jl = int(np.argmin(np.abs(np.log(w_req) - math.log(target))))
        else:
            jl = int(np.argmin(np.abs(np.log(w_req) - math.log(_positive("omega_linear", omega_linear)))))
        check = mot if linear_motility is None else _motilities(linear_motility)
        linear_at = (jl, eps0 * _positive("linear_factor", linear_factor), check)
        if any(np.isclose(check, m, rtol=1e-12, atol=0).any() and not swept[i, jl] for i, m in enumerate(mot)):
            raise ValueError(f"min_omega: the linear-regime check at omega = {w_req[jl]:g} is below min_omega of a "
                             "checked motility; lower its min_omega or set omega_linear or linear_motility")
    common = {"scheds": scheds, "geometry": geometry, "model": model, "clamp_depth": clamp_depth,
              "bulk_fraction": bulk_fraction, "dt": dt, "t1_length": t1_length, "threads": threads,
              "age_time": age_time, "antisymmetric": antisymmetric, "eps0": eps0, "seed": seed, "retries": retries}
    checked = [linear_at is not None and bool(np.any(np.isclose(linear_at[2], m, rtol=1e-12, atol=0))) for m in mot]
    index = [(i, k) for i in range(nm) for k in range(nmem[i])]
    tasks = [dict(common, i=i, k=k, m=float(mot[i]), tissue=tissues[k], swept=swept[i].tolist(),
                  linear=linear_at[:2] if checked[i] and linear_at is not None else None)
             for i, k in index]
    done = dict(zip(index, map_tasks(_sweep_member, tasks, workers, "oscillatory shear")))
    failures = sum(r["failures"] for r in done.values())

    def moduli(tt: np.ndarray, ss: np.ndarray, sch: _Schedule, amp: float):
        return (analysis.storage_loss_moduli(tt, ss, amp, sch.omega, periods=sch.periods),
                analysis.lockin_moduli(tt, ss, amp, sch.omega, periods=sch.periods))

    shape = (nm, nw)
    G1, G2, E1, E2, L1, L2, F1, F2, T1, NZ = (np.full(shape, np.nan) for _ in range(10))
    mem1 = np.full((nm, nw, max(nmem)), np.nan)
    mem2 = np.full((nm, nw, max(nmem)), np.nan)
    for i in range(nm):
        for j, sch in enumerate(scheds):
            if not swept[i, j]:
                continue
            series, rates, noise2 = [], [], []
            for k in range(nmem[i]):
                tt, ss, sym, rate = done[i, k]["series"][j]
                series.append(ss)
                rates.append(rate)
                g, _ = moduli(tt, ss, sch, eps0)
                mem1[i, j, k], mem2[i, j, k] = g.storage, g.loss
                if sym is not None:
                    # The symmetric half of a ± pair has no component at ω in the mean (even
                    # orders only): its projection at ω is one draw of the noise.
                    gs, _ = moduli(tt, sym, sch, eps0)
                    noise2.append(0.5 * (gs.storage**2 + gs.loss**2))
            mean = np.mean(series, axis=0)
            g, lk = moduli(tt, mean, sch, eps0)
            G1[i, j], G2[i, j], L1[i, j], L2[i, j] = g.storage, g.loss, lk.storage, lk.loss
            if noise2:
                NZ[i, j] = math.sqrt(float(np.mean(noise2)) / nmem[i])
            if nmem[i] >= 2:
                E1[i, j] = _stderr(mem1[i, j, : nmem[i]][:, None])[0]
                E2[i, j] = _stderr(mem2[i, j, : nmem[i]][:, None])[0]
                if nmem[i] == 2 and math.isfinite(NZ[i, j]):
                    # The spread of two members is one degree of freedom: it can be far too
                    # small by chance. Never report less than the (conservative) noise estimate.
                    E1[i, j], E2[i, j] = max(E1[i, j], NZ[i, j]), max(E2[i, j], NZ[i, j])
            else:
                E1[i, j] = E2[i, j] = NZ[i, j]
            T1[i, j] = float(np.mean(rates))
            if lowpass is not None:
                fm = _lowpass_moduli(tt, mean, eps0, sch.omega, sch.periods, lowpass)
                F1[i, j], F2[i, j] = fm.storage, fm.loss
    w = np.array([s.omega for s in scheds])
    omega_c = np.array([_crossover(w, G1[i], G2[i], crossing) for i in range(nm)])
    tau_v = 1.0 / omega_c
    tau_err, cross_frac = _crossover_bootstrap(w, G1, G2, E1, E2, _seed(seed, 23), crossing=crossing)

    linear = None
    if linear_at is not None:
        jl, amp2 = linear_at[:2]
        rows = []
        for i in (i for i in range(nm) if checked[i]):
            tt = done[i, 0]["linear"][0]
            g, _ = moduli(tt, np.mean([done[i, k]["linear"][1] for k in range(nmem[i])], axis=0), scheds[jl], amp2)
            z1, z2 = complex(G1[i, jl], G2[i, jl]), complex(g.storage, g.loss)
            err = math.hypot(E1[i, jl], E2[i, jl]) / abs(z1) if math.isfinite(E1[i, jl]) else math.nan
            rows.append({"motility": float(mot[i]), "storage": [G1[i, jl], g.storage], "loss": [G2[i, jl], g.loss],
                         "rel_change": abs(z2 - z1) / abs(z1), "rel_error_at_eps0": err})
        linear = {"omega": float(scheds[jl].omega), "amplitudes": [eps0, amp2], "rows": rows}

    params = {"n_cells": n_cells, "aspect": aspect, "periods": int(periods), "transient": transient, "dt": dt,
                  "t1_length": t1_length, "relax_time": relax_time, "age_time": age_time, "sample_every": sample_every,
                  "min_samples": int(min_samples), "samples_per_period": [s.samples for s in scheds],
                  "sample_steps": [s.sample_steps for s in scheds], "imposed_by": "Simulation.set_shear",
                  "omega_requested": w_req.tolist(), "min_omega": w_min.tolist(), "crossing": crossing, "antisymmetric": antisymmetric,
                  "lowpass": lowpass, "seed": seed,
                  "model": repr(model), "diverged_and_rerun": failures}
    return OscillatoryShear(
        motility=mot, omega=w, strain_amplitude=eps0, storage=G1, loss=G2, storage_err=E1, loss_err=E2,
        storage_lockin=L1, loss_lockin=L2, storage_filtered=F1, loss_filtered=F2, omega_c=omega_c, tau_V=tau_v,
        tau_V_err=tau_err, crossing_fraction=cross_frac, noise=NZ, t1_rate=T1, geometry=geometry, members=tuple(nmem), linear=linear, params=params,
        member_storage=mem1, member_loss=mem2)


def _crossover(w: np.ndarray, g1: np.ndarray, g2: np.ndarray, crossing: str = "last") -> float:
    """G' = G'' crossover frequency (NaN if none, or fewer than two frequencies).

    ``"first"``: the lowest crossing (:func:`activevertex.analysis.crossover_frequency`).
    ``"last"``: the highest frequency at which G' rises through G'' (G'' > G' below it, G' > G''
    above it): the onset of the elastic regime. Noise at the lowest frequencies, where the
    moduli are smallest and noisiest, can add spurious crossing pairs there; the last upward
    crossing is bracketed by the best-measured points. Both interpolate the same way (in
    log ω of log(G'/G''))."""
    swept = np.isfinite(w) & ~(np.isnan(g1) & np.isnan(g2))   # frequencies not run are NaN in both
    w, g1, g2 = w[swept], g1[swept], g2[swept]
    if w.size < 2 or not (np.all(np.isfinite(g1)) and np.all(np.isfinite(g2))):
        return math.nan
    if crossing == "first":
        return analysis.crossover_frequency(w, g1, g2)
    d = g1 - g2
    up = [i for i in range(w.size - 1) if d[i] <= 0 < d[i + 1]]
    if not up:
        return math.nan
    i = up[-1]
    if d[i] == 0:
        return float(w[i])
    return analysis.crossover_frequency(w[i:i + 2], g1[i:i + 2], g2[i:i + 2])


def _crossover_bootstrap(w, G1, G2, E1, E2, seed: int, draws: int = 400,
                         crossing: str = "last") -> tuple[np.ndarray, np.ndarray]:
    """Parametric-bootstrap error of τ_V = 1/ω_c, and the fraction of draws that cross."""
    rng = np.random.default_rng(seed)
    nm = G1.shape[0]
    err, frac = np.full(nm, np.nan), np.full(nm, np.nan)
    for i in range(nm):
        ok = ~(np.isnan(G1[i]) & np.isnan(G2[i]))   # the frequencies swept at this motility
        if ok.sum() < 2 or not (np.all(np.isfinite(E1[i][ok])) and np.all(np.isfinite(E2[i][ok]))):
            continue
        taus = []
        for _ in range(draws):
            g1 = np.where(ok, G1[i] + np.nan_to_num(E1[i]) * rng.standard_normal(w.size), np.nan)
            g2 = np.where(ok, G2[i] + np.nan_to_num(E2[i]) * rng.standard_normal(w.size), np.nan)
            wc = _crossover(w, g1, g2, crossing)
            if math.isfinite(wc):
                taus.append(1.0 / wc)
        frac[i] = len(taus) / draws
        if len(taus) >= 10:
            err[i] = float(np.std(taus, ddof=1))
    return err, frac

r"""Limb-bud protocol (the study's Fig. 4d): a compressed sheet with four motility hotspots.

:func:`limb_bud` runs a mildly compressed epithelial sheet that can extend along one axis only
(through its free top edge), once with four Gaussian motility hotspots near that edge and once
without them (the control: same seeds, same background motility), and records the free-edge
height profile :math:`h(x, t)`, the protrusion amplitude at each hotspot and the number of
protrusions. It returns a frozen :class:`LimbBudResult` with ``.plot(ax=None)`` and
``.to_dict()``. :func:`detect_protrusions` is the peak detector, usable on any profile.

Geometry and constraint
-----------------------
A regular honeycomb of ``nx × ny`` unit hexagons (long axis x), scaled about its centre by
``compression`` (default 0.93, so cells start at :math:`0.93^2 A_0 \approx 0.86 A_0`: area
elasticity :math:`2\lambda(A - A_0) < 0` pushes outward). The bottom cell layer, the
left/right end layers, and every cell touching the free boundary below mid-height or within
0.6 of the ends are clamped (all their vertices fixed, :meth:`Simulation.clamp`). The sheet
is thus a trough: it can only extend upward, through its free top edge. The clamped frame can
also converge laterally, :math:`x \to x_c + (x - x_c)(1 - \varepsilon(t))` with
:math:`\varepsilon(t) = \text{convergence}\cdot t/T` (default 0: a static compression). A
noise-free relaxation of ``relax_time`` time units with the clamps on precedes the record, so that
:math:`t = 0` is the elastically relaxed compressed sheet and what follows is motility-driven.
A honeycomb (not a Voronoi sheet) gives a flat free edge and a homogeneous control, so that
any structure in the control's profile is noise, not initial disorder.

Motility
--------
:math:`M(\mathbf r) = M_b + \sum_{k=1}^{4} M_h \exp(-|\mathbf r - \mathbf c_k|^2 / 2 s^2)`
(:class:`activevertex.motility.Hotspots`), centres equally spaced along the free width at
:math:`x_k = x_a + (k - 1/2) W / 4`, ``depth`` below the initial free edge. The study's colour
bar is motility normalised by the posterior-PSM maximum; the posterior value of our Fig. 1 is
:math:`M = 0.02` (the largest usable in free explants), so the default hotspot peak is
``amplitude = 0.02`` (1 on that scale) and ``background = 0.002`` (0.1, the anterior regime,
solid on the run's time scale). Frame: **material** (default): FGF-expressing cells carry
their motility as they move, so cells that flow into an outgrowth stay motile (the study's
snapshots show the motile cells in the buds). ``frame="lab"`` fixes the field in space.

Mechanics: ``EXPLANT_MODEL`` of :mod:`activevertex.protocols.explant` (p0 = 3.6, solid
without motility, fluidised at M = 0.02, free-boundary tension :math:`\Lambda_b = 0.1` so
that boundary cells are not lost) and its T1 threshold 0.15; pass ``model=`` to change it.
The measurements below were made with :math:`\Lambda_b = 0.2`, the explant model's value
until the explants' rounding showed it too strong. With 0.1, quick scale: hotspot edge
0.44 ± 0.05 above the sheet's line against 0.08 ± 0.06 for the control, growing from 0.15 at
mid-run, one protrusion detected and none at a hotspot; paper scale: 0.07 ± 0.04 against
0.05 ± 0.03, no buds.

Measurements
------------
Height profile: bins of width ``bin_width`` along the initial free width; :math:`h(x_j, t)` =
the largest y of the free (unclamped) boundary vertices in bin j (NaN in an empty bin). The
protrusion amplitude at hotspot k is

.. math:: a_k(t) = \max_{|x_j - x_k| \le w} h(x_j, t) - \operatorname{median}_{\min_k |x_j - x_k| > d} h(x_j, t),

with :math:`w = \min(s, D/4)`, :math:`d = \min(2s, 0.4 D)` and :math:`D = W/4` the hotspot
spacing; the same for the control at the same :math:`x_k`. The final amplitude is averaged over the
last ``average`` frames (noise of a single frame is large). Protrusions: the final profile
(mean of the last ``average`` frames, gaps interpolated, Gaussian-smoothed over ``smooth``
length units, its least-squares quadratic removed: the sheet bows up between its clamped
ends, a dome of about one cell that is not a protrusion) goes to ``scipy.signal.find_peaks`` with prominence
:math:`\max(k_p\, r_c, p_{\min})`, where :math:`r_c` is the control's roughness (standard
deviation of its final smoothed profile about a quadratic fit, which removes the sag at the
clamped ends), :math:`k_p` = ``prominence_factor`` (3) and :math:`p_{\min}` =
``min_prominence`` (0.3 cell lengths). The same threshold is applied to the control.

What this model shows (measured, seed 0)
----------------------------------------
No buds. Quick (24 × 8, 400 time units, 2 members): mean hotspot amplitude 0.15 ± 0.08
against 0.06 ± 0.06 for the control, 0 peaks in either. Paper (40 × 12, 1500, 3 members):
the hotspot edge stands 0.1–0.2 cell lengths above the control for the first ~600 time units,
then sinks to the control's level (final −0.015 ± 0.090 against 0.022 ± 0.024); 1.3 ± 0.3
peaks with hotspots (0.7 at a hotspot) against 0.3 ± 0.3 without. The reason is in
``cell_shapes``: motility raises the shape index of the hotspot cells (3.75 → 3.98, above
:math:`p_0 = 3.6`), so their perimeter tension :math:`2\beta P + \gamma` grows and they
shrink (area 0.95 → 0.92) instead of pushing the edge out; the compression is relieved
elastically within the ``relax`` period, so nothing keeps pushing material into the fluidised
spots. Variants tried (isotropic or x-only compression to 0.8, lateral convergence of the
clamped frame by 20 % over the run, lab frame, :math:`\Lambda_b` = 0.2 / 0.05 / 0, the
default p0 = 3.7 model, hotspot peaks 0.02–0.04, Voronoi sheets) gave no protrusions either;
lab-frame hotspots at 0.04 on a 16 × 5 sheet raise the edge by about 0.05 over the control
(the physics test), a roughening, not a bud.

Lateral-compression hypothesis (tested, not confirmed)
------------------------------------------------------
Idea: a free edge carries no normal stress, so isotropic compression relaxes elastically, but
a compression :math:`\sigma_{xx}` along the clamped axis persists in a solid; a fluidised spot
cannot hold it and should flow out through the free edge, fed by the compressed solid around
it. Tested with an ad-hoc harness (not part of this module): the honeycomb scaled by
:math:`s_x` along x only (:math:`s_y = 1`, so :math:`A \approx s_x A_0`), the clamps of
:func:`limb_sheet`, 20 of noise-free relaxation, four material-frame hotspots, 24 × 8, the
same amplitude definition, control with the same noise seeds. Numbers are final amplitudes
per member (hotspots | control) and detected peaks.

* Stored stress: after the relaxation the cell-mean virial stress (clamped cells included) is
  nearly isotropic, :math:`\sigma_{xx} \approx \sigma_{yy}` = −0.13 / −0.15 at
  :math:`s_x = 0.85` and −0.25 / −0.26 at 0.8 (p0 = 3.6, :math:`\Lambda_b` = 0): the
  deviatoric part that should drive a lateral outflow is ≲ 0.03, because the vertex solid's
  shear modulus is small next to its area modulus.
* p0 = 3.6, :math:`s_x` = 0.8, :math:`\Lambda_b` = 0, M_b = 0.002, M_h = 0.02, 200 time units,
  2 members: −0.34, −0.18 | 0.08, −0.07. The hot-run profile has its bumps *between* the
  hotspots and dips at them.
* p0 = 3.7 (β = 0.1), same otherwise: 0.23, 0.30 | 0.33, 0.70; the control itself forms 2–3
  peaks (about 3000 T1 in 200: at M_b = 0.002 the compressed p0 = 3.7 sheet is not solid).
* p0 = 3.7, :math:`\Lambda_b` = 0.02, M_b = 0.0005 (control solid and flat: 260–440 T1 in
  300–400), s = 1.8, depth 2, M_h = 0.03: seeds 0, 1 gave 0.87, 0.41 | 0.05, 0.10 (300 time
  units), but seeds 2–4 (400) gave 0.19, −0.11, −0.40 | 0.05, 0.15, 0.03 (lab frame:
  −0.15, 0.05, −0.34): the first pair was noise. 1–3 peaks with hotspots, not at them.
* p0 = 3.78 (β = 0.1, γ = −0.756), M_b = 0.0005, s = 1.8: M_h = 0.01, :math:`\Lambda_b` =
  0.02: 0.18, −0.05, 0.04 | 0.02, 0.03, −0.01; M_h = 0.02, :math:`\Lambda_b` = 0: 0.24, 0.40,
  −0.55 | 0.13, 0.06, 0.07, again with dips at hotspots 2 and 3.
* p0 = 3.4 (γ = −1.36, stiffer solid), :math:`\Lambda_b` = 0.02, M_h = 0.04, 200 time units:
  0.31, −0.62 | 0.15, 0.03.
* Lateral convergence of the clamped frame (``convergence=0.2`` over 300, this module's
  option): p0 = 3.6, :math:`\Lambda_b` = 0.2: −0.21 | −0.09; :math:`\Lambda_b` = 0.02: 0.11 |
  0.04; p0 = 3.7, :math:`\Lambda_b` = 0.02: 0.45 | 0.14, but the control then bulges into
  its own bumps of 0.5–0.7 (it yields: 1400–4200 T1), so no threshold separates them; lab
  frame at M_h = 0.03 the moved clamped frame made a cell cross itself; such a run now stops
  there and keeps its record (``runs[i]["message"]`` says why).

Why: in every variant the hotspot cells' shape index rises (3.75 → 4.0–4.2) and their mean
area ends below its start (0.95–0.97 → 0.86–0.96; least at p0 = 3.78, M_h = 0.01) while the
background's stays at 3.72 (static compression). Vertex noise raises the mean perimeter and so the effective
edge tension :math:`2\beta P + \gamma`: a hot region is *contractile*, an area sink (of the
order of :math:`\Delta\sigma / 2\lambda`, with :math:`\Delta\sigma \approx 2\beta\,\Delta P\,
P / 2A` ≈ 0.1–0.2), and the edge of the sheet with hotspots rises less overall than the
control's (mean rise over the run 0.28–0.56 against 0.56–0.64 in the p0 = 3.7–3.78 runs).
A lateral stress of −0.25, about what a "mild" compression gives, does not overcome it;
larger compressions make the control yield (T1) and roughen by itself.
In this model (motility as vertex noise, one mechanics for all cells) localized motility
does not produce buds; it would need a mechanism the study does not specify, such as hot
cells that also grow (larger A0) or a lower line tension where M is high.

Units: lengths :math:`\sqrt{A_0}`, time :math:`\eta/(\lambda A_0)`, motility
:math:`\lambda A_0^2`. Ensembles over ``members``: ``*_err`` is the standard error over members.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from activevertex import _progress
from activevertex._checks import integer, positive
from activevertex.analysis.profile import detect_protrusions, roughness, smooth_profile
from activevertex.analysis.stats import mean_err
from activevertex.model import Model
from activevertex.motility import Hotspots, evaluate
from activevertex.protocols._base import STEP, Config, Result, Snapshot, member_seeds
from activevertex.protocols._registry import protocol
from activevertex.protocols._runner import RecordedRun, run_members
from activevertex.protocols.explant import EXPLANT_MODEL, T1_LENGTH
from activevertex.tissue import Tissue

__all__ = ["LimbBudConfig", "LimbBudResult", "detect_protrusions", "limb_bud", "limb_sheet"]

_SCALES: dict[str, dict[str, Any]] = {
    "quick": {"nx": 24, "ny": 8, "duration": 400.0, "interval": 20.0, "members": 2},
    "paper": {"nx": 40, "ny": 12, "duration": 1500.0, "interval": 25.0, "members": 3},
}


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------


def limb_sheet(nx: int, ny: int, compression: float = 0.93) -> tuple[Tissue, list[int]]:
    """The compressed honeycomb sheet and the stable ids of its clamped vertices.

    Cells start at ``compression² A0``; clamped: bottom layer, end layers and every cell on
    the free boundary below mid-height or within 0.6 of an end (see the module docstring)."""
    nx = integer("nx", nx, minimum=3)
    ny = integer("ny", ny, minimum=3)
    compression = positive("compression", compression)
    if compression > 1.0:
        raise ValueError(f"compression must be in (0, 1] (cells start at compression² A0), got {compression}")
    t = Tissue.hexagonal(nx, ny)
    v = t.vertices
    c = v.mean(axis=0)
    t = t.with_positions(c + (v - c) * compression)
    v, b, cen = t.vertices, t.boundary_vertices(), t.centroids()
    x0, x1, y0 = v[:, 0].min(), v[:, 0].max(), v[:, 1].min()
    layer = 1.0 * compression
    layer_cells = (cen[:, 1] < y0 + layer) | (cen[:, 0] < x0 + layer) | (cen[:, 0] > x1 - layer)
    low_boundary = b & ((v[:, 1] < c[1]) | (v[:, 0] < x0 + 0.6) | (v[:, 0] > x1 - 0.6))
    ids: set[int] = set()
    vid = t.vertex_ids
    for k, ring in enumerate(t.cells):
        if layer_cells[k] or low_boundary[ring].any():
            ids.update(int(i) for i in vid[ring])
    return t, sorted(ids)


class _ClampedRun(RecordedRun):
    """A :class:`RecordedRun` whose clamps survive a rewind."""

    def __init__(self, *args: Any, clamped: Sequence[int], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.clamped = list(clamped)
        self.sim.clamp(self.clamped)

    def _restore(self, seed: int) -> None:
        super()._restore(seed)
        present = {int(i) for i in self.sim.tissue.vertex_ids}
        self.sim.clamp([i for i in self.clamped if i in present])


class _Profiler:
    """Free-edge height in bins along x: the largest y of free boundary vertices per bin."""

    def __init__(self, clamped: Sequence[int], edges: np.ndarray) -> None:
        self.clamped = np.asarray(sorted(clamped), dtype=np.int64)
        self.edges = edges

    def __call__(self, t: Tissue) -> np.ndarray:
        v = t.vertices
        free = t.boundary_vertices() & ~np.isin(t.vertex_ids, self.clamped)
        h = np.full(len(self.edges) - 1, np.nan)
        idx = np.digitize(v[free, 0], self.edges) - 1
        y = v[free, 1]
        ok = (idx >= 0) & (idx < len(h))
        np.fmax.at(h, idx[ok], y[ok])
        return h


def _windows(xm: np.ndarray, centres: np.ndarray, sigma: float) -> tuple[float, float]:
    """Half-width of the window at a hotspot, and the distance beyond which a bin is "away":
    ``min(s, spacing/4)`` and ``min(2 s, 0.4 spacing)`` (hotspot spacing = free width / n)."""
    spacing = (xm[-1] - xm[0] + (xm[1] - xm[0])) / len(centres)
    return min(sigma, 0.25 * spacing), min(2 * sigma, 0.4 * spacing)


def _amplitudes(xm: np.ndarray, h: np.ndarray, centres: np.ndarray, sigma: float) -> np.ndarray:
    """``a_k`` of the module docstring for each profile row of ``h`` (n_t, n_x) → (n_t, n_h)."""
    d = np.abs(xm[:, None] - centres[None, :])
    near_w, away_w = _windows(xm, centres, sigma)
    away = d.min(axis=1) > away_w
    out = np.full((h.shape[0], len(centres)), np.nan)
    for i, row in enumerate(h):
        base = row[away]
        if not np.isfinite(base).any():
            continue
        med = float(np.nanmedian(base))
        for k in range(len(centres)):
            near = row[d[:, k] <= near_w]
            if np.isfinite(near).any():
                out[i, k] = float(np.nanmax(near)) - med
    return out


# ------------------------------------------------------------------------------------------
# result
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LimbBudResult(Result):
    """Free-edge outgrowth of a compressed sheet with motility hotspots, and its control.

    Attributes
    ----------
    time : ndarray (n_t,)
    x : ndarray (n_x,)
        Bin centres of the height profile.
    height, height_control : ndarray (n_t, n_x)
        Ensemble-mean free-edge height :math:`h(x, t)` (hotspots, control).
    hotspot_x, hotspot_y : ndarray (n_h,)
        Hotspot centres.
    amplitude_t, amplitude_t_err, amplitude_t_control, amplitude_t_control_err : ndarray (n_t,)
        Protrusion amplitude averaged over the hotspots, vs time (mean, standard error).
    protrusion, protrusion_control : ndarray (n_h,)
        Final amplitude at each hotspot (members and last ``average`` frames averaged).
    protrusion_hotspots, protrusion_hotspots_err, protrusion_control_mean,
    protrusion_control_mean_err : float
        Final amplitude averaged over hotspots (per member, then over members).
    n_protrusions, n_protrusions_err, n_protrusions_control, n_protrusions_control_err : float
        Peaks found by :func:`detect_protrusions` in each member's final profile.
    n_at_hotspots : float
        Mean number of hotspots with a detected peak within ``min(2 s, 0.4 D)`` of the centre.
    prominence : list of float
        Threshold used for each member (from its control's roughness).
    roughness_control : list of float
    final_profile, final_profile_control : ndarray (n_x,)
        First member's smoothed final profiles (what the detector saw).
    snapshots : list of Snapshot
        First member with hotspots at start, middle and end; then the control at the end.
    motility_max : float
        Largest motility (for the colour scale: motility / motility_max).
    cell_shapes : dict
        First member, hotspot run: mean area and shape index P/√A of the motile
        cells (motility > motility_max / 2) and of the background cells (< motility_max / 5)
        at start and end (``{"hot": {"area": [start, end], "shape_index": [...]}, "background": ...}``).
    params, runs : dict, list of dict
    """

    time: np.ndarray
    x: np.ndarray
    height: np.ndarray = field(repr=False)
    height_control: np.ndarray = field(repr=False)
    hotspot_x: np.ndarray = field(repr=False)
    hotspot_y: np.ndarray = field(repr=False)
    amplitude_t: np.ndarray = field(repr=False)
    amplitude_t_err: np.ndarray = field(repr=False)
    amplitude_t_control: np.ndarray = field(repr=False)
    amplitude_t_control_err: np.ndarray = field(repr=False)
    protrusion: np.ndarray = field(repr=False)
    protrusion_control: np.ndarray = field(repr=False)
    protrusion_hotspots: float = math.nan
    protrusion_hotspots_err: float = math.nan
    protrusion_control_mean: float = math.nan
    protrusion_control_mean_err: float = math.nan
    n_protrusions: float = math.nan
    n_protrusions_err: float = math.nan
    n_protrusions_control: float = math.nan
    n_protrusions_control_err: float = math.nan
    n_at_hotspots: float = math.nan
    prominence: list[float] = field(default_factory=list, repr=False)
    roughness_control: list[float] = field(default_factory=list, repr=False)
    final_profile: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    final_profile_control: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    peaks_first: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    peaks_first_control: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    snapshots: list[Snapshot] = field(default_factory=list, repr=False)
    motility_max: float = math.nan
    cell_shapes: dict[str, Any] = field(default_factory=dict, repr=False)
    params: dict[str, Any] = field(default_factory=dict, repr=False)
    runs: list[dict[str, Any]] = field(default_factory=list, repr=False)

    def plot(self, ax: Any = None):
        """Protrusion amplitude vs time, hotspots against control (band: standard error)."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(5, 3.6))
        for y, e, col, lab in ((self.amplitude_t, self.amplitude_t_err, "tab:red", "hotspots"),
                               (self.amplitude_t_control, self.amplitude_t_control_err, "tab:blue", "control")):
            ax.plot(self.time, y, color=col, label=lab)
            if np.isfinite(e).any():
                ax.fill_between(self.time, y - e, y + e, color=col, alpha=0.25, lw=0)
        ax.axhline(0.0, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel("time")
        ax.set_ylabel("protrusion amplitude")
        ax.legend(fontsize=8)
        return ax

    def draw_snapshot(self, ax: Any, index: int, norm: Any = None, cmap: str = "coolwarm"):
        """Draw snapshot ``index`` coloured by motility / motility_max; returns the collection."""
        from matplotlib.colors import Normalize

        s = self.snapshots[index]
        snap = Snapshot(s.time, s.vertices, s.cells, s.motility / self.motility_max)
        pc = snap.draw(ax, norm=norm or Normalize(0.0, 1.0), cmap=cmap)
        ax.autoscale_view()
        ax.set_aspect("equal")
        return pc


def _limb_member(*, kind: str, fld: Hotspots, seed: int, sheet: Tissue, model: Model, retries: int,
                 clamped: list[int], sim_kwargs: dict[str, Any], n_frames: int, profile: _Profiler, per: int,
                 sub: int, total: int, convergence: float, ref: dict[int, np.ndarray], xc: float,
                 snapshots: bool) -> tuple[dict[str, Any], np.ndarray, list[Snapshot]]:
    """One run of :func:`limb_bud` (``kind``: with hotspots or the control; a task: module
    level, picklable arguments): its log, the free-edge height per frame (NaN after a stop)
    and, if ``snapshots``, snapshots at the start, the middle and the end."""
    frame = sim_kwargs["frame"]
    clamped_set = frozenset(clamped)
    run = _ClampedRun(sheet, model, fld, seed, retries=retries, clamped=clamped, label=kind, **sim_kwargs)
    H = np.full((n_frames + 1, len(profile.edges) - 1), np.nan)
    H[0] = profile(sheet)
    snaps: list[Snapshot] = []

    def snap():
        t = run.tissue
        m = run.motilities_of(t) if frame == "material" else evaluate(fld, t.centroids())
        return Snapshot(run.time, t.vertices, t.cells, m)

    if snapshots:
        snaps.append(snap())
    step = 0
    bar = _progress.bar(n_frames, f"limb {kind} seed {seed}", unit="frame")
    for k in range(1, n_frames + 1):
        done = 0
        ok = True
        while done < per:
            n = min(sub, per - done)
            if convergence > 0:
                eps = convergence * (step + done) / total
                t = run.tissue
                pos = t.vertices
                for j, i in enumerate(t.vertex_ids):
                    r = ref.get(int(i))
                    if r is not None and int(i) in clamped_set:
                        pos[j, 0] = xc + (r[0] - xc) * (1 - eps)
                try:
                    run.sim.set_positions(pos)
                except ValueError as err:  # the moved frame made a cell cross itself: stop, keep the record
                    run.log.stopped_at, run.log.message = run.time, f"convergence step: {err}"
                    ok = False
                    break
            if run.advance(n) is None:
                ok = False
                break
            done += n
        if not ok:
            break
        step += per
        H[k] = profile(run.tissue)
        bar.update()
        if snapshots and k == n_frames // 2:
            snaps.append(snap())
    bar.close()
    if snapshots:
        snaps.append(snap())
    return run.log.to_dict(), H, snaps


# ------------------------------------------------------------------------------------------
# protocol
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LimbBudConfig(Config):
    """Settings of :func:`limb_bud` (None: the scale's value; see the module docstring).

    >>> LimbBudConfig(members=4).replace(amplitude=0.04).amplitude
    0.04
    """

    RENAMED: ClassVar[dict[str, str]] = {"seeds": "members", "relax": "relax_time", "max_rewinds": "retries"}

    nx: int | None = None
    ny: int | None = None
    duration: float | None = None
    interval: float | None = None
    members: int | Sequence[int] | None = None
    seed: int = 0
    compression: float = 0.93
    convergence: float = 0.0
    n_hotspots: int = 4
    amplitude: float = 0.02
    background: float = 0.002
    sigma: float = 1.2
    depth: float = 1.5
    frame: str = "material"
    relax_time: float = 20.0
    bin_width: float = 1.0
    average: int = 3
    smooth: float = 1.0
    prominence_factor: float = 3.0
    min_prominence: float = 0.3
    model: Model | None = None
    dt: float = STEP["limb"]
    t1_length: float = T1_LENGTH
    t2_area: float = 0.05
    retries: int = 20
    threads: int | None = 1


@protocol(figure="fig4", policy="rewind")
def limb_bud(scale: str = "quick", *, config: LimbBudConfig | None = None, workers: int | None = None,
             **settings: Any) -> LimbBudResult:
    """Compressed, one-axis-constrained sheet with ``n_hotspots`` Gaussian motility hotspots
    near its free edge, and the control without them (see the module docstring).

    ``scale="quick"``: 24 × 8 honeycomb, 400 time units, 2 members (about 25 s for the four
    runs on one core); ``"paper"``: 40 × 12, 1500, 3 members. Any setting can be overridden, by
    keyword or in ``config`` (a :class:`LimbBudConfig`; keywords override it). ``workers``:
    worker processes for the runs (one task per member and field); the result does not depend on it."""
    cfg = LimbBudConfig.merged(config, settings, "limb_bud")
    return _limb_bud(scale, workers=workers, **{f.name: getattr(cfg, f.name) for f in fields(cfg)})


def _limb_bud(
    scale: str = "quick",
    *,
    nx: int | None = None,
    ny: int | None = None,
    duration: float | None = None,
    interval: float | None = None,
    members: int | Sequence[int] | None = None,
    seed: int = 0,
    compression: float = 0.93,
    convergence: float = 0.0,
    n_hotspots: int = 4,
    amplitude: float = 0.02,
    background: float = 0.002,
    sigma: float = 1.2,
    depth: float = 1.5,
    frame: str = "material",
    relax_time: float = 20.0,
    bin_width: float = 1.0,
    average: int = 3,
    smooth: float = 1.0,
    prominence_factor: float = 3.0,
    min_prominence: float = 0.3,
    model: Model | None = None,
    dt: float = STEP["limb"],
    t1_length: float = T1_LENGTH,
    t2_area: float = 0.05,
    retries: int = 20,
    threads: int | None = 1,
    workers: int | None = None,
) -> LimbBudResult:
    """:func:`limb_bud` with every setting given."""
    if scale not in _SCALES:
        raise ValueError(f"scale must be 'quick' or 'paper', got {scale!r}")
    s = dict(_SCALES[scale])
    s.update({k: v for k, v in {"nx": nx, "ny": ny, "duration": duration, "interval": interval,
                                "members": members}.items() if v is not None})
    seeds_ = member_seeds(s["members"], seed)
    n_hotspots = integer("n_hotspots", n_hotspots)
    amplitude = positive("amplitude", amplitude)
    background = positive("background", background, allow_zero=True)
    sigma = positive("sigma", sigma)
    depth = positive("depth", depth, allow_zero=True)
    relax_time = positive("relax_time", relax_time, allow_zero=True)
    bin_width = positive("bin_width", bin_width)
    average = integer("average", average)
    smooth = positive("smooth", smooth, allow_zero=True)
    prominence_factor = positive("prominence_factor", prominence_factor, allow_zero=True)
    min_prominence = positive("min_prominence", min_prominence)
    dt = positive("dt", dt)
    convergence = positive("convergence", convergence, allow_zero=True)
    if convergence >= 0.5:
        raise ValueError(f"convergence must be in [0, 0.5) (lateral strain of the clamped frame), got {convergence}")
    if frame not in ("material", "lab"):
        raise ValueError(f"frame must be 'material' or 'lab', got {frame!r}")
    duration_ = positive("duration", s["duration"])
    interval_ = positive("interval", s["interval"])
    per = round(interval_ / dt)
    total = round(duration_ / dt)
    if per < 1 or abs(per * dt - interval_) > 1e-9 * max(1.0, interval_):
        raise ValueError(f"interval = {interval_} must be a positive whole number of steps dt = {dt}")
    if abs(total * dt - duration_) > 1e-9 * max(1.0, duration_) or total % per:
        raise ValueError(f"duration = {duration_} must be a whole number of intervals {interval_}")
    n_frames = total // per
    if average > n_frames:
        raise ValueError(f"average = {average} exceeds the number of recorded frames ({n_frames})")
    model = Model(**EXPLANT_MODEL) if model is None else model
    if not isinstance(model, Model):
        raise TypeError(f"model must be an activevertex.Model, got {type(model).__name__}")

    # the sheet, relaxed (noise-free) with its clamps on
    sheet, clamped = limb_sheet(s["nx"], s["ny"], compression)
    kwargs = {"dt": dt, "t1_length": t1_length, "t2_area": t2_area, "threads": threads, "frame": frame}
    if relax_time > 0:
        pre = _ClampedRun(sheet, model, 0.0, 0, retries=retries, clamped=clamped, **kwargs)
        if pre.advance(round(relax_time / dt)) is None:
            raise RuntimeError(f"the noise-free relaxation failed: {pre.log.message}")
        sheet = pre.tissue
    v = sheet.vertices
    free = sheet.boundary_vertices() & ~np.isin(sheet.vertex_ids, clamped)
    xa, xb = float(v[free, 0].min()), float(v[free, 0].max())
    y_edge = float(v[free, 1].mean())
    width = xb - xa
    if width < 2 * bin_width * n_hotspots:
        raise ValueError(f"the free edge ({width:.1f} wide) is too short for {n_hotspots} hotspots; increase nx")
    centres_x = xa + width * (np.arange(n_hotspots) + 0.5) / n_hotspots
    centres = [(float(x), y_edge - depth) for x in centres_x]
    n_bins = max(3, round(width / bin_width))
    edges = np.linspace(xa, xb, n_bins + 1)
    xm = 0.5 * (edges[1:] + edges[:-1])
    near_w, away_w = _windows(xm, centres_x, sigma)
    n_away = int(np.sum(np.abs(xm[:, None] - centres_x[None, :]).min(axis=1) > away_w))
    if n_away < 2 or not np.any(np.abs(xm - centres_x[0]) <= near_w):
        raise ValueError(f"bin_width = {bin_width} is too coarse for the free edge ({width:.1f} wide) and "
                         f"{n_hotspots} hotspots: increase nx or decrease bin_width")
    profile = _Profiler(clamped, edges)
    bw = float(edges[1] - edges[0])
    fields_ = {
        "hotspots": Hotspots(centres, [amplitude] * n_hotspots, [sigma] * n_hotspots, background=background),
        "control": Hotspots(centres, [0.0] * n_hotspots, [sigma] * n_hotspots, background=background),
    }
    ids0 = sheet.vertex_ids
    ref = dict(zip((int(i) for i in ids0), v))
    xc = 0.5 * (float(v[:, 0].min()) + float(v[:, 0].max()))
    sub = max(1, per // 4) if convergence > 0 else per  # frame cut in 4 for a smooth convergence
    times = np.arange(n_frames + 1) * per * dt
    A, Ac, Hh, Hc, Pk, Pkc = [], [], [], [], [], []
    n_hot, n_ctl, n_at, proms, roughs, runs = [], [], [], [], [], []
    snaps: list[Snapshot] = []
    first_prof = first_prof_c = np.empty(0)
    peaks0 = peaks0c = np.empty(0)
    common = {"sheet": sheet, "model": model, "retries": retries, "clamped": clamped, "sim_kwargs": kwargs,
              "n_frames": n_frames, "profile": profile, "per": per, "sub": sub, "total": total,
              "convergence": convergence, "ref": ref, "xc": xc}
    tasks = [dict(common, kind=kind, fld=fields_[kind], seed=4000 + sd, snapshots=j == 0)
             for j, sd in enumerate(seeds_) for kind in ("hotspots", "control")]
    done = run_members(_limb_member, tasks, workers, "limb bud")
    for j in range(len(seeds_)):
        (log_h, H_h, sn), (log_c, H_c, snc) = done[2 * j], done[2 * j + 1]
        runs += [log_h, log_c]
        A.append(_amplitudes(xm, H_h, centres_x, sigma))
        Ac.append(_amplitudes(xm, H_c, centres_x, sigma))
        Hh.append(H_h)
        Hc.append(H_c)
        # final profiles: mean over the last `average` recorded frames
        last_h = _last_mean(H_h, average)
        last_c = _last_mean(H_c, average)
        prof_h = smooth_profile(last_h, bw, smooth)
        prof_c = smooth_profile(last_c, bw, smooth)
        rc = roughness(xm, prof_c)
        prom = max(prominence_factor * rc, min_prominence) if math.isfinite(rc) else min_prominence
        pk_h = detect_protrusions(xm, last_h, prom, smooth=smooth)
        pk_c = detect_protrusions(xm, last_c, prom, smooth=smooth)
        n_hot.append(len(pk_h))
        n_ctl.append(len(pk_c))
        n_at.append(sum(bool(np.any(np.abs(pk_h - cx) <= away_w)) for cx in centres_x))
        proms.append(prom)
        roughs.append(rc)
        Pk.append(_last_mean(A[-1], average))
        Pkc.append(_last_mean(Ac[-1], average))
        if j == 0:
            snaps = sn + snc[-1:]
            first_prof, first_prof_c, peaks0, peaks0c = prof_h, prof_c, pk_h, pk_c
    A_, Ac_ = np.array(A), np.array(Ac)  # (members, n_t, n_h)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        amp_t, amp_t_e = mean_err(np.nanmean(A_, axis=2))
        amp_tc, amp_tc_e = mean_err(np.nanmean(Ac_, axis=2))
        per_member = np.nanmean(np.array(Pk), axis=1)
        per_member_c = np.nanmean(np.array(Pkc), axis=1)
        prot = np.nanmean(np.array(Pk), axis=0)
        prot_c = np.nanmean(np.array(Pkc), axis=0)
        hm, _ = mean_err(np.array(Hh))
        hcm, _ = mean_err(np.array(Hc))
    ph, phe = mean_err(per_member)
    pc, pce = mean_err(per_member_c)
    nh, nhe = mean_err(np.array(n_hot, dtype=float))
    nc, nce = mean_err(np.array(n_ctl, dtype=float))
    mmax = amplitude + background  # the field's peak (a hotspot centre)
    shapes: dict[str, Any] = {}
    if len(snaps) >= 2:
        for name, sel in (("hot", lambda m: m > 0.5 * mmax), ("background", lambda m: m < 0.2 * mmax)):
            area, shape = [], []
            for sn in (snaps[0], snaps[-2]):
                t = Tissue.from_arrays(sn.vertices, sn.cells)
                mask = sel(sn.motility)
                area.append(float(t.areas()[mask].mean()) if mask.any() else math.nan)
                shape.append(float(t.shape_index()[mask].mean()) if mask.any() else math.nan)
            shapes[name] = {"area": area, "shape_index": shape}
    params = {
        **s,
        "seeds": seeds_,
        "scale": scale,
        "compression": compression,
        "convergence": convergence,
        "n_hotspots": n_hotspots,
        "amplitude": amplitude,
        "background": background,
        "amplitude_normalised": amplitude / mmax,
        "background_normalised": background / mmax,
        "sigma": sigma,
        "depth": depth,
        "frame": frame,
        "relax_time": relax_time,
        "bin_width": bw,
        "average": average,
        "smooth": smooth,
        "prominence_factor": prominence_factor,
        "min_prominence": min_prominence,
        "model": repr(model),
        "dt": dt,
        "t1_length": t1_length,
        "t2_area": t2_area,
        "retries": retries,
        "n_cells": sheet.n_cells,
        "n_clamped_vertices": len(clamped),
        "free_width": width,
        "edge_height": y_edge - float(v[:, 1].min()),
    }
    return LimbBudResult(
        time=times, x=xm, height=hm, height_control=hcm,
        hotspot_x=centres_x, hotspot_y=np.array([c[1] for c in centres]),
        amplitude_t=amp_t, amplitude_t_err=amp_t_e, amplitude_t_control=amp_tc, amplitude_t_control_err=amp_tc_e,
        protrusion=prot, protrusion_control=prot_c,
        protrusion_hotspots=float(ph), protrusion_hotspots_err=float(phe),
        protrusion_control_mean=float(pc), protrusion_control_mean_err=float(pce),
        n_protrusions=float(nh), n_protrusions_err=float(nhe),
        n_protrusions_control=float(nc), n_protrusions_control_err=float(nce),
        n_at_hotspots=float(np.mean(n_at)), prominence=proms, roughness_control=roughs,
        final_profile=first_prof, final_profile_control=first_prof_c, peaks_first=peaks0, peaks_first_control=peaks0c,
        snapshots=snaps, motility_max=float(mmax), cell_shapes=shapes, params=params, runs=runs,
    )


def _last_mean(a: np.ndarray, n: int) -> np.ndarray:
    """NaN-aware mean of the last ``n`` recorded (not all-NaN) rows of ``a``."""
    a = np.asarray(a, dtype=float)
    rec = np.flatnonzero(np.isfinite(a).any(axis=tuple(range(1, a.ndim))))
    if rec.size == 0:
        return np.full(a.shape[1:], np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(a[rec[-n:]], axis=0)

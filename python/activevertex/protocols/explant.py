r"""Explant protocols and structural analysis (the study's Fig. 1 and its T1-count figure).

Five protocols, each returning a frozen result with the time series, ``.plot(ax=None)``
(matplotlib; returns the figure) and ``.to_dict()`` (JSON-ready, NaN → ``None``):

=====================  ==================================================================
:func:`bulging`        rectangular explant, motility decaying exponentially from the
                       posterior (low x) to the anterior end, starting stretched so that it
                       first contracts (Fig. 1a,b): length and end widths vs time
:func:`rounding`       three explants, one uniform motility each (anterior, middle,
                       posterior; Fig. 1c–e): hull circularity vs time, time to 0.9
:func:`overlap`        overlap function :math:`Q(t)` and :math:`\tau_\alpha` vs motility
                       (Fig. 1f,g), from periodic tissues
:func:`green_kubo`     :math:`\eta_{GK}` vs motility from the :math:`\sigma_{xy}`
                       autocorrelation of periodic tissues (Fig. 1g), with error bars
:func:`t1_counts`      cumulative T1 count vs time per motility (T1-count figure), from the
                       rounding explants
=====================  ==================================================================

:func:`record_bulk` runs the periodic tissues once; pass its result as ``recording=`` to both
:func:`overlap` and :func:`green_kubo` (the three live in :mod:`activevertex.protocols.bulk` and
are importable from here too). Every protocol takes ``scale="quick"`` (the whole of
Fig. 1 in about a minute on two cores) or ``scale="paper"`` (study-scale sizes and ensembles,
about a quarter of an hour), and any size, duration or ensemble can be overridden by keyword.
``members`` is a number of ensemble members (seeds ``seed``, ``seed + 1``, ...) or a list of
member seeds; a curve from an ensemble
carries ``<name>_err``, the standard error of the mean over members (``None`` for a single
member). Runs are advanced in Python-side chunks of one recorded frame (the steps of a chunk
run in Rust); cell centres are stored by stable cell id, and a cell removed by a T2 becomes a
row of NaN.

The parameter choices and their reasons, and what this model does and does not show at quick
and paper scale, are in the documentation's protocol guide (Fig. 1).

Engine caveats, reported with every result: see :mod:`activevertex.protocols._runner` for the
rewind-on-fold policy; ``runs`` lists the rewinds, where a run stopped, T1/T2 counts and the
cells lost for every member.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activevertex import _progress, analysis, plot
from activevertex._json import jsonable
from activevertex.analysis.stats import first_crossing, mean_err, running_mean
from activevertex.model import Model
from activevertex.motility import ExponentialGradient
from activevertex.protocols._base import (
    STEP,
    Result,
    Snapshot,
    colours,
    member_seeds,
    new_axes,
    old_keywords,
    scaled,
    whole_steps,
)
from activevertex.protocols._registry import protocol
from activevertex.protocols._runner import RecordedRun, run_members
from activevertex.tissue import Tissue

__all__ = [
    "EXPLANT_MODEL",
    "T1_LENGTH",
    "BulgingResult",
    "RoundingResult",
    "Snapshot",
    "T1CountResult",
    "bulging",
    "explant_tissue",
    "jsonable",
    "rounding",
    "t1_counts",
]

#: Mechanics of Fig. 1 (see the module docstring): p0 = 3.6.
EXPLANT_MODEL = {"lam": 1.0, "A0": 1.0, "beta": 0.2, "gamma": -1.44, "eta": 1.0, "boundary_tension": 0.1}
#: T1 threshold of Fig. 1.
T1_LENGTH = 0.15

_SCALES: dict[str, dict[str, dict[str, Any]]] = {
    "bulging": {
        "quick": {"n_cells": 60, "aspect": 3.0, "duration": 2000.0, "members": 3, "interval": 50.0},
        "paper": {"n_cells": 200, "aspect": 3.5, "duration": 6000.0, "members": 4, "interval": 50.0},
    },
    "rounding": {
        "quick": {"n_cells": 40, "aspect": 3.0, "duration": 2000.0, "members": 3, "interval": 20.0},
        "paper": {"n_cells": 100, "aspect": 3.0, "duration": 6000.0, "members": 4, "interval": 20.0},
    },
    "bulk": {
        "quick": {
            "motilities": (0.01, 0.015, 0.02, 0.03),
            "n_cells": 48,
            "duration": 400.0,
            "members": 3,
            "age_time": 20.0,
        },
        "paper": {
            "motilities": (0.005, 0.0075, 0.01, 0.015, 0.02, 0.03),
            "n_cells": 144,
            "duration": 1500.0,
            "members": 4,
            "age_time": 50.0,
        },
    },
}

ROUNDING_MOTILITIES = (0.005, 0.01, 0.02)
REGION_NAMES = ("anterior", "middle", "posterior")


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------


def _model(model: Model | None) -> Model:
    return Model(**EXPLANT_MODEL) if model is None else model


def explant_tissue(n_cells: int, aspect: float, seed: int = 0, stretch: float = 1.1) -> Tissue:
    """A free rectangular explant (long axis x) of ``n_cells`` Voronoi cells, scaled by
    ``stretch`` about its centre (``stretch > 1``: cells start larger than A0 and contract)."""
    t = Tissue.voronoi(int(n_cells), aspect=float(aspect), seed=int(seed))
    if stretch != 1.0:
        if not stretch > 0:
            raise ValueError(f"stretch must be > 0, got {stretch}")
        v = t.vertices
        c = v.mean(axis=0)
        t = t.with_positions(c + (v - c) * float(stretch))
    return t


def _times(duration: float, interval: float, dt: float) -> tuple[np.ndarray, int]:
    per = whole_steps(interval, dt, "interval")
    total = whole_steps(duration, dt, "duration")
    if total % per:
        raise ValueError(f"duration {duration} must be a whole number of intervals {interval}")
    n = total // per
    return np.arange(n + 1) * per * dt, per


# ------------------------------------------------------------------------------------------
# explant runs (shared by bulging and rounding)
# ------------------------------------------------------------------------------------------


def _run_explant(
    tissue: Tissue,
    model: Model,
    motility: Any,
    seed: int,
    times: np.ndarray,
    per: int,
    label: Any,
    sim_kwargs: dict[str, Any],
    retries: int,
):
    """Record centres (by stable id), T1 event times and cell counts at ``times``."""
    run = RecordedRun(tissue, model, motility, seed=seed, retries=retries, label=label, **sim_kwargs)
    ids = {int(i): k for k, i in enumerate(tissue.cell_ids)}
    pos = np.full((len(times), tissue.n_cells, 2), np.nan)
    pos[0] = tissue.centroids()
    n_cells = np.full(len(times), np.nan)
    n_cells[0] = tissue.n_cells
    t1_times: list[np.ndarray] = []
    bar = _progress.bar(len(times) - 1, f"explant M={label}", unit="frame")
    for k in range(1, len(times)):
        ev = run.advance(per)
        bar.update()
        if ev is None:
            break
        t = run.tissue
        pos[k, [ids[int(i)] for i in t.cell_ids]] = t.centroids()
        n_cells[k] = t.n_cells
        t1_times.append(ev)
    bar.close()
    recorded = np.isfinite(n_cells)
    t1 = analysis.cumulative_count(np.concatenate(t1_times) if t1_times else np.empty(0), times).astype(float)
    t1[~recorded] = np.nan
    return run, pos, n_cells, t1


# ------------------------------------------------------------------------------------------
# bulging
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BulgingResult(Result):
    """Shape of an explant in a posterior→anterior motility gradient.

    Attributes
    ----------
    time : ndarray (n_t,)
    length, width_posterior, width_anterior : ndarray (n_t,)
        Ensemble means of the centre-cloud length along the explant's axis and the widths of
        its posterior and anterior fifths (:func:`activevertex.analysis.tissue_extent`), each
        with ``*_err``; measured after removing the explant's rigid rotation and translation
        relative to t = 0 (:func:`activevertex.analysis.rigid_rotation`).
    length_ratio, width_ratio : float
        Final / initial length, and final posterior / anterior width (means over members of
        the per-member ratios), with ``*_err``.
    motility_posterior, motility_anterior : float
        Motility at the two ends of the initial explant.
    rotation, rotation_err : ndarray (n_t,)
        Mean absolute rigid rotation angle [rad] removed before measuring.
    snapshots : list of Snapshot
        First member at t = 0 and at the end.
    params, runs : dict, list of dict
    """

    time: np.ndarray
    length: np.ndarray
    length_err: np.ndarray
    width_posterior: np.ndarray
    width_posterior_err: np.ndarray
    width_anterior: np.ndarray
    width_anterior_err: np.ndarray
    length_ratio: float
    length_ratio_err: float
    width_ratio: float
    width_ratio_err: float
    motility_posterior: float
    motility_anterior: float
    rotation: np.ndarray = field(repr=False)
    rotation_err: np.ndarray = field(repr=False)
    snapshots: list[Snapshot] = field(repr=False)
    params: dict[str, Any] = field(repr=False)
    runs: list[dict[str, Any]] = field(repr=False)

    def plot(self, ax: Any = None, colorbar: bool = True):
        """Initial (top) and final (bottom) explant, cells coloured by motility (log scale)."""
        from matplotlib.colors import LogNorm

        ax = new_axes(ax)
        norm = LogNorm(self.motility_anterior, self.motility_posterior)
        first, last = self.snapshots[0], self.snapshots[-1]
        gap = np.ptp(first.vertices[:, 1]) * 1.15
        pc = first.draw(ax, norm=norm)
        last.draw(ax, offset=(0.0, -gap), norm=norm)
        ax.autoscale_view()
        ax.set_aspect("equal")
        ax.set_xlabel("x (posterior → anterior)")
        ax.set_yticks([])
        ax.set_title(
            f"bulging: t = 0 (top), {last.time:g} (bottom)\n"
            f"L/L0 = {self.length_ratio:.2f}, W_post/W_ant = {self.width_ratio:.2f}",
            fontsize=9,
        )
        if colorbar:
            ax.figure.colorbar(pc, ax=ax, label="motility M", shrink=0.7)
        return ax


def _bulging_member(*, k: int, seed: int, n_cells: int, aspect: float, stretch: float, m0: float,
                    decay_length: float | None, model: Model, times: np.ndarray, per: int,
                    sim_kwargs: dict[str, Any], retries: int) -> dict[str, Any]:
    """Member ``k`` of :func:`bulging` (a task: module level, picklable arguments): length, end
    widths and rotation angle per frame, the final ratios, the run log and, for ``k == 0``, the
    end motilities and the snapshots."""
    tissue = explant_tissue(n_cells, aspect, seed=seed, stretch=stretch)
    v = tissue.vertices
    x0, length0 = float(v[:, 0].min()), float(np.ptp(v[:, 0]))
    ell = 0.25 * length0 if decay_length is None else float(decay_length)
    gradient = ExponentialGradient(m0=m0, length=ell, origin=(x0, float(v[:, 1].mean())), direction=(1.0, 0.0))
    run, pos, _, _ = _run_explant(tissue, model, gradient, 1000 + seed, times, per, "gradient", sim_kwargs, retries)
    first = None
    if k == 0:
        m = run.motilities_of(tissue)
        first = (float(m.max()), float(m.min()), [Snapshot(0.0, tissue.vertices, tissue.cells, m), Snapshot.of(run)])
    # Measure in the explant's own frame: undo its rigid rotation and translation
    # (best fit to the initial centres), so that x stays the posterior→anterior axis.
    ext: list[analysis.TissueExtent | None] = []
    ang: list[float] = []
    for p in pos:
        if not np.isfinite(p).any():
            ext.append(None)
            ang.append(np.nan)
            continue
        rot = analysis.rigid_rotation(pos[0], p)
        ext.append(analysis.tissue_extent(rot.remove(p)))
        ang.append(rot.angle)
    L = [e.length if e else np.nan for e in ext]
    Wp = [e.width_low if e else np.nan for e in ext]
    Wa = [e.width_high if e else np.nan for e in ext]
    last = max(i for i, e in enumerate(ext) if e is not None)
    return {"L": L, "Wp": Wp, "Wa": Wa, "angles": ang, "ratio_l": L[last] / L[0], "ratio_w": Wp[last] / Wa[last],
            "log": run.log.to_dict(), "first": first}


@protocol(figure="fig1", policy="rewind")
def bulging(
    scale: str = "quick",
    *,
    n_cells: int | None = None,
    aspect: float | None = None,
    duration: float | None = None,
    members: int | Sequence[int] | None = None,
    seed: int = 0,
    interval: float | None = None,
    m0: float = 0.02,
    decay_length: float | None = None,
    stretch: float = 1.1,
    model: Model | None = None,
    dt: float = STEP["explant"],
    t1_length: float = T1_LENGTH,
    t2_area: float = 0.05,
    retries: int = 20,
    threads: int | None = 1,
    workers: int | None = None,
    **deprecated: Any,
) -> BulgingResult:
    """Rectangular explant with motility ``m0 exp(−(x − x_posterior)/decay_length)``.

    The explant starts stretched by ``stretch`` (it first contracts). ``decay_length``
    defaults to a quarter of the initial length. Length and end widths are measured on cell centres
    every ``interval``. See the module docstring for the parameter choices. ``workers``: worker
    processes for the members (one task per member); the result does not depend on it.
    """
    if deprecated:
        old = old_keywords(deprecated, {'seeds': 'members', 'max_rewinds': 'retries'}, "bulging")
        members = old.get("members", members)
        retries = old.get("retries", retries)

    s = scaled(_SCALES["bulging"],
        scale,
        {"n_cells": n_cells, "aspect": aspect, "duration": duration, "members": members, "interval": interval},
    )
    model = _model(model)
    times, per = _times(s["duration"], s["interval"], dt)
    kwargs = {"dt": dt, "t1_length": t1_length, "t2_area": t2_area, "threads": threads}
    L, Wp, Wa, ratios_l, ratios_w, runs, snaps, angles = [], [], [], [], [], [], [], []
    m_post = m_ant = math.nan
    seeds_ = member_seeds(s["members"], seed)
    tasks = [{"k": k, "seed": sd, "n_cells": s["n_cells"], "aspect": s["aspect"], "stretch": stretch, "m0": m0,
              "decay_length": decay_length, "model": model, "times": times, "per": per, "sim_kwargs": kwargs,
              "retries": retries} for k, sd in enumerate(seeds_)]
    for k, r in enumerate(run_members(_bulging_member, tasks, workers, "bulging")):
        if k == 0:
            m_post, m_ant, snaps = r["first"]
        angles.append(r["angles"])
        L.append(r["L"])
        Wp.append(r["Wp"])
        Wa.append(r["Wa"])
        ratios_l.append(r["ratio_l"])
        ratios_w.append(r["ratio_w"])
        runs.append(r["log"])
    lm, le = mean_err(np.array(L))
    pm, pe = mean_err(np.array(Wp))
    am, ae = mean_err(np.array(Wa))
    rl, rle = mean_err(np.array(ratios_l))
    rw, rwe = mean_err(np.array(ratios_w))
    rot_m, rot_e = mean_err(np.abs(np.array(angles)))
    params = {
        **s,
        "scale": scale,
        "m0": m0,
        "decay_length": decay_length if decay_length is not None else "L0/4",
        "stretch": stretch,
        "dt": dt,
        "t1_length": t1_length,
        "t2_area": t2_area,
        "model": repr(model),
        "retries": retries,
    }
    return BulgingResult(
        times,
        lm,
        le,
        pm,
        pe,
        am,
        ae,
        float(rl),
        float(rle),
        float(rw),
        float(rwe),
        m_post,
        m_ant,
        rot_m,
        rot_e,
        snaps,
        params,
        runs,
    )


# ------------------------------------------------------------------------------------------
# rounding
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RoundingResult(Result):
    """Rounding of explants at uniform motilities.

    Attributes
    ----------
    motility : ndarray (n_m,)
        Ascending.
    time : ndarray (n_t,)
    circularity, circularity_err : ndarray (n_m, n_t)
        Hull circularity of the cell centres (:func:`activevertex.analysis.hull_circularity`),
        ensemble mean and standard error.
    time_to_0_9, time_to_0_9_err : list of float
        First time the mean circularity reaches ``threshold`` (NaN if never); error from the
        members' own crossing times when all of them cross.
    t1, t1_err : ndarray (n_m, n_t)
        Cumulative T1 count (:func:`activevertex.analysis.cumulative_count`).
    n_cells : ndarray (n_m, n_t)
        Mean number of cells (T2 extrusions lower it).
    snapshots : list of Snapshot
        Final state of the first member at each motility.
    """

    motility: np.ndarray
    time: np.ndarray
    circularity: np.ndarray
    circularity_err: np.ndarray
    time_to_0_9: list[float]
    time_to_0_9_err: list[float]
    t1: np.ndarray
    t1_err: np.ndarray
    n_cells: np.ndarray
    threshold: float
    snapshots: list[Snapshot] = field(repr=False)
    params: dict[str, Any] = field(repr=False)
    runs: list[dict[str, Any]] = field(repr=False)

    def time_to(self, level: float) -> list[float]:
        """First time the smoothed ensemble-mean circularity reaches ``level`` (NaN if never)."""
        w = int(self.params.get("smooth", 1))
        return [first_crossing(self.time, running_mean(c, w), level) for c in self.circularity]

    _KEYS = {"time_to_0_9": "time_to_0.9", "time_to_0_9_err": "time_to_0.9_err"}
    _SKIP = ("snapshots", "threshold", "params", "runs")

    def _derived(self) -> dict[str, Any]:
        return {"time_to_0.8": self.time_to(0.8), "final_circularity": self.circularity[:, -1],
                "threshold": self.threshold, "params": self.params, "runs": self.runs}

    def plot(self, ax: Any = None):
        """Circularity vs time per motility (band: standard error)."""
        ax = new_axes(ax)
        for m, c, e, col in zip(
            self.motility, self.circularity, self.circularity_err, colours(self.motility)
        ):
            ax.plot(self.time, c, color=col, label=f"M = {m:g}")
            if np.isfinite(e).any():
                ax.fill_between(self.time, c - e, c + e, color=col, alpha=0.25, lw=0)
        ax.axhline(self.threshold, color="0.5", ls=":", lw=1)
        ax.set_xlabel("time")
        ax.set_ylabel("hull circularity")
        ax.legend(fontsize=8)
        return ax

    def plot_snapshots(self, ax: Any = None):
        """Final explants side by side (anterior → posterior), coloured by region."""
        ax = new_axes(ax)
        x = 0.0
        for snap, col, m in zip(self.snapshots, colours(self.motility), self.motility):
            v = snap.vertices
            off = (x - v[:, 0].min(), -v[:, 1].mean())
            plot.tissue(snap.tissue, ax, facecolor=col, alpha=0.6, edgecolor="k", linewidth=0.3, offset=off)
            ax.text(
                x + np.ptp(v[:, 0]) / 2,
                -np.ptp(v[:, 1]) / 2 - 1.0,
                f"M = {m:g}",
                ha="center",
                va="top",
                fontsize=8,
            )
            x += np.ptp(v[:, 0]) + 2.0
        ax.autoscale_view()
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(f"explants at t = {self.snapshots[0].time:g}", fontsize=9)
        return ax

    def t1_counts(self) -> T1CountResult:
        """The T1 counts of these runs as a :class:`T1CountResult`."""
        return T1CountResult(
            self.motility,
            self.time,
            self.t1,
            self.t1_err,
            self.t1[:, -1],
            self.t1_err[:, -1],
            "free explants (rounding)",
            self.params,
            self.runs,
        )


def _rounding_member(*, i: int, m: float, seed: int, n_cells: int, aspect: float, stretch: float, model: Model,
                     times: np.ndarray, per: int, sim_kwargs: dict[str, Any], retries: int,
                     snapshot: bool) -> dict[str, Any]:
    """Member ``seed`` at motility ``i`` of :func:`rounding` (a task: module level, picklable
    arguments): hull circularity, cumulative T1 count and cell count per frame (NaN after a
    stop), the run log and, if ``snapshot``, the final snapshot."""
    tissue = explant_tissue(n_cells, aspect, seed=seed, stretch=stretch)
    run, pos, nc, t1_ = _run_explant(tissue, model, m, 2000 + 97 * i + seed, times, per, m, sim_kwargs, retries)
    ok = np.isfinite(nc)
    circ = np.full(len(times), np.nan)
    circ[ok] = analysis.hull_circularity(pos[ok])
    return {"circularity": circ, "t1": t1_, "n_cells": nc, "log": run.log.to_dict(),
            "snapshot": Snapshot.of(run) if snapshot else None}


@protocol(figure="fig1", policy="rewind")
def rounding(
    scale: str = "quick",
    *,
    motilities: Sequence[float] = ROUNDING_MOTILITIES,
    n_cells: int | None = None,
    aspect: float | None = None,
    duration: float | None = None,
    members: int | Sequence[int] | None = None,
    seed: int = 0,
    interval: float | None = None,
    stretch: float = 1.1,
    threshold: float = 0.9,
    smooth: int = 5,
    model: Model | None = None,
    dt: float = STEP["explant"],
    t1_length: float = T1_LENGTH,
    t2_area: float = 0.05,
    retries: int = 20,
    threads: int | None = 1,
    workers: int | None = None,
    **deprecated: Any,
) -> RoundingResult:
    """Rectangular explants at uniform motilities (default anterior / middle / posterior =
    0.005 / 0.01 / 0.02): hull circularity and cumulative T1 count every ``interval``.

    ``time_to_0_9`` is the first time the ensemble-mean circularity, smoothed by a centred
    running mean over ``smooth`` frames (shape fluctuations of a small explant are large),
    reaches ``threshold``. ``workers``: worker processes for the members (one task per motility
    and member); the result does not depend on it."""
    if deprecated:
        old = old_keywords(deprecated, {'seeds': 'members', 'max_rewinds': 'retries'}, "rounding")
        members = old.get("members", members)
        retries = old.get("retries", retries)

    s = scaled(_SCALES["rounding"],
        scale,
        {"n_cells": n_cells, "aspect": aspect, "duration": duration, "members": members, "interval": interval},
    )
    mot = np.array(sorted(float(m) for m in motilities))
    if len(mot) == 0 or np.any(mot < 0):
        raise ValueError(f"motilities must be non-negative numbers, got {motilities!r}")
    model = _model(model)
    times, per = _times(s["duration"], s["interval"], dt)
    kwargs = {"dt": dt, "t1_length": t1_length, "t2_area": t2_area, "threads": threads}
    seeds_ = member_seeds(s["members"], seed)
    circ = np.full((len(mot), len(seeds_), len(times)), np.nan)
    t1 = np.full_like(circ, np.nan)
    ncell = np.full_like(circ, np.nan)
    runs, snaps = [], []
    index = [(i, j) for i in range(len(mot)) for j in range(len(seeds_))]
    tasks = [{"i": i, "m": float(mot[i]), "seed": seeds_[j], "n_cells": s["n_cells"], "aspect": s["aspect"],
              "stretch": stretch, "model": model, "times": times, "per": per, "sim_kwargs": kwargs,
              "retries": retries, "snapshot": j == 0} for i, j in index]
    for (i, j), r in zip(index, run_members(_rounding_member, tasks, workers, "rounding")):
        circ[i, j], t1[i, j], ncell[i, j] = r["circularity"], r["t1"], r["n_cells"]
        runs.append(r["log"])
        if j == 0:
            snaps.append(r["snapshot"])
    cm, ce = mean_err(circ, axis=1)
    t1m, t1e = mean_err(t1, axis=1)
    ncm, _ = mean_err(ncell, axis=1)
    ttc, ttc_err = [], []
    for i in range(len(mot)):
        ttc.append(first_crossing(times, running_mean(cm[i], smooth), threshold))
        own = np.array([first_crossing(times, running_mean(circ[i, j], smooth), threshold) for j in range(len(seeds_))])
        ttc_err.append(float(mean_err(own)[1]) if np.all(np.isfinite(own)) else math.nan)
    params = {
        **s,
        "scale": scale,
        "stretch": stretch,
        "smooth": smooth,
        "dt": dt,
        "t1_length": t1_length,
        "t2_area": t2_area,
        "model": repr(model),
        "retries": retries,
        "regions": list(REGION_NAMES) if len(mot) == 3 else None,
    }
    return RoundingResult(
        mot, times, cm, ce, ttc, ttc_err, t1m, t1e, ncm, float(threshold), snaps, params, runs
    )


# ------------------------------------------------------------------------------------------
# T1 counts
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class T1CountResult(Result):
    """Cumulative T1 count vs time per motility.

    Attributes
    ----------
    motility : ndarray (n_m,)
    time : ndarray (n_t,)
    count, count_err : ndarray (n_m, n_t)
        Ensemble mean cumulative count and its standard error.
    count_final, count_final_err : ndarray (n_m,)
        At the end of the record (members that stopped early are left out).
    source : str
        Which runs the counts come from.
    """

    motility: np.ndarray
    time: np.ndarray
    count: np.ndarray
    count_err: np.ndarray
    count_final: np.ndarray
    count_final_err: np.ndarray
    source: str
    params: dict[str, Any] = field(repr=False)
    runs: list[dict[str, Any]] = field(repr=False)

    def plot(self, ax: Any = None):
        """Cumulative T1 count vs time (band: standard error)."""
        ax = new_axes(ax)
        for m, c, e, col in zip(self.motility, self.count, self.count_err, colours(self.motility)):
            ax.plot(self.time, c, color=col, label=f"M = {m:g}")
            if np.isfinite(e).any():
                ax.fill_between(self.time, c - e, c + e, color=col, alpha=0.25, lw=0)
        ax.set_xlabel("time")
        ax.set_ylabel("cumulative T1 count")
        ax.legend(fontsize=8)
        return ax


@protocol(figure="fig1", policy="rewind")
def t1_counts(
    scale: str = "quick", *, rounding_result: RoundingResult | None = None, **rounding_kwargs: Any
) -> T1CountResult:
    """Cumulative T1 counts of free explants at uniform motilities. Pass the result of
    :func:`rounding` to reuse its runs; otherwise :func:`rounding` is run with
    ``rounding_kwargs`` (``workers`` among them)."""
    r = rounding_result if rounding_result is not None else rounding(scale, **rounding_kwargs)
    return r.t1_counts()


# ------------------------------------------------------------------------------------------
# periodic bulk: shared recording for overlap and Green-Kubo
# ------------------------------------------------------------------------------------------


# ------------------------------------------------------------------------------------------
# overlap function
# ------------------------------------------------------------------------------------------


# ------------------------------------------------------------------------------------------
# Green-Kubo viscosity
# ------------------------------------------------------------------------------------------



_BULK = ("BulkRecording", "OverlapResult", "ViscosityResult", "green_kubo", "overlap", "record_bulk")


def __getattr__(name: str) -> Any:
    """The periodic-box protocols, importable from here too (they live in
    :mod:`activevertex.protocols.bulk`, which imports this module)."""
    if name in _BULK:
        from activevertex.protocols import bulk

        return getattr(bulk, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

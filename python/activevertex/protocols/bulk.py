r"""Periodic-box recordings at uniform motility: overlap :math:`Q(t)`, :math:`\tau_\alpha` and the
Green–Kubo viscosity (the study's Fig. 1f,g).

:func:`record_bulk` runs the periodic tissues once (tracked centres and the shear stress);
:func:`overlap` and :func:`green_kubo` analyse a recording (pass it as ``recording=``, or let
them make one). Mechanics, sizes and the reasons for them: :mod:`activevertex.protocols.explant`
("Bulk dynamics from periodic tissues", "Green–Kubo").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activevertex import _progress, analysis
from activevertex.analysis.stats import mean_err
from activevertex.model import Model
from activevertex.protocols._base import (
    STEP,
    Result,
    colours,
    member_seeds,
    new_axes,
    old_keywords,
    scaled,
    whole_steps,
)
from activevertex.protocols._registry import protocol
from activevertex.protocols._runner import RecordedRun, run_members
from activevertex.protocols.explant import _SCALES, T1_LENGTH, _model
from activevertex.tissue import Tissue
from activevertex.tracking import CentroidTracker

__all__ = ["BulkRecording", "OverlapResult", "ViscosityResult", "green_kubo", "overlap", "record_bulk"]


@dataclass(frozen=True, eq=False)
class BulkRecording(Result):
    """Periodic tissues at uniform motilities: tracked centres and shear stress.

    Attributes
    ----------
    motility : ndarray (n_m,)
    positions : list of ndarray (n_seeds, n_frames, n_cells, 2)
        Unwrapped cell centres every ``frame_interval`` (NaN: cell gone).
    stress_xy : list of ndarray (n_seeds, n_samples)
        Virial :math:`\\sigma_{xy}` every ``stress_interval`` (NaN after a run stopped).
    area : float
        Box area.
    t1 : ndarray (n_m, n_seeds)
        T1 count over the record.
    """

    motility: np.ndarray
    positions: list[np.ndarray] = field(repr=False)
    stress_xy: list[np.ndarray] = field(repr=False)
    frame_interval: float
    stress_interval: float
    area: float
    t1: np.ndarray
    params: dict[str, Any] = field(repr=False)
    runs: list[dict[str, Any]] = field(repr=False)



def _bulk_member(*, i: int, m: float, seed: int, n_cells: int, model: Model, age_time: float, dt: float,
                 n_samples: int, every: int, n_frames: int, per_s: int, sim_kwargs: dict[str, Any],
                 retries: int) -> dict[str, Any]:
    """Member ``seed`` at motility ``i`` of :func:`record_bulk` (a task: module level, picklable
    arguments): its box area, run log and, unless it stopped while ageing (then ``None``), the
    centres per frame, :math:`\\sigma_{xy}` per sample (NaN after a stop) and its T1 count."""
    tissue = Tissue.voronoi(n_cells, periodic=True, seed=seed)
    assert tissue.box is not None  # a periodic box
    box = np.array(tissue.box[:2])
    area = float(box[0] * box[1])
    run = RecordedRun(tissue, model, m, seed=3000 + 97 * i + seed, retries=retries, label=m, **sim_kwargs)
    if age_time > 0 and run.advance(whole_steps(age_time, dt, "age_time")) is None:
        return {"area": area, "log": run.log.to_dict(), "P": None, "S": None, "t1": None}
    P = np.full((n_frames, n_cells, 2), np.nan)
    S = np.full(n_samples, np.nan)
    tracker = CentroidTracker(run.tissue, ids=tissue.cell_ids)
    P[0] = tracker.pos
    t1_start = run.t1_count
    bar = _progress.bar(n_samples, f"bulk M={m:g}", unit="sample")
    for k in range(n_samples):
        bar.update()
        if run.advance(per_s) is None:
            break
        t = run.tissue
        S[k] = model.stress(t)[0, 1]
        if (k + 1) % every == 0:
            P[(k + 1) // every] = tracker.update(t)
    return {"area": area, "log": run.log.to_dict(), "P": P, "S": S, "t1": run.t1_count - t1_start}


@protocol(figure="fig1", policy="rewind")
def record_bulk(
    scale: str = "quick",
    *,
    motilities: Sequence[float] | None = None,
    n_cells: int | None = None,
    duration: float | None = None,
    members: int | Sequence[int] | None = None,
    seed: int = 0,
    age_time: float | None = None,
    frame_interval: float = 1.0,
    stress_interval: float = 0.2,
    model: Model | None = None,
    dt: float = STEP["bulk"],
    t1_length: float = T1_LENGTH,
    t2_area: float = 0.05,
    retries: int = 20,
    threads: int | None = 1,
    workers: int | None = None,
    **deprecated: Any,
) -> BulkRecording:
    """Run periodic Voronoi tissues (square box, ``n_cells`` unit cells) at each motility:
    ``age_time`` unrecorded, then ``duration`` with stress every ``stress_interval`` and
    centres every ``frame_interval``. ``workers``: worker processes for the members (one task
    per motility and member); the result does not depend on it."""
    if deprecated:
        old = old_keywords(deprecated, {'seeds': 'members', 'max_rewinds': 'retries', 'equilibrate': 'age_time'}, "record_bulk")
        age_time = old.get("age_time", age_time)
        members = old.get("members", members)
        retries = old.get("retries", retries)

    s = scaled(_SCALES["bulk"],
        scale,
        {
            "motilities": motilities,
            "n_cells": n_cells,
            "duration": duration,
            "members": members,
            "age_time": age_time,
        },
    )
    mot = np.array(sorted(float(m) for m in s["motilities"]))
    if len(mot) == 0 or np.any(mot <= 0):
        raise ValueError(f"motilities must be positive (Green-Kubo divides by M), got {s['motilities']!r}")
    model = _model(model)
    per_s = whole_steps(stress_interval, dt, "stress_interval")
    per_f = whole_steps(frame_interval, dt, "frame_interval")
    if per_f % per_s:
        raise ValueError("frame_interval must be a whole number of stress_interval")
    n_samples = whole_steps(s["duration"], dt, "duration") // per_s
    every = per_f // per_s
    n_frames = n_samples // every + 1
    kwargs = {"dt": dt, "t1_length": t1_length, "t2_area": t2_area, "threads": threads}
    seeds_ = member_seeds(s["members"], seed)
    positions, stresses, runs = [], [], []
    t1 = np.zeros((len(mot), len(seeds_)))
    area = math.nan
    tasks = [{"i": i, "m": float(m), "seed": sd, "n_cells": int(s["n_cells"]), "model": model,
              "age_time": s["age_time"], "dt": dt, "n_samples": n_samples, "every": every, "n_frames": n_frames,
              "per_s": per_s, "sim_kwargs": kwargs, "retries": retries} for i, m in enumerate(mot) for sd in seeds_]
    done = iter(run_members(_bulk_member, tasks, workers, "periodic bulk"))
    for i in range(len(mot)):
        P = np.full((len(seeds_), n_frames, int(s["n_cells"]), 2), np.nan)
        S = np.full((len(seeds_), n_samples), np.nan)
        for j in range(len(seeds_)):
            r = next(done)
            area = r["area"]
            runs.append(r["log"])
            if r["P"] is None:  # stopped while ageing
                continue
            P[j], S[j], t1[i, j] = r["P"], r["S"], r["t1"]
        positions.append(P)
        stresses.append(S)
    params = {
        **s,
        "motilities": list(mot),
        "scale": scale,
        "frame_interval": frame_interval,
        "stress_interval": stress_interval,
        "dt": dt,
        "t1_length": t1_length,
        "t2_area": t2_area,
        "model": repr(model),
        "retries": retries,
        "seeds": seeds_,
    }
    return BulkRecording(mot, positions, stresses, frame_interval, stress_interval, area, t1, params, runs)


@dataclass(frozen=True, eq=False)
class OverlapResult(Result):
    """Overlap function and alpha-relaxation time per motility.

    Attributes
    ----------
    motility : ndarray (n_m,)
    lag : ndarray (n_lag,)
        Lag times.
    Q, Q_err : ndarray (n_m, n_lag)
        Ensemble mean of each member's :math:`Q(t)` and its standard error.
    tau_alpha, tau_alpha_err : ndarray (n_m,)
        :math:`\\tau_\\alpha` of the mean :math:`Q` (NaN: Q did not fall to 1/e within the
        record, i.e. :math:`\\tau_\\alpha` exceeds ``lag[-1]``); error from the members' own
        :math:`\\tau_\\alpha` (NaN unless all of them are finite).
    msd, msd_err : ndarray (n_m, n_lag)
        Mean square displacement (drift removed).
    a : float
        Probe length.
    """

    motility: np.ndarray
    lag: np.ndarray
    Q: np.ndarray
    Q_err: np.ndarray
    tau_alpha: np.ndarray
    tau_alpha_err: np.ndarray
    msd: np.ndarray
    msd_err: np.ndarray
    a: float
    params: dict[str, Any] = field(repr=False)
    runs: list[dict[str, Any]] = field(repr=False)

    def plot(self, ax: Any = None):
        """Q(t) per motility (log time), with the 1/e level dotted."""
        ax = new_axes(ax)
        for m, q, e, col in zip(self.motility, self.Q, self.Q_err, colours(self.motility)):
            ax.plot(self.lag[1:], q[1:], color=col, label=f"M = {m:g}")
            if np.isfinite(e).any():
                ax.fill_between(self.lag[1:], (q - e)[1:], (q + e)[1:], color=col, alpha=0.25, lw=0)
        ax.axhline(1 / math.e, color="0.4", ls=":", lw=1)
        ax.set_xscale("log")
        ax.set_xlabel("lag time")
        ax.set_ylabel("Q(t)")
        ax.legend(fontsize=8)
        return ax

    def plot_tau(self, ax: Any = None, **kw: Any):
        """tau_alpha vs motility."""
        ax = new_axes(ax)
        ax.errorbar(
            self.motility,
            self.tau_alpha,
            yerr=np.nan_to_num(self.tau_alpha_err),
            marker="o",
            capsize=3,
            **({"color": "k"} | kw),
        )
        ax.set_xlabel("motility M")
        ax.set_ylabel(r"$\tau_\alpha$")
        return ax


@protocol(figure="fig1", policy="rewind")
def overlap(
    scale: str = "quick",
    *,
    recording: BulkRecording | None = None,
    a: float = 0.5,
    origin_stride: int | None = None,
    **record_kwargs: Any,
) -> OverlapResult:
    """:math:`Q(t)` (probe ``a``) and :math:`\\tau_\\alpha` per motility from periodic tissues
    (:func:`record_bulk`; pass ``recording`` to reuse one)."""
    rec = recording if recording is not None else record_bulk(scale, **record_kwargs)
    n_frames = rec.positions[0].shape[1]
    stride = origin_stride or max(1, n_frames // 100)
    lag = np.arange(n_frames) * rec.frame_interval
    Qs, Qe, Ms, Me, tau, tau_e = [], [], [], [], [], []
    for P in rec.positions:
        q = np.array([analysis.overlap_function(p, a=a, origins=stride, remove_drift=True) for p in P])
        msd = np.array([analysis.mean_square_displacement(p, origins=stride, remove_drift=True) for p in P])
        qm, qe = mean_err(q)
        mm, me = mean_err(msd)
        ok = np.isfinite(qm)
        tau.append(analysis.tau_alpha(lag[ok], qm[ok]) if ok.sum() >= 2 else math.nan)
        own = []
        for row in q:
            good = np.isfinite(row)
            own.append(analysis.tau_alpha(lag[good], row[good]) if good.sum() >= 2 else math.nan)
        own_arr = np.array(own)
        tau_e.append(float(mean_err(own_arr)[1]) if np.all(np.isfinite(own_arr)) else math.nan)
        Qs.append(qm)
        Qe.append(qe)
        Ms.append(mm)
        Me.append(me)
    params = {**rec.params, "a": a, "origin_stride": stride}
    return OverlapResult(
        rec.motility,
        lag,
        np.array(Qs),
        np.array(Qe),
        np.array(tau),
        np.array(tau_e),
        np.array(Ms),
        np.array(Me),
        float(a),
        params,
        rec.runs,
    )


@dataclass(frozen=True, eq=False)
class ViscosityResult(Result):
    """Green–Kubo viscosity per motility.

    Attributes
    ----------
    motility : ndarray (n_m,)
    viscosity, viscosity_err : ndarray (n_m,)
        :math:`\\eta_{GK}` and its standard error (ensemble members, or blocks for one member).
    cutoff_time : ndarray (n_m,)
    cutoff_rule : list of str
        ``"auto"`` (Sokal window reached) or ``"quarter-record"`` (not reached: a lower bound).
    lag, acf : ndarray (n_lag,), (n_m, n_lag)
        Normalised stress autocorrelation :math:`C(t)/C(0)` up to three cut-off times of the
        largest (for plotting).
    """

    motility: np.ndarray
    viscosity: np.ndarray
    viscosity_err: np.ndarray
    cutoff_time: np.ndarray
    cutoff_rule: list[str]
    lag: np.ndarray
    acf: np.ndarray
    params: dict[str, Any] = field(repr=False)
    runs: list[dict[str, Any]] = field(repr=False)

    def plot(self, ax: Any = None, **kw: Any):
        """eta_GK vs motility (open markers: lower bounds)."""
        ax = new_axes(ax)
        ax.errorbar(
            self.motility,
            self.viscosity,
            yerr=np.nan_to_num(self.viscosity_err),
            marker="s",
            capsize=3,
            **({"color": "tab:purple"} | kw),
        )
        low = np.array([r != "auto" for r in self.cutoff_rule])
        if low.any():
            ax.plot(
                self.motility[low],
                self.viscosity[low],
                "^",
                mfc="none",
                color="tab:purple",
                ms=10,
                label="lower bound",
            )
            ax.legend(fontsize=8)
        ax.set_xlabel("motility M")
        ax.set_ylabel(r"$\eta_{GK}$")
        return ax


@protocol(figure="fig1", policy="rewind")
def green_kubo(
    scale: str = "quick",
    *,
    recording: BulkRecording | None = None,
    window_factor: float = 5.0,
    **record_kwargs: Any,
) -> ViscosityResult:
    """:math:`\\eta_{GK} = (A/M)\\int \\langle\\delta\\sigma_{xy}(0)\\delta\\sigma_{xy}(t)\\rangle dt` per
    motility from periodic tissues (:func:`record_bulk`; pass ``recording`` to reuse one)."""
    rec = recording if recording is not None else record_bulk(scale, **record_kwargs)
    eta, err, tc, rules, acfs = [], [], [], [], []
    dts = rec.stress_interval
    for m, S in zip(rec.motility, rec.stress_xy):
        complete = S[np.all(np.isfinite(S), axis=1)]
        if len(complete) == 0:  # every member stopped early: the common finite prefix
            n = min(int(np.argmin(np.isfinite(row))) if not np.isfinite(row).all() else len(row) for row in S)
            complete = S[:, :n]
        data = complete if len(complete) > 1 else complete[0]
        blocks = {"n_blocks": 2} if data.ndim == 1 else {}
        try:
            g = analysis.green_kubo_viscosity(
                data, dts, rec.area, float(m), cutoff="auto", window_factor=window_factor, **blocks
            )
            rule = "auto"
        except ValueError:
            quarter = dts * max(1, data.shape[-1] // 4)
            g = analysis.green_kubo_viscosity(
                data, dts, rec.area, float(m), cutoff=quarter, **({"n_blocks": 2} if data.ndim == 1 else {})
            )
            rule = "quarter-record"
        eta.append(g.value)
        err.append(g.error)
        tc.append(g.cutoff_time)
        rules.append(rule)
        acfs.append(g.acf / g.acf[0])
    n_lag = min(len(acfs[0]), round(3 * max(tc) / dts) + 1)
    stride = max(1, n_lag // 300)
    lag = np.arange(n_lag)[::stride] * dts
    acf = np.array([a[:n_lag:stride] for a in acfs])
    params = {**rec.params, "window_factor": window_factor}
    return ViscosityResult(
        rec.motility, np.array(eta), np.array(err), np.array(tc), rules, lag, acf, params, rec.runs
    )

r"""Step-strain stress relaxation (the study's Fig. 2a–c); see :mod:`activevertex.protocols.rheology`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activevertex._checks import positive
from activevertex.analysis import (
    StressRelaxationFit,
    jackknife,
    log_binned,
    single_exponential_rms,
    stderr,
)
from activevertex.model import Model
from activevertex.protocols._base import STEP, Result, derive_seed, new_axes, old_keywords, ramp
from activevertex.protocols._registry import protocol
from activevertex.protocols._runner import rerun, run_members
from activevertex.protocols.shear import (
    GEOMETRIES,
    ShearApparatus,
    _members,
    _motilities,
    _steps,
    prepare_tissue,
)
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue

__all__ = ["FIT_MODELS", "StressRelaxation", "stress_relaxation"]


FIT_MODELS = ("two_phase", "biexponential", "stretched")


@dataclass(frozen=True, eq=False)
class StressRelaxation(Result):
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
        ax = new_axes(ax, (4.5, 3.5))
        m = self.motility
        if kind == "curves":
            # Log-binned for display (40 bins per record): the raw series is in ``stress``.
            t = self.time
            t0 = max(t[t > 0].min(), 1e-3 * t[-1])
            edges = np.concatenate([[-1.0], np.geomspace(t0, t[-1] * 1.0001, 41)])
            for i, c in enumerate(ramp(m.size)):
                norm = self.stress[i, 0] if normalized else 1.0
                tb, members = log_binned(t, np.asarray(self.member_stress[i]) / norm, edges)
                tb = np.maximum(tb, 0.5 * t0)
                y = members.mean(axis=0)
                ax.plot(tb, y, color=c, lw=1.2, label=f"M = {m[i]:g}")
                if members.shape[0] >= 2:
                    e = stderr(members)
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

    _SKIP = ("member_stress",)

def _record(sim: Simulation, rig: ShearApparatus, start: int, steps: np.ndarray) -> np.ndarray:
    """The stress at ``start + steps``. The engine holds the strain every step; Python only
    samples between chunks."""
    rec = np.empty(steps.size)
    for j, s in enumerate(steps):
        ahead = int(start + s) - sim.step
        if ahead > 0:
            sim.run_steps(ahead)
        rec[j] = rig.stress(sim)
    return rec


def _relaxation_member(*, i: int, k: int, m: float, tissue: Tissue, geometry: str, model: Model,
                       clamp_depth: float, bulk_fraction: float, age_time: float, dt: float, t1_length: float,
                       threads: int | None, signs: tuple[float, ...], strain: float, steps: np.ndarray, seed: int,
                       retries: int) -> tuple[np.ndarray, float, int]:
    """Member ``k`` of motility ``i`` of :func:`stress_relaxation` (a task: module level,
    picklable arguments): its stress curve, T1 rate and failures (the ``"rerun"`` policy);
    the seeds depend on ``(i, k)``, not on where it runs."""

    def one(noise_seed: int) -> tuple[np.ndarray, float]:
        rig = ShearApparatus(tissue, geometry, model, clamp_depth, bulk_fraction)
        aged = rig.aged(tissue, m, noise_seed, age_time, dt, t1_length, threads)
        out, t1c = [], 0
        for sgn in signs:
            sim = rig.simulation(aged, m, derive_seed(noise_seed, 3), dt, t1_length, threads)
            n0 = sim.t1_count
            out.append(sgn * _record(sim, rig, rig.impose_step(sim, sgn * strain), steps))
            t1c += sim.t1_count - n0
        return np.mean(out, axis=0), t1c / len(signs) / max(tissue.n_cells, 1) / (steps[-1] * dt)

    (curve, rate), failures = rerun(one, derive_seed(seed, 13, i, k), retries)
    return curve, rate, failures


@protocol(figure="fig2", policy="rerun")
def stress_relaxation(motility: Any = (0.001, 0.003, 0.01), *, strain: float = 0.1, duration: float = 300.0,
                      geometry: str = "lees_edwards", n_cells: int = 100, aspect: float | None = None,
                      members: Any = 2, model: Model | None = None, dt: float = STEP["shear"], t1_length: float = 0.04,
                      relax_time: float = 100.0, age_time: float = 50.0, split_time: float = 20.0,
                      n_samples: int = 100, interval: float = 1.0, antisymmetric: bool = True,
                      fit_model: str = "two_phase", late_window: float = 0.2,
                      clamp_depth: float = 1.0, bulk_fraction: float = 0.5, seed: int = 0,
                      threads: int | None = 1, retries: int = 2, tissues: Sequence[Tissue] | None = None,
                      workers: int | None = None, **deprecated: Any) -> StressRelaxation:
    r"""Step shear and relaxation of the bulk shear stress (the study's Fig. 2a–c).

    For each motility and member: a prepared tissue (:func:`prepare_tissue`, one per member,
    shared by the motilities) is aged at the motility for ``age_time`` (clamped layers held
    in the clamped geometry), sheared affinely by ``strain`` at :math:`t = 0` and held there
    by the engine every step (``set_shear(base=strain)``: a jump, see the module docstring);
    :math:`\sigma_{xy}` of the bulk is sampled at ``n_samples`` log-spaced times and every
    ``interval`` up to ``duration``. With ``antisymmetric`` each member is a ± pair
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
    :func:`activevertex.fit_stress_relaxation`; on noisy records the biexponential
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
    n_samples, interval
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
    workers : int, optional
        Worker processes for the members (one task per motility and member); the result does
        not depend on it.

    Returns
    -------
    StressRelaxation
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    if fit_model not in FIT_MODELS:
        raise ValueError(f"fit_model must be one of {FIT_MODELS}, got {fit_model!r}")
    strain = positive("strain", strain)
    duration = positive("duration", duration)
    age_time = positive("age_time", age_time, allow_zero=True)
    split_time = positive("split_time", split_time)
    if deprecated:
        interval = old_keywords(deprecated, {"sample_every": "interval"}, "stress_relaxation")["interval"]
    interval = positive("interval", interval)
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
        tissues = [prepare_tissue(geometry, n_cells, aspect=aspect, model=model, seed=derive_seed(seed, 11, k),
                                  relax_time=relax_time, dt=dt, t1_length=t1_length, threads=threads)
                   for k in range(max(nmem))]
    elif len(tissues) < max(nmem):
        raise ValueError(f"tissues: need at least max(members) = {max(nmem)} prepared tissues, got {len(tissues)}")

    grid = np.concatenate([[0.0], np.geomspace(dt, duration, n_samples), np.arange(0.0, duration, interval),
                           [duration]])
    steps = np.unique(np.round(grid / dt).astype(np.int64))
    steps = steps[steps <= _steps(duration, dt)]
    t = steps * dt
    signs = (1.0, -1.0) if antisymmetric else (1.0,)

    common = {"geometry": geometry, "model": model, "clamp_depth": clamp_depth, "bulk_fraction": bulk_fraction,
              "age_time": age_time, "dt": dt, "t1_length": t1_length, "threads": threads, "signs": signs,
              "strain": strain, "steps": steps, "seed": seed, "retries": retries}
    index = [(i, k) for i in range(mot.size) for k in range(nmem[i])]
    tasks = [dict(common, i=i, k=k, m=float(mot[i]), tissue=tissues[k]) for i, k in index]
    done = dict(zip(index, run_members(_relaxation_member, tasks, workers, "stress relaxation")))
    curves, t1 = [], []
    failures = 0
    for i in range(mot.size):
        member_curves, t1_m = [], []
        for k in range(nmem[i]):
            curve, rate, f = done[i, k]
            failures += f
            member_curves.append(curve)
            t1_m.append(rate)
        curves.append(np.array(member_curves))
        t1.append(float(np.mean(t1_m)))

    late = t >= t[-1] * (1.0 - late_window)
    rows = []
    for mc in curves:
        mean = mc.mean(axis=0)
        fit = StressRelaxationFit(t, mean, fit_model, split_time)
        n = mc.shape[0]
        if n >= 3 and fit.ok:
            loo = [StressRelaxationFit(t, np.delete(mc, j, axis=0).mean(axis=0), fit_model, split_time) for j in range(n)]
            slow_err = jackknife([f.tau_slow if f.ok else math.nan for f in loo], fit.tau_slow)
            res_err = jackknife([f.residual if f.ok else math.nan for f in loo], fit.residual)
            tau_err = jackknife([f.tau_e(t) for f in loo], fit.tau_e(t))
        else:
            slow_err, res_err, tau_err = fit.tau_slow_err, fit.residual_err, math.nan
        late_members = mc[:, late].mean(axis=1)
        late_err = float(stderr(late_members[:, None])[0])
        if math.isfinite(late_err):
            # The plateau cannot be known better than the late-time stress it is fitted to.
            res_err = max(res_err, late_err) if math.isfinite(res_err) else late_err
        rows.append({
            "tau_s": fit.tau_e(t), "tau_s_err": tau_err, "tau_slow": fit.tau_slow, "tau_slow_err": slow_err,
            "residual": fit.residual, "residual_err": res_err,
            "tau_fast": fit.tau_fast, "amp_fast": fit.amp_fast, "amp_slow": fit.amp_slow,
            "late": float(late_members.mean()), "late_err": late_err,
            "rms_single": single_exponential_rms(t, mean), "rms_fit": fit.rms, "curve": fit.curve,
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
        stress_err=np.array([stderr(c) for c in curves]),
        fit_curve=np.array([r["curve"] for r in rows]), tau_s=col("tau_s"), tau_s_err=col("tau_s_err"),
        tau_slow=col("tau_slow"), tau_slow_err=col("tau_slow_err"),
        residual_stress=col("residual"), residual_stress_err=col("residual_err"),
        tau_fast=col("tau_fast"), amp_fast=col("amp_fast"), amp_slow=col("amp_slow"),
        late_stress=col("late"), late_stress_err=col("late_err"), rms_single=col("rms_single"),
        rms_fit=col("rms_fit"), biphasic=np.array([r["biphasic"] for r in rows]), t1_rate=np.array(t1),
        fit_model=fit_model, geometry=geometry, members=tuple(nmem), params=params,
        member_stress=tuple(curves))

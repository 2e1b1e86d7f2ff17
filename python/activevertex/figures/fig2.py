"""The study's Fig. 2: shear rheology of the active vertex tissue (step strain, oscillatory shear).

Writes ``out/fig2.png`` (panels a–f) and ``out/fig2.json``:

* ``stress_relaxation``: ``motility[]``, ``tau_s[]``, ``residual_stress[]`` (+ ``_err``), the
  relaxation curves and the biphasic test (panels a–c);
* ``oscillatory``: ``motility[]``, ``omega[]``, ``storage[m][w]``, ``loss[m][w]`` (+ ``_err``),
  ``tan_delta``, ``omega_c[]``, ``tau_V[]`` (+ ``_err``), the lock-in and low-pass
  cross-checks and the linear-regime check (panels d–f);
* ``findings``: each of the study's Fig. 2 claims with the numbers that support or refute it.

Motilities. With the default mechanics (p0 = 3.7, β = 0.1) the tissue is a solid at
M ≲ 0.002 (stress plateaus, T1 rate < 0.01 per cell per unit time) and a fluid with
τ_s ≈ 7 at M = 0.01 (0.23 T1 per cell per unit time). The relaxation uses M = 0.001–0.01,
which spans solid to fluid; the oscillatory sweep uses M = 0.005–0.013, for which the
G′ = G″ crossover (τ_V ≈ 20–50) lies inside an affordable sweep (ω ≥ 0.01 in quick mode:
one period ≤ 630 time units); at M = 0.003 it is below ω ≈ 0.01 (τ_V ≳ 100), which only
the paper-scale run reaches. Its lowest frequency, ω = 0.003 (a period of 2100 time units),
costs a third of the sweep; it is run at every motility. Skipping it at M ≥ 0.008
(``min_omega=[0.003, 0.003, 0.01, 0.01]``, whose crossover is at ω ≈ 0.04) saves about 5
minutes of the full reproduction but weakens the low-frequency check there: G'' − G' is
+1.1σ / +1.2σ at ω = 0.01 against +3.0σ / +2.4σ at ω = 0.003.

Members at paper scale: 8 at M = 0.005, where the crossover sits between the sweep's lowest
frequencies and τ_V scatters most. With 4 there, τ_V(0.005) came out 123 ± 42, a high
fluctuation: the τ_V fit scattered beyond its error bars (χ²/dof = 6.2) and its slope was
−1.4 ± 0.9, not resolved. The same members plus 4 more (members are seeded by index, so the
first 4 are unchanged) give 61 ± 15 and a slope of −1.1 ± 0.4 (χ²/dof = 1.4). Two more
motilities (0.0065, 0.010; 6 members each) were also tried: 6 members at 0.010 gave τ_V =
53 ± 19, another 6 gave 22 ± 5, so 12 would be needed there; left out for their cost.

Quick-mode budget (about 2 minutes of one core). The ± pairs (antisymmetric) are kept: at
low frequency they remove the tissue's slowly ageing own stress, which otherwise dominates
the noise. Members grow with motility (the stress noise grows with M), as in the study. The
strain is imposed by the engine every step (``Simulation.set_shear``). Every verdict asks for
a result resolved at two standard errors (see :func:`findings`); where quick mode cannot
resolve a claim, the finding says NO with the numbers and the paper-scale ``FULL`` run
(about 40 minutes) is the place to settle it.
"""

from __future__ import annotations

import logging
import math
import os
import pathlib
import time
from typing import Any

import numpy as np

from activevertex import _files
from activevertex._json import jsonable
from activevertex._tasks import run_calls
from activevertex.analysis import log_binned
from activevertex.figures import finding, write_json
from activevertex.protocols import rheology as rh
from activevertex.protocols._base import ramp

log = logging.getLogger("activevertex.figures.fig2")

QUICK = {
    "relax": {"motility": [0.001, 0.003, 0.01], "strain": 0.1, "duration": 300.0, "members": [3, 3, 4],
               "n_cells": 100, "age_time": 50.0, "n_samples": 100},
    "osc": {"motility": [0.005, 0.008, 0.013], "omega": [0.01, 0.025, 0.06, 0.15], "strain_amplitude": 0.1,
             "members": [1, 2, 3], "n_cells": 100, "window": 200.0, "transient": 75.0, "age_time": 50.0,
             "linear_motility": [0.005], "linear_factor": 0.5},
}
FULL = {
    "relax": {"motility": [0.001, 0.002, 0.003, 0.005, 0.0075, 0.01], "strain": 0.1, "duration": 600.0, "members": 8,
               "n_cells": 100, "age_time": 200.0, "n_samples": 160},
    "osc": {"motility": [0.003, 0.005, 0.008, 0.013], "omega": [0.003, 0.01, 0.02, 0.05, 0.1, 0.3, 1.0],
             "strain_amplitude": 0.05, "members": [4, 8, 6, 8], "n_cells": 100, "window": 600.0, "transient": 150.0,
             "age_time": 200.0, "linear_motility": None, "linear_factor": 2.0},
}


def _log(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log(x)


def trend(x: Any, y: Any, err: Any = None, *, log_y: bool = True) -> dict[str, Any]:
    r"""Weighted least-squares slope of ``log y`` (or ``y``, if not ``log_y``) against ``log x``.

    Errors: ``err/y`` (or ``err``) per point; a point without a finite error gets the largest
    finite one (none at all: unweighted). The slope's error is the propagated one, scaled up by
    :math:`\sqrt{\chi^2/\mathrm{dof}}` when the points scatter more than their error bars (never
    down). Points whose ``y`` is not finite (or not > 0 with ``log_y``) are left out.

    ``last_minus_first_z`` (information only): the last point minus the first, in combined errors.

    ``falls``: the slope is negative by more than two of its errors, and no step between
    neighbouring points rises by more than two combined error bars (``significant_rise``).
    This is the test of "falls with x" on noisy data: it asks for a resolved trend, not for
    every neighbouring pair to be ordered (``strictly_decreasing`` is reported beside it).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    e = np.full_like(y, np.nan) if err is None else np.asarray(
        [np.nan if v is None else v for v in np.ravel(err)], dtype=float).reshape(y.shape)
    ok = np.isfinite(y) & ((y > 0) if log_y else True)
    out: dict[str, Any] = {"n": int(ok.sum()), "slope": math.nan, "slope_err": math.nan,
                           "strictly_decreasing": bool(np.all(np.isfinite(y)) and np.all(np.diff(y) < 0))}
    rises = [bool(y[i + 1] - y[i] > 2 * math.hypot(e[i] if math.isfinite(e[i]) else 0.0,
                                                   e[i + 1] if math.isfinite(e[i + 1]) else 0.0))
             for i in range(y.size - 1) if math.isfinite(y[i]) and math.isfinite(y[i + 1])]
    out["significant_rise"] = any(rises)
    fin = np.flatnonzero(ok)
    if fin.size >= 2:      # first against last point used, in combined errors (for information)
        i, j = fin[0], fin[-1]
        de = math.hypot(*(v if math.isfinite(v) else math.nan for v in (e[i], e[j])))
        out["last_minus_first_z"] = float((y[j] - y[i]) / de) if de > 0 else math.nan
    if ok.sum() < 2:
        out["falls"] = False
        return out
    X, Y = _log(x[ok]), (_log(y[ok]) if log_y else y[ok])
    s = (e[ok] / y[ok]) if log_y else e[ok]
    s = np.abs(s)
    if np.any(np.isfinite(s) & (s > 0)):
        s = np.where(np.isfinite(s) & (s > 0), s, np.nanmax(np.where(s > 0, s, np.nan)))
        wgt = 1.0 / s**2
    else:
        s, wgt = None, np.ones_like(X)
    A = np.stack([np.ones_like(X), X], axis=1)
    cov = np.linalg.inv(A.T @ (wgt[:, None] * A))
    coef = cov @ (A.T @ (wgt * Y))
    dof = X.size - 2
    chi2 = float(np.sum(wgt * (Y - A @ coef) ** 2))
    if s is None:
        scale = math.sqrt(chi2 / dof) if dof > 0 else math.nan
    else:
        scale = max(1.0, math.sqrt(chi2 / dof)) if dof > 0 else 1.0
    slope, slope_err = float(coef[1]), float(math.sqrt(cov[1, 1]) * scale)
    out.update(slope=slope, slope_err=slope_err, chi2=chi2, dof=dof,
               falls=bool(math.isfinite(slope_err) and slope < -2 * slope_err and not out["significant_rise"]))
    return out


def findings(sr: rh.StressRelaxation, osc: rh.OscillatoryShear) -> dict[str, Any]:
    """The study's Fig. 2 claims, each with the numbers behind the verdict.

    Every verdict asks for a result resolved at two standard errors. A claim that something
    "falls with" motility or frequency holds when :func:`trend` finds a log–log slope (residual
    stress: linear in y against log M, since it may be ≤ 0) below zero by more than two of its
    standard errors, with no neighbouring pair rising significantly; strict pairwise order is
    reported beside it (``strictly_decreasing``), but noisy ensemble numbers are not required
    to have it. "G'' > G' at low ω" (at each motility's lowest swept frequency; "G' > G'' at
    high ω" at the highest) holds when the difference
    exceeds two combined standard errors at every motility (``z``; the point estimates alone:
    ``point_estimates_hold``). The residual-stress verdict uses the late-time stress (see its
    ``measure``). Biphasic: :attr:`StressRelaxation.biphasic` at every motility.
    """
    # G'' − G' at the lowest frequency swept at each motility and G' − G'' at the highest, in
    # standard errors.
    rows = np.arange(osc.motility.size)
    low = np.argmax(np.isfinite(osc.storage), axis=1)
    g1_low, g2_low = osc.storage[rows, low], osc.loss[rows, low]
    e1_low, e2_low = osc.storage_err[rows, low], osc.loss_err[rows, low]
    z_low = (g2_low - g1_low) / np.hypot(e1_low, e2_low)
    z_high = (osc.storage[:, -1] - osc.loss[:, -1]) / np.hypot(osc.storage_err[:, -1], osc.loss_err[:, -1])
    td = osc.tan_delta
    with np.errstate(divide="ignore", invalid="ignore"):
        td_err = np.abs(td) * np.hypot(osc.storage_err / osc.storage, osc.loss_err / osc.loss)
    tau_s = trend(sr.motility, sr.tau_s, sr.tau_s_err)
    residual = trend(sr.motility, sr.residual_stress, sr.residual_stress_err, log_y=False)
    late = trend(sr.motility, sr.late_stress, sr.late_stress_err, log_y=False)
    tan = [trend(osc.omega, td[i], td_err[i]) for i in range(osc.motility.size)]
    tau_v = trend(osc.motility, osc.tau_V, osc.tau_V_err)
    return {
        "biphasic_relaxation": finding(
            np.all(sr.biphasic), "stress relaxation is biphasic: a fast elastic drop, then a slow decay", "2a",
            per_motility=[bool(b) for b in sr.biphasic], tau_fast=sr.tau_fast, amp_fast=sr.amp_fast,
            amp_slow=sr.amp_slow, tau_slow=sr.tau_slow, residual_stress=sr.residual_stress, tau_s=sr.tau_s,
            rms_single_exponential_over_fit=sr.rms_single / sr.rms_fit),
        "tau_s_falls_with_motility": finding(
            tau_s["falls"], "the stress-relaxation time τ_s falls with motility", "2b",
            motility=sr.motility, tau_s=sr.tau_s, tau_s_err=sr.tau_s_err, tau_slow=sr.tau_slow,
            tau_s_times_motility=sr.tau_s * sr.motility, trend_log_tau_s_vs_log_M=tau_s),
        "residual_stress_falls_with_motility": finding(
            late["falls"], "the residual (long-lived) stress falls with motility", "2c",
            measure="late_stress: the stress retained at the end of the record (mean over its last "
                    f"{sr.params['late_window']:.0%}, the study's inset); the fitted plateau residual_stress "
                    "extrapolates beyond the record and its trend is reported beside it",
            motility=sr.motility, late_stress=sr.late_stress, late_stress_err=sr.late_stress_err,
            residual_stress=sr.residual_stress, residual_stress_err=sr.residual_stress_err,
            trend_late_stress_vs_log_M=late, trend_residual_vs_log_M=residual),
        "loss_exceeds_storage_at_low_omega": finding(
            bool(np.all(z_low > 2)), "G'' > G' at low frequency (fluid-like)", "2d", omega=osc.omega[low],
            motility=osc.motility, storage=g1_low, loss=g2_low, storage_err=e1_low, loss_err=e2_low, z=z_low,
            point_estimates_hold=bool(np.all(z_low > 0)), test="G'' - G' > 2 standard errors at every motility"),
        "storage_exceeds_loss_at_high_omega": finding(
            bool(np.all(z_high > 2)), "G' > G'' at high frequency (solid-like)", "2d", omega=float(osc.omega[-1]),
            motility=osc.motility, storage=osc.storage[:, -1], loss=osc.loss[:, -1],
            storage_err=osc.storage_err[:, -1], loss_err=osc.loss_err[:, -1], z=z_high,
            point_estimates_hold=bool(np.all(z_high > 0)), test="G' - G'' > 2 standard errors at every motility"),
        "tan_delta_falls_with_omega": finding(
            all(t["falls"] for t in tan), "the loss tangent tan δ falls with frequency", "2e",
            motility=osc.motility, omega=osc.omega, tan_delta=td, tan_delta_err=td_err,
            per_motility=[bool(t["falls"]) for t in tan],
            strictly_decreasing=[bool(t["strictly_decreasing"]) for t in tan],
            trend_log_tan_delta_vs_log_omega=tan,
            fraction_of_decreasing_steps=float(np.mean(np.diff(td, axis=1) < 0))),
        "tau_V_falls_with_motility": finding(
            tau_v["falls"], "the viscoelastic crossover time τ_V falls with motility", "2f",
            motility=osc.motility, tau_V=osc.tau_V, tau_V_err=osc.tau_V_err,
            crossing_fraction=osc.crossing_fraction, trend_log_tau_V_vs_log_M=tau_v),
    }


def plot(sr: rh.StressRelaxation, osc: rh.OscillatoryShear, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    a = axes[0, 0]
    sr.plot(a, kind="curves")
    a.set_title("(a) stress relaxation after a step shear", fontsize=9)
    inset = a.inset_axes([0.55, 0.55, 0.42, 0.4])
    edges = np.linspace(0.3 * sr.time[-1], sr.time[-1] * 1.0001, 15)
    for i, c in enumerate(ramp(sr.motility.size)):
        tb, yb = log_binned(sr.time, sr.stress[i], edges)
        inset.plot(tb, yb, color=c, lw=0.9)
        inset.axhline(sr.residual_stress[i], color=c, lw=0.6, ls=":")
    inset.axhline(0, color="k", lw=0.4)
    inset.tick_params(labelsize=6)
    inset.set_title(r"long times: $\sigma_{xy}$ (dotted: plateau)", fontsize=6)
    sr.plot(axes[0, 1], kind="tau_s")
    axes[0, 1].set_title(r"(b) relaxation time $\tau_s$ ($\sigma_{xy}$ falls to $\sigma_{xy}(0)/e$)", fontsize=9)
    sr.plot(axes[0, 2], kind="residual")
    axes[0, 2].set_title("(c) residual stress", fontsize=9)
    osc.plot(axes[1, 0], kind="moduli")
    axes[1, 0].set_title(r"(d) $G'$, $G''$ (3×3 projection)", fontsize=9)
    osc.plot(axes[1, 1], kind="tan_delta")
    axes[1, 1].set_title(r"(e) loss tangent", fontsize=9)
    osc.plot(axes[1, 2], kind="tau_V")
    axes[1, 2].set_title(r"(f) crossover time $\tau_V = 1/\omega_c$", fontsize=9)
    fig.tight_layout()
    _files.save_figure(fig, path, dpi=130)
    plt.close(fig)




def run(out: pathlib.Path, quick: bool = True, *, seed: int = 0, workers: int | None = None,
        relax_geometry: str = "lees_edwards") -> dict[str, Any]:
    """Run the Fig. 2 protocols, write ``fig2.png`` and ``fig2.json``, return the JSON.

    ``relax_geometry``: the stress relaxation in a sheared periodic box (default) or, as in the
    study, a free rectangle with clamped outer layers (``"clamped"``). ``workers`` (default: one
    per core): with more than one, the relaxation runs in a process of its own beside the
    oscillatory sweep, whose members run on ``workers`` processes. The result does not depend
    on it.
    """
    cfg = QUICK if quick else FULL
    out = pathlib.Path(out)
    workers = (os.cpu_count() or 1) if workers is None else workers
    relax: dict[str, Any] = dict(cfg["relax"], geometry=relax_geometry, seed=seed)
    if relax_geometry == "clamped":
        relax.update(n_cells=2 * relax["n_cells"])      # the bulk is about a quarter of the cells
    t0 = time.perf_counter()
    (sr, t_relax), (osc, t_osc) = run_calls([(rh.stress_relaxation, relax),
                                             (rh.oscillatory_shear, dict(cfg["osc"], seed=seed, workers=workers))],
                                            workers, "fig2")
    log.info("fig2 stress relaxation %6.1f s, oscillatory %6.1f s, %6.1f s in all", t_relax, t_osc,
             time.perf_counter() - t0)
    result = jsonable({
        "stress_relaxation": sr.to_dict(),
        "oscillatory": osc.to_dict(),
        "findings": findings(sr, osc),
        "settings": {"quick": quick, "relax_geometry": relax_geometry, "seed": seed,
                     "workers": workers,
                     "wall_seconds": {"stress_relaxation": round(t_relax, 1), "oscillatory": round(t_osc, 1),
                                      "fig2": round(time.perf_counter() - t0, 1)}},
    })
    write_json(out / "fig2.json", result)
    plot(sr, osc, out / "fig2.png")
    if not all(math.isfinite(x) for x in osc.tau_V):
        log.info("fig2: some motility has no G' = G'' crossover inside the swept frequencies")
    return result

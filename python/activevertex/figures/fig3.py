"""The study's Fig. 3: the three timescales side by side (3b) and pulsed patterned forcing (3c,d).

Writes ``OUT/fig3.png`` and ``OUT/fig3.json`` with

* ``timescales``: ``motility[]``, ``tau_alpha[]``, ``tau_s[]``, ``tau_V[]`` on the motilities of
  the pulsed forcing. τ_α comes from this figure's unforced control runs (same mechanics and
  tissue as the forcing); τ_s and τ_V from ``OUT/fig2.json`` (the rheology protocols run on the
  same mechanics, the default :class:`activevertex.Model`), interpolated in log–log between the
  motilities fig2 measured (``null`` outside them or where fig2 found none). If ``fig2.json``
  is missing, Fig. 2 is run first.
* ``pulsed``: ``motility[]``, ``amplitude_vs_motility[]`` (permanent amplitude at wavelength
  ``Ly/4``), ``k0[]``, ``amplitude_vs_k0[]`` (at the highest motility), ``exponent`` (α in
  û ∝ k0^−α at the highest motility, with ``exponent_err``), ``linear_r2`` (û vs M), and the
  full result of :func:`activevertex.protocols.pulsed.pulsed_forcing`;
* ``rotation``: the bulk rotation of a free tissue (:func:`activevertex.protocols.pulsed.bulk_rotation`);
* ``theory``: ``exponent`` of the study's closed form (2) and of the closed form with substrate
  friction (:func:`activevertex.theory.drift_with_friction`);
* ``findings``.
"""

from __future__ import annotations

import json
import logging
import math
import os
import pathlib
import time
from typing import Any

import numpy as np

from activevertex import _files
from activevertex._json import jsonable
from activevertex.figures import finding, write_json
from activevertex.protocols import pulsed

log = logging.getLogger("activevertex.figures.fig3")


def _loglog_interp(x_new: np.ndarray, x: Any, y: Any) -> np.ndarray:
    """Interpolate y(x) in log–log at ``x_new``; NaN outside [min x, max x] or where y is unknown."""
    x, y = np.asarray(x, dtype=float), np.array([np.nan if v is None else v for v in y], dtype=float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    out = np.full(x_new.shape, np.nan)
    if ok.sum() == 0:
        return out
    xs, ys = x[ok], y[ok]
    order = np.argsort(xs)
    xs, ys = xs[order], ys[order]
    inside = (x_new >= xs[0] * (1 - 1e-9)) & (x_new <= xs[-1] * (1 + 1e-9)) & (x_new > 0)
    if xs.size == 1:
        out[inside] = ys[0]
    else:
        out[inside] = np.exp(np.interp(np.log(x_new[inside]), np.log(xs), np.log(ys)))
    return out


def _relaxation_viscosity(sr: dict[str, Any], motility: np.ndarray, window: float) -> np.ndarray:
    r"""Shear viscosity :math:`\eta_s = \int_0^{T} G(t)\,dt` from fig2's step-strain curves,
    :math:`G = \sigma_{xy}/\varepsilon`, over ``T = min(window, record)``; interpolated in M."""
    t = np.asarray(sr["time"], dtype=float)
    g = np.asarray([[np.nan if v is None else v for v in row] for row in sr["stress"]], dtype=float) / sr["strain"]
    keep = t <= window
    eta = [float(np.trapezoid(np.nan_to_num(gi[keep]), t[keep])) for gi in g]
    return _loglog_interp(motility, sr["motility"], eta)


def findings(pf: pulsed.PulsedForcing, rot: pulsed.BulkRotation, timescales: dict[str, Any]) -> dict[str, Any]:
    """The study's Fig. 3 claims, each with the numbers behind the verdict."""
    li, si = pf.long_index, pf.short_index
    hi = pf.motility.size - 1
    ts = {k: np.asarray([np.nan if v is None else v for v in timescales[k]], dtype=float)
          for k in ("tau_alpha", "tau_s", "tau_V")}
    both = np.isfinite(ts["tau_alpha"]) & np.isfinite(ts["tau_s"])
    ordering = bool(both.any() and np.all(ts["tau_alpha"][both] > ts["tau_s"][both]))
    margin = pf.amplitude[:, li] - 2 * np.nan_to_num(pf.control[:, li])
    return {
        "timescale_ordering": finding(
            ordering, "the structural time τ_α is the longest; τ_s and τ_V are shorter", "3b",
            motility=timescales["motility"], **{k: ts[k] for k in ts},
            note="τ_α is NaN where Q stays above 1/e over the record (longer than it)"),
        "long_wavelength_imprinted_at_high_motility": finding(
            pf.amplitude[hi, li] > 2 * pf.control[hi, li] and pf.amplitude[hi, li] >= pf.amplitude[0, li],
            "long-wavelength (Ly/4) forcing leaves a lasting deformation at high motility", "3c I-III",
            amplitude=pf.amplitude[:, li], control=pf.control[:, li], motility=pf.motility,
            above_twice_control=margin > 0),
        "short_wavelength_erased": finding(
            bool(np.all(pf.amplitude[:, si] < 0.25 * pf.amplitude[:, li])),
            "short-wavelength (Ly/16) forcing is erased at every motility", "3c IV-VI",
            amplitude_short=pf.amplitude[:, si], amplitude_long=pf.amplitude[:, li], control=pf.control[:, si]),
        "amplitude_grows_linearly_with_motility": finding(
            pf.linear_fit["slope"] > 0 and pf.linear_fit["r2"] >= 0.8, "û_n grows linearly with motility", "3d I",
            motility=pf.motility, amplitude=pf.amplitude[:, li], **{f"fit_{k}": v for k, v in pf.linear_fit.items()}),
        "power_law_in_k0": finding(
            bool(np.all(pf.exponent > 0)), "û falls as a power of k0 (study: α ≈ 1.34 simulated, 2 in theory)",
            "3d II", k0=pf.k0, exponent=pf.exponent, exponent_err=pf.exponent_err,
            exponent_at_highest_motility=pf.exponent[-1], within_2_sigma_of_1_34=bool(
                abs(pf.exponent[-1] - 1.34) <= 2 * pf.exponent_err[-1]),
            theory_frictionless=pf.theory_exponent, theory_with_friction=pf.theory_exponent_friction),
        "bulk_rotation_at_low_motility": finding(
            rot.final[0] > 0 and rot.final[0] > rot.final[-1],
            "at low motility the asymmetric forcing drives a bulk rotation of the tissue", "3c I",
            motility=rot.motility, rotation_deg=np.degrees(rot.angle[:, rot.n_forced]),
            rotation_control_deg=np.degrees(rot.angle_control[:, rot.n_forced]),
            rigid_body_deg=np.degrees(rot.n_forced * rot.rigid_angle_per_cycle),
            note="rigid_body_deg: what a rigid tissue would turn by against the vertex friction"),
    }


def _plot(pf: pulsed.PulsedForcing, rot: pulsed.BulkRotation, ts: dict[str, Any], path: pathlib.Path,
          scale: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 9), layout="constrained")
    top, mid, bottom = fig.subfigures(3, 1, height_ratios=[1, 1.1, 1])  # type: ignore[misc]  # an array of 3
    a = top.subplots(1, 3)
    m = np.asarray(ts["motility"], dtype=float)
    for key, label, mk in (("tau_alpha", r"$\tau_\alpha$ (control runs)", "o"),
                           ("tau_s", r"$\tau_s$ (fig2)", "s"), ("tau_V", r"$\tau_V$ (fig2)", "^")):
        y = np.array([np.nan if v is None else v for v in ts[key]], dtype=float)
        a[0].plot(m, y, mk + "-", label=label)
    a[0].axhline(pf.params["tau_on"], color="0.5", ls=":", lw=0.8, label=r"$\tau_{on}$")
    a[0].axhline(pf.params["tau_off"], color="0.5", ls="--", lw=0.8, label=r"$\tau_{off}$")
    a[0].set_xscale("log")
    a[0].set_yscale("log")
    a[0].set_xlabel("motility M")
    a[0].set_ylabel("time")
    a[0].legend(fontsize=6)
    a[0].set_title("b  timescales", loc="left", fontsize=9)
    pf.plot(a[1], kind="cycles")
    a[1].set_title(r"$\hat u_n$ over the cycles (line: forcing stops)", loc="left", fontsize=9)
    rot.plot(a[2])
    a[2].set_title("bulk rotation of a free tissue", loc="left", fontsize=9)
    pf.plot_snapshots(mid)
    mid.suptitle("c  cells coloured by their x-displacement at the end; per motility: long, then short wavelength",
                 fontsize=9)
    b = bottom.subplots(1, 2)
    pf.plot(b[0], kind="motility")
    b[0].set_title(r"d I  permanent $\hat u$ vs motility", loc="left", fontsize=9)
    pf.plot(b[1], kind="k0")
    b[1].set_title(r"d II  permanent $\hat u$ vs $k_0$", loc="left", fontsize=9)
    fig.suptitle(f"Fig. 3 ({scale})", fontsize=11)
    _files.save_figure(fig, path, dpi=120)
    plt.close(fig)


def run(out: pathlib.Path, quick: bool = True, *, seed: int = 0, workers: int | None = None) -> dict[str, Any]:
    """Run the pulsed forcing (and Fig. 2 first if ``out/fig2.json`` is missing); write
    ``fig3.png`` and ``fig3.json``; return the JSON."""
    scale = "quick" if quick else "paper"
    out = pathlib.Path(out)
    workers = os.cpu_count() if workers is None else workers
    fig2_path = out / "fig2.json"
    if not fig2_path.exists():
        log.info("fig3 needs fig2.json for τ_s and τ_V: running Fig. 2 first")
        from activevertex.figures import fig2

        fig2.run(out, quick, seed=seed, workers=workers)
    fig2_json = json.loads(fig2_path.read_text())
    t0 = time.perf_counter()
    cfg = pulsed.PULSED_SETTINGS[scale]
    mot = np.sort(np.asarray(cfg["motility"], dtype=float))
    window = cfg["cycles"] * (pulsed.TAU_ON + pulsed.TAU_OFF)  # the time the forcing acts
    viscosity = _relaxation_viscosity(fig2_json["stress_relaxation"], mot, window=window)
    pf = pulsed.pulsed_forcing(scale, seed=seed, workers=workers, viscosity=viscosity)
    t1 = time.perf_counter()
    log.info("fig3 pulsed forcing %6.1f s", t1 - t0)
    rot = pulsed.bulk_rotation((float(mot[0]), float(mot[-1])), seed=seed, workers=workers,
                               n_cells=256 if quick else 1024, cycles=cfg["cycles"])
    t2 = time.perf_counter()
    log.info("fig3 bulk rotation  %6.1f s", t2 - t1)
    sr, osc = fig2_json["stress_relaxation"], fig2_json["oscillatory"]
    timescales = {"motility": mot, "tau_alpha": pf.tau_alpha,
                  "tau_s": _loglog_interp(mot, sr["motility"], sr["tau_s"]),
                  "tau_V": _loglog_interp(mot, osc["motility"], osc["tau_V"]),
                  "source": {"tau_alpha": "fig3 control runs", "tau_s": "fig2.json (interpolated)",
                             "tau_V": "fig2.json (interpolated)"},
                  "measured": {"tau_s": {"motility": sr["motility"], "tau_s": sr["tau_s"]},
                               "tau_V": {"motility": osc["motility"], "tau_V": osc["tau_V"]}}}
    li = pf.long_index
    result = jsonable({
        "timescales": timescales,
        "pulsed": {"motility": pf.motility, "amplitude_vs_motility": pf.amplitude[:, li],
                   "amplitude_vs_motility_err": pf.amplitude_err[:, li], "k0": pf.k0,
                   "amplitude_vs_k0": pf.amplitude[-1], "amplitude_vs_k0_err": pf.amplitude_err[-1],
                   "exponent": pf.exponent[-1], "exponent_err": pf.exponent_err[-1],
                   "linear_r2": pf.linear_fit["r2"], "details": pf.to_dict()},
        "rotation": rot.to_dict(),
        "theory": {"exponent": pf.theory_exponent, "exponent_with_friction": pf.theory_exponent_friction,
                   "viscosity_from_fig2": viscosity, "viscosity_fitted": pf.viscosity_fit},
        "findings": findings(pf, rot, timescales),
        "settings": {"scale": scale, "seed": seed, "workers": workers,
                     "wall_seconds": {"pulsed": round(t1 - t0, 1), "rotation": round(t2 - t1, 1)}},
    })
    write_json(out / "fig3.json", result)
    _plot(pf, rot, timescales, out / "fig3.png", scale)
    if not math.isfinite(pf.exponent[-1]):
        log.info("fig3: no power law fitted at the highest motility (amplitudes not positive)")
    return result

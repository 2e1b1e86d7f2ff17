"""The study's Fig. 4d: motility hotspots on a compressed sheet (limb-bud initiation).

Writes ``out/fig4.png`` (snapshots of the hotspot run at start, middle and end and the
control's final state, cells coloured by motility / its maximum as in the study's Fig. 4d
I–III; protrusion amplitude vs time, hotspots against control; final height profiles with the
detected peaks) and ``out/fig4.json``:

* ``limb``: ``protrusion_hotspots``, ``protrusion_control``, ``n_protrusions`` (+ ``_err``
  over ensemble members), ``n_protrusions_control``, hotspot positions, the amplitude time
  series, final profiles, the prominence threshold, parameters, run logs and wall time;
* ``findings``: the study's Fig. 4d claims, each ``{"holds", "study", "figure", ...numbers}``.

The protocol and its parameter choices are documented in :mod:`activevertex.protocols.limb`.
"""

from __future__ import annotations

import math
import pathlib
import time
from typing import Any

import numpy as np

from activevertex import _files
from activevertex._json import jsonable
from activevertex.figures import finding, write_json
from activevertex.protocols import limb

#: Protocol settings per mode (the rest are the protocol's defaults).
QUICK: dict[str, Any] = {"scale": "quick", "members": 2}
FULL: dict[str, Any] = {"scale": "paper", "members": 3}


def findings(r: limb.LimbBudResult) -> dict[str, Any]:
    """The study's Fig. 4d claims with the numbers behind each verdict.

    "Clearly above control": the hotspot amplitude exceeds the control's by more than twice
    the combined standard error (members) and by at least the detector's prominence threshold
    (a single member has no error bar, so only the threshold applies)."""
    n_h = len(r.hotspot_x)
    diff = r.protrusion_hotspots - r.protrusion_control_mean
    err = math.hypot(np.nan_to_num(r.protrusion_hotspots_err), np.nan_to_num(r.protrusion_control_mean_err))
    threshold = float(np.mean(r.prominence)) if r.prominence else math.nan
    clearly = bool(np.isfinite(diff) and diff > 2 * err and diff >= threshold)
    growth = r.amplitude_t[-1] - r.amplitude_t[len(r.amplitude_t) // 2] if len(r.amplitude_t) > 2 else math.nan
    return {
        "protrusions_at_hotspots": finding(
            round(r.n_protrusions) == n_h and r.n_at_hotspots >= n_h - 0.5 and clearly,
            "four localized motility hotspots trigger protrusive outgrowths (one per hotspot)",
            "4d",
            n_protrusions=r.n_protrusions, n_protrusions_err=r.n_protrusions_err,
            n_at_hotspots=r.n_at_hotspots, n_hotspots=n_h,
            protrusion_hotspots=r.protrusion_hotspots, protrusion_hotspots_err=r.protrusion_hotspots_err,
            protrusion_control=r.protrusion_control_mean, protrusion_control_err=r.protrusion_control_mean_err,
            difference=diff, difference_err=err, prominence_threshold=threshold),
        "no_protrusions_without_hotspots": finding(
            r.n_protrusions_control < 0.5,
            "without hotspots the compressed sheet forms no outgrowths",
            "4d",
            n_protrusions_control=r.n_protrusions_control, n_protrusions_control_err=r.n_protrusions_control_err,
            protrusion_control=r.protrusion_control_mean, prominence_threshold=threshold),
        "outgrowths_grow": finding(
            np.isfinite(growth) and growth > 0 and clearly,
            "the outgrowths grow further over time (II → III)",
            "4d",
            amplitude_middle=r.amplitude_t[len(r.amplitude_t) // 2], amplitude_end=r.amplitude_t[-1],
            growth=growth),
    }


def plot(r: limb.LimbBudResult, path: pathlib.Path) -> None:
    """Write the figure: snapshots (top four rows), amplitude vs time and profiles (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    fig = plt.figure(figsize=(11, 10))
    gs = fig.add_gridspec(5, 2, height_ratios=[1, 1, 1, 1, 1.4], hspace=0.4, wspace=0.25,
                          left=0.07, right=0.88, top=0.96, bottom=0.06)
    norm = Normalize(0.0, 1.0)
    labels = ["I", "II", "III"]
    pc = None
    names = [f"{labels[i]}: hotspots, t = {s.time:g}" for i, s in enumerate(r.snapshots[:-1])]
    names.append(f"control (no hotspots), t = {r.snapshots[-1].time:g}")
    for i, name in enumerate(names):
        ax = fig.add_subplot(gs[i, :])
        pc = r.draw_snapshot(ax, i, norm=norm)
        if i < len(names) - 1:
            ax.plot(r.hotspot_x, r.hotspot_y, "k+", ms=6)
        ax.set_title(name, fontsize=9, loc="left")
        ax.set_yticks([])
        ax.set_xticks([])
    if pc is not None:
        cax = fig.add_axes((0.9, 0.45, 0.015, 0.45))
        fig.colorbar(pc, cax=cax, label="motility / max (max = posterior PSM)")
    ax = fig.add_subplot(gs[4, 0])
    r.plot(ax=ax)
    ax.set_title("protrusion amplitude at the hotspot positions", fontsize=9)
    ax = fig.add_subplot(gs[4, 1])
    ax.plot(r.x, r.final_profile, color="tab:red", label="hotspots (member 1)")
    ax.plot(r.x, r.final_profile_control, color="tab:blue", label="control (member 1)")
    for xp in r.peaks_first:
        ax.axvline(xp, color="tab:red", ls=":", lw=1)
    for xp in r.peaks_first_control:
        ax.axvline(xp, color="tab:blue", ls=":", lw=1)
    for xh in r.hotspot_x:
        ax.plot([xh], [np.nanmax(r.final_profile)], "kv", ms=5)
    ax.set_xlabel("x")
    ax.set_ylabel("free-edge height h(x), final")
    ax.set_title(f"final smoothed profiles; peaks (dotted, prominence > {np.mean(r.prominence):.2f} "
                 "after quadratic detrend); ▼ hotspots", fontsize=8)
    ax.legend(fontsize=8)
    _files.save_figure(fig, path, dpi=110)
    plt.close(fig)


def run(out: pathlib.Path, quick: bool = True, *, seed: int = 0, workers: int | None = None) -> dict[str, Any]:
    """Run the limb-bud protocol, write ``fig4.png`` and ``fig4.json``, return the JSON.

    Quick: two members (hotspots + control each); full: the paper scale with three members
    (seeds ``seed, seed+1, seed+2``). ``workers`` is unused (the runs are serial, one thread)."""
    cfg = QUICK if quick else FULL
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    seeds = [int(seed) + k for k in range(cfg["members"])]
    r = limb.limb_bud(cfg["scale"], members=cfg["members"], seed=int(seed))
    wall = time.perf_counter() - t0
    d = r.to_dict()
    limb_json = {
        "protrusion_hotspots": r.protrusion_hotspots,
        "protrusion_hotspots_err": r.protrusion_hotspots_err,
        "protrusion_control": r.protrusion_control_mean,
        "protrusion_control_err": r.protrusion_control_mean_err,
        "n_protrusions": r.n_protrusions,
        "n_protrusions_err": r.n_protrusions_err,
        "n_protrusions_control": r.n_protrusions_control,
        "n_protrusions_control_err": r.n_protrusions_control_err,
        "n_at_hotspots": r.n_at_hotspots,
        "protrusion_per_hotspot": r.protrusion,
        "protrusion_per_hotspot_control": r.protrusion_control,
        "hotspot_x": r.hotspot_x,
        "hotspot_y": r.hotspot_y,
        "time": r.time,
        "amplitude_vs_time": r.amplitude_t,
        "amplitude_vs_time_err": r.amplitude_t_err,
        "amplitude_vs_time_control": r.amplitude_t_control,
        "amplitude_vs_time_control_err": r.amplitude_t_control_err,
        "x": r.x,
        "final_profile": r.final_profile,
        "final_profile_control": r.final_profile_control,
        "peaks": r.peaks_first,
        "peaks_control": r.peaks_first_control,
        "prominence": r.prominence,
        "roughness_control": r.roughness_control,
        "cell_shapes": r.cell_shapes,
        "params": d["params"],
        "runs": d["runs"],
        "wall_seconds": round(wall, 1),
    }
    result = jsonable({
        "limb": limb_json,
        "findings": findings(r),
        "settings": {"quick": quick, "seed": seed, "seeds": seeds, "wall_seconds": round(wall, 1)},
    })
    write_json(out / "fig4.json", result)
    plot(r, out / "fig4.png")
    return result

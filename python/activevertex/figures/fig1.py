"""The study's Fig. 1 (explants: bulging, rounding, overlap, Green-Kubo) and its T1-count figure.

Writes ``OUT/fig1.png`` (panels b, d, e, f, g and the T1 counts), ``OUT/fig1.json`` (the keys
of the whole-study report plus ``findings``) and ``OUT/fig1_details.json`` (every time series,
the parameters and a log of every run: rewinds after unresolvable folds, cells lost, T1/T2
counts). Parameter choices are documented in :mod:`activevertex.protocols.explant`.
"""

from __future__ import annotations

import json
import logging
import os
import pathlib
import time
from typing import Any

import numpy as np

from activevertex import _files
from activevertex._json import jsonable
from activevertex._tasks import run_calls
from activevertex.figures import finding, write_json
from activevertex.protocols import explant

log = logging.getLogger("activevertex.figures.fig1")


def _decreasing(y: Any, unreached_is_longest: bool = False) -> bool:
    """Strictly decreasing; with ``unreached_is_longest`` a missing value (a time not reached
    within the record) counts as longer than any measured one."""
    y = np.array([np.nan if v is None else v for v in np.atleast_1d(y)], dtype=float)
    if unreached_is_longest:
        y = np.where(np.isfinite(y), y, np.inf)
        return bool(y.size > 1 and np.isfinite(y[-1])
                    and all(b < a or (a == b == np.inf) for a, b in zip(y[:-1], y[1:])))
    return bool(y.size > 1 and np.all(np.isfinite(y)) and np.all(np.diff(y) < 0))


def findings(bulge, rnd, ov, gk, t1) -> dict[str, Any]:
    """The study's Fig. 1 claims, each with the numbers behind the verdict."""
    t09 = np.array([np.nan if v is None else v for v in rnd.time_to_0_9], dtype=float)
    final = np.asarray(rnd.circularity)[:, -1]
    faster = _decreasing(t09, unreached_is_longest=True)  # not reached: slower than any that did
    return {
        "explant_shortens": finding(bulge.length_ratio < 1, "the explant shortens (tissue length decreases)", "1a,b",
                                    length_ratio=bulge.length_ratio, length_ratio_err=bulge.length_ratio_err),
        "pear_shape": finding(bulge.width_ratio - 1 > 2 * np.nan_to_num(bulge.width_ratio_err, nan=np.inf),
                              "pear shape: the posterior (motile) end rounds and widens, the anterior stays "
                              "elongated", "1a,b", note="holds if the width ratio exceeds 1 by two standard errors",
                              width_ratio=bulge.width_ratio, width_ratio_err=bulge.width_ratio_err),
        "rounding_faster_with_motility": finding(faster, "rounding is faster at higher motility", "1c-e",
                                                 motility=rnd.motility, time_to_0_9=rnd.time_to_0_9),
        "most_motile_becomes_round": finding(final[-1] >= 0.9, "the most motile (posterior) explant becomes round",
                                             "1c-e", final_circularity=final),
        "tau_alpha_falls_with_motility": finding(_decreasing(ov.tau_alpha, unreached_is_longest=True),
                                                 "τ_α decreases from anterior to posterior (with motility)", "1f,g",
                                                 motility=ov.motility, tau_alpha=ov.tau_alpha,
                                                 note="a missing τ_α is longer than the record"),
        "viscosity_falls_with_motility": finding(_decreasing(gk.viscosity), "the Green-Kubo viscosity decreases "
                                                 "with motility", "1g", motility=gk.motility, viscosity=gk.viscosity),
        "t1_rise_with_motility": finding(bool(np.all(np.diff(np.asarray(t1.count_final, dtype=float)) > 0)),
                                         "more T1 transitions at higher motility", "S (T1)", motility=t1.motility,
                                         count_final=t1.count_final),
    }


def _plot(bulge, rnd, ov, gk, t1, path: pathlib.Path, scale: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 12), layout="constrained")
    axs = fig.subplot_mosaic([["b", "d"], ["e", "f"], ["g", "t1"]])
    bulge.plot(axs["b"])
    rnd.plot_snapshots(axs["d"])
    rnd.plot(axs["e"])
    ov.plot(axs["f"])
    ov.plot_tau(axs["g"], color="k", label=r"$\tau_\alpha$")
    axs["g"].set_yscale("log")
    axs["g"].set_xscale("log")
    twin = axs["g"].twinx()
    gk.plot(twin, label=r"$\eta_{GK}$")
    twin.set_yscale("log")
    (h1, l1), (h2, l2) = axs["g"].get_legend_handles_labels(), twin.get_legend_handles_labels()
    axs["g"].legend(h1 + h2, l1 + l2, fontsize=8)
    t1.plot(axs["t1"])
    for key, title in [("b", "b  bulging in a motility gradient"), ("d", "d  explants from three regions"),
                       ("e", "e  circularity"), ("f", "f  overlap function"),
                       ("g", r"g  $\tau_\alpha$ and $\eta_{GK}$ vs motility"), ("t1", "S  cumulative T1 count")]:
        sub = axs[key].get_title()
        axs[key].set_title("")
        axs[key].set_title(title + (f"\n{sub}" if sub else ""), loc="left", fontsize=9)
    fig.suptitle(f"Fig. 1 ({scale})", fontsize=11)
    _files.save_figure(fig, path, dpi=130)
    plt.close(fig)


def run(out: pathlib.Path, quick: bool = True, *, seed: int = 0, workers: int | None = None) -> dict[str, Any]:
    """Run the Fig. 1 protocols (quick or study scale), write the figure and JSON, return the JSON.

    ``seed``: the protocols' base seed (their members' seeds are derived from it; 0 gives the
    documented runs). ``workers`` (default: one per core): with more than one, the bulging,
    rounding and bulk protocols run side by side in worker processes; the result does not
    depend on it.
    """
    scale = "quick" if quick else "paper"
    out = pathlib.Path(out)
    workers = (os.cpu_count() or 1) if workers is None else workers
    wall: dict[str, float] = {}

    def timed(name, f, *args, **kw):
        t0 = time.perf_counter()
        r = f(*args, **kw)
        wall[name] = round(time.perf_counter() - t0, 1)
        log.info("fig1 %-11s %6.1f s", name, wall[name])
        return r

    names = ("bulging", "rounding", "bulk")
    common = {"scale": scale, "threads": 1, "seed": int(seed)}
    done = run_calls([(explant.bulging, common), (explant.rounding, common), (explant.record_bulk, common)],
                     workers, "fig1")
    (bulge, _), (rnd, _), (bulk, _) = done
    for name, (_, seconds) in zip(names, done):
        wall[name] = round(seconds, 1)
        log.info("fig1 %-11s %6.1f s", name, seconds)
    t1 = explant.t1_counts(rounding_result=rnd)
    ov = timed("overlap", explant.overlap, recording=bulk)
    gk = timed("green_kubo", explant.green_kubo, recording=bulk)

    runs = bulge.runs + rnd.runs + ov.runs
    result = {
        "bulging": {"length_ratio": bulge.length_ratio, "length_ratio_err": bulge.length_ratio_err,
                    "width_ratio": bulge.width_ratio, "width_ratio_err": bulge.width_ratio_err},
        "rounding": {"motility": rnd.motility, "time": rnd.time, "circularity": rnd.circularity,
                     "circularity_err": rnd.circularity_err, "time_to_0.9": rnd.time_to_0_9,
                     "time_to_0.9_err": rnd.time_to_0_9_err},
        "overlap": {"motility": ov.motility, "tau_alpha": ov.tau_alpha, "tau_alpha_err": ov.tau_alpha_err},
        "green_kubo": {"motility": gk.motility, "viscosity": gk.viscosity, "viscosity_err": gk.viscosity_err},
        "t1": {"motility": t1.motility, "count_final": t1.count_final, "count_final_err": t1.count_final_err},
        "findings": findings(bulge, rnd, ov, gk, t1),
        "settings": {"scale": scale, "seed": int(seed), "wall_seconds": wall,
                     "rewinds": sum(r["rewinds"] for r in runs),
                     "stopped_early": sum(r["stopped_at"] is not None for r in runs)},
    }
    write_json(out / "fig1.json", result)
    details = {"scale": scale, "bulging": bulge.to_dict(), "rounding": rnd.to_dict(), "overlap": ov.to_dict(),
               "green_kubo": gk.to_dict(), "t1": t1.to_dict()}
    _files.write_text(out / "fig1_details.json", json.dumps(jsonable(details)))
    _plot(bulge, rnd, ov, gk, t1, out / "fig1.png", scale)
    return jsonable(result)

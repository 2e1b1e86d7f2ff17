"""Time-step study of the study's observables: the largest dt each protocol's results allow.

Each protocol runs at reduced size with a fixed ensemble at dt = 2.5e-3 × (1, 2, 4, 8, 16)
(``--factors``), the same seeds at each dt, with the package's defaults otherwise (the T1
crossing detector on). Observables, each with its ensemble standard error:

* ``relaxation``: τ_s and the late stress of a step strain (100-cell Lees–Edwards box, M = 0.005
  and 0.01, 6 members);
* ``oscillatory``: G′ and G″ at the quick sweep's ends, ω = 0.01 and 0.3 (M = 0.01, 8 members);
* ``bulk``: τ_α (overlap function) and η_GK (Green–Kubo) of the explant mechanics' periodic box
  (48 cells, M = 0.01 and 0.03, 6 members);
* ``rounding``: the time to circularity 0.9 (40-cell explants, M = 0.005 and 0.02);
* ``bulging``: the final width and length ratios of the gradient explant (60 cells);
* ``pulsed``: the permanent amplitude û at L_y/4 and L_y/16 (256 cells, M = 0.01, 4 members);
* ``limb``: the protrusion amplitude at the hotspots, minus the control's (4 members).

For each observable a weighted straight line ``y = a + b dt`` is fitted to the steps from the
study's up to each larger one; a step is *allowed* when the slope of the fit up to it is
consistent with zero at 2σ (``|b| < 2 σ_b``) for it and every smaller step: no bias resolved
at this ensemble size. The standard error of a few members is itself uncertain by 50–70 %, so
each step's error in the fit is at least the median of the observable's errors over the steps
(a step whose members happen to agree must not outweigh the others). The raw
and net T1 rates against their dt → 0 reference are the job of ``benchmarks/t1_reference.py``.
Writes ``OUT/protocol_dt.json`` (``benchmarks/tables.py`` renders its table) and
``OUT/protocol_dt.png`` (each observable over its mean over the steps, against dt).

    python benchmarks/protocol_dt.py --out out/protocol_dt
    python benchmarks/protocol_dt.py --cases relaxation rounding --factors 1 4 --out out/protocol_dt_part
    python benchmarks/protocol_dt.py --cases oscillatory --factors 1 2 --seed 100 \
        --with out/protocol_dt/protocol_dt.json --out out/protocol_dt_more   # more members, pooled

``--seed`` gives every case other members (several seeds: one run of each case and step per
seed); ``--with`` adds an earlier run's rows, and rows of the same protocol and step from
several seeds are pooled (their means averaged; with three or more seeds the error is at least
the standard error of the seeds' means).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from activevertex.protocols import bulk, explant, limb, oscillatory, pulsed, relaxation

STUDY_DT = 2.5e-3
Obs = dict[str, tuple[float, float]]


def _pair(v: Any, e: Any) -> tuple[float, float]:
    v, e = float(v), float(e)
    return v, (e if math.isfinite(e) else float("nan"))


def _relaxation(dt: float, seed: int = 0) -> Obs:
    r = relaxation.stress_relaxation(motility=(0.005, 0.01), strain=0.1, duration=300.0, members=6, n_cells=100,
                                     age_time=100.0, dt=dt, seed=seed)
    out: Obs = {}
    for i, m in enumerate(r.motility):
        out[f"τ_s (M = {m:g})"] = _pair(r.tau_s[i], r.tau_s_err[i])
        out[f"late stress (M = {m:g})"] = _pair(r.late_stress[i], r.late_stress_err[i])
    return out


def _oscillatory(dt: float, seed: int = 0) -> Obs:
    r = oscillatory.oscillatory_shear(motility=(0.01,), omega=(0.01, 0.3), members=8, n_cells=100, age_time=100.0,
                                      dt=dt, seed=seed)
    out: Obs = {}
    for k, w in enumerate(r.omega):
        out[f"G′ (ω = {w:.2g})"] = _pair(r.storage[0][k], r.storage_err[0][k])
        out[f"G″ (ω = {w:.2g})"] = _pair(r.loss[0][k], r.loss_err[0][k])
    return out


def _bulk(dt: float, seed: int = 0) -> Obs:
    rec = bulk.record_bulk("quick", motilities=(0.01, 0.03), members=6, dt=dt, seed=seed)
    ov, gk = bulk.overlap(recording=rec), bulk.green_kubo(recording=rec)
    out: Obs = {}
    for i, m in enumerate(ov.motility):
        out[f"τ_α (M = {m:g})"] = _pair(ov.tau_alpha[i], ov.tau_alpha_err[i])
        out[f"η_GK (M = {m:g})"] = _pair(gk.viscosity[i], gk.viscosity_err[i])
    return out


def _rounding(dt: float, seed: int = 0) -> Obs:
    r = explant.rounding("quick", motilities=(0.005, 0.02), dt=dt, seed=seed)
    return {f"rounding time (M = {m:g})": _pair(t, e) for m, t, e in zip(r.motility, r.time_to_0_9, r.time_to_0_9_err)}


def _bulging(dt: float, seed: int = 0) -> Obs:
    r = explant.bulging("quick", dt=dt, seed=seed)
    return {"width ratio": _pair(r.width_ratio, r.width_ratio_err),
            "length ratio": _pair(r.length_ratio, r.length_ratio_err)}


def _pulsed(dt: float, seed: int = 0) -> Obs:
    r = pulsed.pulsed_forcing("quick", motility=(0.01,), modes=(4, 16), members=4, dt=dt, seed=seed)
    modes = list(r.modes)
    return {f"û at L_y/{n}": _pair(r.amplitude[0, modes.index(n)], r.amplitude_err[0, modes.index(n)])
            for n in (4, 16)}


def _limb(dt: float, seed: int = 0) -> Obs:
    r = limb.limb_bud("quick", members=4, dt=dt, seed=seed)
    return {"protrusion at hotspots − control": _pair(r.protrusion_hotspots - r.protrusion_control_mean,
                                                     math.hypot(r.protrusion_hotspots_err, r.protrusion_control_mean_err))}


CASES: dict[str, Callable[[float, int], Obs]] = {
    "relaxation": _relaxation, "oscillatory": _oscillatory, "bulk": _bulk, "rounding": _rounding,
    "bulging": _bulging, "pulsed": _pulsed, "limb": _limb,
}


def run_case(case: str, dt: float, seed: int = 0) -> dict[str, Any]:
    t0 = time.perf_counter()
    obs = CASES[case](dt, seed)
    return {"case": case, "dt": dt, "seed": seed, "seconds": round(time.perf_counter() - t0, 1),
            "observables": {k: list(v) for k, v in obs.items()}}


def slope_test(dts: np.ndarray, y: np.ndarray, e: np.ndarray) -> dict[str, float]:
    """Weighted straight line ``y = a + b dt``: ``b``, ``σ_b`` and ``z = b / σ_b`` (two points:
    the difference over the combined error)."""
    w = 1.0 / e**2
    x0 = np.sum(w * dts) / np.sum(w)
    sxx = np.sum(w * (dts - x0) ** 2)
    b = float(np.sum(w * (dts - x0) * y) / sxx)
    sb = float(1.0 / np.sqrt(sxx))
    a = float(np.sum(w * y) / np.sum(w) - b * x0)
    return {"intercept": a, "slope": b, "slope_err": sb, "z": b / sb}


def pooled(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (case, dt): the runs of several base seeds (equal ensembles) averaged. The
    error is their standard errors combined, or with three or more seeds the standard error of
    their means if that is larger (a few members' standard error is itself uncertain: the
    seeds' scatter is the check)."""
    out = []
    for key in dict.fromkeys((r["case"], r["dt"]) for r in rows):
        same = [r for r in rows if (r["case"], r["dt"]) == key]
        obs = {}
        for k in same[0]["observables"]:
            means = np.array([r["observables"][k][0] for r in same])
            err = float(np.sqrt(sum(r["observables"][k][1] ** 2 for r in same)) / len(same))
            if len(same) >= 3:
                err = max(err, float(np.std(means, ddof=1) / np.sqrt(len(same))))
            obs[k] = [float(np.mean(means)), err]
        out.append({"case": key[0], "dt": key[1], "seeds": [r.get("seed", 0) for r in same], "observables": obs})
    return out


def analyse(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per observable: its values along dt and the largest step whose fits show no slope at 2σ."""
    out = []
    rows = pooled(rows)
    for case in dict.fromkeys(r["case"] for r in rows):
        mine = sorted((r for r in rows if r["case"] == case), key=lambda r: r["dt"])
        for name in mine[0]["observables"]:
            dts = np.array([r["dt"] for r in mine])
            y = np.array([r["observables"][name][0] for r in mine])
            e = np.array([r["observables"][name][1] for r in mine])
            ok = np.isfinite(y) & np.isfinite(e) & (e > 0)
            fits, allowed = [], None
            floor = float(np.median(e[ok])) if ok.any() else math.nan
            for j in range(1, len(dts)):
                sel = ok & (dts <= dts[j])
                if sel.sum() < 2 or not ok[0]:
                    break
                f = slope_test(dts[sel], y[sel], np.maximum(e[sel], floor))
                f["up_to"] = float(dts[j])
                fits.append(f)
                if abs(f["z"]) >= 2:
                    break
                allowed = float(dts[j])
            out.append({"case": case, "observable": name, "dt": dts.tolist(), "value": y.tolist(), "err": e.tolist(),
                        "fits": fits, "largest_dt": allowed if ok[0] else None})
    return out


def plot(result: dict[str, Any], path: str) -> None:
    """One panel per protocol: each observable over its mean over the steps, against dt (an
    observable whose mean is within two errors of zero is not drawn: the ratio means nothing)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(o["case"] for o in result["observables"]))
    cols = 4
    rows = -(-len(cases) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.8 * rows), squeeze=False, sharey=True)
    for ax, case in zip(axes.flat, cases):
        for o in (o for o in result["observables"] if o["case"] == case):
            x, y, e = (np.asarray(o[k], float) for k in ("dt", "value", "err"))
            ref = float(np.nanmean(y))
            if not abs(ref) > 2 * np.nanmedian(e) / np.sqrt(len(y)):
                continue
            ax.errorbar(x / STUDY_DT, y / ref, np.abs(e / ref), marker="o", ms=3, capsize=2, label=o["observable"])
        ax.axhline(1.0, color="0.6", lw=0.8)
        ax.set_xscale("log", base=2)
        ax.set_title(case, fontsize=9)
        ax.set_xlabel("dt / 2.5e-3")
        ax.legend(fontsize=6)
    for ax in axes.flat[len(cases):]:
        ax.set_visible(False)
    for r in range(rows):
        axes[r][0].set_ylabel("value / its mean over dt")
    axes[0][0].set_ylim(0, 2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--factors", type=float, nargs="+", default=[1, 2, 4, 8, 16],
                   help="steps as multiples of the study's dt = 2.5e-3")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--seed", type=int, nargs="+", default=[0],
                   help="base seeds of every case's members (each seed one run of every case and step)")
    p.add_argument("--out", default="out/protocol_dt")
    p.add_argument("--with", dest="earlier", default=None,
                   help="add the rows of an earlier run's JSON (those of another base seed are pooled)")
    p.add_argument("--replot", action="store_true",
                   help="only re-analyse OUT/protocol_dt.json and redraw OUT/protocol_dt.png")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    if a.replot:
        path = os.path.join(a.out, "protocol_dt.json")
        with open(path) as f:
            result = json.load(f)
        result["observables"] = analyse(result["rows"])
        with open(path, "w") as f:
            json.dump(result, f, indent=1, allow_nan=True)
        plot(result, os.path.join(a.out, "protocol_dt.png"))
        return
    jobs = [(c, STUDY_DT * f, seed) for seed in a.seed for c in a.cases for f in sorted(a.factors)]
    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(a.workers) as pool:
        for r in pool.map(run_case, *zip(*jobs)):
            print(f"{r['case']} dt = {r['dt']:g}: {r['seconds']:.0f} s "
                  + "; ".join(f"{k} {v[0]:.4g} ± {v[1]:.2g}" for k, v in r["observables"].items()), flush=True)
            rows.append(r)
    if a.earlier:
        with open(a.earlier) as f:
            new = {(r["case"], r["dt"], r.get("seed", 0)) for r in rows}
            rows = [r for r in json.load(f)["rows"] if (r["case"], r["dt"], r.get("seed", 0)) not in new] + rows
    result = {"study_dt": STUDY_DT, "factors": sorted(a.factors), "rows": rows, "observables": analyse(rows),
              "wall_seconds": round(time.perf_counter() - t0, 1)}
    for o in result["observables"]:
        print(f"{o['case']:12s} {o['observable']:32s} largest dt without a 2σ slope: {o['largest_dt']}")
    with open(os.path.join(a.out, "protocol_dt.json"), "w") as f:
        json.dump(result, f, indent=1, allow_nan=True)
    plot(result, os.path.join(a.out, "protocol_dt.png"))
    print(f"wrote {a.out}/protocol_dt.json and protocol_dt.png ({result['wall_seconds']:.0f} s)")


if __name__ == "__main__":
    main()

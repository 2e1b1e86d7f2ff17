"""The converged T1 rate: the dt → 0 limit of the T1 count, the yardstick of the time step.

A T1 fires when an edge is below the threshold at the end of a step, so every dip below it that
begins and ends inside one step is missed and the count carries a bias that vanishes as √dt.
This script measures the raw and the net T1 rate (T1 per cell per time unit, after a warm-up;
net: without the flip-flops, T1s reversed on the same four cells within the default window of
1 time unit) at a ladder of steps in two scenes with the end-of-step test, and extrapolates each
to dt → 0 by a weighted least-squares fit of ``r(dt) = r0 + a √dt + b dt`` to the finest steps,
with the standard error of ``r0`` from the fit's covariance (the members' spread gives each
rate's error). How many of the finest steps: ``--fit N``, or by default as many as the model
fits (the largest N ≥ 4 whose χ² has a p-value ≥ 0.05), so the lever arm is as long as the
data allow. The crossing detector's rows never enter the reference. Scenes:

* ``periodic``: a 400-cell periodic Voronoi tissue, λ = 1, A0 = 1, β = 0.04, γ = −0.296
  (p0 = 3.7), M = 0.01, T1 threshold 0.04, Euler;
* ``explant``: a free 100-cell Voronoi explant, the package's default mechanics
  (β = 0.1, γ = −0.74), M = 0.02, T1 threshold 0.08 (boundary T1s included).

Writes ``OUT/t1_reference.json`` (every member's count, each dt's mean and error, the fit).
``--with FILE`` adds the members of an earlier run's JSON (e.g. finer steps run later).

    python benchmarks/t1_reference.py --out out/t1_reference
    python benchmarks/t1_reference.py --scenes periodic --members 2 --duration 50 --out out/t1_quick
    python benchmarks/t1_reference.py --crossing --out out/t1_crossing   # also with the detector
    python benchmarks/t1_reference.py --dts 1.5625e-4 --with out/t1_crossing/t1_reference.json --out out/t1_fine
    python benchmarks/t1_reference.py --members 0 --with out/t1_fine/t1_reference.json --out out/t1_fine  # re-analyse
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

import activevertex as av
import numpy as np
from scipy.stats import chi2

SCENES = {
    "periodic": dict(n_cells=400, periodic=True, beta=0.04, gamma=-0.296, motility=0.01, t1_length=0.04),
    "explant": dict(n_cells=100, periodic=False, beta=0.1, gamma=-0.74, motility=0.02, t1_length=0.08),
}


def t1_rate(scene: str, dt: float, seed: int, warmup: float, duration: float, crossing: bool = False) -> dict:
    """Raw and net T1s per cell per time unit over ``duration`` after ``warmup``, one member
    (``crossing``: with the crossing detector, ``Simulation(t1_crossing=True)``; else the
    end-of-step test alone)."""
    s = SCENES[scene]
    tissue = av.Tissue.voronoi(s["n_cells"], periodic=s["periodic"], seed=seed)
    model = av.Model(beta=s["beta"], gamma=s["gamma"])
    sim = av.Simulation(tissue, model, dt=dt, motility=s["motility"], seed=seed, t1_length=s["t1_length"], threads=1,
                        t1_crossing=crossing)
    sim.run_steps(round(warmup / dt))
    before = sim.counters
    t0 = time.perf_counter()
    sim.run_steps(round(duration / dt))
    c = sim.counters
    return {"scene": scene, "dt": dt, "seed": seed, "crossing": crossing, "t1": c["t1"] - before["t1"],
            "t1_boundary": c["t1_boundary"] - before["t1_boundary"], "cells": sim.tissue.n_cells,
            "rate": (c["t1"] - before["t1"]) / (sim.tissue.n_cells * duration),
            "net_rate": (c["t1_net"] - before["t1_net"]) / (sim.tissue.n_cells * duration),
            "substeps": c["substeps"] - before["substeps"], "seconds": time.perf_counter() - t0}


def extrapolate(dts: np.ndarray, rates: np.ndarray, errs: np.ndarray) -> dict:
    """Weighted fit ``r = r0 + a √dt + b dt`` (``b`` only with four points or more)."""
    cols = [np.ones_like(dts), np.sqrt(dts)] + ([dts] if len(dts) >= 4 else [])
    a = np.stack(cols, axis=1) / errs[:, None]
    coef, *_ = np.linalg.lstsq(a, rates / errs, rcond=None)
    cov = np.linalg.inv(a.T @ a)
    chi2 = float(np.sum((a @ coef - rates / errs) ** 2))
    return {"r0": float(coef[0]), "r0_err": float(np.sqrt(cov[0, 0])), "sqrt_dt_coef": float(coef[1]),
            "dt_coef": float(coef[2]) if len(coef) > 2 else None, "chi2": chi2, "dof": len(dts) - len(coef),
            "fitted_dts": dts.tolist()}


def reference(rows: list[dict], n: int | None) -> dict:
    """The fit of :func:`extrapolate` to the ``n`` finest rows, or (``None``) to the most rows
    (at least four) whose χ² has a p-value of at least 0.05."""
    def fit(k: int) -> dict:
        sel = rows[:k]
        return extrapolate(np.array([x["dt"] for x in sel]), np.array([x["rate"] for x in sel]),
                           np.array([max(x["rate_err"], 1e-12) for x in sel]))
    if n is not None:
        return fit(n)
    fits = [fit(k) for k in range(min(4, len(rows)), len(rows) + 1)]
    good = [f for f in fits if f["dof"] == 0 or chi2.sf(f["chi2"], f["dof"]) >= 0.05]
    return (good or fits[:1])[-1]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    p.add_argument("--dts", type=float, nargs="+", default=[3.125e-4, 6.25e-4, 1.25e-3, 2.5e-3, 5e-3, 1e-2])
    p.add_argument("--fit", type=int, default=None,
                   help="how many of the finest steps the extrapolation uses (default: as many as it fits)")
    p.add_argument("--with", dest="earlier", default=None, help="add the members of an earlier run's JSON")
    p.add_argument("--members", type=int, default=3)
    p.add_argument("--warmup", type=float, default=40.0)
    p.add_argument("--duration", type=float, default=100.0)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--crossing", action="store_true",
                   help="also measure each dt with the crossing detector (t1_crossing=True), against the reference")
    p.add_argument("--out", default="out/t1_reference")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    jobs = [(s, dt, seed, a.warmup, a.duration, c) for c in ([False, True] if a.crossing else [False])
            for s in a.scenes for dt in a.dts for seed in range(a.members)]
    members = []
    if jobs:
        with ProcessPoolExecutor(a.workers) as pool:
            members = list(pool.map(t1_rate, *zip(*jobs)))
    if a.earlier:
        with open(a.earlier) as f:
            members += [m for m in json.load(f)["members"] if m["scene"] in a.scenes]
    a.dts = sorted({m["dt"] for m in members})
    result: dict = {"members": members, "scenes": {}}
    for s in a.scenes:
        result["scenes"][s] = {}
        for key in ("rate", "net_rate"):
            def ladder(crossing: bool, key: str = key, s: str = s) -> list[dict]:
                out = []
                for dt in sorted(a.dts):
                    r = np.array([m[key] for m in members if m["scene"] == s and m["dt"] == dt
                                  and m["crossing"] == crossing])
                    if len(r):
                        err = float(r.std(ddof=1) / np.sqrt(len(r))) if len(r) > 1 else float("nan")
                        out.append({"dt": dt, "rate": float(r.mean()), "rate_err": err})
                return out

            rows = ladder(False)
            fit = reference(rows, a.fit)
            crossing_rows = ladder(True)
            for x in rows + crossing_rows:
                x["bias"] = x["rate"] / fit["r0"] - 1
                x["bias_err"] = float(np.hypot(x["rate_err"] / fit["r0"], x["rate"] * fit["r0_err"] / fit["r0"] ** 2))
            name = "raw" if key == "rate" else "net"
            result["scenes"][s][name] = {"rows": rows, "fit": fit, "crossing_rows": crossing_rows}
            print(f"{s}, {name}: dt → 0 rate {fit['r0']:.4f} ± {fit['r0_err']:.4f} T1 per cell per time unit "
                  f"(χ² = {fit['chi2']:.2f} for {fit['dof']} dof)")
            for label, xs in (("end of step", rows), ("with crossings", crossing_rows)):
                for x in xs:
                    print(f"  {label}, dt = {x['dt']:.3g}: {x['rate']:.4f} ± {x['rate_err']:.4f} "
                          f"({100 * x['bias']:+.1f} ± {100 * x['bias_err']:.1f} %)")
    with open(os.path.join(a.out, "t1_reference.json"), "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()

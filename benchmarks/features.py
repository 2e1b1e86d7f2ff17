"""Cost of each feature: vertex-steps per second on one thread, ~4096 cells, baseline in the same run.

Scene: periodic honeycomb of 64 × 64 = 4096 cells (8192 vertices), default model (p0 = 3.7),
dt = 2.5e-3, ``threads=1``. Every configuration differs from its reference in one setting:

- ``deterministic``: M = 0, T1 and T2 off (the baseline);
- ``+ T1/T2 detection`` (M = 0), ``+ noise`` (M = 0.01, T1/T2 off), ``noise + T1/T2`` (the
  default scene);
- motility fields, all at M = 0.01 with T1/T2: uniform, exponential gradient and 4 hotspots,
  each in the material and the lab frame; the fields are built to equal 0.01 everywhere (to
  1e-9), so that the rows run the same physics and differ only in the cost of the field;
- noise with T1/T2 off is timed on fresh simulations (at most 300 steps from the honeycomb): later,
  edges that would flip fold over and the fold guard's sub-steps and rejected moves dominate the
  cost; a row after 1500 steps shows that;
- a body force ``f0 sin(k0 y) x̂``, 10 % of the vertices clamped, ``"heun"`` and ``"implicit"``
  instead of ``"euler"``, and ``validate=True`` (the debug mode).

Each simulation is warmed up (``--warmup`` steps), then timed ``--repeats`` times; the
configurations are interleaved within each repeat so that the machine's drift affects all of
them alike. The median is the reported rate; the fastest timing is listed too (on a shared
machine it is the least disturbed one). Steps per timing are chosen from a short calibration so that one timing lasts about
``--seconds``. The median is reported, with its ratio to the baseline and to the reference of
that row. A list of "pays only for what it uses" checks compares pairs of rows (a tolerance of
``--tolerance`` for "about equal", as the machine is noisy). Writes ``features.json`` to --out.

    python benchmarks/features.py --out out/features
    python benchmarks/features.py --quick
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable

import activevertex as av
import numpy as np

M = 0.01


def _tissue(side: int) -> av.Tissue:
    return av.Tissue.hexagonal(side, side, periodic=True)


#: Rows timed on a fresh simulation each time (no warm-up, at most FRESH_STEPS steps): with noise
#: and T1 off, edges that would flip fold over after a few hundred steps, and the fold guard's
#: sub-steps and rejected moves then dominate the cost (shown by the "guard active" row).
FRESH = {"+ noise (M = 0.01), no T1/T2"}
FRESH_STEPS = 300
#: Rows warmed up longer than --warmup.
WARMUP = {"noise, T1/T2 off, after 1500 steps (guard active)": 1500}


def configs(tissue: av.Tissue) -> list[tuple[str, str, Callable[[], av.Simulation]]]:
    """(name, reference name, builder) of every configuration."""
    lx, ly, _ = tissue.box
    # The fields give M = 0.01 everywhere to within 1e-9 (a gradient of length 1e9, hotspots of
    # amplitude 1e-9 M on a background M), so every row runs the same physics (the same T1s) and
    # differs only in the cost of evaluating the field.
    ex = av.motility.ExponentialGradient(m0=M, length=1e9, origin=(0.0, 0.0))
    hs = av.motility.Hotspots(centers=[(lx / 4, ly / 4), (3 * lx / 4, ly / 4), (lx / 4, 3 * ly / 4),
                                       (3 * lx / 4, 3 * ly / 4)], amplitudes=[1e-9 * M] * 4,
                              sigmas=[lx / 10] * 4, background=M)
    ids = tissue.vertex_ids
    clamp = ids[np.random.default_rng(0).random(len(ids)) < 0.10]

    def sim(motility=M, t1=0.04, t2=0.05, **kw) -> av.Simulation:
        return av.Simulation(tissue, av.Model(), motility=motility, seed=1, threads=1, t1_length=t1,
                             t2_area=t2, **kw)

    def with_body() -> av.Simulation:
        s = sim()
        s.set_body_force(0.01, 2 * np.pi / ly)
        return s

    def with_clamp() -> av.Simulation:
        s = sim()
        s.clamp(clamp)
        return s

    base, dflt = "deterministic", "noise + T1/T2 (default)"
    return [
        (base, base, lambda: sim(0.0, 0.0, 0.0)),
        ("+ T1/T2 detection, M = 0", base, lambda: sim(0.0)),
        ("+ noise (M = 0.01), no T1/T2", base, lambda: sim(M, 0.0, 0.0)),
        ("noise, T1/T2 off, after 1500 steps (guard active)", "+ noise (M = 0.01), no T1/T2",
         lambda: sim(M, 0.0, 0.0)),
        (dflt, base, lambda: sim()),
        ("uniform field object, lab frame", dflt, lambda: sim(av.motility.Uniform(M), frame="lab")),
        ("exponential gradient, material", dflt, lambda: sim(ex)),
        ("exponential gradient, lab", dflt, lambda: sim(ex, frame="lab")),
        ("4 hotspots, material", dflt, lambda: sim(hs)),
        ("4 hotspots, lab", dflt, lambda: sim(hs, frame="lab")),
        ("body force f0 sin(k0 y)", dflt, with_body),
        ("10 % vertices clamped", dflt, with_clamp),
        ("heun", dflt, lambda: sim(integrator="heun")),
        ("implicit", dflt, lambda: sim(integrator="implicit")),
        ("validate=True (debug)", dflt, lambda: sim(validate=True)),
    ]


#: (description, row a, row b, kind): "less" — a must be faster than b by more than the tolerance;
#: "equal" — the two must agree within the tolerance; "not_slower" — b must not be slower than a
#: by more than the tolerance.
CHECKS = [
    ("no noise draws no random numbers: deterministic faster than noise", "deterministic",
     "+ noise (M = 0.01), no T1/T2", "less"),
    ("M = 0 with T1/T2 faster than M = 0.01 with T1/T2", "+ T1/T2 detection, M = 0", "noise + T1/T2 (default)", "less"),
    ("uniform needs no field lookup: a Uniform field in the lab frame costs the same as a number",
     "noise + T1/T2 (default)", "uniform field object, lab frame", "equal"),
    ("material frame: a gradient costs the same as uniform (looked up at the start only)",
     "noise + T1/T2 (default)", "exponential gradient, material", "equal"),
    ("material frame: hotspots cost the same as uniform", "noise + T1/T2 (default)", "4 hotspots, material", "equal"),
    ("lab frame pays for the per-vertex lookup: hotspots lab slower than material", "4 hotspots, material",
     "4 hotspots, lab", "less"),
    ("clamped vertices cost nothing extra (they skip the move and T1s: not slower)", "noise + T1/T2 (default)",
     "10 % vertices clamped", "not_slower"),
    ("validate=True is a debug mode: slower than the default", "noise + T1/T2 (default)", "validate=True (debug)",
     "less"),
]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cells", type=int, default=4096, help="cells (a square periodic honeycomb)")
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--seconds", type=float, default=0.3, help="target duration of one timing")
    p.add_argument("--warmup", type=int, default=200, help="steps before timing")
    p.add_argument("--tolerance", type=float, default=0.10, help="relative tolerance of 'about equal'")
    p.add_argument("--quick", action="store_true", help="3 repeats of 0.2 s")
    p.add_argument("--out", help="directory for features.json")
    a = p.parse_args()
    if a.quick:
        a.repeats, a.seconds = 3, 0.2
    for name, v in (("--cells", a.cells), ("--repeats", a.repeats), ("--seconds", a.seconds)):
        if v <= 0:
            p.error(f"{name} must be positive, got {v}")
    side = max(4, round(a.cells**0.5))
    side += side % 2
    tissue = _tissue(side)
    nv = tissue.n_vertices
    rows = []
    sims = []
    for name, ref, make in configs(tissue):
        s = make()
        s.run_steps(0 if name in FRESH else WARMUP.get(name, a.warmup))
        t0 = time.perf_counter()
        s.run_steps(10)
        per_step = (time.perf_counter() - t0) / 10
        steps = max(10, int(a.seconds / per_step))
        if name in FRESH:
            steps = min(steps, FRESH_STEPS)
        sims.append([name, ref, s, steps, make])
        print(f"  warmed up {name!r}: {steps} steps per timing", flush=True)
    times: dict[str, list[float]] = {name: [] for name, *_ in sims}
    for _ in range(a.repeats):
        for row in sims:
            name, _ref, s, steps, make = row
            if name in FRESH:
                s = row[2] = make()
            t0 = time.perf_counter()
            s.run_steps(steps)
            times[name].append((time.perf_counter() - t0) / steps)
    rate = {name: nv / statistics.median(ts) for name, ts in times.items()}
    best = {name: nv / min(ts) for name, ts in times.items()}
    base = rate["deterministic"]
    print(f"\n{side * side} cells, {nv} vertices, 1 thread, median of {a.repeats}:\n")
    print(f"{'configuration':<52} {'vertex-steps/s':>15} {'(fastest)':>10} {'vs baseline':>12} {'vs reference':>13}"
          "  reference")
    for name, ref, s, steps, _make in sims:
        c = s.counters
        rows.append({"name": name, "reference": ref, "vertex_steps_per_s": rate[name],
                     "vertex_steps_per_s_fastest": best[name],
                     "seconds_per_step": statistics.median(times[name]), "timings_s_per_step": times[name],
                     "steps_per_timing": steps, "cost_vs_baseline": base / rate[name],
                     "cost_vs_reference": rate[ref] / rate[name], "t1": c["t1"], "t2": c["t2"],
                     "substeps": c["substeps"], "moves_rejected": c["moves_rejected"], "steps_run": s.step,
                     "newton_iterations": c["newton_iterations"], "linear_iterations": c["linear_iterations"]})
        print(f"{name:<52} {rate[name]:>15.3e} {best[name]:>10.2e} {base / rate[name]:>11.2f}x {rate[ref] / rate[name]:>12.2f}x  {ref}")
    print(f"\n(cost = time per step relative to the row named; 'about equal' within ±{a.tolerance:.0%})\n")
    checks = []
    for desc, fast, slow, kind in CHECKS:
        r = rate[fast] / rate[slow]  # > 1: `fast` is faster
        ok = {"less": r > 1 + a.tolerance, "equal": abs(r - 1) <= a.tolerance,
              "not_slower": r <= 1 + a.tolerance}[kind]
        checks.append({"check": desc, "a": fast, "b": slow, "kind": kind, "speed_ratio_a_over_b": r, "holds": ok})
        print(f"  [{'yes' if ok else 'NO '}] {desc}: speed ratio {r:.2f}")
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        path = os.path.join(a.out, "features.json")
        with open(path, "w") as f:
            json.dump({"version": av.__version__, "cells": side * side, "vertices": nv, "threads": 1,
                       "repeats": a.repeats, "tolerance": a.tolerance, "rows": rows, "checks": checks}, f, indent=1)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()

"""Whole-run throughput: vertex-steps per second against tissue size and thread count.

Scene: periodic honeycomb (relaxed 200 steps first), motility 0.01, T1 detection on.
Each configuration is timed `--repeats` times; the median is reported, with the 2-thread
speed-up measured in the same run. Writes JSON to --out (default: stdout only).

    python benchmarks/throughput.py --sizes 1024 4096 16384 --repeats 5
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import activevertex as av


def measure(n_side: int, threads: int, steps: int, repeats: int) -> dict:
    tissue = av.Tissue.hexagonal(n_side, n_side, periodic=True)
    sim = av.Simulation(tissue, av.Model(), motility=0.01, seed=1, threads=threads)
    sim.run_steps(200)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.run_steps(steps)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    nv = sim.tissue.n_vertices
    return {"cells": n_side * n_side, "vertices": nv, "threads": threads, "steps": steps,
            "median_s": med, "vertex_steps_per_s": nv * steps / med}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", type=int, nargs="+", default=[1024, 4096, 16384], help="cell counts (squares)")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--vertex-steps", type=float, default=2e7, help="work per timing")
    p.add_argument("--out", help="JSON output file")
    a = p.parse_args()
    rows = []
    for n in a.sizes:
        side = int(round(n**0.5))
        side += side % 2
        steps = max(10, int(a.vertex_steps / (2 * side * side)))
        for th in a.threads:
            r = measure(side, th, steps, a.repeats)
            rows.append(r)
            print(f"{r['cells']:>7} cells  {th} thread(s): {r['vertex_steps_per_s']:.3e} vertex-steps/s "
                  f"(median of {a.repeats})", flush=True)
    for n in {r["cells"] for r in rows}:
        by = {r["threads"]: r for r in rows if r["cells"] == n}
        if 1 in by and 2 in by:
            print(f"{n:>7} cells  speed-up 2 threads / 1 thread: {by[1]['median_s'] / by[2]['median_s']:.2f}")
    if a.out:
        with open(a.out, "w") as f:
            json.dump({"version": av.__version__, "rows": rows}, f, indent=2)


if __name__ == "__main__":
    main()

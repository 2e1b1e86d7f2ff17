"""The cost of a short ``run_steps`` call: wall time per step against the steps per call.

Protocols sample between short calls (an oscillatory shear cell every 25 steps, a relaxation at
log-spaced times), so a fixed cost per call adds to every step. Scene: the shear cell's 100-cell
periodic tissue (``prepare_tissue``), default model, M = 0.01, dt = 1e-2, warmed up 2000 steps,
then ``--steps`` steps in calls of 1, 5, 25 and 250 steps; median of ``--repeats``, one and two
threads (a 100-cell tissue runs one part, so two threads only add the hand-offs).

    python benchmarks/call_overhead.py --steps 20000 --repeats 3
"""

from __future__ import annotations

import argparse
import time

import activevertex as av
import numpy as np
from activevertex.protocols.shear import prepare_tissue


def per_step(tissue: av.Tissue, threads: int, chunk: int, steps: int) -> float:
    """Wall µs per step over ``steps`` steps taken in calls of ``chunk``."""
    sim = av.Simulation(tissue, av.Model(), dt=1e-2, motility=0.01, seed=1, threads=threads)
    sim.run_steps(2000)
    t0 = time.perf_counter()
    for _ in range(steps // chunk):
        sim.run_steps(chunk)
    return (time.perf_counter() - t0) / (steps // chunk * chunk) * 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    tissue = prepare_tissue("lees_edwards", 100, relax_time=10.0)
    print("threads  steps per call  µs per step (median)")
    for threads in (1, 2):
        for chunk in (1, 5, 25, 250):
            t = np.median([per_step(tissue, threads, chunk, a.steps) for _ in range(a.repeats)])
            print(f"{threads:7d}  {chunk:14d}  {t:8.1f}")


if __name__ == "__main__":
    main()

"""Memory per cell of a running simulation (peak RSS growth over the interpreter baseline).

    python benchmarks/memory.py --cells 100000
"""

from __future__ import annotations

import argparse
import resource

import activevertex as av


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cells", type=int, default=100_000)
    p.add_argument("--steps", type=int, default=50,
                   help="steps to run (a few thousand reach the fluid state, with its T1s and folds)")
    a = p.parse_args()
    side = int(round(a.cells**0.5))
    side += side % 2
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    sim = av.Simulation(av.Tissue.hexagonal(side, side, periodic=True), av.Model(), motility=0.01, seed=1)
    sim.run_steps(a.steps)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    n = side * side
    print(f"{n} cells: peak RSS growth {(peak - base) / 1024:.1f} MiB = {(peak - base) / n * 1024:.0f} bytes per cell "
          "(includes the builder's temporary Python tissue)")


if __name__ == "__main__":
    main()

"""Core step throughput on one and two threads, alternated, with medians and their ratio.

The fluid profiling workload of the core (``cargo run --release -p vertex-core --example
profile_step``: 4096 periodic cells, p0 = 3.7, M = 0.01, T1 detection at 0.04, ``--warmup``
steps to reach the disordered steady state, then ``--steps`` timed steps). Runs of one and two
threads alternate, so that the host's drift (a shared VM moves by ±15 % from minute to minute)
falls on both alike; the medians and the ratio of the medians are reported, beside the rate
per CPU-second (the steadier measure of one thread's work).

    python benchmarks/scaling.py --rounds 8
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RATE = re.compile(r"([0-9.e+]+) vertex-steps/s wall, ([0-9.e+]+) per CPU-second")


def run(binary: Path, threads: int, warmup: int, steps: int) -> tuple[float, float]:
    """(wall rate, rate per CPU-second) of one run, in vertex-steps/s."""
    env = dict(os.environ, WARMUP=str(warmup), STEPS=str(steps), NOISE_ONLY="1", THREADS=str(threads))
    out = subprocess.run([str(binary)], env=env, capture_output=True, text=True, check=True).stderr
    m = RATE.search(out)
    if m is None:
        raise RuntimeError(f"profile_step printed no rate:\n{out}")
    return float(m.group(1)), float(m.group(2))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=8, help="alternations of one and two threads")
    p.add_argument("--warmup", type=int, default=2000)
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--out", help="JSON output file")
    a = p.parse_args()
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "vertex-core", "--example", "profile_step"],
                   cwd=ROOT, check=True)
    binary = ROOT / "target" / "release" / "examples" / "profile_step"
    rates: dict[int, list[tuple[float, float]]] = {1: [], 2: []}
    for _ in range(a.rounds):
        for threads in (1, 2):
            rates[threads].append(run(binary, threads, a.warmup, a.steps))
    result = {
        f"{t}_thread{'s' if t > 1 else ''}": {
            "wall_median": statistics.median(r[0] for r in rs),
            "cpu_median": statistics.median(r[1] for r in rs),
            "wall": [r[0] for r in rs],
        }
        for t, rs in rates.items()
    }
    ratio = result["2_threads"]["wall_median"] / result["1_thread"]["wall_median"]
    result["speed_up_2_threads"] = ratio
    for name in ("1_thread", "2_threads"):
        r = result[name]
        print(f"{name}: median {r['wall_median']:.3e} vertex-steps/s (wall), {r['cpu_median']:.3e} per CPU-second")
    print(f"two threads / one thread (medians): {ratio:.2f}")
    if a.out:
        Path(a.out).write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

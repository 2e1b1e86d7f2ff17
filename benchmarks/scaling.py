"""Core step throughput on one and two threads, alternated, with medians and their ratio.

The profiling workload of the core (``cargo run --release -p vertex-core --example
profile_step``), in one of two scenes (``--scene``):

- ``steady`` (the default): 4096 periodic cells, p0 = 3.7, M = 0.01, T1 detection at 0.04,
  ``--warmup`` steps (2000) to reach the disordered steady state (about 1.5 T1 per step);
- ``fluid``, the fluid high-T1 scene: 4096 periodic cells, p0 = 3.75 (β = 0.04), M = 0.01,
  T1 detection at 0.02; the hexagonal lattice melted for 10 time units at M = 0.05, then
  ``--warmup`` steps (4000: 10 time units) at M = 0.01 (about 4 T1 per step);

then ``--steps`` timed steps. Runs of one and two
threads alternate, so that the host's drift (a shared VM moves by ±15 % from minute to minute)
falls on both alike; the medians and the ratio of the medians are reported, beside the rate
per CPU-second (the steadier measure of one thread's work). Each round also runs two
one-thread processes at once: their summed rate over one process alone is what this host gives
two independent copies of the work, the ceiling of any two-thread speed-up here (a shared VM's
two vCPUs need not be two idle cores). The step timers are on (``TIMERS=1``): each run also
reports its serial fraction, the wall time outside the parallel regions over the step time
(``StepTimes`` in the core), whose medians are printed per thread count.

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
T1 = re.compile(r"Counters \{ t1: ([0-9]+)")
SERIAL = re.compile(r"serial fraction ([0-9.]+)")
WARMUP = {"steady": 2000, "fluid": 4000}


def run(binary: Path, threads: int, warmup: int, steps: int, copies: int = 1,
        scene: str = "steady") -> list[tuple[float, float, float, float]]:
    """Of each of `copies` runs at once: (wall rate, rate per CPU-second) in vertex-steps/s, T1 per
    step and serial fraction."""
    env = dict(os.environ, WARMUP=str(warmup), STEPS=str(steps), NOISE_ONLY="1", THREADS=str(threads), SCENE=scene,
               TIMERS="1")
    procs = [subprocess.Popen([str(binary)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for _ in range(copies)]
    rates = []
    for proc in procs:
        _, err = proc.communicate()
        m = RATE.search(err)
        if proc.returncode != 0 or m is None:
            raise RuntimeError(f"profile_step failed (exit {proc.returncode}):\n{err}")
        t1 = T1.search(err)
        serial = SERIAL.search(err)
        rates.append((float(m.group(1)), float(m.group(2)), int(t1.group(1)) / steps if t1 else float("nan"),
                      float(serial.group(1)) if serial else float("nan")))
    return rates


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=8, help="alternations of one and two threads")
    p.add_argument("--scene", choices=sorted(WARMUP), default="steady", help="the workload (default: steady)")
    p.add_argument("--warmup", type=int, help="warm-up steps (default: 2000 steady, 4000 fluid)")
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--out", help="JSON output file")
    a = p.parse_args()
    warmup = WARMUP[a.scene] if a.warmup is None else a.warmup
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "vertex-core", "--example", "profile_step"],
                   cwd=ROOT, check=True)
    binary = ROOT / "target" / "release" / "examples" / "profile_step"
    rates: dict[int, list[tuple[float, float, float, float]]] = {1: [], 2: []}
    pairs: list[float] = []
    for i in range(a.rounds):
        for threads in (1, 2):
            rates[threads] += run(binary, threads, warmup, a.steps, scene=a.scene)
        pairs.append(sum(r[0] for r in run(binary, 1, warmup, a.steps, copies=2, scene=a.scene)))
        print(f"round {i + 1}: 1 thread {rates[1][-1][0]:.3e}, 2 threads {rates[2][-1][0]:.3e}, "
              f"two one-thread processes summed {pairs[-1]:.3e} vertex-steps/s (wall)", flush=True)
    medians = {t: (statistics.median(r[0] for r in rs), statistics.median(r[1] for r in rs)) for t, rs in rates.items()}
    ratio = medians[2][0] / medians[1][0]
    ceiling = statistics.median(pairs) / medians[1][0]
    # Every run of a scene makes the same steps (its results do not depend on the thread count).
    t1_per_step = rates[1][0][2]
    print(f"scene {a.scene}: {warmup} warm-up steps, {a.steps} timed; T1 per timed step {t1_per_step:.2f}")
    serial = {t: statistics.median(r[3] for r in rs) for t, rs in rates.items()}
    for t, (wall, cpu) in medians.items():
        print(f"{t} thread(s): median {wall:.3e} vertex-steps/s (wall), {cpu:.3e} per CPU-second, "
              f"serial fraction {serial[t]:.4f}")
    print(f"two threads / one thread (medians): {ratio:.2f}; "
          f"two one-thread processes at once / one alone: {ceiling:.2f} (this host's ceiling)")
    result = {
        "scene": a.scene,
        "warmup": warmup,
        "steps": a.steps,
        "t1_per_step": t1_per_step,
        "wall_median": {str(t): m[0] for t, m in medians.items()},
        "cpu_median": {str(t): m[1] for t, m in medians.items()},
        "wall": {str(t): [r[0] for r in rs] for t, rs in rates.items()},
        "cpu": {str(t): [r[1] for r in rs] for t, rs in rates.items()},
        "serial_fraction_median": {str(t): v for t, v in serial.items()},
        "serial_fraction": {str(t): [r[3] for r in rs] for t, rs in rates.items()},
        "two_processes_summed": pairs,
        "speed_up_2_threads": ratio,
        "ceiling_2_processes": ceiling,
    }
    if a.out:
        Path(a.out).write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()

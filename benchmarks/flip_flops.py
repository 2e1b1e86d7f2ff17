"""Flip-flops in the study's scenes: the raw T1 rate, the net rate and the flip-flop fraction
at each motility, and the net rate's dependence on the window.

A flip-flop is a T1 undone by the reverse T1 on the same four cells within
``t1_flip_flop_window`` time units (default 1); ``counters["t1_net"] = t1 − 2 · t1_flip_flops``.
Scenes, each at the package's defaults (dt = 2.5e-3, T1 crossing detector on), 40 time units of
warm-up, then ``--duration`` counted, ``--members`` seeds:

* ``box (Figs. 2, 3)``: the rheology and pulsed-forcing mechanics, ``Model()`` (p0 = 3.7),
  100-cell periodic Voronoi box, ℓ = 0.04, M = 0.001, 0.003, 0.01;
* ``box (Fig. 1)``: the explant mechanics (β = 0.2, γ = −1.44, p0 = 3.6) in a 48-cell periodic
  box (the overlap and Green–Kubo scene), ℓ = 0.15, M = 0.005 … 0.03;
* ``explant (Fig. 1)``: a free 60-cell explant of the same mechanics, M = 0.005, 0.01, 0.02.

Writes ``OUT/flip_flops.json``.

    python benchmarks/flip_flops.py --out out/flip_flops
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor

import activevertex as av
import numpy as np
from activevertex.protocols.explant import EXPLANT_MODEL, T1_LENGTH, explant_tissue

SCENES = {
    "box (Figs. 2, 3)": ((0.001, 0.003, 0.01), 0.04),
    "box (Fig. 1)": ((0.005, 0.01, 0.02, 0.03), T1_LENGTH),
    "explant (Fig. 1)": ((0.005, 0.01, 0.02), T1_LENGTH),
}
WINDOWS = (0.1, 0.3, 1.0, 3.0, 10.0)


def member(scene: str, m: float, seed: int, window: float, duration: float) -> dict:
    """Raw and net T1 counts per cell per time unit of one run."""
    if scene == "box (Figs. 2, 3)":
        tissue, model = av.Tissue.voronoi(100, periodic=True, seed=seed), av.Model()
    elif scene == "box (Fig. 1)":
        tissue, model = av.Tissue.voronoi(48, periodic=True, seed=seed), av.Model(**EXPLANT_MODEL)
    else:
        tissue, model = explant_tissue(60, 3.0, seed=seed), av.Model(**EXPLANT_MODEL)
    sim = av.Simulation(tissue, model, motility=m, seed=seed, t1_length=SCENES[scene][1], threads=1,
                        t1_flip_flop_window=window)
    sim.run(40.0)
    c0 = sim.counters
    sim.run(duration)
    c = sim.counters
    per = 1.0 / (sim.tissue.n_cells * duration)
    return {"scene": scene, "motility": m, "seed": seed, "window": window,
            "raw": (c["t1"] - c0["t1"]) * per, "net": (c["t1_net"] - c0["t1_net"]) * per}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--members", type=int, default=3)
    p.add_argument("--duration", type=float, default=100.0)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", default="out/flip_flops")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    jobs = [(s, m, seed, 1.0, a.duration) for s, (ms, _) in SCENES.items() for m in ms for seed in range(a.members)]
    jobs += [("box (Figs. 2, 3)", 0.01, seed, w, a.duration) for w in WINDOWS if w != 1.0 for seed in range(a.members)]
    with ProcessPoolExecutor(a.workers) as pool:
        members = list(pool.map(member, *zip(*jobs)))
    rows = []
    for s, m, w in dict.fromkeys((r["scene"], r["motility"], r["window"]) for r in members):
        mine = [r for r in members if (r["scene"], r["motility"], r["window"]) == (s, m, w)]
        raw, net = np.array([r["raw"] for r in mine]), np.array([r["net"] for r in mine])
        se = lambda x: float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else float("nan")  # noqa: E731
        rows.append({"scene": s, "motility": m, "window": w, "raw": float(raw.mean()), "raw_err": se(raw),
                     "net": float(net.mean()), "net_err": se(net), "flip_flop_fraction": float(1 - net.mean() / raw.mean())})
        r = rows[-1]
        print(f"{s:18s} M = {m:<6g} window {w:<4g} raw {r['raw']:.4f} ± {r['raw_err']:.4f}  "
              f"net {r['net']:.4f} ± {r['net_err']:.4f}  flip-flops {100 * r['flip_flop_fraction']:.0f} %")
    with open(os.path.join(a.out, "flip_flops.json"), "w") as f:
        json.dump({"members": a.members, "duration": a.duration, "rows": rows, "runs": members}, f, indent=1)


if __name__ == "__main__":
    main()

"""The study's Fig. 4d: four motility hotspots on a compressed sheet (limb-bud initiation).

    python examples/fig4_limb.py --quick --out out     # about half a minute on one core
    python examples/fig4_limb.py --out out             # paper scale, three members

Writes ``OUT/fig4.png`` and ``OUT/fig4.json``; parameter choices are documented in
``activevertex.protocols.limb``.
"""

from __future__ import annotations

import argparse
import pathlib
import time

import activevertex.figures.fig4 as fig4


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small, fast version")
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    a = p.parse_args()
    t0 = time.perf_counter()
    res = fig4.run(pathlib.Path(a.out), quick=a.quick, seed=a.seed)
    L = res["limb"]

    def pm(key):
        v, e = L[key], L.get(key + "_err")
        return f"{v:.3f}" + (f" ± {e:.3f}" if e is not None else "")

    print(f"protrusion amplitude: hotspots {pm('protrusion_hotspots')}, control {pm('protrusion_control')}")
    print(f"protrusions detected: hotspots {L['n_protrusions']:g} ({L['n_at_hotspots']:g} at hotspots), "
          f"control {L['n_protrusions_control']:g}; prominence threshold {L['prominence'][0]:.2f}")
    for key, f in res["findings"].items():
        print(f"  {'yes' if f['holds'] else 'NO '}  {key}: {f['study']}")
    print(f"wrote {a.out}/fig4.png and {a.out}/fig4.json in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()

"""The study's Fig. 1 (explants, rounding, overlap, Green-Kubo) and its T1-count figure.

    python examples/fig1_explants.py --quick --out out     # about a minute on two cores
    python examples/fig1_explants.py --out out             # study-scale sizes and ensembles

Writes ``OUT/fig1.png`` (panels b, d, e, f, g and the T1 counts), ``OUT/fig1.json`` (the keys
the whole-study report relies on) and ``OUT/fig1_details.json`` (every time series, the
parameters and a log of every run: rewinds after unresolvable folds, cells lost, T1/T2 counts).
Parameter choices are documented in ``activevertex.protocols.explant``.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from activevertex.protocols import explant
from activevertex.protocols.explant import jsonable


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small, fast version (about a minute)")
    p.add_argument("--out", default="out", help="output directory")
    p.add_argument(
        "--threads", type=int, default=1, help="threads per simulation (results do not depend on it)"
    )
    a = p.parse_args()
    scale = "quick" if a.quick else "paper"
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    def step(name, f, *args, **kw):
        t0 = time.perf_counter()
        r = f(*args, **kw)
        print(f"{name:<11} {time.perf_counter() - t0:6.1f} s", flush=True)
        return r

    bulge = step("bulging", explant.bulging, scale, threads=a.threads)
    rnd = step("rounding", explant.rounding, scale, threads=a.threads)
    t1 = explant.t1_counts(rounding_result=rnd)
    bulk = step("bulk", explant.record_bulk, scale, threads=a.threads)
    ov = step("overlap", explant.overlap, recording=bulk)
    gk = step("green_kubo", explant.green_kubo, recording=bulk)

    summary = {
        "bulging": {
            "length_ratio": bulge.length_ratio,
            "length_ratio_err": bulge.length_ratio_err,
            "width_ratio": bulge.width_ratio,
            "width_ratio_err": bulge.width_ratio_err,
        },
        "rounding": {
            "motility": rnd.motility,
            "time": rnd.time,
            "circularity": rnd.circularity,
            "circularity_err": rnd.circularity_err,
            "time_to_0.9": rnd.time_to_0_9,
            "time_to_0.9_err": rnd.time_to_0_9_err,
        },
        "overlap": {"motility": ov.motility, "tau_alpha": ov.tau_alpha, "tau_alpha_err": ov.tau_alpha_err},
        "green_kubo": {"motility": gk.motility, "viscosity": gk.viscosity, "viscosity_err": gk.viscosity_err},
        "t1": {"motility": t1.motility, "count_final": t1.count_final, "count_final_err": t1.count_final_err},
    }
    (out / "fig1.json").write_text(json.dumps(jsonable(summary), indent=1))
    details = {
        "scale": scale,
        "bulging": bulge.to_dict(),
        "rounding": rnd.to_dict(),
        "overlap": ov.to_dict(),
        "green_kubo": gk.to_dict(),
        "t1": t1.to_dict(),
    }
    (out / "fig1_details.json").write_text(json.dumps(details))

    fig = plt.figure(figsize=(12, 12), layout="constrained")
    axs = fig.subplot_mosaic([["b", "d"], ["e", "f"], ["g", "t1"]])
    bulge.plot(axs["b"])
    rnd.plot_snapshots(axs["d"])
    rnd.plot(axs["e"])
    ov.plot(axs["f"])
    ov.plot_tau(axs["g"], color="k", label=r"$\tau_\alpha$")
    axs["g"].set_yscale("log")
    axs["g"].set_xscale("log")
    twin = axs["g"].twinx()
    gk.plot(twin, label=r"$\eta_{GK}$")
    twin.set_yscale("log")
    (h1, l1), (h2, l2) = axs["g"].get_legend_handles_labels(), twin.get_legend_handles_labels()
    axs["g"].legend(h1 + h2, l1 + l2, fontsize=8)
    t1.plot(axs["t1"])
    for key, title in [
        ("b", "b  bulging in a motility gradient"),
        ("d", "d  explants from three regions"),
        ("e", "e  circularity"),
        ("f", "f  overlap function"),
        ("g", r"g  $\tau_\alpha$ and $\eta_{GK}$ vs motility"),
        ("t1", "S  cumulative T1 count"),
    ]:
        sub = axs[key].get_title()
        axs[key].set_title("")
        axs[key].set_title(title + (f"\n{sub}" if sub else ""), loc="left", fontsize=9)
    fig.suptitle(f"Fig. 1 ({scale})", fontsize=11)
    fig.savefig(out / "fig1.png", dpi=130)

    runs = bulge.runs + rnd.runs + ov.runs
    lost: dict[str, int] = {}
    for r in runs:
        key = str(r["motility"])
        lost[key] = lost.get(key, 0) + r["n_cells_initial"] - r["n_cells_final"]
    brief = {
        k: v for k, v in summary["rounding"].items() if k not in ("time", "circularity", "circularity_err")
    }
    print(json.dumps(jsonable(summary | {"rounding": brief})))
    late = np.nanmean(rnd.circularity[:, 2 * len(rnd.time) // 3 :], axis=1)
    print(
        f"rounding: final circularity {np.round(rnd.circularity[:, -1], 3).tolist()}, "
        f"mean over the last third {np.round(late, 3).tolist()}"
    )
    print(
        f"runs: {len(runs)}, rewinds after unresolvable folds: {sum(r['rewinds'] for r in runs)}, "
        f"stopped early: {sum(r['stopped_at'] is not None for r in runs)}, cells lost (all members): {lost}"
    )
    print(f"total {time.perf_counter() - t_start:.1f} s -> {out}")


if __name__ == "__main__":
    main()

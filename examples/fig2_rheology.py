"""Fig. 2 of the study: shear rheology of the active vertex tissue.

    python examples/fig2_rheology.py --quick --out out     # about 1.5 minutes (one thread)
    python examples/fig2_rheology.py --out out             # paper scale (about 40 minutes)

Writes ``out/fig2.png`` (panels a–f) and ``out/fig2.json``:

* ``stress_relaxation``: ``motility[]``, ``tau_s[]``, ``residual_stress[]`` (+ ``_err``), the
  relaxation curves and the biphasic test (panels a–c);
* ``oscillatory``: ``motility[]``, ``omega[]``, ``storage[m][w]``, ``loss[m][w]`` (+ ``_err``),
  ``tan_delta``, ``omega_c[]``, ``tau_V[]`` (+ ``_err``), the lock-in and low-pass
  cross-checks and the linear-regime check (panels d–f);
* ``findings``: each of the study's Fig. 2 claims with the numbers that support or refute it.

Motilities. With the default mechanics (p0 = 3.7, β = 0.1) the tissue is a solid at
M ≲ 0.002 (stress plateaus, T1 rate < 0.01 per cell per unit time) and a fluid with
τ ≈ 10–20 at M = 0.01 (0.24 T1 per cell per unit time); at M ≥ 0.02 the engine diverges at
dt = 2.5e-3 (edge fold-overs whose T1 is refused). The relaxation uses M = 0.001–0.01, which
spans solid to fluid; the oscillatory sweep uses M = 0.005–0.01, for which the G′ = G″
crossover lies inside an affordable window (ω ≥ 0.01: one period is ≤ 630 time units);
at M = 0.003 it is below ω ≈ 0.01 (τ_V ≳ 100), which only the paper-scale run reaches.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time

import numpy as np
from activevertex.protocols import rheology as rh
from activevertex._json import jsonable

QUICK = {
    "relax": {"motility": [0.001, 0.003, 0.01], "strain": 0.1, "duration": 300.0, "members": 3, "n_cells": 100,
               "age_time": 50.0, "n_samples": 100},
    "osc": {"motility": [0.005, 0.0075, 0.01], "omega": [0.01, 0.03, 0.1, 0.3], "strain_amplitude": 0.1, "members": 1,
             "n_cells": 100, "window": 300.0, "transient": 75.0, "age_time": 50.0, "linear_motility": [0.01], "linear_factor": 0.5},
}
FULL = {
    "relax": {"motility": [0.001, 0.002, 0.003, 0.005, 0.0075, 0.01], "strain": 0.1, "duration": 600.0, "members": 8,
               "n_cells": 100, "age_time": 200.0, "n_samples": 160},
    "osc": {"motility": [0.003, 0.005, 0.0075, 0.01], "omega": [0.003, 0.01, 0.02, 0.05, 0.1, 0.3, 1.0],
             "strain_amplitude": 0.05, "members": [4, 4, 6, 8], "n_cells": 100, "window": 600.0, "transient": 150.0,
             "age_time": 200.0, "linear_motility": None, "linear_factor": 2.0},
}


def findings(sr: rh.StressRelaxation, osc: rh.OscillatoryShear) -> dict:
    """The study's Fig. 2 claims, each with the numbers behind the verdict."""
    def decreasing(y):
        y = np.asarray(y, dtype=float)
        return bool(np.all(np.isfinite(y)) and np.all(np.diff(y) < 0))

    low = osc.loss[:, 0] > osc.storage[:, 0]
    high = osc.storage[:, -1] > osc.loss[:, -1]
    td = osc.tan_delta
    return {
        "biphasic_relaxation": {
            "holds": bool(np.all(sr.biphasic)), "per_motility": [bool(b) for b in sr.biphasic],
            "tau_fast": sr.tau_fast.tolist(), "amp_fast": sr.amp_fast.tolist(), "amp_slow": sr.amp_slow.tolist(),
            "tau_s": sr.tau_s.tolist(),
            "rms_single_exponential_over_fit": (sr.rms_single / sr.rms_fit).tolist()},
        "tau_s_falls_with_motility": {"holds": decreasing(sr.tau_s), "tau_s": sr.tau_s.tolist(),
                                      "tau_s_err": sr.tau_s_err.tolist(), "tau_slow": sr.tau_slow.tolist(),
                                      "tau_s_times_motility": (sr.tau_s * sr.motility).tolist()},
        "residual_stress_falls_with_motility": {
            "holds": decreasing(sr.residual_stress), "residual_stress": sr.residual_stress.tolist(),
            "late_stress": sr.late_stress.tolist(), "late_stress_falls": decreasing(sr.late_stress)},
        "loss_exceeds_storage_at_low_omega": {"holds": bool(np.all(low)), "omega": float(osc.omega[0]),
                                              "storage": osc.storage[:, 0].tolist(), "loss": osc.loss[:, 0].tolist()},
        "storage_exceeds_loss_at_high_omega": {"holds": bool(np.all(high)), "omega": float(osc.omega[-1]),
                                               "storage": osc.storage[:, -1].tolist(),
                                               "loss": osc.loss[:, -1].tolist()},
        "tan_delta_falls_with_omega": {
            "holds": bool(all(decreasing(r) for r in td)),
            "fraction_of_decreasing_steps": float(np.mean(np.diff(td, axis=1) < 0)), "tan_delta": td.tolist()},
        "tau_V_falls_with_motility": {"holds": decreasing(osc.tau_V), "tau_V": osc.tau_V.tolist(),
                                      "tau_V_err": osc.tau_V_err.tolist()},
    }


def plot(sr: rh.StressRelaxation, osc: rh.OscillatoryShear, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    a = axes[0, 0]
    sr.plot(a, kind="curves")
    a.set_title("(a) stress relaxation after a step shear", fontsize=9)
    inset = a.inset_axes([0.55, 0.55, 0.42, 0.4])
    edges = np.linspace(0.3 * sr.time[-1], sr.time[-1] * 1.0001, 15)
    for i, c in enumerate(rh._colors(sr.motility.size)):
        tb, yb = rh._binned(sr.time, sr.stress[i], edges)
        inset.plot(tb, yb, color=c, lw=0.9)
        inset.axhline(sr.residual_stress[i], color=c, lw=0.6, ls=":")
    inset.axhline(0, color="k", lw=0.4)
    inset.tick_params(labelsize=6)
    inset.set_title(r"long times: $\sigma_{xy}$ (dotted: plateau)", fontsize=6)
    sr.plot(axes[0, 1], kind="tau_s")
    axes[0, 1].set_title(r"(b) relaxation time $\tau_s$ ($\sigma_{xy}$ falls to $\sigma_{xy}(0)/e$)", fontsize=9)
    sr.plot(axes[0, 2], kind="residual")
    axes[0, 2].set_title("(c) residual stress", fontsize=9)
    osc.plot(axes[1, 0], kind="moduli")
    axes[1, 0].set_title(r"(d) $G'$, $G''$ (3×3 projection)", fontsize=9)
    osc.plot(axes[1, 1], kind="tan_delta")
    axes[1, 1].set_title(r"(e) loss tangent", fontsize=9)
    osc.plot(axes[1, 2], kind="tau_V")
    axes[1, 2].set_title(r"(f) crossover time $\tau_V = 1/\omega_c$", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="small ensembles, short records (about 2 minutes)")
    p.add_argument("--out", default="out", help="output directory")
    p.add_argument("--relax-geometry", default="lees_edwards", choices=rh.GEOMETRIES,
                   help="stress relaxation in a sheared periodic box (default) or, as in the study, a free "
                        "rectangle with clamped outer layers")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    cfg = QUICK if a.quick else FULL
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    relax = dict(cfg["relax"])
    if a.relax_geometry == "clamped":
        relax.update(n_cells=2 * relax["n_cells"])      # the bulk is about a quarter of the cells
    sr = rh.stress_relaxation(geometry=a.relax_geometry, seed=a.seed, **relax)
    t1 = time.perf_counter()
    osc = rh.oscillatory_shear(seed=a.seed, **cfg["osc"])
    t2 = time.perf_counter()

    srd, od = sr.to_dict(), osc.to_dict()
    result = {
        "stress_relaxation": srd,
        "oscillatory": od,
        "findings": findings(sr, osc),
        "settings": {"quick": a.quick, "relax_geometry": a.relax_geometry, "seed": a.seed,
                     "wall_seconds": {"stress_relaxation": round(t1 - t0, 1), "oscillatory": round(t2 - t1, 1)}},
    }
    result = jsonable(result)
    (out / "fig2.json").write_text(json.dumps(result, indent=1, allow_nan=False))
    plot(sr, osc, out / "fig2.png")

    f = result["findings"]
    print(f"stress relaxation ({a.relax_geometry}, {t1 - t0:.0f} s): M = {sr.motility.tolist()}")
    print(f"  tau_s = {np.round(sr.tau_s, 1).tolist()} ± {np.round(sr.tau_s_err, 1).tolist()}")
    print(f"  residual = {np.round(sr.residual_stress, 5).tolist()} ± {np.round(sr.residual_stress_err, 5).tolist()}")
    print(f"  biphasic = {[bool(b) for b in sr.biphasic]}  tau_fast = {np.round(sr.tau_fast, 2).tolist()}")
    print(f"oscillatory ({t2 - t1:.0f} s): M = {osc.motility.tolist()}, omega = {np.round(osc.omega, 4).tolist()}")
    print(f"  tau_V = {np.round(osc.tau_V, 1).tolist()} ± {np.round(osc.tau_V_err, 1).tolist()}")
    for k, v in f.items():
        print(f"  {k}: {'yes' if v['holds'] else 'NO'}")
    print(f"wrote {out / 'fig2.png'} and {out / 'fig2.json'} in {time.perf_counter() - t0:.0f} s")
    if not all(math.isfinite(x) for x in osc.tau_V):
        print("  note: some motility has no G' = G'' crossover inside the swept frequencies")


if __name__ == "__main__":
    main()

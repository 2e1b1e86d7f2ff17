"""Whole-run throughput: vertex-steps per second against tissue size and thread count, a
linear-cost check, and an optional comparison with tyssue on the same scene.

Scene: periodic honeycomb (relaxed ``--warmup`` steps first), default model, motility 0.01, T1
detection on (0.04), dt = 2.5e-3. Sizes default to 10², 10³, 10⁴ and 10⁵ cells (squares with an
even side). Each configuration is timed ``--repeats`` times; the median is reported, with the
2-thread speed-up measured in the same run.

Linear cost: the one-thread cost per vertex-step (seconds per vertex per step) must stay within
``--linear-factor`` of its median over the sizes (default 2); the script says whether it does.

tyssue (``--tyssue``; optional, never a package dependency: ``pip install tyssue==1.1.0`` with
pandas < 2.3, scikit-image, matplotlib and quantities, which its metadata does not declare).
Scene: tyssue's own ``Sheet.planar_sheet_2d`` (a free 2D sheet of hexagonal Voronoi cells,
sanitised, scaled to mean cell area 1), with the same energy — tyssue's ``PlanarModel`` with
``area_elasticity = 2 λ``, ``contractility = 2 β``, ``line_tension = 2 γ`` (tyssue halves each of
these) — and the same vertices and cells handed to ``Tissue.from_arrays``. The energies of the
two are compared before timing. tyssue's ``EulerSolver`` has no noise term and, with
``auto_reconnect=False``, no topology changes, so the comparison is deterministic explicit Euler
on both sides (our ``motility=0, t1_length=0, t2_area=0``); tyssue's history recording is
replaced by a no-op so that only stepping is timed. Our noisy scene with T1 (M = 0.01) on the same
tissue is listed too. tyssue's optional C++ extensions (CGAL) are not needed for a planar sheet; if
they are missing, their module is stubbed. The ratio is ours / tyssue's, one thread each.

    python benchmarks/throughput.py --sizes 100 1024 10000 100000 --repeats 3 --tyssue --out out/throughput.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import types

import activevertex as av
import numpy as np

LAM, BETA, GAMMA, DT = 1.0, 0.1, -0.74, 2.5e-3


def measure(n_side: int, threads: int, steps: int, repeats: int, warmup: int) -> dict:
    tissue = av.Tissue.hexagonal(n_side, n_side, periodic=True)
    sim = av.Simulation(tissue, av.Model(), motility=0.01, seed=1, threads=threads)
    sim.run_steps(warmup)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.run_steps(steps)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    nv = sim.tissue.n_vertices
    return {"cells": n_side * n_side, "vertices": nv, "threads": threads, "steps": steps,
            "median_s": med, "timings_s": times, "vertex_steps_per_s": nv * steps / med,
            "s_per_vertex_step": med / (nv * steps)}


def linear_check(rows: list[dict], factor: float) -> dict:
    one = sorted((r for r in rows if r["threads"] == 1), key=lambda r: r["cells"])
    if len(one) < 2:
        return {"checked": False, "reason": "needs two sizes at one thread"}
    cost = [r["s_per_vertex_step"] for r in one]
    med = statistics.median(cost)
    spread = max(cost) / min(cost)
    ok = all(med / factor <= c <= med * factor for c in cost)
    return {"checked": True, "factor": factor, "sizes": [r["cells"] for r in one],
            "ns_per_vertex_step": [c * 1e9 for c in cost], "max_over_min": spread, "linear": ok}


# ---- tyssue ---------------------------------------------------------------------------------
def _import_tyssue():
    """tyssue's modules, or an explanation of why they are not available."""
    import importlib.util
    if importlib.util.find_spec("tyssue") is None:
        return None, "tyssue is not installed; pip install tyssue==1.1.0 for this comparison"
    try:
        missing_cpp = importlib.util.find_spec("tyssue._mesh_generation") is None
    except Exception:  # noqa: BLE001 - a broken tyssue import is reported below
        missing_cpp = False
    if missing_cpp:
        # Built without its C++ (CGAL) extensions: they only generate spherical meshes.
        stub = types.ModuleType("tyssue._mesh_generation")
        stub.make_spherical = None
        sys.modules["tyssue._mesh_generation"] = stub
    try:
        from tyssue import PlanarGeometry, Sheet
        from tyssue.dynamics.planar_vertex_model import PlanarModel
        from tyssue.solvers.viscous import EulerSolver
    except Exception as e:  # noqa: BLE001 - any import problem means: skip, and say why
        return None, f"tyssue could not be imported ({type(e).__name__}: {e})"
    import importlib.metadata as md
    return {"Sheet": Sheet, "PlanarGeometry": PlanarGeometry, "PlanarModel": PlanarModel,
            "EulerSolver": EulerSolver, "version": md.version("tyssue")}, None


class _NoHistory:
    def record(self, time_stamp=None) -> None:
        pass


def tyssue_compare(ty: dict, n_side: int, steps: int, repeats: int) -> dict:
    Sheet, geom, model = ty["Sheet"], ty["PlanarGeometry"], ty["PlanarModel"]
    sheet = Sheet.planar_sheet_2d("bench", n_side, n_side, 1.0, 1.0)
    sheet.sanitize(trim_borders=True)
    geom.update_all(sheet)
    geom.scale(sheet, 1 / np.sqrt(sheet.face_df["area"].mean()), sheet.coords)
    geom.center(sheet)
    sheet.reset_index()
    sheet.update_specs({"face": {"area_elasticity": 2 * LAM, "prefered_area": 1.0, "contractility": 2 * BETA,
                                 "is_alive": 1},
                        "edge": {"line_tension": 2 * GAMMA, "is_active": 1},
                        "vert": {"viscosity": 1.0}}, reset=True)
    geom.update_all(sheet)
    f_after_one_update = model.compute_gradient(sheet).to_numpy()
    geom.update_all(sheet)  # a second pass: one update_all after moving vertices leaves stale values
    verts = sheet.vert_df[["x", "y"]].to_numpy()
    rings = []
    for _, g in sheet.edge_df.groupby("face"):
        nxt = dict(zip(g["srce"], g["trgt"]))
        ring = [int(g["srce"].iloc[0])]
        while nxt[ring[-1]] != ring[0]:
            ring.append(int(nxt[ring[-1]]))
        p = verts[ring]
        area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
        rings.append(ring if area > 0 else ring[::-1])
    tissue = av.Tissue.from_arrays(verts, rings)
    m = av.Model(lam=LAM, beta=BETA, gamma=GAMMA)
    e_ours, e_ty = m.energy(tissue), float(model.compute_energy(sheet))
    f_diff = float(np.abs(-model.compute_gradient(sheet).to_numpy() - m.forces(tissue)).max())
    f_diff_one = float(np.abs(-f_after_one_update - m.forces(tissue)).max())
    # tyssue: EulerSolver.solve runs len(arange(0, tf + dt, dt)) steps
    tf = (steps - 1) * DT
    n_ty = len(np.arange(0.0, tf + DT, DT))
    ty_times = []
    for _ in range(repeats):
        solver = ty["EulerSolver"](sheet, geom, model, history=_NoHistory(), auto_reconnect=False)
        t0 = time.perf_counter()
        solver.solve(tf=tf, dt=DT)
        ty_times.append(time.perf_counter() - t0)
    ty_pos = sheet.vert_df[["x", "y"]].to_numpy()
    nv = tissue.n_vertices
    out = {"tyssue_version": ty["version"], "cells": tissue.n_cells, "vertices": nv, "steps_tyssue": n_ty,
           "energy_ours": e_ours, "energy_tyssue": e_ty, "max_force_difference": f_diff,
           "max_force_difference_after_one_update_all": f_diff_one,
           "tyssue_vertex_steps_per_s": nv * n_ty / statistics.median(ty_times), "tyssue_timings_s": ty_times}
    # ours, deterministic, same tissue; and the trajectory after the same steps as tyssue's
    sim = av.Simulation(tissue, m, dt=DT, motility=0.0, t1_length=0.0, t2_area=0.0, threads=1)
    sim.run_steps(n_ty * repeats)
    out["max_position_difference_after_tyssue_steps"] = float(np.abs(sim.tissue.vertices - ty_pos).max())
    out["max_displacement"] = float(np.abs(ty_pos - verts).max())
    for label, kw in (("ours_deterministic", {"motility": 0.0, "t1_length": 0.0, "t2_area": 0.0}),
                      ("ours_noise_t1", {"motility": 0.01})):
        big = max(n_ty, int(2e6 / nv))  # ours is fast: time more steps for a stable median
        sim = av.Simulation(tissue, m, dt=DT, threads=1, seed=1, **kw)
        sim.run_steps(20)
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            sim.run_steps(big)
            ts.append(time.perf_counter() - t0)
        out[f"{label}_vertex_steps_per_s"] = nv * big / statistics.median(ts)
    out["ratio_deterministic"] = out["ours_deterministic_vertex_steps_per_s"] / out["tyssue_vertex_steps_per_s"]
    out["ratio_noise_t1_vs_tyssue_deterministic"] = out["ours_noise_t1_vertex_steps_per_s"] / out[
        "tyssue_vertex_steps_per_s"]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000, 100000],
                   help="cell counts (rounded to squares with an even side)")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--vertex-steps", type=float, default=2e7, help="work per timing")
    p.add_argument("--warmup", type=int, default=200, help="steps before timing")
    p.add_argument("--linear-factor", type=float, default=2.0,
                   help="allowed spread of the cost per vertex-step around its median")
    p.add_argument("--tyssue", action="store_true", help="also time tyssue 1.1.0 on the same scene")
    p.add_argument("--tyssue-side", type=int, default=20, help="tyssue sheet: side × side hexagonal seeds")
    p.add_argument("--tyssue-steps", type=int, default=40, help="tyssue steps per timing")
    p.add_argument("--out", help="JSON output file")
    a = p.parse_args()
    for name, vals in (("--sizes", a.sizes), ("--threads", a.threads), ("--repeats", [a.repeats])):
        if any(v < 1 for v in vals):
            p.error(f"{name} must be positive integers, got {vals}")
    if not (a.vertex_steps > 0 and a.linear_factor > 1):
        p.error("--vertex-steps must be > 0 and --linear-factor > 1")
    rows = []
    for n in a.sizes:
        side = max(4, round(n**0.5))
        side += side % 2
        steps = max(10, int(a.vertex_steps / (2 * side * side)))
        for th in a.threads:
            r = measure(side, th, steps, a.repeats, a.warmup)
            rows.append(r)
            print(f"{r['cells']:>7} cells  {th} thread(s): {r['vertex_steps_per_s']:.3e} vertex-steps/s "
                  f"({r['s_per_vertex_step'] * 1e9:.1f} ns per vertex-step, {steps} steps, median of {a.repeats})",
                  flush=True)
    for n in sorted({r["cells"] for r in rows}):
        by = {r["threads"]: r for r in rows if r["cells"] == n}
        if 1 in by and 2 in by:
            print(f"{n:>7} cells  speed-up 2 threads / 1 thread: {by[1]['median_s'] / by[2]['median_s']:.2f}")
    lin = linear_check(rows, a.linear_factor)
    if lin["checked"]:
        print(f"linear cost: ns per vertex-step at one thread {[round(c, 1) for c in lin['ns_per_vertex_step']]} "
              f"for {lin['sizes']} cells; max/min {lin['max_over_min']:.2f}; "
              f"{'within' if lin['linear'] else 'NOT within'} a factor {a.linear_factor} of the median")
    result = {"version": av.__version__, "rows": rows, "linear_cost": lin}
    if a.tyssue:
        ty, why = _import_tyssue()
        if ty is None:
            print(f"tyssue comparison skipped: {why}")
            result["tyssue"] = {"skipped": why}
        else:
            c = tyssue_compare(ty, a.tyssue_side, a.tyssue_steps, a.repeats)
            result["tyssue"] = c
            print(f"tyssue {c['tyssue_version']}: free planar sheet, {c['cells']} cells, {c['vertices']} vertices; "
                  f"energy ours {c['energy_ours']:.10g}, tyssue {c['energy_tyssue']:.10g}; "
                  f"max force difference {c['max_force_difference']:.1e} "
                  f"({c['max_force_difference_after_one_update_all']:.1e} after a single update_all)")
            print(f"  deterministic Euler, 1 thread: tyssue {c['tyssue_vertex_steps_per_s']:.3e}, "
                  f"ours {c['ours_deterministic_vertex_steps_per_s']:.3e} vertex-steps/s: "
                  f"ratio {c['ratio_deterministic']:.0f}x")
            print(f"  ours with noise (M = 0.01) and T1: {c['ours_noise_t1_vertex_steps_per_s']:.3e} "
                  f"({c['ratio_noise_t1_vs_tyssue_deterministic']:.0f}x tyssue's deterministic rate)")
            print(f"  positions after {c['steps_tyssue'] * a.repeats} steps: largest difference "
                  f"{c['max_position_difference_after_tyssue_steps']:.1e} (largest displacement "
                  f"{c['max_displacement']:.1e})")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    main()

"""Work–precision of the integrators ("euler", "heun", "leimkuhler_matthews", "implicit").

Error against wall time. Without noise Leimkuhler–Matthews is Euler (bitwise; tested), so it
appears in the stochastic parts (b) and (b') only.

(a) Strong error of a deterministic relaxation: a disordered periodic Voronoi tissue
    (``Tissue.voronoi(64, periodic=True, seed=1)``, default model, no noise, no T1/T2) run to
    t = 5; error = largest vertex displacement (minimum image) from a converged reference
    (Heun at dt = 2.5e-3 / 16; its own error is estimated against Heun at dt / 32).
(b) Weak error of stationary observables at motility 0.01 (T1 on): mean energy per cell and
    mean shape index P/√A, time-averaged after a warm-up, with error bars from block means,
    against a dt → 0 Richardson extrapolation (one weighted least-squares fit of all
    integrators' values with a shared intercept: a + b·dt for Euler and implicit, a + b·dt²
    for Heun).
(b') Weak error in the harmonic regime, where the time-step bias is resolved: the mean excess
    energy ⟨U − U_min⟩/M of a solid 8×8 periodic honeycomb at M = 1e-3 (equipartition: about
    half the number of stiff modes), every 0.5 time units after a warm-up of 20, against the
    same Richardson extrapolation, from dt = 2.5e-3 up to each integrator's stability limit.
(c) Error of a dynamic curve: the relaxation curve E(t)/N of (a), sampled every 0.5 time
    units; error = largest deviation from the reference curve.
(a') The same strong error on the stiff tissue of (d) (λ = 50), to t = 5.
(d) Largest stable dt of each integrator, by doubling then bisection (in log dt) on the
    relaxation of (a), and on a stiff tissue (λ = 50, jittered periodic honeycomb, t = 20).
    A dt is stable if the run ends without SimulationDivergedError, without sub-steps or
    rejected moves, and the energy never rises between samples (a gradient flow dissipates).

Wall times (time.perf_counter, one thread) are medians of --repeats runs. Writes
``work_precision.json`` and ``work_precision.png`` (error vs wall time, log–log, one line per
integrator) to --out, and prints the Pareto front.

    python benchmarks/work_precision.py --quick --out out/work_precision
    python benchmarks/work_precision.py --out out/work_precision
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time

import activevertex as av
import numpy as np
from activevertex.exceptions import SimulationDivergedError

INTEGRATORS = ("euler", "heun", "leimkuhler_matthews", "implicit")
#: The deterministic parts (a), (a'), (c), (d): Leimkuhler–Matthews without noise is Euler.
DETERMINISTIC = ("euler", "heun", "implicit")
#: Order of the stationary (weak) time-step bias, for the extrapolation.
WEAK_ORDER = {"euler": 1, "heun": 2, "leimkuhler_matthews": 2, "implicit": 1}
COLORS = {"euler": "C0", "heun": "C1", "leimkuhler_matthews": "C3", "implicit": "C2"}
DT0 = 2.5e-3
#: Step multiples that divide the sampling interval 0.5 (so every run samples at the same times).
MULTIPLES = (1, 2, 4, 8, 20, 40, 100, 200)
SAMPLE = 0.5
T_RELAX = 5.0


def periodic_diff(a: np.ndarray, b: np.ndarray, box: tuple[float, float, float] | None) -> float:
    d = a - b
    if box is not None:
        lx, ly, tilt = box
        n2 = np.round(d[:, 1] / ly)
        d[:, 0] -= n2 * tilt
        d[:, 1] -= n2 * ly
        d[:, 0] -= np.round(d[:, 0] / lx) * lx
    return float(np.abs(d).max())


def relax(tissue, model, integrator, dt, threads, sample=None, duration=T_RELAX):
    """Deterministic relaxation; returns (final vertices, energies per cell at the samples if
    ``sample``, seconds of the run, counters). Timed runs take no samples."""
    sim = av.Simulation(tissue, model, dt=dt, motility=0.0, integrator=integrator, t1_length=0.0,
                        t2_area=0.0, threads=threads)
    curve = []
    t0 = time.perf_counter()
    if sample is None:
        sim.run(duration)
    else:
        for _ in range(round(duration / sample)):
            sim.run(sample)
            curve.append(sim.energy() / tissue.n_cells)
    seconds = time.perf_counter() - t0
    return sim.tissue.vertices, np.array(curve), seconds, sim.counters


def strong(tissue, model, dts, threads, repeats, label="(a)"):
    ref_dt = DT0 / 16
    ref, ref_curve, _, _ = relax(tissue, model, "heun", ref_dt, threads, sample=SAMPLE)
    ref2, _, _, _ = relax(tissue, model, "heun", ref_dt / 2, threads)
    ref_err = periodic_diff(ref, ref2, tissue.box)
    print(f"{label} reference: heun dt = {ref_dt:.3g}; its error (vs dt/2) ≈ {ref_err:.1e}", flush=True)
    rows = []
    for integ in DETERMINISTIC:
        for dt in dts[integ]:
            times = []
            try:
                _, curve, _, _ = relax(tissue, model, integ, dt, threads, sample=SAMPLE)
                for _ in range(repeats):
                    v, _, s, counters = relax(tissue, model, integ, dt, threads)
                    times.append(s)
            except SimulationDivergedError as e:
                print(f"    {integ:8s} dt = {dt:.4g}: diverged ({e})", flush=True)
                continue
            row = {"integrator": integ, "dt": dt, "wall_s": statistics.median(times),
                   "strong_error": periodic_diff(v, ref, tissue.box),
                   "curve_error": float(np.abs(curve - ref_curve).max()),
                   "newton_per_step": counters["newton_iterations"] / round(T_RELAX / dt),
                   "linear_per_step": counters["linear_iterations"] / round(T_RELAX / dt),
                   "substeps": counters["substeps"]}
            rows.append(row)
            print(f"    {integ:8s} dt = {dt:.4g}: strong {row['strong_error']:.3e}, curve "
                  f"{row['curve_error']:.3e}, {row['wall_s']:.3f} s", flush=True)
    return {"reference_dt": ref_dt, "reference_error": ref_err, "rows": rows}


def stationary(tissue, model, integ, dt, t_eq, t_measure, blocks, threads, seed):
    sim = av.Simulation(tissue, model, dt=dt, motility=0.01, integrator=integ, seed=seed, threads=threads)
    t0 = time.perf_counter()
    sim.run(t_eq)
    energy, shape = [], []
    for _ in range(round(t_measure / SAMPLE)):
        sim.run(SAMPLE)
        t = sim.tissue
        energy.append(sim.energy() / t.n_cells)
        shape.append(float(np.mean(t.shape_index())))
    seconds = time.perf_counter() - t0

    def block_mean(x):
        x = np.array(x)
        b = x[: len(x) // blocks * blocks].reshape(blocks, -1).mean(axis=1)
        return float(b.mean()), float(b.std(ddof=1) / math.sqrt(blocks))

    (e, se), (p, sp) = block_mean(energy), block_mean(shape)
    return {"integrator": integ, "dt": dt, "wall_s": seconds, "energy": e, "energy_se": se,
            "shape": p, "shape_se": sp, "substeps": sim.counters["substeps"],
            "moves_rejected": sim.counters["moves_rejected"]}


def richardson(rows, key):
    """Shared-intercept weighted fit: value = a + b_i dt^p_i; returns (a, σ_a)."""
    order = WEAK_ORDER
    ints = [i for i in INTEGRATORS if any(r["integrator"] == i for r in rows)]
    X = np.zeros((len(rows), 1 + len(ints)))
    y = np.array([r[key] for r in rows])
    w = 1.0 / np.array([max(r[key + "_se"], 1e-15) for r in rows])
    for k, r in enumerate(rows):
        X[k, 0] = 1.0
        X[k, 1 + ints.index(r["integrator"])] = r["dt"] ** order[r["integrator"]]
    coef, *_ = np.linalg.lstsq(X * w[:, None], y * w, rcond=None)
    cov = np.linalg.inv((X * w[:, None]).T @ (X * w[:, None]))
    resid = (y - X @ coef) * w
    dof = max(1, len(rows) - X.shape[1])
    scale = max(1.0, float(resid @ resid) / dof)  # inflate if the model misfits
    return float(coef[0]), float(math.sqrt(cov[0, 0] * scale))


def weak(tissue, model, dts, threads, t_warm, t_eq, t_measure, blocks):
    warm = av.Simulation(tissue, model, motility=0.01, seed=99, threads=threads)
    warm.run(t_warm)
    start = warm.tissue
    rows = []
    for integ in INTEGRATORS:
        for k, dt in enumerate(dts[integ]):
            try:
                r = stationary(start, model, integ, dt, t_eq, t_measure, blocks, threads, seed=1000 + k)
            except SimulationDivergedError as e:
                print(f"    {integ:8s} dt = {dt:.4g}: diverged ({e})", flush=True)
                continue
            rows.append(r)
            print(f"    {integ:19s} dt = {dt:.4g}: E/N = {r['energy']:.5f} ± {r['energy_se']:.5f}, "
                  f"P/√A = {r['shape']:.5f} ± {r['shape_se']:.5f}, {r['wall_s']:.2f} s", flush=True)
    out = {"rows": rows}
    for key in ("energy", "shape"):
        a, sa = richardson(rows, key)
        out[key + "_extrapolated"] = [a, sa]
        for r in rows:
            r[key + "_error"] = abs(r[key] - a)
            r[key + "_error_bar"] = math.hypot(r[key + "_se"], sa)
            r[key + "_significant"] = r[key + "_error"] > 2 * r[key + "_error_bar"]
        sig = [f"{r['integrator']} dt={r['dt']:.3g}" for r in rows if r[key + "_significant"]]
        print(f"    {key}: bias > 2 error bars only for: {', '.join(sig) or 'none'}", flush=True)
        print(f"(b) dt → 0 extrapolation of {key}: {a:.5f} ± {sa:.5f}", flush=True)
    return out


def excess_energy(tissue, model, integ, dt, motility, samples, threads, seed):
    """⟨U − U_min⟩/M sampled every 0.5 after a warm-up of 20; (mean, block error, wall s)."""
    u_min = av.Simulation(tissue, model, motility=0.0, t1_length=0.0).energy()
    sim = av.Simulation(tissue, model, dt=dt, motility=motility, integrator=integ, t1_length=0.0,
                        seed=seed, threads=threads)
    every = dt * max(1, round(SAMPLE / dt))
    t0 = time.perf_counter()
    sim.run(round(20.0 / dt) * dt)
    e = np.empty(samples)
    for k in range(samples):
        sim.run(every)
        e[k] = (sim.energy() - u_min) / motility
    seconds = time.perf_counter() - t0
    blocks = e[: samples // 20 * 20].reshape(20, -1).mean(axis=1)
    return float(e.mean()), float(blocks.std(ddof=1) / math.sqrt(20)), seconds


def harmonic(dts, samples, threads, motility=1e-3):
    tissue, model = av.Tissue.hexagonal(8, 8, periodic=True), av.Model()
    rows = []
    for integ in INTEGRATORS:
        for k, dt in enumerate(dts[integ]):
            try:
                v, se, s = excess_energy(tissue, model, integ, dt, motility, samples, threads, seed=2000 + k)
            except SimulationDivergedError as e:
                print(f"    {integ:19s} dt = {dt:.4g}: diverged ({e})", flush=True)
                continue
            rows.append({"integrator": integ, "dt": dt, "wall_s": s, "excess": v, "excess_se": se})
            print(f"    {integ:19s} dt = {dt:.4g}: ⟨U − U_min⟩/M = {v:.3f} ± {se:.3f}, {s:.2f} s", flush=True)
    a, sa = richardson(rows, "excess")
    for r in rows:
        r["excess_error"] = abs(r["excess"] - a)
        r["excess_error_bar"] = math.hypot(r["excess_se"], sa)
        r["excess_significant"] = r["excess_error"] > 2 * r["excess_error_bar"]
    print(f"(b') dt → 0 extrapolation: {a:.3f} ± {sa:.3f}; bias > 2 error bars for: "
          + (", ".join(f"{r['integrator']} dt={r['dt']:.3g}" for r in rows if r["excess_significant"]) or "none"),
          flush=True)
    return {"rows": rows, "excess_extrapolated": [a, sa], "cells": tissue.n_cells, "motility": motility,
            "samples": samples}


def is_stable(tissue, model, integ, dt, duration, threads):
    sim = av.Simulation(tissue, model, dt=dt, motility=0.0, integrator=integ, t1_length=0.0,
                        t2_area=0.0, threads=threads)
    n = max(1, math.ceil(duration / dt))
    chunks = min(n, 50)
    energies = [sim.energy()]
    try:
        for i in range(chunks):
            sim.run_steps(n * (i + 1) // chunks - n * i // chunks)
            energies.append(sim.energy())
    except SimulationDivergedError:
        return False
    e = np.array(energies)
    c = sim.counters
    return bool(np.all(np.isfinite(e)) and c["substeps"] == 0 and c["moves_rejected"] == 0
                and np.all(np.diff(e) <= 1e-12 * np.abs(e[:-1]) + 1e-14))


def largest_stable(tissue, model, integ, duration, threads, cap=10.0, bisections=8):
    lo = DT0
    if not is_stable(tissue, model, integ, lo, duration, threads):
        lo = DT0
        while lo > DT0 / 64 and not is_stable(tissue, model, integ, lo, duration, threads):
            lo /= 2
        if not is_stable(tissue, model, integ, lo, duration, threads):
            return {"dt": 0.0, "bracket": [0.0, lo]}
    hi = lo * 2
    while hi <= cap and is_stable(tissue, model, integ, hi, duration, threads):
        lo, hi = hi, hi * 2
    if hi > cap:
        return {"dt": lo, "bracket": [lo, math.inf], "capped": True}
    for _ in range(bisections):
        mid = math.sqrt(lo * hi)
        if is_stable(tissue, model, integ, mid, duration, threads):
            lo = mid
        else:
            hi = mid
    return {"dt": lo, "bracket": [lo, hi]}


def stiff_tissue():
    t = av.Tissue.hexagonal(6, 6, periodic=True)
    rng = np.random.default_rng(3)
    return t.with_positions(t.vertices + rng.uniform(-0.1, 0.1, t.vertices.shape))


def pareto(points):
    """Non-dominated (wall, error, label) points: nothing else is both faster and more accurate."""
    front = []
    for p in points:
        if not any(q[0] <= p[0] and q[1] <= p[1] and (q[0] < p[0] or q[1] < p[1]) for q in points):
            front.append(p)
    return sorted(front)


def plot(result, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 6, figsize=(26, 4.2))
    panels = [(result["strong"]["rows"], "strong_error", None, "(a) strong error, relaxation to t = 5"),
              (result["weak"]["rows"], "energy_error", "energy_error_bar", "(b) weak error, ⟨E⟩/N at M = 0.01"),
              (result["weak"]["rows"], "shape_error", "shape_error_bar", "(b) weak error, ⟨P/√A⟩ at M = 0.01"),
              (result["harmonic"]["rows"], "excess_error", "excess_error_bar",
               "(b') weak error, ⟨U − U_min⟩/M, solid at M = 1e-3"),
              (result["strong"]["rows"], "curve_error", None, "(c) relaxation curve E(t)/N"),
              (result["strong_stiff"]["rows"], "strong_error", None, "(a') strong error, stiff tissue λ = 50")]
    for ax, (rows, key, bar, title) in zip(axes, panels):
        for integ in INTEGRATORS:
            rs = sorted((r for r in rows if r["integrator"] == integ), key=lambda r: r["dt"])
            if not rs:
                continue
            x = [r["wall_s"] for r in rs]
            y = [max(r[key], 1e-16) for r in rs]
            if bar:
                ax.errorbar(x, y, yerr=[r[bar] for r in rs], marker="o", color=COLORS[integ], label=integ, capsize=2)
            else:
                ax.plot(x, y, marker="o", color=COLORS[integ], label=integ)
            for r, xi, yi in zip(rs, x, y):
                ax.annotate(f"{r['dt'] / DT0:g}", (xi, yi), fontsize=6, xytext=(2, 2), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time [s] (labels: dt / 2.5e-3)")
        ax.set_ylabel("error")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/work_precision", help="output directory")
    p.add_argument("--quick", action="store_true", help="short stochastic runs, fewer repeats")
    p.add_argument("--repeats", type=int, help="timing repeats (default 5, quick 3)")
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args()
    repeats = a.repeats or (3 if a.quick else 5)
    os.makedirs(a.out, exist_ok=True)
    model = av.Model()
    tissue = av.Tissue.voronoi(64, periodic=True, seed=1)
    started = time.perf_counter()

    print("(d) largest stable dt (relaxation of (a); stiff tissue λ = 50)", flush=True)
    stab = {}
    stiff = stiff_tissue()
    for integ in DETERMINISTIC:
        stab[integ] = {"voronoi64": largest_stable(tissue, model, integ, T_RELAX, a.threads),
                       "stiff_lambda50": largest_stable(stiff, av.Model(lam=50.0), integ, 20.0, a.threads)}
        print(f"    {integ:8s}: {stab[integ]['voronoi64']['dt']:.4g} (Voronoi, default model), "
              f"{stab[integ]['stiff_lambda50']['dt']:.4g} (stiff)", flush=True)
    stab["leimkuhler_matthews"] = stab["euler"]  # the same deterministic step

    dts = {i: [DT0 * m for m in MULTIPLES if DT0 * m <= stab[i]["voronoi64"]["dt"]] for i in INTEGRATORS}
    print("(a, c) deterministic relaxation", flush=True)
    strong_res = strong(tissue, model, dts, a.threads, repeats)
    print("(a') deterministic relaxation of the stiff tissue (λ = 50)", flush=True)
    stiff_dts = {i: [DT0 * m for m in (0.5, 1, 2, 4, 8, 20, 40, 100, 200)
                     if DT0 * m <= stab[i]["stiff_lambda50"]["dt"]] for i in INTEGRATORS}
    stiff_res = strong(stiff, av.Model(lam=50.0), stiff_dts, a.threads, repeats, label="(a')")

    print("(b) stationary observables at M = 0.01", flush=True)
    if a.quick:
        wtissue, t_warm, t_eq, t_measure, blocks = tissue, 20.0, 5.0, 100.0, 10
    else:
        wtissue, t_warm, t_eq, t_measure, blocks = av.Tissue.voronoi(144, periodic=True, seed=1), 50.0, 10.0, 500.0, 10
    weak_dts = {i: [dt for dt in dts[i] if dt <= 0.05 + 1e-12] for i in INTEGRATORS}
    weak_res = weak(wtissue, model, weak_dts, a.threads, t_warm, t_eq, t_measure, blocks)
    weak_res.update({"cells": wtissue.n_cells, "t_warm": t_warm, "t_equilibrate": t_eq, "t_measure": t_measure,
                     "blocks": blocks, "motility": 0.01})
    print("(b') harmonic regime: solid 8×8 honeycomb at M = 1e-3", flush=True)
    harm_dts = {i: [DT0 * m for m in (1, 4, 8, 20, 40, 60, 80) if DT0 * m <= stab[i]["voronoi64"]["dt"]]
                for i in INTEGRATORS}
    harm_res = harmonic(harm_dts, 400 if a.quick else 2000, a.threads)

    result = {"version": av.__version__, "quick": a.quick, "threads": a.threads, "repeats": repeats,
              "largest_stable_dt": stab, "strong": strong_res, "strong_stiff": stiff_res, "weak": weak_res,
              "harmonic": harm_res}
    fronts = {}
    for name, rows, key in (("strong", strong_res["rows"], "strong_error"), ("curve", strong_res["rows"], "curve_error"),
                            ("strong_stiff", stiff_res["rows"], "strong_error"),
                            ("weak_energy", weak_res["rows"], "energy_error"),
                            ("weak_shape", weak_res["rows"], "shape_error"),
                            ("weak_harmonic", harm_res["rows"], "excess_error")):
        pts = [(r["wall_s"], r[key], r["integrator"], r["dt"]) for r in rows]
        front = pareto(pts)
        fronts[name] = [{"wall_s": w, "error": e, "integrator": i, "dt": d} for w, e, i, d in front]
        print(f"Pareto front, {name}: " + ", ".join(f"{i} dt={d:.3g} ({e:.1e} in {w:.3f} s)" for w, e, i, d in front))
    result["pareto"] = fronts
    result["total_s"] = time.perf_counter() - started
    with open(os.path.join(a.out, "work_precision.json"), "w") as f:
        json.dump(result, f, indent=2, allow_nan=True)
    plot(result, os.path.join(a.out, "work_precision.png"))
    print(f"wrote {a.out}/work_precision.json and .png in {result['total_s']:.0f} s")


if __name__ == "__main__":
    main()

"""Randomised stress test of the engine's reliability promises (DESIGN §6).

Hundreds of seeded random scenes, each run long with the mesh invariants checked:

- mechanics: p0 in [3.3, 4.3], β log-uniform in [0.05, 0.5], γ = −2 β p0 (λ = A0 = η = 1);
- motility up to 0.1: uniform, exponential gradient or Gaussian hotspots, material or lab frame;
- dt from 1× to 4× the default 2.5e-3;
- free and periodic Voronoi tissues of 30–300 cells;
- with or without a pulsed body force ``f0 sin(k0 y + φ) x̂`` (``Simulation.set_body_force``);
- some with clamped vertices, a few with T1 disabled;
- integrators "euler", "leimkuhler_matthews" and "heun", and "implicit" on a few (shorter runs:
  it costs more per step);
- ``tissue.validate()`` (and NaN / inverted-cell checks) every ``--check-every`` (100) steps and at
  the end; a subset also runs with
  ``validate=True`` (every invariant after every step), and that run must be bitwise equal to
  the same scene without it.

Rules. A scene passes if it ends with a valid mesh, or if it stops with
``SimulationDivergedError`` whose message names the step, the time (= step · dt) and a vertex,
cell or edge by id, and after which the simulation holds the last valid step: finite positions,
a mesh that validates, positive areas, and positions bitwise equal to a fresh run of that many
steps. Everything else is a FAILURE: any other exception, a NaN/inf position, an inverted
(non-positive area) cell, an invalid mesh found by ``validate()``, a divergence message that does
not name what failed, a divergence under ``validate=True`` that reports an invalid mesh (the
engine's own guards let it through), or a ``validate=True`` run that differs from the plain one.
Valid runs that rejected more than 1 % of their moves (the hard-core guard) are listed as
"degraded": not a failure, but the dynamics were constrained.

Each scene is drawn from ``numpy.random.default_rng([seed, index])``, so scene ``i`` is the same
whatever ``--n`` is; rerun one with ``--only i``.

    python benchmarks/stress_test.py --n 300 --seed 0 --out out/stress      # full: 2e4 steps each
    python benchmarks/stress_test.py --quick --out out/stress               # 60 scenes, 2e3 steps
    python benchmarks/stress_test.py --seed 0 --only 17 --steps 20000       # one scene again
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import sys
import time
import traceback
from typing import Any

import activevertex as av
import numpy as np
from activevertex.exceptions import SimulationDivergedError

DT0 = 2.5e-3
DIVERGED_RE = re.compile(r"^simulation diverged at step (\d+) \(time ([^)]+)\): (.+)$", re.DOTALL)
#: The message must name what failed by stable id: "vertex 12", "cell 7", "edge (3, 4)".
NAMES_RE = re.compile(r"\b(vertex|vertices|cell|cells|edge|edges)\s+\(?\d+")
DEGRADED_FRACTION = 0.01


# ---- scenes -------------------------------------------------------------------------------
def make_scene(seed: int, index: int) -> dict[str, Any]:
    """Parameters of scene ``index`` (plain JSON types), from ``default_rng([seed, index])``."""
    rng = np.random.default_rng([seed, index])
    p0 = float(rng.uniform(3.3, 4.3))
    beta = float(np.exp(rng.uniform(np.log(0.05), np.log(0.5))))
    periodic = bool(rng.random() < 0.5)
    n_cells = int(rng.integers(30, 301))
    aspect = float(rng.choice([1.0, 1.0, 1.5, 2.0, 3.0]))
    m = float(rng.choice([0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]) * np.exp(rng.uniform(np.log(1e-3), np.log(0.1))))
    kind = str(rng.choice(["uniform", "exponential", "hotspots"]))
    field: dict[str, Any] = {"kind": kind, "m": m}
    if kind == "exponential":
        field.update(length=float(rng.uniform(2.0, 15.0)), angle=float(rng.uniform(0, 2 * np.pi)))
    elif kind == "hotspots":
        k = int(rng.integers(1, 5))
        field.update(centers=rng.uniform(0.1, 0.9, size=(k, 2)).tolist(),  # fractions of the bbox
                     sigmas=rng.uniform(1.0, 4.0, size=k).tolist(), background=float(rng.uniform(0, 0.2)))
    body = None
    if rng.random() < 0.35:
        body = {"f0": float(rng.uniform(0.005, 0.08)), "waves": int(rng.integers(1, 4)),
                "phase": float(rng.uniform(0, 2 * np.pi)), "tau_on": float(rng.uniform(0.5, 10.0)),
                "tau_off": float(rng.uniform(0.5, 10.0)), "t_start": float(rng.uniform(0.0, 5.0))}
    u = rng.random()
    integrator = "euler" if u < 0.45 else "leimkuhler_matthews" if u < 0.55 else "heun" if u < 0.92 else "implicit"
    return {
        "seed": seed, "index": index, "p0": p0, "beta": beta, "gamma": -2 * beta * p0,
        "periodic": periodic, "n_cells": n_cells, "aspect": aspect, "tissue_seed": int(rng.integers(2**31)),
        "motility": field, "frame": str(rng.choice(["material", "lab"])),
        "dt": DT0 * float(rng.choice([1.0, 1.5, 2.0, 3.0, 4.0])),
        "integrator": integrator,
        "t1_length": 0.0 if rng.random() < 0.05 else float(rng.uniform(0.03, 0.1)),
        "t2_area": float(rng.choice([0.0, 0.05, 0.05, 0.05, 0.1])),
        "body_force": body,
        "clamp_fraction": float(rng.choice([0.0] * 9 + [0.1])),
        "validate_every_step": bool(rng.random() < 0.15),
        "noise_seed": int(rng.integers(2**31)),
    }


def motility_field(spec: dict[str, Any], tissue: av.Tissue) -> Any:
    m = spec["m"]
    if spec["kind"] == "uniform":
        return m
    v = tissue.vertices
    lo, hi = v.min(axis=0), v.max(axis=0)
    if spec["kind"] == "exponential":
        d = (math.cos(spec["angle"]), math.sin(spec["angle"]))
        # origin at the bbox corner the direction points away from: M = m there, decaying inwards
        origin = (lo[0] if d[0] >= 0 else hi[0], lo[1] if d[1] >= 0 else hi[1])
        return av.motility.ExponentialGradient(m0=m, length=spec["length"], origin=tuple(map(float, origin)),
                                               direction=d)
    centers = [tuple(map(float, lo + np.asarray(c) * (hi - lo))) for c in spec["centers"]]
    return av.motility.Hotspots(centers=centers, amplitudes=[m] * len(centers), sigmas=spec["sigmas"],
                                background=spec["background"] * m)


def build(scene: dict[str, Any], *, validate: bool, threads: int = 1, t1_crossing: bool | None = None) -> av.Simulation:
    tissue = av.Tissue.voronoi(scene["n_cells"], aspect=scene["aspect"], periodic=scene["periodic"],
                               seed=scene["tissue_seed"])
    model = av.Model(beta=scene["beta"], gamma=scene["gamma"])
    sim = av.Simulation(tissue, model, dt=scene["dt"], motility=motility_field(scene["motility"], tissue),
                        integrator=scene["integrator"], seed=scene["noise_seed"], t1_length=scene["t1_length"],
                        t2_area=scene["t2_area"], threads=threads, frame=scene["frame"], validate=validate,
                        t1_crossing=t1_crossing)
    if scene["body_force"] is not None:
        b = scene["body_force"]
        ly = tissue.box[1] if tissue.periodic else float(np.ptp(tissue.vertices[:, 1]))
        sim.set_body_force(b["f0"], 2 * np.pi * b["waves"] / ly, phase=b["phase"], tau_on=b["tau_on"],
                           tau_off=b["tau_off"], t_start=b["t_start"])
    if scene["clamp_fraction"] > 0:
        ids = tissue.vertex_ids
        if tissue.periodic:
            pick = np.random.default_rng([scene["noise_seed"], 1]).random(len(ids)) < scene["clamp_fraction"]
        else:
            pick = tissue.boundary_vertices()
        sim.clamp(ids[pick])
    return sim


def steps_for(scene: dict[str, Any], steps: int) -> int:
    """Steps of this scene: the implicit integrator and the debug mode run a quarter."""
    if scene["integrator"] == "implicit" or scene["validate_every_step"]:
        return max(100, steps // 4)
    return steps


def reproducer(scene: dict[str, Any], steps: int) -> str:
    return (f"python benchmarks/stress_test.py --seed {scene['seed']} --only {scene['index']} "
            f"--steps {steps}")


def snippet(scene: dict[str, Any], steps: int) -> str:
    """Standalone Python that runs the scene with a mesh check after every step."""
    tissue = av.Tissue.voronoi(scene["n_cells"], aspect=scene["aspect"], periodic=scene["periodic"],
                               seed=scene["tissue_seed"])
    field = motility_field(scene["motility"], tissue)
    motility = repr(field) if isinstance(field, float) else f"av.motility.{field!r}"
    lines = ["import numpy as np", "import activevertex as av",
             (f"t = av.Tissue.voronoi({scene['n_cells']}, aspect={scene['aspect']}, periodic={scene['periodic']}, "
              f"seed={scene['tissue_seed']})"),
             (f"sim = av.Simulation(t, av.Model(beta={scene['beta']!r}, gamma={scene['gamma']!r}), "
              f"dt={scene['dt']!r}, motility={motility}, integrator={scene['integrator']!r}, "
              f"seed={scene['noise_seed']}, t1_length={scene['t1_length']!r}, t2_area={scene['t2_area']!r}, "
              f"threads=1, frame={scene['frame']!r})")]
    if scene["body_force"] is not None:
        b = scene["body_force"]
        ly = tissue.box[1] if tissue.periodic else float(np.ptp(tissue.vertices[:, 1]))
        lines.append(f"sim.set_body_force({b['f0']!r}, {2 * np.pi * b['waves'] / ly!r}, phase={b['phase']!r}, "
                     f"tau_on={b['tau_on']!r}, tau_off={b['tau_off']!r}, t_start={b['t_start']!r})")
    if scene["clamp_fraction"] > 0:
        lines.append("ids = t.vertex_ids")
        lines.append(f"sim.clamp(ids[np.random.default_rng([{scene['noise_seed']}, 1]).random(len(ids)) < "
                     f"{scene['clamp_fraction']}])" if tissue.periodic else "sim.clamp(ids[t.boundary_vertices()])")
    lines += [f"for _ in range({steps}):", "    sim.run_steps(1)",
              "    sim.tissue.validate()  # raises InvalidMeshError at the first invalid step"]
    return "\n".join(lines)


# ---- checks -------------------------------------------------------------------------------
def mesh_problem(sim: av.Simulation) -> str | None:
    """What is wrong with the simulation's current state, or None."""
    t = sim.tissue
    v = t.vertices
    if not np.isfinite(v).all():
        bad = int(t.vertex_ids[~np.isfinite(v).all(axis=1)][0])
        return f"non-finite position (vertex {bad})"
    a = t.areas()
    if len(a) and a.min() <= 0:
        return f"inverted cell {int(t.cell_ids[int(np.argmin(a))])} (area {a.min():.3e})"
    try:
        t.validate()
    except Exception as e:  # noqa: BLE001 - any failure of validate is the finding
        return f"invalid mesh ({type(e).__name__}: {e})"
    if not math.isclose(sim.time, sim.step * sim.dt, rel_tol=1e-12, abs_tol=1e-12):
        return f"time {sim.time} != step {sim.step} * dt {sim.dt}"
    return None


def divergence_problems(msg: str, sim: av.Simulation, validate: bool) -> list[str]:
    """Problems with a SimulationDivergedError message and the state it left."""
    out = []
    m = DIVERGED_RE.match(msg)
    if m is None:
        return [f"message does not name step and time: {msg!r}"]
    step, what = int(m.group(1)), m.group(3)
    try:
        t = float(m.group(2))
    except ValueError:
        return [f"time in the message is not a number: {msg!r}"]
    if step != sim.step:
        out.append(f"message names step {step} but the simulation holds step {sim.step}")
    if not math.isclose(t, step * sim.dt, rel_tol=1e-9, abs_tol=1e-12):
        out.append(f"message time {t} != step {step} * dt {sim.dt}")
    if not NAMES_RE.search(what):
        out.append(f"message names no vertex, cell or edge: {what!r}")
    if validate and "invalid mesh" in what:
        out.append(f"invariant violated after a step, caught only by validate=True: {what!r}")
    p = mesh_problem(sim)
    if p is not None:
        out.append(f"state after the divergence: {p}")
    return out


def run_scene(scene: dict[str, Any], steps: int, check_every: int, threads: int = 1) -> dict[str, Any]:
    """Run one scene; returns its record (outcome "valid", "diverged" or "failure")."""
    n = steps_for(scene, steps)
    rec: dict[str, Any] = {"scene": scene, "steps_planned": n, "reproducer": reproducer(scene, steps)}
    validate = scene["validate_every_step"]
    t0 = time.perf_counter()
    problems: list[str] = []
    sim = None
    try:
        sim = build(scene, validate=validate, threads=threads)
        rec["n_vertices"] = sim.tissue.n_vertices
        done = 0
        while done < n:
            k = min(check_every, n - done)
            sim.run_steps(k)
            done += k
            p = mesh_problem(sim)
            if p is not None:
                problems.append(f"after step {sim.step}: {p}")
                break
        rec["outcome"] = "valid"
    except SimulationDivergedError as e:
        rec["outcome"] = "diverged"
        rec["message"] = str(e)
        problems += divergence_problems(str(e), sim, validate)
        if not problems:  # the state must be the last valid step: a fresh run of sim.step steps
            fresh = build(scene, validate=False, threads=threads)
            with contextlib.suppress(SimulationDivergedError):  # an unstable explicit step stops it after its steps
                fresh.run_steps(sim.step)
            if not np.array_equal(fresh.tissue.vertices, sim.tissue.vertices):
                problems.append(f"state after the divergence differs from a fresh run of {sim.step} steps")
    except Exception as e:  # noqa: BLE001 - any other exception is a failure to report
        rec["outcome"] = "failure"
        rec["message"] = f"{type(e).__name__}: {e}"
        rec["traceback"] = traceback.format_exc(limit=4)
    rec["seconds"] = time.perf_counter() - t0
    if sim is not None:
        rec["steps_done"] = sim.step
        rec["counters"] = sim.counters
        rec["n_cells_end"] = sim.tissue.n_cells
        if rec["outcome"] == "valid" and validate:
            # The debug mode must not change the trajectory.
            plain = build(scene, validate=False, threads=threads)
            plain.run_steps(sim.step)
            if not np.array_equal(plain.tissue.vertices, sim.tissue.vertices):
                problems.append("validate=True changed the trajectory")
    if problems:
        rec["outcome"] = "failure"
        rec["problems"] = problems
    if rec["outcome"] == "valid":
        c = rec["counters"]
        rec["degraded"] = c["moves_rejected"] > DEGRADED_FRACTION * max(1, rec["steps_done"])
    return rec


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    count = {k: sum(r["outcome"] == k for r in records) for k in ("valid", "diverged", "failure")}
    tot = {k: int(sum(r.get("counters", {}).get(k, 0) for r in records))
           for k in ("t1", "t1_boundary", "t2", "folds_reverted", "substeps", "moves_rejected", "detached")}
    return {"scenes": len(records), **count, "degraded": sum(bool(r.get("degraded")) for r in records),
            "steps": int(sum(r.get("steps_done", 0) for r in records)),
            "validated_every_step": sum(r["scene"]["validate_every_step"] for r in records),
            "by_integrator": {i: sum(r["scene"]["integrator"] == i for r in records)
                              for i in ("euler", "leimkuhler_matthews", "heun", "implicit")},
            "events": tot, "seconds": float(sum(r["seconds"] for r in records))}


def describe(scene: dict[str, Any]) -> str:
    f = scene["motility"]
    return (f"#{scene['index']}: {'periodic' if scene['periodic'] else 'free'} {scene['n_cells']} cells, "
            f"p0={scene['p0']:.2f} beta={scene['beta']:.3f}, M={f['m']:.3g} {f['kind']} ({scene['frame']}), "
            f"dt={scene['dt']:.4g}, {scene['integrator']}, t1={scene['t1_length']:.3f}, t2={scene['t2_area']}, "
            f"body={'yes' if scene['body_force'] else 'no'}, clamp={scene['clamp_fraction']}, "
            f"validate={scene['validate_every_step']}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=None, help="number of scenes (default 300; --quick: 60)")
    p.add_argument("--seed", type=int, default=0, help="seed of the scene generator")
    p.add_argument("--steps", type=int, default=None, help="steps per scene (default 20000; --quick: 2000)")
    p.add_argument("--check-every", type=int, default=None, help="steps between state checks (default 100)")
    p.add_argument("--quick", action="store_true", help="60 scenes of 2000 steps")
    p.add_argument("--only", type=int, nargs="+", help="run only these scene indices (reproduce a failure)")
    p.add_argument("--snippet", action="store_true",
                   help="print standalone Python for the --only scenes instead of running them")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", help="directory for stress_test.json")
    a = p.parse_args(argv)
    n = a.n if a.n is not None else (60 if a.quick else 300)
    steps = a.steps if a.steps is not None else (2000 if a.quick else 20000)
    for name, val in (("--n", n), ("--steps", steps), ("--threads", a.threads)):
        if val < 1:
            p.error(f"{name} must be a positive integer, got {val}")
    check_every = a.check_every if a.check_every is not None else 100
    if check_every < 1:
        p.error(f"--check-every must be a positive integer, got {check_every}")
    indices = a.only if a.only else list(range(n))
    if a.snippet:
        for i in indices:
            sc = make_scene(a.seed, i)
            print(f"# scene {i} of seed {a.seed}: {describe(sc)}\n{snippet(sc, steps_for(sc, steps))}\n")
        return 0
    records = []
    t_start = time.perf_counter()
    for i in indices:
        scene = make_scene(a.seed, i)
        r = run_scene(scene, steps, check_every, a.threads)
        records.append(r)
        tag = r["outcome"].upper() if r["outcome"] == "failure" else r["outcome"]
        extra = f"  {r.get('message', '')[:110]}" if r["outcome"] != "valid" else (
            "  (degraded: {} moves rejected)".format(r["counters"]["moves_rejected"]) if r.get("degraded") else "")
        print(f"[{len(records):>3}/{len(indices)}] {tag:<8} {r['seconds']:6.1f}s  {describe(scene)}{extra}", flush=True)
        for prob in r.get("problems", []):
            print(f"          problem: {prob}", flush=True)
    s = summarise(records)
    print(f"\n{s['scenes']} scenes, {s['steps']:.3e} steps in {time.perf_counter() - t_start:.0f} s: "
          f"{s['valid']} valid, {s['diverged']} diverged with a clear error, {s['failure']} FAILURES "
          f"({s['degraded']} valid but degraded: > {DEGRADED_FRACTION:.0%} of moves rejected)")
    print(f"events: {s['events']}")
    for r in records:
        if r["outcome"] == "failure":
            print(f"FAILURE {describe(r['scene'])}\n  {r.get('message', '')}\n  {r.get('problems', '')}\n"
                  f"  reproduce: {r['reproducer']}")
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        path = os.path.join(a.out, "stress_test.json")
        with open(path + ".tmp", "w") as f:
            json.dump({"version": av.__version__, "args": {"n": n, "seed": a.seed, "steps": steps,
                                                          "check_every": check_every, "only": a.only},
                       "summary": s, "records": records}, f, indent=1)
        os.replace(path + ".tmp", path)
        print(f"wrote {path}")
    return 1 if s["failure"] else 0


if __name__ == "__main__":
    sys.exit(main())

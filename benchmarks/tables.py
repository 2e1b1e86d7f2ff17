"""Markdown tables of the documentation's performance and validation pages, from the benchmark
scripts' JSON output.

The JSON files a benchmark script writes (``--out``) are kept in ``benchmarks/results/`` under
the script's name (``features.json``, ``throughput.json``, ``scaling.json``,
``work_precision.json``, ``stress_test.json``, ``protocol_dt.json``, ``t1_reference.json``,
``flip_flops.json``); ``runs.json`` beside them
says, for each, the command that wrote it, the date, the commit and the machine. The docs build
(``docs/conf.py``) calls :func:`write_docs_tables`, which renders one Markdown file per result
into ``docs/_generated/``; the pages include them. A result that is missing renders as a note
saying so, never as made-up numbers. By hand::

    python benchmarks/tables.py              # print every table
    python benchmarks/tables.py features     # one of them

A new run replaces the file in ``benchmarks/results/`` and its entry in ``runs.json``; the old
numbers, if they are worth keeping, go to ``benchmarks/RESULTS.md`` with their command and date.
"""

from __future__ import annotations

import json
import math
import pathlib
import sys
from collections.abc import Callable
from typing import Any

RESULTS = pathlib.Path(__file__).resolve().parent / "results"


def _load(name: str) -> Any:
    path = RESULTS / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def _runs() -> dict[str, Any]:
    return _load("runs") or {}


def _e(x: float, digits: int = 3) -> str:
    """``2.52 × 10⁷`` style."""
    if x is None or not math.isfinite(x):
        return "–"
    if x == 0:
        return "0"
    exp = math.floor(math.log10(abs(x)))
    if -2 <= exp <= 3:
        return f"{x:.{digits}g}"
    sup = str(exp).translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))
    return f"{x / 10**exp:.{digits}g} × 10{sup}"


def _g(x: float | None, digits: int = 3) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def provenance(name: str) -> str:
    """One line: the command, date, commit and machine of a result (from ``runs.json``)."""
    r = _runs().get(name)
    if r is None:
        return f"*No record of the run that wrote `{name}.json` in `benchmarks/results/runs.json`.*"
    note = f" {r['note']}" if r.get("note") else ""
    return (f"From `{r['command']}` on {r['date']} at commit {r['commit']}, on {r['machine']}; "
            f"`benchmarks/results/{name}.json`.{note}")


def _missing(name: str, script: str) -> str:
    return (f"*No JSON result of `benchmarks/{script}` is recorded in `benchmarks/results/{name}.json`; "
            f"the figures of its last runs, with their commands, are in `benchmarks/RESULTS.md`.*")


# ---- performance ---------------------------------------------------------------------------------

def throughput() -> str:
    d = _load("throughput")
    if d is None:
        return _missing("throughput", "throughput.py")
    by: dict[int, dict[int, dict[str, Any]]] = {}
    for r in d["rows"]:
        by.setdefault(r["cells"], {})[r["threads"]] = r
    lines = ["| cells | vertices | 1 thread (vertex-steps/s) | ns per vertex-step | 2 threads | speed-up |",
             "|---|---|---|---|---|---|"]
    for n in sorted(by):
        one, two = by[n].get(1), by[n].get(2)
        sp = one["median_s"] / two["median_s"] if one and two else None
        lines.append(f"| {n} | {(one or two)['vertices']} | {_e(one['vertex_steps_per_s']) if one else '–'} | "
                     f"{one['s_per_vertex_step'] * 1e9:.1f} | {_e(two['vertex_steps_per_s']) if two else '–'} | "
                     f"{_g(sp)} |" if one else f"| {n} | – | – | – | – | – |")
    lin = d.get("linear_cost", {})
    if lin.get("checked"):
        lines += ["", f"Cost per vertex-step on one thread, largest over smallest: {lin['max_over_min']:.2f} "
                      f"({'linear' if lin['linear'] else 'not linear'} within the factor {lin['factor']:g})."]
    ty = d.get("tyssue")
    if ty and "skipped" not in ty:
        lines += ["", f"tyssue {ty['tyssue_version']}, {ty['cells']} cells, deterministic Euler, one thread: "
                      f"{_e(ty['tyssue_vertex_steps_per_s'])} vertex-steps/s; ours {_e(ty['ours_deterministic_vertex_steps_per_s'])} "
                      f"(**{ty['ratio_deterministic']:.0f}×**); ours with noise and T1 "
                      f"{_e(ty['ours_noise_t1_vertex_steps_per_s'])} ({ty['ratio_noise_t1_vs_tyssue_deterministic']:.0f}×)."]
    return "\n".join(lines + ["", provenance("throughput")])


def features() -> str:
    d = _load("features")
    if d is None:
        return _missing("features", "features.py")
    lines = [f"{d['cells']}-cell periodic honeycomb, {d['vertices']} vertices, one thread, medians of "
             f"{d['repeats']} interleaved repeats.", "",
             "| configuration | vertex-steps/s | cost vs deterministic | compared with | cost vs that |",
             "|---|---|---|---|---|"]
    for r in d["rows"]:
        same = r["reference"] == d["rows"][0]["name"]
        ref, cost = ("", "") if same else (r["reference"], f"{r['cost_vs_reference']:.2f}")
        lines.append(f"| {r['name']} | {_e(r['vertex_steps_per_s'])} | {r['cost_vs_baseline']:.2f} | {ref} | {cost} |")
    lines += ["", "| \"pays only for what it uses\" check | speed ratio | holds |", "|---|---|---|"]
    for c in d["checks"]:
        lines.append(f"| {c['check']} | {c['speed_ratio_a_over_b']:.2f} | {'yes' if c['holds'] else '**no**'} |")
    lines += ["", f"\"About equal\" means within ±{d['tolerance']:.0%}."]
    return "\n".join(lines + ["", provenance("features")])


def scaling() -> str:
    d = _load("scaling")
    if d is None:
        return _missing("scaling", "scaling.py")
    n = len(d["wall"]["1"])
    lines = [f"The fluid profiling workload (4096 cells, M = 0.01, T1 at 0.04), {n} alternated rounds; medians.", "",
             "| threads | vertex-steps/s (wall) | per CPU-second |", "|---|---|---|"]
    for th in ("1", "2"):
        lines.append(f"| {th} | {_e(d['wall_median'][th])} | {_e(d['cpu_median'][th])} |")
    lines += ["", f"Two-thread speed-up **{d['speed_up_2_threads']:.2f}×**, against the host's ceiling in the same "
                  f"rounds (two one-thread processes at once over one alone) of {d['ceiling_2_processes']:.2f}×."]
    return "\n".join(lines + ["", provenance("scaling")])


# ---- validation ----------------------------------------------------------------------------------

def stable_dt() -> str:
    d = _load("work_precision")
    if d is None:
        return _missing("work_precision", "work_precision.py")
    lines = ["| integrator | largest stable dt, Voronoi 64 cells (default model) | largest stable dt, stiff (λ = 50) |",
             "|---|---|---|"]
    for name, v in d["largest_stable_dt"].items():
        cells = []
        for scene in ("voronoi64", "stiff_lambda50"):
            s = v[scene]
            cells.append(f"≥ {s['dt']:.3g} (the search's cap)" if s.get("capped") else f"{s['dt']:.3g}")
        lines.append(f"| `{name}` | {cells[0]} | {cells[1]} |")
    return "\n".join(lines + ["", provenance("work_precision")])


def _rows_at(rows: list[dict[str, Any]], dts: list[float]) -> dict[str, dict[float, dict[str, Any]]]:
    out: dict[str, dict[float, dict[str, Any]]] = {}
    for r in rows:
        for dt in dts:
            if math.isclose(r["dt"], dt, rel_tol=1e-9):
                out.setdefault(r["integrator"], {})[dt] = r
    return out


def strong_error() -> str:
    d = _load("work_precision")
    if d is None:
        return _missing("work_precision", "work_precision.py")
    dts = sorted({r["dt"] for r in d["strong"]["rows"]})
    lines = [f"Deterministic relaxation of a 64-cell tissue to t = 5, error against Heun at "
             f"dt = {d['strong']['reference_dt']:g}: strong error (wall time).", "",
             "| integrator | " + " | ".join(f"dt = {dt:g}" for dt in dts) + " |", "|---" * (len(dts) + 1) + "|"]
    for name, by in _rows_at(d["strong"]["rows"], dts).items():
        lines.append(f"| `{name}` | " + " | ".join(
            f"{_e(by[dt]['strong_error'], 2)} ({by[dt]['wall_s'] * 1e3:.1f} ms)" if dt in by else "–" for dt in dts) + " |")
    return "\n".join(lines + ["", provenance("work_precision")])


def harmonic() -> str:
    d = _load("work_precision")
    if d is None:
        return _missing("work_precision", "work_precision.py")
    h = d["harmonic"]
    rows = h["rows"]
    dts = sorted({r["dt"] for r in rows})
    ref, ref_se = h.get("excess_extrapolated", [math.nan, math.nan])
    lines = [f"Mean excess energy ⟨U − U_min⟩/M of a solid {h.get('cells', 64)}-cell honeycomb at "
             f"M = {h.get('motility', 1e-3):g} (equipartition over its stiff modes), ± its standard error; "
             f"the dt → 0 extrapolation is {ref:.1f} ± {ref_se:.1f}.", "",
             "| integrator | " + " | ".join(f"dt = {dt:g}" for dt in dts) + " |", "|---" * (len(dts) + 1) + "|"]
    for name, by in _rows_at(rows, dts).items():
        lines.append(f"| `{name}` | " + " | ".join(
            f"{by[dt]['excess']:.1f} ± {by[dt]['excess_se']:.1f}" if dt in by else "–" for dt in dts) + " |")
    return "\n".join(lines + ["", provenance("work_precision")])


def stress_test() -> str:
    d = _load("stress_test")
    if d is None:
        return _missing("stress_test", "stress_test.py")
    s, a = d["summary"], d["args"]
    ev = s["events"]
    lines = ["| scenes | steps each | valid | diverged with a clear error | failures | degraded (> 1 % of moves rejected) |",
             "|---|---|---|---|---|---|",
             f"| {s['scenes']} | {a['steps']} | {s['valid']} | {s['diverged']} | **{s['failure']}** | {s['degraded']} |",
             "", "| events over all scenes | count |", "|---|---|"]
    lines += [f"| {k.replace('_', ' ')} | {v} |" for k, v in ev.items()]
    lines += ["", "Integrators drawn: " + ", ".join(f"`{k}` {v}" for k, v in s["by_integrator"].items())
              + f"; {s['validated_every_step']} scenes checked every step."]
    return "\n".join(lines + ["", provenance("stress_test")])


def _pm(v: float, e: float | None) -> str:
    return _g(v) if e is None or not math.isfinite(e) else f"{_g(v)} ± {_g(e, 2)}"


def protocol_dt() -> str:
    d = _load("protocol_dt")
    if d is None or not d.get("observables"):
        return _missing("protocol_dt", "protocol_dt.py")
    factors = d["factors"]
    head = ["protocol", "observable"] + [f"{f:g}×" for f in factors] + ["slope z (all steps)", "largest dt"]
    lines = ["Each observable at dt = 2.5e-3 × the column's factor (the same seeds at each dt), ± the "
             "standard error over members; *slope z*: the weighted straight line's slope over its error, "
             "over every step; *largest dt*: the largest step up to which no fit from the study's step "
             "shows a slope at 2σ.", "", "| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for o in d["observables"]:
        by = dict(zip(o["dt"], zip(o["value"], o["err"])))
        cells = [o["case"], o["observable"]]
        cells += [_pm(*by[d["study_dt"] * f]) if d["study_dt"] * f in by else "–" for f in factors]
        last = o["fits"][-1] if o["fits"] else None
        full = last is not None and last["up_to"] == max(o["dt"])
        cells.append(f"{last['z']:+.1f}" if full else (f"{last['z']:+.1f} (to {last['up_to']:g})" if last else "–"))
        cells.append(_g(o["largest_dt"]) if o["largest_dt"] else "–")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines + ["", provenance("protocol_dt")])


def t1_reference() -> str:
    d = _load("t1_reference")
    if d is None or not d.get("scenes"):
        return _missing("t1_reference", "t1_reference.py")
    lines = []
    for scene, kinds in d["scenes"].items():
        for kind, r in kinds.items():
            f = r["fit"]
            lines += [f"**{scene}, {kind} rate** (T1 per cell per time unit): dt → 0 reference "
                      f"{_pm(f['r0'], f['r0_err'])} (fit of {len(f['fitted_dts'])} finest steps, "
                      f"χ² = {f['chi2']:.2f} for {f['dof']} dof).", "",
                      "| dt | end of step | bias | with crossings (default) | bias |", "|---|---|---|---|---|"]
            cross = {x["dt"]: x for x in r["crossing_rows"]}
            for x in r["rows"]:
                c = cross.get(x["dt"])
                cells = [_g(x["dt"]), _pm(x["rate"], x["rate_err"]), f"{100 * x['bias']:+.1f} %"]
                cells += ([_pm(c["rate"], c["rate_err"]), f"{100 * c['bias']:+.1f} ± {100 * c['bias_err']:.1f} %"]
                          if c else ["–", "–"])
                lines.append("| " + " | ".join(cells) + " |")
            lines.append("")
    return "\n".join(lines + [provenance("t1_reference")])


def flip_flops() -> str:
    d = _load("flip_flops")
    if d is None or not d.get("rows"):
        return _missing("flip_flops", "flip_flops.py")
    lines = [f"{d['members']} members of {d['duration']:g} time units each; ± the standard error.", "",
             "| scene | M | window | raw T1 rate | net T1 rate | flip-flop fraction |", "|---|---|---|---|---|---|"]
    for r in d["rows"]:
        lines.append(f"| {r['scene']} | {r['motility']:g} | {r['window']:g} | {_pm(r['raw'], r['raw_err'])} | "
                     f"{_pm(r['net'], r['net_err'])} | {100 * r['flip_flop_fraction']:.0f} % |")
    return "\n".join(lines + ["", provenance("flip_flops")])


TABLES: dict[str, Callable[[], str]] = {
    "throughput": throughput, "features": features, "scaling": scaling, "stable_dt": stable_dt,
    "strong_error": strong_error, "harmonic": harmonic, "stress_test": stress_test, "protocol_dt": protocol_dt,
    "t1_reference": t1_reference, "flip_flops": flip_flops,
}


def write_docs_tables(out: pathlib.Path) -> None:
    """Write ``out/<table>.md`` for every table (only files whose text changed are rewritten)."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, fn in TABLES.items():
        path = out / f"{name}.md"
        text = fn() + "\n"
        if not path.exists() or path.read_text() != text:
            path.write_text(text)


if __name__ == "__main__":
    for name in sys.argv[1:] or list(TABLES):
        print(f"## {name}\n\n{TABLES[name]()}\n")

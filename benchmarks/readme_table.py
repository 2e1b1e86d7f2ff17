"""The README's reproduction table, generated from a run's ``summary.json``.

``activevertex reproduce`` writes ``DIR/summary.json`` (one key per figure, each with its
``findings``, and ``meta``). This script keeps the findings and the run's description in a
small record (``--save``; the committed one is ``benchmarks/results/reproduce_quick.json``),
renders them as a Markdown table (one row per finding of the study: the panel, the finding,
our numbers with their standard errors, the verdict) and writes it into the README between
the markers ``<!-- reproduction-table:start -->`` and ``<!-- reproduction-table:end -->``.
``tests/test_readme.py`` checks that the README's table is this script's output for the
committed record::

    activevertex reproduce --quick --out out
    python benchmarks/readme_table.py out/summary.json --save benchmarks/results/reproduce_quick.json --readme README.md
    python benchmarks/readme_table.py benchmarks/results/reproduce_quick.json     # print the table
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import pathlib
import re
import subprocess
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parents[1]
START, END = "<!-- reproduction-table:start -->", "<!-- reproduction-table:end -->"

# Which numbers of each finding the table shows (all of them are in the record and in the
# run's report.md). A finding not listed shows its first two numeric fields.
SHOW: dict[str, list[str]] = {
    "explant_shortens": ["length_ratio"],
    "pear_shape": ["width_ratio"],
    "rounding_faster_with_motility": ["motility", "time_to_0_9"],
    "most_motile_becomes_round": ["final_circularity"],
    "tau_alpha_falls_with_motility": ["motility", "tau_alpha"],
    "viscosity_falls_with_motility": ["motility", "viscosity"],
    "t1_rise_with_motility": ["motility", "count_final"],
    "biphasic_relaxation": ["tau_fast", "tau_slow"],
    "tau_s_falls_with_motility": ["motility", "tau_s"],
    "residual_stress_falls_with_motility": ["motility", "late_stress"],
    "loss_exceeds_storage_at_low_omega": ["motility", "z"],
    "storage_exceeds_loss_at_high_omega": ["motility", "z"],
    "tan_delta_falls_with_omega": ["motility", "per_motility"],
    "tau_V_falls_with_motility": ["motility", "tau_V"],
    "timescale_ordering": ["motility", "tau_alpha", "tau_s", "tau_V"],
    "long_wavelength_imprinted_at_high_motility": ["motility", "amplitude"],
    "short_wavelength_erased": ["amplitude_short", "amplitude_long"],
    "amplitude_grows_linearly_with_motility": ["fit_r2"],
    "power_law_in_k0": ["exponent", "theory_with_friction"],
    "bulk_rotation_at_low_motility": ["motility", "rotation_deg", "rotation_control_deg"],
    "protrusions_at_hotspots": ["n_protrusions", "protrusion_hotspots", "protrusion_control"],
    "no_protrusions_without_hotspots": ["n_protrusions_control"],
    "outgrowths_grow": ["amplitude_middle", "amplitude_end"],
}
LABEL = {"time_to_0_9": "t(C = 0.9)", "count_final": "T1s", "z": "(G″ − G′)/σ", "fit_r2": "linear R²",
         "per_motility": "falls at each M", "late_stress": "late stress", "tau_V": "τ_V", "tau_s": "τ_s",
         "tau_alpha": "τ_α", "tau_fast": "τ_fast", "tau_slow": "τ_slow", "motility": "M"}
META = {"holds", "study", "figure", "note", "test", "measure"}


def _num(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if abs(v) >= 1000:
        return f"{round(v):,}".replace(",", "\u2009")
    if v != 0 and abs(v) < 0.01:
        return f"{v:.{digits - 1}e}".replace("e-0", "e-")
    return f"{v:.{digits}g}"


def _pm(v: Any, err: Any) -> str:
    return f"{_num(v)} ± {_num(err, 2)}"


def _value(f: dict[str, Any], key: str) -> str:
    v, err = f.get(key), f.get(f"{key}_err")
    if key == "motility":
        return " / ".join(f"{m:g}" for m in v)
    if isinstance(v, list):
        if err is not None and isinstance(err, list) and len(err) == len(v):
            return " / ".join(_pm(a, b) for a, b in zip(v, err))
        return " / ".join(_num(a) for a in v)
    if err is not None and not isinstance(err, (list, dict)):
        return _pm(v, err)
    return _num(v)


def _fields(key: str, f: dict[str, Any]) -> list[str]:
    if key in SHOW:
        return [k for k in SHOW[key] if k in f]
    plain = [k for k, v in f.items() if k not in META and not k.endswith("_err") and not isinstance(v, dict)]
    return plain[:2]


def _label(key: str, f: dict[str, Any]) -> str:
    if key == "z":
        return "(G″ − G′)/σ" if "loss_exceeds" in f.get("_name", "") else "(G′ − G″)/σ"
    return LABEL.get(key, key.replace("_", " "))


def record(summary: dict[str, Any], note: str = "") -> dict[str, Any]:
    """The findings and run description of a ``summary.json``, with the date, the commit and a
    note on the machine. The output directory of the command is written as ``out``."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    meta = dict(summary.get("meta", {}))
    meta["command"] = re.sub(r"--out\s+\S+", "--out out", meta.get("command", ""))
    return {"date": datetime.date.today().isoformat(), "commit": commit, "machine": note, "meta": meta,
            "findings": {name: fig.get("findings", {}) for name, fig in summary.items() if name != "meta"}}


def table(rec: dict[str, Any]) -> str:
    """The Markdown table of a record (see :func:`record`)."""
    meta = rec["meta"]
    n_all = sum(len(f) for f in rec["findings"].values())
    n_yes = sum(bool(x["holds"]) for f in rec["findings"].values() for x in f.values())
    scale = "quick" if meta.get("quick") else "full"
    machine = f" {rec['machine']}" if rec.get("machine") else ""
    lines = [f"**{n_yes} of {n_all} findings reproduced** by `{meta.get('command', 'activevertex reproduce')}` "
             f"({scale} scale, seed {meta.get('seed')}, {meta.get('workers')} workers, "
             f"wall time {meta.get('wall_seconds', 0):.0f} s{machine}; run of {rec['date']} at commit {rec['commit']}; "
             f"activevertex {meta.get('environment', {}).get('activevertex', '?')}). "
             "Generated by `benchmarks/readme_table.py` from the run's `summary.json`; \"±\" is the standard "
             "error over ensemble members.", "",
             "| panel | the study's finding | our numbers | reproduced |", "|---|---|---|---|"]
    for findings in rec["findings"].values():
        for key, f in findings.items():
            g = dict(f, _name=key)
            nums = "; ".join(f"{_label(k, g)} = {_value(f, k)}" for k in _fields(key, f))
            lines.append(f"| {f['figure']} | {f['study']} | {nums} | {'**yes**' if f['holds'] else 'no'} |")
    return "\n".join(lines)


def replace_in(readme: pathlib.Path, text: str) -> None:
    """Put ``text`` between the table markers of ``readme``."""
    src = readme.read_text()
    i, j = src.index(START) + len(START), src.index(END)
    readme.write_text(src[:i] + "\n" + text + "\n" + src[j:])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("summary", help="a run's summary.json, or a record written by --save")
    p.add_argument("--save", help="write the record (findings, meta, date, commit) to this JSON file")
    p.add_argument("--readme", help="write the table into this README between the markers")
    p.add_argument("--machine", default="", help="with --save: where the run ran (printed after its wall time)")
    a = p.parse_args()
    data = json.loads(pathlib.Path(a.summary).read_text())
    rec = data if "findings" in data and "meta" in data else record(data, a.machine)
    if a.save:
        pathlib.Path(a.save).write_text(json.dumps(rec, indent=1, ensure_ascii=False) + "\n")
    text = table(rec)
    if a.readme:
        replace_in(pathlib.Path(a.readme), text)
    else:
        print(text)


if __name__ == "__main__":
    main()

"""The whole-study report: ``summary.json`` (one key per figure) and ``report.md`` (each of the
study's findings beside our numbers, reproduced or not, with the run's parameters, versions,
seeds and wall times)."""

from __future__ import annotations

import math
import pathlib
import platform
import sys
from collections.abc import Mapping
from typing import Any

from activevertex import _files
from activevertex.figures import TITLES, write_json

__all__ = ["environment", "write_report"]

_META = {"holds", "study", "figure", "note"}


def environment() -> dict[str, str]:
    """Versions of the package, Python and the libraries the results depend on."""
    import matplotlib
    import numpy
    import scipy

    from activevertex import __version__

    return {"activevertex": __version__, "python": sys.version.split()[0], "numpy": numpy.__version__,
            "scipy": scipy.__version__, "matplotlib": matplotlib.__version__,
            "platform": f"{platform.system()} {platform.machine()}"}


def _fmt(v: Any, depth: int = 0) -> str:
    """Compact text for a number, a list of numbers or a small dict."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "–" if not math.isfinite(v) else f"{v:.3g}"
    if isinstance(v, (list, tuple)):
        if depth > 0 or len(v) > 8:
            return f"[{len(v)} values]"
        return "[" + ", ".join(_fmt(x, depth + 1) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k}: {_fmt(x, depth + 1)}" for k, x in v.items()) + "}"
    return str(v)


def _numbers(f: Mapping[str, Any]) -> str:
    return "; ".join(f"{k} = {_fmt(v)}" for k, v in f.items() if k not in _META)


def write_report(out: pathlib.Path, results: Mapping[str, Mapping[str, Any]], meta: Mapping[str, Any]) -> str:
    """Write ``out/summary.json`` and ``out/report.md`` from the figures' JSON; return the Markdown."""
    out = pathlib.Path(out)
    write_json(out / "summary.json", {**{k: v for k, v in results.items()}, "meta": dict(meta)})
    rows, n_yes, n_all = [], 0, 0
    lines = ["# Reproduction of the study", "",
             "Motility-driven viscoelastic control of tissue morphology in presomitic mesoderm: each finding",
             "of the study beside the numbers of this run. \"Reproduced\" is the verdict of the test written",
             "in the figure's module (`activevertex.figures.figN.findings`).", ""]
    for name, res in results.items():
        findings = res.get("findings", {})
        lines += [f"## {name}: {TITLES.get(name, '')}", "", f"![{name}]({name}.png)", "",
                  "| finding | study (panel) | reproduced | our numbers |", "|---|---|---|---|"]
        for key, f in findings.items():
            n_all += 1
            n_yes += bool(f["holds"])
            note = f" ({f['note']})" if f.get("note") else ""
            lines.append(f"| `{key}` | {f['study']} ({f['figure']}) | {'**yes**' if f['holds'] else 'no'} | "
                         f"{_numbers(f)}{note} |")
            rows.append((name, key, f["holds"]))
        lines.append("")
    missing = [n for n, r in meta.get("failed", {}).items()]
    head = [f"**{n_yes} of {n_all} findings reproduced** in this run "
            f"({'quick' if meta.get('quick') else 'full'} scale, wall time {meta.get('wall_seconds', 0):.0f} s)."]
    if missing:
        head.append(f"Figures that failed: {', '.join(missing)} (see the log).")
    lines[6:6] = head + [""]
    lines += ["## Run", "", f"- command: `{meta.get('command', '')}`",
              f"- scale: {'quick' if meta.get('quick') else 'full'}; base seed {meta.get('seed')}; "
              f"workers {meta.get('workers')}",
              "- wall time per figure (s): " + ", ".join(f"{k} {v:.0f}" for k, v in meta.get("figure_seconds", {}).items()),
              "- versions: " + ", ".join(f"{k} {v}" for k, v in meta.get("environment", {}).items()), "",
              "Parameters of every protocol are in the figure JSON files (`settings`, `params`) and in",
              "the docstrings of `activevertex.protocols`.", ""]
    text = "\n".join(lines)
    _files.write_text(out / "report.md", text)
    return text

"""The study's figures, reproduced: one module per figure (``fig1`` … ``fig4``).

Each module has ``run(out, quick=True, *, seed=0, workers=None) -> dict``, which runs the
protocols, writes ``out/figN.png`` and ``out/figN.json`` and returns the JSON content. Every
JSON has a ``findings`` dict: one entry per claim of the study, made by :func:`finding`::

    {"holds": bool, "study": "<the study's statement>", "figure": "<panel>", ...numbers}

The command line (``activevertex reproduce``) runs them in order and collects the findings
into ``summary.json`` and ``report.md``; the example scripts call :func:`main`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import os
import pathlib
import time
from typing import Any

from activevertex import _files
from activevertex._json import jsonable

__all__ = ["AFTER", "FIGURES", "SERIAL", "TITLES", "finding", "main", "phases", "protocols_of", "run", "write_json"]

FIGURES = ("fig1", "fig2", "fig3", "fig4")
TITLES = {
    "fig1": "Explants: bulging, rounding, overlap, Green-Kubo viscosity, T1 counts",
    "fig2": "Shear rheology: step-strain relaxation and oscillatory shear",
    "fig3": "Timescales and pulsed patterned forcing",
    "fig4": "Limb-bud motility hotspots",
}
#: Figures a figure reads the results of, so it runs after them (Fig. 3 uses Fig. 2's timescales).
AFTER: dict[str, tuple[str, ...]] = {"fig3": ("fig2",)}
#: Figures whose protocols run in one process (they take no ``workers``).
SERIAL = ("fig4",)
log = logging.getLogger("activevertex.figures")


def protocols_of(name: str) -> tuple[str, ...]:
    """The registered protocols of figure ``name`` (:mod:`activevertex.protocols._registry`)."""
    from activevertex.protocols import REGISTRY

    return tuple(n for n, spec in REGISTRY.items() if spec.figure == name)


def phases(names: list[str]) -> list[list[str]]:
    """``names`` in phases: each figure after the figures of :data:`AFTER` it needs (those
    that are among ``names``); the figures of a phase can run side by side."""
    done: set[str] = set()
    out: list[list[str]] = []
    left = list(names)
    while left:
        ready = [n for n in left if all(d in done or d not in names for d in AFTER.get(n, ()))]
        if not ready:
            raise ValueError(f"figures {left} need each other (AFTER): a cycle")
        out.append(ready)
        done.update(ready)
        left = [n for n in left if n not in ready]
    return out


def finding(holds: Any, study: str, figure: str, **numbers: Any) -> dict[str, Any]:
    """One claim of the study with our verdict and the numbers behind it."""
    return {"holds": bool(holds), "study": study, "figure": figure, **numbers}


def write_json(path: pathlib.Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON atomically (see :mod:`activevertex._files`)."""
    _files.write_text(pathlib.Path(path), json.dumps(jsonable(data), indent=1, allow_nan=False))


def run(name: str, out: str | os.PathLike, quick: bool = True, *, seed: int = 0,
        workers: int | None = None) -> dict[str, Any]:
    """Run figure ``name`` (one of :data:`FIGURES`) into directory ``out``; returns its JSON."""
    if name not in FIGURES:
        raise ValueError(f"figure must be one of {FIGURES}, got {name!r}")
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    module = importlib.import_module(f"activevertex.figures.{name}")
    t0 = time.perf_counter()
    result = module.run(out, quick, seed=seed, workers=workers)
    log.info("%s done in %.0f s", name, time.perf_counter() - t0)
    return result


def main(name: str, argv: list[str] | None = None) -> dict[str, Any]:
    """Command line of the example scripts: ``--quick``, ``--out DIR``, ``--seed``, ``--workers``."""
    doc = (importlib.import_module(f"activevertex.figures.{name}").__doc__ or name).strip().splitlines()[0]
    p = argparse.ArgumentParser(description=doc)
    p.add_argument("--quick", action="store_true", help="small, fast version (minutes)")
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    t0 = time.perf_counter()
    result = run(name, a.out, a.quick, seed=a.seed, workers=a.workers)
    for key, f in result.get("findings", {}).items():
        print(f"  {'yes' if f['holds'] else 'NO '}  {key}: {f['study']}")
    print(f"wrote {a.out}/{name}.png and {a.out}/{name}.json in {time.perf_counter() - t0:.0f} s")
    return result

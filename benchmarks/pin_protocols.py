"""Pin every protocol's output at a tiny size and fixed seeds, and compare two pin files.

The bitwise check for changes to the protocol layer (``activevertex.protocols``,
``analysis``, ``theory``): run it before the change, keep the file, run it after, compare.
Floats are stored as ``float.hex`` strings, so "equal" means bitwise equal::

    python benchmarks/pin_protocols.py --out before.json            # on the old code
    python benchmarks/pin_protocols.py --out after.json             # on the new code
    python benchmarks/pin_protocols.py --compare before.json after.json

Each case runs in seconds to a minute on one core. ``stress_*`` cases push a run into
divergence on purpose (large step, high motility), so that the recovery policies (rewind,
rerun, stop-and-keep) are pinned too. ``--only NAME`` runs some cases.

``RENAMED`` lists the keys of ``params`` renamed on purpose (old name → new name); the
comparison maps them before comparing, and reports any other difference.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

#: ``params`` keys renamed with the parameter vocabulary, per case prefix (old → new); the
#: values are still compared.
RENAMED: dict[str, dict[str, str]] = {
    "": {"max_rewinds": "retries", "equilibrate": "age_time"},
    "oscillatory_shear": {"sample_every": "interval"},
    "pulsed_forcing": {"relax_time": "recovery_time"},
    "stress_stop": {"relax_time": "recovery_time"},
    "limb_bud": {"relax": "relax_time"},
    "stress_rewind_limb": {"relax": "relax_time"},
    "stress_rerun_oscillatory": {"sample_every": "interval"},
    "bulging": {"seeds": "members"},
    "rounding": {"seeds": "members"},
    "t1_counts": {"seeds": "members"},
    "stress_rewind": {"seeds": "members"},
}
#: ``params`` keys added with the vocabulary (the ``members`` argument beside the list of
#: member seeds that ``params["seeds"]`` already gave), per case prefix.
ADDED: dict[str, set[str]] = {p: {"members"} for p in ("record_bulk", "overlap", "green_kubo", "limb_bud",
                                                         "stress_rewind_limb")}


def _cases() -> dict[str, Callable[[], Any]]:
    from activevertex import protocols as p
    from activevertex.protocols import rheology

    bulk = {"motilities": (0.02, 0.03), "n_cells": 36, "duration": 80.0, "age_time": 5.0, "members": 2}
    explant = {"n_cells": 24, "aspect": 2.0, "duration": 200.0, "interval": 10.0, "members": 2}
    shear = {"n_cells": 25, "relax_time": 5.0, "age_time": 2.0}

    def record() -> Any:
        return p.record_bulk(**bulk)

    def recording_cache() -> Any:  # overlap and Green-Kubo share one recording
        if "rec" not in _cache:
            _cache["rec"] = record()
        return _cache["rec"]

    return {
        "bulging": lambda: p.bulging(**explant),
        "rounding": lambda: p.rounding(motilities=(0.01, 0.02), **explant),
        "t1_counts": lambda: p.t1_counts(motilities=(0.02,), **explant),
        "record_bulk": lambda: recording_cache(),
        "overlap": lambda: p.overlap(recording=recording_cache()),
        "green_kubo": lambda: p.green_kubo(recording=recording_cache()),
        "green_kubo_one_member": lambda: p.green_kubo(**{**bulk, "members": 1, "motilities": (0.03,), "duration": 300.0}),
        "stress_relaxation": lambda: p.stress_relaxation(
            (0.003, 0.01), duration=30.0, members=3, n_samples=16, interval=1.0, split_time=3.0, **shear),
        "stress_relaxation_clamped": lambda: p.stress_relaxation(
            0.01, geometry="clamped", n_cells=40, duration=10.0, members=1, n_samples=8, interval=1.0,
            split_time=2.0, relax_time=5.0, age_time=1.0, fit_model="biexponential"),
        "oscillatory_shear": lambda: p.oscillatory_shear(
            (0.005, 0.01), (0.5, 1.0, 2.0), members=2, transient=2.0, periods=2, **shear),
        "oscillatory_shear_min_omega": lambda: p.oscillatory_shear(
            (0.005, 0.01), (0.5, 1.0, 2.0), members=1, transient=1.0, min_omega=(0.0, 1.0),
            antisymmetric=False, lowpass=None, linear_check=False, **shear),
        "pulsed_forcing": lambda: p.pulsed_forcing(
            motility=(0.002, 0.005), n_cells=64, modes=(1, 2, 4), long_mode=1, short_mode=4, cycles=3,
            recovery_time=10.0, members=2, age_time=1.0),
        "bulk_rotation": lambda: p.bulk_rotation((0.0, 0.005), n_cells=40, cycles=2, age_time=1.0),
        "limb_bud": lambda: p.limb_bud(nx=16, ny=5, duration=40.0, interval=5.0, members=2, average=2),
        "limb_bud_convergence": lambda: p.limb_bud(
            nx=16, ny=5, duration=20.0, interval=5.0, members=1, convergence=0.1, frame="lab", average=1),
        "honeycomb_moduli": lambda: rheology.honeycomb_moduli(__import__("activevertex").Model()),
        # Divergence injected (see _diverging): the rewind (explant), rerun (rheology) and
        # stop-and-keep (pulsed) paths.
        "stress_rewind": _diverging(7, 4, lambda: p.rounding(
            motilities=(0.02,), n_cells=16, aspect=2.0, duration=60.0, interval=4.0, members=1, retries=1)),
        "stress_rewind_limb": _diverging(5, 2, lambda: p.limb_bud(
            nx=16, ny=5, duration=20.0, interval=5.0, members=1, average=1)),
        "stress_rerun": _diverging(5, 2, lambda: p.stress_relaxation(
            0.01, duration=10.0, members=2, n_samples=8, interval=1.0, split_time=2.0, retries=3, **shear)),
        "stress_rerun_oscillatory": _diverging(30, 1, lambda: p.oscillatory_shear(
            0.01, (1.0, 2.0), members=1, transient=1.0, linear_check=False, retries=2, **shear)),
        "stress_stop": _diverging(6, 1, lambda: p.pulsed_forcing(
            motility=(0.005,), n_cells=64, modes=(1, 2), long_mode=1, short_mode=2, cycles=2,
            recovery_time=0.0, members=1, age_time=1.0)),
    }


_cache: dict[str, Any] = {}


def _diverging(every: int, limit: int, fn: Callable[[], Any]) -> Callable[[], Any]:
    """``fn`` with a divergence injected: every ``every``-th call of ``Simulation.run_steps``
    or ``Simulation.run`` raises :class:`SimulationDivergedError` before stepping (the state
    stays at the last valid step, as after a real divergence), at most ``limit`` times. The
    engine rarely diverges at these sizes, so this is how the recovery paths get pinned; the
    calls are counted in one process (``workers=None``), so the pattern is deterministic."""

    def wrapped() -> Any:
        from activevertex.exceptions import SimulationDivergedError
        from activevertex.simulation import Simulation

        count = {"calls": 0, "raised": 0}
        orig = {"run": Simulation.run, "run_steps": Simulation.run_steps}

        def make(name: str) -> Callable[..., Any]:
            def method(self: Any, *a: Any, **kw: Any) -> Any:
                count["calls"] += 1
                if count["calls"] % every == 0 and count["raised"] < limit:
                    count["raised"] += 1
                    raise SimulationDivergedError(f"injected divergence {count['raised']} at step {self.step}")
                return orig[name](self, *a, **kw)

            return method

        Simulation.run, Simulation.run_steps = make("run"), make("run_steps")  # type: ignore[method-assign]
        try:
            return fn()
        finally:
            Simulation.run, Simulation.run_steps = orig["run"], orig["run_steps"]  # type: ignore[method-assign]

    return wrapped

# The keyword names before the common vocabulary, per protocol (new → old): ``--legacy``
# calls the code that predates it with them.
_OLD: dict[str, dict[str, str]] = {
    "bulging": {"members": "seeds", "retries": "max_rewinds"},
    "rounding": {"members": "seeds", "retries": "max_rewinds"},
    "t1_counts": {"members": "seeds", "retries": "max_rewinds"},
    "record_bulk": {"members": "seeds", "retries": "max_rewinds", "age_time": "equilibrate"},
    "green_kubo": {"members": "seeds", "retries": "max_rewinds", "age_time": "equilibrate"},
    "stress_relaxation": {"interval": "sample_every"},
    "oscillatory_shear": {"interval": "sample_every"},
    "pulsed_forcing": {"recovery_time": "relax_time", "interval": "record_every"},
    "limb_bud": {"members": "seeds", "retries": "max_rewinds", "relax_time": "relax"},
}

def _hexed(x: Any) -> Any:
    """JSON-ready copy with every float as its hex string (bitwise comparable)."""
    if isinstance(x, float):
        return x.hex() if math.isfinite(x) else repr(x)
    if isinstance(x, dict):
        return {str(k): _hexed(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_hexed(v) for v in x]
    if isinstance(x, np.ndarray):
        return _hexed(x.tolist())
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return _hexed(x.item())
    return x


def _result_dict(r: Any) -> Any:
    if hasattr(r, "to_dict"):
        return r.to_dict()
    import dataclasses

    return {f.name: getattr(r, f.name) for f in dataclasses.fields(r)}


def run(names: list[str] | None, legacy: bool) -> dict[str, Any]:
    cases = _cases()
    out: dict[str, Any] = {}
    for name, fn in cases.items():
        if names and name not in names:
            continue
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = _legacy_call(fn) if legacy else fn()
        out[name] = _hexed(_result_dict(r))
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    return out


def _legacy_call(fn: Callable[[], Any]) -> Any:
    """Call ``fn`` with the keyword names of the code before the vocabulary change, by
    wrapping the protocol functions it calls (only for pinning that code)."""
    import functools

    from activevertex import protocols as p

    saved = {name: getattr(p, name) for name in _OLD}
    for name, f in saved.items():
        @functools.wraps(f)
        def wrapper(*a: Any, _f: Callable[..., Any] = f, _old: dict[str, str] = _OLD[name], **kw: Any) -> Any:
            return _f(*a, **{_old.get(k, k): v for k, v in kw.items()})

        setattr(p, name, wrapper)
    try:
        return fn()
    finally:
        for name, f in saved.items():
            setattr(p, name, f)


def _rename(d: Any, names: dict[str, str]) -> Any:
    if isinstance(d, dict):
        return {names.get(k, k): _rename(v, names) for k, v in d.items()}
    if isinstance(d, list):
        return [_rename(v, names) for v in d]
    return d


def _renamed(pins: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for case, d in pins.items():
        names = dict(RENAMED[""])
        for prefix, more in RENAMED.items():
            if prefix and case.startswith(prefix):
                names.update(more)
        out[case] = _rename(d, names)
    return out


def _diff(a: Any, b: Any, path: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'after' if k not in a else 'before'}")
            else:
                _diff(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            _diff(x, y, f"{path}[{i}]", out)
    elif a != b:
        out.append(f"{path}: {str(a)[:60]} != {str(b)[:60]}")


def compare(before: str, after: str) -> int:
    with open(before) as f:
        a = _renamed(json.load(f))
    with open(after) as f:
        b = _renamed(json.load(f))
    bad = 0
    for name in sorted(set(a) | set(b)):
        if name not in a or name not in b:
            print(f"{name}: only in {'after' if name not in a else 'before'}")
            bad += 1
            continue
        diffs: list[str] = []
        added = set().union(*(v for k, v in ADDED.items() if name.startswith(k)))
        _diff(a[name], b[name], name, diffs)
        diffs = [d for d in diffs if not any(d == f"{name}.params.{k}: only in after" for k in added)]
        print(f"{name}: {'bitwise equal' if not diffs else f'{len(diffs)} differences'}")
        for line in diffs[:20]:
            print("   ", line)
        bad += bool(diffs)
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="write the pins here (JSON)")
    ap.add_argument("--only", nargs="*", help="run only these cases")
    ap.add_argument("--legacy", action="store_true",
                    help="call with the keyword names that predate the common vocabulary")
    ap.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"))
    a = ap.parse_args()
    if a.compare:
        return compare(*a.compare)
    pins = run(a.only, a.legacy)
    text = json.dumps(pins, indent=0, sort_keys=True)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

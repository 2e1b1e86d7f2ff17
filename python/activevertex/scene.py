"""Scene files: a whole run described in TOML, for ``activevertex run SCENE.toml``.

A scene is either a plain **simulation** (tissue, model, motility, optional forcing, run,
recording, output) or one of the study's **protocols** with its keyword arguments. Every
table and key is checked: an unknown key, a wrong type or a bad value is a
:class:`SceneError` (a ``ValueError``) naming the file, the key and the fix.

Simulation scene (every table but ``[tissue]`` is optional)::

    [tissue]                  # builder = "voronoi" | "hexagonal"
    builder = "voronoi"
    n_cells = 200             # voronoi: n_cells, aspect, periodic, seed, relax, shape
    periodic = true           # hexagonal: nx, ny, periodic

    [model]                   # lam, A0, beta, gamma, eta, boundary_tension
    beta = 0.1
    gamma = -0.74

    [motility]                # type = Uniform (m) | ExponentialGradient (m0, length, origin,
    type = "Uniform"          #   direction) | Hotspots (centers, amplitudes, sigmas, background)
    m = 0.01                  # or simply:  motility = 0.01  in [simulation]

    [forcing]                 # body force f0 sin(k0 y + phase) x̂ on for tau_on of every
    f0 = 0.05                 #   tau_on + tau_off; give k0 or wavelength
    wavelength = 8.0
    tau_on = 2.0
    tau_off = 8.0

    [simulation]              # Simulation arguments: dt, integrator, seed, t1_length, t2_area,
    duration = 100.0          #   threads, frame, t1_reset_factor, t1_crossing, t1_flip_flop_window,
                              #   validate; duration (required)
    seed = 1

    [recording]               # every: frame interval of the HDF5 trajectory (0: none);
    every = 1.0               #   checkpoint_every: checkpoint interval (resumes a killed run)
    checkpoint_every = 25.0

    [output]                  # dir (default: the scene file's name beside it); vtk: write the
    dir = "out"               #   final frame for ParaView; movie: GIF of the trajectory
    vtk = true
    movie = true

Protocol scene::

    [protocol]
    name = "pulsed_forcing"   # a function of activevertex.protocols (see PROTOCOLS)
    [protocol.params]         # its keyword arguments
    motility = [0.001, 0.01]
    [protocol.params.model]   # optional: the ``model`` argument, as Model keyword arguments
    beta = 0.1
    [output]
    dir = "out"               # a protocol scene's [output] takes only dir

``examples/scenes/`` has a commented file for a plain run (``plain.toml``) and one per
protocol. :func:`load_scene` raises only :class:`SceneError`; :func:`run_scene` raises
:class:`SceneError` for every mistake in the file (a bad value included) and lets the run's own
errors (``SimulationDivergedError``, ``KeyboardInterrupt``, a full disk) through.

Outputs go to ``dir``: ``result.json`` (always), ``trajectory.h5``, ``checkpoint.h5``,
``final.vtu``, ``movie.gif`` (simulation scenes), ``result.png`` (protocol scenes whose result
has a ``plot``).
"""

from __future__ import annotations

import json
import logging
import math
import pathlib
import sys
import textwrap
import time
from collections.abc import Callable, Mapping
from typing import Any

from activevertex import _files, _progress
from activevertex._json import jsonable
from activevertex.protocols import _registry

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["FORMAT_SUMMARY", "MOTILITY_TYPES", "PROTOCOLS", "SceneError", "load_scene", "run_scene"]

log = logging.getLogger("activevertex.scene")


class SceneError(ValueError):
    """A scene file that cannot be run; the message names the file, the key and the fix."""


def _protocols() -> dict[str, Callable[..., Any]]:
    from activevertex.protocols import REGISTRY

    return {name: REGISTRY[name].function for name in PROTOCOLS}


#: The protocols a scene can run: every protocol of the registry (activevertex.protocols._registry).
PROTOCOLS = _registry.names()

# Motility types of a [motility] table: (required keys, optional keys).
MOTILITY_TYPES: dict[str, tuple[frozenset[str], frozenset[str]]] = {
    "Uniform": (frozenset({"m"}), frozenset()),
    "ExponentialGradient": (frozenset({"m0", "length"}), frozenset({"origin", "direction"})),
    "Hotspots": (frozenset({"centers", "amplitudes", "sigmas"}), frozenset({"background"})),
}

_KEYS: dict[str, dict[str, tuple[type, ...]]] = {
    "tissue": {"builder": (str,), "n_cells": (int,), "aspect": (int, float), "periodic": (bool,), "seed": (int,),
               "relax": (int,), "shape": (str,), "nx": (int,), "ny": (int,)},
    "model": {k: (int, float) for k in ("lam", "A0", "beta", "gamma", "eta", "boundary_tension")},
    "motility": {"type": (str,), "m": (int, float), "m0": (int, float), "length": (int, float),
                 "origin": (list,), "direction": (list,), "centers": (list,), "amplitudes": (list,),
                 "sigmas": (list,), "background": (int, float)},
    "forcing": {k: (int, float) for k in ("f0", "k0", "wavelength", "phase", "tau_on", "tau_off", "t_start")},
    "simulation": {"duration": (int, float), "dt": (int, float), "integrator": (str,), "seed": (int,),
                   "t1_length": (int, float), "t2_area": (int, float), "threads": (int,), "frame": (str,),
                   "t1_reset_factor": (int, float), "t1_crossing": (bool,),
                   "t1_flip_flop_window": (int, float), "validate": (bool,), "motility": (int, float)},
    "recording": {"every": (int, float), "checkpoint_every": (int, float)},
    "output": {"dir": (str,), "vtk": (bool,), "movie": (bool,)},
    "protocol": {"name": (str,), "params": (dict,)},
}


FORMAT_SUMMARY = f"""\
scene files (TOML; every key checked, an unknown one is an error):
  simulation scene           tables (all but [tissue] optional)
    [tissue]                 builder = "voronoi" (n_cells, aspect, periodic, seed, relax, shape)
                             or "hexagonal" (nx, ny, periodic)
    [model]                  lam, A0, beta, gamma, eta, boundary_tension
    [motility]               type = "Uniform" (m) | "ExponentialGradient" (m0, length, origin,
                             direction) | "Hotspots" (centers, amplitudes, sigmas, background)
    [forcing]                f0, k0 or wavelength, phase, tau_on, tau_off, t_start
    [simulation]             duration (required), dt, integrator, seed, t1_length, t2_area,
                             threads, frame, t1_reset_factor, t1_crossing,
                             t1_flip_flop_window, validate, motility
    [recording]              every (trajectory frames; 0: none), checkpoint_every
    [output]                 dir, vtk, movie (needs recording.every > 0)
  protocol scene
{textwrap.fill("name = one of " + ", ".join(PROTOCOLS), 92, initial_indent="    [protocol]" + " " * 15,
               subsequent_indent=" " * 29)}
    [protocol.params]        the protocol's keyword arguments (help(activevertex.protocols.<name>))
    [protocol.params.model]  optional Model arguments
    [output]                 dir
  outputs in dir: result.json; trajectory.h5, checkpoint.h5, final.vtu, movie.gif (simulation);
  result.png (protocol, if its result plots). A killed simulation run started again resumes
  from its checkpoint.

examples: examples/scenes/plain.toml (every table, commented) and one file per protocol
(examples/scenes/<protocol>.toml, e.g. limb_bud.toml); the full format: help(activevertex.scene).
"""


def _err(path: pathlib.Path, msg: str) -> SceneError:
    return SceneError(f"{path}: {msg}")


def load_scene(path: str | pathlib.Path) -> dict[str, Any]:
    """Read and check a scene file; returns its tables as dicts (unknown keys are errors)."""
    path = pathlib.Path(path)
    try:
        scene = tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except OSError as e:
        raise _err(path, f"cannot read the scene file ({e.strerror or e})") from None
    except UnicodeDecodeError as e:
        raise _err(path, f"not UTF-8 text ({e}); a scene file is TOML, UTF-8 encoded") from None
    except tomllib.TOMLDecodeError as e:
        raise _err(path, f"not valid TOML ({e}); see the scene format in activevertex.scene") from None
    for table, body in scene.items():
        if table not in _KEYS:
            raise _err(path, f"unknown table [{table}]; expected one of {sorted(_KEYS)}")
        if not isinstance(body, dict):
            raise _err(path, f"{table} must be a table [{table}], got a {type(body).__name__}")
        for key, value in body.items():
            allowed = _KEYS[table]
            if key not in allowed:
                raise _err(path, f"unknown key {table}.{key}; expected one of {sorted(allowed)}")
            types = allowed[key]
            if isinstance(value, bool) and bool not in types:
                raise _err(path, f"{table}.{key} must be a {'/'.join(t.__name__ for t in types)}, got {value!r}")
            if not isinstance(value, types):
                raise _err(path, f"{table}.{key} must be a {'/'.join(t.__name__ for t in types)}, got {value!r}")
    if "protocol" in scene:
        extra = set(scene) - {"protocol", "output"}
        if extra:
            raise _err(path, f"a protocol scene takes only [protocol] and [output], not {sorted(extra)}")
        name = scene["protocol"].get("name")
        if name not in PROTOCOLS:
            raise _err(path, f"protocol.name must be one of {PROTOCOLS}, got {name!r}")
        model = scene["protocol"].get("params", {}).get("model")
        if model is not None and not isinstance(model, dict):
            raise _err(path, "protocol.params.model must be a table of Model arguments "
                             f"([protocol.params.model], keys {sorted(_KEYS['model'])}), got {model!r}")
        bad = set(scene.get("output", {})) - {"dir"}
        if bad:
            raise _err(path, f"output.{sorted(bad)[0]} applies only to simulation scenes; a protocol scene's "
                             "[output] takes only dir")
    else:
        if "tissue" not in scene:
            raise _err(path, "a simulation scene needs a [tissue] table (or a [protocol] table)")
        if "duration" not in scene.get("simulation", {}):
            raise _err(path, "simulation.duration is required (time units)")
        if "motility" in scene and "motility" in scene.get("simulation", {}):
            raise _err(path, "give the motility either as [motility] or as simulation.motility, not both")
        if "motility" in scene:
            _check_motility(scene["motility"], path)
        rec = scene.get("recording", {})
        if rec.get("every", 0.0) < 0 or rec.get("checkpoint_every", 1.0) <= 0:
            raise _err(path, "recording.every must be >= 0 and recording.checkpoint_every > 0")
        if scene.get("output", {}).get("movie", False) and not rec.get("every", 0.0) > 0:
            raise _err(path, "output.movie needs a trajectory: set recording.every > 0 (the frame "
                             "interval, time units) in [recording]")
    return scene


def _check_motility(m: Mapping[str, Any], path: pathlib.Path) -> None:
    kind = m.get("type", "Uniform")
    if kind not in MOTILITY_TYPES:
        raise _err(path, f"motility.type must be one of {sorted(MOTILITY_TYPES)}, got {kind!r}")
    required, optional = MOTILITY_TYPES[kind]
    missing = sorted(required - set(m))
    if missing:
        raise _err(path, f"motility.{missing[0]} is required for type = \"{kind}\" (keys: "
                         f"{', '.join(sorted(required))}; optional: {', '.join(sorted(optional)) or 'none'})")
    bad = sorted(set(m) - required - optional - {"type"})
    if bad:
        raise _err(path, f"motility.{bad[0]} does not apply to type = \"{kind}\"; its keys are "
                         f"{', '.join(sorted(required | optional))}")


def _tissue(t: Mapping[str, Any], path: pathlib.Path) -> Any:
    from activevertex.tissue import Tissue

    kw = dict(t)
    builder = kw.pop("builder", "voronoi")
    if builder == "voronoi":
        if "n_cells" not in kw:
            raise _err(path, "tissue.n_cells is required for builder = \"voronoi\"")
        bad = set(kw) - {"n_cells", "aspect", "periodic", "seed", "relax", "shape"}
        if bad:
            raise _err(path, f"tissue keys {sorted(bad)} do not apply to builder = \"voronoi\"")
        return Tissue.voronoi(**kw)
    if builder == "hexagonal":
        if "nx" not in kw or "ny" not in kw:
            raise _err(path, "tissue.nx and tissue.ny are required for builder = \"hexagonal\"")
        bad = set(kw) - {"nx", "ny", "periodic"}
        if bad:
            raise _err(path, f"tissue keys {sorted(bad)} do not apply to builder = \"hexagonal\"")
        return Tissue.hexagonal(kw["nx"], kw["ny"], periodic=kw.get("periodic", False))
    raise _err(path, f"tissue.builder must be \"voronoi\" or \"hexagonal\", got {builder!r}")


def _wrap(path: pathlib.Path, what: str, f: Callable[[], Any]) -> Any:
    """Run a builder; re-raise its ValueError/TypeError naming the scene file and table."""
    try:
        return f()
    except SceneError:
        raise
    except (ValueError, TypeError) as e:
        raise _err(path, f"[{what}]: {e}") from None


def _out_dir(scene: Mapping[str, Any], path: pathlib.Path, out: str | pathlib.Path | None) -> pathlib.Path:
    d = pathlib.Path(out) if out is not None else pathlib.Path(scene.get("output", {}).get("dir", path.stem))
    if not d.is_absolute() and out is None:
        d = path.parent / d
    d.mkdir(parents=True, exist_ok=True)
    return d


def run_scene(path: str | pathlib.Path, out: str | pathlib.Path | None = None, *,
              progress: bool = True) -> dict[str, Any]:
    """Run a scene file; write its outputs into the output directory; return ``result.json``'s content."""
    path = pathlib.Path(path)
    scene = load_scene(path)
    d = _out_dir(scene, path, out)
    t0 = time.perf_counter()
    if "protocol" in scene:
        result = _run_protocol(scene, path, d)
    else:
        result = _run_simulation(scene, path, d, progress)
    result["wall_seconds"] = round(time.perf_counter() - t0, 2)
    result["scene"] = scene
    _files.write_text(d / "result.json", json.dumps(jsonable(result), indent=1, allow_nan=False))
    log.info("scene %s done in %.1f s -> %s", path.name, result["wall_seconds"], d)
    return result


def _run_protocol(scene: Mapping[str, Any], path: pathlib.Path, d: pathlib.Path) -> dict[str, Any]:
    spec = scene["protocol"]
    fn = _protocols()[spec["name"]]
    params = dict(spec.get("params", {}))
    if "model" in params:
        from activevertex.model import Model

        params["model"] = _wrap(path, "protocol.params.model", lambda: Model(**params["model"]))
    r = _wrap(path, "protocol.params", lambda: fn(**params))
    if hasattr(r, "plot"):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 4), layout="constrained")
        r.plot(ax)
        _files.save_figure(fig, d / "result.png", dpi=120)
        plt.close(fig)
    return {"protocol": spec["name"], "result": r.to_dict() if hasattr(r, "to_dict") else r}


def _run_simulation(scene: Mapping[str, Any], path: pathlib.Path, d: pathlib.Path, progress: bool) -> dict[str, Any]:
    from activevertex import io
    from activevertex.model import Model
    from activevertex.simulation import Simulation

    tissue = _wrap(path, "tissue", lambda: _tissue(scene["tissue"], path))
    model = _wrap(path, "model", lambda: Model(**scene.get("model", {})))
    simkw = dict(scene.get("simulation", {}))
    duration = float(simkw.pop("duration"))
    motility: Any = simkw.pop("motility", 0.0)
    if "motility" in scene:
        m = dict(scene["motility"])
        m.setdefault("type", "Uniform")
        if m["type"] == "Hotspots":
            m.setdefault("background", 0.0)
        if m["type"] == "ExponentialGradient":
            m.setdefault("origin", [0.0, 0.0])
            m.setdefault("direction", [1.0, 0.0])
        motility = _wrap(path, "motility", lambda: io.motility_from_json(m))
    sim = _wrap(path, "simulation", lambda: Simulation(tissue, model, motility=motility, **simkw))
    _wrap(path, "simulation", lambda: sim.steps_for(duration))
    if "forcing" in scene:
        f = dict(scene["forcing"])
        if ("k0" in f) == ("wavelength" in f):
            raise _err(path, "forcing needs exactly one of k0 and wavelength")
        if "f0" not in f:
            raise _err(path, "forcing.f0 is required")
        k0 = f.pop("k0", None)
        if k0 is None:
            wl = f.pop("wavelength")
            if not wl > 0:
                raise _err(path, f"forcing.wavelength must be > 0, got {wl}")
            k0 = 2 * math.pi / wl
        _wrap(path, "forcing", lambda: sim.set_body_force(f.pop("f0"), k0, **f))
    rec = scene.get("recording", {})
    every = float(rec.get("every", 0.0))
    ck_every = float(rec.get("checkpoint_every", duration))
    traj = d / "trajectory.h5" if every > 0 else None
    with _progress.bar(duration, "run", unit="t", enable=progress) as bar:
        start = sim.time
        sim = _wrap(path, "recording", lambda: io.run_with_checkpoints(
            sim, duration, d / "checkpoint.h5", every=min(ck_every, duration), trajectory=traj,
            record_every=every if every > 0 else None, callback=lambda s: bar.update(s.time - start - bar.n)))
    output = scene.get("output", {})
    files = ["result.json", "checkpoint.h5"] + (["trajectory.h5"] if traj else [])
    final = sim.tissue
    if output.get("vtk", False):
        io.to_vtk(final, d / "final.vtu", cell_data={"motility": sim.cell_motilities()})
        files.append("final.vtu")
    if output.get("movie", False) and traj is not None:
        io.write_movie(traj, d / "movie.gif")
        files.append("movie.gif")
    return {"time": sim.time, "step": sim.step, "counters": sim.counters, "n_cells": final.n_cells,
            "energy": sim.energy(), "stress": sim.stress(), "files": files}

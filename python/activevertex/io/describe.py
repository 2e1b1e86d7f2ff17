"""JSON of a run's description (model, simulation settings, motility field), as stored in every file."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from activevertex import _core
from activevertex import motility as _motility
from activevertex._checks import stable_ids
from activevertex.model import Model
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue


def _plain(v: Any) -> Any:
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    return v


def motility_to_json(field: Any) -> dict[str, Any]:
    """A motility field as a JSON-able dict ``{"type": class name, **fields}`` (exact floats)."""
    f = _motility.as_field(field)
    if isinstance(f, _motility.PerCell):
        return {"type": "PerCell", "values": [[int(k), float(v)] for k, v in f.values.items()]}
    return {"type": type(f).__name__, **{x.name: _plain(getattr(f, x.name)) for x in dataclasses.fields(f)}}


def motility_from_json(d: Mapping[str, Any]) -> Any:
    """Inverse of :func:`motility_to_json`."""
    kind = d.get("type")
    kw = {k: v for k, v in d.items() if k != "type"}
    if kind == "PerCell":
        return _motility.PerCell({int(k): float(v) for k, v in kw["values"]})
    if kind == "Uniform":
        return _motility.Uniform(**kw)
    if kind == "ExponentialGradient":
        return _motility.ExponentialGradient(kw["m0"], kw["length"], tuple(kw["origin"]),
                                             tuple(kw["direction"]))
    if kind == "Hotspots":
        return _motility.Hotspots([tuple(c) for c in kw["centers"]], tuple(kw["amplitudes"]),
                                  tuple(kw["sigmas"]), kw["background"])
    raise ValueError(f"unknown motility type {kind!r}; expected Uniform, ExponentialGradient, Hotspots "
                     "or PerCell")


def _model_json(m: Model) -> dict[str, float]:
    return {"lam": m.lam, "A0": m.A0, "beta": m.beta, "gamma": m.gamma, "eta": m.eta,
            "boundary_tension": m.boundary_tension}


def _sim_json(sim: Simulation) -> dict[str, Any]:
    return {"seed": sim.seed, "dt": sim.dt, "integrator": sim.integrator, "frame": sim.frame,
            "t1_length": sim.t1_length, "t1_reset_factor": sim.t1_reset_factor, "t2_area": sim.t2_area,
            "t1_crossing": sim.t1_crossing, "t1_flip_flop_window": sim.t1_flip_flop_window}


def _tissue_from_arrays(vertices: np.ndarray, offsets: np.ndarray, indices: np.ndarray, box: Any,
                        vertex_ids: np.ndarray, cell_ids: np.ndarray,
                        next_vertex_id: int | None = None) -> Tissue:
    for name, a in (("offsets", offsets), ("indices", indices), ("vertices", vertices)):
        if np.asarray(a).dtype.kind not in ("fiu" if name == "vertices" else "iu"):
            raise ValueError(f"{name} must be {'numbers' if name == 'vertices' else 'integers'}, "
                             f"got dtype {np.asarray(a).dtype}")
    mesh = _core.Mesh.from_arrays(np.ascontiguousarray(vertices, dtype=np.float64),
                                  np.ascontiguousarray(offsets, dtype=np.int64),
                                  np.ascontiguousarray(indices, dtype=np.int64),
                                  None if box is None else (float(box[0]), float(box[1]), float(box[2])))
    nv = None if next_vertex_id is None else stable_ids("next_vertex_id", [next_vertex_id])[0]
    return Tissue(mesh.with_ids(stable_ids("vertex ids", vertex_ids), stable_ids("cell ids", cell_ids), nv))

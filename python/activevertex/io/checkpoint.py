"""Checkpoints: save, read, load and resume (schema in :mod:`activevertex.io`)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from activevertex import _core, _files
from activevertex.io._common import (
    _COMPRESSION,
    _LIBVER,
    CHECKPOINT_FORMAT,
    SCHEMA_VERSION,
    FileFormatError,
    _digest,
    _json_attr,
    _need_h5py,
    _now,
    _open_checked,
    _version,
)
from activevertex.io.describe import (
    _model_json,
    _tissue_from_arrays,
    motility_from_json,
    motility_to_json,
)
from activevertex.io.trajectory import (
    TrajectoryWriter,
)
from activevertex.model import Model
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue


def _write_tissue(g: Any, t: Tissue) -> None:
    off, idx = t.cells_csr
    for name, data in (("vertices", t.vertices), ("vertex_ids", t.vertex_ids), ("cell_ids", t.cell_ids),
                       ("offsets", off), ("indices", idx)):
        g.create_dataset(name, data=data, **_COMPRESSION)
    g.attrs["box"] = json.dumps(None if t.box is None else list(t.box))
    g.attrs["next_vertex_id"] = np.uint64(t.next_vertex_id)


def _read_tissue(g: Any) -> Tissue:
    box = json.loads(g.attrs["box"])
    # Checkpoints written before the counter was saved per tissue lack the attribute.
    nv = int(g.attrs["next_vertex_id"]) if "next_vertex_id" in g.attrs else None
    return _tissue_from_arrays(g["vertices"][()], g["offsets"][()], g["indices"][()], box,
                               g["vertex_ids"][()], g["cell_ids"][()], nv)


def save_checkpoint(sim: Simulation, path: str | os.PathLike[str], *,
                    extra: Mapping[str, Any] | None = None) -> None:
    """Write everything needed to continue ``sim`` bitwise to ``path`` (HDF5, atomically).

    Refuses (``ValueError``) a simulation with an active ``set_shear`` protocol, whose state
    cannot be saved. ``extra``: JSON-able notes stored with it (read back by
    :func:`read_checkpoint`)."""
    hp = _need_h5py()
    if not isinstance(sim, Simulation):
        raise TypeError(f"sim must be a Simulation, got {type(sim).__name__}")
    s = sim.state()
    with _files.atomic_path(path) as tmp, hp.File(tmp, "w", libver=_LIBVER) as f:
        a = f.attrs
        a["format"] = CHECKPOINT_FORMAT
        a["schema_version"] = SCHEMA_VERSION
        a["package_version"] = _version()
        a["created"] = _now()
        a["config"] = json.dumps(s["config"])
        a["model"] = json.dumps(_model_json(s["model"]))
        a["motility"] = json.dumps(motility_to_json(s["motility"]))
        a["counters"] = json.dumps(s["counters"])
        a["body_force"] = json.dumps(s["body_force"])
        a["extra"] = json.dumps(dict(extra or {}))
        a["step"] = np.uint64(s["step"])
        a["next_vertex_id"] = np.uint64(s["next_vertex_id"])
        _write_tissue(f.create_group("initial"), s["initial"])
        _write_tissue(f.create_group("tissue"), s["tissue"])
        f.create_dataset("clamped", data=np.asarray(s["clamped"], dtype=np.uint64))
        f.create_dataset("recent_t1", data=np.asarray(s["recent_t1"], dtype=np.uint64).reshape(-1, 5))
        if s["external_forces"] is not None:
            f.create_dataset("external_forces/ids", data=np.asarray(s["external_forces"][0], dtype=np.uint64))
            f.create_dataset("external_forces/forces", data=s["external_forces"][1])
        f.attrs["sha256"] = _digest(f)


def read_checkpoint(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(state, extra)`` from a checkpoint: ``state`` as ``Simulation.state()`` returns it.

    Raises ``FileNotFoundError`` if ``path`` does not exist and :class:`FileFormatError` for
    anything else wrong with the file (as :func:`read_trajectory`; a checksum covers every
    attribute and dataset)."""
    p = Path(path)
    with _open_checked(p, CHECKPOINT_FORMAT) as f:
        try:
            if f.attrs.get("sha256") != _digest(f):
                raise FileFormatError(f"{p}: corrupt checkpoint: its content does not match its sha256 "
                                      "checksum; use an older checkpoint or start the run afresh")
            state = {
                "config": _json_attr(f, "config", p, dict),
                "model": Model(**_json_attr(f, "model", p, dict)),
                "motility": motility_from_json(_json_attr(f, "motility", p, dict)),
                "counters": _json_attr(f, "counters", p, dict),
                "body_force": _json_attr(f, "body_force", p, (dict, type(None))),
                "step": int(f.attrs["step"]),
                "next_vertex_id": int(f.attrs["next_vertex_id"]),
                "initial": _read_tissue(f["initial"]),
                "tissue": _read_tissue(f["tissue"]),
                "clamped": [int(i) for i in f["clamped"][()]],
                "external_forces": None,
                "recent_t1": [[int(x) for x in r] for r in f["recent_t1"][()]] if "recent_t1" in f else [],
            }
            if "external_forces" in f:
                state["external_forces"] = ([int(i) for i in f["external_forces/ids"][()]],
                                            f["external_forces/forces"][()])
            extra = _json_attr(f, "extra", p, dict)
        except FileFormatError:
            raise
        except (OSError, KeyError, RuntimeError, ValueError, TypeError, IndexError, OverflowError,
                _core.ActiveVertexError) as e:
            raise FileFormatError(f"{p}: truncated or corrupt checkpoint: {e}") from None
    return state, extra


def load_checkpoint(path: str | os.PathLike[str], *, threads: int | None | str = "saved") -> Simulation:
    """A Simulation that continues from the checkpoint to the bitwise-same result as the run that
    wrote it. ``threads`` overrides the saved thread count (results do not depend on it).

    Raises as :func:`read_checkpoint`, and :class:`FileFormatError` if the saved state does not
    make a valid simulation."""
    state, _ = read_checkpoint(path)
    try:
        return Simulation.from_state(state, threads=threads)
    except (ValueError, TypeError, KeyError, IndexError, AttributeError, OverflowError,
            _core.ActiveVertexError) as e:
        raise FileFormatError(f"{path}: the checkpoint does not describe a valid simulation: {e}") from None


def _same_run(state: Mapping[str, Any], sim: Simulation) -> list[str]:
    """Names of settings in which a checkpoint differs from ``sim`` (thread count aside)."""
    mine = sim.state()
    diff = [k for k in ("dt", "integrator", "seed", "frame", "t1_length", "t1_reset_factor", "t2_area")
            if state["config"][k] != mine["config"][k]]
    if _model_json(state["model"]) != _model_json(mine["model"]):
        diff.append("model")
    if motility_to_json(state["motility"]) != motility_to_json(mine["motility"]):
        diff.append("motility")
    a, b = state["initial"], mine["initial"]
    if (a.box != b.box or not np.array_equal(a.vertices, b.vertices)
            or not np.array_equal(a.vertex_ids, b.vertex_ids) or not np.array_equal(a.cell_ids, b.cell_ids)):
        diff.append("initial tissue")
    return diff


def run_with_checkpoints(sim: Simulation, duration: float, path: str | os.PathLike[str], *, every: float,
                         trajectory: str | os.PathLike[str] | None = None, record_every: float | None = None,
                         callback: Callable[[Simulation], None] | None = None) -> Simulation:
    """Run ``sim`` for ``duration`` (time units) with a checkpoint at ``path`` every ``every``,
    resuming from ``path`` if it holds a checkpoint of the same run; return the simulation
    (a new one if it resumed). A killed run, started again with the same arguments, ends in the
    bitwise-same state as an uninterrupted one.

    ``trajectory``: also record a frame every ``record_every`` (default ``every``) to this
    HDF5 file, starting with the initial state and ending with the final one; on resume, frames
    past the checkpoint are dropped and recording continues. ``callback(sim)`` runs after each
    checkpoint. A finished run (checkpoint at the final step) returns at once.
    """
    if not isinstance(sim, Simulation):
        raise TypeError(f"sim must be a Simulation, got {type(sim).__name__}")
    n = sim.steps_for(duration)
    k_every = sim.steps_for(every)
    if k_every < 1:
        raise ValueError(f"every must be at least one step dt = {sim.dt}, got {every}")
    k_rec = k_every if record_every is None else sim.steps_for(record_every)
    if k_rec < 1:
        raise ValueError(f"record_every must be at least one step dt = {sim.dt}, got {record_every}")
    start, target = sim.step, sim.step + n
    p = Path(path)
    resumed = False
    if p.exists():
        state, extra = read_checkpoint(p)
        diff = _same_run(state, sim)
        if diff or extra.get("start_step") != start or extra.get("target_step") != target:
            what = ", ".join(diff) or (f"steps {extra.get('start_step')}..{extra.get('target_step')} "
                                       f"instead of {start}..{target}")
            raise ValueError(f"{p} holds a checkpoint of a different run (differs in: {what}); "
                             "delete it or pass another path to start afresh")
        sim = Simulation.from_state(state, threads=sim.threads)
        resumed = True
    notes = {"start_step": start, "target_step": target}
    writer = None
    if trajectory is not None:
        writer = TrajectoryWriter(trajectory, sim, mode="a" if resumed else "w")
        if resumed:
            writer.truncate_after(sim.step)
        if writer.n_frames == 0:
            writer.append(sim)
    try:
        while sim.step < target:
            s = sim.step
            nxt = min(target, start + ((s - start) // k_every + 1) * k_every,
                      start + ((s - start) // k_rec + 1) * k_rec)
            sim.run_steps(nxt - s)
            if writer is not None and ((sim.step - start) % k_rec == 0 or sim.step == target):
                writer.append(sim)
            if (sim.step - start) % k_every == 0 or sim.step == target:
                if writer is not None:
                    writer.commit()
                save_checkpoint(sim, p, extra=notes)
                if callback is not None:
                    callback(sim)
        if not p.exists():
            save_checkpoint(sim, p, extra=notes)
    finally:
        if writer is not None:
            writer.close()
    return sim

r"""Files: HDF5 trajectories and checkpoints, VTK frames and time series for ParaView, movies.

Tracked (unwrapped) cell centroids by cell id from a trajectory file: :func:`read_tracks`
(from :mod:`activevertex.tracking`).

Every file is written to a temporary file in the same directory, flushed to disk and moved
into place with ``os.replace``, so a reader sees either the previous complete file or the new
complete one, never a half-written one; files get the mode the user's umask gives (as any file
``open()`` creates). Reading a file that is not ours, truncated or corrupt raises
:class:`FileFormatError` (a ``ValueError``) naming the file and what is wrong.

Trajectory schema (``format = "activevertex.trajectory"``, ``schema_version = 1``)
----------------------------------------------------------------------------------
Root attributes:

===================  ============================================================================
``format``           ``"activevertex.trajectory"``
``schema_version``   integer; readers refuse newer versions
``package_version``  ``activevertex.__version__`` of the writer
``created``          ISO 8601 UTC time the file was started
``simulation``       JSON: ``seed, dt, integrator, frame, t1_length, t1_reset_factor, t2_area``
                     (``null`` if only Tissues were written); ``seed``, ``dt`` and ``integrator``
                     are also plain attributes
``model``            JSON: ``lam, A0, beta, gamma, eta, boundary_tension`` (or ``null``)
``motility``         JSON: ``{"type": "Uniform" | "ExponentialGradient" | "Hotspots" | "PerCell", ...}``
``metadata``         JSON: the writer's ``metadata`` argument
``counter_names``    JSON list: the columns of ``frames/counters``
``sha256``           checksum of the other attributes (datasets carry Fletcher-32 chunk checksums)
===================  ============================================================================

Frames have different numbers of vertices and cells (T1s do not change them, but corner
merges, T2s and detachments do), so each per-vertex and per-cell quantity is **one
extendable dataset concatenated over frames**, sliced by per-frame start indices. Against
one group per frame this keeps the file at a fixed, small number of chunked, compressed
datasets however many frames it holds (HDF5 groups cost metadata and make opening slow at
10⁴ frames), and a frame is read with one contiguous slice per dataset.

==========================  ============  =============================================================
``frames/time``             (F,) f8       simulated time (time units)
``frames/step``             (F,) i8       step (−1: unknown)
``frames/box``              (F, 3) f8     ``(Lx, Ly, tilt)``; NaN row for a free tissue
``frames/counters``         (F, K) u8     event counters (columns ``counter_names``; 2⁶⁴−1: unknown, left out on reading)
``frames/vertex_start``     (F+1,) i8     frame f's vertices are rows ``vertex_start[f]:vertex_start[f+1]``
``frames/cell_start``       (F+1,) i8     same for cells
``frames/index_start``      (F+1,) i8     same for ``cells/indices``
``vertices/position``       (ΣNv, 2) f8   positions (bitwise as in the simulation)
``vertices/id``             (ΣNv,) u8     stable vertex ids
``cells/id``                (ΣNc,) u8     stable cell ids
``cells/size``              (ΣNc,) i4     ring lengths: CSR ``offsets = [0, cumsum(size)]`` per frame
``cells/indices``           (ΣI,) i4      CSR indices: counter-clockwise rings, frame-local vertex rows
``cells/data/<name>``       (ΣNc,) f8     optional per-cell values (``motility`` for Simulations)
==========================  ============  =============================================================

Checkpoint schema (``format = "activevertex.checkpoint"``, ``schema_version = 1``)
----------------------------------------------------------------------------------
Root attributes ``format, schema_version, package_version, created``, and JSON attributes
``config`` (as in ``Simulation.state()``), ``model``, ``motility``, ``counters``,
``body_force`` and ``extra``; integer attributes ``step`` and ``next_vertex_id``; ``sha256``, a
checksum over every other attribute and dataset (checked on reading). Groups
``initial`` and ``tissue`` (the tissue at construction, needed for the material-frame motility
of each cell, and now) each hold ``vertices`` (Nv, 2) f8, ``vertex_ids`` u8, ``cell_ids`` u8,
``offsets`` and ``indices`` i8 (CSR rings), a JSON attribute ``box`` and an integer attribute
``next_vertex_id`` (the tissue's counter of new vertex ids; absent in older files, which then
take the largest id + 1, and the root attribute for the resumed run). Datasets ``clamped``
(u8 ids) and, if set, ``external_forces/ids`` and ``external_forces/forces``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from activevertex import _core, _files
from activevertex import motility as _motility
from activevertex._checks import stable_ids
from activevertex.model import Model
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue
from activevertex.tracking import read_tracks

try:
    import h5py
except ImportError:  # pragma: no cover - exercised only without h5py
    h5py = None

__all__ = [
    "CHECKPOINT_FORMAT",
    "SCHEMA_VERSION",
    "TRAJECTORY_FORMAT",
    "FileFormatError",
    "Trajectory",
    "TrajectoryWriter",
    "load_checkpoint",
    "motility_from_json",
    "motility_to_json",
    "read_checkpoint",
    "read_tracks",
    "read_trajectory",
    "run_with_checkpoints",
    "save_checkpoint",
    "to_vtk",
    "to_vtk_series",
    "write_movie",
]

TRAJECTORY_FORMAT = "activevertex.trajectory"
CHECKPOINT_FORMAT = "activevertex.checkpoint"
SCHEMA_VERSION = 1
_UNKNOWN = np.iinfo(np.uint64).max
# Counters that files of earlier versions have as columns and this version no longer keeps
# (``steps_retaken``: steps replayed from a copy, now undone in place). Frames appended to such
# a file record them as unknown, and frames read back leave unknown counters out.
_RETIRED_COUNTERS = frozenset({"steps_retaken"})
_COMPRESSION: dict[str, Any] = {"compression": "gzip", "compression_opts": 4, "shuffle": True,
                                "fletcher32": True}  # checksummed chunks: corruption is detected
_LIBVER = "v110"  # HDF5 ≥ 1.10 file format: checksummed metadata


class FileFormatError(ValueError):
    """A file is not an activevertex file of the expected kind, is of a newer schema, or is
    truncated or corrupt. The message names the file and the problem."""


def _need_h5py() -> Any:
    if h5py is None:
        raise ImportError("activevertex.io needs h5py for trajectories and checkpoints; pip install h5py")
    return h5py


def _open_checked(path: str | os.PathLike[str], kind: str) -> Any:
    """Open an HDF5 file for reading and check its ``format`` and ``schema_version``."""
    hp = _need_h5py()
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file")
    try:
        f = hp.File(p, "r")
    except OSError as e:
        raise FileFormatError(f"{p}: not a readable HDF5 file (truncated, corrupt or another format): "
                              f"{e}") from None
    try:
        fmt = f.attrs.get("format")
        if isinstance(fmt, bytes):
            fmt = fmt.decode(errors="replace")
        if fmt != kind:
            raise FileFormatError(f"{p}: not an {kind} file (format attribute is {fmt!r}, expected {kind!r})")
        ver = f.attrs.get("schema_version")
        if ver is None or not isinstance(ver, (int, np.integer)):
            raise FileFormatError(f"{p}: missing or invalid schema_version attribute")
        if int(ver) > SCHEMA_VERSION or int(ver) < 1:
            raise FileFormatError(f"{p}: schema_version {int(ver)} is not supported by this activevertex "
                                  f"(reads 1..{SCHEMA_VERSION}); upgrade activevertex to read it")
    except FileFormatError:
        f.close()
        raise
    except (OSError, KeyError, RuntimeError, ValueError, TypeError) as e:
        f.close()
        raise FileFormatError(f"{p}: corrupt attributes: {e}") from None
    return f


def _json_attr(f: Any, name: str, path: Any, kind: type | tuple[type, ...] = object) -> Any:
    raw = f.attrs.get(name)
    if raw is None:
        raise FileFormatError(f"{path}: missing attribute {name!r}")
    try:
        value = json.loads(raw)
    except (TypeError, ValueError) as e:
        raise FileFormatError(f"{path}: attribute {name!r} is not valid JSON: {e}") from None
    if not isinstance(value, kind):
        raise FileFormatError(f"{path}: attribute {name!r} has the wrong JSON type: {raw!r}")
    return value


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _version() -> str:
    return str(_core.__version__)


# ---- JSON of the run's description -------------------------------------------------------------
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
            "t1_length": sim.t1_length, "t1_reset_factor": sim.t1_reset_factor, "t2_area": sim.t2_area}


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


# ---- trajectories -------------------------------------------------------------------------------
_FRAME_SETS = {  # name: (dtype, trailing shape)
    "frames/time": (np.float64, ()),
    "frames/step": (np.int64, ()),
    "frames/box": (np.float64, (3,)),
    "vertices/position": (np.float64, (2,)),
    "vertices/id": (np.uint64, ()),
    "cells/id": (np.uint64, ()),
    "cells/size": (np.int32, ()),
    "cells/indices": (np.int32, ()),
}
_STARTS = ("frames/vertex_start", "frames/cell_start", "frames/index_start")


class TrajectoryWriter:
    """Write frames of a run to an HDF5 trajectory (schema in the module docstring).

    Frames go to a temporary file beside ``path``; :meth:`commit` (every ``commit_every``
    frames, and on :meth:`close`) moves a complete copy into place atomically. Leaving a
    ``with`` block commits the frames appended so far, even if the block raised (a diverged run
    keeps what it recorded); if writing itself failed, the previous file is left untouched.

    Parameters
    ----------
    path : path-like
        The trajectory file (``.h5``).
    sim : Simulation, optional
        Describes the run in the file attributes (else the first appended Simulation does).
    mode : {"w", "a"}
        ``"w"`` starts a new file (replacing ``path`` on commit); ``"a"`` continues an existing
        trajectory (checked), or starts one if ``path`` does not exist.
    metadata : dict, optional
        JSON-able user metadata stored in the ``metadata`` attribute.
    commit_every : int, optional
        Commit after every this many frames (each commit copies the file).

    Examples
    --------
    >>> import activevertex as av, activevertex.io as avio
    >>> sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), motility=0.01)
    >>> with avio.TrajectoryWriter(path, sim) as w:          # doctest: +SKIP
    ...     for _ in range(10):
    ...         sim.run(0.5)
    ...         w.append(sim)
    """

    def __init__(self, path: str | os.PathLike[str], sim: Simulation | None = None, *, mode: str = "w",
                 metadata: Mapping[str, Any] | None = None, commit_every: int | None = None) -> None:
        hp = _need_h5py()
        if mode not in ("w", "a"):
            raise ValueError(f"mode must be 'w' (new trajectory) or 'a' (continue one), got {mode!r}")
        if sim is not None and not isinstance(sim, Simulation):
            raise TypeError(f"sim must be a Simulation or None, got {type(sim).__name__}")
        if commit_every is not None and (isinstance(commit_every, bool) or not isinstance(commit_every, int)
                                         or commit_every < 1):
            raise ValueError(f"commit_every must be a positive integer or None, got {commit_every!r}")
        self.path = Path(path)
        self.commit_every = commit_every
        self._since_commit = 0
        self._broken = False
        self._tmp = _files.temp_beside(self.path)
        try:
            if mode == "a" and self.path.exists():
                _open_checked(self.path, TRAJECTORY_FORMAT).close()
                with open(self.path, "rb") as src, open(self._tmp, "wb") as dst:
                    while chunk := src.read(1 << 22):
                        dst.write(chunk)
                self._f = hp.File(self._tmp, "a")
                if metadata is not None:
                    self._f.attrs["metadata"] = json.dumps(dict(metadata))
            else:
                self._f = hp.File(self._tmp, "w", libver=_LIBVER)
                self._init_file(metadata)
            if sim is not None and self._f.attrs.get("simulation", "null") == "null":
                self._describe(sim)
        except BaseException:
            self._tmp.unlink(missing_ok=True)
            raise

    def _init_file(self, metadata: Mapping[str, Any] | None) -> None:
        f = self._f
        f.attrs["format"] = TRAJECTORY_FORMAT
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["package_version"] = _version()
        f.attrs["created"] = _now()
        for k in ("simulation", "model", "motility", "counter_names"):
            f.attrs[k] = "null"
        f.attrs["metadata"] = json.dumps(dict(metadata or {}))
        for name, (dtype, tail) in _FRAME_SETS.items():
            f.create_dataset(name, shape=(0, *tail), maxshape=(None, *tail), dtype=dtype,
                             chunks=(4096 if not tail else 2048, *tail), **_COMPRESSION)
        for name in _STARTS:
            f.create_dataset(name, data=np.zeros(1, dtype=np.int64), maxshape=(None,), chunks=(1024,),
                             **_COMPRESSION)
        f.create_group("cells/data")

    def _describe(self, sim: Simulation) -> None:
        a = self._f.attrs
        a["simulation"] = json.dumps(_sim_json(sim))
        a["seed"], a["dt"], a["integrator"] = np.uint64(sim.seed), sim.dt, sim.integrator
        a["model"] = json.dumps(_model_json(sim.model))
        a["motility"] = json.dumps(motility_to_json(sim.motility))

    @property
    def n_frames(self) -> int:
        """Frames in the file so far."""
        return int(self._f["frames/time"].shape[0])

    def append(self, obj: Simulation | Tissue, time: float | None = None, step: int | None = None, *,
               counters: Mapping[str, int] | None = None,
               cell_data: Mapping[str, Any] | None = None) -> None:
        """Append a frame: the current state of a Simulation (time, step, counters and cell
        motilities taken from it unless given), or a Tissue (``time`` required).
        ``cell_data``: extra per-cell float arrays, the same names in every frame."""
        if self._broken:
            raise RuntimeError(f"{self.path}: an earlier write failed; this writer is closed")
        if isinstance(obj, Simulation):
            tissue = obj.tissue
            time = obj.time if time is None else time
            step = obj.step if step is None else step
            counters = obj.counters if counters is None else counters
            data = {"motility": obj.cell_motilities(), **dict(cell_data or {})}
            if self._f.attrs.get("simulation", "null") == "null":
                self._describe(obj)
        elif isinstance(obj, Tissue):
            if time is None:
                raise ValueError("time is required when appending a Tissue; pass time=...")
            tissue, data = obj, dict(cell_data or {})
        else:
            raise TypeError(f"append takes a Simulation or a Tissue, got {type(obj).__name__}")
        time = float(time)
        step = -1 if step is None else int(step)
        data = {k: np.asarray(v, dtype=np.float64).ravel() for k, v in data.items()}
        for k, v in data.items():
            if v.shape != (tissue.n_cells,):
                raise ValueError(f"cell_data[{k!r}] must have one value per cell ({tissue.n_cells}), "
                                 f"got {v.shape}")
        f = self._f
        existing = set(f["cells/data"].keys())
        if self.n_frames > 0 and existing != set(data):
            raise ValueError(f"cell_data names must be the same in every frame: the file has "
                             f"{sorted(existing)}, this frame has {sorted(data)}")
        names = json.loads(f.attrs["counter_names"])
        if counters is not None and names is None:
            if self.n_frames > 0:
                raise ValueError("counters must be given from the first frame on (or never)")
            names = sorted(counters)
        row = np.full(len(names or []), _UNKNOWN, dtype=np.uint64)
        if counters is not None:
            if set(counters) - set(names) or set(names) - set(counters) - _RETIRED_COUNTERS:
                raise ValueError(f"counters must have the keys {names}, got {sorted(counters)}")
            row[:] = [int(counters[k]) if k in counters else _UNKNOWN for k in names]
        off, idx = tissue.cells_csr
        box = np.full(3, np.nan) if tissue.box is None else np.asarray(tissue.box, dtype=np.float64)
        values = {
            "frames/time": np.array([time]), "frames/step": np.array([step], dtype=np.int64),
            "frames/box": box[None, :], "vertices/position": tissue.vertices,
            "vertices/id": tissue.vertex_ids,
            "cells/id": tissue.cell_ids, "cells/size": np.diff(off).astype(np.int32),
            "cells/indices": idx.astype(np.int32),
        }
        try:
            if names is not None and "frames/counters" not in f:
                f.attrs["counter_names"] = json.dumps(names)
                f.create_dataset("frames/counters", shape=(0, len(names)), maxshape=(None, len(names)),
                                 dtype=np.uint64, chunks=(256, len(names)), **_COMPRESSION)
            if names is not None:
                values["frames/counters"] = row[None, :]
            for k, v in data.items():
                if f"cells/data/{k}" not in f:
                    f.create_dataset(f"cells/data/{k}", shape=(0,), maxshape=(None,), dtype=np.float64,
                                     chunks=(4096,), **_COMPRESSION)
                values[f"cells/data/{k}"] = v
            for name, v in values.items():
                _extend(f[name], v)
            for name, n in zip(_STARTS, (tissue.n_vertices, tissue.n_cells, len(idx))):
                s = f[name]
                _extend(s, np.array([int(s[-1]) + n], dtype=np.int64))
        except BaseException:
            self._broken = True
            self._discard()
            raise
        self._since_commit += 1
        if self.commit_every is not None and self._since_commit >= self.commit_every:
            self.commit()

    def truncate_after(self, step: int) -> None:
        """Drop the frames whose step is beyond ``step`` (used when a run resumes from a checkpoint)."""
        f = self._f
        steps = f["frames/step"][:]
        keep = int(np.argmax(steps > step)) if np.any(steps > step) else len(steps)
        if keep == len(steps):
            return
        ends = {name: int(f[name][keep]) for name in _STARTS}
        for name, ds in _datasets(f):
            if name in _STARTS:
                ds.resize((keep + 1,))
            elif name.startswith("frames/"):
                ds.resize((keep, *ds.shape[1:]))
            elif name.startswith("vertices/"):
                ds.resize((ends["frames/vertex_start"], *ds.shape[1:]))
            elif name == "cells/indices":
                ds.resize((ends["frames/index_start"],))
            else:
                ds.resize((ends["frames/cell_start"], *ds.shape[1:]))

    def commit(self) -> None:
        """Make ``path`` a complete copy of everything appended so far (atomically)."""
        if self._broken:
            raise RuntimeError(f"{self.path}: an earlier write failed; nothing to commit")
        self._f.attrs["sha256"] = _digest(self._f, datasets=False)
        self._f.flush()
        staging = _files.temp_beside(self.path)
        try:
            self._f.close()
            with open(self._tmp, "rb") as src, open(staging, "wb") as dst:
                while chunk := src.read(1 << 22):
                    dst.write(chunk)
            _files.commit(staging, self.path)
        except BaseException:
            staging.unlink(missing_ok=True)
            self._broken = True
            self._tmp.unlink(missing_ok=True)
            raise
        self._f = _need_h5py().File(self._tmp, "a")
        self._since_commit = 0

    def close(self) -> None:
        """Commit and close (idempotent)."""
        if self._broken:
            return
        self._f.attrs["sha256"] = _digest(self._f, datasets=False)
        self._f.close()
        _files.commit(self._tmp, self.path)
        self._broken = True  # closed

    def abort(self) -> None:
        """Close without committing: ``path`` keeps its last committed content."""
        if not self._broken:
            self._broken = True
            self._discard()

    def _discard(self) -> None:
        with contextlib.suppress(Exception):
            self._f.close()
        self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> TrajectoryWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            if not self._broken:
                self.abort()


def _extend(ds: Any, v: np.ndarray) -> None:
    n = ds.shape[0]
    ds.resize((n + len(v), *ds.shape[1:]))
    if len(v):
        ds[n:] = v


def _datasets(f: Any) -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    f.visititems(lambda name, obj: out.append((name, obj)) if isinstance(obj, h5py.Dataset) else None)
    return out


@dataclasses.dataclass
class Trajectory:
    """Frames read from a trajectory file: ``frames[i]`` is a Tissue at ``times[i]``."""

    path: str
    times: np.ndarray
    steps: np.ndarray
    frames: list[Tissue]
    counters: list[dict[str, int] | None]
    cell_data: list[dict[str, np.ndarray]]
    attrs: dict[str, Any]

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, i: int) -> Tissue:
        return self.frames[i]

    def __iter__(self) -> Iterator[Tissue]:
        return iter(self.frames)


def read_trajectory(path: str | os.PathLike[str]) -> Trajectory:
    """Read a whole trajectory written by :class:`TrajectoryWriter`. Positions, ids and boxes
    are bitwise those written.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    FileFormatError
        Anything else wrong with the file (not HDF5, not a trajectory, newer schema, truncated,
        corrupt, datasets of the wrong dtype or shape, frames that are not valid tissues); the
        message names the file and the problem.
    """
    p = Path(path)
    with _open_checked(p, TRAJECTORY_FORMAT) as f:
        try:
            if f.attrs.get("sha256") != _digest(f, datasets=False):
                raise FileFormatError(f"{p}: corrupt trajectory: its attributes do not match their sha256 "
                                      "checksum")
            attrs = {k: f.attrs[k] for k in ("format", "schema_version", "package_version", "created")}
            attrs["schema_version"] = int(attrs["schema_version"])
            for k in ("simulation", "model", "motility", "metadata", "counter_names"):
                attrs[k] = _json_attr(f, k, p)
            arr = {name: f[name][()] for name in (*_FRAME_SETS, *_STARTS)}
            counters = f["frames/counters"][()] if "frames/counters" in f else None
            data = {k: f[f"cells/data/{k}"][()] for k in f["cells/data"]}
        except FileFormatError:
            raise
        except (OSError, KeyError, RuntimeError, ValueError, TypeError) as e:
            raise FileFormatError(f"{p}: truncated or corrupt trajectory: {e}") from None
    names = attrs["counter_names"]
    _check_layout(p, arr, counters, data, names)
    try:
        return _frames(p, arr, counters, data, names or [], attrs)
    except FileFormatError:
        raise
    except (ValueError, TypeError, IndexError, OverflowError, _core.ActiveVertexError) as e:
        raise FileFormatError(f"{p}: inconsistent trajectory: {e}") from None


def _check_layout(p: Path, arr: Mapping[str, np.ndarray], counters: np.ndarray | None,
                  data: Mapping[str, np.ndarray], names: Any) -> None:
    """Raise FileFormatError unless every dataset has the schema's kind of dtype and shape."""
    def bad(name: str, a: np.ndarray, want: str) -> FileFormatError:
        return FileFormatError(f"{p}: {name} must be {want}, got dtype {a.dtype} and shape {a.shape}")

    for name, (dtype, tail) in _FRAME_SETS.items():
        a, kind = arr[name], "f" if np.dtype(dtype).kind == "f" else "iu"
        if a.dtype.kind not in kind or a.shape[1:] != tail or a.ndim != 1 + len(tail):
            raise bad(name, a, f"{'float' if kind == 'f' else 'integer'} of shape (n, {', '.join(map(str, tail))})"
                      if tail else f"a 1-d {'float' if kind == 'f' else 'integer'} array")
    for name in _STARTS:
        a = arr[name]
        if a.dtype.kind not in "iu" or a.ndim != 1 or (a.size and (a.min() < 0 or a.max() > 2**53)):
            raise bad(name, a, "a 1-d array of non-negative integers")
    if names is not None and not (isinstance(names, list) and all(isinstance(k, str) for k in names)):
        raise FileFormatError(f"{p}: attribute 'counter_names' must be a JSON list of names, got {names!r}")
    if counters is not None and (counters.dtype.kind not in "iu" or counters.ndim != 2
                                 or counters.shape[1] != len(names or [])):
        raise bad("frames/counters", counters, f"an integer array of shape (n, {len(names or [])})")
    for k, v in data.items():
        if v.dtype.kind not in "fiu" or v.ndim != 1:
            raise bad(f"cells/data/{k}", v, "a 1-d array of numbers")


def _frames(p: Path, arr: Mapping[str, np.ndarray], counters: np.ndarray | None, data: Mapping[str, np.ndarray],
            names: list[str], attrs: dict[str, Any]) -> Trajectory:
    n = len(arr["frames/time"])
    vs, cs, js = (arr[k].astype(np.int64) for k in _STARTS)
    checks = [
        (len(arr["frames/step"]) == n and len(arr["frames/box"]) == n, "frames/* have different lengths"),
        (len(vs) == len(cs) == len(js) == n + 1, "frames/*_start must have one entry more than frames"),
        (all(len(s) and s[0] == 0 and np.all(np.diff(s) >= 0) for s in (vs, cs, js)),
         "frames/*_start must start at 0 and not decrease"),
        (len(arr["vertices/position"]) == len(arr["vertices/id"]) == vs[-1],
         "vertices/* do not match vertex_start"),
        (len(arr["cells/id"]) == len(arr["cells/size"]) == cs[-1], "cells/* do not match cell_start"),
        (len(arr["cells/indices"]) == js[-1], "cells/indices does not match index_start"),
        (counters is None or len(counters) == n, "frames/counters has the wrong length"),
        (all(len(v) == cs[-1] for v in data.values()), "cells/data/* do not match cell_start"),
    ]
    for ok, what in checks:
        if not ok:
            raise FileFormatError(f"{p}: inconsistent trajectory: {what}")
    frames, ctr, cdata = [], [], []
    for i in range(n):
        v0, v1, c0, c1, j0, j1 = vs[i], vs[i + 1], cs[i], cs[i + 1], js[i], js[i + 1]
        sizes = arr["cells/size"][c0:c1].astype(np.int64)
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        if offsets[-1] != j1 - j0:
            raise FileFormatError(f"{p}: frame {i}: cells/size does not add up to its cells/indices")
        box = arr["frames/box"][i]
        try:
            frames.append(_tissue_from_arrays(
                arr["vertices/position"][v0:v1], offsets, arr["cells/indices"][j0:j1],
                None if np.isnan(box).all() else box, arr["vertices/id"][v0:v1], arr["cells/id"][c0:c1]))
        except (ValueError, _core.ActiveVertexError) as e:
            raise FileFormatError(f"{p}: frame {i} is not a valid tissue: {e}") from None
        row = None if counters is None else counters[i]
        known = row is not None and not np.all(row == _UNKNOWN)
        ctr.append({k: int(x) for k, x in zip(names, row) if x != _UNKNOWN} if known and row is not None else None)
        cdata.append({k: v[c0:c1].copy() for k, v in data.items()})
    return Trajectory(str(p), arr["frames/time"], arr["frames/step"], frames, ctr, cdata, attrs)


# ---- checkpoints ------------------------------------------------------------------------------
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


def _digest(f: Any, datasets: bool = True) -> str:
    """SHA-256 over every attribute (but ``sha256``) and, with ``datasets``, every dataset of an
    open file."""
    h = hashlib.sha256()

    def add(name: str, obj: Any) -> None:
        h.update(name.encode())
        for k in sorted(obj.attrs):
            if k != "sha256":
                h.update(k.encode() + repr(obj.attrs[k]).encode())
        if datasets and isinstance(obj, h5py.Dataset):
            a = obj[()]
            h.update(str(a.dtype).encode() + repr(a.shape).encode() + np.ascontiguousarray(a).tobytes())

    add("/", f)
    f.visititems(add)
    return h.hexdigest()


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


# ---- VTK and movies ---------------------------------------------------------------------------
def to_vtk(tissue: Tissue, path: str | os.PathLike[str], cell_data: Mapping[str, Any] | None = None) -> None:
    """Write one frame for ParaView through meshio (format from the suffix; ``.vtu`` is usual).

    Cells are polygons (in blocks of equal size, as VTK readers group them); cell data are
    ``area``, ``perimeter``, ``shape_index``, ``id`` (stable cell id) and every ``cell_data``
    entry (one value per cell in ``tissue.cells`` order, e.g. ``sim.cell_motilities()``).
    Periodic cells are unwrapped across the box, so their vertices are repeated per cell."""
    try:
        import meshio
    except ImportError:
        raise ImportError("to_vtk needs meshio; pip install meshio") from None
    if not isinstance(tissue, Tissue):
        raise TypeError(f"tissue must be a Tissue, got {type(tissue).__name__}")
    data = {"area": tissue.areas(), "perimeter": tissue.perimeters(), "shape_index": tissue.shape_index(),
            "id": tissue.cell_ids.astype(np.int64)}
    for k, val in (cell_data or {}).items():
        a = np.asarray(val, dtype=np.float64).ravel()
        if a.shape != (tissue.n_cells,):
            raise ValueError(f"cell_data[{k!r}] must have one value per cell ({tissue.n_cells}), "
                             f"got {a.shape}")
        data[str(k)] = a
    rings = tissue.cells
    if tissue.box is None:
        pts2 = tissue.vertices
        conn = rings
    else:
        polys = tissue.polygons()
        pts2 = np.concatenate(polys)
        starts = np.concatenate([[0], np.cumsum([len(q) for q in polys])])
        conn = [np.arange(starts[i], starts[i + 1]) for i in range(len(polys))]
    points3 = np.column_stack([pts2, np.zeros(len(pts2))])
    sizes = np.array([len(r) for r in conn])
    blocks: list[Any] = []
    block_data: dict[str, list[Any]] = {k: [] for k in data}
    for n in np.unique(sizes):
        sel = np.flatnonzero(sizes == n)
        blocks.append(("polygon", np.array([conn[i] for i in sel], dtype=np.int64)))
        for k, a in data.items():
            block_data[k].append(a[sel])
    target = Path(path)
    with _files.atomic_path(target) as tmp:
        meshio.write(tmp, meshio.Mesh(points3, blocks, cell_data=block_data),
                     file_format=_meshio_format(target))


def _meshio_format(p: Path) -> str | None:
    import meshio

    ext = p.suffix.lower()
    fmts = meshio.extension_to_filetypes.get(ext) if hasattr(meshio, "extension_to_filetypes") else None
    if not fmts:
        raise ValueError(f"path {p}: meshio does not know the suffix {ext!r}; use .vtu (ParaView) or .vtk")
    return fmts[0]


def to_vtk_series(trajectory: Trajectory | str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """Write a trajectory as a ParaView time series: one ``.vtu`` per frame and a ``.pvd`` index.

    ``path`` is the index (``run.pvd``); frame ``i`` goes to ``run/frame_<i>.vtu`` beside it,
    written by :func:`to_vtk` with the frame's cell data (e.g. ``motility``). The index lists
    every frame with its simulated time (``timestep``, exact) and is written last, atomically,
    so ParaView never sees a series with missing frames. Returns the index's path.

    Examples
    --------
    >>> avio.to_vtk_series("run.h5", "run.pvd")       # doctest: +SKIP
    """
    if isinstance(trajectory, (str, os.PathLike)):
        trajectory = read_trajectory(trajectory)
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory or a trajectory file, got {type(trajectory).__name__}")
    index = Path(path)
    if index.suffix.lower() != ".pvd":
        raise ValueError(f"path {index}: the index of a VTK time series must end in .pvd (e.g. run.pvd)")
    folder = index.with_suffix("")
    folder.mkdir(parents=True, exist_ok=True)
    width = max(6, len(str(len(trajectory) - 1)))
    entries = []
    for i, (t, time, data) in enumerate(zip(trajectory.frames, trajectory.times, trajectory.cell_data)):
        name = f"frame_{i:0{width}d}.vtu"
        to_vtk(t, folder / name, cell_data=data)
        entries.append(f'    <DataSet timestep="{float(time)!r}" group="" part="0" '
                       f'file="{folder.name}/{name}"/>')
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            "  <Collection>\n" + "".join(e + "\n" for e in entries) + "  </Collection>\n</VTKFile>\n")
    with _files.atomic_path(index) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return index


def write_movie(trajectory: Trajectory | str | os.PathLike[str] | Sequence[Tissue],
                path: str | os.PathLike[str], *, fps: float = 10,
                color_by: str | Callable[[Tissue], Any] | None = "motility",
                cmap: str = "viridis", clim: tuple[float, float] | None = None, dpi: int = 100,
                width: float = 6.0) -> None:
    """Animate a run, cells coloured by a per-cell value, and write it (atomically).

    ``trajectory``: a :class:`Trajectory`, a trajectory file, or a sequence of Tissues.
    ``color_by``: a name in the frames' cell data (e.g. ``"motility"``), ``"area"``,
    ``"perimeter"``, ``"shape_index"``, a function ``tissue -> (n_cells,)``, or None (one
    colour). ``clim``: colour limits (default: the range over all frames). ``.gif`` is written
    with Pillow; other suffixes (``.mp4``) need ffmpeg."""
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    from activevertex import plot

    if isinstance(trajectory, (str, os.PathLike)):
        trajectory = read_trajectory(trajectory)
    if isinstance(trajectory, Trajectory):
        frames, times, cdata = trajectory.frames, list(trajectory.times), trajectory.cell_data
    else:
        frames = list(trajectory)
        if not all(isinstance(t, Tissue) for t in frames):
            raise TypeError("trajectory must be a Trajectory, a trajectory file or a sequence of Tissues")
        times, cdata = [None] * len(frames), [{} for _ in frames]
    if not frames:
        raise ValueError("trajectory has no frames; append at least one")
    fps = float(fps)
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    p = Path(path)
    if p.suffix.lower() == ".gif":
        writer: Any = animation.PillowWriter(fps=fps)  # type: ignore[arg-type]  # any fps > 0 works
    elif animation.writers.is_available("ffmpeg"):
        writer = animation.FFMpegWriter(fps=fps)  # type: ignore[arg-type]  # any fps > 0 works
    else:
        raise ValueError(f"path {p}: writing {p.suffix or 'this format'} needs ffmpeg, which is not "
                         "installed; write a .gif instead or install ffmpeg")

    def values(i: int, t: Tissue) -> np.ndarray | None:
        if color_by is None:
            return None
        if callable(color_by):
            v = color_by(t)
        elif color_by in cdata[i]:
            v = cdata[i][color_by]
        elif color_by in ("area", "perimeter", "shape_index", "n_sides"):
            v = plot.cell_values(t, color_by)
        else:
            raise ValueError(f"color_by={color_by!r} is not in the frames' cell data {sorted(cdata[i])} "
                             "nor one of 'area', 'perimeter', 'shape_index'; pass one of those, a function, "
                             "or None")
        v = np.asarray(v, dtype=np.float64).ravel()
        if v.shape != (t.n_cells,):
            raise ValueError(f"color_by gave {v.shape} values for frame {i}; need one per cell ({t.n_cells})")
        return v

    vals = [values(i, t) for i, t in enumerate(frames)]
    corners = [plot.box_corners(t.box) for t in frames if t.box is not None]
    allp = np.concatenate([np.concatenate(t.polygons()) for t in frames] + corners)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.03 * float(max(hi - lo))
    if clim is None and vals[0] is not None:
        finite = np.concatenate([v[np.isfinite(v)] for v in vals if v is not None] or [np.zeros(1)])
        clim = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    aspect = float((hi[1] - lo[1] + 2 * pad) / (hi[0] - lo[0] + 2 * pad))
    fig = Figure(figsize=(width, max(1.5, width * aspect) + 0.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if vals[0] is not None and clim is not None:  # clim is set whenever there are values
        label = color_by if isinstance(color_by, str) else "value"
        fig.colorbar(ScalarMappable(Normalize(*clim), cmap), ax=ax, shrink=0.7, label=label)
    with _files.atomic_path(p) as tmp, writer.saving(fig, str(tmp), dpi):
        for i in range(len(frames)):
            ax.clear()
            plot.tissue(frames[i], ax, color_by=vals[i], cmap=cmap, clim=clim, colorbar=False)
            ax.set_xlim(lo[0] - pad, hi[0] + pad)
            ax.set_ylim(lo[1] - pad, hi[1] + pad)
            ax.set_axis_off()
            ax.set_title("" if times[i] is None else f"t = {times[i]:g}")
            writer.grab_frame()

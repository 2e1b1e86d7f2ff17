"""HDF5 trajectories: :class:`TrajectoryWriter` and :func:`read_trajectory` (schema in :mod:`activevertex.io`)."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from activevertex import _core, _files
from activevertex.io._common import (
    _COMPRESSION,
    _LIBVER,
    _RETIRED_COUNTERS,
    _UNKNOWN,
    SCHEMA_VERSION,
    TRAJECTORY_FORMAT,
    FileFormatError,
    _digest,
    _json_attr,
    _need_h5py,
    _now,
    _open_checked,
    _version,
    h5py,
)
from activevertex.io.describe import (
    _model_json,
    _sim_json,
    _tissue_from_arrays,
    motility_to_json,
)
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue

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
        # Counters the engine has and an earlier version's file lacks get their own columns
        # (unknown in the earlier frames).
        added = sorted((set(counters) - set(names)) & set(_core.COUNTER_NAMES)) \
            if counters is not None and names is not None and "frames/counters" in f else []
        if counters is not None:
            if set(counters) - set(names) - set(added) or set(names) - set(counters) - _RETIRED_COUNTERS:
                raise ValueError(f"counters must have the keys {names}, got {sorted(counters)}")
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
            if added:
                names = _widen_counters(f, names, added)
            if names is not None and "frames/counters" not in f:
                f.attrs["counter_names"] = json.dumps(names)
                f.create_dataset("frames/counters", shape=(0, len(names)), maxshape=(None, len(names)),
                                 dtype=np.uint64, chunks=(256, len(names)), **_COMPRESSION)
            if names is not None:
                row = np.full(len(names), _UNKNOWN, dtype=np.uint64)
                if counters is not None:
                    row[:] = [int(counters[k]) if k in counters else _UNKNOWN for k in names]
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


def _widen_counters(f: Any, names: list[str], added: list[str]) -> list[str]:
    """Give ``frames/counters`` a column for each of ``added`` (unknown in the frames so far);
    returns the new column names."""
    old = f["frames/counters"][()]
    del f["frames/counters"]
    wide = names + added
    ds = f.create_dataset("frames/counters", shape=(len(old), len(wide)), maxshape=(None, len(wide)),
                          dtype=np.uint64, chunks=(256, len(wide)), fillvalue=_UNKNOWN, **_COMPRESSION)
    if len(old):
        ds[:, :len(names)] = old
    f.attrs["counter_names"] = json.dumps(wide)
    return wide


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

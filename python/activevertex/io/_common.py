"""What every file reader and writer shares: formats, the error, checked opening, attributes."""

from __future__ import annotations

import hashlib
import json
import os
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from activevertex import _core

try:
    import h5py
except ImportError:  # pragma: no cover - exercised only without h5py
    h5py = None


TRAJECTORY_FORMAT = "activevertex.trajectory"


CHECKPOINT_FORMAT = "activevertex.checkpoint"


SCHEMA_VERSION = 1


_UNKNOWN = np.iinfo(np.uint64).max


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

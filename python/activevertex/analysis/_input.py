"""Input checks of the analysis functions: the message starts with the argument's name and says
how to fix it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _real_array(x: Any, name: str, *, allow_nan: bool = False) -> np.ndarray:
    """Return ``x`` as a float64 array, rejecting non-numeric dtypes and non-finite values."""
    try:
        arr = np.asarray(x)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{name}: cannot be read as a numeric array ({exc}); "
                         "pass a rectangular array of real numbers") from None
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{name}: expected real numbers, got dtype {arr.dtype}; "
                         f"convert it with np.asarray({name}, dtype=float)")
    arr = arr.astype(np.float64, copy=False)
    bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        hint = " (NaN may mark a missing cell, inf never)" if allow_nan else ""
        raise ValueError(f"{name}: non-finite value {arr[where]} at index {where}{hint}; "
                         "remove or replace it")
    return arr


def _shaped(x: Any, name: str, ndims: tuple[int, ...], expect: str, *,
            last: int | None = None, allow_nan: bool = False) -> np.ndarray:
    arr = _real_array(x, name, allow_nan=allow_nan)
    if arr.ndim not in ndims or (last is not None and arr.shape[-1] != last):
        raise ValueError(f"{name}: expected shape {expect}, got {arr.shape}")
    return arr


def _scalar(x: Any, name: str) -> float:
    """Return ``x`` as a finite float > 0."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a real number, got {type(x).__name__}")
    v = float(x)
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name}: must be a finite number > 0, got {x!r}")
    return v


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def _axis(x: Any, name: str) -> int:
    if not _is_int(x) or x not in (0, 1):
        raise ValueError(f"{name}: must be 0 (x) or 1 (y), got {x!r}")
    return int(x)


def _increasing(x: Any, name: str, min_len: int = 2) -> np.ndarray:
    t = _shaped(x, name, (1,), "(n,)")
    if t.size < min_len:
        raise ValueError(f"{name}: need at least {min_len} samples, got {t.size}")
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"{name}: must be strictly increasing; sort the samples and drop duplicates")
    return t


def _same_length(y: Any, name: str, t: np.ndarray, tname: str) -> np.ndarray:
    arr = _shaped(y, name, (1,), f"({tname}.size,) = ({t.size},)")
    if arr.size != t.size:
        raise ValueError(f"{name}: has {arr.size} samples but {tname} has {t.size}; pass matching arrays")
    return arr

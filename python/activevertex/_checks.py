"""Argument checks shared by the package: messages name the argument and the fix.

One behaviour everywhere: a value of the wrong type raises :class:`TypeError`, a value of the
right type that makes no sense raises :class:`ValueError`; both name the argument, say what it
must be and what was given.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def finite(name: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    """Return ``value`` as a float, or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if positive and v <= 0:
        raise ValueError(f"{name} must be > 0, got {v}")
    if nonneg and v < 0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """A finite number > 0 (``>= 0`` with ``allow_zero``) as a float, or raise naming ``name``."""
    return finite(name, value, positive=not allow_zero, nonneg=allow_zero)


def integer(name: str, value: Any, *, minimum: int = 1) -> int:
    """An integer >= ``minimum``, or raise naming ``name`` (a float, even a whole one, is the
    wrong type: counts are integers)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    return int(value)


def choice(name: str, value: Any, options: tuple[str, ...]) -> str:
    """One of ``options``, or raise naming ``name`` and the options."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be one of {options}, got {type(value).__name__} {value!r}")
    if value not in options:
        raise ValueError(f"{name} must be one of {options}, got {value!r}")
    return value


def points(name: str, value: Any, n: int | None = None) -> np.ndarray:
    """Return an (n, 2) float64 array, or raise naming ``name`` with the expected shape."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{name} must be an array of numbers with shape (n, 2): {e}") from None
    if a.ndim != 2 or a.shape[1] != 2 or (n is not None and a.shape[0] != n):
        want = f"({n}, 2)" if n is not None else "(n, 2)"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values; pass finite coordinates")
    return np.ascontiguousarray(a)


def stable_ids(name: str, value: Any) -> list[int]:
    """Return stable ids (integers in [0, 2**64)) as a list, or raise naming ``name``."""
    out = []
    for i in value:
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise TypeError(f"{name} must be integers (stable ids), got {i!r}")
        if not 0 <= int(i) < 2**64:
            raise ValueError(f"{name} must be stable ids in [0, 2**64), got {int(i)}")
        out.append(int(i))
    return out

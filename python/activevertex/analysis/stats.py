"""Ensemble statistics, level crossings and simple fits shared by the protocols.

Two standard errors live here on purpose: :func:`mean_err` skips non-finite members (a
member whose estimate failed), :func:`stderr` expects every member finite. They agree to
rounding on finite data but are not bitwise the same, and each protocol's pinned numbers
come from the one it has always used.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["crossing_time", "first_crossing", "fit_line", "jackknife", "log_binned", "mean_err",
           "power_law_fit", "running_mean", "stderr"]


def mean_err(x: Any, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean over ``axis`` of the finite values, and its standard error ``s/√n``.

    Non-finite entries (a member whose estimate failed) are left out; the mean is NaN with no
    finite value, the error NaN with fewer than two.
    """
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    n = ok.sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, np.where(ok, x, 0.0).sum(axis=axis) / n, np.nan)
        dev = np.where(ok, x - np.expand_dims(mean, axis), 0.0)
        err = np.where(n > 1, np.sqrt((dev**2).sum(axis=axis) / np.maximum(n - 1, 1) / np.maximum(n, 1)), np.nan)
    return mean, err


def stderr(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """Standard error of the mean over ``axis``, ``std(ddof=1)/√n`` (NaN with fewer than two)."""
    n = x.shape[axis]
    if n < 2:
        return np.full(np.delete(x.shape, axis), np.nan)
    return np.std(x, axis=axis, ddof=1) / math.sqrt(n)


def jackknife(values: Sequence[float], full: float) -> float:
    """Jackknife standard error from leave-one-out estimates (NaN if < 2 or any NaN)."""
    v = np.asarray(values, dtype=float)
    n = v.size
    if n < 2 or not np.all(np.isfinite(v)) or not math.isfinite(full):
        return math.nan
    return float(math.sqrt((n - 1) / n * np.sum((v - v.mean()) ** 2)))


def crossing_time(t: Any, y: Any, i: int, level: float) -> float:
    """Time at which ``y`` passes ``level`` between samples ``i - 1`` and ``i`` (linear
    interpolation): the one interpolation of every level crossing in the package."""
    return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))


def first_crossing(t: Any, y: Any, level: float) -> float:
    """First time ``y`` reaches ``level`` from below (NaN if never; ``t[0]`` if it starts
    there); NaN samples never count as reached."""
    hit = np.flatnonzero(np.nan_to_num(y, nan=-np.inf) >= level)
    if hit.size == 0:
        return math.nan
    i = int(hit[0])
    if i == 0:
        return float(t[0])
    return crossing_time(t, y, i, level)


def running_mean(y: Any, window: int) -> np.ndarray:
    """Centred running mean over ``window`` samples (shorter at the ends), NaN-aware."""
    if window <= 1:
        return np.asarray(y, dtype=float)
    y = np.asarray(y, dtype=float)
    h = window // 2
    out = np.full_like(y, np.nan)
    for i in range(len(y)):
        seg = y[max(0, i - h) : i + h + 1]
        if np.isfinite(seg).any():
            out[i] = np.nanmean(seg)
    return out


def log_binned(t: np.ndarray, y: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``y`` (last axis) over the samples in each bin of ``t`` (empty bins dropped)."""
    idx = np.digitize(t, edges) - 1
    keep = [b for b in range(edges.size - 1) if np.any(idx == b)]
    tb = np.array([t[idx == b].mean() for b in keep])
    yb = np.stack([y[..., idx == b].mean(axis=-1) for b in keep], axis=-1)
    return tb, yb


def fit_line(x: np.ndarray, y: np.ndarray, min_points: int = 3) -> dict[str, float]:
    """Least-squares line through the finite ``y``: slope, intercept, R² (NaN with fewer than
    ``min_points``)."""
    from scipy import stats

    ok = np.isfinite(y)
    if ok.sum() < min_points:
        return {"slope": math.nan, "intercept": math.nan, "r2": math.nan}
    r = stats.linregress(x[ok], y[ok])
    return {"slope": float(r.slope), "intercept": float(r.intercept), "r2": float(r.rvalue**2)}


def power_law_fit(x: Any, y: Any, min_points: int = 3) -> tuple[float, float]:
    r"""Exponent :math:`\alpha` of :math:`y \propto x^{-\alpha}` by least squares in log–log, and
    its standard error, over the finite positive ``y`` (NaN, NaN with fewer than ``min_points``)."""
    from scipy import stats

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(y) & (y > 0)
    if ok.sum() < min_points:
        return math.nan, math.nan
    r = stats.linregress(np.log(x[ok]), np.log(y[ok]))
    return float(-r.slope), float(r.stderr)

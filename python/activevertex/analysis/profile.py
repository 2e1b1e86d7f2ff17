"""Height profiles along a line: gap filling, smoothing, roughness and protrusions (the limb-bud
protocol's measures of a sheet's free edge)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from activevertex._checks import positive


def _interp_nan(y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    if ok.all() or not ok.any():
        return y.copy()
    i = np.arange(len(y))
    return np.interp(i, i[ok], y[ok])


def smooth_profile(h: Any, bin_width: float, smooth: float) -> np.ndarray:
    """Gaps (NaN) linearly interpolated, then a Gaussian filter of width ``smooth`` (length
    units; 0: none)."""
    from scipy.ndimage import gaussian_filter1d

    y = _interp_nan(np.asarray(h, dtype=float))
    if smooth > 0 and np.isfinite(y).all():
        y = gaussian_filter1d(y, smooth / bin_width, mode="nearest")
    return y


def roughness(x: Any, h: Any) -> float:
    """Standard deviation of a profile about its least-squares quadratic (NaN ignored)."""
    x, h = np.asarray(x, dtype=float), np.asarray(h, dtype=float)
    ok = np.isfinite(h)
    if ok.sum() < 4:
        return math.nan
    coef = np.polyfit(x[ok], h[ok], 2)
    return float(np.std(h[ok] - np.polyval(coef, x[ok])))


def detect_protrusions(x: Any, h: Any, prominence: float, *, smooth: float = 1.0,
                       detrend: bool = True) -> np.ndarray:
    """Positions of the protrusions of a height profile ``h(x)`` (equally spaced ``x``).

    The profile is gap-filled, Gaussian-smoothed over ``smooth`` length units and (``detrend``)
    its least-squares quadratic is removed (the sheet's large-scale dome between its clamped
    ends is not a protrusion); then ``scipy.signal.find_peaks(h, prominence=prominence)``.
    Returns the x of the peaks."""
    from scipy.signal import find_peaks

    x = np.asarray(x, dtype=float)
    h = np.asarray(h, dtype=float)
    if x.ndim != 1 or h.shape != x.shape or len(x) < 3:
        raise ValueError(f"x and h must be 1-d arrays of the same length >= 3, got shapes {x.shape}, {h.shape}")
    prominence = positive("prominence", prominence)
    smooth = positive("smooth", smooth, allow_zero=True)
    dx = float(np.mean(np.diff(x)))
    if not dx > 0:
        raise ValueError("x must be increasing")
    y = smooth_profile(h, dx, smooth)
    if not np.isfinite(y).all():
        return np.empty(0)
    if detrend:
        y = y - np.polyval(np.polyfit(x, y, 2), x)
    peaks, _ = find_peaks(y, prominence=prominence)
    return x[peaks]

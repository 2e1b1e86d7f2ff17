"""Ensemble statistics shared by the protocols."""

from __future__ import annotations

import numpy as np


def mean_err(x: np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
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

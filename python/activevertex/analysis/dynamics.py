"""Dynamics of tracked cells: overlap function, :math:`\tau_\alpha`, mean square displacement, event counts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from activevertex.analysis._input import (
    _increasing,
    _is_int,
    _same_length,
    _scalar,
    _shaped,
)
from activevertex.analysis.stats import crossing_time


def _origin_frames(origins: Any, n_frames: int) -> np.ndarray:
    if origins is None:
        return np.arange(n_frames)
    if _is_int(origins):
        if origins < 1:
            raise ValueError(f"origins: a stride must be >= 1, got {origins}")
        return np.arange(0, n_frames, int(origins))
    arr = np.asarray(origins)
    if arr.ndim != 1 or arr.size == 0 or arr.dtype.kind not in "iu":
        raise ValueError("origins: expected None (every frame), an integer stride, "
                         "or a non-empty 1-D array of integer frame indices")
    if arr.min() < 0 or arr.max() >= n_frames:
        raise ValueError(f"origins: frame indices must lie in [0, {n_frames - 1}]")
    return np.unique(arr)


def _lag_average(positions: Any, origins: Any, max_lag: Any, remove_drift: bool, kernel) -> np.ndarray:
    """Average ``kernel(|dr|^2)`` over valid cells, then over origins, for each lag."""
    pos = _shaped(positions, "positions", (3,), "(n_frames, n_cells, 2)", last=2, allow_nan=True)
    n_frames = pos.shape[0]
    t0_all = _origin_frames(origins, n_frames)
    if max_lag is None:
        max_lag = n_frames - 1
    elif not _is_int(max_lag) or not 0 <= max_lag < n_frames:
        raise ValueError(f"max_lag: must be an integer in [0, {n_frames - 1}] or None, got {max_lag!r}")
    out = np.full(int(max_lag) + 1, np.nan)
    for lag in range(int(max_lag) + 1):
        t0 = t0_all[t0_all + lag < n_frames]
        if t0.size == 0:
            continue
        d = pos[t0 + lag] - pos[t0]                      # (n_origins, n_cells, 2)
        valid = np.isfinite(d).all(axis=2)               # cell present at both frames
        d = np.where(valid[..., None], d, 0.0)
        n_valid = valid.sum(axis=1)
        ok = n_valid > 0
        if not ok.any():
            continue
        if remove_drift:
            drift = d.sum(axis=1) / np.maximum(n_valid, 1)[:, None]
            d = np.where(valid[..., None], d - drift[:, None, :], 0.0)
        values = np.where(valid, kernel((d**2).sum(axis=2)), 0.0)
        out[lag] = np.mean(values.sum(axis=1)[ok] / n_valid[ok])
    return out


def overlap_function(positions: Any, a: float = 0.5, origins: Any = None, *,
                     max_lag: int | None = None, remove_drift: bool = False) -> np.ndarray:
    r"""Self overlap function :math:`Q(t)` of tracked cells.

    .. math::

        Q(t) = \Big\langle \frac{1}{N} \sum_{c=1}^{N}
               \Theta\big(a - |\mathbf r_c(t_0 + t) - \mathbf r_c(t_0)|\big) \Big\rangle_{t_0}

    with :math:`\Theta(x) = 1` for :math:`x > 0` and 0 otherwise, so :math:`Q(0) = 1` and
    :math:`Q` decays as cells leave a disc of radius :math:`a` around their position at
    :math:`t_0`. (The study writes "W(x<0) = 1", which would count the cells that *left*
    the disc and make :math:`Q` grow from 0; the decaying form used here is the standard
    one and the only one for which its "1/e of the initial value" rule makes sense.)
    :math:`N` is the number of cells present at both :math:`t_0` and :math:`t_0 + t`;
    every time origin has equal weight.

    Parameters
    ----------
    positions : array_like, shape (n_frames, n_cells, 2)
        Tracked cell centres [length], equally spaced in time, same cell order in every
        frame; NaN rows mark absent cells.
    a : float, optional
        Probe length [length], > 0. 0.5 is about half a cell diameter at :math:`A_0 = 1`.
    origins : None, int or array_like of int, optional
        Time origins: None uses every frame, an integer uses every ``origins``-th frame,
        an array gives the frame indices.
    max_lag : int, optional
        Largest lag in frames (default ``n_frames - 1``); the cost grows with
        ``max_lag * n_origins * n_cells``.
    remove_drift : bool, optional
        Subtract, for each pair of frames, the mean displacement of the cells present in
        both (centre-of-mass drift) before comparing with :math:`a`.

    Returns
    -------
    ndarray, shape (max_lag + 1,)
        :math:`Q` at lags ``0, 1, ..., max_lag`` frames (multiply by the frame interval for
        times); NaN at a lag with no usable origin.

    See Also
    --------
    tau_alpha : relaxation time from :math:`Q`.
    """
    a = _scalar(a, "a")
    return _lag_average(positions, origins, max_lag, remove_drift, lambda r2: r2 < a * a)


def mean_square_displacement(positions: Any, origins: Any = None, *, max_lag: int | None = None,
                             remove_drift: bool = False) -> np.ndarray:
    r"""Mean square displacement of tracked cells.

    .. math::

        \mathrm{MSD}(t) = \Big\langle \frac{1}{N} \sum_c
        |\mathbf r_c(t_0 + t) - \mathbf r_c(t_0) - \mathbf d(t_0, t)|^2 \Big\rangle_{t_0}

    with :math:`\mathbf d = 0`, or, if ``remove_drift``, the mean displacement of the
    :math:`N` cells present at both frames. Removing the drift also removes the centre of
    mass's own diffusion, which lowers a free-diffusion MSD by the factor :math:`1 - 1/N`.
    For 2-D diffusion with coefficient :math:`D`, :math:`\mathrm{MSD} = 4 D t`.

    Parameters
    ----------
    positions : array_like, shape (n_frames, n_cells, 2)
        Tracked cell centres [length]; NaN rows mark absent cells.
    origins : None, int or array_like of int, optional
        Time origins, as in :func:`overlap_function`.
    max_lag : int, optional
        Largest lag in frames (default ``n_frames - 1``).
    remove_drift : bool, optional
        Subtract the centre-of-mass displacement of each pair of frames.

    Returns
    -------
    ndarray, shape (max_lag + 1,)
        MSD [length²] at lags ``0, ..., max_lag`` frames; NaN where no origin is usable.
    """
    return _lag_average(positions, origins, max_lag, remove_drift, lambda r2: r2)


def tau_alpha(times: Any, Q: Any, threshold: float = 1.0 / math.e) -> float:
    r"""Time at which :math:`Q(t)` first falls below ``threshold`` (default :math:`1/e`).

    Linear interpolation between the last sample at or above the threshold and the first
    sample below it.

    Parameters
    ----------
    times : array_like, shape (n,)
        Strictly increasing lag times [time].
    Q : array_like, shape (n,)
        Overlap function at ``times`` (finite; drop NaN lags first).
    threshold : float, optional
        Level that defines the relaxation, in (0, 1).

    Returns
    -------
    float
        :math:`\tau_\alpha` [time], or NaN if ``Q`` never falls from at least
        ``threshold`` to below it within the record (including when ``Q[0]`` is already
        below it): the record is too short, or the tissue is arrested.
    """
    t = _increasing(times, "times")
    q = _same_length(Q, "Q", t, "times")
    thr = _scalar(threshold, "threshold")
    if thr >= 1:
        raise ValueError(f"threshold: must be in (0, 1), got {threshold!r}")
    if q[0] < thr:
        return math.nan
    below = np.flatnonzero(q < thr)
    if below.size == 0:
        return math.nan
    return crossing_time(t, q, int(below[0]), thr)


def cumulative_count(event_times: Any, times: Any) -> np.ndarray:
    r"""Count the events at or before each time, :math:`N(t) = \#\{e: t_e \le t\}`.

    Parameters
    ----------
    event_times : array_like, shape (n_events,)
        Times of the events (e.g. T1 transitions) [time], in any order; may be empty.
    times : array_like, shape (n,)
        Times at which to count [time].

    Returns
    -------
    ndarray of int64, shape (n,)

    Examples
    --------
    >>> cumulative_count([0.5, 2.0, 1.0], [0.0, 1.0, 3.0]).tolist()
    [0, 2, 3]
    """
    ev = _shaped(event_times, "event_times", (1,), "(n_events,)")
    t = _shaped(times, "times", (1,), "(n,)")
    return np.searchsorted(np.sort(ev), t, side="right").astype(np.int64)

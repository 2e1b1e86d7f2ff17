r"""Observables computed from recorded data (never from a live simulation).

Every function here takes plain arrays -- cell centres, tracked positions, stress time
series -- so it works on trajectories written by :mod:`activevertex`, on data from other
codes, and on synthetic test signals alike (the freud rule: analysis is kept apart from
the engine). Only NumPy and SciPy are used.

Units are the dimensionless vertex-model units of the package: length in
:math:`\sqrt{A_0}`, energy in :math:`\lambda A_0^2`, time in :math:`\eta/(\lambda A_0)`,
so a 2-D stress is in :math:`\lambda A_0` and a 2-D viscosity in :math:`\eta`. Motility
:math:`\mathcal{M}` is an effective temperature (an energy).

Conventions shared by all functions
-----------------------------------
* Point arrays have a trailing axis of length 2 (x, y).
* Tracked positions have shape ``(n_frames, n_cells, 2)`` with the same cell order in
  every frame; a row of NaN marks a cell that does not exist in that frame (removed by a
  T2, not yet born); such cells are left out of averages. ``inf`` is never accepted.
* Bad input raises :class:`ValueError` whose message starts with the argument's name and
  says how to fix it.

Groups
------
Geometry
    :func:`hull_circularity`, :func:`tissue_extent`
Dynamics
    :func:`overlap_function`, :func:`tau_alpha`, :func:`mean_square_displacement`,
    :func:`cumulative_count`
Rheology
    :func:`autocorrelation`, :func:`green_kubo_viscosity`, :func:`storage_loss_moduli`,
    :func:`lockin_moduli`, :func:`crossover_frequency`, :func:`crossover_time`,
    :func:`fit_stress_relaxation`
Displacement fields
    :func:`fourier_amplitude`, :func:`rigid_rotation`
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import fft, integrate, optimize, spatial

__all__ = [
    "FourierAmplitude",
    "GreenKuboResult",
    "Moduli",
    "RelaxationFit",
    "RigidRotation",
    "TissueExtent",
    "autocorrelation",
    "crossover_frequency",
    "crossover_time",
    "cumulative_count",
    "fit_stress_relaxation",
    "fourier_amplitude",
    "green_kubo_viscosity",
    "hull_circularity",
    "lockin_moduli",
    "mean_square_displacement",
    "overlap_function",
    "rigid_rotation",
    "storage_loss_moduli",
    "tau_alpha",
    "tissue_extent",
]


# --------------------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------------------


def _circularity(pts: np.ndarray, name: str) -> float:
    pts = pts[~np.isnan(pts).any(axis=1)]
    if len(pts) < 3:
        raise ValueError(f"{name}: need at least 3 cells with finite centres for a 2-D hull, got {len(pts)}")
    try:
        hull = spatial.ConvexHull(pts)
    except spatial.QhullError:
        raise ValueError(f"{name}: the centres are collinear or coincident, so the hull has no area; "
                         "pass a 2-D cloud of cell centres") from None
    # In 2-D, Qhull's "volume" is the enclosed area and its "area" the perimeter.
    return float(4.0 * np.pi * hull.volume / hull.area**2)


def hull_circularity(points: Any) -> float | np.ndarray:
    r"""Circularity :math:`4\pi A / P^2` of the convex hull of cell centres.

    :math:`A` and :math:`P` are the area and perimeter of the convex hull (Qhull, via
    :class:`scipy.spatial.ConvexHull`). The value is 1 for a circle, :math:`\pi/4` for a
    square and :math:`(\pi/n)\cot(\pi/n)` for a regular n-gon; it is dimensionless and
    invariant under translation, rotation and scaling.

    Parameters
    ----------
    points : array_like, shape (n_cells, 2) or (n_frames, n_cells, 2)
        Cell centres [length]. Rows containing NaN (missing cells) are ignored.

    Returns
    -------
    float or ndarray of shape (n_frames,)
        Circularity of each frame.

    Examples
    --------
    >>> round(hull_circularity([[0, 0], [1, 0], [1, 1], [0, 1]]), 6)
    0.785398
    """
    pts = _shaped(points, "points", (2, 3), "(n_cells, 2) or (n_frames, n_cells, 2)",
                  last=2, allow_nan=True)
    if pts.ndim == 2:
        return _circularity(pts, "points")
    return np.array([_circularity(frame, f"points[{i}]") for i, frame in enumerate(pts)])


@dataclass(frozen=True)
class TissueExtent:
    """Length of a tissue along an axis and the widths of its two ends.

    Attributes
    ----------
    length : float
        ``max - min`` of the centres projected on ``axis`` [length].
    width_low, width_high : float
        Extent across ``axis`` of the centres in the first / last ``end_fraction`` of the
        length, i.e. at the low-coordinate and the high-coordinate end [length].
    axis : int
        0 (x) or 1 (y).
    end_fraction : float
        Fraction of the length that defines each end.
    """

    length: float
    width_low: float
    width_high: float
    axis: int
    end_fraction: float


def tissue_extent(points: Any, axis: int = 0, end_fraction: float = 0.2) -> TissueExtent:
    r"""Length along ``axis`` and end widths of a cloud of cell centres.

    With :math:`s` the coordinate along ``axis`` and :math:`q` the other one,
    :math:`L = \max s - \min s`; the low end holds the centres with
    :math:`s \le \min s + f L` and the high end those with :math:`s \ge \max s - f L`
    (:math:`f` = ``end_fraction``); each width is :math:`\max q - \min q` over its end.

    Parameters
    ----------
    points : array_like, shape (n_cells, 2)
        Cell centres [length]; rows containing NaN are ignored.
    axis : {0, 1}
        Long axis of the tissue (0 = x, 1 = y).
    end_fraction : float, optional
        Fraction of the length that counts as an end, in (0, 0.5].

    Returns
    -------
    TissueExtent

    Examples
    --------
    >>> e = tissue_extent([[0, 0], [0, 2], [10, -1], [10, 3], [5, 0]])
    >>> e.length, e.width_low, e.width_high
    (10.0, 2.0, 4.0)
    """
    pts = _shaped(points, "points", (2,), "(n_cells, 2)", last=2, allow_nan=True)
    pts = pts[~np.isnan(pts).any(axis=1)]
    if len(pts) < 2:
        raise ValueError(f"points: need at least 2 cells with finite centres, got {len(pts)}")
    ax = _axis(axis, "axis")
    f = _scalar(end_fraction, "end_fraction")
    if f > 0.5:
        raise ValueError(f"end_fraction: must be in (0, 0.5] so the two ends do not overlap, "
                         f"got {end_fraction!r}")
    s, q = pts[:, ax], pts[:, 1 - ax]
    lo, hi = s.min(), s.max()
    length = hi - lo
    low, high = q[s <= lo + f * length], q[s >= hi - f * length]
    return TissueExtent(float(length), float(np.ptp(low)), float(np.ptp(high)), ax, f)


# --------------------------------------------------------------------------------------
# dynamics of tracked cells
# --------------------------------------------------------------------------------------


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
    i = below[0]
    return float(t[i - 1] + (thr - q[i - 1]) * (t[i] - t[i - 1]) / (q[i] - q[i - 1]))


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


# --------------------------------------------------------------------------------------
# rheology: Green-Kubo
# --------------------------------------------------------------------------------------


def autocorrelation(signal: Any) -> np.ndarray:
    r"""Autocovariance of a stationary signal with its mean removed (unbiased, FFT-based).

    .. math::

        C(k) = \frac{1}{n - k} \sum_{i=0}^{n-1-k} \delta x_i\, \delta x_{i+k},
        \qquad \delta x = x - \bar x

    computed with a zero-padded FFT in :math:`O(n \log n)`. The :math:`1/(n-k)`
    normalisation removes the lag bias but makes the far tail noisy; use lags well below
    ``n``.

    Parameters
    ----------
    signal : array_like, shape (..., n)
        One series or a stack of series along the last axis, n >= 2.

    Returns
    -------
    ndarray, shape (..., n)
        :math:`C` at lags ``0 .. n-1`` samples, in the signal's units squared
        (not normalised by :math:`C(0)`).
    """
    x = _real_array(signal, "signal")
    if x.ndim < 1 or x.shape[-1] < 2:
        raise ValueError(f"signal: expected shape (..., n) with n >= 2 samples, got {x.shape}")
    x = x - x.mean(axis=-1, keepdims=True)
    n = x.shape[-1]
    nfft = fft.next_fast_len(2 * n - 1, real=True)
    spec = fft.rfft(x, nfft, axis=-1)
    acov = fft.irfft(spec * spec.conj(), nfft, axis=-1)[..., :n]
    return acov / np.arange(n, 0, -1)


def _cutoff_index(acf: np.ndarray, dt: float, cutoff: Any, window_factor: float) -> int:
    if acf[0] <= 0:
        raise ValueError("sigma_xy: has zero variance, so its autocorrelation cannot be integrated")
    n = acf.size
    if isinstance(cutoff, str):
        if cutoff == "auto":
            tau_int = integrate.cumulative_trapezoid(acf, dx=dt, initial=0.0) / acf[0]
            lag = dt * np.arange(n)
            ok = np.flatnonzero((lag >= window_factor * tau_int) & (np.arange(n) > 0))
            what = f"lag t >= {window_factor} * tau_int(t)"
        elif cutoff == "first_zero":
            ok = np.flatnonzero(acf <= 0)
            what = "zero crossing of the autocorrelation"
        else:
            raise ValueError(f"cutoff: unknown rule {cutoff!r}; use 'auto', 'first_zero' or a time > 0")
        if ok.size == 0:
            raise ValueError(f"sigma_xy: no {what} within the record; record a longer series "
                             "or pass an explicit cutoff time")
        return int(ok[0])
    t_c = _scalar(cutoff, "cutoff")
    m = int(round(t_c / dt))
    if not 1 <= m < n:
        raise ValueError(f"cutoff: {t_c} must lie between dt = {dt} and the record length {dt * (n - 1)}")
    return m


@dataclass(frozen=True, eq=False)
class GreenKuboResult:
    r"""Green-Kubo viscosity with its error bar and the autocorrelation it came from.

    Attributes
    ----------
    value : float
        Viscosity :math:`\eta_{GK}` [viscosity].
    error : float
        Standard error of ``value`` (from blocks or ensemble members).
    cutoff_time : float
        Upper limit :math:`t_c` of the integral [time].
    lag_times : ndarray, shape (n_lags,)
        Lags of ``acf`` [time].
    acf : ndarray, shape (n_lags,)
        Stress autocovariance :math:`\langle\delta\sigma(0)\delta\sigma(t)\rangle` [stress²]
        (member-averaged for an ensemble).
    method : str
        ``"blocks"`` or ``"ensemble"``.
    n_estimates : int
        Number of blocks or members behind ``error``.
    """

    value: float
    error: float
    cutoff_time: float
    lag_times: np.ndarray = field(repr=False)
    acf: np.ndarray = field(repr=False)
    method: str
    n_estimates: int


def green_kubo_viscosity(sigma_xy: Any, dt: float, area: float, motility: float,
                         cutoff: str | float = "auto", *, n_blocks: int = 10,
                         window_factor: float = 5.0) -> GreenKuboResult:
    r"""Shear viscosity from the Green-Kubo integral of the stress autocorrelation.

    .. math::

        \eta_{GK} = \frac{A}{\mathcal M} \int_0^{t_c}
        \langle \delta\sigma_{xy}(0)\, \delta\sigma_{xy}(t) \rangle\, dt,
        \qquad \delta\sigma = \sigma - \langle\sigma\rangle

    The motility :math:`\mathcal M` plays the role of :math:`k_B T`. The mean is removed
    (the study's formula omits it; a residual mean stress would make the integral grow
    without bound). The autocovariance is :func:`autocorrelation`; the integral uses the
    trapezoid rule.

    Cut-off rule (``cutoff="auto"``): Sokal's self-consistent window, the smallest
    :math:`t_c` with :math:`t_c \ge c\,\tau_{int}(t_c)`, where
    :math:`\tau_{int}(t) = \int_0^t C\,dt' / C(0)` and :math:`c` = ``window_factor``
    (default 5). It balances the two errors of a truncated Green-Kubo integral: for a
    correlation that decays like :math:`e^{-t/\tau}` the truncation bias is
    :math:`e^{-c} < 1\%`, while the noise of the integrated tail, which grows with
    :math:`t_c`, is kept small. The first zero crossing of a noisy ACF (``"first_zero"``)
    lands at a random, often far-out lag, so it is offered only for comparison; a number
    sets :math:`t_c` directly [time].

    Error bar: for one series, it is split into ``n_blocks`` contiguous blocks, each gets
    its own :math:`\eta` (own mean removed, same :math:`t_c`), and the error is their
    standard deviation divided by :math:`\sqrt{n_{blocks}}`. For a 2-D input of
    independent ensemble members, the ACF is the member average and the error is the
    standard error over per-member estimates. The returned value is always the one from
    the full data. On Ornstein-Uhlenbeck test signals the 10-block error bar is about
    10% smaller than the true scatter (few blocks, each with its own mean removed);
    prefer an ensemble when the error bar matters.

    Parameters
    ----------
    sigma_xy : array_like, shape (n_steps,) or (n_members, n_steps)
        Tissue shear stress sampled every ``dt`` [stress]; a stationary record (discard
        the initial transient first).
    dt : float
        Sampling interval [time], > 0.
    area : float
        Tissue area :math:`A` [length²], > 0.
    motility : float
        Motility :math:`\mathcal M` [energy], > 0.
    cutoff : {"auto", "first_zero"} or float, optional
        Cut-off rule or time, see above.
    n_blocks : int, optional
        Number of blocks for the error bar of a single series (>= 2). Each block must be at
        least 5 cut-off lags long.
    window_factor : float, optional
        :math:`c` of the ``"auto"`` rule.

    Returns
    -------
    GreenKuboResult
    """
    s = _real_array(sigma_xy, "sigma_xy")
    if s.ndim not in (1, 2) or s.shape[-1] < 4:
        raise ValueError(f"sigma_xy: expected shape (n_steps,) or (n_members, n_steps) with n_steps >= 4, "
                         f"got {s.shape}")
    dt = _scalar(dt, "dt")
    prefactor = _scalar(area, "area") / _scalar(motility, "motility")
    window_factor = _scalar(window_factor, "window_factor")
    if s.ndim == 2 and s.shape[0] == 1:
        s = s[0]
    acf = autocorrelation(s)
    if s.ndim == 2:
        acf = acf.mean(axis=0)
    m = _cutoff_index(acf, dt, cutoff, window_factor)

    def eta(c: np.ndarray) -> np.ndarray:
        return prefactor * integrate.trapezoid(c[..., : m + 1], dx=dt, axis=-1)

    if s.ndim == 2:
        parts, method = s, "ensemble"
    else:
        if not _is_int(n_blocks) or n_blocks < 2:
            raise ValueError(f"n_blocks: must be an integer >= 2, got {n_blocks!r}")
        length = s.size // n_blocks
        if length < 5 * (m + 1):
            raise ValueError(f"n_blocks: {n_blocks} blocks of {length} samples are shorter than 5 cut-off "
                             f"lags ({m} samples); use fewer blocks or a longer record")
        parts, method = s[: n_blocks * length].reshape(n_blocks, length), "blocks"
    estimates = eta(autocorrelation(parts))
    error = float(np.std(estimates, ddof=1) / math.sqrt(len(estimates)))
    return GreenKuboResult(float(eta(acf)), error, m * dt, dt * np.arange(acf.size), acf,
                           method, len(estimates))


# --------------------------------------------------------------------------------------
# rheology: oscillatory shear
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Moduli:
    r"""Storage and loss moduli at one frequency.

    Attributes
    ----------
    storage : float
        :math:`G'` [stress].
    loss : float
        :math:`G''` [stress].
    offset : float
        Mean stress over the analysed window [stress].
    periods : int
        Number of whole periods analysed.
    method : str
        ``"least_squares"`` or ``"lockin"``.
    """

    storage: float
    loss: float
    offset: float
    periods: int
    method: str

    @property
    def tan_delta(self) -> float:
        r"""Loss tangent :math:`\tan\delta = G''/G'`."""
        return self.loss / self.storage if self.storage != 0 else math.copysign(math.inf, self.loss)


def _oscillation_window(t: Any, stress: Any, strain_amplitude: Any, omega: Any, periods: Any):
    t = _increasing(t, "t", min_len=4)
    s = _same_length(stress, "stress", t, "t")
    eps0 = _scalar(strain_amplitude, "strain_amplitude")
    omega = _scalar(omega, "omega")
    period = 2.0 * np.pi / omega
    available = int(math.floor((t[-1] - t[0]) / period + 1e-9))
    if available < 1:
        raise ValueError(f"t: the record spans {t[-1] - t[0]:.6g}, less than one period 2*pi/omega = "
                         f"{period:.6g}; record longer or use a higher omega")
    if periods is None:
        n = available
    elif not _is_int(periods) or not 1 <= periods <= available:
        raise ValueError(f"periods: must be an integer in [1, {available}] (whole periods in the record) "
                         f"or None, got {periods!r}")
    else:
        n = int(periods)
    keep = t >= t[-1] - n * period - 1e-9 * period
    if np.max(np.diff(t[keep])) > period / 4:
        raise ValueError("t: sampling is too coarse; need at least 4 samples per period 2*pi/omega")
    return t[keep], s[keep], eps0, omega, n


def storage_loss_moduli(t: Any, stress: Any, strain_amplitude: float, omega: float, *,
                        periods: int | None = None) -> Moduli:
    r""":math:`G'`, :math:`G''` by the study's least-squares projection on :math:`1, \cos, \sin`.

    For the strain :math:`\varepsilon(t) = \varepsilon_0 \sin(\omega t)` the linear
    response is

    .. math::

        \sigma(t) = a_0 + \varepsilon_0 G'' \cos(\omega t) + \varepsilon_0 G' \sin(\omega t),

    i.e. :math:`G'` is the coefficient in phase with the strain (sin) and :math:`G''` the
    one in phase with the strain rate (cos), divided by :math:`\varepsilon_0`. This is the
    study's convention (:math:`\sigma = \sigma_0\sin(\omega t + \delta)`,
    :math:`G' = \sigma_0\cos\delta/\varepsilon_0`, :math:`G'' = \sigma_0\sin\delta/\varepsilon_0`)
    and agrees with :math:`G^* = G' + iG''` for a strain :math:`\varepsilon_0 e^{i\omega t}`;
    a viscous fluid therefore has :math:`G'' > 0`. ``stress`` must use the sign convention
    in which a positive shear strain gives a positive elastic stress.

    :math:`(a_0, a_1, b_1)` solve the 3×3 normal equations of the study,
    :math:`\int \phi_i \phi_j\,dt \; c_j = \int \phi_i \sigma\,dt` with
    :math:`\phi = (1, \cos\omega t, \sin\omega t)`, integrated by the trapezoid rule over
    the last ``periods`` whole periods of the record and solved numerically, so the basis
    is not assumed orthogonal (it is not, for the sampled, slightly short window).
    Non-uniform sampling is allowed.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times [time], measured from the start of the strain
        (strain zero and increasing at ``t = 0``).
    stress : array_like, shape (n,)
        Shear stress at ``t`` [stress].
    strain_amplitude : float
        :math:`\varepsilon_0` (dimensionless), > 0.
    omega : float
        Angular frequency [1/time], > 0.
    periods : int, optional
        Number of whole periods at the end of the record to analyse (default: all whole
        periods); drop the start-up transient this way.

    Returns
    -------
    Moduli

    See Also
    --------
    lockin_moduli : independent estimate by windowed demodulation.
    """
    tt, ss, eps0, omega, n = _oscillation_window(t, stress, strain_amplitude, omega, periods)
    basis = np.stack([np.ones_like(tt), np.cos(omega * tt), np.sin(omega * tt)])
    gram = integrate.trapezoid(basis[:, None, :] * basis[None, :, :], tt, axis=-1)
    rhs = integrate.trapezoid(basis * ss, tt, axis=-1)
    a0, a1, b1 = np.linalg.solve(gram, rhs)
    return Moduli(float(b1 / eps0), float(a1 / eps0), float(a0), n, "least_squares")


def lockin_moduli(t: Any, stress: Any, strain_amplitude: float, omega: float, *,
                  periods: int | None = None, window: str = "hann") -> Moduli:
    r""":math:`G'`, :math:`G''` by lock-in demodulation of the stress at :math:`\omega`.

    .. math::

        Z = \frac{2 \int w(t)\,[\sigma(t) - \bar\sigma]\, e^{-i\omega t}\,dt}{\int w(t)\,dt},
        \qquad G' = -\frac{\operatorname{Im} Z}{\varepsilon_0},\quad
        G'' = \frac{\operatorname{Re} Z}{\varepsilon_0}

    over the same window as :func:`storage_loss_moduli` (last ``periods`` whole periods),
    with a Hann window :math:`w = \tfrac12[1 - \cos(2\pi (t - t_s)/T)]` (or a flat one).
    The Hann window's spectrum vanishes at every non-zero multiple of :math:`1/T`, so over
    whole periods neither the mean nor the :math:`2\omega` image leaks into the estimate,
    and it suppresses leakage from noise and harmonics more than the flat window does.
    It shares only the strain convention with the least-squares estimator, so the two
    cross-check each other. Sign conventions are those of :func:`storage_loss_moduli`.

    Parameters
    ----------
    t, stress, strain_amplitude, omega, periods
        As in :func:`storage_loss_moduli`.
    window : {"hann", "boxcar"}, optional
        Demodulation window.

    Returns
    -------
    Moduli
    """
    if window not in ("hann", "boxcar"):
        raise ValueError(f"window: must be 'hann' or 'boxcar', got {window!r}")
    tt, ss, eps0, omega, n = _oscillation_window(t, stress, strain_amplitude, omega, periods)
    span = tt[-1] - tt[0]
    w = 0.5 * (1.0 - np.cos(2.0 * np.pi * (tt - tt[0]) / span)) if window == "hann" else np.ones_like(tt)
    mean = integrate.trapezoid(ss, tt) / span
    z = 2.0 * integrate.trapezoid(w * (ss - mean) * np.exp(-1j * omega * tt), tt) / integrate.trapezoid(w, tt)
    return Moduli(float(-z.imag / eps0), float(z.real / eps0), float(mean), n, "lockin")


def crossover_frequency(omega: Any, G1: Any, G2: Any) -> float:
    r"""Lowest frequency at which two moduli curves cross, :math:`G_1(\omega_c) = G_2(\omega_c)`.

    The samples are sorted by :math:`\omega`; at the first sign change of
    :math:`G_1 - G_2` the crossing is interpolated linearly in :math:`\log\omega` of
    :math:`\log(G_1/G_2)` (exact for a Maxwell model, where
    :math:`G'/G'' = \omega\tau`), or of :math:`G_1 - G_2` if a bracketing modulus is not
    positive (noisy data).

    Parameters
    ----------
    omega : array_like, shape (n,)
        Distinct angular frequencies [1/time], > 0, n >= 2.
    G1, G2 : array_like, shape (n,)
        The two curves, usually :math:`G'` and :math:`G''` [stress].

    Returns
    -------
    float
        :math:`\omega_c` [1/time], or NaN if the curves do not cross within the sampled
        range.
    """
    return _crossover(omega, G1, G2, ("G1", "G2"))


def _crossover(omega: Any, G1: Any, G2: Any, names: tuple[str, str]) -> float:
    w = _shaped(omega, "omega", (1,), "(n,)")
    if w.size < 2 or np.any(w <= 0):
        raise ValueError("omega: need at least 2 frequencies, all > 0")
    order = np.argsort(w)
    w = w[order]
    if np.any(np.diff(w) == 0):
        raise ValueError("omega: frequencies must be distinct; average repeated measurements first")
    g1 = _same_length(G1, names[0], w, "omega")[order]
    g2 = _same_length(G2, names[1], w, "omega")[order]
    d = g1 - g2
    for i in range(w.size):
        if d[i] == 0:
            return float(w[i])
        if i + 1 < w.size and d[i] * d[i + 1] < 0:
            pair = np.s_[i : i + 2]
            f = np.log(g1[pair] / g2[pair]) if np.all(g1[pair] > 0) and np.all(g2[pair] > 0) else d[pair]
            x = np.log(w[pair])
            return float(np.exp(x[0] + (x[1] - x[0]) * f[0] / (f[0] - f[1])))
    return math.nan


def crossover_time(omega: Any, storage: Any, loss: Any) -> float:
    r"""Viscoelastic time :math:`\tau_V = 1/\omega_c` from the :math:`G' = G''` crossover.

    :math:`1/\omega_c` (not the period :math:`2\pi/\omega_c`) is used because for a
    Maxwell fluid it equals the relaxation time :math:`\tau = \eta/G`, which makes
    :math:`\tau_V` directly comparable with :math:`\tau_\alpha` and :math:`\tau_s`.

    Parameters
    ----------
    omega : array_like, shape (n,)
        Angular frequencies [1/time].
    storage, loss : array_like, shape (n,)
        :math:`G'` and :math:`G''` [stress].

    Returns
    -------
    float
        :math:`\tau_V` [time], NaN if the curves do not cross (see
        :func:`crossover_frequency`).
    """
    return 1.0 / _crossover(omega, storage, loss, ("storage", "loss"))


# --------------------------------------------------------------------------------------
# rheology: stress relaxation
# --------------------------------------------------------------------------------------


def _stretched(t, residual, amplitude, tau, beta):
    return residual + amplitude * np.exp(-((t / tau) ** beta))


def _biexponential(t, residual, a_fast, tau_fast, a_slow, tau_slow):
    return residual + a_fast * np.exp(-t / tau_fast) + a_slow * np.exp(-t / tau_slow)


_MODELS: dict[str, tuple[Callable[..., Any], tuple[str, ...]]] = {
    "stretched": (_stretched, ("residual_stress", "amplitude", "tau", "beta")),
    "biexponential": (_biexponential, ("residual_stress", "a_fast", "tau_fast", "a_slow", "tau_slow")),
}


def _one_over_e_time(model: str, p: np.ndarray) -> float:
    """Time at which sigma - sigma_res falls to 1/e of its value at t = 0."""
    if model == "stretched":
        return float(p[2])
    _, a1, t1, a2, t2 = p

    def g(t):
        return a1 * np.exp(-t / t1) + a2 * np.exp(-t / t2) - (a1 + a2) / math.e

    hi = max(t1, t2)
    for _ in range(60):
        if g(0.0) * g(hi) <= 0:
            return float(optimize.brentq(g, 0.0, hi, xtol=1e-14 * hi))
        hi *= 2.0
    return math.nan


@dataclass(frozen=True)
class RelaxationFit:
    r"""Result of :func:`fit_stress_relaxation`.

    Attributes
    ----------
    model : str
        ``"stretched"`` or ``"biexponential"``.
    tau_s : float
        Relaxation time [time]: where :math:`\sigma - \sigma_{res}` of the fitted curve
        falls to :math:`1/e` of its value at :math:`t = 0`.
    tau_s_err : float
        Standard error of ``tau_s`` (covariance of the fit, delta method).
    residual_stress : float
        Plateau :math:`\sigma_{res}` [stress].
    residual_stress_err : float
        Its standard error.
    params, param_errors : dict
        All fitted parameters and their standard errors.
    rms_residual : float
        Root-mean-square misfit of the data [stress].
    """

    model: str
    tau_s: float
    tau_s_err: float
    residual_stress: float
    residual_stress_err: float
    params: dict
    param_errors: dict
    rms_residual: float

    def __call__(self, t: Any) -> np.ndarray:
        """Evaluate the fitted curve at times ``t`` [time]."""
        func, names = _MODELS[self.model]
        return func(np.asarray(t, dtype=float), *(self.params[k] for k in names))


def fit_stress_relaxation(t: Any, sigma: Any, model: str = "stretched") -> RelaxationFit:
    r"""Fit the decay of the shear stress after a step strain.

    ``model="stretched"`` (default):

    .. math:: \sigma(t) = \sigma_{res} + \Delta\, e^{-(t/\tau)^\beta}, \qquad 0.05 \le \beta \le 2

    ``model="biexponential"``:

    .. math:: \sigma(t) = \sigma_{res} + A_f e^{-t/\tau_f} + A_s e^{-t/\tau_s'}, \qquad \tau_f \le \tau_s'

    Both describe a biphasic (fast, then slow) decay to a residual stress. The stretched
    exponential is the default because it has four parameters that stay identifiable on a
    noisy or nearly single-exponential curve, whereas the biexponential's five become
    degenerate there (two equal times, amplitudes that trade off). The relaxation time is
    defined model-independently as the time at which :math:`\sigma - \sigma_{res}` of the
    fitted curve falls to :math:`1/e` of its value at :math:`t = 0`; for the stretched
    exponential that is exactly :math:`\tau`. Parameters come from
    :func:`scipy.optimize.curve_fit` (trust-region, bounded), with errors from its
    covariance scaled by the residual variance; the error of :math:`\tau_s` for the
    biexponential comes from that covariance by the delta method.

    A :class:`RuntimeWarning` is issued when the slowest fitted time exceeds the record:
    the plateau is then an extrapolation (and a biexponential fitted to a single-exponential
    decay typically turns its slow mode into a fake plateau this way).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times since the step [time], ``t[0] >= 0``.
    sigma : array_like, shape (n,)
        Shear stress [stress]. Record long enough to see the plateau.
    model : {"stretched", "biexponential"}, optional

    Returns
    -------
    RelaxationFit
        Callable: ``fit(t)`` evaluates the fitted curve.
    """
    if model not in _MODELS:
        raise ValueError(f"model: must be 'stretched' or 'biexponential', got {model!r}")
    func, names = _MODELS[model]
    t = _increasing(t, "t", min_len=len(names) + 2)
    if t[0] < 0:
        raise ValueError(f"t: must be the time since the step, >= 0; got t[0] = {t[0]}")
    s = _same_length(sigma, "sigma", t, "t")
    tail = s[-max(1, s.size // 10):]
    res0 = float(tail.mean())
    amp0 = float(s[0] - res0)
    scale = max(abs(amp0), float(np.ptp(s)))
    if scale == 0:
        raise ValueError("sigma: is constant, there is no relaxation to fit")
    crossed = np.flatnonzero(np.abs(s - res0) < abs(amp0) / math.e)
    tau0 = float(t[crossed[0]]) if crossed.size and t[crossed[0]] > 0 else 0.5 * (t[-1] - t[0])
    tiny, huge = 1e-9 * (t[-1] - t[0]), 1e3 * t[-1]
    if model == "stretched":
        p0 = [res0, amp0, tau0, 0.7]
        bounds = ([-np.inf, -np.inf, tiny, 0.05], [np.inf, np.inf, huge, 2.0])
    else:
        p0 = [res0, amp0 / 2, tau0 / 4, amp0 / 2, 3 * tau0]
        bounds = ([-np.inf, -np.inf, tiny, -np.inf, tiny], [np.inf, np.inf, huge, np.inf, huge])
    try:
        p, cov = optimize.curve_fit(func, t, s, p0=p0, bounds=bounds, x_scale="jac", max_nfev=20000)
    except (RuntimeError, ValueError) as exc:
        raise ValueError(f"sigma: the {model} fit did not converge ({exc}); check that sigma decays "
                         "within t, or try the other model") from None
    if model == "biexponential" and p[2] > p[4]:      # label the faster component "fast"
        perm = [0, 3, 4, 1, 2]
        p, cov = p[perm], cov[np.ix_(perm, perm)]
    errors = np.sqrt(np.abs(np.diag(cov)))
    tau_s = _one_over_e_time(model, p)
    if model == "stretched":
        tau_err = float(errors[2])
    else:
        grad = np.empty_like(p)
        for i in range(p.size):
            h = 1e-6 * max(abs(p[i]), 1e-12)
            up, dn = p.copy(), p.copy()
            up[i] += h
            dn[i] -= h
            grad[i] = (_one_over_e_time(model, up) - _one_over_e_time(model, dn)) / (2 * h)
        tau_err = float(np.sqrt(abs(grad @ cov @ grad)))
    slowest = p[2] if model == "stretched" else p[4]
    if slowest > t[-1]:
        warnings.warn(f"fit_stress_relaxation: fitted time {slowest:.3g} exceeds the record (t[-1] = "
                      f"{t[-1]:.3g}), so the plateau is an extrapolation"
                      + ("; the biexponential may be degenerate, try model='stretched'"
                         if model == "biexponential" else ""), RuntimeWarning, stacklevel=2)
    rms = float(np.sqrt(np.mean((func(t, *p) - s) ** 2)))
    return RelaxationFit(model, tau_s, tau_err, float(p[0]), float(errors[0]),
                         dict(zip(names, map(float, p), strict=True)),
                         dict(zip(names, map(float, errors), strict=True)), rms)


# --------------------------------------------------------------------------------------
# displacement fields
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RigidRotation:
    r"""Best-fit rigid motion :math:`\mathbf r' = R(\theta)(\mathbf r - \mathbf c) + \mathbf c'`.

    Attributes
    ----------
    angle : float
        Rotation angle :math:`\theta` [rad], counter-clockwise positive.
    centre_ref, centre_cur : ndarray, shape (2,)
        Centroids :math:`\mathbf c` of the reference and :math:`\mathbf c'` of the current
        points [length].
    """

    angle: float
    centre_ref: np.ndarray
    centre_cur: np.ndarray

    @property
    def matrix(self) -> np.ndarray:
        r"""Rotation matrix :math:`R(\theta)`, shape (2, 2)."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def apply(self, points: Any) -> np.ndarray:
        """Map points from the reference frame to the current one, shape (n, 2)."""
        p = _shaped(points, "points", (2,), "(n, 2)", last=2, allow_nan=True)
        return (p - self.centre_ref) @ self.matrix.T + self.centre_cur

    def remove(self, points: Any) -> np.ndarray:
        """Undo the rigid motion: map current points back to the reference frame, shape (n, 2)."""
        p = _shaped(points, "points", (2,), "(n, 2)", last=2, allow_nan=True)
        return (p - self.centre_cur) @ self.matrix + self.centre_ref


def _kabsch(ref: np.ndarray, cur: np.ndarray) -> RigidRotation:
    c_ref, c_cur = ref.mean(axis=0), cur.mean(axis=0)
    a, b = ref - c_ref, cur - c_cur
    cross = np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    dot = np.sum(a * b)
    if cross == 0 and dot == 0:
        raise ValueError("ref: the points are coincident (or cur is), so no rotation is defined")
    return RigidRotation(float(math.atan2(cross, dot)), c_ref, c_cur)


def rigid_rotation(ref: Any, cur: Any) -> RigidRotation:
    r"""Best-fit rotation and translation taking ``ref`` onto ``cur`` (2-D Kabsch/Procrustes).

    Minimises :math:`\sum_i |\mathbf r'_i - R(\theta)(\mathbf r_i - \mathbf c) - \mathbf c'|^2`
    over proper rotations; in 2-D the optimum is closed-form,
    :math:`\theta = \operatorname{atan2}\big(\sum \mathbf a_i \times \mathbf b_i,
    \sum \mathbf a_i \cdot \mathbf b_i\big)` with :math:`\mathbf a, \mathbf b` the
    centred points. Use it to report bulk rotation separately and to remove it
    (:meth:`RigidRotation.remove`) before analysing deformations.

    Parameters
    ----------
    ref, cur : array_like, shape (n, 2)
        The same material points (e.g. tracked cell centres) at two times [length]; rows
        with NaN in either are ignored.

    Returns
    -------
    RigidRotation
    """
    r = _shaped(ref, "ref", (2,), "(n, 2)", last=2, allow_nan=True)
    c = _shaped(cur, "cur", (2,), f"ref.shape = {r.shape}", last=2, allow_nan=True)
    if c.shape != r.shape:
        raise ValueError(f"cur: expected shape ref.shape = {r.shape}, got {c.shape}")
    ok = ~(np.isnan(r).any(axis=1) | np.isnan(c).any(axis=1))
    if ok.sum() < 2:
        raise ValueError("ref: need at least 2 points finite in both ref and cur")
    return _kabsch(r[ok], c[ok])


@dataclass(frozen=True)
class FourierAmplitude:
    r"""One Fourier mode of a displacement component, :math:`u = u_0 + \operatorname{Im}(\hat u\, e^{iky})`.

    Attributes
    ----------
    k : float
        Wavenumber [1/length].
    complex_amplitude : complex
        :math:`\hat u = s + i c` for :math:`u = u_0 + s \sin ky + c \cos ky` [length];
        real and positive for a field in phase with :math:`\sin ky`.
    offset : float
        :math:`u_0` [length].
    rotation : float
        Angle of the rigid rotation removed jointly with the fit [rad] (0 if none).
    rms_residual : float
        Root-mean-square misfit of the component [length].
    """

    k: float
    complex_amplitude: complex
    offset: float
    rotation: float
    rms_residual: float

    @property
    def modulus(self) -> float:
        r""":math:`|\hat u|` [length]."""
        return abs(self.complex_amplitude)

    @property
    def phase(self) -> float:
        r"""Phase of :math:`\hat u` [rad]; :math:`u \propto \sin(ky + \phi)`."""
        return math.atan2(self.complex_amplitude.imag, self.complex_amplitude.real)


def _mode_fit(y: np.ndarray, u: np.ndarray, k: float) -> tuple[np.ndarray, np.ndarray]:
    design = np.column_stack([np.ones_like(y), np.sin(k * y), np.cos(k * y)])
    coef, _, rank, _ = np.linalg.lstsq(design, u, rcond=None)
    if rank < 3:
        raise ValueError("positions: the sample positions do not resolve sin(k y) and cos(k y) "
                         "(rank-deficient fit); use more spread-out points or another k")
    return coef, design


def fourier_amplitude(positions: Any, displacements: Any, k: float, axis: int = 1, component: int = 0,
                      *, remove_rotation: bool = False, tol: float = 1e-12,
                      max_iter: int = 1000) -> FourierAmplitude:
    r"""Amplitude of a displacement field at one wavenumber, by least squares.

    Fits :math:`u_\alpha(y) = u_0 + s \sin(k y) + c \cos(k y)` to scattered samples, with
    :math:`\alpha` = ``component`` and :math:`y` the reference coordinate along ``axis``,
    and returns :math:`\hat u = s + i c`. Least squares on the sample positions needs no
    grid and stays unbiased for non-uniform sampling, unlike an FFT.

    A bulk rotation of the tissue adds a displacement linear in position, which is not
    orthogonal to :math:`\sin ky` on a finite domain and would bias :math:`\hat u`. With
    ``remove_rotation=True`` the model is instead
    :math:`\mathbf r' = R(\theta)\big(\mathbf r + \hat e_\alpha\,[s \sin ky + c \cos ky]
    - \mathbf c\big) + \mathbf c'`, fitted jointly by alternating the exact minimisers of
    each block (Kabsch for :math:`\theta, \mathbf c'`; linear least squares for
    :math:`u_0, s, c`), which decreases the total misfit monotonically; the angle is
    reported in ``rotation``.

    Parameters
    ----------
    positions : array_like, shape (n, 2)
        Reference positions of the material points [length].
    displacements : array_like, shape (n, 2)
        Displacements from the reference positions [length]. Rows with NaN in either
        array are ignored.
    k : float
        Wavenumber :math:`k_0` [1/length], > 0.
    axis : {0, 1}, optional
        Coordinate the field varies along (default 1, y).
    component : {0, 1}, optional
        Displacement component analysed (default 0, x).
    remove_rotation : bool, optional
        Fit and remove a rigid rotation and translation jointly with the mode.
    tol : float, optional
        Convergence tolerance of the joint fit on the angle [rad] and on the coefficients
        relative to the displacement scale.
    max_iter : int, optional
        Iteration limit of the joint fit (a RuntimeWarning is issued if reached).

    Returns
    -------
    FourierAmplitude
    """
    ref = _shaped(positions, "positions", (2,), "(n, 2)", last=2, allow_nan=True)
    disp = _shaped(displacements, "displacements", (2,), f"positions.shape = {ref.shape}",
                   last=2, allow_nan=True)
    if disp.shape != ref.shape:
        raise ValueError(f"displacements: expected shape positions.shape = {ref.shape}, got {disp.shape}")
    k = _scalar(k, "k")
    axis, comp = _axis(axis, "axis"), _axis(component, "component")
    tol = _scalar(tol, "tol")
    if not _is_int(max_iter) or max_iter < 1:
        raise ValueError(f"max_iter: must be an integer >= 1, got {max_iter!r}")
    ok = ~(np.isnan(ref).any(axis=1) | np.isnan(disp).any(axis=1))
    ref, disp = ref[ok], disp[ok]
    if len(ref) < 4:
        raise ValueError(f"positions: need at least 4 finite points, got {len(ref)}")
    y = ref[:, axis]
    coef, design = _mode_fit(y, disp[:, comp], k)
    angle = 0.0
    if remove_rotation:
        cur = ref + disp
        scale = float(np.abs(disp).max()) or 1.0
        unit = np.eye(2)[comp]
        for _ in range(max_iter):
            moved = ref + np.outer(design[:, 1:] @ coef[1:], unit)
            rot = _kabsch(moved, cur)
            new = _mode_fit(y, (rot.remove(cur) - ref)[:, comp], k)[0]
            done = abs(rot.angle - angle) < tol and np.max(np.abs(new - coef)) < tol * scale
            coef, angle = new, rot.angle
            if done:
                break
        else:
            warnings.warn("fourier_amplitude: joint rotation fit did not converge within max_iter",
                          RuntimeWarning, stacklevel=2)
        u = (rot.remove(cur) - ref)[:, comp]
    else:
        u = disp[:, comp]
    rms = float(np.sqrt(np.mean((design @ coef - u) ** 2)))
    return FourierAmplitude(k, complex(coef[1], coef[2]), float(coef[0]), float(angle), rms)

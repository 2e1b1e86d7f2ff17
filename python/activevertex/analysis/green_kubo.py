"""Green–Kubo viscosity from a shear-stress time series."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import fft, integrate

from activevertex.analysis._input import (
    _is_int,
    _real_array,
    _scalar,
)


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

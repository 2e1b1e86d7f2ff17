"""Oscillatory shear: storage and loss moduli (projection, lock-in) and the :math:`G' = G''` crossover."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import integrate

from activevertex.analysis._input import (
    _increasing,
    _is_int,
    _same_length,
    _scalar,
    _shaped,
)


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


def lowpass_moduli(t: np.ndarray, s: np.ndarray, eps0: float, omega: float, periods: int,
                   cutoff: float) -> Moduli:
    """Study-style filtered estimate: zero-phase Butterworth (order 2, forward–backward) at
    ``cutoff``·ω on the uniformly sampled series, gain at ω divided out, then the 3×3 projection."""
    from scipy import signal

    fs = 1.0 / (t[1] - t[0])
    wc = cutoff * omega / (2 * math.pi)
    if wc >= 0.5 * fs:
        return storage_loss_moduli(t, s, eps0, omega, periods=periods)
    sos = signal.butter(2, wc, fs=fs, output="sos")
    filt = signal.sosfiltfilt(sos, s)
    _, h = signal.sosfreqz(sos, worN=[omega / (2 * math.pi)], fs=fs)
    g = float(np.abs(h[0]) ** 2)
    return storage_loss_moduli(t, filt, eps0 * g, omega, periods=periods)


def sweep_crossover(w: np.ndarray, g1: np.ndarray, g2: np.ndarray, crossing: str = "last") -> float:
    """G' = G'' crossover frequency (NaN if none, or fewer than two frequencies).

    ``"first"``: the lowest crossing (:func:`activevertex.analysis.crossover_frequency`).
    ``"last"``: the highest frequency at which G' rises through G'' (G'' > G' below it, G' > G''
    above it): the onset of the elastic regime. Noise at the lowest frequencies, where the
    moduli are smallest and noisiest, can add spurious crossing pairs there; the last upward
    crossing is bracketed by the best-measured points. Both interpolate the same way (in
    log ω of log(G'/G''))."""
    swept = np.isfinite(w) & ~(np.isnan(g1) & np.isnan(g2))   # frequencies not run are NaN in both
    w, g1, g2 = w[swept], g1[swept], g2[swept]
    if w.size < 2 or not (np.all(np.isfinite(g1)) and np.all(np.isfinite(g2))):
        return math.nan
    if crossing == "first":
        return crossover_frequency(w, g1, g2)
    d = g1 - g2
    up = [i for i in range(w.size - 1) if d[i] <= 0 < d[i + 1]]
    if not up:
        return math.nan
    i = up[-1]
    if d[i] == 0:
        return float(w[i])
    return crossover_frequency(w[i:i + 2], g1[i:i + 2], g2[i:i + 2])


def crossover_bootstrap(w: np.ndarray, G1: np.ndarray, G2: np.ndarray, E1: np.ndarray, E2: np.ndarray,
                        seed: int, draws: int = 400, crossing: str = "last") -> tuple[np.ndarray, np.ndarray]:
    """Parametric-bootstrap error of τ_V = 1/ω_c, and the fraction of draws that cross."""
    rng = np.random.default_rng(seed)
    nm = G1.shape[0]
    err, frac = np.full(nm, np.nan), np.full(nm, np.nan)
    for i in range(nm):
        ok = ~(np.isnan(G1[i]) & np.isnan(G2[i]))   # the frequencies swept at this motility
        if ok.sum() < 2 or not (np.all(np.isfinite(E1[i][ok])) and np.all(np.isfinite(E2[i][ok]))):
            continue
        taus = []
        for _ in range(draws):
            g1 = np.where(ok, G1[i] + np.nan_to_num(E1[i]) * rng.standard_normal(w.size), np.nan)
            g2 = np.where(ok, G2[i] + np.nan_to_num(E2[i]) * rng.standard_normal(w.size), np.nan)
            wc = sweep_crossover(w, g1, g2, crossing)
            if math.isfinite(wc):
                taus.append(1.0 / wc)
        frac[i] = len(taus) / draws
        if len(taus) >= 10:
            err[i] = float(np.std(taus, ddof=1))
    return err, frac

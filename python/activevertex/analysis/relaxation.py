r"""Fits of a stress-relaxation curve :math:`\sigma_{xy}(t)` after a step strain."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import optimize

from activevertex.analysis._input import (
    _increasing,
    _same_length,
)
from activevertex.analysis.stats import crossing_time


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


def single_exponential(t: Any, residual: float, amplitude: float, tau: float) -> Any:
    r""":math:`\sigma_{res} + A e^{-t/\tau}`."""
    return residual + amplitude * np.exp(-t / tau)


class StressRelaxationFit:
    """One fit of a relaxation curve (``model``: ``"two_phase"``, ``"biexponential"`` or
    ``"stretched"``, see :func:`activevertex.protocols.rheology.stress_relaxation`): the
    fitted curve, the slow and fast phases, the plateau, and :meth:`tau_e`."""

    def __init__(self, t: np.ndarray, s: np.ndarray, model: str, t_split: float):
        from scipy import optimize

        self.ok = True
        self.curve = np.full_like(s, np.nan)
        self.tau_slow = self.tau_slow_err = self.residual = self.residual_err = math.nan
        self.tau_fast = self.amp_fast = self.amp_slow = self.rms = math.nan
        self.degenerate = False
        if model == "two_phase":
            tail = t >= t_split
            if tail.sum() < 5:
                raise ValueError(f"split_time {t_split} leaves fewer than 5 samples for the slow phase; "
                                 "lower it or record longer")
            tt, ss = t[tail], s[tail]
            res0 = float(ss[-max(1, ss.size // 10):].mean())
            tau0 = max(0.3 * (t[-1] - t_split), t_split)
            a0 = float(ss[0] - res0) * math.exp(t_split / tau0)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    # Bounded so that a flat, noisy tail cannot run off to a degenerate
                    # "slow exponential against plateau" pair: |σ_res|, |A_s| ≤ 2|σ(0)|, and
                    # τ_slow ≤ 3 records (at the bound: slower than the record resolves).
                    # The fit works in units of |σ(0)| (bounded trust-region steps stall on raw
                    # stresses of order 1e-4).
                    unit = abs(float(s[0])) or 1.0
                    p, cov = optimize.curve_fit(
                        single_exponential, tt, ss / unit,
                        p0=[float(np.clip(res0 / unit, -1.9, 1.9)), float(np.clip(a0 / unit, -1.9, 1.9)),
                            min(tau0, 2 * t[-1])],
                        bounds=([-2.0, -2.0, 1e-3 * t_split], [2.0, 2.0, 3 * t[-1]]), x_scale=[1.0, 1.0, tau0],
                        max_nfev=20000)
                    p, cov = p * [unit, unit, 1.0], cov * np.outer([unit, unit, 1.0], [unit, unit, 1.0])
                    self.degenerate = bool(p[2] >= 0.99 * 3 * t[-1] or max(abs(p[0]), abs(p[1])) >= 1.98 * unit)
            except (RuntimeError, ValueError):
                self.ok = False
                return
            err = np.sqrt(np.abs(np.diag(cov)))
            if self.degenerate:
                # A flat tail: no slow exponential is resolved after t_split (it has decayed
                # already, or is slower than three records); the plateau is the mean of the
                # second half of the tail.
                late = ss[tt >= 0.5 * (tt[0] + tt[-1])]
                p = np.array([float(late.mean()), 0.0, math.inf])
                err = np.array([float(late.std(ddof=1) / math.sqrt(late.size)), 0.0, math.nan])
            self.residual, self.amp_slow, self.tau_slow = map(float, p)
            self.residual_err, self.tau_slow_err = float(err[0]), float(err[2])
            slow = single_exponential(t, *p) if math.isfinite(p[2]) else np.full_like(t, p[0])
            fast = s - slow
            self.amp_fast = float(fast[0])
            head = np.flatnonzero(t < t_split)
            target = self.amp_fast / math.e
            cross: Any = head[np.flatnonzero((fast[head] - target) * np.sign(self.amp_fast) <= 0)] if self.amp_fast else []
            if len(cross) and cross[0] > 0:
                i = int(cross[0])
                self.tau_fast = crossing_time(t, fast, i, target)
            self.curve = slow + (self.amp_fast * np.exp(-t / self.tau_fast) if math.isfinite(self.tau_fast) else 0.0)
        else:
            fit = _quiet_fit(t, s, model)
            if fit is None:
                self.ok = False
                return
            key = "tau_slow" if model == "biexponential" else "tau"
            self.tau_slow, self.tau_slow_err = float(fit.params[key]), float(fit.param_errors[key])
            self.residual, self.residual_err = fit.residual_stress, fit.residual_stress_err
            if model == "biexponential":
                self.tau_fast, self.amp_fast = fit.params["tau_fast"], fit.params["a_fast"]
                self.amp_slow = fit.params["a_slow"]
            self.curve = fit(t)
        self.rms = float(np.sqrt(np.mean((self.curve - s) ** 2)))

    def biphasic(self, s0: float) -> bool:
        if not (self.ok and math.isfinite(self.tau_fast) and not math.isnan(self.tau_slow)):
            return False            # (tau_slow = inf: the second phase is a plateau)
        return bool(self.amp_fast >= 0.1 * s0 and self.amp_slow + self.residual >= 0.1 * s0
                    and self.tau_slow >= 3 * self.tau_fast)

    def tau_e(self, t: np.ndarray) -> float:
        """Time at which the fitted curve falls to σ(0)/e (linear interpolation; beyond the
        record the slow exponential of the fit is extrapolated, up to ten records)."""
        if not self.ok:
            return math.nan
        c = self.curve
        target = c[0] / math.e
        below = np.flatnonzero(c <= target) if c[0] > 0 else np.flatnonzero(c >= target)
        if below.size:
            i = int(below[0])
            return crossing_time(t, c, i, target) if i else 0.0
        if math.isfinite(self.tau_slow) and math.isfinite(self.residual):
            a = c[-1] - self.residual
            q = (target - self.residual) / a if a else -1.0
            if 0 < q < 1:
                x = t[-1] - self.tau_slow * math.log(q)
                return float(x) if x < 10 * t[-1] else math.nan
        return math.nan


def _quiet_fit(t: np.ndarray, s: np.ndarray, model: str):
    """analysis.fit_stress_relaxation, quietly; ``None`` if it fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return fit_stress_relaxation(t, s, model=model)
        except ValueError:
            return None


def single_exponential_rms(t: np.ndarray, s: np.ndarray) -> float:
    """RMS misfit of the best single exponential with plateau (NaN if the fit fails)."""
    from scipy import optimize

    res0 = float(s[-max(1, s.size // 10):].mean())
    amp0 = float(s[0] - res0)
    crossed = np.flatnonzero(np.abs(s - res0) < abs(amp0) / math.e)
    tau0 = float(t[crossed[0]]) if crossed.size and t[crossed[0]] > 0 else 0.3 * t[-1]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p, _ = optimize.curve_fit(single_exponential, t, s, p0=[res0, amp0, tau0],
                                      bounds=([-np.inf, -np.inf, 1e-9 * t[-1]], [np.inf, np.inf, 1e3 * t[-1]]),
                                      max_nfev=20000)
    except (RuntimeError, ValueError):
        return math.nan
    return float(np.sqrt(np.mean((single_exponential(t, *p) - s) ** 2)))

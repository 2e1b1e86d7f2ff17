r"""Continuum theory of pulsed, spatially sinusoidal forcing of a viscoelastic tissue.

The tissue is modelled as a linear viscoelastic material with two timescales: a dashpot
:math:`\eta_1` in series with a Kelvin–Voigt element (spring :math:`E` parallel to a dashpot
:math:`\eta_2`). Its constitutive law is

.. math::

    \sigma + \frac{\eta_1 + \eta_2}{E}\,\dot\sigma
        = \eta_1\,\dot\varepsilon + \frac{\eta_1\eta_2}{E}\,\ddot\varepsilon ,

and its creep compliance (strain per unit stress step) is

.. math::

    J(t) = \frac{t}{\eta_1} + \frac{1}{E}\left(1 - e^{-t/\tau_2}\right),
    \qquad \tau_1 = \eta_1/E,\quad \tau_2 = \eta_2/E .

Units
-----
Everything is in the vertex model's dimensionless units: length in :math:`\sqrt{A_0}`, time in
:math:`\eta/(\lambda A_0)`, stresses and the modulus ``E`` (2D: force per length) in
:math:`\lambda A_0`, viscosities ``eta1``, ``eta2`` in :math:`\eta` (stress × time), the
body-force density ``f0`` in :math:`\lambda\sqrt{A_0}` and the wavenumber ``k0`` in
:math:`1/\sqrt{A_0}`. With the defaults :math:`\lambda = A_0 = \eta = 1` all units are 1.

Derivation
----------
The body force is :math:`\mathbf f = f_0 \sin(k_0 y)\,\Theta(t)\,\hat{\mathbf x}`, with
:math:`\Theta` a train of pulses, on for :math:`\tau_{on}`, then off for :math:`\tau_{off}`,
period :math:`P = \tau_{on} + \tau_{off}`, first switched on at :math:`t = 0`.
By symmetry :math:`u_x = \hat u(t)\sin(k_0 y)`, :math:`u_y = 0`, so the only strain is the
tensorial shear strain :math:`\varepsilon_{xy} = \tfrac12\partial_y u_x
= \tfrac12 k_0 \hat u \cos(k_0 y)` (the constitutive law acts on the tensor components, as in
the paper). Quasistatic force balance :math:`\partial_y\sigma_{xy} + f_x = 0` fixes the stress
without reference to the material: :math:`\sigma_{xy} = (f_0/k_0)\,\Theta(t)\cos(k_0 y)`.
Hence the shear strain is the creep response to a piecewise-constant stress, and

.. math::

    \hat u(t) = \frac{2}{k_0}\,\hat\varepsilon(t), \qquad
    a\,\ddot{\hat u} + b\,\dot{\hat u} = c\,\bigl(\Theta + d\,\dot\Theta\bigr), \qquad
    a = \frac{\eta_1\eta_2}{E},\; b = \eta_1,\; d = \frac{\eta_1+\eta_2}{E},\;
    c = \frac{2 f_0}{k_0^2} .

*Mechanical network and jump conditions.* Write the strain as dashpot plus Kelvin–Voigt strain,
:math:`\varepsilon = \varepsilon_1 + \varepsilon_2` with :math:`\eta_1\dot\varepsilon_1 = \sigma`
and :math:`E\varepsilon_2 + \eta_2\dot\varepsilon_2 = \sigma`. Both right-hand sides are bounded,
so :math:`\varepsilon_1, \varepsilon_2` (hence :math:`\hat u`) are continuous at a switch,
while :math:`\dot\varepsilon_1 = \sigma/\eta_1` and :math:`\dot\varepsilon_2 = (\sigma -
E\varepsilon_2)/\eta_2` jump with :math:`\sigma`. When the force switches on (+) or off (−),

.. math::

    [\hat u] = 0, \qquad [\dot{\hat u}] = \pm c\left(\frac{1}{\eta_1} + \frac{1}{\eta_2}\right)
    = \pm \frac{c\,d}{a},

which is the same as integrating the mode ODE across the switch (:math:`a[\dot{\hat u}] =
c\,d\,[\Theta]`). By linearity, :math:`\hat u(t) = c\sum_s \pm J(t - t_s)` over the switch
times :math:`t_s \le t`. Summing the geometric series over complete cycles gives, with
:math:`t = nP + s`, :math:`0 \le s < P`, :math:`q = e^{-P/\tau_2}` and
:math:`R = (1 - e^{-\tau_{on}/\tau_2})\,e^{-\tau_{off}/\tau_2}`,

.. math::

    \hat u(t) = c\left[\frac{n\tau_{on} + \min(s, \tau_{on})}{\eta_1}
        + \frac{1}{E}\left(R\,e^{-s/\tau_2}\,\frac{1 - q^n}{1 - q} + h(s)\right)\right]
        + u_{2,0}\,e^{-t/\tau_2},

    h(s) = 1 - e^{-s/\tau_2} \;(s < \tau_{on}), \qquad
    h(s) = (1 - e^{-\tau_{on}/\tau_2})\,e^{-(s - \tau_{on})/\tau_2} \;(s \ge \tau_{on}).

At the end of the n-th full cycle (:math:`t = nP`):

.. math::

    \hat u_n = \frac{2 f_0}{E k_0^2}\left[\frac{n\,\tau_{on}}{\tau_1}
        + \left(1 - e^{-\tau_{on}/\tau_2}\right) e^{-\tau_{off}/\tau_2}\,
          \frac{1 - e^{-nP/\tau_2}}{1 - e^{-P/\tau_2}}\right] + u_{2,0}\,e^{-nP/\tau_2} .

The first term is the drift through the dashpot :math:`\eta_1`,
:math:`2 f_0\tau_{on}/(\eta_1 k_0^2)` per cycle, which makes deformation accumulate; the second
is the elastic part stored in the Kelvin–Voigt element, which saturates at
:math:`\frac{2 f_0}{E k_0^2}\,\frac{e^{\tau_{on}/\tau_2} - 1}{e^{P/\tau_2} - 1}`. So
:math:`\hat u_n \propto 1/k_0^2` exactly, and :math:`\hat u_n` is affine in :math:`1/\eta_1`
with an :math:`\eta_1`-independent offset: :math:`\hat u_n \propto \mathcal M` at long times
if :math:`\eta_1 \propto 1/\mathcal M` (with :math:`E`, :math:`\eta_2` fixed).

*Initial state.* The default is to start from rest, :math:`\sigma = \varepsilon = 0` at
:math:`t = 0^-`. A Kelvin–Voigt element that is already strained (displacement amplitude
:math:`u_{2,0}`, argument ``u_spring0``) while the force is off relaxes as
:math:`u_{2,0}e^{-t/\tau_2}`, which superposes on the forced response (so
:math:`\dot{\hat u}(0^-) = -u_{2,0}/\tau_2`). A pre-strained dashpot only adds a constant and
is left out.

Corrections to the printed formula
----------------------------------
Differences between this derivation and the paper's printed equations:

1. **Stray 1/E.** The single-cycle result (main text, after the definition of the forcing; and
   the last two equations of the SI section "Analytical Treatment") is printed as
   :math:`\frac{\tilde f_0}{E k_0^2}[\frac{\tau_{on}}{\tau_1} + \frac{1}{E}(1 -
   e^{-\tau_{on}/\tau_2})e^{-(\tau_{off} - \tau_{on})/\tau_2}]` (and, one line earlier,
   :math:`[\frac{\tau_{on}E}{\eta_1} + \frac1E(\dots)]`). The bracket must be dimensionless;
   the SI's own coefficients give :math:`\frac{a}{b}C_4 = \frac{c}{E}(1 -
   e^{-\tau_{on}/\tau_2})`, whose :math:`1/E` is already the prefactor. Right:
   :math:`[\frac{\tau_{on}}{\tau_1} + (1 - e^{-\tau_{on}/\tau_2})\,e^{-\tau_{off}/\tau_2}]`.
   The printed version is off by a factor :math:`1/E` in the elastic term unless :math:`E = 1`.
2. **τ_off as duration and as end time.** The main text defines :math:`\tau_{off}` as the
   off-phase duration (period :math:`\tau_{on} + \tau_{off}`), but the SI writes "for
   :math:`\tau_{on} < t < \tau_{off}` the forcing is zero", solves :math:`\hat u_{off}` on that
   interval and evaluates it at :math:`t = \tau_{off}` (eq. ``final_u``, exponent
   :math:`-(\tau_{off} - \tau_{on})/\tau_2`), i.e. uses :math:`\tau_{off}` as the end time of
   the cycle. With :math:`\tau_{off}` a duration the cycle ends at
   :math:`t = \tau_{on} + \tau_{off}`; the subscript should read
   :math:`t = \tau_{on} + \tau_{off}` and the exponent :math:`-\tau_{off}/\tau_2`.
3. **Pulse width in Θ(t).** The SI prints :math:`\mathrm{rect}((t - n(\tau_{on} + \tau_{off}) -
   \tau_{on}/2)/\tau_{off})`; the width must be :math:`\tau_{on}` (as in the main-text
   equation), otherwise the pulses last :math:`\tau_{off}` and are not centred on their
   on-phase.
4. **Lost factor 2.** SI eq. ``ode_fourier`` correctly has :math:`\frac{2}{k^2}` on the
   right-hand side (it comes from :math:`\varepsilon_{xy} = \frac12\partial_y u_x`), but
   eqs. ``delta_function_form`` and ``u_Theta`` print :math:`\frac{\pi f_0}{i k^2}` instead
   of :math:`\frac{2\pi f_0}{i k^2}`, and the factor stays lost in the final result. Right (for
   the real amplitude of :math:`u_x = \hat u\sin k_0 y`): prefactor :math:`2 f_0/(E k_0^2)`.
   Also, with :math:`\hat f(k) = \int f e^{-iky}\,dy`, :math:`\sin k_0 y \mapsto
   \frac{\pi}{i}[\delta(k - k_0) - \delta(k + k_0)]`; the printed bracket has the opposite
   order, which contradicts taking :math:`\pi f_0/i` as the :math:`k_0` coefficient (an
   overall sign only). Neither changes a scaling law.
5. **Accumulation over n cycles.** The paper obtains :math:`\hat u_n \sim n/(k_0^2\tau_1)` by
   multiplying the single-cycle value by n. Only the dashpot term accumulates; the elastic term
   is not multiplied by n but saturates (geometric factor :math:`(1 - q^n)/(1 - q)` above), so
   n × (single-cycle value) overestimates :math:`\hat u_n` by :math:`(n - (1-q^n)/(1-q))\,c R/E`.
   The linear law in :math:`1/\tau_1` is the long-time asymptote, with an offset; and since the
   drift is :math:`2 f_0\tau_{on}/(\eta_1 k_0^2)`, it is :math:`1/\eta_1 = 1/(E\tau_1)`, not
   :math:`\tau_1` alone, that must scale with :math:`\mathcal M`.
6. **y-equation.** SI eq. ``dir_deform``, second line, prints :math:`0 = b\,\partial_t\partial_y^2
   v + b\,\partial_t\partial_y^2 v`; it should be :math:`0 = b\,\partial_t\partial_y^2 v +
   a\,\partial_t^2\partial_y^2 v`. Starting from rest, :math:`v \equiv 0` (it does not merely
   decay). This does not affect :math:`\hat u`.

Substrate friction
------------------
The vertex model is not the continuum above: every vertex also feels a friction
:math:`\eta` against the substrate, i.e. a friction :math:`\zeta = \eta\,n_v` per unit area
(:math:`n_v` vertices per unit area; 2 for a honeycomb of unit cells), and a body force
:math:`f_0` per vertex is a force density :math:`n_v f_0`. The force balance of the mode becomes
:math:`\zeta\dot{\hat u} = f_0\Theta - k_0\hat\sigma` (with :math:`f_0` now the density), so the
stress is no longer fixed by the forcing alone. Integrating over one cycle of the periodic
long-time state, in which the Kelvin–Voigt strain returns to its value, the dashpot takes
the whole strain increment, :math:`\eta_1\,\Delta\varepsilon_1 = \int\hat\sigma\,dt` with
:math:`\Delta\varepsilon_1 = k_0\Delta\hat u/2`, hence the drift per cycle

.. math::

    \delta = \frac{f_0\,\tau_{on}}{\zeta + \eta_1 k_0^2/2},

independent of :math:`E`, :math:`\eta_2` and :math:`\tau_{off}` (:func:`drift_with_friction`,
verified against :func:`solve_ode_with_friction`). It reduces to the drift above for
:math:`\zeta \to 0`. Two consequences for the simulations: the apparent exponent of
:math:`\delta \propto k_0^{-\alpha}` is
:math:`\alpha = \eta_1 k_0^2 / (\zeta + \eta_1 k_0^2/2) < 2`, falling to 0 at wavelengths longer
than :math:`2\pi\sqrt{\eta_1/(2\zeta)}` (:func:`friction_exponent`); and :math:`\delta` is
linear in :math:`1/\eta_1 \propto \mathcal M` only while :math:`\eta_1 k_0^2/2 \gg \zeta`; a
very fluid tissue saturates at the free drift :math:`f_0\tau_{on}/\zeta`. (:math:`\eta_1` is
defined with the tensor strain, :math:`\sigma = \eta_1\dot\varepsilon_{xy}`, so
:math:`\eta_1 = 2\eta_s` for the usual shear viscosity :math:`\sigma_{xy} = \eta_s\dot\gamma`,
e.g. the Green–Kubo viscosity.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from activevertex.analysis.stats import power_law_fit

__all__ = [
    "TwoTimescaleModel",
    "CycleGrowth",
    "pulse_train",
    "amplitude",
    "accumulated_amplitude",
    "long_time_growth",
    "solve_ode",
    "drift_with_friction",
    "friction_exponent",
    "solve_ode_with_friction",
    "power_law_exponent",
    "scaling_exponent",
]


def _real(name: str, value) -> float:
    """Return ``value`` as a finite float, else raise ValueError naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}; pass a finite number")
    return x


def _check(name: str, value, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float if it is finite and > 0 (>= 0 with ``allow_zero``)."""
    x = _real(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {value!r}; pass a finite value {bound}")
    return x


def _times(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError("t must be finite and >= 0 (the force is first switched on at t = 0)")
    return t


@dataclass(frozen=True)
class TwoTimescaleModel:
    r"""Dashpot :math:`\eta_1` in series with a Kelvin–Voigt element (:math:`E \parallel \eta_2`).

    Constitutive law :math:`\sigma + \frac{\eta_1+\eta_2}{E}\dot\sigma = \eta_1\dot\varepsilon
    + \frac{\eta_1\eta_2}{E}\ddot\varepsilon`; a fluid with long-time viscosity :math:`\eta_1`
    and a delayed elastic response of modulus :math:`E` and time :math:`\tau_2`.

    Parameters
    ----------
    E : float
        Spring modulus of the Kelvin–Voigt element :math:`[\lambda A_0]`, > 0.
    eta1 : float
        Viscosity of the series dashpot :math:`[\eta]`, > 0. Large ``eta1``: Kelvin–Voigt solid.
    eta2 : float
        Viscosity of the Kelvin–Voigt dashpot :math:`[\eta]`, > 0. Small ``eta2``: Maxwell fluid.

    Examples
    --------
    >>> m = TwoTimescaleModel(E=2.0, eta1=10.0, eta2=1.0)
    >>> m.tau_1, m.tau_2
    (5.0, 0.5)
    """

    E: float
    eta1: float
    eta2: float

    def __post_init__(self):
        for name in ("E", "eta1", "eta2"):
            object.__setattr__(self, name, _check(name, getattr(self, name)))

    @property
    def tau_1(self) -> float:
        r"""Viscous (flow) time :math:`\tau_1 = \eta_1/E` :math:`[\eta/(\lambda A_0)]`."""
        return self.eta1 / self.E

    @property
    def tau_2(self) -> float:
        r"""Kelvin–Voigt time :math:`\tau_2 = \eta_2/E` :math:`[\eta/(\lambda A_0)]`."""
        return self.eta2 / self.E


class CycleGrowth(NamedTuple):
    r"""Long-time form of the cycle-end amplitude, :math:`\hat u_n \to n\,\delta + u_\infty`.

    Attributes
    ----------
    drift_per_cycle : float
        Viscous growth per cycle :math:`2 f_0\tau_{on}/(\eta_1 k_0^2)` :math:`[\sqrt{A_0}]`.
    elastic_offset : float
        Saturated Kelvin–Voigt part at the end of a cycle,
        :math:`\frac{2 f_0}{E k_0^2}\frac{e^{\tau_{on}/\tau_2}-1}{e^{P/\tau_2}-1}`
        :math:`[\sqrt{A_0}]`.
    """

    drift_per_cycle: float
    elastic_offset: float


def _forcing(k0, tau_on, tau_off, f0):
    """Validate forcing parameters; return (c, tau_on, tau_off) with c = 2 f0 / k0**2."""
    c = 2.0 * _real("f0", f0) / _check("k0", k0) ** 2
    return c, _check("tau_on", tau_on), _check("tau_off", tau_off, allow_zero=True)


def pulse_train(t, tau_on, tau_off):
    r"""On/off pulse train :math:`\Theta(t)`: 1 on :math:`[mP, mP + \tau_{on})`, else 0.

    Parameters
    ----------
    t : float or array_like
        Time(s) :math:`[\eta/(\lambda A_0)]`; :math:`\Theta = 0` for t < 0.
    tau_on, tau_off : float
        Durations of the on-phase (> 0) and off-phase (>= 0); period
        :math:`P = \tau_{on} + \tau_{off}`.

    Returns
    -------
    float or ndarray
        :math:`\Theta(t)`, same shape as ``t``.

    Examples
    --------
    >>> pulse_train([0.0, 0.5, 1.0, 2.9, 3.0], tau_on=1.0, tau_off=2.0)
    array([1., 1., 0., 0., 1.])
    """
    tau_on, tau_off = _check("tau_on", tau_on), _check("tau_off", tau_off, allow_zero=True)
    t = np.asarray(t, dtype=float)
    phase = np.mod(t, tau_on + tau_off)
    return ((t >= 0) & (phase < tau_on)).astype(float)[()]


def amplitude(t, model: TwoTimescaleModel, *, k0, tau_on, tau_off, f0=1.0, u_spring0=0.0):
    r"""Closed-form mode amplitude :math:`\hat u(t)` of :math:`u_x = \hat u(t)\sin(k_0 y)`.

    Valid at any :math:`t \ge 0`, in on- and off-phases (see the module docstring for the
    formula and its derivation).

    Parameters
    ----------
    t : float or array_like
        Time(s) :math:`[\eta/(\lambda A_0)]`, >= 0; the force is first switched on at t = 0.
    model : TwoTimescaleModel
        The material.
    k0 : float
        Wavenumber of the forcing :math:`[1/\sqrt{A_0}]`, > 0.
    tau_on, tau_off : float
        On-phase (> 0) and off-phase (>= 0) durations :math:`[\eta/(\lambda A_0)]`.
    f0 : float
        Body-force density amplitude :math:`[\lambda\sqrt{A_0}]`.
    u_spring0 : float
        Displacement amplitude stored in the Kelvin–Voigt element at t = 0
        :math:`[\sqrt{A_0}]`; 0 (default) means starting from rest.

    Returns
    -------
    float or ndarray
        :math:`\hat u(t)` :math:`[\sqrt{A_0}]`, same shape as ``t``.

    Examples
    --------
    >>> m = TwoTimescaleModel(E=1.0, eta1=10.0, eta2=1.0)
    >>> round(float(amplitude(1.0, m, k0=1.0, tau_on=1.0, tau_off=1.0)), 6)  # 2(0.1 + 1 - 1/e)
    1.464241
    """
    c, tau_on, tau_off = _forcing(k0, tau_on, tau_off, f0)
    u_spring0 = _real("u_spring0", u_spring0)
    t = _times(t)
    tau2, period = model.tau_2, tau_on + tau_off
    n, s = np.divmod(t, period)
    on = s < tau_on
    decay = np.exp(-np.maximum(s - tau_on, 0.0) / tau2)
    h = np.where(on, -np.expm1(-s / tau2), -np.expm1(-tau_on / tau2) * decay)
    rest = -np.expm1(-tau_on / tau2) * math.exp(-tau_off / tau2)  # R: KV strain left per cycle
    series = np.expm1(-n * period / tau2) / math.expm1(-period / tau2)  # (1 - q^n) / (1 - q)
    viscous = (n * tau_on + np.minimum(s, tau_on)) / model.eta1
    elastic = (rest * np.exp(-s / tau2) * series + h) / model.E
    return (c * (viscous + elastic) + u_spring0 * np.exp(-t / tau2))[()]


def accumulated_amplitude(n, model: TwoTimescaleModel, *, k0, tau_on, tau_off, f0=1.0,
                          u_spring0=0.0):
    r"""Amplitude :math:`\hat u_n` at the end of the n-th full on/off cycle, :math:`t = nP`.

    .. math::

        \hat u_n = \frac{2 f_0}{E k_0^2}\left[\frac{n\tau_{on}}{\tau_1}
        + (1 - e^{-\tau_{on}/\tau_2})\,e^{-\tau_{off}/\tau_2}\,
        \frac{1 - e^{-nP/\tau_2}}{1 - e^{-P/\tau_2}}\right] + u_{2,0}\,e^{-nP/\tau_2}

    Parameters
    ----------
    n : int or array_like of int
        Number of completed cycles, >= 0.
    model, k0, tau_on, tau_off, f0, u_spring0
        As in :func:`amplitude`.

    Returns
    -------
    float or ndarray
        :math:`\hat u_n` :math:`[\sqrt{A_0}]`.

    Examples
    --------
    >>> m = TwoTimescaleModel(E=1.0, eta1=10.0, eta2=1.0)
    >>> round(float(accumulated_amplitude(1, m, k0=1.0, tau_on=1.0, tau_off=1.0)), 6)
    0.665088
    """
    c, tau_on, tau_off = _forcing(k0, tau_on, tau_off, f0)
    u_spring0 = _real("u_spring0", u_spring0)
    n_arr = np.asarray(n)
    if n_arr.dtype.kind not in "iu" or np.any(n_arr < 0):
        raise ValueError(f"n must be a non-negative integer (number of cycles), got {n!r}")
    tau2, period = model.tau_2, tau_on + tau_off
    rest = -np.expm1(-tau_on / tau2) * math.exp(-tau_off / tau2)
    series = np.expm1(-n_arr * period / tau2) / math.expm1(-period / tau2)
    return (c * (n_arr * tau_on / model.eta1 + rest * series / model.E)
            + u_spring0 * np.exp(-n_arr * period / tau2))[()]


def long_time_growth(model: TwoTimescaleModel, *, k0, tau_on, tau_off, f0=1.0) -> CycleGrowth:
    r"""Drift per cycle and saturated elastic part: :math:`\hat u_n \to n\,\delta + u_\infty`.

    :math:`\delta = 2 f_0\tau_{on}/(\eta_1 k_0^2)` is the flow of the dashpot :math:`\eta_1`
    during one on-phase (it never recovers, so deformation accumulates);
    :math:`u_\infty = \frac{2 f_0}{E k_0^2}\frac{e^{\tau_{on}/\tau_2}-1}{e^{P/\tau_2}-1}` is the
    Kelvin–Voigt strain left at the end of a cycle once the cycles have reached a periodic
    state. The approach is exponential, :math:`\hat u_n - n\delta - u_\infty
    = (u_{2,0} - u_\infty)\,e^{-nP/\tau_2}`.

    Parameters
    ----------
    model, k0, tau_on, tau_off, f0
        As in :func:`amplitude`.

    Returns
    -------
    CycleGrowth
        ``(drift_per_cycle, elastic_offset)``, both :math:`[\sqrt{A_0}]`.
    """
    c, tau_on, tau_off = _forcing(k0, tau_on, tau_off, f0)
    tau2 = model.tau_2
    # (e^{a} - 1) / (e^{b} - 1) written with negative exponents to avoid overflow
    offset = math.expm1(-tau_on / tau2) / math.expm1(-(tau_on + tau_off) / tau2)
    offset *= math.exp(-tau_off / tau2)
    return CycleGrowth(c * tau_on / model.eta1, c * offset / model.E)


def solve_ode(t, model: TwoTimescaleModel, *, k0, tau_on, tau_off, f0=1.0, u_spring0=0.0,
              rtol=1e-12, method="DOP853"):
    r"""Mode amplitude :math:`\hat u(t)` by numerical integration of the mode ODE.

    Integrates :math:`a\ddot{\hat u} + b\dot{\hat u} = c\,\Theta(t)` as a first-order system in
    :math:`(\hat u, \dot{\hat u})` with :func:`scipy.integrate.solve_ivp`, restarted at every
    switch; there the :math:`c\,d\,\dot\Theta` term is applied exactly as the jump
    :math:`[\dot{\hat u}] = \pm c\,d/a` (``+`` on, ``-`` off), :math:`[\hat u] = 0`. Initial
    state at :math:`t = 0^-`: :math:`\hat u = u_{2,0}`, :math:`\dot{\hat u} = -u_{2,0}/\tau_2`.
    Meant to verify :func:`amplitude`.

    Parameters
    ----------
    t : float or array_like
        Output time(s), >= 0, any order.
    model, k0, tau_on, tau_off, f0, u_spring0
        As in :func:`amplitude`.
    rtol : float
        Relative tolerance of the integrator; the absolute tolerance is ``rtol * 1e-3`` times
        the natural scale of each state component.
    method : str
        Any :func:`scipy.integrate.solve_ivp` method.

    Returns
    -------
    float or ndarray
        :math:`\hat u(t)` :math:`[\sqrt{A_0}]`, same shape as ``t``.
    """
    c, tau_on, tau_off = _forcing(k0, tau_on, tau_off, f0)
    u_spring0 = _real("u_spring0", u_spring0)
    rtol = _check("rtol", rtol)
    t = _times(t)
    a, b = model.eta1 * model.eta2 / model.E, model.eta1
    jump = c * (model.eta1 + model.eta2) / model.E / a
    period = tau_on + tau_off
    t_out, inverse = np.unique(t, return_inverse=True)
    n_cycles = int(np.floor(t_out[-1] / period)) + 1
    edges = (np.arange(n_cycles)[:, None] * period + [0.0, tau_on]).ravel()
    edges = np.append(edges, n_cycles * period)
    scale_u = abs(c) * (1 / model.E + period / model.eta1) + abs(u_spring0) or 1.0
    atol = 1e-3 * rtol * np.array([scale_u, scale_u / min(model.tau_2, period)])

    def rhs(_, y, force):
        return [y[1], (force - b * y[1]) / a]

    y = np.array([u_spring0, -u_spring0 / model.tau_2])
    u = np.empty_like(t_out)
    for i, (t0, t1) in enumerate(zip(edges[:-1], edges[1:])):
        on = i % 2 == 0
        y[1] += jump if on else -jump
        inside = (t_out >= t0) & (t_out <= t1)
        if t1 <= t0:  # zero-length off-phase
            u[inside] = y[0]
            continue
        t_eval = np.unique(np.append(t_out[inside], t1))
        sol = solve_ivp(rhs, (t0, t1), y, method=method, t_eval=t_eval, rtol=rtol, atol=atol,
                        args=(c if on else 0.0,))
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{t0}, {t1}]: {sol.message}")
        u[inside] = sol.y[0, : np.count_nonzero(inside)]  # t_eval may end with an extra t1
        y = sol.y[:, -1].copy()
    return u[inverse].reshape(t.shape)[()]


def drift_with_friction(model: TwoTimescaleModel, *, k0, tau_on, friction, f0=1.0) -> float:
    r"""Long-time drift per cycle with substrate friction, :math:`\delta = f_0\tau_{on}/(\zeta + \eta_1 k_0^2/2)`.

    See "Substrate friction" in the module docstring.

    Parameters
    ----------
    model : TwoTimescaleModel
        The material (only :math:`\eta_1` enters).
    k0 : float
        Wavenumber :math:`[1/\sqrt{A_0}]`, > 0.
    tau_on : float
        On-phase duration, > 0.
    friction : float
        Substrate friction per unit area :math:`\zeta` [η per area], >= 0.
    f0 : float
        Body-force density amplitude.

    Returns
    -------
    float
        :math:`\delta` :math:`[\sqrt{A_0}]`.

    Examples
    --------
    >>> m = TwoTimescaleModel(E=1.0, eta1=2.0, eta2=1.0)
    >>> drift_with_friction(m, k0=1.0, tau_on=1.0, friction=1.0)
    0.5
    """
    k0 = _check("k0", k0)
    zeta = _check("friction", friction, allow_zero=True)
    return _real("f0", f0) * _check("tau_on", tau_on) / (zeta + model.eta1 * k0 * k0 / 2.0)


def friction_exponent(k0, eta1, friction):
    r"""Local exponent :math:`\alpha = -d\ln\delta/d\ln k_0 = \eta_1 k_0^2/(\zeta + \eta_1 k_0^2/2)`.

    Between 0 (friction dominates, long wavelengths) and 2 (the frictionless theory).

    Examples
    --------
    >>> friction_exponent(1.0, 2.0, 0.0), friction_exponent(1.0, 2.0, 1.0)
    (2.0, 1.0)
    """
    k0 = np.asarray(k0, dtype=float)
    eta1 = _check("eta1", eta1)
    zeta = _check("friction", friction, allow_zero=True)
    if not np.all(np.isfinite(k0) & (k0 > 0)):
        raise ValueError("k0 must be positive and finite")
    return (eta1 * k0**2 / (zeta + eta1 * k0**2 / 2.0))[()]


def solve_ode_with_friction(t, model: TwoTimescaleModel, *, k0, tau_on, tau_off, friction, f0=1.0,
                            rtol=1e-12, method="DOP853"):
    r"""Mode amplitude :math:`\hat u(t)` with substrate friction, by numerical integration.

    State :math:`(\hat u, \varepsilon_2)` (Kelvin–Voigt strain amplitude), from rest. With
    :math:`\varepsilon = k_0\hat u/2 = \varepsilon_1 + \varepsilon_2`,
    :math:`\eta_1\dot\varepsilon_1 = \hat\sigma = E\varepsilon_2 + \eta_2\dot\varepsilon_2` and
    :math:`\zeta\dot{\hat u} = f_0\Theta - k_0\hat\sigma`, eliminating :math:`\hat\sigma`:

    .. math::

        \hat\sigma = \frac{k_0 f_0\Theta/(2\zeta) + E\varepsilon_2/\eta_2}
                          {1/\eta_1 + 1/\eta_2 + k_0^2/(2\zeta)}, \qquad
        \dot{\hat u} = \frac{f_0\Theta - k_0\hat\sigma}{\zeta}, \qquad
        \dot\varepsilon_2 = \frac{\hat\sigma - E\varepsilon_2}{\eta_2}.

    No jumps at the switches (friction regularises them). Meant to verify
    :func:`drift_with_friction`.

    Parameters
    ----------
    t : float or array_like
        Output time(s), >= 0.
    model, k0, tau_on, tau_off, f0
        As in :func:`amplitude`.
    friction : float
        :math:`\zeta` > 0.
    rtol, method
        As in :func:`solve_ode`.

    Returns
    -------
    float or ndarray
        :math:`\hat u(t)`, same shape as ``t``.
    """
    k0 = _check("k0", k0)
    f0 = _real("f0", f0)
    tau_on, tau_off = _check("tau_on", tau_on), _check("tau_off", tau_off, allow_zero=True)
    zeta = _check("friction", friction)
    rtol = _check("rtol", rtol)
    t = _times(t)
    E, eta1, eta2 = model.E, model.eta1, model.eta2
    denom = 1.0 / eta1 + 1.0 / eta2 + k0 * k0 / (2.0 * zeta)
    period = tau_on + tau_off
    t_out, inverse = np.unique(t, return_inverse=True)
    n_cycles = int(np.floor(t_out[-1] / period)) + 1
    edges = np.append((np.arange(n_cycles)[:, None] * period + [0.0, tau_on]).ravel(), n_cycles * period)
    scale = abs(f0) * period / zeta or 1.0
    atol = 1e-3 * rtol * np.array([scale, k0 * scale])

    def rhs(_, y, force):
        sigma = (k0 * force / (2.0 * zeta) + E * y[1] / eta2) / denom
        return [(force - k0 * sigma) / zeta, (sigma - E * y[1]) / eta2]

    y = np.zeros(2)
    u = np.empty_like(t_out)
    for i, (ta, tb) in enumerate(zip(edges[:-1], edges[1:])):
        inside = (t_out >= ta) & (t_out <= tb)
        if tb <= ta:
            u[inside] = y[0]
            continue
        sol = solve_ivp(rhs, (ta, tb), y, method=method, t_eval=np.unique(np.append(t_out[inside], tb)),
                        rtol=rtol, atol=atol, args=(f0 if i % 2 == 0 else 0.0,))
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{ta}, {tb}]: {sol.message}")
        u[inside] = sol.y[0, : np.count_nonzero(inside)]
        y = sol.y[:, -1].copy()
    return u[inverse].reshape(t.shape)[()]


def power_law_exponent(x, y) -> float:
    r"""Exponent :math:`\alpha` of :math:`y \propto x^{-\alpha}`, least squares in log–log.

    Parameters
    ----------
    x, y : array_like
        At least two positive, finite values each, same length.

    Returns
    -------
    float
        :math:`\alpha = -\,d\log y / d\log x` (fitted slope, sign flipped).

    Examples
    --------
    >>> round(power_law_exponent([1, 2, 4], [1, 0.25, 0.0625]), 12)
    2.0
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    for name, v in (("x", x), ("y", y)):
        if v.ndim != 1 or v.size < 2 or not np.all(np.isfinite(v) & (v > 0)):
            raise ValueError(f"{name} must be a 1-D array of at least 2 positive finite values")
    if x.shape != y.shape:
        raise ValueError(f"x and y must have the same length, got {x.size} and {y.size}")
    return power_law_fit(x, y, min_points=2)[0]


def scaling_exponent(k0_values, model: TwoTimescaleModel, *, tau_on, tau_off, n_cycles=100, f0=1.0):
    r"""Fitted :math:`\alpha` in :math:`\hat u_n \propto k_0^{-\alpha}` from the closed form.

    The theory gives :math:`\hat u_n \propto 1/k_0^2`, so the fit returns 2 (to rounding);
    the same fit applied to simulated amplitudes is :func:`power_law_exponent`.

    Parameters
    ----------
    k0_values : array_like
        At least two distinct wavenumbers :math:`[1/\sqrt{A_0}]`, > 0.
    model, tau_on, tau_off, f0
        As in :func:`amplitude`.
    n_cycles : int
        Cycle at whose end :math:`\hat u_n` is evaluated.

    Returns
    -------
    float
        :math:`\alpha`.

    Examples
    --------
    >>> m = TwoTimescaleModel(E=1.0, eta1=10.0, eta2=1.0)
    >>> round(scaling_exponent([0.5, 1.0, 2.0], m, tau_on=1.0, tau_off=1.0), 9)
    2.0
    """
    k0 = np.asarray(k0_values, dtype=float)
    if k0.ndim != 1 or np.unique(k0).size < 2:
        raise ValueError("k0_values must be a 1-D array of at least 2 distinct wavenumbers")
    u = [accumulated_amplitude(n_cycles, model, k0=k, tau_on=tau_on, tau_off=tau_off, f0=f0)
         for k in k0]
    return power_law_exponent(k0, np.abs(u))

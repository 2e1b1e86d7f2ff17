r"""Shear response of a regular honeycomb: the analytic reference of the shear protocols.

For :math:`U = \sum_c \lambda (A_c - A_0)^2 + \beta P_c^2 + \gamma P_c` on a regular
honeycomb of cell area :math:`A`, edge :math:`a` (:math:`A = \tfrac{3\sqrt3}{2} a^2`,
:math:`P_0 = 6a`) in a periodic box, simple shear :math:`F = I + \varepsilon\,\hat x\hat y`
preserves every cell area, so only the perimeter term changes and
:math:`\sigma_{xy} = (1/A)\,dU_c/d\varepsilon = (T/A)\,dP/d\varepsilon`, with the cell tension
:math:`T = 2\beta P + \gamma`.

*Affine.* An edge :math:`\mathbf l = l(\cos\theta, \sin\theta)` becomes
:math:`|F\mathbf l| = l\,[1 + \varepsilon\cos\theta\sin\theta + \tfrac12\varepsilon^2\sin^4\theta + O(\varepsilon^3)]`.
Summed over the six edges (angles :math:`\theta_0 + k\pi/3`): the linear term vanishes and
:math:`\sum\sin^4\theta = 9/4` for any :math:`\theta_0`, so :math:`P'' = \tfrac94 a` and

.. math:: G_\mathrm{aff} = \frac{T P''}{A} = \frac{3}{8}\,\frac{T P_0}{A}.

*Relaxed.* Non-affinely, the honeycomb relaxes by a uniform shift of one vertex
sublattice (all cells stay identical, so their areas stay :math:`A`). The three neighbours
of each such vertex form the affinely sheared equilateral triangle of side
:math:`s = \sqrt3 a`, and minimising the perimeter puts the vertex at the triangle's Fermat
point, where the three edges meet at 120° (Plateau's rule, force balance under uniform
tension). The Fermat distance sum is :math:`L^2 = \tfrac12\sum s_i^2 + 2\sqrt3\,S`; with
:math:`\sum |F\mathbf s_i|^2 = \tfrac32 s^2 \operatorname{tr}(F^TF) = \tfrac32 s^2 (2 + \varepsilon^2)`
and the area :math:`S` unchanged, :math:`P(\varepsilon) = 2L = P_0\sqrt{1 + \varepsilon^2/4}`
exactly, so :math:`P'' = P_0/4` and

.. math:: G_\mathrm{rel} = \frac{T P_0}{4A} = \frac{2}{3}\,G_\mathrm{aff},
   \qquad \sigma_{xy}^\mathrm{rel}(\varepsilon) = \frac{2\beta P(\varepsilon) + \gamma}{A}\,
   \frac{P_0\,\varepsilon/4}{\sqrt{1 + \varepsilon^2/4}}.

(:math:`T/(\sqrt3 a)` per unit area with :math:`T` the cell tension, i.e. an edge tension
:math:`2T` over :math:`2\sqrt3 a`.) Neither depends on :math:`\lambda` or :math:`A_0` or on the
orientation of the honeycomb, and both vanish with :math:`T`: at the default
:math:`p_0 = 3.7`, :math:`T = 2\beta(P_0 - p_0\sqrt{A_0}) = 0.0045` (at :math:`A = A_0 = 1`) is tiny because the
hexagon's shape index :math:`\sqrt{8\sqrt3} = 3.7224` is just above :math:`p_0` (cf. Staple et
al. 2010, Farhadifar et al. 2007: the honeycomb is a solid for
:math:`p_0 < 3.7224`, with a modulus set by the tension).

*Relaxation.* The sublattice shift :math:`\mathbf u` has stiffness
:math:`\partial^2 U_c/\partial \mathbf u^2 = T\,\partial^2 P/\partial\mathbf u^2 = (3T/a)\,I`
per cell and relative friction η/2, so after a small step strain

.. math:: \sigma_{xy}(t) = \varepsilon\,[G_\mathrm{rel} + (G_\mathrm{aff} - G_\mathrm{rel})\,e^{-t/\tau_0}],
   \qquad \tau_0 = \frac{\eta a}{6T},

and under oscillatory shear the honeycomb is a standard linear solid,
:math:`G^* = G_\mathrm{rel} + (G_\mathrm{aff} - G_\mathrm{rel})\, i\omega\tau_0/(1 + i\omega\tau_0)`.
:func:`honeycomb_moduli` returns these numbers; the protocols of
:mod:`activevertex.protocols.rheology` are tested against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activevertex.model import Model

__all__ = ["HoneycombModuli", "honeycomb_moduli"]


@dataclass(frozen=True)
class HoneycombModuli:
    r"""Shear response of a regular honeycomb (see the module docstring for the derivation).

    Attributes
    ----------
    tension : float
        Cell tension :math:`T = 2\beta P_0 + \gamma` [energy/length].
    perimeter : float
        Hexagon perimeter :math:`P_0 = \sqrt{8\sqrt3 A}` [length].
    affine : float
        :math:`G_\mathrm{aff} = \tfrac38 T P_0 / A` [stress].
    relaxed : float
        :math:`G_\mathrm{rel} = \tfrac14 T P_0 / A` [stress].
    tau : float
        Non-affine relaxation time :math:`\tau_0 = \eta a / (6T)`, :math:`a = P_0/6` [time].
    cell_area : float
        :math:`A` [length²].
    """

    tension: float
    perimeter: float
    affine: float
    relaxed: float
    tau: float
    cell_area: float
    beta: float = field(repr=False, default=0.0)
    gamma: float = field(repr=False, default=0.0)

    def relaxed_stress(self, strain: Any) -> np.ndarray:
        r"""Exact :math:`\sigma_{xy}` of the relaxed honeycomb at finite strain [stress]."""
        e = np.asarray(strain, dtype=float)
        p = self.perimeter * np.sqrt(1.0 + e**2 / 4.0)
        return (2.0 * self.beta * p + self.gamma) * self.perimeter * (e / 4.0) / np.sqrt(1.0 + e**2 / 4.0) \
            / self.cell_area

    def step_response(self, t: Any, strain: float) -> np.ndarray:
        r""":math:`\sigma_{xy}(t)` after a small step strain at :math:`t = 0` [stress]."""
        t = np.asarray(t, dtype=float)
        return strain * (self.relaxed + (self.affine - self.relaxed) * np.exp(-t / self.tau))

    def complex_modulus(self, omega: Any) -> np.ndarray:
        r""":math:`G^*(\omega) = G' + iG''` (standard linear solid) [stress]."""
        w = np.asarray(omega, dtype=float)
        x = 1j * w * self.tau
        return self.relaxed + (self.affine - self.relaxed) * x / (1.0 + x)


def honeycomb_moduli(model: Model, cell_area: float = 1.0) -> HoneycombModuli:
    r"""Affine and relaxed shear moduli and relaxation time of a regular honeycomb.

    Valid while the cell tension :math:`T = 2\beta P_0 + \gamma` is positive (the honeycomb
    is then a solid; :math:`p_0 < \sqrt{8\sqrt3} = 3.7224`). The honeycomb must fill a
    periodic box at cell area ``cell_area`` (``Tissue.hexagonal(..., periodic=True)`` has
    area 1).

    Examples
    --------
    >>> import activevertex as av
    >>> h = honeycomb_moduli(av.Model(beta=0.1, gamma=-0.74))
    >>> round(h.affine, 6), round(h.relaxed, 6), round(h.tau, 3)
    (0.006259, 0.004173, 23.06)
    """
    if not isinstance(model, Model):
        raise TypeError(f"model must be a Model, got {type(model).__name__}")
    if not (isinstance(cell_area, (int, float)) and math.isfinite(cell_area) and cell_area > 0):
        raise ValueError(f"cell_area must be a finite number > 0, got {cell_area!r}")
    p0 = math.sqrt(8.0 * math.sqrt(3.0) * cell_area)
    tension = 2.0 * model.beta * p0 + model.gamma
    if tension <= 0:
        raise ValueError(f"the honeycomb has cell tension T = 2 beta P + gamma = {tension:.3g} <= 0 with this "
                         f"model (p0 = {model.p0:.4g} >= 3.7224): it is not a tensed solid, so these moduli "
                         "do not apply; lower p0")
    return HoneycombModuli(tension=tension, perimeter=p0, affine=3.0 / 8.0 * tension * p0 / cell_area,
                           relaxed=0.25 * tension * p0 / cell_area, tau=model.eta * (p0 / 6.0) / (6.0 * tension),
                           cell_area=float(cell_area), beta=model.beta, gamma=model.gamma)

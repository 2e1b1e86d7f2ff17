r"""The mechanical model: :math:`U = \sum_c \lambda (A_c - A_0)^2 + \beta P_c^2 + \gamma P_c`.

Units: length :math:`\sqrt{A_0}`, energy :math:`\lambda A_0^2`, time :math:`\eta / (\lambda A_0)`.
"""

from __future__ import annotations

import numpy as np

from activevertex import _core
from activevertex._checks import finite
from activevertex.tissue import Tissue

#: Default contractility β and line tension γ: preferred shape index p0 = −γ/(2β) = 3.7, just
#: below the rigidity onset p0* ≈ 3.81 of the vertex model, so that a tissue is solid without
#: motility and is fluidised by it — the premise of the study, which gives no values.
DEFAULT_BETA = 0.1
DEFAULT_GAMMA = -0.74


class Model:
    r"""Area elasticity, contractility and line tension of every cell.

    Parameters
    ----------
    lam : float
        Area modulus :math:`\lambda` (> 0).
    A0 : float
        Preferred area :math:`A_0` (> 0).
    beta : float
        Contractility :math:`\beta` (≥ 0).
    gamma : float
        Line tension :math:`\gamma` (negative: adhesion wins). Preferred shape index
        :math:`p_0 = -\gamma / (2 \beta \sqrt{A_0})`.
    eta : float
        Vertex friction :math:`\eta` (> 0), used by the dynamics.
    boundary_tension : float
        Extra line tension :math:`\Lambda_b \ge 0` of free-boundary edges,
        :math:`U \mathrel{+}= \Lambda_b \sum_{e \in \partial} |l_e|` (0: the study's model). In
        that model an edge on the free boundary belongs to one cell only, so a fluidised explant
        has almost no surface tension; ``Λ_b`` restores it (used by the explant protocols).

    Examples
    --------
    >>> import activevertex as av
    >>> m = av.Model(beta=0.1, gamma=-0.74)
    >>> round(m.p0, 6)
    3.7
    """

    __slots__ = ("A0", "_core", "beta", "boundary_tension", "eta", "gamma", "lam")

    def __init__(self, lam: float = 1.0, A0: float = 1.0, beta: float = DEFAULT_BETA,
                 gamma: float = DEFAULT_GAMMA, eta: float = 1.0, boundary_tension: float = 0.0) -> None:
        self.lam = finite("lam", lam, positive=True)
        self.A0 = finite("A0", A0, positive=True)
        self.beta = finite("beta", beta, nonneg=True)
        self.gamma = finite("gamma", gamma)
        self.eta = finite("eta", eta, positive=True)
        self.boundary_tension = finite("boundary_tension", boundary_tension, nonneg=True)
        self._core = _core.Model(lam=self.lam, a0=self.A0, beta=self.beta, gamma=self.gamma,
                                 boundary_tension=self.boundary_tension)

    @property
    def p0(self) -> float:
        """Preferred shape index ``−γ / (2 β sqrt(A0))`` (inf if β = 0)."""
        return -self.gamma / (2 * self.beta * np.sqrt(self.A0)) if self.beta > 0 else float("inf")

    def energy(self, tissue: Tissue) -> float:
        """Total energy ``U``."""
        return float(self._core.energy(_mesh(tissue)))

    def forces(self, tissue: Tissue) -> np.ndarray:
        """Forces ``−∇_v U``, shape ``(Nv, 2)``."""
        return self._core.forces(_mesh(tissue))

    def stress(self, tissue: Tissue) -> np.ndarray:
        r"""Virial stress :math:`\sigma_{ij} = (1/A)\,\partial U/\partial \varepsilon_{ij}` under an affine
        strain (tensile positive), shape ``(2, 2)``; ``A`` is the box area (periodic) or the total
        cell area (free). Equals the area-weighted mean of :meth:`cell_stresses`."""
        return self._core.stress(_mesh(tissue))

    def cell_stresses(self, tissue: Tissue) -> np.ndarray:
        r"""Per-cell stress :math:`\sigma_c = 2\lambda(A_c - A_0) I + \frac{2\beta P_c + \gamma}{A_c}
        \sum_{e \in c} \frac{l_e \otimes l_e}{|l_e|}`, each edge of the cell once; shape ``(n_cells, 2, 2)``.

        The study's SI prints the second term with ``1/(2 A_c)``; that is right only if every
        edge is counted twice. With each of the cell's edges once, ``1/A_c`` is what makes the
        area-weighted sum equal the affine-strain derivative of ``U`` (tested)."""
        return self._core.cell_stresses(_mesh(tissue)).reshape(-1, 2, 2)

    def __repr__(self) -> str:
        return (f"Model(lam={self.lam!r}, A0={self.A0!r}, beta={self.beta!r}, gamma={self.gamma!r}, "
                f"eta={self.eta!r}, boundary_tension={self.boundary_tension!r})")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Model) and repr(self) == repr(other)

    def __hash__(self) -> int:
        return hash(repr(self))

    def __reduce__(self):  # noqa: D105
        return (Model, (self.lam, self.A0, self.beta, self.gamma, self.eta, self.boundary_tension))


def _mesh(tissue: Tissue) -> _core.Mesh:
    if not isinstance(tissue, Tissue):
        raise TypeError(f"expected a Tissue, got {type(tissue).__name__}")
    return tissue._mesh

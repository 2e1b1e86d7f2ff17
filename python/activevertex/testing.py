r"""Checks users can run on their own tissues and models.

:func:`finite_difference_forces` and :func:`finite_difference_stress` recompute ``−∇U`` and
:math:`(1/A)\,\partial U / \partial \varepsilon` from an independent NumPy implementation of the
energy by central differences; :func:`check_forces` and :func:`check_stress` compare them with
the engine's analytic values.
"""

from __future__ import annotations

import numpy as np

from activevertex.model import Model
from activevertex.tissue import Tissue


def _area_elasticity(model: Model, area: float, perimeter: float) -> float:
    return model.lam * (area - model.A0) ** 2


def _contractility(model: Model, area: float, perimeter: float) -> float:
    return model.beta * perimeter**2


def _line_tension(model: Model, area: float, perimeter: float) -> float:
    return model.gamma * perimeter


def _boundary_tension(model: Model, lengths: np.ndarray) -> float:
    return model.boundary_tension * float(np.sum(lengths))


#: The energy's terms, written independently of the engine (one per file of the core's
#: ``model/terms``): cell terms of a cell's area and perimeter, and edge terms of the lengths
#: of the free-boundary edges. A new term of the core is added here too.
CELL_TERMS = (_area_elasticity, _contractility, _line_tension)
EDGE_TERMS = (_boundary_tension,)


def _cell_energy(p: np.ndarray, model: Model) -> float:
    q = np.roll(p, -1, axis=0)
    area = 0.5 * np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1])
    perim = np.sum(np.hypot(*(q - p).T))
    return sum(term(model, area, perim) for term in CELL_TERMS)


def _boundary_edges(tissue: Tissue) -> list[tuple[int, int]]:
    """Free-boundary edges ``(a, b)``: directed ring edges whose reverse is in no cell."""
    if tissue.periodic:
        return []
    directed = {(int(a), int(b)) for ring in tissue.cells for a, b in zip(ring, np.roll(ring, -1))}
    return [(a, b) for a, b in directed if (b, a) not in directed]


def _boundary_energy(v: np.ndarray, edges: list[tuple[int, int]], model: Model) -> float:
    lengths = np.array([np.hypot(*(v[b] - v[a])) for a, b in edges])
    return sum(term(model, lengths) for term in EDGE_TERMS)


def energy(tissue: Tissue, model: Model) -> float:
    """Energy ``U`` computed in NumPy (independent of the engine)."""
    cells = sum(_cell_energy(p, model) for p in tissue.polygons(into_box=False))
    return float(cells + _boundary_energy(tissue.vertices, _boundary_edges(tissue), model))


def finite_difference_forces(tissue: Tissue, model: Model, h: float = 1e-6) -> np.ndarray:
    """``−∂U/∂r_v`` by central differences, ``(Nv, 2)``; only the cells of each vertex are re-evaluated."""
    rings = tissue.polygons(into_box=False)
    cells = tissue.cells
    f = np.zeros((tissue.n_vertices, 2))
    for ring, p in zip(cells, rings):
        for k, v in enumerate(ring):
            for a in range(2):
                plus, minus = p.copy(), p.copy()
                plus[k, a] += h
                minus[k, a] -= h
                f[v, a] -= (_cell_energy(plus, model) - _cell_energy(minus, model)) / (2 * h)
    v = tissue.vertices
    edges = _boundary_edges(tissue)  # free tissues only
    for idx in {i for e in edges for i in e}:
        for k in range(2):
            plus, minus = v.copy(), v.copy()
            plus[idx, k] += h
            minus[idx, k] -= h
            f[idx, k] -= (_boundary_energy(plus, edges, model) - _boundary_energy(minus, edges, model)) / (2 * h)
    return f


def finite_difference_stress(tissue: Tissue, model: Model, h: float = 1e-6) -> np.ndarray:
    r""":math:`\sigma_{ij} = (1/A)\, \partial U / \partial F_{ij}` at ``F = I`` by central differences of
    the affine map ``r → F r``; ``A`` is the box area (periodic) or the total cell area (free)."""
    rings = tissue.polygons(into_box=False)
    area = tissue.box[0] * tissue.box[1] if tissue.box is not None else float(tissue.areas().sum())
    s = np.zeros((2, 2))
    for i in range(2):
        for j in range(2):
            e = np.zeros((2, 2))
            e[i, j] = h
            v = tissue.vertices
            edges = _boundary_edges(tissue)
            up = sum(_cell_energy(p @ (np.eye(2) + e).T, model) for p in rings) + _boundary_energy(v @ (np.eye(2) + e).T, edges, model)
            dn = sum(_cell_energy(p @ (np.eye(2) - e).T, model) for p in rings) + _boundary_energy(v @ (np.eye(2) - e).T, edges, model)
            s[i, j] = (up - dn) / (2 * h) / area
    return s


def check_forces(tissue: Tissue, model: Model, h: float = 1e-6, atol: float = 1e-6) -> float:
    """Assert ``model.forces`` equals ``−∇U`` by finite differences; return the max error."""
    err = float(np.max(np.abs(model.forces(tissue) - finite_difference_forces(tissue, model, h))))
    if err > atol:
        raise AssertionError(f"forces differ from −∇U by {err:.3e} (> {atol:.1e})")
    return err


def check_stress(tissue: Tissue, model: Model, h: float = 1e-6, atol: float = 1e-6) -> float:
    """Assert ``model.stress`` equals the affine-strain derivative of ``U``; return the max error."""
    err = float(np.max(np.abs(model.stress(tissue) - finite_difference_stress(tissue, model, h))))
    if err > atol:
        raise AssertionError(f"stress differs from (1/A) dU/dε by {err:.3e} (> {atol:.1e})")
    return err

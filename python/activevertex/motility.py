r"""Motility fields :math:`\mathcal{M}(\mathbf r)`: the effective temperature of the vertex noise.

Each vertex coordinate receives :math:`\sqrt{2 \mathcal{M} \, dt / \eta}\, \mathcal{N}(0, 1)` per step,
so a free vertex diffuses with :math:`\langle |\Delta r|^2 \rangle = 4 (\mathcal{M}/\eta) t`.

Frames (``Simulation(frame=...)``): in the **material** frame (default) each cell gets the
field's value at its centroid when the simulation starts and keeps it as it moves; a vertex's
motility is the mean over its cells. In the **lab** frame the field is evaluated at each
vertex's position every step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activevertex import _core
from activevertex._checks import finite, points


@dataclass(frozen=True)
class Uniform:
    """``M(r) = m``."""

    m: float

    def __post_init__(self) -> None:
        finite("motility", self.m, nonneg=True)

    def to_core(self) -> _core.MotilityField:
        """The native field."""
        return _core.MotilityField.uniform(float(self.m))


@dataclass(frozen=True)
class ExponentialGradient:
    """``M(r) = m0 exp(−((r − origin)·direction) / length)``: highest at ``origin``
    (posterior), decaying along the unit vector ``direction`` (towards anterior)."""

    m0: float
    length: float
    origin: tuple[float, float] = (0.0, 0.0)
    direction: tuple[float, float] = (1.0, 0.0)

    def __post_init__(self) -> None:
        finite("m0", self.m0, nonneg=True)
        finite("length", self.length, positive=True)
        d = points("direction", [self.direction])[0]
        if abs(np.hypot(*d) - 1) > 1e-9:
            raise ValueError(f"direction must be a unit vector, got {self.direction}")
        points("origin", [self.origin])

    def to_core(self) -> _core.MotilityField:
        """The native field."""
        (ox, oy), (dx, dy) = self.origin, self.direction
        return _core.MotilityField.exponential(float(self.m0), (float(ox), float(oy)), (float(dx), float(dy)),
                                               float(self.length))


@dataclass(frozen=True)
class Hotspots:
    """``M(r) = background + Σ_k a_k exp(−|r − c_k|² / (2 s_k²))``."""

    centers: Sequence[tuple[float, float]]
    amplitudes: Sequence[float]
    sigmas: Sequence[float]
    background: float = 0.0

    def __post_init__(self) -> None:
        c = points("centers", self.centers)
        if not (len(self.amplitudes) == len(self.sigmas) == len(c)):
            raise ValueError("centers, amplitudes and sigmas must have the same length")
        for a in self.amplitudes:
            finite("amplitudes", a, nonneg=True)
        for s in self.sigmas:
            finite("sigmas", s, positive=True)
        finite("background", self.background, nonneg=True)

    def to_core(self) -> _core.MotilityField:
        """The native field."""
        return _core.MotilityField.hotspots(float(self.background), points("centers", self.centers),
                                            [float(a) for a in self.amplitudes], [float(s) for s in self.sigmas])


@dataclass(frozen=True)
class PerCell:
    """Motility per cell, keyed by stable cell id (material frame only)."""

    values: Mapping[int, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for k, v in self.values.items():
            finite(f"motility of cell {k}", v, nonneg=True)

    def to_core(self) -> _core.MotilityField:
        """The native field."""
        ids = [int(k) for k in self.values]
        return _core.MotilityField.per_cell(ids, [float(self.values[k]) for k in self.values])


Field = Uniform | ExponentialGradient | Hotspots | PerCell


def as_field(motility: Any) -> Field:
    """A number means a uniform field; fields pass through; anything else is a TypeError."""
    if isinstance(motility, (Uniform, ExponentialGradient, Hotspots, PerCell)):
        return motility
    if isinstance(motility, (int, float, np.integer, np.floating)) and not isinstance(motility, bool):
        return Uniform(float(motility))
    raise TypeError("motility must be a number or one of activevertex.motility.Uniform, "
                    f"ExponentialGradient, Hotspots, PerCell; got {type(motility).__name__}")


def evaluate(motility: Any, xy: Any) -> np.ndarray:
    """Field values at points ``xy`` of shape ``(n, 2)`` (NaN for per-cell fields)."""
    return as_field(motility).to_core().at(points("xy", xy))

"""Tissue shape from cell centres: hull circularity and the extent along an axis."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import spatial

from activevertex.analysis._input import (
    _axis,
    _scalar,
    _shaped,
)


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

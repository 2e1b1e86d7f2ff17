"""Drawing tissues with matplotlib.

:func:`tissue` draws the cells of a :class:`~activevertex.Tissue` (or of a
:class:`~activevertex.Simulation`'s current state) as polygons, optionally coloured by a
per-cell quantity with a colour bar. Periodic cells are unwrapped by
:meth:`Tissue.polygons <activevertex.Tissue.polygons>`, so no cell is smeared across the box,
and the (possibly sheared) box is drawn. Every figure of the package and the movie writer draw
through it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from activevertex.simulation import Simulation
from activevertex.tissue import Tissue

__all__ = ["QUANTITIES", "box_corners", "cell_values", "tissue"]

#: Names ``color_by`` accepts, with their colour-bar labels.
QUANTITIES = {
    "area": "area A",
    "perimeter": "perimeter P",
    "shape_index": r"shape index $P/\sqrt{A}$",
    "n_sides": "number of sides",
    "motility": "motility M",
}


def cell_values(t: Tissue | Simulation, color_by: str | Any) -> np.ndarray:
    """One float per cell, in the order of ``tissue.cells``, for a ``color_by`` argument.

    Parameters
    ----------
    t : Tissue or Simulation
        The tissue (a Simulation gives its current tissue and its cells' motilities).
    color_by : str or array_like
        A name in :data:`QUANTITIES` or one value per cell.

    Returns
    -------
    ndarray
        Shape ``(n_cells,)``, float64.

    Raises
    ------
    ValueError
        For an unknown name, ``"motility"`` without a Simulation, or an array whose length is
        not the number of cells.
    """
    tis = t.tissue if isinstance(t, Simulation) else t
    if isinstance(color_by, str):
        if color_by not in QUANTITIES:
            raise ValueError(f"color_by={color_by!r} is not a cell quantity; use one of "
                             f"{', '.join(repr(q) for q in QUANTITIES)}, an array with one value per cell, "
                             "or None")
        if color_by == "motility":
            if not isinstance(t, Simulation):
                raise ValueError("color_by='motility' needs each cell's motility, which a Tissue does not "
                                 "carry: pass the Simulation itself (plot.tissue(sim, color_by='motility')) "
                                 "or the values (color_by=sim.cell_motilities())")
            return np.asarray(t.cell_motilities(), dtype=np.float64)
        if color_by == "n_sides":
            return np.diff(tis.cells_csr[0]).astype(np.float64)
        return np.asarray({"area": tis.areas, "perimeter": tis.perimeters,
                           "shape_index": tis.shape_index}[color_by](), dtype=np.float64)
    try:
        a = np.asarray(color_by, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"color_by must be a quantity name, an array of numbers or None: {e}") from None
    if a.ndim != 1 or len(a) != tis.n_cells:
        raise ValueError(f"color_by has shape {a.shape}; it needs one value per cell, shape "
                         f"({tis.n_cells},), in the order of tissue.cells")
    return a


def box_corners(box: Sequence[float]) -> np.ndarray:
    """The four corners of a periodic box ``(Lx, Ly, tilt)``, counter-clockwise from the origin.

    The box is the parallelogram spanned by ``(Lx, 0)`` and ``(tilt, Ly)`` [length], the
    region into which the engine wraps positions.
    """
    lx, ly, tilt = (float(x) for x in box)
    return np.array([(0.0, 0.0), (lx, 0.0), (lx + tilt, ly), (tilt, ly)])


def tissue(t: Tissue | Simulation, ax: Any = None, color_by: str | Any = None, *, cmap: Any = "viridis",
           clim: tuple[float, float] | None = None, norm: Any = None, colorbar: bool = True,
           label: str | None = None, facecolor: Any = "lightsteelblue", edgecolor: Any = "k",
           linewidth: float = 0.4, alpha: float | None = None, box: bool = True, box_color: Any = "0.35",
           boundary: bool = False, boundary_color: Any = "crimson", boundary_width: float = 1.5,
           clip_to_box: bool = False, offset: tuple[float, float] = (0.0, 0.0)) -> Any:
    """Draw the cells of a tissue as polygons; return the matplotlib Axes.

    Parameters
    ----------
    t : Tissue or Simulation
        What to draw; a Simulation draws its current tissue (and knows each cell's motility).
    ax : matplotlib Axes, optional
        Where to draw (default: a new figure). Limits are widened to show the tissue and the
        aspect is set equal.
    color_by : str, array_like or None
        ``"area"``, ``"perimeter"``, ``"shape_index"``, ``"n_sides"``, ``"motility"`` (needs a
        Simulation), or one value per cell in the order of ``tissue.cells``. None: every cell
        in ``facecolor``. NaN values are left unfilled.
    cmap, clim, norm
        Colour map, colour limits ``(lo, hi)`` (default: the values' range) or a matplotlib
        ``Normalize`` (instead of ``clim``).
    colorbar : bool
        Add a colour bar when ``color_by`` is given.
    label : str, optional
        Colour-bar label (default: the quantity's name).
    facecolor, edgecolor, linewidth, alpha
        Cell fill (without ``color_by``), outline colour and width [points], opacity.
    box : bool
        Draw the periodic box (a parallelogram when sheared).
    box_color : colour
        Its colour.
    boundary : bool
        Highlight the free boundary (edges with a cell on one side only).
    boundary_color, boundary_width
        Its colour and width [points].
    clip_to_box : bool
        Periodic tissues: fill the box exactly, each cell cut at the box's edges and its part
        beyond shown by its periodic image on the other side. Default: each cell whole, its
        centroid in the box (:meth:`Tissue.polygons <activevertex.Tissue.polygons>`).
    offset : (float, float)
        Translate the drawing by this vector [length] (to place tissues side by side).

    Returns
    -------
    matplotlib.axes.Axes
        The axes; the cells are its last collection (``ax.collections[-1]``, a
        ``PolyCollection``), e.g. for a colour bar of your own.

    Raises
    ------
    TypeError
        If ``t`` is not a Tissue or a Simulation.
    ValueError
        For a bad ``color_by`` (see :func:`cell_values`) or both ``clim`` and ``norm``.

    Examples
    --------
    >>> import activevertex as av
    >>> from activevertex import plot
    >>> ax = plot.tissue(av.Tissue.voronoi(40, periodic=True), color_by="shape_index")  # doctest: +SKIP
    >>> ax.figure.savefig("tissue.png")                                                   # doctest: +SKIP
    """
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.colors import Normalize
    from matplotlib.patches import Polygon

    if not isinstance(t, (Tissue, Simulation)):
        raise TypeError(f"t must be a Tissue or a Simulation, got {type(t).__name__}")
    if clim is not None and norm is not None:
        raise ValueError("pass clim or norm, not both (a Normalize carries its own limits)")
    tis = t.tissue if isinstance(t, Simulation) else t
    values = None if color_by is None else cell_values(t, color_by)
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(5, 5), layout="constrained")
    shift = np.asarray(offset, dtype=np.float64)
    if shift.shape != (2,) or not np.all(np.isfinite(shift)):
        raise ValueError(f"offset must be two finite numbers (dx, dy), got {offset!r}")
    polys = [p + shift for p in tis.polygons()]
    clip = None
    if tis.box is not None:
        corners = box_corners(tis.box) + shift
        if box:
            ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor=box_color, linewidth=0.8,
                                 linestyle="--", zorder=3))
        if clip_to_box:
            clip = Polygon(corners, closed=True, transform=ax.transData)
            lx, ly, tilt = tis.box
            images = [(i * lx + j * tilt, j * ly) for j in (-1, 0, 1) for i in (-1, 0, 1)]
            polys = [p + np.asarray(s) for s in images for p in polys]
            values = None if values is None else np.tile(values, len(images))
    if boundary:
        e = tis.edges
        free = e[e[:, 3] == -1]
        if len(free):
            v = tis.vertices + shift
            ax.add_collection(LineCollection(list(np.stack([v[free[:, 0]], v[free[:, 1]]], axis=1)),
                                             colors=boundary_color, linewidths=boundary_width, zorder=3))
    cells = PolyCollection(polys, edgecolors=edgecolor, linewidths=linewidth, alpha=alpha,
                           facecolors=facecolor if values is None else None)
    if values is not None:
        cells.set_array(values)
        cells.set_cmap(cmap)
        if norm is None:
            finite = values[np.isfinite(values)]
            lo, hi = clim if clim is not None else ((float(finite.min()), float(finite.max())) if finite.size
                                                    else (0.0, 1.0))
            norm = Normalize(lo, hi)
        cells.set_norm(norm)
    if clip is not None:
        cells.set_clip_path(clip)
        ax.add_collection(cells, autolim=False)
        ax.update_datalim(corners)
    else:
        ax.add_collection(cells)
    ax.autoscale_view()
    ax.set_aspect("equal")
    if values is not None and colorbar:
        name = label if label is not None else (QUANTITIES.get(color_by) if isinstance(color_by, str) else None)
        ax.figure.colorbar(cells, ax=ax, label=name, shrink=0.8)
    return ax

"""Export for other tools: VTK frames and time series (ParaView), GIF/MP4 movies."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from activevertex import _files
from activevertex.io.trajectory import (
    Trajectory,
    read_trajectory,
)
from activevertex.tissue import Tissue


def to_vtk(tissue: Tissue, path: str | os.PathLike[str], cell_data: Mapping[str, Any] | None = None) -> None:
    """Write one frame for ParaView through meshio (format from the suffix; ``.vtu`` is usual).

    Cells are polygons (in blocks of equal size, as VTK readers group them); cell data are
    ``area``, ``perimeter``, ``shape_index``, ``id`` (stable cell id) and every ``cell_data``
    entry (one value per cell in ``tissue.cells`` order, e.g. ``sim.cell_motilities()``).
    Periodic cells are unwrapped across the box, so their vertices are repeated per cell."""
    try:
        import meshio
    except ImportError:
        raise ImportError("to_vtk needs meshio; pip install meshio") from None
    if not isinstance(tissue, Tissue):
        raise TypeError(f"tissue must be a Tissue, got {type(tissue).__name__}")
    data = {"area": tissue.areas(), "perimeter": tissue.perimeters(), "shape_index": tissue.shape_index(),
            "id": tissue.cell_ids.astype(np.int64)}
    for k, val in (cell_data or {}).items():
        a = np.asarray(val, dtype=np.float64).ravel()
        if a.shape != (tissue.n_cells,):
            raise ValueError(f"cell_data[{k!r}] must have one value per cell ({tissue.n_cells}), "
                             f"got {a.shape}")
        data[str(k)] = a
    rings = tissue.cells
    if tissue.box is None:
        pts2 = tissue.vertices
        conn = rings
    else:
        polys = tissue.polygons()
        pts2 = np.concatenate(polys)
        starts = np.concatenate([[0], np.cumsum([len(q) for q in polys])])
        conn = [np.arange(starts[i], starts[i + 1]) for i in range(len(polys))]
    points3 = np.column_stack([pts2, np.zeros(len(pts2))])
    sizes = np.array([len(r) for r in conn])
    blocks: list[Any] = []
    block_data: dict[str, list[Any]] = {k: [] for k in data}
    for n in np.unique(sizes):
        sel = np.flatnonzero(sizes == n)
        blocks.append(("polygon", np.array([conn[i] for i in sel], dtype=np.int64)))
        for k, a in data.items():
            block_data[k].append(a[sel])
    target = Path(path)
    with _files.atomic_path(target) as tmp:
        meshio.write(tmp, meshio.Mesh(points3, blocks, cell_data=block_data),
                     file_format=_meshio_format(target))


def _meshio_format(p: Path) -> str | None:
    import meshio

    ext = p.suffix.lower()
    fmts = meshio.extension_to_filetypes.get(ext) if hasattr(meshio, "extension_to_filetypes") else None
    if not fmts:
        raise ValueError(f"path {p}: meshio does not know the suffix {ext!r}; use .vtu (ParaView) or .vtk")
    return fmts[0]


def to_vtk_series(trajectory: Trajectory | str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """Write a trajectory as a ParaView time series: one ``.vtu`` per frame and a ``.pvd`` index.

    ``path`` is the index (``run.pvd``); frame ``i`` goes to ``run/frame_<i>.vtu`` beside it,
    written by :func:`to_vtk` with the frame's cell data (e.g. ``motility``). The index lists
    every frame with its simulated time (``timestep``, exact) and is written last, atomically,
    so ParaView never sees a series with missing frames. Returns the index's path.

    Examples
    --------
    >>> avio.to_vtk_series("run.h5", "run.pvd")       # doctest: +SKIP
    """
    if isinstance(trajectory, (str, os.PathLike)):
        trajectory = read_trajectory(trajectory)
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory or a trajectory file, got {type(trajectory).__name__}")
    index = Path(path)
    if index.suffix.lower() != ".pvd":
        raise ValueError(f"path {index}: the index of a VTK time series must end in .pvd (e.g. run.pvd)")
    folder = index.with_suffix("")
    folder.mkdir(parents=True, exist_ok=True)
    width = max(6, len(str(len(trajectory) - 1)))
    entries = []
    for i, (t, time, data) in enumerate(zip(trajectory.frames, trajectory.times, trajectory.cell_data)):
        name = f"frame_{i:0{width}d}.vtu"
        to_vtk(t, folder / name, cell_data=data)
        entries.append(f'    <DataSet timestep="{float(time)!r}" group="" part="0" '
                       f'file="{folder.name}/{name}"/>')
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            "  <Collection>\n" + "".join(e + "\n" for e in entries) + "  </Collection>\n</VTKFile>\n")
    with _files.atomic_path(index) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return index


def write_movie(trajectory: Trajectory | str | os.PathLike[str] | Sequence[Tissue],
                path: str | os.PathLike[str], *, fps: float = 10,
                color_by: str | Callable[[Tissue], Any] | None = "motility",
                cmap: str = "viridis", clim: tuple[float, float] | None = None, dpi: int = 100,
                width: float = 6.0) -> None:
    """Animate a run, cells coloured by a per-cell value, and write it (atomically).

    ``trajectory``: a :class:`Trajectory`, a trajectory file, or a sequence of Tissues.
    ``color_by``: a name in the frames' cell data (e.g. ``"motility"``), ``"area"``,
    ``"perimeter"``, ``"shape_index"``, a function ``tissue -> (n_cells,)``, or None (one
    colour). ``clim``: colour limits (default: the range over all frames). ``.gif`` is written
    with Pillow; other suffixes (``.mp4``) need ffmpeg."""
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    from activevertex import plot

    if isinstance(trajectory, (str, os.PathLike)):
        trajectory = read_trajectory(trajectory)
    if isinstance(trajectory, Trajectory):
        frames, times, cdata = trajectory.frames, list(trajectory.times), trajectory.cell_data
    else:
        frames = list(trajectory)
        if not all(isinstance(t, Tissue) for t in frames):
            raise TypeError("trajectory must be a Trajectory, a trajectory file or a sequence of Tissues")
        times, cdata = [None] * len(frames), [{} for _ in frames]
    if not frames:
        raise ValueError("trajectory has no frames; append at least one")
    fps = float(fps)
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    p = Path(path)
    if p.suffix.lower() == ".gif":
        writer: Any = animation.PillowWriter(fps=fps)  # type: ignore[arg-type]  # any fps > 0 works
    elif animation.writers.is_available("ffmpeg"):
        writer = animation.FFMpegWriter(fps=fps)  # type: ignore[arg-type]  # any fps > 0 works
    else:
        raise ValueError(f"path {p}: writing {p.suffix or 'this format'} needs ffmpeg, which is not "
                         "installed; write a .gif instead or install ffmpeg")

    def values(i: int, t: Tissue) -> np.ndarray | None:
        if color_by is None:
            return None
        if callable(color_by):
            v = color_by(t)
        elif color_by in cdata[i]:
            v = cdata[i][color_by]
        elif color_by in ("area", "perimeter", "shape_index", "n_sides"):
            v = plot.cell_values(t, color_by)
        else:
            raise ValueError(f"color_by={color_by!r} is not in the frames' cell data {sorted(cdata[i])} "
                             "nor one of 'area', 'perimeter', 'shape_index'; pass one of those, a function, "
                             "or None")
        v = np.asarray(v, dtype=np.float64).ravel()
        if v.shape != (t.n_cells,):
            raise ValueError(f"color_by gave {v.shape} values for frame {i}; need one per cell ({t.n_cells})")
        return v

    vals = [values(i, t) for i, t in enumerate(frames)]
    corners = [plot.box_corners(t.box) for t in frames if t.box is not None]
    allp = np.concatenate([np.concatenate(t.polygons()) for t in frames] + corners)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.03 * float(max(hi - lo))
    if clim is None and vals[0] is not None:
        finite = np.concatenate([v[np.isfinite(v)] for v in vals if v is not None] or [np.zeros(1)])
        clim = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    aspect = float((hi[1] - lo[1] + 2 * pad) / (hi[0] - lo[0] + 2 * pad))
    fig = Figure(figsize=(width, max(1.5, width * aspect) + 0.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if vals[0] is not None and clim is not None:  # clim is set whenever there are values
        label = color_by if isinstance(color_by, str) else "value"
        fig.colorbar(ScalarMappable(Normalize(*clim), cmap), ax=ax, shrink=0.7, label=label)
    with _files.atomic_path(p) as tmp, writer.saving(fig, str(tmp), dpi):
        for i in range(len(frames)):
            ax.clear()
            plot.tissue(frames[i], ax, color_by=vals[i], cmap=cmap, clim=clim, colorbar=False)
            ax.set_xlim(lo[0] - pad, hi[0] + pad)
            ax.set_ylim(lo[1] - pad, hi[1] + pad)
            ax.set_axis_off()
            ax.set_title("" if times[i] is None else f"t = {times[i]:g}")
            writer.grab_frame()

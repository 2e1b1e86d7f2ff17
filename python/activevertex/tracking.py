"""Tracked cell centres: unwrapped centroids by stable cell id, across frames.

A periodic tissue's centroids are wrapped into the box, so a cell that crosses an edge of the
box jumps by a box vector. :class:`CentroidTracker` undoes this: between two records it
adds the minimum-image increment of each cell's centroid (the box of the newer record, so a
sheared box's tilt is followed), matched by stable cell id. The result is continuous
trajectories, the input of :func:`activevertex.analysis.overlap_function` and
:func:`activevertex.analysis.mean_square_displacement`. The protocols track their cells with
it; :func:`read_tracks` does the same for a trajectory file.

Records must be close enough that no cell moves by half a box or more between them.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activevertex.tissue import Tissue

__all__ = ["CentroidTracker", "Tracks", "read_tracks", "track_centroids"]


class CentroidTracker:
    """Unwrapped cell centres by stable id, from minimum-image increments between records.

    Parameters
    ----------
    tissue : Tissue
        The first record: its centroids are the reference positions.
    ids : array_like of int, optional
        Stable ids of the cells to track, in the order of the rows of :attr:`pos` (default:
        ``tissue.cell_ids``). A cell not in ``tissue`` starts as NaN.

    Attributes
    ----------
    ids : ndarray (n,) of uint64
        The tracked cells' stable ids.
    ref : ndarray (n, 2)
        Their centroids in the first record [length].
    pos : ndarray (n, 2)
        Their unwrapped centroids at the last record [length]; NaN once a cell is gone (T2),
        from then on.

    Examples
    --------
    >>> import activevertex as av
    >>> from activevertex.tracking import CentroidTracker
    >>> sim = av.Simulation(av.Tissue.hexagonal(4, 4, periodic=True), av.Model(), motility=0.01)
    >>> tr = CentroidTracker(sim.tissue)
    >>> sim.run(1.0)
    >>> tr.update(sim.tissue).shape
    (16, 2)
    """

    def __init__(self, tissue: Tissue, ids: Any = None) -> None:
        if not isinstance(tissue, Tissue):
            raise TypeError(f"tissue must be a Tissue, got {type(tissue).__name__}")
        if ids is None:
            self.ids = np.asarray(tissue.cell_ids)
            self.ref = tissue.centroids()
        else:
            self.ids = np.asarray(ids, dtype=np.uint64).ravel()
            self.ref = self._gather(tissue, np.full((len(self.ids), 2), np.nan))
        self.last = self.ref.copy()
        self.pos = self.ref.copy()

    def _gather(self, tissue: Tissue, out: np.ndarray) -> np.ndarray:
        index = {int(i): k for k, i in enumerate(tissue.cell_ids)}
        c = tissue.centroids()
        for k, i in enumerate(self.ids):
            j = index.get(int(i))
            if j is not None:
                out[k] = c[j]
        return out

    def update(self, tissue: Tissue) -> np.ndarray:
        """Add the next record; return :attr:`pos`, the unwrapped centroids ``(n, 2)`` [length]."""
        cur = self._gather(tissue, np.full_like(self.pos, np.nan))
        d = cur - self.last
        if tissue.box is not None:
            lx, ly, tilt = tissue.box
            ny = np.round(d[:, 1] / ly)
            d[:, 0] -= ny * tilt
            d[:, 1] -= ny * ly
            d[:, 0] -= np.round(d[:, 0] / lx) * lx
        self.pos = self.pos + d  # NaN once a cell is gone
        self.last = cur
        return self.pos


@dataclass(frozen=True, eq=False)
class Tracks:
    """Unwrapped centroids of tracked cells over the frames of a run.

    Attributes
    ----------
    times : ndarray (n_frames,)
        Time of each frame [time units].
    ids : ndarray (n_cells,) of uint64
        Stable ids of the tracked cells (the cells of the first frame, unless chosen).
    positions : ndarray (n_frames, n_cells, 2)
        ``positions[f, k]``: unwrapped centroid of cell ``ids[k]`` in frame ``f`` [length];
        NaN from the frame on which the cell is gone. ``positions[0]`` are the first frame's
        centroids (in the box if periodic).
    """

    times: np.ndarray
    ids: np.ndarray
    positions: np.ndarray = field(repr=False)

    def displacements(self) -> np.ndarray:
        """``positions − positions[0]``, shape ``(n_frames, n_cells, 2)`` [length]."""
        return self.positions - self.positions[:1]

    def to_dataframe(self) -> Any:
        """Long table with columns ``frame, time, id, x, y`` (one row per frame and cell);
        needs pandas (``pip install "activevertex[dataframe]"``)."""
        from activevertex.tissue import _need_pandas

        pd = _need_pandas("Tracks.to_dataframe")
        nf, nc = self.positions.shape[:2]
        return pd.DataFrame({"frame": np.repeat(np.arange(nf), nc), "time": np.repeat(self.times, nc),
                             "id": np.tile(self.ids, nf), "x": self.positions[:, :, 0].ravel(),
                             "y": self.positions[:, :, 1].ravel()})


def track_centroids(frames: Iterable[Tissue], times: Any = None, ids: Any = None) -> Tracks:
    """Track cells by stable id through a sequence of tissues (see :class:`CentroidTracker`).

    Parameters
    ----------
    frames : iterable of Tissue
        Successive records of one run, close enough that no cell moves half a box between two.
    times : array_like, optional
        Time of each frame (default ``0, 1, 2, …``) [time units].
    ids : array_like of int, optional
        Stable ids to track (default: the first frame's cells).

    Returns
    -------
    Tracks
    """
    it = iter(frames)
    first = next(it, None)
    if first is None:
        raise ValueError("frames is empty; tracking needs at least one frame")
    tracker = CentroidTracker(first, ids)
    pos = [tracker.pos.copy()]
    for t in it:
        pos.append(tracker.update(t).copy())
    tt = np.arange(len(pos), dtype=np.float64) if times is None else np.asarray(times, dtype=np.float64)
    if tt.shape != (len(pos),):
        raise ValueError(f"times has shape {tt.shape}; it needs one time per frame ({len(pos)},)")
    return Tracks(tt, tracker.ids.copy(), np.array(pos))


def read_tracks(path: str | os.PathLike[str], ids: Any = None) -> Tracks:
    """Tracked, unwrapped cell centroids from a trajectory file (``activevertex.io``).

    Parameters
    ----------
    path : path-like
        A trajectory written by :class:`activevertex.io.TrajectoryWriter`.
    ids : array_like of int, optional
        Stable ids to track (default: the cells of the first frame).

    Returns
    -------
    Tracks
        ``positions[f, k]`` is the centroid of cell ``ids[k]`` at ``times[f]``, unwrapped.

    Raises
    ------
    activevertex.io.FileFormatError
        If the file is not a readable trajectory.

    Examples
    --------
    >>> from activevertex import analysis
    >>> tr = read_tracks("run.h5")                                         # doctest: +SKIP
    >>> q = analysis.overlap_function(tr.positions, a=0.5)                 # doctest: +SKIP
    """
    from activevertex import io

    traj = io.read_trajectory(path)
    if len(traj) == 0:
        raise io.FileFormatError(f"{path}: the trajectory has no frames to track")
    return track_centroids(traj.frames, traj.times, ids)

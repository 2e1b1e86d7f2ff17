r"""Files: HDF5 trajectories and checkpoints, VTK frames and time series for ParaView, movies.

Tracked (unwrapped) cell centroids by cell id from a trajectory file: :func:`read_tracks`
(from :mod:`activevertex.tracking`).

Every file is written to a temporary file in the same directory, flushed to disk and moved
into place with ``os.replace``, so a reader sees either the previous complete file or the new
complete one, never a half-written one; files get the mode the user's umask gives (as any file
``open()`` creates). Reading a file that is not ours, truncated or corrupt raises
:class:`FileFormatError` (a ``ValueError``) naming the file and what is wrong.

Trajectory schema (``format = "activevertex.trajectory"``, ``schema_version = 1``)
----------------------------------------------------------------------------------
Root attributes:

===================  ============================================================================
``format``           ``"activevertex.trajectory"``
``schema_version``   integer; readers refuse newer versions
``package_version``  ``activevertex.__version__`` of the writer
``created``          ISO 8601 UTC time the file was started
``simulation``       JSON: ``seed, dt, integrator, frame, t1_length, t1_reset_factor, t2_area``
                     (``null`` if only Tissues were written); ``seed``, ``dt`` and ``integrator``
                     are also plain attributes
``model``            JSON: ``lam, A0, beta, gamma, eta, boundary_tension`` (or ``null``)
``motility``         JSON: ``{"type": "Uniform" | "ExponentialGradient" | "Hotspots" | "PerCell", ...}``
``metadata``         JSON: the writer's ``metadata`` argument
``counter_names``    JSON list: the columns of ``frames/counters``
``sha256``           checksum of the other attributes (datasets carry Fletcher-32 chunk checksums)
===================  ============================================================================

Frames have different numbers of vertices and cells (T1s do not change them, but corner
merges, T2s and detachments do), so each per-vertex and per-cell quantity is **one
extendable dataset concatenated over frames**, sliced by per-frame start indices. Against
one group per frame this keeps the file at a fixed, small number of chunked, compressed
datasets however many frames it holds (HDF5 groups cost metadata and make opening slow at
10⁴ frames), and a frame is read with one contiguous slice per dataset.

==========================  ============  =============================================================
``frames/time``             (F,) f8       simulated time (time units)
``frames/step``             (F,) i8       step (−1: unknown)
``frames/box``              (F, 3) f8     ``(Lx, Ly, tilt)``; NaN row for a free tissue
``frames/counters``         (F, K) u8     event counters (columns ``counter_names``; 2⁶⁴−1: unknown, left out on reading)
``frames/vertex_start``     (F+1,) i8     frame f's vertices are rows ``vertex_start[f]:vertex_start[f+1]``
``frames/cell_start``       (F+1,) i8     same for cells
``frames/index_start``      (F+1,) i8     same for ``cells/indices``
``vertices/position``       (ΣNv, 2) f8   positions (bitwise as in the simulation)
``vertices/id``             (ΣNv,) u8     stable vertex ids
``cells/id``                (ΣNc,) u8     stable cell ids
``cells/size``              (ΣNc,) i4     ring lengths: CSR ``offsets = [0, cumsum(size)]`` per frame
``cells/indices``           (ΣI,) i4      CSR indices: counter-clockwise rings, frame-local vertex rows
``cells/data/<name>``       (ΣNc,) f8     optional per-cell values (``motility`` for Simulations)
==========================  ============  =============================================================

Checkpoint schema (``format = "activevertex.checkpoint"``, ``schema_version = 1``)
----------------------------------------------------------------------------------
Root attributes ``format, schema_version, package_version, created``, and JSON attributes
``config`` (as in ``Simulation.state()``), ``model``, ``motility``, ``counters``,
``body_force`` and ``extra``; integer attributes ``step`` and ``next_vertex_id``; ``sha256``, a
checksum over every other attribute and dataset (checked on reading). Groups
``initial`` and ``tissue`` (the tissue at construction, needed for the material-frame motility
of each cell, and now) each hold ``vertices`` (Nv, 2) f8, ``vertex_ids`` u8, ``cell_ids`` u8,
``offsets`` and ``indices`` i8 (CSR rings), a JSON attribute ``box`` and an integer attribute
``next_vertex_id`` (the tissue's counter of new vertex ids; absent in older files, which then
take the largest id + 1, and the root attribute for the resumed run). Datasets ``clamped``
(u8 ids) and, if set, ``external_forces/ids`` and ``external_forces/forces``.
"""

from activevertex.io._common import (
    CHECKPOINT_FORMAT,
    SCHEMA_VERSION,
    TRAJECTORY_FORMAT,
    FileFormatError,
)
from activevertex.io.checkpoint import load_checkpoint, read_checkpoint, run_with_checkpoints, save_checkpoint
from activevertex.io.describe import motility_from_json, motility_to_json
from activevertex.io.export import to_vtk, to_vtk_series, write_movie
from activevertex.io.trajectory import Trajectory, TrajectoryWriter, read_trajectory
from activevertex.tracking import read_tracks

__all__ = [
    "CHECKPOINT_FORMAT",
    "SCHEMA_VERSION",
    "TRAJECTORY_FORMAT",
    "FileFormatError",
    "Trajectory",
    "TrajectoryWriter",
    "load_checkpoint",
    "motility_from_json",
    "motility_to_json",
    "read_checkpoint",
    "read_tracks",
    "read_trajectory",
    "run_with_checkpoints",
    "save_checkpoint",
    "to_vtk",
    "to_vtk_series",
    "write_movie",
]

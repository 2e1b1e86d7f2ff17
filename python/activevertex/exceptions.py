"""Exceptions raised by activevertex.

Bad arguments raise the built-in :class:`ValueError` (or :class:`TypeError`) with the
argument's name and the fix. Failures of a run raise subclasses of
:class:`ActiveVertexError`:

- :class:`SimulationDivergedError` — a position became non-finite or a cell inverted; the
  message names the step, the time and the cell or vertex (stable id). The simulation keeps
  the state of the last valid step and everything recorded so far.
- :class:`InvalidMeshError` — a mesh invariant is violated (from ``Tissue.validate``).
"""

from activevertex._core import ActiveVertexError, InvalidMeshError, SimulationDivergedError

__all__ = ["ActiveVertexError", "InvalidMeshError", "SimulationDivergedError"]

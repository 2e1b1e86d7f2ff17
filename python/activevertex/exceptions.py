"""Exceptions raised by activevertex.

Bad arguments raise the built-in :class:`ValueError` (or :class:`TypeError`) with the
argument's name and the fix. Failures of a run raise subclasses of
:class:`ActiveVertexError`:

- :class:`SimulationDivergedError` — a position became non-finite or a cell inverted; the
  message names the step, the time and the cell or vertex (stable id), and the exception's
  attributes ``step`` (int), ``time`` (float) and ``cell`` (the cell's stable id, or ``None``
  when the cause names no cell) give them as values. The simulation keeps the state of the
  last valid step and everything recorded so far.
- :class:`InvalidMeshError` — a mesh invariant is violated (from ``Tissue.validate``).

Warnings:

- :class:`StepSizeWarning` — a run's time step is too large for the tissue: more than 1 % of
  its steps needed a rejected move or a sub-step. The results stay valid (each such step is
  retaken in smaller parts), but the run is slower than at a smaller ``dt``, and it is no
  longer a run at the ``dt`` asked for. Issued once per :class:`~activevertex.Simulation`.
"""

from activevertex._core import ActiveVertexError, InvalidMeshError, SimulationDivergedError

__all__ = ["ActiveVertexError", "InvalidMeshError", "SimulationDivergedError", "StepSizeWarning"]


class StepSizeWarning(RuntimeWarning):
    """More than 1 % of a run's steps needed a rejected move or a sub-step: ``dt`` is too large
    for this tissue. The message names ``dt`` and what to do (a smaller ``dt``, or
    ``integrator="implicit"``)."""

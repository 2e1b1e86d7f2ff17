"""How protocol runs meet a divergence, and the layer their members run on.

Divergence policies
-------------------
Every protocol declares one (``policy=`` of :func:`activevertex.protocols.protocol`), with
``retries`` as its failure budget:

``"rewind"`` (:class:`RecordedRun`: explants, periodic bulk, limb bud)
    back to the last recorded frame with a fresh noise stream, at most ``retries`` times; then
    the run stops for good and keeps what it recorded. Described below.
``"rerun"`` (:func:`rerun`: shear protocols)
    the member starts again from its prepared tissue with a fresh seed
    (:func:`~activevertex.protocols._base.derive_seed` of ``(seed, 7919, failures)``), at most
    ``retries`` times; then the error propagates. A shear record is one response curve, so a
    part of it cannot be kept.
``"stop"`` (pulsed forcing, bulk rotation)
    the run stops at the divergence and keeps its record up to the last cycle end; the
    result's ``messages`` say which run stopped and why. Every cycle end is an amplitude, so
    a shortened run still gives its early cycles.

Members run on :func:`run_members` (in order in this process, or on worker processes with
``workers > 1``: the results do not depend on it, each member seeds its own simulations).

Rewinds
-------

Protocols advance a simulation in Python-side chunks (one chunk per recorded frame; the
steps of a chunk run in Rust). The engine stops with :class:`SimulationDivergedError` when an
edge folds over and no T1 can resolve it, keeping the last valid state. That state can stay
stuck (it is flagged again whatever the noise), so :class:`RecordedRun` instead **rewinds to
the last recorded frame** and continues from it with a fresh noise stream (seed derived from
the run's seed and the rewind number, so a rerun is identical). The discarded chunk's frames
and events are dropped; every rewind is counted and its time and message are kept. After
``retries`` rewinds the run stops for good and keeps what was recorded (``stopped_at``).

A rewind conditions the trajectory on not folding in that chunk; with rewinds rarer than one
per few hundred recorded frames this is a negligible bias, and the count is reported with
every result so that it can be judged. ``retries=0`` gives the strict behaviour (stop at
the first fold).

Motility stays attached to cells across a rewind (material frame): the new simulation gets a
``PerCell`` field with each surviving cell's original value.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activevertex._tasks import map_tasks
from activevertex.exceptions import SimulationDivergedError
from activevertex.model import Model
from activevertex.motility import PerCell
from activevertex.protocols._base import derive_seed, rewind_seed
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue


@dataclass
class RunLog:
    """What happened to one run: rewinds, where it stopped, cells lost."""

    seed: int
    motility: float | str
    rewinds: int = 0
    rewind_times: list[float] = field(default_factory=list)
    stopped_at: float | None = None
    message: str | None = None
    t1: int = 0
    t2: int = 0
    n_cells_initial: int = 0
    n_cells_final: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready copy."""
        return {
            "seed": self.seed,
            "motility": self.motility,
            "rewinds": self.rewinds,
            "rewind_times": [round(t, 6) for t in self.rewind_times],
            "stopped_at": self.stopped_at,
            "message": self.message,
            "t1": self.t1,
            "t2": self.t2,
            "n_cells_initial": self.n_cells_initial,
            "n_cells_final": self.n_cells_final,
        }


class RecordedRun:
    """A :class:`Simulation` advanced frame by frame, with rewind-on-fold (see module doc).

    Parameters
    ----------
    tissue, model, motility, seed
        As for :class:`Simulation`.
    retries : int
        Rewinds allowed before the run stops for good.
    label : float or str
        Motility label for the log.
    **sim_kwargs
        Passed to :class:`Simulation` (dt, t1_length, t2_area, threads, frame, ...).
    """

    def __init__(
        self,
        tissue: Tissue,
        model: Model,
        motility: Any,
        seed: int,
        *,
        retries: int = 20,
        label: float | str = "",
        **sim_kwargs: Any,
    ) -> None:
        self.model = model
        self.seed = int(seed)
        self.retries = int(retries)
        self.kwargs = sim_kwargs
        self.sim = Simulation(tissue, model, motility=motility, seed=self.seed, **sim_kwargs)
        self.field = motility
        self.dt = self.sim.dt
        self.cell_motility = {int(i): float(m) for i, m in zip(tissue.cell_ids, self.sim.cell_motilities())}
        self.log = RunLog(
            seed=self.seed, motility=label, n_cells_initial=tissue.n_cells, n_cells_final=tissue.n_cells
        )
        self._frame = (tissue, 0, 0, 0)  # tissue, step offset, t1 offset, t2 offset
        self._offset = (0, 0, 0)
        self.stopped = False

    # ---- state ------------------------------------------------------------------------------
    @property
    def step(self) -> int:
        """Steps since the start (across rewinds)."""
        return self._offset[0] + self.sim.step

    @property
    def time(self) -> float:
        """Time since the start."""
        return self.step * self.dt

    @property
    def t1_count(self) -> int:
        """T1 transitions kept (discarded chunks excluded)."""
        return self._offset[1] + self.sim.t1_count

    @property
    def t2_count(self) -> int:
        """T2 transitions kept."""
        return self._offset[2] + self.sim.t2_count

    @property
    def tissue(self) -> Tissue:
        """Current snapshot."""
        return self.sim.tissue

    def motilities_of(self, tissue: Tissue) -> np.ndarray:
        """Original motility of each cell of ``tissue`` (material frame)."""
        return np.array([self.cell_motility[int(i)] for i in tissue.cell_ids])

    # ---- running ----------------------------------------------------------------------------
    def advance(self, steps: int) -> np.ndarray | None:
        """Run ``steps`` steps; return the T1 event times of the chunk, or ``None`` if the run
        has stopped for good (it then keeps its last recorded frame)."""
        if self.stopped:
            return None
        while True:
            try:
                self.sim.run_steps(int(steps))
            except SimulationDivergedError as err:
                self.sim.take_events()
                if self.log.rewinds >= self.retries:
                    self.stopped = True
                    self.log.stopped_at = self._frame[1] * self.dt
                    self.log.message = str(err)
                    self._restore(self.seed)  # back to the last recorded frame
                    return None
                self.log.rewinds += 1
                self.log.rewind_times.append(self._frame[1] * self.dt)
                self.log.message = str(err)
                self._restore(rewind_seed(self.seed, self.log.rewinds))
                continue
            ev = self.sim.take_events()
            t1 = ev[ev[:, 0] == 1] if len(ev) else ev
            times = (self._offset[0] + t1[:, 1].astype(np.int64) + 1) * self.dt if len(t1) else np.empty(0)
            tissue = self.sim.tissue
            self._frame = (tissue, self.step, self.t1_count, self.t2_count)
            self.log.t1, self.log.t2, self.log.n_cells_final = self.t1_count, self.t2_count, tissue.n_cells
            return times

    def _restore(self, seed: int) -> None:
        tissue, step, t1, t2 = self._frame
        if self.kwargs.get("frame", "material") == "material":
            field_: Any = PerCell({int(i): self.cell_motility[int(i)] for i in tissue.cell_ids})
        else:  # lab frame: the field stays in space
            field_ = self.field
        self.sim = Simulation(tissue, self.model, motility=field_, seed=seed, **self.kwargs)
        self._offset = (step, t1, t2)


POLICIES = ("rewind", "rerun", "stop")

#: Run members: ``run_members(fn, tasks, workers, desc)`` is ``[fn(**t) for t in tasks]``, in
#: order, on ``workers`` processes if ``workers > 1`` (:func:`activevertex._tasks.map_tasks`).
run_members = map_tasks


def rerun(fn: Callable[[int], Any], seed: int, retries: int) -> tuple[Any, int]:
    """The ``"rerun"`` policy: ``fn(seed)``; on divergence ``fn`` again with a fresh seed, at
    most ``retries`` times (then the error propagates). Returns (result, failures)."""
    failures = 0
    while True:
        try:
            return fn(derive_seed(seed, 7919, failures) if failures else seed), failures
        except SimulationDivergedError:
            failures += 1
            if failures > retries:
                raise

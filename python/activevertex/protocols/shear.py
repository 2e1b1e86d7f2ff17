"""The shear apparatus (Lees–Edwards box or clamped layers), the prepared tissues and the
sampling schedule of the shear protocols (:mod:`activevertex.protocols.rheology`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from activevertex.model import Model
from activevertex.protocols._base import STEP, derive_seed
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue

__all__ = ["GEOMETRIES", "ShearApparatus", "prepare_tissue"]


GEOMETRIES = ("lees_edwards", "clamped")


def _motilities(motility: Any) -> np.ndarray:
    m = np.atleast_1d(np.asarray(motility, dtype=float))
    if m.ndim != 1 or m.size == 0 or not np.all(np.isfinite(m)) or np.any(m < 0):
        raise ValueError(f"motility must be a number >= 0 or a non-empty sequence of them, got {motility!r}")
    if np.unique(m).size != m.size:
        raise ValueError("motility: values must be distinct")
    return m


def _members(members: Any, n: int) -> list[int]:
    if isinstance(members, (int, np.integer)) and not isinstance(members, bool):
        out = [int(members)] * n
    else:
        out = [int(x) for x in members]
        if len(out) != n:
            raise ValueError(f"members: give one integer or one per motility ({n}), got {len(out)}")
    if any(x < 1 for x in out):
        raise ValueError(f"members must be >= 1, got {members!r}")
    return out


def _steps(duration: float, dt: float) -> int:
    return max(1, round(duration / dt))


def prepare_tissue(geometry: str = "lees_edwards", n_cells: int = 100, *, aspect: float | None = None,
                   model: Model | None = None, seed: int = 0, relax_time: float = 100.0, dt: float = STEP["shear"],
                   t1_length: float = 0.04, threads: int | None = 1) -> Tissue:
    """A disordered tissue relaxed at zero motility, ready for a shear protocol.

    A Lloyd-relaxed Voronoi tissue (periodic for ``"lees_edwards"``, a free rectangle for
    ``"clamped"``) is relaxed deterministically (M = 0, T1 on) for ``relax_time``. Default
    aspect: 1 (periodic) or 2 (clamped: a wide rectangle, so that the bulk is far from the
    free left and right edges, where the shear traction must vanish).
    """
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    model = Model() if model is None else model
    if aspect is None:
        aspect = 1.0 if geometry == "lees_edwards" else 2.0
    t = Tissue.voronoi(n_cells, aspect=aspect, periodic=geometry == "lees_edwards", seed=int(seed))
    if relax_time > 0:
        sim = Simulation(t, model, dt=dt, motility=0.0, seed=derive_seed(seed, 1), t1_length=t1_length, threads=threads)
        sim.run(_steps(relax_time, dt) * dt)
        t = sim.tissue
    return t


class ShearApparatus:
    """The shear apparatus of a geometry: how the strain is applied (Lees–Edwards box or
    clamped layers) and which stress is measured (the virial, or the bulk cells' mean)."""

    def __init__(self, tissue: Tissue, geometry: str, model: Model, clamp_depth: float, bulk_fraction: float):
        self.geometry = geometry
        self.model = model
        if geometry == "lees_edwards":
            if not tissue.periodic:
                raise ValueError("geometry 'lees_edwards' needs a periodic tissue (Tissue.voronoi(..., periodic=True))")
            self.box0 = tissue.box
            self.clamped: np.ndarray = np.empty(0, dtype=np.int64)
            self.bulk_ids = None
            self.y_mid = 0.0
            return
        if tissue.periodic:
            raise ValueError("geometry 'clamped' needs a free tissue (Tissue.voronoi(..., periodic=False))")
        c = tissue.centroids()
        y0, y1 = c[:, 1].min(), c[:, 1].max()
        x0, x1 = c[:, 0].min(), c[:, 0].max()
        if y1 - y0 < 2 * clamp_depth + 2.0:
            raise ValueError(f"clamp_depth {clamp_depth} leaves no bulk in a tissue {y1 - y0:.3g} tall; use a taller "
                             "tissue (more cells or a smaller aspect) or a smaller clamp_depth")
        top = c[:, 1] >= y1 - clamp_depth
        bottom = c[:, 1] <= y0 + clamp_depth
        cells = tissue.cells
        vid = tissue.vertex_ids
        self.clamped = np.unique(np.concatenate([vid[cells[i]] for i in np.flatnonzero(top | bottom)]))
        inner_lo, inner_hi = y0 + clamp_depth, y1 - clamp_depth
        self.y_mid = 0.5 * (inner_lo + inner_hi)
        x_mid = 0.5 * (x0 + x1)
        half_h = 0.5 * bulk_fraction * (inner_hi - inner_lo)
        half_w = 0.5 * bulk_fraction * (x1 - x0)
        bulk = (np.abs(c[:, 1] - self.y_mid) <= half_h) & (np.abs(c[:, 0] - x_mid) <= half_w)
        if bulk.sum() < 3:
            raise ValueError(f"bulk_fraction {bulk_fraction} selects {int(bulk.sum())} bulk cells; need at least 3 "
                             "(use a bigger tissue or a larger bulk_fraction)")
        self.bulk_ids = {int(i) for i in tissue.cell_ids[bulk]}

    @property
    def n_bulk(self) -> int:
        return -1 if self.bulk_ids is None else len(self.bulk_ids)

    def simulation(self, tissue: Tissue, motility: float, seed: int, dt: float, t1_length: float,
                   threads: int | None) -> Simulation:
        sim = Simulation(tissue, self.model, dt=dt, motility=motility, seed=seed, t1_length=t1_length,
                         threads=threads)
        if self.clamped.size:
            sim.clamp(self.clamped)
        return sim

    def aged(self, tissue: Tissue, motility: float, noise_seed: int, age_time: float, dt: float,
             t1_length: float, threads: int | None) -> Tissue:
        """``tissue`` after ``age_time`` at ``motility`` (unchanged if either is 0), seeded by
        ``noise_seed``: the state a protocol starts its strain from."""
        if age_time <= 0 or motility <= 0:
            return tissue
        pre = self.simulation(tissue, motility, derive_seed(noise_seed, 2), dt, t1_length, threads)
        pre.run(_steps(age_time, dt) * dt)
        return pre.tissue

    @property
    def mode(self) -> str:
        """The :meth:`Simulation.set_shear` mode of this geometry."""
        return "box" if self.geometry == "lees_edwards" else "clamped"

    def impose_step(self, sim: Simulation, strain: float) -> int:
        """Impose a step strain ``strain`` from now on (held by the engine every step).

        Returns the step at which the tissue is at the strained state (the record's t = 0):
        box mode applies the whole strain affinely in the first move (step 1); clamped mode
        deforms every vertex affinely now (step 0) and holds the clamped layers at it."""
        sim.set_shear(self.mode, base=float(strain), y0=self.y_mid)
        if self.geometry == "lees_edwards":
            return sim.step + 1
        v = sim.tissue.vertices
        v[:, 0] += strain * (v[:, 1] - self.y_mid)
        sim.set_positions(v)
        return sim.step

    def impose_oscillation(self, sim: Simulation, amplitude: float, omega: float) -> None:
        """Impose ε(t) = amplitude · sin(ω (t − now)) from now on (evaluated every step)."""
        sim.set_shear(self.mode, amplitude=float(amplitude), omega=float(omega), t0=sim.time, y0=self.y_mid)

    def stress(self, sim: Simulation) -> float:
        t = sim.tissue
        if self.bulk_ids is None:
            return float(self.model.stress(t)[0, 1])
        ids = t.cell_ids
        sel = np.fromiter((int(i) in self.bulk_ids for i in ids), dtype=bool, count=len(ids))
        a = t.areas()[sel]
        s = self.model.cell_stresses(t)[sel, 0, 1]
        return float(np.sum(a * s) / np.sum(a))


@dataclass(frozen=True)
class _Schedule:
    """Sampling of one frequency: ``samples`` stress samples per period, ``sample_steps``
    steps apart (a whole number of steps per period, so the analysed window is whole periods
    of samples)."""

    omega: float          # realised angular frequency 2π/(samples·sample_steps·dt)
    samples: int          # samples per period
    sample_steps: int
    transient_samples: int
    periods: int


def _schedule(omega: float, dt: float, periods: int, transient: float | None, sample_every: float,
              min_samples: int, window: float | None = None) -> _Schedule:
    period = 2.0 * math.pi / omega
    if window is not None:
        periods = max(periods, math.floor(window / period + 0.5))
    n = max(min_samples, math.ceil(period / sample_every))
    k = max(1, round(period / n / dt))
    n = max(min_samples, round(period / (k * dt)))
    w = 2.0 * math.pi / (n * k * dt)
    tr = period if transient is None else transient
    return _Schedule(omega=w, samples=n, sample_steps=k, transient_samples=math.ceil(tr / (k * dt) - 1e-9),
                     periods=periods)


def _oscillate(rig: ShearApparatus, sim: Simulation, eps0: float, sch: _Schedule) -> tuple[np.ndarray, np.ndarray]:
    """Impose ε0 sin(ω t) (in the engine, every step) and sample the stress every
    ``sample_steps`` steps from t = 0 (the moment the shear is set) on; returns (times, stress)."""
    total = sch.transient_samples + sch.samples * sch.periods
    rig.impose_oscillation(sim, eps0, sch.omega)
    times = np.arange(total + 1) * (sch.sample_steps * sim.dt)
    stress = np.empty(total + 1)
    stress[0] = rig.stress(sim)
    for k in range(1, total + 1):
        sim.run_steps(sch.sample_steps)
        stress[k] = rig.stress(sim)
    return times, stress

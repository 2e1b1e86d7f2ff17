r"""Pulsed, spatially sinusoidal forcing (the study's Fig. 3c,d) and the bulk rotation it drives.

The body force on every vertex is

.. math:: \mathbf f(\mathbf r, t) = f_0 \sin(k_0 y)\,\Theta(t)\,\hat{\mathbf x},

with :math:`\Theta` on for :math:`\tau_{on}`, then off for :math:`\tau_{off}`, repeated for
``cycles`` cycles (:meth:`activevertex.Simulation.set_body_force`, evaluated in Rust every
step). The response is the displacement field of the cells, tracked by stable id from the
state when the forcing starts, and its Fourier amplitude at :math:`k_0`
(:func:`activevertex.analysis.fourier_amplitude`): :math:`\hat u_n` at the end of the n-th cycle.
After the last cycle the force stays off for ``recovery_time`` and the amplitude left then is the
**permanent** (imprinted) deformation: what an elastic tissue gives back and a fluid keeps.

Geometry: a periodic box, tall along y (``aspect`` = Lx/Ly), so that :math:`k_0 = 2\pi m/L_y`
is exactly periodic for the wavelengths :math:`L_y/m` (``modes``; the study's "long" is
:math:`L_y/4`, its "short" :math:`L_y/16`), there is no free boundary whose line tension would
restore a deformed edge, and an unforced explant does not round up under the measurement.
A free tissue cannot be avoided for the study's other observation, the bulk rotation that
the asymmetric force drives at low motility: :func:`bulk_rotation` runs that on a free
rectangle and reports the rigid rotation angle (Kabsch) at each cycle end.

Each motility and member also gets a **control** run without force (same prepared tissue,
same noise seed). Its amplitude at every :math:`k_0` is the noise floor of the estimator, and
its cell tracks give the overlap function and :math:`\tau_\alpha` for exactly the mechanics
being forced.

Choices (timescales as the study asks, :math:`\tau_{on} < \tau_V \ll \tau_\alpha`,
:math:`\tau_{off} \lesssim \tau_s`): :math:`\tau_{on} = 2`, :math:`\tau_{off} = 8`, against
:math:`\tau_V \approx 20–70` and :math:`\tau_s \approx 7–140` of the rheology protocols at the same
mechanics (the default :class:`activevertex.Model`, :math:`p_0 = 3.7`) and motilities
(0.001–0.01, solid to fluid); :math:`f_0 = 0.05` moves a free vertex by :math:`f_0\tau_{on}/\eta = 0.1`
per pulse, a sixth of an edge (below the T1 length scale of a single pulse).

Theory with substrate friction: in the vertex model every vertex also has the friction η
against the substrate, which the study's continuum model lacks; with it the drift per cycle
is :math:`\delta = n_v f_0\tau_{on}/(n_v\eta + \eta_s k_0^2)` (:math:`n_v` vertices per unit area,
:math:`\eta_s` the shear viscosity; :func:`activevertex.theory.drift_with_friction` with
:math:`\zeta = n_v\eta`, :math:`\eta_1 = 2\eta_s`). :class:`PulsedForcing` fits :math:`\eta_s` per
motility to the measured :math:`\hat u_n(k_0)` at the end of the forcing (one parameter, the
elastic part neglected) and, if an independent viscosity is given (``viscosity``, e.g.
:math:`\int_0^\infty G(t)\,dt` from the stress relaxation), predicts :math:`n\delta` from it
with no fitted parameter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from activevertex import analysis, plot, theory
from activevertex._checks import integer, positive
from activevertex._json import jsonable
from activevertex._tasks import map_tasks
from activevertex.analysis.stats import fit_line, mean_err, power_law_fit
from activevertex.exceptions import SimulationDivergedError
from activevertex.model import Model
from activevertex.protocols._base import STEP, Result, old_keywords
from activevertex.protocols._registry import protocol
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue
from activevertex.tracking import CentroidTracker

__all__ = ["F0", "PULSED_SETTINGS", "TAU_OFF", "TAU_ON", "BulkRotation", "PulsedForcing", "bulk_rotation",
           "pulsed_forcing", "pulsed_tissue"]

TAU_ON, TAU_OFF, F0 = 2.0, 8.0, 0.05  # pulse, pause, force per vertex (module docstring)
PULSED_SETTINGS: dict[str, dict[str, Any]] = {
    "quick": {"n_cells": 256, "aspect": 0.25, "motility": (0.001, 0.003, 0.01), "modes": (2, 4, 8, 16),
              "cycles": 10, "recovery_time": 100.0, "members": 1, "age_time": 20.0},
    "paper": {"n_cells": 1024, "aspect": 0.25, "motility": (0.001, 0.002, 0.003, 0.005, 0.01),
              "modes": (2, 4, 8, 16), "cycles": 30, "recovery_time": 200.0, "members": 2, "age_time": 50.0},
}


def pulsed_tissue(n_cells: int, aspect: float, seed: int = 0) -> Tissue:
    """A periodic Voronoi tissue (two Lloyd relaxations) of ``n_cells`` cells, ``Lx/Ly = aspect``."""
    return Tissue.voronoi(int(n_cells), aspect=float(aspect), periodic=True, seed=int(seed), relax=2)


# ------------------------------------------------------------------------------------------
# one run (module level: it runs in worker processes)
# ------------------------------------------------------------------------------------------


class _Tracker(CentroidTracker):
    """Unwrapped cell centres by stable id (:class:`CentroidTracker`) and their Fourier modes."""

    def amplitudes(self, k0: np.ndarray, remove_rotation: bool = False) -> tuple[np.ndarray, float]:
        disp = self.pos - self.ref
        fits = [analysis.fourier_amplitude(self.ref, disp, k, remove_rotation=remove_rotation) for k in k0]
        return np.array([f.modulus for f in fits]), (fits[0].rotation if fits else 0.0)


def _run_one(tissue: Tissue, model: Model, motility: float, seed: int, k0: float | None, k_all: Sequence[float],
             f0: float, tau_on: float, tau_off: float, cycles: int, recovery_time: float, age_time: float,
             interval: float, dt: float, t1_length: float, threads: int | None,
             free: bool = False) -> dict[str, Any]:
    """Age, then force (``k0``) or not (``None``); records at every cycle end (and, for the
    control, cell tracks every ``interval``)."""
    kw: dict[str, Any] = {"dt": dt, "t1_length": t1_length, "threads": threads}
    age = Simulation(tissue, model, motility=motility, seed=seed, **kw)
    age.run(age_time)
    base = age.tissue
    sim = Simulation(base, model, motility=motility, seed=seed + 1, **kw)
    if k0 is not None:
        y_min = float(base.vertices[:, 1].min()) if free else 0.0
        sim.set_body_force(f0, k0, phase=-k0 * y_min, tau_on=tau_on, tau_off=tau_off)
    period = tau_on + tau_off
    n_forced, n_relax = int(cycles), int(round(recovery_time / period))
    per_record = max(1, int(round(period / interval)))
    sub = period / per_record
    control = k0 is None
    tracker = _Tracker(base)
    k_arr = np.asarray(k_all, dtype=float)
    amps = np.full((n_forced + n_relax + 1, k_arr.size), np.nan)
    amps[0] = 0.0
    rotation = np.full(n_forced + n_relax + 1, np.nan)
    rotation[0] = 0.0
    tracks = [tracker.pos.copy()]
    message = None
    try:
        for n in range(1, n_forced + n_relax + 1):
            if n == n_forced + 1:
                sim.set_body_force(None)
            for _ in range(per_record):
                sim.run(sub)
                pos = tracker.update(sim.tissue)
                if control:
                    tracks.append(pos.copy())
            amps[n], rotation[n] = tracker.amplitudes(k_arr, remove_rotation=free)
    except SimulationDivergedError as err:  # keep what was recorded; report it
        message = str(err)
    final = sim.tissue
    disp = tracker.pos - tracker.ref
    area = float(np.prod(base.box[:2])) if base.box is not None else float(base.areas().sum())
    out = {
        "amplitude": amps, "rotation": rotation, "t1": sim.t1_count, "t2": sim.t2_count, "message": message,
        "vertex_density": base.vertices.shape[0] / area, "area": area,
        "final": {"vertices": final.vertices, "cells": [r.tolist() for r in final.cells], "box": final.box,
                  "cell_ids": np.asarray(final.cell_ids)},
        "ref_ids": tracker.ids, "ref": tracker.ref, "displacement": disp,
    }
    if control:
        out["tracks"] = np.array(tracks)
        out["record_interval"] = sub
    return out


# ------------------------------------------------------------------------------------------
# result
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PulsedForcing(Result):
    r"""Result of :func:`pulsed_forcing`. Arrays are indexed ``[motility, mode, ...]``.

    Attributes
    ----------
    motility : (m,) ascending. modes : (k,) mode numbers, wavelength ``Ly/mode``. k0 : (k,).
    cycle_time : (n,) times of the records (cycle ends; the last ``relax`` ones with the force off).
    amplitude_cycles, amplitude_cycles_err : (m, k, n) :math:`|\hat u|` at every record [length].
    amplitude_end : (m, k) :math:`\hat u_n` at the end of the last forced cycle.
    amplitude, amplitude_err : (m, k) the permanent amplitude, after ``recovery_time`` unforced.
    control, control_err : (m, k) the control's amplitude at the same time (noise floor).
    tau_alpha : (m,) from the control runs (NaN: Q stays above 1/e over the record).
    viscosity_fit : (m,) :math:`\eta_s` of the friction theory fitted to ``amplitude_end`` over k0.
    fit_end : (m, k) :math:`n\delta(k_0; \eta_s^{fit})`.
    viscosity : (m,) the independent viscosity given (or NaN); predicted_end : (m, k) :math:`n\delta` from it.
    linear_fit : permanent amplitude vs motility at the long wavelength (``long_mode``).
    exponent, exponent_err : (m,) fitted α in :math:`\hat u \propto k_0^{-\alpha}` (permanent).
    exponent_end : (m,) the same at the end of the forcing.
    theory_exponent : α of the study's frictionless closed form (2).
    theory_exponent_friction : (m,) mean local α of the friction theory over the swept k0.
    """

    motility: np.ndarray
    modes: np.ndarray
    k0: np.ndarray
    box: tuple[float, float]
    cycle_time: np.ndarray
    n_forced: int
    amplitude_cycles: np.ndarray
    amplitude_cycles_err: np.ndarray
    amplitude_end: np.ndarray
    amplitude_end_err: np.ndarray
    amplitude: np.ndarray
    amplitude_err: np.ndarray
    control: np.ndarray
    control_err: np.ndarray
    tau_alpha: np.ndarray
    viscosity_fit: np.ndarray
    fit_end: np.ndarray
    viscosity: np.ndarray
    predicted_end: np.ndarray
    long_mode: int
    short_mode: int
    linear_fit: dict[str, float]
    linear_fit_end: dict[str, float]
    exponent: np.ndarray
    exponent_err: np.ndarray
    exponent_end: np.ndarray
    theory_exponent: float
    theory_exponent_friction: np.ndarray
    t1: np.ndarray
    params: dict[str, Any]
    snapshots: dict[str, Any] = field(repr=False)
    messages: list[str] = field(default_factory=list)

    @property
    def long_index(self) -> int:
        return int(np.flatnonzero(self.modes == self.long_mode)[0])

    @property
    def short_index(self) -> int:
        return int(np.flatnonzero(self.modes == self.short_mode)[0])

    def to_dict(self, snapshots: bool = False) -> dict[str, Any]:
        """JSON-ready fields (snapshots only if asked: they are large)."""
        d = super().to_dict()
        if snapshots:
            d["snapshots"] = jsonable(self.snapshots)
        return d

    def _derived(self) -> dict[str, Any]:
        return {"amplitude_vs_motility": self.amplitude[:, self.long_index],
                "amplitude_vs_motility_err": self.amplitude_err[:, self.long_index],
                "amplitude_vs_k0": self.amplitude[-1], "amplitude_vs_k0_err": self.amplitude_err[-1],
                "exponent_at_highest_motility": self.exponent[-1],
                "exponent_at_highest_motility_err": self.exponent_err[-1]}

    def plot(self, ax: Any = None, kind: str = "motility"):
        """One panel, returned as its Axes. ``kind``: "motility" (permanent û vs M, long
        wavelength, with the control and the linear fit), "k0" (û vs k0 per motility, log–log),
        "cycles" (û_n vs time, long and short). The final tissues: :meth:`plot_snapshots`."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(4.5, 3.5))
        colours = plt.get_cmap("viridis")(np.linspace(0.1, 0.85, self.motility.size))
        if kind == "motility":
            i = self.long_index
            ax.errorbar(self.motility, self.amplitude[:, i], self.amplitude_err[:, i], fmt="o-", color="C3",
                        label=f"permanent (after {self.params['recovery_time']:g} off)")
            ax.errorbar(self.motility, self.amplitude_end[:, i], self.amplitude_end_err[:, i], fmt="s--",
                        color="C1", ms=4, label=f"end of forcing (n={self.n_forced})")
            if np.isfinite(self.predicted_end[:, i]).any():
                ax.plot(self.motility, self.predicted_end[:, i], "k:", label=r"theory $n\delta(\eta_s)$, no fit")
            ax.errorbar(self.motility, self.control[:, i], self.control_err[:, i], fmt="x", color="0.5",
                        label="control (no force)")
            f = self.linear_fit
            if math.isfinite(f["slope"]):
                m = np.linspace(0, self.motility.max(), 20)
                ax.plot(m, f["intercept"] + f["slope"] * m, color="C3", lw=0.6,
                        label=f"linear fit, $R^2$={f['r2']:.2f}")
            ax.set_xlabel("motility M")
            ax.set_ylabel(rf"$|\hat u(k_0)|$, $\lambda = L_y/{self.long_mode}$")
            ax.legend(fontsize=6)
        elif kind == "k0":
            for j, c in enumerate(colours):
                ax.errorbar(self.k0, self.amplitude[j], self.amplitude_err[j], fmt="o-", color=c,
                            label=f"M={self.motility[j]:g}, α={self.exponent[j]:.2f}")
                ax.plot(self.k0, self.fit_end[j], ":", color=c, lw=0.8)
            ax.plot(self.k0, self.control[-1], "x", color="0.5", label="control (highest M)")
            k = np.array([self.k0.min(), self.k0.max()])
            ref = np.nanmax(self.amplitude[-1])
            ax.plot(k, ref * (k / k[0]) ** -2.0, "k--", lw=0.7, label=r"$k_0^{-2}$ (frictionless theory)")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(r"$k_0$")
            ax.set_ylabel(r"permanent $|\hat u|$")
            ax.set_title("dotted: friction theory fitted to the end of forcing", fontsize=7)
            ax.legend(fontsize=6)
        elif kind == "cycles":
            for j, c in enumerate(colours):
                for i, ls in ((self.long_index, "-"), (self.short_index, "--")):
                    ax.plot(self.cycle_time, self.amplitude_cycles[j, i], ls, color=c,
                            label=f"M={self.motility[j]:g}, " + (f"$L_y/{self.modes[i]}$"))
            ax.axvline(self.cycle_time[self.n_forced], color="k", lw=0.5)
            ax.set_xlabel("time")
            ax.set_ylabel(r"$|\hat u_n|$ at cycle ends")
            ax.legend(fontsize=6, ncol=2)
        else:
            raise ValueError(f"kind must be 'motility', 'k0' or 'cycles' (the tissues: plot_snapshots()), got {kind!r}")
        return ax

    def plot_snapshots(self, fig: Any = None):
        """The final tissues, one panel each, coloured by their cells' x-displacement since the
        forcing started (several panels: returned as the Figure; ``fig`` may be a subfigure)."""
        import matplotlib.pyplot as plt
        from matplotlib.colors import Normalize

        keys = sorted(self.snapshots)
        if fig is None:
            fig = plt.figure(figsize=(2 * max(1, len(keys)), 4))
        axes: Any = np.ravel(fig.subplots(1, len(keys))) if keys else []
        for ax, key in zip(axes, keys):
            s = self.snapshots[key]
            t = Tissue.from_arrays(np.asarray(s["vertices"]), s["cells"], box=tuple(s["box"]))
            lim = max(1e-9, float(np.nanmax(np.abs(s["ux"]))))
            plot.tissue(t, ax, color_by=np.asarray(s["ux"]), cmap="RdBu_r", norm=Normalize(-lim, lim),
                        colorbar=False, linewidth=0.15, box=False, clip_to_box=True)
            lx, ly, _ = s["box"]
            ax.set_xlim(0, lx)
            ax.set_ylim(0, ly)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(s["title"], fontsize=7)
        return fig


def _snapshot(run: dict[str, Any], title: str) -> dict[str, Any]:
    """Final tissue of a run with each cell's x-displacement since the forcing started."""
    ux = dict(zip(np.asarray(run["ref_ids"]).tolist(), run["displacement"][:, 0]))
    f = run["final"]
    return {"title": title, "vertices": f["vertices"], "cells": f["cells"], "box": f["box"],
            "ux": [ux.get(int(i), math.nan) for i in f["cell_ids"]]}


def _fit_viscosity(drift, u: np.ndarray) -> float:
    """η_s minimising the log misfit between ``drift(η_s)`` and the amplitudes ``u`` (NaN if < 2 usable)."""
    from scipy.optimize import minimize_scalar

    ok = np.isfinite(u) & (u > 0)
    if ok.sum() < 2:
        return math.nan
    res = minimize_scalar(lambda le: float(np.sum((np.log(drift(math.exp(le))[ok]) - np.log(u[ok])) ** 2)),
                          bounds=(math.log(1e-4), math.log(1e4)), method="bounded")
    return math.exp(res.x)


@protocol(figure="fig3", policy="stop")
def pulsed_forcing(scale: str = "quick", *, motility: Sequence[float] | None = None,
                   modes: Sequence[int] | None = None, n_cells: int | None = None, aspect: float | None = None,
                   cycles: int | None = None, recovery_time: float | None = None, members: int | None = None,
                   age_time: float | None = None, f0: float = F0, tau_on: float = TAU_ON, tau_off: float = TAU_OFF,
                   long_mode: int = 4, short_mode: int = 16, model: Model | None = None, dt: float = STEP["pulsed"],
                   t1_length: float = 0.04, interval: float = 1.0, viscosity: ArrayLike | None = None,
                   seed: int = 0, threads: int | None = 1, workers: int | None = None,
                   **deprecated: Any) -> PulsedForcing:
    r"""Pulsed sinusoidal forcing of a periodic tissue over motilities × wavelengths (Fig. 3c,d).

    For each motility and member: a prepared tissue (:func:`pulsed_tissue`, one per member) is
    aged at the motility for ``age_time``, then forced for ``cycles`` cycles
    :math:`(\tau_{on}, \tau_{off})` at each :math:`k_0 = 2\pi m / L_y` (``modes``) and left
    unforced for ``recovery_time``; plus one unforced control (module docstring). Defaults
    come from ``PULSED_SETTINGS[scale]``; keyword arguments override them.

    Parameters
    ----------
    scale : {"quick", "paper"}
    motility : sequence of float
        Motilities M (≥ 0; sorted ascending).
    modes : sequence of int
        Wavelengths :math:`L_y/m`; must contain ``long_mode`` and ``short_mode``.
    f0 : float
        Force per vertex (default 0.05).
    tau_on, tau_off : float
        Pulse and pause (default 2 and 8); ``interval`` must divide their sum.
    viscosity : sequence of float, optional
        An independent shear viscosity :math:`\eta_s` per motility (same order as the sorted
        motilities; NaN where unknown) for the parameter-free prediction ``predicted_end``.
    workers : int, optional
        Worker processes over the runs (results do not depend on it).
    """
    if deprecated:
        old = old_keywords(deprecated, {"relax_time": "recovery_time", "record_every": "interval"}, "pulsed_forcing")
        recovery_time = old.get("recovery_time", recovery_time)
        interval = old.get("interval", interval)
    if scale not in PULSED_SETTINGS:
        raise ValueError(f"scale must be one of {sorted(PULSED_SETTINGS)}, got {scale!r}")
    cfg = dict(PULSED_SETTINGS[scale])
    for k, v in dict(motility=motility, modes=modes, n_cells=n_cells, aspect=aspect, cycles=cycles,
                     recovery_time=recovery_time, members=members, age_time=age_time).items():
        if v is not None:
            cfg[k] = v
    mot = np.sort(np.asarray(cfg["motility"], dtype=float))
    if mot.ndim != 1 or mot.size < 1 or not np.all(np.isfinite(mot) & (mot >= 0)):
        raise ValueError(f"motility must be a non-empty sequence of non-negative numbers, got {cfg['motility']!r}")
    mode_arr = np.asarray(cfg["modes"])
    if mode_arr.ndim != 1 or mode_arr.size < 2 or mode_arr.dtype.kind not in "iu" or np.any(mode_arr < 1):
        raise ValueError(f"modes must be at least two positive integers (wavelength Ly/mode), got {cfg['modes']!r}")
    mode_arr = np.unique(mode_arr)
    for name, m in (("long_mode", long_mode), ("short_mode", short_mode)):
        if m not in mode_arr:
            raise ValueError(f"{name}={m} is not among modes {mode_arr.tolist()}; add it or choose another")
    n_members = integer("members", cfg["members"])
    n_cyc = integer("cycles", cfg["cycles"])
    f0 = float(f0)
    if not math.isfinite(f0) or f0 == 0:
        raise ValueError(f"f0 must be a non-zero finite force, got {f0!r}")
    tau_on, tau_off = positive("tau_on", tau_on), float(tau_off)
    if not (math.isfinite(tau_off) and tau_off >= 0):
        raise ValueError(f"tau_off must be >= 0, got {tau_off!r}")
    period = tau_on + tau_off
    interval = positive("interval", interval)
    if abs(period / interval - round(period / interval)) > 1e-9:
        raise ValueError(f"interval={interval} must divide the cycle tau_on + tau_off = {period}")
    recovery_time = float(cfg["recovery_time"])
    if not (math.isfinite(recovery_time) and recovery_time >= 0) or abs(recovery_time / period - round(recovery_time / period)) > 1e-9:
        raise ValueError(f"recovery_time must be a non-negative multiple of the cycle {period}, got {recovery_time!r}")
    model = Model() if model is None else model
    if viscosity is None:
        visc = np.full(mot.size, np.nan)
    else:
        visc = np.asarray(viscosity, dtype=float)
        if visc.shape != (mot.size,):
            raise ValueError(f"viscosity must have one value per motility ({mot.size}), got shape {visc.shape}")

    tissues = [pulsed_tissue(cfg["n_cells"], cfg["aspect"], seed=seed + 1000 * b) for b in range(n_members)]
    box = tissues[0].box
    assert box is not None  # pulsed tissues are periodic
    lx, ly = box[:2]
    k0 = 2 * np.pi * mode_arr / ly
    common = dict(model=model, f0=f0, tau_on=tau_on, tau_off=tau_off, cycles=n_cyc, recovery_time=recovery_time,
                  age_time=float(cfg["age_time"]), interval=interval, dt=dt, t1_length=t1_length, threads=threads, k_all=k0)
    tasks, index = [], []
    for j, m in enumerate(mot):
        for b in range(n_members):
            s = seed + 7919 * (j + 1) + 104729 * b
            for i, k in enumerate([None, *k0]):
                tasks.append(dict(common, tissue=tissues[b], motility=float(m), seed=s,
                                  k0=None if k is None else float(k)))
                index.append((j, b, i - 1))
    runs = map_tasks(_run_one, tasks, workers, "pulsed forcing")

    n_rec = n_cyc + int(round(recovery_time / period)) + 1
    nm, nk = mot.size, k0.size
    cyc = np.full((nm, n_members, nk, n_rec), np.nan)
    ctrl = np.full((nm, n_members, nk), np.nan)
    t1 = np.zeros((nm, nk + 1))
    q_tau = np.full((nm, n_members), np.nan)
    messages, snaps = [], {}
    vdens = runs[0]["vertex_density"]
    for (j, b, i), r in zip(index, runs):
        if r["message"]:
            messages.append(f"M={mot[j]:g} member {b} " + ("control" if i < 0 else f"mode {mode_arr[i]}")
                            + f": {r['message']}")
        t1[j, i + 1] += r["t1"] / n_members
        if i < 0:
            ctrl[j, b] = r["amplitude"][-1]
            q = analysis.overlap_function(r["tracks"], a=0.5, origins=max(1, len(r["tracks"]) // 20))
            q_tau[j, b] = analysis.tau_alpha(np.arange(q.size) * r["record_interval"], q)
        else:
            cyc[j, b, i] = r["amplitude"][:, i]
            if b == 0 and mode_arr[i] in (long_mode, short_mode):
                snaps[f"{j}_{int(mode_arr[i] == short_mode)}"] = _snapshot(
                    r, f"M={mot[j]:g}, $\\lambda=L_y/{mode_arr[i]}$")

    amp_cyc, amp_cyc_err = mean_err(cyc, axis=1)
    amp, amp_err = amp_cyc[..., -1], amp_cyc_err[..., -1]
    amp_end, amp_end_err = amp_cyc[..., n_cyc], amp_cyc_err[..., n_cyc]
    control, control_err = mean_err(ctrl, axis=1)
    tau_a = mean_err(q_tau, axis=1)[0]
    zeta = model.eta * vdens  # friction per area; force density vdens·f0; η1 = 2 η_s

    def drift(eta_s: float) -> np.ndarray:
        m2 = theory.TwoTimescaleModel(E=1.0, eta1=2.0 * eta_s, eta2=1.0)
        return np.array([n_cyc * theory.drift_with_friction(m2, k0=k, tau_on=tau_on, friction=zeta, f0=vdens * f0)
                         for k in k0])

    eta_fit = np.array([_fit_viscosity(drift, amp_end[j]) for j in range(nm)])
    fit_end = np.array([drift(e) if math.isfinite(e) else np.full(nk, np.nan) for e in eta_fit])
    predicted = np.array([drift(e) if math.isfinite(e) and e > 0 else np.full(nk, np.nan) for e in visc])
    li = int(np.flatnonzero(mode_arr == long_mode)[0])
    exps = [power_law_fit(k0, amp[j]) for j in range(nm)]
    th_exp = theory.scaling_exponent(k0, theory.TwoTimescaleModel(E=1.0, eta1=10.0, eta2=1.0),
                                     tau_on=tau_on, tau_off=tau_off, n_cycles=n_cyc)
    th_fric = np.array([float(np.mean(theory.friction_exponent(k0, 2 * e, zeta))) if math.isfinite(e) else math.nan
                        for e in eta_fit])
    cycle_time = np.arange(n_rec) * period
    return PulsedForcing(
        motility=mot, modes=mode_arr, k0=k0, box=(float(lx), float(ly)), cycle_time=cycle_time, n_forced=n_cyc,
        amplitude_cycles=amp_cyc, amplitude_cycles_err=amp_cyc_err, amplitude_end=amp_end,
        amplitude_end_err=amp_end_err, amplitude=amp, amplitude_err=amp_err, control=control,
        control_err=control_err, tau_alpha=tau_a, viscosity_fit=eta_fit, fit_end=fit_end, viscosity=visc,
        predicted_end=predicted,
        long_mode=int(long_mode), short_mode=int(short_mode), linear_fit=fit_line(mot, amp[:, li]),
        linear_fit_end=fit_line(mot, amp_end[:, li]),
        exponent=np.array([e[0] for e in exps]), exponent_err=np.array([e[1] for e in exps]),
        exponent_end=np.array([power_law_fit(k0, amp_end[j])[0] for j in range(nm)]),
        theory_exponent=float(th_exp), theory_exponent_friction=th_fric, t1=t1,
        params={"scale": scale, **{k: cfg[k] for k in ("n_cells", "aspect", "members", "age_time")},
                "cycles": n_cyc, "recovery_time": recovery_time, "f0": f0, "tau_on": tau_on, "tau_off": tau_off,
                "dt": dt, "t1_length": t1_length, "seed": seed, "vertex_density": vdens,
                "model": {"lam": model.lam, "A0": model.A0, "beta": model.beta, "gamma": model.gamma,
                          "eta": model.eta}},
        snapshots=snaps, messages=messages)


# ------------------------------------------------------------------------------------------
# bulk rotation of a free tissue
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BulkRotation(Result):
    r"""Rigid rotation angle [rad] of a free tissue at each cycle end, forced and unforced.

    ``rigid_angle`` is what a rigid body with the same vertices would turn by per cycle under
    the force's torque against the vertex friction,
    :math:`\Delta\theta = \tau_{on}\,\sum_v (\mathbf r_v - \mathbf r_c)\times\mathbf f_v
    / (\eta \sum_v |\mathbf r_v - \mathbf r_c|^2)`: the scale of any rotation in this model.
    """

    motility: np.ndarray
    time: np.ndarray
    angle: np.ndarray          # (m, n) forced
    angle_control: np.ndarray  # (m, n) same seed, no force
    n_forced: int
    rigid_angle_per_cycle: float
    params: dict[str, Any]

    @property
    def final(self) -> np.ndarray:
        """The absolute angle at the end of the forcing, forced minus control (per motility)."""
        return np.abs(self.angle[:, self.n_forced]) - np.abs(self.angle_control[:, self.n_forced])

    def _derived(self) -> dict[str, Any]:
        return {"final": self.final}

    def plot(self, ax: Any = None):
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(4.5, 3.5))
        for j, m in enumerate(self.motility):
            line, = ax.plot(self.time, np.degrees(self.angle[j]), label=f"M={m:g}")
            ax.plot(self.time, np.degrees(self.angle_control[j]), ":", color=line.get_color())
        ax.axvline(self.time[self.n_forced], color="k", lw=0.5)
        ax.set_xlabel("time")
        ax.set_ylabel("bulk rotation [deg] (dotted: no force)")
        ax.legend(fontsize=7)
        return ax


@protocol(figure="fig3", policy="stop")
def bulk_rotation(motility: Sequence[float] = (0.001, 0.01), *, n_cells: int = 256, aspect: float = 0.5,
                  mode: int = 4, cycles: int = 10, f0: float = F0, tau_on: float = TAU_ON, tau_off: float = TAU_OFF,
                  age_time: float = 20.0, boundary_tension: float = 0.2, dt: float = STEP["rotation"], t1_length: float = 0.04,
                  seed: int = 0, threads: int | None = 1, workers: int | None = None) -> BulkRotation:
    r"""Bulk rotation of a free rectangular tissue under the forcing at wavelength :math:`L_y/m`.

    The force :math:`f_0\sin(k_0 (y - y_{min}))` over the tissue's height has no net force
    but a torque (the study's "asymmetry"); the rigid rotation is fitted (Kabsch) jointly with
    the mode at every cycle end. Mechanics: the default model with a free-boundary line tension
    ``boundary_tension`` (as for the explants) so the free edge does not fray.
    """
    mot = np.sort(np.asarray(motility, dtype=float))
    if mot.ndim != 1 or mot.size < 1 or not np.all(np.isfinite(mot) & (mot >= 0)):
        raise ValueError(f"motility must be a non-empty sequence of non-negative numbers, got {motility!r}")
    mode = integer("mode", mode)
    model = Model(boundary_tension=float(boundary_tension))
    tissue = Tissue.voronoi(int(n_cells), aspect=float(aspect), seed=int(seed), relax=2)
    ly = float(np.ptp(tissue.vertices[:, 1]))
    k0 = 2 * np.pi * mode / ly
    tasks = []
    for j, m in enumerate(mot):
        for k in (k0, None):
            tasks.append(dict(tissue=tissue, model=model, motility=float(m), seed=seed + 31 * (j + 1), k0=k,
                              k_all=[k0], f0=float(f0), tau_on=float(tau_on), tau_off=float(tau_off),
                              cycles=integer("cycles", cycles), recovery_time=0.0,
                              age_time=float(age_time), interval=tau_on + tau_off,
                              dt=dt, t1_length=t1_length, threads=threads, free=True))
    runs = map_tasks(_run_one, tasks, workers, "bulk rotation")
    angle = np.array([r["rotation"] for r in runs[0::2]])
    angle_c = np.array([r["rotation"] for r in runs[1::2]])
    v = tissue.vertices
    d = v - v.mean(axis=0)
    fx = float(f0) * np.sin(k0 * (v[:, 1] - v[:, 1].min()))
    rigid = float(tau_on) * float(np.sum(-d[:, 1] * fx)) / (model.eta * float(np.sum(d**2)))
    return BulkRotation(motility=mot, time=np.arange(angle.shape[1]) * (tau_on + tau_off), angle=angle,
                        angle_control=angle_c, n_forced=int(cycles), rigid_angle_per_cycle=rigid,
                        params={"n_cells": n_cells, "aspect": aspect, "mode": mode, "f0": f0, "tau_on": tau_on,
                                "tau_off": tau_off, "boundary_tension": boundary_tension, "seed": seed})

r"""Overdamped active vertex dynamics, run by the Rust core.

.. math:: \eta\, \dot{\mathbf r}_v = -\nabla_v U + \boldsymbol\xi_v + \mathbf f_\mathrm{ext},
   \qquad \langle \xi_{v\alpha}(t)\, \xi_{v'\beta}(t') \rangle
   = 2 \mathcal M(\mathbf r)\, \eta\, \delta_{vv'} \delta_{\alpha\beta} \delta(t - t').
"""

from __future__ import annotations

import math
import secrets
import warnings
from collections.abc import Callable, Iterable
from typing import Any, cast

import numpy as np

from activevertex import _core, _progress
from activevertex._checks import finite, points, stable_ids
from activevertex.exceptions import SimulationDivergedError, StepSizeWarning
from activevertex.model import Model
from activevertex.motility import Field, PerCell, Uniform, as_field
from activevertex.tissue import Tissue

INTEGRATORS = ("euler", "heun", "leimkuhler_matthews", "implicit")
FRAMES = ("material", "lab")
_RETAKE_WINDOW = 400  # steps over which the share of retaken moves is judged (at least)


class Simulation:
    """A run of the active vertex model.

    Step order (each step, all in Rust; Python only between chunks)::

        for each cell (parallel):   A_c, P_c, corner forces −∂U_c/∂r; flag short edges and
                                    small triangles; stop if a cell is inverted
        for each vertex (parallel): F_v = Σ corner forces (fixed order) + body force
                                    r_v += dt F_v / η + sqrt(2 M_v dt / η) ξ_v   (Euler–Maruyama)
                                    ξ_v from a counter-based generator keyed by (seed, step, id)
                                    clamped vertices stay; wrap into the box
        stop if any position is non-finite (state = last valid step)
        T1 on flagged edges shorter than t1_length (sorted by stable vertex ids)
        T2 on flagged triangles smaller than t2_area (sorted by stable cell id)

    Parameters
    ----------
    tissue : Tissue
        Initial state (copied).
    model : Model
        Mechanics and friction η.
    dt : float
        Time step (default 2.5e-3, the study's).
    motility : float or motility field
        ``M`` (energy units; an effective temperature). A number means uniform.
    integrator : {"euler", "heun", "leimkuhler_matthews", "implicit"}
        How the deterministic part is integrated; all but ``"leimkuhler_matthews"`` add the
        same noise ``sqrt(2 M dt / η) ξ`` (same seed, same realisation).

        - ``"euler"`` (default): Euler–Maruyama, one force evaluation per step; order 1 without
          noise (strong order 1/2 with it).
        - ``"heun"``: stochastic Heun (predictor–corrector), two force evaluations per step;
          order 2 without noise.
        - ``"leimkuhler_matthews"``: Euler's move with the noise ``(ξ_n + ξ_{n+1})/2``, the
          mean of this step's draw and the next one's (the overdamped limit of BAOAB). Same cost
          as Euler plus one more draw per vertex; stationary averages (mean energy, shape
          index) are second order in dt and exact in a harmonic well, where Euler's are first
          order. Successive increments are correlated: the free-vertex MSD is
          ``4 (M/η)(t − dt/2)``, so use it for stationary sampling, not for dynamics resolved
          at the scale of a few steps. Without noise it is Euler.
        - ``"implicit"``: backward Euler on the deterministic part (the study's scheme),
          ``r' = r + dt F(r')/η + ξ``, solved by Newton–Krylov (GMRES with the analytic force
          derivative); order 1, stable at steps far beyond Euler's limit for stiff tissues.
          A step costs one force evaluation per Newton iteration and line-search trial plus
          one force-derivative pass per GMRES iteration (about 4–5 passes per step at the default
          dt; ``counters["newton_iterations"]`` and ``counters["linear_iterations"]`` count them).
          A step whose solve does not converge is retaken in halves like any failed move.
    seed : int or None
        Noise seed; ``None`` draws one from the OS and stores it in :attr:`seed`.
    t1_length : float
        Edges shorter than this undergo T1 (0 disables T1). Default 0.04 (edge of a unit
        hexagon: 0.62).
    t1_reset_factor : float
        A new edge gets length ``t1_reset_factor · t1_length`` (> 1: hysteresis).
    t1_crossing : bool or None
        Also give a T1 to an edge whose length dipped below ``t1_length`` within a step but is
        above it at both ends: from the step's ends, by the crossing probability of the edge
        vector's Brownian bridge (one draw keyed by seed, step and edge), so the T1 rate does
        not depend on dt (at the study's step the end-of-step test alone misses about a quarter
        of the T1s of the dt → 0 limit, at 4× the step about 40 %). Needs a material-frame or
        uniform motility. Default None: on wherever the motility allows it (off for a
        non-uniform field in the lab frame); False: only edges below the threshold at the end
        of a step.
    t1_flip_flop_window : float
        A T1 reversed by the reverse T1 on the same four cells within this time (time units,
        default 1.0) is a flip-flop: ``counters["t1_flip_flops"]`` counts such pairs and
        ``counters["t1_net"] = t1 − 2 · t1_flip_flops`` the T1s that changed neighbours for
        longer (0: no T1 is paired). See the integrators guide for the choice of window.
    t2_area : float
        Triangular cells smaller than this are removed by T2 (0 disables T2).
    threads : int or None
        Worker threads (None: all cores). Results do not depend on it.
    frame : {"material", "lab"}
        Whether motility moves with the cells or stays in space (see ``activevertex.motility``).
    validate : bool
        Check every mesh invariant after every step (slow; for debugging).
    implicit_tol : float
        Newton tolerance of ``"implicit"``, in (0, 1): a step is solved when the residual
        ``max |r' − r − dt F(r')/η − ξ|`` is below ``implicit_tol · (dt/η) · max(max|F(r)|,
        λ A0^{3/2} + β A0^{1/2} + |γ|)``, that fraction of an Euler step's largest move.

    Examples
    --------
    >>> import activevertex as av
    >>> sim = av.Simulation(av.Tissue.hexagonal(6, 6), av.Model(), motility=0.01, seed=1)
    >>> sim.run(1.0)
    >>> sim.step, sim.time
    (400, 1.0)
    """

    def __init__(self, tissue: Tissue, model: Model, dt: float = 2.5e-3, motility: Any = 0.0,
                 integrator: str = "euler", seed: int | None = 0, t1_length: float = 0.04,
                 t2_area: float = 0.05, threads: int | None = None, *, frame: str = "material",
                 t1_reset_factor: float = 1.5, validate: bool = False, implicit_tol: float = 1e-10,
                 t1_crossing: bool | None = None, t1_flip_flop_window: float = 1.0) -> None:
        if not isinstance(tissue, Tissue):
            raise TypeError(f"tissue must be a Tissue, got {type(tissue).__name__}")
        if not isinstance(model, Model):
            raise TypeError(f"model must be a Model, got {type(model).__name__}")
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        if frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
        if seed is None:
            seed = secrets.randbits(63)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
            raise ValueError(f"seed must be an integer in [0, 2**64), got {seed!r}")
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                    or threads < 1):
            raise ValueError(f"threads must be a positive integer or None, got {threads!r}")
        self.model = model
        self.dt = finite("dt", dt, positive=True)
        self.integrator = integrator
        self.seed = int(seed)
        self.frame = frame
        self.threads = threads
        self.t1_length = finite("t1_length", t1_length, nonneg=True)
        self.t2_area = finite("t2_area", t2_area, nonneg=True)
        self.t1_reset_factor = finite("t1_reset_factor", t1_reset_factor, positive=True)
        if t1_crossing is not None and not isinstance(t1_crossing, (bool, np.bool_)):
            raise TypeError(f"t1_crossing must be True, False or None (on where allowed), got {t1_crossing!r}")
        self.motility: Field = as_field(motility)
        if t1_crossing is None:
            t1_crossing = frame == "material" or isinstance(self.motility, Uniform)
        self.t1_crossing = bool(t1_crossing)
        self.t1_flip_flop_window = finite("t1_flip_flop_window", t1_flip_flop_window, nonneg=True)
        self.implicit_tol = finite("implicit_tol", implicit_tol, positive=True)
        if not self.implicit_tol < 1:
            raise ValueError(f"implicit_tol must be in (0, 1), got {implicit_tol!r}")
        self._initial = tissue
        _check_per_cell(self.motility, tissue)
        self._sim = _core.Simulation(
            tissue._mesh, model._core, dt=self.dt, eta=model.eta, motility=self.motility.to_core(),
            frame=frame, seed=self.seed, t1_length=self.t1_length, t1_reset_factor=self.t1_reset_factor,
            t2_area=self.t2_area, threads=threads, integrator=integrator, validate=bool(validate),
            implicit_tol=self.implicit_tol, t1_crossing=self.t1_crossing,
            t1_flip_flop_window=self.t1_flip_flop_window)
        # Settings made after construction, recorded for state() (checkpoints).
        self._validate = bool(validate)
        self._clamped: list[int] = []
        self._external: tuple[list[int], np.ndarray] | None = None
        self._body: dict[str, float] | None = None
        self._shear: dict[str, Any] | None = None
        self._warned_dt = False
        self._retake_window = self._retakes()

    # ---- running --------------------------------------------------------------------------
    def steps_for(self, duration: float) -> int:
        """Number of steps in ``duration``; it must be a whole number of ``dt`` (to 1e-9)."""
        duration = finite("duration", duration, nonneg=True)
        n = round(duration / self.dt)
        if abs(n * self.dt - duration) > 1e-9 * max(1.0, duration):
            lo = math.floor(duration / self.dt)
            near = " or ".join(f"{k * self.dt:.12g}" for k in (lo, lo + 1) if k > 0)
            raise ValueError(f"duration {duration} is not a whole number of steps dt = {self.dt}; "
                             f"use a multiple of dt, e.g. {near}")
        return n

    def run(self, duration: float, *, callback: Callable[[Simulation], None] | None = None,
            chunk: int = 2000, progress: bool = False) -> None:
        """Advance by ``duration`` (time units). The loop runs in Rust without the GIL, in
        chunks of ``chunk`` steps; Ctrl-C stops it between chunks, and ``callback(self)`` (if
        given) runs after each chunk; ``progress=True`` shows a progress bar (tqdm). A divergence
        raises ``SimulationDivergedError`` and the state stays at the last valid step.

        If more than 1 % of the steps (counted over at least the last 400, across calls) needed
        a sub-step or a rejected move
        (``counters["substeps"]``, ``counters["moves_rejected"]``), ``dt`` is too large for the
        tissue: with an explicit integrator whose ``dt`` exceeds :meth:`explicit_step_limit`, the
        step is unstable and the run stops with ``SimulationDivergedError`` (naming a stable
        ``dt``; the state is kept); otherwise a :class:`~activevertex.exceptions.StepSizeWarning`
        is issued (once per Simulation)."""
        n = self.steps_for(duration)
        with _progress.bar(n * self.dt, "run", unit="t", enable=progress) as bar:
            while n > 0:
                k = min(n, chunk)
                self._sim.run_steps(k, chunk=k)
                self._check_step_size()
                n -= k
                bar.update(k * self.dt)
                if callback is not None:
                    callback(self)

    def run_steps(self, steps: int) -> None:
        """Advance by a whole number of steps (warns as :meth:`run` does)."""
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise ValueError(f"steps must be a non-negative integer, got {steps!r}")
        self._sim.run_steps(int(steps))
        self._check_step_size()

    def _retakes(self) -> tuple[int, int, int]:
        c = self._sim.counters
        return int(self._sim.step), int(c["substeps"]), int(c["moves_rejected"])

    def stiffness(self) -> float:
        r"""The largest eigenvalue :math:`\lambda_{max}` of the energy's Hessian
        :math:`\partial^2 U / \partial r^2` over the free (not clamped) vertices at the current
        state (energy per length²), by power iteration with the analytic force derivative; an
        estimate from below. External and body forces are not included."""
        return float(self._sim.stiffest_mode()[0])

    def explicit_step_limit(self) -> float:
        r"""The largest stable time step of the explicit integrators (``"euler"``, ``"heun"``,
        ``"leimkuhler_matthews"``) at the current state, :math:`2\eta / \lambda_{max}`
        (:meth:`stiffness`): a mode of the Hessian with eigenvalue λ is multiplied by
        :math:`1 - \lambda\, dt / \eta` per Euler step (Heun: :math:`1 - z + z^2/2`,
        :math:`z = \lambda\, dt/\eta`). ``inf`` if the energy has no positive curvature."""
        return self._step_limit(self.stiffness())

    def _step_limit(self, top: float) -> float:
        """``2η / top`` (``inf`` unless ``top > 0``)."""
        return 2.0 * self.model.eta / top if top > 0 else math.inf

    def _check_step_size(self) -> None:
        """After the steps since the window started, of which more than 1 % (counted over at
        least ``_RETAKE_WINDOW`` steps, so that one sub-step in a short call is not a rate)
        needed a sub-step or a rejected move: raise ``SimulationDivergedError`` if the step is
        explicit and above its stability limit, else issue a :class:`StepSizeWarning` (once
        per Simulation). The window restarts once judged."""
        (s0, sub0, rej0), (s1, sub1, rej1) = self._retake_window, self._retakes()
        steps, sub, rej = s1 - s0, sub1 - sub0, rej1 - rej0
        if steps <= 0 or sub < 0 or rej < 0:        # counters moved back: a new window
            self._retake_window = (s1, sub1, rej1)
            return
        if sub + rej <= 0.01 * max(steps, _RETAKE_WINDOW):
            if steps >= _RETAKE_WINDOW:
                self._retake_window = (s1, sub1, rej1)
            return
        self._retake_window = (s1, sub1, rej1)
        if self.integrator != "implicit":
            top, vertex = self._sim.stiffest_mode()
            limit = self._step_limit(top)
            if self.dt > limit:
                err = SimulationDivergedError(
                    f"simulation diverged at step {s1} (time {self._sim.time}): the explicit step is unstable: "
                    f"dt = {self.dt:g} exceeds the stability limit 2η/λ_max = {limit:.3g} of this tissue (λ_max = "
                    f"{top:.3g}, the stiffest mode of the energy's Hessian, largest at vertex {vertex}); {sub} "
                    f"moves were retaken as sub-steps and {rej} rejected in the last {steps} steps. Use dt ≤ "
                    f"{0.8 * limit:.2g}, or integrator=\"implicit\" (stable at large dt)")
                err.step, err.time, err.cell = s1, self.time, None
                raise err
        if self._warned_dt:
            return
        self._warned_dt = True
        smaller = self.dt / 2 ** max(1, math.ceil(math.log2(1 + (sub + rej) / steps)))
        other = "" if self.integrator == "implicit" else ', or integrator="implicit" (stable at large dt)'
        warnings.warn(f"dt = {self.dt:g} is too large for this tissue: in {steps} steps, {sub} moves were "
                      f"retaken as sub-steps and {rej} rejected ({100 * (sub + rej) / steps:.3g} % of the "
                      f"steps; more than 1 % makes the run slower and no longer one at this dt). Use a "
                      f"smaller dt (e.g. dt = {smaller:.3g}){other}. Counts in Simulation.counters "
                      "(substeps, moves_rejected).", StepSizeWarning, stacklevel=3)

    # ---- state ----------------------------------------------------------------------------
    @property
    def tissue(self) -> Tissue:
        """A snapshot of the current tissue."""
        return Tissue(self._sim.mesh())

    @property
    def time(self) -> float:
        """Simulated time ``step · dt``."""
        return float(self._sim.time)

    @property
    def step(self) -> int:
        """Steps taken."""
        return int(self._sim.step)

    @property
    def counters(self) -> dict[str, int]:
        """Event counts: T1/T2 applied (``t1``, of which ``t1_boundary``; ``t2``) and refused,
        the guard's ``folds_reverted``, ``substeps`` and ``moves_rejected``, and the implicit
        integrator's ``newton_iterations`` and ``linear_iterations``."""
        return dict(self._sim.counters)

    def set_timers(self, on: bool = True) -> None:
        """Turn the step timers on (from zero) or off; :attr:`step_times` reads them. They cost
        two clock reads per parallel region and are not part of the state (checkpoints, pickles)."""
        self._sim.set_timers(bool(on))

    @property
    def step_times(self) -> dict[str, float] | None:
        """Where the wall time of the steps went since :meth:`set_timers` (None if off), in
        seconds: ``step`` (the steps), ``parallel`` (inside the parallel regions, waits for other
        threads included), ``serial = step − parallel`` and its ``serial_fraction``, ``settle``
        (the serial settling of topology changes); ``steps`` timed, and the T1 candidates
        computed side by side (``t1_apart``) or on the serial path (``t1_serial``). The method is
        in the performance guide."""
        t = self._sim.timers()
        if t is None:
            return None
        steps, step, parallel, settle, apart, serial_t1 = t
        return {"steps": int(steps), "step": step, "parallel": parallel, "serial": step - parallel,
                "serial_fraction": (step - parallel) / step if step > 0 else 0.0, "settle": settle,
                "t1_apart": int(apart), "t1_serial": int(serial_t1)}

    @property
    def t1_count(self) -> int:
        """T1 transitions so far."""
        return int(self._sim.counters["t1"])

    @property
    def t2_count(self) -> int:
        """T2 transitions so far."""
        return int(self._sim.counters["t2"])

    def take_events(self) -> np.ndarray:
        """Topology events since the last call, an ``(n, 5)`` uint64 array of rows
        ``(kind, step, id_a, id_b, boundary)``: kind 1 = T1 on the edge between vertices
        ``id_a, id_b``; kind 2 = T2 of cell ``id_a`` merged into vertex ``id_b``; kind 3 =
        2-fold free-boundary corner ``id_a`` merged into its neighbour ``id_b``."""
        return self._sim.take_events()

    def cell_motilities(self) -> np.ndarray:
        """Motility carried by each cell (material frame), in the order of ``tissue.cells``."""
        return self._sim.cell_motilities()

    def to_dataframe(self) -> Any:
        """The current tissue's :meth:`Tissue.to_dataframe` plus a ``motility`` column (energy
        units), from :meth:`cell_motilities`. Needs pandas (``pip install
        "activevertex[dataframe]"``)."""
        df = self.tissue.to_dataframe()
        df["motility"] = self.cell_motilities()
        return df

    def energy(self) -> float:
        """Energy of the current state."""
        return self.model.energy(self.tissue)

    def stress(self) -> np.ndarray:
        """Virial stress of the current state, ``(2, 2)``."""
        return self.model.stress(self.tissue)

    # ---- constraints and forcing ------------------------------------------------------------
    def clamp(self, vertex_ids: Iterable[int]) -> None:
        """Hold these vertices (stable ids) fixed; replaces any previous set. Clamped
        vertices take part in no T1/T2. Move them with :meth:`set_positions`."""
        ids = stable_ids("vertex_ids", vertex_ids)
        self._sim.set_clamped(ids)
        self._clamped = ids

    def set_external_forces(self, vertex_ids: Iterable[int], forces: Any) -> None:
        """Constant external force on each listed vertex (stable ids), ``(n, 2)``."""
        ids = stable_ids("vertex_ids", vertex_ids)
        f = points("forces", forces, len(ids))
        self._sim.set_external_forces(ids, f)
        self._external = (ids, f.copy()) if ids else None

    def set_body_force(self, f0: float | None, k0: float = 0.0, *, phase: float = 0.0, tau_on: float = math.inf,
                       tau_off: float = 0.0, t_start: float = 0.0) -> None:
        """Body force ``f0 sin(k0 y + phase) x̂ Θ(t)`` per vertex; ``Θ = 1`` for the first
        ``tau_on`` of each period ``tau_on + tau_off`` after ``t_start``. ``f0=None`` removes it."""
        if f0 is None:
            self._sim.set_body_force(None)
            self._body = None
            return
        if tau_on == math.inf:
            tau_on, tau_off = 1.0, 0.0
        body = {"f0": finite("f0", f0), "k0": finite("k0", k0), "phase": finite("phase", phase),
                "tau_on": finite("tau_on", tau_on, positive=True),
                "tau_off": finite("tau_off", tau_off, nonneg=True), "t_start": finite("t_start", t_start)}
        self._sim.set_body_force(*body.values())
        self._body = body

    def set_shear(self, mode: str | None, *, base: float = 0.0, amplitude: float = 0.0, omega: float = 0.0,
                  t0: float = 0.0, y0: float = 0.0) -> None:
        r"""Impose simple shear :math:`\varepsilon(t) = \mathrm{base} + \varepsilon_0 \sin(\omega (t - t_0))`
        (``base`` alone before ``t0``), evaluated every step in Rust, relative to the state now.

        ``mode="box"`` (periodic tissues, Lees–Edwards): the box tilt follows ``ε L_y`` and every
        free vertex streams affinely, ``Δx = Δε y``, each step. ``mode="clamped"``: the clamped
        vertices (see :meth:`clamp`) follow ``x = x_ref + ε (y_ref − y0)``. ``mode=None`` stops
        imposing the shear; the tissue keeps its deformation.
        """
        if mode is None:
            self._sim.set_shear(None)
            self._shear = None
            return
        self._sim.set_shear(mode, finite("base", base), finite("amplitude", amplitude),
                            finite("omega", omega, nonneg=True), finite("t0", t0), finite("y0", y0))
        self._shear = {"mode": mode, "base": base, "amplitude": amplitude, "omega": omega, "t0": t0, "y0": y0}

    @property
    def imposed_strain(self) -> float | None:
        """Strain imposed by :meth:`set_shear` so far (``None`` without a shear)."""
        return self._sim.imposed_strain

    def set_positions(self, vertices: Any) -> None:
        """Move the vertices (same topology; the result is validated)."""
        self._sim.set_positions(points("vertices", vertices, self._sim.mesh().vertices().shape[0]))

    def set_box(self, box: tuple[float, float, float], affine: bool = True) -> None:
        """Change the periodic box ``(Lx, Ly, tilt)``; with ``affine`` vertices follow the box map."""
        lx, ly, tilt = box
        self._sim.set_box((float(lx), float(ly), float(tilt)), bool(affine))

    # ---- checkpoint state ---------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """Everything needed to continue this run to the bitwise-same result, as plain Python
        objects and Tissues (``activevertex.io.save_checkpoint`` writes it to a file).

        Keys: ``initial`` and ``tissue`` (Tissues: at construction, now), ``model`` (Model),
        ``motility`` (field), ``config`` (dt, integrator, implicit_tol, seed, frame, thresholds,
        threads, validate), ``step``, ``counters``, ``next_vertex_id``, ``clamped`` (ids),
        ``external_forces`` (``(ids, (n, 2) forces)`` or None), ``body_force`` (dict or None),
        ``recent_t1`` (the T1s a reverse T1 would still pair as a flip-flop: rows of step and
        the lost and gained cell pairs).
        Pending :meth:`take_events` rows are not part of it.

        Raises ``ValueError`` while a :meth:`set_shear` protocol is active: its reference state
        lives in the core and cannot be saved. Checkpoint before ``set_shear`` or after
        ``set_shear(None)``.
        """
        if self._shear is not None:
            raise ValueError(f"cannot save the state of a Simulation with an active shear protocol "
                             f"(set_shear({self._shear['mode']!r}, ...)): its reference state is not "
                             "accessible; checkpoint before set_shear or after set_shear(None)")
        tissue = self.tissue
        counters = self.counters
        # The core's counter of new vertex ids (T2), exactly (ids are never reused).
        next_vid = tissue.next_vertex_id
        return {
            "initial": self._initial, "tissue": tissue, "model": self.model, "motility": self.motility,
            "config": {"dt": self.dt, "integrator": self.integrator, "seed": self.seed, "frame": self.frame,
                       "t1_length": self.t1_length, "t1_reset_factor": self.t1_reset_factor,
                       "t2_area": self.t2_area, "threads": self.threads, "validate": self._validate,
                       "implicit_tol": self.implicit_tol, "t1_crossing": self.t1_crossing,
                       "t1_flip_flop_window": self.t1_flip_flop_window},
            "step": self.step, "counters": counters, "next_vertex_id": next_vid,
            "recent_t1": [list(r) for r in self._sim.recent_t1()],
            "clamped": list(self._clamped),
            "external_forces": None if self._external is None else (list(self._external[0]),
                                                                    self._external[1].copy()),
            "body_force": None if self._body is None else dict(self._body),
        }

    @classmethod
    def from_state(cls, state: dict[str, Any], *, threads: int | None | str = "saved") -> Simulation:
        """A Simulation that continues from :meth:`state` bitwise. ``threads`` overrides the
        saved thread count (results do not depend on it)."""
        missing = {"initial", "tissue", "model", "motility", "config", "step", "counters"} - set(state)
        if missing:
            raise ValueError(f"state is missing {sorted(missing)}; pass the dict from Simulation.state()")
        c = state["config"]
        sim = cls(state["initial"], state["model"], dt=c["dt"], motility=state["motility"],
                  integrator=c["integrator"], seed=c["seed"], t1_length=c["t1_length"], t2_area=c["t2_area"],
                  threads=c.get("threads") if threads == "saved" else cast("int | None", threads), frame=c["frame"],
                  t1_reset_factor=c["t1_reset_factor"], validate=bool(c.get("validate", False)),
                  implicit_tol=float(c.get("implicit_tol", 1e-10)), t1_crossing=bool(c.get("t1_crossing", False)),
                  t1_flip_flop_window=float(c.get("t1_flip_flop_window", 1.0)))
        mesh = state["tissue"]._mesh
        vids, cids = mesh.vertex_ids(), mesh.cell_ids()
        if state.get("next_vertex_id") is not None:
            # The counter of new vertex ids (T2) exactly as saved.
            mesh = mesh.with_ids([int(i) for i in vids], [int(i) for i in cids], int(state["next_vertex_id"]))
        sim._sim.restore(mesh, int(state["step"]), {k: int(v) for k, v in state["counters"].items()})
        sim._sim.set_recent_t1([[int(x) for x in r] for r in state.get("recent_t1", [])])
        sim._retake_window = sim._retakes()     # the restored counters are not this run's retakes
        present = {int(i) for i in vids}
        if state.get("clamped"):
            sim.clamp([i for i in state["clamped"] if int(i) in present])
        ext = state.get("external_forces")
        if ext is not None:
            keep = [k for k, i in enumerate(ext[0]) if int(i) in present]
            if keep:
                sim.set_external_forces([ext[0][k] for k in keep],
                                        np.asarray(ext[1], dtype=np.float64).reshape(-1, 2)[keep])
        if state.get("body_force") is not None:
            b = state["body_force"]
            sim.set_body_force(b["f0"], b["k0"], phase=b["phase"], tau_on=b["tau_on"], tau_off=b["tau_off"],
                               t_start=b["t_start"])
        return sim

    def __repr__(self) -> str:
        return (f"<Simulation: {self.tissue.n_cells} cells, t={self.time:g}, dt={self.dt:g}, "
                f"motility={self.motility}, integrator={self.integrator!r}, seed={self.seed}>")


def _check_per_cell(field: Field, tissue: Tissue) -> None:
    """A per-cell field must give every cell of the tissue a value and name no other cell."""
    if not isinstance(field, PerCell):
        return
    have = {int(i) for i in tissue.cell_ids}
    given = {int(k) for k in field.values}
    extra, missing = sorted(given - have), sorted(have - given)

    def show(x: list[int]) -> str:
        return ", ".join(map(str, x[:10])) + (f" and {len(x) - 10} more" if len(x) > 10 else "")

    parts = []
    if extra:
        parts.append(f"gives values for cell ids {show(extra)}, which are not in the tissue")
    if missing:
        parts.append(f"no motility given for cell ids {show(missing)} of the tissue")
    if parts:
        raise ValueError(f"motility: PerCell {'; '.join(parts)}; give one value per id in "
                         f"tissue.cell_ids (here {min(have)}..{max(have)}, {len(have)} cells)")

r"""Small-amplitude oscillatory shear (the study's Fig. 2d–f); see :mod:`activevertex.protocols.rheology`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from activevertex._checks import positive
from activevertex.analysis import (
    crossover_bootstrap,
    lockin_moduli,
    lowpass_moduli,
    stderr,
    storage_loss_moduli,
    sweep_crossover,
)
from activevertex.model import Model
from activevertex.protocols._base import STEP, Config, Result, derive_seed, new_axes, ramp
from activevertex.protocols._registry import protocol
from activevertex.protocols._runner import rerun, run_members
from activevertex.protocols.shear import (
    GEOMETRIES,
    ShearApparatus,
    _members,
    _motilities,
    _oscillate,
    _Schedule,
    _schedule,
    prepare_tissue,
)
from activevertex.tissue import Tissue

__all__ = ["OscillatoryShear", "OscillatoryShearConfig", "oscillatory_shear"]


@dataclass(frozen=True, eq=False)
class OscillatoryShear(Result):
    r"""Result of :func:`oscillatory_shear`.

    Attributes
    ----------
    motility : ndarray, shape (n_m,)
        Motilities, ascending.
    omega : ndarray, shape (n_w,)
        Realised angular frequencies (a whole number of steps between samples and of samples
        per period), ascending.
    strain_amplitude : float
        :math:`\varepsilon_0`.
    storage, loss : ndarray, shape (n_m, n_w)
        :math:`G'`, :math:`G''` by the study's 3×3 projection of the ensemble-mean stress.
    storage_err, loss_err : ndarray, shape (n_m, n_w)
        Standard errors: over members when there are at least three; with two, the larger of
        that and ``noise`` (two members give one degree of freedom); with one, ``noise``.
    noise : ndarray, shape (n_m, n_w)
        Noise estimate from the symmetric halves of the ± pairs (their projection at ω is
        pure noise, and at least as large as that of the antisymmetric halves), as a standard
        error of the ensemble-mean moduli; NaN if not antisymmetric. It is conservative: the
        symmetric half also carries the tissue's slowly ageing own stress, which the ± pair
        removes from the response, so at the lowest frequencies it can exceed the spread of
        the members several times.
    storage_lockin, loss_lockin : ndarray, shape (n_m, n_w)
        Lock-in (Hann-window) cross-check on the same data.
    storage_filtered, loss_filtered : ndarray, shape (n_m, n_w)
        The projection after the study's zero-phase low-pass filter (NaN if ``lowpass`` is None).
    omega_c, tau_V, tau_V_err : ndarray, shape (n_m,)
        :math:`G' = G''` crossover (see ``crossing``), :math:`\tau_V = 1/\omega_c` (NaN if no crossing in
        the swept range) and its error: the standard deviation of :math:`\tau_V` over a
        parametric bootstrap (G′, G″ redrawn from normal distributions with the errors above).
    crossing_fraction : ndarray, shape (n_m,)
        Fraction of bootstrap draws with a crossing in the swept range.
    linear : dict or None
        Linear-regime check: for each motility, :math:`G'` and :math:`G''` at ``omega_linear``
        for amplitudes ε0 and ``linear_factor``·ε0, and the relative change of :math:`|G^*|`.
    t1_rate : ndarray, shape (n_m, n_w)
        T1 transitions per cell per unit time during the runs.
    members : tuple of int
    params : dict
    """

    motility: np.ndarray
    omega: np.ndarray
    strain_amplitude: float
    storage: np.ndarray
    loss: np.ndarray
    storage_err: np.ndarray
    loss_err: np.ndarray
    storage_lockin: np.ndarray
    loss_lockin: np.ndarray
    storage_filtered: np.ndarray
    loss_filtered: np.ndarray
    omega_c: np.ndarray
    tau_V: np.ndarray
    tau_V_err: np.ndarray
    crossing_fraction: np.ndarray
    noise: np.ndarray
    t1_rate: np.ndarray
    geometry: str
    members: tuple
    linear: dict | None = field(repr=False)
    params: dict = field(repr=False)
    member_storage: np.ndarray = field(repr=False)
    member_loss: np.ndarray = field(repr=False)

    @property
    def tan_delta(self) -> np.ndarray:
        r"""Loss tangent :math:`G''/G'`, shape (n_m, n_w)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.loss / self.storage

    def plot(self, ax: Any = None, *, kind: str = "moduli"):
        """Plot ``kind="moduli"`` (G′ solid, G″ dashed vs ω: Fig. 2d), ``"tan_delta"`` (2e) or
        ``"tau_V"`` (2f). Returns the axes."""
        ax = new_axes(ax, (4.5, 3.5))
        m, w = self.motility, self.omega
        cols = ramp(m.size)
        if kind == "moduli":
            for i, c in enumerate(cols):
                for y, e, ls, name in ((self.storage[i], self.storage_err[i], "-", "G'"),
                                       (self.loss[i], self.loss_err[i], "--", "G''")):
                    ok = y > 0
                    ax.errorbar(w[ok], y[ok], yerr=np.where(np.isfinite(e), e, 0)[ok], color=c, ls=ls,
                                marker="o" if ls == "-" else "s", ms=3, capsize=2,
                                label=f"{name}, M = {m[i]:g}")
                if math.isfinite(self.omega_c[i]):
                    ax.axvline(self.omega_c[i], color=c, lw=0.6, ls=":")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(r"$\omega$")
            ax.set_ylabel(r"$G'$ (solid), $G''$ (dashed)")
            ax.legend(fontsize=6, frameon=False, ncol=2)
        elif kind == "tan_delta":
            td = self.tan_delta
            for i, c in enumerate(cols):
                ok = np.isfinite(td[i]) & (td[i] > 0)
                ax.plot(w[ok], td[i][ok], "o-", color=c, ms=3, label=f"M = {m[i]:g}")
            ax.axhline(1.0, color="k", lw=0.5)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(r"$\omega$")
            ax.set_ylabel(r"$\tan\delta = G''/G'$")
            ax.legend(fontsize=7, frameon=False)
        elif kind == "tau_V":
            e = np.where(np.isfinite(self.tau_V_err), self.tau_V_err, 0)
            ax.errorbar(m, self.tau_V, yerr=e, marker="o", capsize=3)
            ax.set_yscale("log")
            ax.set_xlabel("motility M")
            ax.set_ylabel(r"$\tau_V = 1/\omega_c$")
        else:
            raise ValueError(f"kind must be 'moduli', 'tan_delta' or 'tau_V', got {kind!r}")
        return ax

    _SKIP = ("member_storage", "member_loss")

    def _derived(self) -> dict[str, Any]:
        return {"tan_delta": self.tan_delta}

def _sweep_member(*, i: int, k: int, m: float, scheds: list[_Schedule], tissue: Tissue, geometry: str,
                  model: Model, clamp_depth: float, bulk_fraction: float, dt: float, t1_length: float,
                  threads: int | None, age_time: float, antisymmetric: bool, eps0: float, seed: int,
                  retries: int, swept: list[bool], linear: tuple[int, float] | None) -> dict[str, Any]:
    """Member ``k`` of motility ``i`` of :func:`oscillatory_shear` (a task: module level,
    picklable arguments): the stress at every frequency, ``(t, antisymmetric half, symmetric
    half or None, T1 rate)`` each (None where not ``swept``), and at the linear-regime check
    ``(j, ε)`` if given. The
    tissue is aged once per noise seed; the seeds depend on ``(i, k)``, not on where it runs."""
    signs = (1.0, -1.0) if antisymmetric else (1.0,)
    aged_cache: dict[int, tuple[ShearApparatus, Tissue]] = {}

    def aged_tissue(noise_seed: int) -> tuple[ShearApparatus, Tissue]:
        if noise_seed not in aged_cache:
            rig = ShearApparatus(tissue, geometry, model, clamp_depth, bulk_fraction)
            aged_cache[noise_seed] = (rig, rig.aged(tissue, m, noise_seed, age_time, dt, t1_length, threads))
        return aged_cache[noise_seed]

    def one(sch: _Schedule, amp: float, noise_seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, float]:
        rig, aged = aged_tissue(noise_seed)
        out: list[np.ndarray] = []
        t1c, tt = 0, np.empty(0)
        for sgn in signs:
            sim = rig.simulation(aged, m, derive_seed(noise_seed, 3), dt, t1_length, threads)
            n0 = sim.t1_count
            tt, ss = _oscillate(rig, sim, sgn * amp, sch)
            out.append(ss)
            t1c += sim.t1_count - n0
        anti = 0.5 * (out[0] - out[1]) if antisymmetric else out[0]
        sym = 0.5 * (out[0] + out[1]) if antisymmetric else None
        return tt, anti, sym, t1c / len(signs) / tissue.n_cells / tt[-1]

    base, failures = derive_seed(seed, 17, i, k), 0
    series: list[Any] = []
    for sch, run in zip(scheds, swept):
        if not run:
            series.append(None)
            continue

        def at_schedule(s: int, sch: _Schedule = sch) -> Any:
            return one(sch, eps0, s)

        r, f = rerun(at_schedule, base, retries)
        series.append(r)
        failures += f
    at_linear = None
    if linear is not None:
        at_linear, f = rerun(lambda s: one(scheds[linear[0]], linear[1], s), base, retries)
        failures += f
    return {"series": series, "linear": at_linear, "failures": failures}


@dataclass(frozen=True)
class OscillatoryShearConfig(Config):
    """Settings of :func:`oscillatory_shear` (its Parameters say what each means).

    >>> cfg = OscillatoryShearConfig(members=2, transient=50.0)
    >>> cfg.replace(members=3).members
    3
    """

    RENAMED: ClassVar[dict[str, str]] = {"sample_every": "interval"}

    strain_amplitude: float = 0.05
    periods: int = 1
    window: float | None = None
    transient: float | None = 150.0
    geometry: str = "lees_edwards"
    n_cells: int = 100
    aspect: float | None = None
    members: Any = 1
    model: Model | None = None
    dt: float = STEP["shear"]
    t1_length: float = 0.04
    relax_time: float = 100.0
    age_time: float = 50.0
    interval: float = 0.25
    min_samples: int = 40
    antisymmetric: bool = True
    lowpass: float | None = 4.0
    linear_check: bool = True
    linear_factor: float = 0.5
    omega_linear: float | None = None
    linear_motility: Any = None
    min_omega: Any = None
    crossing: str = "last"
    clamp_depth: float = 1.0
    bulk_fraction: float = 0.5
    seed: int = 0
    threads: int | None = 1
    retries: int = 2


@protocol(figure="fig2", policy="rerun")
def oscillatory_shear(motility: Any = (0.005, 0.0075, 0.01), omega: Any = (0.01, 0.03, 0.1, 0.3), *,
                      config: OscillatoryShearConfig | None = None, tissues: Sequence[Tissue] | None = None,
                      workers: int | None = None, **settings: Any) -> OscillatoryShear:
    r"""Small-amplitude oscillatory shear sweep (the study's Fig. 2d–f).

    For each motility, member and frequency, a prepared tissue (shared by all motilities and
    frequencies of a member) is aged at the motility for ``age_time`` and then sheared with
    :math:`\varepsilon(t) = \varepsilon_0 \sin\omega t` (imposed by the engine every step, see the
    module docstring; the stress is sampled every ``interval`` or less)
    for ``transient`` + ``periods`` whole periods. On the last ``periods`` periods of the
    ensemble-mean stress: :math:`G'`, :math:`G''` by the study's 3×3 projection
    (:func:`activevertex.storage_loss_moduli`), the lock-in cross-check
    (:func:`activevertex.lockin_moduli`) and, if ``lowpass``, the projection after
    the study's low-pass filter. Then :math:`\tan\delta`, the crossover :math:`\omega_c`
    (:func:`activevertex.crossover_frequency`) and :math:`\tau_V = 1/\omega_c`.

    Linear-regime check (``linear_check``): at ``omega_linear`` (default: the swept
    frequency nearest the geometric middle of the sweep, near the crossovers) each motility
    in ``linear_motility`` (default: all) is also run at amplitude ``linear_factor``·ε0 with
    the same seeds (common noise, so the comparison is sharper than either error bar);
    ``linear["rows"][i]["rel_change"]`` is
    :math:`|G^*(f\varepsilon_0) - G^*(\varepsilon_0)|/|G^*(\varepsilon_0)|`.

    Parameters
    ----------
    motility : float or sequence of float
    omega : float or sequence of float
        Requested angular frequencies; each is realised as 2π/(N·k·dt) with N samples k
        steps per period (``result.omega``).
    strain_amplitude : float
        ε0 (keep it small: linear response).
    periods : int
        Whole periods analysed after the transient (at least).
    window : float or None
        If given, analyse ``round(window / period)`` whole periods when that is more than
        ``periods``: a similar analysed time, hence a similar noise, at every frequency.
    transient : float or None
        Time discarded before the analysed periods [time]; None: one period. Should exceed a
        few τ_V.
    geometry, n_cells, aspect, model, dt, t1_length, relax_time, age_time, clamp_depth, bulk_fraction, seed,
    threads, retries, tissues
        As in :func:`stress_relaxation`. With ``geometry="clamped"`` only the clamped layers
        follow ε(t) and the bulk is driven through the tissue (module docstring: its strain is
        below ε0 except at the lowest frequencies).
    members : int or sequence of int
        Members per motility (raise it with motility, as the study did).
    interval : float
        Longest interval between stress samples [time] (the strain itself is exact at every
        step; finer sampling only averages more of the fast stress noise).
    min_samples : int
        At least this many stress samples per period.
    antisymmetric : bool
        ± pairs with common noise.
    lowpass : float or None
        Cut-off of the study's low-pass filter as a multiple of ω (None: skip).
    linear_check, linear_factor, omega_linear, linear_motility
        See above.
    min_omega : float or sequence of float, optional
        Per motility (same order as ``motility``): requested frequencies below it are not run
        for that motility, and its moduli there are NaN (a fluid's lowest frequencies add
        nothing once its crossover is well inside the sweep). The crossover and its error use
        the frequencies swept.
    crossing : {"last", "first"}
        Which G' = G'' crossing defines ω_c when noise makes several: the highest upward
        crossing (default; the onset of the elastic regime, bracketed by the best-measured
        points) or the lowest one.
    config : OscillatoryShearConfig, optional
        Every setting below in one object; keyword arguments override it.
    workers : int, optional
        Worker processes for the members (one task per motility and member); the result does
        not depend on it.

    Returns
    -------
    OscillatoryShear
    """
    cfg = OscillatoryShearConfig.merged(config, settings, "oscillatory_shear")
    return _sweep(motility, omega, tissues=tissues, workers=workers,
                  **{f.name: getattr(cfg, f.name) for f in fields(cfg)})


def _sweep(motility: Any = (0.005, 0.0075, 0.01), omega: Any = (0.01, 0.03, 0.1, 0.3), *,
                      strain_amplitude: float = 0.05, periods: int = 1, window: float | None = None,
                      transient: float | None = 150.0,
                      geometry: str = "lees_edwards", n_cells: int = 100, aspect: float | None = None,
                      members: Any = 1, model: Model | None = None, dt: float = STEP["shear"],
                      t1_length: float = 0.04, relax_time: float = 100.0, age_time: float = 50.0,
                      interval: float = 0.25, min_samples: int = 40,
                      antisymmetric: bool = True, lowpass: float | None = 4.0,
                      linear_check: bool = True, linear_factor: float = 0.5, omega_linear: float | None = None,
                      linear_motility: Any = None, min_omega: Any = None,
                      crossing: str = "last", clamp_depth: float = 1.0, bulk_fraction: float = 0.5,
                      seed: int = 0, threads: int | None = 1, retries: int = 2,
                      tissues: Sequence[Tissue] | None = None, workers: int | None = None) -> OscillatoryShear:
    """The sweep of :func:`oscillatory_shear` with every setting given."""
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    if crossing not in ("last", "first"):
        raise ValueError(f"crossing must be 'last' or 'first', got {crossing!r}")
    eps0 = positive("strain_amplitude", strain_amplitude)
    age_time = positive("age_time", age_time, allow_zero=True)
    interval = positive("interval", interval)
    if isinstance(periods, bool) or not isinstance(periods, (int, np.integer)) or periods < 1:
        raise ValueError(f"periods must be an integer >= 1, got {periods!r}")
    if transient is not None:
        transient = positive("transient", transient, allow_zero=True)
    if lowpass is not None:
        lowpass = positive("lowpass", lowpass)
        if lowpass <= 1:
            raise ValueError(f"lowpass is the cut-off in units of omega and must exceed 1, got {lowpass!r}")
    if isinstance(min_samples, bool) or not isinstance(min_samples, (int, np.integer)) or min_samples < 8:
        raise ValueError(f"min_samples must be an integer >= 8, got {min_samples!r}")
    w_req = np.atleast_1d(np.asarray(omega, dtype=float))
    if w_req.ndim != 1 or w_req.size == 0 or not np.all(np.isfinite(w_req)) or np.any(w_req <= 0):
        raise ValueError(f"omega must be a number > 0 or a sequence of them, got {omega!r}")
    w_req = np.sort(w_req)
    model = Model() if model is None else model
    raw = _motilities(motility)
    order = np.argsort(raw)
    mot = raw[order]
    nmem = _members(members, mot.size)
    nmem = [nmem[i] for i in order]
    w_min: np.ndarray | None
    if min_omega is None:
        w_min = np.zeros(mot.size)
    else:
        w_min = np.broadcast_to(np.asarray(min_omega, dtype=float), raw.shape)[order] if np.ndim(min_omega) == 0 \
            or np.shape(min_omega) == raw.shape else None
        if w_min is None or not np.all(np.isfinite(w_min)):
            raise ValueError(f"min_omega must be a number or one per motility ({raw.size}), got {min_omega!r}")
        if np.any(w_min > w_req.max() * (1 + 1e-12)):
            raise ValueError(f"min_omega: every motility needs a requested frequency >= its min_omega, got "
                             f"{min_omega!r} for omega up to {w_req.max():g}")
    swept = w_req[None, :] >= w_min[:, None] * (1 - 1e-12)   # (n_m, n_w)
    if window is not None:
        window = positive("window", window)
    scheds = [_schedule(float(w), dt, int(periods), transient, interval, int(min_samples),
                        window) for w in w_req]
    if len({s.omega for s in scheds}) != len(scheds):
        raise ValueError("omega: two requested frequencies map to the same realised frequency; space them further")
    if tissues is None:
        tissues = [prepare_tissue(geometry, n_cells, aspect=aspect, model=model, seed=derive_seed(seed, 11, k),
                                  relax_time=relax_time, dt=dt, t1_length=t1_length, threads=threads)
                   for k in range(max(nmem))]
    elif len(tissues) < max(nmem):
        raise ValueError(f"tissues: need at least max(members) = {max(nmem)} prepared tissues, got {len(tissues)}")
    nm, nw = mot.size, len(scheds)
    linear_at = None
    if linear_check:
        if omega_linear is None:
            target = math.exp(0.5 * (math.log(w_req[0]) + math.log(w_req[-1])))
            jl = int(np.argmin(np.abs(np.log(w_req) - math.log(target))))
        else:
            jl = int(np.argmin(np.abs(np.log(w_req) - math.log(positive("omega_linear", omega_linear)))))
        check = mot if linear_motility is None else _motilities(linear_motility)
        linear_at = (jl, eps0 * positive("linear_factor", linear_factor), check)
        if any(np.isclose(check, m, rtol=1e-12, atol=0).any() and not swept[i, jl] for i, m in enumerate(mot)):
            raise ValueError(f"min_omega: the linear-regime check at omega = {w_req[jl]:g} is below min_omega of a "
                             "checked motility; lower its min_omega or set omega_linear or linear_motility")
    common = {"scheds": scheds, "geometry": geometry, "model": model, "clamp_depth": clamp_depth,
              "bulk_fraction": bulk_fraction, "dt": dt, "t1_length": t1_length, "threads": threads,
              "age_time": age_time, "antisymmetric": antisymmetric, "eps0": eps0, "seed": seed, "retries": retries}
    checked = [linear_at is not None and bool(np.any(np.isclose(linear_at[2], m, rtol=1e-12, atol=0))) for m in mot]
    index = [(i, k) for i in range(nm) for k in range(nmem[i])]
    tasks = [dict(common, i=i, k=k, m=float(mot[i]), tissue=tissues[k], swept=swept[i].tolist(),
                  linear=linear_at[:2] if checked[i] and linear_at is not None else None)
             for i, k in index]
    done = dict(zip(index, run_members(_sweep_member, tasks, workers, "oscillatory shear")))
    failures = sum(r["failures"] for r in done.values())

    def moduli(tt: np.ndarray, ss: np.ndarray, sch: _Schedule, amp: float):
        return (storage_loss_moduli(tt, ss, amp, sch.omega, periods=sch.periods),
                lockin_moduli(tt, ss, amp, sch.omega, periods=sch.periods))

    shape = (nm, nw)
    G1, G2, E1, E2, L1, L2, F1, F2, T1, NZ = (np.full(shape, np.nan) for _ in range(10))
    mem1 = np.full((nm, nw, max(nmem)), np.nan)
    mem2 = np.full((nm, nw, max(nmem)), np.nan)
    for i in range(nm):
        for j, sch in enumerate(scheds):
            if not swept[i, j]:
                continue
            series, rates, noise2 = [], [], []
            for k in range(nmem[i]):
                tt, ss, sym, rate = done[i, k]["series"][j]
                series.append(ss)
                rates.append(rate)
                g, _ = moduli(tt, ss, sch, eps0)
                mem1[i, j, k], mem2[i, j, k] = g.storage, g.loss
                if sym is not None:
                    # The symmetric half of a ± pair has no component at ω in the mean (even
                    # orders only): its projection at ω is one draw of the noise.
                    gs, _ = moduli(tt, sym, sch, eps0)
                    noise2.append(0.5 * (gs.storage**2 + gs.loss**2))
            mean = np.mean(series, axis=0)
            g, lk = moduli(tt, mean, sch, eps0)
            G1[i, j], G2[i, j], L1[i, j], L2[i, j] = g.storage, g.loss, lk.storage, lk.loss
            if noise2:
                NZ[i, j] = math.sqrt(float(np.mean(noise2)) / nmem[i])
            if nmem[i] >= 2:
                E1[i, j] = stderr(mem1[i, j, : nmem[i]][:, None])[0]
                E2[i, j] = stderr(mem2[i, j, : nmem[i]][:, None])[0]
                if nmem[i] == 2 and math.isfinite(NZ[i, j]):
                    # The spread of two members is one degree of freedom: it can be far too
                    # small by chance. Never report less than the (conservative) noise estimate.
                    E1[i, j], E2[i, j] = max(E1[i, j], NZ[i, j]), max(E2[i, j], NZ[i, j])
            else:
                E1[i, j] = E2[i, j] = NZ[i, j]
            T1[i, j] = float(np.mean(rates))
            if lowpass is not None:
                fm = lowpass_moduli(tt, mean, eps0, sch.omega, sch.periods, lowpass)
                F1[i, j], F2[i, j] = fm.storage, fm.loss
    w = np.array([s.omega for s in scheds])
    omega_c = np.array([sweep_crossover(w, G1[i], G2[i], crossing) for i in range(nm)])
    tau_v = 1.0 / omega_c
    tau_err, cross_frac = crossover_bootstrap(w, G1, G2, E1, E2, derive_seed(seed, 23), crossing=crossing)

    linear = None
    if linear_at is not None:
        jl, amp2 = linear_at[:2]
        rows = []
        for i in (i for i in range(nm) if checked[i]):
            tt = done[i, 0]["linear"][0]
            g, _ = moduli(tt, np.mean([done[i, k]["linear"][1] for k in range(nmem[i])], axis=0), scheds[jl], amp2)
            z1, z2 = complex(G1[i, jl], G2[i, jl]), complex(g.storage, g.loss)
            err = math.hypot(E1[i, jl], E2[i, jl]) / abs(z1) if math.isfinite(E1[i, jl]) else math.nan
            rows.append({"motility": float(mot[i]), "storage": [G1[i, jl], g.storage], "loss": [G2[i, jl], g.loss],
                         "rel_change": abs(z2 - z1) / abs(z1), "rel_error_at_eps0": err})
        linear = {"omega": float(scheds[jl].omega), "amplitudes": [eps0, amp2], "rows": rows}

    params = {"n_cells": n_cells, "aspect": aspect, "periods": int(periods), "transient": transient, "dt": dt,
                  "t1_length": t1_length, "relax_time": relax_time, "age_time": age_time, "interval": interval,
                  "min_samples": int(min_samples), "samples_per_period": [s.samples for s in scheds],
                  "sample_steps": [s.sample_steps for s in scheds], "imposed_by": "Simulation.set_shear",
                  "omega_requested": w_req.tolist(), "min_omega": w_min.tolist(), "crossing": crossing, "antisymmetric": antisymmetric,
                  "lowpass": lowpass, "seed": seed,
                  "model": repr(model), "diverged_and_rerun": failures}
    return OscillatoryShear(
        motility=mot, omega=w, strain_amplitude=eps0, storage=G1, loss=G2, storage_err=E1, loss_err=E2,
        storage_lockin=L1, loss_lockin=L2, storage_filtered=F1, loss_filtered=F2, omega_c=omega_c, tau_V=tau_v,
        tau_V_err=tau_err, crossing_fraction=cross_frac, noise=NZ, t1_rate=T1, geometry=geometry, members=tuple(nmem), linear=linear, params=params,
        member_storage=mem1, member_loss=mem2)

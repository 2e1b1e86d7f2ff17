"""What every protocol shares: seeds, the result base, the parameter vocabulary, configs.

Seeds
-----
Every derived seed comes from :func:`seed_word`, the first 64-bit word of NumPy's
``SeedSequence`` of the integers given (independent streams for members and purposes);
:func:`derive_seed` keeps its top 63 bits (the shear protocols, and any new protocol),
:func:`rewind_seed` its low 63 bits (the noise stream after a rewind, see
:mod:`activevertex.protocols._runner`). The explant, limb and pulsed protocols seed their
members by offsets from the base seed (:func:`offset_seed`, e.g. ``2000 + 97 i + s`` for
rounding motility ``i``, member seed ``s``); those offsets are kept because every recorded
result depends on them, and their streams overlap once member seeds reach the stride (member
seed 97 at motility 0 is member seed 0 at motility 1), so keep member seeds below it.

Parameter vocabulary
--------------------
One name per concept across the protocols:

=================  ==================================================================
``members``        ensemble size (an int; the shear protocols also take one per motility)
``seed``           base seed; members and purposes get derived seeds
``interval``       time between recorded frames or samples [time]
``relax_time``     noise-free relaxation of a prepared tissue before the protocol [time]
``age_time``       run at the protocol's motility, unrecorded, before the record [time]
``retries``        failure budget: rewinds of a run, or reruns of a member, before it stops
=================  ==================================================================

The keywords they replace (``seeds``, ``record_every``, ``sample_every``, ``relax``,
``equilibrate``, ``max_rewinds``) still work for one release and warn
(:class:`DeprecationWarning`) naming the new one: :func:`renamed`.

Results
-------
:class:`Result` is the base of every protocol result: frozen dataclasses whose ``to_dict()``
is built from their fields (JSON-ready, NaN → ``None``) and whose plots follow one rule,
documented on the class.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, cast

import numpy as np

from activevertex import plot
from activevertex._json import jsonable
from activevertex.tissue import Tissue

__all__ = ["STEP", "Config", "Result", "Snapshot", "derive_seed", "member_seeds", "offset_seed", "old_keywords",
           "renamed", "rewind_seed", "seed_word"]


# ------------------------------------------------------------------------------------------
# seeds
# ------------------------------------------------------------------------------------------


def seed_word(*parts: int) -> int:
    """The first 64-bit word of ``numpy.random.SeedSequence(parts)``."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1, dtype=np.uint64)[0])


def derive_seed(*parts: int) -> int:
    """A 63-bit seed derived from integers: the top 63 bits of :func:`seed_word`."""
    return seed_word(*parts) >> 1


def rewind_seed(seed: int, rewind: int) -> int:
    """The noise seed of a run after its ``rewind``-th rewind: the low 63 bits of
    :func:`seed_word` of ``(seed, rewind)``."""
    return seed_word(seed, rewind) % (2**63)


def offset_seed(seed: int, *offsets: int) -> int:
    """``seed`` plus fixed offsets: the member streams of the explant, limb and pulsed
    protocols (module docstring: keep member seeds below the smallest stride)."""
    return int(seed) + sum(int(o) for o in offsets)


def member_seeds(members: int | Sequence[int], seed: int = 0, name: str = "members") -> list[int]:
    """Seeds of the ensemble members: ``seed, seed + 1, ...`` for ``members`` members, or the
    given list of member seeds."""
    if isinstance(members, (int, np.integer)) and not isinstance(members, (bool, np.bool_)):
        if members < 1:
            raise ValueError(f"{name} must be >= 1 or a list of seeds, got {members}")
        return list(range(int(seed), int(seed) + int(members)))
    if isinstance(members, (str, bytes, bool, np.bool_)) or not isinstance(members, Sequence | np.ndarray):
        raise TypeError(f"{name} must be an int or a list of seeds, got {members!r}")
    out = [int(s) for s in cast(Sequence[int], members)]
    if not out:
        raise ValueError(f"{name} is empty; give a number of members or a list of seeds")
    return out


# ------------------------------------------------------------------------------------------
# vocabulary
# ------------------------------------------------------------------------------------------


def renamed(kwargs: dict[str, Any], names: Mapping[str, str], where: str) -> dict[str, Any]:
    """``kwargs`` with deprecated keywords (``names``: old → new) moved to their new names,
    warning (:class:`DeprecationWarning`) for each; giving both is a :class:`TypeError`."""
    out = dict(kwargs)
    for old, new in names.items():
        if old in out:
            if new in out and out[new] is not None:
                raise TypeError(f"{where}: give {new}= only ({old}= is its old name)")
            warnings.warn(f"{where}: {old}= is deprecated, use {new}= (same meaning)", DeprecationWarning,
                          stacklevel=3)
            out[new] = out.pop(old)
    return out


def old_keywords(extra: dict[str, Any], names: Mapping[str, str], where: str) -> dict[str, Any]:
    """The values of deprecated keywords caught by a protocol's ``**extra``, under their new
    names (warning for each); any other keyword is a :class:`TypeError`, as Python's own."""
    bad = sorted(set(extra) - set(names))
    if bad:
        raise TypeError(f"{where}() got an unexpected keyword argument {bad[0]!r}")
    return renamed(extra, names, where)


# ------------------------------------------------------------------------------------------
# configs
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Config:
    """Base of the protocols' settings objects: a frozen dataclass, one field per setting.

    Build one with keywords (``OscillatoryShearConfig(members=2)``), change it with
    :meth:`replace`, and pass it as ``config=``; keyword arguments of the protocol call
    override it (so every keyword call of the protocol keeps working)."""

    #: Old keyword → new field name, accepted with a DeprecationWarning.
    RENAMED: ClassVar[dict[str, str]] = {}

    def replace(self, **changes: Any) -> Any:
        """A copy with ``changes`` (unknown names are a TypeError)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def merged(cls, config: Config | None, overrides: dict[str, Any], where: str) -> Any:
        """``config`` (or the defaults) with the keyword ``overrides`` applied."""
        if config is not None and not isinstance(config, cls):
            raise TypeError(f"{where}: config must be a {cls.__name__}, got {type(config).__name__}")
        overrides = renamed(overrides, cls.RENAMED, where)
        known = {f.name for f in fields(cls)}
        bad = sorted(set(overrides) - known)
        if bad:
            raise TypeError(f"{where}() got an unexpected keyword argument {bad[0]!r}; its settings are "
                            f"{', '.join(sorted(known))}")
        base = config if config is not None else cls()
        return dataclasses.replace(base, **overrides) if overrides else base

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready settings."""
        return jsonable({f.name: getattr(self, f.name) for f in fields(self)})


# ------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------


class Result:
    """Base of the protocol results (frozen dataclasses).

    ``to_dict()`` is every field except those in ``_SKIP`` (large drawing data, given only
    when asked: ``to_dict(snapshots=True)``), plus the derived values ``_derived()`` returns,
    JSON-ready (NaN and inf → ``None``).

    Plotting rule: a plot that fills one panel is ``plot(ax=None, ...)`` and returns the
    :class:`~matplotlib.axes.Axes` it drew on (a new figure's if ``ax`` is None); a plot of
    several panels is ``plot_<what>(fig=None, ...)`` and returns the
    :class:`~matplotlib.figure.Figure`. ``kind=`` picks one of several single-panel plots.
    """

    _SKIP: ClassVar[tuple[str, ...]] = ("snapshots",)
    #: Field name → its key in ``to_dict`` (where the JSON key is not an identifier).
    _KEYS: ClassVar[dict[str, str]] = {}

    def _derived(self) -> dict[str, Any]:
        """Values computed from the fields that ``to_dict`` adds (none by default)."""
        return {}

    def to_dict(self, snapshots: bool = False) -> dict[str, Any]:
        """JSON-ready dict of the fields (``snapshots=True`` adds the drawing data)."""
        d: dict[str, Any] = {}
        for f in fields(cast(Any, self)):
            if f.name in self._SKIP and not (snapshots and f.name == "snapshots"):
                continue
            v = getattr(self, f.name)
            if f.name == "snapshots" and snapshots and isinstance(v, list):
                v = [s.to_dict() if hasattr(s, "to_dict") else s for s in v]
            d[self._KEYS.get(f.name, f.name)] = v
        d.update(self._derived())
        return cast(dict[str, Any], jsonable(d))


def new_axes(ax: Any, figsize: tuple[float, float] = (5, 3.6)) -> Any:
    """``ax``, or the axes of a new figure of ``figsize`` if ``ax`` is None."""
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=figsize)
    return ax


def colours(motilities: Sequence[float] | np.ndarray) -> list[Any]:
    """Line colours of the explant protocols: blue, green, red for three motilities, else a
    log-scaled coolwarm ramp."""
    import matplotlib

    if len(motilities) == 3:
        return ["tab:blue", "tab:green", "tab:red"]
    cmap = matplotlib.colormaps["coolwarm"]
    lo, hi = np.log(min(motilities)), np.log(max(motilities))
    return [cmap(0.5 if hi == lo else (np.log(m) - lo) / (hi - lo)) for m in motilities]


def ramp(n: int) -> list[Any]:
    """``n`` viridis colours (the shear protocols' lines)."""
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("viridis")
    return [cmap(0.1 + 0.8 * i / max(n - 1, 1)) for i in range(n)]


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A tissue at one time, with the motility of each cell (for drawing)."""

    time: float
    vertices: np.ndarray = field(repr=False)
    cells: list[np.ndarray] = field(repr=False)
    motility: np.ndarray = field(repr=False)

    @classmethod
    def of(cls, run: Any) -> Snapshot:
        """The current state of a :class:`~activevertex.protocols._runner.RecordedRun`."""
        t = run.tissue
        return cls(run.time, t.vertices, t.cells, run.motilities_of(t))

    @property
    def tissue(self) -> Tissue:
        """The snapshot as a (free-boundary) :class:`Tissue`."""
        return Tissue.from_arrays(self.vertices, self.cells)

    def draw(self, ax: Any, offset: tuple[float, float] = (0.0, 0.0), norm: Any = None, cmap: str = "coolwarm",
             edgecolor: str = "k", linewidth: float = 0.3) -> Any:
        """Draw the cells coloured by motility (:func:`activevertex.plot.tissue`); returns
        their PolyCollection."""
        plot.tissue(self.tissue, ax, color_by=self.motility, cmap=cmap, norm=norm, colorbar=False,
                    edgecolor=edgecolor, linewidth=linewidth, offset=offset)
        return ax.collections[-1]

    def to_dict(self) -> dict[str, Any]:
        """Vertices, rings and per-cell motility."""
        return cast(dict[str, Any], jsonable({"time": self.time, "vertices": self.vertices,
                                              "cells": [r.tolist() for r in self.cells],
                                              "motility": self.motility}))


#: Default time step of each protocol family (time units): the largest step at which none of
#: the family's observables shows a bias in the time-step study (``benchmarks/protocol_dt.py``;
#: the table and the reasons are in the integrators guide), with the T1 crossing detector on,
#: which keeps the T1 rate within a few per cent of its dt → 0 value up to 16× the study's step.
#: The study's own step is 2.5e-3.
STEP: dict[str, float] = {
    "explant": 2e-2,   # bulging, rounding: 8× the study's step
    "bulk": 1e-2,      # the periodic box of the overlap and Green–Kubo viscosity: 4×
    "shear": 1e-2,     # step-strain relaxation, oscillatory shear: 4× (at 8×, one seed, G′ at ω = 0.01 is 2σ high)
    "pulsed": 2e-2,    # pulsed patterned forcing: 8×
    "rotation": 2.5e-3,  # bulk rotation of a free tissue: not in the study (no ensemble), the study's step
    "limb": 1e-2,      # limb bud: 4×
}


def whole_steps(duration: float, dt: float, name: str) -> int:
    """``duration / dt`` as a whole number of steps >= 1, or a ValueError naming ``name``."""
    n = round(duration / dt)
    if n < 1 or abs(n * dt - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"{name} = {duration} must be a positive whole number of steps dt = {dt}")
    return int(n)


def scaled(table: Mapping[str, Mapping[str, Any]], scale: str, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The settings of ``table[scale]`` with the overrides that are not None."""
    if scale not in table:
        raise ValueError(f"scale must be one of {tuple(table)}, got {scale!r}")
    s = dict(table[scale])
    s.update({k: v for k, v in overrides.items() if v is not None})
    return s


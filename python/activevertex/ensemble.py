"""Ensembles: many independent runs on a laptop's cores or on a Dask cluster, resumable.

A :class:`Member` is one unit of work: a picklable callable (a module-level function), its
keyword parameters and a key, the file name of its result. :func:`grid` builds the members
of seeds × a parameter grid; :func:`run_ensemble` runs them on any executor with
``submit``/``result`` (a local process pool by default, in-process with ``executor="serial"``,
or a Dask cluster with ``scheduler="tcp://host:8786"``).

>>> import activevertex as av
>>> from activevertex.ensemble import grid, run_ensemble
>>> members = grid(my_module.run_explant, seeds=4, motility=[0.005, 0.01, 0.02])  # doctest: +SKIP
>>> res = run_ensemble(members, "out/explants", workers=2)                        # doctest: +SKIP
>>> res.ok, res.n_run, res.n_skipped, res.column("t1")                            # doctest: +SKIP

Files and resuming
------------------
Each member's result is written to ``out_dir/<key>.json`` as soon as it finishes, atomically
(a temporary file in ``out_dir``, fsync, then :func:`os.replace`; the mode the umask gives),
so a killed ensemble leaves only whole files. The file holds ``{"format", "key", "function",
"params", "result", "elapsed", "attempts"}``. A rerun loads the members whose file exists and is valid and runs only the
others; a corrupt or stale file (unreadable JSON, another key, other parameters) is logged as
a warning and its member is run again.

Results and failures
--------------------
A member's function returns a dict, or an object with ``.to_dict()`` (every protocol
result); it is made JSON-ready in the worker (arrays → lists, NaN/inf → ``None``). The
result returned by :func:`run_ensemble` is the parsed JSON, so a freshly computed result and
one loaded from its file are equal. A member that raises is logged with its traceback and
run again up to ``retries`` more times; if it still fails it is listed in
:attr:`EnsembleResult.failures` and every other result is kept. Results are in member order,
whatever the executor and the order of completion.

A member that kills its worker process (a segfault, an out-of-memory kill, ``os._exit``)
breaks a local process pool: the pool is rebuilt, and the members that were running with it
are run again one at a time, so that only the member that kills its worker is charged an
attempt. On Dask, a worker's death is retried by the scheduler and then reported as a
failure (``KilledWorker``).

Keys
----
By default a key is ``<function name>-<16 hex digits>``, the digits being a SHA-256 of the
function's qualified name (not its module, so moving it keeps the keys) and the canonical
JSON of its parameters (sorted names, floats by their shortest round-trip repr; NumPy scalars
and arrays as Python numbers and lists). Equal parameters give equal
keys on every machine and Python session; ``1`` and ``1.0`` are different parameters.
Parameters that are not JSON values (a ``Model``, a motility field) need an explicit ``key``.

Processes and threads
---------------------
The default local pool is :class:`concurrent.futures.ProcessPoolExecutor` with the platform's
start method. Each simulation also starts its own Rust threads (``threads=None``: all
cores); with several workers on few cores, pass ``threads=1`` to the simulations. Results do
not depend on it.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import itertools
import json
import logging
import math
import os
import pickle
import re
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from activevertex import _files, _progress
from activevertex._checks import integer
from activevertex._executors import EXECUTORS, Pool, resolve, wait_any
from activevertex._json import jsonable
from activevertex.exceptions import ActiveVertexError

__all__ = [
    "EXECUTORS",
    "EnsembleError",
    "EnsembleResult",
    "Failure",
    "Member",
    "grid",
    "run_ensemble",
]

logger = logging.getLogger(__name__)

#: Names accepted by ``run_ensemble(executor=...)``.
#: Format tag of the result files.
FILE_FORMAT = "activevertex.ensemble/1"

_KEY_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+=,-]{0,199}$")


class EnsembleError(ActiveVertexError):
    """Some members of an ensemble failed (raised by :meth:`EnsembleResult.raise_on_failure`)."""


# ------------------------------------------------------------------------------------------
# members
# ------------------------------------------------------------------------------------------


def _canonical(x: Any, where: str) -> Any:
    """``x`` as plain JSON values for hashing; TypeError naming ``where`` otherwise."""
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        if not math.isfinite(v):
            raise ValueError(f"parameter {where} = {v} is not finite; pass an explicit key")
        return v
    if isinstance(x, (list, tuple, np.ndarray)):
        seq = x.tolist() if isinstance(x, np.ndarray) else x
        return [_canonical(v, f"{where}[{i}]") for i, v in enumerate(seq)]
    if isinstance(x, Mapping):
        out = {}
        for k, v in x.items():
            if not isinstance(k, str):
                raise TypeError(f"parameter {where} has a non-string key {k!r}; pass an explicit key")
            out[k] = _canonical(v, f"{where}[{k!r}]")
        return out
    raise TypeError(
        f"parameter {where} = {x!r} ({type(x).__name__}) is not a JSON value, so no stable key "
        "can be derived from it; pass key=... to Member"
    )


def _fn_name(fn: Callable[..., Any]) -> str:
    name = getattr(fn, "__qualname__", None) or getattr(fn, "__name__", None)
    if not isinstance(name, str):
        raise TypeError(
            f"fn {fn!r} has no __qualname__ (a functools.partial or a callable object); "
            "pass name=... or key=... to Member"
        )
    return name


def _fn_label(fn: Callable[..., Any]) -> str:
    mod = getattr(fn, "__module__", None)
    name = getattr(fn, "__qualname__", None) or repr(fn)
    return f"{mod}.{name}" if mod else name


@dataclass(frozen=True, eq=True)
class Member:
    """One unit of work: ``fn(**params)``, its result stored as ``<key>.json``.

    Parameters
    ----------
    fn : callable
        A module-level function (picklable by reference for a process pool).
    params : mapping
        Keyword arguments of ``fn`` (copied).
    key : str, optional
        File name of the result, without ``.json`` (letters, digits, ``._+=,-``). Default:
        ``<name>-<hash>`` from ``name`` and the canonical JSON of ``params``.
    name : str, optional
        Prefix of the default key and part of its hash (default: ``fn.__qualname__``).
    """

    fn: Callable[..., Any]
    params: dict[str, Any] = field(default_factory=dict)
    key: str = None  # type: ignore[assignment]
    name: str = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise TypeError(f"fn must be callable (a module-level function), got {self.fn!r}")
        if not isinstance(self.params, Mapping):
            raise TypeError(f"params must be a mapping of keyword arguments, got {type(self.params).__name__}")
        params = dict(self.params)
        for k in params:
            if not isinstance(k, str) or not k.isidentifier():
                raise ValueError(f"params must have identifier names (keyword arguments), got {k!r}")
        object.__setattr__(self, "params", params)
        name = self.name
        if name is None:
            name = _fn_name(self.fn) if self.key is None else getattr(self.fn, "__qualname__", "member")
        if not isinstance(name, str) or not name:
            raise TypeError(f"name must be a non-empty string, got {name!r}")
        object.__setattr__(self, "name", name)
        if self.key is None:
            blob = json.dumps(
                {"fn": name, "params": _canonical(params, "params")},
                sort_keys=True, separators=(",", ":"), allow_nan=False,
            )
            digest = hashlib.sha256(blob.encode()).hexdigest()[:16]
            prefix = re.sub(r"[^A-Za-z0-9._+=,-]", "_", name).lstrip("._-")[:80] or "member"
            object.__setattr__(self, "key", f"{prefix}-{digest}")
        elif not isinstance(self.key, str) or not _KEY_RE.match(self.key):
            raise ValueError(
                f"key must be 1–200 characters from letters, digits and '._+=,-', starting with a "
                f"letter or digit (it is a file name), got {self.key!r}"
            )

    def __call__(self) -> Any:
        """Run the member in this process: ``fn(**params)``."""
        return self.fn(**self.params)

    def params_json(self) -> Any:
        """The parameters as JSON (canonical form), or their reprs if they are not JSON values."""
        try:
            return _canonical(self.params, "params")
        except (TypeError, ValueError):
            return {k: repr(v) for k, v in self.params.items()}


def _is_list(v: Any) -> bool:
    return isinstance(v, (list, tuple, range, np.ndarray))


def grid(fn: Callable[..., Any], seeds: int | Iterable[int] | None = None, *,
         seed_name: str = "seed", **params: Any) -> list[Member]:
    """Members for seeds × the product of parameter lists.

    ``params`` given as a list, tuple, range or array are varied (in the order given, the
    first varying slowest); any other value is passed unchanged to every member (wrap a
    tuple-valued parameter in a list: ``origin=[(0, 0)]``). Seeds vary fastest, so the members
    of one parameter point are adjacent. ``seeds`` is a count (``range(seeds)``), a list of
    ints, or ``None`` (no seed argument).

    >>> [(m.params["motility"], m.params["seed"]) for m in grid(dict, seeds=2, motility=[0.01, 0.02])]
    [(0.01, 0), (0.01, 1), (0.02, 0), (0.02, 1)]
    """
    if not callable(fn):
        raise TypeError(f"fn must be callable (a module-level function), got {fn!r}")
    if seeds is None:
        seed_list: list[int | None] = [None]
    elif isinstance(seeds, (int, np.integer)) and not isinstance(seeds, (bool, np.bool_)):
        if seeds < 1:
            raise ValueError(f"seeds must be >= 1 or a list of seeds, got {seeds}")
        seed_list = list(range(int(seeds)))
    else:
        if isinstance(seeds, (str, bytes)) or not isinstance(seeds, Iterable):
            raise TypeError(f"seeds must be a count, a list of ints or None, got {seeds!r}")
        seed_list = []
        for s in seeds:
            if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)):
                raise TypeError(f"seeds must contain ints, got {s!r}")
            seed_list.append(int(s))
        if not seed_list:
            raise ValueError("seeds is empty")
        if len(set(seed_list)) != len(seed_list):
            raise ValueError(f"seeds has duplicates: {seed_list}")
    if seeds is not None and seed_name in params:
        raise ValueError(f"{seed_name!r} is given both as seeds and as a parameter")
    varied = {k: list(v) for k, v in params.items() if _is_list(v)}
    fixed = {k: v for k, v in params.items() if not _is_list(v)}
    for k, v in varied.items():
        if not v:
            raise ValueError(f"parameter list {k} is empty")
    members = []
    for combo in itertools.product(*varied.values()):
        point = dict(zip(varied, combo))
        for member_seed in seed_list:
            p: dict[str, Any] = {**fixed, **point}
            if member_seed is not None:
                p[seed_name] = member_seed
            members.append(Member(fn, p))
    return members


# ------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Failure:
    """A member that failed on every attempt."""

    index: int
    key: str
    params: Any
    error: str
    traceback: str = field(repr=False)
    attempts: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"index": self.index, "key": self.key, "params": self.params, "error": self.error,
                "traceback": self.traceback, "attempts": self.attempts}


@dataclass(frozen=True, eq=False)
class EnsembleResult:
    """Outcome of :func:`run_ensemble`.

    Attributes
    ----------
    members : tuple of Member
    results : tuple of (dict or None)
        In member order; ``None`` for a failed member.
    failures : tuple of Failure
        In member order.
    n_run, n_skipped : int
        Members executed by this call (including failed ones), and members loaded from a
        valid file; ``n_run + n_skipped == len(members)``.
    out_dir : str
    elapsed : float
        Wall time of the call [s].
    """

    members: tuple[Member, ...]
    results: tuple[dict[str, Any] | None, ...]
    failures: tuple[Failure, ...]
    n_run: int
    n_skipped: int
    out_dir: str
    elapsed: float = 0.0

    @property
    def n_failed(self) -> int:
        """Number of failed members."""
        return len(self.failures)

    @property
    def ok(self) -> bool:
        """True if every member has a result."""
        return not self.failures

    @property
    def keys(self) -> list[str]:
        """Member keys, in member order."""
        return [m.key for m in self.members]

    def __len__(self) -> int:
        return len(self.members)

    def get(self, key: str) -> dict[str, Any] | None:
        """The result of the member with ``key`` (``None`` if it failed); KeyError if unknown."""
        for m, r in zip(self.members, self.results):
            if m.key == key:
                return r
        raise KeyError(f"no member with key {key!r}")

    def column(self, name: str) -> list[Any]:
        """``result[name]`` of every member, in member order (``None`` for a failed member)."""
        out = []
        for m, r in zip(self.members, self.results):
            if r is not None and name not in r:
                raise KeyError(f"result of member {m.key} has no {name!r} (it has {sorted(r)})")
            out.append(None if r is None else r[name])
        return out

    def raise_on_failure(self) -> EnsembleResult:
        """Raise :class:`EnsembleError` listing the failures, if any; else return self."""
        if self.failures:
            lines = [f"  {f.key}: {f.error} (after {f.attempts} attempts)" for f in self.failures]
            raise EnsembleError(f"{self.n_failed} of {len(self)} ensemble members failed "
                                f"(results of the others are in {self.out_dir}):\n" + "\n".join(lines))
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: keys, params, results, failures and counts."""
        return {
            "keys": self.keys,
            "params": [m.params_json() for m in self.members],
            "results": list(self.results),
            "failures": [f.to_dict() for f in self.failures],
            "n_run": self.n_run,
            "n_skipped": self.n_skipped,
            "n_failed": self.n_failed,
            "out_dir": self.out_dir,
        }


# ------------------------------------------------------------------------------------------
# worker side
# ------------------------------------------------------------------------------------------


def _execute(fn: Callable[..., Any], params: dict[str, Any]) -> tuple[str, str, str, float]:
    """Run ``fn(**params)``: ``("ok", result JSON, "", seconds)`` or ``("error", message, traceback, seconds)``."""
    t0 = time.perf_counter()
    try:
        out = fn(**params)
        if hasattr(out, "to_dict") and callable(out.to_dict):
            out = out.to_dict()
        if not isinstance(out, Mapping):
            raise TypeError(f"an ensemble member must return a dict or an object with .to_dict(), "
                            f"got {type(out).__name__}")
        text = json.dumps(jsonable(out), allow_nan=False)
    except Exception as e:  # noqa: BLE001 - reported to the caller, with its traceback
        return ("error", f"{type(e).__name__}: {e}", traceback.format_exc(), time.perf_counter() - t0)
    return ("ok", text, "", time.perf_counter() - t0)


# ------------------------------------------------------------------------------------------
# files
# ------------------------------------------------------------------------------------------


def _load(path: Path, member: Member) -> dict[str, Any] | None:
    """The stored result of ``member``, or None (with a warning if the file is unusable)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError as e:
        logger.warning("ensemble: cannot read %s (%s); running member %s again", path, e, member.key)
        return None
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        logger.warning("ensemble: corrupt result file %s (%s); running member %s again", path, e, member.key)
        return None
    if (not isinstance(doc, dict) or doc.get("format") != FILE_FORMAT or doc.get("key") != member.key
            or not isinstance(doc.get("result"), dict)):
        logger.warning("ensemble: %s is not a result file of member %s; running it again", path, member.key)
        return None
    try:
        canonical = json.loads(json.dumps(_canonical(member.params, "params")))
    except (TypeError, ValueError):
        canonical = None  # not JSON values (explicit key): the key alone identifies the member
    if canonical is not None and doc.get("params") != canonical:
        logger.warning("ensemble: %s was written with other parameters; running member %s again",
                       path, member.key)
        return None
    return doc["result"]


# ------------------------------------------------------------------------------------------
# the run
# ------------------------------------------------------------------------------------------


def _advance(bar: Any, failed: int) -> None:
    """One more member done, with the failures so far beside the bar."""
    if failed:
        bar.set_postfix(failed=failed, refresh=False)
    bar.update()


def _progress_bar(total: int, done: int, enabled: bool) -> Any:
    """The ensemble's bar (``activevertex._progress``: shown if ``enabled``), started at the
    ``done`` members loaded from their files."""
    bar = _progress.bar(total, "ensemble", unit="member", enable=enabled)
    if done:
        bar.update(done)
    return bar


def _check_picklable(members: Sequence[Member]) -> None:
    seen: set[int] = set()
    for m in members:
        if id(m.fn) in seen:
            continue
        seen.add(id(m.fn))
        try:
            pickle.dumps(m.fn)
        except Exception as e:
            raise TypeError(
                f"fn {_fn_label(m.fn)} of member {m.key} cannot be pickled for a process pool ({e}); "
                "define it at module level, or use executor='serial'"
            ) from e


def run_ensemble(
    members: Iterable[Member],
    out_dir: str | os.PathLike[str],
    executor: Any = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    retries: int = 1,
    progress: bool = True,
) -> EnsembleResult:
    """Run the members not already done, writing ``out_dir/<key>.json`` for each.

    Parameters
    ----------
    members : iterable of Member
        Keys must be unique.
    out_dir : path
        Created if missing. Existing valid result files are loaded, not re-run.
    executor : None, "serial", "process", "thread", Executor or dask Client
        ``None``: a local process pool of ``workers`` processes (``workers=1``: serial). Any
        object with ``submit(fn, *args)`` returning futures with ``result()`` works; one passed
        in is not shut down.
    workers : int, optional
        Size of a pool created here (default: all cores).
    scheduler : str, optional
        Address of a Dask scheduler (``"tcp://127.0.0.1:8786"``); needs ``dask[distributed]``.
        The client is closed at the end. Not with ``executor``.
    retries : int
        Extra attempts for a member that raises (total attempts ``1 + retries``).
    progress : bool
        Show a progress bar (tqdm).

    Returns
    -------
    EnsembleResult
        Results in member order; failures listed, never raised
        (:meth:`EnsembleResult.raise_on_failure`).
    """
    t_start = time.perf_counter()
    members = list(members)
    for i, m in enumerate(members):
        if not isinstance(m, Member):
            raise TypeError(f"members[{i}] must be a Member (see activevertex.ensemble.grid), got {m!r}")
    seen: dict[str, int] = {}
    for i, m in enumerate(members):
        if m.key in seen:
            raise ValueError(f"members[{seen[m.key]}] and members[{i}] have the same key {m.key!r}")
        seen[m.key] = i
    integer("retries", retries, minimum=0)
    if not isinstance(out_dir, (str, os.PathLike)):
        raise TypeError(f"out_dir must be a path, got {out_dir!r}")
    if scheduler is not None:
        if executor is not None:
            raise ValueError("give either executor or scheduler, not both")
        if not isinstance(scheduler, str):
            raise TypeError(f"scheduler must be an address string such as 'tcp://127.0.0.1:8786', "
                            f"got {scheduler!r}")
        if workers is not None:
            raise ValueError("workers does not apply with scheduler=...; the cluster sets its workers")
        try:
            from dask.distributed import Client
        except ImportError as e:
            raise ImportError(f"scheduler={scheduler!r} needs dask.distributed: "
                              "pip install 'dask[distributed]'") from e
        with Client(scheduler) as client:
            return run_ensemble(members, out_dir, client, retries=retries, progress=progress)
    # validate the executor before touching the disk
    if isinstance(executor, str) and executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, an Executor or a dask Client, got {executor!r}")

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n = len(members)
    results: list[dict[str, Any] | None] = [None] * n
    todo = []
    for i, m in enumerate(members):
        r = _load(out / f"{m.key}.json", m)
        if r is None:
            todo.append(i)
        else:
            results[i] = r
    n_skipped = n - len(todo)
    failures: dict[int, Failure] = {}
    if not todo:
        logger.info("ensemble: all %d members already done in %s", n, out)
        return EnsembleResult(tuple(members), tuple(results), (), 0, n_skipped, str(out),
                              time.perf_counter() - t_start)

    if (executor is None and workers != 1) or executor == "process":
        _check_picklable([members[i] for i in todo])
    ex, factory, label, limit = resolve(executor, workers)
    pool = Pool(ex, factory)
    logger.info("ensemble: %d members, %d done, running %d on %s", n, n_skipped, len(todo), label)
    bar = _progress_bar(n, n_skipped, progress)
    queue = deque((i, 1) for i in todo)
    # members in flight when an owned pool broke: each is re-run alone, so that only the
    # member that kills its worker is charged an attempt
    suspects: deque[tuple[int, int]] = deque()
    pending: dict[Any, tuple[int, int, int, bool]] = {}
    cancel = True
    try:
        while queue or suspects or pending:
            while not any(alone for *_, alone in pending.values()):
                if suspects:
                    if pending:
                        break
                    i, attempt = suspects.popleft()
                    alone = True
                elif queue and (limit is None or len(pending) < limit):
                    i, attempt = queue.popleft()
                    alone = False
                else:
                    break
                fut, gen = pool.submit(_execute, members[i].fn, members[i].params)
                pending[fut] = (i, attempt, gen, alone)
            done = wait_any(list(pending))
            for fut in sorted(done, key=lambda f: pending[f][0]):
                i, attempt, gen, alone = pending.pop(fut)
                m = members[i]
                try:
                    status, payload, tb, elapsed = fut.result()
                except BaseException as e:  # executor-level: a dead worker, a pickling error
                    if isinstance(e, KeyboardInterrupt):
                        raise
                    if isinstance(e, cf.BrokenExecutor) and pool.factory is not None:
                        pool.rebuild(gen)
                        if not alone:
                            logger.info("ensemble: member %s was running when the pool broke; "
                                        "running it again alone", m.key)
                            suspects.append((i, attempt))
                            continue
                    status, payload, elapsed = "error", f"{type(e).__name__}: {e}", float("nan")
                    tb = "".join(traceback.format_exception(e))
                if status == "ok":
                    result = json.loads(payload)
                    doc = {"format": FILE_FORMAT, "key": m.key, "function": _fn_label(m.fn),
                           "params": m.params_json(), "result": result,
                           "elapsed": round(elapsed, 6), "attempts": attempt}
                    _files.write_text(out / f"{m.key}.json", json.dumps(doc, allow_nan=False))
                    results[i] = result
                    logger.debug("ensemble: member %s done in %.3g s (attempt %d)", m.key, elapsed, attempt)
                    _advance(bar, len(failures))
                elif attempt <= retries:
                    logger.warning("ensemble: member %s failed (attempt %d of %d), retrying: %s\n%s",
                                   m.key, attempt, retries + 1, payload, tb)
                    (suspects if alone else queue).append((i, attempt + 1))
                else:
                    logger.error("ensemble: member %s failed (attempt %d of %d), giving up: %s\n%s",
                                 m.key, attempt, retries + 1, payload, tb)
                    failures[i] = Failure(i, m.key, m.params_json(), payload, tb, attempt)
                    _advance(bar, len(failures))
        cancel = False
    finally:
        for fut in pending:
            cancel_fn = getattr(fut, "cancel", None)
            if callable(cancel_fn):
                cancel_fn()
        bar.close()
        pool.shutdown(cancel)
    fails = tuple(failures[i] for i in sorted(failures))
    elapsed_all = time.perf_counter() - t_start
    log = logger.warning if fails else logger.info
    log("ensemble: %d run, %d skipped, %d failed in %.3g s (%s)", len(todo), n_skipped, len(fails),
        elapsed_all, out)
    return EnsembleResult(tuple(members), tuple(results), fails, len(todo), n_skipped, str(out), elapsed_all)

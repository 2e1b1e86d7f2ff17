"""Independent tasks of one protocol (motilities, members) on worker processes.

The protocols split their work into tasks whose results do not depend on where they run
(each task seeds its own simulations), so ``workers`` changes the wall time only.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import time
from collections.abc import Callable
from typing import Any

from activevertex import _progress


def map_tasks(fn: Callable[..., Any], tasks: list[dict[str, Any]], workers: int | None, desc: str) -> list[Any]:
    """``[fn(**task) for task in tasks]``, in order; on ``workers`` processes if ``workers > 1``.

    ``fn`` must be a module-level function and the tasks picklable. Inside a daemonic process
    (a Dask worker), which may not start children, the tasks run in sequence.
    """
    with _progress.bar(len(tasks), desc, unit="run") as bar:
        if workers is None or workers <= 1 or len(tasks) <= 1 or multiprocessing.current_process().daemon:
            out = []
            for t in tasks:
                out.append(fn(**t))
                bar.update()
            return out
        with cf.ProcessPoolExecutor(max_workers=min(int(workers), len(tasks))) as pool:
            futures = [pool.submit(fn, **t) for t in tasks]
            for _ in cf.as_completed(futures):
                bar.update()
            return [f.result() for f in futures]


def _call(fn: Callable[..., Any], kwargs: dict[str, Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    return fn(**kwargs), time.perf_counter() - t0


def run_calls(calls: list[tuple[Callable[..., Any], dict[str, Any]]], workers: int | None,
              desc: str) -> list[tuple[Any, float]]:
    """``[(fn(**kwargs), wall seconds) for fn, kwargs in calls]``: different protocols side by
    side (see :func:`map_tasks`); a call may start worker processes of its own."""
    return map_tasks(_call, [{"fn": fn, "kwargs": kw} for fn, kw in calls], workers, desc)

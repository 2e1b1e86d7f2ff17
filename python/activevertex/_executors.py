"""Where an ensemble's members run: the executor named or given to
:func:`activevertex.ensemble.run_ensemble` (in-process, a local process or thread pool, any
``concurrent.futures`` executor or a Dask client), a pool that is rebuilt after a worker dies,
and waiting for the first finished future of any of them."""

from __future__ import annotations

import concurrent.futures as cf
import logging
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

from activevertex._checks import integer

logger = logging.getLogger("activevertex.ensemble")

#: Executors named by a string.
EXECUTORS = ("serial", "process", "thread")


class SerialExecutor(cf.Executor):
    """Runs each call in this process at submit time (debugging; breakpoints work)."""

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[override]
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except Exception as e:  # noqa: BLE001 - kept in the future, as a pool does
            fut.set_exception(e)
        return fut


class Pool:
    """The executor in use; owns (and can rebuild after a crash) a pool it created."""

    def __init__(self, executor: Any, factory: Callable[[], Any] | None):
        self.executor = executor
        self.factory = factory
        self.generation = 0

    def submit(self, *args: Any) -> tuple[Any, int]:
        try:
            return self.executor.submit(*args), self.generation
        except cf.BrokenExecutor as e:
            if self.factory is None:
                fut: cf.Future = cf.Future()
                fut.set_exception(e)
                return fut, self.generation
            self.rebuild(self.generation)
            return self.executor.submit(*args), self.generation

    def rebuild(self, generation: int) -> None:
        if self.factory is not None and generation == self.generation:
            logger.warning("ensemble: the worker pool broke (a worker died); starting a new one")
            self.executor.shutdown(wait=False, cancel_futures=True)
            self.executor = self.factory()
            self.generation += 1

    def shutdown(self, cancel: bool) -> None:
        if self.factory is not None:
            self.executor.shutdown(wait=True, cancel_futures=cancel)


def wait_any(futures: Sequence[Any]) -> list[Any]:
    if all(isinstance(f, cf.Future) for f in futures):
        finished, _ = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
        return list(finished)
    if not all(callable(getattr(f, "done", None)) for f in futures):
        return [futures[0]]  # no done(): block on the oldest
    while True:
        done = [f for f in futures if f.done()]
        if done:
            return done
        time.sleep(0.02)


def resolve(executor: Any, workers: int | None) -> tuple[Any, Callable[[], Any] | None, str, int | None]:
    """(executor, factory if owned, label, max in flight)."""
    if workers is not None:
        integer("workers", workers, minimum=1)
    if executor is None:
        executor = "serial" if workers == 1 else "process"
    if isinstance(executor, str):
        if executor == "serial":
            return SerialExecutor(), None, "serial", 1
        if executor == "process":
            def factory() -> Any:
                return cf.ProcessPoolExecutor(max_workers=workers)
            return factory(), factory, f"process pool ({workers or os.cpu_count()} workers)", None
        if executor == "thread":
            def factory() -> Any:
                return cf.ThreadPoolExecutor(max_workers=workers)
            return factory(), factory, f"thread pool ({workers or 'default'} workers)", None
        raise ValueError(f"executor must be one of {EXECUTORS}, an Executor or a dask Client, got {executor!r}")
    if workers is not None:
        raise ValueError("workers applies only to executor=None, 'process' or 'thread'; "
                         "size your own executor instead")
    if callable(getattr(executor, "get_executor", None)) and callable(getattr(executor, "submit", None)):
        # a dask.distributed Client: pure=False, so that a retry is a new task
        return executor.get_executor(pure=False), None, f"dask client {executor!r}", None
    if not callable(getattr(executor, "submit", None)):
        raise TypeError(f"executor must have a submit() method (a concurrent.futures.Executor or a "
                        f"dask Client) or be one of {EXECUTORS}, got {executor!r}")
    return executor, None, type(executor).__name__, None

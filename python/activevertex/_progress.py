"""Progress bars (tqdm) that follow the logging configuration, and progress across processes.

Bars are shown when the ``activevertex.progress`` logger is enabled for INFO: the command
line enables it (``--quiet`` does not); library use with the default logging configuration
(WARNING) shows none. ``logging.getLogger("activevertex.progress").setLevel(logging.INFO)``
turns them on in a script or notebook.

Across processes (``activevertex reproduce``): when the environment variable
``ACTIVEVERTEX_PROGRESS_DIR`` names a directory, every bar not explicitly disabled also
reports its state, at most once a second and when it closes, to a small JSON file of its
process there (labelled by ``ACTIVEVERTEX_PROGRESS_LABEL``, e.g. the figure), whether or not
it is shown. A :class:`Watcher` in the parent process reads them: a line per finished bar
(task) and one overall bar that moves with every report.
"""

from __future__ import annotations

import itertools
import json
import logging
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any

LOGGER = logging.getLogger("activevertex.progress")
DIR_ENV = "ACTIVEVERTEX_PROGRESS_DIR"
LABEL_ENV = "ACTIVEVERTEX_PROGRESS_LABEL"


def enabled() -> bool:
    """Whether progress bars are on (see the module docstring)."""
    return LOGGER.isEnabledFor(logging.INFO)


def bar(total: float, desc: str, unit: str = "it", enable: bool | None = None) -> Any:
    """A tqdm bar, disabled unless :func:`enabled` (or ``enable``) says otherwise; reported to
    ``ACTIVEVERTEX_PROGRESS_DIR`` if that is set and ``enable`` is not ``False``."""
    from tqdm.auto import tqdm

    on = enabled() if enable is None else enable
    b = tqdm(total=total, desc=desc, unit=unit, leave=False, disable=not on, dynamic_ncols=True)
    d = os.environ.get(DIR_ENV)
    if d and enable is not False:
        return _Reported(b, _reporter(d), desc, unit, float(total))
    return b


# ---- reporting side (any process) -------------------------------------------------------------
class _Reporter:
    """This process's bars, written to ``<dir>/<label>-<pid>.json`` (atomically)."""

    def __init__(self, d: str) -> None:
        self.label = os.environ.get(LABEL_ENV, "")
        self.path = Path(d) / f"{self.label or 'run'}-{os.getpid()}.json"
        self.bars: dict[int, dict[str, Any]] = {}
        self.keys = itertools.count()
        self.last = 0.0
        self.lock = threading.Lock()

    def report(self, key: int, state: dict[str, Any], force: bool) -> None:
        with self.lock:
            self.bars[key] = state
            now = time.monotonic()
            if not force and now - self.last < 1.0:
                return
            self.last = now
            from activevertex import _files

            try:
                _files.write_text(self.path, json.dumps({"label": self.label, "bars": list(self.bars.values())}))
            except OSError:  # progress is never worth failing a run for
                pass


_REPORTERS: dict[tuple[str, int, str], _Reporter] = {}


def _reporter(d: str) -> _Reporter:
    key = (d, os.getpid(), os.environ.get(LABEL_ENV, ""))
    if key not in _REPORTERS:
        _REPORTERS[key] = _Reporter(d)
    return _REPORTERS[key]


class _Reported:
    """A tqdm bar that also reports its state (see the module docstring)."""

    def __init__(self, b: Any, reporter: _Reporter, desc: str, unit: str, total: float) -> None:
        self._bar, self._rep, self._key = b, reporter, next(reporter.keys)
        self._state: dict[str, Any] = {"desc": desc, "unit": unit, "total": total, "n": 0.0, "start": time.time(),
                       "done": False}
        self._rep.report(self._key, dict(self._state, now=time.time()), force=True)

    def update(self, n: float = 1) -> None:
        self._bar.update(n)
        self._state["n"] += float(n)  # a disabled tqdm does not count
        self._rep.report(self._key, dict(self._state, now=time.time()), force=False)

    def set_postfix(self, **kwargs: Any) -> None:
        """The tqdm bar's ``set_postfix`` (shown only)."""
        self._bar.set_postfix(**kwargs)

    def close(self) -> None:
        self._bar.close()
        if not self._state["done"]:
            self._state["done"] = True
            self._rep.report(self._key, dict(self._state, now=time.time()), force=True)

    def __enter__(self) -> _Reported:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def n(self) -> float:
        """Progress so far (counted here: a disabled tqdm does not count)."""
        return float(self._state["n"])

    def __getattr__(self, name: str) -> Any:
        return getattr(self._bar, name)


# ---- watching side (the parent) -----------------------------------------------------------------
def _duration(s: float) -> str:
    return f"{s:.0f} s" if s < 90 else f"{s / 60:.1f} min" if s < 5400 else f"{s / 3600:.1f} h"


class Watcher:
    """Follow the reports in ``directory``: :meth:`poll` returns a line per bar that finished
    since the last call and updates the overall bar (tasks done, counting running ones by their
    fraction; per label: finished/seen, and the longest estimated time left of its running
    tasks). :meth:`start` polls every ``interval`` seconds on a thread until :meth:`stop`."""

    def __init__(self, directory: str | os.PathLike[str], *, enable: bool = True, interval: float = 2.0) -> None:
        from tqdm.auto import tqdm

        self.dir = Path(directory)
        self.interval = interval
        self.finished: set[tuple[str, int]] = set()
        self.bar = tqdm(total=0, desc="tasks", unit="task", disable=not enable, dynamic_ncols=True,
                        bar_format="{desc}: {n:.1f}/{total} [{elapsed}] {postfix}")
        self.enable = enable
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def poll(self) -> list[str]:
        """Read the reports once; print and return the lines of newly finished tasks."""
        lines: list[str] = []
        labels: dict[str, tuple[int, int, float]] = {}
        n, total = 0.0, 0
        for f in sorted(self.dir.glob("*.json")):
            try:
                doc = json.loads(f.read_text())
            except (OSError, ValueError):
                continue
            label = doc.get("label") or "run"
            seen, done, left = labels.get(label, (0, 0, 0.0))
            for i, b in enumerate(doc.get("bars", [])):
                total += 1
                frac = min(1.0, b["n"] / b["total"]) if b["total"] else 1.0
                elapsed = b["now"] - b["start"]
                seen += 1
                if b["done"]:
                    done += 1
                    n += 1
                    if (f.name, i) not in self.finished:
                        self.finished.add((f.name, i))
                        lines.append(f"{label} · {b['desc']}: {b['n']:g}/{b['total']:g} {b['unit']} done in "
                                     f"{_duration(elapsed)}")
                else:
                    n += frac
                    if frac > 0:
                        left = max(left, elapsed * (1 - frac) / frac - (time.time() - b["now"]))
            labels[label] = (seen, done, left)
        for line in lines:
            if self.enable:
                self.bar.write(line, file=sys.stderr)
            LOGGER.debug(line)
        self.bar.total = total
        self.bar.n = n
        self.bar.set_postfix_str(" · ".join(
            f"{k} {d}/{s}" + (f" (~{_duration(max(0.0, t))} left in running)" if d < s and t > 0 else "")
            for k, (s, d, t) in sorted(labels.items())), refresh=False)
        self.bar.refresh()
        return lines

    def start(self) -> Watcher:
        """Poll on a daemon thread."""
        def loop() -> None:
            while not self._stop.wait(self.interval):
                self.poll()

        self._thread = threading.Thread(target=loop, name="activevertex-progress", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop polling, read the reports a last time and close the bar."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.poll()
        self.bar.close()

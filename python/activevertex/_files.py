"""Atomic output files: the one helper every writer of the package uses.

A file is written to a new temporary file in the target's directory (same file system), then
flushed to disk (``fsync``) and moved over the target with :func:`os.replace`, so a reader
sees the previous complete file or the new complete one, never a half-written one. The
temporary file is created with mode ``0o666`` less the user's umask, as ``open()`` would create
the target, so outputs are as readable as any other file the user writes (``mkstemp``'s
``0o600`` would hide them from colleagues on a shared machine).
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["atomic_path", "commit", "save_figure", "temp_beside", "write_bytes", "write_text"]


def temp_beside(path: str | os.PathLike[str]) -> Path:
    """A new empty file next to ``path``, named ``.<name>.<random>.tmp<suffix>`` (the suffix
    kept, so writers that infer the format from it still do), mode ``0o666`` less the umask."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = target.parent / f".{target.name}.{secrets.token_hex(4)}.tmp{target.suffix}"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:  # pragma: no cover - 32 random bits
            continue
        os.close(fd)
        return tmp


def commit(tmp: str | os.PathLike[str], path: str | os.PathLike[str]) -> None:
    """fsync ``tmp``, move it over ``path`` atomically and make the rename durable."""
    target = Path(path)
    with open(tmp, "rb+") as f:
        os.fsync(f.fileno())
    os.replace(tmp, target)
    with contextlib.suppress(OSError):  # directories cannot be opened everywhere
        fd = os.open(target.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path``, on error it is removed.

    Examples
    --------
    >>> with atomic_path(target) as tmp:         # doctest: +SKIP
    ...     tmp.write_text("done")
    """
    tmp = temp_beside(path)
    try:
        yield tmp
        commit(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def save_figure(fig: Any, path: str | os.PathLike[str], **kwargs: Any) -> None:
    """``fig.savefig(path, **kwargs)`` atomically (the format from ``path``'s suffix)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip(".") or None, **kwargs)

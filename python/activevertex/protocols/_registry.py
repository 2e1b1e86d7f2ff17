"""The protocol registry: a protocol is declared once, where it is defined.

``@protocol(figure="fig1", policy="rewind")`` on a protocol function registers it under its
name; the scene parser (:data:`activevertex.scene.PROTOCOLS`), the command line (``activevertex
run --help``) and the figures (:func:`activevertex.figures.protocols_of`) read this registry,
so none of them keeps a list of its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["REGISTRY", "ProtocolSpec", "names", "protocol"]

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class ProtocolSpec:
    """A registered protocol: its function, the figure of the study it belongs to, and its
    divergence policy (:mod:`activevertex.protocols._runner`)."""

    name: str
    function: Callable[..., Any]
    figure: str
    policy: str


#: Every protocol, in the order of declaration (the figures' order).
REGISTRY: dict[str, ProtocolSpec] = {}


def protocol(*, figure: str, policy: str) -> Callable[[F], F]:
    """Register the decorated protocol function (returned unchanged)."""
    from activevertex.protocols._runner import POLICIES

    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {POLICIES}, got {policy!r}")

    def register(fn: F) -> F:
        if fn.__name__ in REGISTRY:
            raise ValueError(f"protocol {fn.__name__!r} is declared twice")
        REGISTRY[fn.__name__] = ProtocolSpec(fn.__name__, fn, figure, policy)
        return fn

    return register


def names() -> tuple[str, ...]:
    """Names of the registered protocols, by figure, in order of declaration."""
    import activevertex.protocols  # noqa: F401  (importing the package registers them all)

    specs = sorted(REGISTRY.values(), key=lambda s: s.figure)
    return tuple(s.name for s in specs)

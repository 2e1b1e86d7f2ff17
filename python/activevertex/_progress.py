"""Progress bars (tqdm) that follow the logging configuration.

Bars are shown when the ``activevertex.progress`` logger is enabled for INFO: the command
line enables it (``--quiet`` does not); library use with the default logging configuration
(WARNING) shows none. ``logging.getLogger("activevertex.progress").setLevel(logging.INFO)``
turns them on in a script or notebook.
"""

from __future__ import annotations

import logging
from typing import Any

LOGGER = logging.getLogger("activevertex.progress")


def enabled() -> bool:
    """Whether progress bars are on (see the module docstring)."""
    return LOGGER.isEnabledFor(logging.INFO)


def bar(total: float, desc: str, unit: str = "it", enable: bool | None = None) -> Any:
    """A tqdm bar, disabled unless :func:`enabled` (or ``enable``) says otherwise."""
    from tqdm.auto import tqdm

    on = enabled() if enable is None else enable
    return tqdm(total=total, desc=desc, unit=unit, leave=False, disable=not on, dynamic_ncols=True)

"""Progress bars for long jobs: one wrapper around tqdm, written to stderr.

Set ``TEEMESH_PROGRESS=0`` to silence them (tests do); they are also off when
stderr is not a terminal unless ``TEEMESH_PROGRESS=1``.
"""

from __future__ import annotations

import os
import sys

from tqdm.auto import tqdm

__all__ = ["progress", "enabled"]


def enabled() -> bool:
    """Whether progress bars are shown (``TEEMESH_PROGRESS``, else: stderr is a terminal)."""
    flag = os.environ.get("TEEMESH_PROGRESS")
    if flag is not None:
        return flag not in ("0", "", "false", "no")
    return sys.stderr.isatty()


def progress(iterable=None, *, total: int | None = None, desc: str | None = None, unit: str = "it"):
    """A tqdm bar over ``iterable`` (or a manual bar with ``total``), disabled when not :func:`enabled`."""
    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr, disable=not enabled(),
                dynamic_ncols=True, leave=False)

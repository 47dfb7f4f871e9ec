"""Small helpers shared by the subcommand modules (not a subcommand itself)."""

from __future__ import annotations

import os
import sys

__all__ = ["fail", "no_action", "usage", "writable_target", "writable_folder"]


def fail(e) -> int:
    """Print a :class:`teemesh.errors.TeemeshError` (message and hint) to stderr; exit status 2."""
    print(str(e), file=sys.stderr)
    return 2


def no_action(parser) -> int:
    """A command group called without its action: its help to stderr; exit status 2."""
    parser.print_help(sys.stderr)
    return 2


def usage(command: str, message: str) -> int:
    """``teemesh COMMAND: error: MESSAGE`` to stderr; exit status 2."""
    print(f"teemesh {command}: error: {message}", file=sys.stderr)
    return 2


def writable_target(path, force: bool) -> str | None:
    """Why ``path`` may not be written (an existing file without ``--force``, or
    anything but a regular file), or None (:func:`teemesh._files.check_target`)."""
    from .._files import check_target
    from ..errors import OutputFileError

    try:
        check_target(path, force)
    except OutputFileError as e:
        return e.message + (" (pass --force to overwrite it)" if os.path.isfile(path) else "")
    return None


def writable_folder(path) -> str | None:
    """Why the folder ``path`` cannot be created or written (checked before any slow work), or None."""
    from pathlib import Path

    p = Path(path).absolute()
    if p.exists() and not p.is_dir():
        return f"{path} exists and is not a folder"
    while not p.exists():
        p = p.parent
    if not p.is_dir() or not os.access(p, os.W_OK | os.X_OK):
        return f"{path}: {p} is not a writable folder"
    return None

"""Small helpers shared by the subcommand modules (not a subcommand itself)."""

from __future__ import annotations

import sys

__all__ = ["fail", "no_action", "usage"]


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

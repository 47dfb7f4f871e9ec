"""The ``teemesh`` command line: the top-level parser and the dispatch to the
subcommands of :mod:`teemesh.commands`.

Exit status: 0 success (for ``info``: the mesh is FEQ), 1 a readable input
that fails the check, 2 unreadable input or bad usage. No input produces a
Python traceback.
"""

from __future__ import annotations

import argparse
import sys

from .entry import ArgumentParser, add_debug_flag, guarded

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The ``teemesh`` parser: every command of :data:`teemesh.commands.MODULES`, ``--debug`` on each."""
    parser = ArgumentParser(prog="teemesh", description="Text Encoded Extrusions: FEQ quad meshes as extrusion programs.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    for module in _command_modules():
        module.register(sub)
    _add_debug_everywhere(parser, top=True)
    return parser


def _add_debug_everywhere(parser: argparse.ArgumentParser, *, top: bool) -> None:
    """``--debug`` on the parser and on every subcommand's, at any depth."""
    add_debug_flag(parser, top=top)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in dict.fromkeys(action.choices.values()):
                _add_debug_everywhere(child, top=False)


def _command_modules():
    """The modules of :data:`teemesh.commands.MODULES`, each adding its subcommands
    through ``register(subparsers)``."""
    import importlib

    from . import commands

    return [importlib.import_module(f"{commands.__name__}.{name}") for name in commands.MODULES]


def main(argv: list[str] | None = None) -> int:
    """Run ``teemesh``; returns the exit status. Every error is one coded message
    (:func:`teemesh.entry.guarded`), the trace only with ``--debug``."""
    parser = build_parser()
    args = parser.parse_args(argv)             # bad usage: argparse exits with status 2
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    return guarded("teemesh", lambda: args.func(args), debug=args.debug)


if __name__ == "__main__":
    sys.exit(main())

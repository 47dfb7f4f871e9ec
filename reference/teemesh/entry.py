"""What every command-line entry point shares: one argparse parser class, one
top-level handler, ``--debug``, and argparse types that validate numbers.

:func:`guarded` runs a command so that no input produces a Python traceback: a
:class:`~teemesh.errors.TeemeshError` prints its coded message, a resource error
(``MemoryError``, ``RecursionError``, ``OverflowError``) or an OS error a coded
line of its own, and any other exception (a bug) ``error[TM-INTERNAL]`` with the
hint to rerun with ``--debug``, which prints the full trace instead. Exit status
2 for all of them, 130 on Ctrl-C. Warnings (NumPy's ``RuntimeWarning`` among
them) are silenced unless ``--debug``. Nothing here imports NumPy, so
``tee-check`` stays light.
"""

from __future__ import annotations

import argparse
import io
import math
import os
import sys
import traceback
import warnings

from .errors import TeemeshError

__all__ = ["MAX_ORDERS", "MAX_LEVELS", "INT_MAX", "ArgumentParser", "guarded", "add_debug_flag",
           "integer", "count", "positive", "int_range", "at_most", "finite", "positive_finite"]

#: Largest integer a numeric flag accepts (fits int64 arithmetic with room to spare).
INT_MAX = 2**62
#: Most ``--orders`` of a decomposition (each order is one more verified rebuild).
MAX_ORDERS = 100
#: Most Catmull-Clark ``--levels`` of ``teemesh dataset`` (x4 faces each).
MAX_LEVELS = 6


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0][:300] if text else type(e).__name__


class ArgumentParser(argparse.ArgumentParser):
    """argparse that exits with status 2 and a one-line message (after the usage) on bad usage."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _silence_stdout() -> None:
    """Point file descriptor 1 at the null device, so that writing to a closed pipe
    (``... | head``) raises no more errors; does nothing where that is impossible."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        pass


def guarded(prog: str, run, *, debug: bool = False) -> int:
    """Run ``run()`` (which returns an exit status) under the top-level handler.

    Parameters
    ----------
    prog : str
        Prefix of the messages (``teemesh``, ``tee-check``, ...).
    run : callable () -> int
    debug : bool
        Print the full trace of an unexpected exception, and let warnings through.

    Returns
    -------
    int
        ``run()``'s status, or 2 for any error it raised (130 for Ctrl-C).
    """
    with warnings.catch_warnings():
        if not debug:
            warnings.simplefilter("ignore")
        try:
            return run()
        except TeemeshError as e:
            print(str(e), file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"{prog}: interrupted", file=sys.stderr)
            return 130
        except BrokenPipeError:
            _silence_stdout()            # the reader went away (`... | head`): stop quietly
            return 2
        except (MemoryError, RecursionError, OverflowError) as e:
            if debug:
                traceback.print_exc()
            print(f"{prog}: error[TM-RESOURCE]: the input needs more resources than allowed "
                  f"({type(e).__name__}: {_first_line(e)})", file=sys.stderr)
            return 2
        except OSError as e:
            if debug:
                traceback.print_exc()
            where = f"{e.filename}: " if getattr(e, "filename", None) else ""
            print(f"{prog}: error[TM-OS]: {where}{e.strerror or _first_line(e)}", file=sys.stderr)
            return 2
        except Exception as e:           # a bug: still one coded line, the trace only on request
            if debug:
                traceback.print_exc()
            print(f"{prog}: error[TM-INTERNAL]: unexpected {type(e).__name__}: {_first_line(e)}\n"
                  f"  hint: this is a bug in teemesh; run again with --debug for the full trace", file=sys.stderr)
            return 2


def run_command(prog: str, parser: argparse.ArgumentParser, argv, run, *, intermixed: bool = False) -> int:
    """Parse ``argv`` and return ``run(args)`` under :func:`guarded` (``--debug`` where the parser has it).

    Bad usage returns argparse's status (2) with its message; ``intermixed`` parses options and
    positionals in any order (``parse_intermixed_args``).
    """
    try:
        args = (parser.parse_intermixed_args if intermixed else parser.parse_args)(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    return guarded(prog, lambda: run(args), debug=getattr(args, "debug", False))


def add_debug_flag(parser: argparse.ArgumentParser, *, top: bool = True) -> None:
    """``--debug`` on ``parser`` (a subparser's flag does not reset the top-level one)."""
    parser.add_argument("--debug", action="store_true", default=False if top else argparse.SUPPRESS,
                        help="print the full trace of an internal error and show warnings")


def integer(text: str) -> int:
    """An integer of at most :data:`INT_MAX` in magnitude."""
    t = text.strip()
    if not t.lstrip("+-").isdigit() or len(t) > 20:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}")
    v = int(t, 10)
    if abs(v) > INT_MAX:
        raise argparse.ArgumentTypeError(f"{text!r} is too large (at most {INT_MAX})")
    return v


def count(text: str) -> int:
    """An integer >= 0 (seeds, ids)."""
    v = integer(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must not be negative: {text!r}")
    return v


def positive(text: str) -> int:
    """An integer >= 1."""
    v = integer(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return v


def int_range(lo: int, hi: int):
    """The argparse type of an integer in ``[lo, hi]``."""
    def bounded(text: str) -> int:
        v = integer(text)
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is not in [{lo}, {hi}] (see the table of limits)")
        return v
    bounded.__name__ = f"integer in [{lo}, {hi}]"
    return bounded


def at_most(maximum: int):
    """The argparse type of an integer in ``[1, maximum]``."""
    return int_range(1, maximum)


def finite(text: str) -> float:
    """A finite float (no NaN, no infinity)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return v


def positive_finite(text: str) -> float:
    """A finite float > 0."""
    v = finite(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return v

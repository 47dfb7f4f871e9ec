"""Check TEE files: syntax and static semantics (:func:`check`); ``tee-check``.

:func:`main` is the ``tee-check`` command, also run by ``python -m
teemesh.tee.check`` (the module :mod:`teemesh.tee.check` only forwards to it,
so that importing the package does not import the module ``-m`` runs).

::

    tee-check FILE... [--json] [--codebook-size K] [--max-file-bytes N]
              [--max-tokens N] [--max-extrusions N] [--max-loop-ids N]
              [--max-output-faces N] [--max-diagnostics N]

``FILE`` may be ``-`` for standard input. Exit status: 0 every file is
valid, 1 some file is invalid, 2 bad usage or an unreadable file. No input
produces a Python traceback. ``--json`` prints one object
``{"files": [{"path", "valid", "diagnostics": [{"code", "message", "line",
"col", "hint"}], "extrusions", "tokens", "remembered"}]}``; an unreadable
file has ``"error"`` (its message) instead of diagnostics.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
from dataclasses import dataclass, fields

from .diagnostics import Diagnostic, Sink
from .limits import DEFAULT_LIMITS, Limits
from .nodes import Program
from .syntax import parse_partial
from .validate import validate_body, validate_header

__all__ = ["CheckResult", "check", "read_source", "main"]


@dataclass(frozen=True)
class CheckResult:
    """Outcome of :func:`check` for one file.

    Attributes
    ----------
    path : str or None
    program : Program or None
        The syntax tree if the file has no syntax error (it may still have
        semantic errors: see ``valid``).
    diagnostics : tuple of Diagnostic
        Sorted by position; empty iff the file is valid.
    tokens : int
        Tokens read, directive words included.
    extrusions : int
        ``E<k>`` tokens read.
    remembered : tuple of int or None
        Remembered extrusions (0 first) when the body's semantics were
        checked, else None.
    """

    path: str | None
    program: Program | None
    diagnostics: tuple[Diagnostic, ...]
    tokens: int
    extrusions: int
    remembered: tuple[int, ...] | None

    @property
    def valid(self) -> bool:
        """No diagnostic of severity ``error``."""
        return not any(d.severity == "error" for d in self.diagnostics)

    def to_dict(self) -> dict:
        """The ``--json`` object of this file."""
        return {"path": self.path, "valid": self.valid,
                "diagnostics": [d.to_dict() for d in self.diagnostics],
                "extrusions": self.extrusions, "tokens": self.tokens,
                "remembered": list(self.remembered) if self.remembered is not None else None}


def check(source: bytes | str, *, path: str | None = None, limits: Limits = DEFAULT_LIMITS,
          codebook_size: int | None = None, codebook_sha256: str | None = None) -> CheckResult:
    """Check one TEE file's syntax and static semantics.

    Parameters
    ----------
    source : bytes or str
        File contents (bytes must be UTF-8).
    path : str, optional
        Only recorded in the result.
    limits : Limits
    codebook_size : int, optional
        Records K of the codebook to be used; ``E<k>`` needs ``k < K`` and a
        ``%codebook`` directive must agree (``TEE-E034``).
    codebook_sha256 : str, optional
        64 hex digits of the codebook file's SHA-256; a ``%codebook``
        directive must agree.

    Returns
    -------
    CheckResult
        Never raises for any ``source``.

    Notes
    -----
    Header checks always run; the body's semantic checks run only when the
    body has no lexical or grammar error (so that a recovered parse does not
    produce follow-on errors) and reading was not stopped by a limit.
    """
    p = parse_partial(source, limits=limits)
    sink: Sink = p.sink
    remembered = None
    if not p.stopped:
        K = validate_header(p.header, sink, codebook_size=codebook_size, codebook_sha256=codebook_sha256)
        if p.body_ok:
            remembered = validate_body(p.steps, sink, codebook_size=K, limits=limits)
    return CheckResult(path, p.program, sink.result(), p.tokens, p.extrusions, remembered)


def read_source(path: str, limits: Limits = DEFAULT_LIMITS) -> bytes:
    """Read at most ``max_file_bytes + 1`` bytes of ``path`` (``-``: stdin).

    Raises
    ------
    OSError
        The file cannot be read.
    """
    if path == "-":
        return sys.stdin.buffer.read(limits.max_file_bytes + 1)
    with open(path, "rb") as fh:
        return fh.read(limits.max_file_bytes + 1)


class _Parser(argparse.ArgumentParser):
    """argparse that exits with status 2 and a one-line message on bad usage."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive(text: str) -> int:
    try:
        v = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return v


def add_limit_options(parser: argparse.ArgumentParser) -> None:
    """``--max-file-bytes`` ... ``--max-diagnostics``, one per :class:`Limits` field."""
    for f in fields(Limits):
        parser.add_argument("--" + f.name.replace("_", "-"), type=_positive, metavar="N",
                            default=getattr(DEFAULT_LIMITS, f.name),
                            help=f"limit {f.name} (default {getattr(DEFAULT_LIMITS, f.name)})")


def limits_from_args(args) -> Limits:
    """The :class:`Limits` given by :func:`add_limit_options` options."""
    return Limits(**{f.name: getattr(args, f.name) for f in fields(Limits)})


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tee-check", description="Check TEE 1.0 files: syntax and static semantics.")
    parser.add_argument("files", nargs="+", metavar="FILE", help="TEE file ('-': standard input)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--codebook-size", type=_positive, metavar="K",
                        help="number of codebook records: E<k> needs k < K")
    add_limit_options(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``tee-check``; returns the exit status (0 valid, 1 invalid, 2 usage/I/O)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    try:
        return _run(args)
    except BrokenPipeError:
        # the reader went away (e.g. `tee-check *.tee | head`): stop quietly
        _silence_stdout()
        return 2


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        pass


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _run(args) -> int:
    limits = limits_from_args(args)
    status = 0
    reports = []
    for path in args.files:
        try:
            data = read_source(path, limits)
        except OSError as exc:
            msg = f"{path}: cannot read: {exc.strerror or exc}"
            reports.append({"path": path, "valid": False, "error": msg, "diagnostics": [],
                            "extrusions": None, "tokens": None, "remembered": None})
            if not args.json:
                print(f"tee-check: {msg}", file=sys.stderr)
            status = 2
            continue
        shown = "<stdin>" if path == "-" else path
        res = check(data, path=shown, limits=limits, codebook_size=args.codebook_size)
        reports.append(res.to_dict())
        if not res.valid:
            status = max(status, 1)
        if not args.json:
            for d in res.diagnostics:
                print(d.render(shown))
            if res.valid:
                r = res.remembered or ()
                rem = " ".join(f"P{n}" for n in r) if len(r) <= 12 else \
                    " ".join(f"P{n}" for n in r[:6]) + f" ... P{r[-1]} ({len(r)} in all)"
                print(f"{shown}: valid, {_plural(res.extrusions, 'extrusion')}, {_plural(res.tokens, 'token')}, "
                      f"remembered {rem}")
            else:
                print(f"{shown}: invalid, {_plural(len(res.diagnostics), 'error')}")
    if args.json:
        print(json.dumps({"files": reports}, sort_keys=True))
    return status

"""Small helpers shared by the subcommand modules (not a subcommand itself)."""

from __future__ import annotations

import os
import sys

__all__ = ["encoding_options", "fail", "no_action", "usage", "writable_target", "writable_folder", "refuse_existing", "read_feq",
           "write_text"]


def fail(e) -> int:
    """Print a :class:`teemesh.errors.TeemeshError` (message and hint) to stderr; exit status 2."""
    print(str(e), file=sys.stderr)
    return 2


def no_action(parser) -> int:
    """A command group called without its action: its help to stderr; exit status 2."""
    parser.print_help(sys.stderr)
    return 2


def usage(command: str, message: str, hint: str | None = None) -> int:
    """``teemesh COMMAND: error: MESSAGE`` (and ``  hint: HINT``) to stderr: bad usage, as
    argparse reports it; exit status 2."""
    print(f"teemesh {command}: error: {message}" + (f"\n  hint: {hint}" if hint else ""), file=sys.stderr)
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


def refuse_existing(paths, force: bool) -> None:
    """Raise unless every path (None: skipped) may be written: nothing a user has is
    overwritten without ``force``, and nothing but a regular file is replaced even with
    it (:func:`teemesh._files.check_target`).

    Raises
    ------
    teemesh.errors.TeemeshError
        ``path exists`` (hint: ``--force``); with ``force``, the
        :class:`~teemesh.errors.OutputFileError` of a target that is not a regular file.
    """
    from .._files import check_target
    from ..errors import OutputFileError, TeemeshError

    for path in paths:
        if path is None:
            continue
        try:
            check_target(path, force)
        except OutputFileError:
            if force:
                raise
            raise TeemeshError(f"{path} exists", hint="pass --force to overwrite it") from None


def read_feq(path: str):
    """``(QuadMesh, None)`` for an FEQ mesh file, or ``(None, exit status)`` with the
    message printed to stderr: 2 unreadable, 1 a mesh that is not FEQ."""
    from ..errors import TeemeshError
    from ..mesh.feq import check_feq
    from ..mesh.io import read_mesh

    try:
        V, F = read_mesh(path)
    except TeemeshError as e:
        print(str(e), file=sys.stderr)
        return None, 2
    report = check_feq(V, F)
    if not report.feq:
        v = report.violation
        print(f"{path}: not an FEQ mesh: {v.kind}: {v.message}", file=sys.stderr)
        return None, 1
    return report.mesh, None


def write_text(path, text: str, overwrite: bool) -> None:
    """Write ``text`` as UTF-8, atomically (:func:`teemesh._files.atomic_write`)."""
    from .._files import atomic_write

    atomic_write(path, text.encode("utf-8"), overwrite=overwrite)


def encoding_options(parser) -> None:
    """``--encoding`` and ``--candidates`` (:mod:`teemesh.codebook.assign`)."""
    from ..codebook.assign import DEFAULT_CANDIDATES, ENCODINGS
    from ..entry import count

    parser.add_argument("--encoding", choices=ENCODINGS, default=ENCODINGS[0],
                        help="choose each step's record by building beside the mesh's own records "
                             "(closed-loop, default) or by the nearest centroid alone (nearest)")
    parser.add_argument("--candidates", type=count, default=DEFAULT_CANDIDATES, metavar="M",
                        help="records tried per step by closed-loop (default %(default)s)")

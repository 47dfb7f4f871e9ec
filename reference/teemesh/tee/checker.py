"""Check TEE files: syntax and static semantics (:func:`check`); ``tee-check``.

:func:`main` is the ``tee-check`` command, also run by ``python -m
teemesh.tee.check`` (the module :mod:`teemesh.tee.check` only forwards to it,
so that importing the package does not import the module ``-m`` runs).

::

    tee-check FILE... [--json] [--codebook-size K | --codebook CB]
              [--build [--seed MESH] [--out OBJ [--force]]]
              [--max-file-bytes N] [--max-tokens N] [--max-extrusions N]
              [--max-loop-ids N] [--max-output-faces N] [--max-diagnostics N]

``FILE`` may be ``-`` for standard input. Exit status: 0 every file is
valid (and, with ``--build``, built into an FEQ mesh), 1 some file is
invalid or cannot be built, 2 bad usage or an unreadable file (a TEE file,
the codebook, the seed mesh, or an output that cannot be written). No input
produces a Python traceback. ``--json`` prints one object
``{"files": [{"path", "valid", "diagnostics": [{"code", "message", "line",
"col", "hint"}], "extrusions", "tokens", "remembered"}]}``; an unreadable
file has ``"error"`` (its message) instead of diagnostics.

``--codebook CB`` loads a codebook (an NPZ of
:func:`teemesh.geometry.records.save_records`, or the JSON of
:func:`~teemesh.geometry.records.records_to_json`): its size bounds
``E<k>`` and its checksum (:func:`~teemesh.geometry.records.records_checksum`)
must equal a ``%codebook`` directive's. An unusable codebook is
``TEE-E093``, exit status 2 (with ``--json``: a top-level ``"error"``
object ``{"code", "message"}`` and no files). ``--build`` (needs
``--codebook``) runs each valid file with :func:`teemesh.tee.execute.build`
and verifies the result with :func:`teemesh.mesh.check_feq`; each file's
JSON object then has ``"built": {"vertices", "faces", "feq"}`` (``null``
when nothing was built) and a build failure (``TEE-E090``..``TEE-E095``)
is one more diagnostic, making the file invalid. ``--seed MESH`` is the
base mesh of ``%seed mesh`` programs (read with
:func:`teemesh.mesh.io.read_mesh`). ``--out OBJ`` (one ``FILE`` only)
writes the built mesh with :func:`teemesh.mesh.io.write_mesh`, never over
an existing file unless ``--force``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import dataclass, fields

from ..entry import add_debug_flag, positive
from .diagnostics import Diagnostic, Pos, Sink
from .limits import DEFAULT_LIMITS, Limits
from .nodes import Program
from .syntax import parse_partial
from .validate import validate_body, validate_header

__all__ = ["CheckResult", "check", "read_source", "InputError", "LoadedCodebook", "load_codebook",
           "load_seed_mesh", "Built", "build_checked", "main"]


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
    """Read at most ``max_file_bytes + 1`` bytes of ``path`` (``-``: stdin), so that
    :func:`check` reports a larger file as ``TEE-E080``.

    The file is opened non-blocking and must be a regular file (no FIFO, device
    or folder; :mod:`teemesh.inputs`).

    Raises
    ------
    teemesh.inputs.InputFileError
        Missing, unreadable or not a regular file.
    OSError
        Reading failed.
    """
    from ..inputs import open_regular

    if path == "-":
        return sys.stdin.buffer.read(limits.max_file_bytes + 1)
    with open_regular(path, "program", limit=2**62) as fh:     # the size is TEE-E080's to report
        return fh.read(limits.max_file_bytes + 1)


# -- building (geometry imported lazily: checking alone needs no NumPy) -------------------

class InputError(Exception):
    """A codebook or seed mesh file that cannot be used (tools exit with status 2).

    Attributes
    ----------
    message : str
    code : str or None
        ``TEE-E093`` for a codebook, None for other files.
    """

    def __init__(self, message: str, code: str | None = None):
        super().__init__(message)
        self.message = message
        self.code = code


@dataclass(frozen=True)
class LoadedCodebook:
    """A codebook file's records and its checksum.

    Attributes
    ----------
    records : list of ExtrusionRecord
    sha256 : str
        64 hex digits of :func:`~teemesh.geometry.records.records_checksum`
        (what ``%codebook`` holds).
    """

    records: list
    sha256: str

    @property
    def size(self) -> int:
        return len(self.records)


def load_codebook(path) -> LoadedCodebook:
    """Load and validate a codebook: NPZ (``save_records``) or JSON (``records_to_json``).

    The format is chosen by content (an NPZ is a zip file, starting ``PK``).

    Raises
    ------
    InputError
        ``TEE-E093``: unreadable, malformed, or without records.
    """
    from ..errors import TeemeshError
    from ..geometry.records import load_records, records_checksum, records_from_json
    from ..inputs import INPUT_LIMITS, InputFileError, open_regular

    cap = INPUT_LIMITS["codebook"]
    try:
        with open_regular(path, "codebook") as fh:
            head = fh.read(4)
            data = None if head.startswith(b"PK") else head + fh.read(cap + 1)
    except InputFileError as exc:
        raise InputError(f"cannot read the codebook: {exc.message}", "TEE-E093") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the codebook: {exc.strerror or exc}", "TEE-E093") from None
    except MemoryError:
        raise InputError(f"{path}: not enough memory to read the codebook", "TEE-E093") from None
    if data is not None and len(data) > cap:
        raise InputError(f"{path}: the codebook is larger than the limit of {cap} bytes", "TEE-E093")
    try:
        if data is None:
            records, _ = load_records(path)
        else:
            records = records_from_json(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"{path}: the codebook is neither an NPZ file nor UTF-8 JSON", "TEE-E093") from None
    except TeemeshError as exc:
        raise InputError(f"{path}: not a valid codebook: {exc.message}", "TEE-E093") from None
    except (ValueError, TypeError, KeyError, IndexError, OSError) as exc:
        raise InputError(f"{path}: not a valid codebook: {exc}", "TEE-E093") from None
    except (RecursionError, OverflowError, MemoryError) as exc:
        raise InputError(f"{path}: not a valid codebook: too deep or too large ({type(exc).__name__})",
                         "TEE-E093") from None
    if not records:
        raise InputError(f"{path}: the codebook has no records", "TEE-E093")
    return LoadedCodebook(list(records), records_checksum(records).removeprefix("sha256:"))


def load_seed_mesh(path):
    """Read a base mesh for ``%seed mesh`` as a closed :class:`~teemesh.mesh.QuadMesh`.

    Raises
    ------
    InputError
        The file cannot be read, is not a closed, manifold quad mesh, or lies
        outside :data:`teemesh.mesh.scale.SCALE_RANGE`.
    """
    from ..errors import TeemeshError
    from ..mesh.halfedge import QuadMesh
    from ..mesh.io import read_mesh
    from ..mesh.scale import check_scale

    try:
        V, F = read_mesh(path)
    except TeemeshError as exc:
        raise InputError(f"cannot read the seed mesh: {exc.message}") from None
    try:
        mesh = QuadMesh(V, F)
    except TeemeshError as exc:
        raise InputError(f"{path}: the seed mesh is not a closed quad mesh: {exc.message}") from None
    try:
        check_scale(mesh.V, what=f"{path}: the seed mesh")
    except TeemeshError as exc:
        raise InputError(f"error[{exc.code}]: {exc.message}") from None
    return mesh


@dataclass(frozen=True)
class Built:
    """Outcome of :func:`build_checked`.

    Attributes
    ----------
    mesh : QuadMesh or None
        The built mesh (also when it is not FEQ); None if building failed.
    diagnostic : Diagnostic or None
        ``TEE-E090``..``TEE-E095`` (or ``TEE-E060``, ``TEE-E084``); None on success.
    feq : bool or None
        :func:`teemesh.mesh.check_feq`'s verdict on ``mesh``.
    """

    mesh: object
    diagnostic: Diagnostic | None
    feq: bool | None

    @property
    def ok(self) -> bool:
        return self.diagnostic is None

    def to_dict(self) -> dict | None:
        """``{"vertices", "faces", "feq"}`` or None when nothing was built."""
        if self.mesh is None:
            return None
        return {"vertices": int(self.mesh.n_vertices), "faces": int(self.mesh.n_faces), "feq": bool(self.feq)}


def build_checked(program: Program, codebook: LoadedCodebook | list, seed_mesh=None, *,
                  limits: Limits = DEFAULT_LIMITS) -> Built:
    """Build a program that passed :func:`check` and verify that the result is FEQ.

    Parameters
    ----------
    program : Program
    codebook : LoadedCodebook or list of ExtrusionRecord
    seed_mesh : QuadMesh, optional
        The base mesh of a ``%seed mesh`` program (ignored for built-in seeds).
    limits : Limits

    Returns
    -------
    Built
        A build failure is its diagnostic, never an exception; a result that
        is not FEQ is ``TEE-E095`` at the last ``E<k>`` (or at ``%seed``).
    """
    from ..mesh.feq import check_feq
    from .execute import BuildError, Seed, build

    records = codebook.records if isinstance(codebook, LoadedCodebook) else list(codebook)
    seed = None
    if seed_mesh is not None and program.header.seed.kind == "mesh":
        seed = Seed(seed_mesh, tuple(program.header.seed.faces), int(program.header.seed.ref))
    try:
        result = build(program, records, seed, limits=limits)
    except BuildError as exc:
        return Built(None, exc.diagnostic, None)
    report = check_feq(result.mesh.V, result.mesh.F)
    if report.feq:
        return Built(result.mesh, None, True)
    pos = next((st.pos for st in reversed(program.steps) if st.pos is not None), None) \
        or program.header.seed.pos or Pos(1, 1)
    v = report.violation
    diag = Diagnostic("TEE-E095", f"the built mesh is not FEQ: {v.kind}: {v.message}", pos.line, pos.col,
                      "a TEE program must build a closed FEQ quad mesh" if program.steps else
                      "this program makes no extrusion, so the result is the seed itself")
    return Built(result.mesh, diag, False)


class _Parser(argparse.ArgumentParser):
    """argparse that exits with status 2 and a one-line message on bad usage."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def add_limit_options(parser: argparse.ArgumentParser) -> None:
    """``--max-file-bytes`` ... ``--max-diagnostics``, one per :class:`Limits` field."""
    for f in fields(Limits):
        parser.add_argument("--" + f.name.replace("_", "-"), type=positive, metavar="N",
                            default=getattr(DEFAULT_LIMITS, f.name),
                            help=f"limit {f.name} (default {getattr(DEFAULT_LIMITS, f.name)})")


def limits_from_args(args) -> Limits:
    """The :class:`Limits` given by :func:`add_limit_options` options."""
    return Limits(**{f.name: getattr(args, f.name) for f in fields(Limits)})


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tee-check", description="Check TEE 1.0 files: syntax and static semantics; with --build, build them.")
    parser.add_argument("files", nargs="+", metavar="FILE", help="TEE file ('-': standard input)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--codebook-size", type=positive, metavar="K",
                        help="number of codebook records: E<k> needs k < K")
    parser.add_argument("--codebook", metavar="CB",
                        help="codebook file (.npz or .json): gives K and the checksum %%codebook must have")
    parser.add_argument("--build", action="store_true",
                        help="also build each valid file (needs --codebook) and check that the mesh is FEQ")
    parser.add_argument("--seed", metavar="MESH", help="base mesh (.obj, .off, .ply) of %%seed mesh programs")
    parser.add_argument("--out", metavar="OBJ", help="write the built mesh here (with --build and one FILE)")
    parser.add_argument("--force", action="store_true", help="let --out replace an existing file")
    add_limit_options(parser)
    add_debug_flag(parser)
    return parser


def _usage(message: str, hint: str | None = None) -> int:
    print(f"tee-check: error: {message}", file=sys.stderr)
    if hint:
        print(f"  hint: {hint}", file=sys.stderr)
    return 2


def _usage_problem(args) -> tuple[str, str | None] | None:
    if args.build and args.codebook is None:
        return "--build needs --codebook", "pass the codebook the programs use: --codebook CB (.npz or .json)"
    for opt, name in ((args.seed, "--seed"), (args.out, "--out")):
        if opt is not None and not args.build:
            return f"{name} needs --build", None
    if args.force and args.out is None:
        return "--force needs --out", None
    if args.out is not None:
        if len(args.files) != 1:
            return "--out needs exactly one FILE", "build the files one at a time"
        from ..mesh.io import SUPPORTED_FORMATS
        if os.path.splitext(args.out)[1].lower() not in SUPPORTED_FORMATS:
            return f"--out {args.out}: unsupported file extension", "use " + ", ".join(SUPPORTED_FORMATS)
    return None


def main(argv: list[str] | None = None) -> int:
    """Run ``tee-check``; returns the exit status (0 valid, 1 invalid, 2 usage/I/O)."""
    from ..entry import guarded

    try:
        args = build_parser().parse_intermixed_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    # every error is one coded line (a closed stdout, `tee-check *.tee | head`, stops quietly)
    return guarded("tee-check", lambda: _run(args), debug=args.debug)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _input_failure(args, exc: InputError) -> int:
    if args.json:
        print(json.dumps({"files": [], "error": {"code": exc.code, "message": exc.message}}, sort_keys=True))
    else:
        print(f"tee-check: {'error[' + exc.code + ']: ' if exc.code else ''}{exc.message}", file=sys.stderr)
    return 2


def _run(args) -> int:
    from ..inputs import InputFileError

    problem = _usage_problem(args)
    if problem is not None:
        return _usage(*problem)
    limits = limits_from_args(args)
    codebook = seed_mesh = None
    try:
        if args.codebook is not None:
            codebook = load_codebook(args.codebook)
        if args.seed is not None:
            seed_mesh = load_seed_mesh(args.seed)
    except InputError as exc:
        return _input_failure(args, exc)
    if codebook is not None and args.codebook_size is not None and args.codebook_size != codebook.size:
        return _usage(f"--codebook-size {args.codebook_size} but the codebook has {codebook.size} records")
    if args.out is not None and not args.force and os.path.lexists(args.out):
        return _input_failure(args, InputError(f"{args.out}: file exists; pass --force to replace it"))
    if args.out is not None:
        from .._files import check_target
        from ..errors import OutputFileError
        try:
            check_target(args.out, args.force)     # no device, FIFO or folder is replaced, even with --force
        except OutputFileError as exc:
            return _input_failure(args, InputError(exc.message))
    status = 0
    reports = []
    seed_used = False
    for path in args.files:
        try:
            data = read_source(path, limits)
        except (OSError, InputFileError) as exc:
            detail = exc.detail if isinstance(exc, InputFileError) else exc.strerror or exc
            msg = f"{path}: cannot read: {detail}"
            reports.append({"path": path, "valid": False, "error": msg, "diagnostics": [],
                            "extrusions": None, "tokens": None, "remembered": None})
            if not args.json:
                print(f"tee-check: {msg}", file=sys.stderr)
            status = 2
            continue
        shown = "<stdin>" if path == "-" else path
        res = check(data, path=shown, limits=limits,
                    codebook_size=codebook.size if codebook is not None else args.codebook_size,
                    codebook_sha256=codebook.sha256 if codebook is not None else None)
        report = res.to_dict()
        seed_used |= res.program is not None and res.program.header.seed.kind == "mesh"
        built = None
        if args.build:
            if res.valid:
                try:
                    built = build_checked(res.program, codebook, seed_mesh, limits=limits)
                except Exception as exc:           # a bug in the executor: still no traceback
                    msg = f"{shown}: internal error while building: {type(exc).__name__}: {exc}"
                    print(f"tee-check: {msg}", file=sys.stderr)
                    report.update(valid=False, error=msg, built=None)
                    reports.append(report)
                    status = 2
                    continue
                if built.diagnostic is not None:
                    report["valid"] = False
                    report["diagnostics"].append(built.diagnostic.to_dict())
            report["built"] = built.to_dict() if built is not None else None
        reports.append(report)
        if not report["valid"]:
            status = max(status, 1)
        if built is not None and built.ok and args.out is not None:
            try:
                from ..mesh.io import write_mesh
                write_mesh(args.out, built.mesh.V, built.mesh.F, overwrite=args.force)
            except Exception as exc:               # MeshIOError, or an OS error it did not wrap
                return _input_failure(args, InputError(f"cannot write the mesh: {getattr(exc, 'message', exc)}"))
            report["out"] = args.out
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
            if built is not None:
                if built.diagnostic is not None:
                    print(built.diagnostic.render(shown))
                if built.ok:
                    where = f", written to {args.out}" if args.out is not None else ""
                    nv = built.mesh.n_vertices
                    print(f"{shown}: built {nv} {'vertex' if nv == 1 else 'vertices'}, "
                          f"{_plural(built.mesh.n_faces, 'face')}, FEQ{where}")
                else:
                    print(f"{shown}: cannot be built, 1 error")
    if seed_mesh is not None and not seed_used:
        print(f"tee-check: note: --seed {args.seed} is unused: no program starts from %seed mesh", file=sys.stderr)
    if args.json:
        print(json.dumps({"files": reports}, sort_keys=True))
    return status

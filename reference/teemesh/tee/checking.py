"""Check TEE files: syntax and static semantics (:func:`check`), and the inputs of a
build: the codebook, the seed mesh, and building a checked program into an FEQ mesh.

:func:`check` needs no NumPy; :func:`load_codebook`, :func:`load_seed_mesh` and
:func:`build_checked` import the geometry when called. The ``tee-check`` command
is :mod:`teemesh.tee.check_cli`.

``load_codebook`` reads a codebook: an NPZ of
:func:`teemesh.geometry.records.save_records`, or the JSON of
:func:`~teemesh.geometry.records.records_to_json`; its size bounds ``E<k>`` and
its checksum (:func:`~teemesh.geometry.records.records_checksum`) must equal a
``%codebook`` directive's. An unusable codebook is :class:`InputError`
``TEE-E093``. :func:`build_checked` runs a valid program with
:func:`teemesh.tee.execute.build` and verifies the result with
:func:`teemesh.mesh.check_feq`; a build failure (``TEE-E090``..``TEE-E095``) is a
diagnostic, never an exception.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from ..checksums import sha256_hex
from ..errors import TeemeshError
from .diagnostics import Diagnostic, Pos, Sink
from .limits import DEFAULT_LIMITS, Limits
from .nodes import Program
from .syntax import parse_partial
from .validate import validate_body, validate_header

__all__ = ["CheckResult", "check", "read_source", "InputError", "LoadedCodebook", "load_codebook",
           "load_seed_mesh", "Built", "build_checked"]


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


# -- the inputs of a build (geometry imported lazily: checking alone needs no NumPy) --------

class InputError(TeemeshError):
    """A codebook, seed mesh or output file that cannot be used (tools exit with status 2).

    ``code`` is ``TEE-E093`` for a codebook, the code of the error it wraps for a
    seed mesh (``TM-IO``, ``TM-MESH``, ``TM-SCALE``), else ``TM-INPUT``.
    """

    code = "TM-INPUT"

    def __init__(self, message: str, code: str | None = None, *, hint: str | None = None):
        super().__init__(message, hint=hint)
        if code is not None:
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


def load_codebook(path, *, data: bytes | None = None) -> LoadedCodebook:
    """Load and validate a codebook: NPZ (``save_records``) or JSON (``records_to_json``), from the
    file ``path`` or from its bytes ``data`` already read (``path`` then names it in messages).

    The format is chosen by content (an NPZ is a zip file, starting ``PK``).

    Raises
    ------
    InputError
        ``TEE-E093``: unreadable, malformed, or without records.
    """
    from ..geometry.records import load_records, records_checksum, records_from_json
    from ..inputs import INPUT_LIMITS, InputFileError, open_regular

    cap = INPUT_LIMITS["codebook"]
    npz = data
    try:
        if data is None:
            with open_regular(path, "codebook") as fh:
                head = fh.read(4)
                data = None if head.startswith(b"PK") else head + fh.read(cap + 1)
        elif data.startswith(b"PK"):
            data = None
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
            records, _ = load_records(path, data=npz)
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
    return LoadedCodebook(list(records), sha256_hex(records_checksum(records)))


def load_seed_mesh(path):
    """Read a base mesh for ``%seed mesh`` as a closed :class:`~teemesh.mesh.QuadMesh`.

    Raises
    ------
    InputError
        The file cannot be read, is not a closed, manifold quad mesh, or lies
        outside :data:`teemesh.mesh.scale.SCALE_RANGE`.
    """
    from ..mesh.halfedge import QuadMesh
    from ..mesh.io import read_mesh
    from ..mesh.scale import check_scale

    try:
        V, F = read_mesh(path)
    except TeemeshError as exc:
        raise InputError(f"cannot read the seed mesh: {exc.message}", exc.code) from None
    try:
        mesh = QuadMesh(V, F)
    except TeemeshError as exc:
        raise InputError(f"{path}: the seed mesh is not a closed quad mesh: {exc.message}", exc.code) from None
    try:
        check_scale(mesh.V, what=f"{path}: the seed mesh")
    except TeemeshError as exc:
        raise InputError(exc.message, exc.code) from None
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

"""Exception hierarchy with stable codes.

Every error teemesh raises on bad input derives from :class:`TeemeshError`
and carries a stable ``code`` (``TM-...``), a message and an optional hint.
"""

from __future__ import annotations

import os


class TeemeshError(Exception):
    """Base class of all teemesh errors.

    Attributes
    ----------
    code : str
        Stable identifier, e.g. ``"TM-IO"``.
    hint : str or None
        One line telling the user what to do about it.
    """

    code = "TM-ERROR"

    def __init__(self, message: str, *, hint: str | None = None):
        super().__init__(message)
        self.message = message
        self.hint = hint

    def __str__(self) -> str:
        text = f"error[{self.code}]: {self.message}"
        if self.hint:
            text += f"\n  hint: {self.hint}"
        return text


class MeshIOError(TeemeshError):
    """A mesh file cannot be read or written.

    Attributes
    ----------
    path : str or None
    line : int or None
        1-based line number of the offending line, when known.
    """

    code = "TM-IO"

    def __init__(self, message: str, *, path: str | None = None,
                 line: int | None = None, hint: str | None = None):
        where = path or "<mesh>"
        if line is not None:
            where = f"{where}:{line}"
        super().__init__(f"{where}: {message}", hint=hint)
        self.path = path
        self.line = line


class FileError(TeemeshError):
    """An error about one file, its message prefixed with the file's path.

    Attributes
    ----------
    path : str or None
    detail : str
        The message without the path.
    """

    def __init__(self, message: str, *, path=None, hint: str | None = None):
        path = None if path is None else os.fspath(path)
        super().__init__(f"{path}: {message}" if path else message, hint=hint)
        self.path = path
        self.detail = message


class OutputFileError(FileError):
    """An output file (picture, JSON, archive, program, mesh bytes) cannot be written,
    or its target may not be replaced."""

    code = "TM-OUTPUT"


class InvalidMeshError(TeemeshError):
    """Connectivity violates a structural requirement.

    Attributes
    ----------
    kind : str
        One of :data:`teemesh.mesh.VIOLATION_KINDS`.
    where : dict
        JSON-serialisable location (face, edge, vertex or loop ids).
    """

    code = "TM-MESH"

    def __init__(self, kind: str, message: str, *, where: dict | None = None,
                 hint: str | None = None):
        super().__init__(f"{kind}: {message}", hint=hint)
        self.kind = kind
        self.detail = message
        self.where = dict(where or {})


class _ReasonError(TeemeshError):
    """An operation refused its input; ``reason`` is a stable keyword and
    ``where`` a JSON-serialisable location."""

    def __init__(self, reason: str, message: str, *, where: dict | None = None,
                 hint: str | None = None):
        super().__init__(f"{reason}: {message}", hint=hint)
        self.reason = reason
        self.detail = message
        self.where = dict(where or {})


class NotDiskError(_ReasonError):
    """A face set handed to :func:`teemesh.mesh.extrude` is not a disk."""

    code = "TM-DISK"


class CollapseError(_ReasonError):
    """A face loop cannot be collapsed without breaking manifoldness."""

    code = "TM-COLLAPSE"


class SelectionError(_ReasonError):
    """A selection loop does not pick a disk of faces from a patch.

    ``reason`` is one of ``empty``, ``disconnected``, ``holes``, ``pinched``,
    ``not_disk``, ``bad_loop``, ``not_recoverable`` (a face set whose recorded
    boundary would not select it back).
    """

    code = "TM-SELECT"


class ScaleError(_ReasonError):
    """A mesh or record outside the range of coordinates the geometry is computed in
    (:data:`teemesh.mesh.scale.SCALE_RANGE`); ``reason`` is ``too_large`` or ``too_small``."""

    code = "TM-SCALE"

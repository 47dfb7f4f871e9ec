"""What the mesh readers share: reading and decoding the file, strict and fast
number parsing, token grids, and padding faces into one array.

Each reader has a fast path (bulk tokenising and NumPy conversion, :func:`fast_floats`,
:func:`fast_ints`, :func:`token_grid`) for the common, well-formed layout, and a strict
line-by-line parser (:func:`parse_float`, :func:`parse_int`) that defines the accepted
syntax. A fast helper returns None on anything unusual, and the strict parser then
either gives the same arrays or names the faulty line.
"""

from __future__ import annotations

import gc
import math
import os
import re
import stat
from contextlib import contextmanager

import numpy as np

from teemesh.errors import MeshIOError
from teemesh.inputs import nonblocking_opener, read_checked

__all__ = ["SUPPORTED_FORMATS", "MAX_FACE_CORNERS", "FORMATS_HINT", "NONFINITE_HINT", "no_gc", "fspath",
           "file_suffix", "read_bytes", "decode", "strip_comments", "parse_float", "parse_int", "fast_floats",
           "fast_ints", "token_grid", "grid_columns", "floats_from_columns", "pad_faces", "no_vertices"]

#: File suffixes :func:`teemesh.mesh.io.read_mesh` and :func:`~teemesh.mesh.io.write_mesh` know.
SUPPORTED_FORMATS = (".obj", ".off", ".ply")
#: Most corners of one face a reader accepts (the README's table of limits).
MAX_FACE_CORNERS = 1024
#: Hint of an error about a file's format.
FORMATS_HINT = "supported formats: " + ", ".join(SUPPORTED_FORMATS)
#: Hint of an error about a NaN or infinite coordinate.
NONFINITE_HINT = "coordinates must be finite numbers (no NaN or infinity)"

# OBJ face corners i, i/t, i//n or i/t/n, as whole whitespace-delimited tokens of a joined string.
_OBJ_VREF_ALL = re.compile(
    r"(?<!\S)([+-]?[0-9]+)(?:/(?:[+-]?[0-9]+)?/[+-]?[0-9]+|/[+-]?[0-9]+)?(?!\S)")
_INT_CHARS = re.compile(r"[0-9+\-]*")
_FLOAT_CHARS = re.compile(r"[0-9eE+\-.]*")
_INT_RE = re.compile(r"[+-]?[0-9]+")


@contextmanager
def no_gc():
    """Pause the cyclic garbage collector while building millions of tokens."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def fspath(path) -> str:
    """``path`` (str, bytes or os.PathLike) as a str; anything else is a :class:`MeshIOError`."""
    try:
        p = os.fspath(path)
    except TypeError:
        raise MeshIOError(f"expected a file path, got {type(path).__name__}") from None
    return os.fsdecode(p) if isinstance(p, bytes) else p


def file_suffix(path: str) -> str:
    """The lower-case suffix of ``path`` (``".obj"``), or ``""``."""
    return os.path.splitext(path)[1].lower()


def read_bytes(path) -> tuple[str, bytes]:
    """Read a whole regular file of at most ``INPUT_LIMITS["mesh"]`` bytes (opened
    non-blocking, see :mod:`teemesh.inputs`); normalise CRLF and CR line endings to LF.

    Returns ``(path as str, data)``; a missing, unreadable, special or empty file is a
    :class:`MeshIOError`."""
    p = fspath(path)
    try:
        with open(p, "rb", opener=nonblocking_opener) as fh:
            if stat.S_ISDIR(os.fstat(fh.fileno()).st_mode):
                raise MeshIOError("is a directory, not a mesh file", path=p)
            data = read_checked(fh, p, "mesh", error=MeshIOError)
    except FileNotFoundError:
        raise MeshIOError("no such file", path=p,
                          hint="check the path and the working directory") from None
    except IsADirectoryError:
        raise MeshIOError("is a directory, not a mesh file", path=p) from None
    except PermissionError:
        raise MeshIOError("permission denied", path=p,
                          hint="check that the file is readable") from None
    except OSError as exc:
        raise MeshIOError(f"cannot read file: {exc.strerror or exc}", path=p) from None
    if not data or data.isspace():
        raise MeshIOError("file is empty", path=p, hint="expected mesh data; " + FORMATS_HINT)
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return p, data


def decode(data: bytes, path: str, first_line: int = 1) -> str:
    """UTF-8 decode (BOM dropped), rejecting undecodable bytes and NULs by line."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = first_line + data.count(b"\n", 0, exc.start)
        col = exc.start - data.rfind(b"\n", 0, exc.start)
        raise MeshIOError(
            f"invalid UTF-8 byte 0x{data[exc.start]:02x} at column {col}; "
            "this does not look like a text mesh file",
            path=path, line=line,
            hint="mesh files must be ASCII or UTF-8 text") from None
    nul = text.find("\x00")
    if nul >= 0:
        raise MeshIOError("NUL byte in text; this looks like a binary file",
                          path=path, line=first_line + text.count("\n", 0, nul),
                          hint="mesh files must be ASCII or UTF-8 text")
    if first_line == 1 and text.startswith("\ufeff"):
        text = text[1:]
    return text


def strip_comments(lines: list[str], text: str) -> list[str]:
    """``lines`` (of ``text``) with everything from a ``#`` on removed."""
    if "#" not in text:
        return lines
    return [ln[:ln.index("#")] if "#" in ln else ln for ln in lines]


def parse_float(tok: str, path: str, line: int, what: str = "coordinate") -> float:
    """Strict float: decimal/exponent syntax of ``float()``, ASCII, finite."""
    if tok.isascii() and "_" not in tok:
        try:
            value = float(tok)
        except ValueError:
            pass
        else:
            if math.isfinite(value):
                return value
            raise MeshIOError(f"non-finite {what} {tok!r}", path=path, line=line,
                              hint=NONFINITE_HINT)
    raise MeshIOError(f"invalid {what} {tok!r}: not a number", path=path, line=line)


def parse_int(tok: str, path: str, line: int, what: str) -> int:
    """Strict integer: optional sign and ASCII digits only."""
    if _INT_RE.fullmatch(tok):
        try:
            return int(tok)
        except ValueError:          # more digits than int() accepts
            raise MeshIOError(f"{what} {tok[:20]}... is far too large",
                              path=path, line=line) from None
    raise MeshIOError(f"invalid {what} {tok!r}: not an integer", path=path, line=line)


def fast_floats(tokens: list[str]):
    """float64 array of plain decimal tokens, or None if any is unusual."""
    if not _FLOAT_CHARS.fullmatch("".join(tokens)):
        return None
    try:
        a = np.array(tokens, dtype=np.float64)
    except (ValueError, TypeError, OverflowError):
        return None
    if a.shape != (len(tokens),) or not np.isfinite(a).all():
        return None
    return a


def fast_ints(tokens: list[str], slashes: bool = False):
    """int64 array of integer tokens, or None if any is unusual.

    With ``slashes``, tokens may be OBJ corners (``i/t``, ``i//n``, ``i/t/n``)
    and the vertex index ``i`` is returned.
    """
    if _INT_CHARS.fullmatch("".join(tokens)):
        # only digits and signs: numpy accepts exactly [+-]?[0-9]+ here
        found = tokens
    elif slashes:
        found = _OBJ_VREF_ALL.findall(" ".join(tokens))
        if len(found) != len(tokens):
            return None
    else:
        return None
    try:
        a = np.array(found, dtype=np.int64)
    except (ValueError, TypeError, OverflowError):
        return None
    return a if a.shape == (len(tokens),) else None


def token_grid(lines: list[str]):
    """Tokens of ``lines`` if every line has the same count ``L`` of tokens.

    Returns ``(tokens, L)`` where column ``j`` is ``tokens[j::L + 1]``, or None.
    Lines are joined with NUL sentinels (text never contains NUL), so the
    check proves that every line really has ``L`` tokens.
    """
    m = len(lines)
    if m == 0:
        return None
    width = len(lines[0].split())
    toks = " \x00 ".join(lines).split()
    if len(toks) != (width + 1) * m - 1 or width == 0:
        return None
    if m > 1 and toks[width::width + 1].count("\x00") != m - 1:
        return None
    return toks, width


def grid_columns(toks: list[str], width: int, cols) -> list[list[str]]:
    """Columns ``cols`` of a :func:`token_grid` of ``width`` tokens a line."""
    return [toks[j::width + 1] for j in cols]


def floats_from_columns(columns: list[list[str]]):
    """``(n, len(columns))`` float64 array of token columns, or None if any token is unusual."""
    arrays = [fast_floats(c) for c in columns]
    if any(a is None for a in arrays):
        return None
    return np.ascontiguousarray(np.stack(arrays, axis=1))


def pad_faces(flat: np.ndarray, degrees: np.ndarray, path: str) -> np.ndarray:
    """Rows of the given degrees from row-major ``flat``, padded with -1; a face of
    more than :data:`MAX_FACE_CORNERS` corners is refused."""
    m = len(degrees)
    if m == 0:
        return np.zeros((0, 3), dtype=np.int64)
    k = int(degrees.max())
    if k > MAX_FACE_CORNERS:
        raise MeshIOError(f"face {int(np.argmax(degrees))} has {k} corners, more than the limit of "
                          f"{MAX_FACE_CORNERS}", path=path, hint="teemesh reads quad meshes; see the table of limits")
    if int(degrees.min()) == k:
        return np.ascontiguousarray(flat.reshape(m, k), dtype=np.int64)
    out = np.full((m, k), -1, dtype=np.int64)
    out[np.arange(k) < degrees[:, None]] = flat
    return out


def no_vertices(path: str, line: int | None = None) -> MeshIOError:
    """The error for a file that defines no vertex."""
    return MeshIOError("file contains no vertices", path=path, line=line,
                       hint="a mesh needs at least one vertex")


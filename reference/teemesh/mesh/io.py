"""Mesh file I/O: Wavefront OBJ, OFF and ASCII PLY, in pure NumPy.

Every reader returns ``(V, F)`` with ``V`` an ``(n, 3)`` float64 array of
vertex positions and ``F`` an ``(m, k)`` int64 array of 0-based vertex
indices, ``k`` being the largest face degree; rows of smaller faces are padded
at the end with ``-1``.  A file without faces gives ``F`` of shape ``(0, 3)``.

Every problem with a file -- missing, unreadable, not text, malformed, NaN or
infinite coordinates, bad indices -- raises :class:`teemesh.errors.MeshIOError`
carrying the path and, when one line is to blame, its 1-based number.

Writers produce deterministic bytes (same arrays, same file) and write
atomically (temporary file in the target directory, ``fsync``,
``os.replace``).  Coordinates are written with ``repr(float)``, the shortest
text that parses back to the same float64, so reading a written file gives
bit-identical coordinates (``-0.0``, subnormals and extremes included).

Each reader has a fast path (bulk tokenising and NumPy conversion) for the
common, well-formed layout, and a strict line-by-line parser that defines the
accepted syntax.  Whenever the fast path meets anything unusual it steps aside
and the strict parser either gives the same arrays or names the faulty line.
"""

from __future__ import annotations

import bisect
import gc
import math
import os
import re
import stat
import tempfile
from contextlib import contextmanager
from itertools import chain
from operator import itemgetter

import numpy as np

from teemesh.errors import MeshIOError
from teemesh.inputs import nonblocking_opener, read_checked

__all__ = [
    "SUPPORTED_FORMATS",
    "MAX_FACE_CORNERS",
    "read_mesh",
    "write_mesh",
    "read_obj",
    "read_off",
    "read_ply",
    "write_obj",
    "write_off",
    "write_ply",
    "atomic_write",
    "check_target",
    "new_file_mode",
]

SUPPORTED_FORMATS = (".obj", ".off", ".ply")
#: Most corners of one face a reader accepts (the README's table of limits).
MAX_FACE_CORNERS = 1024
_FORMATS_HINT = "supported formats: " + ", ".join(SUPPORTED_FORMATS)

# OBJ statements that carry no vertex positions or faces; they are skipped.
_OBJ_IGNORED = frozenset(("vn", "vt", "vp", "g", "o", "s", "usemtl", "mtllib", "l"))
# One face corner: i, i/t, i//n or i/t/n (indices may be negative).
_OBJ_VREF = re.compile(r"([+-]?[0-9]+)(?:/(?:[+-]?[0-9]+)?/[+-]?[0-9]+|/[+-]?[0-9]+)?")
# The same, for whole whitespace-delimited tokens inside a joined string.
_OBJ_VREF_ALL = re.compile(
    r"(?<!\S)([+-]?[0-9]+)(?:/(?:[+-]?[0-9]+)?/[+-]?[0-9]+|/[+-]?[0-9]+)?(?!\S)")
_INT_CHARS = re.compile(r"[0-9+\-]*")
# Lines of a text with a "\n" prepended: 'v ...', 'f ...' and all the others.
_OBJ_V_LINES = re.compile(r"\n(v [^\n]*)")
_OBJ_F_LINES = re.compile(r"\n(f [^\n]*)")
_OBJ_OTHER_LINES = re.compile(r"\n(?![vf] )([^\n]*)")
_FLOAT_CHARS = re.compile(r"[0-9eE+\-.]*")
_INT_RE = re.compile(r"[+-]?[0-9]+")

_OFF_KEYWORDS = frozenset(
    p + c + n + "OFF" for p in ("", "ST") for c in ("", "C") for n in ("", "N"))

_PLY_INT_TYPES = frozenset((
    "char", "uchar", "short", "ushort", "int", "uint",
    "int8", "uint8", "int16", "uint16", "int32", "uint32"))
_PLY_FLOAT_TYPES = frozenset(("float", "double", "float32", "float64"))
_PLY_FACE_LISTS = ("vertex_indices", "vertex_index")
_PLY_BINARY_HINT = ("convert it to ASCII PLY ('format ascii 1.0'), e.g. with MeshLab, "
                    "or save the mesh as .obj or .off")
_NONFINITE_HINT = "coordinates must be finite numbers (no NaN or infinity)"


# --------------------------------------------------------------------------
# shared helpers
# --------------------------------------------------------------------------

@contextmanager
def _no_gc():
    """Pause the cyclic garbage collector while building millions of tokens."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def _fspath(path) -> str:
    try:
        p = os.fspath(path)
    except TypeError:
        raise MeshIOError(f"expected a file path, got {type(path).__name__}") from None
    return os.fsdecode(p) if isinstance(p, bytes) else p


def _suffix(path: str) -> str:
    return os.path.splitext(path)[1].lower()


def _read_bytes(path) -> tuple[str, bytes]:
    """Read a whole regular file of at most ``INPUT_LIMITS["mesh"]`` bytes (opened
    non-blocking, see :mod:`teemesh.inputs`); normalise CRLF and CR line endings to LF."""
    p = _fspath(path)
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
        raise MeshIOError("file is empty", path=p, hint="expected mesh data; " + _FORMATS_HINT)
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return p, data


def _decode(data: bytes, path: str, first_line: int = 1) -> str:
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


def _strip_comments(lines: list[str], text: str) -> list[str]:
    if "#" not in text:
        return lines
    return [ln[:ln.index("#")] if "#" in ln else ln for ln in lines]


def _parse_float(tok: str, path: str, line: int, what: str = "coordinate") -> float:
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
                              hint=_NONFINITE_HINT)
    raise MeshIOError(f"invalid {what} {tok!r}: not a number", path=path, line=line)


def _parse_int(tok: str, path: str, line: int, what: str) -> int:
    """Strict integer: optional sign and ASCII digits only."""
    if _INT_RE.fullmatch(tok):
        try:
            return int(tok)
        except ValueError:          # more digits than int() accepts
            raise MeshIOError(f"{what} {tok[:20]}... is far too large",
                              path=path, line=line) from None
    raise MeshIOError(f"invalid {what} {tok!r}: not an integer", path=path, line=line)


def _fast_floats(tokens: list[str]):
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


def _fast_ints(tokens: list[str], slashes: bool = False):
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


def _grid(lines: list[str]):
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


def _columns(toks: list[str], width: int, cols) -> list[list[str]]:
    return [toks[j::width + 1] for j in cols]


def _floats_from_columns(columns: list[list[str]]):
    arrays = [_fast_floats(c) for c in columns]
    if any(a is None for a in arrays):
        return None
    return np.ascontiguousarray(np.stack(arrays, axis=1))


def _pad(flat: np.ndarray, degrees: np.ndarray, path: str) -> np.ndarray:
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


def _no_vertices(path: str, line: int | None = None) -> MeshIOError:
    return MeshIOError("file contains no vertices", path=path, line=line,
                       hint="a mesh needs at least one vertex")


# --------------------------------------------------------------------------
# OBJ
# --------------------------------------------------------------------------

def read_obj(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a Wavefront OBJ file.

    Uses ``v x y z [w ...]`` (extra columns ignored) and ``f`` statements with
    corners ``i``, ``i/t``, ``i//n`` or ``i/t/n`` (negative indices count back
    from the last vertex defined so far).  ``vn vt vp g o s usemtl mtllib l``,
    ``#`` comments and blank lines are skipped; a trailing backslash joins a
    line with the next.  Any other statement is an error.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, k), int64
        0-based; rows of faces with fewer than ``k`` corners end in -1.

    Raises
    ------
    MeshIOError
    """
    p, data = _read_bytes(path)
    text = _decode(data, p)
    with _no_gc():
        fast = _obj_fast(text, p)
        if fast is not None:
            return fast
        return _obj_slow(text, p)


def _obj_fast(text: str, path: str):
    if "\\" in text:
        return None
    text = "\n" + text
    for other in _OBJ_OTHER_LINES.findall(text):
        head = other.split("#", 1)[0].split(None, 1)
        if head and head[0] not in _OBJ_IGNORED:
            return None
    vlines = _OBJ_V_LINES.findall(text)
    flines = _OBJ_F_LINES.findall(text)
    nv, m = len(vlines), len(flines)
    if nv == 0:
        return None

    joined = " ".join(vlines)
    if "#" in joined:
        return None
    toks = joined.split()
    if len(toks) == 4 * nv and toks[0::4].count("v") == nv:
        # every line is 'v x y z': the coordinates, once checked to be
        # numbers, cannot be 'v', so the 'v' tokens mark the line starts
        V = _floats_from_columns([toks[1::4], toks[2::4], toks[3::4]])
    else:
        rows = [ln.split() for ln in vlines]
        if min(map(len, rows)) < 4:
            return None
        V = _fast_floats(list(chain.from_iterable(map(itemgetter(1, 2, 3), rows))))
        V = None if V is None else V.reshape(nv, 3)
    if V is None:
        return None
    if m == 0:
        return V, np.zeros((0, 3), dtype=np.int64)

    joined = " ".join(flines)
    if "#" in joined:
        return None
    toks = joined.split()
    width = len(toks) // m
    if (width >= 4 and len(toks) == width * m
            and toks[0::width].count("f") == m):
        # same argument: checked corners cannot be 'f'
        cols = [_fast_ints(toks[j::width], slashes=True) for j in range(1, width)]
        if any(c is None for c in cols):
            return None
        flat = np.stack(cols, axis=1).ravel()
        degrees = np.full(m, width - 1, dtype=np.int64)
    else:
        rows = [ln.split() for ln in flines]
        degrees = np.fromiter(map(len, rows), dtype=np.int64, count=m) - 1
        if int(degrees.min()) < 3:
            return None
        flat = _fast_ints([t for r in rows for t in r[1:]], slashes=True)
        if flat is None:
            return None
    if int(flat.min()) < 1 or int(flat.max()) > nv:
        return None                       # 0, relative or out of range: strict path
    return V, _pad(flat - 1, degrees, path)


def _join_continuations(lines: list[str]) -> tuple[list[str], list[int]]:
    out, numbers = [], []
    i, n = 0, len(lines)
    while i < n:
        start, cur = i, lines[i]
        while cur.rstrip().endswith("\\"):
            cur = cur.rstrip()[:-1]
            if i + 1 < n:
                i += 1
                cur = cur + " " + lines[i]
        out.append(cur)
        numbers.append(start + 1)
        i += 1
    return out, numbers


def _obj_slow(text: str, path: str):
    lines = _strip_comments(text.split("\n"), text)
    if "\\" in text:
        lines, numbers = _join_continuations(lines)
    else:
        numbers = range(1, len(lines) + 1)
    toks = [ln.split() for ln in lines]

    errors: list[MeshIOError] = []
    v_at, f_at = [], []
    for i, t in enumerate(toks):
        if not t:
            continue
        kw = t[0]
        if kw == "v":
            v_at.append(i)
        elif kw == "f":
            f_at.append(i)
        elif kw not in _OBJ_IGNORED and not errors:
            errors.append(MeshIOError(
                f"unknown OBJ statement {kw[:40]!r}", path=path, line=numbers[i],
                hint="supported: v, f; ignored: " + ", ".join(sorted(_OBJ_IGNORED))))
    nv = len(v_at)

    V = np.empty((nv, 3), dtype=np.float64)
    try:
        for j, i in enumerate(v_at):
            t, line = toks[i], numbers[i]
            if len(t) < 4:
                raise MeshIOError(
                    f"vertex needs 3 coordinates ('v x y z'), got {len(t) - 1}",
                    path=path, line=line)
            V[j] = [_parse_float(x, path, line) for x in t[1:4]]
    except MeshIOError as exc:
        errors.append(exc)

    faces: list[int] = []
    degrees: list[int] = []
    try:
        for i in f_at:
            t, line = toks[i], numbers[i]
            if len(t) < 4:
                raise MeshIOError(
                    f"face needs at least 3 vertices, got {len(t) - 1}",
                    path=path, line=line)
            before = bisect.bisect_left(v_at, i)     # vertices defined above
            for corner in t[1:]:
                match = _OBJ_VREF.fullmatch(corner)
                if match is None:
                    raise MeshIOError(
                        f"invalid face vertex {corner[:40]!r} "
                        "(expected i, i/t, i//n or i/t/n)", path=path, line=line)
                k = _parse_int(match.group(1), path, line, "vertex index")
                if k == 0:
                    raise MeshIOError("vertex index 0 is invalid: OBJ indices start at 1",
                                      path=path, line=line)
                if k > 0:
                    if k > nv:
                        raise MeshIOError(
                            f"vertex index {k} out of range: the file has {nv} vertices",
                            path=path, line=line)
                    faces.append(k - 1)
                else:
                    if -k > before:
                        raise MeshIOError(
                            f"relative vertex index {k} out of range: only {before} "
                            "vertices are defined before this line", path=path, line=line)
                    faces.append(before + k)
            degrees.append(len(t) - 1)
    except MeshIOError as exc:
        errors.append(exc)

    if errors:
        raise min(errors, key=lambda e: e.line)
    if nv == 0:
        raise _no_vertices(path)
    return V, _pad(np.array(faces, dtype=np.int64), np.array(degrees, dtype=np.int64), path)


# --------------------------------------------------------------------------
# OFF
# --------------------------------------------------------------------------

def read_off(path) -> tuple[np.ndarray, np.ndarray]:
    """Read an OFF file.

    Layout: an ``OFF`` header (``COFF``/``NOFF``/``STOFF`` variants accepted,
    extra vertex columns ignored), a ``nv nf [ne]`` counts line (may share the
    header line), ``nv`` lines ``x y z``, ``nf`` lines ``k i0 ... ik-1``
    (trailing colour values ignored).  ``#`` comments and blank lines are
    allowed anywhere.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, k), int64
        0-based; rows of faces with fewer than ``k`` corners end in -1.

    Raises
    ------
    MeshIOError
    """
    p, data = _read_bytes(path)
    text = _decode(data, p)
    with _no_gc():
        lines = _strip_comments(text.split("\n"), text)
        nv, nf, body_start, counts_line = _off_header(lines, p)
        fast = _off_fast(lines[body_start:], nv, nf, p)
        if fast is not None:
            return fast
        return _off_slow(lines, body_start, nv, nf, counts_line, p)


def _off_header(lines: list[str], path: str) -> tuple[int, int, int, int]:
    """Return (nv, nf, index of the first body line, 1-based counts line)."""
    i, n = 0, len(lines)
    while i < n and not lines[i].split():
        i += 1
    if i == n:
        raise MeshIOError("no OFF header: the file holds only comments", path=path)
    head = lines[i].split()
    kw = head[0]
    if kw not in _OFF_KEYWORDS:
        if kw.endswith("OFF"):
            raise MeshIOError(f"unsupported OFF variant {kw[:40]!r}", path=path, line=i + 1,
                              hint="only 3-D OFF (OFF, COFF, NOFF, STOFF) is supported")
        raise MeshIOError(f"expected 'OFF' header, found {kw[:40]!r}", path=path, line=i + 1,
                          hint="the first non-comment line of an OFF file must be 'OFF'")
    counts = head[1:]
    if counts and counts[0] == "BINARY":
        raise MeshIOError("binary OFF is not supported", path=path, line=i + 1,
                          hint="convert the file to ASCII OFF or OBJ")
    line = i + 1
    i += 1
    if not counts:
        while i < n and not lines[i].split():
            i += 1
        if i == n:
            raise MeshIOError("missing 'nv nf ne' counts after the OFF header",
                              path=path, line=line)
        counts = lines[i].split()
        line = i + 1
        i += 1
    if len(counts) not in (2, 3):
        raise MeshIOError(f"expected counts 'nv nf ne', got {len(counts)} values",
                          path=path, line=line)
    values = [_parse_int(c, path, line, "count") for c in counts]
    if min(values) < 0:
        raise MeshIOError("counts must not be negative", path=path, line=line)
    return values[0], values[1], i, line


def _off_fast(body: list[str], nv: int, nf: int, path: str):
    data = [ln for ln in body if ln and not ln.isspace()]
    if len(data) != nv + nf or nv == 0:
        return None
    grid = _grid(data[:nv])
    if grid is None or grid[1] < 3:
        return None
    V = _floats_from_columns(_columns(grid[0], grid[1], (0, 1, 2)))
    if V is None:
        return None
    if nf == 0:
        return V, np.zeros((0, 3), dtype=np.int64)
    flines = data[nv:]
    flat = None
    grid = _grid(flines)
    if grid is not None and grid[1] >= 4:
        toks, width = grid
        first = _fast_ints(toks[0::width + 1])
        if first is not None and (first == width - 1).all():    # no colour columns
            cols = [_fast_ints(c) for c in _columns(toks, width, range(1, width))]
            if any(c is None for c in cols):
                return None
            flat = np.stack(cols, axis=1).ravel()
            degrees = first
    if flat is None:
        rows = [ln.split() for ln in flines]
        degrees = _fast_ints([r[0] for r in rows])
        if degrees is None or int(degrees.min()) < 3:
            return None
        lengths = np.fromiter(map(len, rows), dtype=np.int64, count=nf)
        if (lengths <= degrees).any():
            return None
        if (lengths == degrees + 1).all():
            flat = _fast_ints([t for r in rows for t in r[1:]])
        else:
            flat = _fast_ints([t for r, k in zip(rows, degrees.tolist()) for t in r[1:k + 1]])
        if flat is None:
            return None
    if int(flat.min()) < 0 or int(flat.max()) >= nv:
        return None
    return V, _pad(flat, degrees, path)


def _off_slow(lines, body_start, nv, nf, counts_line, path):
    at = [i for i in range(body_start, len(lines)) if lines[i].split()]
    need = nv + nf
    declared = f"line {counts_line} declares {nv} vertices and {nf} faces"
    if len(at) < need:
        raise MeshIOError(
            f"file is truncated: {declared} but only {len(at)} of {need} data lines follow",
            path=path, line=counts_line,
            hint="fix the counts on this line or restore the missing lines")
    if len(at) > need:
        raise MeshIOError(f"unexpected data after the last face ({declared})",
                          path=path, line=at[need] + 1,
                          hint=f"check the counts on line {counts_line}")
    if nv == 0:
        raise _no_vertices(path, counts_line)
    V = np.empty((nv, 3), dtype=np.float64)
    for j, i in enumerate(at[:nv]):
        t, line = lines[i].split(), i + 1
        if len(t) < 3:
            raise MeshIOError(f"vertex needs 3 coordinates ('x y z'), got {len(t)}",
                              path=path, line=line)
        V[j] = [_parse_float(x, path, line) for x in t[:3]]
    faces: list[int] = []
    degrees: list[int] = []
    for i in at[nv:]:
        t, line = lines[i].split(), i + 1
        k = _parse_int(t[0], path, line, "face vertex count")
        if k < 3:
            raise MeshIOError(f"face needs at least 3 vertices, got {k}",
                              path=path, line=line)
        if len(t) - 1 < k:
            raise MeshIOError(f"face declares {k} vertices but lists only {len(t) - 1}",
                              path=path, line=line)
        for tok in t[1:k + 1]:
            idx = _parse_int(tok, path, line, "vertex index")
            if not 0 <= idx < nv:
                raise MeshIOError(
                    f"vertex index {idx} out of range: the file has {nv} vertices (0-based)",
                    path=path, line=line)
            faces.append(idx)
        degrees.append(k)
    return V, _pad(np.array(faces, dtype=np.int64), np.array(degrees, dtype=np.int64), path)


# --------------------------------------------------------------------------
# PLY
# --------------------------------------------------------------------------

class _PlyElement:
    __slots__ = ("name", "count", "line", "props", "types", "_at")

    def __init__(self, name: str, count: int, line: int):
        self.name, self.count, self.line = name, count, line
        self.props: list[tuple[str, bool, int]] = []    # (name, is_list, line)
        self.types: list[tuple[str | None, str]] = []   # (list count type or None, value type)
        self._at: dict[str, int] = {}

    def add(self, name: str, is_list: bool, line: int, count_type: str | None, value_type: str) -> None:
        self._at[name] = len(self.props)
        self.props.append((name, is_list, line))
        self.types.append((count_type, value_type))

    def index(self, name: str):
        return self._at.get(name)


# Value ranges of the PLY scalar types: a value outside its declared type's range is an error.
_PLY_RANGES = {
    "char": (-2**7, 2**7 - 1), "int8": (-2**7, 2**7 - 1), "uchar": (0, 2**8 - 1), "uint8": (0, 2**8 - 1),
    "short": (-2**15, 2**15 - 1), "int16": (-2**15, 2**15 - 1), "ushort": (0, 2**16 - 1), "uint16": (0, 2**16 - 1),
    "int": (-2**31, 2**31 - 1), "int32": (-2**31, 2**31 - 1), "uint": (0, 2**32 - 1), "uint32": (0, 2**32 - 1),
    "float": (-float(np.finfo(np.float32).max), float(np.finfo(np.float32).max)),
    "float32": (-float(np.finfo(np.float32).max), float(np.finfo(np.float32).max)),
}


def _ply_out_of_range(values: np.ndarray, kind: str):
    """Index of the first value outside the range of PLY type ``kind`` (or not integral
    for an integer type), or None."""
    if kind not in _PLY_RANGES:
        return None
    lo, hi = _PLY_RANGES[kind]
    bad = (values < lo) | (values > hi)
    if kind in _PLY_INT_TYPES:
        bad |= values != np.floor(values)
    return int(np.argmax(bad)) if bad.any() else None


def read_ply(path) -> tuple[np.ndarray, np.ndarray]:
    """Read an ASCII PLY file (``format ascii 1.0``).

    Positions come from the scalar properties ``x``, ``y``, ``z`` of element
    ``vertex`` (any type, any column); faces from the list property
    ``vertex_indices`` (or ``vertex_index``) of element ``face``.  Other
    properties and elements are skipped.  Binary PLY is rejected.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, k), int64
        0-based; rows of faces with fewer than ``k`` corners end in -1.

    Raises
    ------
    MeshIOError
    """
    p, data = _read_bytes(path)
    elements, body_pos, header_lines = _ply_header(data, p)
    text = _decode(data[body_pos:], p, first_line=header_lines + 1)
    with _no_gc():
        return _ply_body(text, elements, header_lines, p)


def _ply_header(data: bytes, path: str):
    """Parse the header; return (elements, byte offset of body, header line count)."""
    pos, lineno, n = 0, 0, len(data)
    fmt = None
    elements: list[_PlyElement] = []
    names: set[str] = set()
    while True:
        if pos >= n:
            raise MeshIOError("PLY header has no 'end_header' line", path=path,
                              line=lineno or None)
        nl = data.find(b"\n", pos)
        if nl < 0:
            nl = n
        raw, pos = data[pos:nl], nl + 1
        lineno += 1
        text = _decode(raw, path, first_line=lineno)
        t = text.split()
        if lineno == 1:
            if t != ["ply"]:
                raise MeshIOError("not a PLY file: the first line must be 'ply'",
                                  path=path, line=1)
            continue
        if not t:
            continue
        kw = t[0]
        if kw == "format":
            if fmt is not None:
                raise MeshIOError("duplicate 'format' line", path=path, line=lineno)
            if len(t) != 3:
                raise MeshIOError("expected 'format ascii 1.0'", path=path, line=lineno)
            if t[1] in ("binary_little_endian", "binary_big_endian"):
                raise MeshIOError("binary PLY is not supported", path=path, line=lineno,
                                  hint=_PLY_BINARY_HINT)
            if t[1] != "ascii":
                raise MeshIOError(f"unknown PLY format {t[1][:40]!r}", path=path,
                                  line=lineno, hint="expected 'format ascii 1.0'")
            if t[2] != "1.0":
                raise MeshIOError(f"unsupported PLY version {t[2][:40]!r}", path=path,
                                  line=lineno, hint="expected 'format ascii 1.0'")
            fmt = t[1]
        elif kw in ("comment", "obj_info"):
            continue
        elif kw == "element":
            if fmt is None:
                raise MeshIOError("'element' before the 'format' line", path=path,
                                  line=lineno)
            if len(t) != 3:
                raise MeshIOError("expected 'element <name> <count>'", path=path,
                                  line=lineno)
            count = _parse_int(t[2], path, lineno, "element count")
            if count < 0:
                raise MeshIOError("element count must not be negative", path=path,
                                  line=lineno)
            if t[1] in names:
                raise MeshIOError(f"duplicate element {t[1][:40]!r}", path=path,
                                  line=lineno)
            names.add(t[1])
            elements.append(_PlyElement(t[1], count, lineno))
        elif kw == "property":
            if not elements:
                raise MeshIOError("'property' before any 'element'", path=path,
                                  line=lineno)
            if len(t) >= 2 and t[1] == "list":
                if len(t) != 5:
                    raise MeshIOError(
                        "expected 'property list <count type> <item type> <name>'",
                        path=path, line=lineno)
                if t[2] not in _PLY_INT_TYPES:
                    raise MeshIOError(f"list count type {t[2][:40]!r} is not an integer type",
                                      path=path, line=lineno)
                if t[3] not in _PLY_INT_TYPES | _PLY_FLOAT_TYPES:
                    raise MeshIOError(f"unknown PLY type {t[3][:40]!r}", path=path,
                                      line=lineno)
                name, is_list, item, count_type = t[4], True, t[3], t[2]
            else:
                if len(t) != 3:
                    raise MeshIOError("expected 'property <type> <name>'", path=path,
                                      line=lineno)
                if t[1] not in _PLY_INT_TYPES | _PLY_FLOAT_TYPES:
                    raise MeshIOError(f"unknown PLY type {t[1][:40]!r}", path=path,
                                      line=lineno)
                name, is_list, item, count_type = t[2], False, t[1], None
            element = elements[-1]
            if element.index(name) is not None:
                raise MeshIOError(f"duplicate property {name[:40]!r}", path=path,
                                  line=lineno)
            if (element.name == "face" and name in _PLY_FACE_LISTS and is_list
                    and item not in _PLY_INT_TYPES):
                raise MeshIOError(f"{name} must have an integer item type", path=path,
                                  line=lineno)
            element.add(name, is_list, lineno, count_type, item)
        elif kw == "end_header":
            break
        else:
            raise MeshIOError(f"unknown PLY header keyword {kw[:40]!r}", path=path,
                              line=lineno)
    if fmt is None:
        raise MeshIOError("PLY header has no 'format' line", path=path, line=lineno)
    vertex = next((e for e in elements if e.name == "vertex"), None)
    if vertex is None:
        raise MeshIOError("PLY header declares no 'vertex' element", path=path,
                          line=lineno)
    for axis in "xyz":
        j = vertex.index(axis)
        if j is None:
            raise MeshIOError(f"vertex element has no '{axis}' property", path=path,
                              line=vertex.line)
        if vertex.props[j][1]:
            raise MeshIOError(f"vertex property '{axis}' must be a scalar, not a list",
                              path=path, line=vertex.props[j][2])
    face = next((e for e in elements if e.name == "face"), None)
    if face is not None:
        j = next((face.index(nm) for nm in _PLY_FACE_LISTS if face.index(nm) is not None),
                 None)
        if j is None:
            raise MeshIOError("face element has no 'vertex_indices' list property",
                              path=path, line=face.line)
        if not face.props[j][1]:
            raise MeshIOError(f"face property '{face.props[j][0]}' must be a list",
                              path=path, line=face.props[j][2])
    if vertex.count == 0:
        raise _no_vertices(path, vertex.line)
    return elements, pos, lineno


def _ply_face_prop(face: _PlyElement) -> int:
    return next(face.index(nm) for nm in _PLY_FACE_LISTS if face.index(nm) is not None)


def _ply_body(text: str, elements: list[_PlyElement], header_lines: int, path: str):
    lines = text.split("\n")
    at = [i for i, ln in enumerate(lines) if ln and not ln.isspace()]
    need = sum(e.count for e in elements)
    if len(at) < need:
        seen = 0
        for e in elements:
            if seen + e.count > len(at):
                break
            seen += e.count
        raise MeshIOError(
            f"file is truncated: element '{e.name}' declares {e.count} entries "
            f"but only {len(at) - seen} follow", path=path, line=e.line,
            hint="fix the count on this line or restore the missing lines")
    if len(at) > need:
        raise MeshIOError("unexpected data after the last element", path=path,
                          line=header_lines + 1 + at[need],
                          hint="check the element counts in the header")
    V = F = None
    start = 0
    for e in elements:
        rows_at = at[start:start + e.count]
        start += e.count
        if e.name == "vertex":
            V = _ply_vertices(lines, rows_at, e, header_lines, path)
            _ply_check_vertex_types(V, rows_at, e, header_lines, path)
        elif e.name == "face":
            F = _ply_faces(lines, rows_at, e, len(V) if V is not None else None,
                           header_lines, path)
            _ply_check_face_types(F, rows_at, e, header_lines, path)
        else:
            for i in rows_at:
                _ply_row(lines[i].split(), e, header_lines + 1 + i, path)
    if F is None:
        F = np.zeros((0, 3), dtype=np.int64)
    elif F.size and int(F.max()) >= len(V):
        # the face element came before the vertex element: check ranges now
        bad = int(np.argmax((F >= len(V)).any(axis=1)))
        face = next(e for e in elements if e.name == "face")
        raise MeshIOError(
            f"vertex index {int(F[bad].max())} out of range: the file has {len(V)} "
            "vertices (0-based)",
            path=path, line=header_lines + 1 + at[_ply_offset(elements, face) + bad])
    return V, F


def _ply_offset(elements, target) -> int:
    off = 0
    for e in elements:
        if e is target:
            return off
        off += e.count
    return off


def _ply_row(t: list[str], e: _PlyElement, line: int, path: str) -> list[tuple[int, int]]:
    """Check one data line against the element layout; (start, stop) per property."""
    spans = []
    pos = 0
    for name, is_list, _ in e.props:
        if is_list:
            if pos >= len(t):
                raise MeshIOError(f"missing list length for property '{name}'",
                                  path=path, line=line)
            k = _parse_int(t[pos], path, line, f"list length of '{name}'")
            if k < 0:
                raise MeshIOError(f"negative list length for property '{name}'",
                                  path=path, line=line)
            if pos + 1 + k > len(t):
                raise MeshIOError(
                    f"list '{name}' declares {k} items but only {len(t) - pos - 1} follow",
                    path=path, line=line)
            spans.append((pos + 1, pos + 1 + k))
            pos += 1 + k
        else:
            if pos >= len(t):
                raise MeshIOError(f"missing value for property '{name}' "
                                  f"(expected {len(e.props)} values)", path=path, line=line)
            spans.append((pos, pos + 1))
            pos += 1
    if pos != len(t):
        raise MeshIOError(f"{len(t) - pos} unexpected extra value(s) on '{e.name}' line",
                          path=path, line=line)
    return spans


def _ply_vertices(lines, rows_at, e, header_lines, path):
    n = len(rows_at)
    cols = [e.index(a) for a in "xyz"]
    if not any(is_list for _, is_list, _ in e.props):
        grid = _grid([lines[i] for i in rows_at])
        if grid is not None and grid[1] == len(e.props):
            V = _floats_from_columns(_columns(grid[0], grid[1], cols))
            if V is not None:
                return V
    V = np.empty((n, 3), dtype=np.float64)
    for j, i in enumerate(rows_at):
        line = header_lines + 1 + i
        t = lines[i].split()
        spans = _ply_row(t, e, line, path)
        V[j] = [_parse_float(t[spans[c][0]], path, line) for c in cols]
    return V


def _ply_check_vertex_types(V, rows_at, e, header_lines, path) -> None:
    """Every coordinate within the range of its declared type (integral for integer types)."""
    for c, axis in enumerate("xyz"):
        kind = e.types[e.index(axis)][1]
        bad = _ply_out_of_range(V[:, c], kind)
        if bad is not None:
            raise MeshIOError(f"{axis} = {V[bad, c]!r} is out of the range of its type '{kind}'",
                              path=path, line=header_lines + 1 + rows_at[bad])


def _ply_check_face_types(F, rows_at, e, header_lines, path) -> None:
    """Face sizes within the list's count type and vertex indices within its item type."""
    if len(F) == 0:
        return
    count_type, item = e.types[_ply_face_prop(e)]
    degrees = (F >= 0).sum(axis=1)
    bad = _ply_out_of_range(degrees.astype(np.float64), count_type)
    if bad is None:
        hi = _PLY_RANGES[item][1]
        rows = (F > hi).any(axis=1)
        bad = int(np.argmax(rows)) if rows.any() else None
        what = f"a vertex index is out of the range of its type '{item}'"
    else:
        what = f"{int(degrees[bad])} corners do not fit the list count type '{count_type}'"
    if bad is not None:
        raise MeshIOError(what, path=path, line=header_lines + 1 + rows_at[bad])


def _ply_faces(lines, rows_at, e, nv, header_lines, path):
    m = len(rows_at)
    if m == 0:
        return np.zeros((0, 3), dtype=np.int64)
    j = _ply_face_prop(e)
    if nv is not None and sum(is_list for _, is_list, _ in e.props) == 1:
        before, after = j, len(e.props) - j - 1
        rows = [lines[i].split() for i in rows_at]
        degrees = _fast_ints([r[before] if len(r) > before else "x" for r in rows])
        if degrees is not None and int(degrees.min()) >= 3:
            lengths = np.fromiter(map(len, rows), dtype=np.int64, count=m)
            if (lengths == degrees + 1 + before + after).all():
                if before == 0 and after == 0:
                    flat = _fast_ints([t for r in rows for t in r[1:]])
                else:
                    flat = _fast_ints([t for r, k in zip(rows, degrees.tolist())
                                       for t in r[before + 1:before + 1 + k]])
                if flat is not None and int(flat.min()) >= 0 and int(flat.max()) < nv:
                    return _pad(flat, degrees, path)
    faces: list[int] = []
    degrees_list: list[int] = []
    for i in rows_at:
        line = header_lines + 1 + i
        t = lines[i].split()
        lo, hi = _ply_row(t, e, line, path)[j]
        if hi - lo < 3:
            raise MeshIOError(f"face needs at least 3 vertices, got {hi - lo}",
                              path=path, line=line)
        for tok in t[lo:hi]:
            idx = _parse_int(tok, path, line, "vertex index")
            if idx < 0 or (nv is not None and idx >= nv):
                raise MeshIOError(
                    f"vertex index {idx} out of range: the file has {nv} vertices (0-based)",
                    path=path, line=line)
            faces.append(idx)
        degrees_list.append(hi - lo)
    return _pad(np.array(faces, dtype=np.int64), np.array(degrees_list, dtype=np.int64), path)


# --------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------

def _check_arrays(V, F, path: str):
    """Validate and normalise; return (V float64, F int64, valid mask, degrees)."""
    try:
        V = np.asarray(V)
        F = np.asarray(F)
    except (ValueError, TypeError) as exc:
        raise MeshIOError(f"cannot convert mesh arrays: {exc}", path=path) from None
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshIOError(f"V must have shape (n, 3), got {V.shape}", path=path)
    if V.dtype.kind not in "biuf":
        raise MeshIOError(f"V must be a real numeric array, got dtype {V.dtype}", path=path)
    V = V.astype(np.float64, copy=False)
    if len(V) == 0:
        raise MeshIOError("V has no vertices: nothing to write", path=path)
    finite = np.isfinite(V).all(axis=1)
    if not finite.all():
        r = int(np.argmin(finite))
        raise MeshIOError(f"V[{r}] = {V[r].tolist()} is not finite", path=path,
                          hint=_NONFINITE_HINT)
    if F.size == 0 and F.ndim in (1, 2):
        F = np.zeros((0, 3), dtype=np.int64)
    if F.ndim != 2:
        raise MeshIOError(f"F must be a 2-D array, got shape {F.shape}", path=path)
    if F.dtype.kind not in "iu":
        raise MeshIOError(f"F must be an integer array, got dtype {F.dtype}", path=path)
    if F.dtype.kind == "u" and F.size and int(F.max()) > np.iinfo(np.int64).max:
        raise MeshIOError("F holds indices beyond int64", path=path)
    F = F.astype(np.int64, copy=False)
    n = len(V)
    bad = (F < -1) | (F >= n)
    if bad.any():
        r, c = (int(x) for x in np.argwhere(bad)[0])
        raise MeshIOError(f"F[{r}, {c}] = {int(F[r, c])} is not a vertex index "
                          f"in [0, {n}) nor -1 padding", path=path)
    valid = F >= 0
    misplaced = valid[:, 1:] & ~valid[:, :-1]
    if misplaced.any():
        r = int(np.argwhere(misplaced)[0, 0])
        raise MeshIOError(f"F[{r}] has -1 padding before a vertex index; "
                          "padding must come last", path=path)
    degrees = valid.sum(axis=1)
    if len(degrees) and int(degrees.min()) < 3:
        r = int(np.argmin(degrees))
        raise MeshIOError(f"F[{r}] has {int(degrees[r])} vertices; faces need at least 3",
                          path=path)
    return V, F, valid, degrees


def _vertex_text(V: np.ndarray, prefix: str) -> str:
    # '%r' of a Python float is repr(): the shortest string that round-trips.
    return ((prefix + "%r %r %r\n") * len(V)) % tuple(V.ravel().tolist())


def _face_text(F, valid, degrees, prefix: str, with_count: bool, base: int) -> str:
    m = len(F)
    if m == 0:
        return ""
    values = (F[valid] + base).tolist() if base else F[valid].tolist()

    def fmt(d: int) -> str:
        return prefix + (f"{d} " if with_count else "") + " ".join(["%d"] * d) + "\n"

    lo, hi = int(degrees.min()), int(degrees.max())
    if lo == hi:
        pattern = fmt(lo) * m
    else:
        table = {d: fmt(d) for d in np.unique(degrees).tolist()}
        pattern = "".join([table[d] for d in degrees.tolist()])
    return pattern % tuple(values)


def _umask() -> int:
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode() -> int:
    """The permission bits of a newly created file under the current umask (e.g. 0o644)."""
    return 0o666 & ~_umask()


def _refuse_existing(path: str) -> MeshIOError:
    return MeshIOError("file exists; refusing to overwrite it", path=path,
                       hint="pass overwrite=True (or --force on the command line) to replace it")


def check_target(path, overwrite: bool) -> None:
    """Raise :class:`MeshIOError` unless ``path`` may be written: it does not exist,
    or it is a regular file (or a link to one) and ``overwrite`` is true. A folder,
    device, FIFO, socket or broken link is never replaced, whatever ``overwrite``.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise MeshIOError("is a directory", path=path)
    if not os.path.lexists(path):
        return
    try:
        regular = stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        regular = False
    if not regular:
        raise MeshIOError("exists and is not a regular file (a device, FIFO, socket or broken link); "
                          "refusing to replace it, even with --force", path=path)
    if not overwrite:
        raise _refuse_existing(path)


def atomic_write(path, payload: bytes, overwrite: bool) -> None:
    """Write ``payload`` to ``path`` via a fsynced temp file and an atomic rename.

    Raises :class:`MeshIOError` when ``path`` exists and ``overwrite`` is false
    (checked again at the rename, which never clobbers), when it exists and is
    not a regular file (:func:`check_target`), or cannot be written.
    """
    path = os.fspath(path)
    check_target(path, overwrite)
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise MeshIOError(f"directory {directory!r} does not exist", path=path)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = new_file_mode()
    try:
        tmp = tempfile.NamedTemporaryFile(
            dir=directory, prefix="." + os.path.basename(path)[:64] + ".", suffix=".tmp",
            delete=False)
    except OSError as exc:
        raise MeshIOError(f"cannot create a file in {directory!r}: "
                          f"{exc.strerror or exc}", path=path) from None
    try:
        with tmp:
            tmp.write(payload)
            tmp.flush()
            os.fsync(tmp.fileno())
        os.chmod(tmp.name, mode)
        if overwrite:
            os.replace(tmp.name, path)
        else:
            try:
                os.link(tmp.name, path)           # atomic, never clobbers
            except FileExistsError:
                raise _refuse_existing(path) from None
            except OSError:                        # no hard links here
                if os.path.lexists(path):
                    raise _refuse_existing(path) from None
                os.replace(tmp.name, path)
            else:
                os.unlink(tmp.name)
    except MeshIOError:
        _remove_quietly(tmp.name)
        raise
    except OSError as exc:
        _remove_quietly(tmp.name)
        raise MeshIOError(f"cannot write file: {exc.strerror or exc}", path=path) from None
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove_quietly(name: str) -> None:
    try:
        os.unlink(name)
    except OSError:
        pass


def _write(path, V, F, overwrite: bool, render) -> None:
    p = _fspath(path)
    V, F, valid, degrees = _check_arrays(V, F, p)
    if not overwrite and os.path.lexists(p):
        raise _refuse_existing(p)
    atomic_write(p, render(V, F, valid, degrees).encode("ascii"), overwrite)


def write_obj(path, V, F, *, overwrite: bool = False) -> None:
    """Write a Wavefront OBJ file: ``# teemesh``, ``v`` lines, 1-based ``f`` lines.

    Parameters
    ----------
    path : str or os.PathLike
    V : array_like, shape (n, 3), float
        Finite vertex positions.
    F : array_like, shape (m, k), int
        0-based vertex indices; -1 entries at the end of a row are padding.
    overwrite : bool, default False
        Replace an existing file; otherwise an existing file is an error.

    Raises
    ------
    MeshIOError
    """
    def render(V, F, valid, degrees):
        return "# teemesh\n" + _vertex_text(V, "v ") + _face_text(F, valid, degrees, "f ",
                                                                   False, 1)
    _write(path, V, F, overwrite, render)


def write_off(path, V, F, *, overwrite: bool = False) -> None:
    """Write an OFF file: ``OFF``, ``nv nf 0``, ``x y z`` lines, ``k i0 ...`` lines.

    Parameters
    ----------
    path : str or os.PathLike
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, k), int
        0-based; -1 entries at the end of a row are padding.
    overwrite : bool, default False

    Raises
    ------
    MeshIOError
    """
    def render(V, F, valid, degrees):
        return (f"OFF\n{len(V)} {len(F)} 0\n" + _vertex_text(V, "")
                + _face_text(F, valid, degrees, "", True, 0))
    _write(path, V, F, overwrite, render)


def write_ply(path, V, F, *, overwrite: bool = False) -> None:
    """Write an ASCII PLY file (double x/y/z, ``list uchar int vertex_indices``).

    Parameters
    ----------
    path : str or os.PathLike
    V : array_like, shape (n, 3), float
    F : array_like, shape (m, k), int
        0-based; -1 entries at the end of a row are padding; at most 255
        vertices per face.
    overwrite : bool, default False

    Raises
    ------
    MeshIOError
    """
    def render(V, F, valid, degrees):
        if len(degrees) and int(degrees.max()) > 255:
            raise MeshIOError("PLY faces are limited to 255 vertices (uchar count)",
                              path=_fspath(path))
        header = ("ply\nformat ascii 1.0\ncomment teemesh\n"
                  f"element vertex {len(V)}\nproperty double x\nproperty double y\n"
                  f"property double z\nelement face {len(F)}\n"
                  "property list uchar int vertex_indices\nend_header\n")
        return header + _vertex_text(V, "") + _face_text(F, valid, degrees, "", True, 0)
    _write(path, V, F, overwrite, render)


_READERS = {".obj": read_obj, ".off": read_off, ".ply": read_ply}
_WRITERS = {".obj": write_obj, ".off": write_off, ".ply": write_ply}


def _unsupported(path: str) -> MeshIOError:
    suffix = _suffix(path)
    what = f"unsupported file extension {suffix!r}" if suffix else "file name has no extension"
    return MeshIOError(what, path=path, hint=_FORMATS_HINT)


def read_mesh(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a mesh, choosing the format from the (case-insensitive) suffix.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.obj``, ``.off`` or ``.ply`` file.

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, k), int64
        0-based, ``k`` the largest face degree, smaller faces padded with -1.

    Raises
    ------
    MeshIOError
        Unknown suffix, unreadable file or malformed content (with the line).
    """
    p = _fspath(path)
    reader = _READERS.get(_suffix(p))
    if reader is None:
        raise _unsupported(p)
    return reader(p)


def write_mesh(path, V, F, *, overwrite: bool = False) -> None:
    """Write a mesh, choosing the format from the (case-insensitive) suffix.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.obj``, ``.off`` or ``.ply`` file name.
    V : array_like, shape (n, 3), float
        Finite vertex positions.
    F : array_like, shape (m, k), int
        0-based vertex indices; -1 entries at the end of a row are padding.
    overwrite : bool, default False
        Replace an existing file; otherwise an existing file is an error.

    Raises
    ------
    MeshIOError
    """
    p = _fspath(path)
    writer = _WRITERS.get(_suffix(p))
    if writer is None:
        raise _unsupported(p)
    writer(p, V, F, overwrite=overwrite)

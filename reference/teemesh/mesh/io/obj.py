"""Wavefront OBJ: vertex positions and faces, read and written."""

from __future__ import annotations

import bisect
import re
from itertools import chain
from operator import itemgetter

import numpy as np

from teemesh.errors import MeshIOError

from .emit import face_text, vertex_text, write_text_mesh
from .parse import (decode, fast_floats, fast_ints, floats_from_columns, no_gc, no_vertices, pad_faces,
                    parse_float, parse_int, read_bytes, strip_comments)

__all__ = ["read_obj", "write_obj"]

# OBJ statements that carry no vertex positions or faces; they are skipped.
_OBJ_IGNORED = frozenset(("vn", "vt", "vp", "g", "o", "s", "usemtl", "mtllib", "l"))
# One face corner: i, i/t, i//n or i/t/n (indices may be negative).
_OBJ_VREF = re.compile(r"([+-]?[0-9]+)(?:/(?:[+-]?[0-9]+)?/[+-]?[0-9]+|/[+-]?[0-9]+)?")
# Lines of a text with a "\n" prepended: 'v ...', 'f ...' and all the others.
_OBJ_V_LINES = re.compile(r"\n(v [^\n]*)")
_OBJ_F_LINES = re.compile(r"\n(f [^\n]*)")
_OBJ_OTHER_LINES = re.compile(r"\n(?![vf] )([^\n]*)")


def read_obj(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a Wavefront OBJ file.

    Uses ``v x y z [w ...]`` (extra columns ignored) and ``f`` statements with
    corners ``i``, ``i/t``, ``i//n`` or ``i/t/n`` (negative indices count back
    from the last vertex defined so far).  ``vn vt vp g o s usemtl mtllib l``,
    ``#`` comments and blank lines are skipped; a trailing backslash joins a
    line with the next.  Any other statement is an error.

    Returns ``(V, F)`` and raises ``MeshIOError`` (with the line) as :func:`read_mesh` does.
    """
    p, data = read_bytes(path)
    text = decode(data, p)
    with no_gc():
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
        V = floats_from_columns([toks[1::4], toks[2::4], toks[3::4]])
    else:
        rows = [ln.split() for ln in vlines]
        if min(map(len, rows)) < 4:
            return None
        V = fast_floats(list(chain.from_iterable(map(itemgetter(1, 2, 3), rows))))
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
        cols = [fast_ints(toks[j::width], slashes=True) for j in range(1, width)]
        if any(c is None for c in cols):
            return None
        flat = np.stack(cols, axis=1).ravel()
        degrees = np.full(m, width - 1, dtype=np.int64)
    else:
        rows = [ln.split() for ln in flines]
        degrees = np.fromiter(map(len, rows), dtype=np.int64, count=m) - 1
        if int(degrees.min()) < 3:
            return None
        flat = fast_ints([t for r in rows for t in r[1:]], slashes=True)
        if flat is None:
            return None
    if int(flat.min()) < 1 or int(flat.max()) > nv:
        return None                       # 0, relative or out of range: strict path
    return V, pad_faces(flat - 1, degrees, path)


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
    lines = strip_comments(text.split("\n"), text)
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
            V[j] = [parse_float(x, path, line) for x in t[1:4]]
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
                k = parse_int(match.group(1), path, line, "vertex index")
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
        raise no_vertices(path)
    return V, pad_faces(np.array(faces, dtype=np.int64), np.array(degrees, dtype=np.int64), path)


def write_obj(path, V, F, *, overwrite: bool = False) -> None:
    """Write a Wavefront OBJ file: ``# teemesh``, ``v`` lines, 1-based ``f`` lines.

    Arguments and errors as :func:`write_mesh`.
    """
    def render(V, F, valid, degrees):
        return "# teemesh\n" + vertex_text(V, "v ") + face_text(F, valid, degrees, "f ", False, 1)
    write_text_mesh(path, V, F, overwrite, render)


"""ASCII PLY: the header's elements and properties, vertex positions and faces,
read and written. Binary PLY is refused with a hint."""

from __future__ import annotations

import numpy as np

from teemesh.errors import MeshIOError

from .emit import face_text, vertex_text, write_text_mesh
from .parse import (decode, fast_ints, floats_from_columns, fspath, grid_columns, no_gc, no_vertices, pad_faces,
                    parse_float, parse_int, read_bytes, token_grid)

__all__ = ["read_ply", "write_ply"]

_PLY_INT_TYPES = frozenset((
    "char", "uchar", "short", "ushort", "int", "uint",
    "int8", "uint8", "int16", "uint16", "int32", "uint32"))
_PLY_FLOAT_TYPES = frozenset(("float", "double", "float32", "float64"))
_PLY_FACE_LISTS = ("vertex_indices", "vertex_index")
_PLY_BINARY_HINT = ("convert it to ASCII PLY ('format ascii 1.0'), e.g. with MeshLab, "
                    "or save the mesh as .obj or .off")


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

    Returns ``(V, F)`` and raises ``MeshIOError`` (with the line) as :func:`read_mesh` does.
    """
    p, data = read_bytes(path)
    elements, body_pos, header_lines = _ply_header(data, p)
    text = decode(data[body_pos:], p, first_line=header_lines + 1)
    with no_gc():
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
        text = decode(raw, path, first_line=lineno)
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
            count = parse_int(t[2], path, lineno, "element count")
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
        raise no_vertices(path, vertex.line)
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
            k = parse_int(t[pos], path, line, f"list length of '{name}'")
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
        grid = token_grid([lines[i] for i in rows_at])
        if grid is not None and grid[1] == len(e.props):
            V = floats_from_columns(grid_columns(grid[0], grid[1], cols))
            if V is not None:
                return V
    V = np.empty((n, 3), dtype=np.float64)
    for j, i in enumerate(rows_at):
        line = header_lines + 1 + i
        t = lines[i].split()
        spans = _ply_row(t, e, line, path)
        V[j] = [parse_float(t[spans[c][0]], path, line) for c in cols]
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
        degrees = fast_ints([r[before] if len(r) > before else "x" for r in rows])
        if degrees is not None and int(degrees.min()) >= 3:
            lengths = np.fromiter(map(len, rows), dtype=np.int64, count=m)
            if (lengths == degrees + 1 + before + after).all():
                if before == 0 and after == 0:
                    flat = fast_ints([t for r in rows for t in r[1:]])
                else:
                    flat = fast_ints([t for r, k in zip(rows, degrees.tolist())
                                      for t in r[before + 1:before + 1 + k]])
                if flat is not None and int(flat.min()) >= 0 and int(flat.max()) < nv:
                    return pad_faces(flat, degrees, path)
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
            idx = parse_int(tok, path, line, "vertex index")
            if idx < 0 or (nv is not None and idx >= nv):
                raise MeshIOError(
                    f"vertex index {idx} out of range: the file has {nv} vertices (0-based)",
                    path=path, line=line)
            faces.append(idx)
        degrees_list.append(hi - lo)
    return pad_faces(np.array(faces, dtype=np.int64), np.array(degrees_list, dtype=np.int64), path)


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
                              path=fspath(path))
        header = ("ply\nformat ascii 1.0\ncomment teemesh\n"
                  f"element vertex {len(V)}\nproperty double x\nproperty double y\n"
                  f"property double z\nelement face {len(F)}\n"
                  "property list uchar int vertex_indices\nend_header\n")
        return header + vertex_text(V, "") + face_text(F, valid, degrees, "", True, 0)
    write_text_mesh(path, V, F, overwrite, render)


"""OFF (Object File Format): vertex positions and faces, read and written."""

from __future__ import annotations

import numpy as np

from teemesh.errors import MeshIOError

from .emit import face_text, vertex_text, write_text_mesh
from .parse import (decode, fast_ints, floats_from_columns, grid_columns, no_gc, no_vertices, pad_faces,
                    parse_float, parse_int, read_bytes, strip_comments, token_grid)

__all__ = ["read_off", "write_off"]

_OFF_KEYWORDS = frozenset(
    p + c + n + "OFF" for p in ("", "ST") for c in ("", "C") for n in ("", "N"))


def read_off(path) -> tuple[np.ndarray, np.ndarray]:
    """Read an OFF file.

    Layout: an ``OFF`` header (``COFF``/``NOFF``/``STOFF`` variants accepted,
    extra vertex columns ignored), a ``nv nf [ne]`` counts line (may share the
    header line), ``nv`` lines ``x y z``, ``nf`` lines ``k i0 ... ik-1``
    (trailing colour values ignored).  ``#`` comments and blank lines are
    allowed anywhere.

    Returns ``(V, F)`` and raises ``MeshIOError`` (with the line) as :func:`read_mesh` does.
    """
    p, data = read_bytes(path)
    text = decode(data, p)
    with no_gc():
        lines = strip_comments(text.split("\n"), text)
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
    values = [parse_int(c, path, line, "count") for c in counts]
    if min(values) < 0:
        raise MeshIOError("counts must not be negative", path=path, line=line)
    return values[0], values[1], i, line


def _off_fast(body: list[str], nv: int, nf: int, path: str):
    data = [ln for ln in body if ln and not ln.isspace()]
    if len(data) != nv + nf or nv == 0:
        return None
    grid = token_grid(data[:nv])
    if grid is None or grid[1] < 3:
        return None
    V = floats_from_columns(grid_columns(grid[0], grid[1], (0, 1, 2)))
    if V is None:
        return None
    if nf == 0:
        return V, np.zeros((0, 3), dtype=np.int64)
    flines = data[nv:]
    flat = None
    grid = token_grid(flines)
    if grid is not None and grid[1] >= 4:
        toks, width = grid
        first = fast_ints(toks[0::width + 1])
        if first is not None and (first == width - 1).all():    # no colour columns
            cols = [fast_ints(c) for c in grid_columns(toks, width, range(1, width))]
            if any(c is None for c in cols):
                return None
            flat = np.stack(cols, axis=1).ravel()
            degrees = first
    if flat is None:
        rows = [ln.split() for ln in flines]
        degrees = fast_ints([r[0] for r in rows])
        if degrees is None or int(degrees.min()) < 3:
            return None
        lengths = np.fromiter(map(len, rows), dtype=np.int64, count=nf)
        if (lengths <= degrees).any():
            return None
        if (lengths == degrees + 1).all():
            flat = fast_ints([t for r in rows for t in r[1:]])
        else:
            flat = fast_ints([t for r, k in zip(rows, degrees.tolist()) for t in r[1:k + 1]])
        if flat is None:
            return None
    if int(flat.min()) < 0 or int(flat.max()) >= nv:
        return None
    return V, pad_faces(flat, degrees, path)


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
        raise no_vertices(path, counts_line)
    V = np.empty((nv, 3), dtype=np.float64)
    for j, i in enumerate(at[:nv]):
        t, line = lines[i].split(), i + 1
        if len(t) < 3:
            raise MeshIOError(f"vertex needs 3 coordinates ('x y z'), got {len(t)}",
                              path=path, line=line)
        V[j] = [parse_float(x, path, line) for x in t[:3]]
    faces: list[int] = []
    degrees: list[int] = []
    for i in at[nv:]:
        t, line = lines[i].split(), i + 1
        k = parse_int(t[0], path, line, "face vertex count")
        if k < 3:
            raise MeshIOError(f"face needs at least 3 vertices, got {k}",
                              path=path, line=line)
        if len(t) - 1 < k:
            raise MeshIOError(f"face declares {k} vertices but lists only {len(t) - 1}",
                              path=path, line=line)
        for tok in t[1:k + 1]:
            idx = parse_int(tok, path, line, "vertex index")
            if not 0 <= idx < nv:
                raise MeshIOError(
                    f"vertex index {idx} out of range: the file has {nv} vertices (0-based)",
                    path=path, line=line)
            faces.append(idx)
        degrees.append(k)
    return V, pad_faces(np.array(faces, dtype=np.int64), np.array(degrees, dtype=np.int64), path)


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
        return (f"OFF\n{len(V)} {len(F)} 0\n" + vertex_text(V, "")
                + face_text(F, valid, degrees, "", True, 0))
    write_text_mesh(path, V, F, overwrite, render)


"""What the mesh writers share: validating the arrays, the vertex and face
lines, and the atomic write that keeps reporting :class:`~teemesh.errors.MeshIOError`.

Coordinates are written with ``repr(float)``, the shortest text that parses
back to the same float64, so reading a written file gives bit-identical
coordinates (``-0.0``, subnormals and extremes included).
"""

from __future__ import annotations

import os

import numpy as np

from teemesh._files import atomic_write, exists_error
from teemesh.errors import MeshIOError, OutputFileError

from .parse import NONFINITE_HINT, fspath

__all__ = ["check_arrays", "vertex_text", "face_text", "write_text_mesh"]


def check_arrays(V, F, path: str):
    """Validate and normalise the arrays of a mesh about to be written to ``path``.

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, k), int64
    valid : ndarray, shape (m, k), bool
        ``F >= 0``: the entries that are vertex indices, not padding.
    degrees : ndarray, shape (m,), int
        Corners of each face.

    Raises
    ------
    MeshIOError
        Wrong shapes or dtypes, no vertices, non-finite coordinates, bad indices or padding.
    """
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
                          hint=NONFINITE_HINT)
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


def vertex_text(V: np.ndarray, prefix: str) -> str:
    """One line ``prefix x y z`` per row of ``V`` (``(n, 3)`` float64), each number its ``repr``."""
    # '%r' of a Python float is repr(): the shortest string that round-trips.
    return ((prefix + "%r %r %r\n") * len(V)) % tuple(V.ravel().tolist())


def face_text(F, valid, degrees, prefix: str, with_count: bool, base: int) -> str:
    """One line per face of ``F`` (``(m, k)`` int64, ``valid`` and ``degrees`` as from
    :func:`check_arrays`): ``prefix``, the corner count if ``with_count``, then the
    indices plus ``base`` (1 for OBJ)."""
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


def write_text_mesh(path, V, F, overwrite: bool, render) -> None:
    """Check ``V``, ``F`` (:func:`check_arrays`) and write ``render(V, F, valid, degrees)``
    (a str, ASCII) to ``path`` with :func:`teemesh._files.atomic_write`.

    Raises
    ------
    MeshIOError
        Bad arrays, an existing file without ``overwrite``, or any refusal or failure
        of the write itself.
    """
    p = fspath(path)
    V, F, valid, degrees = check_arrays(V, F, p)
    try:
        if not overwrite and os.path.lexists(p):
            raise exists_error(p)
        atomic_write(p, render(V, F, valid, degrees).encode("ascii"), overwrite)
    except OutputFileError as e:
        raise MeshIOError(e.detail, path=e.path, hint=e.hint) from None


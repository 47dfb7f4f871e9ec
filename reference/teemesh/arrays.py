"""The one validator of the arrays the library takes: vertices, cells, id lists, options.

Every function that takes ``V`` or ``F`` from a caller checks them here, so a wrong shape or
dtype, a non-finite coordinate or an index out of range is the same
:class:`~teemesh.errors.InvalidMeshError` (``bad_array`` or ``bad_index``) everywhere."""

from __future__ import annotations

import numpy as np

from .errors import InvalidMeshError

__all__ = ["as_vertices", "as_cells", "as_ids", "check_choice", "unique_ints"]


def as_vertices(V) -> np.ndarray:
    """``V`` as a C-contiguous ``(n, 3) float64`` array of finite positions.

    Raises
    ------
    InvalidMeshError
        ``bad_array``: another shape, a non-numeric or complex dtype, a non-finite coordinate.
    """
    V = np.asarray(V)
    if V.ndim != 2 or V.shape[1] != 3 or not (np.issubdtype(V.dtype, np.number) and not np.iscomplexobj(V)):
        raise InvalidMeshError("bad_array", f"V must be an (n, 3) float array, got shape {V.shape} ({V.dtype})")
    V = np.ascontiguousarray(V, dtype=np.float64)
    finite = np.isfinite(V).all(axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0])
        raise InvalidMeshError("bad_array", f"vertex {bad} has a non-finite coordinate", where={"vertex": bad})
    return V


def as_cells(C, k: int, n: int, name: str) -> np.ndarray:
    """``C`` as a C-contiguous ``(c, k) int64`` array of vertex ids in ``[0, n)``, ``c >= 1``.

    Parameters
    ----------
    C : (c, k) int
        Cells (``k = 3`` triangles, ``k = 4`` quads).
    k, n : int
        Corners per cell and number of vertices.
    name : str
        How messages call the array (``"T"``, ``"F"``).

    Raises
    ------
    InvalidMeshError
        ``bad_array`` (shape, dtype, no cells) or ``bad_index`` (an id outside ``[0, n)``).
    """
    C = np.asarray(C)
    if C.ndim != 2 or C.shape[1] != k or (C.size and not np.issubdtype(C.dtype, np.integer)):
        raise InvalidMeshError("bad_array", f"{name} must be an ({name[0].lower()}, {k}) int array, "
                                            f"got shape {C.shape} ({C.dtype})")
    if len(C) == 0:
        raise InvalidMeshError("bad_array", f"{name} is empty")
    C = np.ascontiguousarray(C, dtype=np.int64)
    bad = (C < 0) | (C >= n)
    if bad.any():
        row = int(np.flatnonzero(bad.any(axis=1))[0])
        raise InvalidMeshError("bad_index", f"{name} row {row} = {C[row].tolist()} refers to a vertex outside 0..{n - 1}",
                               where={"face": row})
    return C


def as_ids(ids, n: int, name: str) -> np.ndarray:
    """``ids`` as ``(k,) int64`` distinct ids in ``[0, n)``; ``ValueError`` otherwise (an argument error)."""
    a = np.asarray(ids)
    if a.ndim != 1 or (a.size and not np.issubdtype(a.dtype, np.integer)):
        raise ValueError(f"{name} must be a 1-D int array, got shape {a.shape} ({a.dtype})")
    a = a.astype(np.int64)
    if a.size and (a.min() < 0 or a.max() >= n):
        raise ValueError(f"{name} has ids outside 0..{n - 1}")
    if len(unique_ints(a)) != len(a):
        raise ValueError(f"{name} repeats an id")
    return a


def check_choice(value, choices, name: str) -> str:
    """``value`` if it is one of ``choices``; ``ValueError`` otherwise."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def unique_ints(a) -> np.ndarray:
    """``np.unique(a)`` (the sorted distinct values of ``a``, flattened) for an integer array, by a
    sort and a mask: NumPy 2's unique (a hash table) is several times slower on integers. Other
    dtypes go to ``np.unique``."""
    a = np.asarray(a)
    if not np.issubdtype(a.dtype, np.integer):
        return np.unique(a)
    s = np.sort(a, axis=None)
    return s[np.concatenate(([True], s[1:] != s[:-1]))] if s.size else s

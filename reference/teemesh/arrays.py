"""The one validator of vertex and cell arrays handed to the library.

Every function that takes ``V`` or ``F`` from a caller checks them here, so a
wrong shape, dtype, a non-finite coordinate or an index out of range is the
same :class:`~teemesh.errors.InvalidMeshError` (``bad_array`` or
``bad_index``, with ``where`` naming the vertex or row) everywhere.
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidMeshError

__all__ = ["vertex_array", "cell_array"]


def vertex_array(V, *, min_rows: int = 0) -> np.ndarray:
    """``V`` as a C-contiguous ``(n, 3)`` float64 array of finite coordinates, ``n >= min_rows``.

    Raises ``InvalidMeshError("bad_array")`` for another shape, a non-real dtype, too few rows or a
    non-finite coordinate (``where={"vertex": i}``, the first such vertex).
    """
    V = np.asarray(V)
    if V.ndim != 2 or V.shape[1] != 3 or not (np.issubdtype(V.dtype, np.number) and not np.iscomplexobj(V)):
        raise InvalidMeshError("bad_array", f"V must be an (n, 3) float array, got shape {V.shape} ({V.dtype})")
    if len(V) < min_rows:
        raise InvalidMeshError("bad_array", f"V must have at least {min_rows} vertices, got {len(V)}")
    V = np.ascontiguousarray(V, dtype=np.float64)
    finite = np.isfinite(V).all(axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0])
        raise InvalidMeshError("bad_array", f"vertex {bad} has a non-finite coordinate", where={"vertex": bad})
    return V


def cell_array(C, k: int, n: int, name: str = "F") -> np.ndarray:
    """``C`` as a C-contiguous ``(c, k)`` int64 array, ``c >= 1``, of vertex ids in ``[0, n)``.

    Raises ``InvalidMeshError("bad_array")`` for another shape, a non-integer dtype or no rows, and
    ``InvalidMeshError("bad_index")`` (``where={"face": row}``) for an id outside ``[0, n)``.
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
        raise InvalidMeshError("bad_index", f"{name} row {row} = {C[row].tolist()} refers to a vertex outside "
                                            f"0..{n - 1}", where={"face": row})
    return C

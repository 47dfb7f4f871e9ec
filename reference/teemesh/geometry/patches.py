"""Base patches as arrays: extraction, smoothing, boundary frames.

A patch is a disk of quads given by local arrays ``V (n, 3)``, ``F (m, 4)``
and its boundary cycle ``boundary (b,)`` (counter-clockwise seen from the
outward normal, i.e. the direction of the faces' own orientation).
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import numpy as np
from scipy.sparse import coo_matrix

from .. import background
from ..arrays import unique_ints
from ..vectors import cross3, rows_times
from .solver import OrderedLU

__all__ = ["submesh", "smooth_interior", "smoothing_system", "clear_smoothing_memo", "boundary_frames",
           "patch_scale"]


def submesh(V: np.ndarray, F: np.ndarray, faces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local copy of the faces ``faces`` of ``(V, F)``.

    Returns
    -------
    Vp : (k, 3) float64
    Fp : (p, 4) int64
        Local ids into ``Vp``.
    ids : (k,) int64
        Global id of each local vertex (sorted ascending).
    """
    Fsel = F[np.asarray(faces, dtype=np.int64)]
    ids, local = np.unique(Fsel, return_inverse=True)
    return V[ids].copy(), local.reshape(Fsel.shape).astype(np.int64), ids


def smooth_interior(V: np.ndarray, F: np.ndarray, boundary: np.ndarray) -> np.ndarray:
    """Laplacian smoothing of a patch's interior to convergence.

    Solves the uniform (graph) Laplace equation over the quad edges for the
    interior positions with the boundary fixed: every interior vertex ends at
    the mean of its edge neighbours. One factorisation, three right-hand sides.
    The system (degrees on the diagonal, ``-1`` per edge: exact integers) is
    laid out in canonical CSC directly, and the right-hand side sums each
    interior vertex's boundary neighbours in increasing id order; it is factored as
    :class:`~teemesh.geometry.solver.OrderedLU` (positive definite: no pivoting). The system
    depends on ``F`` and ``boundary`` only: each thread keeps its last :data:`_SMOOTHING_MEMO`
    factorisations (a decomposition step smooths its base patch to
    record the extrusion and again to apply the record, often with the same
    local connectivity), and a kept one gives the same bits.

    Returns
    -------
    Vs : (n, 3) float64, boundary rows equal to ``V[boundary]``.
    """
    Vs = np.array(V, dtype=np.float64)
    F, boundary = np.asarray(F, dtype=np.int64), np.asarray(boundary, dtype=np.int64)
    interior, lu, L_IB = _smoothing_system(len(V), F, boundary)
    if lu is not None:
        Vs[interior] = lu.solve(-(L_IB @ Vs))
    return Vs


#: How many smoothing systems :func:`smooth_interior` keeps (the most recently used).
_SMOOTHING_MEMO = 2
#: Each thread keeps its own systems: SciPy's SuperLU frees a factorisation's memory only in the
#: thread that made it (one made in the background thread and let go in the main thread is never
#: freed: scipy/scipy#15921), so a factorisation must not change threads.
_local = threading.local()


def _systems() -> OrderedDict:
    """This thread's kept systems: key -> ``(interior, factors, L_IB)``."""
    if not hasattr(_local, "systems"):
        _local.systems = OrderedDict()
    return _local.systems


def clear_smoothing_memo() -> None:
    """Let go of the smoothing systems :func:`smooth_interior` keeps, in this thread and in the
    background thread (a benchmark times a first smoothing)."""
    _systems().clear()
    if background.enabled() and not background.in_worker():
        background.submit(clear_smoothing_memo).result()


def _smoothing_system(n: int, F: np.ndarray, boundary: np.ndarray) -> tuple:
    """``(interior ids, SuperLU factors of L_II or None, L_IB)`` of the uniform smoothing system
    (this thread keeps it for its next calls with the same ``n``, ``F`` and ``boundary``)."""
    key = (n, F.tobytes(), boundary.tobytes())
    kept = _systems()
    if key in kept:
        kept.move_to_end(key)
        return kept[key]
    got = kept[key] = _assemble_smoothing(n, F, boundary)
    if len(kept) > _SMOOTHING_MEMO:
        kept.popitem(last=False)
    return got


def _assemble_smoothing(n: int, F: np.ndarray, boundary: np.ndarray) -> tuple:
    interior, A, L_IB = smoothing_system(n, F, boundary)
    return interior, (OrderedLU(A) if len(interior) else None), L_IB


def smoothing_system(n: int, F: np.ndarray, boundary: np.ndarray) -> tuple:
    """The system :func:`smooth_interior` solves: ``(interior ids (k,) int64, L_II (k, k) CSC,
    L_IB (k, n) CSR)`` of the uniform Laplacian over the quad edges of ``F (m, 4)`` on ``n``
    vertices, the ``boundary`` ids fixed (``L_II`` and ``L_IB`` are ``None`` when ``k == 0``)."""
    on_boundary = np.zeros(n, dtype=bool)
    on_boundary[boundary] = True
    interior = np.flatnonzero(~on_boundary)
    if len(interior) == 0:
        return interior, None, None
    a = F.ravel()
    b = F[:, [1, 2, 3, 0]].ravel()
    key = unique_ints(np.minimum(a, b) * n + np.maximum(a, b))       # each edge once
    i, j = key // n, key % n
    deg = np.bincount(np.concatenate((i, j)), minlength=n).astype(np.float64)
    pos = np.cumsum(~on_boundary) - 1                                 # interior id -> row
    both = ~on_boundary[i] & ~on_boundary[j]
    r = np.concatenate((pos[interior], pos[i[both]], pos[j[both]]))
    c = np.concatenate((pos[interior], pos[j[both]], pos[i[both]]))
    val = np.concatenate((deg[interior], -np.ones(2 * int(both.sum()))))
    k = len(interior)
    A = coo_matrix((val, (r, c)), shape=(k, k)).tocsc()
    one = on_boundary[i] != on_boundary[j]                            # an interior and a boundary end
    inner = np.where(on_boundary[i[one]], j[one], i[one])
    outer = np.where(on_boundary[i[one]], i[one], j[one])
    L_IB = coo_matrix((-np.ones(len(inner)), (pos[inner], outer)), shape=(k, n)).tocsr()
    return interior, A, L_IB


def patch_scale(V: np.ndarray, boundary: np.ndarray) -> float:
    """Size of a patch: its boundary perimeter over ``2 pi`` (a circle's radius)."""
    P = V[boundary]
    return float(np.linalg.norm(np.concatenate((P[1:], P[:1])) - P, axis=1).sum() / (2.0 * np.pi))


def boundary_frames(V: np.ndarray, F: np.ndarray, boundary: np.ndarray) -> np.ndarray:
    """Orthonormal frames at the boundary vertices of a patch.

    Columns ``(t, n, b)``: ``t`` the boundary tangent ``(x[j+1] - x[j-1])``
    normalised; ``n`` the area-weighted vertex normal of the patch's quads
    (cross product of the diagonals), made orthogonal to ``t``; ``b = n x t``,
    pointing into the patch. A degenerate normal falls back to the patch's mean
    normal, then to any vector orthogonal to ``t``.

    Returns
    -------
    R : (b, 3, 3) float64, ``R[j] @ c`` maps frame coordinates to space.
    """
    P = V[boundary]
    t = np.concatenate((P[1:], P[:1])) - np.concatenate((P[-1:], P[:-1]))
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    fn = cross3(V[F[:, 2]] - V[F[:, 0]], V[F[:, 3]] - V[F[:, 1]])
    vn = np.zeros_like(V)
    for i in range(4):
        np.add.at(vn, F[:, i], fn)
    nrm = vn[boundary]
    mean = fn.sum(axis=0)
    nrm = nrm - (nrm * t).sum(axis=1, keepdims=True) * t
    length = np.linalg.norm(nrm, axis=1)
    weak = length <= 1e-12 * max(np.abs(nrm).max(), 1e-300)
    if weak.any():
        alt = mean - rows_times(t[weak], mean)[:, None] * t[weak]
        pick = np.where(np.abs(t[weak, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
        bad = np.linalg.norm(alt, axis=1) <= 1e-12
        alt[bad] = cross3(t[weak][bad], pick[bad])
        nrm[weak] = alt
        length = np.linalg.norm(nrm, axis=1)
    nrm /= length[:, None]
    b = cross3(nrm, t)
    return np.stack([t, nrm, b], axis=2)

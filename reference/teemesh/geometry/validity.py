"""Geometric validity of a closed quad mesh: self-intersections, folded faces,
degenerate faces and orientation (a generated shape must be a solid).

:func:`geometric_check` works on the mesh moved to its vertex centroid and
divided by its *scale*: twice the root-mean-square distance of the vertices
from the centroid (a stand-in for the bounding-box diagonal that, unlike it,
does not change under rotation; for a cube it is the diagonal). So the answer
does not change under rigid motion or uniform scaling.

Each quad ``(a, b, c, d)`` is split along its diagonal ``a-c`` into the
triangles ``(a, b, c)`` and ``(a, c, d)``. Candidate pairs come from a uniform
grid over the triangles' bounding boxes; pairs of faces that share a vertex are
dropped, and the rest get an exact test, all vectorised: two triangles in
general position meet when an edge of one crosses the plane of the other inside
it; coplanar pairs are tested in 2-D (meeting edges, or a vertex inside the
other triangle). Faces that share no vertex must be disjoint, so touching
counts as an intersection, up to the distance :data:`EPS` on the normalised mesh.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidMeshError
from ..arrays import as_cells, as_vertices

__all__ = ["EPS", "AREA_TOL", "MAX_LISTED", "geometric_check", "quad_triangles", "triangle_pairs",
           "triangles_intersect"]

#: Points closer than ``EPS`` (on the mesh divided by its scale) count as touching.
EPS = 1e-9
#: A face is degenerate when its area is below ``AREA_TOL`` times the squared scale.
AREA_TOL = 1e-6
#: At most this many face indices are listed per kind of fault.
MAX_LISTED = 20
#: Candidate pairs tested at once (bounds the working memory of the exact test).
_CHUNK = 1 << 18


def quad_triangles(F: np.ndarray) -> np.ndarray:
    """The triangles ``(2m, 3) int64`` of quads ``F : (m, 4)``: row ``2i`` is ``(a, b, c)``,
    row ``2i + 1`` is ``(a, c, d)`` of face ``i = (a, b, c, d)``."""
    F = np.asarray(F, dtype=np.int64)
    return np.stack([F[:, [0, 1, 2]], F[:, [0, 2, 3]]], axis=1).reshape(-1, 3)


def _normalised(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(X, F)``: ``V`` checked against ``F``, moved to its centroid and divided by the mesh scale,
    ``(n, 3) float64``, and ``F`` checked, ``(m, 4) int64``."""
    V = as_vertices(V)
    if len(V) == 0:
        raise InvalidMeshError("bad_array", "V has no vertices")
    F = as_cells(F, 4, len(V), "F")
    X = V - V.mean(axis=0)
    scale = 2.0 * float(np.sqrt((X * X).sum(axis=1).mean()))
    return X / (scale if scale > 0 else 1.0), F


def _det(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Row-wise ``det[a, b, c]`` of ``(k, 3)`` arrays, ``(k,)``."""
    return np.einsum("ij,ij->i", a, np.cross(b, c))


def _distinct(x: np.ndarray) -> np.ndarray:
    """The distinct values of the ``int64`` array ``x``, ascending (a sort: faster than a hash here)."""
    x = np.sort(x)
    return x[np.r_[True, x[1:] != x[:-1]]] if len(x) else x


def _run_pairs(ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All ``(k, l)`` with ``k < l < ends[k]``, as two ``int64`` arrays (``ends`` non-decreasing runs)."""
    count = np.maximum(ends - np.arange(len(ends)) - 1, 0)
    first = np.repeat(np.arange(len(ends)), count)
    return first, first + 1 + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)


def triangle_pairs(X: np.ndarray, T: np.ndarray, block: np.ndarray | None = None) -> np.ndarray:
    """Pairs ``(p, 2) int64`` (``i < j``, ascending) of triangles whose bounding boxes overlap.

    A uniform grid of cells twice the median triangle size (coarser when big triangles would fill
    too many cells): triangles sharing a cell are candidates, then their boxes are compared.

    Parameters
    ----------
    X : (n, 3) float64
    T : (t, 3) int64
    block : (t,) int64, optional
        Pairs with equal ``block`` (the triangles of one face) are left out.
    """
    P = X[T]
    lo, hi = P.min(axis=1), P.max(axis=1)
    h = max(2.0 * float(np.median((hi - lo).max(axis=1))), float(np.abs(X).max()) * 1e-6, 1e-300)
    while True:
        a = np.floor((lo - lo.min(axis=0)) / h).astype(np.int64)
        span = np.floor((hi - lo.min(axis=0)) / h).astype(np.int64) - a + 1
        cells = span.prod(axis=1)
        if cells.sum() <= 16 * len(T):
            break
        h *= 2.0
    # every (triangle, cell) it overlaps, the cell as one integer key
    tri = np.repeat(np.arange(len(T)), cells)
    r = np.arange(cells.sum()) - np.repeat(np.cumsum(cells) - cells, cells)
    sx, sy = span[tri, 0], span[tri, 1]
    c = a[tri] + np.stack([r % sx, (r // sx) % sy, r // (sx * sy)], axis=1)
    size = c.max(axis=0) + 1
    key = (c[:, 0] * size[1] + c[:, 1]) * size[2] + c[:, 2]
    order = np.lexsort((tri, key))
    key, tri = key[order], tri[order]
    ends = np.searchsorted(key, key, side="right")
    first, second = _run_pairs(ends)
    i, j = tri[first], tri[second]
    pair = _distinct(np.minimum(i, j) * len(T) + np.maximum(i, j))
    pairs = np.stack([pair // len(T), pair % len(T)], axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    keep = ((lo[pairs[:, 0]] <= hi[pairs[:, 1]]) & (lo[pairs[:, 1]] <= hi[pairs[:, 0]])).all(axis=1)
    pairs = pairs[keep]
    if block is not None:
        pairs = pairs[block[pairs[:, 0]] != block[pairs[:, 1]]]
    return pairs


def _unit_normals(A: np.ndarray) -> np.ndarray:
    """Unit normals ``(k, 3)`` of triangles ``A : (k, 3, 3)``; zero for a triangle without area."""
    n = np.cross(A[:, 1] - A[:, 0], A[:, 2] - A[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > EPS * EPS)


def _in_triangle(A: np.ndarray, n: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Whether points ``x : (k, 3)`` in the planes of triangles ``A`` (unit normals ``n``) lie in the
    closed triangles, up to the distance :data:`EPS` (the in-plane distances to the three edge lines)."""
    out = np.ones(len(A), dtype=bool)
    for i in range(3):
        u, v = A[:, i], A[:, (i + 1) % 3]
        e = v - u
        dist = _det(n, e, x - u) / np.maximum(np.linalg.norm(e, axis=1), EPS)
        out &= dist >= -EPS
    return out


def _crossings(A: np.ndarray, B: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Whether an edge of triangle ``B`` meets triangle ``A`` where it crosses ``A``'s plane: its ends lie
    on both sides (one may lie on it, not both) and the crossing point is in the closed triangle ``A``
    (``(k, 3, 3)`` each; ``n``: ``A``'s unit normals). An edge in the plane is left to the other tests."""
    side = np.einsum("kij,kj->ki", B - A[:, :1], n)                 # signed distances of B's vertices
    hit = np.zeros(len(A), dtype=bool)
    for i in range(3):
        sp, sq = side[:, i], side[:, (i + 1) % 3]
        crosses = (np.minimum(sp, sq) <= EPS) & (np.maximum(sp, sq) >= -EPS) & (np.abs(sp - sq) > EPS)
        t = np.clip(np.divide(sp, sp - sq, out=np.zeros_like(sp), where=crosses), 0.0, 1.0)
        x = B[:, i] + t[:, None] * (B[:, (i + 1) % 3] - B[:, i])
        hit |= crosses & _in_triangle(A, n, x)
    return hit


def _coplanar_overlap(A: np.ndarray, B: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Whether coplanar triangles ``A, B : (k, 3, 3)`` (``n``: their plane's unit normals) meet: two
    closed edges meet, or a vertex of one lies in the other."""

    def line(p, q, r):                              # signed distance of r from the line p-q, in the plane
        return _det(n, q - p, r - p) / np.maximum(np.linalg.norm(q - p, axis=1), EPS)

    def apart(x, y):                                # strictly on one side
        return (x > EPS) & (y > EPS) | (x < -EPS) & (y < -EPS)

    hit = np.zeros(len(A), dtype=bool)
    for i in range(3):
        p, q = A[:, i], A[:, (i + 1) % 3]
        for j in range(3):
            r, s = B[:, j], B[:, (j + 1) % 3]
            boxes = ((np.minimum(p, q) <= np.maximum(r, s) + EPS) & (np.minimum(r, s) <= np.maximum(p, q) + EPS))
            hit |= boxes.all(axis=1) & ~apart(line(p, q, r), line(p, q, s)) & ~apart(line(r, s, p), line(r, s, q))
    for P, Q in ((A, B), (B, A)):
        for i in range(3):
            hit |= _in_triangle(Q, n, P[:, i])
    return hit


def triangles_intersect(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Whether the closed triangles ``A[k]`` and ``B[k]`` (``(k, 3, 3) float64``, of a mesh of scale 1)
    meet, ``(k,) bool``: touching counts, up to the distance :data:`EPS`. A triangle without area
    meets nothing (such faces are reported as degenerate)."""
    nA, nB = _unit_normals(A), _unit_normals(B)
    side = np.einsum("kij,kj->ki", B - A[:, :1], nA)
    flat = (np.linalg.norm(nA, axis=1) == 0) | (np.linalg.norm(nB, axis=1) == 0)
    coplanar = (np.abs(side) <= EPS).all(axis=1) & ~flat
    hit = (_crossings(A, B, nA) | _crossings(B, A, nB)) & ~flat
    if coplanar.any():
        hit[coplanar] = _coplanar_overlap(A[coplanar], B[coplanar], nA[coplanar])
    return hit


def _folded(X: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Faces whose two triangles' normals point apart (negative dot product) for both diagonal splits."""
    a, b, c, d = (X[F[:, i]] for i in range(4))
    ac = np.einsum("ij,ij->i", np.cross(b - a, c - a), np.cross(c - a, d - a))
    bd = np.einsum("ij,ij->i", np.cross(b - a, d - a), np.cross(c - b, d - b))
    return (ac < 0) & (bd < 0)


def _areas(X: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Quad areas ``(m,)``: the mean over both diagonal splits of the two triangles' areas."""
    a, b, c, d = (X[F[:, i]] for i in range(4))

    def twice_area(u, v, w):
        return np.linalg.norm(np.cross(v - u, w - u), axis=1)

    return (twice_area(a, b, c) + twice_area(a, c, d) + twice_area(a, b, d) + twice_area(b, c, d)) / 4.0


def _listed(mask: np.ndarray) -> list[int]:
    return np.flatnonzero(mask)[:MAX_LISTED].tolist()


def geometric_check(V: np.ndarray, F: np.ndarray) -> dict:
    """Whether a closed quad mesh bounds a solid: no self-intersection, no folded or degenerate
    face, outward orientation.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 4) int64
        A closed, consistently oriented mesh (e.g. FEQ); the signed volume means nothing otherwise.

    Returns
    -------
    dict
        ``ok`` (bool): none of the faults below. ``self_intersections`` (int): pairs of faces that
        share no vertex and whose triangles meet (touching counts). ``inverted`` (int):
        folded faces, whose two triangles' normals point apart (negative dot product) whichever
        diagonal splits the quad. ``inside_out`` (bool): the signed volume is negative (faces
        oriented against the surface, i.e. inwards). ``degenerate`` (int): faces of area below
        :data:`AREA_TOL` times the squared scale (see the module docstring). ``volume`` (float):
        the signed volume over the scale cubed. ``intersecting_faces``, ``inverted_faces``,
        ``degenerate_faces``: the first :data:`MAX_LISTED` offending face indices, ascending.
        Everything is invariant to rigid motion and uniform scaling.

    Raises
    ------
    InvalidMeshError
        ``bad_array`` or ``bad_index``: arrays of the wrong shape or dtype, non-finite coordinates,
        indices out of range.
    """
    X, F = _normalised(V, F)
    T = quad_triangles(F)
    owner = np.repeat(np.arange(len(F)), 2)
    pairs = triangle_pairs(X, T, owner)
    fa, fb = owner[pairs[:, 0]], owner[pairs[:, 1]]
    apart = ~(F[fa][:, :, None] == F[fb][:, None, :]).any(axis=(1, 2))
    pairs = pairs[apart]
    hit = np.concatenate([triangles_intersect(X[T[p[:, 0]]], X[T[p[:, 1]]])
                          for p in np.split(pairs, np.arange(_CHUNK, len(pairs), _CHUNK))])
    face_pairs = _distinct(owner[pairs[hit, 0]] * len(F) + owner[pairs[hit, 1]])
    intersecting = np.zeros(len(F), dtype=bool)
    intersecting[face_pairs // len(F)] = intersecting[face_pairs % len(F)] = True
    folded = _folded(X, F)
    degenerate = _areas(X, F) < AREA_TOL
    P = X[T]
    volume = float(_det(P[:, 0], P[:, 1], P[:, 2]).sum() / 6.0)
    return {"ok": bool(not len(face_pairs) and not folded.any() and not degenerate.any() and volume > 0),
            "self_intersections": int(len(face_pairs)), "inverted": int(folded.sum()), "inside_out": volume < 0,
            "degenerate": int(degenerate.sum()), "volume": volume,
            "intersecting_faces": _listed(intersecting), "inverted_faces": _listed(folded),
            "degenerate_faces": _listed(degenerate)}

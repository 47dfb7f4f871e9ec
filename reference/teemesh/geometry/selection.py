"""Selecting a base patch from a remembered patch by a closed (u, v) loop.

Every remembered extended base patch carries a harmonic map onto the unit
disk: a ``(u, v)`` per vertex and, because each quad is split into four
triangles around an inserted centre vertex, a ``(u, v)`` per face centre. A
later extrusion names its base patch by a closed loop in that domain (written
in TEE as generic-extrusion ids, see :mod:`teemesh.geometry.generic`). This
module turns a loop back into faces, in three ways:

- :func:`select_faces` is the **normative rule** (Pandey et al.): the faces
  whose centre lies strictly inside the loop by the even-odd rule of
  :func:`points_in_loop`; the pure-quad executor uses it with the
  regularisation of SPEC.md section 11.3 (:func:`nearest_centre` when no
  centre is inside, :func:`largest_filled_component` when the faces are
  not a disk). :func:`loop_clearance` measures how far a loop keeps from
  the centres (in face sizes, :func:`face_sizes_uv`): how much the map may
  move before the loop selects other faces.
- :func:`select_faces_flux` is the paper's quad-only "flux" method: a cycle of
  patch edges that follows the loop, found with a Kruskal forest over
  loop-aware edge weights and dynamic time warping (:func:`dtw_distance`).
- :func:`select_faces_cut` is the quad-dominant method: the patch is cut along
  the loop and the cut faces are triangulated (constrained Delaunay, package
  ``triangle``), so the selection is exactly the loop's interior. Its output is
  **not** a pure-quad patch.

:func:`selection_boundary_uv` is the inverse used by decomposition: the loop to
record for a face set. All functions take plain arrays: ``uv (n, 2)`` float per
patch vertex and ``F (m, 4)`` int quads over local ids ``0..n-1``,
counter-clockwise in (u, v) (as a harmonic map of an outward-oriented patch
gives them).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from ..errors import InvalidMeshError, NotDiskError, SelectionError
from ..mesh.extrude import patch_boundary
from ..mesh.halfedge import QuadMesh
from .records import locate

__all__ = [
    "EPS", "check_loop", "first_crossings", "removal_keeps_simple", "points_in_loop",
    "face_centres_uv", "select_faces", "nearest_centre", "largest_filled_component", "face_sizes_uv",
    "loop_clearance", "selection_boundary_uv",
    "dtw_distance", "select_faces_flux", "CutPatch", "select_faces_cut",
]

# Elements per vectorised block (points x loop edges and the like).
_CHUNK = 1 << 20


# -- arrays -----------------------------------------------------------------------

def _patch(uv, F) -> tuple[np.ndarray, QuadMesh]:
    """Validate ``uv (n, 2)`` and ``F (m, 4)``; return ``uv`` as float64 and the open QuadMesh."""
    uv = np.asarray(uv)
    if uv.ndim != 2 or uv.shape[1] != 2 or not np.issubdtype(uv.dtype, np.number):
        raise InvalidMeshError("bad_array", f"uv must be an (n, 2) float array, got shape {uv.shape}")
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    mesh = QuadMesh(np.c_[uv, np.zeros(len(uv))], F, closed=False)
    return uv, mesh


def _centres(uv: np.ndarray, F: np.ndarray, uv_centres) -> np.ndarray:
    if uv_centres is None:
        return face_centres_uv(uv, F)
    c = np.asarray(uv_centres, dtype=np.float64)
    if c.shape != (len(F), 2) or not np.isfinite(c).all():
        raise InvalidMeshError("bad_array", f"uv_centres must be a finite ({len(F)}, 2) array, got shape {c.shape}")
    return c


def face_centres_uv(uv, F) -> np.ndarray:
    """Default face centres: the mean of each quad's corner (u, v).

    Parameters
    ----------
    uv : (n, 2) float
    F : (m, 4) int

    Returns
    -------
    centres : (m, 2) float64
    """
    uv = np.asarray(uv, dtype=np.float64)
    return uv[np.asarray(F, dtype=np.int64)].mean(axis=1)


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Twice the signed area of triangles ``(a, b, c)`` (``(..., 2)`` arrays)."""
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])


def _signed_area(P: np.ndarray) -> float:
    """Signed (shoelace) area of the closed polygon ``P (L, 2)``; positive when counter-clockwise."""
    Q = np.roll(P, -1, axis=0)
    return 0.5 * float(np.sum(P[:, 0] * Q[:, 1] - Q[:, 0] * P[:, 1]))


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p (..., 2)`` to segments ``a-b (..., 2)`` (broadcast)."""
    ab = b - a
    den = np.einsum("...i,...i->...", ab, ab)
    t = np.einsum("...i,...i->...", p - a, ab) / np.where(den > 0, den, 1.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[..., None] * ab
    return np.sqrt(np.einsum("...i,...i->...", p - q, p - q))


def _segment_segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Distance between segments ``p0-p1`` and ``q0-q1`` (``(..., 2)``, broadcast); 0 where they cross."""
    d = np.minimum(np.minimum(_point_segment_distance(p0, q0, q1), _point_segment_distance(p1, q0, q1)),
                   np.minimum(_point_segment_distance(q0, p0, p1), _point_segment_distance(q1, p0, p1)))
    o1, o2 = _orient(p0, p1, q0), _orient(p0, p1, q1)
    o3, o4 = _orient(q0, q1, p0), _orient(q0, q1, p1)
    cross = (o1 * o2 < 0) & (o3 * o4 < 0)
    return np.where(cross, 0.0, d)


def _rows_per_chunk(width: int) -> int:
    return max(1, _CHUNK // max(1, width))


# -- the loop -----------------------------------------------------------------------

def check_loop(loop_uv) -> np.ndarray:
    """Validate a selection loop and return it as ``(L, 2) float64``.

    The loop is a closed polygon given by its vertices in order, the closing
    edge ``loop[-1] -> loop[0]`` implied; either orientation is accepted. A
    copy of the first point at the end is dropped. The rest are the
    conditions SPEC.md section 5.2 puts on a TEE loop, applied to points:
    at least three points, all distinct, and the polygon **simple**: no two
    adjacent edges ``e_{t-1}, e_t`` overlap (``p_{t+1}`` on the ray from
    ``p_t`` through ``p_{t-1}``) and no two non-adjacent edges intersect,
    touching included. ``orient(a, b, c) = (b.x - a.x)(c.y - a.y) - (b.y -
    a.y)(c.x - a.x)`` is computed in binary64 and ``|orient| <= 1e-13``
    counts as zero (:data:`EPS`, exact for generic-extrusion points; the
    same test as :func:`first_crossings`, which the TEE checker runs on many
    loops at once).

    Parameters
    ----------
    loop_uv : (L, 2) float

    Returns
    -------
    loop : (L, 2) float64 (``L - 1`` rows when the start was repeated).

    Raises
    ------
    SelectionError
        ``bad_loop``, with ``where`` naming the offending ``points`` or
        ``edges`` (edge ``t`` runs from point ``t`` to point ``t + 1``).
    """
    P = np.asarray(loop_uv)
    if P.ndim != 2 or P.shape[1] != 2 or not np.issubdtype(P.dtype, np.number):
        raise SelectionError("bad_loop", f"the loop must be an (L, 2) array of (u, v), got shape {P.shape}")
    P = np.ascontiguousarray(P, dtype=np.float64)
    if not np.isfinite(P).all():
        bad = int(np.flatnonzero(~np.isfinite(P).all(axis=1))[0])
        raise SelectionError("bad_loop", f"loop point {bad} is not finite", where={"point": bad})
    if len(P) > 1 and (P[-1] == P[0]).all():
        P = P[:-1]
    if len(P) < 3:
        raise SelectionError("bad_loop", f"the loop has {len(P)} points, at least 3 are needed",
                             where={"points": len(P)})
    _, first, inverse, counts = np.unique(P, axis=0, return_index=True, return_inverse=True, return_counts=True)
    if (counts > 1).any():
        again = np.flatnonzero(counts[inverse.ravel()] > 1)
        j = int(again[again != first[inverse.ravel()[again]]][0])
        i = int(first[inverse.ravel()[j]])
        raise SelectionError("bad_loop", f"loop points {i} and {j} are equal", where={"points": [i, j]},
                             hint="a loop passes through each point once")
    pair = first_crossings(P, [len(P)])[0]
    if pair is not None:
        i, j = pair
        how = "overlaps" if j == i + 1 or (i == 0 and j == len(P) - 1) else "meets"
        raise SelectionError("bad_loop", f"loop edge {i} {how} edge {j}: the loop is not simple",
                             where={"edges": [i, j]}, hint="draw a simple closed curve; one loop per region")
    return P


#: Collinearity tolerance of the simplicity test (SPEC.md section 5.2): ``|orient| <= EPS`` is zero.
#: For the generic extrusion's points every triple has ``|orient| < 2e-15`` or ``> 1.4e-11``, so
#: the test classifies them exactly.
EPS = 1e-13
_BATCH = 1 << 20      # edge pairs evaluated per numpy call


def _sign(o: np.ndarray) -> np.ndarray:
    return (o > EPS).astype(np.int8) - (o < -EPS).astype(np.int8)


def _in_box(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``c`` within the bounding box of ``a b`` (grown by the tolerance)."""
    return ((c >= np.minimum(a, b) - EPS) & (c <= np.maximum(a, b) + EPS)).all(axis=-1)


def _segments_meet(a, b, c, d) -> np.ndarray:
    """Closed segments ``a b`` and ``c d`` share a point (broadcast over ``(..., 2)``)."""
    s1, s2 = _sign(_orient(a, b, c)), _sign(_orient(a, b, d))
    s3, s4 = _sign(_orient(c, d, a)), _sign(_orient(c, d, b))
    hit = (s1 * s2 < 0) & (s3 * s4 < 0)
    hit |= (s1 == 0) & _in_box(a, b, c)
    hit |= (s2 == 0) & _in_box(a, b, d)
    hit |= (s3 == 0) & _in_box(c, d, a)
    hit |= (s4 == 0) & _in_box(c, d, b)
    return hit


@lru_cache(maxsize=256)
def _pairs(L: int) -> tuple[np.ndarray, np.ndarray]:
    """Non-adjacent edge pairs ``(i, j)``, ``i < j``, in lexicographic order."""
    i, j = np.triu_indices(L, 2)
    keep = ~((i == 0) & (j == L - 1))
    return i[keep], j[keep]


def _pairs_rows(L: int, r0: int, r1: int):
    """Non-adjacent pairs with first edge in ``[r0, r1)``, lexicographic."""
    i = np.repeat(np.arange(r0, r1), L)
    j = np.tile(np.arange(L), r1 - r0)
    keep = (j >= i + 2) & ~((i == 0) & (j == L - 1))
    return i[keep], j[keep]


def first_crossings(points: np.ndarray, lengths) -> list[tuple[int, int] | None]:
    """For each loop, the first pair of offending edges, or None if simple.

    Parameters
    ----------
    points : (N, 2) float64
        The loops' points one loop after the other.
    lengths : (m,) int
        Length ``L >= 3`` of each loop (summing to ``N``); the points of a
        loop are pairwise distinct.

    Returns
    -------
    list of (int, int) or None, one per loop
        Edge indices ``(i, j)``, ``i < j``, within the loop: two adjacent
        edges that overlap (``j == i + 1``, or ``(0, L - 1)``; the first
        such vertex) take precedence over two non-adjacent edges that
        intersect (the lexicographically first pair).
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    lengths = np.asarray(lengths, dtype=np.int64).reshape(-1)
    m = len(lengths)
    out: list = [None] * m
    if m == 0:
        return out
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    owner = np.repeat(np.arange(m), lengths)
    idx = np.arange(len(P))
    local = idx - starts[owner]
    L_of = lengths[owner]
    nxt = starts[owner] + (local + 1) % L_of
    prv = starts[owner] + (local - 1) % L_of
    # adjacent edges e_{t-1}, e_t overlap: p[t+1] on the ray from p[t] through p[t-1]
    o = _orient(P[prv], P, P[nxt])
    dot = np.einsum("ij,ij->i", P[prv] - P, P[nxt] - P)
    fold = np.flatnonzero((np.abs(o) <= EPS) & (dot > 0))
    folded = np.zeros(m, dtype=bool)
    if fold.size:
        loops, first = np.unique(owner[fold], return_index=True)
        for n, v in zip(loops.tolist(), fold[first].tolist()):
            t, L = int(local[v]), int(lengths[n])
            out[n] = (t - 1, t) if t > 0 else (0, L - 1)
            folded[n] = True
    # non-adjacent pairs, grouped by loop length
    todo = np.flatnonzero(~folded & (lengths > 3))
    for L in np.unique(lengths[todo]).tolist():
        group = todo[lengths[todo] == L]
        pi, pj = _pairs(L) if (L - 1) * (L - 2) // 2 <= _BATCH else (None, None)
        if pi is None:
            for n in group.tolist():
                out[n] = _big_loop(P, int(starts[n]), L, nxt)
            continue
        per = max(1, _BATCH // max(1, len(pi)))
        for c in range(0, len(group), per):
            chunk = group[c: c + per]
            base = starts[chunk][:, None]
            I = (base + pi[None, :]).ravel()
            J = (base + pj[None, :]).ravel()
            hit = _segments_meet(P[I], P[nxt[I]], P[J], P[nxt[J]]).reshape(len(chunk), len(pi))
            rows = np.flatnonzero(hit.any(axis=1))
            for r in rows.tolist():
                k = int(np.argmax(hit[r]))
                out[int(chunk[r])] = (int(pi[k]), int(pj[k]))
    return out


def _big_loop(P: np.ndarray, s: int, L: int, nxt: np.ndarray):
    """First crossing pair of one loop too big for a batch, in row blocks."""
    step = max(1, _BATCH // L)
    for r0 in range(0, L - 2, step):
        i, j = _pairs_rows(L, r0, min(L - 2, r0 + step))
        I, J = s + i, s + j
        k = np.flatnonzero(_segments_meet(P[I], P[nxt[I]], P[J], P[nxt[J]]))
        if k.size:
            return int(i[k[0]]), int(j[k[0]])
    return None



def removal_keeps_simple(P: np.ndarray, t: int) -> bool:
    """Whether the simple loop ``P (L, 2)`` stays simple (:func:`check_loop`'s test, :data:`EPS`)
    without its point ``t``: only the new edge ``P[t-1] -> P[t+1]`` and the angles at its two
    ends are new, so this costs ``O(L)`` instead of ``O(L^2)``.

    Parameters
    ----------
    P : (L, 2) float64
        A simple loop (as :func:`check_loop` accepts it), ``L >= 4``.
    t : int
        The point to drop, ``0 <= t < L``.
    """
    Q = np.delete(np.asarray(P, dtype=np.float64), t, axis=0)
    n = len(Q)
    if n <= 4:
        return first_crossings(Q, [n])[0] is None
    k = (t - 1) % n                                    # the new edge runs from Q[k] to Q[k + 1]
    idx = np.array([k - 1, k, k + 1, k + 2]) % n
    prv, mid, nxt = Q[idx[:2]], Q[idx[1:3]], Q[idx[2:]]
    if ((np.abs(_orient(prv, mid, nxt)) <= EPS) & (((prv - mid) * (nxt - mid)).sum(axis=1) > 0)).any():
        return False
    j = (k + 2 + np.arange(n - 3)) % n                 # the edges not adjacent to the new one
    return not _segments_meet(Q[k][None], Q[(k + 1) % n][None], Q[j], Q[(j + 1) % n]).any()


def points_in_loop(points, loop_uv) -> np.ndarray:
    """The normative point-in-loop test (TEE selection rule).

    Normative text. A point ``c = (x, y)`` is *inside* the closed polygon
    ``p_0 .. p_{L-1}`` (edge ``i`` runs from ``a = p_i`` to ``b = p_{(i+1) mod
    L}``) when the number of edges that *cross the ray* from ``c`` towards
    ``+x`` is odd. Edge ``i`` crosses the ray when exactly one of
    ``a.y <= y`` and ``b.y <= y`` holds (half-open in ``y``: an endpoint at the
    ray's height counts as below it, horizontal edges never cross) and, with
    ``lo``, ``hi`` its endpoints ordered so that ``lo.y <= y < hi.y``,

        ``(hi.x - lo.x) * (y - lo.y) - (x - lo.x) * (hi.y - lo.y) > 0``

    (``c`` strictly left of the upward edge). All arithmetic is IEEE-754
    binary64, each product and difference rounded as written (no fused
    multiply-add, no reassociation), so the result is the same on every
    platform. For a point exactly on the loop this resolves deterministically:
    on an axis-aligned square ``[0, 1]^2`` the open left and bottom sides and
    the corner ``(0, 0)`` are inside, the right and top sides outside. The
    orientation of the loop does not matter.

    Parameters
    ----------
    points : (q, 2) float
    loop_uv : (L, 2) float
        Implicitly closed; not validated here (see :func:`check_loop`).

    Returns
    -------
    inside : (q,) bool
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    P = np.asarray(loop_uv, dtype=np.float64).reshape(-1, 2)
    A, B = P, np.roll(P, -1, axis=0)
    up = A[:, 1] <= B[:, 1]
    lo = np.where(up[:, None], A, B)
    hi = np.where(up[:, None], B, A)
    dx, dy = hi[:, 0] - lo[:, 0], hi[:, 1] - lo[:, 1]
    # an edge crosses the ray of exactly the points with lo.y <= y < hi.y: with the points sorted by
    # y those are one run per edge, so only those (point, edge) pairs are tested
    by_y = np.argsort(pts[:, 1], kind="stable")
    ys = pts[by_y, 1]
    first = np.searchsorted(ys, lo[:, 1], side="left")
    n = np.searchsorted(ys, hi[:, 1], side="left") - first
    n = np.maximum(n, 0)
    edge = np.repeat(np.arange(len(P)), n)
    point = by_y[np.arange(int(n.sum())) + np.repeat(first - (np.cumsum(n) - n), n)]
    x, y = pts[point, 0], pts[point, 1]
    left = dx[edge] * (y - lo[edge, 1]) - (x - lo[edge, 0]) * dy[edge] > 0
    return (np.bincount(point[left], minlength=len(pts)) & 1).astype(bool)


# -- rule 1 ---------------------------------------------------------------------------

def _require_disk(mesh: QuadMesh, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`patch_boundary` with its verdict re-raised as :class:`SelectionError`."""
    try:
        return patch_boundary(mesh, faces)
    except NotDiskError as err:
        reason = err.reason if err.reason in ("empty", "disconnected", "pinched", "holes") else "not_disk"
        raise SelectionError(reason, f"the selected faces are not a disk: {err.detail}",
                             where={**err.where, "selected": [int(f) for f in faces]},
                             hint="the loop must enclose one disk of face centres") from None


def select_faces(uv, F, loop_uv, *, uv_centres=None, validate: bool = True,
                 regularise: bool = False) -> np.ndarray:
    """Select the faces whose centre lies strictly inside a closed loop (normative rule).

    A face is selected iff its centre (u, v) is inside ``loop_uv`` by
    :func:`points_in_loop` (even-odd crossing number, half-open edge rule).
    The selection must then be a disk of the patch: edge-connected, with one
    boundary cycle, no vertex where the boundary passes twice, and Euler
    characteristic 1.

    Parameters
    ----------
    uv : (n, 2) float
        (u, v) of every patch vertex.
    F : (m, 4) int
        Quads over local vertex ids.
    loop_uv : (L, 2) float
        The loop, implicitly closed, validated by :func:`check_loop`.
    uv_centres : (m, 2) float, optional
        The face centres' own (u, v) from the harmonic map (the map places
        the inserted centre vertex itself). Default: :func:`face_centres_uv`.
    validate : bool
        Check the loop with :func:`check_loop`. The TEE executor passes
        ``False`` for a zoomed loop (SPEC.md 11.2): its ids were checked on
        the generic points, and the placed copy, a similarity image of a
        simple polygon, may be too small for the absolute tolerance.
    regularise : bool
        Apply the regularisations of SPEC.md section 11.1, as the TEE executor
        does: no centre inside selects :func:`nearest_centre`; faces that are
        not a disk are replaced by :func:`largest_filled_component` (a disk
        is kept as it is). Without it, both are errors.

    Returns
    -------
    faces : (p,) int64, sorted.

    Raises
    ------
    SelectionError
        ``bad_loop`` (see :func:`check_loop`), ``empty`` (no centre inside),
        ``disconnected``, ``holes``, ``pinched`` or ``not_disk``.
    InvalidMeshError
        When ``uv``/``F`` are not a valid open quad patch.
    """
    uv, mesh = _patch(uv, F)
    loop = check_loop(loop_uv) if validate else np.asarray(loop_uv, dtype=np.float64).reshape(-1, 2)
    centres = _centres(uv, mesh.F, uv_centres)
    faces = np.flatnonzero(points_in_loop(centres, loop)).astype(np.int64)
    if faces.size == 0:
        if not regularise:
            raise SelectionError("empty", "the loop encloses no face centre",
                                 hint="the loop must enclose at least one face centre")
        return np.array([nearest_centre(centres, loop)], dtype=np.int64)
    if regularise:
        try:
            return patch_boundary(mesh, faces)[0]
        except NotDiskError:
            faces = largest_filled_component(mesh, faces)
    return _require_disk(mesh, faces)[0]


def nearest_centre(centres, loop_uv) -> int:
    """Regularisation (i) of the selection rule (SPEC.md section 11.1): the face whose centre is
    nearest to the loop's vertex centroid.

    The centroid is ``g = (sum_t p_t) / L``, each coordinate summed in binary64 in the order
    ``t = 0 .. L-1``; the distance is ``dx * dx + dy * dy`` in binary64, ties to the lowest face.

    Parameters
    ----------
    centres : (m, 2) float
        Face centres (u, v), ``m >= 1``.
    loop_uv : (L, 2) float

    Returns
    -------
    face : int
    """
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    P = np.asarray(loop_uv, dtype=np.float64).reshape(-1, 2)
    g = np.cumsum(P, axis=0)[-1] / len(P)            # cumsum: sequential, unlike np.sum's pairwise
    dx, dy = c[:, 0] - g[0], c[:, 1] - g[1]
    return int(np.argmin(dx * dx + dy * dy))


def _face_labels(mesh: QuadMesh, inside: np.ndarray) -> tuple[int, np.ndarray]:
    """Components of the face graph in which two faces are joined iff they share an edge and
    ``inside`` agrees on them: the components of the selection and of its complement at once."""
    m = mesh.n_faces
    h = np.flatnonzero(mesh.twin >= 0)
    f, g = h // 4, mesh.twin[h] // 4
    same = inside[f] == inside[g]
    graph = coo_matrix((np.ones(int(same.sum())), (f[same], g[same])), shape=(m, m)).tocsr()
    return connected_components(graph, directed=False)


def _first_largest(labels: np.ndarray, members: np.ndarray) -> int:
    """Label of the largest component among the sorted faces ``members`` (ties: the one with the
    lowest face)."""
    lab = labels[members]
    size = np.bincount(lab)[lab]
    return int(lab[np.flatnonzero(size == size.max())[0]])


def largest_filled_component(mesh, faces) -> np.ndarray:
    """Regularisation (ii) of the selection rule (SPEC.md section 11.1): the largest
    edge-connected component of ``faces`` with its holes filled.

    1. ``K``: the edge-connected component of ``faces`` (two faces are joined when they share
       an edge) with the most faces; ties: the one that holds the lowest face id.
    2. The complement of ``K`` splits into edge-connected components. On a mesh with a boundary
       (a remembered patch) those that hold a face with a boundary edge are *outside*; on a
       closed mesh the largest one is (ties: the one holding the lowest face id). Every other
       component is a hole of ``K`` and is added to it.

    On a disk of a disk (or of a closed genus-0 mesh) this is the identity.

    Parameters
    ----------
    mesh : QuadMesh or (m, 4) int
        The patch (an open mesh) or the closed mesh; an array is read as an open patch.
    faces : (p,) int
        Distinct face ids, ``p >= 1``.

    Returns
    -------
    faces : (q,) int64, sorted.
    """
    if not isinstance(mesh, QuadMesh):
        F = np.asarray(mesh, dtype=np.int64)
        mesh = QuadMesh(np.zeros((int(F.max()) + 1 if F.size else 0, 3)), F, closed=False)
    m = mesh.n_faces
    faces = np.unique(np.asarray(faces, dtype=np.int64))
    inside = np.zeros(m, dtype=bool)
    inside[faces] = True
    _, lab = _face_labels(mesh, inside)
    keep = lab == _first_largest(lab, faces)
    rest = np.flatnonzero(~keep)
    if rest.size:
        _, lab = _face_labels(mesh, keep)
        border = np.flatnonzero(mesh.twin < 0) // 4
        if border.size:
            border = border[~keep[border]]
            outside = np.isin(lab, np.unique(lab[border])) & ~keep
        else:
            outside = lab == _first_largest(lab, rest)
        keep = keep | ~outside
    return np.flatnonzero(keep).astype(np.int64)


def face_sizes_uv(uv, F) -> np.ndarray:
    """The local face size in (u, v): the square root of each quad's absolute shoelace area.

    Parameters
    ----------
    uv : (n, 2) float
    F : (m, 4) int

    Returns
    -------
    sizes : (m,) float64, positive (at least ``1e-150``).
    """
    q = np.asarray(uv, dtype=np.float64)[np.asarray(F, dtype=np.int64)]
    x, y = q[..., 0], q[..., 1]
    area = 0.5 * np.abs((x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1))
    return np.sqrt(np.maximum(area, 1e-300))


def loop_clearance(centres, sizes, loop_uv, *, cap: float = 1.0, by_x=None) -> float:
    """How far a loop keeps from every face centre, in units of each face's own size.

    ``min_f dist(c_f, loop) / size_f`` over all faces, capped at ``cap``: a
    loop with clearance ``x`` selects the same faces while no centre moves by
    more than ``x`` times its face's size (decomposition prefers loops with a
    large clearance, so that programs survive small changes of the geometry).

    Parameters
    ----------
    centres : (m, 2) float
        Face centres (u, v).
    sizes : (m,) float
        Face sizes (:func:`face_sizes_uv`).
    loop_uv : (L, 2) float
        The closed loop (its edges are the segments ``p_t -> p_{t+1 mod L}``).
    cap : float
        Centres farther than ``cap * size`` do not matter: only the (centre, edge) pairs within
        ``cap * max(size)`` in both u and v are measured.
    by_x : (m,) int, optional
        ``argsort(centres[:, 0])``, when the caller keeps it.

    Returns
    -------
    clearance : float, in ``[0, cap]``.
    """
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(sizes, dtype=np.float64).reshape(-1)
    P = np.asarray(loop_uv, dtype=np.float64).reshape(-1, 2)
    if not len(c):
        return float(cap)
    reach = cap * float(s.max())
    A, B = P, np.roll(P, -1, axis=0)
    by_x = np.argsort(c[:, 0], kind="stable") if by_x is None else np.asarray(by_x)
    xs = c[by_x, 0]
    lo = np.searchsorted(xs, np.minimum(A[:, 0], B[:, 0]) - reach, side="left")
    n = np.searchsorted(xs, np.maximum(A[:, 0], B[:, 0]) + reach, side="right") - lo
    seg = np.repeat(np.arange(len(P)), n)
    face = by_x[np.arange(int(n.sum())) + np.repeat(lo - (np.cumsum(n) - n), n)]
    y = c[face, 1]
    near = (y >= np.minimum(A[seg, 1], B[seg, 1]) - reach) & (y <= np.maximum(A[seg, 1], B[seg, 1]) + reach)
    seg, face = seg[near], face[near]
    if not len(face):
        return float(cap)
    d = np.full(len(c), np.inf)
    np.minimum.at(d, face, _point_segment_distance(c[face], A[seg], B[seg]))
    return min(float(cap), float((d / s).min()))


def selection_boundary_uv(uv, F, faces, uv_centres=None, *, check: bool = True) -> np.ndarray:
    """The loop that records a disk of faces: its boundary polyline in (u, v).

    Parameters
    ----------
    uv : (n, 2) float
    F : (m, 4) int
    faces : (p,) int
        A disk of faces.
    uv_centres : (m, 2) float, optional
        Face centres for the round-trip check (default :func:`face_centres_uv`).
    check : bool
        Verify that :func:`select_faces` recovers exactly ``faces`` from the
        returned loop (it does whenever the map is injective on the patch).

    Returns
    -------
    loop : (L, 2) float64
        (u, v) of the boundary vertices in order, counter-clockwise (positive
        signed area), not repeating the first point; it starts at the tail of
        the lowest boundary halfedge.

    Raises
    ------
    SelectionError
        ``empty``, ``disconnected``, ``holes``, ``pinched``, ``not_disk`` when
        ``faces`` is not a disk; ``not_recoverable`` when ``check`` is set and
        the loop does not select ``faces`` back (the map folds over).
    """
    uv, mesh = _patch(uv, F)
    faces, bnd = _require_disk(mesh, np.asarray(faces))
    loop = uv[mesh.tail(bnd)]
    if _signed_area(loop) < 0:
        loop = np.r_[loop[:1], loop[:0:-1]]
    if check:
        centres = _centres(uv, mesh.F, uv_centres)
        got = np.flatnonzero(points_in_loop(centres, loop))
        if not np.array_equal(got, faces):
            diff = np.setxor1d(got, faces)
            raise SelectionError("not_recoverable",
                                 f"the boundary loop selects {len(got)} faces, not the {len(faces)} given "
                                 f"(face {int(diff[0])} differs): the (u, v) map is not injective there",
                                 where={"faces": [int(f) for f in diff]})
    return loop


# -- dynamic time warping ---------------------------------------------------------------

def _dtw_batch(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """DTW cost of each curve ``A[c] (N, 2)`` against ``b (M, 2)``: ``(C,) float64``.

    Row recursion with the within-row dependency as a min-plus prefix scan:
    ``D[i, j] = S[j] + min_{k <= j} (t[k] - S[k])`` with ``S`` the row's
    cumulative cost and ``t[k] = cost[i, k] + min(D[i-1, k], D[i-1, k-1])``.
    """
    C, N = A.shape[:2]
    cost = np.sqrt(((A[:, :, None, :] - b[None, None, :, :]) ** 2).sum(axis=-1))   # (C, N, M)
    D = np.cumsum(cost[:, 0], axis=1)
    inf = np.full((C, 1), np.inf)
    for i in range(1, N):
        diag = np.concatenate([inf, D[:, :-1]], axis=1)
        t = cost[:, i] + np.minimum(D, diag)
        S = np.cumsum(cost[:, i], axis=1)
        D = S + np.minimum.accumulate(t - S, axis=1)
    return D[:, -1]


def dtw_distance(a, b) -> float:
    """Dynamic time warping distance between two point sequences.

    ``D[0, 0] = |a_0 - b_0|``, ``D[i, j] = |a_i - b_j| + min(D[i-1, j],
    D[i, j-1], D[i-1, j-1])`` (Euclidean point distance); returns
    ``D[N-1, M-1]``. Both ends are pinned (the sequences are aligned
    start-to-start and end-to-end).

    Parameters
    ----------
    a : (N, d) float
    b : (M, d) float

    Returns
    -------
    distance : float
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or not len(a) or not len(b):
        raise ValueError(f"dtw_distance needs two non-empty (N, d) arrays, got {a.shape} and {b.shape}")
    return float(_dtw_batch(a[None], b)[0])


def _resample_closed(P: np.ndarray, n: int, start: np.ndarray) -> np.ndarray:
    """``n`` points equally spaced by arc length on the closed polyline ``P (L, 2)``.

    The first sample is the point of ``P`` nearest to ``start`` (lowest edge on ties).
    """
    Q = np.roll(P, -1, axis=0)
    seg = np.sqrt(((Q - P) ** 2).sum(axis=1))
    cum = np.r_[0.0, np.cumsum(seg)]
    total = cum[-1]
    ab = Q - P
    den = np.where(seg > 0, seg * seg, 1.0)
    t = np.clip(((start - P) * ab).sum(axis=1) / den, 0.0, 1.0)
    dist = ((P + t[:, None] * ab - start) ** 2).sum(axis=1)
    k = int(np.argmin(dist))
    s0 = cum[k] + t[k] * seg[k]
    s = np.mod(s0 + total * np.arange(n) / n, total)
    closed = np.vstack([P, P[:1]])
    return np.stack([np.interp(s, cum, closed[:, 0]), np.interp(s, cum, closed[:, 1])], axis=1)


# -- the flux method ---------------------------------------------------------------------

def _ccw(P: np.ndarray) -> np.ndarray:
    """The loop ``P (L, 2)`` counter-clockwise."""
    return P[::-1].copy() if _signed_area(P) < 0 else P


def _flux_weights(uv: np.ndarray, edges: np.ndarray, P: np.ndarray, samples: int,
                  distance_scale: float, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Edge weights ``(E,)`` and the mask of edges entirely inside the loop ``(E,)``."""
    A, B = P, np.roll(P, -1, axis=0)
    tan = B - A
    tan /= np.sqrt((tan ** 2).sum(axis=1))[:, None]
    a, b = uv[edges[:, 0]], uv[edges[:, 1]]
    e = b - a
    e_hat = e / np.sqrt((e ** 2).sum(axis=1))[:, None]
    t = (np.arange(samples) + 0.5) / samples
    E, L = len(edges), len(P)
    w = np.zeros(E)
    rows = _rows_per_chunk(L * samples)
    for s in range(0, E, rows):
        sl = slice(s, s + rows)
        p = a[sl, None, :] + t[None, :, None] * e[sl, None, :]                      # (r, K, 2)
        d = _point_segment_distance(p[:, :, None, :], A[None, None], B[None, None])  # (r, K, L)
        near = np.argmin(d, axis=2)
        dk = np.take_along_axis(d, near[..., None], axis=2)[..., 0]
        tk = tan[near]                                                                 # (r, K, 2)
        cos = np.abs(e_hat[sl, None, 0] * tk[..., 1] - e_hat[sl, None, 1] * tk[..., 0])
        w[sl] = (cos + (dk / distance_scale) ** 2).sum(axis=1)
    scale = max(float(np.ptp(uv, axis=0).max()), float(np.ptp(P, axis=0).max()), 1e-300)
    need = np.maximum(margin * np.sqrt((e ** 2).sum(axis=1)), 1e-9 * scale)
    inside = points_in_loop(a, P) & points_in_loop(b, P)
    cand = np.flatnonzero(inside)
    rows = _rows_per_chunk(L)
    for s in range(0, len(cand), rows):
        c = cand[s:s + rows]
        clearance = _segment_segment_distance(a[c, None], b[c, None], A[None], B[None]).min(axis=1)
        inside[c] = clearance > need[c]
    return w, inside


def _kruskal(n: int, edges: np.ndarray, order: np.ndarray, skip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Insert edges in ``order`` into a union-find forest; return (tree edges, cycle-closing edges)."""
    parent = np.arange(n)

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    tree, closing = [], []
    for k in order.tolist():
        if skip[k]:
            continue
        ra, rb = find(int(edges[k, 0])), find(int(edges[k, 1]))
        if ra == rb:
            closing.append(k)
        else:
            parent[max(ra, rb)] = min(ra, rb)
            tree.append(k)
    return np.asarray(tree, dtype=np.int64), np.asarray(closing, dtype=np.int64)


def _forest(n: int, edges: np.ndarray, tree: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parent and depth of every vertex in the forest ``edges[tree]`` (roots: lowest id per tree)."""
    a, b = edges[tree, 0], edges[tree, 1]
    ncomp, label = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)).tocsr(), directed=False)
    roots = np.unique(label, return_index=True)[1]            # lowest vertex of each component
    # one BFS from a virtual vertex n joined to every root
    g = coo_matrix((np.ones(len(a) + ncomp), (np.r_[a, np.full(ncomp, n)], np.r_[b, roots])),
                   shape=(n + 1, n + 1)).tocsr()
    order, pred = breadth_first_order(g, n, directed=False, return_predecessors=True)
    parent = pred[:n].astype(np.int64)
    parent[roots] = -1
    depth = np.zeros(n, dtype=np.int64)
    for v in order[1:].tolist():
        if parent[v] >= 0:
            depth[v] = depth[parent[v]] + 1
    return parent, depth


def _fundamental_cycle(u: int, v: int, parent: np.ndarray, depth: np.ndarray) -> list[int]:
    """Vertices of the tree path ``u .. lca .. v`` (closed by the edge ``v-u``)."""
    left, right = [u], [v]
    while depth[u] > depth[v]:
        u = int(parent[u])
        left.append(u)
    while depth[v] > depth[u]:
        v = int(parent[v])
        right.append(v)
    while u != v:
        u, v = int(parent[u]), int(parent[v])
        left.append(u)
        right.append(v)
    return left + right[-2::-1]


def _enclosed_faces(mesh: QuadMesh, cycle_edges: np.ndarray) -> np.ndarray:
    """Faces enclosed by a simple cycle of edges of a disk patch.

    The faces split into the components of the face graph with the cycle's
    edges removed; the enclosed ones are those not connected to a patch
    boundary edge that is off the cycle.
    """
    m = mesh.n_faces
    on_cycle = np.zeros(mesh.n_edges, dtype=bool)
    on_cycle[cycle_edges] = True
    h = np.arange(4 * m)
    cut = on_cycle[mesh.he_edge]
    join = (mesh.twin >= 0) & ~cut
    ncomp, label = connected_components(
        coo_matrix((np.ones(int(join.sum())), (h[join] // 4, mesh.twin[join] // 4)), shape=(m, m)).tocsr(),
        directed=False)
    outside = np.zeros(ncomp, dtype=bool)
    outside[label[h[(mesh.twin < 0) & ~cut] // 4]] = True
    return np.flatnonzero(~outside[label]).astype(np.int64)


def select_faces_flux(uv, F, loop_uv, *, samples: int = 4, resample: int = 64,
                      distance_scale: float | None = None, margin: float = 0.5) -> np.ndarray:
    """Select faces whose boundary follows a loop: the paper's quad-only "flux" method.

    1. Each patch edge ``e`` (unit direction ``ê``) gets the weight
       ``w(e) = sum_k ( |ê · n_k| + (d_k / distance_scale)^2 )`` over ``K =
       samples`` points ``p_k = a + (k + 1/2)/K (b - a)`` equally spaced on it,
       where ``n_k`` is the unit normal of the loop segment nearest to ``p_k``
       (lowest segment on ties) and ``d_k`` the distance to it. The paper writes
       ``-ê · n``; its stated intent (high weight for edges orthogonal to the
       curve, low for parallel ones) and the fact that patch edges are
       undirected make the absolute value the only consistent reading:
       ``|ê · n|`` is 0 for an edge parallel to its nearest segment and 1 for
       one orthogonal to it.
       The paper's raw ``d^2`` is negligible next to the orientation term in
       (u, v) units (``d`` is a fraction of a cell), so by default ``d`` is
       measured in quarters of the mean patch edge length; ``distance_scale=1``
       gives the literal formula.
    2. Edges are inserted in increasing ``(w, edge id)`` into a union-find
       forest (Kruskal), skipping edges entirely inside the loop: both ends
       inside by :func:`points_in_loop` and the whole edge farther than
       ``margin x`` its own length from every loop segment. (With no margin
       the boundary edges of a face set lie inside a loop that was quantised
       onto the generic extrusion about half the time, and are lost.) Each
       edge that would close a cycle yields a candidate: its fundamental
       cycle in the final forest.
    3. Each candidate and the loop are oriented counter-clockwise and
       resampled to ``resample`` points equally spaced by arc length, both
       starting at the point nearest to the loop's first point; the candidate
       with the lowest :func:`dtw_distance` wins (ties: the earlier closing
       edge).
    4. The faces enclosed by the winning cycle are returned after the disk
       check.

    Parameters
    ----------
    uv : (n, 2) float
    F : (m, 4) int
    loop_uv : (L, 2) float
    samples : int
        ``K``, points per edge.
    resample : int
        Points per curve for dynamic time warping.
    distance_scale : float, optional
        Unit of ``d_k``; default a quarter of the mean edge length in (u, v)
        (1 reproduces the paper's raw ``d^2``).
    margin : float
        Clearance, in edge lengths, an inside edge needs to be skipped.

    Returns
    -------
    faces : (p,) int64, sorted.

    Raises
    ------
    SelectionError
        ``bad_loop``, ``empty`` (no candidate cycle) or a disk-check reason.
    """
    uv, mesh = _patch(uv, F)
    P = _ccw(check_loop(loop_uv))
    edges = mesh.edges
    n = mesh.n_vertices
    if distance_scale is None:
        distance_scale = 0.25 * float(np.sqrt(((uv[edges[:, 1]] - uv[edges[:, 0]]) ** 2).sum(axis=1)).mean())
    if samples < 1 or resample < 2 or not distance_scale > 0 or not margin >= 0:
        raise ValueError("samples >= 1, resample >= 2, distance_scale > 0 and margin >= 0 are required")
    w, inside = _flux_weights(uv, edges, P, samples, distance_scale, margin)
    order = np.lexsort((np.arange(len(edges)), w))
    tree, closing = _kruskal(n, edges, order, inside)
    if closing.size == 0:
        raise SelectionError("empty", "no cycle of patch edges follows the loop")
    parent, depth = _forest(n, edges, tree)
    target = _resample_closed(P, resample, P[0])
    cycles, curves = [], np.empty((len(closing), resample, 2))
    for c, k in enumerate(closing.tolist()):
        cyc = np.asarray(_fundamental_cycle(int(edges[k, 0]), int(edges[k, 1]), parent, depth))
        pts = uv[cyc]
        if _signed_area(pts) < 0:
            cyc, pts = cyc[::-1], pts[::-1]
        cycles.append(cyc)
        curves[c] = _resample_closed(pts, resample, P[0])
    cost = np.concatenate([_dtw_batch(curves[s:s + 256], target) for s in range(0, len(closing), 256)])
    best = cycles[int(np.argmin(cost))]
    key = np.sort(np.stack([best, np.roll(best, -1)], axis=1), axis=1)
    ekey = edges[:, 0] * n + edges[:, 1]
    eorder = np.argsort(ekey)
    cyc_edges = eorder[np.searchsorted(ekey[eorder], key[:, 0] * n + key[:, 1])]
    faces = _enclosed_faces(mesh, cyc_edges)
    if faces.size == 0:
        raise SelectionError("empty", "the best cycle encloses no face")
    return _require_disk(mesh, faces)[0]


# -- the cut method ------------------------------------------------------------------------

@dataclass(frozen=True)
class CutPatch:
    """What :func:`select_faces_cut` returns: the patch cut along the loop.

    Attributes
    ----------
    uv : (n2, 2) float64
        The first ``n`` rows are the input ``uv``; then the new vertices (loop
        vertices inside the patch and crossings of the loop with patch edges).
    F : (m2, 4) int64
        Faces, counter-clockwise: the untouched quads, and triangles (last
        column ``-1``) wherever the loop cuts a face.
    faces : (p,) int64
        Sorted ids (rows of ``F``) of the faces inside the loop.
    parent : (m2,) int64
        The input face each face lies in.
    values : (n2, k) float64 or None
        The input ``values`` with rows for the new vertices interpolated.
    """

    uv: np.ndarray
    F: np.ndarray
    faces: np.ndarray
    parent: np.ndarray
    values: np.ndarray | None = None


def _fan_triangles(uv: np.ndarray, F: np.ndarray, centres: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(len(faces), 4, 3, 2)``: the four triangles ``(F[f,i], F[f,i+1], centre)`` of each face."""
    a = uv[F[faces]]
    b = uv[F[faces][:, [1, 2, 3, 0]]]
    c = np.broadcast_to(centres[faces][:, None, :], a.shape)
    return np.stack([a, b, c], axis=2)


def _barycentric(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Barycentric coordinates of points ``p (..., 2)`` in triangles ``tri (..., 3, 2)`` (broadcast): ``(..., 3)``."""
    a, b, c = tri[..., 0, :], tri[..., 1, :], tri[..., 2, :]
    area = _orient(a, b, c)
    area = np.where(area != 0, area, np.inf)
    return np.stack([_orient(p, b, c) / area, _orient(a, p, c) / area, _orient(a, b, p) / area], axis=-1)


def _locate(points: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The triangle of ``tri (t, 3, 2)`` for each of ``points (q, 2)`` by
    :func:`teemesh.geometry.records.locate` (the lowest-numbered one containing it, else the one
    whose smallest barycentric coordinate is largest), and that smallest coordinate."""
    t = len(tri)
    best, lam = locate(tri.reshape(-1, 2), np.arange(3 * t, dtype=np.int64).reshape(t, 3), points, clamp=False)
    return best, lam.min(axis=1)


def _polygon_disk(F: np.ndarray, faces: np.ndarray) -> None:
    """Disk check of ``faces`` in a ``-1``-padded polygon mesh; raises :class:`SelectionError`."""
    if faces.size == 0:
        raise SelectionError("empty", "the loop encloses no face")
    G = F[faces]
    deg = (G >= 0).sum(axis=1)
    nxt = np.where(np.arange(G.shape[1])[None, :] + 1 < deg[:, None], np.roll(G, -1, axis=1), G[:, :1])
    valid = G >= 0
    tail, head = G[valid], nxt[valid]
    owner = np.repeat(np.arange(len(faces)), deg)
    n = int(F.max()) + 1
    key, rkey = tail * n + head, head * n + tail
    order = np.argsort(key)
    pos = np.searchsorted(key[order], rkey)
    pos = np.minimum(pos, len(key) - 1)
    twin = np.where(key[order][pos] == rkey, order[pos], -1)
    inner = twin >= 0
    ncomp, label = connected_components(
        coo_matrix((np.ones(int(inner.sum())), (owner[inner], owner[twin[inner]])),
                   shape=(len(faces), len(faces))).tocsr(), directed=False)
    if ncomp > 1:
        raise SelectionError("disconnected", f"the selected faces form {ncomp} edge-connected components",
                             where={"faces": [int(faces[np.flatnonzero(label == c)[0]]) for c in range(ncomp)]})
    bt, bh = tail[~inner], head[~inner]
    uniq, counts = np.unique(bt, return_counts=True)
    if (counts > 1).any():
        v = int(uniq[counts > 1][0])
        raise SelectionError("pinched", f"the selection boundary passes through vertex {v} more than once",
                             where={"vertex": v})
    succ = np.full(n, -1, dtype=np.int64)
    succ[bt] = np.arange(len(bt))
    steps, i = 1, int(succ[bh[0]])
    while i != 0:
        i = int(succ[bh[i]])
        steps += 1
    if steps != len(bt):
        raise SelectionError("holes", "the selection boundary has more than one cycle (the selection has holes)",
                             where={"boundary_edges": int(len(bt)), "first_cycle": steps})
    chi = len(np.unique(tail)) - (int(inner.sum()) // 2 + len(bt)) + len(faces)
    if chi != 1:
        raise SelectionError("not_disk", f"the selection has Euler characteristic {chi}, a disk has 1",
                             where={"euler_characteristic": int(chi)})


def _snap_loop(P: np.ndarray, uv: np.ndarray, edges: np.ndarray, tol: float):
    """Make near-coincidences between a loop and a patch exact, so the cut has no slivers.

    Loop vertices within ``tol`` of a patch vertex become that vertex; patch
    vertices within ``tol`` of a loop segment are inserted into the loop;
    remaining loop vertices within ``tol`` of a patch edge are recorded as
    lying on it (the edge is split there).

    Returns
    -------
    P : (L2, 2) float64
    vid : (L2,) int64, patch vertex of each loop vertex or -1
    eid : (L2,) int64, patch edge a fresh loop vertex lies on or -1
    et : (L2,) float64, its parameter along ``edges[eid, 0] -> edges[eid, 1]``
    """
    from scipy.spatial import cKDTree

    dist, near = cKDTree(uv).query(P)
    vid = np.where(dist <= tol, near, -1).astype(np.int64)
    P = np.where(vid[:, None] >= 0, uv[np.maximum(vid, 0)], P)
    # patch vertices on loop segments
    A, B = P, np.roll(P, -1, axis=0)
    vB = np.roll(vid, -1)
    ins_seg, ins_s, ins_v = [], [], []
    rows = _rows_per_chunk(len(uv))
    for s in range(0, len(P), rows):
        a, b = A[s:s + rows, None], B[s:s + rows, None]
        d = _point_segment_distance(uv[None], a, b)
        ab = b - a
        den = np.maximum((ab ** 2).sum(axis=-1), 1e-300)
        t = ((uv[None] - a) * ab).sum(axis=-1) / den
        own = (np.arange(len(uv))[None] == vid[s:s + rows, None]) | (np.arange(len(uv))[None] == vB[s:s + rows, None])
        hit = (d <= tol) & (t > 0) & (t < 1) & ~own
        i, v = np.nonzero(hit)
        ins_seg.append(i + s)
        ins_s.append(t[i, v])
        ins_v.append(v)
    ins_seg, ins_s, ins_v = np.concatenate(ins_seg), np.concatenate(ins_s), np.concatenate(ins_v)
    if ins_seg.size:
        key_seg = np.r_[np.arange(len(P)), ins_seg]
        key_s = np.r_[np.zeros(len(P)), ins_s]
        o = np.lexsort((key_s, key_seg))
        P = np.vstack([P, uv[ins_v]])[o]
        vid = np.r_[vid, ins_v][o]
    P, vid = _drop_repeats_ids(P, vid)              # two loop vertices may have snapped together
    # fresh loop vertices on patch edges
    eid = np.full(len(P), -1, dtype=np.int64)
    et = np.zeros(len(P))
    fresh = np.flatnonzero(vid < 0)
    ea, eb = uv[edges[:, 0]], uv[edges[:, 1]]
    rows = _rows_per_chunk(len(edges))
    for s in range(0, len(fresh), rows):
        p = P[fresh[s:s + rows], None]
        d = _point_segment_distance(p, ea[None], eb[None])
        k = np.argmin(d, axis=1)
        close = d[np.arange(len(k)), k] <= tol
        ab = eb[k] - ea[k]
        t = ((p[:, 0] - ea[k]) * ab).sum(axis=1) / (ab ** 2).sum(axis=1)
        eid[fresh[s:s + rows][close]] = k[close]
        et[fresh[s:s + rows][close]] = t[close]
    return P, vid, eid, et


def _drop_repeats_ids(P: np.ndarray, vid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop consecutive repeated points (a trailing copy of the first included), with their ids."""
    keep = np.r_[True, (P[1:] != P[:-1]).any(axis=1)]
    P, vid = P[keep], vid[keep]
    while len(P) > 1 and (P[-1] == P[0]).all():
        P, vid = P[:-1], vid[:-1]
    return P, vid


def select_faces_cut(uv, F, loop_uv, *, uv_centres=None, values=None, value_centres=None) -> CutPatch:
    """Cut the patch along the loop and select exactly the loop's interior (quad-dominant method).

    Every face the loop touches (a loop vertex in it, or a loop segment within
    ``1e-9 x`` the extent of one of its edges) is re-triangulated with the
    ``triangle`` package: a constrained Delaunay triangulation (switch ``p``)
    of the touched faces' edges together with the loop's segments, where the
    crossings of the two become new vertices. Near-coincidences are made
    exact first (within ``1e-9 x`` the extent): a loop vertex near a patch
    vertex becomes it, a patch vertex near a loop segment is inserted into
    the loop, a loop vertex near a patch edge splits it. A touched face that comes
    back as two triangles on its own corners (the loop only grazes it) stays a
    quad. Triangles are classified by their centroid, untouched quads by
    their centre, both with :func:`points_in_loop`. New vertices get ``values``
    by barycentric interpolation in the face's centre-fan triangle containing
    them, which is the harmonic map's own piecewise-linear interpolation.

    The result mixes quads and triangles, so the pure-quad executor uses
    :func:`select_faces` instead. When the loop lies inside the patch's (u, v)
    domain the selected faces cover exactly the loop's interior; loop parts
    outside the patch are clipped away.

    Parameters
    ----------
    uv : (n, 2) float
    F : (m, 4) int
    loop_uv : (L, 2) float
        Validated by :func:`check_loop`.
    uv_centres : (m, 2) float, optional
        Face centres (default :func:`face_centres_uv`).
    values : (n, k) float, optional
        Per-vertex data to carry over (e.g. 3D positions).
    value_centres : (m, k) float, optional
        ``values`` at the face centres (default: mean of the corners).

    Returns
    -------
    CutPatch

    Raises
    ------
    SelectionError
        ``bad_loop``, ``empty`` or a disk-check reason (a loop that leaves the
        patch can enclose a non-disk).
    ImportError
        When the ``triangle`` package is missing (``pip install triangle``).
    """
    import triangle  # optional dependency of the quad-dominant method only

    uv, mesh = _patch(uv, F)
    Fq = mesh.F
    n, m = len(uv), len(Fq)
    P = check_loop(loop_uv)
    centres = _centres(uv, Fq, uv_centres)
    vals = None
    if values is not None:
        vals = np.asarray(values, dtype=np.float64).reshape(n, -1)
        vc = (vals[Fq].mean(axis=1) if value_centres is None
              else np.asarray(value_centres, dtype=np.float64).reshape(m, -1))
    scale = max(float(np.ptp(uv, axis=0).max()), float(np.ptp(P, axis=0).max()), 1e-300)
    tol = 1e-9 * scale

    P, vid, eid, et = _snap_loop(P, uv, mesh.edges, tol)

    # faces the loop touches: those of edges within tol of a loop segment, those holding a loop vertex
    A, B = P, np.roll(P, -1, axis=0)
    ea, eb = uv[mesh.edges[:, 0]], uv[mesh.edges[:, 1]]
    hit_edge = np.zeros(mesh.n_edges, dtype=bool)
    rows = _rows_per_chunk(len(P))
    for s in range(0, mesh.n_edges, rows):
        dd = _segment_segment_distance(ea[s:s + rows, None], eb[s:s + rows, None], A[None], B[None])
        hit_edge[s:s + rows] = (dd <= tol).any(axis=1)
    touched = np.zeros(m, dtype=bool)
    touched[np.arange(4 * m)[hit_edge[mesh.he_edge]] // 4] = True
    fan = _fan_triangles(uv, Fq, centres, np.arange(m)).reshape(-1, 3, 2)
    tri_id, score = _locate(P, fan)
    touched[tri_id[score >= -1e-12] // 4] = True
    tf = np.flatnonzero(touched)
    if tf.size == 0:                              # the loop misses every face: nothing to cut
        faces = np.flatnonzero(points_in_loop(centres, P)).astype(np.int64)
        _polygon_disk(Fq, faces)
        return CutPatch(uv=uv.copy(), F=Fq.copy(), faces=faces, parent=np.arange(m, dtype=np.int64),
                        values=None if vals is None else vals.copy())

    # the PSLG: the touched faces' edges (split at loop vertices lying on them) and the loop's segments
    pverts = np.unique(np.r_[Fq[tf].ravel(), vid[vid >= 0]])
    local = np.full(n, -1, dtype=np.int64)
    local[pverts] = np.arange(len(pverts))
    fresh = vid < 0
    fresh_pts, first, inv = np.unique(P[fresh], axis=0, return_index=True, return_inverse=True)
    lid = np.where(fresh, -1, local[np.maximum(vid, 0)])
    lid[fresh] = len(pverts) + inv.ravel()
    pts = np.vstack([uv[pverts], fresh_pts])
    te = np.unique(mesh.he_edge[(4 * tf[:, None] + np.arange(4)).ravel()])
    on = np.flatnonzero(fresh)[first]                         # one loop index per fresh point
    on = on[eid[on] >= 0]
    chain_e = np.r_[te, te, eid[on]]
    chain_t = np.r_[np.zeros(len(te)), np.ones(len(te)), et[on]]
    chain_v = np.r_[local[mesh.edges[te, 0]], local[mesh.edges[te, 1]], lid[on]]
    o = np.lexsort((chain_t, chain_e))
    chain_e, chain_v = chain_e[o], chain_v[o]
    link = chain_e[1:] == chain_e[:-1]
    segs = np.vstack([np.stack([chain_v[:-1][link], chain_v[1:][link]], axis=1),
                      np.stack([lid, np.roll(lid, -1)], axis=1)])
    segs = np.unique(np.sort(segs, axis=1), axis=0)
    segs = segs[segs[:, 0] != segs[:, 1]]
    out = triangle.triangulate({"vertices": pts, "segments": segs}, "pQ")
    tv, tt = np.asarray(out["vertices"], dtype=np.float64), np.asarray(out["triangles"], dtype=np.int64)
    if len(tv) < len(pts) or not np.array_equal(tv[:len(pts)], pts):
        raise RuntimeError("triangle renumbered its input vertices")   # not expected with switches 'pQ'

    # keep the triangles that lie in touched faces
    cen = tv[tt].mean(axis=1)
    tfan = _fan_triangles(uv, Fq, centres, tf).reshape(-1, 3, 2)
    where, score = _locate(cen, tfan)
    keep = score >= -1e-9                      # a centroid may sit on a fan's inner edge
    tt, owner = tt[keep], tf[where[keep] // 4]
    o = np.lexsort((np.arange(len(tt)), owner))
    tt, owner = tt[o], owner[o]

    # global ids: patch vertices keep theirs, new vertices are appended in Triangle's order
    gid = np.full(len(tv), -1, dtype=np.int64)
    gid[:len(pverts)] = pverts
    used = np.unique(tt[tt >= len(pverts)])
    gid[used] = n + np.arange(len(used))
    gt = gid[tt]
    counts = np.bincount(owner, minlength=m)
    grazed = np.zeros(m, dtype=bool)
    two = np.flatnonzero(counts == 2)
    if two.size:                                # two triangles on the face's own corners: its diagonal
        first = np.searchsorted(owner, two)
        corners = np.c_[gt[first], gt[first + 1]]                               # (k, 6)
        grazed[two] = (corners[:, :, None] == Fq[two][:, None, :]).any(axis=2).all(axis=1)
    as_quad = ~touched | grazed
    qf = np.flatnonzero(as_quad)
    split = ~as_quad[owner]
    F2 = np.vstack([Fq[qf], np.c_[gt[split], np.full(int(split.sum()), -1)]]).astype(np.int64)
    parent = np.r_[qf, owner[split]].astype(np.int64)
    is_tri = np.r_[np.zeros(len(qf), dtype=bool), np.ones(int(split.sum()), dtype=bool)]
    o = np.argsort(parent, kind="stable")       # faces in input order, each one's triangles together
    F2, parent, is_tri = F2[o], parent[o], is_tri[o]
    uv2 = np.vstack([uv, tv[used]])

    # interpolate values at the new vertices
    vals2 = None
    if vals is not None:
        new_pts = tv[used]
        vparent = np.zeros(len(used), dtype=np.int64)
        corner = F2[is_tri, :3]
        new = corner >= n
        vparent[corner[new] - n] = np.repeat(parent[is_tri], 3)[new.ravel()]
        vfan = _fan_triangles(uv, Fq, centres, vparent)                       # (k, 4, 3, 2)
        bc = _barycentric(new_pts[:, None, :], vfan)                           # (k, 4, 3)
        side = np.argmax(bc.min(axis=2), axis=1)
        k = np.arange(len(used))
        lam = bc[k, side]                                                      # (k, 3)
        cf = Fq[vparent]
        va = vals[cf[k, side]]
        vb = vals[cf[k, (side + 1) % 4]]
        vals2 = np.vstack([vals, lam[:, :1] * va + lam[:, 1:2] * vb + lam[:, 2:] * vc[vparent]])

    # classify
    probe = np.where(is_tri[:, None], uv2[F2[:, :3]].mean(axis=1), centres[parent])
    faces = np.flatnonzero(points_in_loop(probe, P)).astype(np.int64)
    _polygon_disk(F2, faces)
    return CutPatch(uv=uv2, F=F2, faces=faces, parent=parent, values=vals2)

"""Predicates on 2-D polygons in (u, v): orientation, segment tests, simplicity.

A polygon (a selection *loop*) is an ``(L, 2) float64`` array of its vertices
in order, the closing edge ``p_{L-1} -> p_0`` implied. Every collinearity test
is SPEC.md section 5.2's: ``orient(a, b, c) = (b - a) x (c - a)`` in binary64,
``|orient| <= EPS`` counting as zero (:data:`EPS`). The TEE checker
(:func:`first_crossings`), loop validation (:func:`check_loop`), decomposition
(:func:`removal_keeps_simple`) and the constrained sampler all use these.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..arrays import unique_ints
from ..errors import SelectionError

__all__ = [
    "EPS", "orient", "opposite", "in_box", "folds", "segments_meet", "signed_area", "point_segment_distance",
    "check_loop", "first_crossings", "removal_keeps_simple",
]

#: Collinearity tolerance of SPEC.md section 5.2: ``|orient| <= EPS`` counts as zero. For the generic
#: extrusion's points every triple has ``|orient| < 2e-15`` or ``> 1.4e-11``, so the test classifies
#: them exactly.
EPS = 1e-13
_BATCH = 1 << 20      # edge pairs evaluated per numpy call
_SWEEP = 40           # longer single loops test only the edge pairs whose boxes overlap
_SCALAR = 400         # removal_keeps_simple tests up to this many edges in Python floats


# -- orientation ---------------------------------------------------------------------

def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``(b - a) x (c - a)``, twice the signed area of triangles ``(a, b, c)``.

    Parameters
    ----------
    a, b, c : (..., 2) float64, broadcast

    Returns
    -------
    (...,) float64, positive when ``a b c`` turns counter-clockwise.
    """
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])


def opposite(o1: np.ndarray, o2: np.ndarray) -> np.ndarray:
    """Orientations of strictly opposite sign, both beyond :data:`EPS` (``(...,)`` bool, broadcast)."""
    return ((o1 > EPS) & (o2 < -EPS)) | ((o1 < -EPS) & (o2 > EPS))


def in_box(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``c`` within the bounding box of ``a b`` grown by :data:`EPS` (``(..., 2)`` broadcast; ``(...,)`` bool).

    For ``c`` collinear with ``a b`` this says that ``c`` lies on the segment.
    """
    return ((c >= np.minimum(a, b) - EPS) & (c <= np.maximum(a, b) + EPS)).all(axis=-1)


def folds(prv: np.ndarray, p: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """Adjacent edges ``prv p`` and ``p nxt`` overlap: ``nxt`` on the ray from ``p`` through ``prv``.

    Parameters
    ----------
    prv, p, nxt : (..., 2) float64, broadcast

    Returns
    -------
    (...,) bool
    """
    return (np.abs(orient(prv, p, nxt)) <= EPS) & (((prv - p) * (nxt - p)).sum(axis=-1) > 0)


def segments_meet(a, b, c, d) -> np.ndarray:
    """Closed segments ``a b`` and ``c d`` share a point, touching included (``(..., 2)`` broadcast; ``(...,)`` bool)."""
    o1, o2 = orient(a, b, c), orient(a, b, d)
    o3, o4 = orient(c, d, a), orient(c, d, b)
    hit = opposite(o1, o2) & opposite(o3, o4)
    # the collinear cases (rare) only where an orientation is zero
    for o, ends in ((o1, (a, b, c)), (o2, (a, b, d)), (o3, (c, d, a)), (o4, (c, d, b))):
        zero = ~((o > EPS) | (o < -EPS))
        if zero.any():
            hit[zero] |= in_box(*(np.broadcast_to(e, hit.shape + (2,))[zero] for e in ends))
    return hit


def signed_area(P: np.ndarray) -> float:
    """Signed (shoelace) area of the closed polygon ``P (L, 2)``; positive when counter-clockwise."""
    Q = np.concatenate((P[1:], P[:1]))
    return 0.5 * float(np.sum(P[:, 0] * Q[:, 1] - Q[:, 0] * P[:, 1]))


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to segments ``a b`` (``(..., 2)`` float64, broadcast; ``(...,)`` float64),
    each product and sum rounded as written (so a scalar evaluation gives the same bits)."""
    ab = b - a
    den = ab[..., 0] * ab[..., 0] + ab[..., 1] * ab[..., 1]
    pa = p - a
    t = (pa[..., 0] * ab[..., 0] + pa[..., 1] * ab[..., 1]) / np.where(den > 0, den, 1.0)
    t = np.clip(t, 0.0, 1.0)
    pq = p - (a + t[..., None] * ab)
    return np.sqrt(pq[..., 0] * pq[..., 0] + pq[..., 1] * pq[..., 1])


# -- simple polygons -----------------------------------------------------------------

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
    o = np.lexsort((P[:, 1], P[:, 0]))
    Q = P[o]
    if ((Q[1:, 0] == Q[:-1, 0]) & (Q[1:, 1] == Q[:-1, 1])).any():
        _, first, inverse, counts = np.unique(P, axis=0, return_index=True, return_inverse=True, return_counts=True)
        again = np.flatnonzero(counts[inverse.ravel()] > 1)
        j = int(again[again != first[inverse.ravel()[again]]][0])
        i = int(first[inverse.ravel()[j]])
        raise SelectionError("bad_loop", f"loop points {i} and {j} are equal", where={"points": [i, j]},
                             hint="a loop passes through each point once")
    pair = _first_crossing(P)
    if pair is not None:
        i, j = pair
        how = "overlaps" if j == i + 1 or (i == 0 and j == len(P) - 1) else "meets"
        raise SelectionError("bad_loop", f"loop edge {i} {how} edge {j}: the loop is not simple",
                             where={"edges": [i, j]}, hint="draw a simple closed curve; one loop per region")
    return P


@lru_cache(maxsize=256)
def _pairs(L: int) -> tuple[np.ndarray, np.ndarray]:
    """Non-adjacent edge pairs ``(i, j)``, ``i < j``, in lexicographic order."""
    i, j = np.triu_indices(L, 2)
    keep = ~((i == 0) & (j == L - 1))
    return i[keep], j[keep]


@lru_cache(maxsize=256)
def _ring(L: int) -> tuple[np.ndarray, np.ndarray]:
    """The previous and next point of each point of a loop of ``L`` (read-only ``(L,)`` int64)."""
    nxt = np.roll(np.arange(L, dtype=np.int64), -1)
    prv = np.roll(np.arange(L, dtype=np.int64), 1)
    nxt.setflags(write=False)
    prv.setflags(write=False)
    return prv, nxt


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
    fold = np.flatnonzero(folds(P[prv], P, P[nxt]))
    folded = np.zeros(m, dtype=bool)
    if fold.size:
        loops, first = np.unique(owner[fold], return_index=True)
        for n, v in zip(loops.tolist(), fold[first].tolist()):
            t, L = int(local[v]), int(lengths[n])
            out[n] = (t - 1, t) if t > 0 else (0, L - 1)
            folded[n] = True
    # non-adjacent pairs, grouped by loop length
    todo = np.flatnonzero(~folded & (lengths > 3))
    for L in unique_ints(lengths[todo]).tolist():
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
            hit = segments_meet(P[I], P[nxt[I]], P[J], P[nxt[J]]).reshape(len(chunk), len(pi))
            rows = np.flatnonzero(hit.any(axis=1))
            for r in rows.tolist():
                k = int(np.argmax(hit[r]))
                out[int(chunk[r])] = (int(pi[k]), int(pj[k]))
    return out


def _first_crossing(P: np.ndarray) -> tuple[int, int] | None:
    """:func:`first_crossings` of the single loop ``P (L, 2)`` (``L >= 3``, distinct points)."""
    L = len(P)
    prv, nxt = _ring(L)
    fold = np.flatnonzero(folds(P[prv], P, P[nxt]))
    if fold.size:
        t = int(fold[0])
        return (t - 1, t) if t > 0 else (0, L - 1)
    if L == 3:
        return None
    pi, pj = _pairs(L) if L <= _SWEEP else _box_pairs(P, nxt)
    if pi is None:
        return _big_loop(P, 0, L, nxt)
    hit = np.flatnonzero(segments_meet(P[pi], P[nxt[pi]], P[pj], P[nxt[pj]]))
    return (int(pi[hit[0]]), int(pj[hit[0]])) if hit.size else None


def _box_pairs(P: np.ndarray, nxt: np.ndarray):
    """The non-adjacent edge pairs ``(i, j)``, ``i < j``, of the loop ``P`` whose boxes (grown by
    :data:`EPS`) overlap, in lexicographic order: the only pairs :func:`segments_meet` can accept
    (a crossing lies in both boxes, a touching end point within :data:`EPS` of the other box). A
    sweep in u: ``O(L log L + k)`` for ``k`` overlapping pairs; ``(None, None)`` above
    :data:`_BATCH` pairs."""
    L = len(P)
    A, B = P, P[nxt]
    lo, hi = np.minimum(A, B) - EPS, np.maximum(A, B) + EPS
    order = np.argsort(lo[:, 0], kind="stable")
    end = np.searchsorted(lo[order, 0], hi[order, 0], side="right")
    k = np.arange(L)
    cnt = np.maximum(end - k - 1, 0)
    total = int(cnt.sum())
    if total > _BATCH:
        return None, None
    a = order[np.repeat(k, cnt)]
    b = order[np.arange(total) + np.repeat(k + 1 - (np.cumsum(cnt) - cnt), cnt)]
    keep = (lo[a, 1] <= hi[b, 1]) & (lo[b, 1] <= hi[a, 1])
    i, j = np.minimum(a[keep], b[keep]), np.maximum(a[keep], b[keep])
    keep = (j >= i + 2) & ~((i == 0) & (j == L - 1))
    i, j = i[keep], j[keep]
    first = np.argsort(i * L + j, kind="stable")
    return i[first], j[first]


def _big_loop(P: np.ndarray, s: int, L: int, nxt: np.ndarray):
    """First crossing pair of one loop too big for a batch, in row blocks."""
    step = max(1, _BATCH // L)
    for r0 in range(0, L - 2, step):
        i, j = _pairs_rows(L, r0, min(L - 2, r0 + step))
        I, J = s + i, s + j
        k = np.flatnonzero(segments_meet(P[I], P[nxt[I]], P[J], P[nxt[J]]))
        if k.size:
            return int(i[k[0]]), int(j[k[0]])
    return None


def removal_keeps_simple(P, t: int) -> bool:
    """Whether the simple loop ``P`` stays simple (:func:`check_loop`'s test, :data:`EPS`)
    without its point ``t``: only the new edge ``P[t-1] -> P[t+1]`` and the angles at its two
    ends are new, so this costs ``O(L)`` instead of ``O(L^2)``. Up to :data:`_SCALAR` points the
    edges are tested one by one in Python floats (the same binary64 operations; an edge whose box,
    grown by :data:`EPS`, misses the new edge's cannot meet it).

    Parameters
    ----------
    P : (L, 2) float64, or a list of ``L`` ``(u, v)`` pairs
        A simple loop (as :func:`check_loop` accepts it), ``L >= 4``.
    t : int
        The point to drop, ``0 <= t < L``.
    """
    Q = P.tolist() if isinstance(P, np.ndarray) else list(P)
    del Q[t]
    n = len(Q)
    if n <= 4:
        return _first_crossing(np.asarray(Q, dtype=np.float64)) is None
    k = (t - 1) % n                                    # the new edge runs from Q[k] to Q[k + 1]
    for (px, py), (x, y), (nx, ny) in ((Q[k - 1], Q[k], Q[(k + 1) % n]), (Q[k], Q[(k + 1) % n], Q[(k + 2) % n])):
        o = (x - px) * (ny - py) - (y - py) * (nx - px)
        if abs(o) <= EPS and (px - x) * (nx - x) + (py - y) * (ny - y) > 0:
            return False                               # adjacent edges overlap
    (ax, ay), (bx, by) = Q[k], Q[(k + 1) % n]
    if n > _SCALAR:
        R = np.asarray(Q, dtype=np.float64)
        j = (k + 2 + np.arange(n - 3)) % n             # the edges not adjacent to the new one
        return not segments_meet(R[k][None], R[(k + 1) % n][None], R[j], R[(j + 1) % n]).any()
    x0, x1, y0, y1 = min(ax, bx) - EPS, max(ax, bx) + EPS, min(ay, by) - EPS, max(ay, by) + EPS
    s = (k + 2) % n
    R = (Q[s:] + Q[:s])[:n - 2]                        # the edges R[i] -> R[i + 1] not adjacent to the new one
    for (cx, cy), (dx, dy) in zip(R, R[1:]):
        # the box test max(cx, dx) + EPS < x0 or ..., one end at a time (fl(c + EPS) is monotone in c)
        if ((cx + EPS < x0 and dx + EPS < x0) or (cx - EPS > x1 and dx - EPS > x1)
                or (cy + EPS < y0 and dy + EPS < y0) or (cy - EPS > y1 and dy - EPS > y1)):
            continue
        if _scalar_meet(ax, ay, bx, by, cx, cy, dx, dy):
            return False
    return True


def _scalar_meet(ax, ay, bx, by, cx, cy, dx, dy) -> bool:
    """:func:`segments_meet` of one pair of segments, in Python floats."""
    o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if (((o1 > EPS and o2 < -EPS) or (o1 < -EPS and o2 > EPS))
            and ((o3 > EPS and o4 < -EPS) or (o3 < -EPS and o4 > EPS))):
        return True

    def on(px, py, qx, qy, rx, ry):                   # r within the box of p q grown by EPS
        return (min(px, qx) - EPS <= rx <= max(px, qx) + EPS) and (min(py, qy) - EPS <= ry <= max(py, qy) + EPS)

    return ((not (o1 > EPS or o1 < -EPS) and on(ax, ay, bx, by, cx, cy))
            or (not (o2 > EPS or o2 < -EPS) and on(ax, ay, bx, by, dx, dy))
            or (not (o3 > EPS or o3 < -EPS) and on(cx, cy, dx, dy, ax, ay))
            or (not (o4 > EPS or o4 < -EPS) and on(cx, cy, dx, dy, bx, by)))

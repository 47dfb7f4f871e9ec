"""The ids that may extend a selection loop on the generic extrusion (SPEC.md section 5.2).

A constrained sampler writes an ``sv`` loop one id at a time: :func:`appendable_ids`
gives, for the ids so far, every id after which the closed loop is still a
simple polygon, by the predicates of :mod:`teemesh.geometry.polygon` (the
checker's orientation test and tolerance). Results are cached per loop, and
each loop's cache entry is built from its prefix's.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..geometry.generic import N_IDS, generic_points
from ..geometry.polygon import EPS, folds, in_box, opposite, orient

__all__ = ["appendable_ids", "closing_clear"]


def _hits(q: np.ndarray, V: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(C,) bool``: segment ``q v`` meets (touching included) one of the segments ``a_e b_e``, for each ``v``.

    The checker's test (SPEC.md section 5.2) with the orientations that vary
    with ``v`` evaluated as one matrix product: they are affine in ``v``, and
    for generic-extrusion points every orientation is below ``2e-15`` or above
    ``1.4e-11``, so the tolerance classifies them as the checker does (the
    tests compare the two on random loops).

    Parameters
    ----------
    q : (2,) float64
    V : (C, 2) float64
    a, b : (E, 2) float64
    """
    d = b - a
    o1 = orient(a, b, q)                                                              # (E,)
    # orient(a, b, v) = d x (v - a); orient(q, v, a) = (v - q) x (a - q) = v x (a - q) - q x (a - q)
    ra, rb = a - q, b - q
    W = np.stack([np.stack([-d[:, 1], d[:, 0]]), np.stack([ra[:, 1], -ra[:, 0]]), np.stack([rb[:, 1], -rb[:, 0]])])
    c = np.stack([d[:, 1] * a[:, 0] - d[:, 0] * a[:, 1], q[1] * ra[:, 0] - q[0] * ra[:, 1],
                  q[1] * rb[:, 0] - q[0] * rb[:, 1]])
    o2, o3, o4 = (V @ W[k] + c[k] for k in range(3))                                 # (C, E) each
    hit = opposite(o1[None], o2) & opposite(o3, o4)
    zero1 = np.abs(o1) <= EPS
    if zero1.any():                                 # q on the line of an edge: q within it
        e = np.flatnonzero(zero1)
        inside = in_box(a[e], b[e], q)
        hit[:, e[inside]] = True
    for o, (p1, p2, r) in ((o2, (a, b, None)), (o3, (q, None, a)), (o4, (q, None, b))):
        i, e = np.nonzero(np.abs(o) <= EPS)
        if i.size:
            P1 = p1[e] if p1.ndim == 2 else np.broadcast_to(p1, (i.size, 2))
            P2 = p2[e] if p2 is not None else V[i]
            R = V[i] if r is None else r[e]
            hit[i, e] |= in_box(P1, P2, R)
    return hit.any(axis=1)


@lru_cache(maxsize=8192)
def closing_clear(loop: tuple[int, ...]) -> np.ndarray:
    """``(N_IDS,) bool``: ids ``v`` whose edge ``(v, p_0)`` meets none of the path edges ``e_1 .. e_{L-2}``.

    Built incrementally: each id appended to ``loop`` adds one path edge.

    Parameters
    ----------
    loop : tuple of int
        Generic-extrusion ids of an open path ``p_0 .. p_{L-1}``.
    """
    if len(loop) <= 2:
        return np.ones(N_IDS, dtype=bool)
    X = generic_points()
    out = closing_clear(loop[:-1]) & ~_hits(X[loop[0]], X, X[[loop[-2]]], X[[loop[-1]]])
    out.setflags(write=False)
    return out


@lru_cache(maxsize=4096)
def appendable_ids(loop: tuple[int, ...]) -> np.ndarray:
    """Ids ``v`` that may follow the ids of ``loop``: ``(s,) int64``, sorted.

    ``v`` is new, and for ``len(loop) >= 2`` the closed polygon ``loop + (v,)``
    is simple (SPEC.md section 5.2). When the closed polygon of ``loop`` is
    simple, only the two edges through ``v`` need testing: against the open
    path's other edges, and for overlaps at ``v`` and its two neighbours.

    Parameters
    ----------
    loop : tuple of int
        Ids so far; its closed polygon simple when it has 3 or more.
    """
    X = generic_points()
    ok = np.ones(N_IDS, dtype=bool)
    ok[list(loop)] = False
    L = len(loop)
    if L >= 2:
        P = X[list(loop)]
        ok &= ~folds(P[-2], P[-1], X)          # at the old last point
        ok &= ~folds(P[-1], X, P[0])           # at v
        ok &= ~folds(X, P[0], P[1])            # at the first point
        if L >= 3:
            ok &= closing_clear(loop)          # (v, p0) vs e_1 .. e_{L-2}
            cand = np.flatnonzero(ok)
            ok[cand[_hits(P[-1], X[cand], P[:L - 2], P[1:L - 1])]] = False      # (q, v) vs e_0 .. e_{L-3}
    out = np.flatnonzero(ok).astype(np.int64)
    out.setflags(write=False)
    return out


"""Is a closed polygon simple? Vectorised tests for many small loops.

A loop of ``L >= 3`` distinct points ``p[0..L-1]`` has edges
``e_t = (p[t], p[t+1 mod L])``. It is simple (SPEC.md section 5.4) iff

- no two non-adjacent edges intersect (touching counts), and
- no two adjacent edges ``e_{t-1}, e_t`` overlap, i.e. ``p[t+1]`` does not
  lie on the ray from ``p[t]`` through ``p[t-1]``.

Orientation ``orient(a, b, c) = (b - a) x (c - a)`` is computed in binary64;
``|orient| <= EPS`` counts as collinear. For the generic extrusion's points
every triple has ``|orient| < 2e-15`` (collinear) or ``> 1.4e-11``, so the
tolerance ``EPS = 1e-13`` classifies them exactly.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["EPS", "first_crossings"]

EPS = 1e-13
_BATCH = 1 << 20      # edge pairs evaluated per numpy call


def _sign(o: np.ndarray) -> np.ndarray:
    return (o > EPS).astype(np.int8) - (o < -EPS).astype(np.int8)


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def _on_segment(a, b, c) -> np.ndarray:
    """``c`` within the bounding box of ``a b`` (for ``c`` collinear with them)."""
    lo = np.minimum(a, b) - EPS
    hi = np.maximum(a, b) + EPS
    return np.all((c >= lo) & (c <= hi), axis=1)


def _segments_intersect(a, b, c, d) -> np.ndarray:
    """Closed segments ``a b`` and ``c d`` share a point, row by row."""
    s1 = _sign(_orient(a, b, c))
    s2 = _sign(_orient(a, b, d))
    s3 = _sign(_orient(c, d, a))
    s4 = _sign(_orient(c, d, b))
    hit = (s1 * s2 < 0) & (s3 * s4 < 0)
    hit |= (s1 == 0) & _on_segment(a, b, c)
    hit |= (s2 == 0) & _on_segment(a, b, d)
    hit |= (s3 == 0) & _on_segment(c, d, a)
    hit |= (s4 == 0) & _on_segment(c, d, b)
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
            hit = _segments_intersect(P[I], P[nxt[I]], P[J], P[nxt[J]]).reshape(len(chunk), len(pi))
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
        k = np.flatnonzero(_segments_intersect(P[I], P[nxt[I]], P[J], P[nxt[J]]))
        if k.size:
            return int(i[k[0]]), int(j[k[0]])
    return None

"""The generic extrusion: a fixed disk mesh with stable vertex ids.

It stands in for the harmonic map of any extended base patch (the unit disk),
so that a closed curve in (u, v) becomes a sequence of vertex ids. Closed form
(TEE 1.0, SPEC.md section "Generic extrusion"):

- ``RINGS = 32`` rings; id 0 is the centre ``(0, 0)``;
- ring ``k = 1..RINGS`` has ``8k`` vertices at radius ``k / RINGS`` and angles
  ``2*pi*j / (8k)``, ``j = 0..8k-1`` (counter-clockwise from ``(1, 0)``);
- vertex ``(k, j)`` has id ``1 + 4k(k-1) + j``; there are
  ``1 + 4 RINGS (RINGS + 1) = 4225`` ids.

The vertices of ring ``RINGS - 1`` and ``RINGS`` bound the outermost annulus,
which plays the part of the face loop attached to the boundary.

Zoom (SPEC.md section 11.2): a selection may have several loops; each later
loop's points are placed by ``p -> c + r p`` in the :func:`window` of the
loop before it (the first loop's window is the unit disk), so resolution
grows geometrically with the number of loops while ids stay below ``N_IDS``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree

from ..vectors import circle_points

__all__ = ["RINGS", "N_IDS", "generic_points", "ids_to_points", "quantize_loop", "quantize_loops", "window",
           "zoom_points"]

RINGS = 32
N_IDS = 1 + 4 * RINGS * (RINGS + 1)


@lru_cache(maxsize=None)
def _points() -> np.ndarray:
    pts = [np.zeros((1, 2))]
    for k in range(1, RINGS + 1):
        a = 2.0 * np.pi * np.arange(8 * k) / (8 * k)
        pts.append((k / RINGS) * circle_points(a))
    P = np.vstack(pts)
    P.setflags(write=False)
    return P


@lru_cache(maxsize=None)
def _tree() -> cKDTree:
    return cKDTree(_points())


def generic_points() -> np.ndarray:
    """``(N_IDS, 2) float64`` (u, v) of every id (read-only)."""
    return _points()


def ids_to_points(ids) -> np.ndarray:
    """``(L,) int`` ids to ``(L, 2) float64`` (u, v). Raises ``IndexError`` for unknown ids."""
    ids = np.asarray(ids, dtype=np.int64)
    if ids.size and (ids.min() < 0 or ids.max() >= N_IDS):
        raise IndexError(f"generic-extrusion ids are 0..{N_IDS - 1}")
    return _points()[ids]


def quantize_loop(uv) -> np.ndarray:
    """Snap a closed (u, v) polyline to generic-extrusion ids.

    Each point goes to its nearest id (ties: the lower id); consecutive repeats
    are dropped, including a last id equal to the first, so the result is a
    closed loop written without repeating its start.

    Parameters
    ----------
    uv : (L, 2) float, points inside or near the unit disk, in order.

    Returns
    -------
    ids : (l,) int64, ``l <= L``.
    """
    return quantize_loops(np.asarray(uv, dtype=np.float64).reshape(1, -1, 2))[0]


def quantize_loops(uv) -> list[np.ndarray]:
    """:func:`quantize_loop` of each of ``k`` polylines of ``L`` points, ``uv : (k, L, 2)`` float, in
    one nearest-id search; returns ``k`` id arrays."""
    uv = np.asarray(uv, dtype=np.float64)
    k, L = uv.shape[:2]
    if L == 0:
        return [np.zeros(0, dtype=np.int64) for _ in range(k)]
    d, nn = _tree().query(uv.reshape(-1, 2), k=2)
    nn = np.asarray(nn, dtype=np.int64)
    snapped = np.where(d[:, 0] == d[:, 1], nn.min(axis=1), nn[:, 0]).reshape(k, L)
    out = []
    for ids in snapped:
        ids = ids[np.concatenate(([True], ids[1:] != ids[:-1]))]
        while len(ids) > 1 and ids[-1] == ids[0]:
            ids = ids[:-1]
        out.append(ids)
    return out


def window(points) -> tuple[np.ndarray, float]:
    """The window ``(c, r)`` of a placed loop: ``c`` the centre of its bounding
    box, ``((min x + max x) / 2, (min y + max y) / 2)``, and ``r`` the largest
    distance ``sqrt(dx * dx + dy * dy)`` from ``c`` to its points (binary64).

    Parameters
    ----------
    points : (L, 2) float64

    Returns
    -------
    c : (2,) float64
    r : float
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c = (P.min(axis=0) + P.max(axis=0)) / 2.0
    d = P - c
    return c, float(np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]).max())


def zoom_points(loops) -> np.ndarray:
    """Where the last loop of a selection lies: ``(L, 2) float64``.

    Loop 0 is placed as :func:`ids_to_points`; loop ``t + 1`` as ``c_t + r_t p``
    (each coordinate ``c + r * p`` in binary64), ``(c_t, r_t)`` the
    :func:`window` of placed loop ``t``.

    Parameters
    ----------
    loops : sequence of sequences of int
        The id loops of one selection, at least one.
    """
    placed = ids_to_points(loops[0])
    for ids in loops[1:]:
        c, r = window(placed)
        placed = c + r * ids_to_points(ids)
    return placed

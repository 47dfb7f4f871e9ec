"""Surface sampling and point-set distances (Chamfer, Hausdorff), NumPy + scipy.

Used by the reconstruction study and the generator's evaluation. Distances are
Euclidean; callers normalise by a bounding-box diagonal where they report one.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["bbox_diagonal", "face_areas", "sample_surface", "nearest_distances", "chamfer", "hausdorff",
           "chamfer_matrix"]


def bbox_diagonal(V: np.ndarray) -> float:
    """Length of the axis-aligned bounding-box diagonal of ``V : (n, 3)`` (1.0 if zero)."""
    V = np.asarray(V, dtype=np.float64)
    d = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0))) if len(V) else 0.0
    return d if d > 0.0 else 1.0


def _triangles(F: np.ndarray) -> np.ndarray:
    """Fan triangles ``(t, 3) int64`` of polygons ``F : (m, k)`` (rows padded with -1)."""
    F = np.asarray(F, dtype=np.int64)
    tris = [np.stack([F[:, 0], F[:, j], F[:, j + 1]], axis=1) for j in range(1, F.shape[1] - 1)]
    T = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
    return T[(T >= 0).all(axis=1)]


def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area of each fan triangle of ``F`` (quads split along the diagonal 0-2), ``(t,) float64``."""
    T = _triangles(F)
    a, b, c = (np.asarray(V, np.float64)[T[:, i]] for i in range(3))
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def sample_surface(V: np.ndarray, F: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points ``(n, 3) float64`` drawn uniformly by area on the surface ``(V, F)``.

    Deterministic for a given ``seed``. Raises ``ValueError`` for a surface of zero area.
    """
    V = np.asarray(V, dtype=np.float64)
    T = _triangles(F)
    area = face_areas(V, F)
    total = float(area.sum())
    if not total > 0.0:
        raise ValueError("the surface has zero area")
    rng = np.random.default_rng(seed)
    tri = np.searchsorted(np.cumsum(area) / total, rng.random(n), side="right")
    tri = np.minimum(tri, len(T) - 1)
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    w = np.stack([1.0 - s, s * (1.0 - r2), s * r2], axis=1)
    return np.einsum("ni,nij->nj", w, V[T[tri]])


def nearest_distances(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Distance from each point of ``A : (n, 3)`` to its nearest point of ``B : (m, 3)``, ``(n,)``."""
    return cKDTree(np.asarray(B, np.float64)).query(np.asarray(A, np.float64), k=1)[0]


def chamfer(A: np.ndarray, B: np.ndarray) -> float:
    """Symmetric Chamfer distance: mean nearest distance A→B plus mean B→A."""
    return float(nearest_distances(A, B).mean() + nearest_distances(B, A).mean())


def hausdorff(A: np.ndarray, B: np.ndarray) -> float:
    """Symmetric Hausdorff distance between point sets ``A`` and ``B``."""
    return float(max(nearest_distances(A, B).max(), nearest_distances(B, A).max()))


def chamfer_matrix(X: list[np.ndarray], Y: list[np.ndarray]) -> np.ndarray:
    """``(len(X), len(Y)) float64`` Chamfer distances between every pair of point sets."""
    trees_y = [cKDTree(y) for y in Y]
    trees_x = [cKDTree(x) for x in X]
    D = np.empty((len(X), len(Y)))
    for i, x in enumerate(X):
        for j, y in enumerate(Y):
            D[i, j] = trees_y[j].query(x, k=1)[0].mean() + trees_x[i].query(y, k=1)[0].mean()
    return D

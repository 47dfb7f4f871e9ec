"""Small vector operations: on ``(..., 3)`` arrays, for the per-step paths where NumPy's general
forms cost more in call overhead than in arithmetic, and the circle functions of the maps (in the
base layer, so that the mesh engine and the geometry round alike).

:func:`circle_points` and :func:`polar_angles` evaluate ``cos``, ``sin`` and ``atan2`` with the C
library's scalar functions (:mod:`math`), one element at a time: NumPy may dispatch vector
versions by the CPU (its ``arctan2`` is SVML-derived on AVX-512 machines) whose last bits differ
from the scalar ones, so the unit-circle boundaries, the generic extrusion and the recorded angles
-- and every byte derived from them -- would depend on the machine. They are used on boundaries
and fixed grids (at most a few thousand values a call). For the same reason :func:`norm` and
:func:`rows_times` replace ``np.linalg.norm`` of one vector and small dense products (``@``),
which call BLAS, whose kernel (and so the rounding) OpenBLAS picks by the CPU. (SuperLU, the
harmonic maps' solver, calls BLAS too: SPEC.md section 10.)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["circle_points", "cross3", "norm", "polar_angles", "rows_times"]


def circle_points(theta: np.ndarray) -> np.ndarray:
    """``(cos t, sin t)`` of each angle of ``theta (n,)`` float64 by :func:`math.cos` and
    :func:`math.sin`; ``(n, 2) float64``."""
    t = np.asarray(theta, dtype=np.float64).ravel().tolist()
    out = np.empty((len(t), 2))
    out[:, 0] = [math.cos(x) for x in t]
    out[:, 1] = [math.sin(x) for x in t]
    return out


def polar_angles(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``atan2(y, x)`` elementwise by :func:`math.atan2` (``(n,)`` float64 in ``[-pi, pi]``)."""
    return np.array([math.atan2(a, b) for a, b in zip(np.asarray(y, dtype=np.float64).ravel().tolist(),
                                                       np.asarray(x, dtype=np.float64).ravel().tolist())],
                    dtype=np.float64)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` of ``(..., 3)`` float64 arrays (broadcast), component by component.

    Each component is one product minus another, rounded as :func:`numpy.cross` rounds it, so
    the bits are the same; ``(..., 3) float64``.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def norm(v: np.ndarray) -> float:
    """Euclidean length of one vector ``v (k,)`` float64: the square root of its squares summed in
    order (``np.linalg.norm(v)`` would call BLAS)."""
    return float(np.sqrt((np.asarray(v, dtype=np.float64) ** 2).sum()))


def rows_times(X: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``X @ M.T`` for ``X (n, k)`` and ``M (m, k)`` (or ``M (k,)``: ``X @ M``) float64 with small
    ``k``, as ``k`` products added in order, without BLAS; ``(n, m)`` (``(n,)``) float64."""
    M = np.asarray(M, dtype=np.float64)
    if M.ndim == 1:
        out = X[:, 0] * M[0]
        for j in range(1, M.shape[0]):
            out = out + X[:, j] * M[j]
        return out
    out = X[:, :1] * M[:, 0]
    for j in range(1, M.shape[1]):
        out = out + X[:, j:j + 1] * M[:, j]
    return out

"""Small vector operations on ``(..., 3)`` arrays, for the per-step paths where NumPy's general
forms cost more in call overhead than in arithmetic."""

from __future__ import annotations

import numpy as np

__all__ = ["cross3"]


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` of ``(..., 3)`` float64 arrays (broadcast), component by component.

    Each component is one product minus another, rounded as :func:`numpy.cross` rounds it, so
    the bits are the same; ``(..., 3) float64``.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)

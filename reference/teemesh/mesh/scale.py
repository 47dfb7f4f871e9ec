"""The range of coordinates the geometry is computed in.

Harmonic maps, Laplacians and frames multiply coordinates (squared lengths,
areas): far beyond ``1e60`` they overflow, far below ``1e-60`` they underflow to
zero-length edges. :func:`check_scale` rejects such meshes with a coded reason
(:class:`teemesh.errors.ScaleError`) instead of a wrong result; the renderer
needs no such limit (it rescales by a power of two).
"""

from __future__ import annotations

import numpy as np

from ..errors import ScaleError

__all__ = ["SCALE_RANGE", "check_scale"]

#: Smallest half-extent and largest coordinate magnitude of a mesh the geometry accepts.
SCALE_RANGE = (1e-60, 1e60)


def check_scale(V, *, what: str = "the mesh") -> None:
    """Raise unless ``V`` lies within :data:`SCALE_RANGE`.

    Parameters
    ----------
    V : (n, 3) float64
        Finite vertex positions.
    what : str
        Named in the message.

    Raises
    ------
    ScaleError
        ``too_large`` (a coordinate beyond ``1e60`` in magnitude) or ``too_small``
        (the largest half-extent of the bounding box below ``1e-60``, a single
        point included).
    """
    V = np.asarray(V, dtype=np.float64).reshape(-1, 3)
    if len(V) == 0:
        return
    lo, hi = SCALE_RANGE
    big = float(np.abs(V).max())
    if not big <= hi:
        raise ScaleError("too_large", f"{what} has a coordinate of magnitude {big:.3g}, beyond {hi:g}",
                         hint="scale the mesh down before decomposing or building it")
    half = float((0.5 * V.max(axis=0) - 0.5 * V.min(axis=0)).max())
    if half < lo:
        raise ScaleError("too_small", f"{what} is {2 * half:.3g} across, below {2 * lo:g}",
                         hint="scale the mesh up before decomposing or building it")

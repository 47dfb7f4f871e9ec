"""Extrusion along a skeleton: grid blocks, bones and chains of bones.

A *block* is an axis-aligned box whose sides are grids of quads (the palm, a
torso); every face id of a side is kept by :func:`~teemesh.mesh.extrude.extrude`,
so later limbs can start from a named grid cell. A *bone* is one extrusion
whose cap is moved rigidly (rotation about the cap centre, translation) and
scaled; a *chain* is a limb: bones one after the other, each starting from the
previous cap, the direction turned by a per-bone rotation (bend, spread).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import TeemeshError
from ..mesh.extrude import ExtrusionResult, extrude
from ..mesh.halfedge import QuadMesh
from ..mesh.shapes import grid_box_sides

__all__ = ["Block", "grid_block", "rotation", "turn", "extrude_bone", "Chain", "grow_chain"]


@dataclass(frozen=True)
class Block:
    """A grid box and the face ids of its sides.

    Attributes
    ----------
    mesh : QuadMesh
    sides : dict
        ``sides[(axis, end)]`` with ``axis`` in ``0, 1, 2`` and ``end`` in
        ``0`` (the ``min`` side) or ``1`` (the ``max`` side): an
        ``(n_u, n_w) int64`` array of face ids, ``u < w`` the other two axes,
        indexed by grid cell (cell ``[i, j]`` spans ``u`` cell ``i`` and ``w``
        cell ``j``).
    """

    mesh: QuadMesh
    sides: dict

    def cells(self, axis: int, end: int, u, w) -> np.ndarray:
        """Face ids (sorted, ``int64``) of the cells ``[u, w]`` (ints or slices) of a side."""
        return np.unique(np.asarray(self.sides[(axis, end)][u, w], dtype=np.int64).ravel())


def grid_block(counts, size) -> Block:
    """The box ``[0, size]`` with ``counts[a]`` cells along axis ``a``, outward quads.

    Parameters
    ----------
    counts : (3,) int >= 1
    size : (3,) float > 0

    Returns
    -------
    Block
    """
    counts = tuple(int(c) for c in counts)
    if min(counts) < 1:
        raise TeemeshError(f"grid block counts must be >= 1, got {counts}")
    return Block(*grid_box_sides(counts, size))


def rotation(axis, angle: float) -> np.ndarray:
    """``(3, 3) float64`` rotation by ``angle`` radians about ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=np.float64)
    norm = np.linalg.norm(k)
    if norm == 0 or angle == 0:
        return np.eye(3)
    k = k / norm
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def turn(direction, toward, angle: float) -> np.ndarray:
    """``(3, 3)`` rotation turning ``direction`` by ``angle`` radians towards ``toward``
    (about their cross product; the identity when they are parallel)."""
    return rotation(np.cross(direction, toward), angle)


def extrude_bone(mesh: QuadMesh, faces, *, translation, rotate=None, scale=1.0) -> ExtrusionResult:
    """Extrude ``faces`` and move the cap: ``p -> c + t + R S (p - c)``.

    ``c`` is the centre of the cap's vertices, ``S`` the scale (a factor or a
    linear map); the new loop joins the old patch boundary to the moved cap.

    Parameters
    ----------
    mesh : QuadMesh
    faces : (p,) int
        A disk patch.
    translation : (3,) float
    rotate : (3, 3) float or None
    scale : float > 0 or (3, 3) float
        Applied before the rotation (a ``(3, 3)`` map shrinks a cap unevenly).

    Returns
    -------
    ExtrusionResult (its mesh has the moved cap)
    """
    res = extrude(mesh, faces)
    V = res.mesh.V.copy()
    cap = np.unique(res.mesh.F[res.cap_faces])
    c = V[cap].mean(axis=0)
    R = np.eye(3) if rotate is None else np.asarray(rotate, dtype=np.float64)
    S = np.asarray(scale, dtype=np.float64)
    M = R @ (S * np.eye(3) if S.ndim == 0 else S)
    V[cap] = c + np.asarray(translation, dtype=np.float64) + (V[cap] - c) @ M.T
    return ExtrusionResult(res.mesh.copy_with(V), res.loop, res.cap_faces)


@dataclass(frozen=True)
class Chain:
    """A limb: the mesh after its bones, the cap faces ``(p,) int64`` of the last bone
    (the base of a continuation) and the growth direction ``(3,) float64`` at its tip."""

    mesh: QuadMesh
    cap: np.ndarray
    direction: np.ndarray


def grow_chain(mesh: QuadMesh, faces, direction, bones) -> Chain:
    """Extrude a chain of bones from ``faces``.

    Parameters
    ----------
    mesh : QuadMesh
    faces : (p,) int
        The first bone's base patch.
    direction : (3,) float
        Unit direction the limb grows in before the first bone.
    bones : sequence of (length, R, scale)
        For each bone: the cap turns by ``R (3, 3)`` (about its centre, and
        the growth direction with it), then moves ``length`` along the new
        direction; ``scale`` as in :func:`extrude_bone`.

    Returns
    -------
    Chain
    """
    d = np.asarray(direction, dtype=np.float64)
    cap = np.asarray(faces, dtype=np.int64)
    for length, R, scale in bones:
        d = R @ d
        res = extrude_bone(mesh, cap, translation=length * d, rotate=R, scale=scale)
        mesh, cap = res.mesh, res.cap_faces
    return Chain(mesh, cap, d)

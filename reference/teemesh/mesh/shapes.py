"""Fixture meshes and random FEQ meshes grown by extrusion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import NotDiskError
from ..vectors import rows_times
from .extrude import ExtrusionResult, cap_normal, extrude, patch_boundary
from .halfedge import QuadMesh

__all__ = ["cube", "pillow", "grid_box", "grid_box_sides", "grid_patch_faces", "random_disk_patch", "GrowthRecord",
           "grow"]


def cube(size: float = 1.0) -> QuadMesh:
    """Axis-aligned cube ``[0, size]^3``: 8 vertices, 6 outward quads."""
    V = size * np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                         [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=np.float64)
    F = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4],
                  [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]], dtype=np.int64)
    return QuadMesh(V, F)


def pillow(size: float = 1.0) -> QuadMesh:
    """The 2-face pillow: two quads glued along their whole boundary.

    The smallest closed quad mesh (4 vertices, 4 edges, 2 faces, Euler
    characteristic 2); flat, on the square ``[0, size]^2`` at ``z = 0``. It is
    not FEQ (its loops are self-adjacent) but extruding either face gives a
    cube-like FEQ mesh, so it is the root that whole-mesh decomposition ends at.
    """
    V = size * np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    return QuadMesh(V, np.array([[0, 1, 2, 3], [3, 2, 1, 0]], dtype=np.int64))


def grid_box_sides(counts, size=(1.0, 1.0, 1.0)) -> tuple[QuadMesh, dict]:
    """The box ``[0, size]`` with ``counts[a]`` cells along axis ``a``, outward quads,
    and the face ids of its sides.

    Parameters
    ----------
    counts : (3,) int >= 1
    size : (3,) float > 0

    Returns
    -------
    mesh : QuadMesh
    sides : dict
        ``sides[(axis, end)]`` with ``axis`` in ``0, 1, 2`` and ``end`` in ``0`` (the
        ``min`` side) or ``1`` (the ``max`` side): an ``(counts[u], counts[w]) int64``
        array of face ids, ``u < w`` the other two axes, indexed by grid cell.
    """
    counts = tuple(int(c) for c in counts)
    ids, V, F, sides = {}, [], [], {}

    def vid(p):
        if p not in ids:
            ids[p] = len(V)
            V.append(p)
        return ids[p]

    for axis in range(3):
        u, w = [a for a in range(3) if a != axis]
        for end in (0, 1):
            side = np.empty((counts[u], counts[w]), dtype=np.int64)
            right_handed = (axis, u, w) in ((0, 1, 2), (1, 2, 0), (2, 0, 1))
            for i in range(counts[u]):
                for j in range(counts[w]):
                    quad = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        p = [0, 0, 0]
                        p[axis], p[u], p[w] = end * counts[axis], i + di, j + dj
                        quad.append(vid(tuple(p)))
                    if (end == 1) != right_handed:
                        quad = quad[::-1]
                    side[i, j] = len(F)
                    F.append(quad)
            sides[(axis, end)] = side
    V = np.asarray(V, dtype=np.float64) / np.asarray(counts, dtype=np.float64) * np.asarray(size, dtype=np.float64)
    return QuadMesh(V, np.asarray(F, dtype=np.int64)), sides


def grid_box(n: int, size=(1.0, 1.0, 1.0)) -> QuadMesh:
    """The box ``[0, sx] x [0, sy] x [0, sz]``, each side an ``n x n`` grid of quads, outward."""
    return grid_box_sides((n, n, n), size)[0]


def grid_patch_faces(k: int) -> tuple[np.ndarray, np.ndarray]:
    """A flat ``k x k`` quad grid on ``[0, 1]^2`` (z = 0), counter-clockwise.

    Returns
    -------
    V : ((k+1)^2, 3) float64
    F : (k^2, 4) int64
    """
    t = np.linspace(0.0, 1.0, k + 1)
    x, y = np.meshgrid(t, t, indexing="xy")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="xy")
    v0 = (j * (k + 1) + i).ravel()
    F = np.stack([v0, v0 + 1, v0 + k + 2, v0 + k + 1], axis=1).astype(np.int64)
    return V, F


def random_disk_patch(mesh: QuadMesh, rng: np.random.Generator, max_faces: int = 6,
                      tries: int = 20) -> np.ndarray:
    """A random edge-connected disk of at most ``max_faces`` faces.

    Grows from a random face by adding random edge neighbours, keeping the
    largest grown set that is a disk (a single face always is).

    Returns
    -------
    faces : (p,) int64, sorted
    """
    adj = mesh.face_adjacency()
    m = mesh.n_faces
    best = np.array([rng.integers(m)], dtype=np.int64)
    target = int(rng.integers(1, max_faces + 1))
    for _ in range(tries):
        if len(best) >= target:
            break
        cand = np.setdiff1d(adj[best].ravel(), best)
        if len(cand) == 0:
            break
        trial = np.union1d(best, rng.choice(cand, size=1))
        if len(trial) >= m:
            break
        try:
            patch_boundary(mesh, trial)
        except NotDiskError:
            continue
        best = trial
    return best


@dataclass(frozen=True)
class GrowthRecord:
    """A mesh grown from the cube and the extrusions that built it, in order."""

    mesh: QuadMesh
    steps: tuple[ExtrusionResult, ...]


def grow(n_extrusions: int, seed: int, *, max_patch: int = 6, offset: float = 0.3) -> GrowthRecord:
    """Grow a random mesh from :func:`cube` by ``n_extrusions`` random extrusions.

    Each cap is moved along the patch normal by ``offset`` times the square
    root of the patch's face count times its mean edge length, times a random
    factor in ``[0.75, 1.25]`` (a ``0`` offset keeps loops flat). Patches whose
    normal vanishes or runs along a boundary edge are cut to one face.
    """
    rng = np.random.default_rng(seed)
    mesh = cube()
    steps = []
    for _ in range(n_extrusions):
        faces = random_disk_patch(mesh, rng, max_patch)
        if offset and not _translatable(mesh, faces):
            faces = faces[:1]
        # a random factor keeps caps off the lattice of earlier positions (no coincident vertices)
        height = offset * np.sqrt(len(faces)) * _edge_scale(mesh, faces) * rng.uniform(0.75, 1.25)
        res = extrude(mesh, faces, offset=height)
        steps.append(res)
        mesh = res.mesh
    return GrowthRecord(mesh, tuple(steps))


def _translatable(mesh: QuadMesh, faces: np.ndarray) -> bool:
    """Whether moving the cap along the patch normal makes no flat loop face: the
    normal must not vanish nor run along a boundary edge (|cos| < 0.7)."""
    n = cap_normal(mesh.V, mesh.F[faces])
    if not n.any():
        return False
    _, bnd = patch_boundary(mesh, faces)
    e = mesh.V[mesh.head(bnd)] - mesh.V[mesh.tail(bnd)]
    along = rows_times(e, n)
    cos = np.abs(along) / np.maximum(np.linalg.norm(e, axis=1), 1e-300)
    return bool(cos.max() < 0.7)


def _edge_scale(mesh: QuadMesh, faces: np.ndarray) -> float:
    Q = mesh.V[mesh.F[faces]]
    return float(np.linalg.norm(Q - np.roll(Q, 1, axis=1), axis=2).mean())

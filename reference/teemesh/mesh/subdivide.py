"""Catmull–Clark subdivision of closed quad meshes."""

from __future__ import annotations

import numpy as np

from .halfedge import QuadMesh

__all__ = ["catmull_clark"]


def catmull_clark(mesh: QuadMesh, levels: int = 1) -> QuadMesh:
    """Subdivide ``levels`` times; each quad becomes four (vectorised).

    Vertex ids: old vertices ``0..n-1``, then one per edge (in
    :attr:`QuadMesh.edges` order), then one per face. Child ``4f + i`` of
    face ``f`` is ``(v_i, e_{i,i+1}, f, e_{i-1,i})``.

    Parameters
    ----------
    mesh : QuadMesh (closed)
    levels : int >= 0

    Returns
    -------
    QuadMesh with ``4**levels * m`` faces.
    """
    for _ in range(levels):
        mesh = _catmull_clark_once(mesh)
    return mesh


def _catmull_clark_once(mesh: QuadMesh) -> QuadMesh:
    V, F = mesh.V, mesh.F
    n, m, ne = mesh.n_vertices, mesh.n_faces, mesh.n_edges
    face_pt = V[F].mean(axis=1)                                    # (m, 3)
    he_face = np.repeat(np.arange(m), 4)
    tail = F.ravel()
    # Each edge: mean of its endpoints and the two adjacent face points.
    esum = np.zeros((ne, 3))
    np.add.at(esum, mesh.he_edge, face_pt[he_face])
    ends = mesh.edges
    edge_pt = (V[ends[:, 0]] + V[ends[:, 1]] + esum) / 4.0
    # Each vertex: (Q + 2R + (k - 3) P) / k over its k faces / edges.
    k = np.bincount(tail, minlength=n).astype(np.float64)
    Q = np.zeros((n, 3))
    np.add.at(Q, tail, face_pt[he_face])
    mid = (V[ends[:, 0]] + V[ends[:, 1]]) / 2.0
    R = np.zeros((n, 3))
    np.add.at(R, ends[:, 0], mid)
    np.add.at(R, ends[:, 1], mid)
    Q /= k[:, None]
    R /= k[:, None]
    vert_pt = (Q + 2.0 * R + (k[:, None] - 3.0) * V) / k[:, None]
    newV = np.vstack([vert_pt, edge_pt, face_pt])
    e = n + mesh.he_edge.reshape(m, 4)                             # e[f, i]: edge (v_i, v_{i+1})
    fc = n + ne + np.arange(m)
    newF = np.stack([F, e, np.repeat(fc[:, None], 4, axis=1), np.roll(e, 1, axis=1)], axis=2).reshape(-1, 4)
    return QuadMesh(newV, newF)

"""Named fixture meshes (hand-made truths and known violations)."""

import numpy as np

from teemesh.mesh import cube
from teemesh.mesh.shapes import grid_box


def quadrangulate(V, polygons):
    """Split each polygon into quads around its centroid (shared edge midpoints).

    Returns ``V (n, 3) float64, F (m, 4) int64``.
    """
    V = [np.asarray(v, dtype=np.float64) for v in V]
    mids, F = {}, []

    def mid(a, b):
        key = (min(a, b), max(a, b))
        if key not in mids:
            mids[key] = len(V)
            V.append((V[a] + V[b]) / 2)
        return mids[key]

    for p in polygons:
        c = len(V)
        V.append(np.mean([V[i] for i in p], axis=0))
        for i in range(len(p)):
            F.append([p[i], mid(p[i], p[(i + 1) % len(p)]), c, mid(p[i - 1], p[i])])
    return np.array(V), np.array(F, dtype=np.int64)


def cube_arrays():
    c = cube()
    return c.V.copy(), c.F.copy()


def pillow():
    """Two quads glued along their whole boundary: closed, but its loops are self-adjacent."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    return V, np.array([[0, 1, 2, 3], [3, 2, 1, 0]])


def quad_pyramid():
    """A square pyramid, each face split into quads: has a self-intersecting loop."""
    return quadrangulate([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [.5, .5, 1]],
                         [[0, 3, 2, 1], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])


def torus(nu=4, nv=3):
    """A quad torus (genus 1)."""
    u, v = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = 2 * np.pi * u / nu, 2 * np.pi * v / nv
    V = np.stack([(2 + np.cos(b)) * np.cos(a), (2 + np.cos(b)) * np.sin(a), np.sin(b)], axis=-1).reshape(-1, 3)
    idx = lambda i, j: (i % nu) * nv + (j % nv)
    F = [[idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)] for i in range(nu) for j in range(nv)]
    return V, np.array(F, dtype=np.int64)


def two_cubes(share_vertex: bool):
    """Two cubes, disjoint or glued at one corner (a non-manifold vertex)."""
    V, F = cube_arrays()
    if not share_vertex:
        return np.vstack([V, V + 2.0]), np.vstack([F, F + 8])
    # the second cube's corner 0 is the first cube's corner 6
    return np.vstack([V, (V + 1.0)[1:]]), np.vstack([F, np.where(F == 0, 6, F + 7)])


def three_quads_on_an_edge():
    """A cube with an extra fin quad on edge (0, 1): a non-manifold edge."""
    V, F = cube_arrays()
    V = np.vstack([V, [[0, -1, 0], [1, -1, 0]]])
    return V, np.vstack([F, [[0, 1, 9, 8]]])


def grid_cube(n: int):
    """The unit cube with every side split into an ``n x n`` grid of planar quads."""
    mesh = grid_box(n)
    return mesh.V.copy(), mesh.F.copy()

"""SuperLU on a patch's own numbering against :class:`teemesh.geometry.solver.OrderedLU`.

    python benchmarks/bench_ordering.py [--quick] [--repeat N]

Systems: the interior smoothing system of a patch (the uniform graph Laplacian over its quad edges,
the boundary fixed: ``smooth_interior``'s matrix) for

- a ``k x k`` grid of quads numbered row by row, and the same numbered at random (seeded);
- disks of faces around face 0 of Catmull-Clark level 6 of ``grow(5, 1)`` (every face within ``r``
  vertex-sharing rings), numbered as the mesh numbers its vertices (sorted ids, as
  ``submesh`` keeps them): the decomposition's and the executor's case.

Timed, median of ``--repeat``, the same matrix for all: SciPy's ``splu`` on the system as
numbered with ``permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0`` (what the package called before
``OrderedLU``), with ``"COLAMD"`` (its default ordering), and ``OrderedLU`` (reverse Cuthill-McKee,
then the same MMD call); the fill is ``nnz(L) + nnz(U)``. ``ratio`` is the MMD time as numbered
over ``OrderedLU``'s (higher: ``OrderedLU`` faster); ``err`` the largest difference of the
solutions of one right-hand side. The last line is ``RESULT key=value ...`` (the largest mesh disk).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.linalg import splu

from bench_decompose import forget               # (the package path)
from teemesh.geometry.patches import smoothing_system
from teemesh.geometry.solver import OrderedLU
from teemesh.mesh import catmull_clark, grow
from teemesh.mesh.shapes import grid_patch_faces
from teemesh.mesh.extrude import patch_boundary


def grid(k: int, shuffle: bool):
    """``(F, boundary, n)`` of a ``k x k`` quad grid (``grid_patch_faces``), vertices row by row or
    relabelled at random (seed 0); the boundary as a set (the smoothing system needs no more)."""
    V, F = grid_patch_faces(k)
    bnd = np.flatnonzero((V[:, 0] == 0) | (V[:, 0] == 1) | (V[:, 1] == 0) | (V[:, 1] == 1))
    if shuffle:
        p = np.random.default_rng(0).permutation(len(V))
        F, bnd = p[F], p[bnd]
    return F, bnd, len(V)


def mesh_disk(mesh, rings: int):
    """``(F, boundary, n)`` of the faces within ``rings`` vertex-sharing rings of face 0, local ids sorted."""
    nf = mesh.n_faces
    VF = csr_matrix((np.ones(4 * nf), (np.repeat(np.arange(nf), 4), mesh.F.ravel())), shape=(nf, mesh.n_vertices))
    FV = VF.T.tocsr()
    seen = np.zeros(nf, dtype=bool)
    seen[0] = True
    front = np.array([0])
    for _ in range(rings):
        nb = np.unique(FV[np.unique(VF[front].indices)].indices)       # faces sharing a vertex with the front
        front = nb[~seen[nb]]
        seen[front] = True
    faces = np.flatnonzero(seen)
    _, bnd = patch_boundary(mesh, faces)
    ids = np.unique(mesh.F[faces])
    local = np.full(mesh.n_vertices, -1, dtype=np.int64)
    local[ids] = np.arange(len(ids))
    return local[mesh.F[faces]], local[mesh.tail(bnd)], len(ids)


def timed(fn, repeat: int):
    """``(median seconds, last result)`` of ``repeat`` calls of ``fn()``."""
    ts, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller systems (seconds)")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    forget()
    cases = [(f"grid {k}x{k}, row by row", grid(k, False)) for k in ([64] if a.quick else [64, 128])]
    cases += [(f"grid {k}x{k}, at random", grid(k, True)) for k in ([64] if a.quick else [64, 128])]
    cc = catmull_clark(grow(5, 1).mesh, 5 if a.quick else 6)
    cases += [(f"Catmull-Clark {5 if a.quick else 6} disk, {r} rings", mesh_disk(cc, r))
              for r in ([20, 40] if a.quick else [30, 60, 90])]
    print(f"{'system':<34}{'unknowns':>9}{'MMD':>10}{'COLAMD':>10}{'Ordered':>10}{'fill MMD':>11}"
          f"{'fill Ord.':>11}{'ratio':>8}{'err':>10}")
    for name, (F, bnd, n) in cases:
        _, A, _ = smoothing_system(n, F, bnd)
        b = np.random.default_rng(1).normal(size=A.shape[0])
        t_mmd, lu_mmd = timed(lambda: splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0), a.repeat)
        t_col, _ = timed(lambda: splu(A, permc_spec="COLAMD"), a.repeat)
        t_ord, lu_ord = timed(lambda: OrderedLU(A), a.repeat)
        err = float(np.abs(lu_mmd.solve(b) - lu_ord.solve(b)).max())
        print(f"{name:<34}{A.shape[0]:>9}{t_mmd * 1e3:>8.1f}ms{t_col * 1e3:>8.1f}ms{t_ord * 1e3:>8.1f}ms"
              f"{lu_mmd.L.nnz + lu_mmd.U.nnz:>11}{lu_ord.fill:>11}{t_mmd / t_ord:>7.1f}x{err:>10.1e}", flush=True)
    print(f"RESULT unknowns={A.shape[0]} mmd_ms={t_mmd * 1e3:.1f} colamd_ms={t_col * 1e3:.1f} "
          f"ordered_ms={t_ord * 1e3:.1f} ratio={t_mmd / t_ord:.1f}")


if __name__ == "__main__":
    main()

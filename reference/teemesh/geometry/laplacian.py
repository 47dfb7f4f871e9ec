"""Triangle Laplacians of a (centre-)triangulated quad patch, and its boundary.

All Laplacians use the *stiffness* sign convention: off-diagonal entries are
``-w_ij`` (non-positive for positive weights), the diagonal is ``sum_j w_ij``,
so every row sums to zero and the cotangent / uniform matrices are symmetric
positive semi-definite. Matrices are returned as canonical
:class:`scipy.sparse.csr_matrix` (sorted indices, no duplicates); an entry
that is exactly zero may or may not be stored.

- :func:`triangulate_quads`: split each quad at its centre into four triangles
  (the paper's triangulation before the harmonic map).
- :func:`cotangent_laplacian`: ``w_ij = (cot a_ij + cot b_ij) / 2``.
- :func:`quad_cotangent_laplacian`: the same on the centre split, centres
  condensed out (exact Schur complement over the patch vertices).
- :func:`mean_value_laplacian`: Floater's ``w_ij = (tan(d_ij/2) + tan(g_ij/2)) / |x_i - x_j|``.
- :func:`uniform_laplacian`: Tutte's ``w_ij = 1`` per edge (graph Laplacian).
- :func:`boundary_loop`: the single boundary cycle of a disk.

Degenerate geometry. A triangle is *degenerate* when its height over its
longest edge is at most :data:`DEGENERATE_RTOL` (``|e1 x e2| <=
DEGENERATE_RTOL * max_k |e_k|^2``; this covers zero-length edges). A
degenerate triangle contributes nothing to the cotangent and mean-value
Laplacians: its angles are not defined by its coordinates (an exactly flat
triangle turns into an arbitrary sliver under a rotation in floating point),
so the relative test keeps both matrices invariant to rigid motion and
scaling. No ``inf`` / ``nan`` ever enters a matrix.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, depth_first_order

from ..errors import InvalidMeshError
from ..arrays import as_cells, as_vertices, unique_ints

__all__ = [
    "DEGENERATE_RTOL", "triangulate_quads", "cotangent_laplacian", "quad_cotangent_laplacian", "quad_centre_weights",
    "mean_value_laplacian", "uniform_laplacian", "boundary_loop",
]


#: Relative height below which a triangle is degenerate (see the module docstring).
DEGENERATE_RTOL = 1e-12


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be a non-negative int, got {n!r}")
    return int(n)


# -- triangulation ------------------------------------------------------------
def triangulate_quads(V, F) -> tuple[np.ndarray, np.ndarray]:
    """Split every quad into four triangles around its centre.

    Parameters
    ----------
    V : (n, 3) float
        Vertex positions.
    F : (m, 4) int
        Quads, ids in ``[0, n)``.

    Returns
    -------
    Vt : (n + m, 3) float64
        ``V`` followed by the face centres: row ``n + f`` is the mean of the
        four corners of face ``f``.
    T : (4m, 3) int64
        Face-major triangles: ``T[4f + i] = (F[f, i], F[f, (i+1) % 4], n + f)``,
        so triangle ``4f + i`` lies on halfedge ``4f + i`` and every triangle
        has the orientation of its quad.

    Raises
    ------
    InvalidMeshError
        ``bad_array`` (shape, dtype, non-finite coordinate, no faces) or
        ``bad_index``.
    """
    V = as_vertices(V)
    n = len(V)
    F = as_cells(F, 4, n, "F")
    m = len(F)
    centres = V[F].mean(axis=1)
    T = np.empty((m, 4, 3), dtype=np.int64)
    T[:, :, 0] = F
    T[:, :, 1] = F[:, [1, 2, 3, 0]]
    T[:, :, 2] = (n + np.arange(m, dtype=np.int64))[:, None]
    return np.vstack([V, centres]), T.reshape(4 * m, 3)


# -- Laplacians ---------------------------------------------------------------
def _edge_geometry(V: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Squared edge lengths and doubled areas of every triangle.

    Edge ``k`` is opposite corner ``k`` (``e0 = x2 - x1``, ``e1 = x0 - x2``,
    ``e2 = x1 - x0``). Works on contiguous coordinate columns (structure of
    arrays), which is ~2x faster than ``(t, 3)`` rows for large meshes.

    Returns
    -------
    sq : (3, t) float64
        ``|e_k|^2``.
    dbl : (t,) float64
        ``|e1 x e2|`` = twice the area (exactly ``0.0`` for a degenerate triangle).
    """
    P = [np.ascontiguousarray(V[:, c]) for c in range(3)]
    X = [[p[np.ascontiguousarray(T[:, k])] for p in P] for k in range(3)]     # corner, coordinate
    E = [[X[(k + 2) % 3][c] - X[(k + 1) % 3][c] for c in range(3)] for k in range(3)]
    sq = np.empty((3, len(T)))
    for k in range(3):                      # three coordinates, not a loop over elements
        np.multiply(E[k][0], E[k][0], out=sq[k])
        sq[k] += E[k][1] * E[k][1]
        sq[k] += E[k][2] * E[k][2]
    e1, e2 = E[1], E[2]
    cx = e1[1] * e2[2] - e1[2] * e2[1]
    cy = e1[2] * e2[0] - e1[0] * e2[2]
    cz = e1[0] * e2[1] - e1[1] * e2[0]
    dbl = np.sqrt(cx * cx + cy * cy + cz * cz)
    return sq, dbl


def _upper_pairs(n: int, a: np.ndarray, b: np.ndarray, w: np.ndarray):
    """The strictly upper triangular ``U`` of :func:`_assemble_pairs` as CSR arrays ``(indptr, indices,
    data)`` and its transpose's ``(indptr, indices, data)``, with the entries and bits of SciPy's
    ``coo_matrix(...).tocsr()`` (duplicates summed); ``None`` when some pair occurs more than twice
    (then the order of a sum matters, and SciPy's is used)."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * n + hi
    order = np.argsort(key, kind="stable")
    sk = key[order]
    first = np.ones(len(sk), dtype=bool)
    np.not_equal(sk[1:], sk[:-1], out=first[1:])
    start = np.flatnonzero(first)
    if len(sk) and np.diff(np.r_[start, len(sk)]).max() > 2:
        return None
    ws = w[order]
    data = ws[start].copy()
    pair = np.flatnonzero(~first)                    # second of two: a + b is exact in either order
    data[np.cumsum(first)[pair] - 1] += ws[pair]
    rows, cols = sk[start] // n, sk[start] % n
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    t = np.argsort(cols * n + rows, kind="stable")
    tptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(cols, minlength=n), out=tptr[1:])
    return (indptr, cols, data), (tptr, rows[t], data[t])


def _assemble_pairs(n: int, a: np.ndarray, b: np.ndarray, w: np.ndarray) -> csr_matrix:
    """Symmetric stiffness matrix from undirected pair weights ``w[k]`` on ``(a[k], b[k])``.

    Each pair is summed once into a strictly upper triangular ``U`` and
    mirrored, ``L = D - U - U^T`` with ``D`` the row sums, so ``L`` is bit for
    bit symmetric. Row ``i`` of ``L`` is row ``i`` of ``-U^T`` (columns ``< i``),
    the diagonal, then row ``i`` of ``-U`` (columns ``> i``): the CSR arrays
    are laid out directly, without a sort or a sparse sum. Every diagonal
    entry is stored.
    """
    arrays = _upper_pairs(n, a, b, w)
    if arrays is None:
        U = coo_matrix((w, (np.minimum(a, b), np.maximum(a, b))), shape=(n, n)).tocsr()
        U.sum_duplicates()
        Ut = U.T.tocsr()                              # counting sort: sorted rows
        arrays = (U.indptr, U.indices, U.data), (Ut.indptr, Ut.indices, Ut.data)
    (u_ptr, u_ind, u_dat), (t_ptr, t_ind, t_dat) = arrays
    cu, cl = np.diff(u_ptr), np.diff(t_ptr)
    d = np.bincount(np.repeat(np.arange(n), cu), weights=u_dat, minlength=n)
    d += np.bincount(u_ind, weights=u_dat, minlength=n)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(cl + cu + 1, out=indptr[1:])
    start = indptr[:-1]
    nnz = int(indptr[-1])
    indices = np.empty(nnz, dtype=np.int64)
    data = np.empty(nnz)
    lo = np.arange(len(t_dat), dtype=np.int64) + np.repeat(start - t_ptr[:-1], cl)
    hi = np.arange(len(u_dat), dtype=np.int64) + np.repeat(start + cl + 1 - u_ptr[:-1], cu)
    dg = start + cl
    indices[lo], data[lo] = t_ind, -t_dat
    indices[dg], data[dg] = np.arange(n), d
    indices[hi], data[hi] = u_ind, -u_dat
    L = csr_matrix((data, indices, indptr), shape=(n, n))
    L.has_sorted_indices = True
    L.has_canonical_format = True
    return L


def _assemble_symmetric(n: int, T: np.ndarray, w: np.ndarray) -> csr_matrix:
    """Stiffness matrix from ``w : (3, t)``, the weight of the edge opposite each corner."""
    a = np.concatenate([T[:, 1], T[:, 2], T[:, 0]])
    b = np.concatenate([T[:, 2], T[:, 0], T[:, 1]])
    return _assemble_pairs(n, a, b, w.ravel())


def _cotan_weights(V: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``(3, t)``: half the cotangent at each corner (the weight of the opposite edge)."""
    sq, dbl = _edge_geometry(V, T)
    w = np.zeros_like(sq)
    # cot_k / 2 = (l_{k+1}^2 + l_{k+2}^2 - l_k^2) / (4 * dbl)
    np.divide(sq.sum(axis=0) - 2.0 * sq, 4.0 * dbl, out=w, where=_proper(sq, dbl))
    return w


def _proper(sq: np.ndarray, dbl: np.ndarray) -> np.ndarray:
    """``(t,)`` bool: not degenerate, ``dbl > DEGENERATE_RTOL * max_k sq[k]``."""
    return dbl > DEGENERATE_RTOL * np.maximum(np.maximum(sq[0], sq[1]), sq[2])


def _assemble_directed(n: int, T: np.ndarray, w: np.ndarray) -> csr_matrix:
    """Stiffness matrix from ``w : (6, t)``: rows ``2k`` / ``2k+1`` weigh the
    directed edges ``corner k -> k+1`` / ``corner k -> k-1``."""
    c0, c1, c2 = T[:, 0], T[:, 1], T[:, 2]
    rows = np.concatenate([c0, c0, c1, c1, c2, c2])
    cols = np.concatenate([c1, c2, c2, c0, c0, c1])
    vals = w.ravel()
    diag = np.bincount(rows, weights=vals, minlength=n)
    ids = np.arange(n, dtype=np.int64)
    L = coo_matrix((np.concatenate([-vals, diag]), (np.concatenate([rows, ids]), np.concatenate([cols, ids]))),
                   shape=(n, n)).tocsr()
    L.sum_duplicates()
    return L


def cotangent_laplacian(V, T) -> csr_matrix:
    """Cotangent Laplacian (P1 finite-element stiffness matrix).

    ``L[i, j] = -(cot a_ij + cot b_ij) / 2`` for an edge ``ij`` with opposite
    angles ``a_ij``, ``b_ij`` (one angle on a boundary edge), ``L[i, i] =
    -sum_j L[i, j]``. Symmetric (bit for bit), zero row sums, positive
    semi-definite, and invariant to rigid motions and uniform scaling of
    ``V``. The cotangent at corner ``k`` is ``(l_{k+1}^2 + l_{k+2}^2 - l_k^2)
    / (2 |e1 x e2|)`` (law of cosines over twice the area); a degenerate
    triangle (module docstring) contributes nothing.

    Parameters
    ----------
    V : (n, 3) float
    T : (t, 3) int
        Triangles, ids in ``[0, n)``. Orientation does not matter.

    Returns
    -------
    L : (n, n) scipy.sparse.csr_matrix, float64

    Raises
    ------
    InvalidMeshError
        ``bad_array`` / ``bad_index`` for malformed input.
    """
    V = as_vertices(V)
    T = as_cells(T, 3, len(V), "T")
    return _assemble_symmetric(len(V), T, _cotan_weights(V, T))


def quad_cotangent_laplacian(V, F) -> tuple[csr_matrix, np.ndarray]:
    """Cotangent Laplacian of the centre split with the face centres condensed out.

    The centre split (:func:`triangulate_quads`) has the cotangent Laplacian
    ``L`` over ``n + m`` vertices. Each centre ``c_f`` touches only the four
    corners of face ``f``, so eliminating all centres (the Schur complement
    ``S = L_VV - L_VC L_CC^-1 L_CV``, with ``L_CC`` diagonal) is exact and
    local: per face, ``S_f = K_f - s s^T / d`` with ``K_f`` the corner block of
    the face's four triangles, ``s = s[f]`` its corner-centre weights and
    ``d = s.sum()``. Harmonic functions of ``S`` are those of ``L`` restricted
    to the patch vertices; a centre's value is ``sum_j s[f, j] x[F[f, j]] / d``.
    ``S`` is symmetric (bit for bit), has zero row sums, is positive
    semi-definite, couples the two diagonals of every quad, and has half the
    unknowns of ``L``.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 4) int
        Quads, ids in ``[0, n)``.

    Returns
    -------
    S : (n, n) scipy.sparse.csr_matrix, float64
    s : (m, 4) float64
        ``s[f, j] = -L[F[f, j], n + f]``, the cotangent weight of the edge
        from corner ``j`` to the centre. A face whose four triangles are all
        degenerate has ``s[f] == 0`` and contributes nothing; its centre is
        undetermined (``L`` is singular).

    Raises
    ------
    InvalidMeshError
        ``bad_array`` / ``bad_index`` for malformed input.
    """
    n, Ft, nxt, a, sc = _quad_cotan(V, F)
    d = sc.sum(axis=0)
    r = np.zeros_like(sc)
    np.divide(sc, d, out=r, where=d != 0)
    adjacent = a + r * sc[nxt]                                      # pair (j, j+1), j = 0..3
    diagonal = r[:2] * sc[2:]                                       # pair (j, j+2), j = 0, 1
    pa = np.concatenate([Ft.ravel(), Ft[:2].ravel()])
    pb = np.concatenate([Ft[nxt].ravel(), Ft[2:].ravel()])
    S = _assemble_pairs(n, pa, pb, np.concatenate([adjacent.ravel(), diagonal.ravel()]))
    return S, np.ascontiguousarray(sc.T)


def quad_centre_weights(V, F) -> np.ndarray:
    """``s`` of :func:`quad_cotangent_laplacian` alone, ``(m, 4) float64`` (the same bits), for a
    patch with no unknown but its centres (every vertex on the boundary)."""
    return np.ascontiguousarray(_quad_cotan(V, F)[4].T)


def _quad_cotan(V, F):
    """The per-face terms of :func:`quad_cotangent_laplacian`: ``(n, Ft, nxt, a, sc)``, ``a`` the
    half-cotangents at the centres and ``sc`` the corner-centre weights, each ``(4, m)``."""
    V = as_vertices(V)
    n = len(V)
    Ft = np.ascontiguousarray(as_cells(F, 4, n, "F").T)            # (4, m)
    nxt = [1, 2, 3, 0]
    X = [np.ascontiguousarray(V[:, c])[Ft] for c in range(3)]       # corner coordinates, each (4, m)
    E = [x[nxt] - x for x in X]                                     # corner j -> corner j+1
    R = [x.mean(axis=0) - x for x in X]                             # corner j -> centre
    sq_e = E[0] * E[0] + E[1] * E[1] + E[2] * E[2]
    sq_r = R[0] * R[0] + R[1] * R[1] + R[2] * R[2]
    cx = E[1] * R[2] - E[2] * R[1]
    cy = E[2] * R[0] - E[0] * R[2]
    cz = E[0] * R[1] - E[1] * R[0]
    dbl4 = 4.0 * np.sqrt(cx * cx + cy * cy + cz * cz)               # 4 x twice the area of triangle j
    sq_r1 = sq_r[nxt]
    ok = dbl4 > (4.0 * DEGENERATE_RTOL) * np.maximum(np.maximum(sq_e, sq_r), sq_r1)
    # triangle j = (corner j, corner j+1, centre): half-cotangents at its three corners
    a = np.zeros_like(dbl4)                                         # at the centre: edge (j, j+1)
    p = np.zeros_like(dbl4)                                         # at corner j: edge (j+1, centre)
    q = np.zeros_like(dbl4)                                         # at corner j+1: edge (centre, j)
    np.divide(sq_r + sq_r1 - sq_e, dbl4, out=a, where=ok)
    np.divide(sq_e + sq_r - sq_r1, dbl4, out=p, where=ok)
    np.divide(sq_e + sq_r1 - sq_r, dbl4, out=q, where=ok)
    sc = q + p[[3, 0, 1, 2]]                                        # corner j - centre: triangles j and j-1
    return n, Ft, nxt, a, sc


def mean_value_laplacian(V, T) -> csr_matrix:
    """Floater's mean-value Laplacian (unnormalised, non-symmetric).

    ``L[i, j] = -w_ij`` with ``w_ij = (tan(d_ij / 2) + tan(g_ij / 2)) / |x_j - x_i|``,
    ``d_ij`` and ``g_ij`` the angles *at vertex i* of the (one or two)
    triangles on edge ``ij``; ``L[i, i] = sum_j w_ij``. Rows sum to zero;
    ``L[i, j] != L[j, i]`` in general. All weights are positive for
    non-degenerate triangles, so the harmonic map with these weights is a
    Tutte embedding (one-to-one for a convex boundary). The row-normalised
    form (``lambda_ij = w_ij / sum_k w_ik``) is ``D^-1 L`` with ``D =
    diag(L)``; it has the same harmonic maps. Invariant to rigid motion;
    uniform scaling by ``s`` scales ``L`` by ``1 / s``.

    ``tan(theta_k / 2) = 2A / ((l_{k+1} + l_{k+2} - l_k)(l_0 + l_1 + l_2) / 2)``
    at corner ``k`` (``2A = |e1 x e2|``); a degenerate triangle (module
    docstring) contributes nothing.

    Parameters
    ----------
    V : (n, 3) float
    T : (t, 3) int

    Returns
    -------
    L : (n, n) scipy.sparse.csr_matrix, float64

    Raises
    ------
    InvalidMeshError
        ``bad_array`` / ``bad_index`` for malformed input.
    """
    V = as_vertices(V)
    T = as_cells(T, 3, len(V), "T")
    sq, dbl = _edge_geometry(V, T)
    le = np.sqrt(sq)
    perim = le.sum(axis=0)
    den = 0.5 * (perim - 2.0 * le) * perim             # l1 l2 - e1.e2 at corner 0, etc.
    ok = _proper(sq, dbl) & (den > 0)                  # den > 0 and l > 0 hold for proper triangles
    half_tan = np.zeros_like(den)
    np.divide(dbl, den, out=half_tan, where=ok)
    # directed edges: corner k -> k+1 has length l_{k+2}, corner k -> k-1 has length l_{k+1}
    lengths = le[[2, 1, 0, 2, 1, 0]]
    num = np.repeat(half_tan, 2, axis=0)
    w = np.zeros_like(num)
    np.divide(num, lengths, out=w, where=np.repeat(ok, 2, axis=0) & (lengths > 0))
    return _assemble_directed(len(V), T, w)


def uniform_laplacian(T, n) -> csr_matrix:
    """Tutte's (combinatorial) graph Laplacian of a triangle mesh.

    ``L[i, j] = -1`` for every edge ``ij``, ``L[i, i] = deg(i)``. Symmetric,
    zero row sums, positive semi-definite.

    Parameters
    ----------
    T : (t, 3) int
        Triangles, ids in ``[0, n)``.
    n : int
        Number of vertices.

    Returns
    -------
    L : (n, n) scipy.sparse.csr_matrix, float64
    """
    n = _check_n(n)
    T = as_cells(T, 3, n, "T")
    a = T.ravel()
    b = T[:, [1, 2, 0]].ravel()
    keep = a != b                       # a repeated corner is no edge
    key = unique_ints(np.concatenate([a[keep] * n + b[keep], b[keep] * n + a[keep]]))
    rows, cols = key // n, key % n      # the directed neighbour pairs, sorted by (row, column)
    counts = np.bincount(rows, minlength=n)
    ids = np.arange(n, dtype=np.int64)
    # canonical CSR with every entry exact (-1 and the degrees), laid out directly
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts + 1, out=indptr[1:])
    diag = indptr[:-1] + np.searchsorted(key, ids * n + ids) - np.r_[0, np.cumsum(counts)[:-1]]
    indices = np.empty(len(key) + n, dtype=np.int64)
    data = np.empty(len(key) + n)
    off = np.ones(len(indices), dtype=bool)
    off[diag] = False
    indices[diag], data[diag] = ids, counts
    indices[off], data[off] = cols, -1.0
    L = csr_matrix((data, indices, indptr), shape=(n, n))
    L.has_sorted_indices = True
    L.has_canonical_format = True
    return L


# -- boundary -----------------------------------------------------------------
def boundary_loop(T, n) -> np.ndarray:
    """The boundary cycle of a consistently oriented disk triangle mesh.

    A boundary halfedge is a directed triangle edge ``a -> b`` whose reverse
    ``b -> a`` is on no triangle. The cycle follows the boundary halfedges in
    their own direction, which is counter-clockwise seen from the side the
    normals point to (the mesh lies to the left), and starts at the lowest
    boundary vertex id.

    Parameters
    ----------
    T : (t, 3) int
        Consistently oriented triangles, ids in ``[0, n)``.
    n : int
        Number of vertices.

    Returns
    -------
    boundary : (b,) int64
        Boundary vertices in order, ``boundary[0] == boundary.min()``.

    Raises
    ------
    InvalidMeshError
        ``not_disk`` when there is no boundary, several boundary cycles, or
        a boundary vertex with more than one boundary fan;
        ``inconsistent_orientation`` when a directed edge is on two
        triangles; ``bad_array`` / ``bad_index`` for malformed ``T``.
    """
    n = _check_n(n)
    T = as_cells(T, 3, n, "T")
    tail = T.ravel()
    head = T[:, [1, 2, 0]].ravel()
    D = csr_matrix((np.ones(len(tail), dtype=np.int32), (tail, head)), shape=(n, n))
    D.sum_duplicates()
    if (D.data > 1).any():
        k = int(np.flatnonzero(D.data > 1)[0])
        row = int(np.searchsorted(D.indptr, k, side="right") - 1)
        edge = [row, int(D.indices[k])]
        raise InvalidMeshError("inconsistent_orientation", f"edge {edge} is traversed in the same direction twice",
                               where={"edge": sorted(edge)},
                               hint="orient all triangles consistently")
    B = (D - D.T).tocsr()               # +1: a -> b without b -> a
    B.sum_duplicates()
    B.sort_indices()
    k = np.flatnonzero(B.data > 0)
    bt = (np.searchsorted(B.indptr, k, side="right") - 1).astype(np.int64)   # sorted ascending
    bh = B.indices[k].astype(np.int64)
    if len(bt) == 0:
        raise InvalidMeshError("not_disk", "the mesh has no boundary (it is closed)", where={},
                               hint="a disk-shaped patch is required")
    out_deg = np.bincount(bt, minlength=n)
    in_deg = np.bincount(bh, minlength=n)
    pinched = (out_deg > 1) | (in_deg > 1)
    if pinched.any():
        v = int(np.flatnonzero(pinched)[0])
        raise InvalidMeshError("not_disk", f"boundary vertex {v} is on {int(max(out_deg[v], in_deg[v]))} boundary fans",
                               where={"vertex": v}, hint="the boundary of a disk is one simple cycle")
    indptr = np.zeros(n + 1, dtype=np.int64)
    indptr[bt + 1] = 1
    np.cumsum(indptr, out=indptr)
    succ = csr_matrix((np.ones(len(bt), dtype=np.int8), bh, indptr), shape=(n, n))
    cycle = depth_first_order(succ, int(bt[0]), directed=True, return_predecessors=False)
    if len(cycle) != len(bt):
        ncomp, _ = connected_components(succ, directed=True, connection="weak")
        cycles = ncomp - (n - len(bt))
        raise InvalidMeshError("not_disk", f"the mesh has {cycles} boundary cycles, expected 1",
                               where={"cycles": int(cycles)}, hint="a disk-shaped patch has exactly one boundary")
    return cycle.astype(np.int64)

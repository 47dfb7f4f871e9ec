"""The decomposition's fast paths give the results of the general code they stand in for.

Each fast path (issue 14) is checked against the general computation on random input: the numpy
assembly of the quad cotangent and uniform Laplacians against SciPy's COO sums, the quad
boundary cycle against the centre split's, the box sweep of the simplicity test against all
edge pairs, the clearance per segment and the loop's early-exit clearance test against the
clearance of the loop, and thinning's scalar triangle, segment (over the banded index of
centres) and simplicity tests against :func:`points_in_loop`, the array clearance and the full
simplicity test; the map of a known disk against the map that checks the disk, the smoothing's
direct layout against SciPy's slicing, the repeated-id test against :func:`check_loop`, the
vertex count by mask against :func:`numpy.unique`, a piece's pull targets by bincount against
:func:`numpy.add.at`, the stitched twins of a collapse (and its refusals) against a full
:class:`QuadMesh` build, the memoised combinatorial maps and disk boundaries against computing
them, the map of an all-boundary patch against the solver, and the traced face loops against
the plain walk.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.linalg import splu

from teemesh.datasets import make_mesh
from teemesh.decomposition import encode
from teemesh.decomposition.encode import PatchIndex
from teemesh.geometry import laplacian as lap
from teemesh.geometry import polygon
from teemesh.geometry.generic import N_IDS, ids_to_points
from teemesh.geometry import harmonic
from teemesh.geometry.harmonic import combinatorial_map, parametrize_disk, parametrize_patch
from teemesh.geometry.patches import smooth_interior, submesh
from teemesh.geometry.selection import loop_clearance, points_in_loop, segment_clearances
from teemesh.geometry.solver import OrderedLU
from teemesh.errors import NotDiskError, SelectionError
from teemesh.mesh import QuadMesh, catmull_clark, grow, patch_boundary
from teemesh.errors import InvalidMeshError
from teemesh.mesh import face_loops
from teemesh.mesh.halfedge import next_he, opposite_he
from teemesh.mesh.extrude import _disk_boundary, _distinct, _stitched_twin, collapse_maps
from teemesh.mesh.shapes import random_disk_patch
from teemesh.tee.execute import remember_rows

seeds = st.integers(0, 2**31 - 1)


def _same(A, B):
    return (np.array_equal(A.indptr, B.indptr) and np.array_equal(A.indices, B.indices)
            and np.array_equal(A.data.view(np.int64), B.data.view(np.int64)))


@settings(max_examples=25, deadline=None)
@given(seeds, st.integers(3, 40))
def test_quad_cotangent_assembly_is_scipys(seed, n):
    rng = np.random.default_rng(seed)
    mesh = grow(n, seed % 1000).mesh
    V = mesh.V + rng.normal(scale=0.05, size=mesh.V.shape)
    S, _ = lap.quad_cotangent_laplacian(V, mesh.F)
    Vt, T = lap.triangulate_quads(V, mesh.F)
    C = lap.cotangent_laplacian(Vt, T)
    fast = lap._upper_pairs
    try:
        lap._upper_pairs = lambda *a: None             # the SciPy path
        S0, _ = lap.quad_cotangent_laplacian(V, mesh.F)
        C0 = lap.cotangent_laplacian(Vt, T)
    finally:
        lap._upper_pairs = fast
    assert _same(S, S0) and _same(C, C0)


def test_pairs_three_times_take_scipys_sum():
    a, b = np.array([0, 1, 0, 2]), np.array([1, 0, 1, 1])
    assert lap._upper_pairs(3, a, b, np.ones(4)) is None
    L = lap._assemble_pairs(3, a, b, np.array([0.1, 0.2, 0.3, 1.0]))
    assert np.isclose(L[0, 1], -0.6) and np.allclose(L.sum(axis=1), 0)


@settings(max_examples=25, deadline=None)
@given(seeds, st.integers(1, 30))
def test_uniform_laplacian_is_the_coo_sum(seed, n):
    mesh = grow(n, seed % 1000).mesh
    _, T = lap.triangulate_quads(mesh.V, mesh.F)
    N = mesh.n_vertices + mesh.n_faces + 2             # two isolated ids: zero rows are kept
    a, b = T.ravel(), T[:, [1, 2, 0]].ravel()
    A = coo_matrix((np.ones(2 * len(a)), (np.r_[a, b], np.r_[b, a])), shape=(N, N)).tocsr()
    A.data[:] = 1.0
    deg = np.diff(A.indptr)
    ref = coo_matrix((np.r_[np.full(A.nnz, -1.0), deg.astype(float)],
                      (np.r_[np.repeat(np.arange(N), deg), np.arange(N)], np.r_[A.indices, np.arange(N)])),
                     shape=(N, N)).tocsr()
    ref.sum_duplicates()
    assert _same(lap.uniform_laplacian(T, N), ref)


@settings(max_examples=30, deadline=None)
@given(seeds, st.integers(1, 40))
def test_boundary_cycle_is_the_centre_splits(seed, m):
    whole = grow(30, seed % 1000).mesh
    faces = random_disk_patch(whole, np.random.default_rng(seed), max_faces=m)
    used, F = np.unique(whole.F[faces], return_inverse=True)
    V, F = whole.V[used], F.reshape(-1, 4)
    mesh = QuadMesh(V, F, closed=False)
    (cycle,) = mesh.boundary_cycles()
    Vt, T = lap.triangulate_quads(V, F)
    assert np.array_equal(cycle, lap.boundary_loop(T, len(Vt)))


def test_boundary_cycles_of_an_annulus_and_a_closed_mesh():
    ring = np.array([[0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])
    mesh = QuadMesh(np.random.default_rng(0).normal(size=(8, 3)), ring, closed=False)
    assert [c.tolist() for c in mesh.boundary_cycles()] == [[0, 1, 2, 3], [4, 7, 6, 5]]
    assert grow(3, 0).mesh.boundary_cycles() == []


def _loop(rng, L, kind):
    th = np.sort(rng.uniform(0, 2 * np.pi, L))
    r = 0.5 + (0.3 * rng.uniform(size=L) if kind == 0 else 0.02 * rng.normal(size=L))
    P = np.c_[r * np.cos(th), r * np.sin(th)]
    if kind == 2:                                      # snapped to a grid: many collinear triples
        P = np.round(P * 20) / 20
        P = P[np.sort(np.unique(P, axis=0, return_index=True)[1])]
    return P


@settings(max_examples=200, deadline=None)
@given(seeds, st.integers(polygon._SWEEP + 1, 260), st.integers(0, 2), st.booleans())
def test_box_sweep_finds_the_first_pair_of_all_pairs(seed, L, kind, swap):
    rng = np.random.default_rng(seed)
    P = _loop(rng, L, kind)
    if swap:                                           # usually makes the loop cross itself
        i, j = rng.integers(len(P), size=2)
        P[[i, j]] = P[[j, i]]
    L = len(P)
    nxt = np.r_[1:L, 0]
    fold = np.flatnonzero(polygon.folds(P[np.r_[L - 1, 0:L - 1]], P, P[nxt]))
    pi, pj = polygon._pairs(L)
    hit = np.flatnonzero(polygon.segments_meet(P[pi], P[nxt[pi]], P[pj], P[nxt[pj]]))
    if fold.size:
        t = int(fold[0])
        want = (t - 1, t) if t > 0 else (0, L - 1)
    else:
        want = (int(pi[hit[0]]), int(pj[hit[0]])) if hit.size else None
    assert polygon._first_crossing(P) == want


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(3, 200), st.integers(3, 40))
def test_clearance_is_the_least_segment_clearance(seed, m, L):
    rng = np.random.default_rng(seed)
    c = rng.uniform(-1, 1, size=(m, 2))
    s = rng.uniform(0.01, 0.3, size=m)
    P = rng.uniform(-1, 1, size=(L, 2))
    per = segment_clearances(c, s, P, np.roll(P, -1, axis=0))
    assert loop_clearance(c, s, P) == min(1.0, float(per.min()))


def _patch_index(seed):
    """A hand without one face, remembered (the TEE 1.1 map), as a :class:`PatchIndex`."""
    mesh = make_mesh("hands", seed % 4)[0]
    keep = np.setdiff1d(np.arange(mesh.n_faces), [seed % mesh.n_faces])
    _, bnd = patch_boundary(mesh, keep)
    return PatchIndex(remember_rows(keep, mesh.F[keep], int(mesh.tail(bnd[0]))))


@settings(max_examples=60, deadline=None)
@given(seeds)
def test_thinning_scalar_tests_are_the_array_tests(seed):
    pi = _patch_index(seed)
    rng = np.random.default_rng(seed)
    c = pi.rem.uv_centres
    for _ in range(20):
        k = rng.integers(len(c), size=3)
        tri = c[k] + rng.normal(scale=rng.choice([0.0, 1e-3, 0.05]), size=(3, 2))
        tri[0] = c[k[0]] if rng.uniform() < 0.3 else tri[0]     # a centre on a corner
        if rng.uniform() < 0.3:                                   # corners on the index's band edges
            tri[:, 1] = pi._y0 + pi._h * np.floor((tri[:, 1] - pi._y0) / pi._h + rng.integers(0, 2, size=3))
        box = pi.in_box(tri.min(axis=0), tri.max(axis=0))
        assert pi.centre_in_triangle(tri.tolist()) == bool(box.size and points_in_loop(c[box], tri).any())
        a, b = tri[0], tri[1]
        exact = pi.segment_clearances(a[None], b[None])[0]
        for floor in (0.0, 0.1, 0.25, exact, np.nextafter(exact, 0), np.nextafter(exact, 1)):
            if floor <= 0.25:
                assert pi.clears(a.tolist(), b.tolist(), floor) == (exact >= floor)
        # the loop's test with early exit against its clearance, at the clearance's own value
        pts = c[rng.integers(len(c), size=int(rng.integers(3, 12)))]
        pts = pts + rng.normal(scale=rng.choice([1e-3, 0.02, 0.2]), size=pts.shape)
        x = pi.clearance(pts)
        for floor in (0.0, 0.1, 0.25, 1.0, x, np.nextafter(x, 0), np.nextafter(x, 2)):
            if floor <= 1.0:
                assert pi.loop_clears(pts, float(floor)) == (x >= floor)


@settings(max_examples=30, deadline=None)
@given(seeds, st.integers(1, 60))
def test_pull_targets_are_the_add_at_means(seed, size):
    """A piece's pull targets (each boundary vertex's mean of its faces' centres, by bincount)
    against np.unique and np.add.at, bit for bit."""
    pi = _patch_index(seed)
    rng = np.random.default_rng(seed)
    piece = pi.components(rng.choice(len(pi.rem.F), size=min(size, len(pi.rem.F)), replace=False))[0]
    try:
        loop, pull = encode._boundary(pi, piece)
    except encode.SelectionError:
        return
    rem = pi.rem
    uniq, inv = np.unique(rem.F[piece].ravel(), return_inverse=True)
    acc = np.zeros((len(uniq), 2))
    np.add.at(acc, inv.ravel(), np.repeat(rem.uv_centres[piece], 4, axis=0))
    verts = np.array([int(np.flatnonzero((rem.uv == p).all(axis=1))[0]) for p in loop])
    at = np.searchsorted(uniq, verts)
    want = acc[at] / np.bincount(inv.ravel(), minlength=len(uniq))[at, None]
    assert np.array_equal(pull.view(np.int64), want.view(np.int64))


@settings(max_examples=30, deadline=None)
@given(seeds, st.floats(0.05, 0.9))
def test_pieces_are_scipys_components(seed, keep):
    from scipy.sparse.csgraph import connected_components
    pi = _patch_index(seed)
    rng = np.random.default_rng(seed)
    local = np.flatnonzero(rng.uniform(size=len(pi.rem.F)) < keep)
    if not len(local):
        return
    adj = pi.mesh.face_adjacency()[local]                # the patch's own edge adjacency
    pos = np.searchsorted(local, adj)
    inside = (adj >= 0) & (local[np.minimum(pos, len(local) - 1)] == adj)
    rows = np.repeat(np.arange(len(local)), 4)[inside.ravel()]
    g = coo_matrix((np.ones(len(rows)), (rows, pos[inside])), shape=(len(local), len(local)))
    _, lab = connected_components(g, directed=False)
    want = [local[lab == c] for c in np.unique(lab)]
    got = pi.components(rng.permutation(local))
    assert len(got) == len(want) and all(np.array_equal(a, b) for a, b in zip(got, want))


@settings(max_examples=200, deadline=None)
@given(seeds, st.integers(5, 120), st.integers(0, 2), st.integers(0, 10**6))
def test_scalar_removal_test_is_the_full_test(seed, L, kind, t):
    rng = np.random.default_rng(seed)
    P = _loop(rng, L, kind)
    if polygon._first_crossing(P) is not None:
        return
    t %= len(P)
    want = polygon._first_crossing(np.delete(P, t, axis=0)) is None
    assert polygon.removal_keeps_simple(P, t) == want
    assert polygon.removal_keeps_simple(P.tolist(), t) == want


def _locate_all(uv, T, points):
    """The rule of :func:`teemesh.geometry.records.locate` over every triangle (the reference)."""
    A, B, C = (uv[T[:, i]] for i in range(3))
    det = (B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (C[:, 0] - A[:, 0]) * (B[:, 1] - A[:, 1])
    p = points[:, None, :]
    l1 = ((p[..., 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (C[:, 0] - A[:, 0]) * (p[..., 1] - A[:, 1])) / det
    l2 = ((B[:, 0] - A[:, 0]) * (p[..., 1] - A[:, 1]) - (p[..., 0] - A[:, 0]) * (B[:, 1] - A[:, 1])) / det
    lam = np.stack([1.0 - l1 - l2, l1, l2], axis=-1)
    sc = lam.min(axis=2)
    ok = sc >= -1e-12
    t = np.where(ok.any(axis=1), np.argmax(ok, axis=1), np.argmax(sc, axis=1))
    return t, lam[np.arange(len(points)), t]


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_locate_outside_its_candidates_is_the_search_over_all_triangles(seed):
    from teemesh.geometry.harmonic import parametrize_patch
    from teemesh.geometry.records import centroid_tree, locate
    rng = np.random.default_rng(seed)
    whole = grow(80, seed % 1000).mesh
    faces = random_disk_patch(whole, rng, max_faces=int(rng.integers(2, 150)))   # (many size classes)
    used, F = np.unique(whole.F[faces], return_inverse=True)
    pm = parametrize_patch(whole.V[used], F.reshape(-1, 4))
    uv = np.vstack([pm.uv, pm.uv_centres])
    theta = rng.uniform(0, 2 * np.pi, 60)
    radius = np.concatenate([rng.uniform(0.97, 1.0, 30), rng.uniform(0, 1.5, 30)])   # the rim, and anywhere
    points = np.stack([radius * np.cos(theta), radius * np.sin(theta)], axis=1)
    points = np.vstack([points, uv[rng.integers(len(uv), size=10)]])                 # on vertices: ties
    tri, lam = locate(uv, pm.triangles, points)
    t0, lam0 = _locate_all(uv, pm.triangles, points)
    lam0 = np.clip(lam0, 0.0, None)
    lam0 /= lam0.sum(axis=1, keepdims=True)
    _, cand = centroid_tree(uv, pm.triangles).query(points, k=min(16, len(pm.triangles)))
    cand = np.asarray(cand).reshape(len(points), -1)
    in_cand = np.array([(_locate_all(uv, pm.triangles[c], p[None])[1].min() >= -1e-12) for c, p in zip(cand, points)])
    miss = np.flatnonzero(~in_cand)
    assert np.array_equal(tri[miss], t0[miss]) and np.array_equal(lam[miss], lam0[miss])
    for q in np.flatnonzero(in_cand):                  # found among the 16 nearest: the first (by id) holding it
        c = np.sort(cand[q])
        t1, lam1 = _locate_all(uv, pm.triangles[c], points[[q]])
        lam1 = np.clip(lam1, 0.0, None)
        assert tri[q] == c[t1[0]] and lam[q].tobytes() == (lam1 / lam1.sum(axis=1, keepdims=True))[0].tobytes()
    assert len(miss) > 0


def _local_disk(seed, max_faces):
    """A random disk of a noisy grown (or subdivided) mesh as ``(Vp, Fp, boundary)``, the boundary in
    local ids from :func:`patch_boundary`, starting at a random vertex of it."""
    rng = np.random.default_rng(seed)
    whole = grow(int(rng.integers(5, 40)), seed % 1000).mesh
    if seed % 3 == 0:
        whole = catmull_clark(whole)
    whole = whole.copy_with(whole.V + rng.normal(scale=0.02, size=whole.V.shape))
    faces, bnd = patch_boundary(whole, random_disk_patch(whole, rng, max_faces=max_faces, tries=60))
    Vp, Fp, ids = submesh(whole.V, whole.F, faces)
    local = np.searchsorted(ids, whole.tail(bnd))
    r = int(rng.integers(len(local)))
    return Vp, Fp, np.concatenate((local[r:], local[:r]))


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(1, 60))
def test_map_of_a_known_disk_is_the_checked_map(seed, m):
    Vp, Fp, bnd = _local_disk(seed, m)
    a, b = parametrize_disk(Vp, Fp, bnd), parametrize_patch(Vp, Fp, ref=int(bnd[0]))
    assert a.weights == b.weights
    for f in ("uv", "uv_centres", "triangles", "boundary"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f



@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(1, 70))
def test_memoised_combinatorial_map_is_the_computed_one(seed, m):
    _, Fp, bnd = _local_disk(seed, m)
    ref = int(bnd[len(bnd) // 2])
    for r in (None, ref, np.int32(ref)):
        got = combinatorial_map(Fp.astype(np.int32), ref=r)
        again = combinatorial_map(Fp.copy(), ref=r)                  # the memo, for small patches
        want, mesh = harmonic._combinatorial_map(Fp, r, "splu")    # never memoised
        assert np.array_equal(mesh.F, Fp) and not mesh.closed and not mesh.V.any()
        assert got.weights == want.weights == "uniform"
        for f in ("uv", "uv_centres", "triangles", "boundary"):
            assert np.array_equal(getattr(got, f), getattr(want, f)), f
            assert np.array_equal(getattr(again, f), getattr(want, f)), f
            assert getattr(got, f).dtype == getattr(want, f).dtype and not getattr(got, f).flags.writeable
    if len(Fp) <= harmonic._MEMO_FACES:
        assert combinatorial_map(Fp, ref=ref) is combinatorial_map(Fp.copy(), ref=ref)
    # the remembered patch's open mesh is a copy of the one the map validated: the mesh built anew
    rem = remember_rows(np.arange(len(Fp)), Fp + 7, ref + 7)
    fresh = QuadMesh(np.c_[rem.uv, np.zeros(len(rem.uv))], rem.F, closed=False)
    assert rem.mesh is not None and np.array_equal(rem.patch.V, fresh.V) and np.array_equal(rem.patch.twin, fresh.twin)
    assert np.array_equal(rem.patch.F, fresh.F) and not rem.patch.closed


def test_combinatorial_memo_keeps_at_most_its_faces(monkeypatch):
    monkeypatch.setattr(harmonic, "_memo", type(harmonic._memo)())
    monkeypatch.setattr(harmonic, "_memo_faces", 0)
    monkeypatch.setattr(harmonic, "_MEMO_HELD", 300)
    disks = [_local_disk(seed, 60)[1] for seed in range(6)]
    first = [combinatorial_map(Fp) for Fp in disks]
    assert 0 < harmonic._memo_faces <= 300 or len(harmonic._memo) == 1
    assert len(harmonic._memo) < len(disks)
    assert harmonic._memo_faces == sum(len(np.frombuffer(k[0], dtype=np.int64)) // 4 + 64 for k in harmonic._memo)
    assert combinatorial_map(disks[-1]) is first[-1]                  # the most recent is kept
    for Fp, got in zip(disks, first):                                   # a map let go is computed again: the same
        again = combinatorial_map(Fp.copy())
        assert again.uv.tobytes() == got.uv.tobytes() and again.uv_centres.tobytes() == got.uv_centres.tobytes()
    monkeypatch.setattr(harmonic, "_MEMO_FACES", len(disks[0]) - 1)   # a larger patch is not memoised
    assert combinatorial_map(disks[0]) is not combinatorial_map(disks[0])


def test_memoised_combinatorial_map_still_checks_its_reference():
    _, Fp, bnd = _local_disk(3, 12)
    with pytest.raises(ValueError):
        combinatorial_map(Fp, ref=True)
    inner = np.setdiff1d(np.arange(Fp.max() + 1), bnd)                 # 4 interior vertices
    assert len(inner) and len(Fp) <= harmonic._MEMO_FACES
    for _ in range(2):                                                  # an error is not memoised
        with pytest.raises(ValueError):
            combinatorial_map(Fp, ref=int(inner[0]))


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 3))
def test_patch_with_every_vertex_on_its_boundary_is_the_solvers_map(seed, m):
    from teemesh.geometry.laplacian import quad_centre_weights, quad_cotangent_laplacian, triangulate_quads
    from teemesh.geometry.solver import HarmonicSolver
    Vp, Fp, bnd = _local_disk(seed, m)
    S, s = quad_cotangent_laplacian(Vp, Fp)
    assert np.array_equal(quad_centre_weights(Vp, Fp).view(np.int64), s.view(np.int64))
    if len(bnd) != len(Vp):
        return                                      # an interior vertex (a 2 x 2 block of three faces cannot)
    buv = harmonic.circle_boundary(triangulate_quads(Vp, Fp)[0], bnd)
    x = HarmonicSolver(S, bnd, symmetric=True).solve(buv)       # the general code: nothing to solve
    want = np.vstack([x, np.einsum("fj,fjk->fk", s, x[Fp]) / s.sum(axis=1)[:, None]])
    got = parametrize_disk(Vp, Fp, bnd, weights="cotan")
    assert np.array_equal(np.vstack([got.uv, got.uv_centres]).view(np.int64), want.view(np.int64))
    assert np.array_equal(parametrize_patch(Vp, Fp, ref=int(bnd[0]), weights="cotan").uv, got.uv)

def _sliced_laplacian(F, n):
    """The uniform quad-edge Laplacian ``(n, n)`` CSR by SciPy's sums (the general code)."""
    a, b = F.ravel(), F[:, [1, 2, 3, 0]].ravel()
    key = np.unique(np.minimum(a, b) * n + np.maximum(a, b))
    W = coo_matrix((np.ones(len(key)), (key // n, key % n)), shape=(n, n)).tocsr()
    W = W + W.T
    deg = np.asarray(W.sum(axis=1)).ravel()
    return (coo_matrix((deg, (np.arange(n), np.arange(n))), shape=(n, n)) - W).tocsr()


def _smooth_by_slicing(V, F, boundary):
    """The interior smoothing with SciPy's sums and slices (the general code)."""
    n = len(V)
    L = _sliced_laplacian(F, n)
    Vs = np.array(V, dtype=np.float64)
    interior = np.setdiff1d(np.arange(n), boundary)
    if len(interior):
        rhs = -(L[interior][:, boundary] @ Vs[boundary])
        Vs[interior] = OrderedLU(L[interior][:, interior]).solve(rhs)
    return Vs


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(1, 60))
def test_smoothing_is_the_sliced_systems(seed, m):
    Vp, Fp, bnd = _local_disk(seed, m)
    assert np.array_equal(smooth_interior(Vp, Fp, bnd).view(np.int64), _smooth_by_slicing(Vp, Fp, bnd).view(np.int64))
    # its kept factorisation, with other positions on the same connectivity
    V2 = Vp + np.random.default_rng(seed).normal(scale=0.1, size=Vp.shape)
    assert np.array_equal(smooth_interior(V2, Fp, bnd).view(np.int64), _smooth_by_slicing(V2, Fp, bnd).view(np.int64))


def test_large_smoothing_is_the_sliced_system_to_rounding():
    """A 4,761-unknown patch with scattered ids: the renumbered factorisation solves the sliced
    system (factored by SuperLU in its own numbering, with COLAMD) to rounding."""
    k = 70                                                 # 69^2 = 4,761 interior vertices
    idx = np.random.default_rng(1).permutation((k + 1) ** 2).reshape(k + 1, k + 1)
    F = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], axis=-1).reshape(-1, 4)
    y, x = np.divmod(np.argsort(idx.ravel()), k + 1)
    rng = np.random.default_rng(0)
    V = np.stack([x, y, rng.normal(size=len(x))], axis=1).astype(np.float64)
    bnd = np.concatenate([idx[0, :-1], idx[:-1, -1], idx[-1, :0:-1], idx[:0:-1, 0]])
    got = smooth_interior(V, F, bnd)
    n = len(V)
    L = _sliced_laplacian(F, n)
    interior = np.setdiff1d(np.arange(n), bnd)
    want = V.copy()
    want[interior] = splu(L[interior][:, interior].tocsc(), permc_spec="COLAMD").solve(-(L[interior][:, bnd] @ V[bnd]))
    assert np.abs(got - want).max() <= 1e-12 * np.abs(V).max() and np.array_equal(got[bnd], V[bnd])
    # every interior vertex is the mean of its edge neighbours
    assert np.abs((L @ got)[interior]).max() < 1e-10


@settings(max_examples=30, deadline=None)
@given(seeds, st.integers(2, 40), st.booleans())
def test_ordered_lu_solves_in_the_original_numbering(seed, m, trans):
    """OrderedLU on a Laplacian-like M-matrix (grid structure, random weights, scattered ids,
    non-symmetric values) solves ``A x = b`` or ``A^T x = b`` to rounding, in the caller's numbering."""
    rng = np.random.default_rng(seed)
    n = m * m
    i = np.arange(n).reshape(m, m)
    e = np.concatenate([np.stack([i[:, :-1].ravel(), i[:, 1:].ravel()], 1), np.stack([i[:-1].ravel(), i[1:].ravel()], 1)])
    p = rng.permutation(n)
    r, c = p[e[:, 0]], p[e[:, 1]]
    w1, w2 = rng.uniform(0.1, 1.0, len(e)), rng.uniform(0.1, 1.0, len(e))
    off = coo_matrix((np.concatenate([-w1, -w2]), (np.concatenate([r, c]), np.concatenate([c, r]))), shape=(n, n)).tocsr()
    A = (off + coo_matrix((1.0 - np.asarray(off.sum(axis=1)).ravel(), (np.arange(n), np.arange(n))), shape=(n, n))).tocsc()
    b = rng.normal(size=(n, 2))
    x = OrderedLU(A).solve(b, trans="T" if trans else "N")
    assert np.allclose((A.T if trans else A) @ x, b, rtol=0, atol=1e-9)
    assert sorted(OrderedLU(A).q.tolist()) == list(range(n))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(0, N_IDS - 1) | st.sampled_from(range(0, N_IDS, 331)), min_size=3, max_size=12),
       st.booleans())
def test_repeated_id_test_is_check_loops(ids, close):
    def passes_check_loop(loop):
        try:
            polygon.check_loop(ids_to_points(loop))
        except SelectionError:
            return False
        return True

    ids = tuple(ids) + ((ids[0],) if close else ())
    assert encode._simple(ids) == passes_check_loop(ids)
    near = tuple(sorted({i % 65 + 65 * (i // 650) for i in ids}))        # neighbouring ids, often valid
    if len(near) >= 3:
        assert encode._simple(near) == passes_check_loop(near)



@settings(max_examples=30, deadline=None)
@given(seeds, st.integers(1, 30))
def test_remembered_disks_are_the_computed_ones(seed, k):
    """``patch_boundary`` answers a patch asked about again from the mesh's memo: the same arrays
    as computing it (fresh copies each time), errors computed again, and copies share it."""
    rng = np.random.default_rng(seed)
    mesh = grow(int(rng.integers(5, 40)), seed % 1000).mesh
    patches = [random_disk_patch(mesh, rng, max_faces=int(rng.integers(1, 12))) for _ in range(k)]
    for faces in patches + patches[::-1]:                # the second half: from the memo (up to its size)
        want = _disk_boundary(mesh, np.unique(faces))
        got = patch_boundary(mesh, rng.permutation(faces))
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        got[1][:] = -1                                  # the caller's copy: the memo is not touched
    again = patch_boundary(mesh.copy_with(mesh.V * 2.0), patches[-1])
    assert np.array_equal(again[1], _disk_boundary(mesh, np.unique(patches[-1]))[1])
    assert len(mesh.connectivity_memo()) <= 16
    whole = np.arange(mesh.n_faces)
    for _ in range(2):
        with pytest.raises(NotDiskError):
            patch_boundary(mesh, whole)



@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(0, 40), st.booleans())
def test_cross3_is_numpys_cross(seed, n, broadcast):
    from teemesh.vectors import cross3
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 3)) * 10.0 ** rng.integers(-8, 8, size=(n, 1))
    b = rng.normal(size=(1, 3) if broadcast else (n, 3))
    assert np.array_equal(cross3(a, b).view(np.int64), np.cross(a, b).view(np.int64))
    assert np.array_equal(cross3(a[:, None], b[None]).view(np.int64), np.cross(a[:, None], b[None]).view(np.int64))

def _walked_loop(mesh, k, pass_loop):
    """Loop ``k`` by the plain walk: from its lowest pass, to the opposite halfedge across each twin."""
    p0 = int(np.flatnonzero(pass_loop == k)[0])
    h0 = 4 * (p0 // 2) + p0 % 2
    hs, h = [h0], int(opposite_he(mesh.twin[h0]))
    while h != h0:
        hs.append(h)
        h = int(opposite_he(mesh.twin[h]))
    return np.array(hs)


@settings(max_examples=25, deadline=None)
@given(seeds, st.integers(1, 40), st.integers(0, 2))
def test_traced_loops_are_the_walks(seed, n, kind):
    from meshes import quad_pyramid
    mesh = (grow(n, seed % 1000).mesh if kind == 0 else catmull_clark(grow(max(1, n // 4), seed % 1000).mesh)
            if kind == 1 else QuadMesh(*quad_pyramid()))        # kind 2: a self-intersecting loop
    loops = face_loops(mesh)
    for k in range(len(loops)):
        lp, hs = loops.loop(k), _walked_loop(mesh, k, loops.pass_loop)
        assert np.array_equal(lp.halfedges, hs) and np.array_equal(lp.faces, hs // 4)
        tails, heads = mesh.F.ravel()[hs], mesh.F.ravel()[next_he(hs)]
        assert np.array_equal(lp.rail_a, np.roll(tails, 1)) and np.array_equal(lp.rail_b, np.roll(heads, 1))
    if kind == 2:
        assert len(loops.self_intersecting())


@given(st.lists(st.integers(-2**40, 2**40), max_size=80), st.sampled_from([np.int64, np.int32, np.uint8]),
       st.booleans())
def test_unique_ints_is_numpys_unique(values, dtype, square):
    from teemesh.arrays import unique_ints
    a = np.array(values, dtype=np.int64).astype(dtype)
    a = a[: len(a) // 4 * 4].reshape(-1, 4) if square else a          # flattened, as np.unique does
    got, want = unique_ints(a), np.unique(a)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    f = np.array([1.0, np.nan, 1.0, np.nan, -0.0, 0.0])                 # other dtypes: np.unique itself
    assert np.array_equal(unique_ints(f), np.unique(f), equal_nan=True)

@given(st.lists(st.integers(0, 99), max_size=50), st.integers(100, 5000))
def test_distinct_count_is_uniques(ids, n):
    ids = np.array(ids, dtype=np.int64)
    assert _distinct(ids, n) == len(np.unique(ids)) == _distinct(ids, 100)


@settings(max_examples=30, deadline=None)
@given(seeds, st.integers(1, 40), st.booleans())
def test_stitched_twins_are_the_full_builds(seed, n, subdivide):
    """Every loop of a grown mesh, either rail kept: the local stitch accepts exactly when the full
    build of the collapsed mesh succeeds (or declines, and the full build decides), with its twins."""
    mesh = grow(n, seed % 1000).mesh
    mesh = catmull_clark(mesh) if subdivide else mesh
    loops = face_loops(mesh)
    valid = taken = 0
    for k in range(len(loops)):
        lp = loops.loop(k)
        if len(np.unique(lp.faces)) != len(lp.faces) or len(lp.faces) == mesh.n_faces:
            continue
        for kept, gone, keep in ((lp.rail_a, lp.rail_b, "a"), (lp.rail_b, lp.rail_a, "b")):
            if (len(np.unique(kept)) != len(kept) or len(np.unique(gone)) != len(gone)
                    or np.intersect1d(kept, gone).size):
                continue
            vm, fm = collapse_maps(mesh.n_vertices, mesh.n_faces, lp, keep)
            alive = np.ones(mesh.n_vertices, dtype=bool)
            alive[gone] = False
            V, F = mesh.V[alive], vm[mesh.F[fm >= 0]]
            twin = _stitched_twin(mesh, lp, vm[kept], fm, F, len(V))
            try:
                full = QuadMesh(V, F).twin
            except InvalidMeshError:
                full = None
            assert twin is None or (full is not None and np.array_equal(twin, full))
            valid, taken = valid + (full is not None), taken + (twin is not None)
    assert taken > 0 or valid == 0                  # the local stitch is the usual path


@given(st.lists(st.lists(st.sampled_from([-2.0, -1.0, -1e-13, 0.0, 0.5, float("nan"), float("-inf")]),
                         min_size=1, max_size=6), min_size=1, max_size=6))
def test_first_best_per_row_is_argmax_per_row(rows):
    from teemesh.geometry.records import _first_best
    row = np.repeat(np.arange(len(rows)), [len(r) for r in rows])
    score = np.concatenate([np.array(r) for r in rows])
    got = _first_best(row, len(rows), score, -1e-12)
    start = np.searchsorted(row, np.arange(len(rows)))
    for k, r in enumerate(rows):
        r = np.array(r)
        ok = r >= -1e-12
        assert got[k] - start[k] == (int(np.argmax(ok)) if ok.any() else int(np.argmax(r)))

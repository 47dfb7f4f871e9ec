"""Laplacians, boundary cycles, circle boundary, harmonic maps and the patch parametrisation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix

from meshes import cube_arrays, torus
from teemesh.errors import InvalidMeshError
from teemesh.geometry.harmonic import (
    AREA_RTOL, PatchMap, area_threshold, circle_boundary, harmonic_map, parametrize_patch, signed_areas,
)
from teemesh.geometry.laplacian import (
    boundary_loop, cotangent_laplacian, mean_value_laplacian, quad_cotangent_laplacian, triangulate_quads,
    uniform_laplacian,
)
from teemesh.geometry.solver import HarmonicSolver, cholmod_available
from teemesh.mesh import catmull_clark, grow
from teemesh.mesh.shapes import random_disk_patch


# -- fixtures -------------------------------------------------------------------
def grid(k, l, sx=1.0, sy=1.0):
    """Flat ``k x l`` quad grid on ``[0, k sx] x [0, l sy]``, counter-clockwise seen from +z."""
    x, y = np.meshgrid(np.arange(k + 1) * sx, np.arange(l + 1) * sy, indexing="ij")
    V = np.stack([x, y, np.zeros_like(x)], axis=-1).reshape(-1, 3)
    i = (np.arange(k)[:, None] * (l + 1) + np.arange(l)[None, :]).ravel()
    return V, np.stack([i, i + l + 1, i + l + 2, i + 1], axis=1).astype(np.int64)


def bend(V, kind):
    """Bend a flat grid (around the origin's diagonal) onto a cylinder or a sphere cap."""
    V = V - V.mean(axis=0)
    s = np.abs(V[:, :2]).max() + 1e-300
    x, y = V[:, 0] / s, V[:, 1] / s
    if kind == "cylinder":                       # wrap x over 270 degrees
        a = 0.75 * np.pi * x
        return np.stack([np.sin(a), y, np.cos(a)], axis=1) * s
    if kind == "cap":                            # a deep cap: more than a hemisphere's worth of angle
        r = np.hypot(x, y)
        th = 1.2 * r
        scale = np.divide(np.sin(th), r, out=np.ones_like(r), where=r > 0)
        return np.stack([x * scale, y * scale, np.cos(th)], axis=1) * s
    return V


def rigid(seed):
    """A random rotation (det +1), translation and uniform scale."""
    rng = np.random.default_rng(seed)
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] *= -1
    return Q, rng.normal(size=3) * 10, float(rng.uniform(0.01, 100.0))


def assert_patch_map(pm: PatchMap, n, m):
    uv_all = pm.uv_all
    assert pm.uv.shape == (n, 2) and pm.uv_centres.shape == (m, 2)
    assert pm.triangles.shape == (4 * m, 3) and pm.triangles.dtype == np.int64
    assert pm.boundary.dtype == np.int64
    assert (signed_areas(uv_all, pm.triangles) > 0).all()
    assert np.allclose(np.linalg.norm(pm.uv[pm.boundary], axis=1), 1.0, atol=1e-14)
    assert np.array_equal(pm.uv[pm.boundary[0]], [1.0, 0.0])
    interior = np.setdiff1d(np.arange(n), pm.boundary)
    assert (np.linalg.norm(pm.uv[interior], axis=1) < 1.0).all() if len(interior) else True
    assert pm.weights in ("cotan", "mean_value", "uniform")


patch_params = st.tuples(st.integers(1, 5), st.integers(1, 5), st.sampled_from(["flat", "cylinder", "cap"]),
                         st.sampled_from([0.0, 0.05, 0.2]), st.integers(0, 2**31 - 1))


def patch_from(params):
    k, l, kind, jitter, seed = params
    rng = np.random.default_rng(seed)
    V, F = grid(k, l, 1.0, float(rng.uniform(0.3, 3.0)))
    V = bend(V, kind)
    V = V + jitter * rng.normal(size=V.shape) * min(1.0, 1.0 / max(k, l)) * np.abs(V).max()
    return V, F


# -- triangulation ------------------------------------------------------------
def test_triangulate_quads_layout():
    V = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [4, 0, 0], [4, 2, 0]], dtype=float)
    F = np.array([[0, 1, 2, 3], [1, 4, 5, 2]])
    Vt, T = triangulate_quads(V, F)
    assert Vt.dtype == np.float64 and T.dtype == np.int64
    assert Vt.shape == (8, 3) and T.shape == (8, 3)
    assert np.array_equal(Vt[:6], V) and np.array_equal(Vt[6:], [[1, 1, 0], [3, 1, 0]])
    assert T.tolist() == [[0, 1, 6], [1, 2, 6], [2, 3, 6], [3, 0, 6],
                          [1, 4, 7], [4, 5, 7], [5, 2, 7], [2, 1, 7]]
    assert (signed_areas(Vt[:, :2], T) > 0).all()


@pytest.mark.parametrize("V, F, kind", [
    (np.zeros((4, 2)), [[0, 1, 2, 3]], "bad_array"),
    (np.zeros((4, 3)), [[0, 1, 2, 4]], "bad_index"),
    (np.zeros((4, 3)), [[0, 1, 2]], "bad_array"),
    (np.zeros((4, 3)), np.zeros((0, 4), dtype=int), "bad_array"),
    (np.full((4, 3), np.nan), [[0, 1, 2, 3]], "bad_array"),
    (np.zeros((4, 3)), [[0.0, 1, 2, 3]], "bad_array"),
])
def test_triangulate_quads_rejects(V, F, kind):
    with pytest.raises(InvalidMeshError) as e:
        triangulate_quads(V, F)
    assert e.value.kind == kind


# -- Laplacians: hand-computed truths ---------------------------------------------
RIGHT = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)


def test_cotan_right_isoceles():
    L = cotangent_laplacian(RIGHT, [[0, 1, 2]])
    assert isinstance(L, csr_matrix) and L.dtype == np.float64 and L.has_canonical_format
    # cot 90 = 0 on the hypotenuse, cot 45 = 1 on the legs
    assert np.allclose(L.toarray(), [[1, -0.5, -0.5], [-0.5, 0.5, 0], [-0.5, 0, 0.5]], atol=1e-15)


def test_cotan_centre_split_square():
    # four right isoceles triangles with the right angle at the centre:
    # corner-corner edges weigh cot 90 = 0, corner-centre edges (cot 45 + cot 45) / 2 = 1
    Vt, T = triangulate_quads([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    expected = np.zeros((5, 5))
    expected[:4, 4] = expected[4, :4] = -1
    expected[np.arange(4), np.arange(4)] = 1
    expected[4, 4] = 4
    assert np.allclose(cotangent_laplacian(Vt, T).toarray(), expected, atol=1e-15)


def test_cotan_regular_grid_is_five_point_stencil():
    # 3x3 vertices, each unit square cut along its (0,0)-(1,1) diagonal
    V = np.array([[x, y, 0] for x in range(3) for y in range(3)], dtype=float)
    idx = lambda x, y: 3 * x + y
    T = []
    for x in range(2):
        for y in range(2):
            T += [[idx(x, y), idx(x + 1, y), idx(x + 1, y + 1)], [idx(x, y), idx(x + 1, y + 1), idx(x, y + 1)]]
    row = cotangent_laplacian(V, T).toarray()[idx(1, 1)]
    expected = np.zeros(9)
    expected[idx(1, 1)] = 4
    expected[[idx(0, 1), idx(2, 1), idx(1, 0), idx(1, 2)]] = -1
    assert np.allclose(row, expected, atol=1e-15)


def test_mean_value_right_isoceles():
    L = mean_value_laplacian(RIGHT, [[0, 1, 2]]).toarray()
    t = np.tan(np.pi / 8)                      # half of 45 degrees
    expected = np.array([[2, -1, -1],          # tan(45) / 1 twice at the right angle
                         [-t, t + t / np.sqrt(2), -t / np.sqrt(2)],
                         [-t, -t / np.sqrt(2), t + t / np.sqrt(2)]])
    assert np.allclose(L, expected, atol=1e-15)


def test_uniform_laplacian_values():
    Vt, T = triangulate_quads(np.zeros((4, 3)), [[0, 1, 2, 3]])
    L = uniform_laplacian(T, 5).toarray()
    expected = -np.array([[0, 1, 0, 1, 1], [1, 0, 1, 0, 1], [0, 1, 0, 1, 1], [1, 0, 1, 0, 1], [1, 1, 1, 1, 0]], float)
    expected[np.arange(5), np.arange(5)] = [3, 3, 3, 3, 4]
    assert np.array_equal(L, expected)
    assert np.array_equal(uniform_laplacian(T, 7).toarray()[5:], np.zeros((2, 7)))   # unused ids: empty rows


def stiffness_dense(V, T):
    """``G^T M G``: per-triangle hat-function gradients (in the triangle's plane) times area."""
    K = np.zeros((len(V), len(V)))
    for tri in T:
        X = V[tri]
        e = np.array([X[2] - X[1], X[0] - X[2], X[1] - X[0]])
        nrm = np.cross(e[1], e[2])
        dbl = np.linalg.norm(nrm)
        grads = np.cross(nrm / dbl, e) / dbl                 # grad phi_k = n x e_k / (2A)
        K[np.ix_(tri, tri)] += 0.5 * dbl * grads @ grads.T
    return K


@settings(max_examples=25)
@given(patch_params)
def test_cotan_laplacian_properties(params):
    V, F = patch_from(params)
    Vt, T = triangulate_quads(V, F)
    L = cotangent_laplacian(Vt, T)
    D = L.toarray()
    scale = np.abs(D).max()
    assert np.array_equal(D, D.T)                                      # bit for bit
    assert np.abs(D.sum(axis=1)).max() <= 1e-12 * scale
    assert np.linalg.eigvalsh(D).min() >= -1e-12 * scale
    assert np.allclose(D, stiffness_dense(Vt, T), atol=1e-10 * scale, rtol=0)
    Q, t, s = rigid(params[-1])
    D2 = cotangent_laplacian(s * Vt @ Q.T + t, T).toarray()
    assert np.allclose(D2, D, atol=1e-9 * scale, rtol=0)              # rigid motion and scale invariant


@settings(max_examples=25)
@given(patch_params)
def test_quad_cotangent_laplacian_is_the_schur_complement(params):
    V, F = patch_from(params)
    n, m = len(V), len(F)
    Vt, T = triangulate_quads(V, F)
    D = cotangent_laplacian(Vt, T).toarray()
    S, s = quad_cotangent_laplacian(V, F)
    assert s.shape == (m, 4) and s.dtype == np.float64
    scale = np.abs(D).max()
    assert np.allclose(s, -D[F, n + np.arange(m)[:, None]], atol=1e-12 * scale, rtol=0)
    expected = D[:n, :n] - D[:n, n:] @ np.diag(1 / np.diag(D)[n:]) @ D[n:, :n]
    S = S.toarray()
    assert np.array_equal(S, S.T) and np.abs(S.sum(axis=1)).max() <= 1e-12 * scale
    assert np.allclose(S, expected, atol=1e-12 * scale, rtol=0)


@settings(max_examples=25)
@given(patch_params)
def test_mean_value_and_uniform_properties(params):
    V, F = patch_from(params)
    Vt, T = triangulate_quads(V, F)
    M = mean_value_laplacian(Vt, T).toarray()
    off = M - np.diag(np.diag(M))
    assert (off <= 0).all() and np.abs(M.sum(axis=1)).max() <= 1e-12 * np.abs(M).max()
    assert np.array_equal(off != 0, (off != 0).T)                       # same pattern as the edge graph
    Q, t, s = rigid(params[-1])
    M2 = mean_value_laplacian(s * Vt @ Q.T + t, T).toarray()
    assert np.allclose(M2 * s, M, atol=1e-9 * np.abs(M).max(), rtol=0)  # scales as 1 / s
    U = uniform_laplacian(T, len(Vt)).toarray()
    assert np.array_equal(U, U.T) and np.array_equal(U != 0, M != 0) and (U.sum(axis=1) == 0).all()
    assert np.linalg.eigvalsh(U).min() >= -1e-12


@settings(max_examples=20)
@given(st.integers(1, 5), st.integers(1, 5), st.integers(0, 2**31 - 1))
def test_mean_value_has_linear_precision_in_the_plane(k, l, seed):
    rng = np.random.default_rng(seed)
    V, F = grid(k, l)
    V[:, :2] += rng.uniform(-0.2, 0.2, size=(len(V), 2))
    Vt, T = triangulate_quads(V, F)
    M = mean_value_laplacian(Vt, T)
    b = boundary_loop(T, len(Vt))
    interior = np.setdiff1d(np.arange(len(Vt)), b)
    assert np.abs((M @ Vt)[interior]).max() < 1e-12                 # each vertex is the MVC mean of its ring


# -- boundary cycle ---------------------------------------------------------------
def test_boundary_loop_small():
    assert boundary_loop([[0, 1, 2]], 3).tolist() == [0, 1, 2]
    assert boundary_loop([[2, 1, 0]], 3).tolist() == [0, 2, 1]
    Vt, T = triangulate_quads(*grid(2, 2))
    b = boundary_loop(T, len(Vt))
    assert b.dtype == np.int64 and b.tolist() == [0, 3, 6, 7, 8, 5, 2, 1]
    P = Vt[b, :2]
    assert 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]) == pytest.approx(4.0)


def test_boundary_loop_starts_at_lowest_id():
    V, F = grid(3, 2)
    perm = np.random.default_rng(3).permutation(len(V))
    Vt, T = triangulate_quads(V[np.argsort(perm)], perm[F])
    b = boundary_loop(T, len(Vt))
    assert b[0] == b.min() and len(b) == 10
    P = Vt[b, :2]
    assert np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]) > 0   # counter-clockwise


@pytest.mark.parametrize("T, n, kind", [
    ([[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]], 4, "not_disk"),            # closed tetrahedron
    ([[0, 1, 2], [3, 4, 5]], 6, "not_disk"),                                   # two boundary cycles
    ([[0, 1, 2], [0, 3, 4]], 5, "not_disk"),                                   # pinched at vertex 0
    ([[0, 1, 2], [0, 1, 3]], 4, "inconsistent_orientation"),
    ([[0, 1, 5]], 3, "bad_index"),
])
def test_boundary_loop_rejects(T, n, kind):
    with pytest.raises(InvalidMeshError) as e:
        boundary_loop(T, n)
    assert e.value.kind == kind


def test_boundary_loop_counts_cycles():
    V, F = grid(3, 3)
    F = np.delete(F, 4, axis=0)                                                 # annulus
    Vt, T = triangulate_quads(V, F)
    with pytest.raises(InvalidMeshError, match="2 boundary cycles") as e:
        boundary_loop(T, len(Vt))
    assert e.value.where == {"cycles": 2}


# -- circle boundary ----------------------------------------------------------------
def test_circle_boundary_arc_length():
    V = np.array([[0, 0, 0], [3, 0, 0], [3, 1, 0], [0, 1, 0]], dtype=float)     # perimeter 8
    uv = circle_boundary(V, [0, 1, 2, 3])
    angles = np.array([0, 3, 4, 7]) * 2 * np.pi / 8
    assert np.allclose(uv, np.stack([np.cos(angles), np.sin(angles)], 1), atol=1e-15)
    assert np.array_equal(uv[0], [1.0, 0.0])
    # ref = 2: rows still follow the input order, arc length measured from vertex 2
    uv2 = circle_boundary(V, [0, 1, 2, 3], ref=2)
    angles2 = np.array([4, 7, 0, 3]) * 2 * np.pi / 8
    assert np.array_equal(uv2[2], [1.0, 0.0])
    assert np.allclose(uv2, np.stack([np.cos(angles2), np.sin(angles2)], 1), atol=1e-15)


@settings(max_examples=30)
@given(st.integers(3, 40), st.integers(0, 2**31 - 1))
def test_circle_boundary_properties(b, seed):
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(b + 3, 3))
    cyc = rng.permutation(b + 3)[:b]
    ref = int(cyc[rng.integers(b)])
    uv = circle_boundary(V, cyc, ref=ref)
    assert uv.shape == (b, 2) and np.allclose(np.linalg.norm(uv, axis=1), 1.0, atol=1e-15)
    r = int(np.flatnonzero(cyc == ref)[0])
    assert np.array_equal(uv[r], [1.0, 0.0])
    rolled = np.roll(uv, -r, axis=0)
    theta = np.unwrap(np.arctan2(rolled[:, 1], rolled[:, 0]))
    steps = np.diff(np.r_[theta, 2 * np.pi])
    assert (steps > 0).all()                                                       # counter-clockwise
    seg = np.linalg.norm(np.roll(V[cyc], -r - 1, axis=0) - np.roll(V[cyc], -r, axis=0), axis=1)
    assert np.allclose(steps, 2 * np.pi * seg / seg.sum(), atol=1e-12)             # arc-length spacing
    assert area_threshold(uv[np.roll(np.arange(b), -r)], 10) > 0                   # positive polygon area


def test_circle_boundary_errors():
    V = np.eye(4, 3)
    with pytest.raises(ValueError, match="not on the boundary"):
        circle_boundary(V, [0, 1, 2], ref=3)
    with pytest.raises(ValueError):
        circle_boundary(V, [0, 1], ref=None)
    with pytest.raises(ValueError):
        circle_boundary(V, [0, 1, 1])
    with pytest.raises(InvalidMeshError) as e:
        circle_boundary(np.zeros((3, 3)), [0, 1, 2])
    assert e.value.kind == "degenerate_face"


def test_area_threshold_is_relative_to_the_polygon():
    square = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=float)             # area 2
    assert area_threshold(square, 8) == pytest.approx(AREA_RTOL * 2 / 8, rel=1e-15)


# -- harmonic maps --------------------------------------------------------------------
@settings(max_examples=25)
@given(st.integers(1, 6), st.integers(1, 6), st.floats(0.0, 0.3), st.integers(0, 2**31 - 1))
def test_cotan_map_reproduces_affine_functions(k, l, jitter, seed):
    rng = np.random.default_rng(seed)
    V, F = grid(k, l)
    V[:, :2] += rng.uniform(-jitter, jitter, size=(len(V), 2))
    Vt, T = triangulate_quads(V, F)
    b = boundary_loop(T, len(Vt))
    A, c = rng.normal(size=(2, 3)), rng.normal(size=2)
    A[:, 2] = rng.normal(size=2)                     # z = 0: any third column
    f = Vt @ A.T + c
    for eliminate in (None, np.arange(len(V), len(Vt))):
        uv = harmonic_map(Vt, T, b, f[b], eliminate=eliminate, solver="splu")
        assert np.abs(uv - f).max() < 1e-10
        assert np.array_equal(uv[b], f[b])


def test_harmonic_solver_reuses_its_factorisation():
    Vt, T = triangulate_quads(*grid(4, 3))
    b = boundary_loop(T, len(Vt))
    rng = np.random.default_rng(0)
    hs = HarmonicSolver(cotangent_laplacian(Vt, T), b, solver="splu")
    assert hs.backend == "splu" and hs.symmetric and len(hs.interior) == len(Vt) - len(b)
    X = rng.normal(size=(len(b), 2))
    uv = hs.solve(X)
    assert np.array_equal(hs.solve(X[:, 0]), uv[:, 0])                # 1-D values, same bits
    assert np.allclose(uv, harmonic_map(Vt, T, b, X, solver="splu"), atol=1e-13)
    three = hs.solve(np.c_[X, X[:, :1]])
    assert three.shape == (len(Vt), 3) and np.allclose(three[:, 2], uv[:, 0], atol=1e-13)


@pytest.mark.parametrize("weights", ["cotan", "mean_value", "uniform"])
def test_condensed_solve_equals_full_solve(weights):
    V, F = patch_from((6, 5, "cap", 0.2, 21))
    Vt, T = triangulate_quads(V, F)
    b = boundary_loop(T, len(Vt))
    bc = circle_boundary(Vt, b)
    full = harmonic_map(Vt, T, b, bc, weights=weights, solver="splu")
    condensed = harmonic_map(Vt, T, b, bc, weights=weights, solver="splu", eliminate=np.arange(len(V), len(Vt)))
    assert np.abs(full - condensed).max() < 1e-12
    pm = parametrize_patch(V, F, weights=weights, solver="splu")
    assert pm.weights == weights and np.abs(pm.uv_all - full).max() < 1e-12


def test_symmetry_is_detected():
    Vt, T = triangulate_quads(*grid(3, 2))
    b = boundary_loop(T, len(Vt))
    assert HarmonicSolver(cotangent_laplacian(Vt, T), b, solver="splu").symmetric
    assert HarmonicSolver(uniform_laplacian(T, len(Vt)), b, solver="splu").symmetric
    assert not HarmonicSolver(mean_value_laplacian(Vt, T), b, solver="splu").symmetric


def test_without_cholmod(monkeypatch):
    import teemesh.geometry.solver as solver
    monkeypatch.setattr(solver, "_cholmod", lambda: None)
    assert not solver.cholmod_available()
    V, F = grid(3, 3)
    Vt, T = triangulate_quads(V, F)
    b = boundary_loop(T, len(Vt))
    assert HarmonicSolver(cotangent_laplacian(Vt, T), b).backend == "splu"          # auto
    with pytest.raises(ImportError):
        HarmonicSolver(cotangent_laplacian(Vt, T), b, solver="cholmod")
    assert parametrize_patch(V, F).weights == "cotan"


def test_harmonic_solver_argument_errors():
    Vt, T = triangulate_quads(*grid(2, 2))
    L = cotangent_laplacian(Vt, T)
    b = boundary_loop(T, len(Vt))
    with pytest.raises(ValueError):
        HarmonicSolver(L.toarray(), b)
    with pytest.raises(ValueError):
        HarmonicSolver(L, [])
    with pytest.raises(ValueError):
        HarmonicSolver(L, b, solver="magic")
    with pytest.raises(ValueError, match="independent"):
        HarmonicSolver(L, b, eliminate=[4, 9])                                # 4 and centre 9 are adjacent
    with pytest.raises(ValueError, match="interior"):
        HarmonicSolver(L, b, eliminate=[0])
    with pytest.raises(ValueError):
        HarmonicSolver(L, b).solve(np.zeros((3, 2)))
    with pytest.raises(ValueError):
        HarmonicSolver(L, b).solve(np.full((len(b), 2), np.nan))
    with pytest.raises(ValueError):
        harmonic_map(Vt, T, b, np.zeros((len(b), 2)), weights="tutte")


def test_harmonic_map_disconnected_component():
    Vt, T = triangulate_quads(*grid(2, 2))
    b = boundary_loop(T, len(Vt))
    n = len(Vt)
    tet = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]]) + n           # closed: no boundary
    V2 = np.vstack([Vt, np.eye(4, 3) + 5])
    with pytest.raises(InvalidMeshError) as e:
        harmonic_map(V2, np.vstack([T, tet]), b, np.zeros((len(b), 2)), weights="uniform")
    assert e.value.kind == "disconnected"


# -- patch parametrisation ---------------------------------------------------------------
@settings(max_examples=60)
@given(patch_params)
def test_parametrize_patch_properties(params):
    V, F = patch_from(params)
    pm = parametrize_patch(V, F)
    assert_patch_map(pm, len(V), len(F))
    assert pm.boundary[0] == pm.boundary.min()                                     # default ref
    Vt, T = triangulate_quads(V, F)
    assert np.array_equal(pm.triangles, T)
    assert np.array_equal(np.sort(pm.boundary), np.sort(boundary_loop(T, len(Vt))))
    Q, t, s = rigid(params[-1])
    pm2 = parametrize_patch(s * V @ Q.T + t, F)
    assert pm2.weights == pm.weights and np.array_equal(pm2.boundary, pm.boundary)
    assert np.abs(pm2.uv - pm.uv).max() < 1e-9 and np.abs(pm2.uv_centres - pm.uv_centres).max() < 1e-9


@settings(max_examples=40)
@given(st.integers(0, 2**31 - 1), st.integers(2, 12))
def test_parametrize_patches_of_grown_meshes(seed, n_extrusions):
    mesh = catmull_clark(grow(n_extrusions, seed).mesh, 1)
    faces = random_disk_patch(mesh, np.random.default_rng(seed), max_faces=40)
    ids, local = np.unique(mesh.F[faces], return_inverse=True)
    V, F = mesh.V[ids], local.reshape(-1, 4)
    edge_len = np.linalg.norm(V[F] - V[np.roll(F, -1, axis=1)], axis=2)
    try:
        pm = parametrize_patch(V, F)
    except InvalidMeshError as e:
        # grown meshes can hold coincident vertices; a zero-length boundary edge
        # has no arc-length position on the circle
        assert e.kind == "degenerate_face" and "zero length" in e.detail and edge_len.min() == 0
        return
    assert_patch_map(pm, len(V), len(F))


def test_parametrize_patch_ref_rule():
    V, F = grid(3, 2)
    pm = parametrize_patch(bend(V, "cap"), F, ref=9)
    assert pm.boundary[0] == 9 and np.array_equal(pm.uv[9], [1.0, 0.0])
    default = parametrize_patch(bend(V, "cap"), F)
    assert default.boundary[0] == 0
    assert np.array_equal(np.roll(default.boundary, -int(np.flatnonzero(default.boundary == 9)[0])), pm.boundary)
    # the same map turned: uv(ref=9) is uv(default) rotated by minus the angle of vertex 9
    a = np.arctan2(default.uv[9, 1], default.uv[9, 0])
    R = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    assert np.abs(default.uv @ R.T - pm.uv).max() < 1e-12
    with pytest.raises(ValueError, match="not on the patch boundary"):
        parametrize_patch(V, F, ref=4)                                             # interior vertex
    with pytest.raises(ValueError):
        parametrize_patch(V, F, ref=1.5)


def test_parametrize_patch_single_quad():
    pm = parametrize_patch([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    assert pm.weights == "cotan"
    assert np.allclose(pm.uv, [[1, 0], [0, 1], [-1, 0], [0, -1]], atol=1e-15)
    assert np.allclose(pm.uv_centres, [[0, 0]], atol=1e-15)
    assert not pm.uv.flags.writeable and not pm.triangles.flags.writeable


def test_cotan_flip_falls_back_to_mean_value():
    # a 3x3 grid whose middle interior vertex is a tall spike leaning towards a
    # corner: a strongly non-convex 3D patch whose long, obtuse triangles give
    # negative cotangent weights, and the cotan map folds over
    V, F = grid(3, 3)
    V[5] += [0.9, 0.9, 20.0]
    Vt, T = triangulate_quads(V, F)
    L = cotangent_laplacian(Vt, T)
    assert (L.data[L.indices != np.repeat(np.arange(len(Vt)), np.diff(L.indptr))] > 0).any()   # negative weights
    b = boundary_loop(T, len(Vt))
    bc = circle_boundary(Vt, b)
    assert signed_areas(harmonic_map(Vt, T, b, bc), T).min() < -1e-3
    uv = harmonic_map(Vt, T, b, bc, weights="mean_value")
    assert (signed_areas(uv, T) > area_threshold(bc, len(T))).all()
    pm = parametrize_patch(V, F)
    assert pm.weights == "mean_value"
    assert_patch_map(pm, len(V), len(F))
    assert np.abs(pm.uv_all - uv).max() < 1e-13                  # condensed and full solves agree
    forced = parametrize_patch(V, F, weights="cotan")
    assert forced.weights == "cotan" and signed_areas(forced.uv_all, forced.triangles).min() < 0


def test_degenerate_patch_falls_back_to_uniform():
    # the four interior vertices of a 3x3 grid collapsed to one point: zero-area
    # triangles and zero-length edges break cotan and mean-value weights alike
    V, F = grid(3, 3)
    V[[5, 6, 9, 10]] = [1.5, 1.5, 0]
    pm = parametrize_patch(V, F)
    assert pm.weights == "uniform"
    assert_patch_map(pm, len(V), len(F))
    with pytest.raises(InvalidMeshError) as e:
        parametrize_patch(V, F, weights="cotan")
    assert e.value.kind == "degenerate_face"


def test_flat_quad_is_degenerate_in_any_pose():
    # the middle quad of a 3x1 strip has its four corners on one line (no two
    # coincide): exactly degenerate as given, a 1e-16 sliver once rotated; the
    # relative degeneracy test treats both alike, so the rule picks the same weights
    V, F = grid(3, 1)
    V[[3, 5]] = [[1.3, 0, 0], [1.7, 0, 0]]           # the middle quad's upper corners, on the bottom line
    assert F[1].tolist() == [2, 4, 5, 3]
    pm = parametrize_patch(V, F)
    assert pm.weights == "uniform"
    assert_patch_map(pm, len(V), len(F))
    for seed in range(5):
        Q, t, s = rigid(seed)
        moved = parametrize_patch(s * V @ Q.T + t, F)
        assert moved.weights == "uniform" and np.abs(moved.uv_all - pm.uv_all).max() < 1e-9


def test_degenerate_triangles_get_no_weight():
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 1e-13], [0, 1, 0]], dtype=float)
    L = cotangent_laplacian(V, [[0, 1, 2], [0, 1, 3]])                 # [0, 1, 2]: height / length 5e-14
    assert np.array_equal(L.toarray(), cotangent_laplacian(V, [[0, 1, 3]]).toarray())
    M = mean_value_laplacian(V, [[0, 1, 2], [0, 1, 3]])
    assert np.array_equal(M.toarray(), mean_value_laplacian(V, [[0, 1, 3]]).toarray())
    assert np.isfinite(cotangent_laplacian(np.zeros((3, 3)), [[0, 1, 2]]).toarray()).all()


def test_parametrize_patch_is_deterministic():
    V, F = patch_from((4, 3, "cap", 0.2, 11))
    a, b = parametrize_patch(V, F), parametrize_patch(V.copy(), F.copy())
    assert np.array_equal(a.uv, b.uv) and np.array_equal(a.uv_centres, b.uv_centres) and a.weights == b.weights


@pytest.mark.parametrize("make, kind", [
    (lambda: cube_arrays(), "not_disk"),                                              # closed
    (lambda: (grid(3, 3)[0], np.delete(grid(3, 3)[1], 4, axis=0)), "not_disk"),       # annulus
    (lambda: (np.vstack([grid(1, 1)[0], grid(1, 1)[0] + 5]), np.vstack([grid(1, 1)[1], grid(1, 1)[1] + 4])),
     "disconnected"),
    (lambda: (torus()[0], torus()[1][1:]), "not_disk"),                                # one hole in a torus
    (lambda: (grid(2, 1)[0], np.vstack([grid(2, 1)[1][0], grid(2, 1)[1][1][::-1]])), "inconsistent_orientation"),
    (lambda: (np.eye(7, 3) * np.arange(1, 8)[:, None], [[0, 1, 2, 3], [0, 4, 5, 6]]), "non_manifold_vertex"),
    (lambda: (np.zeros((4, 3)), [[0, 1, 2, -1]]), "not_quad"),
    (lambda: (np.full((4, 3), np.inf), [[0, 1, 2, 3]]), "bad_array"),
    (lambda: (np.zeros((5, 3)), [[0, 1, 2, 3]]), "isolated_vertex"),
])
def test_parametrize_patch_rejects(make, kind):
    V, F = make()
    with pytest.raises(InvalidMeshError) as e:
        parametrize_patch(V, F)
    assert e.value.kind == kind


def test_parametrize_patch_argument_errors():
    V, F = grid(1, 1)
    with pytest.raises(ValueError):
        parametrize_patch(V, F, weights="harmonic")
    with pytest.raises(ValueError):
        parametrize_patch(V, F, solver="umfpack")


# -- peers ---------------------------------------------------------------------------------
def test_matches_libigl_harmonic():
    igl = pytest.importorskip("igl")
    V, F = patch_from((12, 9, "cap", 0.05, 5))
    pm = parametrize_patch(V, F, weights="cotan", solver="splu")
    Vt, T = triangulate_quads(V, F)
    bc = pm.uv_all[pm.boundary]
    W = igl.harmonic(Vt, T, pm.boundary, bc, 1)
    assert np.abs(W - pm.uv_all).max() < 1e-8


def test_cholmod_matches_splu():
    if not cholmod_available():
        pytest.skip("scikit-sparse (CHOLMOD) is not installed")
    V, F = patch_from((15, 11, "cylinder", 0.05, 9))
    a = parametrize_patch(V, F, solver="splu")
    c = parametrize_patch(V, F, solver="cholmod")
    assert a.weights == c.weights == "cotan"
    assert np.abs(a.uv_all - c.uv_all).max() < 1e-10
    Vt, T = triangulate_quads(V, F)
    hs = HarmonicSolver(cotangent_laplacian(Vt, T), a.boundary, solver="cholmod")
    assert hs.backend == "cholmod"
    assert np.abs(hs.solve(a.uv[a.boundary]) - a.uv_all).max() < 1e-10
    # mean-value systems are not symmetric: always SuperLU
    hm = HarmonicSolver(mean_value_laplacian(Vt, T), a.boundary, solver="cholmod")
    assert hm.backend == "splu" and not hm.symmetric

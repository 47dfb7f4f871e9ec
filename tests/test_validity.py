"""Geometric validity (teemesh.geometry.validity): known-valid meshes pass, hand-made faults are
caught, the vectorised count equals an all-pairs separating-axis reference."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.datasets import generate_dataset
from teemesh.errors import InvalidMeshError
from teemesh.geometry import geometric_check
from teemesh.geometry.validity import quad_triangles, triangle_pairs
from teemesh.mesh import catmull_clark
from teemesh.mesh.io import read_mesh
from teemesh.mesh.shapes import cube, grid_box, grow

from meshes import cube_arrays, grid_cube


def rigid(V, seed):
    """``V`` rotated, scaled and moved at random (a proper rotation from a QR factorisation)."""
    rng = np.random.default_rng(seed)
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    scale = 10.0 ** rng.uniform(-3, 3)
    return scale * (V @ Q.T + rng.uniform(-10, 10, 3))        # moved by at most 10 sizes: no digits lost


def sat_intersect(A, B, eps=1e-12):
    """Separating-axis reference for two triangles ``(3, 3)``: they intersect unless an axis
    (the normals, the edge cross products, the in-plane edge normals) separates them by a gap."""
    ea = [A[(i + 1) % 3] - A[i] for i in range(3)]
    eb = [B[(i + 1) % 3] - B[i] for i in range(3)]
    na, nb = np.cross(ea[0], ea[1]), np.cross(eb[0], eb[1])
    axes = [na, nb] + [np.cross(u, v) for u in ea for v in eb] + [np.cross(na, u) for u in ea] \
        + [np.cross(nb, v) for v in eb]
    for ax in axes:
        if np.linalg.norm(ax) < 1e-12:
            continue
        pa, pb = A @ ax / np.linalg.norm(ax), B @ ax / np.linalg.norm(ax)
        if pa.max() < pb.min() - eps or pb.max() < pa.min() - eps:
            return False
    return True


def brute_force_intersections(V, F) -> int:
    """Pairs of faces sharing no vertex with an intersecting pair of triangles, over all pairs."""
    X = (V - V.mean(0)) / (2 * np.sqrt(((V - V.mean(0)) ** 2).sum(1).mean()))
    tris = [(X[[a, b, c]], X[[a, c, d]]) for a, b, c, d in F]
    return sum(any(sat_intersect(s, t) for s in tris[i] for t in tris[j])
               for i in range(len(F)) for j in range(i + 1, len(F)) if not set(F[i]) & set(F[j]))


def test_unit_cube():
    V, F = cube_arrays()
    res = geometric_check(V, F)
    assert res == {"ok": True, "self_intersections": 0, "inverted": 0, "inside_out": False, "degenerate": 0,
                   "volume": pytest.approx(3 ** -1.5), "intersecting_faces": [], "inverted_faces": [],
                   "degenerate_faces": []}


def valid_mesh(kind, n, seed):
    """Meshes whose geometry is known valid: grid boxes, subdivided cubes, one random extrusion."""
    rng = np.random.default_rng(seed)
    if kind == 0:
        return grid_box(n, tuple(rng.uniform(0.2, 3.0, 3)))
    if kind == 1:
        return catmull_clark(cube(), min(n, 3))
    return catmull_clark(grow(1, seed).mesh, n % 2)


@settings(max_examples=25)
@given(st.integers(0, 2), st.integers(1, 4), st.integers(0, 10_000))
def test_valid_meshes_stay_ok_under_rigid_motion_and_scale(kind, n, seed):
    mesh = valid_mesh(kind, n, seed)
    res = geometric_check(mesh.V, mesh.F)
    assert res["ok"], res
    moved = geometric_check(rigid(mesh.V, seed), mesh.F)
    assert moved.pop("volume") == pytest.approx(res.pop("volume"))
    assert moved == res


@settings(max_examples=15)
@given(st.integers(0, 10_000), st.floats(0.05, 0.4))
def test_count_equals_the_all_pairs_reference(seed, amplitude):
    mesh = grid_box(2)
    V = mesh.V + np.random.default_rng(seed).normal(0.0, amplitude, mesh.V.shape)
    res = geometric_check(V, mesh.F)
    assert res["self_intersections"] == brute_force_intersections(V, mesh.F)
    assert geometric_check(rigid(V, seed), mesh.F)["self_intersections"] == res["self_intersections"]


@pytest.mark.parametrize("small", [1.0, 0.01])
def test_broad_phase_finds_every_overlapping_box(small):
    """The grid's candidate pairs are exactly the overlapping boxes, also with triangles of very different sizes."""
    fine = catmull_clark(grow(3, 7).mesh, 2)
    big = grid_box(1)
    V = np.vstack([fine.V * small, big.V * 3 - 1]) + np.random.default_rng(0).normal(0, 1e-3, (len(fine.V) + 8, 3))
    F = np.vstack([fine.F, big.F + len(fine.V)])
    T = quad_triangles(F)
    P = V[T]
    lo, hi = P.min(axis=1), P.max(axis=1)
    overlap = ((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None])).all(axis=2)
    i, j = np.nonzero(np.triu(overlap, 1))
    assert np.array_equal(triangle_pairs(V, T), np.stack([i, j], axis=1))
    block = np.repeat(np.arange(len(F)), 2)
    assert np.array_equal(triangle_pairs(V, T, block), np.stack([i, j], axis=1)[block[i] != block[j]])


def test_the_reference_sees_intersections():
    counts = [brute_force_intersections(grid_box(2).V + np.random.default_rng(s).normal(0, 0.25, (26, 3)),
                                        grid_box(2).F) for s in range(4)]
    assert sum(counts) > 0


def test_vertex_pushed_through_the_opposite_side():
    V, F = grid_cube(3)
    v = int(np.flatnonzero(np.all(np.isclose(V, [1 / 3, 1 / 3, 1]), axis=1))[0])
    V[v] = [1 / 3, 1 / 3, -0.5]
    res = geometric_check(V, F)
    bottom = np.flatnonzero(np.isclose(V[F][:, :, 2], 0).all(axis=1))
    assert not res["ok"] and res["self_intersections"] >= 1
    assert set(res["intersecting_faces"]) & set(bottom.tolist())


def test_two_interpenetrating_parts():
    V, F = cube_arrays()
    res = geometric_check(np.vstack([V, V + 0.5]), np.vstack([F, F + 8]))
    assert not res["ok"] and res["self_intersections"] >= 2 and res["volume"] > 0
    apart = geometric_check(np.vstack([V, V + 1.5]), np.vstack([F, F + 8]))
    assert apart["ok"]


def test_collapsed_face():
    V, F = grid_cube(3)
    f = 4                                                  # a middle face of a side
    V[F[f]] = V[F[f]].mean(axis=0)
    res = geometric_check(V, F)
    assert not res["ok"] and res["degenerate"] == 1 and res["degenerate_faces"] == [f]


def test_folded_quad():
    V, F = grid_cube(3)
    f = 4
    a, b, c, d = F[f]
    n = np.cross(V[c] - V[a], V[d] - V[b])
    lift = 2.0 * np.linalg.norm(V[b] - V[d]) / 2 * n / np.linalg.norm(n)
    V[[b, d]] += lift                                      # folded along a-c by more than 90 degrees
    res = geometric_check(V, F)
    assert not res["ok"] and f in res["inverted_faces"]


def test_inside_out():
    V, F = grid_cube(2)
    res = geometric_check(V, F[:, ::-1])
    assert res["inside_out"] and res["volume"] < 0 and not res["ok"]
    assert res["self_intersections"] == res["inverted"] == res["degenerate"] == 0


def test_bad_arrays_are_clear_errors():
    V, F = cube_arrays()
    for bad_V, bad_F in ((V[:, :2], F), (V, F[:, :3]), (V, F + 8), (V * np.nan, F), (V, F.astype(float))):
        with pytest.raises(InvalidMeshError):
            geometric_check(bad_V, bad_F)


def test_every_hand_is_ok(tmp_path):
    """The check lets the real data through: all 60 hands of the shipped model's dataset (every split)."""
    manifest = generate_dataset("hands", 60, 0, tmp_path)
    bad = [e["name"] for e in manifest["meshes"] if not geometric_check(*read_mesh(tmp_path / e["file"]))["ok"]]
    assert bad == []

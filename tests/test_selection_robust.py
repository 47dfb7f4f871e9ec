"""Regularisation of the selection rule (SPEC.md section 11.3): loops that are slightly off."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.errors import NotDiskError, SelectionError
from teemesh.geometry.patches import submesh
from teemesh.geometry.selection import (face_centres_uv, face_sizes_uv, largest_filled_component, loop_clearance,
                                        nearest_centre, points_in_loop, select_faces)
from teemesh.mesh import QuadMesh, patch_boundary
from teemesh.mesh.shapes import grid_patch_faces, grow
from teemesh.tee import check
from teemesh.tee.execute import build

from test_tee_execute import CODEBOOK


def grid(k):
    """k x k grid of unit cells on [0, k]^2: uv (n, 2), F (m, 4); face ``i + k j`` is cell (i, j)."""
    V, F = grid_patch_faces(k)
    return V[:, :2] * k, F


def cells(k, ij):
    return sorted(i + k * j for i, j in ij)


def square(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def is_disk(mesh, faces):
    try:
        patch_boundary(mesh, faces)
    except NotDiskError:
        return False
    return True


# -- rule 1: no centre inside ---------------------------------------------------------------

def test_nearest_centre_is_measured_from_the_vertex_centroid():
    c = np.array([[2.0, 2.0], [1.0, 0.0], [0.0, 1.0]])
    # many vertices near (0, 1) pull the vertex centroid there, although most of the area is near (1, 0)
    loop = [[1.2, 0.0], [1.2, 0.2], [0.1, 0.95], [0.05, 1.0], [0.0, 0.95], [0.05, 0.9], [0.1, 0.85]]
    assert nearest_centre(c, loop) == 2
    # exact tie between faces 1 and 2: the lowest id
    assert nearest_centre(c, [[0.5, 0.4], [0.6, 0.5], [0.5, 0.6], [0.4, 0.5]]) == 1
    assert nearest_centre(c[::-1], [[0.5, 0.4], [0.6, 0.5], [0.5, 0.6], [0.4, 0.5]]) == 0


def test_an_empty_loop_selects_the_nearest_face():
    uv, F = grid(3)
    sliver = square(1.1, 1.1, 1.3, 1.3) + [[0, 0], [0, 0], [1.0, 0], [0, 0]]   # no centre inside
    with pytest.raises(SelectionError) as e:
        select_faces(uv, F, sliver, validate=False)
    assert e.value.reason == "empty"
    assert select_faces(uv, F, sliver, validate=False, regularise=True).tolist() == [4]
    far = square(2.7, 0.1, 2.9, 0.3)
    assert select_faces(uv, F, far, regularise=True).tolist() == [2]


# -- rule 2: not a disk -------------------------------------------------------------------------

def test_the_largest_component_wins_over_the_lowest_id():
    uv, F = grid(4)
    # cell (0, 0) alone, and the 2 x 2 block of cells (2..3, 2..3), joined by a corridor that
    # runs between face centres
    loop = np.array([[0.2, 0.2], [0.8, 0.2], [0.8, 0.45], [2.2, 2.0], [2.2, 2.2], [3.8, 2.2], [3.8, 3.8],
                     [2.2, 3.8], [2.1, 2.1], [0.7, 0.55], [0.2, 0.8]])
    with pytest.raises(SelectionError) as e:
        select_faces(uv, F, loop)
    assert e.value.reason == "disconnected"
    assert select_faces(uv, F, loop, regularise=True).tolist() == cells(4, [(2, 2), (3, 2), (2, 3), (3, 3)])


def test_equal_components_keep_the_one_with_the_lowest_id():
    uv, F = grid(3)
    mesh = QuadMesh(np.c_[uv, np.zeros(len(uv))], F, closed=False)
    assert largest_filled_component(mesh, [8, 6, 0]).tolist() == [0]
    assert largest_filled_component(F, [2, 7, 8]).tolist() == [7, 8]


def test_holes_are_filled_and_the_border_is_not():
    uv, F = grid(5)
    ring = [f for f in cells(5, [(i, j) for i in range(1, 4) for j in range(1, 4)]) if f != 12]
    assert largest_filled_component(F, ring).tolist() == cells(5, [(i, j) for i in range(1, 4) for j in range(1, 4)])
    # a U open to the patch boundary: the faces inside it touch the boundary, nothing is added
    u = cells(5, [(0, 1), (1, 1), (2, 1), (2, 2), (2, 3), (2, 4)])
    assert largest_filled_component(F, u).tolist() == u
    # a ring with another piece in its hole: the piece is inside the filled hole
    big = [f for f in cells(5, [(i, j) for i in range(5) for j in range(5)])
           if f not in cells(5, [(i, j) for i in range(1, 4) for j in range(1, 4)])]
    assert largest_filled_component(F, big + [12]).tolist() == list(range(25))


def test_a_disk_is_left_unchanged_and_the_rule_is_off_by_default():
    uv, F = grid(4)
    loop = square(0.2, 0.2, 2.8, 1.8)
    assert select_faces(uv, F, loop).tolist() == select_faces(uv, F, loop, regularise=True).tolist() == [0, 1, 2, 4, 5, 6]


# -- properties on random FEQ meshes ------------------------------------------------------------

@settings(max_examples=25)
@given(st.integers(1, 6), st.integers(0, 10_000), st.floats(0.05, 0.95))
def test_regularised_subsets_of_a_closed_mesh_are_disks(n, seed, fraction):
    mesh = grow(n, seed).mesh
    rng = np.random.default_rng(seed)
    faces = np.flatnonzero(rng.random(mesh.n_faces) < fraction)
    if faces.size == 0:
        faces = np.array([0])
    got = largest_filled_component(mesh, faces)
    if len(got) < mesh.n_faces:
        assert is_disk(mesh, got)
        assert np.array_equal(largest_filled_component(mesh, got), got)     # idempotent on disks
    again = largest_filled_component(mesh, faces[::-1].copy())
    assert np.array_equal(again, got)                                       # order of the input is irrelevant


@settings(max_examples=25)
@given(st.integers(1, 6), st.integers(0, 10_000), st.floats(0.05, 0.95))
def test_regularised_subsets_of_a_disk_patch_are_disks(n, seed, fraction):
    mesh = grow(n, seed).mesh
    rng = np.random.default_rng(seed + 1)
    rest = np.setdiff1d(np.arange(mesh.n_faces), [int(rng.integers(mesh.n_faces))])   # a disk: the mesh minus a face
    _, Fp, _ = submesh(mesh.V, mesh.F, rest)
    patch = QuadMesh(np.zeros((int(Fp.max()) + 1, 3)), Fp, closed=False)
    faces = np.flatnonzero(rng.random(len(Fp)) < fraction)
    if faces.size == 0:
        faces = np.array([int(rng.integers(len(Fp)))])
    got = largest_filled_component(patch, faces)
    assert is_disk(patch, got)
    kept = set(got.tolist()) & set(faces.tolist())
    assert kept and is_disk(patch, got) and np.array_equal(largest_filled_component(patch, got), got)
    if is_disk(patch, faces):
        assert np.array_equal(got, faces)


# -- the executor ---------------------------------------------------------------------------------

def run(text):
    res = check(text)
    assert res.valid, res.diagnostics
    return build(res.program, CODEBOOK)


def test_the_executor_regularises_each_selection_and_the_union():
    # a sliver at the rim of extrusion 1 (cap 0, loop faces 2..5) encloses no centre
    out = run("%TEE 1.1\n%seed pillow\nE0 P1 Re\ngp P1 sv 3969 3970 3971 E0\n")
    assert len(out.steps[1].cap_faces) == 1
    # two single faces that do not touch: the union keeps the lowest one, the reference vertex comes
    # from the selection that holds it
    one = run("%TEE 1.1\n%seed cube\nE0 P1 Re E0 P2 Re\ngp P2 sv 841 871 901 931 E0\n")
    both = run("%TEE 1.1\n%seed cube\nE0 P1 Re E0 P2 Re\ngp P1 sv 3969 4033 871 841 gp P2 sv 841 871 901 931 E0\n")
    assert both.steps[2].cap_faces.tolist() == one.steps[2].cap_faces.tolist() == [1]
    assert np.array_equal(both.mesh.V, one.mesh.V) and np.array_equal(both.mesh.F, one.mesh.F)


# -- clearance (decomposition prefers loops that keep away from face centres) ----------------------

def test_face_sizes_and_loop_clearance_on_a_grid():
    uv, F = grid(4)
    sizes = face_sizes_uv(uv, F)
    assert np.allclose(sizes, 1.0)
    c = face_centres_uv(uv, F)
    # the boundary of the 2 x 2 block through grid vertices: every near centre is half a cell away
    assert loop_clearance(c, sizes, square(1, 1, 3, 3)) == pytest.approx(0.5)
    assert loop_clearance(c, sizes, square(1.2, 1.2, 2.9, 2.9)) == pytest.approx(0.3)
    assert loop_clearance(c, 2 * sizes, square(1, 1, 3, 3)) == pytest.approx(0.25)
    assert loop_clearance(c, sizes, square(1, 1, 3, 3), cap=0.1) == pytest.approx(0.1)


@settings(max_examples=20)
@given(st.integers(0, 10_000))
def test_clearance_bounds_how_far_centres_may_move(seed):
    rng = np.random.default_rng(seed)
    uv, F = grid(5)
    c = face_centres_uv(uv, F)
    sizes = face_sizes_uv(uv, F)
    loop = square(*rng.uniform(0.6, 1.8, 2), *rng.uniform(3.2, 4.4, 2))
    x = loop_clearance(c, sizes, loop)
    moved = c + 0.99 * x * sizes[:, None] * np.c_[np.cos(a := rng.uniform(0, 2 * np.pi, len(c))), np.sin(a)]
    assert np.array_equal(points_in_loop(moved, loop), points_in_loop(c, loop))


# -- encoding with clearance: decomposed programs survive slightly different records ----------------

def test_decomposed_hands_survive_records_scaled_by_one_percent():
    # every record's displacement scaled by 1 +- 1%: each program still builds a mesh with the
    # same face count (with loops drawn tightly against the face centres, one of these four did not)
    from dataclasses import replace

    from teemesh.datasets.families import hand, sample_hand
    from teemesh.decomposition import decompose

    for seed in range(4):
        mesh = hand(sample_hand(np.random.default_rng(seed)))
        dec = decompose(mesh)
        rng = np.random.default_rng(seed)
        cb = [replace(r, displacement=r.displacement * (1 + 0.01 * rng.uniform(-1, 1))) for r in dec.codebook]
        assert build(dec.program, cb, dec.seed).mesh.n_faces == mesh.n_faces, seed


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 60), st.integers(3, 12), st.integers(0, 10_000), st.sampled_from([0.25, 1.0]))
def test_loop_clearance_measures_only_near_pairs_and_gets_the_brute_force_value(m, L, seed, cap):
    from teemesh.geometry.polygon import point_segment_distance

    rng = np.random.default_rng(seed)
    c = rng.uniform(-1, 1, (m, 2))
    s = rng.uniform(0.01, 0.3, m)
    P = rng.uniform(-1, 1, (L, 2))
    d = point_segment_distance(c[:, None], P[None], np.roll(P, -1, axis=0)[None]).min(axis=1)
    assert loop_clearance(c, s, P, cap=cap) == min(cap, float((d / s).min()))

"""The quad-mesh engine: halfedges, loops, FEQ validation, extrude/collapse, subdivision."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meshes import (cube_arrays, pillow, quad_pyramid, three_quads_on_an_edge,
                    torus, two_cubes)
from teemesh.errors import CollapseError, InvalidMeshError, NotDiskError
from teemesh.mesh import (VIOLATION_KINDS, QuadMesh, catmull_clark, check_feq, collapse, cube,
                          extrude, face_loops, grow, loop_sides, patch_boundary, require_feq)
from teemesh.mesh.halfedge import next_he, opposite_he, prev_he
from teemesh.mesh.shapes import grid_patch_faces, random_disk_patch

grown = st.builds(lambda seed, n, p: grow(n, seed, max_patch=p),
                  st.integers(0, 2**31 - 1), st.integers(0, 14), st.integers(1, 10))


def assert_valid_halfedges(mesh: QuadMesh):
    """Structural invariants every mesh must satisfy (called after each mutation)."""
    h = np.arange(4 * mesh.n_faces)
    t = mesh.twin
    assert (t >= 0).all() and (t[t] == h).all() and (t != h).all()
    assert (mesh.tail(t) == mesh.head(h)).all() and (mesh.head(t) == mesh.tail(h)).all()
    assert (mesh.he_edge[t] == mesh.he_edge).all()
    assert np.array_equal(np.sort(np.stack([mesh.tail(h), mesh.head(h)], 1), 1), mesh.edges[mesh.he_edge])
    assert (next_he(prev_he(h)) == h).all() and (opposite_he(opposite_he(h)) == h).all()


def canonical_loop(faces):
    """Rotation/reflection-invariant form of a cyclic face sequence."""
    faces = list(int(x) for x in faces)
    rots = [faces[i:] + faces[:i] for i in range(len(faces))]
    rots += [r[::-1] for r in rots]
    return min(rots)


# -- tiny hand-computed truths --------------------------------------------------

def test_cube_counts_and_loops():
    c = cube()
    assert (c.n_vertices, c.n_edges, c.n_faces, c.euler_characteristic) == (8, 12, 6, 2)
    assert_valid_halfedges(c)
    loops = face_loops(c)
    assert len(loops) == 3 and loops.lengths.tolist() == [4, 4, 4]
    # each loop misses exactly the two faces of one axis
    missing = sorted(tuple(sorted(set(range(6)) - set(loops.loop(k).faces.tolist()))) for k in range(3))
    assert missing == [(0, 1), (2, 4), (3, 5)]
    report = check_feq(c.V, c.F)
    assert report.feq and report.violation is None
    assert report.to_dict()["longest_loop"] == 4


def test_loop_quad_formula_and_rails():
    """Face k of a loop is (a[k], a[k+1], b[k+1], b[k]) up to rotation."""
    mesh = grow(8, seed=3).mesh
    loops = face_loops(mesh)
    for k in range(len(loops)):
        lp = loops.loop(k)
        for variant in (lp, lp.reversed_rails()):
            L = len(variant)
            for i in range(L):
                quad = [variant.rail_a[i], variant.rail_a[(i + 1) % L], variant.rail_b[(i + 1) % L], variant.rail_b[i]]
                row = mesh.F[variant.faces[i]].tolist()
                assert any(row[j:] + row[:j] == [int(x) for x in quad] for j in range(4))
                h = variant.halfedges[i]
                assert h // 4 == variant.faces[i]
                assert (mesh.tail(h), mesh.head(h)) == (variant.rail_a[(i + 1) % L], variant.rail_b[(i + 1) % L])


def test_extrude_single_cube_face():
    c = cube()
    res = extrude(c, [1])
    m = res.mesh
    assert (m.n_vertices, m.n_faces, m.n_edges) == (12, 10, 20)
    assert res.loop.faces.tolist() == [6, 7, 8, 9]
    assert res.outer_rail.tolist() == [4, 5, 6, 7] and res.cap_rail.tolist() == [8, 9, 10, 11]
    assert m.F[1].tolist() == [8, 9, 10, 11]
    assert np.array_equal(m.V[8:], c.V[4:])            # flat extrusion: copies sit on the originals
    assert check_feq(m.V, m.F).feq


def test_extrude_offset_moves_cap_along_normal():
    res = extrude(cube(), [1], offset=0.5)                # face 1 is the top (z = 1) face
    assert np.allclose(res.mesh.V[res.cap_rail][:, 2], 1.5)
    assert np.allclose(res.mesh.V[:8], cube().V)


def test_pillow_is_closed_but_not_feq():
    V, F = pillow()
    mesh = QuadMesh(V, F)
    assert mesh.euler_characteristic == 2
    report = check_feq(V, F)
    assert report.violation.kind == "self_adjacent_loop"
    assert sorted(report.violation.where["faces"]) == [0, 1]


# -- violations: each fixture fails with its own kind and location ---------------

def _flipped_cube():
    V, F = cube_arrays()
    F[2] = F[2][::-1]
    return V, F


def _degenerate_cube():
    V, F = cube_arrays()
    F[0, 1] = F[0, 0]
    return V, F


def _open_cube():
    V, F = cube_arrays()
    return V, F[1:]


def _with_triangle():
    V, F = cube_arrays()
    F = np.vstack([F, [[0, 1, 2, -1]]])
    return V, F


def _isolated():
    V, F = cube_arrays()
    return np.vstack([V, [[5, 5, 5]]]), F


def _bad_index():
    V, F = cube_arrays()
    F[3, 2] = 99
    return V, F


VIOLATIONS = [
    ("not_quad", _with_triangle, {"face": 6}),
    ("bad_index", _bad_index, {"face": 3}),
    ("degenerate_face", _degenerate_cube, {"face": 0}),
    ("isolated_vertex", _isolated, {"vertex": 8}),
    ("non_manifold_edge", three_quads_on_an_edge, {"edge": [0, 1]}),
    ("inconsistent_orientation", _flipped_cube, {}),
    ("open_boundary", _open_cube, {}),
    ("non_manifold_vertex", lambda: two_cubes(True), {"vertex": 6}),
    ("disconnected", lambda: two_cubes(False), {"components": 2}),
    ("genus", torus, {"euler_characteristic": 0}),
    ("self_intersecting_loop", quad_pyramid, {}),
    ("self_adjacent_loop", pillow, {}),
]


@pytest.mark.parametrize("kind,make,where", VIOLATIONS, ids=[v[0] for v in VIOLATIONS])
def test_violation_is_named_and_located(kind, make, where):
    V, F = make()
    report = check_feq(V, F)
    assert not report.feq
    assert report.violation.kind == kind
    for key, value in where.items():
        assert report.violation.where[key] == value
    with pytest.raises(InvalidMeshError) as e:
        require_feq(V, F)
    assert e.value.kind == kind and e.value.code == "TM-MESH"


def test_violation_kinds_are_documented():
    kinds = {v[0] for v in VIOLATIONS}
    assert kinds <= set(VIOLATION_KINDS)
    assert set(VIOLATION_KINDS) - kinds == {"bad_array"}


def test_open_mesh_allowed_when_asked():
    V, F = grid_patch_faces(3)
    mesh = QuadMesh(V, F, closed=False)
    assert (mesh.twin == -1).sum() == 12 and mesh.euler_characteristic == 1
    with pytest.raises(InvalidMeshError) as e:
        QuadMesh(V, F)
    assert e.value.kind == "open_boundary"


@pytest.mark.parametrize("V,F", [
    (np.zeros((3, 2)), np.zeros((1, 4), dtype=int)),
    (np.zeros((8, 3)), np.zeros((1, 4), dtype=float)),
    (np.full((4, 3), np.nan), np.array([[0, 1, 2, 3]])),
    (np.zeros((4, 3)), np.zeros((0, 4), dtype=int)),
])
def test_bad_arrays_rejected(V, F):
    with pytest.raises(InvalidMeshError) as e:
        QuadMesh(V, F)
    assert e.value.kind == "bad_array"


# -- extrude rejects non-disks -------------------------------------------------

@pytest.mark.parametrize("faces,reason", [
    ([], "empty"),
    ([7], "bad_face"),
    ([0, 0], "duplicate_face"),
    ([0, 1], "disconnected"),                 # bottom and top of the cube
    ([0, 1, 2, 3, 4, 5], "whole_mesh"),
    ([2, 3, 4, 5], "holes"),                  # the belt around the cube: an annulus
])
def test_extrude_rejects_non_disk_on_cube(faces, reason):
    with pytest.raises(NotDiskError) as e:
        extrude(cube(), np.array(faces, dtype=np.int64))
    assert e.value.reason == reason and e.value.code == "TM-DISK"


def test_extrude_rejects_pinched_patch():
    """Two faces touching only at a vertex v, joined by a path of faces around
    a neighbour of v: edge-connected, but the boundary passes v twice."""
    mesh = catmull_clark(cube(), 2)
    adj = mesh.face_adjacency()
    valence = np.bincount(mesh.F.ravel())
    v = int(np.flatnonzero(valence == 4)[0])
    ring = np.flatnonzero((mesh.F == v).any(axis=1))
    f1 = int(ring[0])
    f3 = int([g for g in ring if g != f1 and g not in adj[f1]][0])
    blocked = set(ring.tolist()) - {f1, f3}
    # breadth-first path from f1 to f3 avoiding the other faces at v
    prev, frontier = {f1: -1}, [f1]
    while f3 not in prev:
        nxt = []
        for f in frontier:
            for g in adj[f]:
                g = int(g)
                if g not in prev and g not in blocked and not (g in ring and g != f3):
                    prev[g] = f
                    nxt.append(g)
        frontier = nxt
    path, f = [], f3
    while f != -1:
        path.append(f)
        f = prev[f]
    with pytest.raises(NotDiskError) as e:
        extrude(mesh, path)
    assert e.value.reason == "pinched" and e.value.where["vertex"] == v
    # the whole ring around v is a disk, with v inside
    faces, bnd = patch_boundary(mesh, ring)
    assert v not in mesh.tail(bnd) and len(bnd) == 8


# -- properties over random meshes grown by extrusion ------------------------------

@settings(max_examples=150)
@given(grown)
def test_grown_meshes_are_feq(rec):
    mesh = rec.mesh
    assert_valid_halfedges(mesh)
    report = check_feq(mesh.V, mesh.F)
    assert report.feq, report.violation
    assert mesh.euler_characteristic == 2
    assert mesh.n_faces == 6 + sum(len(s.loop) for s in rec.steps)
    loops = report.loops
    assert loops.lengths.sum() == 2 * mesh.n_faces
    seen = np.zeros(mesh.n_faces, dtype=int)
    for k in range(len(loops)):
        np.add.at(seen, loops.loop(k).faces, 1)
    assert (seen == 2).all()                     # every face on exactly two loop passes


@settings(max_examples=150)
@given(grown, st.integers(0, 2**31 - 1), st.integers(1, 12), st.sampled_from([0.0, 0.25]))
def test_collapse_inverts_extrude(rec, seed, size, offset):
    mesh = rec.mesh
    faces = random_disk_patch(mesh, np.random.default_rng(seed), size)
    res = extrude(mesh, faces, offset=offset)
    assert_valid_halfedges(res.mesh)
    # the new loop is one of the mesh's loops, and it separates the cap from the rest
    loops = face_loops(res.mesh)
    k = int(loops.face_loops[res.loop.faces[0], 0])
    if not set(loops.loop(k).faces.tolist()) == set(res.loop.faces.tolist()):
        k = int(loops.face_loops[res.loop.faces[0], 1])
    assert canonical_loop(loops.loop(k).faces) == canonical_loop(res.loop.faces)
    side_a, side_b = loop_sides(res.mesh, res.loop)
    assert np.array_equal(side_b, res.cap_faces)
    back = collapse(res.mesh, res.loop).mesh
    assert np.array_equal(back.F, mesh.F)
    if offset == 0.0:
        assert np.array_equal(back.V, mesh.V)
    else:
        untouched = np.setdiff1d(np.arange(mesh.n_vertices), mesh.F[faces])
        assert np.array_equal(back.V[untouched], mesh.V[untouched])


@settings(max_examples=100)
@given(st.integers(0, 2**31 - 1), st.integers(1, 14), st.sampled_from([0.0, 0.3]))
def test_collapsing_all_extrusions_in_reverse_returns_the_cube(seed, n, offset):
    rec = grow(n, seed, offset=offset)
    mesh = rec.mesh
    for step in reversed(rec.steps):
        mesh = collapse(mesh, step.loop).mesh
        assert_valid_halfedges(mesh)
        assert check_feq(mesh.V, mesh.F).feq
    assert np.array_equal(mesh.F, cube().F)
    if offset == 0.0:
        assert np.array_equal(mesh.V, cube().V)


@settings(max_examples=30)
@given(grown, st.floats(0.1, 10.0), st.integers(0, 2**31 - 1))
def test_loops_invariant_to_rigid_motion_and_scale(rec, scale, seed):
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    mesh = rec.mesh
    moved = QuadMesh(scale * mesh.V @ Q.T + rng.normal(size=3), mesh.F)
    a, b = face_loops(mesh), face_loops(moved)
    assert np.array_equal(a.pass_loop, b.pass_loop)
    assert check_feq(moved.V, moved.F).feq


def test_collapse_refuses_what_would_break_the_mesh():
    V, F = pillow()
    mesh = QuadMesh(V, F)
    lp = face_loops(mesh).loop(0)
    with pytest.raises(CollapseError) as e:
        collapse(mesh, lp)
    assert e.value.code == "TM-COLLAPSE"
    assert e.value.reason == "no_sides"


def test_collapse_cube_belt_gives_pillow():
    c = cube()
    lp = face_loops(c).loop(0)
    res = collapse(c, lp)
    assert (res.mesh.n_vertices, res.mesh.n_faces) == (4, 2)
    assert res.mesh.euler_characteristic == 2
    assert (res.face_map[lp.faces] == -1).all()


@settings(max_examples=15)
@given(grown)
def test_every_loop_collapses_to_a_manifold_or_is_refused_with_a_reason(rec):
    mesh = rec.mesh
    loops = face_loops(mesh)
    F_before = mesh.F.copy()
    for k in range(len(loops)):
        try:
            res = collapse(mesh, loops.loop(k))
        except CollapseError as e:
            assert e.reason in VIOLATION_KINDS and "loop_faces" in e.where
            continue
        assert_valid_halfedges(res.mesh)
        assert res.mesh.euler_characteristic == 2
        assert res.mesh.n_faces == mesh.n_faces - len(loops.loop(k))
    assert np.array_equal(mesh.F, F_before)          # the input is never modified


def test_collapse_refusal_names_the_edge():
    mesh = grow(12, seed=0).mesh
    loops = face_loops(mesh)
    with pytest.raises(CollapseError) as e:
        collapse(mesh, loops.loop(0))
    assert e.value.reason == "non_manifold_edge"
    assert len(e.value.where["edge"]) == 2 and e.value.where["loop"] == 0


# -- Catmull–Clark -----------------------------------------------------------------

def test_catmull_clark_cube_counts():
    s = catmull_clark(cube(), 2)
    assert (s.n_vertices, s.n_edges, s.n_faces) == (98, 192, 96)
    assert_valid_halfedges(s)
    # vertices stay inside the cube's hull and move towards its centre
    assert s.V.min() >= 0.0 and s.V.max() <= 1.0
    assert np.linalg.norm(s.V[:8] - 0.5, axis=1).max() < np.sqrt(3) / 2


def test_catmull_clark_reproduces_plane_under_affine_maps():
    # A subdivided flat-faced cube keeps each face point of a face exactly at its centroid.
    c = cube()
    s = catmull_clark(c, 1)
    face_points = s.V[c.n_vertices + c.n_edges:]
    assert np.allclose(face_points, c.V[c.F].mean(axis=1))


@settings(max_examples=20)
@given(grown, st.integers(1, 2))
def test_catmull_clark_keeps_feq(rec, levels):
    s = catmull_clark(rec.mesh, levels)
    assert s.n_faces == 4**levels * rec.mesh.n_faces
    report = check_feq(s.V, s.F)
    assert report.feq, report.violation
    assert len(report.loops) == 2**levels * len(face_loops(rec.mesh))


# -- I/O of grown meshes, and bad arguments to the operations -----------------------

@settings(max_examples=25)
@given(grown, st.sampled_from([".obj", ".off", ".ply"]), st.integers(0, 1))
def test_grown_meshes_round_trip_bit_exactly(tmp_path_factory, rec, ext, levels):
    from teemesh.mesh.io import read_mesh, write_mesh
    mesh = catmull_clark(rec.mesh, levels)
    path = tmp_path_factory.mktemp("io") / f"m{ext}"
    write_mesh(path, mesh.V, mesh.F)
    V, F = read_mesh(path)
    assert V.dtype == np.float64 and F.dtype == np.int64
    assert np.array_equal(V.view(np.uint64), mesh.V.view(np.uint64)) and np.array_equal(F, mesh.F)
    first = path.read_bytes()
    write_mesh(path, V, F, overwrite=True)
    assert path.read_bytes() == first


@pytest.mark.parametrize("faces,reason", [
    (np.array([0.5, 1.0]), "bad_face"),
    (np.array([[0, 1]]), "empty"),
    (np.array([-1]), "bad_face"),
])
def test_extrude_bad_arguments_raise_not_disk(faces, reason):
    with pytest.raises(NotDiskError) as e:
        extrude(cube(), faces)
    assert e.value.reason == reason


def test_collapse_bad_loop_raises_collapse_error():
    c = cube()
    lp = face_loops(c).loop(0)
    bogus = lp.__class__(lp.id, lp.faces + 100, lp.rail_a, lp.rail_b, lp.halfedges)
    with pytest.raises(CollapseError) as e:
        collapse(c, bogus)
    assert e.value.reason == "bad_loop"
    repeat = lp.__class__(lp.id, lp.faces, np.array([0, 0, 4, 5]), lp.rail_b, lp.halfedges)
    with pytest.raises(CollapseError) as e:
        collapse(c, repeat)
    assert e.value.reason == "rail_repeats_vertex"
    touch = lp.__class__(lp.id, lp.faces, lp.rail_a, lp.rail_a[::-1].copy(), lp.halfedges)
    with pytest.raises(CollapseError) as e:
        collapse(c, touch)
    assert e.value.reason == "rails_touch"


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 12), st.integers(0, 10_000), st.integers(1, 6))
def test_extrusion_updates_the_connectivity_as_a_fresh_mesh_finds_it(n, s, size):
    # extrude builds the twins, edges and components locally: the same as validating the result anew
    mesh = grow(n, s).mesh
    res = extrude(mesh, random_disk_patch(mesh, np.random.default_rng(s), max_faces=size))
    fresh = QuadMesh(res.mesh.V, res.mesh.F)
    assert np.array_equal(res.mesh.twin, fresh.twin)
    assert np.array_equal(res.mesh.he_edge, fresh.he_edge) and np.array_equal(res.mesh.edges, fresh.edges)
    assert res.mesh.face_components()[0] == fresh.face_components()[0] == 1
    assert np.array_equal(res.mesh.face_components()[1], fresh.face_components()[1])
    assert np.array_equal(res.mesh.pass_loops(), fresh.pass_loops())


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 10), st.integers(0, 10_000), st.integers(1, 12), st.booleans())
def test_patch_boundary_shortcut_agrees_with_the_component_search(n, s, size, disk):
    # on a connected mesh a disk is recognised without the component search; any other face set
    # falls back to it: answers and reasons are those of the full search
    mesh = grow(n, s).mesh
    rng = np.random.default_rng(s)
    if disk:
        faces = random_disk_patch(mesh, rng, max_faces=size)
    else:
        faces = rng.choice(mesh.n_faces, size=min(size, mesh.n_faces - 1), replace=False)
    full = mesh.copy_with()
    full._face_components = (2, None)                     # as if not connected: no shortcut

    def answer(m):
        try:
            f, b = patch_boundary(m, faces)
            return f.tolist(), b.tolist()
        except NotDiskError as e:
            return e.reason, e.where
    assert answer(mesh) == answer(full)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 300), st.integers(0, 600), st.integers(0, 10_000))
def test_small_graph_components_are_scipys(n, e, seed):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from teemesh.mesh.halfedge import graph_components

    rng = np.random.default_rng(seed)
    a, b = rng.integers(0, n, e), rng.integers(0, n, e)
    want = connected_components(coo_matrix((np.ones(e), (a, b)), shape=(n, n)), directed=False)
    got = graph_components(n, a, b)
    assert got[0] == want[0] and np.array_equal(got[1], want[1])

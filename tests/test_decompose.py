"""Whole-mesh decomposition into TEE: round trips through
the text, the checker and the executor."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from teemesh.decomposition import DecompositionError, compare_meshes, decompose, leaf_loops
from teemesh.mesh import QuadMesh, check_feq, collapse, cube, extrude, grow, pillow
from teemesh.mesh.shapes import grid_box
from teemesh.tee import check
from teemesh.tee.execute import build


def rebuild_from_text(dec):
    """Write the program, check it, and build the parsed program (not the Program object)."""
    res = check(dec.text)
    assert res.valid, res.diagnostics
    return build(res.program, dec.codebook, dec.seed).mesh


def independent_match(a: QuadMesh, b: QuadMesh) -> dict:
    """Compare without the decomposition's bookkeeping: vertices matched by position."""
    d, nn = cKDTree(b.V).query(a.V)
    if a.n_vertices != b.n_vertices or len(np.unique(nn)) != len(nn):
        return {"exact": False, "why": "positions do not match one to one"}
    return compare_meshes(a, b, nn)


def roundtrip(mesh):
    dec = decompose(mesh, verify=False)
    out = rebuild_from_text(dec)
    return dec, out, compare_meshes(mesh, out, dec.vertex_map, dec.face_map)


def test_cube_is_one_extrusion_of_the_pillow():
    dec, out, cmp = roundtrip(cube())
    assert dec.complete and len(dec.extrusions) == 1 and len(dec.codebook) == 1
    assert dec.text.splitlines()[2:] == ["%seed pillow", "E0"]
    assert dec.program.header.codebook.size == 1
    # the seed is the pillow in the built-in numbering, at the positions the collapse left
    assert np.array_equal(dec.seed.mesh.F, pillow().F) and dec.seed.faces == (0,) and dec.seed.ref == 0
    assert cmp["exact"], cmp
    assert independent_match(cube(), out)["exact"]
    assert dec.dag.parents == {1: (0,)} and dec.dag.edges == ((0, 1),)


@pytest.mark.parametrize("n, s", [(1, 0), (2, 2), (3, 1), (4, 8), (6, 3), (8, 9), (10, 4)])
def test_grown_meshes_round_trip(n, s):
    mesh = grow(n, s).mesh
    dec, out, cmp = roundtrip(mesh)
    assert dec.complete
    assert len(dec.extrusions) == n + 1                      # the cube's extrusion and the grown ones
    assert cmp["same_connectivity"] and cmp["max_error"] <= 1e-6, cmp
    assert independent_match(mesh, out)["exact"]
    assert check_feq(out.V, out.F).feq
    # Re exactly for the extrusions later selections use
    used = {sel.pref for st in dec.program.steps for sel in st.selections}
    assert {st.remember for st in dec.program.steps if st.remember is not None} == used - {0}
    # every selection's parent is a DAG parent; continuations have none
    for e in dec.extrusions:
        assert {p for p, _ in e.selections} <= set(e.parents)
        assert all(p < e.number for p in e.parents)
        if e.continuation or e.number == 1:
            assert e.selections == ()
        # the selections cover exactly the base patch
        if e.selections:
            assert np.array_equal(np.unique(np.concatenate([f for _, f in e.selections])), e.base_faces)


def test_round_trip_fraction_over_50_grown_meshes():
    total, exact, failures = 0, 0, []
    for n in range(1, 11):
        for s in range(5):
            total += 1
            mesh = grow(n, s).mesh
            try:
                dec = decompose(mesh, verify=False)
                out = rebuild_from_text(dec)
            except DecompositionError as e:
                failures.append((n, s, e.message))
                continue
            if compare_meshes(mesh, out, dec.vertex_map, dec.face_map)["exact"]:
                exact += 1
            else:
                failures.append((n, s, "not exact"))
    print(f"exact round trips: {exact}/{total}")
    assert total == 50
    assert exact == total, failures


def test_grid_box_and_symmetric_ties():
    mesh = grid_box(3)
    dec, out, cmp = roundtrip(mesh)
    assert cmp["exact"], cmp
    assert len(dec.extrusions) == 7          # 2 + 2 + 2 loops inside the 1x1x1 cube's 3 + 1
    # deterministic: the same text twice
    assert decompose(mesh, verify=False).text == dec.text


def test_leaves_have_no_complete_loop_on_their_side():
    mesh = grow(5, 1).mesh
    from teemesh.mesh import face_loops
    loops = face_loops(mesh)
    fl = loops.face_loops
    leaves = leaf_loops(mesh)
    assert leaves
    for leaf in leaves:
        inside = set(np.unique(fl[leaf.faces]).tolist()) - set(np.unique(fl[leaf.loop.faces]).tolist())
        assert not inside
    areas = [lf.area for lf in leaves]
    assert areas == sorted(areas)


def test_verify_is_on_by_default():
    dec = decompose(grow(3, 0).mesh)
    assert dec.complete and dec.rebuilt.n_faces == grow(3, 0).mesh.n_faces


def test_not_feq_is_a_clear_error():
    with pytest.raises(DecompositionError) as err:
        decompose(pillow())
    assert "not FEQ" in err.value.message and "loop" in err.value.message
    assert "faces" in err.value.where


def torus(n=4, m=4):
    V, F = [], []
    for i in range(n):
        for j in range(m):
            a, b = 2 * np.pi * i / n, 2 * np.pi * j / m
            V.append([(2 + np.cos(b)) * np.cos(a), (2 + np.cos(b)) * np.sin(a), np.sin(b)])
    vid = lambda i, j: (i % n) * m + (j % m)
    for i in range(n):
        for j in range(m):
            F.append([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)])
    return QuadMesh(np.array(V), np.array(F))


def test_torus_with_a_bump_partial():
    mesh = extrude(torus(), [0], offset=0.3).mesh
    with pytest.raises(DecompositionError) as err:
        decompose(mesh)
    assert "not FEQ" in err.value.message and "genus" in err.value.message
    dec = decompose(mesh, partial=True)
    assert not dec.complete and dec.program is None
    assert len(dec.collapses) == 1 and dec.remainder.n_faces == 16
    assert "no leaf loop" in dec.reason and "genus 0" in dec.reason
    with pytest.raises(DecompositionError):
        dec.build()


def test_stacked_extrusions_become_continuations():
    r = extrude(cube(), [1], offset=0.5)
    r2 = extrude(r.mesh, r.cap_faces, offset=0.7)
    r3 = extrude(r2.mesh, r2.cap_faces, offset=0.2)
    dec, out, cmp = roundtrip(r3.mesh)
    assert cmp["exact"], cmp
    flags = [e.continuation for e in dec.extrusions]
    assert flags.count(True) == 2 and not flags[0]
    lines = dec.text.splitlines()[3:]
    assert sum(1 for ln in lines if ln.startswith("E")) == 1 + flags.count(True)


def test_partial_decomposition_of_a_non_feq_mesh_rebuilds_it_from_a_mesh_seed():
    from teemesh.mesh import catmull_clark
    base = catmull_clark(catmull_clark(pillow()))           # genus 0, but its loops are self-adjacent
    mesh = extrude(base, [0, 1], offset=0.3).mesh
    with pytest.raises(DecompositionError) as err:
        decompose(mesh)
    assert "not FEQ" in err.value.message and "loop" in err.value.message
    dec = decompose(mesh, partial=True)                      # verify=True: the build is checked too
    assert not dec.complete and "no leaf loop" in dec.reason
    assert len(dec.extrusions) == 1 and dec.remainder.n_faces == base.n_faces
    assert dec.program.header.seed.kind == "mesh" and dec.seed.mesh is dec.remainder
    out = rebuild_from_text(dec)
    assert compare_meshes(mesh, out, dec.vertex_map, dec.face_map)["exact"]


# -- random topological orders and the extrusion DAG -----------------------------------------

from teemesh.decomposition import ExtrusionDAG


def _chains_contiguous(order, chains):
    pos = {u: i for i, u in enumerate(order)}
    return all(pos[c[i + 1]] == pos[c[i]] + 1 for c in chains for i in range(len(c) - 1))


def test_random_orders_round_trip_on_20_branching_meshes():
    total, exact, meshes, failures = 0, 0, 0, []
    for n in range(4, 9):
        for s in range(4):
            mesh = grow(n, s).mesh
            dec = decompose(mesh, seed=n * 10 + s, orders=3)      # verify=True: each order is built too
            assert dec.dag.branching, (n, s)
            meshes += 1
            assert len(dec.variants) == 3 and dec.orders[0] == tuple(range(1, n + 2))
            assert dec.texts[0] == dec.text and dec.programs[0] is dec.program
            for v in dec.variants[1:]:
                total += 1
                assert dec.dag.is_topological(v.order) and _chains_contiguous(v.order, dec.dag.chains)
                if v.program is None:
                    failures.append((n, s, v.order, v.error))
                    continue
                res = check(v.text)
                assert res.valid, res.diagnostics
                assert v.shared and v.codebook is dec.codebook and v.seed is dec.seed
                out = build(res.program, dec.codebook, dec.seed).mesh
                if compare_meshes(mesh, out, v.vertex_map, v.face_map)["exact"] and independent_match(mesh, out)["exact"]:
                    exact += 1
                else:
                    failures.append((n, s, v.order, "not exact"))
    print(f"random orders: {exact}/{total} exact round trips on {meshes} meshes")
    assert meshes == 20 and total == 40
    assert exact == total, failures


def test_same_seed_same_bytes_and_orders_differ():
    mesh = grow(8, 3).mesh
    a = decompose(mesh, seed=5, orders=4)
    b = decompose(mesh, seed=5, orders=4)
    assert a.texts == b.texts and a.orders == b.orders
    assert len(set(a.orders)) == 4                         # distinct orders while the DAG has them
    assert len(set(a.texts)) == 4
    c = decompose(mesh, seed=6, orders=4)
    assert c.texts[0] == a.texts[0]                        # the default program does not depend on the seed
    # continuations (base patch = previous cap) only follow an immediate parent; some appear in random orders
    conts = 0
    for v in a.variants[1:]:
        for k, e in enumerate(v.extrusions):
            if e.continuation:
                conts += 1
                assert v.order[k - 1] in a.dag.immediate_parents[v.order[k]]
                assert v.program.steps[k].selections == ()
                assert v.program.steps[k].extrusion == v.order[k] - 1        # the shared codebook's record
    assert conts >= 1


def test_dag_shape():
    mesh = grow(8, 3).mesh
    dag = decompose(mesh).dag
    assert dag.n == 9 and dag.nodes == tuple(range(10))
    assert all(p < c for p, c in dag.edges) and set(dag.immediate_edges) <= set(dag.edges)
    assert {c for _, c in dag.edges} == set(range(1, 10))  # every extrusion has a parent
    assert dag.parents[1] == (0,)
    # the reduction keeps reachability
    def reach(edges):
        out = {}
        for k in reversed(dag.nodes):
            out[k] = {k}.union(*[out[c] for p, c in edges if p == k])
        return out
    assert reach(dag.edges) == reach(dag.immediate_edges)
    # depth: longest path from the seed
    assert dag.depth == 5
    assert dag.branching == (1, 2, 5)
    assert dag.chains == ((1,), (2,), (3, 9), (4,), (5,), (6, 7), (8,))
    assert sorted(u for c in dag.chains for u in c) == list(range(1, 10))
    orders = dag.topological_orders(30, seed=0)
    assert all(o[0] == 1 and dag.is_topological(o) and _chains_contiguous(o, dag.chains) for o in orders)
    assert orders == dag.topological_orders(30, seed=0)


def test_dag_of_a_chain_has_one_order():
    r = extrude(cube(), [1], offset=0.5)
    r2 = extrude(r.mesh, r.cap_faces, offset=0.7)
    dec = decompose(r2.mesh, seed=3, orders=3)
    assert dec.dag.edges == ((0, 1), (1, 2), (1, 3), (2, 3)) and dec.dag.chains == ((1, 2, 3),)
    assert dec.dag.depth == 3 and dec.dag.branching == ()
    assert dec.orders == [(1, 2, 3)] * 3 and len(set(dec.texts)) == 1   # a chain is never permuted
    assert dec.variants[2].build().mesh.n_faces == r2.mesh.n_faces
    assert len(decompose(cube(), orders=2).variants) == 2
    with pytest.raises(ValueError):
        decompose(cube(), orders=0)
    # a hand-made DAG: 0 -> 1 -> {2 -> 3, 4}
    dag = ExtrusionDAG(4, ((0, 1), (1, 2), (1, 4), (2, 3)))
    assert dag.chains == ((1,), (2, 3), (4,)) and dag.branching == (1,) and dag.depth == 3
    assert set(dag.topological_orders(5, seed=1)) == {(1, 2, 3, 4), (1, 4, 2, 3)}
    # redundant edges do not break chains
    dag2 = ExtrusionDAG(3, ((0, 1), (1, 2), (1, 3), (2, 3)))
    assert dag2.immediate_edges == ((0, 1), (1, 2), (2, 3)) and dag2.chains == ((1, 2, 3),)


def test_orders_share_one_codebook_and_seed_even_when_a_record_differs():
    mesh = grow(12, 1).mesh
    dec = decompose(mesh, seed=185, orders=2)        # this order records extrusion 10 from another vertex
    assert len(dec.codebook) == len(dec.extrusions) + 1
    assert all(v.shared and v.codebook is dec.codebook and v.seed is dec.seed for v in dec.variants)
    assert dec.program.header.codebook.size == len(dec.codebook)
    for text, vm, fm in zip(dec.texts, dec.vertex_maps, dec.face_maps):
        res = check(text)
        assert res.valid, res.diagnostics
        out = build(res.program, dec.codebook, dec.seed).mesh
        assert compare_meshes(mesh, out, vm, fm)["exact"]
    # the default program does not use the appended record
    assert max(st.extrusion for st in dec.program.steps) == len(dec.extrusions) - 1


# -- thousands of faces: zoom selections, incremental analysis ---------------------------------

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from teemesh.decomposition.analysis import LoopBook, _leaves, _start, search
from teemesh.decomposition.encode import PatchIndex, encode_faces
from teemesh.mesh import catmull_clark, face_loops
from teemesh.tee.execute import remember, select
from teemesh.tee.nodes import Selection


def subdivided(n, s, level):
    mesh = grow(n, s).mesh
    for _ in range(level):
        mesh = catmull_clark(mesh)
    return mesh


def zoomed(dec) -> int:
    return sum(1 for stp in dec.program.steps for sel in stp.selections if sel.zoom)


@settings(max_examples=3)
@given(st.integers(1, 3), st.integers(0, 1000), st.integers(2, 3))
def test_catmull_clark_grown_meshes_round_trip(n, s, level):
    mesh = subdivided(n, s, level)
    dec, out, cmp = roundtrip(mesh)
    assert cmp["exact"], cmp
    assert independent_match(mesh, out)["exact"]


def test_catmull_clark_level_4_round_trips():
    mesh = subdivided(5, 1, 4)
    assert mesh.n_faces == 6656
    dec, out, cmp = roundtrip(mesh)
    assert cmp["exact"], cmp
    assert sum(len(stp.selections) for stp in dec.program.steps) > 0


@pytest.mark.parametrize("n", [10, 32])
def test_grid_boxes_round_trip(n):
    mesh = grid_box(n)
    dec, out, cmp = roundtrip(mesh)
    assert cmp["exact"], cmp
    assert independent_match(mesh, out)["exact"]
    if n == 32:
        # the combinatorial map (SPEC 10.6) shrinks the faces far from a large patch's boundary
        # below the generic grid: those selections zoom
        assert zoomed(dec) > 0


def test_zoomed_pieces_select_tiny_faces_exactly():
    mesh = grid_box(24)
    top = np.flatnonzero((mesh.V[mesh.F][:, :, 2] == 1.0).all(axis=1))
    rest = np.setdiff1d(np.arange(mesh.n_faces), top[:1])
    rem = remember(mesh, rest, int(mesh.F[top[0], 0]))
    pi = PatchIndex(rem)
    cen = mesh.V[mesh.F[top]].mean(axis=1)[:, :2]
    depth = []
    for want in (top[[300]], [mesh.n_faces - 1], top[(np.abs(cen - 0.5) < 0.26).all(axis=1)]):  # 1, 1, 12 x 12
        want = np.sort(want)
        parts = encode_faces(pi, want)
        depth.append(max(len(loops) for loops, _ in parts))
        assert np.array_equal(np.unique(np.concatenate([got for _, got in parts])), want)
        sels = [Selection(0, loops[0], loops[1:]) for loops, _ in parts]
        assert any(s.zoom for s in sels)
        faces, ref = select(mesh, {0: rem}, sels)
        assert np.array_equal(faces, want) and ref in mesh.F[want]
    assert max(depth) >= 3                      # two frames: placed points ~1e-4 wide, still exact


@settings(max_examples=15)
@given(st.integers(2, 9), st.integers(0, 10_000))
def test_incremental_leaves_are_the_recomputed_leaves(n, s):
    mesh = grow(n, s).mesh

    def key(leaves):
        return sorted((tuple(np.sort(lf.loop.faces)), tuple(lf.faces), round(lf.area, 9)) for lf in leaves)

    book = LoopBook(mesh, face_loops(mesh))
    assert key(_leaves(_start(mesh, book), book)[0]) == key(leaf_loops(mesh))
    cols, stuck = search(mesh, 64)
    assert stuck is None and len(cols) == n + 1
    for col in cols:                  # every collapse taken is a leaf of the mesh it collapses
        full = {(tuple(np.sort(lf.loop.faces)), tuple(lf.faces)) for lf in leaf_loops(col.before)}
        assert (tuple(np.sort(col.loop.faces)), tuple(col.cap_faces)) in full


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 80), st.integers(0, 10_000), st.booleans())
def test_side_labels_are_each_loops_sides(n, s, subdivide):
    from teemesh.decomposition.analysis import side_labels
    from teemesh.mesh.loops import loop_sides
    mesh = grow(n, s).mesh
    mesh = catmull_clark(mesh) if subdivide else mesh
    loops = face_loops(mesh)
    labels = side_labels(mesh, loops)
    assert labels.shape == (len(loops), mesh.n_faces) and labels.dtype == np.int8
    for k in range(len(loops)):
        a, b = loop_sides(mesh, loops.loop(k))
        want = np.full(mesh.n_faces, 2, dtype=np.int8)
        want[a], want[b] = 0, 1
        assert np.array_equal(labels[k], want)


@settings(max_examples=15, deadline=None)
@given(st.integers(2, 40), st.integers(0, 10_000))
def test_incremental_states_are_the_recomputed_ones(n, s):
    """Each state of the search after a collapse (areas, twins) and before it again (uncollapsed)."""
    from teemesh.decomposition.analysis import _after, _before, _collapsed, quad_areas
    from teemesh.decomposition.chain import undo_of
    mesh = grow(n, s).mesh
    book = LoopBook(mesh, face_loops(mesh))
    st0 = _start(mesh, book)
    cols, _ = search(mesh, 64)
    for c in cols:
        col = collapse(st0.mesh, c.loop, keep=c.keep)
        nxt = _after(st0, book, _collapsed(st0.mesh, col, c.loop, c.keep))
        assert np.array_equal(nxt.area, quad_areas(nxt.mesh)) and np.array_equal(nxt.mesh.twin, col.mesh.twin)
        assert np.array_equal(nxt.mesh.twin, QuadMesh(nxt.mesh.V, nxt.mesh.F).twin)
        back = _before(nxt, book, c.loop, undo_of(st0.mesh, c.loop, c.keep), st0.orig[c.loop.faces])
        for f in ("orig", "alive", "count", "nface", "area"):
            assert np.array_equal(getattr(back, f), getattr(st0, f)), f
        assert np.array_equal(back.mesh.F, st0.mesh.F) and np.array_equal(back.mesh.twin, st0.mesh.twin)
        st0 = nxt


def test_side_labels_refuse_a_torus():
    from teemesh.decomposition.analysis import side_labels
    from teemesh.errors import InvalidMeshError
    n = 4                                         # a 4 x 4 torus: no face loop separates it
    vid = lambda i, j: (i % n) * n + (j % n)      # noqa: E731
    F = [[vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)] for i in range(n) for j in range(n)]
    th = 2 * np.pi * np.arange(n) / n
    V = np.array([[(2 + np.cos(b)) * np.cos(a), (2 + np.cos(b)) * np.sin(a), np.sin(b)] for a in th for b in th])
    torus = QuadMesh(V, np.array(F))
    with pytest.raises(InvalidMeshError) as e:
        side_labels(torus, face_loops(torus))
    assert e.value.kind == "loop_not_separating"


def test_a_sliver_face_is_selected_by_a_square_around_its_centre():
    from teemesh.geometry.generic import zoom_points
    from teemesh.geometry.selection import select_faces
    from teemesh.tee.execute import Remembered
    ys = [0.0, 0.01, 0.02, 0.03]                 # three strips 2 wide and 0.01 high: finer than the grid
    uv = np.array([[x, y] for y in ys for x in (-0.99, 0.99)])
    F = np.array([[2 * k, 2 * k + 1, 2 * k + 3, 2 * k + 2] for k in range(3)])
    rem = Remembered(np.array([5, 6, 7]), np.arange(len(uv)), F, uv, uv[F].mean(axis=1))
    parts = encode_faces(PatchIndex(rem), np.array([6]))
    assert [got.tolist() for _, got in parts] == [[6]]
    loops = parts[0][0]
    assert len(loops) >= 2                        # zoomed into the gap between the centres
    assert select_faces(uv, F, zoom_points(loops), uv_centres=rem.uv_centres, validate=False).tolist() == [1]


@settings(max_examples=6)
@given(st.integers(2, 12), st.integers(0, 10_000), st.integers(0, 1), st.sampled_from(["1.1", "1.0"]))
def test_the_synthesised_mesh_is_the_executors_build(n, s, level, version):
    from teemesh.decomposition.compare import match_rows

    # verify checks the synthesis's own mesh instead of building again: it must be the executor's
    # build of the program text, bit for bit
    mesh = subdivided(n, s, level)
    try:
        dec = decompose(mesh, version=version, orders=2, seed=s)
    except DecompositionError:                 # a few grown meshes have no collapse sequence
        return
    out = rebuild_from_text(dec)
    assert np.array_equal(dec.rebuilt.F, out.F) and np.array_equal(dec.rebuilt.V.view(np.uint64), out.V.view(np.uint64))
    # the face map is kept up step by step: it is the from-scratch match of all quads
    assert np.array_equal(dec.face_map, match_rows(dec.vertex_map[mesh.F], out.F))
    for v in dec.variants:
        if v.program is not None:
            assert compare_meshes(mesh, v.build().mesh, v.vertex_map, v.face_map)["exact"]


@settings(max_examples=12)
@given(st.integers(2, 8), st.integers(0, 10_000), st.data())
def test_a_root_face_is_never_collapsed_and_seeds_the_program(n, s, data):
    """With ``root_face`` the pillow holds that face; the program still rebuilds the mesh exactly."""
    mesh = grow(n, s).mesh
    root = data.draw(st.integers(0, mesh.n_faces - 1))
    try:
        dec = decompose(mesh, root_face=root)
    except DecompositionError as e:                    # a root can leave no collapsible leaf
        assert "no leaf loop" in e.message
        return
    assert dec.complete and int(dec.face_map[root]) in (0, 1)        # a face of the pillow it starts on
    built = build(dec.program, dec.codebook, dec.seed).mesh
    assert compare_meshes(mesh, built, dec.vertex_map, dec.face_map)["exact"]
    r = root
    for col in dec.collapses:                           # follow the root through the collapses
        assert r not in col.loop.faces.tolist()
        r = int(col.face_map[r])
        assert r >= 0


def test_a_root_face_outside_the_mesh_is_a_clear_error():
    mesh = grow(3, 0).mesh
    for bad in (mesh.n_faces, -1, 1.5, True):
        with pytest.raises(DecompositionError, match="root face"):
            decompose(mesh, root_face=bad)


def test_hands_decomposed_from_the_wrist_start_on_pillows_of_one_place_and_shape():
    """The hands family's root face is its wrist end; from there every hand's seed pillow is the
    wrist's end quad (the default order ends on pillows of other places: mirrored, sideways)."""
    from teemesh.datasets import FAMILIES, make_mesh

    root = FAMILIES["hands"].root_face
    seeds = []
    for seed in range(3):
        mesh, _ = make_mesh("hands", seed)
        centres = mesh.V[mesh.F].mean(axis=1)
        assert np.argmin(centres[:, 2]) == root                  # the wrist end: the lowest face
        dec = decompose(mesh, root_face=root)
        assert int(dec.face_map[root]) in (0, 1)
        seeds.append(dec.seed.mesh.V - dec.seed.mesh.V[0])
    spread = max(np.abs(a - seeds[0]).max() for a in seeds)
    assert spread < 0.25 * np.abs(seeds[0]).max()                 # one quad, up to the hands' sizes


# -- pass 1 in bounded memory (issue 14) -----------------------------------------------

def _search_key(cols, stuck):
    return ([(c.level, c.loop.faces.tolist(), c.cap_side, c.base_faces.tolist()) for c in cols],
            None if stuck is None else (stuck[0], stuck[1]))


@pytest.mark.parametrize("spec", [(40, 2), (30, 2), (25, 3)])
def test_a_search_that_freezes_old_levels_finds_what_the_full_search_finds(spec, monkeypatch):
    from teemesh.decomposition import analysis, chain
    mesh = grow(*spec).mesh                         # (40, 2) and (30, 2) give up after 64 backtracks
    monkeypatch.setattr(analysis, "LIVE_LEVELS", 10**6)
    full = _search_key(*search(mesh, 64))
    monkeypatch.setattr(analysis, "LIVE_LEVELS", 2)
    monkeypatch.setattr(chain, "HELD", 0)
    monkeypatch.setattr(chain, "HELD_FACES", 0)
    cols, stuck = search(mesh, 64)
    assert _search_key(cols, stuck) == full
    for c in cols:                                  # every level's mesh is the collapse of the one before
        step = collapse(c.before, c.loop, keep=c.keep)
        assert np.array_equal(step.mesh.F, c.after.F) and np.array_equal(step.mesh.V, c.after.V)
        assert np.array_equal(step.vertex_map, c.vertex_map) and np.array_equal(step.face_map, c.face_map)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([0, 300, 10**5]))
def test_a_chain_gives_each_level_whatever_the_order_of_reads(seed, held_faces):
    from teemesh.decomposition import chain as levels
    from teemesh.decomposition.chain import HELD, ChainStep, mesh_chain
    levels.HELD_FACES, kept = held_faces, levels.HELD_FACES
    rng = np.random.default_rng(seed)
    cols, _ = search(grow(int(rng.integers(20, 60)), seed % 100).mesh, 64)
    meshes = [cols[0].before] + [collapse(c.before, c.loop, keep=c.keep).mesh for c in cols]
    chain = mesh_chain(meshes[0])
    for c in cols:
        chain.extend(ChainStep(c.loop, c.keep))
    try:
        for k in rng.integers(0, len(meshes), size=3 * len(meshes)):      # walks forwards and backwards
            got = chain.mesh(int(k))
            assert np.array_equal(got.F, meshes[k].F) and np.array_equal(got.V, meshes[k].V)
            assert np.array_equal(got.twin, meshes[k].twin)
            held = sum(meshes[j].n_faces for j in chain.held)
            assert held == chain.held_faces and (len(chain.held) <= HELD or held <= held_faces)
            assert int(k) in chain.held or int(k) in (0, len(chain))          # the level read last is held
        chain.truncate(len(meshes) // 2)
        assert len(chain) == len(meshes) // 2 and np.array_equal(chain.mesh(len(chain)).F, meshes[len(chain)].F)
        assert chain.held_faces == sum(meshes[j].n_faces for j in chain.held)
        assert max(chain.held, default=0) < len(chain)
    finally:
        levels.HELD_FACES = kept


# -- pass 2 keeps a remembered patch only until its last selection (issue 14) ------------

@settings(max_examples=12, deadline=None)
@given(st.integers(5, 40), st.integers(0, 50), st.integers(0, 2))
def test_remembered_patches_are_kept_exactly_until_their_last_selection(n, s, level):
    from teemesh.decomposition.synthesize import selection_steps
    mesh = grow(n, s).mesh
    for _ in range(level):
        mesh = catmull_clark(mesh)
    cols, stuck = search(mesh, 64)
    assume(stuck is None)
    dec = decompose(mesh)                          # it would fail on a patch dropped too early
    uses = selection_steps(list(cols)[::-1])
    last = {p: js[-1] for p, js in uses.items()}
    used: dict[int, int] = {}
    for e in dec.extrusions:
        for p, _ in e.selections:
            used[p] = max(used.get(p, 0), e.number)
            assert last[p] >= e.number and e.number in uses[p]     # kept while selected on
    for p, j in last.items():                      # and the last step named does select on it,
        e = dec.extrusions[j - 1]                  # unless it continues the one before instead
        assert e.continuation or used.get(p) == j, (p, j)


def test_the_collapses_a_search_returns_keep_meshes_not_its_loop_book():
    import gc
    from teemesh.decomposition.analysis import LoopBook
    mesh = catmull_clark(grow(12, 3).mesh)
    cols, stuck = search(mesh, 64)
    assert stuck is None
    gc.collect()
    assert not [o for o in gc.get_objects() if type(o) is LoopBook]          # its (L, m) labels are let go
    chain = cols[0].chain
    assert all(isinstance(chain.state(k), QuadMesh) for k in (0, len(chain) // 2, len(chain)))
    for c in cols[::-1]:                                                     # pass 2's walk, backwards
        step = collapse(c.before, c.loop, keep=c.keep)
        assert np.array_equal(step.mesh.F, c.after.F) and np.array_equal(step.mesh.V, c.after.V)
        assert np.array_equal(step.mesh.twin, c.after.twin)


@pytest.mark.parametrize("budget", [1, 300])
def test_remembered_patches_let_go_are_remembered_again_with_the_same_bits(budget, monkeypatch):
    from teemesh.decomposition import synthesize as syn
    from teemesh.geometry.records import records_checksum
    mesh = catmull_clark(grow(12, 1).mesh)
    want = decompose(mesh, orders=2)
    held, step = [], syn.Synthesis.step

    def counted(self, j, col):
        step(self, j, col)
        held.append((self.held_faces, len(self.memory), sum(len(r.faces) for r in self.memory.values()),
                     all(j + 1 in self.uses[p] for p in self.memory)))

    monkeypatch.setattr(syn, "HELD_PATCH_FACES", budget)
    monkeypatch.setattr(syn.Synthesis, "step", counted)
    got = decompose(mesh, orders=2)
    assert [v.program for v in got.variants] == [v.program for v in want.variants]
    assert records_checksum(got.codebook) == records_checksum(want.codebook)
    # over the budget only with one patch, or with patches the next step may read
    assert all(f == total and (f <= budget or n == 1 or mine) for f, n, total, mine in held)
    assert max(n for _, n, _, _ in held) >= 1


def test_held_patches_let_go_the_one_read_furthest_ahead_never_the_steps_own(monkeypatch):
    from collections import OrderedDict
    from types import SimpleNamespace
    from teemesh.decomposition import synthesize as syn
    S = syn.Synthesis
    fake = SimpleNamespace(memory=OrderedDict(), index={}, held_faces=0, j=5,
                           uses={1: [5, 9], 2: [6], 3: [2, 5, 7], 4: [8], 6: [5], 7: [5]})
    fake.next_use = lambda p: S.next_use(fake, p)
    fake.forget = lambda p: S.forget(fake, p)
    fake.make_room = lambda faces: S.make_room(fake, faces)
    monkeypatch.setattr(syn, "HELD_PATCH_FACES", 30)
    for p in (1, 2, 3, 4):
        S.hold(fake, p, SimpleNamespace(faces=np.zeros(10)))
    assert list(fake.memory) == [1, 3, 4] and fake.held_faces == 30        # 2, next read at 6, let go
    S.hold(fake, 6, SimpleNamespace(faces=np.zeros(10)))
    assert list(fake.memory) == [1, 3, 6]                                  # 4 (at 8), not 1 or 3 (at 5)
    S.hold(fake, 7, SimpleNamespace(faces=np.zeros(10)))
    assert list(fake.memory) == [1, 3, 6, 7] and fake.held_faces == 40     # step 5's own: over the budget
    fake.j = 6
    S.hold(fake, 2, SimpleNamespace(faces=np.zeros(25)))
    assert list(fake.memory) == [2] and fake.held_faces == 25     # 6 and 7 (never again), 1 (at 9), 3 (at 7)

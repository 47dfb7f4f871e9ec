"""Whole-mesh decomposition into TEE (issue 5, first cut): round trips through
the text, the checker and the executor."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from teemesh.decompose import DecompositionError, compare_meshes, decompose, leaf_loops
from teemesh.mesh import QuadMesh, check_feq, cube, extrude, grow, pillow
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
    assert dec.dag == {1: (0,)}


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

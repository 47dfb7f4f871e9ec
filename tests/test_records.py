"""Recorded extrusions: reproduction, invariance, transfer to other patches, on-disk form."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from teemesh.errors import CollapseError, InvalidMeshError, NotDiskError
from teemesh.geometry.records import (ExtrusionRecord, RecordError, apply_extrusion, load_records, locate,
                                      record_extrusion, records_from_json, records_to_json, save_records)
from teemesh.mesh import QuadMesh, catmull_clark, check_feq, cube, extrude, face_loops, grow
from meshes import grid_cube
from teemesh.mesh.shapes import random_disk_patch


def rebuilt_map(mesh, loop, cap_side, col, applied):
    """Map every vertex of ``mesh`` to its counterpart after record + collapse + apply."""
    kept, gone = (loop.rail_a, loop.rail_b) if cap_side == "b" else (loop.rail_b, loop.rail_a)
    vmap = col.vertex_map.copy()
    copy_of = np.full(applied.mesh.n_vertices, -1, dtype=np.int64)
    copy_of[applied.outer_rail] = applied.cap_rail
    vmap[gone] = copy_of[col.vertex_map[kept]]
    return vmap


def bbox_diag(V):
    return float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))


def recordable_loop(rec_mesh, seed):
    """A random loop of the mesh that can be collapsed, and a cap side."""
    rng = np.random.default_rng(seed)
    loops = face_loops(rec_mesh)
    for k in rng.permutation(len(loops)):
        side = "a" if rng.random() < 0.5 else "b"
        try:
            return loops.loop(int(k)), side, record_extrusion(rec_mesh, loops.loop(int(k)), cap_side=side)
        except (CollapseError, NotDiskError, InvalidMeshError):   # InvalidMeshError: degenerate geometry
            continue
    return None


grown = st.builds(lambda seed, n: grow(n, seed, max_patch=6, offset=0.4).mesh,
                  st.integers(0, 2**31 - 1), st.integers(1, 10))


@settings(max_examples=40)
@given(grown, st.integers(0, 2**31 - 1))
def test_record_then_apply_reproduces_the_mesh(mesh, seed):
    found = recordable_loop(mesh, seed)
    assume(found is not None)
    loop, side, (record, col, base_faces, ref) = found
    record.validate()
    applied = apply_extrusion(col.mesh, base_faces, record, ref)
    vmap = rebuilt_map(mesh, loop, side, col, applied)
    err = np.abs(applied.mesh.V[vmap] - mesh.V).max()
    assert err <= 1e-9 * bbox_diag(mesh.V)
    # identical connectivity: every old face is a new face under the vertex map
    old = {tuple(np.roll(r, -int(np.argmin(r)))) for r in vmap[mesh.F]}
    new = {tuple(np.roll(r, -int(np.argmin(r)))) for r in applied.mesh.F}
    assert old == new


@settings(max_examples=25)
@given(grown, st.integers(0, 2**31 - 1), st.floats(0.2, 5.0))
def test_apply_is_invariant_to_rigid_motion_and_scale(mesh, seed, scale):
    found = recordable_loop(mesh, seed)
    assume(found is not None)
    _, _, (record, col, base_faces, ref) = found
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    shift = rng.normal(size=3)
    moved = col.mesh.copy_with(scale * col.mesh.V @ Q.T + shift)
    a = apply_extrusion(col.mesh, base_faces, record, ref).mesh.V
    b = apply_extrusion(moved, base_faces, record, ref).mesh.V
    assert np.abs(scale * a @ Q.T + shift - b).max() <= 1e-9 * bbox_diag(b)


def box_record(height=0.5):
    """The record of extruding the cube's top face by ``height``."""
    res = extrude(cube(), [1], offset=height)
    record, col, base, ref = record_extrusion(res.mesh, res.loop)
    return record


def faces_on_top(mesh):
    """Faces of a subdivided cube lying in the plane z = 1."""
    return np.flatnonzero(np.all(np.isclose(mesh.V[mesh.F][:, :, 2], 1.0), axis=1))


def block(mesh, k):
    """A k x k block of top faces in the corner x, y >= 0 (mesh = a subdivided cube)."""
    top = faces_on_top(mesh)
    centres = mesh.V[mesh.F[top]].mean(axis=1)
    size = np.sort(np.unique(np.round(centres[:, 0], 9)))
    pick = (centres[:, 0] <= size[k - 1] + 1e-9) & (centres[:, 1] <= size[k - 1] + 1e-9)
    return top[pick]


def quad_normals(V, F):
    return np.cross(V[F[:, 2]] - V[F[:, 0]], V[F[:, 3]] - V[F[:, 1]])


def assert_not_inverted(res, patch_normal):
    V, F = res.mesh.V, res.mesh.F
    n = quad_normals(V, F[res.cap_faces])
    assert (n @ patch_normal > 0).all()
    # no folded quad anywhere: each corner's cross product agrees with the face normal
    allf = quad_normals(V, F)
    for i in range(4):
        a, b, c = V[F[:, (i - 1) % 4]], V[F[:, i]], V[F[:, (i + 1) % 4]]
        assert ((np.cross(b - a, c - b) * allf).sum(axis=1) > 0).all()


@pytest.mark.parametrize("n,k", [(1, 1), (2, 2), (4, 3), (6, 5)])
def test_box_record_transfers_to_square_patches(n, k):
    """1, 4, 9 and 25 faces of a flat cube side take the box's shape at their own size."""
    record = box_record(0.5)
    mesh = QuadMesh(*grid_cube(n))
    faces = block(mesh, k)
    assert len(faces) == k * k
    ring = np.unique(mesh.F[faces])
    ref = int(ring[np.argmin(mesh.V[ring, 0] + mesh.V[ring, 1])])
    res = apply_extrusion(mesh, faces, record, ref)
    assert check_feq(res.mesh.V, res.mesh.F).feq
    assert_not_inverted(res, np.array([0, 0, 1.0]))
    # the cap rises by the record's height relative to the patch size
    side = k / n
    assert np.allclose(res.mesh.V[res.cap_rail][:, 2], 1.0 + 0.5 * side, atol=1e-9)
    cap_vertices = np.unique(res.mesh.F[res.cap_faces])
    assert np.allclose(res.mesh.V[cap_vertices][:, 2], 1.0 + 0.5 * side, atol=1e-9)


@settings(max_examples=20)
@given(st.integers(0, 2**31 - 1), st.integers(2, 8))
def test_box_record_on_irregular_patches_gives_feq(seed, size):
    record = box_record(0.3)
    mesh = catmull_clark(grow(4, seed, offset=0.4).mesh, 1)
    faces = random_disk_patch(mesh, np.random.default_rng(seed), size)
    res = apply_extrusion(mesh, faces, record, int(res_boundary(mesh, faces).min()))
    assert check_feq(res.mesh.V, res.mesh.F).feq
    assert np.isfinite(res.mesh.V).all()
    assert len(res.loop) == len(res_boundary(mesh, faces))


def res_boundary(mesh, faces):
    from teemesh.mesh import patch_boundary
    return mesh.tail(patch_boundary(mesh, faces)[1])


def test_reference_vertex_must_be_on_the_boundary():
    record = box_record()
    mesh = QuadMesh(*grid_cube(2))
    faces = block(mesh, 1)
    with pytest.raises(NotDiskError) as e:
        apply_extrusion(mesh, faces, record, ref_vertex=10**6)
    assert e.value.reason == "bad_reference"


def test_locate_vertices_and_outside_points():
    record = box_record()
    tri, lam = locate(record.uv, record.triangles, record.uv)
    recon = np.einsum("qk,qkc->qc", lam, record.uv[record.triangles[tri]])
    assert np.allclose(recon, record.uv, atol=1e-12)
    far = np.array([[2.0, 0.0], [0.0, -3.0]])
    tri, lam = locate(record.uv, record.triangles, far)
    assert (lam >= 0).all() and np.allclose(lam.sum(axis=1), 1.0)


def test_records_round_trip_npz_and_json(tmp_path):
    recs = [box_record(0.2), box_record(0.7)]
    path = tmp_path / "cb.npz"
    save_records(path, recs, meta={"k": 2})
    back, meta = load_records(path)
    assert meta == {"k": 2} and len(back) == 2
    for a, b in zip(recs, back):
        assert a.scale == b.scale
        for f in ("uv", "triangles", "displacement", "frames", "angles", "extended_V", "extended_F"):
            assert np.array_equal(getattr(a, f), getattr(b, f))
    again = records_from_json(records_to_json(recs))
    assert all(np.array_equal(a.displacement, b.displacement) for a, b in zip(recs, again))


def test_broken_record_files_raise_record_error(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(RecordError):
        load_records(bad)
    with pytest.raises(RecordError):
        records_from_json("{\"format\": \"nope\"}")
    rec = box_record()
    broken = ExtrusionRecord(rec.uv, rec.triangles + 10**6, rec.displacement, rec.frames, rec.angles,
                             rec.scale, rec.extended_V, rec.extended_F)
    with pytest.raises(RecordError):
        broken.validate()


def test_save_is_deterministic_and_checksummed(tmp_path):
    from teemesh.geometry.records import records_checksum
    recs = [box_record(0.2), box_record(0.4)]
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    save_records(a, recs)
    save_records(b, recs)
    assert a.read_bytes() == b.read_bytes()
    assert records_checksum(recs) == records_checksum(load_records(a)[0])
    assert records_checksum(recs) != records_checksum(recs[::-1])


def test_integer_fields_are_int32_in_memory_and_int64_in_files_and_checksums(tmp_path):
    from teemesh.geometry.records import records_checksum
    recs = [box_record(0.2), box_record(0.4)]
    assert all(r.triangles.dtype == np.int32 and r.extended_F.dtype == np.int32 for r in recs)
    wide = [ExtrusionRecord(r.uv, r.triangles.astype(np.int64), r.displacement, r.frames, r.angles, r.scale,
                            r.extended_V, r.extended_F.astype(np.int64)) for r in recs]
    assert records_checksum(wide) == records_checksum(recs)
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    save_records(a, recs)
    save_records(b, wide)
    assert a.read_bytes() == b.read_bytes()                     # the file's integers are int64 either way
    with np.load(a, allow_pickle=False) as z:
        assert z["triangles"].dtype == np.int64 and z["extended_F"].dtype == np.int64
    back, _ = load_records(a)
    assert all(r.triangles.dtype == np.int32 and r.extended_F.dtype == np.int32 for r in back)
    doc = records_to_json(recs).replace('"triangles": [[', '"triangles": [[2147483648, 0, 0], [', 1)
    with pytest.raises(RecordError, match="beyond int32"):
        records_from_json(doc)


def test_frame_normal_fallback_is_the_spec_vector():
    # SPEC 10.4: a patch of zero area has no vertex or summed normal: n = t x e,
    # e = (1, 0, 0) if |t.x| < 0.9 else (0, 1, 0)
    from teemesh.geometry.patches import boundary_frames

    V = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]])
    R = boundary_frames(V, np.array([[0, 1, 2, 3]]), np.array([0, 1, 2, 3]))
    t, n = R[0][:, 0], R[0][:, 1]
    assert np.array_equal(t, [-1.0, 0, 0]) and np.array_equal(n, np.cross(t, [0.0, 1, 0]))
    for Rj in R:
        assert np.allclose(Rj.T @ Rj, np.eye(3)) and np.allclose(Rj[:, 2], np.cross(Rj[:, 1], Rj[:, 0]))
    # a flat square keeps its vertex normals
    V = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    R = boundary_frames(V, np.array([[0, 1, 2, 3]]), np.array([0, 1, 2, 3]))
    assert np.allclose(R[:, :, 1], [0, 0, 1])

"""The executor: continuation, remembering, selection, seeds, errors."""

import numpy as np
import pytest

from teemesh.geometry.generic import quantize_loop
from teemesh.geometry.records import record_extrusion
from teemesh.geometry.selection import selection_boundary_uv
from teemesh.mesh import check_feq, cube, extrude
from teemesh.tee import check
from teemesh.tee.execute import BuildError, Seed, build, mesh_checksum, remember
from teemesh.tee.limits import Limits


def box(h):
    res = extrude(cube(), [1], offset=h)
    return record_extrusion(res.mesh, res.loop)[0]


CODEBOOK = [box(0.3), box(0.6)]


def run(text, codebook=CODEBOOK, **kw):
    res = check(text)
    assert res.valid, res.diagnostics
    return build(res.program, codebook, **kw)


def test_continuation_stacks_boxes_on_the_pillow():
    out = run("%TEE 1.1\n%seed pillow\nE0 E1 E0\n")
    assert (out.mesh.n_vertices, out.mesh.n_faces) == (16, 14)
    assert check_feq(out.mesh.V, out.mesh.F).feq
    assert np.allclose(np.unique(out.mesh.V[:, 2]), [0.0, 0.3, 0.9, 1.2])
    assert [len(s.loop) for s in out.steps] == [4, 4, 4]


def test_same_program_same_bits():
    a = run("%TEE 1.1\n%seed cube\nE1 E0 E1\n").mesh
    b = run("%TEE 1.1\n%seed cube\nE1 E0 E1\n").mesh
    assert np.array_equal(a.V.view(np.uint64), b.V.view(np.uint64)) and np.array_equal(a.F, b.F)


def loop_for(mesh, faces_global, remembered):
    """The sv ids that select ``faces_global`` from a remembered patch."""
    local = np.flatnonzero(np.isin(remembered.faces, faces_global))
    uv = selection_boundary_uv(remembered.uv, remembered.F, local, remembered.uv_centres)
    return quantize_loop(uv)


def test_selection_of_a_sub_patch_from_a_remembered_extrusion():
    # Three boxes; remember the second, then extrude one of its loop faces sideways.
    first = run("%TEE 1.1\n%seed pillow\nE0 E1 P2 Re\n")
    rem = remember(first.mesh, np.concatenate([first.steps[1].cap_faces, first.steps[1].loop.faces]),
                    int(first.steps[1].outer_rail[0]))
    target = first.steps[1].loop.faces[:1]
    ids = loop_for(first.mesh, target, rem)
    out = run(f"%TEE 1.1\n%seed pillow\nE0 E1 P2 Re gp P2 sv {' '.join(map(str, ids))} E0\n")
    assert check_feq(out.mesh.V, out.mesh.F).feq
    assert np.array_equal(out.steps[2].cap_faces, target)
    assert out.mesh.n_faces == first.mesh.n_faces + 4


def test_selection_from_the_seed_rest():
    # P0 of the cube seed is the cube minus its top face; select one side face.
    seed_rest = remember(cube(), np.array([0, 2, 3, 4, 5]), 4)
    ids = loop_for(cube(), np.array([2]), seed_rest)
    out = run(f"%TEE 1.1\n%seed cube\nE0 gp P0 sv {' '.join(map(str, ids))} E1\n")
    assert np.array_equal(out.steps[1].cap_faces, [2])
    assert check_feq(out.mesh.V, out.mesh.F).feq


BIG = " ".join(map(str, quantize_loop(0.97 * np.c_[np.cos(np.arange(16) * np.pi / 8), np.sin(np.arange(16) * np.pi / 8)])))


def test_errors_point_at_the_step():
    with pytest.raises(BuildError) as e:        # the regularised union is the whole mesh
        run(f"%TEE 1.1\n%seed pillow\nE0 P1 Re\ngp P0 sv {BIG}\ngp P1 sv {BIG} E0\n")
    assert e.value.diagnostic.code == "TEE-E091" and e.value.diagnostic.line == 5
    with pytest.raises(BuildError) as e:
        run("%TEE 1.1\n%seed pillow\nE0 E1\n", codebook=CODEBOOK[:1])
    assert e.value.diagnostic.code == "TEE-E060" and e.value.diagnostic.col == 4
    with pytest.raises(BuildError) as e:
        run("%TEE 1.1\n%seed pillow\nE0 E0 E0\n", limits=Limits(max_output_faces=11))
    assert e.value.diagnostic.code == "TEE-E084"


def test_mesh_seed_checksum_and_start_patch():
    base = run("%TEE 1.1\n%seed cube\nE0\n").mesh
    sha = mesh_checksum(base)[len("sha256:"):]
    out = run(f"%TEE 1.1\n%seed mesh sha256:{sha} faces 2 ref 0\nE1\n", seed=Seed(base, (), 0))
    assert out.mesh.n_faces == base.n_faces + 4 and check_feq(out.mesh.V, out.mesh.F).feq
    with pytest.raises(BuildError) as e:
        run(f"%TEE 1.1\n%seed mesh sha256:{'0' * 64} faces 2 ref 0\nE1\n", seed=Seed(base, (), 0))
    assert e.value.diagnostic.code == "TEE-E094"
    with pytest.raises(BuildError) as e:
        run(f"%TEE 1.1\n%seed mesh sha256:{sha} faces 2 ref 6\nE1\n", seed=Seed(base, (), 0))
    assert e.value.diagnostic.code == "TEE-E094"

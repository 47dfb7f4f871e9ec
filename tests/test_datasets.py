"""Generated FEQ datasets (issue 6 part 1): families, manifests, splits, folder intake, CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from teemesh.cli import main
from teemesh.datasets import FAMILIES, DatasetError, assign_splits, generate_dataset, intake_folder, load_manifest, \
    make_mesh
from teemesh.datasets.manifest import FORMAT, held_out_fractions, mesh_seed, meshes_sha256, obj_bytes
from teemesh.datasets.skeleton import extrude_bone, grid_block, rotation
from teemesh.decomposition import compare_meshes, decompose
from teemesh.errors import TeemeshError
from teemesh.mesh import check_feq, collapse, extrude, grow
from teemesh.mesh.shapes import random_disk_patch
from teemesh.mesh.io import read_mesh

FAMILY_NAMES = sorted(FAMILIES)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# -- skeleton ------------------------------------------------------------------------------

def test_grid_block_is_feq_with_named_sides():
    block = grid_block((4, 1, 3), (2.0, 0.5, 1.5))
    mesh = block.mesh
    assert mesh.n_faces == 2 * (4 * 1 + 4 * 3 + 1 * 3)
    assert check_feq(mesh.V, mesh.F).feq
    top = block.cells(2, 1, slice(None), slice(None))
    assert np.allclose(mesh.V[mesh.F[top]][..., 2], 1.5)
    # outward: the top faces' normals point up
    Q = mesh.V[mesh.F[top]]
    n = np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1])
    assert (n[:, 2] > 0).all()


def test_extrude_bone_moves_the_cap_rigidly_and_collapses_back():
    block = grid_block((2, 2, 2), (1.0, 1.0, 1.0))
    faces = block.cells(2, 1, slice(None), slice(None))
    R = rotation((1.0, 0.0, 0.0), 0.3)
    res = extrude_bone(block.mesh, faces, translation=(0.0, 0.0, 0.5), rotate=R, scale=0.5)
    cap = np.unique(res.mesh.F[res.cap_faces])
    before = extrude(block.mesh, faces).mesh.V[cap]          # same ids, cap not moved
    c = before.mean(axis=0)
    assert np.allclose(res.mesh.V[cap], c + [0.0, 0.0, 0.5] + 0.5 * (before - c) @ R.T)
    assert check_feq(res.mesh.V, res.mesh.F).feq
    assert np.array_equal(collapse(res.mesh, res.loop).mesh.F, block.mesh.F)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(min_value=0, max_value=12), seed=seeds, angle=st.floats(-1.0, 1.0),
       scale=st.floats(0.3, 1.5), t=st.tuples(*[st.floats(-1.0, 1.0)] * 3))
def test_extrude_bone_on_grown_meshes(n, seed, angle, scale, t):
    mesh = grow(n, seed % 1000).mesh
    faces = random_disk_patch(mesh, np.random.default_rng(seed), max_faces=4)
    R = rotation((0.3, -0.5, 0.8), angle)
    res = extrude_bone(mesh, faces, translation=t, rotate=R, scale=scale)
    plain = extrude(mesh, faces)
    assert np.array_equal(res.mesh.F, plain.mesh.F)              # the topology of a plain extrusion
    cap = np.unique(res.mesh.F[res.cap_faces])
    other = np.setdiff1d(np.arange(res.mesh.n_vertices), cap)
    assert np.array_equal(res.mesh.V[other], plain.mesh.V[other])
    c = plain.mesh.V[cap].mean(axis=0)
    assert np.allclose(res.mesh.V[cap], c + np.asarray(t) + scale * (plain.mesh.V[cap] - c) @ R.T)
    back = collapse(res.mesh, res.loop).mesh
    assert np.array_equal(back.F, mesh.F)
    rail = np.unique(mesh.F[faces])
    assert np.array_equal(np.delete(back.V, rail, axis=0), np.delete(mesh.V, rail, axis=0))


# -- families ------------------------------------------------------------------------------

@pytest.mark.parametrize("family", FAMILY_NAMES)
@settings(max_examples=8, deadline=None)
@given(seed=seeds)
def test_family_meshes_are_feq_and_params_rebuild_them(family, seed):
    mesh, params = make_mesh(family, seed)
    report = check_feq(mesh.V, mesh.F)
    assert report.feq, report.violation
    # no coincident vertices, no flat faces, outward (positive enclosed volume)
    diag = np.linalg.norm(np.ptp(mesh.V, axis=0))
    nearest, _ = cKDTree(mesh.V).query(mesh.V, k=2)
    assert nearest[:, 1].min() > 1e-3 * diag
    Q = mesh.V[mesh.F]
    normals = np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1])
    assert np.linalg.norm(normals, axis=1).min() > 1e-6 * diag**2
    assert (normals * Q.mean(axis=1)).sum() > 0
    json.dumps(params)                                       # plain JSON values
    again, params2 = make_mesh(family, seed + 1, **params)   # the parameters alone fix the mesh
    assert params2 == params
    assert np.array_equal(again.F, mesh.F) and np.array_equal(again.V, mesh.V)


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_family_meshes_roundtrip_exactly(family):
    for i in range(5):                                       # the first meshes of `teemesh dataset FAMILY`
        mesh, _ = make_mesh(family, mesh_seed(0, i))
        dec = decompose(mesh)
        cmp = compare_meshes(mesh, dec.build().mesh, dec.vertex_maps[0])
        assert cmp["exact"], (family, i, cmp)


def test_make_mesh_rejects_unknown_names():
    with pytest.raises(TeemeshError, match="unknown family"):
        make_mesh("dragons", 0)
    with pytest.raises(TeemeshError, match="unknown parameter 'wings'"):
        make_mesh("hands", 0, wings=2)
    with pytest.raises(TeemeshError, match="must be a list of 4 numbers"):
        make_mesh("hands", 0, bend=0.5)
    with pytest.raises(TeemeshError, match="must be a number"):
        make_mesh("bodies", 0, head_scale=[1.0])
    with pytest.raises(TeemeshError, match="non-negative integer"):
        make_mesh("trees", -1)


def test_hand_parameters_change_the_shape():
    mesh, params = make_mesh("hands", 3)
    longer, _ = make_mesh("hands", 3, finger_lengths=[2 * x for x in params["finger_lengths"]])
    assert longer.F.tolist() == mesh.F.tolist()
    assert longer.V[:, 2].max() > mesh.V[:, 2].max() + 0.5


# -- splits and manifests ------------------------------------------------------------------

@given(n=st.integers(min_value=1, max_value=300), seed=seeds)
def test_splits_are_fixed_by_seed_with_the_fractions(n, seed):
    a = assign_splits(n, seed)
    assert a == assign_splits(n, seed) and len(a) == n
    counts = {s: a.count(s) for s in ("train", "val", "test")}
    assert sum(counts.values()) == n
    if n >= 3:
        assert counts["val"] >= 1 and counts["test"] >= 1
    if n >= 20:
        assert abs(counts["train"] - 0.8 * n) <= 2 and abs(counts["val"] - 0.1 * n) <= 1


@given(n=st.integers(min_value=3, max_value=300), val=st.integers(0, 40), test=st.integers(0, 40), seed=seeds)
def test_held_out_counts_are_exact(n, val, test, seed):
    if max(1, val) + max(1, test) >= n:         # at least one each is held out (n >= 3)
        with pytest.raises(DatasetError, match="leaving none to train on"):
            held_out_fractions(n, val, test)
        return
    f = held_out_fractions(n, val, test)
    a = assign_splits(n, seed, f)
    assert (a.count("val"), a.count("test")) == (max(1, val), max(1, test))
    assert a.count("train") >= 1 and abs(sum(f.values()) - 1) < 1e-12
    assert held_out_fractions(n) == {"train": 0.8, "val": 0.1, "test": 0.1}


def test_a_larger_dataset_of_one_seed_holds_the_same_meshes(tmp_path):
    small = generate_dataset("hands", 3, 5, tmp_path / "a")
    big = generate_dataset("hands", 8, 5, tmp_path / "b", val=2, test=1)
    assert [e["sha256"] for e in big["meshes"][:3]] == [e["sha256"] for e in small["meshes"]]
    counts = [e["split"] for e in big["meshes"]]
    assert (counts.count("val"), counts.count("test")) == (2, 1)
    assert load_manifest(tmp_path / "b")["split_fractions"] == {"train": 5 / 8, "val": 2 / 8, "test": 1 / 8}


def test_splits_depend_on_the_seed():
    assert assign_splits(100, 0) != assign_splits(100, 1)


def test_generate_dataset_manifest_schema_and_same_bytes(tmp_path):
    m = generate_dataset("hands", 4, 7, tmp_path / "a")
    generate_dataset("hands", 4, 7, tmp_path / "b")
    assert _files(tmp_path / "a") == _files(tmp_path / "b")
    generate_dataset("hands", 4, 8, tmp_path / "c")
    assert _files(tmp_path / "a") != _files(tmp_path / "c")
    loaded = load_manifest(tmp_path / "a")
    assert loaded == m
    assert m["format"] == FORMAT and m["family"] == "hands" and m["seed"] == 7 and m["n"] == 4
    assert m["levels"] == 0 and m["split_fractions"] == {"train": 0.8, "val": 0.1, "test": 0.1}
    assert m["sha256"] == meshes_sha256(m["meshes"]) and "rejected" not in m
    assert [e["name"] for e in m["meshes"]] == [f"hands_{i:04d}" for i in range(4)]
    for entry in m["meshes"]:
        V, F = read_mesh(tmp_path / "a" / entry["file"])
        assert check_feq(V, F).feq and len(F) == entry["faces"]
        assert entry["split"] in ("train", "val", "test") and entry["family"] == "hands"
        assert make_mesh("hands", entry["seed"])[1] == entry["params"]
    assert [e["split"] for e in m["meshes"]] == assign_splits(4, 7)


def test_same_bytes_from_another_process(tmp_path):
    env = {**os.environ, "TEEMESH_PROGRESS": "0", "PYTHONHASHSEED": "123"}
    proc = subprocess.run([sys.executable, "-m", "teemesh", "dataset", "trees", "--n", "3", "--seed", "5",
                           "--out", str(tmp_path / "cli")], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    generate_dataset("trees", 3, 5, tmp_path / "api")
    assert _files(tmp_path / "cli") == _files(tmp_path / "api")


def test_levels_subdivide_and_stay_feq(tmp_path):
    m = generate_dataset("hands", 1, 0, tmp_path / "l1", levels=1)
    base, _ = make_mesh("hands", m["meshes"][0]["seed"])
    assert m["levels"] == 1 and m["meshes"][0]["faces"] == 4 * base.n_faces
    V, F = read_mesh(tmp_path / "l1" / m["meshes"][0]["file"])
    assert check_feq(V, F).feq


def test_load_manifest_rejects_edits_and_missing_files(tmp_path):
    generate_dataset("hands", 2, 0, tmp_path / "d")
    path = tmp_path / "d" / "manifest.json"
    m = json.loads(path.read_text())
    m["meshes"][0]["split"] = "val" if m["meshes"][0]["split"] != "val" else "train"
    path.write_text(json.dumps(m))
    with pytest.raises(DatasetError, match="sha256 does not match"):
        load_manifest(tmp_path / "d")
    m["meshes"][0]["split"] = "holdout"
    path.write_text(json.dumps(m))
    with pytest.raises(DatasetError, match="split 'holdout'"):
        load_manifest(tmp_path / "d")
    path.write_text("{not json")
    with pytest.raises(DatasetError, match="not readable JSON"):
        load_manifest(tmp_path / "d")
    generate_dataset("hands", 2, 0, tmp_path / "e")
    (tmp_path / "e" / "hands_0001.obj").unlink()
    with pytest.raises(DatasetError, match="does not exist"):
        load_manifest(tmp_path / "e")
    with pytest.raises(DatasetError, match="no manifest"):
        load_manifest(tmp_path / "nowhere")


def test_generate_refuses_a_non_empty_folder_without_force(tmp_path):
    out = tmp_path / "d"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    with pytest.raises(DatasetError, match="not empty"):
        generate_dataset("hands", 1, 0, out)
    generate_dataset("hands", 1, 0, out, force=True)
    assert (out / "mine.txt").read_text() == "keep me" and (out / "manifest.json").exists()


# -- folder intake -------------------------------------------------------------------------

def _user_folder(tmp_path):
    src = tmp_path / "user"
    src.mkdir()
    mesh, _ = make_mesh("hands", 0)
    (src / "good.obj").write_bytes(obj_bytes(mesh.V, mesh.F))
    tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n"
    (src / "tetra.obj").write_text(tri)
    opened = mesh.F[:-1]
    used = np.unique(opened)
    remap = np.full(mesh.n_vertices, -1)
    remap[used] = np.arange(len(used))
    (src / "open.obj").write_bytes(obj_bytes(mesh.V[used], remap[opened]))
    (src / "broken.off").write_text("OFF\n3 1\n")
    (src / "notes.txt").write_text("not a mesh")
    return src


def test_intake_keeps_feq_meshes_and_says_why_others_were_rejected(tmp_path):
    m = intake_folder(_user_folder(tmp_path), tmp_path / "out")
    assert m["family"] == "folder" and m["n"] == 1
    assert m["meshes"][0]["name"] == "good" and m["meshes"][0]["params"] == {"source": "good.obj"}
    rejected = {r["file"]: r for r in m["rejected"]}
    assert set(rejected) == {"tetra.obj", "open.obj", "broken.off"}
    assert rejected["tetra.obj"]["kind"] == "not_quad" and rejected["tetra.obj"]["where"]["face"] == 0
    assert rejected["open.obj"]["kind"] == "open_boundary" and "edge" in rejected["open.obj"]["where"]
    assert rejected["broken.off"]["kind"] == "unreadable"
    assert all(r["reason"] for r in m["rejected"])
    assert load_manifest(tmp_path / "out") == m
    V, F = read_mesh(tmp_path / "out" / "good.obj")
    W, G = read_mesh(tmp_path / "user" / "good.obj")
    assert np.array_equal(V, W) and np.array_equal(F, G)


# -- command line --------------------------------------------------------------------------

def test_cli_generates_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "hands"
    assert main(["dataset", "hands", "--n", "3", "--seed", "1", "--out", str(out)]) == 0
    assert "3 hands meshes" in capsys.readouterr().out
    before = _files(out)
    assert main(["dataset", "hands", "--n", "3", "--seed", "2", "--out", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err and _files(out) == before
    assert main(["dataset", "hands", "--n", "3", "--seed", "2", "--out", str(out), "--force", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n"] == 3 and summary["sha256"] == load_manifest(out)["sha256"]
    assert _files(out) != before
    assert main(["dataset", "hands", "--n", "6", "--val", "2", "--test", "1", "--out", str(tmp_path / "h6"),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["splits"] == {"train": 3, "val": 2, "test": 1}


@pytest.mark.parametrize("argv, message", [
    (["dataset", "dragons", "--out", "X"], "unknown family"),
    (["dataset", "--out", "X"], "either FAMILY or --from"),
    (["dataset", "hands", "--from", "Y", "--out", "X"], "either FAMILY or --from"),
    (["dataset", "hands", "--n", "0", "--out", "X"], "--n must be a positive integer"),
    (["dataset", "hands", "--n", "4", "--val", "2", "--test", "2", "--out", "X"], "leaving none to train on"),
    (["dataset", "--from", "Y", "--test", "2", "--out", "X"], "--val and --test apply to a generated family"),
    (["dataset", "--from", "NO_SUCH_DIR", "--out", "X"], "is not a folder"),
])
def test_cli_bad_usage_exits_2(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "X").exists() or not any((tmp_path / "X").iterdir())


def test_cli_from_exit_status(tmp_path, capsys):
    src = _user_folder(tmp_path)
    assert main(["dataset", "--from", str(src), "--out", str(tmp_path / "o1")]) == 0
    err = capsys.readouterr().err
    assert "rejected tetra.obj: not FEQ: not_quad" in err and "rejected open.obj" in err
    (src / "good.obj").unlink()
    assert main(["dataset", "--from", str(src), "--out", str(tmp_path / "o2")]) == 1
    assert "no FEQ mesh" in capsys.readouterr().err


def test_the_hand_root_face_is_the_first_face_of_the_wrist_end():
    """``HAND_ROOT_FACE`` is the palm block's first cell of its bottom side, which the wrist's cap keeps."""
    from teemesh.datasets import HAND_ROOT_FACE
    from teemesh.datasets.skeleton import grid_block

    assert HAND_ROOT_FACE == grid_block((4, 2, 3), (1.0, 1.0, 1.0)).cells(2, 0, 0, 0)[0]

"""teemesh.codebook: parallel decomposition, K-means codebook, rewritten programs."""

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.cli import main
from teemesh.errors import TeemeshError
from teemesh.codebook import (ROW_WEIGHTS, CodebookError, build_codebook, cluster_features, clustering_rows,
                              decompose_dataset, generic_patch, load_decomposed, read_manifest, record_features)
from teemesh.codebook.study import reference_for
from teemesh.datasets.manifest import make_manifest, write_manifest
from teemesh.geometry.records import load_records, record_extrusion
from teemesh.mesh import extrude
from teemesh.mesh.io import read_mesh, write_mesh
from teemesh.mesh.shapes import grow
from teemesh.tee import check, write
from teemesh.tee.checking import load_codebook
from teemesh.tee.execute import Seed, build

# (extrusions, grow seed, split); the test mesh repeats the first training mesh
SPECS = [(5, 0, "train"), (6, 1, "train"), (4, 2, "train"), (5, 0, "test"), (6, 3, "val")]


def make_dataset(out: Path, specs=SPECS, extra=()) -> Path:
    """A dataset folder in the interface-A format from :func:`teemesh.mesh.shapes.grow` meshes.

    ``extra``: ``(name, V, F, split)`` meshes added as they are (e.g. one that is not FEQ).
    """
    out.mkdir(parents=True, exist_ok=True)
    meshes = []
    items = [(f"grow_{i:04d}", *(lambda m: (m.V, m.F))(grow(n, s).mesh), split, {"n": n, "seed": s})
             for i, (n, s, split) in enumerate(specs)]
    items += [(name, V, F, split, {}) for name, V, F, split in extra]
    for name, V, F, split, params in items:
        write_mesh(out / f"{name}.obj", V, F, overwrite=True)
        meshes.append({"name": name, "file": f"{name}.obj", "family": "grow", "params": params, "split": split,
                       "faces": int(len(F)), "sha256": hashlib.sha256((out / f"{name}.obj").read_bytes()).hexdigest()})
    write_manifest(out, make_manifest("grow", 0, len(meshes), 0, meshes), force=True)
    return out


def _pyramid():
    """A quad-split square pyramid: closed, genus 0, but with a self-intersecting loop (not FEQ)."""
    from meshes import quad_pyramid

    return quad_pyramid()


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = make_dataset(tmp_path_factory.mktemp("codebook") / "data")
    summary = decompose_dataset(d, orders=2)
    assert summary["ok"] == len(SPECS) and summary["failed"] == 0
    return d


def _folder_bytes(d: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file()}


# -- decomposition --------------------------------------------------------------------------

def test_decompose_writes_programs_that_rebuild_each_mesh(data):
    manifest = read_manifest(data)
    meshes = load_decomposed(data, manifest)
    assert [m.name for m in meshes] == [m["name"] for m in manifest["meshes"]]
    for m in meshes:
        st_ = m.status
        assert st_["ok"] and st_["connectivity_exact"] and st_["max_error"] <= 1e-9
        assert st_["extrusions"] == len(check(m.programs[0][1]).program.steps)
        assert st_["programs"][0] == f"{m.name}.tee"
        # each file alone rebuilds the mesh: %codebook names the npz, %seed mesh the seed
        cb = load_codebook(data / "decomposed" / f"{m.name}.npz")
        seed_V, seed_F = read_mesh(data / "decomposed" / m.seed_path)
        from teemesh.mesh import QuadMesh
        seed = QuadMesh(seed_V, seed_F)
        orig_V, orig_F = read_mesh(data / m.file)
        for fname, text in m.programs:
            res = check(text, codebook_size=cb.size, codebook_sha256=cb.sha256)
            assert res.valid, (fname, res.diagnostics)
            out = build(res.program, cb.records, Seed(seed, (), 0)).mesh
            assert out.n_faces == len(orig_F)
            assert np.allclose(np.sort(out.V, axis=0), np.sort(orig_V, axis=0), atol=1e-9)
        ref = reference_for(data, m, samples=100, seed=0)       # matched vertex by vertex
        assert np.array_equal(np.sort(ref.V, axis=0), np.sort(orig_V, axis=0))


def test_decompose_is_resumable(data, tmp_path):
    d = tmp_path / "data"
    shutil.copytree(data, d)
    before = _folder_bytes(d / "decomposed")
    again = decompose_dataset(d, orders=2)
    assert again["decomposed"] == 0 and again["skipped"] == len(SPECS) and again["ok"] == len(SPECS)
    (d / "decomposed" / "grow_0001.json").unlink()
    redo = decompose_dataset(d, orders=2)
    assert redo["decomposed"] == 1 and redo["skipped"] == len(SPECS) - 1
    assert _folder_bytes(d / "decomposed") == before                  # the same bytes again
    other = decompose_dataset(d, orders=1)                            # other settings: everything again
    assert other["decomposed"] == len(SPECS)
    assert not list((d / "decomposed").glob("*.order1.tee"))         # stale orders are removed


def test_process_pool_gives_the_same_files(data, tmp_path):
    d = make_dataset(tmp_path / "data")
    summary = decompose_dataset(d, workers=2, orders=2)
    assert summary["decomposed"] == len(SPECS) and summary["failed"] == 0
    assert _folder_bytes(d / "decomposed") == _folder_bytes(data / "decomposed")


def test_dask_executor(data, tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    a, b = make_dataset(tmp_path / "a"), make_dataset(tmp_path / "b")
    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=2,
                                  dashboard_address=None) as cluster_:
        with distributed.Client(cluster_) as client:
            summary = decompose_dataset(a, executor=client.get_executor(), orders=2)
        assert main(["codebook", "decompose", str(b), "--orders", "2", "--dask", cluster_.scheduler_address]) == 0
    assert summary["decomposed"] == len(SPECS) and summary["failed"] == 0
    assert f"{len(SPECS)} of {len(SPECS)} meshes decomposed" in capsys.readouterr().out
    assert _folder_bytes(a / "decomposed") == _folder_bytes(data / "decomposed")
    assert _folder_bytes(b / "decomposed") == _folder_bytes(data / "decomposed")


def test_a_mesh_that_cannot_be_decomposed_is_reported(tmp_path, capsys):
    V, F = _pyramid()
    d = make_dataset(tmp_path / "data", SPECS[:2], extra=[("pyramid", V, F, "train")])
    summary = decompose_dataset(d)
    assert summary["ok"] == 2 and summary["failed"] == 1
    assert summary["failures"][0]["name"] == "pyramid" and "FEQ" in summary["failures"][0]["error"]
    status = json.loads((d / "decomposed" / "pyramid.json").read_text())
    assert status["ok"] is False and status["programs"] == []
    assert main(["codebook", "decompose", str(d)]) == 1           # resumed: nothing to do, still a failure
    assert "pyramid" in capsys.readouterr().out
    assert [m.name for m in load_decomposed(d, read_manifest(d))] == ["grow_0000", "grow_0001"]


def test_bad_dataset_folders_are_clear_errors(tmp_path, capsys):
    assert main(["codebook", "decompose", str(tmp_path)]) == 2
    assert "no manifest" in capsys.readouterr().err
    (tmp_path / "manifest.json").write_text('{"format": "teemesh.dataset/1", "meshes": [{"name": "a"}]}')
    with pytest.raises(TeemeshError):
        read_manifest(tmp_path)
    entry = {"name": "../a", "file": "a.obj", "family": "x", "params": {}, "split": "train", "faces": 6,
             "sha256": "0" * 64}
    write_manifest(tmp_path, make_manifest("x", 0, 1, 0, [entry]), force=True)
    with pytest.raises(CodebookError, match="plain file name"):
        read_manifest(tmp_path)
    assert main(["codebook", "build", str(tmp_path), "--k", "3", "-o", str(tmp_path / "cb.npz")]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert main(["codebook", "decompose", str(tmp_path), "--workers", "0"]) == 2


# -- clustering ---------------------------------------------------------------------------------

def test_features_of_a_record_made_on_the_generic_patch_are_its_cap():
    box, faces, ref = generic_patch()
    res = extrude(box, faces, offset=0.4)
    res.mesh.V[res.cap_rail] += [0.05, -0.02, 0.0]                 # a skewed cap, to see it come back
    cap = np.unique(res.mesh.F[res.cap_faces])
    rec, col, base, ref2 = record_extrusion(res.mesh, res.loop, cap_side="b", ref_vertex=ref)
    assert np.array_equal(col.mesh.F, box.F) and ref2 == ref and np.array_equal(np.sort(base), faces)
    X = record_features([rec])
    assert X.shape == (1, 3 * 49)
    assert np.allclose(X[0], res.mesh.V[cap].ravel(), atol=1e-9)


@settings(max_examples=25)
@given(st.integers(0, 1000), st.floats(0.5, 2.0))
def test_clustering_rows_separate_where_the_cap_goes_from_its_size_and_shape(seed, s):
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(2, 49, 3))
    t = rng.normal(size=3)
    moved = P[:1] + t                                             # the same cap elsewhere
    grown = P[:1].mean(axis=1, keepdims=True) + s * (P[:1] - P[:1].mean(axis=1, keepdims=True))
    R = clustering_rows(np.vstack([P.reshape(2, -1), moved.reshape(1, -1), grown.reshape(1, -1)]))
    assert R.shape == (4, 3 + 147 + 1 + 147)
    assert np.allclose(R[2, :3] - R[0, :3], t) and np.allclose(R[2, 3:], R[0, 3:])
    assert np.allclose(R[3, :3], R[0, :3]) and np.allclose(R[3, 3:150], s * R[0, 3:150])
    assert np.isclose(R[3, 150] - R[0, 150], ROW_WEIGHTS["log_size"] * 7 * np.log(s))
    assert np.allclose(R[3, 151:], R[0, 151:])                   # the unit shape does not see the size


@settings(max_examples=25)
@given(st.integers(2, 40), st.integers(1, 45), st.integers(0, 3))
def test_cluster_representatives_are_the_members_nearest_their_centre(n, k, seed):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, 6)).round(1)
    X[n // 2:] = X[: n - n // 2]                                  # duplicated rows
    cl = cluster_features(X, k, seed=seed)
    assert len(cl.centres) == len(cl.representatives) <= min(k, n)
    assert len(cl.labels) == n and set(cl.labels.tolist()) == set(range(len(cl.centres)))
    d = np.linalg.norm(X[:, None, :] - cl.centres[None], axis=2)
    assert np.allclose(d[np.arange(n), cl.labels], d.min(axis=1))   # labels: the nearest centre
    for c, r in enumerate(cl.representatives):
        members = np.flatnonzero(cl.labels == c)
        assert cl.labels[r] == c and np.isclose(d[r, c], d[members, c].min())
    assert np.array_equal(X[cl.assign(X)], X[cl.representatives[cl.labels]])   # up to equal rows
    again = cluster_features(X, k, seed=seed)
    assert np.array_equal(again.representatives, cl.representatives) and np.array_equal(again.labels, cl.labels)
    if k >= n:
        assert cl.method == "identity" and np.array_equal(cl.representatives, np.arange(n))


def test_large_sets_use_minibatch_kmeans(monkeypatch):
    import teemesh.codebook.cluster as cluster_module

    monkeypatch.setattr(cluster_module, "MINIBATCH_ABOVE", 50)
    rng = np.random.default_rng(0)
    X = np.vstack([rng.normal(c, 0.01, size=(30, 4)) for c in (0.0, 1.0, 2.0)])
    cl = cluster_features(X, 3, seed=0)
    assert cl.method == "minibatch" and len(cl.centres) == 3
    assert sorted(np.bincount(cl.labels).tolist()) == [30, 30, 30]          # the three blobs
    assert np.array_equal(cluster_features(X, 3, seed=0).representatives, cl.representatives)


def test_cluster_rejects_bad_input():
    with pytest.raises(ValueError):
        cluster_features(np.zeros((0, 3)), 2)
    with pytest.raises(ValueError):
        cluster_features(np.zeros((4, 3)), 0)


# -- the codebook --------------------------------------------------------------------------------

def _in_memory(specs):
    """DecomposedMesh objects straight from :func:`decompose_mesh` (no files)."""
    from teemesh.codebook import DecomposedMesh, decompose_mesh

    out = []
    for i, (n, s, split) in enumerate(specs):
        m = grow(n, s).mesh
        res = decompose_mesh(f"m{i}", m.V, m.F)
        out.append(DecomposedMesh(f"m{i}", split, f"m{i}.obj", res["status"], res["records"],
                                  [(f"m{i}.tee", res["texts"][0])]))
    return out


@settings(max_examples=6)
@given(st.lists(st.tuples(st.integers(2, 6), st.integers(0, 50), st.sampled_from(["train", "test"])),
                min_size=2, max_size=3), st.integers(1, 12))
def test_rewritten_programs_keep_their_structure(specs, k):
    from teemesh.codebook import cluster_dataset, mesh_features, parse_program, rewrite_program

    specs[0] = (*specs[0][:2], "train")
    meshes = _in_memory(specs)
    cb = cluster_dataset(meshes, mesh_features(meshes), k)
    n_train = sum(len(m.records) for m in meshes if m.split == "train")
    assert cb.size == min(k, n_train) or (cb.method == "distinct" and cb.size < k)
    for m in meshes:
        mp = cb.mappings[m.name]
        assert len(mp) == len(m.records) and 0 <= mp.min() and mp.max() < cb.size
        if k >= n_train and m.split == "train":               # every record its own representative
            assert all(cb.records[j] is r for j, r in zip(mp, m.records))
        prog = parse_program(m.programs[0][1])
        new = rewrite_program(prog, mp, cb.checksum, cb.size)
        assert [st_.extrusion for st_ in new.steps] == [int(mp[st_.extrusion]) for st_ in prog.steps]
        assert [(st_.selections, st_.remember) for st_ in new.steps] == \
            [(st_.selections, st_.remember) for st_ in prog.steps]
        assert check(write(new), codebook_size=cb.size, codebook_sha256=cb.checksum[7:]).valid
    for (name, i), rec in zip(cb.sources, cb.records):
        assert next(m for m in meshes if m.name == name).records[i] is rec



def _rebuild(data, cbfile, name, text):
    from teemesh.mesh import QuadMesh

    """Build a rewritten program on the mesh's own seed pillow in place of the family seed."""
    from dataclasses import replace

    from teemesh.tee.nodes import Seed as SeedLine

    cb = load_codebook(cbfile)
    res = check(text, codebook_size=cb.size, codebook_sha256=cb.sha256)
    assert res.valid, res.diagnostics
    head = res.program.header
    assert head.seed.kind == "mesh" and head.seed.faces == (0,) and head.seed.ref == 0
    V, F = read_mesh(data / "decomposed" / f"{name}.seed.obj")
    program = replace(res.program, header=replace(head, seed=SeedLine("pillow")))
    return build(program, cb.records, Seed(QuadMesh(V, F), (0,), 0)).mesh


def test_codebook_with_every_record_rebuilds_exactly(data, tmp_path):
    out = tmp_path / "cb.npz"
    res = build_codebook(data, 1000, out, encoding="nearest")       # closed-loop aims at the family seed
    n_train = sum(len(load_records(data / "decomposed" / f"grow_{i:04d}.npz")[0]) for i in range(3))
    records, meta = load_records(out)
    assert len(records) == n_train == meta["size"] == res.codebook.size and meta["method"] == "identity"
    assert meta["k"] == 1000 and meta["seed"] == 0 and meta["format"] == "teemesh.codebook/1"
    assert meta["manifest_sha256"] == read_manifest(data)["sha256"]
    assert meta["checksum"] == load_codebook(out).sha256.join(["sha256:", ""])
    index = json.loads((tmp_path / "cb.programs" / "index.json").read_text())
    assert index["codebook"] == meta["checksum"] and index["k"] == n_train
    assert [e["name"] for e in index["programs"]] == [m["name"] for m in read_manifest(data)["meshes"]]
    assert {e["split"] for e in index["programs"]} == {"train", "val", "test"}
    for entry in index["programs"]:
        if entry["split"] == "val":
            continue
        orig_V, _ = read_mesh(data / f"{entry['name']}.obj")
        for f in entry["files"]:
            text = (tmp_path / "cb.programs" / f).read_text()
            assert text.startswith(f"%TEE 1.1\n%codebook {meta['checksum']} {n_train}\n"
                                   f"%seed mesh {index['seed_mesh']['sha256']} faces 0 ref 0\n")
            got = _rebuild(data, out, entry["name"], text)       # the test mesh repeats a training mesh
            assert np.allclose(np.sort(got.V, axis=0), np.sort(orig_V, axis=0), atol=1e-9)


def test_closed_loop_encoding_keeps_the_faces_and_takes_the_own_records_when_it_can(data):
    from teemesh.codebook import cluster_dataset, encode_program, load_decomposed, mesh_features, own_seed, \
        parse_program, rewrite_steps
    from teemesh.codebook.assign import ENCODINGS

    meshes = load_decomposed(data, read_manifest(data))
    features = mesh_features(meshes)
    every = cluster_dataset(meshes, features, 1000)
    few = cluster_dataset(meshes, features, 3)
    for m in meshes:
        for fname, text in m.programs:
            prog = parse_program(text, path=fname)
            seed = own_seed(data, m, prog)
            own = build(prog, m.records, seed).mesh
            steps = [st_.extrusion for st_ in prog.steps]
            if m.split == "train":        # its own records are in the codebook: the reference itself comes back
                ext, got = encode_program(m, prog, seed, every, features, "closed-loop", 4)
                assert ext.tolist() == every.mappings[m.name][steps].tolist()
                assert np.array_equal(got.F, own.F) and np.allclose(got.V, own.V, atol=1e-12)
            for encoding in ENCODINGS:    # other records move vertices, never faces
                ext, got = encode_program(m, prog, seed, few, features, encoding, 2)
                assert len(ext) == len(steps) and 0 <= ext.min() and ext.max() < few.size
                if got is None:
                    got = build(rewrite_steps(prog, ext, few.checksum, few.size), few.records, seed).mesh
                assert np.array_equal(got.F, own.F)


def test_programs_start_on_the_family_seed(data, tmp_path):
    from teemesh.codebook import family_seed, load_decomposed
    from teemesh.mesh import QuadMesh
    from teemesh.tee.execute import mesh_checksum

    out = tmp_path / "cb.npz"
    build_codebook(data, 1000, out)
    index = json.loads((tmp_path / "cb.programs" / "index.json").read_text())
    entry = index["seed_mesh"]
    assert entry["file"] == "seed.obj"
    seed = QuadMesh(*read_mesh(tmp_path / "cb.programs" / "seed.obj"))
    assert mesh_checksum(seed) == entry["sha256"] and seed.n_faces == 2
    # the medoid of the training seeds, by the sum of squared corner distances
    meshes = load_decomposed(data, read_manifest(data))
    train = [m.name for m in meshes if m.split == "train"]
    seeds = {n: read_mesh(data / "decomposed" / f"{n}.seed.obj")[0] for n in train}
    cost = {a: sum(((seeds[a] - seeds[b]) ** 2).sum() for b in train) for a in train}
    assert entry["source"] == min(cost, key=cost.get) and family_seed(data, meshes)[0] == entry["source"]
    assert np.array_equal(seed.V, seeds[entry["source"]])
    # every program is marked by whether it builds on the family seed into a valid mesh
    from teemesh.geometry import geometric_check

    cb = load_codebook(out)
    for e in index["programs"]:
        assert len(e["geometric_ok"]) == len(e["files"])
        for f, ok in zip(e["files"], e["geometric_ok"]):
            got = build(check((tmp_path / "cb.programs" / f).read_text()).program, cb.records, Seed(seed, (0,), 0))
            assert ok == geometric_check(got.mesh.V, got.mesh.F)["ok"]
    # the seed's own mesh rebuilds exactly on it, as written
    cb = load_codebook(out)
    text = (tmp_path / "cb.programs" / f"{entry['source']}.tee").read_text()
    got = build(check(text, codebook_size=cb.size).program, cb.records, Seed(seed, (0,), 0)).mesh
    orig_V, _ = read_mesh(data / f"{entry['source']}.obj")
    assert np.allclose(np.sort(got.V, axis=0), np.sort(orig_V, axis=0), atol=1e-9)


def test_small_codebook_programs_check_and_are_deterministic(data, tmp_path):
    a = build_codebook(data, 4, tmp_path / "a.npz", seed=1)
    b = build_codebook(data, 4, tmp_path / "b.npz", seed=1, workers=2)        # the same bytes from 2 processes
    assert a.codebook.size <= 4 and a.meta["method"] == "kmeans" and b.codebook.checksum == a.codebook.checksum
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    assert _folder_bytes(tmp_path / "a.programs") == _folder_bytes(tmp_path / "b.programs")
    cb = load_codebook(tmp_path / "a.npz")
    for f in (tmp_path / "a.programs").glob("*.tee"):
        res = check(f.read_text(), codebook_size=cb.size, codebook_sha256=cb.sha256)
        assert res.valid, (f.name, res.diagnostics)
    # each representative is one of the training records, named in the meta
    sources = a.meta["sources"]
    for rec, (name, i) in zip(cb.records, sources):
        own, _ = load_records(data / "decomposed" / f"{name}.npz")
        assert np.array_equal(own[i].displacement, rec.displacement)


def test_build_refuses_to_overwrite(data, tmp_path, capsys):
    out = tmp_path / "cb.npz"
    assert main(["codebook", "build", str(data), "--k", "3", "-o", str(out)]) == 0
    first = out.read_bytes()
    assert main(["codebook", "build", str(data), "--k", "5", "-o", str(out)]) == 2
    assert "--force" in capsys.readouterr().err and out.read_bytes() == first
    assert main(["codebook", "build", str(data), "--k", "5", "-o", str(out), "--force", "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["k"] == 5 and meta["size"] == len(load_records(out)[0])
    assert meta["encoding"] == "closed-loop" and meta["candidates"] == 16
    index = json.loads((tmp_path / "cb.programs" / "index.json").read_text())
    assert index["encoding"] == "closed-loop" and all(len(e["nearest_fallback"]) == len(e["files"])
                                                      for e in index["programs"])
    assert main(["codebook", "build", str(data), "--k", "5", "-o", str(out), "--force", "--json",
                 "--encoding", "nearest", "--candidates", "3"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["encoding"] == "nearest" and meta["candidates"] == 3
    listed = json.loads((tmp_path / "cb.programs" / "index.json").read_text())["programs"]
    assert sorted(p.name for p in (tmp_path / "cb.programs").iterdir()) == sorted(
        ["index.json", "seed.obj"] + [f for e in listed for f in e["files"]])


def test_codebook_decompose_from_the_family_root_face(tmp_path, capsys):
    """``--root-face family`` decomposes a generated family from its root face, records it in each
    status (a rerun with it skips the mesh; one without it redoes it), and is refused for a family
    that has none."""
    from teemesh.datasets import FAMILIES, generate_dataset

    d = tmp_path / "hands"
    generate_dataset("hands", 2, 0, d)
    assert main(["codebook", "decompose", str(d), "--root-face", "family", "--json"]) == 0
    capsys.readouterr()
    root = FAMILIES["hands"].root_face
    for name in ("hands_0000", "hands_0001"):
        assert json.loads((d / "decomposed" / f"{name}.json").read_text())["root_face"] == root
    assert main(["codebook", "decompose", str(d), "--root-face", str(root), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 2
    trees = tmp_path / "trees"
    generate_dataset("trees", 1, 0, trees)
    assert main(["codebook", "decompose", str(trees), "--root-face", "family"]) == 2
    assert "has no root face" in capsys.readouterr().err

"""Generation metrics (teemesh.learn.evaluate) on sets whose answer is known."""

import numpy as np
import pytest

from teemesh.learn.evaluate import evaluate_sets, face_stats, mmd_coverage, nearest, normalise, one_nna
from teemesh.mesh.shapes import cube


def box(sx, sy, sz):
    m = cube()
    return m.V * np.array([sx, sy, sz]), m.F


def boxes(rng, n, elongation):
    """Boxes with random proportions; ``elongation`` stretches x."""
    return [box(elongation * rng.uniform(0.8, 1.25), rng.uniform(0.8, 1.25), rng.uniform(0.8, 1.25)) for _ in range(n)]


def test_identical_sets():
    shapes = boxes(np.random.default_rng(0), 8, 1.0)
    res = evaluate_sets(shapes, shapes, shapes, n_points=256)
    assert res["mmd"] == 0.0 and res["cov"] == 1.0
    assert res["novelty"]["max"] == 0.0 and res["nearest_train"] == list(range(8))
    assert res["nna"] == 0.0                    # exact copies of the reference shapes: below 0.5
    assert res["faces"]["wasserstein"] == 0.0


def test_same_distribution_cannot_be_told_apart():
    rng = np.random.default_rng(1)
    res = evaluate_sets(boxes(rng, 24, 1.0), boxes(rng, 24, 1.0), n_points=256)
    assert 0.3 <= res["nna"] <= 0.7
    assert res["cov"] >= 0.4 and res["mmd"] < 0.05


def test_disjoint_sets():
    rng = np.random.default_rng(2)
    far = evaluate_sets(boxes(rng, 12, 4.0), boxes(rng, 12, 1.0), n_points=256)
    assert far["nna"] >= 0.95 and far["cov"] <= 0.25
    near = evaluate_sets(boxes(rng, 12, 1.0), boxes(rng, 12, 1.0), n_points=256)
    assert far["mmd"] > 3 * near["mmd"]


def test_normalise_and_small_matrices():
    V = normalise(np.array([[0.0, 0, 0], [2, 0, 0], [2, 2, 2]]) + 5)
    assert np.allclose(V.min(0) + V.max(0), 0) and np.isclose(np.linalg.norm(V.max(0) - V.min(0)), 1)
    D = np.array([[0.0, 3.0], [1.0, 2.0], [0.5, 4.0]])
    assert mmd_coverage(D) == (1.0, 0.5)
    d, i = nearest(D)
    assert d.tolist() == [0.0, 1.0, 0.5] and i.tolist() == [0, 0, 0]
    # two far clusters, one per set: each shape's neighbour is in its own set
    assert one_nna(np.array([[0, 1.0], [1, 0]]), np.array([[0, 1.0], [1, 0]]), np.full((2, 2), 9.0)) == 1.0


def test_one_nna_is_balanced_between_sets_of_unequal_size():
    """32 and 6 shapes from one distribution score near 0.5 (the plain accuracy is near 0.73);
    6 copies of the reference among 26 far shapes are told apart only where they are far."""
    from teemesh.geometry.distance import chamfer_matrix

    rng = np.random.default_rng(0)
    scores = []
    for _ in range(200):
        X = rng.normal(size=(38, 2))
        D = np.linalg.norm(X[:, None] - X[None], axis=2)
        scores.append(one_nna(D[:32, :32], D[32:, 32:], D[:32, 32:]))
    assert abs(np.mean(scores) - 0.5) < 0.03
    # each reference shape copied once among the samples: the copies and the references pair up (0),
    # the other samples find each other (1)
    P = [rng.normal(size=(50, 3)) for _ in range(6)]
    far = [rng.normal(size=(50, 3)) + 10 for _ in range(26)]
    S = P + far
    acc = one_nna(chamfer_matrix(S, S), chamfer_matrix(P, P), chamfer_matrix(S, P))
    assert acc == pytest.approx(0.5 * (26 / 32))
    with pytest.raises(ValueError):
        mmd_coverage(np.zeros((0, 3)))
    f = face_stats([6, 10], [6, 6, 10])
    assert f["samples"]["median"] == 8 and f["reference"]["n"] == 3 and f["wasserstein"] > 0


# -- ceilings: the training set, the held-out programs rebuilt through the codebook -----------------

from teemesh.learn.evaluate import ceiling_rows  # noqa: E402


def test_ceiling_rows_of_copies_and_of_a_subset():
    rng = np.random.default_rng(3)
    train, test = boxes(rng, 10, 1.0), boxes(rng, 4, 1.0)
    rows = ceiling_rows(train + test, test, test, size=None, n_points=256)
    assert rows["codebook"] == {"n": 4, "mmd": 0.0, "cov": 1.0, "nna": 0.0, "faces_wasserstein": 0.0}
    assert rows["train"]["n"] == 14 and rows["train"]["mmd"] == 0.0 and rows["train"]["cov"] == 1.0
    sub = ceiling_rows(train, test, size=4, n_points=256)
    assert sub["codebook"] is None and sub["train"]["n"] == 4 and sub["train"]["mmd"] > 0
    assert sub == ceiling_rows(train, test, size=4, n_points=256)                   # seeded draw
    far = ceiling_rows(boxes(rng, 4, 4.0), test, n_points=256)["train"]
    assert far["mmd"] > sub["train"]["mmd"] and far["nna"] >= 0.75
    assert ceiling_rows([], test[:1])["train"] is None
    with pytest.raises(ValueError):
        ceiling_rows(train, [])


@pytest.fixture(scope="module")
def codebook_data(tmp_path_factory):
    """A decomposed dataset (tests/test_codebook.py's grown meshes) and its identity codebook ``cb.npz``."""
    from teemesh.codebook import build_codebook, decompose_dataset

    from test_codebook import make_dataset

    root = tmp_path_factory.mktemp("ceiling")
    data = make_dataset(root / "data")
    decompose_dataset(data, orders=1)
    build_codebook(data, 1000, root / "cb.npz")
    return data, root / "cb.npz"


def _samples_folder(folder, meshes):
    """A folder in the layout of `teemesh sample` holding ``meshes`` as built samples."""
    import json

    from teemesh.mesh.io import write_mesh

    folder.mkdir()
    records = []
    for i, (V, F) in enumerate(meshes):
        write_mesh(folder / f"sample_{i:03d}.obj", V, F)
        records.append({"file": f"sample_{i:03d}.tee", "mesh": f"sample_{i:03d}.obj"})
    n = len(meshes)
    (folder / "samples.json").write_text(json.dumps({"format": "teemesh.samples/1", "n": n, "parsed": n,
                                                     "validated": n, "built_feq": n, "constrained": True,
                                                     "samples": records}))
    return folder


#: The keys ``teemesh evaluate --json`` had before the ceilings; they stay as they were.
EVALUATE_KEYS = {"samples", "reference", "points", "mmd", "cov", "nna", "novelty", "nearest_train", "faces",
                 "validity", "split", "constrained", "gallery"}


def test_evaluate_command_reports_both_ceilings(codebook_data, tmp_path, capsys):
    import json

    from teemesh.cli import main
    from teemesh.learn.evaluate import rebuild_programs
    from teemesh.mesh.io import read_mesh
    from teemesh.tee.checking import load_codebook

    data, cb = codebook_data
    train = [read_mesh(data / f"grow_{i:04d}.obj") for i in range(3)]
    samples = _samples_folder(tmp_path / "s", train[:2])
    argv = ["evaluate", str(samples), "--data", str(data), "--points", "128", "--codebook", str(cb)]
    assert main(argv + ["--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert set(got) == EVALUATE_KEYS | {"ceiling"}
    ceiling = got["ceiling"]
    assert set(ceiling) == {"train", "codebook", "codebook_failed"} and ceiling["codebook_failed"] == 0
    row_keys = {"n", "mmd", "cov", "nna", "faces_wasserstein"}
    assert set(ceiling["train"]) == set(ceiling["codebook"]) == row_keys
    assert ceiling["train"]["n"] == 2 and ceiling["codebook"]["n"] == 1          # as many as samples; one test mesh
    # the test mesh (a copy of the first training mesh) rebuilt on the built-in pillow: its faces, not its
    # exact shape (the decomposed seed's shape is lost), so the codebook row is a real ceiling, above 0
    rebuilt, failures = rebuild_programs(cb.with_name("cb.programs"), load_codebook(cb))
    assert failures == [] and len(rebuilt) == 1 and len(rebuilt[0][1]) == len(train[0][1])
    test = [read_mesh(data / "grow_0003.obj")]
    assert ceiling["codebook"] == ceiling_rows([], test, rebuilt, n_points=128)["codebook"]
    assert ceiling["codebook"]["mmd"] > 0 and ceiling["codebook"]["faces_wasserstein"] == 0.0
    assert ceiling["codebook"]["nna"] is None                                     # two shapes: no 1-NNA
    assert main(argv + ["--force", "--programs", str(cb.with_name("cb.programs"))]) == 0
    text = capsys.readouterr().out
    assert all(any(ln.split()[:1] == [name] for ln in text.splitlines()) for name in ("samples", "train", "codebook"))
    assert main(["evaluate", str(samples), "--data", str(data), "--force", "--points", "128", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ceiling"]["codebook"] is None          # no --codebook


def test_evaluate_ceiling_inputs_are_checked(codebook_data, tmp_path, capsys):
    from teemesh.cli import main
    from teemesh.mesh.io import read_mesh

    data, cb = codebook_data
    samples = _samples_folder(tmp_path / "s", [read_mesh(data / "grow_0000.obj")])
    base = ["evaluate", str(samples), "--data", str(data), "--points", "64", "--force"]
    assert main(base + ["--programs", str(tmp_path)]) == 2
    assert "--programs needs --codebook" in capsys.readouterr().err
    assert main(base + ["--codebook", "examples/boxes.codebook.json"]) == 2                  # no programs beside it
    assert "index.json" in capsys.readouterr().err
    assert main(base + ["--codebook", "examples/boxes.codebook.json", "--programs", str(cb.with_name("cb.programs"))]) == 2
    assert "written for" in capsys.readouterr().err
    assert main(base + ["--codebook", str(tmp_path / "missing.npz")]) == 2
    assert "error[" in capsys.readouterr().err
    assert main(base + ["--codebook", str(cb), "--split", "val"]) == 0                       # val has its programs too

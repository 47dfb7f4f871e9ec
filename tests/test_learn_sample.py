"""Sampling, feature completion and the sample/complete/evaluate commands, with tiny random
Llama models (untrained: the constraint alone makes their programs valid)."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
transformers = pytest.importorskip("transformers")

from teemesh.cli import main  # noqa: E402
from teemesh.geometry import geometric_check  # noqa: E402
from teemesh.geometry.records import records_checksum, records_from_json  # noqa: E402
from teemesh.learn import LearnError  # noqa: E402
from teemesh.learn.complete import base_patch, complete  # noqa: E402
from teemesh.learn.model import load_model  # noqa: E402
from teemesh.learn.sample import sample_programs  # noqa: E402
from teemesh.learn.tokenizer import make_tokenizer, word_vocabulary  # noqa: E402
from teemesh.mesh.io import read_mesh, write_mesh  # noqa: E402
from teemesh.mesh.shapes import cube  # noqa: E402

CODEBOOK = "examples/boxes.codebook.json"


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """Tiny models sample faster on one thread (and the machine is shared); restored afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def records():
    return records_from_json(open(CODEBOOK).read())


def _model_dir(path, kind, records, context=128):
    from transformers import LlamaConfig, LlamaForCausalLM

    from teemesh.learn.model import MODEL_FORMAT

    K = len(records)
    tok = make_tokenizer("digit") if kind == "digit" else make_tokenizer("word", words=word_vocabulary(K, 16))
    torch.manual_seed(0)
    cfg = LlamaConfig(vocab_size=len(tok), hidden_size=32, intermediate_size=64, num_hidden_layers=1,
                      num_attention_heads=2, num_key_value_heads=2, max_position_embeddings=context,
                      bos_token_id=1, eos_token_id=2, pad_token_id=0)
    LlamaForCausalLM(cfg).save_pretrained(path)
    tok.save_pretrained(path)
    sha = records_checksum(records)
    meta = {"format": MODEL_FORMAT, "codebook": sha, "k": K, "tokenizer": kind, "max_length": context,
            "header": f"%TEE 1.1\n%codebook {sha} {K}\n%seed pillow", "bos_token_id": 1, "eos_token_id": 2,
            "pad_token_id": 0}
    (path / "teemesh.json").write_text(json.dumps(meta))
    return path


@pytest.fixture(scope="module", params=["digit", "word"])
def model_dir(request, tmp_path_factory, records):
    return _model_dir(tmp_path_factory.mktemp(request.param), request.param, records)


def test_constrained_samples_of_a_random_model_all_validate(model_dir, records):
    model, tok, meta = load_model(model_dir)
    timing = {}
    n = 12 if meta["tokenizer"] == "digit" else 6
    res = sample_programs(model, tok, meta, records, n, temperature=1.5, top_k=100, seed=1, timing=timing)
    assert all(r.parsed and r.validated for r in res), [r.error for r in res if not r.validated]
    assert timing["tokens"] == sum(r.tokens for r in res) and timing["constraint_seconds"] > 0
    for r in res:
        assert r.text.startswith(meta["header"] + "\n")
        assert (r.mesh is None) == (r.error is not None)
    free = sample_programs(model, tok, meta, records, n, temperature=1.5, top_k=100, seed=1, constrained=False)
    assert sum(r.parsed for r in free) <= n // 2
    again = sample_programs(model, tok, meta, records, n, temperature=1.5, top_k=100, seed=1)
    assert [r.text for r in again] == [r.text for r in res]


def test_settings_and_codebook_are_checked(model_dir, records):
    model, tok, meta = load_model(model_dir)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(LearnError, match="temperature"):
            sample_programs(model, tok, meta, records, 2, temperature=bad)
    with pytest.raises(LearnError, match="top-k"):
        sample_programs(model, tok, meta, records, 2, top_k=-1)
    for bad in (0.0, 1.5):
        with pytest.raises(LearnError, match="top-p"):
            sample_programs(model, tok, meta, records, 2, top_p=bad)
    # any temperature above 0 is a setting, not an error (the paper's 0.5 to 1.5 is a range, not a law)
    for t, k, p in ((0.05, 1, 1.0), (3.0, 0, 0.5)):
        res = sample_programs(model, tok, meta, records, 2, temperature=t, top_k=k, top_p=p, seed=2)
        assert all(r.validated for r in res)
    with pytest.raises(LearnError, match="not the model's"):
        sample_programs(model, tok, meta, records[:2], 2)


def test_sample_command(model_dir, tmp_path, capsys):
    out = tmp_path / "s"
    argv = ["sample", "--model", str(model_dir), "--n", "16", "--out", str(out), "--codebook", CODEBOOK, "--json",
            "--seed", "3", "--temperature", "1.5", "--top-k", "100"]
    assert main(argv) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["n"] == got["parsed"] == got["validated"] == 16
    assert got["built_feq"] == len(got["faces"]) >= 1
    saved = json.loads((out / "samples.json").read_text())
    assert len(list(out.glob("sample_*.tee"))) == 16
    assert len(list(out.glob("sample_*.obj"))) == got["built_feq"] and (out / "gallery.png").exists()
    for s in saved["samples"]:
        assert (s["geometric_ok"] is None) == (s["mesh"] is None)
        if s["mesh"]:
            V, F = read_mesh(out / s["mesh"])
            assert len(F) == s["faces"] and s["geometric_ok"] == geometric_check(V, F)["ok"]
    assert got["geometric_ok"] == saved["geometric_ok"] == sum(bool(s["geometric_ok"]) for s in saved["samples"])
    assert got["draws"] == sum(s["attempts"] for s in saved["samples"]) == 16              # no --retries
    assert main(argv) == 2 and "exists" in capsys.readouterr().err          # no overwrite without --force


def _dataset(root, shapes):
    root.mkdir()
    meshes = []
    for i, (V, F, split) in enumerate(shapes):
        write_mesh(root / f"m{i}.obj", V, F)
        meshes.append({"name": f"m{i}", "file": f"m{i}.obj", "split": split})
    (root / "manifest.json").write_text(json.dumps({"format": "teemesh.dataset/1", "meshes": meshes}))


def test_evaluate_command(model_dir, tmp_path, capsys):
    samples = tmp_path / "s"
    assert main(["sample", "--model", str(model_dir), "--n", "16", "--out", str(samples), "--codebook", CODEBOOK,
                 "--seed", "3", "--temperature", "1.5", "--top-k", "100"]) == 0
    capsys.readouterr()
    c = cube()
    rng = np.random.default_rng(0)
    shapes = [(c.V * rng.uniform(0.5, 2.0, 3), c.F, split) for split in ["train"] * 4 + ["test"] * 3]
    _dataset(tmp_path / "data", shapes)
    assert main(["evaluate", str(samples), "--data", str(tmp_path / "data"), "--points", "128", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["reference"] == 3 and got["samples"] >= 1 and 0 <= got["cov"] <= 1 and 0 <= got["nna"] <= 1
    assert got["validity"]["validated"] == 1.0 and len(got["nearest_train"]) == got["samples"]
    assert (samples / "nearest.png").exists()
    assert main(["evaluate", str(samples), "--data", str(tmp_path / "data")]) == 2          # gallery exists
    assert main(["evaluate", str(tmp_path), "--data", str(tmp_path / "data")]) == 2         # no samples.json
    assert "samples.json" in capsys.readouterr().err


def test_complete(model_dir, records, tmp_path, capsys):
    model, tok, meta = load_model(model_dir)
    mesh = cube()
    res = complete(model, tok, meta, records, mesh, [1], temperature=1.0, top_k=20, seed=0, attempts=8, prefix="E0")
    assert len(res.attempts) <= 8 and all(a.validated for a in res.attempts)
    assert all(a.text.splitlines()[-1].startswith("E0") for a in res.attempts)
    assert res.mesh is not None and res.mesh.n_faces > mesh.n_faces
    assert "%seed mesh sha256:" in res.text and "faces 1 ref" in res.text
    write_mesh(tmp_path / "cube.obj", mesh.V, mesh.F)
    out = tmp_path / "out.obj"
    argv = ["complete", str(tmp_path / "cube.obj"), "--faces", "1", "--model", str(model_dir), "-o", str(out),
            "--codebook", CODEBOOK, "--prefix", "E0", "--json"]
    assert main(argv) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["built"] and out.exists() and (tmp_path / "out.tee").exists()
    again = tmp_path / "again.obj"                                             # the program names its mesh
    assert main(["build", str(tmp_path / "out.tee"), "--codebook", CODEBOOK, "--seed", str(tmp_path / "cube.obj"),
                 "-o", str(again)]) == 0
    assert np.array_equal(read_mesh(again)[1], read_mesh(out)[1])
    assert main(argv) == 2                                                     # exists, no --force
    assert main(argv[:-1] + ["--force", "--faces", "0,1,2,3,4,5"]) == 2        # the whole mesh: not a disk
    assert "not a disk" in capsys.readouterr().err
    assert main(argv + ["--force", "--ref-vertex", "0"]) == 2                  # 0 is not on face 1's boundary
    assert "boundary" in capsys.readouterr().err


def test_base_patch_is_checked():
    mesh = cube()
    assert base_patch(mesh, [1], 4) == ((1,), 4)
    assert base_patch(mesh, [1])[1] in set(mesh.F[1].tolist())
    for faces, ref, match in (([], None, "no faces"), ([9], None, "not on the mesh"), ([1, 1], None, "twice"),
                              ([0, 1], None, "not a disk"), ([1], 0, "boundary")):
        with pytest.raises(LearnError, match=match):
            base_patch(mesh, faces, ref)

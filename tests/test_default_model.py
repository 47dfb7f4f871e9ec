"""The hands model shipped in the package (``teemesh/models/hands``, docs/make_default_model.py):
it loads with its codebook and seed, the constraint allows every one of its training programs, and
``teemesh sample`` with no ``--model`` samples and builds with it."""

import json

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from teemesh.cli import main  # noqa: E402
from teemesh.learn.constrain import TeeConstraint, TokenPieces, first_forbidden  # noqa: E402
from teemesh.learn.model import DEFAULT_MODEL_SAMPLING, default_model, load_model, model_codebook, model_seed  # noqa: E402
from teemesh.learn.tokenizer import encode_sample  # noqa: E402

MODEL = default_model()


@pytest.fixture(scope="module")
def shipped():
    return load_model(MODEL)


def test_the_shipped_model_is_small_and_carries_its_codebook_and_seed(shipped):
    size = sum(f.stat().st_size for f in MODEL.rglob("*") if f.is_file())
    assert size <= 20 * 2**20
    _, _, meta = shipped
    book, seed = model_codebook(MODEL, meta), model_seed(MODEL, meta)
    assert book is not None and "sha256:" + book.sha256 == meta["codebook"] and book.size == meta["k"]
    assert seed is not None and seed.mesh.n_faces == 2 and meta["header"].splitlines()[2].startswith("%seed mesh")


def test_the_constraint_allows_every_training_program_of_the_shipped_model(shipped):
    _, tokenizer, meta = shipped
    bodies = (MODEL / "programs.txt").read_text().splitlines()
    assert len(bodies) == 1110        # the valid programs (3 orders) of 357 of the 552 training and 13 of the 24 validation hands
    pieces = TokenPieces.from_tokenizer(tokenizer, [meta["eos_token_id"]])
    for body in bodies:
        ids = encode_sample(tokenizer, body)
        assert len(ids) <= meta["max_sample_tokens"] < meta["max_length"]
        c = TeeConstraint(pieces, meta["k"], max_new_tokens=meta["max_length"] - 1)
        assert first_forbidden(c, ids[1:]) is None, body[:80]


def test_sample_without_a_model_flag_uses_the_shipped_model(tmp_path, capsys):
    torch.set_num_threads(2)
    out = tmp_path / "s"
    assert main(["sample", "--n", "4", "--out", str(out), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["model"] == str(MODEL) and got["n"] == got["parsed"] == got["validated"] == 4
    assert got["built_feq"] == len(got["faces"]) == 4
    saved = json.loads((out / "samples.json").read_text())
    assert all(s["geometric_ok"] is not None for s in saved["samples"])
    # the settings the model carries, where no flag says otherwise
    assert load_model(MODEL)[2]["sampling"] == DEFAULT_MODEL_SAMPLING
    assert {k: got[k] for k in DEFAULT_MODEL_SAMPLING} == DEFAULT_MODEL_SAMPLING
    assert main(["sample", "--n", "2", "--out", str(tmp_path / "t"), "--json", "--temperature", "0.7",
                 "--retries", "0"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert (got["temperature"], got["retries"], got["top_p"]) == (0.7, 0, DEFAULT_MODEL_SAMPLING["top_p"])


def test_the_generator_guide_python_block_runs():
    import os
    import subprocess
    import sys
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "generator.md").read_text()
    start = text.index("```python\n") + len("```python\n")
    block = text[start:text.index("```", start)]
    proc = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "TEEMESH_PROGRESS": "0", "HF_HUB_OFFLINE": "1"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("[(")


def test_complete_with_the_shipped_model_grows_on_the_given_patch(shipped):
    """Its programs start on the family seed; a completion starts them on the user's patch instead."""
    from teemesh.learn.complete import complete
    from teemesh.mesh.shapes import grid_box

    model, tokenizer, meta = shipped
    mesh = grid_box(3)
    res = complete(model, tokenizer, meta, model_codebook(MODEL, meta), mesh, [4], attempts=2, seed=0)
    assert res.mesh is not None and res.mesh.n_faces > mesh.n_faces, [a.error for a in res.attempts]
    assert "%seed mesh" in res.text and "faces 4" in res.text

"""TEE tokenizers, token files, training, resume and model loading (teemesh.learn, issue 7)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")

import torch  # noqa: E402
from transformers import AutoModelForCausalLM, AutoTokenizer  # noqa: E402

from learn_programs import CODEBOOK, K, write_programs  # noqa: E402
from teemesh.cli import main  # noqa: E402
from teemesh.learn import LearnError  # noqa: E402
from teemesh.learn.model import load_model  # noqa: E402
from teemesh.learn.constrain import reserve_tokens  # noqa: E402
from teemesh.learn.prepare import load_prepared, load_split, prepare, read_programs  # noqa: E402
from teemesh.learn.tokenizer import (DIGIT_PIECES, SPECIAL_TOKENS, body_text, encode_sample,  # noqa: E402
                                     make_tokenizer, word_vocabulary)
from teemesh.learn.train import TrainConfig, _rows, context_length, sample_starts, train  # noqa: E402

TINY = dict(hidden_size=32, layers=2, heads=2, intermediate_size=64, batch_size=4, warmup=2,
            lr=1e-2, min_lr=1e-3, eval_interval=5, eval_windows=8, threads=2)


@pytest.fixture(scope="module")
def programs(tmp_path_factory):
    return write_programs(tmp_path_factory.mktemp("learn") / "CB.programs", n_meshes=5)


@pytest.fixture(scope="module")
def bodies(programs):
    return [p["body"] for p in read_programs(programs)[1]]


@pytest.fixture(scope="module")
def prep(programs, tmp_path_factory):
    out = tmp_path_factory.mktemp("prep") / "PREP"
    prepare(programs, out)
    return out


# ---- tokenizers -------------------------------------------------------------------------------

def test_body_text_drops_header_and_comments():
    text = "# c\n%TEE 1.1\n%seed pillow\nE0 E1 P2 Re # note\ngp P2 sv 3969 4033 651 625 E2#x\n"
    assert body_text(text) == "E0 E1 P2 Re gp P2 sv 3969 4033 651 625 E2"


@pytest.mark.parametrize("kind", ["digit", "word"])
def test_round_trip_of_program_bodies(kind, bodies):
    tok = make_tokenizer(kind, words=word_vocabulary(K, 64) if kind == "word" else None)
    for body in bodies:
        ids = tok.encode(body, add_special_tokens=False)
        assert tok.unk_token_id not in ids
        assert tok.decode(ids) == body
        sample = encode_sample(tok, body)
        assert sample[0] == tok.bos_token_id and sample[-1] == tok.eos_token_id
        assert tok.decode(sample, skip_special_tokens=True) == body


def test_digit_tokens_split_numbers():
    tok = make_tokenizer("digit")
    assert len(tok) == len(SPECIAL_TOKENS) + len(DIGIT_PIECES) == 20
    pieces = tok.convert_ids_to_tokens(tok.encode("E8124 P5 Re gp P5 sv 305 0 7", add_special_tokens=False))
    assert pieces == ["▁E", "8", "1", "2", "4", "▁P", "5", "▁Re", "▁gp", "▁P", "5", "▁sv",
                      "▁", "3", "0", "5", "▁", "0", "▁", "7"]


def test_word_tokens_are_whole_words():
    words = word_vocabulary(20000, 30)
    tok = make_tokenizer("word", words=words)
    assert len(tok) == len(SPECIAL_TOKENS) + len(words)
    assert tok.convert_ids_to_tokens(tok.encode("E8124 P5 Re 305", add_special_tokens=False)) == \
        ["▁E8124", "▁P5", "▁Re", "▁305"]
    assert tok.encode("E20000", add_special_tokens=False) == [tok.unk_token_id]


def test_tokenizer_kind_errors():
    with pytest.raises(ValueError, match="unknown tokenizer kind"):
        make_tokenizer("bpe")
    with pytest.raises(ValueError, match="word list"):
        make_tokenizer("word")
    with pytest.raises(ValueError, match="no word list"):
        make_tokenizer("digit", words=["E0"])


def test_tokenizer_saves_and_loads(tmp_path, bodies):
    tok = make_tokenizer("digit")
    tok.save_pretrained(tmp_path)
    again = AutoTokenizer.from_pretrained(tmp_path, local_files_only=True)
    for body in bodies[:3]:
        assert again.encode(body) == tok.encode(body, add_special_tokens=False)
        assert again.decode(again.encode(body)) == body
    assert (again.bos_token_id, again.eos_token_id, again.pad_token_id) == (1, 2, 0)


# ---- prepare ----------------------------------------------------------------------------------

def test_prepare_writes_token_files(prep, programs):
    meta = json.loads((prep / "meta.json").read_text())
    index, progs = read_programs(programs)
    assert meta["tokenizer"] == "digit" and meta["vocab_size"] == 20 and meta["dtype"] == "uint16"
    assert meta["codebook"] == CODEBOOK and meta["k"] == K
    assert meta["header"].splitlines() == ["%TEE 1.1", f"%codebook {CODEBOOK} {K}", "%seed pillow"]
    tok = AutoTokenizer.from_pretrained(prep / "tokenizer", local_files_only=True)
    for split in ("train", "val"):
        stream = load_split(prep, split, meta)
        assert stream.dtype == np.uint16 and stream.size == meta["splits"][split]["tokens"]
        assert (prep / f"{split}.bin").stat().st_size == 2 * stream.size
        # the stream is every sample of the split, in index order, BOS body EOS
        expected = [p["body"] for p in progs if p["split"] == split]
        ends = np.flatnonzero(stream == meta["eos_token_id"])
        starts = np.r_[0, ends[:-1] + 1]
        got = [tok.decode(stream[s + 1:e]) for s, e in zip(starts, ends)]
        assert got == expected and len(got) == meta["splits"][split]["samples"]
        assert np.all(stream[starts] == meta["bos_token_id"])
    test = [p for p in progs if p["split"] == "test"]
    assert meta["splits"]["test"]["samples"] == len(test) > 0 and "tokens" not in meta["splits"]["test"]
    assert not (prep / "test.bin").exists()
    assert meta["max_sample_tokens"] == max(len(encode_sample(tok, p["body"])) for p in progs
                                            if p["split"] != "test")


def test_prepare_is_deterministic(programs, prep, tmp_path):
    again = tmp_path / "PREP"
    prepare(programs, again)
    for name in ("train.bin", "val.bin", "meta.json", "tokenizer/tokenizer.json"):
        assert (again / name).read_bytes() == (prep / name).read_bytes()


def test_prepare_word_tokenizer(programs, tmp_path):
    meta = prepare(programs, tmp_path / "W", tokenizer="word")
    tok = AutoTokenizer.from_pretrained(tmp_path / "W" / "tokenizer", local_files_only=True)
    stream = load_split(tmp_path / "W", "train", meta)
    train_bodies = [p["body"] for p in read_programs(programs)[1] if p["split"] == "train"]
    # one token per word, plus BOS and EOS per sample
    assert stream.size == sum(len(b.split()) + 2 for b in train_bodies)
    assert meta["vocab_size"] == len(tok) > 4000


def test_prepare_valid_only_keeps_the_programs_marked_geometric_ok(programs, tmp_path):
    import shutil

    folder = tmp_path / "CB.programs"
    shutil.copytree(programs, folder)
    with pytest.raises(LearnError, match="geometric_ok"):
        prepare(folder, tmp_path / "none", valid_only=True)
    index = json.loads((folder / "index.json").read_text())
    for e in index["programs"]:
        e["geometric_ok"] = [j != 1 for j in range(len(e["files"]))]       # every mesh's first reordering fails
    (folder / "index.json").write_text(json.dumps(index))
    every = prepare(folder, tmp_path / "all")
    valid = prepare(folder, tmp_path / "valid", valid_only=True)
    assert valid["valid_only"] and not every["valid_only"]
    for s in ("train", "val"):
        n = sum(len(e["files"]) > 1 for e in index["programs"] if e["split"] == s)
        assert valid["splits"][s]["dropped"] == n and every["splits"][s]["dropped"] == 0
        assert valid["splits"][s]["samples"] == every["splits"][s]["samples"] - n
    kept = [p["body"] for p in read_programs(folder)[1] if p["geometric_ok"] and p["split"] == "train"]
    data = load_split(tmp_path / "valid", "train")
    tok = AutoTokenizer.from_pretrained(str(tmp_path / "valid" / "tokenizer"))
    assert data.tolist() == [t for b in kept for t in encode_sample(tok, b)]


def test_prepare_bad_inputs(programs, tmp_path):
    with pytest.raises(LearnError, match="no index.json"):
        prepare(tmp_path / "nothing", tmp_path / "A")
    (tmp_path / "P").mkdir()
    (tmp_path / "P" / "index.json").write_text('{"programs": 3}')
    with pytest.raises(LearnError, match="expected"):
        prepare(tmp_path / "P", tmp_path / "A")
    index = json.loads((programs / "index.json").read_text())
    bad = tmp_path / "bad"
    bad.mkdir()
    first = index["programs"][0]["files"][0]
    (bad / first).write_text((programs / first).read_text() + "E9999999999 Q\n")
    (bad / "index.json").write_text(json.dumps({**index, "programs": [{**index["programs"][0],
                                                                        "files": [first]}]}))
    with pytest.raises(LearnError, match="not in the word vocabulary"):
        prepare(bad, tmp_path / "B", tokenizer="word")
    (tmp_path / "C").mkdir()
    (tmp_path / "C" / "keep.txt").write_text("mine")
    with pytest.raises(LearnError, match="exists"):
        prepare(programs, tmp_path / "C")
    assert (tmp_path / "C" / "keep.txt").read_text() == "mine"


# ---- training ---------------------------------------------------------------------------------

def _cfg(prep, out, **kw):
    return TrainConfig(prep=str(prep), out=str(out), **{**TINY, **kw})


def test_training_lowers_the_loss_and_saves_a_loadable_model(prep, tmp_path):
    out = tmp_path / "M"
    info = train(_cfg(prep, out, steps=40, checkpoint_interval=0))
    history = json.loads((out / "history.json").read_text())
    # uniform guessing over 20 tokens costs ln 20 = 3.0 nats; the model must learn the grammar's regularities
    assert history["train_loss"][0] > 2.7
    assert info["train_loss"] < 0.8 * history["train_loss"][0]
    assert info["val_loss"] is not None and info["val_loss"] < history["val_loss"][0] < np.log(20) + 0.3
    assert info["val_nats_per_word"] > info["val_loss"]
    meta = json.loads((out / "teemesh.json").read_text())
    for key in ("codebook", "k", "tokenizer", "max_length", "header", "bos_token_id", "eos_token_id",
                "parameters", "val_loss", "config"):
        assert key in meta
    assert meta["tokenizer"] == "digit" and meta["codebook"] == CODEBOOK and meta["k"] == K
    assert (out / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "checkpoint.pt").exists()
    model = AutoModelForCausalLM.from_pretrained(out, local_files_only=True)
    assert sum(p.numel() for p in model.parameters()) == meta["parameters"]
    model2, tok, meta2 = load_model(out)
    assert meta2 == meta and len(tok) == 20
    x = torch.tensor([[meta["bos_token_id"]] + tok.encode("E0 P1 Re gp P1 sv")])
    assert torch.equal(model(x).logits, model2(x).logits)
    gen = model2.generate(x, max_new_tokens=5, do_sample=False)
    assert gen.shape == (1, x.shape[1] + 5) or gen[0, -1] == meta["eos_token_id"]


def test_resume_after_a_kill_matches_an_uninterrupted_run(prep, tmp_path):
    whole = train(_cfg(prep, tmp_path / "whole", steps=10, checkpoint_interval=4))

    class Killed(Exception):
        pass

    def kill_at_7(step, loss):
        if step == 7:
            raise Killed

    out = tmp_path / "cut"
    with pytest.raises(Killed):
        train(_cfg(prep, out, steps=10, checkpoint_interval=4), on_step=kill_at_7)
    assert (out / "checkpoint.pt").exists() and not (out / "model.safetensors").exists()
    with pytest.raises(LearnError, match="exists"):
        train(_cfg(prep, out, steps=10, checkpoint_interval=4))
    with pytest.raises(LearnError, match="other settings"):
        train(_cfg(prep, out, steps=12, checkpoint_interval=4, resume=True))
    resumed = train(_cfg(prep, out, steps=10, checkpoint_interval=4, resume=True))
    assert resumed["resumed_from"] == 4
    with pytest.raises(LearnError, match="finished already"):
        train(_cfg(prep, out, steps=10, checkpoint_interval=4, resume=True))
    a = AutoModelForCausalLM.from_pretrained(tmp_path / "whole").state_dict()
    b = AutoModelForCausalLM.from_pretrained(out).state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    ha = json.loads((tmp_path / "whole" / "history.json").read_text())
    hb = json.loads((out / "history.json").read_text())
    assert ha == hb and whole["val_loss"] == resumed["val_loss"]


def test_train_rejects_bad_settings(prep, tmp_path):
    with pytest.raises(LearnError, match="multiple of 2 x --heads"):
        train(_cfg(prep, tmp_path / "x", hidden_size=30, heads=4))
    with pytest.raises(LearnError, match="at least 1"):
        train(_cfg(prep, tmp_path / "x", steps=0))
    with pytest.raises(LearnError, match="--lora"):
        train(_cfg(prep, tmp_path / "x", lora=True))
    with pytest.raises(LearnError, match="meta.json"):
        train(_cfg(tmp_path, tmp_path / "x"))
    with pytest.raises(LearnError, match="prepared with the digit tokenizer"):
        train(_cfg(prep, tmp_path / "x", base_model=str(tmp_path / "none")))
    need = context_length(load_prepared(prep))
    with pytest.raises(LearnError, match=f"shorter than {need} tokens"):
        train(_cfg(prep, tmp_path / "x", block_size=need - 1))


def test_context_holds_the_longest_sample_and_the_reserve(prep, tmp_path):
    meta = load_prepared(prep)
    need = context_length(meta)
    assert need % 64 == 0 and need - 64 < meta["max_sample_tokens"] + reserve_tokens(meta["k"]) <= need
    info = train(_cfg(prep, tmp_path / "M", steps=1, checkpoint_interval=0))
    assert info["max_length"] == need == info["config"]["block_size"]


def test_every_training_row_is_one_whole_sample(prep):
    meta = load_prepared(prep)
    data = load_split(prep, "train", meta)
    starts = sample_starts(data, meta)
    assert starts[0] == 0 and np.all(data[starts] == meta["bos_token_id"])
    ends = np.append(starts[1:], data.size)
    assert np.all(data[ends - 1] == meta["eos_token_id"])
    assert (ends - starts).max() <= meta["max_sample_tokens"]  # the longest may be a validation sample
    pick = np.array([0, len(starts) - 1, 1])
    x, y = _rows(data, starts, pick, context_length(meta), meta["pad_token_id"])
    for r, i in enumerate(pick):
        n = ends[i] - starts[i]
        assert np.array_equal(x[r, :n], data[starts[i]:ends[i]]) and np.array_equal(y[r, :n], x[r, :n])
        assert np.all(y[r, n:] == -100) and np.all(x[r, n:] == meta["pad_token_id"])
    # a base model's end-of-text is both markers: every other one starts a sample
    same = {**meta, "bos_token_id": meta["eos_token_id"]}
    merged = np.where(np.asarray(data) == meta["bos_token_id"], meta["eos_token_id"], data)
    assert np.array_equal(sample_starts(merged, same), starts)


# ---- command line ----------------------------------------------------------------------------

def test_cli_prepare_and_train(programs, tmp_path, capsys):
    prep_dir, model_dir = tmp_path / "PREP", tmp_path / "MODEL"
    assert main(["prepare", str(programs), "--out", str(prep_dir), "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["splits"]["train"]["samples"] > 0
    assert main(["prepare", str(programs), "--out", str(prep_dir)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["prepare", str(programs), "--out", str(prep_dir), "--force"]) == 0
    assert "digit tokenizer" in capsys.readouterr().out
    args = ["train", str(prep_dir), "--out", str(model_dir), "--steps", "3", "--hidden-size", "32", "--heads", "2",
            "--layers", "1", "--batch-size", "2", "--warmup", "1"]
    assert main(args + ["--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["steps"] == 3 and info["tokenizer"] == "digit"
    assert main(args) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(args + ["--hidden-size", "30", "--force"]) == 2
    assert main(["train", str(tmp_path / "nothing"), "--out", str(tmp_path / "M2")]) == 2
    err = capsys.readouterr().err
    assert "teemesh prepare" in err and "Traceback" not in err
    assert main(["prepare", str(tmp_path / "nothing"), "--out", str(tmp_path / "P2")]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["prepare", str(programs), "--out", str(tmp_path / "P3"), "--tokenizer", "bpe"])
    assert exc.value.code == 2
    assert main(["convert-gguf", str(tmp_path / "none.gguf"), "--out", str(tmp_path / "G")]) == 2
    assert "no such" in capsys.readouterr().err
    assert not Path(tmp_path / "M2").exists()

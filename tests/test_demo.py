"""``teemesh demo``: the folder rules, a missing stage failing loudly, and one real
``teemesh demo --quick`` run whose report and pictures are checked."""

import json
import os
import subprocess
import sys

import pytest

from teemesh.cli import main
from teemesh.demo import REPORT_FORMAT, STAGES, DemoConfig, report_markdown

pytest.importorskip("torch")
pytest.importorskip("transformers")


def test_an_existing_folder_is_kept_without_force(tmp_path, capsys):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    assert main(["demo", "--quick", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["demo", "--quick", "--out", str(out), "--force"]) == 2       # not a demo folder: left alone
    assert "not written by teemesh demo" in capsys.readouterr().err
    assert (out / "mine.txt").read_text() == "keep me"


def test_a_missing_stage_fails_the_demo_with_a_partial_report(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "teemesh.datasets", None)               # the module cannot be imported
    out = tmp_path / "demo"
    assert main(["demo", "--quick", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "teemesh.datasets" in err and "Traceback" not in err
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "failed" and report["failed_stage"] == "dataset"
    assert "Status: **failed**" in (out / "report.md").read_text()


def test_report_markdown_renders_a_partial_report():
    text = report_markdown({"status": "failed", "failed_stage": "train", "error": "boom", "quick": True, "seed": 0,
                            "timings": {"dataset": 1.0}})
    assert "failed" in text and "boom" in text and "| 1.0 |" in text


def test_quick_preset_is_smaller_than_the_full_demo():
    full, quick = DemoConfig(), DemoConfig.quick_preset()
    assert quick.quick and quick.meshes < full.meshes and quick.train_steps < full.train_steps
    assert DemoConfig.quick_preset(seed=3).seed == 3


@pytest.fixture(scope="module")
def quick_demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "teemesh-demo"
    env = {**os.environ, "TEEMESH_PROGRESS": "0", "HF_HUB_OFFLINE": "1", "TOKENIZERS_PARALLELISM": "false"}
    proc = subprocess.run([sys.executable, "-m", "teemesh", "demo", "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=600, env=env)
    return out, proc


def test_quick_demo_runs_every_stage(quick_demo):
    out, proc = quick_demo
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads((out / "report.json").read_text())
    assert report["format"] == REPORT_FORMAT and report["status"] == "ok" and report["quick"] is True
    assert set(report["timings"]) == set(STAGES)
    rt = report["roundtrip"]
    assert rt["meshes"] == report["dataset"]["meshes"] and 0 <= rt["exact_rate"] <= 1
    assert rt["decomposed"] > 0 and rt["tokens_per_face"] > 0
    assert rt["connectivity_exact"] == rt["decomposed"] and rt["max_error"] < 1e-6   # round trips are exact
    ks = [row["k"] for row in report["study"]["curve"]]
    assert ks == sorted(ks) and report["codebook"]["k"] == DemoConfig.quick_preset().k
    assert report["train"]["steps"] == DemoConfig.quick_preset().train_steps
    con, free = report["sampling"]["constrained"], report["sampling"]["unconstrained"]
    assert con["samples"] == DemoConfig.quick_preset().samples
    assert free["samples"] == DemoConfig.quick_preset().unconstrained_samples
    assert con["valid_rate"] >= free["valid_rate"] and con["valid_rate"] > 0       # the constraint helps
    ev = report["evaluation"]
    assert ev.get("skipped") or {"mmd", "cov", "nna"} <= set(ev)
    assert "built" in report["completion"]


def test_quick_demo_writes_pictures_programs_and_meshes(quick_demo):
    out, proc = quick_demo
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads((out / "report.json").read_text())
    assert {"dataset.png", "construction.png"} <= set(report["pictures"])
    for name in report["pictures"]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "report.md").read_text()
    for name in report["pictures"]:
        assert f"]({name})" in md
    assert (out / "codebook.npz").exists() and (out / "model" / "teemesh.json").exists()
    assert len(list((out / "samples").glob("constrained_*.tee"))) == DemoConfig.quick_preset().samples
    assert len(list((out / "samples").glob("*.obj"))) == sum(
        round(report["sampling"][m]["built_rate"] * report["sampling"][m]["samples"])
        for m in ("constrained", "unconstrained"))


def test_the_constraint_allows_every_training_program_of_the_demo(quick_demo):
    """Replayed token by token with the model's own budget and the default (SPEC) limits, no training or
    validation sample of the demo meets a forbidden token: the sampler can write every one of them."""
    from teemesh.learn.constrain import TeeConstraint, TokenPieces, first_forbidden
    from teemesh.learn.model import load_model
    from teemesh.learn.prepare import load_prepared, load_split
    from teemesh.learn.train import sample_starts

    out, proc = quick_demo
    assert proc.returncode == 0, proc.stderr[-3000:]
    _, tokenizer, meta = load_model(out / "model")
    prep = load_prepared(out / "prep")
    pieces = TokenPieces.from_tokenizer(tokenizer, [meta["eos_token_id"]])
    replayed = 0
    for split in ("train", "val"):
        data = load_split(out / "prep", split, prep)
        starts = sample_starts(data, prep)
        for s, e in zip(starts, [*starts[1:], data.size]):
            c = TeeConstraint(pieces, meta["k"], max_new_tokens=meta["max_length"] - 1)
            assert first_forbidden(c, data[s + 1:e].tolist()) is None
            replayed += 1
    assert replayed == sum(prep["splits"][s]["samples"] for s in ("train", "val")) > 0


def test_quick_demo_reports_the_ceilings_beside_the_samples(quick_demo):
    out, proc = quick_demo
    assert proc.returncode == 0, proc.stderr[-3000:]
    ev = json.loads((out / "report.json").read_text())["evaluation"]
    if ev.get("skipped"):
        pytest.skip(ev["skipped"])
    assert ev["ceiling"]["train"]["n"] == min(ev["samples"], json.loads(
        (out / "report.json").read_text())["dataset"]["splits"]["train"])
    assert ev["ceiling"]["codebook"] is not None and ev["ceiling"]["codebook_failed"] == 0
    assert 0 <= ev["copies"] <= ev["samples"]
    assert "test meshes through the codebook" in (out / "report.md").read_text()
    assert (out / "nearest.png").exists()

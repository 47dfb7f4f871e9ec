"""Hostile input to training: a junk checkpoint, a moved run folder, the checkpoint's mode."""

from __future__ import annotations

import os
import shutil
import stat

import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")

from learn_programs import write_programs  # noqa: E402
from teemesh.learn import LearnError  # noqa: E402
from teemesh.learn.prepare import prepare  # noqa: E402
from teemesh.learn.train import TrainConfig, train  # noqa: E402

TINY = dict(hidden_size=16, layers=1, heads=2, intermediate_size=32, batch_size=2, warmup=1,
            lr=1e-2, min_lr=1e-3, eval_interval=4, eval_windows=2, threads=1, quiet=True)


@pytest.fixture(scope="module")
def prep(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile-learn")
    out = root / "PREP"
    prepare(write_programs(root / "CB.programs", n_meshes=3), out)
    return out


class Killed(Exception):
    pass


def _kill_at(n):
    def on_step(step, loss):
        if step == n:
            raise Killed
    return on_step


def test_junk_checkpoint_is_a_learn_error(prep, tmp_path):
    out = tmp_path / "m"
    with pytest.raises(Killed):
        train(TrainConfig(prep=str(prep), out=str(out), steps=4, checkpoint_interval=2, **TINY), on_step=_kill_at(3))
    for junk in (b"not a checkpoint", b"PK\x03\x04" + bytes(100), b""):
        (out / "checkpoint.pt").write_bytes(junk)
        with pytest.raises(LearnError, match="checkpoint"):
            train(TrainConfig(prep=str(prep), out=str(out), steps=4, checkpoint_interval=2, resume=True, **TINY))


def test_a_moved_run_folder_resumes_and_the_checkpoint_follows_the_umask(prep, tmp_path):
    out = tmp_path / "m"
    old = os.umask(0o022)
    try:
        with pytest.raises(Killed):
            train(TrainConfig(prep=str(prep), out=str(out), steps=4, checkpoint_interval=2, **TINY),
                  on_step=_kill_at(3))
    finally:
        os.umask(old)
    assert stat.S_IMODE((out / "checkpoint.pt").stat().st_mode) == 0o644
    moved = tmp_path / "elsewhere"
    shutil.move(out, moved)
    info = train(TrainConfig(prep=str(prep), out=str(moved), steps=4, checkpoint_interval=2, resume=True, **TINY))
    assert info["resumed_from"] == 2 and (moved / "model.safetensors").exists()


def test_sigkill_then_resume_gives_the_same_weights(prep, tmp_path):
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from safetensors.numpy import load_file

    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root / "reference"), "TEEMESH_PROGRESS": "0"}
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in TINY.items() if k != "quiet"]

    def run(out, *extra):
        return subprocess.Popen([sys.executable, "-m", "teemesh", "train", str(prep), "--out", str(out), "--steps",
                                 "8", "--checkpoint-interval", "2", "--quiet", *flags, *extra], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    assert run(tmp_path / "whole").wait() == 0
    cut = tmp_path / "cut"
    proc = run(cut)
    deadline = time.monotonic() + 300
    while proc.poll() is None and not (cut / "checkpoint.pt").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, "training ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (cut / "model.safetensors").exists()
    assert run(cut, "--resume").wait() == 0
    a, b = load_file(tmp_path / "whole" / "model.safetensors"), load_file(cut / "model.safetensors")
    assert a.keys() == b.keys() and all((a[k] == b[k]).all() for k in a)

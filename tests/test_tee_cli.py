"""`tee-check`: exit codes, rendering, JSON contract, usage errors."""

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from teemesh.tee.check_cli import main

REFERENCE = Path(__file__).resolve().parents[1] / "reference"
H = "%TEE 1.1\n%seed cube\n"


@pytest.fixture
def files(tmp_path):
    def make(name, content):
        p = tmp_path / name
        p.write_bytes(content.encode() if isinstance(content, str) else content)
        return str(p)
    return make


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_valid_file(capsys, files):
    f = files("ok.tee", H + "E1 P1 Re gp P1 sv 1 4 7 E2\n")
    code, out, err = run(capsys, f)
    assert code == 0 and err == ""
    assert out == f"{f}: valid, 2 extrusions, 14 tokens, remembered P0 P1\n"


def test_invalid_file_renders_diagnostics(capsys, files):
    f = files("bad.tee", H + "E012 E1 Re\n")
    code, out, _ = run(capsys, f)
    assert code == 1
    assert out.splitlines() == [
        f"{f}:3:1: error[TEE-E005]: number 'E012' has a leading zero",
        "  hint: write E12",
        f"{f}:3:9: error[TEE-E046]: 'Re' after E1 without P<n>",
        "  hint: write E1 P1 Re",
        f"{f}: invalid, 2 errors",
    ]


def test_json_contract(capsys, files):
    a = files("a.tee", H + "E1 E2 P2 Re\n")
    b = files("b.tee", b"%TEE 1.1\n%seed cube\n\xff")
    code, out, _ = run(capsys, a, b, "--json")
    assert code == 1
    doc = json.loads(out)
    assert [f["path"] for f in doc["files"]] == [a, b]
    fa, fb = doc["files"]
    assert fa == {"path": a, "valid": True, "diagnostics": [], "extrusions": 2, "tokens": 8, "remembered": [0, 2]}
    assert fb["valid"] is False and fb["remembered"] is None
    assert fb["diagnostics"] == [{"code": "TEE-E001", "message": "not UTF-8: invalid byte 0xff (in ff)",
                                  "line": 3, "col": 1, "hint": "TEE files are UTF-8 text; re-encode the file"}]


def test_unreadable_file_is_exit_2(capsys, files, tmp_path):
    ok = files("ok.tee", H)
    bad = files("bad.tee", "E1\n")
    missing = str(tmp_path / "nope.tee")
    code, out, err = run(capsys, ok, missing)
    assert code == 2 and "nope.tee: cannot read" in err
    code, _, _ = run(capsys, bad, missing)
    assert code == 2
    code, out, _ = run(capsys, missing, "--json")
    doc = json.loads(out)
    assert code == 2 and doc["files"][0]["valid"] is False and "cannot read" in doc["files"][0]["error"]
    code, _, err = run(capsys, str(tmp_path))           # a directory
    assert code == 2 and "cannot read" in err


def test_codebook_size_and_limits(capsys, files):
    f = files("k.tee", H + "E19 E20 E21\n")
    assert run(capsys, f)[0] == 0
    code, out, _ = run(capsys, f, "--codebook-size", "20", "--json")
    assert code == 1 and [d["code"] for d in json.loads(out)["files"][0]["diagnostics"]] == ["TEE-E060"] * 2
    code, out, _ = run(capsys, f, "--max-tokens", "5", "--json")
    assert [d["code"] for d in json.loads(out)["files"][0]["diagnostics"]] == ["TEE-E081"]
    code, out, _ = run(capsys, f, "--max-extrusions", "1", "--max-diagnostics", "1", "--json")
    assert [d["code"] for d in json.loads(out)["files"][0]["diagnostics"]] == ["TEE-E082"]
    code, out, _ = run(capsys, f, "--max-file-bytes", "10", "--json")
    assert [d["code"] for d in json.loads(out)["files"][0]["diagnostics"]] == ["TEE-E080"]
    assert run(capsys, f, "--max-loop-ids", "3", "--max-output-faces", "7")[0] == 0


@pytest.mark.parametrize("argv", [[], ["--json"], ["f.tee", "--max-tokens", "0"], ["f.tee", "--max-tokens", "x"],
                                  ["f.tee", "--codebook-size", "-1"], ["f.tee", "--bogus"]])
def test_usage_errors_are_exit_2(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == "" and "tee-check: error:" in err


def test_help_is_exit_0(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "--codebook-size" in out and "--max-loop-ids" in out


def test_stdin(capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO((H + "E1\n").encode())))
    code, out, _ = run(capsys, "-")
    assert code == 0 and out.startswith("<stdin>: valid, 1 extrusion, 5 tokens")


def test_python_m_entry_point(files):
    f = files("m.tee", H + "gp P0 sv 1 4 4 E1\n")
    env = {**os.environ, "PYTHONPATH": str(REFERENCE)}
    proc = subprocess.run([sys.executable, "-m", "teemesh.tee.check_cli", f, "--json"],
                          capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert json.loads(proc.stdout)["files"][0]["diagnostics"][0]["code"] == "TEE-E064"
    assert proc.stderr == ""

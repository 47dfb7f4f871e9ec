"""The conformance suite and its runner (SPEC.md section 8)."""

import json
import os
import re
import shlex
import sys
from pathlib import Path

import pytest

from teemesh.tee import CODES
from teemesh.tee.conformance import (Violation, default_suite, load_suite, main, parse_stdout, reference_build,
                                     reference_impl, regenerate)

ROOT = Path(__file__).resolve().parents[1]
SUITE = ROOT / "conformance" / "tee-1.1"
CASES = load_suite(SUITE)


def test_default_suite_is_the_repository_suite():
    assert default_suite() == SUITE


def test_suite_size_and_coverage():
    valid = [c for c in CASES if c.valid]
    invalid = [c for c in CASES if not c.valid]
    assert len(valid) >= 60 and len(invalid) >= 60 and len(CASES) >= 260
    build = [c for c in CASES if c.mode == "build"]
    assert sum(c.valid for c in build) >= 25 and sum(not c.valid for c in build) >= 6
    expected = {json.loads(c.expected.read_text())["error"] for c in invalid}
    # every code; an unusable codebook (TEE-E093) is exit status 2, not a case, and the
    # regularisation of SPEC 11.3 makes TEE-E090 unreachable
    assert expected == set(CODES) - {"TEE-E093", "TEE-E090"}
    executor = {json.loads(c.expected.read_text())["error"] for c in build if not c.valid}
    assert executor >= ({c for c, i in CODES.items() if i.cls == "executor"} - {"TEE-E093", "TEE-E090"}
                        | {"TEE-E060", "TEE-E084"})
    # every token and header form appears in some valid case
    text = " ".join(c.path.read_bytes().decode("utf-8") for c in valid)
    for form in ["%TEE 1.1", "%codebook sha256:", "%seed cube", "%seed pillow", "%seed mesh sha256:",
                 " faces ", " ref ", " Re", "gp P0", " sv ", "E0", "\r\n", "#", "\t"]:
        assert form in text, form


def test_case_names_and_layout():
    for c in CASES:
        kind, category, name = c.name.split("/")
        assert (kind == "valid") == c.valid and category == c.category
        assert (c.mode == "build") == (category == "geometry")
        assert all(re.fullmatch(r"S-[0-9.]+-[0-9]+", s) for s in c.statements)
        suffix = ".obj" if c.mode == "build" and c.valid else ".json"
        assert c.path == SUITE / f"{c.name}.tee" and c.expected == SUITE / f"{c.name}{suffix}"
        if c.mode == "build":
            assert c.codebook.parent == SUITE / "data" and c.codebook.suffix == ".json"
            assert c.seed is None or (c.seed.parent == SUITE / "data" and c.seed.suffix == ".obj")
            if c.valid:
                continue
        exp = json.loads(c.expected.read_text())
        assert set(exp) == ({"valid", "extrusions", "remembered"} if c.valid else {"error"})


def test_manifest_and_expected_outputs_are_in_sync():
    assert regenerate(SUITE, write=False) == []


@pytest.mark.parametrize("case", [c for c in CASES if not c.valid], ids=lambda c: c.name)
def test_reference_reports_exactly_the_named_fault(case, tmp_path):
    # one fault, one code (TEE-E085 comes with the errors it caps)
    if case.mode == "build":
        status, out, _ = reference_build(case.path, case.codebook, case.seed, case.options, tmp_path / "out.obj")
        assert status == 1 and not (tmp_path / "out.obj").exists()
    else:
        _, out, _ = reference_impl(case.path, case.options)
    want = json.loads(case.expected.read_text())["error"]
    assert out["valid"] is False
    assert set(out["codes"]) - ({"TEE-E004"} if want == "TEE-E085" else set()) - {SECOND_FAULT.get(case.name)} == {want}


# the cases that test which checks run after another fault (SPEC 5, 8.1) carry that fault on purpose
SECOND_FAULT = {
    "invalid/semantic/semantic-after-control-character": "TEE-E002",
    "invalid/semantic/semantic-after-byte-order-mark": "TEE-E003",
    "invalid/semantic/semantic-after-header-error": "TEE-E023",
    "invalid/semantic/index-above-given-size-zero-k": "TEE-E029",
    "invalid/semantic/index-above-given-size-malformed-k": "TEE-E027",
    "invalid/limit/loop-too-long-after-syntax-error": "TEE-E046",
}


def test_second_faults_are_reported():
    for name, code in SECOND_FAULT.items():
        case = next(c for c in CASES if c.name == name)
        assert code in reference_impl(case.path, case.options)[1]["codes"], name


def test_runner_with_the_reference(capsys):
    code = main(["--impl", "reference"])
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    assert out[-1] == f"{len(CASES)} passed, 0 failed"
    assert len(out) == len(CASES) + 1 and all(line.startswith("PASS ") for line in out[:-1])


def test_runner_filter(capsys):
    assert main(["--impl", "reference", "--filter", "invalid/limit/*"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == "6 passed, 0 failed"
    assert main(["--impl", "reference", "--filter", "bow-tie"]) == 0
    assert capsys.readouterr().out.splitlines() == ["PASS invalid/semantic/bow-tie", "1 passed, 0 failed"]
    # a pattern matches a substring of the name: zoom* keeps the cases whose name contains zoom
    assert main(["--impl", "reference", "--filter", "zoom*", "--mode", "check"]) == 0
    out = capsys.readouterr().out.splitlines()
    zoom = [c.name for c in CASES if "zoom" in c.name and c.mode == "check"]
    assert len(zoom) >= 4 and out == [f"PASS {n}" for n in zoom] + [f"{len(zoom)} passed, 0 failed"]


def test_parse_stdout():
    assert parse_stdout(b' {"valid": true}\n') == {"valid": True}
    assert parse_stdout(b'{"valid": true}\n{"valid": false}\n') == "several JSON objects on stdout (expected one)"
    assert parse_stdout(b'{"valid": true} done\n') == "text after the JSON object on stdout"
    assert parse_stdout(b" \n") is None and parse_stdout(b"[1]").startswith("stdout holds")
    assert parse_stdout(b"hello") == "no JSON object on stdout"
    assert isinstance(parse_stdout(b"\xff"), Violation)


def test_runner_reports_protocol_violations_as_such(capsys, tmp_path, monkeypatch):
    two = tmp_path / "two.py"
    two.write_text("import json\nfor _ in range(2):\n    print(json.dumps({'valid': False, 'codes': ['TEE-E020']}))\n"
                   "raise SystemExit(1)\n")
    assert main(["--impl", f"{shlex.quote(sys.executable)} {two}", "--filter", "empty-file"]) == 1
    assert "protocol violation: several JSON objects on stdout" in capsys.readouterr().out
    # a build that exits 0 without writing an OBJ is a protocol violation, not "built an invalid file"
    lazy = tmp_path / "lazy.py"
    lazy.write_text("print('{}')\n")
    monkeypatch.chdir(tmp_path)                 # a relative path in CMD: against the current directory
    assert main(["--impl", f"{shlex.quote(sys.executable)} lazy.py", "--filter", "geometry/too-many-faces"]) == 1
    out = capsys.readouterr().out
    assert "FAIL invalid/geometry/too-many-faces: protocol violation: exit status 0 but no OBJ was written" in out


def test_runner_reports_failures(capsys, tmp_path):
    # a broken implementation: says everything is valid
    fake = tmp_path / "fake.py"
    fake.write_text("import json\nprint(json.dumps({'valid': True, 'codes': [], 'extrusions': 0, 'remembered': [0]}))\n")
    cmd = f"{shlex.quote(sys.executable)} {shlex.quote(str(fake))}"
    code = main(["--impl", cmd, "--filter", "header/seed-"])
    out = capsys.readouterr().out.splitlines()
    assert code == 1
    assert "FAIL invalid/header/seed-cube-extra-argument: accepted an invalid file (expected TEE-E027)" in out
    assert "FAIL valid/header/seed-mesh: extrusions: expected 1, got 0" in out
    passed, failed = (int(x.split()[0]) for x in out[-1].split(", "))
    assert out[-1] == f"{passed} passed, {failed} failed" and failed > 0


def test_runner_protocol_violations(capsys, tmp_path):
    cases = {
        "silent.py": "pass\n",
        "badexit.py": "import json, sys\nprint(json.dumps({'valid': False, 'codes': ['TEE-E020']}))\nsys.exit(0)\n",
    }
    for name, body in cases.items():
        (tmp_path / name).write_text(body)
        assert main(["--impl", f"{shlex.quote(sys.executable)} {tmp_path / name}", "--filter", "empty-file"]) == 1
    out = capsys.readouterr().out
    assert "no JSON object on stdout (exit 0)" in out
    assert "exit status 0 does not match valid=False" in out
    assert main(["--impl", str(tmp_path / "does-not-exist"), "--filter", "empty-file"]) == 1
    assert "cannot run" in capsys.readouterr().out


def test_runner_usage_and_suite_errors(capsys, tmp_path):
    assert main([]) == 2
    assert main(["--impl", "reference", "--suite", str(tmp_path)]) == 2
    (tmp_path / "manifest.json").write_text('{"cases": [{"name": "x"}]}')
    assert main(["--impl", "reference", "--suite", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "manifest.json" in err and "malformed case" in err


def test_runner_drives_the_protocol_command(capsys, monkeypatch):
    # the command-line protocol end to end, on a sample of categories (one subprocess per case)
    monkeypatch.setenv("PYTHONPATH", str(ROOT / "reference") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = f"{shlex.quote(sys.executable)} -m teemesh.tee.conformance_impl"
    code = main(["--impl", cmd, "--filter", "*/*/c[or]*", "--mode", "check"])     # 17 cases, one with options
    out = capsys.readouterr().out.splitlines()
    n = int(out[-1].split()[0])
    assert code == 0 and n >= 10 and out[-1] == f"{n} passed, 0 failed"

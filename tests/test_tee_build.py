"""Building TEE files: `tee-check --build`, the conformance build mode and its cases (SPEC.md 8)."""

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from teemesh.geometry.records import records_checksum, records_from_json, save_records
from teemesh.mesh import check_feq
from teemesh.mesh.io import read_mesh, write_mesh
from teemesh.tee import conformance_impl
from teemesh.tee.checking import load_codebook
from teemesh.tee.check_cli import main
from teemesh.tee.conformance import (Case, SuiteError, compare_mesh_files, load_suite, main as runner,
                                     reference_build, run_case)

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "reference"
SUITE = ROOT / "conformance" / "tee-1.1"
DATA = SUITE / "data"
CB = DATA / "codebook-main.json"
SMALL = DATA / "codebook-small.json"
GRID3 = DATA / "seed-grid3.obj"
CASES = load_suite(SUITE)
BUILD = [c for c in CASES if c.mode == "build"]
BY_NAME = {c.name: c for c in CASES}
H = "%TEE 1.1\n%seed cube\n"


def case(name):
    return BY_NAME[name]


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def files(tmp_path):
    def make(name, content):
        p = tmp_path / name
        p.write_bytes(content.encode() if isinstance(content, str) else content)
        return p
    return make


def env():
    return {**os.environ, "PYTHONPATH": str(REFERENCE) + os.pathsep + os.environ.get("PYTHONPATH", "")}


# -- tee-check --build -------------------------------------------------------------------------

def test_build_valid_file(capsys):
    c = case("valid/geometry/cube-chain")
    code, out, err = run(capsys, c.path, "--build", "--codebook", CB)
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0] == f"{c.path}: valid, 3 extrusions, 7 tokens, remembered P0"
    assert lines[1] == f"{c.path}: built 20 vertices, 18 faces, FEQ"


def test_build_json(capsys):
    c = case("valid/geometry/mesh-grid3-sub-block")
    code, out, _ = run(capsys, c.path, "--build", "--codebook", CB, "--seed", GRID3, "--json")
    assert code == 0
    (f,) = json.loads(out)["files"]
    V, F = read_mesh(c.expected)
    assert f["valid"] is True and f["diagnostics"] == []
    assert f["built"] == {"vertices": len(V), "faces": len(F), "feq": True}
    assert f["remembered"] == [0, 1, 2] and f["extrusions"] == 3


def test_without_build_json_has_no_built_key(capsys):
    code, out, _ = run(capsys, case("valid/geometry/cube-chain").path, "--codebook", CB, "--json")
    assert code == 0 and "built" not in json.loads(out)["files"][0]


def test_out_writes_the_expected_mesh_and_refuses_to_overwrite(capsys, tmp_path):
    c = case("valid/geometry/cube-union-stacked")
    obj = tmp_path / "out.obj"
    code, out, _ = run(capsys, c.path, "--build", "--codebook", CB, "--out", obj)
    assert code == 0 and out.splitlines()[-1].endswith(f"FEQ, written to {obj}")
    assert compare_mesh_files(obj, c.expected) is None
    first = obj.read_bytes()
    code, _, err = run(capsys, c.path, "--build", "--codebook", CB, "--out", obj)
    assert code == 2 and "file exists" in err and "--force" in err
    assert obj.read_bytes() == first
    obj.write_text("old")
    code, _, _ = run(capsys, c.path, "--build", "--codebook", CB, "--out", obj, "--force")
    assert code == 0 and obj.read_bytes() == first              # same inputs, same bytes


def test_json_reports_the_output_path(capsys, tmp_path):
    obj = tmp_path / "m.obj"
    code, out, _ = run(capsys, case("valid/geometry/cube-one-extrusion").path, "--build", "--codebook", CB,
                       "--out", obj, "--json")
    (f,) = json.loads(out)["files"]
    assert code == 0 and f["out"] == str(obj) and f["built"] == {"vertices": 12, "faces": 10, "feq": True}


def test_other_output_formats(capsys, tmp_path):
    for suffix in (".off", ".ply"):
        out = tmp_path / f"m{suffix}"
        assert run(capsys, case("valid/geometry/cube-chain").path, "--build", "--codebook", CB, "--out", out)[0] == 0
        V, F = read_mesh(out)
        assert (len(V), len(F)) == (20, 18)


def test_build_error_is_a_diagnostic(capsys):
    c = case("invalid/geometry/union-covers-whole-mesh")
    code, out, _ = run(capsys, c.path, "--build", "--codebook", CB)
    assert code == 1
    lines = out.splitlines()
    assert lines[0].startswith(f"{c.path}: valid, 2 extrusions")
    assert lines[1].startswith(f"{c.path}:4:") and "error[TEE-E091]" in lines[1]
    assert lines[-1] == f"{c.path}: cannot be built, 1 error"
    code, out, _ = run(capsys, c.path, "--build", "--codebook", CB, "--json")
    (f,) = json.loads(out)["files"]
    assert code == 1 and f["valid"] is False and f["built"] is None
    assert [d["code"] for d in f["diagnostics"]] == ["TEE-E091"]
    assert f["remembered"] == [0, 1]


def test_nothing_is_written_when_the_build_fails(capsys, tmp_path):
    obj = tmp_path / "out.obj"
    for name in ("invalid/geometry/union-covers-whole-mesh", "invalid/geometry/result-not-feq"):
        code, _, _ = run(capsys, case(name).path, "--build", "--codebook", CB, "--out", obj)
        assert code == 1 and not obj.exists()


def test_result_not_feq(capsys):
    c = case("invalid/geometry/result-not-feq")
    code, out, _ = run(capsys, c.path, "--build", "--codebook", CB, "--json")
    (f,) = json.loads(out)["files"]
    assert code == 1 and f["built"] == {"vertices": 4, "faces": 2, "feq": False}
    (d,) = f["diagnostics"]
    assert d["code"] == "TEE-E095" and "self_adjacent_loop" in d["message"] and (d["line"], d["col"]) == (2, 1)


def test_statically_invalid_file_is_not_built(capsys, files):
    f = files("bad.tee", H + "E0 P2 Re\n")
    code, out, _ = run(capsys, f, "--build", "--codebook", CB, "--json")
    (r,) = json.loads(out)["files"]
    assert code == 1 and r["built"] is None and [d["code"] for d in r["diagnostics"]] == ["TEE-E061"]


def test_codebook_gives_size_and_checksum(capsys, files):
    cb = load_codebook(CB)
    assert cb.size == 13 and "sha256:" + cb.sha256 == records_checksum(cb.records)
    f = files("big.tee", H + "E13\n")
    code, out, _ = run(capsys, f, "--codebook", CB)
    assert code == 1 and "TEE-E060" in out and "13 records" in out
    good = files("good.tee", f"%TEE 1.1\n%codebook sha256:{cb.sha256} 13\n%seed cube\nE12\n")
    assert run(capsys, good, "--codebook", CB)[0] == 0
    assert run(capsys, good, "--codebook", CB, "--build")[0] == 0
    code, out, _ = run(capsys, good, "--codebook", SMALL)
    assert code == 1 and out.count("TEE-E034") == 2               # size and checksum both differ
    code, _, err = run(capsys, good, "--codebook", CB, "--codebook-size", 12)
    assert code == 2 and "13 records" in err
    assert run(capsys, good, "--codebook", CB, "--codebook-size", 13)[0] == 0


def test_npz_and_json_codebooks_agree(capsys, tmp_path):
    records = records_from_json(CB.read_text())
    npz = tmp_path / "cb.npz"
    save_records(npz, records)
    assert load_codebook(npz).sha256 == load_codebook(CB).sha256
    c = case("valid/geometry/cube-codebook-directive")            # its %codebook names the JSON's checksum
    a, b = tmp_path / "a.obj", tmp_path / "b.obj"
    assert run(capsys, c.path, "--build", "--codebook", npz, "--out", a)[0] == 0
    assert run(capsys, c.path, "--build", "--codebook", CB, "--out", b)[0] == 0
    assert a.read_bytes() == b.read_bytes()


def test_unusable_codebook_is_exit_2(capsys, files, tmp_path):
    prog = case("valid/geometry/cube-chain").path
    bad = {
        "missing": tmp_path / "nope.json",
        "garbage": files("garbage.json", b"\x00\xff\xfe"),
        "not-json": files("text.json", "hello"),
        "wrong-format": files("other.json", '{"format": "something", "records": []}'),
        "no-records": files("empty.json", '{"format": "teemesh.extrusion-record/1", "records": []}'),
        "broken-npz": files("broken.npz", b"PK\x03\x04 not really a zip"),
        "directory": tmp_path,
    }
    for what, path in bad.items():
        code, out, err = run(capsys, prog, "--build", "--codebook", path)
        assert code == 2 and out == "" and "error[TEE-E093]" in err, what
        code, out, _ = run(capsys, prog, "--codebook", path, "--json")
        doc = json.loads(out)
        assert code == 2 and doc["files"] == [] and doc["error"]["code"] == "TEE-E093", what


def test_seed_mesh(capsys, files, tmp_path):
    c = case("valid/geometry/mesh-grid3-one-face")
    assert run(capsys, c.path, "--build", "--codebook", CB, "--seed", GRID3)[0] == 0
    code, out, _ = run(capsys, c.path, "--build", "--codebook", CB)               # no --seed
    assert code == 1 and "error[TEE-E094]" in out and "hint: pass --seed MESH" in out
    code, out, _ = run(capsys, c.path, "--build", "--codebook", CB, "--seed", DATA / "seed-box.obj")
    assert code == 1 and "checksum" in out
    # a seed given to a program with a built-in seed is not used
    a, b = tmp_path / "a.obj", tmp_path / "b.obj"
    prog = case("valid/geometry/cube-chain").path
    assert run(capsys, prog, "--build", "--codebook", CB, "--seed", GRID3, "--out", a)[0] == 0
    assert run(capsys, prog, "--build", "--codebook", CB, "--out", b)[0] == 0
    assert a.read_bytes() == b.read_bytes()


def test_unusable_seed_mesh_is_exit_2(capsys, files, tmp_path):
    prog = case("valid/geometry/mesh-grid3-one-face").path
    tri = files("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n")
    grid = read_mesh(GRID3)
    open_mesh = tmp_path / "open.obj"
    write_mesh(open_mesh, grid[0], grid[1][1:])
    for path in (tmp_path / "nope.obj", files("x.obj", "v 1 2\n"), tri, open_mesh, files("mesh.stl", "solid")):
        code, out, err = run(capsys, prog, "--build", "--codebook", CB, "--seed", path)
        assert code == 2 and out == "" and "seed mesh" in err, path


def test_usage_errors(capsys, tmp_path):
    prog = case("valid/geometry/cube-chain").path
    code, _, err = run(capsys, prog, "--build")
    assert code == 2 and "--build needs --codebook" in err and "hint:" in err
    for argv, msg in [
        (["--codebook", CB, "--seed", GRID3], "--seed needs --build"),
        (["--codebook", CB, "--out", tmp_path / "o.obj"], "--out needs --build"),
        (["--build", "--codebook", CB, "--force"], "--force needs --out"),
        (["--build", "--codebook", CB, prog, "--out", tmp_path / "o.obj"], "exactly one FILE"),
        (["--build", "--codebook", CB, "--out", tmp_path / "o.stl"], "unsupported file extension"),
    ]:
        code, out, err = run(capsys, prog, *argv)
        assert code == 2 and msg in err and out == "", msg
    assert not (tmp_path / "o.obj").exists()


def test_several_files_and_stdin(capsys, monkeypatch):
    import io
    good, bad = case("valid/geometry/cube-chain").path, case("invalid/geometry/too-many-faces").path
    code, out, _ = run(capsys, good, bad, "--build", "--codebook", CB, "--max-output-faces", 12, "--json")
    a, b = json.loads(out)["files"]
    assert code == 1 and a["diagnostics"][0]["code"] == "TEE-E084" and a["built"] is None   # 18 faces > 12
    assert b["diagnostics"][0]["code"] == "TEE-E084"
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(good.read_bytes())))
    code, out, _ = run(capsys, "-", "--build", "--codebook", CB)
    assert code == 0 and out.splitlines()[1] == "<stdin>: built 20 vertices, 18 faces, FEQ"


def test_build_subprocess(tmp_path):
    c = case("valid/geometry/mesh-grid3-union")
    obj = tmp_path / "out.obj"
    proc = subprocess.run([sys.executable, "-m", "teemesh.tee.check_cli", str(c.path), "--build", "--codebook", str(CB),
                           "--seed", str(GRID3), "--out", str(obj)], capture_output=True, env=env(), timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == b"" and b"FEQ, written to" in proc.stdout
    assert compare_mesh_files(obj, c.expected) is None


# -- the protocol's build mode ---------------------------------------------------------------------

def test_protocol_build_in_process(capsys, tmp_path):
    c = case("valid/geometry/pillow-seed-patch")
    obj = tmp_path / "out.obj"
    assert conformance_impl.main(["build", str(c.path), "--codebook", str(CB), "--out", str(obj)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["valid"] is True and out["codes"] == [] and out["built"]["feq"] is True
    assert compare_mesh_files(obj, c.expected) is None
    c = case("invalid/geometry/seed-start-not-a-disk")
    obj2 = tmp_path / "bad.obj"
    code = conformance_impl.main(["build", str(c.path), "--codebook", str(CB), "--seed", str(GRID3),
                                  "--out", str(obj2)])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["valid"] is False and out["codes"] == ["TEE-E094"] and not obj2.exists()
    assert conformance_impl.main(["build", str(c.path), "--codebook", str(tmp_path / "no.json"),
                                  "--out", str(obj2)]) == 2
    assert "TEE-E093" in capsys.readouterr().err
    assert conformance_impl.main(["build", str(c.path), "--out", str(obj2)]) == 2        # no --codebook


def test_protocol_build_subprocess_on_some_cases(capsys, monkeypatch):
    # the command-line protocol end to end on build cases, valid and invalid (one subprocess each)
    monkeypatch.setenv("PYTHONPATH", str(REFERENCE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = f"{shlex.quote(sys.executable)} -m teemesh.tee.conformance_impl"
    code = runner(["--impl", cmd, "--filter", "*/geometry/*union-[cdo]*"])
    out = capsys.readouterr().out.splitlines()
    assert code == 0 and out[-1] == "7 passed, 0 failed", out
    assert "PASS invalid/geometry/union-covers-whole-mesh" in out and "PASS valid/geometry/tee10-cube-union-disjoint-lowest" in out


def test_runner_build_mode_with_the_reference(capsys):
    assert runner(["--impl", "reference", "--mode", "build"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == f"{len(BUILD)} passed, 0 failed" and len(BUILD) >= 31
    assert runner(["--impl", "reference", "--mode", "check"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"{len(CASES) - len(BUILD)} passed, 0 failed"


FAKE = r'''
import json, shutil, sys
args = sys.argv[1:]
mode, how = args[0], sys.argv[0].rsplit("-", 1)[-1][:-3]
if mode == "check":
    print(json.dumps({"valid": True, "codes": [], "extrusions": 0, "remembered": [0]})); sys.exit(0)
out = args[args.index("--out") + 1]
expected = args[1][:-4] + ".obj"
if how == "none":
    sys.exit(0)
if how == "valid":                                 # say every file builds; copy or invent the mesh
    try:
        text = open(expected).read()
    except OSError:
        text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf 4 3 2 1\n"
    open(out, "w").write(text); sys.exit(0)
lines = open(expected).read().splitlines()
if how == "move":                                  # move the first vertex by 1e-6
    v = lines[1].split(); v[1] = repr(float(v[1]) + 1e-6); lines[1] = " ".join(v)
if how == "faces":                                 # rotate the corners of the first face
    i = next(k for k, l in enumerate(lines) if l.startswith("f "))
    f = lines[i].split(); lines[i] = " ".join([f[0]] + f[2:] + f[1:2])
open(out, "w").write("\n".join(lines) + "\n")
'''


@pytest.mark.parametrize("how,reason", [
    ("none", "exit status 0 but no OBJ was written"),
    ("move", "vertex 0:"),
    ("faces", "face 0: expected"),
])
def test_runner_reports_wrong_meshes(capsys, tmp_path, how, reason):
    fake = tmp_path / f"fake-{how}.py"
    fake.write_text(FAKE)
    code = runner(["--impl", f"{shlex.quote(sys.executable)} {shlex.quote(str(fake))}",
                   "--filter", "*/cube-chain"])
    out = capsys.readouterr().out.splitlines()
    line = next(x for x in out if x.startswith("FAIL valid/geometry/cube-chain: "))
    assert code == 1 and reason in line, out


def test_runner_reports_an_implementation_that_builds_invalid_files(capsys, tmp_path):
    fake = tmp_path / "fake-valid.py"
    fake.write_text(FAKE)
    code = runner(["--impl", f"{shlex.quote(sys.executable)} {shlex.quote(str(fake))}",
                   "--filter", "*/geometry/*whole-mesh*"])
    out = capsys.readouterr().out.splitlines()
    assert code == 1
    assert out == ["FAIL invalid/geometry/union-covers-whole-mesh: built an invalid file (expected TEE-E091)",
                   "0 passed, 1 failed"]


def test_run_case_without_a_build_mode(tmp_path):
    ok, reason = run_case(case("valid/geometry/cube-chain"), lambda path, options: (0, {}, ""))
    assert not ok and reason == "the implementation has no build mode"


def test_compare_mesh_files_tolerance(tmp_path):
    c = case("valid/geometry/mesh-box")
    V, F = read_mesh(c.expected)
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    for factor, ok in ((0.5, True), (2.0, False)):
        W = V.copy()
        W[7] += factor * 1e-9 * diag * np.array([0.6, 0.0, 0.8])
        path = tmp_path / f"m{factor}.obj"
        write_mesh(path, W, F)
        assert (compare_mesh_files(path, c.expected) is None) == ok
    write_mesh(tmp_path / "short.obj", V, F[:-1])
    assert "faces: expected" in compare_mesh_files(tmp_path / "short.obj", c.expected)
    (tmp_path / "broken.obj").write_text("v 1 2\n")
    assert "unreadable output mesh" in compare_mesh_files(tmp_path / "broken.obj", c.expected)


def test_load_suite_checks_build_entries(tmp_path):
    (tmp_path / "a.tee").write_text(H)
    (tmp_path / "a.obj").write_text("")
    entry = {"name": "valid/geometry/a", "category": "geometry", "path": "a.tee", "expected": "a.obj",
             "valid": True, "mode": "build"}
    for extra, msg in [({}, "needs a 'codebook'"), ({"codebook": "nope.json"}, "missing file"),
                       ({"codebook": "a.tee", "options": {"codebook_size": 3}}, "unknown options"),
                       ({"codebook": "a.tee", "mode": "check"}, "are for build cases"),
                       ({"codebook": "a.tee", "mode": "geometry"}, "not supported")]:
        (tmp_path / "manifest.json").write_text(json.dumps({"cases": [{**entry, **extra}]}))
        with pytest.raises(SuiteError, match=msg):
            load_suite(tmp_path)


# -- the build cases themselves ----------------------------------------------------------------------

@pytest.mark.parametrize("c", [c for c in BUILD if c.valid], ids=lambda c: c.name)
def test_expected_meshes_are_feq_and_reproduced(c, tmp_path):
    V, F = read_mesh(c.expected)
    assert check_feq(V, F).feq
    a, b = tmp_path / "a.obj", tmp_path / "b.obj"
    for obj in (a, b):
        status, out, err = reference_build(c.path, c.codebook, c.seed, c.options, obj)
        assert status == 0 and out["built"]["feq"], (out, err)
    assert a.read_bytes() == b.read_bytes()                      # deterministic
    assert compare_mesh_files(a, c.expected) is None


def test_build_cases_cover_the_language():
    text = {c.name: c.path.read_text() for c in BUILD if c.valid}
    joined = "\n".join(text.values())
    for form in ["%seed cube", "%seed pillow", "%seed mesh sha256:", "%codebook sha256:", "gp P0 sv", " Re\n",
                 "#", "\t"]:
        assert form in joined, form
    # two selections in one step; multi-line bodies
    assert any(t.count("gp ") >= 2 and any(line.count("gp ") >= 2 for line in t.splitlines()) for t in text.values())
    assert sum(len([line for line in t.splitlines() if not line.startswith(("%", "#"))]) > 1
               for t in text.values()) >= 10
    assert {c.seed.name for c in BUILD if c.seed is not None} >= {"seed-grid3.obj", "seed-box.obj"}


def _make_build_cases():
    import importlib.util
    spec = importlib.util.spec_from_file_location("make_build_cases", ROOT / "conformance" / "make_build_cases.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod                       # (its dataclasses look their module up)
    spec.loader.exec_module(mod)
    return mod


def test_reproduction_allows_last_bits_only():
    """The suite's reproduction check lets a coordinate's last bits differ (another CPU's BLAS
    kernels in SuperLU) and a codebook checksum follow its codebook, and nothing else."""
    mbc = _make_build_cases()
    suite = ROOT / "conformance" / "tee-1.1"
    cb = (suite / "data" / "codebook-main.json").read_bytes()
    tee = next(c.path for c in BUILD if c.valid and "%codebook sha256:" in c.path.read_text()
               and c.codebook is not None and c.codebook.name == "codebook-main.json")
    obj = next(c.expected for c in BUILD if c.valid and c.expected is not None)
    old = {"data/codebook-main.json": cb, "t.tee": tee.read_bytes(), "m.obj": obj.read_bytes()}
    lit = mbc._FLOAT.findall(cb)[5]
    cb2 = cb.replace(lit, repr(float(np.nextafter(float(lit), 2.0))).encode(), 1)           # one ulp
    tag, tag2 = (records_checksum(records_from_json(c.decode())) for c in (cb, cb2))
    assert tag != tag2
    assert tag.encode() in old["t.tee"]
    lines = obj.read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("v "))
    x = [float(t) for t in lines[k].split()[1:]]

    def moved(dx):
        v = lines[:k] + ["v " + " ".join(repr(c + dx if j == 0 else c) for j, c in enumerate(x))] + lines[k + 1:]
        return ("\n".join(v) + "\n").encode()

    new = {"data/codebook-main.json": cb2, "t.tee": old["t.tee"].replace(tag.encode(), tag2.encode()),
           "m.obj": moved(1e-15)}
    assert mbc.differing(old, new) == []
    assert mbc.differing(old, dict(new, **{"m.obj": moved(1e-6)})) == ["m.obj"]
    assert mbc.differing(old, dict(new, **{"t.tee": old["t.tee"].replace(tag.encode(), b"sha256:" + b"0" * 64)})) == ["t.tee"]
    assert mbc.differing(old, dict(new, **{"t.tee": old["t.tee"] + b"E0\n"})) == ["t.tee"]
    assert mbc.differing(old, dict(new, extra=b"x")) == ["extra"]


def test_make_build_cases_reproduces_the_suite():
    proc = subprocess.run([sys.executable, str(ROOT / "conformance" / "make_build_cases.py")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    n_valid = sum(c.valid for c in BUILD)
    assert proc.stdout.splitlines()[-1] == f"{n_valid} valid and {len(BUILD) - n_valid} invalid build cases; ok"


def test_case_objects_are_build_mode():
    c = case("valid/geometry/mesh-box")
    assert isinstance(c, Case) and c.mode == "build" and c.codebook == CB and c.seed == DATA / "seed-box.obj"
    assert case("invalid/geometry/too-many-faces").options == {"max_output_faces": 12}
    assert case("invalid/geometry/codebook-too-small").codebook == SMALL

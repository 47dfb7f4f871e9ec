"""Hostile input: the reading discipline, bounded work, the top-level handler, output
safety and scale (issue 15). Each limit is also fed real data it must accept."""

from __future__ import annotations

import io
import json
import os
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from teemesh.cli import main
from teemesh.entry import guarded
from teemesh.errors import MeshIOError, OutputFileError, ScaleError
from teemesh.geometry.records import RecordError, load_records, records_from_json, save_records
from teemesh.inputs import InputFileError, contained, read_npz, read_regular
from teemesh.mesh import cube, grow
from teemesh._files import atomic_write
from teemesh.mesh.io import MAX_FACE_CORNERS, read_mesh, write_mesh, write_ply
from teemesh.mesh.scale import check_scale
from teemesh.render import render_mesh
from teemesh.tee import Limits, check
from teemesh.tee.checking import load_codebook
from teemesh.tee.check_cli import main as tee_check
from teemesh.tee.conformance import default_suite, load_suite
from teemesh.tee.execute import BuildError, Seed, build

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CODEBOOK = EXAMPLES / "boxes.codebook.json"
RECORDS = records_from_json(CODEBOOK.read_text())


# -- reading discipline -------------------------------------------------------------------

def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "m.obj"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    with pytest.raises(MeshIOError, match="not a regular file"):
        read_mesh(fifo)
    with pytest.raises(InputFileError, match="not a regular file"):
        read_regular(fifo, "program")
    assert tee_check([str(fifo)]) == 2
    assert time.perf_counter() - t0 < 5


def test_devices_and_caps(tmp_path):
    with pytest.raises(InputFileError, match="not a regular file"):
        read_regular("/dev/zero", "codebook")
    link = tmp_path / "cb.json"
    link.symlink_to("/dev/zero")
    with pytest.raises(Exception, match="not a regular file") as e:
        load_codebook(link)
    assert e.value.code == "TEE-E093"
    big = tmp_path / "big.obj"
    with open(big, "wb") as fh:
        fh.truncate(300 << 20)                       # sparse: no disk, over the 256 MiB mesh cap
    with pytest.raises(MeshIOError, match="larger than the limit"):
        read_mesh(big)
    with pytest.raises(InputFileError, match="larger than the limit of 10 bytes"):
        read_regular(EXAMPLES / "cube.obj", "mesh", limit=10)


def test_every_example_file_is_within_its_limits():
    for path in EXAMPLES.iterdir():
        kind = {".obj": "mesh", ".tee": "program", ".json": "codebook"}.get(path.suffix)
        if kind:
            assert read_regular(path, kind) == path.read_bytes()
    for case in load_suite(default_suite()):
        assert read_regular(case.path, "program") == case.path.read_bytes()


def test_contained_paths(tmp_path):
    (tmp_path / "sub").mkdir()
    assert contained(tmp_path, "sub/a.tee") == tmp_path / "sub" / "a.tee"
    for bad in ("../a.tee", "/etc/passwd", "/dev/zero", "sub/../../a.tee", "", 3):
        with pytest.raises(InputFileError):
            contained(tmp_path, bad)
    (tmp_path / "out").symlink_to("/tmp")
    with pytest.raises(InputFileError, match="leaves the folder"):
        contained(tmp_path, "out/x.tee")


def _npz(path, entries: dict, raw: dict | None = None):
    """An NPZ of ``entries`` (arrays), plus ``raw`` (name -> .npy bytes), deflated."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in entries.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
            zf.writestr(name + ".npy", buf.getvalue())
        for name, data in (raw or {}).items():
            zf.writestr(name + ".npy", data)


def test_read_npz_reads_only_expected_entries_within_limits(tmp_path):
    path = tmp_path / "a.npz"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        buf = io.BytesIO()
        np.lib.format.write_array(buf, np.arange(3.0))
        zf.writestr("x.npy", buf.getvalue())
        with zf.open("junk.npy", "w", force_zip64=True) as fh:     # 64 MiB of zeros, never read
            zero = bytes(1 << 20)
            for _ in range(64):
                fh.write(zero)
    t0 = time.perf_counter()
    assert read_npz(path, {"x": "f"})["x"].tolist() == [0.0, 1.0, 2.0]
    assert time.perf_counter() - t0 < 0.2
    with pytest.raises(InputFileError, match="exceeds the NPZ limits"):
        read_npz(path, {"x": "f"}, entry_limit=64)
    with pytest.raises(InputFileError, match="dtype"):
        read_npz(path, {"x": "iu"})
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)})
    _npz(tmp_path / "b.npz", {}, raw={"x": b"\x93NUMPY" + header.getvalue()[6:] + bytes(16)})
    with pytest.raises(InputFileError, match="declares"):
        read_npz(tmp_path / "b.npz", {"x": "f"})
    _npz(tmp_path / "c.npz", {"x": np.ones(3, dtype=complex)})
    with pytest.raises(InputFileError, match="dtype"):
        read_npz(tmp_path / "c.npz", {"x": "f"})
    with pytest.raises(InputFileError, match="no entry"):
        read_npz(tmp_path / "c.npz", {"y": "f"})


def test_codebook_checksum_is_mandatory(tmp_path):
    path = tmp_path / "cb.npz"
    save_records(path, RECORDS)
    assert len(load_records(path)[0]) == len(RECORDS)
    with zipfile.ZipFile(path) as zf:
        entries = {n[:-4]: np.lib.format.read_array(zf.open(n)) for n in zf.namelist()}
    head = json.loads(str(entries["format"]))
    del head["checksum"]
    entries["format"] = np.array(json.dumps(head))
    _npz(tmp_path / "nosum.npz", entries)
    with pytest.raises(RecordError, match="no checksum"):
        load_records(tmp_path / "nosum.npz")
    entries["format"] = np.array(json.dumps({**head, "checksum": "sha256:" + "0" * 64}))
    _npz(tmp_path / "badsum.npz", entries)
    with pytest.raises(RecordError, match="checksum mismatch"):
        load_records(tmp_path / "badsum.npz")


_REC0 = json.loads(CODEBOOK.read_text())["records"][0]


@pytest.mark.parametrize("text", ["[" * 100_000 + "]" * 100_000,
                                  '{"format": "teemesh.extrusion-record/1", "records": [{"scale": %d}]}' % 10**400,
                                  json.dumps({"format": "teemesh.extrusion-record/1",
                                              "records": [{**_REC0, "triangles": [[2**70, 0, 1]]}]})])
def test_hostile_codebook_json_is_a_record_error(text):
    with pytest.raises(RecordError):
        records_from_json(text)


def test_corners_per_face(tmp_path):
    ring = np.c_[np.cos(np.linspace(0, 2 * np.pi, MAX_FACE_CORNERS + 1)[:-1]),
                 np.sin(np.linspace(0, 2 * np.pi, MAX_FACE_CORNERS + 1)[:-1]), np.zeros(MAX_FACE_CORNERS)]
    write_mesh(tmp_path / "ok.obj", ring, np.arange(MAX_FACE_CORNERS)[None])
    assert read_mesh(tmp_path / "ok.obj")[1].shape == (1, MAX_FACE_CORNERS)
    (tmp_path / "big.obj").write_text("v 0 0 0\n" * 3 + "f " + " ".join(["1 2 3"] * 1000) + "\n")
    with pytest.raises(MeshIOError, match="corners, more than the limit"):
        read_mesh(tmp_path / "big.obj")


def _ply(tmp_path, vertex_type="double", values="0 0 0\n1 0 0\n0 1 0\n", extra_header=""):
    path = tmp_path / "m.ply"
    path.write_text("ply\nformat ascii 1.0\n" + extra_header + "element vertex 3\n"
                    + "".join(f"property {vertex_type} {a}\n" for a in "xyz")
                    + "element face 1\nproperty list uchar int vertex_indices\nend_header\n" + values + "3 0 1 2\n")
    return path


def test_ply_values_within_their_types(tmp_path):
    assert read_mesh(_ply(tmp_path, "uchar", "0 0 0\n255 0 0\n0 1 0\n"))[0][1, 0] == 255
    assert read_mesh(_ply(tmp_path, "double", "0 0 0\n1e39 0 0\n0 1 0\n"))[0][1, 0] == 1e39
    for kind, bad in (("uchar", "300"), ("char", "-129"), ("float", "1e39"), ("int", "1.5")):
        with pytest.raises(MeshIOError, match="out of the range") as e:
            read_mesh(_ply(tmp_path, kind, f"0 0 0\n{bad} 0 0\n0 1 0\n"))
        assert e.value.line == 11
    mesh = grow(5, seed=0).mesh
    write_ply(tmp_path / "g.ply", mesh.V, mesh.F)
    V, F = read_mesh(tmp_path / "g.ply")
    assert np.array_equal(V, mesh.V) and np.array_equal(F, mesh.F)


def test_many_ply_elements_take_linear_time(tmp_path):
    t0 = time.perf_counter()
    V, F = read_mesh(_ply(tmp_path, extra_header="".join(f"element e{i} 0\n" for i in range(50_000))))
    assert len(V) == 3 and len(F) == 1 and time.perf_counter() - t0 < 5


# -- top-level handler and flags -----------------------------------------------------------

def test_guarded_turns_a_bug_into_one_coded_line(capsys):
    def bug():
        raise ValueError("boom")
    assert guarded("teemesh", bug) == 2
    err = capsys.readouterr().err
    assert "error[TM-INTERNAL]: unexpected ValueError: boom" in err and "Traceback" not in err
    assert guarded("teemesh", bug, debug=True) == 2
    assert "Traceback" in capsys.readouterr().err
    assert guarded("teemesh", lambda: (_ for _ in ()).throw(RecursionError("deep"))) == 2
    assert "error[TM-RESOURCE]" in capsys.readouterr().err

    def noisy():
        np.log(np.zeros(1))
        return 0
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        assert guarded("teemesh", noisy) == 0
    assert not seen


@pytest.mark.parametrize("argv", [["decompose", "m.obj", "-o", "x.tee", "--orders", "0"],
                                  ["decompose", "m.obj", "-o", "x.tee", "--orders", "-5"],
                                  ["decompose", "m.obj", "-o", "x.tee", "--orders", "1000000"],
                                  ["roundtrip", "m.obj", "--seed", "99999999999999999999999"],
                                  ["build", "a.tee", "--codebook", "c", "-o", "o.obj", "--ref-vertex", "-1"],
                                  ["dataset", "hands", "--out", "D", "--levels", "9"]])
def test_numeric_flags_are_validated(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("flags", [["--max-file-bytes", "1e23"], ["--max-file-bytes", "9" * 30],
                                   ["--max-build-work", "0"]])
def test_tee_check_limit_flags_are_validated(flags):
    assert tee_check([str(EXAMPLES / "arm.tee"), *flags]) == 2


def test_debug_is_accepted_everywhere(tmp_path, capsys):
    assert main(["--debug", "info", str(EXAMPLES / "cube.obj")]) == 0
    assert main(["info", str(EXAMPLES / "cube.obj"), "--debug"]) == 0
    assert tee_check([str(EXAMPLES / "arm.tee"), "--debug"]) == 0


# -- bounded work ---------------------------------------------------------------------------

def test_build_work_limit():
    program = check("%TEE 1.0\n%seed pillow\n" + " ".join(["E0"] * 5000) + "\n").program
    t0 = time.perf_counter()
    with pytest.raises(BuildError) as e:
        build(program, RECORDS)
    assert e.value.diagnostic.code == "TEE-E086" and time.perf_counter() - t0 < 2
    # two cube faces: each extrusion adds 6 faces, the lower bound counts 4
    c = cube()
    other = next(f for f in range(1, 6) if len(set(c.F[0]) & set(c.F[f])) == 2)
    seed = Seed(c, (0, other), int(c.F[0, 0]))
    three = check("%TEE 1.0\n%seed pillow\nE0 E0 E0\n").program
    assert build(three, RECORDS, seed).mesh.n_faces == 24                   # the default allows it
    with pytest.raises(BuildError) as e:                      # bound 6+10+14 = 30 passes, work 6+12+18 does not
        build(three, RECORDS, seed, limits=Limits(max_build_work=31))
    assert e.value.diagnostic.code == "TEE-E086" and "more than max_build_work" in e.value.diagnostic.message


def test_render_pixel_limit(tmp_path, capsys):
    out = str(tmp_path / "a.png")
    assert main(["render", str(EXAMPLES / "cube.obj"), "-o", out, "--size", "8192,8192"]) == 2
    assert "--max-pixels" in capsys.readouterr().err and not os.path.exists(out)
    assert main(["render", str(EXAMPLES / "arm.tee"), "--steps", "--codebook", str(CODEBOOK), "-o", out,
                 "--frames", "500", "--size", "400,400"]) == 2
    assert main(["render", str(EXAMPLES / "cube.obj"), "-o", out, "--size", "64,64", "--max-pixels", "4096"]) == 0


# -- output safety ---------------------------------------------------------------------------

def test_non_regular_targets_are_never_replaced(tmp_path, capsys):
    with pytest.raises(OutputFileError, match="not a regular file"):
        atomic_write("/dev/null", b"x", overwrite=True)
    fifo = tmp_path / "out.png"
    os.mkfifo(fifo)
    assert main(["render", str(EXAMPLES / "cube.obj"), "-o", str(fifo), "--force"]) == 2
    assert main(["build", str(EXAMPLES / "arm.tee"), "--codebook", str(CODEBOOK), "-o", str(tmp_path / "o.obj"),
                 "--force"]) == 0
    os.mkfifo(tmp_path / "f.obj")
    assert main(["build", str(EXAMPLES / "arm.tee"), "--codebook", str(CODEBOOK), "-o", str(tmp_path / "f.obj"),
                 "--force"]) == 2
    assert tee_check([str(EXAMPLES / "arm.tee"), "--codebook", str(CODEBOOK), "--build", "--out",
                      str(tmp_path / "f.obj"), "--force"]) == 2
    assert fifo.is_fifo() and (tmp_path / "f.obj").is_fifo()


def test_decompose_checks_every_output_and_removes_stale_orders(tmp_path, capsys):
    mesh = grow(7, seed=2).mesh
    write_mesh(tmp_path / "m.obj", mesh.V, mesh.F)
    out = str(tmp_path / "m.tee")
    (tmp_path / "m.order2.tee").write_text("mine\n")
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", out, "--orders", "3"]) == 2
    assert (tmp_path / "m.order2.tee").read_text() == "mine\n" and not (tmp_path / "m.tee").exists()
    (tmp_path / "m.order2.tee").unlink()
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", out, "--orders", "3"]) == 0
    (tmp_path / "m.order7.tee").write_text("someone else's\n")
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", out, "--orders", "1", "--force"]) == 0
    assert not (tmp_path / "m.order1.tee").exists() and not (tmp_path / "m.order2.tee").exists()
    assert (tmp_path / "m.order7.tee").read_text() == "someone else's\n"


# -- scale ---------------------------------------------------------------------------------

def test_render_is_the_same_at_any_scale():
    V, F = read_mesh(EXAMPLES / "creature.obj")
    images = [render_mesh(V * s, F, size=(48, 40)) for s in (1.0, 1e300, 1e-300, 1e-310)]
    assert all(np.array_equal(images[0], im) for im in images[1:]) and (images[0] < 250).any()


def test_view_must_be_finite(tmp_path):
    for view in ("nan,nan", "inf,0", "1e400,3"):
        assert main(["render", str(EXAMPLES / "cube.obj"), "-o", str(tmp_path / "a.png"), "--view", view]) == 2


def test_scale_range(tmp_path, capsys):
    V, F = read_mesh(EXAMPLES / "creature.obj")
    check_scale(V)
    for path in (EXAMPLES / "cube.obj", default_suite() / "data" / "seed-grid3.obj"):
        check_scale(read_mesh(path)[0])
    for s, reason in ((1e300, "too_large"), (1e-300, "too_small")):
        with pytest.raises(ScaleError) as e:
            check_scale(V * s)
        assert e.value.reason == reason and e.value.code == "TM-SCALE"
        write_mesh(tmp_path / "s.obj", V * s, F, overwrite=True)
        assert main(["roundtrip", str(tmp_path / "s.obj"), "--json"]) == 1
        assert json.loads(capsys.readouterr().out)["error"].startswith(f"error[TM-SCALE]: {reason}")
        assert main(["decompose", str(tmp_path / "s.obj"), "-o", str(tmp_path / "s.tee")]) == 1
        assert "error[TM-SCALE]" in capsys.readouterr().err and not (tmp_path / "s.tee").exists()


def test_resume_redoes_a_mesh_whose_outputs_are_gone_or_corrupt(tmp_path):
    from teemesh.codebook import decompose_dataset
    from teemesh.datasets import generate_dataset

    d = tmp_path / "data"
    generate_dataset("trees", 2, 0, d)
    first = decompose_dataset(d)
    assert first["decomposed"] == 2 and first["failed"] == 0
    folder = d / "decomposed"
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    name = sorted(p.stem for p in folder.glob("*.json"))[0]
    (folder / f"{name}.tee").unlink()
    assert decompose_dataset(d)["decomposed"] == 1
    (folder / f"{name}.npz").write_bytes((folder / f"{name}.npz").read_bytes()[:100])
    assert decompose_dataset(d)["decomposed"] == 1
    assert decompose_dataset(d)["decomposed"] == 0
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


def test_an_unused_seed_mesh_is_reported(capsys):
    assert tee_check([str(EXAMPLES / "arm.tee"), "--codebook", str(CODEBOOK), "--build",
                      "--seed", str(EXAMPLES / "cube.obj")]) == 0
    err = capsys.readouterr().err
    assert "--seed" in err and "is unused: no program starts from %seed mesh" in err


def _folder_bytes(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_sigkill_then_rerun_gives_the_same_bytes(tmp_path):
    import signal
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(ROOT / "reference"), "TEEMESH_PROGRESS": "0"}

    def teemesh(*argv, kill_when=None):
        proc = subprocess.Popen([sys.executable, "-m", "teemesh", *map(str, argv)], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if kill_when is None:
            return proc.wait()
        deadline = time.monotonic() + 300
        while proc.poll() is None and not kill_when() and time.monotonic() < deadline:
            time.sleep(0.01)
        killed = proc.poll() is None
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        return killed

    a, b = tmp_path / "a", tmp_path / "b"
    assert teemesh("dataset", "trees", "--n", "5", "--seed", "1", "--out", a) == 0
    assert teemesh("dataset", "trees", "--n", "5", "--seed", "1", "--out", b,
                   kill_when=lambda: len(list(b.glob("*.obj"))) >= 2)
    assert teemesh("dataset", "trees", "--n", "5", "--seed", "1", "--out", b, "--force") == 0
    assert _folder_bytes(a) == _folder_bytes(b)
    assert teemesh("codebook", "decompose", a) == 0
    assert teemesh("codebook", "decompose", b, kill_when=lambda: len(list((b / "decomposed").glob("*.json"))) >= 1)
    assert len(list((b / "decomposed").glob("*.json"))) < 5                  # killed half-way
    assert teemesh("codebook", "decompose", b) == 0
    assert _folder_bytes(a) == _folder_bytes(b)


def test_a_rerun_removes_the_partial_files_of_a_killed_run_and_nothing_else(tmp_path):
    from teemesh.codebook import decompose_dataset
    from teemesh.datasets import generate_dataset

    d = tmp_path / "d"
    generate_dataset("trees", 2, 0, d)
    partial, mine = d / ".trees_0001.obj.k3j_x9q2.tmp", d / ".notes.tmp"
    partial.write_bytes(b"v 0 0")                 # what a SIGKILL inside atomic_write leaves
    mine.write_text("mine\n")
    generate_dataset("trees", 2, 0, d, force=True)
    assert not partial.exists() and mine.read_text() == "mine\n"
    out = d / "decomposed"
    out.mkdir()
    left = out / ".trees_0000.json.a1b2c3d4.tmp"
    left.write_bytes(b"{")
    decompose_dataset(d)
    assert not left.exists() and not list(out.glob(".*"))


def test_force_with_a_smaller_n_leaves_no_stale_meshes(tmp_path):
    from teemesh.datasets import generate_dataset, load_manifest

    d = tmp_path / "d"
    generate_dataset("trees", 3, 0, d)
    (d / "notes.txt").write_text("mine\n")
    generate_dataset("trees", 1, 0, d, force=True)
    assert sorted(p.name for p in d.iterdir()) == ["manifest.json", "notes.txt", "trees_0000.obj"]
    assert len(load_manifest(d)["meshes"]) == 1

"""`teemesh info`: exit codes, JSON contract, no tracebacks."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meshes import pillow, quad_pyramid, torus, two_cubes
from teemesh.cli import main
from teemesh.mesh import VIOLATION_KINDS, cube, grow
from teemesh.mesh.io import write_mesh

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_info(capsys, *args):
    code = main(["info", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def test_info_example_is_feq(capsys):
    code, out, _ = run_info(capsys, EXAMPLES / "creature.obj", "--json")
    info = json.loads(out)
    assert code == 0
    assert info["feq"] is True and info["violation"] is None
    assert info["vertices"] - info["edges"] + info["faces"] == 2
    assert info["loops"] >= 3 and info["longest_loop"] >= 4


def test_info_cube_numbers(tmp_path, capsys):
    path = tmp_path / "cube.off"
    write_mesh(path, cube().V, cube().F)
    code, out, _ = run_info(capsys, path, "--json")
    info = json.loads(out)
    assert code == 0
    assert {k: info[k] for k in ("vertices", "edges", "faces", "loops", "longest_loop")} == \
        {"vertices": 8, "edges": 12, "faces": 6, "loops": 3, "longest_loop": 4}
    code, out, _ = run_info(capsys, path)
    assert code == 0 and "FEQ: yes" in out and "8 vertices, 12 edges, 6 faces" in out


@pytest.mark.parametrize("make,kind", [
    (pillow, "self_adjacent_loop"),
    (quad_pyramid, "self_intersecting_loop"),
    (torus, "genus"),
    (lambda: two_cubes(False), "disconnected"),
    (lambda: two_cubes(True), "non_manifold_vertex"),
    (lambda: (cube().V, cube().F[1:]), "open_boundary"),
])
def test_info_not_feq_exits_1_and_names_the_violation(tmp_path, capsys, make, kind):
    V, F = make()
    path = tmp_path / "m.ply"
    write_mesh(path, V, F)
    code, out, _ = run_info(capsys, path, "--json")
    info = json.loads(out)
    assert code == 1
    assert info["feq"] is False and info["violation"]["kind"] == kind
    assert info["violation"]["kind"] in VIOLATION_KINDS and info["violation"]["message"]
    code, out, _ = run_info(capsys, path)
    assert code == 1 and f"FEQ: no, {kind}" in out


def test_info_triangle_mesh_is_readable_but_not_quad(tmp_path, capsys):
    path = tmp_path / "tri.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n")
    code, out, _ = run_info(capsys, path, "--json")
    info = json.loads(out)
    assert code == 1 and info["violation"]["kind"] == "not_quad"
    assert (info["vertices"], info["edges"], info["faces"]) == (4, 6, 4)


def test_info_unreadable_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 zero 0\n")
    code, out, err = run_info(capsys, bad)
    assert code == 2 and ":2:" in err and "Traceback" not in err
    code, out, _ = run_info(capsys, bad, "--json")
    assert code == 2 and "bad.obj:2" in json.loads(out)["error"]
    code, _, err = run_info(capsys, tmp_path / "missing.obj")
    assert code == 2 and "missing.obj" in err


def test_bad_usage_exits_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["info"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["nonsense"])
    assert e.value.code == 2
    assert main([]) == 2


@settings(max_examples=40)
@given(st.binary(max_size=300), st.sampled_from([".obj", ".off", ".ply"]))
def test_info_never_raises_on_garbage(tmp_path_factory, data, suffix):
    path = tmp_path_factory.mktemp("fuzz") / f"x{suffix}"
    path.write_bytes(data)
    code = main(["info", str(path)])
    assert code in (1, 2)


def test_console_script_runs_without_traceback(tmp_path):
    mesh = grow(5, seed=2).mesh
    path = tmp_path / "g.obj"
    write_mesh(path, mesh.V, mesh.F)
    ok = subprocess.run([sys.executable, "-m", "teemesh", "info", str(path), "--json"],
                        capture_output=True, text=True)
    assert ok.returncode == 0 and json.loads(ok.stdout)["faces"] == mesh.n_faces
    path.write_bytes(b"\xff\xfe\x00garbage")
    bad = subprocess.run([sys.executable, "-m", "teemesh", "info", str(path)], capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and "error[TM-IO]" in bad.stderr

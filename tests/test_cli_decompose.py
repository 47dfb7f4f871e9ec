"""`teemesh decompose`, `build` and `roundtrip`: files, JSON contract, exit codes."""

import json
from pathlib import Path

import numpy as np
import pytest

from meshes import torus
from teemesh.cli import main
from teemesh.mesh import grow
from teemesh.mesh.io import read_mesh, write_mesh

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_roundtrip_json_contract(capsys):
    code = main(["roundtrip", str(EXAMPLES / "creature.obj"), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert code == 0
    assert info["connectivity_exact"] is True and info["error"] is None
    assert info["max_error"] <= 1e-6 and 0 <= info["mean_error"] <= info["max_error"]
    V, F = read_mesh(EXAMPLES / "creature.obj")
    assert info["faces"] == len(F) and info["extrusions"] >= 1 and info["tokens"] >= info["extrusions"]


def test_roundtrip_exit_codes(tmp_path, capsys):
    V, F = torus()
    write_mesh(tmp_path / "torus.obj", V, F)
    assert main(["roundtrip", str(tmp_path / "torus.obj"), "--json"]) == 1
    info = json.loads(capsys.readouterr().out)
    assert info["connectivity_exact"] is False and info["error"]
    (tmp_path / "bad.obj").write_text("v 1 2\n")
    assert main(["roundtrip", str(tmp_path / "bad.obj")]) == 2


def test_decompose_then_build_from_the_files(tmp_path, capsys):
    mesh = grow(8, seed=3).mesh
    write_mesh(tmp_path / "m.obj", mesh.V, mesh.F)
    out = tmp_path / "m.tee"
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", str(out)]) == 0
    assert (tmp_path / "m.npz").exists() and (tmp_path / "m.seed.obj").exists()
    text = out.read_text()
    assert text.startswith("%TEE 1.1\n%codebook sha256:") and "%seed mesh sha256:" in text
    assert main(["build", str(out), "--codebook", str(tmp_path / "m.npz"), "--seed", str(tmp_path / "m.seed.obj"),
                 "-o", str(tmp_path / "back.obj")]) == 0
    V, F = read_mesh(tmp_path / "back.obj")
    assert len(V) == mesh.n_vertices and len(F) == mesh.n_faces
    # every input vertex has a rebuilt vertex at its place
    d = np.linalg.norm(V[None, :, :] - mesh.V[:, None, :], axis=2).min(axis=1)
    assert d.max() <= 1e-6 * np.linalg.norm(mesh.V.max(0) - mesh.V.min(0))
    # outputs are never overwritten without --force
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", str(out), "--force"]) == 0


def test_build_on_an_existing_mesh(tmp_path):
    # the example arm program applied to the top face of a grown mesh
    mesh = grow(3, seed=1).mesh
    write_mesh(tmp_path / "base.obj", mesh.V, mesh.F)
    ref = int(mesh.F[0, 0])
    code = main(["build", str(EXAMPLES / "arm.tee"), "--codebook", str(EXAMPLES / "boxes.codebook.json"),
                 "--on", str(tmp_path / "base.obj"), "--faces", "0", "--ref-vertex", str(ref),
                 "-o", str(tmp_path / "edited.obj")])
    assert code == 0
    V, F = read_mesh(tmp_path / "edited.obj")
    assert len(F) == mesh.n_faces + 16                  # four extrusions of a one-quad base patch
    assert main(["build", str(EXAMPLES / "arm.tee"), "--codebook", str(EXAMPLES / "boxes.codebook.json"),
                 "--on", str(tmp_path / "base.obj"), "-o", str(tmp_path / "x.obj")]) == 2


def test_build_reports_program_errors_with_positions(tmp_path, capsys):
    bad = tmp_path / "bad.tee"
    bad.write_text("%TEE 1.1\n%seed pillow\nE0 E99\n")
    code = main(["build", str(bad), "--codebook", str(EXAMPLES / "boxes.codebook.json"), "-o", str(tmp_path / "o.obj")])
    assert code == 1 and f"{bad}:3:4: error[TEE-E060]" in capsys.readouterr().err
    assert not (tmp_path / "o.obj").exists()


def test_roundtrip_with_random_orders(tmp_path, capsys):
    mesh = grow(7, seed=2).mesh
    write_mesh(tmp_path / "m.obj", mesh.V, mesh.F)
    assert main(["roundtrip", str(tmp_path / "m.obj"), "--orders", "3", "--seed", "5", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["connectivity_exact"] is True and info["orders"] == 3 and info["max_error"] <= 1e-6
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", str(tmp_path / "m.tee"), "--orders", "3"]) == 0
    assert (tmp_path / "m.order1.tee").exists() and (tmp_path / "m.order2.tee").exists()


def test_decompose_and_roundtrip_from_a_root_face(tmp_path, capsys):
    mesh = grow(6, seed=2).mesh
    write_mesh(tmp_path / "m.obj", mesh.V, mesh.F)
    assert main(["roundtrip", str(tmp_path / "m.obj"), "--root-face", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["connectivity_exact"] is True
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", str(tmp_path / "m.tee"), "--root-face", "3"]) == 0
    for command in (["roundtrip", str(tmp_path / "m.obj")], ["decompose", str(tmp_path / "m.obj"), "-o",
                                                             str(tmp_path / "n.tee")]):
        assert main([*command, "--root-face", str(mesh.n_faces)]) == 2          # not a face of the mesh
        assert f"faces 0 to {mesh.n_faces - 1}" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:                                        # argparse: bad usage
        main(["decompose", str(tmp_path / "m.obj"), "-o", str(tmp_path / "n.tee"), "--root-face", "-1"])
    assert exc.value.code == 2


def _with_unshared_order(monkeypatch):
    """Make ``decompose`` return its order 1 as an unshared variant: its own (reversed) codebook,
    the program's ``E<k>`` renumbered to match, so only that codebook builds it."""
    from dataclasses import replace

    import teemesh.decomposition as decomposition

    real = decomposition.decompose

    def fake(*args, **kwargs):
        dec = real(*args, **kwargs)
        v = dec.variants[1]
        n = len(dec.codebook)
        steps = tuple(replace(s, extrusion=n - 1 - s.extrusion) for s in v.program.steps)
        own = replace(v, program=replace(v.program, steps=steps), codebook=dec.codebook[::-1], shared=False)
        return replace(dec, variants=(dec.variants[0], own, *dec.variants[2:]))

    monkeypatch.setattr(decomposition, "decompose", fake)


def test_an_order_with_its_own_codebook_is_built_with_it_and_not_written(tmp_path, capsys, monkeypatch):
    mesh = grow(7, seed=2).mesh
    write_mesh(tmp_path / "m.obj", mesh.V, mesh.F)
    _with_unshared_order(monkeypatch)
    assert main(["roundtrip", str(tmp_path / "m.obj"), "--orders", "3", "--seed", "5", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["connectivity_exact"] is True and info["orders"] == 3 and info["max_error"] <= 1e-6
    assert main(["decompose", str(tmp_path / "m.obj"), "-o", str(tmp_path / "m.tee"), "--orders", "3",
                 "--seed", "5"]) == 0
    assert "1 order(s) ending on another seed not written" in capsys.readouterr().out
    assert (tmp_path / "m.order1.tee").exists() and not (tmp_path / "m.order2.tee").exists()

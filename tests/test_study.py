"""The reconstruction study (teemesh.codebook.study, ``teemesh study reconstruction``)."""

import csv
import json

import pytest

from teemesh.cli import main
from teemesh.codebook import CodebookError, decompose_dataset
from teemesh.codebook.study import MESH_FIELDS, SUMMARY_FIELDS, parse_ks, reconstruction_study
from teemesh.datasets.manifest import make_manifest, write_manifest
from test_codebook import make_dataset

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = make_dataset(tmp_path_factory.mktemp("study") / "data")
    decompose_dataset(d)
    return d


def test_with_every_training_record_the_error_is_zero(data):
    res = reconstruction_study(data, ["all"], samples=2000)
    train = next(r for r in res.summary if r["split"] == "train")
    assert train["meshes"] == 3 and train["failures"] == 0 and train["connectivity_exact_rate"] == 1.0
    assert train["chamfer_max"] <= 1e-12 and train["hausdorff_max"] <= 1e-12
    # the test mesh repeats a training mesh: its records find themselves as nearest centroids
    test = [r for r in res.meshes if r["split"] == "test"]
    assert len(test) == 1 and test[0]["built"] and test[0]["chamfer"] <= 1e-12
    assert test[0]["connectivity_exact"]


def test_small_codebooks_count_failures_and_errors(data):
    res = reconstruction_study(data, [1, 3], samples=2000, seed=2)
    assert [(r["k"], r["split"]) for r in res.summary] == [(1, "train"), (1, "test"), (3, "train"), (3, "test")]
    for r in res.summary:
        assert r["codebook_size"] <= r["k"] and r["built"] + r["failures"] == r["meshes"]
        rows = [m for m in res.meshes if m["k"] == r["k"] and m["split"] == r["split"]]
        assert len(rows) == r["meshes"]
        for m in rows:
            assert m["built"] == (m["error"] is None)
            assert (m["chamfer"] is None) == (not m["built"])
            assert not m["connectivity_exact"] or m["built"]
    one = [m for m in res.meshes if m["k"] == 1 and m["built"]]
    assert all(m["chamfer"] > 1e-6 for m in one)      # one record for every extrusion: not the same shape


def test_encodings_keep_the_faces_and_closed_loop_with_no_candidates_is_nearest(data):
    runs = {(enc, c): reconstruction_study(data, [2, 4], samples=1000, encoding=enc, candidates=c)
            for enc, c in (("nearest", 16), ("closed-loop", 0), ("closed-loop", 16))}
    for res in runs.values():
        assert all(m["built"] and m["connectivity_exact"] for m in res.meshes)
    # with no candidate beside the nearest centroid's representative, closed-loop takes it at every step
    assert [m["chamfer"] for m in runs["closed-loop", 0].meshes] == [m["chamfer"] for m in runs["nearest", 16].meshes]
    with pytest.raises(CodebookError, match="encoding"):
        reconstruction_study(data, [2], encoding="greedy")
    with pytest.raises(CodebookError, match="candidates"):
        reconstruction_study(data, [2], candidates=-1)


def test_outputs_and_command_line(data, tmp_path, capsys):
    out = tmp_path / "st"
    args = ["study", "reconstruction", str(data), "--k", "2,all", "--out", str(out), "--samples", "1000",
            "--split", "val", "--max-meshes", "2"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "chamfer" in printed and str(out / "reconstruction.csv") in printed
    rows = list(csv.DictReader((out / "reconstruction.csv").open()))
    assert tuple(rows[0]) == SUMMARY_FIELDS and [r["split"] for r in rows] == ["train", "val"] * 2
    assert all(int(r["meshes"]) <= 2 for r in rows)
    per = list(csv.DictReader((out / "reconstruction_meshes.csv").open()))
    assert tuple(per[0]) == MESH_FIELDS and len(per) == sum(int(r["meshes"]) for r in rows)
    for name in ("reconstruction.png", "strip.png"):
        assert (out / name).read_bytes().startswith(PNG)
    first = (out / "reconstruction.csv").read_bytes()
    assert main(args) == 2 and "--force" in capsys.readouterr().err
    assert main(args + ["--force", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["summary"]) == 4 and len(doc["files"]) == 4
    assert (out / "reconstruction.csv").read_bytes() == first            # deterministic


def test_an_empty_held_out_split(tmp_path, capsys):
    d = make_dataset(tmp_path / "data", [(4, 0, "train"), (5, 1, "train")])
    decompose_dataset(d)
    assert main(["study", "reconstruction", str(d), "--k", "all", "--samples", "500"]) == 0
    assert "test      0" in capsys.readouterr().out
    rows = list(csv.DictReader((d / "study" / "reconstruction.csv").open()))
    assert [(r["split"], r["meshes"], r["connectivity_exact_rate"]) for r in rows] == [("train", "2", "1.0"),
                                                                                      ("test", "0", "")]
    assert (d / "study" / "strip.png").read_bytes().startswith(PNG)        # a training mesh then


def test_bad_usage(data, tmp_path, capsys):
    assert main(["study", "reconstruction", str(data), "--k", "0"]) == 2
    assert main(["study", "reconstruction", str(tmp_path), "--k", "3"]) == 2
    err = capsys.readouterr().err
    assert "bad K" in err and "no manifest" in err and "Traceback" not in err
    write_manifest(tmp_path, make_manifest("grow", 0, 0, 0, []), force=True)
    assert main(["study", "reconstruction", str(tmp_path), "--k", "3"]) == 2
    assert "decompose" in capsys.readouterr().err                   # the hint: decompose first
    assert main(["study"]) == 2
    with pytest.raises(SystemExit) as exit_:
        main(["study", "reconstruction", str(data), "--k", "3", "--encoding", "greedy"])
    assert exit_.value.code == 2 and "invalid choice" in capsys.readouterr().err


def test_parse_ks():
    assert parse_ks("100, 500,all") == [100, 500, "all"]
    for bad in ("", "1,,2", "-3", "1.5", "x"):
        with pytest.raises(ValueError):
            parse_ks(bad)

"""The hostile-input corpus (tests/hostile/): every case exits with its expected status and
code, without a traceback, within 10 s and a 2 GiB address space."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent / "hostile"
ROOT = HERE.parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"hostile_{name}", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    make = _load("make_corpus")
    c = make.build_corpus()
    out = tmp_path_factory.mktemp("hostile") / "cases"
    make.write_cases(c, out)
    return make, c, out


def test_manifest_is_up_to_date_and_large_enough(corpus):
    make, c, out = corpus
    assert make.MANIFEST.read_text() == make.manifest_text(c), "run python tests/hostile/make_corpus.py"
    assert len(c.cases) >= 150 and len(c.files) >= 150
    assert len({case["name"] for case in c.cases}) == len(c.cases)
    assert sum(1 for p in out.rglob("*") if p.is_file()) == len(c.files)
    # every class of misbehaviour of issue 15 has cases
    for word in ("fifo", "/dev/zero", "nested", "2**70", "1e300", "1e-300", "--force", "corners", "elements",
                 "checksum", "index entry", "entry", "e0", "--orders", "nan", "existing", "past the"):
        assert any(word in case["fault"].lower() for case in c.cases), word


def test_every_case_exits_as_expected(corpus):
    make, c, out = corpus
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "reference"), os.environ.get("PYTHONPATH", "")]),
           "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "TEEMESH_HOSTILE_MEMORY": str(2 << 30),
           "TEEMESH_HOSTILE_SECONDS": "10"}
    proc = subprocess.run([sys.executable, str(HERE / "runner.py"), str(out)], capture_output=True, text=True,
                          env=env, timeout=900)
    results = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert proc.returncode == 0 and len(results) == len(c.cases), proc.stderr[-2000:]
    bad = [f"{r['name']}: {r['why']} {r['output'][-300:]!r}" for r in results if not r["ok"]]
    assert not bad, "\n".join(bad)
    assert max(r["seconds"] for r in results) < 10
    assert results[-1]["max_rss_mb"] < 2048

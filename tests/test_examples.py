"""Every ``examples/*.py`` script runs (in a subprocess, into a temporary folder) and
writes what it promises, so CI keeps the examples working."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from teemesh.mesh import check_feq
from teemesh.mesh.io import read_mesh
from teemesh.tee import check

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py"))


def run_example(name: str, out: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "TEEMESH_PROGRESS": "0", "HF_HUB_OFFLINE": "1", "TOKENIZERS_PARALLELISM": "false"}
    return subprocess.run([sys.executable, str(EXAMPLES / name), "--out", str(out), *args], capture_output=True,
                          text=True, timeout=300, env=env, cwd=out)


def feq_faces(path: Path) -> int:
    report = check_feq(*read_mesh(path))
    assert report.feq, f"{path.name}: {report.violation.message}"
    return report.mesh.n_faces


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def check_build_from_tee(out: Path, stdout: str) -> None:
    assert feq_faces(out / "arm.obj") == 18
    assert png_size(out / "arm.png") == (320, 320)
    assert "18 faces" in stdout


def check_decompose_obj(out: Path, stdout: str) -> None:
    text = (out / "creature.tee").read_text()
    assert stdout.startswith(text)                     # the program is printed as written
    assert check(text).valid
    assert "same connectivity True" in stdout
    assert (out / "creature.npz").exists() and (out / "creature.seed.obj").exists()


def check_add_feature(out: Path, stdout: str) -> None:
    for name in ("cube", "creature"):
        before = feq_faces(EXAMPLES / f"{name}.obj")
        assert feq_faces(out / f"{name}_tower.obj") == before + 8     # two box extrusions of one quad
    assert png_size(out / "add_feature.png")[0] > 4 * 240


def check_train_and_sample(out: Path, stdout: str) -> None:
    assert (out / "model" / "teemesh.json").exists()
    lines = [ln for ln in stdout.splitlines() if ln.startswith("sample ")]
    assert lines, stdout
    built = sorted(out.glob("sample_*.obj"))
    for path in built:
        feq_faces(path)
    assert "valid" in stdout


CHECKS = {"build_from_tee.py": check_build_from_tee, "decompose_obj.py": check_decompose_obj,
          "add_feature.py": check_add_feature, "train_and_sample.py": check_train_and_sample}


def test_every_example_has_a_check():
    assert SCRIPTS and set(SCRIPTS) <= set(CHECKS)


@pytest.mark.parametrize("name", SCRIPTS)
def test_example_runs(name, tmp_path):
    proc = run_example(name, tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    CHECKS[name](tmp_path, proc.stdout)


# --------------------------------------------------------------------------- README

README = EXAMPLES.parent / "README.md"


def test_readme_ten_lines_of_python_run(tmp_path):
    text = README.read_text()
    start = text.index("## In ten lines of Python")
    block = text[text.index("```python\n", start) + len("```python\n"):text.index("```", text.index("```python\n", start) + 3)]
    code = [ln for ln in block.splitlines() if ln.strip() and not ln.startswith(("from ", "import "))]
    assert len(code) <= 10
    (tmp_path / "examples").symlink_to(EXAMPLES)
    proc = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, timeout=120, cwd=tmp_path,
                          env={**os.environ, "TEEMESH_PROGRESS": "0"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("%TEE 1.1") and png_size(tmp_path / "creature.png") == (480, 480)


DOCS = [README, *sorted((EXAMPLES.parent / "docs").glob("*.md"))]


def python_blocks(path: Path) -> list[str]:
    """The ```python blocks of a Markdown file, in order."""
    text, blocks, at = path.read_text(), [], 0
    while (start := text.find("```python\n", at)) >= 0:
        end = text.index("```", start + len("```python\n"))
        blocks.append(text[start + len("```python\n"):end])
        at = end + 3
    return blocks


BLOCKS = [(p, i) for p in DOCS for i in range(len(python_blocks(p)))]


@pytest.mark.parametrize("path,index", BLOCKS, ids=[f"{p.name}-{i}" for p, i in BLOCKS])
def test_every_python_block_of_the_docs_runs(path, index, tmp_path):
    """Each block runs on its own in a fresh folder beside ``examples/`` (the README's first block is
    also checked for what it prints by the test above)."""
    (tmp_path / "examples").symlink_to(EXAMPLES)
    proc = subprocess.run([sys.executable, "-c", python_blocks(path)[index]], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path, env={**os.environ, "TEEMESH_PROGRESS": "0", "HF_HUB_OFFLINE": "1"})
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_the_docs_have_python_blocks():
    assert len(BLOCKS) >= 6 and all(python_blocks(p) for p in (README, EXAMPLES.parent / "docs" / "python.md"))


def test_readme_is_short_and_links_the_docs():
    text = README.read_text()
    assert text.count("\n") < 150
    for page in (EXAMPLES.parent / "docs").glob("*.md"):
        assert f"docs/{page.name}" in text, f"README does not link docs/{page.name}"


def test_readme_cli_at_a_glance_lists_every_command():
    from teemesh.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    text = README.read_text()
    glance = text[text.index("At a glance"):text.index("Exit status everywhere")]
    missing = [name for name in sub.choices if f"teemesh {name} " not in glance]
    assert not missing, f"README's CLI at a glance lacks: {missing}"

"""Run hostile-corpus cases in this process, under a memory cap and a time limit per case.

    python tests/hostile/runner.py CASES_DIR [NAME ...]     # all cases without names

Reads ``manifest.json`` beside this file; prints one JSON object per case: ``name``,
``rc`` (an int, ``"timeout"`` or ``"traceback"``), ``ok`` (rc and code as expected,
no traceback or internal error, ``unchanged`` files intact), ``seconds``, ``why``.
The address space is capped with ``resource.RLIMIT_AS`` (``TEEMESH_HOSTILE_MEMORY``
bytes, default 2 GiB) and each case gets ``TEEMESH_HOSTILE_SECONDS`` (default 10) of
wall-clock time (``SIGALRM``).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import shutil
import signal
import sys
import tempfile
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parents[1] / "examples"
MEMORY = int(os.environ.get("TEEMESH_HOSTILE_MEMORY", 2 << 30))
SECONDS = int(os.environ.get("TEEMESH_HOSTILE_SECONDS", 10))


class CaseTimeout(BaseException):
    """Raised by the alarm; a BaseException, so that no handler under test swallows it."""


def _alarm(signum, frame):
    raise CaseTimeout()


def _entry(name: str):
    if name == "teemesh":
        from teemesh.cli import main
    elif name == "tee-check":
        from teemesh.tee.check_cli import main
    elif name == "tee-conformance":
        from teemesh.tee.conformance import main
    else:
        raise ValueError(f"unknown entry point {name!r}")
    return main


def _setup(tmp: Path, steps, case_file: Path | None) -> None:
    for step in steps:
        kind, name, *rest = step.split()
        path = tmp / name
        if kind == "fifo":
            os.mkfifo(path)
        elif kind == "symlink":
            path.symlink_to(rest[0])
        elif kind == "sparse":
            with open(path, "wb") as fh:
                fh.truncate(int(rest[0]))
        elif kind == "dir":
            path.mkdir()
        elif kind == "file":
            path.write_text("keep\n")
        elif kind == "copy":
            shutil.copy(case_file, path)
        else:
            raise ValueError(f"unknown setup {step!r}")


def _state(path: Path):
    if not os.path.lexists(path):
        return None
    st = os.lstat(path)
    return (st.st_mode, path.read_bytes() if path.is_file() and not path.is_symlink() else None)


def run_case(case: dict, cases_dir: Path) -> dict:
    """Run one case; the result object described in the module docstring."""
    tmp = Path(tempfile.mkdtemp(prefix="hostile-"))
    try:
        case_file = cases_dir / case["path"] if "path" in case else None
        _setup(tmp, case.get("setup", []), case_file)
        before = {n: _state(tmp / n) for n in case.get("unchanged", [])}
        subst = {"{case}": str(case_file), "{tmp}": str(tmp), "{examples}": str(EXAMPLES)}
        argv = []
        for a in case["argv"]:
            for k, v in subst.items():
                a = a.replace(k, v)
            argv.append(a)
        out, err = io.StringIO(), io.StringIO()
        t0 = time.perf_counter()
        signal.alarm(SECONDS)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                rc = _entry(argv[0])(argv[1:])
        except SystemExit as e:
            rc = e.code if isinstance(e.code, int) else 2
        except CaseTimeout:
            rc = "timeout"
        except BaseException:                       # what the entry point let escape: a traceback
            rc = "traceback"
            err.write(traceback.format_exc())
        finally:
            signal.alarm(0)
        seconds = time.perf_counter() - t0
        text = out.getvalue() + err.getvalue()
        why = []
        if rc != case["rc"]:
            why.append(f"exit {rc}, expected {case['rc']}")
        if case["code"] not in text:
            why.append(f"{case['code']!r} not in the output")
        for bad in ("Traceback", "TM-INTERNAL", "TM-RESOURCE", "Warning:"):
            if bad in text:
                why.append(f"{bad} in the output")
        for n, state in before.items():
            if _state(tmp / n) != state:
                why.append(f"{n} was changed")
        return {"name": case["name"], "rc": rc, "ok": not why, "seconds": round(seconds, 3), "why": why,
                "output": text[-600:]}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _warm_up() -> None:
    """Import the entry points and the heavy optional libraries first, so that a case's
    time limit measures the work on its input, not the first import of torch."""
    import importlib

    for name in ("teemesh.cli", "teemesh.tee.check_cli", "teemesh.tee.conformance", "scipy.sparse.linalg",
                 "torch", "transformers", "transformers.models.llama.modeling_llama", "safetensors.torch"):
        try:
            importlib.import_module(name)
        except ImportError:
            pass


def main(argv: list[str]) -> int:
    cases_dir, names = Path(argv[0]), set(argv[1:])
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
    _warm_up()
    signal.signal(signal.SIGALRM, _alarm)
    cases = json.loads((HERE / "manifest.json").read_text())["cases"]
    for case in cases:
        if names and case["name"] not in names:
            continue
        result = run_case(case, cases_dir)
        result["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024
        print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

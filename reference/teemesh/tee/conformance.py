"""The conformance runner, ``tee-conformance`` (SPEC.md section 8).

::

    tee-conformance --impl CMD [--suite DIR] [--filter PATTERN] [--timeout S]

``--impl reference`` runs this package in-process; any other ``CMD`` is
split like a shell word list and run as ``CMD check FILE [options]`` per
case (the protocol of :mod:`teemesh.tee.conformance_impl`). Prints one
``PASS name`` or ``FAIL name: reason`` line per case and, last, exactly
``N passed, M failed``. Exit status 0 iff nothing failed; 2 for bad usage
or an unreadable suite.

The suite (``conformance/tee-1.0``) is ``manifest.json`` plus
``valid/<category>/<case>.tee`` with ``<case>.json`` (the expected
``{"valid": true, "extrusions": N, "remembered": [...]}``) and
``invalid/<category>/<case>.tee`` with ``<case>.json`` (``{"error":
"TEE-E0xx"}``, the code the case is named after).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .checker import _Parser, _silence_stdout
from .conformance_impl import protocol_result
from .diagnostics import CODES
from .limits import Limits

__all__ = ["Case", "SuiteError", "default_suite", "load_suite", "reference_impl", "command_impl",
           "run_case", "run_suite", "regenerate", "main"]

MANIFEST = "manifest.json"
MODES = ("check",)              # "build" is reserved for geometric cases
_OPTIONS = {"codebook_size", *Limits.__dataclass_fields__}


class SuiteError(Exception):
    """The suite directory or its manifest is unusable."""


@dataclass(frozen=True)
class Case:
    """One conformance case of the manifest.

    Attributes
    ----------
    name : str
        ``valid/<category>/<case>`` or ``invalid/<category>/<case>``.
    category : str
    path, expected : Path
        The ``.tee`` input and its ``.json`` expected output.
    valid : bool
    options : dict
        ``codebook_size`` and :class:`Limits` fields to check with.
    mode : str
        ``"check"`` (``"build"`` reserved).
    """

    name: str
    category: str
    path: Path
    expected: Path
    valid: bool
    options: dict = field(default_factory=dict)
    mode: str = "check"


def default_suite() -> Path:
    """``conformance/tee-1.0`` of the source tree this package lives in."""
    return Path(__file__).resolve().parents[3] / "conformance" / "tee-1.0"


def load_suite(suite: Path) -> list[Case]:
    """Read ``suite/manifest.json``.

    Raises
    ------
    SuiteError
        Missing or malformed manifest, or a case whose files are missing.
    """
    try:
        manifest = json.loads((suite / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SuiteError(f"{suite / MANIFEST}: {exc}") from None
    cases = []
    entries = manifest.get("cases") if isinstance(manifest, dict) else None
    if not isinstance(entries, list):
        raise SuiteError(f"{suite / MANIFEST}: expected an object with a list 'cases'")
    for e in entries:
        try:
            case = Case(e["name"], e["category"], suite / e["path"], suite / e["expected"], bool(e["valid"]),
                        dict(e.get("options", {})), e.get("mode", "check"))
        except (KeyError, TypeError) as exc:
            raise SuiteError(f"{suite / MANIFEST}: malformed case {e!r}: {exc}") from None
        if case.mode not in MODES:
            raise SuiteError(f"{case.name}: mode {case.mode!r} is not supported by this runner")
        unknown = set(case.options) - _OPTIONS
        if unknown:
            raise SuiteError(f"{case.name}: unknown options {sorted(unknown)}")
        for p in (case.path, case.expected):
            if not p.is_file():
                raise SuiteError(f"{case.name}: missing file {p}")
        cases.append(case)
    return cases


def _limits(options: dict) -> Limits:
    return Limits(**{k: v for k, v in options.items() if k in Limits.__dataclass_fields__})


def reference_impl(path: Path, options: dict) -> tuple[int, dict | None, str]:
    """This package, in-process: ``(exit status, protocol object, stderr)``."""
    limits = _limits(options)
    data = path.read_bytes()[: limits.max_file_bytes + 1]
    out = protocol_result(data, limits=limits, codebook_size=options.get("codebook_size"))
    return (0 if out["valid"] else 1), out, ""


def command_impl(cmd: str, timeout: float = 30.0) -> Callable:
    """An implementation run as ``CMD check FILE --option value ...``."""
    argv0 = shlex.split(cmd)

    def run(path: Path, options: dict):
        argv = [*argv0, "check", str(path)]
        for k, v in sorted(options.items()):
            argv += ["--" + k.replace("_", "-"), str(v)]
        try:
            proc = subprocess.run(argv, capture_output=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return None, None, f"timed out after {timeout:g} s"
        except OSError as exc:
            return None, None, f"cannot run {argv0[0] if argv0 else cmd!r}: {exc}"
        try:
            out = json.loads(proc.stdout.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            out = None
        return proc.returncode, out, proc.stderr.decode("utf-8", "replace").strip()

    return run


def run_case(case: Case, impl: Callable) -> tuple[bool, str]:
    """Run one case; ``(passed, reason)``."""
    try:
        expected = json.loads(case.expected.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return False, f"unreadable expected output: {exc}"
    status, out, err = impl(case.path, case.options)
    if out is None or not isinstance(out, dict):
        return False, f"no JSON object on stdout (exit {status}{'; ' + err[:200] if err else ''})"
    if not isinstance(out.get("valid"), bool) or not isinstance(out.get("codes", []), list):
        return False, "protocol object lacks 'valid' (bool) or 'codes' (list)"
    if status != (0 if out["valid"] else 1):
        return False, f"exit status {status} does not match valid={out['valid']}"
    if case.valid:
        if not out["valid"]:
            return False, f"rejected a valid file: {out.get('codes')}"
        for key, want in expected.items():
            if key != "valid" and out.get(key) != want:
                return False, f"{key}: expected {want!r}, got {out.get(key)!r}"
        return True, ""
    code = expected.get("error")
    if out["valid"]:
        return False, f"accepted an invalid file (expected {code})"
    if code not in out["codes"]:
        return False, f"expected {code}, got {out['codes']}"
    return True, ""


def _selected(cases: list[Case], pattern: str | None) -> list[Case]:
    if not pattern:
        return cases
    if not any(ch in pattern for ch in "*?["):
        return [c for c in cases if pattern in c.name]
    return [c for c in cases if fnmatch.fnmatchcase(c.name, pattern)]


def run_suite(cases: list[Case], impl: Callable, out=None) -> tuple[int, int]:
    """Run ``cases`` printing PASS/FAIL lines and the summary (to ``out``, default
    stdout); returns ``(passed, failed)``."""
    out = out if out is not None else sys.stdout
    passed = failed = 0
    for case in cases:
        ok, reason = run_case(case, impl)
        if ok:
            passed += 1
            print(f"PASS {case.name}", file=out)
        else:
            failed += 1
            print(f"FAIL {case.name}: {reason}", file=out)
    print(f"{passed} passed, {failed} failed", file=out)
    return passed, failed


def regenerate(suite: Path, *, write: bool = False) -> list[str]:
    """Rebuild the manifest from the tree and valid cases' expected outputs.

    The expected output of a valid case is what the reference reports; an
    invalid case's ``{"error": ...}`` is authored and never rewritten, only
    checked. Options of existing manifest entries are kept.

    Parameters
    ----------
    suite : Path
    write : bool
        Write ``manifest.json`` and valid ``.json`` files; otherwise only
        report what differs.

    Returns
    -------
    list of str
        Problems: files that differ (when not writing), invalid cases whose
        code the reference does not report, malformed expectations.
    """
    problems = []
    try:
        old = {c["name"]: c for c in json.loads((suite / MANIFEST).read_text(encoding="utf-8"))["cases"]}
    except (OSError, ValueError, KeyError, TypeError):
        old = {}
    entries = []
    for tee in sorted(suite.glob("*/*/*.tee")):
        rel = tee.relative_to(suite)
        kind, category = rel.parts[0], rel.parts[1]
        if kind not in ("valid", "invalid"):
            problems.append(f"{rel}: not under valid/ or invalid/")
            continue
        name = str(rel.with_suffix("")).replace("\\", "/")
        entry = {"name": name, "category": category, "path": str(rel).replace("\\", "/"),
                 "expected": str(rel.with_suffix(".json")).replace("\\", "/"), "valid": kind == "valid"}
        options = old.get(name, {}).get("options")
        if options:
            entry["options"] = options
        entries.append(entry)
        case = Case(name, category, tee, tee.with_suffix(".json"), kind == "valid", dict(options or {}))
        _, out, _ = reference_impl(tee, case.options)
        if case.valid:
            want = {"valid": True, "extrusions": out["extrusions"], "remembered": out["remembered"]}
            text = json.dumps(want, sort_keys=True) + "\n"
            if not out["valid"]:
                problems.append(f"{name}: the reference rejects it: {out['codes']}")
            elif not case.expected.is_file() or case.expected.read_text(encoding="utf-8") != text:
                if write:
                    case.expected.write_text(text, encoding="utf-8")
                else:
                    problems.append(f"{name}: expected output differs from the reference's")
        else:
            try:
                code = json.loads(case.expected.read_text(encoding="utf-8"))["error"]
            except (OSError, ValueError, KeyError, TypeError):
                problems.append(f"{name}: needs {rel.with_suffix('.json')} with {{\"error\": \"TEE-E0xx\"}}")
                continue
            if code not in CODES:
                problems.append(f"{name}: unknown code {code}")
            elif code not in out["codes"]:
                problems.append(f"{name}: the reference reports {out['codes']}, not {code}")
    manifest = json.dumps({"spec": "TEE 1.0", "cases": entries}, indent=1, sort_keys=True) + "\n"
    current = (suite / MANIFEST).read_text(encoding="utf-8") if (suite / MANIFEST).is_file() else None
    if current != manifest:
        if write:
            (suite / MANIFEST).write_text(manifest, encoding="utf-8")
        else:
            problems.append("manifest.json differs from the files in the suite")
    return problems


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tee-conformance", description="Run the TEE conformance suite against an implementation.")
    parser.add_argument("--impl", required=True, metavar="CMD",
                        help="'reference' (this package, in-process) or a command run as CMD check FILE")
    parser.add_argument("--suite", type=Path, metavar="DIR", help="suite directory (default: conformance/tee-1.0)")
    parser.add_argument("--filter", metavar="PATTERN",
                        help="only cases whose name matches this shell pattern (or contains it, without wildcards)")
    parser.add_argument("--timeout", type=float, default=30.0, metavar="S", help="seconds per case (default 30)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``tee-conformance``; 0 all passed, 1 some failed, 2 usage or suite error."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    suite = args.suite or default_suite()
    try:
        cases = _selected(load_suite(suite), args.filter)
    except SuiteError as exc:
        print(f"tee-conformance: {exc}", file=sys.stderr)
        return 2
    impl = reference_impl if args.impl == "reference" else command_impl(args.impl, args.timeout)
    try:
        _, failed = run_suite(cases, impl)
    except BrokenPipeError:
        _silence_stdout()
        return 2
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())

"""The conformance runner, ``tee-conformance`` (SPEC.md section 8).

::

    tee-conformance --impl CMD [--suite DIR] [--filter PATTERN] [--mode MODE] [--timeout S]

``--impl reference`` runs this package in-process; any other ``CMD`` is
split like a shell word list (a relative path resolved against the current
directory) and run as ``CMD check FILE [options]`` per
check case and ``CMD build FILE --codebook CB [--seed MESH] --out OBJ
[options]`` per build case (the protocol of
:mod:`teemesh.tee.conformance_impl`). Prints one ``PASS name`` or ``FAIL
name: reason`` line per case and, last, exactly ``N passed, M failed``.
Exit status 0 iff nothing failed; 2 for bad usage or an unreadable suite.

The suite (``conformance/tee-1.1``) is ``manifest.json`` plus
``valid/<category>/<case>.tee`` with ``<case>.json`` (the expected
``{"valid": true, "extrusions": N, "remembered": [...]}``) and
``invalid/<category>/<case>.tee`` with ``<case>.json`` (``{"error":
"TEE-E0xx"}``, the code the case is named after). Build cases (category
``geometry``, manifest ``"mode": "build"`` with ``"codebook"`` and optionally
``"seed"``) expect ``valid/geometry/<case>.obj``, the mesh the reference
builds, compared with :func:`compare_mesh_files`; ``conformance/make_build_cases.py``
makes them.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import re
import shlex
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..entry import ArgumentParser, add_debug_flag, positive_finite, run_command
from ..errors import TeemeshError
from ..inputs import InputFileError
from .checking import InputError, load_codebook, load_seed_mesh, read_source
from .conformance_impl import protocol_build, protocol_result
from .diagnostics import CODES
from .limits import Limits

__all__ = ["Case", "SuiteError", "default_suite", "load_suite", "reference_impl", "reference_build",
           "command_impl", "compare_mesh_files", "parse_stdout", "Violation", "run_case", "run_suite", "regenerate",
           "spec_statements", "untested_statements", "main", "BUILD_CATEGORY", "VERTEX_TOLERANCE"]

MANIFEST = "manifest.json"
MODES = ("check", "build")
BUILD_CATEGORY = "geometry"     # the cases of this category are build cases
VERTEX_TOLERANCE = 1e-9         # times the expected mesh's bounding-box diagonal (SPEC.md 8.2)
_OPTIONS = {"codebook_size", *Limits.__dataclass_fields__}
_BUILD_OPTIONS = set(Limits.__dataclass_fields__)


class SuiteError(TeemeshError):
    """The suite directory or its manifest is unusable."""

    code = "TM-SUITE"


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
        ``codebook_size`` and :class:`Limits` fields to check with
        (build cases: :class:`Limits` fields only).
    mode : str
        ``"check"`` or ``"build"``.
    codebook, seed : Path or None
        Build cases: the codebook file and, optionally, the base mesh of
        ``%seed mesh``. A valid build case's ``expected`` is an ``.obj``.
    statements : tuple of str
        Ids of the SPEC.md statements the case tests (``S-5.1-4``).
    """

    name: str
    category: str
    path: Path
    expected: Path
    valid: bool
    options: dict = field(default_factory=dict)
    mode: str = "check"
    codebook: Path | None = None
    seed: Path | None = None
    statements: tuple = ()


def default_suite() -> Path:
    """``conformance/tee-1.1`` of the source tree this package lives in."""
    return Path(__file__).resolve().parents[3] / "conformance" / "tee-1.1"


def load_suite(suite: Path) -> list[Case]:
    """Read ``suite/manifest.json``.

    Raises
    ------
    SuiteError
        Missing or malformed manifest, or a case whose files are missing.
    """
    from ..inputs import contained, read_json

    try:
        manifest = read_json(suite / MANIFEST)
    except InputFileError as exc:
        raise SuiteError(exc.message) from None
    cases = []
    entries = manifest.get("cases") if isinstance(manifest, dict) else None
    if not isinstance(entries, list):
        raise SuiteError(f"{suite / MANIFEST}: expected an object with a list 'cases'")

    def inside(name):          # a case's files stay inside the suite
        return contained(suite, name, listed_in=suite / MANIFEST)

    for e in entries:
        try:
            case = Case(e["name"], e["category"], inside(e["path"]), inside(e["expected"]), bool(e["valid"]),
                        dict(e.get("options", {})), e.get("mode", "check"),
                        inside(e["codebook"]) if e.get("codebook") is not None else None,
                        inside(e["seed"]) if e.get("seed") is not None else None,
                        tuple(e.get("statements", ())))
        except (KeyError, TypeError, AttributeError) as exc:
            raise SuiteError(f"{suite / MANIFEST}: malformed case {str(e)[:200]}: {exc}") from None
        except InputFileError as exc:
            raise SuiteError(exc.message) from None
        if not all(isinstance(x, str) for x in case.statements):
            raise SuiteError(f"{case.name}: 'statements' must be a list of statement ids")
        if case.mode not in MODES:
            raise SuiteError(f"{case.name}: mode {case.mode!r} is not supported by this runner")
        unknown = set(case.options) - (_BUILD_OPTIONS if case.mode == "build" else _OPTIONS)
        if unknown:
            raise SuiteError(f"{case.name}: unknown options {sorted(unknown)}")
        if case.mode == "build" and case.codebook is None:
            raise SuiteError(f"{case.name}: a build case needs a 'codebook'")
        if case.mode == "check" and (case.codebook is not None or case.seed is not None):
            raise SuiteError(f"{case.name}: 'codebook' and 'seed' are for build cases")
        for p in (case.path, case.expected, case.codebook, case.seed):
            if p is not None and not p.is_file():
                raise SuiteError(f"{case.name}: missing file {p}")
        cases.append(case)
    return cases


def _limits(options: dict) -> Limits:
    return Limits(**{k: v for k, v in options.items() if k in Limits.__dataclass_fields__})


def reference_impl(path: Path, options: dict) -> tuple[int, dict | None, str]:
    """This package, in-process: ``(exit status, protocol object, stderr)``."""
    limits = _limits(options)
    data = read_source(str(path), limits)     # regular files only, at most the limit + 1 bytes
    out = protocol_result(data, limits=limits, codebook_size=options.get("codebook_size"))
    return (0 if out["valid"] else 1), out, ""


_CODEBOOKS: dict = {}


def _codebook(path: Path):
    """:func:`load_codebook`, cached by path, size and modification time."""
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _CODEBOOKS:
        if len(_CODEBOOKS) > 8:
            _CODEBOOKS.clear()
        _CODEBOOKS[key] = load_codebook(path)
    return _CODEBOOKS[key]


def reference_build(path: Path, codebook: Path, seed: Path | None, options: dict,
                    out: Path) -> tuple[int, dict | None, str]:
    """This package's ``build`` mode, in-process: ``(exit status, protocol object, stderr)``.

    Writes the mesh to ``out`` when the status is 0.
    """
    from ..mesh.io import write_mesh

    limits = _limits(options)
    try:
        data = read_source(str(path), limits)     # regular files only, at most the limit + 1 bytes
        cb = _codebook(codebook)
        seed_mesh = load_seed_mesh(seed) if seed is not None else None
    except OSError as exc:
        return 2, None, f"cannot read: {exc}"
    except (InputError, InputFileError) as exc:
        return 2, None, exc.message
    result, mesh = protocol_build(data, cb, seed_mesh, limits=limits)
    if mesh is not None:
        try:
            write_mesh(out, mesh.V, mesh.F, overwrite=True)
        except TeemeshError as exc:
            return 2, None, exc.message
    return (0 if result["valid"] else 1), result, ""


def _options_argv(options: dict) -> list[str]:
    argv = []
    for k, v in sorted(options.items()):
        argv += ["--" + k.replace("_", "-"), str(v)]
    return argv


class Violation(str):
    """What is wrong with an implementation's standard output (a protocol violation)."""


def parse_stdout(data: bytes) -> dict | Violation | None:
    """The one JSON object of ``data``, None for no output, or the :class:`Violation` that stops it being one."""
    try:
        text = data.decode("utf-8").strip()
    except UnicodeDecodeError:
        return Violation("standard output is not UTF-8")
    if not text:
        return None
    decoder = json.JSONDecoder()
    try:
        out, end = decoder.raw_decode(text)
    except ValueError:
        return Violation("no JSON object on stdout")
    rest = text[end:].strip()
    if rest:
        try:
            decoder.raw_decode(rest)
        except ValueError:
            return Violation("text after the JSON object on stdout")
        return Violation("several JSON objects on stdout (expected one)")
    if not isinstance(out, dict):
        return Violation(f"stdout holds a JSON {type(out).__name__}, not an object")
    return out


class CommandImpl:
    """An implementation run as a command: ``CMD check FILE --option value ...``
    (calling the object) and ``CMD build FILE --codebook CB [--seed MESH] --out OBJ
    --option value ...`` (:meth:`build`)."""

    def __init__(self, cmd: str, timeout: float = 30.0):
        self.cmd = cmd
        self.argv0 = shlex.split(cmd)
        self.timeout = timeout

    def _run(self, argv: list[str]):
        try:
            proc = subprocess.run([*self.argv0, *argv], capture_output=True, timeout=self.timeout)
        except subprocess.TimeoutExpired:
            return None, None, f"timed out after {self.timeout:g} s"
        except OSError as exc:
            return None, None, f"cannot run {self.argv0[0] if self.argv0 else self.cmd!r}: {exc}"
        return proc.returncode, parse_stdout(proc.stdout), proc.stderr.decode("utf-8", "replace").strip()

    def __call__(self, path: Path, options: dict):
        return self._run(["check", str(path), *_options_argv(options)])

    def build(self, path: Path, codebook: Path, seed: Path | None, options: dict, out: Path):
        argv = ["build", str(path), "--codebook", str(codebook)]
        if seed is not None:
            argv += ["--seed", str(seed)]
        return self._run([*argv, "--out", str(out), *_options_argv(options)])


def command_impl(cmd: str, timeout: float = 30.0) -> CommandImpl:
    """An implementation run as ``CMD check FILE ...`` / ``CMD build FILE ...``."""
    return CommandImpl(cmd, timeout)


def compare_mesh_files(got: Path, expected: Path, tolerance: float = VERTEX_TOLERANCE) -> str | None:
    """Why the OBJ ``got`` is not the expected mesh, or None if it is.

    The face arrays must be equal (same faces, same order, same corners);
    each vertex may be at most ``tolerance`` times the bounding-box diagonal
    of the expected mesh from its expected position (Euclidean distance).
    """
    import numpy as np

    from ..mesh.io import read_mesh

    try:
        Ve, Fe = read_mesh(expected)
    except TeemeshError as exc:
        return f"unreadable expected mesh: {exc.message}"
    try:
        Vg, Fg = read_mesh(got)
    except TeemeshError as exc:
        return f"unreadable output mesh: {exc.message}"
    if Fg.shape != Fe.shape or not np.array_equal(Fg, Fe):
        if len(Fg) != len(Fe):
            return f"faces: expected {len(Fe)}, got {len(Fg)}"
        bad = int(np.flatnonzero((Fg != Fe).any(axis=1))[0]) if Fg.shape == Fe.shape else 0
        return f"face {bad}: expected {Fe[bad].tolist()}, got {Fg[bad].tolist()}"
    if Vg.shape != Ve.shape:
        return f"vertices: expected {len(Ve)}, got {len(Vg)}"
    diag = float(np.linalg.norm(Ve.max(axis=0) - Ve.min(axis=0))) if len(Ve) else 0.0
    dist = np.linalg.norm(Vg - Ve, axis=1)
    if not (dist <= tolerance * diag).all():
        v = int(np.argmax(np.where(np.isfinite(dist), dist, np.inf)))
        return (f"vertex {v}: {Vg[v].tolist()} is {dist[v]:.3g} from the expected {Ve[v].tolist()} "
                f"(tolerance {tolerance:g} x diagonal {diag:.6g})")
    return None


def _build_impl(impl):
    if impl is reference_impl:
        return reference_build
    return getattr(impl, "build", None)


def _run_build_case(case: Case, impl) -> tuple[bool, str]:
    build = _build_impl(impl)
    if build is None:
        return False, "the implementation has no build mode"
    if case.valid:
        expected = None
    else:
        try:
            expected = json.loads(case.expected.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            return False, f"unreadable expected output: {exc}"
    with tempfile.TemporaryDirectory(prefix="tee-conformance-") as tmp:
        obj = Path(tmp) / "out.obj"
        status, out, err = build(case.path, case.codebook, case.seed, case.options, obj)
        tail = f"; {err[:200]}" if err else ""
        if case.valid:
            if status != 0:
                codes = out.get("codes") if isinstance(out, dict) else None
                return False, f"build failed (exit {status}{', codes ' + str(codes) if codes else ''}{tail})"
            if isinstance(out, Violation):
                return False, f"protocol violation: {out}"
            if isinstance(out, dict) and out.get("valid") is False:
                return False, "protocol violation: exit status 0 but the JSON object says valid=false"
            if not obj.is_file():
                return False, "protocol violation: exit status 0 but no OBJ was written"
            why = compare_mesh_files(obj, case.expected)
            return (why is None), (why or "")
        code = expected.get("error")
        if status == 0 and isinstance(out, dict) and out.get("valid") is False:
            return False, "protocol violation: exit status 0 but the JSON object says valid=false"
        if status == 0 and not obj.is_file():
            return False, "protocol violation: exit status 0 but no OBJ was written"
        if status == 0:
            return False, f"built an invalid file (expected {code})"
        if not isinstance(out, dict):
            return False, f"protocol violation: {out or 'no JSON object on stdout'} (exit {status}{tail})"
        if out.get("valid") is not False or not isinstance(out.get("codes"), list):
            return False, "protocol violation: the JSON object lacks 'valid': false or 'codes' (list)"
        if status != 1:
            return False, f"exit status {status} (expected 1 for an invalid file)"
        if code not in out["codes"]:
            return False, f"expected {code}, got {out['codes']}"
        return True, ""


def run_case(case: Case, impl: Callable) -> tuple[bool, str]:
    """Run one case; ``(passed, reason)``."""
    if case.mode == "build":
        return _run_build_case(case, impl)
    try:
        expected = json.loads(case.expected.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return False, f"unreadable expected output: {exc}"
    status, out, err = impl(case.path, case.options)
    if not isinstance(out, dict):
        return False, (f"protocol violation: {out or 'no JSON object on stdout'} "
                       f"(exit {status}{'; ' + err[:200] if err else ''})")
    if not isinstance(out.get("valid"), bool) or not isinstance(out.get("codes", []), list):
        return False, "protocol violation: the JSON object lacks 'valid' (bool) or 'codes' (list)"
    if status != (0 if out["valid"] else 1):
        return False, f"protocol violation: exit status {status} does not match valid={out['valid']}"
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


def _selected(cases: list[Case], pattern: str | None, mode: str | None = None) -> list[Case]:
    if mode:
        cases = [c for c in cases if c.mode == mode]
    if not pattern:
        return cases
    # a substring of the name matches the shell pattern (without wildcards: contains the text)
    return [c for c in cases if fnmatch.fnmatchcase(c.name, f"*{pattern}*")]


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

    The expected output of a valid check case is what the reference reports;
    an invalid case's ``{"error": ...}`` is authored and never rewritten, only
    checked. Options and statement ids of existing manifest entries are kept
    (a new case gets no statement ids), and so are a build case's ``codebook``
    and ``seed``. Build cases (category ``geometry``) are
    only checked: their ``.obj`` files are written by
    ``conformance/make_build_cases.py``.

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
        valid = kind == "valid"
        mode = "build" if category == BUILD_CATEGORY else "check"
        suffix = ".obj" if mode == "build" and valid else ".json"
        entry = {"name": name, "category": category, "path": str(rel).replace("\\", "/"),
                 "expected": str(rel.with_suffix(suffix)).replace("\\", "/"), "valid": valid}
        was = old.get(name, {})
        entry["statements"] = list(was.get("statements", []))
        options = was.get("options")
        if options:
            entry["options"] = options
        if mode == "build":
            entry["mode"] = "build"
            for key in ("codebook", "seed"):
                if was.get(key) is not None:
                    entry[key] = was[key]
        entries.append(entry)
        case = Case(name, category, tee, tee.with_suffix(suffix), valid, dict(options or {}), mode,
                    suite / entry["codebook"] if "codebook" in entry else None,
                    suite / entry["seed"] if "seed" in entry else None)
        if mode == "build":
            problems += _check_build_case(case)
            continue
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
            problems += _check_invalid_code(case, out["codes"])
    manifest = json.dumps({"spec": "TEE 1.1", "cases": entries}, indent=1, sort_keys=True) + "\n"
    current = (suite / MANIFEST).read_text(encoding="utf-8") if (suite / MANIFEST).is_file() else None
    if current != manifest:
        if write:
            (suite / MANIFEST).write_text(manifest, encoding="utf-8")
        else:
            problems.append("manifest.json differs from the files in the suite")
    return problems


def _check_invalid_code(case: Case, codes: list[str]) -> list[str]:
    rel = case.expected.name
    try:
        code = json.loads(case.expected.read_text(encoding="utf-8"))["error"]
    except (OSError, ValueError, KeyError, TypeError):
        return [f"{case.name}: needs {rel} with {{\"error\": \"TEE-E0xx\"}}"]
    if code not in CODES:
        return [f"{case.name}: unknown code {code}"]
    if code not in codes:
        return [f"{case.name}: the reference reports {codes}, not {code}"]
    return []


def _check_build_case(case: Case) -> list[str]:
    """A build case's inputs exist and the reference still gives its expected output."""
    fix = "(conformance/make_build_cases.py --write writes build cases)"
    if case.codebook is None:
        return [f"{case.name}: a build case needs a codebook in the manifest {fix}"]
    for p in (case.codebook, case.seed, case.expected):
        if p is not None and not p.is_file():
            return [f"{case.name}: missing file {p} {fix}"]
    with tempfile.TemporaryDirectory(prefix="tee-regenerate-") as tmp:
        obj = Path(tmp) / "out.obj"
        status, out, err = reference_build(case.path, case.codebook, case.seed, case.options, obj)
        if out is None:
            return [f"{case.name}: the reference cannot run it: {err}"]
        if case.valid:
            if status != 0:
                return [f"{case.name}: the reference cannot build it: {out['codes']}"]
            why = compare_mesh_files(obj, case.expected)
            return [] if why is None else [f"{case.name}: the reference builds another mesh: {why} {fix}"]
    return _check_invalid_code(case, out["codes"])


_STATEMENT = re.compile(r"\[(S-[0-9.]+-[0-9]+)(, untestable:[^\]]*)?\]")


def spec_statements(spec_text: str) -> dict[str, bool]:
    """The statement ids of SPEC.md (``[S-5.1-4]``), each mapped to whether it is marked untestable."""
    return {m.group(1): m.group(2) is not None for m in _STATEMENT.finditer(spec_text)}


def untested_statements(spec_text: str, cases: list[Case]) -> tuple[list[str], list[str]]:
    """``(untested, unknown)``: testable statement ids no case cites, and cited ids SPEC.md lacks."""
    statements = spec_statements(spec_text)
    cited = {s for c in cases for s in c.statements}
    untested = [s for s, untestable in statements.items() if not untestable and s not in cited]
    return untested, sorted(cited - set(statements))


def build_parser() -> argparse.ArgumentParser:
    """The ``tee-conformance`` argument parser."""
    parser = ArgumentParser(prog="tee-conformance", description="Run the TEE conformance suite against an implementation.")
    parser.add_argument("--impl", required=True, metavar="CMD",
                        help="'reference' (this package, in-process) or a command run as CMD check FILE "
                             "and CMD build FILE ... (a relative path in CMD is resolved against the "
                             "current directory)")
    parser.add_argument("--suite", type=Path, metavar="DIR", help="suite directory (default: conformance/tee-1.1)")
    parser.add_argument("--filter", metavar="PATTERN",
                        help="only cases whose name contains a match of this shell pattern "
                             "(zoom, zoom*, invalid/limit/*)")
    parser.add_argument("--mode", choices=MODES, help="only the cases of this mode (default: all)")
    parser.add_argument("--timeout", type=positive_finite, default=30.0, metavar="S",
                        help="seconds per case (default 30)")
    add_debug_flag(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``tee-conformance``; 0 all passed, 1 some failed, 2 usage or suite error
    (every error one coded line, :func:`teemesh.entry.guarded`)."""
    return run_command("tee-conformance", build_parser(), argv, _main)


def _main(args) -> int:
    suite = args.suite or default_suite()
    try:
        cases = _selected(load_suite(suite), args.filter, args.mode)
    except SuiteError as exc:
        print(f"tee-conformance: {exc}", file=sys.stderr)
        return 2
    impl = reference_impl if args.impl == "reference" else command_impl(args.impl, args.timeout)
    _, failed = run_suite(cases, impl)
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())

"""SPEC.md, grammar/tee.lark and the code say the same thing."""

import dataclasses
import doctest
import importlib.util
import re
from pathlib import Path

import teemesh.tee
from teemesh.tee import CODES, DEFAULT_LIMITS, Limits
from teemesh.tee.conformance import Case, load_suite, spec_statements, untested_statements
from teemesh.tee.limits import LIMIT_CODES

ROOT = Path(__file__).resolve().parents[1]
SPEC = (ROOT / "SPEC.md").read_text(encoding="utf-8")


def section(title: str) -> str:
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", SPEC, re.S | re.M)
    assert m, title
    return m.group(1)


def table_rows(text: str) -> list[list[str]]:
    rows = []
    for line in text.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
            rows.append(cells)
    return rows[1:]                       # drop the header row


def test_title_and_sections():
    assert SPEC.startswith("# TEE 1.1 — Text Encoded Extrusions, specification\n")
    for n, title in enumerate(["Overview", "Lexical structure", "Grammar", "Header directives",
                               "Static semantics", "Limits", "Errors", "Conformance suite and protocol",
                               "Generic extrusion", "Geometry and numerics", "Selection rule",
                               "Seeds' geometry", "Codebook file format", "Executor errors"], start=1):
        section(f"{n} {title}")
    for title in ["10 Geometry and numerics", "11 Selection rule", "12 Seeds' geometry", "13 Codebook file format"]:
        assert "To be specified" not in section(title)


def test_error_table_equals_codes():
    rows = table_rows(section("7 Errors"))
    spec = {r[0]: (r[1], r[2], r[3], r[4].replace("`", "")) for r in rows}
    code = {c: (i.name, i.cls, "yes" if i.syntax else "no", i.trigger) for c, i in CODES.items()}
    assert list(spec) == list(code)
    assert spec == code


def test_code_numbering_by_class():
    ranges = {"lexical": (1, 19), "header": (20, 39), "grammar": (40, 59), "semantic": (60, 79), "limit": (80, 89),
              "executor": (90, 99)}
    for c, info in CODES.items():
        lo, hi = ranges[info.cls]
        assert re.fullmatch(r"TEE-E0\d\d", c) and lo <= int(c[5:]) <= hi, c
    assert len({i.name for i in CODES.values()}) == len(CODES)


def test_grammar_in_spec_is_the_grammar_file():
    m = re.search(r"```lark\n(.*?)```", SPEC, re.S)
    assert m.group(1) == (ROOT / "grammar" / "tee.lark").read_text(encoding="utf-8")


def test_limits_table_equals_defaults():
    rows = table_rows(section("6 Limits"))
    spec = {r[0].strip("`"): (int(r[1]), r[2].strip("`")) for r in rows}
    code = {f.name: (getattr(DEFAULT_LIMITS, f.name), LIMIT_CODES[f.name]) for f in dataclasses.fields(Limits)}
    assert spec == code


def test_package_doctest():
    res = doctest.testmod(teemesh.tee, verbose=False)
    assert res.attempted >= 3 and res.failed == 0


def test_every_normative_statement_has_one_id():
    body = SPEC[SPEC.index("## 1 Overview"):]
    sentences = re.split(r"(?<=[.!?])\s+(?=[A-Z`(|*\[])", body)
    untagged = [s[:80] for s in sentences if re.search(r"\b(MUST|SHOULD)\b", s) and "[S-" not in s]
    assert untagged == []
    ids = re.findall(r"\[(S-[0-9.]+-[0-9]+)", body)
    assert len(ids) == len(set(ids)) >= 40
    assert set(ids) == set(spec_statements(SPEC))
    # an untestable mark says why
    assert all(re.search(r"untestable: \w", m) for m in re.findall(r"\[S-[^\]]*untestable[^\]]*\]", body))


def test_every_testable_statement_has_a_case():
    cases = load_suite(ROOT / "conformance" / "tee-1.1")
    assert untested_statements(SPEC, cases) == ([], [])
    marked = [s for s, untestable in spec_statements(SPEC).items() if untestable]
    assert marked == ["S-8.3-3", "S-9-1", "S-10.4-1", "S-11.1-1", "S-11.5-1"]


def test_coverage_script(capsys):
    spec = importlib.util.spec_from_file_location("coverage_script", ROOT / "conformance" / "coverage.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main([]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "42 statements, 5 marked untestable, 0 untested"


def test_untested_statements_are_found():
    case = Case("valid/x/y", "x", Path("y.tee"), Path("y.json"), True, statements=("S-1-1", "S-9-9"))
    text = "a [S-1-1] b [S-1-2] c [S-1-3, untestable: why]"
    assert untested_statements(text, [case]) == (["S-1-2"], ["S-9-9"])

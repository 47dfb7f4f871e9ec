"""TEE body grammar (SPEC.md section 3): the parse tree, each grammar code, error recovery."""

import pytest

from teemesh.tee import Selection, Step, check, parse

H = "%TEE 1.1\n%seed cube\n"


def diags(src, **kw):
    return [(d.code, d.line, d.col) for d in check(src, **kw).diagnostics]


def test_parse_tree_of_the_example():
    src = H + "E12 P1 Re E12 E5 P3 Re gp P3 sv 2222 2402 2562 2742 gp P1 sv 10 11 30 E7\n"
    p = parse(src).program
    assert p.steps == (
        Step((), 12, 1), Step((), 12), Step((), 5, 3),
        Step((Selection(3, (2222, 2402, 2562, 2742)), Selection(1, (10, 11, 30))), 7),
    )
    last = p.steps[3]
    assert (last.pos.line, last.pos.col) == (3, 71)
    assert (last.selections[0].pos.col, last.selections[0].pref_pos.col) == (24, 27)
    assert [q.col for q in last.selections[1].id_pos] == [62, 65, 68]
    assert (p.steps[0].remember_pos.line, p.steps[0].remember_pos.col) == (3, 5)


def test_layout_does_not_matter():
    a = parse(H + "E1 P1 Re gp P1 sv 1 4 7 E2\n").program
    b = parse(H + "E1\n  P1 # remember\n Re\ngp\n\nP1 sv\n1\n4 7\nE2").program
    assert a == b and a is not None


def test_empty_body_is_valid():
    res = check(H)
    assert res.valid and res.program.steps == () and res.extrusions == 0 and res.remembered == (0,)


@pytest.mark.parametrize("body,expected", [
    ("sv 1 4 7 E1", [("TEE-E040", 3, 1)]),
    ("P1 E1", [("TEE-E040", 3, 1)]),
    ("E1 P1 Re P2", [("TEE-E040", 3, 10)]),
    ("gp sv 1 4 7 E1", [("TEE-E041", 3, 4)]),
    ("gp E1", [("TEE-E041", 3, 4)]),
    ("gp gp P0 sv 1 4 7 E1", [("TEE-E041", 3, 4)]),
    ("E1 gp", [("TEE-E041", 3, 6)]),
    ("gp P0 1 4 7 E1", [("TEE-E042", 3, 7)]),
    ("gp P0 E1", [("TEE-E042", 3, 7)]),
    ("gp P0", [("TEE-E042", 3, 6)]),
    ("gp P0 sv E1", [("TEE-E043", 3, 7)]),
    ("gp P0 sv 1 E1", [("TEE-E043", 3, 7)]),
    ("gp P0 sv 1 4", [("TEE-E043", 3, 7)]),
    ("gp P0 sv 1 4 7", [("TEE-E044", 3, 15)]),
    ("gp P0 sv 1 4 7 P1 Re E1", [("TEE-E044", 3, 16)]),
    ("gp P0 sv 1 4 7 sv 1 4 E1", [("TEE-E043", 3, 16)]),
    ("gp P0 sv 1 4 7 sv 1 4 7 gp", [("TEE-E041", 3, 27)]),
    ("E1 P1 E2", [("TEE-E045", 3, 7)]),
    ("E1 P1", [("TEE-E045", 3, 6)]),
    ("E1 P1 P1 Re", [("TEE-E045", 3, 7)]),
    ("E1 Re", [("TEE-E046", 3, 4)]),
    ("P1 Re E1", [("TEE-E046", 3, 1)]),
    ("Re", [("TEE-E046", 3, 1)]),
    ("E1 P1 Re P1 Re", [("TEE-E046", 3, 10)]),
    ("E1 5", [("TEE-E047", 3, 4)]),
    ("12 E1", [("TEE-E047", 3, 1)]),
    ("E1 P1 Re 7 E2", [("TEE-E047", 3, 10)]),
])
def test_grammar_codes_and_positions(body, expected):
    assert diags(H + body) == expected


def test_recovery_collects_several_errors():
    # after each error the parser resumes at the next E<k> or gp
    src = H + "E1 Re sv 1 2\nE2 sv 1 2 3\ngp P0 E2\ngp P0 sv 1 E3\nE4 P4\n"
    assert diags(src) == [("TEE-E046", 3, 4), ("TEE-E040", 4, 4), ("TEE-E042", 5, 7),
                          ("TEE-E043", 6, 7), ("TEE-E045", 7, 6)]


def test_no_semantic_errors_after_a_syntax_error():
    # P9 Re and gp P7 are semantic errors, but the body has a grammar error: only that is reported
    assert diags(H + "E1 P9 Re gp P7 sv 1 4 7 E2 E3 Re\n") == [("TEE-E046", 3, 31)]
    res = check(H + "E1 Re\n")
    assert res.program is None and res.remembered is None and res.extrusions == 1


def test_grammar_messages():
    d = check(H + "E1 P1 E2").diagnostics[0]
    assert d.message == "expected Re after P1, got E2"
    d = check(H + "E1 E2 Re").diagnostics[0]
    assert d.message == "'Re' after E2 without P<n>" and d.hint == "write E2 P2 Re"
    d = check(H + "gp P0 sv 1 4").diagnostics[0]
    assert d.message == "selection loop has 2 ids; at least 3 are needed"
    d = check(H + "gp P0 sv 1 4 7").diagnostics[0]
    assert d.message == "selection loop followed by end of input"

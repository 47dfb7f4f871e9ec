"""TEE lexical structure (SPEC.md section 2): each lexical code with its exact position."""

import pytest

from teemesh.tee import check, parse
from teemesh.tee.lexer import MAX_DIGITS, classify_number

H = "%TEE 1.0\n%seed cube\n"


def diags(src, **kw):
    return [(d.code, d.line, d.col) for d in check(src, **kw).diagnostics]


@pytest.mark.parametrize("src,expected", [
    # TEE-E001: position of the first invalid byte; columns count code points before it
    (b"%TEE 1.0\n%seed cube\nE1 \xff E2\n", [("TEE-E001", 3, 4)]),
    (b"%TEE 1.0\n%seed cube\n# caf\xc3\xa9 \xe9\n", [("TEE-E001", 3, 8)]),
    (b"\xff", [("TEE-E001", 1, 1)]),
    (b"%TEE 1.0\n%seed cube\nE1 # \xe2\x82", [("TEE-E001", 3, 6)]),
    (b"%TEE 1.0\n%seed cube\n\xed\xa0\x80", [("TEE-E001", 3, 1)]),       # encoded surrogate
    (b"%TEE 1.0\n%seed cube\n\xc0\xaf", [("TEE-E001", 3, 1)]),           # overlong '/'
    ("%TEE 1.0\n%seed cube\nE1 \ud800", [("TEE-E001", 3, 4)]),           # str with a lone surrogate
    # TEE-E002: every control character, comments included; lone CR; DEL
    (H + "E1\x00E2\n", [("TEE-E002", 3, 3)]),
    (H + "E1 \x00 \x01\n", [("TEE-E002", 3, 4), ("TEE-E002", 3, 6)]),
    (H + "# a\x07b \x1b\nE1\n", [("TEE-E002", 3, 4), ("TEE-E002", 3, 7)]),
    (H + "E1\rE2\n", [("TEE-E002", 3, 3)]),
    (H + "E1 # note\r", [("TEE-E002", 3, 10)]),
    (H + "\x0cE1 \x7f\n", [("TEE-E002", 3, 1), ("TEE-E002", 3, 5)]),
    # TEE-E003: BOM, not counted as a column
    ("\ufeff%TEE 1.0\n%seed cube\nE1\n", [("TEE-E003", 1, 1)]),
    # TEE-E004
    (H + "E1 foo E2\n", [("TEE-E004", 3, 4)]),
    (H + "e12 RE Gp SV\n", [("TEE-E004", 3, 1), ("TEE-E004", 3, 5), ("TEE-E004", 3, 8), ("TEE-E004", 3, 11)]),
    (H + "E P\n", [("TEE-E004", 3, 1), ("TEE-E004", 3, 3)]),
    (H + "E12P3 E1.5 1e3\n", [("TEE-E004", 3, 1), ("TEE-E004", 3, 7), ("TEE-E004", 3, 12)]),
    (H + "\tE\u00e9 E1\n", [("TEE-E004", 3, 2)]),
    (H + "E1\u00a0E2\n", [("TEE-E004", 3, 1)]),
    # TEE-E005, TEE-E006, TEE-E007 (sign, then length, then leading zero)
    (H + "E012 P00 007\n", [("TEE-E005", 3, 1), ("TEE-E005", 3, 6), ("TEE-E005", 3, 10)]),
    (H + "E1234567890\n", [("TEE-E006", 3, 1)]),
    (H + "E0123456789\n", [("TEE-E006", 3, 1)]),
    (H + "1" * 5000 + "\n", [("TEE-E006", 3, 1)]),
    (H + "-3 +3 E-3 P+0 -0123\n", [("TEE-E007", 3, 1), ("TEE-E007", 3, 4), ("TEE-E007", 3, 7),
                                     ("TEE-E007", 3, 11), ("TEE-E007", 3, 15)]),
])
def test_lexical_codes_and_positions(src, expected):
    assert diags(src) == expected


def test_crlf_tab_columns():
    # CR of CRLF is whitespace; a tab is one column
    res = check("%TEE 1.0\r\n%seed cube\r\n\tE1\tfoo\r\n")
    assert [(d.code, d.line, d.col) for d in res.diagnostics] == [("TEE-E004", 3, 5)]


def test_comments_anywhere():
    res = check(H + "E1#a\nE2 # b # c\n# E3\nE4#\n")
    assert res.valid and res.extrusions == 3


def test_comment_may_hold_any_non_control_character():
    res = check(H + "# ünïcödé ✓ \u2028 \u0085 \t tab\nE1\n")
    assert res.valid


def test_nine_digit_bound():
    assert classify_number("9" * MAX_DIGITS)[0] == 10 ** MAX_DIGITS - 1
    assert classify_number("9" * (MAX_DIGITS + 1))[1] == "TEE-E006"
    assert classify_number("E0")[0] == 0
    assert classify_number("x1") == (None, None, None, None)


def test_bad_word_gives_one_diagnostic_and_no_grammar_cascade():
    # 'Ex' is reported once; the parser skips it without a grammar error
    assert diags(H + "E1 Ex P1 Re gp P1 sv 1 4 7 E2\n") == [("TEE-E004", 3, 4)]
    assert diags(H + "gp P0 sv 1 4 x E1\n") == [("TEE-E004", 3, 14)]


def test_hints_are_specific():
    hints = {d.message.split()[2] if "token" in d.message else d.message: d.hint
             for d in check(H + "e12 RE E12P1\n").diagnostics}
    assert hints["'e12'"] == "tokens are case-sensitive: write E12"
    assert hints["'RE'"] == "tokens are case-sensitive: write Re"
    assert hints["'E12P1'"] == "separate tokens with whitespace"


def test_parse_reports_only_syntax_but_never_raises():
    res = parse(b"\x00\xff")
    assert res.program is None and [d.code for d in res.diagnostics] == ["TEE-E001"]


def test_lone_cr_inside_a_comment_does_not_end_it():
    assert diags(H + "# a\rb c\r\nE1 # d\r\n") == [("TEE-E002", 3, 4)]
    assert check(H + "# a\r\nE1\r\n").valid


def test_many_comments_scan_in_linear_time():
    import time
    src = H + "# comment\n" * 100_000 + "E1\n"
    t0 = time.perf_counter()
    assert check(src).valid
    assert time.perf_counter() - t0 < 5     # quadratic scanning would take minutes


def test_render_without_hint():
    from teemesh.tee import Diagnostic
    d = Diagnostic("TEE-E004", "unknown token 'x'", 3, 7)
    assert d.render("a.tee") == "a.tee:3:7: error[TEE-E004]: unknown token 'x'"
    assert d.to_dict() == {"code": "TEE-E004", "message": "unknown token 'x'", "line": 3, "col": 7, "hint": None}
    assert d.syntax


def test_a_long_digit_run_in_an_unknown_word_is_reported_at_once():
    # the hint's "tokens run together" pattern used to backtrack exponentially on digit runs
    import time

    t0 = time.perf_counter()
    res = check("%TEE 1.1\n%seed cube\n" + "9" * 400 + "e400\n")
    assert not res.valid and time.perf_counter() - t0 < 1.0

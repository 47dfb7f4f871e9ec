"""Limits against hostile input (SPEC.md section 6): each limit, its code and where it stops."""

import dataclasses

import pytest

from teemesh.tee import Limits, check
from teemesh.tee.limits import DEFAULT_LIMITS, LIMIT_CODES
from teemesh.tee.diagnostics import CODES

H = "%TEE 1.0\n%seed cube\n"


def diags(src, **kw):
    return [(d.code, d.line, d.col) for d in check(src, limits=Limits(**kw)).diagnostics]


def test_every_limit_has_its_code():
    names = [f.name for f in dataclasses.fields(Limits)]
    assert set(LIMIT_CODES) == set(names)
    assert all(CODES[c].cls == "limit" for c in LIMIT_CODES.values())
    assert len(set(LIMIT_CODES.values())) == len(names)


@pytest.mark.parametrize("bad", [0, -1, 1.5, "3", True, None])
def test_limits_validate_their_fields(bad):
    with pytest.raises((TypeError, ValueError)):
        Limits(max_tokens=bad)


def test_file_size_is_checked_before_decoding():
    src = (H + "E1\n").encode() + b"\xff"
    assert diags(src, max_file_bytes=len(src) - 1) == [("TEE-E080", 1, 1)]
    assert [c for c, *_ in diags(src, max_file_bytes=len(src))] == ["TEE-E001"]
    # a str is measured in UTF-8 bytes
    assert diags("%TEE 1.0\n%seed cube\n# é\n", max_file_bytes=24) == [("TEE-E080", 1, 1)]
    assert check("%TEE 1.0\n%seed cube\n# é\n", limits=Limits(max_file_bytes=25)).valid


def test_tokens_limit_counts_directive_words_and_stops():
    src = H + "E1 E2 E3 E4 foo\n"
    assert diags(src, max_tokens=6) == [("TEE-E081", 3, 7)]       # %TEE 1.0 %seed cube E1 E2 | E3
    assert check(H + "E1 E2", limits=Limits(max_tokens=6)).valid
    res = check(src, limits=Limits(max_tokens=6))
    assert res.tokens == 6 and res.program is None and res.remembered is None


def test_extrusions_limit_reported_once():
    assert diags(H + "E1 E2 E3 E4 E5", max_extrusions=2) == [("TEE-E082", 3, 7)]


def test_loop_limit_at_first_excess_id():
    assert diags(H + "gp P0 sv 1 3 5 7 9 E1 gp P0 sv 1 4 7 E2", max_loop_ids=4) == [("TEE-E083", 3, 18)]
    # an oversized loop is not checked further (no E064 for its repeat)
    assert [c for c, *_ in diags(H + "gp P0 sv 1 3 3 7 9 E1", max_loop_ids=4)] == ["TEE-E083"]


def test_diagnostics_cap_keeps_the_first_by_position():
    src = H + "x " * 10 + "\n" + "E1 P5 Re\n"
    d = diags(src, max_diagnostics=3)
    assert d == [("TEE-E004", 3, 1), ("TEE-E004", 3, 3), ("TEE-E004", 3, 5), ("TEE-E085", 3, 7)]
    res = check(src, limits=Limits(max_diagnostics=3))
    assert res.diagnostics[-1].message == "more than 3 diagnostics; 7 not reported"


def test_diagnostics_cap_with_out_of_order_discovery():
    # semantic errors of loops are found after the numbering errors; the cap still keeps the earliest
    src = H + "gp P0 sv 49 65 57 73 E1 P7 Re E2 P9 Re E3 P8 Re\n"
    d = diags(src, max_diagnostics=2)
    assert [c for c, *_ in d] == ["TEE-E066", "TEE-E061", "TEE-E085"]


def test_defaults_are_generous():
    assert DEFAULT_LIMITS.max_loop_ids >= 256 and DEFAULT_LIMITS.max_tokens >= 10 ** 6
    assert DEFAULT_LIMITS.max_output_faces == 10_000_000


def test_huge_hostile_inputs_stay_bounded():
    res = check(H + "x " * 50_000)
    assert len(res.diagnostics) == DEFAULT_LIMITS.max_diagnostics + 1
    assert res.diagnostics[-1].code == "TEE-E085"
    res = check(b"\x00" * 100_000)
    assert res.diagnostics[-1].code == "TEE-E085" and res.diagnostics[0].code == "TEE-E002"

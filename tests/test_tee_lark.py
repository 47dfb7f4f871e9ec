"""grammar/tee.lark is normative: it and the hand-written parser agree on what is syntax."""

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.tee import CODES, SYNTAX_CODES, parse, write
from teemesh.tee.conformance import load_suite
from teemesh.tee.random_programs import random_program
from test_tee_conformance import SECOND_FAULT
from test_tee_fuzz import VOCAB, mutate

lark = pytest.importorskip("lark")

ROOT = Path(__file__).resolve().parents[1]
GRAMMAR = lark.Lark((ROOT / "grammar" / "tee.lark").read_text(encoding="utf-8"), parser="lalr")
CASES = load_suite(ROOT / "conformance" / "tee-1.1")


def lark_accepts(text: str) -> bool:
    try:
        GRAMMAR.parse(text)
    except lark.exceptions.LarkError:
        return False
    return True


def ours_accepts(source) -> bool:
    """No syntax error (limits at their defaults never stop these inputs)."""
    res = parse(source)
    assert not any(d.code in ("TEE-E080", "TEE-E081") for d in res.diagnostics)
    return not any(d.code in SYNTAX_CODES for d in res.diagnostics)


def agree(text: str) -> None:
    assert lark_accepts(text) == ours_accepts(text), repr(text)


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_conformance_cases(case):
    data = case.path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        assert not ours_accepts(data)      # TEE-E001 is a syntax error; lark never sees bytes
        return
    agree(text)
    if case.valid:
        assert lark_accepts(text)
    else:
        code = json.loads(case.expected.read_text())["error"]
        if code != "TEE-E085":             # that case is made of unknown tokens
            # the grammar rejects exactly the cases with a syntax error
            faults = {code, SECOND_FAULT.get(case.name, code)}
            assert lark_accepts(text) == (not any(CODES[c].syntax for c in faults))


@settings(max_examples=200)
@given(st.randoms(use_true_random=False))
def test_random_programs(rng):
    text = write(random_program(rng, p_zoom=0.3))
    assert lark_accepts(text) and ours_accepts(text)


@settings(max_examples=300)
@given(st.randoms(use_true_random=False))
def test_mutations(rng):
    agree(mutate(rng, write(random_program(rng, rng.randint(0, 6), p_zoom=0.3))))


@settings(max_examples=300)
@given(st.lists(st.sampled_from(VOCAB), max_size=40), st.sampled_from(["", "%TEE 1.0\n%seed cube\n",
                                                                     "%TEE 1.0\n", "%seed cube\n"]))
def test_token_soups(words, head):
    agree(head + " ".join(words))


@pytest.mark.parametrize("text", [
    "%TEE 1.0\n%seed cube\ngpP0 sv 1 4 7 E1",           # keywords need a word boundary
    "%TEE 1.0\n%seed cube\nE1P1 Re",
    "%TEE 1.0\n%seed cube\nE1 P1Re",
    "%TEE 1.0\n%seed cube\nE1#c\nE2",
    "%TEE 1.0 #c\n%seed cube#c",
    "%TEE 1.0\n%seed cube\n%codebook sha256:" + "a" * 64 + " 5\n",
    "%TEE 1.0\n%seed cube %codebook\n",
    "%TEE 1.0\n%seed mesh sha256:" + "0" * 64 + " faces 1 2ref 3\n",
    "%TEE 1.0\n%seed mesh sha256:" + "0" * 64 + " faces 1 ref 3\n",
    "%TEE 1.0\n%seed\tmesh sha256:" + "0" * 64 + "\tfaces\t1\tref\t3",
    "%TEE 1.05\n%seed cube\n",
    "%TEE 10.0\n%seed cube\n",
    "\n\n  \t\n%TEE 1.0\n%seed cube\n",
    "%TEE 1.0\r\n%seed cube\r\n",
    "%TEE 1.0\r%seed cube\n",
    "%TEE 1.0\n%seed cube\n# \x7f\n",
    "%TEE 1.0\n%seed cube\n# \u0085 é\n",
    "%TEE 1.0\n%seed cube\n# a\rb\nE1",
    "%TEE 1.0\n%seed cube\n# a\r\nE1\r\n",
    "%TEE 1.0\n%seed cube\n\u00a0E1",
    "%TEE 1.0\n%seed cube\ngp P0 sv 1 4 E1",
    "%TEE 1.0\n%seed cube\nE999999999 E1000000000",
])
def test_edge_cases(text):
    agree(text)

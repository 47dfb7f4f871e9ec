"""Canonical writer (SPEC.md section 3.3): parse(write(p)) == p."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.tee import Header, Program, Seed, check, parse, write
from teemesh.tee.random_programs import random_program

SHA = "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08"


def test_canonical_text_of_the_example():
    src = (f"# hand\n%seed mesh sha256:{SHA}  faces 3 1 ref 2\n")
    src = "%TEE 1.0\n" + src.replace("# hand\n", "") + f"%codebook sha256:{SHA} 20000\n" \
        "E12 P1 Re E12\nE5 P3 Re gp P3 sv 2222 2402\n2562 2742 # loop\n gp P1 sv 10 11 30 E7"
    assert write(parse(src).program) == (
        "%TEE 1.0\n"
        f"%codebook sha256:{SHA} 20000\n"
        f"%seed mesh sha256:{SHA} faces 3 1 ref 2\n"
        "E12 P1 Re\n"
        "E12\n"
        "E5 P3 Re\n"
        "gp P3 sv 2222 2402 2562 2742 gp P1 sv 10 11 30 E7\n")


def test_partial_header_cannot_be_written():
    with pytest.raises(ValueError):
        write(Program(Header(None, Seed("cube")), ()))


@settings(max_examples=300)
@given(st.randoms(use_true_random=False))
def test_round_trip(rng):
    p = random_program(rng, p_zoom=0.3)
    text = write(p)
    res = parse(text)
    assert res.diagnostics == () and res.program == p
    assert write(res.program) == text


def _relayout(rng, text):
    """Same tokens, other whitespace and comments (directives stay one per line)."""
    head, body = [], []
    for line in text.splitlines():
        (head if line.startswith("%") else body).append(line)
    seps = [" ", "\t", "\n", "  \n\t", " # note\n", "\r\n", "\n\n"]
    tokens = " ".join(body).split()
    out = "# generated\n" + "\n".join(h.replace(" ", rng.choice([" ", "\t", "  "])) for h in head) + "\n"
    out += "".join(t + rng.choice(seps) for t in tokens)
    return out


@settings(max_examples=200)
@given(st.randoms(use_true_random=False))
def test_layout_independence(rng):
    p = random_program(rng, p_zoom=0.3)
    q = parse(_relayout(rng, write(p))).program
    assert q == p


def test_positions_do_not_take_part_in_equality():
    a = parse("%TEE 1.0\n%seed cube\nE1 P1 Re\n").program
    b = parse("%TEE 1.0\n\n\n%seed cube\n\n   E1\nP1\nRe").program
    assert a == b and hash(a) == hash(b)
    assert a.steps[0].pos != b.steps[0].pos


def test_writer_output_checks_valid():
    p = check("%TEE 1.0\n%seed pillow\ngp P0 sv 0 9 13 E0 P1 Re\n").program
    assert check(write(p)).valid

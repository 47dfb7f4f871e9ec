"""No input makes the checker raise; every diagnostic has a valid code and position."""

from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.tee import CODES, SYNTAX_CODES, check, parse, write
from teemesh.tee.random_programs import random_program

VOCAB = ["E0", "E12", "E999999999", "E1234567890", "E012", "P0", "P1", "P2", "P3", "Re", "gp", "sv",
         "0", "7", "4224", "4225", "01", "-3", "x", "e1", "RE", "%TEE", "%seed", "cube", "%codebook",
         "sha256:" + "a" * 64, "#", "# c", "\n", "\r\n", "\r", "\t", " ", "\x00", "\ufeff", "é", "1.0",
         "faces", "ref", "mesh", "pillow", "%"]


def assert_well_formed(source, res):
    data = source.encode("utf-8", "surrogatepass") if isinstance(source, str) else source
    lines = data.decode("utf-8", "replace").split("\n")
    for d in res.diagnostics:
        assert d.code in CODES, d
        assert 1 <= d.line <= len(lines), d
        assert 1 <= d.col <= len(lines[d.line - 1]) + 1, (d, lines[d.line - 1])
        assert d.severity == "error" and d.message
        assert d.render("f").startswith(f"f:{d.line}:{d.col}: error[{d.code}]: ")
    assert res.valid == (not res.diagnostics)
    if res.program is not None:
        assert not any(d.code in SYNTAX_CODES for d in res.diagnostics)
        write(res.program)                  # a parsed program can always be written
    else:
        assert res.diagnostics, "no program and no diagnostic"
    # diagnostics are sorted by position
    keys = [(d.line, d.col) for d in res.diagnostics if d.code != "TEE-E085"]
    assert keys == sorted(keys)


@settings(max_examples=300)
@given(st.binary(max_size=300))
def test_random_bytes(data):
    for src in (data, b"%TEE 1.1\n%seed cube\n" + data):
        assert_well_formed(src, check(src))


@settings(max_examples=300)
@given(st.text(max_size=200))
def test_random_text(text):
    for src in (text, "%TEE 1.1\n%seed cube\n" + text):
        assert_well_formed(src, check(src))


@settings(max_examples=300)
@given(st.lists(st.sampled_from(VOCAB), max_size=60), st.booleans())
def test_token_soup(words, header):
    src = ("%TEE 1.1\n%seed cube\n" if header else "") + " ".join(words)
    res = check(src)
    assert_well_formed(src, res)
    assert parse(src).program == res.program


def mutate(rng, text):
    ops = rng.randint(1, 4)
    for _ in range(ops):
        toks = text.split(" ")
        i = rng.randrange(len(toks))
        op = rng.randrange(6)
        if op == 0:
            del toks[i]
        elif op == 1:
            toks.insert(i, rng.choice(VOCAB))
        elif op == 2 and len(toks) > 1:
            j = rng.randrange(len(toks))
            toks[i], toks[j] = toks[j], toks[i]
        elif op == 3:
            toks[i] = toks[i] + rng.choice(VOCAB)
        elif op == 4 and toks[i]:
            k = rng.randrange(len(toks[i]))
            toks[i] = toks[i][:k] + rng.choice("0123456789EPRegsv%# \n") + toks[i][k + 1:]
        else:
            toks[i] = toks[i] * 2
        text = " ".join(toks)
    return text


@settings(max_examples=300)
@given(st.randoms(use_true_random=False))
def test_mutated_programs(rng):
    src = mutate(rng, write(random_program(rng)))
    res = check(src)
    assert_well_formed(src, res)
    assert check(src).diagnostics == res.diagnostics       # deterministic

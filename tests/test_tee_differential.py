"""Differential fuzzing: grammar/tee.lark, the parser and the validator agree on accept or reject.

Programs near the grammar: the valid conformance cases (and the directive lines of every case),
mutated word by word, directive arguments included. For each program the grammar accepts iff
the parser reports no syntax error iff the checker reports no syntax error, and a file the
checker calls valid is one the grammar accepts (SPEC.md 3.1, 3.4).
"""

import random

import pytest

from teemesh.tee import SYNTAX_CODES, check, parse
from test_tee_lark import CASES, lark_accepts

PROGRAMS = 5000
SHA = "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
# words that are almost right where a header or body word is expected
NEAR = ["0", "1", "3", "7", "12", "4224", "999999999", "1234567890", "012", "00", "-2", "+3", "E3", "P3",
        "E0", "P0", "P1", "P2", "E012", "E-1", "Re", "RE", "re", "gp", "GP", "sv", "Sv", "e1", "x", "1.1",
        "1.0", "1.2", "1.01", "01.1", "1", "%TEE", "%tee", "%seed", "%codebook", "%author", "%", "cube",
        "Cube", "pillow", "mesh", "faces", "ref", "face", "sha256:" + SHA, "sha256:" + SHA.upper(),
        "sha256:" + SHA[:-1], SHA, "md5:" + SHA[:32], "#", "#c", "é", "\t"]


def seeds() -> list[str]:
    """Valid check cases whole, and the directive lines of every case with a short body."""
    out = []
    for c in CASES:
        data = c.path.read_bytes()
        if len(data) > 3000:
            continue
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            continue
        if c.valid and c.mode == "check":
            out.append(text)
        header = [line for line in text.splitlines(keepends=True) if line.startswith("%")]
        if header:
            out.append("".join(header) + "E1 P1 Re gp P1 sv 1 3 5 E2\n")
    return sorted(set(out))


def mutate(rng: random.Random, text: str) -> tuple[str, bool]:
    """1 to 3 word edits (mostly 1) of ``text``; also whether one of them was on a directive line."""
    lines = text.split("\n")
    on_directive = False
    for _ in range(rng.choice((1, 1, 1, 2, 3))):
        directive_lines = [i for i, line in enumerate(lines) if line.startswith("%")]
        i = rng.choice(directive_lines) if directive_lines and rng.random() < 0.5 else rng.randrange(len(lines))
        on_directive |= lines[i].startswith("%")
        words = lines[i].split(" ")
        j = rng.randrange(len(words))
        op = rng.randrange(7)
        if op == 0:
            words[j] = rng.choice(NEAR)
        elif op == 1:
            words.insert(j + rng.randrange(2), rng.choice(NEAR))
        elif op == 2 and len(words) > 1:
            del words[j]
        elif op == 3 and len(words) > 1:
            k = rng.randrange(len(words))
            words[j], words[k] = words[k], words[j]
        elif op == 4 and words[j]:
            k = rng.randrange(len(words[j]) + 1)
            words[j] = words[j][:k] + rng.choice("0123456789EP+-.") + words[j][k:]
        elif op == 5 and words[j]:
            k = rng.randrange(len(words[j]))
            words[j] = words[j][:k] + words[j][k + 1:]
        else:
            words.insert(j, words[j])
        lines[i] = " ".join(words)
    return "\n".join(lines), on_directive


def verdicts(text: str, codes: set | None = None) -> tuple[bool, bool, bool, bool]:
    """Grammar accepts, parser accepts, checker reports no syntax error, checker says valid
    (the checker's codes are added to ``codes``)."""
    parsed = parse(text)
    checked = check(text)
    if codes is not None:
        codes.update(d.code for d in checked.diagnostics)
    return (lark_accepts(text), not any(d.code in SYNTAX_CODES for d in parsed.diagnostics),
            not any(d.code in SYNTAX_CODES for d in checked.diagnostics), checked.valid)


def test_seeds_agree():
    texts = seeds()
    results = [verdicts(text) for text in texts]
    assert [t for t, (g, p, c, _) in zip(texts, results) if not g == p == c] == []
    assert len(texts) >= 100 and sum(g for g, *_ in results) >= 60


def test_grammar_parser_and_checker_agree():
    rng = random.Random(20261217)
    texts = [t for t in seeds() if lark_accepts(t)]
    accepted = on_directive = 0
    disagreements = []
    codes: set = set()
    for _ in range(PROGRAMS):
        text, directive = mutate(rng, rng.choice(texts))
        grammar, parser, checker, valid = verdicts(text, codes)
        if not (grammar == parser == checker) or (valid and not grammar):
            disagreements.append((text, grammar, parser, checker, valid))
        accepted += grammar
        on_directive += directive
    assert disagreements == []
    # the programs are near the grammar: many on each side, many with a directive argument mutated
    assert 0.1 * PROGRAMS < accepted < 0.9 * PROGRAMS, accepted
    assert on_directive > 0.5 * PROGRAMS, on_directive
    assert len(codes & SYNTAX_CODES) >= 20 and len(codes - SYNTAX_CODES) >= 5, sorted(codes)


@pytest.mark.parametrize("text", [
    f"%TEE 1.1\n%codebook sha256:{SHA} E3\n%seed cube\nE1\n",
    f"%TEE 1.1\n%seed mesh sha256:{SHA} faces E1 ref 2\nE1\n",
    f"%TEE 1.1\n%seed mesh sha256:{SHA} faces 1 ref P3\nE1\n",
    f"%TEE 1.1\n%seed mesh sha256:{SHA} faces 1 P2 ref 3\nE1\n",
])
def test_prefixed_directive_numbers(text):
    # the reference bug of issue 16: the grammar rejected these, the reference accepted them
    assert verdicts(text)[:3] == (False, False, False)

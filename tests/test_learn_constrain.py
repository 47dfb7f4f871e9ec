"""The constrained-decoding LogitsProcessor (teemesh.learn.constrain): every walk through the
allowed tokens is a valid TEE body, for digit-split, whole-word and BPE-like vocabularies."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.geometry.generic import N_IDS, ids_to_points
from teemesh.geometry.polygon import first_crossings
from teemesh.learn.constrain import ConstraintState, TeeConstraint, TokenPieces, token_pieces
from teemesh.learn.loops import appendable_ids
from teemesh.tee import check

HEADER = "%TEE 1.1\n%seed pillow\n"
DIGIT = [None, None, None, None, " E", " P", " Re", " gp", " sv", " "] + list("0123456789")   # eos = 2
WORD = ([None, None, None] + [f" E{k}" for k in range(40)] + [f" P{n}" for n in range(1, 9)]
        + [f" {i}" for i in range(N_IDS)] + [" Re", " gp", " sv"])
BPE = ([None, None, None, "E", " E", "P", " P", "Re", " Re", " gp", "g", "p", " s", "v", " sv", "sv", " ", "\n", "  ",
        "12", "123", " 4", " 40", "05", "E1", " E3", "hello", " the", "Rep", "E1 E2", "1.5", "é"]
       + list("0123456789"))


def walk(pieces, K, rng, budget, **opts):
    """Random tokens among the allowed ones until EOS: (text, tokens, ended with EOS)."""
    P = TokenPieces(pieces, [2])
    c = TeeConstraint(P, K, max_new_tokens=budget, **opts)
    s = ConstraintState()
    text = ""
    for used in range(budget):
        ids = c.allowed(s, budget - used)
        t = int(rng.choice(ids))
        if t == 2:
            return text, used, True
        text += pieces[t]
        s = c.feed(s, t)
    return text, budget, False


@pytest.mark.parametrize("pieces,K", [(DIGIT, 300), (WORD, 40), (BPE, 1000)], ids=["digit", "word", "bpe"])
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), budget=st.integers(45, 200))
def test_every_walk_is_valid(pieces, K, seed, budget):
    text, used, ended = walk(pieces, K, np.random.default_rng(seed), budget, max_loop_ids=12)
    assert ended and used < budget
    res = check(HEADER + text + "\n", codebook_size=K)
    assert res.valid, (text, res.diagnostics[:2])
    assert res.extrusions >= 1


def test_limits_are_kept():
    rng = np.random.default_rng(3)
    for _ in range(20):
        text, _, ended = walk(DIGIT, 5, rng, 400, max_extrusions=3, max_loop_ids=4, max_selections=1)
        res = check(HEADER + text + "\n", codebook_size=5)
        assert ended and res.valid
        steps = res.program.steps
        assert len(steps) <= 3
        assert all(len(s.selections) <= 1 and all(len(sel.ids) <= 4 for sel in s.selections) for s in steps)


def test_pieces_are_classified():
    P = TokenPieces(BPE, [2])
    usable = {BPE[i] for i, v in enumerate(P.info) if v is not None}
    assert {"hello", " the", "Rep", "E1 E2", "1.5", "é"}.isdisjoint(usable)
    assert {" E", "E1", "05", " 40", "\n", "  ", "g", "p", " sv"} <= usable
    assert P.extendable and not TokenPieces(WORD, [2]).extendable
    assert BPE[int(P.eos[0])] is None


def test_numbers_and_keywords_step_by_step():
    P = TokenPieces(DIGIT, [2])
    c = TeeConstraint(P, 25, max_new_tokens=100)
    s = ConstraintState()
    text = lambda ids: sorted(DIGIT[i] for i in ids if DIGIT[i] is not None)
    assert text(c.allowed(s, 100)) == [" E", " gp"]                      # no EOS before an extrusion
    s = c.feed(s, 4)                                                   # " E"
    assert text(c.allowed(s, 99)) == list("0123456789")
    s = c.feed(s, DIGIT.index("2"))                                    # E2: E20..E24 or done
    assert text(c.allowed(s, 98)) == [" E", " P", " gp"] + list("01234")    # no " ": no bare word after E2
    assert 2 in c.allowed(s, 98)                                       # EOS after E2
    s = c.feed(s, DIGIT.index("4"))                                    # E24
    assert not any(DIGIT[i] and DIGIT[i].isdigit() for i in c.allowed(s, 97))
    s = c.feed(s, 5)                                                   # P: only P1 (one extrusion made)
    assert text(c.allowed(s, 96)) == ["1"]


def test_finishing_mode_steers_to_the_end():
    P = TokenPieces(DIGIT, [2])
    c = TeeConstraint(P, 25, max_new_tokens=100)
    s = c.feed(ConstraintState(), 4)
    s = c.feed(s, DIGIT.index("3"))
    assert c.allowed(s, c.reserve).tolist() == [2]                    # E3 complete: only EOS when finishing
    assert c.allowed(s, 1).tolist() == [2]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), length=st.integers(0, 14))
def test_appendable_ids_agree_with_the_checker(seed, length):
    rng = np.random.default_rng(seed)
    loop: tuple = ()
    for _ in range(length):
        ok = appendable_ids(loop)
        if not ok.size:
            break
        loop = loop + (int(rng.choice(ok)),)
    ok = set(appendable_ids(loop).tolist())
    if len(loop) < 2:
        assert ok == set(range(N_IDS)) - set(loop)
        return
    cand = np.setdiff1d(np.arange(N_IDS), loop)
    ids = np.concatenate([np.tile(loop, (len(cand), 1)), cand[:, None]], axis=1)
    simple = [r is None for r in first_crossings(ids_to_points(ids.ravel()), [len(loop) + 1] * len(cand))]
    assert ok == set(cand[np.asarray(simple)].tolist())


def test_token_pieces_of_the_tee_tokenizers():
    pytest.importorskip("transformers")
    from teemesh.learn.tokenizer import make_tokenizer, word_vocabulary

    tok = make_tokenizer("digit")
    pieces = token_pieces(tok)
    assert [pieces[tok.convert_tokens_to_ids(t)] for t in ("\u2581E", "\u2581", "7")] == [" E", " ", "7"]
    assert pieces[tok.eos_token_id] is None
    word = make_tokenizer("word", words=word_vocabulary(3, 2))
    assert token_pieces(word)[word.convert_tokens_to_ids("\u2581E2")] == " E2"


def test_a_prompt_must_start_a_valid_body():
    torch = pytest.importorskip("torch")
    P = TokenPieces(DIGIT, [2])
    scores = torch.zeros((1, len(DIGIT)))
    good = TeeConstraint(P, 25, max_new_tokens=200)
    out = good(torch.tensor([[1, 4, DIGIT.index("3")]]), scores.clone())     # BOS " E" "3"
    assert torch.isfinite(out[0, 2]) and torch.isfinite(out[0, 5])          # EOS, " P"
    with pytest.raises(ValueError, match="prompt"):
        TeeConstraint(P, 25, max_new_tokens=50)(torch.tensor([[1, 5]]), scores.clone())   # BOS " P"


@pytest.mark.parametrize("pieces,K", [(DIGIT, 300), (BPE, 1000)], ids=["digit", "bpe"])
def test_walks_that_run_into_the_budget(pieces, K):
    reserve = TeeConstraint(TokenPieces(pieces, [2]), K, max_new_tokens=10).reserve
    for seed in range(150):
        rng = np.random.default_rng(seed)
        budget = reserve + int(rng.integers(-5, 12))
        text, used, ended = walk(pieces, K, rng, budget, max_loop_ids=6)
        assert ended and check(HEADER + text + "\n", codebook_size=K).valid, text


@settings(max_examples=40, deadline=None)
@given(vals=st.sets(st.integers(0, 10**7), min_size=1, max_size=30), probe=st.lists(st.text("0123456789", min_size=1,
       max_size=9), min_size=1, max_size=40), small=st.booleans())
def test_number_tests_are_string_prefix_tests(vals, probe, small):
    from teemesh.learn.constrain import _Numbers

    vals = sorted({v % 5000 for v in vals} if small else set(vals) | {10**7})   # table (<= 5 digits) or search
    nums = _Numbers(vals)
    assert (nums.table is not None) == small
    d = np.array([int(p) for p in probe])
    n = np.array([len(p) for p in probe])
    words = [str(v) for v in vals]
    assert nums.prefix(d, n).tolist() == [any(w.startswith(p) for w in words) for p in probe]
    assert nums.complete(d, n).tolist() == [p in words for p in probe]
    assert [nums.has(p) for p in probe] == [p in words for p in probe]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), missing=st.integers(0, N_IDS - 1), below=st.booleans())
def test_id_tables_by_subtraction_match_the_direct_tables(seed, missing, below):
    from teemesh.learn.constrain import _Numbers, _prefix_index

    rng = np.random.default_rng(seed)
    vals = np.setdiff1d(np.arange(N_IDS), rng.choice(N_IDS, size=missing, replace=False))
    if below:
        vals = vals[vals < rng.integers(1, N_IDS + 1)]
    if not vals.size:
        return
    nums = _Numbers(vals)
    idx, valid, offsets = _prefix_index(nums.digits)
    table = np.zeros(offsets[-1], dtype=bool)
    table[idx[vals][valid[vals]]] = True
    member = np.zeros(int(vals[-1]) + 1, dtype=bool)
    member[vals] = True
    assert np.array_equal(nums.table, table) and np.array_equal(nums.member, member)
    words = [str(v) for v in rng.integers(0, N_IDS + 10, 50)] + ["0", "00", "012", "", "1234567890"]
    d = np.array([int(w) if w else 0 for w in words])
    n = np.array([len(w) for w in words])
    assert [nums.has(w) for w in words] == nums.complete(d, n).tolist()


def test_the_batch_mask_allows_each_rows_tokens():
    torch = pytest.importorskip("torch")
    P = TokenPieces(DIGIT, [2])
    c = TeeConstraint(P, 25, max_new_tokens=60, prompt_length=1)
    ref = TeeConstraint(P, 25, max_new_tokens=60)
    rng = np.random.default_rng(0)
    rows = [ConstraintState() for _ in range(5)]
    ids = torch.ones((5, 1), dtype=torch.long)
    for step in range(40):
        out = c(ids, torch.zeros((5, len(DIGIT))))
        picks = []
        for r in range(5):
            allowed = ref.allowed(rows[r], 60 - step)
            assert np.flatnonzero(torch.isfinite(out[r]).numpy()).tolist() == sorted(allowed.tolist())
            picks.append(int(rng.choice(allowed)))
            rows[r] = ref.feed(rows[r], picks[-1])
        ids = torch.cat([ids, torch.tensor(picks)[:, None]], dim=1)

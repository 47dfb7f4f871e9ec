"""The checker's work is linear in the file: Python calls per token stay the same from
10^4 to 10^5 tokens (counted with ``sys.setprofile``, so the test does not depend on the
machine's speed). The time of a 10^5-token check is ``benchmarks/bench_tee_check.py``'s."""

import random
import sys

from teemesh.tee import check, write
from teemesh.tee.random_programs import random_program


def _calls_per_token(n_steps: int) -> tuple[float, int]:
    """``(Python and C function calls per token, tokens)`` of checking a random valid program."""
    text = write(random_program(random.Random(1), n_steps, p_select=0.3, p_remember=0.3)).encode()
    assert check(text).valid                 # warm-up: imports numpy/scipy for the loop checks
    calls = 0

    def count(frame, event, arg):
        nonlocal calls
        if event in ("call", "c_call"):
            calls += 1

    sys.setprofile(count)
    try:
        res = check(text)
    finally:
        sys.setprofile(None)
    assert res.valid
    return calls / res.tokens, res.tokens


def test_check_is_linear_to_1e5_tokens():
    small, tokens_small = _calls_per_token(1_300)
    large, tokens_large = _calls_per_token(13_000)
    assert tokens_small >= 9_000 and tokens_large >= 100_000
    # a quadratic step would multiply the calls per token by about 10 at 10x the tokens
    assert large <= 1.2 * small, (small, large)

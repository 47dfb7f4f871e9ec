"""Checking a 10^5-token file without building must take well under a second (printed, not asserted)."""

import gc
import random
import time

from teemesh.tee import check, write
from teemesh.tee.random_programs import random_program


def test_check_1e5_tokens(capsys):
    text = write(random_program(random.Random(1), 13_000, p_select=0.3, p_remember=0.3)).encode()
    res = check(text)                        # warm-up: imports numpy/scipy for the loop checks
    assert res.valid and res.tokens >= 100_000
    times = []
    gc.collect()
    gc.freeze()          # time the checker, not the garbage collector scanning the test session's heap
    try:
        for _ in range(3):
            t0 = time.perf_counter()
            res = check(text)
            times.append(time.perf_counter() - t0)
    finally:
        gc.unfreeze()
    assert res.valid
    with capsys.disabled():
        print(f"\n[tee speed] check of {res.tokens} tokens ({len(text)} bytes, {res.extrusions} extrusions): "
              f"best {min(times):.3f} s, worst {max(times):.3f} s")

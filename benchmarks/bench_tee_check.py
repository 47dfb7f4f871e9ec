"""Time of ``teemesh.tee.check`` (syntax and static semantics, no build) on a random valid
program of 10^5 tokens; the target is well under a second.

    python benchmarks/bench_tee_check.py [--quick] [--repeats N]

The program is :func:`teemesh.tee.random_programs.random_program` with 13,000 steps
(a third with selections, a third remembered); ``--quick`` checks 10^4 tokens. The
garbage collector is frozen while timing, so that the time is the checker's. Prints
the best and worst of the repeats and, last, one ``RESULT key=value ...`` line.
"""

from __future__ import annotations

import argparse
import gc
import os
import random
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))

from teemesh.tee import check, write  # noqa: E402
from teemesh.tee.random_programs import random_program  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="10^4 tokens instead of 10^5")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    text = write(random_program(random.Random(1), 1_300 if args.quick else 13_000,
                                p_select=0.3, p_remember=0.3)).encode()
    res = check(text)                        # warm-up: imports numpy/scipy for the loop checks
    assert res.valid
    times = []
    gc.collect()
    gc.freeze()
    try:
        for _ in range(max(1, args.repeats)):
            t0 = time.perf_counter()
            res = check(text)
            times.append(time.perf_counter() - t0)
    finally:
        gc.unfreeze()
    print(f"check of {res.tokens} tokens ({len(text)} bytes, {res.extrusions} extrusions): "
          f"best {min(times):.3f} s, worst {max(times):.3f} s")
    result = {"tokens": res.tokens, "best_s": f"{min(times):.3f}", "worst_s": f"{max(times):.3f}",
              "tokens_per_s": f"{res.tokens / min(times):.0f}", "under_1s": min(times) < 1.0}
    print("RESULT " + " ".join(f"{k}={v}" for k, v in result.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())

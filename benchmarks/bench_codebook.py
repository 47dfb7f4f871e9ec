"""Dataset decomposition throughput (1 worker against N), codebook build time and
one reconstruction study, on a generated hands dataset.

The same dataset is decomposed once per worker count into a fresh copy (the
outputs are compared byte for byte: the parallel map must not change them);
then ``build_codebook`` at ``--k`` and the study at a few K, including all
training records (whose training error must be zero).

    python benchmarks/bench_codebook.py --quick            # 6 hands, 1 and 2 workers
    python benchmarks/bench_codebook.py --n 40 --workers 1,2,4

The last line is ``RESULT key=value ...``. Timings depend on what else runs on
the machine; say how loaded it was when you quote them.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))
os.environ.setdefault("TEEMESH_PROGRESS", "0")

from teemesh.codebook import build_codebook, decompose_dataset  # noqa: E402
from teemesh.codebook.study import reconstruction_study  # noqa: E402
from teemesh.datasets import generate_dataset  # noqa: E402


def _files(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="6 meshes, 1 and 2 workers")
    ap.add_argument("--n", type=int, default=40, help="hands in the dataset")
    ap.add_argument("--workers", default="1,2", help="worker counts, comma-separated")
    ap.add_argument("--k", type=int, default=100, help="codebook size for the build timing")
    args = ap.parse_args(argv)
    n = 6 if args.quick else args.n
    workers = [int(w) for w in args.workers.split(",")]
    root = Path(tempfile.mkdtemp(prefix="bench_codebook."))
    try:
        base = root / "hands"
        generate_dataset("hands", n, 0, base)
        rates, first = {}, None
        for w in workers:
            d = root / f"w{w}"
            shutil.copytree(base, d)
            t = time.perf_counter()
            summary = decompose_dataset(d, workers=w)
            rates[w] = n / (time.perf_counter() - t)
            print(f"workers={w}: {summary['ok']}/{n} decomposed, {rates[w]:.2f} meshes/s "
                  f"(load average {os.getloadavg()[0]:.1f})")
            files = _files(d / "decomposed")
            if first is None:
                first = files
            elif files != first:
                print(f"workers={w}: the decomposed files DIFFER from workers={workers[0]}")
                return 1
        data = root / f"w{workers[0]}"
        t = time.perf_counter()
        res = build_codebook(data, args.k, root / "cb.npz")
        build_s = time.perf_counter() - t
        print(f"codebook K={args.k}: {res.meta['size']} records from {res.meta['records']} in {build_s:.1f} s")
        ks = [max(1, args.k // 4), args.k, "all"]
        t = time.perf_counter()
        study = reconstruction_study(data, ks, samples=2000)
        study_s = time.perf_counter() - t
        for r in study.summary:
            ch = "-" if r["chamfer_mean"] is None else f"{r['chamfer_mean']:.3g}"
            print(f"  K={r['codebook_size']:>5} {r['split']:>5}: built {r['built']}/{r['meshes']}, exact "
                  f"{r['connectivity_exact_rate'] if r['meshes'] else '-'}, chamfer {ch}")
        train_all = [r for r in study.summary if r["split"] == "train"][-1]
        zero = train_all["failures"] == 0 and (train_all["chamfer_max"] or 0.0) <= 1e-12
        w0, wl = workers[0], workers[-1]
        print(f"RESULT meshes={n} " + " ".join(f"mps_w{w}={rates[w]:.3f}" for w in workers)
              + f" speedup_w{wl}={rates[wl] / rates[w0]:.2f} build_s={build_s:.2f} study_s={study_s:.2f} "
              f"all_k_zero_error={int(zero)}")
        return 0 if zero else 1
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

"""``teemesh demo``: the whole mission end to end into one folder (see :mod:`teemesh.demo`).

    teemesh demo [--quick] [--out DIR] [--force] [--seed S]

Exit status: 0 every stage ran, 1 a stage failed (``DIR/report.json`` says
which and why), 2 bad usage or an output folder that may not be replaced.
"""

from __future__ import annotations

import sys

from ..entry import count, positive

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="dataset -> decomposition -> codebook -> model -> samples -> report",
                              description="Generate a small hand dataset, decompose it, build a clustered "
                                          "codebook, train the small model, sample and build shapes, complete a "
                                          "feature, and write report.md, report.json and pictures.")
    p.add_argument("--quick", action="store_true", help="the one- or two-minute version")
    p.add_argument("--out", default="teemesh-demo", metavar="DIR", help="output folder (default %(default)s)")
    p.add_argument("--force", action="store_true", help="replace an existing demo folder")
    p.add_argument("--seed", type=count, default=0, help="seed of every random choice (default %(default)s)")
    p.add_argument("--workers", type=positive, default=2, help="processes for the decomposition (default %(default)s)")
    p.set_defaults(func=_cmd_demo)


def _cmd_demo(args) -> int:
    from ..demo import DemoConfig, DemoError, run_demo

    if args.workers < 1:
        print("teemesh demo: error: --workers must be at least 1", file=sys.stderr)
        return 2
    settings = dict(out=args.out, seed=args.seed, workers=args.workers)
    cfg = DemoConfig.quick_preset(**settings) if args.quick else DemoConfig(**settings)
    from tqdm.auto import tqdm

    try:                                # stage lines printed above the progress bars
        report = run_demo(cfg, force=args.force, log=lambda line: tqdm.write(line, file=sys.stderr))
    except DemoError as e:
        print(str(e), file=sys.stderr)
        if e.stage is None:             # the output folder may not be used
            return 2
        print(f"teemesh demo: stage {e.stage!r} failed; partial report in {args.out}/report.json", file=sys.stderr)
        return 1
    t = sum(report["timings"].values())
    print(f"teemesh demo: done in {t:.0f} s -> {args.out}/report.md, report.json, "
          + ", ".join(report["pictures"]))
    return 0

"""``teemesh study``: studies run on a decomposed dataset.

    teemesh study reconstruction DATA --k 100,500,1000,all [--split test] [--out DIR]
                                 [--seed S] [--samples N] [--max-meshes N] [--force]
                                 [--encoding closed-loop|nearest] [--candidates M] [--json]

Rebuilds training and held-out meshes with a clustered codebook per K and
writes ``DIR/reconstruction.csv`` (per K and split), ``reconstruction_meshes.csv``
(per mesh), ``reconstruction.png`` and ``strip.png`` (default ``DIR``:
``DATA/study``). Exit 0 written, 2 unusable input, bad usage, or existing
outputs without ``--force``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..entry import count, positive
from ._common import encoding_options, no_action

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("study", help="studies on a decomposed dataset (reconstruction against K)")
    p.set_defaults(func=lambda args: no_action(p))
    sub = p.add_subparsers(dest="study_command", metavar="STUDY")
    r = sub.add_parser("reconstruction", help="rebuild meshes with clustered codebooks of each size K",
                       description="Cluster the training records for each K, rebuild training and held-out "
                                   "meshes on their own seed meshes, and report Chamfer and Hausdorff distances "
                                   "(over the bounding-box diagonal), exact connectivity and build failures.")
    r.add_argument("data", metavar="DATA", help="a decomposed dataset folder")
    r.add_argument("--k", required=True, metavar="K,K,...",
                   help="codebook sizes, comma-separated; 'all' = every training record")
    r.add_argument("--split", default="test", choices=("train", "val", "test"),
                   help="held-out split studied beside train (default %(default)s)")
    r.add_argument("--out", metavar="DIR", help="output folder (default DATA/study)")
    r.add_argument("--seed", type=count, default=0, metavar="S", help="K-means and sampling seed")
    r.add_argument("--samples", type=positive, default=10_000, metavar="N",
                   help="points per surface (default %(default)s)")
    r.add_argument("--max-meshes", type=positive, metavar="N", help="study at most N meshes per split")
    r.add_argument("--force", action="store_true", help="overwrite existing outputs")
    encoding_options(r)
    r.add_argument("--json", action="store_true", help="print the summary rows as JSON")
    r.set_defaults(func=_cmd_reconstruction)


def _cmd_reconstruction(args) -> int:
    from ..codebook.study import parse_ks, reconstruction_study
    from ..errors import TeemeshError

    try:
        ks = parse_ks(args.k)
    except ValueError as e:
        print(f"teemesh study reconstruction: error: --k: {e}", file=sys.stderr)
        return 2
    if args.samples < 1 or (args.max_meshes is not None and args.max_meshes < 1):
        print("teemesh study reconstruction: error: --samples and --max-meshes must be positive", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path(args.data) / "study"
    try:
        res = reconstruction_study(args.data, ks, split=args.split, out=out, seed=args.seed, samples=args.samples,
                                   max_meshes=args.max_meshes, force=args.force, encoding=args.encoding,
                                   candidates=args.candidates)
    except TeemeshError as e:
        print(str(e), file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"summary": res.summary, "files": [str(f) for f in res.files]}, sort_keys=True))
        return 0
    print(f"{'K':>7} {'split':>5} {'meshes':>6} {'failed':>6} {'exact':>6} {'chamfer':>10} {'hausdorff':>10}")
    for r in res.summary:
        ch = "-" if r["chamfer_mean"] is None else f"{r['chamfer_mean']:.3g}"
        hd = "-" if r["hausdorff_mean"] is None else f"{r['hausdorff_mean']:.3g}"
        ex = "-" if r["connectivity_exact_rate"] is None else f"{r['connectivity_exact_rate']:.2f}"
        print(f"{r['codebook_size']:>7} {r['split']:>5} {r['meshes']:>6} {r['failures']:>6} {ex:>6} {ch:>10} {hd:>10}")
    print("-> " + ", ".join(str(f) for f in res.files))
    return 0

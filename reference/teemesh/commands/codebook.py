"""``teemesh codebook``: decompose a dataset in parallel, cluster its extrusions into a codebook.

    teemesh codebook decompose DATA [--workers N | --dask ADDRESS] [--orders N] [--seed S] [--json]
    teemesh codebook build DATA --k K -o CB.npz [--seed S] [--force] [--encoding closed-loop|nearest]
                           [--candidates M] [--workers N] [--json]

``decompose`` fills ``DATA/decomposed/`` (resumable: done meshes are
skipped); exit 0 every mesh decomposed, 1 some could not be (their status
files say why), 2 unreadable input or bad usage. ``build`` writes ``CB.npz``
and ``CB.programs/``; exit 0, or 2 for unusable input or an existing output
without ``--force``.
"""

from __future__ import annotations

import json

from ..entry import MAX_ORDERS, at_most, count, integer, positive
from ._common import encoding_options, fail, no_action

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("codebook", help="decompose a dataset and cluster its extrusions into a codebook",
                              description="Decompose every mesh of a dataset folder (manifest.json) in parallel, "
                                          "then cluster the extrusions into a codebook of K records and rewrite "
                                          "the programs with it.")
    p.set_defaults(func=lambda args: no_action(p))
    sub = p.add_subparsers(dest="codebook_command", metavar="ACTION")

    d = sub.add_parser("decompose", help="DATA -> DATA/decomposed/ (programs, records, seed meshes, status)")
    d.add_argument("data", metavar="DATA", help="dataset folder with manifest.json")
    d.add_argument("--workers", type=integer, default=1, metavar="N", help="processes (default %(default)s)")
    d.add_argument("--dask", metavar="ADDRESS",
                   help="run on a Dask distributed scheduler instead (e.g. tcp://host:8786; needs dask[distributed])")
    d.add_argument("--orders", type=at_most(MAX_ORDERS), default=1, metavar="N",
                   help="extrusion orders per mesh (<name>.order<k>.tee; default %(default)s)")
    d.add_argument("--seed", type=count, default=0, metavar="S", help="seed of the random orders")
    d.add_argument("--collapse-order", choices=("area", "faces"), default="area",
                   help="collapse the leaf with the smallest base area (default) or the fewest faces first")
    d.add_argument("--root-face", type=_root_face, metavar="F|family",
                   help="a face no collapse removes, the same id in every mesh; 'family': the generated "
                        "family's own (a hand's wrist end)")
    d.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    d.set_defaults(func=_cmd_decompose)

    b = sub.add_parser("build", help="cluster the extrusions into K records: CB.npz and CB.programs/")
    b.add_argument("data", metavar="DATA", help="a decomposed dataset folder")
    b.add_argument("--k", type=positive, required=True, metavar="K", help="number of clusters (codebook records)")
    b.add_argument("-o", "--output", required=True, metavar="CB.npz")
    b.add_argument("--seed", type=count, default=0, metavar="S", help="K-means seed")
    b.add_argument("--force", action="store_true", help="overwrite CB.npz and CB.programs/")
    encoding_options(b)
    b.add_argument("--workers", type=positive, default=1, metavar="N",
                   help="processes rewriting the programs (default %(default)s; the output does not depend on it)")
    b.add_argument("--json", action="store_true", help="print the codebook's meta as one JSON object")
    b.set_defaults(func=_cmd_build)


def _root_face(text: str):
    """``--root-face``: a face id, or ``family``."""
    return text if text == "family" else count(text)


def _family_root_face(data) -> int:
    """The root face of the generated family of the dataset ``data`` (:attr:`Family.root_face`)."""
    from ..codebook import read_manifest
    from ..datasets import FAMILIES
    from ..errors import TeemeshError

    family = read_manifest(data).get("family")
    root = FAMILIES[family].root_face if family in FAMILIES else None
    if root is None:
        raise TeemeshError(f"{data}: the family {family!r} has no root face", hint="give --root-face F, a face id")
    return root


def _cmd_decompose(args) -> int:
    from ..codebook import decompose_dataset
    from ..errors import TeemeshError

    if args.workers < 1 or args.orders < 1:
        return fail("error: --workers and --orders must be positive")
    client = None
    try:
        root = _family_root_face(args.data) if args.root_face == "family" else args.root_face
        executor = None
        if args.dask:
            try:
                from distributed import Client
            except ImportError:
                return fail("error: --dask needs dask[distributed]\n  hint: pip install 'teemesh[dask]'")
            try:
                client = Client(args.dask, timeout="20s")
            except (OSError, TimeoutError) as e:
                return fail(f"error: cannot reach the Dask scheduler {args.dask}: {e}")
            executor = client.get_executor()
        summary = decompose_dataset(args.data, executor=executor, workers=args.workers, orders=args.orders,
                                    seed=args.seed, collapse_order=args.collapse_order, root_face=root)
    except TeemeshError as e:
        return fail(e)
    finally:
        if client is not None:
            client.close()
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        rate = summary["meshes_per_second"]
        print(f"{args.data}: {summary['ok']} of {summary['meshes']} meshes decomposed ({summary['decomposed']} now"
              + (f", {rate:.2f} meshes/s" if rate else "") + f", {summary['skipped']} already done)")
        for f in summary["failures"][:10]:
            print(f"  {f['name']}: {f['error']}")
        if summary["failed"] > 10:
            print(f"  ... and {summary['failed'] - 10} more (see DATA/decomposed/<name>.json)")
    return 1 if summary["failed"] else 0


def _cmd_build(args) -> int:
    from ..codebook import build_codebook
    from ..errors import TeemeshError

    try:
        res = build_codebook(args.data, args.k, args.output, seed=args.seed, force=args.force,
                             encoding=args.encoding, candidates=args.candidates, workers=args.workers)
    except TeemeshError as e:
        return fail(e)
    meta = {k: v for k, v in res.meta.items() if k != "sources"}
    if args.json:
        print(json.dumps({**meta, "path": str(res.path), "programs": str(res.programs)}, sort_keys=True))
    else:
        n = sum(len(e["files"]) for e in res.index["programs"])
        print(f"{args.output}: {meta['size']} records ({meta['method']}, K={meta['k']}, from {meta['records']} "
              f"training records), {meta['checksum']}; {n} programs rewritten -> {res.programs}")
    return 0

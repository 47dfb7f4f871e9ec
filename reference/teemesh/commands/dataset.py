"""``teemesh dataset``: generate a parametric FEQ dataset, or take in a folder of user meshes.

    teemesh dataset FAMILY --n 500 --seed 0 --out data/hands/ [--levels L] [--val N] [--test N] [--force] [--json]
    teemesh dataset --from DIR --out OUT [--seed S] [--levels L] [--force] [--json]

Exit status: 0 the dataset was written; 1 (``--from``) no mesh of DIR is FEQ;
2 bad usage, an unknown family, an unreadable DIR, or an existing non-empty
``--out`` without ``--force``.
"""

from __future__ import annotations

import json
import sys

from ..entry import MAX_LEVELS, count, int_range, integer
from ._common import usage

__all__ = ["register"]


def register(subparsers) -> None:
    from ..datasets.families import FAMILIES

    p = subparsers.add_parser(
        "dataset", help="generate an FEQ dataset (OBJ files + manifest.json), or take in a folder of meshes",
        description="Generate a parametric FEQ family (" + ", ".join(sorted(FAMILIES)) + ") or, with --from, "
                    "keep the FEQ meshes of a folder and report why the others were rejected.")
    p.add_argument("family", nargs="?", metavar="FAMILY", help="one of: " + ", ".join(sorted(FAMILIES)))
    p.add_argument("--from", dest="source", metavar="DIR", help="take the meshes of this folder instead")
    p.add_argument("--out", required=True, metavar="OUT", help="output folder (created; must be empty)")
    p.add_argument("--n", type=integer, default=500, help="number of meshes to generate (default 500)")
    p.add_argument("--seed", type=count, default=0, help="seed of the parameters and the splits (default 0)")
    p.add_argument("--levels", type=int_range(0, MAX_LEVELS), default=0,
                   help=f"Catmull-Clark levels (x4 faces each; default 0, at most {MAX_LEVELS})")
    p.add_argument("--val", type=count, help="meshes held out for validation (default 10%% of --n)")
    p.add_argument("--test", type=count, help="meshes held out for test (default 10%% of --n)")
    p.add_argument("--force", action="store_true", help="write into an existing non-empty folder")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of text")
    p.set_defaults(func=_cmd_dataset)


def _cmd_dataset(args) -> int:
    from ..datasets import DatasetError, generate_dataset, intake_folder
    from ..datasets.families import FAMILIES
    from ..errors import TeemeshError

    if (args.family is None) == (args.source is None):
        return usage("dataset", "give either FAMILY or --from DIR\n  hint: teemesh dataset hands --n 500 --out data/hands/")
    if args.family is not None and args.family not in FAMILIES:
        return usage("dataset", f"unknown family {args.family!r}\n  hint: choose one of {', '.join(sorted(FAMILIES))}")
    if args.source is not None and (args.val is not None or args.test is not None):
        return usage("dataset", "--val and --test apply to a generated family\n  hint: drop them with --from")
    try:
        if args.source is not None:
            manifest = intake_folder(args.source, args.out, seed=args.seed, levels=args.levels, force=args.force)
        else:
            manifest = generate_dataset(args.family, args.n, args.seed, args.out, levels=args.levels,
                                        force=args.force, val=args.val, test=args.test)
    except (DatasetError, TeemeshError) as e:
        print(str(e), file=sys.stderr)
        return 2
    counts = {s: sum(m["split"] == s for m in manifest["meshes"]) for s in ("train", "val", "test")}
    faces = [m["faces"] for m in manifest["meshes"]]
    rejected = manifest.get("rejected", [])
    if args.json:
        print(json.dumps({"out": str(args.out), "family": manifest["family"], "n": manifest["n"],
                          "splits": counts, "faces_min": min(faces, default=None),
                          "faces_max": max(faces, default=None), "sha256": manifest["sha256"],
                          "rejected": rejected}, sort_keys=True))
    else:
        for r in rejected:
            print(f"rejected {r['file']}: {r['reason']}", file=sys.stderr)
        if faces:
            print(f"{manifest['n']} {manifest['family']} meshes -> {args.out} (train {counts['train']}, "
                  f"val {counts['val']}, test {counts['test']}; {min(faces)}-{max(faces)} faces"
                  + (f"; {len(rejected)} rejected" if rejected else "") + ")")
        else:
            print(f"no FEQ mesh in {args.source} ({len(rejected)} rejected)", file=sys.stderr)
    return 0 if manifest["n"] else 1

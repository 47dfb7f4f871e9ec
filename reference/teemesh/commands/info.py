"""``teemesh info``: a mesh's statistics and its FEQ verdict.

    teemesh info MESH [--json]

Exit status: 0 the mesh is FEQ, 1 it is not, 2 unreadable input or bad usage.
"""

from __future__ import annotations

import json
import sys

from ..errors import TeemeshError

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("info", help="mesh statistics and FEQ verdict")
    p.add_argument("mesh", metavar="MESH", help="mesh file (.obj, .off, .ply)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_info)


def _cmd_info(args) -> int:
    from ..mesh.feq import check_feq
    from ..mesh.io import read_mesh

    try:
        V, F = read_mesh(args.mesh)
    except TeemeshError as e:
        if args.json:
            print(json.dumps({"path": args.mesh, "error": str(e)}))
        else:
            print(str(e), file=sys.stderr)
        return 2
    report = check_feq(V, F)
    info = {"path": args.mesh, **report.to_dict()}
    if args.json:
        print(json.dumps(info, sort_keys=True))
    else:
        print(f"{args.mesh}: {info['vertices']} vertices, {info['edges']} edges, {info['faces']} faces")
        if info["loops"] is not None:
            print(f"face loops: {info['loops']} (longest {info['longest_loop']} faces), "
                  f"Euler characteristic {info['euler_characteristic']}")
        if report.feq:
            print("FEQ: yes")
        else:
            v = report.violation
            print(f"FEQ: no, {v.kind}: {v.message}")
    return 0 if report.feq else 1

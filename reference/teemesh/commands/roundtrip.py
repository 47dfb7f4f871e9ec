"""``teemesh roundtrip``: decompose an FEQ mesh, rebuild it from its programs, and compare.

    teemesh roundtrip MESH [--orders N] [--seed S] [--collapse-order area|faces] [--json]

Reports whether every order rebuilds the connectivity exactly and the largest
and mean vertex error (over the bounding-box diagonal). Exit status: 0 exact,
1 a mesh that is not FEQ, cannot be decomposed, or does not come back exactly,
2 unreadable input or bad usage.
"""

from __future__ import annotations

import json

from ..entry import MAX_ORDERS, at_most, count
from ..errors import TeemeshError
from ._common import read_feq, usage

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("roundtrip", help="decompose, rebuild and compare")
    p.add_argument("mesh", metavar="MESH")
    p.add_argument("--orders", type=at_most(MAX_ORDERS), default=1,
                   help=f"random topological orders to check (at most {MAX_ORDERS})")
    p.add_argument("--seed", type=count, default=0)
    p.add_argument("--collapse-order", choices=("area", "faces"), default="area",
                   help="collapse the leaf with the smallest base area (default) or the fewest faces first")
    p.add_argument("--root-face", type=count, metavar="F",
                   help="a face never collapsed: the program starts on the pillow that holds it")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_roundtrip)


def _cmd_roundtrip(args) -> int:
    import numpy as np

    from ..decomposition import DecompositionError, compare_meshes, decompose
    from ..mesh.scale import check_scale
    from ..tee.writer import count_tokens, write

    mesh, status = read_feq(args.mesh)
    if mesh is None:
        if args.json and status == 1:
            print(json.dumps({"path": args.mesh, "connectivity_exact": False, "max_error": None, "mean_error": None,
                              "faces": None, "extrusions": None, "tokens": None, "orders": 0,
                              "error": "not an FEQ mesh"}))
        return status
    if args.root_face is not None and args.root_face >= mesh.n_faces:
        return usage("roundtrip", f"--root-face {args.root_face}: {args.mesh} has faces 0 to {mesh.n_faces - 1}")
    result = {"path": args.mesh, "faces": mesh.n_faces, "error": None}
    try:
        check_scale(mesh.V, what=args.mesh)
        dec = decompose(mesh, seed=args.seed, orders=args.orders, collapse_order=args.collapse_order,
                        root_face=args.root_face)
        programs = dec.programs
        exact, worst, means = True, 0.0, []
        diag = float(np.linalg.norm(mesh.V.max(axis=0) - mesh.V.min(axis=0))) or 1.0
        for v in dec.variants:
            if v.program is None:
                raise TeemeshError("an order could not be encoded")
            built = v.build().mesh                  # with its own codebook and seed where they are not shared
            vmap = v.vertex_map
            cmp = compare_meshes(mesh, built, vmap)
            exact &= cmp["same_connectivity"] and cmp["max_error"] <= 1e-6
            worst = max(worst, cmp["max_error"])
            if cmp["same_connectivity"]:
                means.append(float(np.linalg.norm(built.V[vmap] - mesh.V, axis=1).mean()) / diag)
        result.update(connectivity_exact=bool(exact), max_error=worst,
                      mean_error=float(np.mean(means)) if means else None, extrusions=len(dec.codebook),
                      tokens=count_tokens(write(programs[0])), orders=len(programs))
    except (DecompositionError, TeemeshError) as e:
        exact = False
        result.update(connectivity_exact=False, max_error=None, mean_error=None, extrusions=None, tokens=None,
                      orders=0, error=str(e))
    if args.json:
        print(json.dumps(result, sort_keys=True))
    elif result["error"]:
        print(f"{args.mesh}: cannot be decomposed: {result['error']}")
    else:
        print(f"{args.mesh}: {result['faces']} faces, {result['extrusions']} extrusions, {result['tokens']} tokens, "
              f"{result['orders']} order(s): connectivity {'exact' if exact else 'DIFFERS'}, "
              f"max error {result['max_error']:.3g}, mean error {result['mean_error']:.3g} (of the bbox diagonal)")
    return 0 if exact else 1

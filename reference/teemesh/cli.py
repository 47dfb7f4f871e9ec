"""The ``teemesh`` command line.

Exit status: 0 success (for ``info``: the mesh is FEQ), 1 a readable input
that fails the check, 2 unreadable input or bad usage. No input produces a
Python traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import TeemeshError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse that exits with status 2 and a one-line hint on bad usage."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _cmd_info(args) -> int:
    from .mesh.feq import check_feq
    from .mesh.io import read_mesh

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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="teemesh", description="Text Encoded Extrusions: FEQ quad meshes as extrusion programs.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    p = sub.add_parser("info", help="mesh statistics and FEQ verdict")
    p.add_argument("mesh", metavar="MESH", help="mesh file (.obj, .off, .ply)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.func(args)
    except TeemeshError as e:
        print(str(e), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (MemoryError, RecursionError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""The reference implementation's side of the conformance protocol (SPEC.md 8.3).

::

    python -m teemesh.tee.conformance_impl check FILE [--codebook-size K]
                                                 [--max-file-bytes N] ... [--max-diagnostics N]

prints one JSON object on standard output::

    {"valid": bool, "codes": ["TEE-E0..", ...], "extrusions": int,
     "remembered": [int, ...] or null, "diagnostics": [{code, message, line, col, hint}, ...]}

and exits 0 if the file is valid, 1 if it is invalid, 2 on bad usage or an
unreadable file. (A ``build FILE --codebook CB --out OBJ`` mode is reserved
for geometric cases.)
"""

from __future__ import annotations

import argparse
import json
import sys

from .checker import _Parser, _positive, add_limit_options, check, limits_from_args, read_source
from .limits import DEFAULT_LIMITS, Limits

__all__ = ["protocol_result", "main"]


def protocol_result(data: bytes, *, limits: Limits = DEFAULT_LIMITS, codebook_size: int | None = None) -> dict:
    """The protocol's JSON object for one file's bytes."""
    res = check(data, limits=limits, codebook_size=codebook_size)
    return {"valid": res.valid, "codes": [d.code for d in res.diagnostics],
            "extrusions": res.extrusions,
            "remembered": list(res.remembered) if res.remembered is not None else None,
            "diagnostics": [d.to_dict() for d in res.diagnostics]}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="conformance_impl", description="TEE conformance protocol, reference implementation.")
    sub = parser.add_subparsers(dest="mode", metavar="MODE", parser_class=_Parser)
    sub.required = True
    p = sub.add_parser("check", help="check one file; print the protocol's JSON object")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--codebook-size", type=_positive, metavar="K")
    add_limit_options(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the protocol command; returns 0 valid, 1 invalid, 2 usage or I/O error."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    limits = limits_from_args(args)
    try:
        data = read_source(args.file, limits)
    except OSError as exc:
        print(f"conformance_impl: {args.file}: cannot read: {exc.strerror or exc}", file=sys.stderr)
        return 2
    out = protocol_result(data, limits=limits, codebook_size=args.codebook_size)
    print(json.dumps(out, sort_keys=True))
    return 0 if out["valid"] else 1


if __name__ == "__main__":
    sys.exit(main())

"""The reference implementation's side of the conformance protocol (SPEC.md 8.3).

::

    python -m teemesh.tee.conformance_impl check FILE [--codebook-size K]
                                                 [--max-file-bytes N] ... [--max-diagnostics N]
    python -m teemesh.tee.conformance_impl build FILE --codebook CB [--seed MESH] --out OBJ
                                                 [--max-file-bytes N] ... [--max-diagnostics N]

``check`` prints one JSON object on standard output::

    {"valid": bool, "codes": ["TEE-E0..", ...], "extrusions": int,
     "remembered": [int, ...] or null, "diagnostics": [{code, message, line, col, hint}, ...]}

and exits 0 if the file is valid, 1 if it is invalid, 2 on bad usage or an
unreadable file. ``build`` checks the file with the codebook's size and
checksum, builds it (:func:`teemesh.tee.checking.build_checked`: the
executor, then the FEQ check) and writes the mesh to ``OBJ``; it prints the
same object (with ``"built": {"vertices", "faces", "feq"}`` or ``null``,
and the build diagnostic among ``codes``) and exits 0 when the OBJ was
written, 1 when the file is invalid or cannot be built (nothing written), 2
on bad usage or an unreadable file, codebook (``TEE-E093``) or seed mesh.
"""

from __future__ import annotations

import argparse
import json
import sys

from ..entry import ArgumentParser, positive, run_command
from .checking import InputError, LoadedCodebook, build_checked, check, load_codebook, load_seed_mesh, read_source
from .check_cli import add_limit_options, limits_from_args
from .limits import DEFAULT_LIMITS, Limits

__all__ = ["protocol_result", "protocol_build", "main"]


def protocol_result(data: bytes, *, limits: Limits = DEFAULT_LIMITS, codebook_size: int | None = None,
                    codebook_sha256: str | None = None) -> dict:
    """The protocol's JSON object for one file's bytes."""
    res = check(data, limits=limits, codebook_size=codebook_size, codebook_sha256=codebook_sha256)
    return {"valid": res.valid, "codes": [d.code for d in res.diagnostics],
            "extrusions": res.extrusions,
            "remembered": list(res.remembered) if res.remembered is not None else None,
            "diagnostics": [d.to_dict() for d in res.diagnostics]}


def protocol_build(data: bytes, codebook: LoadedCodebook, seed_mesh=None, *,
                   limits: Limits = DEFAULT_LIMITS) -> tuple[dict, object]:
    """``build`` mode for one file's bytes: ``(protocol object, mesh or None)``.

    The mesh is returned only when the file is valid and built into an FEQ
    mesh (``out["valid"]`` is then true); the caller writes it.
    """
    res = check(data, limits=limits, codebook_size=codebook.size, codebook_sha256=codebook.sha256)
    out = {"valid": res.valid, "codes": [d.code for d in res.diagnostics], "extrusions": res.extrusions,
           "remembered": list(res.remembered) if res.remembered is not None else None,
           "diagnostics": [d.to_dict() for d in res.diagnostics], "built": None}
    if not res.valid:
        return out, None
    built = build_checked(res.program, codebook, seed_mesh, limits=limits)
    out["built"] = built.to_dict()
    if built.diagnostic is not None:
        out["valid"] = False
        out["codes"].append(built.diagnostic.code)
        out["diagnostics"].append(built.diagnostic.to_dict())
        return out, None
    return out, built.mesh


def build_parser() -> argparse.ArgumentParser:
    """The protocol command's argument parser (modes ``check`` and ``build``)."""
    parser = ArgumentParser(prog="conformance_impl", description="TEE conformance protocol, reference implementation.")
    sub = parser.add_subparsers(dest="mode", metavar="MODE", parser_class=ArgumentParser)
    sub.required = True
    p = sub.add_parser("check", help="check one file; print the protocol's JSON object")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--codebook-size", type=positive, metavar="K")
    add_limit_options(p)
    b = sub.add_parser("build", help="check and build one file; write the mesh; print the protocol's JSON object")
    b.add_argument("file", metavar="FILE")
    b.add_argument("--codebook", required=True, metavar="CB", help="codebook (.json or .npz)")
    b.add_argument("--seed", metavar="MESH", help="base mesh of a %%seed mesh program")
    b.add_argument("--out", required=True, metavar="OBJ", help="where to write the built mesh")
    add_limit_options(b)
    return parser


def _fail(message: str) -> int:
    print(f"conformance_impl: {message}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Run the protocol command; returns 0 valid, 1 invalid, 2 usage or I/O error
    (every error one coded line, :func:`teemesh.entry.guarded`)."""
    return run_command("conformance_impl", build_parser(), argv, _main)


def _main(args) -> int:
    from ..inputs import InputFileError

    limits = limits_from_args(args)
    try:
        data = read_source(args.file, limits)
    except InputFileError as exc:
        return _fail(f"{args.file}: cannot read: {exc.detail}")
    except OSError as exc:
        return _fail(f"{args.file}: cannot read: {exc.strerror or exc}")
    if args.mode == "check":
        out = protocol_result(data, limits=limits, codebook_size=args.codebook_size)
        print(json.dumps(out, sort_keys=True))
        return 0 if out["valid"] else 1
    try:
        codebook = load_codebook(args.codebook)
        seed_mesh = load_seed_mesh(args.seed) if args.seed is not None else None
    except InputError as exc:
        return _fail(str(exc))
    out, mesh = protocol_build(data, codebook, seed_mesh, limits=limits)
    if mesh is not None:
        from ..errors import TeemeshError
        from ..mesh.io import write_mesh
        try:
            write_mesh(args.out, mesh.V, mesh.F, overwrite=True)
        except TeemeshError as exc:
            return _fail(f"cannot write the mesh: {exc.message}")
    print(json.dumps(out, sort_keys=True))
    return 0 if out["valid"] else 1


if __name__ == "__main__":
    sys.exit(main())

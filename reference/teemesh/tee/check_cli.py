"""The ``tee-check`` command (also ``python -m teemesh.tee.check_cli``).

::

    tee-check FILE... [--json] [--codebook-size K | --codebook CB]
              [--build [--seed MESH] [--out OBJ [--force]]]
              [--max-file-bytes N] [--max-tokens N] [--max-extrusions N]
              [--max-loop-ids N] [--max-output-faces N] [--max-diagnostics N]

``FILE`` may be ``-`` for standard input. Exit status: 0 every file is
valid (and, with ``--build``, built into an FEQ mesh), 1 some file is
invalid or cannot be built, 2 bad usage or an unreadable file (a TEE file,
the codebook, the seed mesh, or an output that cannot be written). No input
produces a Python traceback. ``--json`` prints one object
``{"files": [{"path", "valid", "diagnostics": [{"code", "message", "line",
"col", "hint"}], "extrusions", "tokens", "remembered"}]}``; an unreadable
file has ``"error"`` (its message) instead of diagnostics.

``--codebook CB`` loads a codebook (:func:`teemesh.tee.checking.load_codebook`):
its size bounds ``E<k>`` and its checksum must equal a ``%codebook``
directive's. An unusable codebook is ``TEE-E093``, exit status 2 (with
``--json``: a top-level ``"error"`` object ``{"code", "message"}`` and no
files). ``--build`` (needs ``--codebook``) runs each valid file with
:func:`teemesh.tee.checking.build_checked`; each file's JSON object then has
``"built": {"vertices", "faces", "feq"}`` (``null`` when nothing was built)
and a build failure (``TEE-E090``..``TEE-E095``) is one more diagnostic,
making the file invalid. ``--seed MESH`` is the base mesh of ``%seed mesh``
programs (:func:`teemesh.tee.checking.load_seed_mesh`). ``--out OBJ`` (one
``FILE`` only) writes the built mesh with :func:`teemesh.mesh.io.write_mesh`,
never over an existing file unless ``--force``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import fields

from ..entry import ArgumentParser, add_debug_flag, positive, run_command
from .checking import InputError, build_checked, check, load_codebook, load_seed_mesh, read_source
from .limits import DEFAULT_LIMITS, Limits

__all__ = ["add_limit_options", "limits_from_args", "build_parser", "main"]


def add_limit_options(parser: argparse.ArgumentParser) -> None:
    """``--max-file-bytes`` ... ``--max-diagnostics``, one per :class:`Limits` field."""
    for f in fields(Limits):
        parser.add_argument("--" + f.name.replace("_", "-"), type=positive, metavar="N",
                            default=getattr(DEFAULT_LIMITS, f.name),
                            help=f"limit {f.name} (default {getattr(DEFAULT_LIMITS, f.name)})")


def limits_from_args(args) -> Limits:
    """The :class:`Limits` given by :func:`add_limit_options` options."""
    return Limits(**{f.name: getattr(args, f.name) for f in fields(Limits)})


def build_parser() -> argparse.ArgumentParser:
    """The ``tee-check`` argument parser."""
    parser = ArgumentParser(prog="tee-check", description="Check TEE files (1.1 and 1.0): syntax and static semantics; with --build, build them.")
    parser.add_argument("files", nargs="+", metavar="FILE", help="TEE file ('-': standard input)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--codebook-size", type=positive, metavar="K",
                        help="number of codebook records: E<k> needs k < K")
    parser.add_argument("--codebook", metavar="CB",
                        help="codebook file (.npz or .json): gives K and the checksum %%codebook must have")
    parser.add_argument("--build", action="store_true",
                        help="also build each valid file (needs --codebook) and check that the mesh is FEQ")
    parser.add_argument("--seed", metavar="MESH", help="base mesh (.obj, .off, .ply) of %%seed mesh programs")
    parser.add_argument("--out", metavar="OBJ", help="write the built mesh here (with --build and one FILE)")
    parser.add_argument("--force", action="store_true", help="let --out replace an existing file")
    add_limit_options(parser)
    add_debug_flag(parser)
    return parser


def _usage(message: str, hint: str | None = None) -> int:
    print(f"tee-check: error: {message}", file=sys.stderr)
    if hint:
        print(f"  hint: {hint}", file=sys.stderr)
    return 2


def _usage_problem(args) -> tuple[str, str | None] | None:
    if args.build and args.codebook is None:
        return "--build needs --codebook", "pass the codebook the programs use: --codebook CB (.npz or .json)"
    for opt, name in ((args.seed, "--seed"), (args.out, "--out")):
        if opt is not None and not args.build:
            return f"{name} needs --build", None
    if args.force and args.out is None:
        return "--force needs --out", None
    if args.out is not None:
        if len(args.files) != 1:
            return "--out needs exactly one FILE", "build the files one at a time"
        from ..mesh.io import SUPPORTED_FORMATS
        if os.path.splitext(args.out)[1].lower() not in SUPPORTED_FORMATS:
            return f"--out {args.out}: unsupported file extension", "use " + ", ".join(SUPPORTED_FORMATS)
    return None


def main(argv: list[str] | None = None) -> int:
    """Run ``tee-check``; returns the exit status (0 valid, 1 invalid, 2 usage/I/O)."""
    # every error is one coded line (a closed stdout, `tee-check *.tee | head`, stops quietly)
    return run_command("tee-check", build_parser(), argv, _run, intermixed=True)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _input_failure(args, exc: InputError) -> int:
    if args.json:
        print(json.dumps({"files": [], "error": {"code": exc.code, "message": exc.message}}, sort_keys=True))
    else:
        print(f"tee-check: {exc}", file=sys.stderr)
    return 2


def _run(args) -> int:
    from ..inputs import InputFileError

    problem = _usage_problem(args)
    if problem is not None:
        return _usage(*problem)
    limits = limits_from_args(args)
    codebook = seed_mesh = None
    try:
        if args.codebook is not None:
            codebook = load_codebook(args.codebook)
        if args.seed is not None:
            seed_mesh = load_seed_mesh(args.seed)
    except InputError as exc:
        return _input_failure(args, exc)
    if codebook is not None and args.codebook_size is not None and args.codebook_size != codebook.size:
        return _usage(f"--codebook-size {args.codebook_size} but the codebook has {codebook.size} records")
    if args.out is not None and not args.force and os.path.lexists(args.out):
        return _input_failure(args, InputError(f"{args.out}: file exists; pass --force to replace it"))
    if args.out is not None:
        from .._files import check_target
        from ..errors import OutputFileError
        try:
            check_target(args.out, args.force)     # no device, FIFO or folder is replaced, even with --force
        except OutputFileError as exc:
            return _input_failure(args, InputError(exc.message, exc.code))
    status = 0
    reports = []
    seed_used = False
    for path in args.files:
        try:
            data = read_source(path, limits)
        except (OSError, InputFileError) as exc:
            detail = exc.detail if isinstance(exc, InputFileError) else exc.strerror or exc
            msg = f"{path}: cannot read: {detail}"
            reports.append({"path": path, "valid": False, "error": msg, "diagnostics": [],
                            "extrusions": None, "tokens": None, "remembered": None})
            if not args.json:
                print(f"tee-check: {msg}", file=sys.stderr)
            status = 2
            continue
        shown = "<stdin>" if path == "-" else path
        res = check(data, path=shown, limits=limits,
                    codebook_size=codebook.size if codebook is not None else args.codebook_size,
                    codebook_sha256=codebook.sha256 if codebook is not None else None)
        report = res.to_dict()
        seed_used |= res.program is not None and res.program.header.seed.kind == "mesh"
        built = None
        if args.build:
            if res.valid:
                try:
                    built = build_checked(res.program, codebook, seed_mesh, limits=limits)
                except Exception as exc:           # a bug in the executor: still no traceback
                    msg = f"{shown}: internal error while building: {type(exc).__name__}: {exc}"
                    print(f"tee-check: {msg}", file=sys.stderr)
                    report.update(valid=False, error=msg, built=None)
                    reports.append(report)
                    status = 2
                    continue
                if built.diagnostic is not None:
                    report["valid"] = False
                    report["diagnostics"].append(built.diagnostic.to_dict())
            report["built"] = built.to_dict() if built is not None else None
        reports.append(report)
        if not report["valid"]:
            status = max(status, 1)
        if built is not None and built.ok and args.out is not None:
            try:
                from ..mesh.io import write_mesh
                write_mesh(args.out, built.mesh.V, built.mesh.F, overwrite=args.force)
            except Exception as exc:               # MeshIOError, or an OS error it did not wrap
                return _input_failure(args, InputError(f"cannot write the mesh: {getattr(exc, 'message', exc)}"))
            report["out"] = args.out
        if not args.json:
            for d in res.diagnostics:
                print(d.render(shown))
            if res.valid:
                r = res.remembered or ()
                rem = " ".join(f"P{n}" for n in r) if len(r) <= 12 else \
                    " ".join(f"P{n}" for n in r[:6]) + f" ... P{r[-1]} ({len(r)} in all)"
                print(f"{shown}: valid, {_plural(res.extrusions, 'extrusion')}, {_plural(res.tokens, 'token')}, "
                      f"remembered {rem}")
            else:
                print(f"{shown}: invalid, {_plural(len(res.diagnostics), 'error')}")
            if built is not None:
                if built.diagnostic is not None:
                    print(built.diagnostic.render(shown))
                if built.ok:
                    where = f", written to {args.out}" if args.out is not None else ""
                    nv = built.mesh.n_vertices
                    print(f"{shown}: built {nv} {'vertex' if nv == 1 else 'vertices'}, "
                          f"{_plural(built.mesh.n_faces, 'face')}, FEQ{where}")
                else:
                    print(f"{shown}: cannot be built, 1 error")
    if seed_mesh is not None and not seed_used:
        print(f"tee-check: note: --seed {args.seed} is unused: no program starts from %seed mesh", file=sys.stderr)
    if args.json:
        print(json.dumps({"files": reports}, sort_keys=True))
    return status


if __name__ == "__main__":
    sys.exit(main())

"""The ``teemesh`` command line.

Exit status: 0 success (for ``info``: the mesh is FEQ), 1 a readable input
that fails the check, 2 unreadable input or bad usage. No input produces a
Python traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from .entry import MAX_ORDERS, add_debug_flag, at_most, count, guarded, positive
from .errors import TeemeshError
from .tee.limits import DEFAULT_LIMITS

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


def _refuse_existing(paths, force: bool) -> None:
    """Nothing a user has is overwritten without ``--force``, and nothing but a
    regular file is replaced even with it (:func:`teemesh._files.check_target`)."""
    from ._files import check_target
    from .errors import OutputFileError

    for path in paths:
        if path is None:
            continue
        try:
            check_target(path, force)
        except OutputFileError:
            if force:
                raise
            raise TeemeshError(f"{path} exists", hint="pass --force to overwrite it") from None


def _write_text_atomic(path, text: str, overwrite: bool) -> None:
    from ._files import atomic_write

    atomic_write(path, text.encode("utf-8"), overwrite=overwrite)


def _portable(program, codebook, seed):
    """The program with ``%codebook`` and a ``%seed mesh`` naming the seed's geometry,
    so that the files alone rebuild the mesh."""
    from dataclasses import replace

    from .geometry.records import records_checksum
    from .tee.execute import mesh_checksum
    from .tee.nodes import Codebook, Seed

    head = program.header
    cb = Codebook(records_checksum(codebook).removeprefix("sha256:"), len(codebook))
    sd = Seed("mesh", mesh_checksum(seed.mesh).removeprefix("sha256:"), tuple(int(f) for f in seed.faces),
              int(seed.ref))
    return replace(program, header=replace(head, codebook=cb, seed=sd))


def _read_feq_or_exit(path: str):
    """``(QuadMesh, None)`` or ``(None, exit status)`` with the message printed (1 for a
    mesh that is not FEQ)."""
    from .mesh.feq import check_feq
    from .mesh.io import read_mesh

    try:
        V, F = read_mesh(path)
    except TeemeshError as e:
        print(str(e), file=sys.stderr)
        return None, 2
    report = check_feq(V, F)
    if not report.feq:
        v = report.violation
        print(f"{path}: not an FEQ mesh: {v.kind}: {v.message}", file=sys.stderr)
        return None, 1
    return report.mesh, None


def _cmd_decompose(args) -> int:
    from pathlib import Path

    from ._files import check_target
    from .decompose import DecompositionError, decompose
    from .errors import ScaleError
    from .geometry.records import records_to_json, save_records
    from .mesh.io import write_mesh
    from .mesh.scale import check_scale
    from .tee.writer import write

    mesh, status = _read_feq_or_exit(args.mesh)
    if mesh is None:
        return status
    try:
        check_scale(mesh.V, what=args.mesh)          # outside it the geometry overflows or underflows
    except ScaleError as e:
        print(str(e), file=sys.stderr)
        return 1
    out = Path(args.output)
    codebook_path = Path(args.codebook) if args.codebook else out.with_suffix(".npz")
    seed_path = out.with_suffix(".seed.obj")
    order_paths = [out.with_suffix(f".order{i}.tee") for i in range(1, args.orders)]
    _refuse_existing([out, codebook_path, seed_path, *order_paths], args.force)
    try:
        dec = decompose(mesh, seed=args.seed, orders=args.orders, collapse_order=args.collapse_order)
    except DecompositionError as e:
        print(f"{args.mesh}: {e}", file=sys.stderr)
        return 1
    programs = [p for p in dec.programs if p is not None]
    texts = [write(_portable(p, dec.codebook, dec.seed)) for p in programs]
    if codebook_path.suffix == ".json":
        _write_text_atomic(codebook_path, records_to_json(dec.codebook), args.force)
    else:
        check_target(codebook_path, args.force)       # save_records itself always replaces
        save_records(codebook_path, dec.codebook, meta={"source": str(args.mesh)})
    write_mesh(seed_path, dec.seed.mesh.V, dec.seed.mesh.F, overwrite=args.force)
    _write_text_atomic(out, texts[0], args.force)
    for i, text in enumerate(texts[1:], start=1):
        _write_text_atomic(out.with_suffix(f".order{i}.tee"), text, args.force)
    if args.force:
        _remove_stale_orders(out, len(texts))
    print(f"{args.mesh}: {len(dec.codebook)} extrusions, {_count_tokens(texts[0])} tokens -> {out} "
          f"(codebook {codebook_path}, seed {seed_path}" + (f", {len(texts) - 1} more orders" if len(texts) > 1 else "")
          + ")")
    return 0


def _remove_stale_orders(out, n: int) -> None:
    """Remove ``OUT.order<k>.tee`` for ``k >= n`` that an earlier ``--force`` run with
    more ``--orders`` left (only TEE files naming the same seed as ``OUT``)."""
    import glob
    import re

    from .inputs import InputFileError, read_regular

    seed_line = next((ln for ln in out.read_text(encoding="utf-8").splitlines() if ln.startswith("%seed")), None)
    for path in out.parent.glob(glob.escape(out.stem) + ".order*.tee"):
        m = re.fullmatch(re.escape(out.stem) + r"\.order([1-9][0-9]*)\.tee", path.name)
        if m is None or int(m.group(1)) < n:
            continue
        try:
            text = read_regular(path, "program").decode("utf-8", "replace")
        except InputFileError:
            continue
        if seed_line is not None and seed_line in text.splitlines():
            path.unlink()


def _count_tokens(text: str) -> int:
    """Body tokens of a TEE text (directive and comment lines excluded)."""
    return sum(len(line.split("#", 1)[0].split()) for line in text.splitlines() if not line.startswith("%"))


def _cmd_build(args) -> int:
    from dataclasses import replace

    from .mesh.io import write_mesh
    from .tee import check
    from .tee.checker import InputError, load_codebook, load_seed_mesh, read_source
    from .tee.execute import BuildError, Seed, build
    from .tee.limits import Limits
    from .tee.nodes import Seed as SeedNode

    _refuse_existing([args.output], args.force)
    try:
        source = read_source(args.program)
        cb = load_codebook(args.codebook)
        seed = load_seed_mesh(args.seed) if args.seed else None
        on = load_seed_mesh(args.on) if args.on else None
    except InputError as e:
        print(f"error[{e.code or 'TM-INPUT'}]: {e.message}", file=sys.stderr)
        return 2
    res = check(source, path=args.program, codebook_size=len(cb.records), codebook_sha256=cb.sha256)
    if not res.valid:
        for d in res.diagnostics:
            print(d.render(args.program), file=sys.stderr)
        return 1
    program = res.program
    if on is not None:
        try:
            faces = tuple(int(f) for f in args.faces.split(","))
        except (AttributeError, ValueError):
            print("teemesh build: error: --on needs --faces F,F,... (face ids)", file=sys.stderr)
            return 2
        if args.ref_vertex is None:
            print("teemesh build: error: --on needs --ref-vertex V", file=sys.stderr)
            return 2
        if not all(0 <= f < on.n_faces for f in faces) or args.ref_vertex >= on.n_vertices:
            print(f"teemesh build: error: --faces must be face ids below {on.n_faces} and --ref-vertex a vertex "
                  f"id below {on.n_vertices} of {args.on}", file=sys.stderr)
            return 2
        # the program runs on the given patch of the given mesh instead of its own seed
        program = replace(program, header=replace(program.header, seed=SeedNode("pillow")))
        seed = Seed(on, faces, int(args.ref_vertex))
    elif seed is not None:
        seed = Seed(seed, (), 0)
    try:
        out = build(program, cb.records, seed, limits=Limits(max_build_work=args.max_build_work))
    except BuildError as e:
        print(e.diagnostic.render(args.program), file=sys.stderr)
        return 1
    write_mesh(args.output, out.mesh.V, out.mesh.F, overwrite=args.force)
    print(f"{args.program}: {out.mesh.n_vertices} vertices, {out.mesh.n_faces} faces -> {args.output}")
    return 0


def _cmd_roundtrip(args) -> int:
    import numpy as np

    from .decompose import DecompositionError, compare_meshes, decompose
    from .mesh.scale import check_scale
    from .tee.execute import build
    from .tee.writer import write

    mesh, status = _read_feq_or_exit(args.mesh)
    if mesh is None:
        if args.json and status == 1:
            print(json.dumps({"path": args.mesh, "connectivity_exact": False, "max_error": None, "mean_error": None,
                              "faces": None, "extrusions": None, "tokens": None, "orders": 0,
                              "error": "not an FEQ mesh"}))
        return status
    result = {"path": args.mesh, "faces": mesh.n_faces, "error": None}
    try:
        check_scale(mesh.V, what=args.mesh)
        dec = decompose(mesh, seed=args.seed, orders=args.orders, collapse_order=args.collapse_order)
        programs, maps = list(dec.programs), list(dec.vertex_maps)
        exact, worst, means = True, 0.0, []
        diag = float(np.linalg.norm(mesh.V.max(axis=0) - mesh.V.min(axis=0))) or 1.0
        for program, vmap in zip(programs, maps):
            if program is None:
                raise TeemeshError("an order could not be encoded")
            built = build(program, dec.codebook, dec.seed).mesh
            cmp = compare_meshes(mesh, built, vmap)
            exact &= cmp["same_connectivity"] and cmp["max_error"] <= 1e-6
            worst = max(worst, cmp["max_error"])
            if cmp["same_connectivity"]:
                means.append(float(np.linalg.norm(built.V[vmap] - mesh.V, axis=1).mean()) / diag)
        result.update(connectivity_exact=bool(exact), max_error=worst,
                      mean_error=float(np.mean(means)) if means else None, extrusions=len(dec.codebook),
                      tokens=_count_tokens(write(programs[0])), orders=len(programs))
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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="teemesh", description="Text Encoded Extrusions: FEQ quad meshes as extrusion programs.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    p = sub.add_parser("info", help="mesh statistics and FEQ verdict")
    p.add_argument("mesh", metavar="MESH", help="mesh file (.obj, .off, .ply)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("decompose", help="FEQ mesh -> TEE program, codebook and seed mesh")
    p.add_argument("mesh", metavar="MESH")
    p.add_argument("-o", "--output", required=True, metavar="OUT.tee")
    p.add_argument("--codebook", metavar="OUT.npz", help="codebook file (.npz or .json; default OUT.npz)")
    p.add_argument("--orders", type=at_most(MAX_ORDERS), default=1,
                   help=f"random topological orders to write (OUT.orderK.tee; at most {MAX_ORDERS})")
    p.add_argument("--seed", type=count, default=0, help="seed of the random orders")
    p.add_argument("--collapse-order", choices=("area", "faces"), default="area",
                   help="collapse the leaf with the smallest base area (default) or the fewest faces first")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=_cmd_decompose)

    p = sub.add_parser("build", help="run a TEE program into a mesh")
    p.add_argument("program", metavar="PROGRAM.tee")
    p.add_argument("--codebook", required=True, metavar="CB")
    p.add_argument("--seed", metavar="MESH", help="the base mesh of a %%seed mesh program")
    p.add_argument("--on", metavar="MESH", help="apply the program to faces of this mesh instead")
    p.add_argument("--faces", metavar="F,F,...", help="with --on: the start patch")
    p.add_argument("--ref-vertex", type=count, metavar="V", help="with --on: the reference vertex")
    p.add_argument("-o", "--output", required=True, metavar="OUT.obj")
    p.add_argument("--max-build-work", type=positive, default=DEFAULT_LIMITS.max_build_work, metavar="N",
                   help="most face-steps of work (TEE-E086; default %(default)s)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("roundtrip", help="decompose, rebuild and compare")
    p.add_argument("mesh", metavar="MESH")
    p.add_argument("--orders", type=at_most(MAX_ORDERS), default=1,
                   help=f"random topological orders to check (at most {MAX_ORDERS})")
    p.add_argument("--seed", type=count, default=0)
    p.add_argument("--collapse-order", choices=("area", "faces"), default="area",
                   help="collapse the leaf with the smallest base area (default) or the fewest faces first")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_roundtrip)
    for module in _command_modules():
        module.register(sub)
    _add_debug_everywhere(parser, top=True)
    return parser


def _add_debug_everywhere(parser: argparse.ArgumentParser, *, top: bool) -> None:
    """``--debug`` on the parser and on every subcommand's, at any depth."""
    add_debug_flag(parser, top=top)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in dict.fromkeys(action.choices.values()):
                _add_debug_everywhere(child, top=False)


def _command_modules():
    """The modules of ``teemesh.commands``, each adding its subcommands through
    ``register(subparsers)`` (sorted by name, so ``--help`` is stable)."""
    import importlib
    import pkgutil

    from . import commands

    names = sorted(m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_"))
    return [importlib.import_module(f"{commands.__name__}.{name}") for name in names]


def main(argv: list[str] | None = None) -> int:
    """Run ``teemesh``; returns the exit status. Every error is one coded message
    (:func:`teemesh.entry.guarded`), the trace only with ``--debug``."""
    parser = build_parser()
    args = parser.parse_args(argv)             # bad usage: argparse exits with status 2
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    return guarded("teemesh", lambda: args.func(args), debug=args.debug)


if __name__ == "__main__":
    sys.exit(main())

"""``teemesh build``: run a TEE program into a mesh.

    teemesh build PROGRAM.tee --codebook CB [--seed MESH] -o OUT.obj [--max-build-work N] [--force]
    teemesh build PROGRAM.tee --codebook CB --on MESH --faces F,F,... --ref-vertex V -o OUT.obj

``--seed`` is the base mesh of a ``%seed mesh`` program; ``--on`` runs the
program on a patch of another mesh instead of its own seed. Exit status: 0
written, 1 a program that is invalid or cannot be built, 2 unreadable input
(the codebook is ``TEE-E093``), bad usage, or an existing output without ``--force``.
"""

from __future__ import annotations

import sys

from ..entry import count, positive
from ..tee.limits import DEFAULT_LIMITS
from ._common import fail, refuse_existing, usage

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("build", help="run a TEE program into a mesh")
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


def _cmd_build(args) -> int:
    from dataclasses import replace

    from ..mesh.io import write_mesh
    from ..tee.checking import InputError, check, load_codebook, load_seed_mesh, read_source
    from ..tee.execute import BuildError, Seed, build
    from ..tee.limits import Limits
    from ..tee.nodes import Seed as SeedNode

    refuse_existing([args.output], args.force)
    try:
        source = read_source(args.program)
        cb = load_codebook(args.codebook)
        seed = load_seed_mesh(args.seed) if args.seed else None
        on = load_seed_mesh(args.on) if args.on else None
    except InputError as e:
        return fail(e)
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
            return usage("build", "--on needs --faces F,F,... (face ids)")
        if args.ref_vertex is None:
            return usage("build", "--on needs --ref-vertex V")
        if not all(0 <= f < on.n_faces for f in faces) or args.ref_vertex >= on.n_vertices:
            return usage("build", f"--faces must be face ids below {on.n_faces} and --ref-vertex a vertex "
                                  f"id below {on.n_vertices} of {args.on}")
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

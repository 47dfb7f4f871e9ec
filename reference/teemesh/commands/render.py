"""``teemesh render``: a PNG picture of a mesh, or the construction strip of a TEE program.

    teemesh render MESH.obj -o out.png [--view AZ,EL] [--size W,H] [--loops] [--force]
    teemesh render PROGRAM.tee --steps -o strip.png --codebook CB [--seed MESH] [--force]

Exit status: 0 written, 1 the input fails its check (a program that is invalid
or cannot be built, ``--loops`` on a mesh that is not a closed quad mesh), 2
unreadable input or bad usage (including an existing output without ``--force``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..entry import finite, integer, positive
from ._common import fail, usage, writable_target

__all__ = ["register"]

_DEFAULT_VIEW = (-35.0, 25.0)
#: Default of ``--max-pixels``: 2048 x 2048 (the supersampled buffer is 4 times as large).
MAX_PIXELS = 2048 * 2048


def _pair(text: str, kind, what: str):
    """Two comma-separated numbers; ``ValueError`` for anything else, NaN and infinity included."""
    parts = text.split(",")
    if len(parts) != 2:
        raise ValueError(f"{what} must be two comma-separated numbers, got {text!r}")
    try:
        return kind(parts[0]), kind(parts[1])
    except argparse.ArgumentTypeError as e:
        raise ValueError(f"{what}: {e}") from None


def register(subparsers) -> None:
    p = subparsers.add_parser("render", help="PNG picture of a mesh, or the construction strip of a program",
                              description="Render MESH (.obj/.off/.ply) shaded with its quad edges, or with "
                                          "--steps the shape a PROGRAM.tee builds, extrusion by extrusion.")
    p.add_argument("input", metavar="MESH|PROGRAM.tee")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png")
    p.add_argument("--view", default=f"{_DEFAULT_VIEW[0]:g},{_DEFAULT_VIEW[1]:g}", metavar="AZ,EL",
                   help="azimuth and elevation in degrees, z up (default %(default)s)")
    p.add_argument("--size", default=None, metavar="W,H",
                   help="image size in pixels (default 480,480; with --steps: of each frame, default 200,200)")
    p.add_argument("--loops", action="store_true", help="colour disjoint face loops (shortest first)")
    p.add_argument("--no-edges", action="store_true", help="do not draw the quad edges")
    p.add_argument("--ortho", action="store_true", help="orthographic instead of perspective camera")
    p.add_argument("--steps", action="store_true", help="PROGRAM.tee: the construction strip")
    p.add_argument("--codebook", metavar="CB", help="with --steps: the codebook (.npz or .json)")
    p.add_argument("--seed", metavar="MESH", help="with --steps: the base mesh of a %%seed mesh program")
    p.add_argument("--frames", type=positive, default=16, metavar="N",
                   help="with --steps: at most N frames (evenly spaced, last included; default %(default)s)")
    p.add_argument("--ncols", type=positive, default=8, metavar="N", help="with --steps: frames per row")
    p.add_argument("--max-pixels", type=positive, default=MAX_PIXELS, metavar="N",
                   help="most output pixels in all (frames included; default %(default)s)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.set_defaults(func=_cmd_render)


def _cmd_render(args) -> int:
    from ..render import write_png

    try:
        view = _pair(args.view, finite, "--view")
        size = _pair(args.size, integer, "--size") if args.size else ((200, 200) if args.steps else (480, 480))
    except ValueError as e:
        return usage("render", f"{e} (e.g. --view -35,25 --size 640,480)")
    if min(size) < 8 or max(size) > 8192:
        return usage("render", "--size must be between 8 and 8192 pixels per side")
    if args.frames < 1 or args.ncols < 1:
        return usage("render", "--frames and --ncols must be at least 1")
    pixels = size[0] * size[1] * (args.frames if args.steps else 1)
    if pixels > args.max_pixels:
        return usage("render", f"{size[0]}x{size[1]} pixels" + (f" x {args.frames} frames" if args.steps else "")
                     + f" is {pixels} pixels, more than --max-pixels {args.max_pixels}")
    is_program = Path(args.input).suffix.lower() == ".tee"
    if args.steps != is_program:
        return usage("render", "--steps renders a PROGRAM.tee" if args.steps else
                      f"{args.input} is a TEE program: pass --steps --codebook CB to draw its construction")
    if not is_program and (args.codebook or args.seed):
        return usage("render", "--codebook and --seed go with PROGRAM.tee --steps")
    problem = writable_target(args.output, args.force)
    if problem:
        return usage("render", problem)
    if is_program:
        status, image = _strip(args, view, size)
    else:
        status, image = _picture(args, view, size)
    if image is None:
        return status
    write_png(args.output, image, overwrite=args.force)
    print(f"{args.input} -> {args.output} ({image.shape[1]}x{image.shape[0]})")
    return 0


def _picture(args, view, size):
    from ..errors import TeemeshError
    from ..mesh.halfedge import QuadMesh
    from ..mesh.io import read_mesh
    from ..mesh.loops import face_loops
    from ..render import loop_colors, render_mesh

    try:
        V, F = read_mesh(args.input)
    except TeemeshError as e:
        print(str(e), file=sys.stderr)
        return 2, None
    if len(F) == 0:
        print(f"{args.input}: the mesh has no faces", file=sys.stderr)
        return 1, None
    colors = None
    if args.loops:
        try:
            mesh = QuadMesh(V, F)
            colors = loop_colors(face_loops(mesh), mesh.n_faces)
        except TeemeshError as e:
            print(f"{args.input}: --loops needs a closed quad mesh: {e.message}", file=sys.stderr)
            return 1, None
    try:
        image = render_mesh(V, F, size=size, view=view, face_colors=colors, edges=not args.no_edges,
                            perspective=not args.ortho)
    except ValueError as e:
        print(f"{args.input}: {e}", file=sys.stderr)
        return 1, None
    return 0, image


def _strip(args, view, size):
    from ..render import construction_strip
    from ..tee import check
    from ..tee.checking import InputError, load_codebook, load_seed_mesh, read_source
    from ..tee.execute import BuildError, Seed
    from ..tee.frames import iter_frames

    if not args.codebook:
        return usage("render", "--steps needs --codebook CB (the program's codebook, .npz or .json)"), None
    try:
        source = read_source(args.input)
        cb = load_codebook(args.codebook)
        seed_mesh = load_seed_mesh(args.seed) if args.seed else None
    except InputError as e:
        return fail(e), None
    res = check(source, path=args.input, codebook_size=len(cb.records), codebook_sha256=cb.sha256)
    if not res.valid:
        for d in res.diagnostics:
            print(d.render(args.input), file=sys.stderr)
        return 1, None
    program = res.program
    if program.header.seed.kind == "mesh" and seed_mesh is None:
        return usage("render", f"{args.input} starts from %seed mesh: pass --seed MESH (its base mesh)"), None
    seed = Seed(seed_mesh, (), 0) if seed_mesh is not None else None
    keep = set(_spread(1 + len(program.steps), args.frames))
    try:
        frames = list(iter_frames(program, cb.records, seed, keep))
    except BuildError as e:
        print(e.diagnostic.render(args.input), file=sys.stderr)
        return 1, None
    meshes, new_faces, cap_faces, labels = zip(*frames)
    image = construction_strip([(m.V, m.F) for m in meshes], new_faces=list(new_faces), cap_faces=list(cap_faces),
                               labels=list(labels), size=size, view=view, ncols=args.ncols)
    return 0, image


def _spread(n: int, k: int) -> list[int]:
    """At most ``k`` of ``range(n)``, evenly spaced, first and last included."""
    if n <= k:
        return list(range(n))
    if k == 1:
        return [n - 1]
    return sorted(set(np.rint(np.linspace(0, n - 1, k)).astype(int).tolist()))

"""``teemesh decompose``: an FEQ mesh into a TEE program, its codebook and its seed mesh.

    teemesh decompose MESH -o OUT.tee [--codebook OUT.npz] [--orders N] [--seed S]
                      [--collapse-order area|faces] [--force]

Writes ``OUT.tee`` (with ``%codebook`` and a ``%seed mesh`` naming the seed's
geometry, so that the files alone rebuild the mesh), the codebook (``OUT.npz``
or ``--codebook``, ``.npz`` or ``.json``), the seed mesh ``OUT.seed.obj`` and,
with ``--orders N``, ``OUT.order1.tee`` ... for the other random topological
orders. Exit status: 0 written, 1 a mesh that is not FEQ or cannot be decomposed,
2 unreadable input, bad usage, or an existing output without ``--force``.
"""

from __future__ import annotations

import sys

from ..entry import MAX_ORDERS, at_most, count
from ._common import read_feq, refuse_existing, usage, write_text

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("decompose", help="FEQ mesh -> TEE program, codebook and seed mesh")
    p.add_argument("mesh", metavar="MESH")
    p.add_argument("-o", "--output", required=True, metavar="OUT.tee")
    p.add_argument("--codebook", metavar="OUT.npz", help="codebook file (.npz or .json; default OUT.npz)")
    p.add_argument("--orders", type=at_most(MAX_ORDERS), default=1,
                   help=f"random topological orders to write (OUT.orderK.tee; at most {MAX_ORDERS})")
    p.add_argument("--seed", type=count, default=0, help="seed of the random orders")
    p.add_argument("--collapse-order", choices=("area", "faces"), default="area",
                   help="collapse the leaf with the smallest base area (default) or the fewest faces first")
    p.add_argument("--root-face", type=count, metavar="F",
                   help="a face never collapsed: the program starts on the pillow that holds it")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=_cmd_decompose)


def _cmd_decompose(args) -> int:
    from pathlib import Path

    from ..decomposition import DecompositionError, decompose
    from ..errors import ScaleError
    from ..geometry.records import records_to_json, save_records
    from .._files import check_target
    from ..mesh.io import write_mesh
    from ..mesh.scale import check_scale
    from ..tee.execute import portable_program
    from ..tee.writer import count_tokens, write

    mesh, status = read_feq(args.mesh)
    if mesh is None:
        return status
    if args.root_face is not None and args.root_face >= mesh.n_faces:
        return usage("decompose", f"--root-face {args.root_face}: {args.mesh} has faces 0 to {mesh.n_faces - 1}")
    try:
        check_scale(mesh.V, what=args.mesh)          # outside it the geometry overflows or underflows
    except ScaleError as e:
        print(str(e), file=sys.stderr)
        return 1
    out = Path(args.output)
    codebook_path = Path(args.codebook) if args.codebook else out.with_suffix(".npz")
    seed_path = out.with_suffix(".seed.obj")
    order_paths = [out.with_suffix(f".order{i}.tee") for i in range(1, args.orders)]
    refuse_existing([out, codebook_path, seed_path, *order_paths], args.force)
    try:
        dec = decompose(mesh, seed=args.seed, orders=args.orders, collapse_order=args.collapse_order,
                        root_face=args.root_face)
    except DecompositionError as e:
        print(f"{args.mesh}: {e}", file=sys.stderr)
        return 1
    # an order with another seed has its own codebook (Variant.shared): it cannot use OUT.npz and OUT.seed.obj
    programs = [v.program for v in dec.variants if v.program is not None and v.shared]
    unshared = sum(v.program is not None and not v.shared for v in dec.variants)
    texts = [write(portable_program(p, dec.codebook, dec.seed)) for p in programs]
    if codebook_path.suffix == ".json":
        write_text(codebook_path, records_to_json(dec.codebook), args.force)
    else:
        check_target(codebook_path, args.force)       # save_records itself always replaces
        save_records(codebook_path, dec.codebook, meta={"source": str(args.mesh)})
    write_mesh(seed_path, dec.seed.mesh.V, dec.seed.mesh.F, overwrite=args.force)
    write_text(out, texts[0], args.force)
    for i, text in enumerate(texts[1:], start=1):
        write_text(out.with_suffix(f".order{i}.tee"), text, args.force)
    if args.force:
        _remove_stale_orders(out, texts[0], len(texts))
    print(f"{args.mesh}: {len(dec.codebook)} extrusions, {count_tokens(texts[0])} tokens -> {out} "
          f"(codebook {codebook_path}, seed {seed_path}" + (f", {len(texts) - 1} more orders" if len(texts) > 1 else "")
          + ")" + (f"; {unshared} order(s) ending on another seed not written" if unshared else ""))
    return 0


def _remove_stale_orders(out, text: str, n: int) -> None:
    """Remove ``OUT.order<k>.tee`` for ``k >= n`` that an earlier ``--force`` run with
    more ``--orders`` left (only TEE files naming the same seed as ``OUT``, whose ``text`` is given)."""
    import glob
    import re

    from ..inputs import InputFileError, read_regular

    seed_line = next((ln for ln in text.splitlines() if ln.startswith("%seed")), None)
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

"""Draw docs/root_face.png: training hands rewritten with a K = 96 codebook, each built on its own
seed pillow and on the codebook's family seed, decomposed by the smallest-area rule and from the
wrist (``--root-face family``).

The same data as the shipped model's recipe (docs/make_default_model.py): 60 hands, 3 orders each.
About 10 minutes on a 2-core CPU (the hands are decomposed twice); ``--work DIR`` keeps the
datasets, and a later run reuses them.

Usage: ``python docs/make_root_face_figure.py [--work DIR] [--out docs/root_face.png]``.
"""

from __future__ import annotations

import argparse
import re
import tempfile
from pathlib import Path

import numpy as np

import teemesh
from teemesh.codebook import build_codebook, decompose_dataset
from teemesh.datasets import FAMILIES, generate_dataset
from teemesh.geometry import geometric_check
from teemesh.render import BASE_COLOR, HIGHLIGHT_COLOR, grid, render_mesh, write_png
from teemesh.tee.execute import Seed

HANDS = ("hands_0007", "hands_0013", "hands_0023", "hands_0006")


def rewritten(work: Path, root_face):
    """The K = 96 codebook's records and programs folder of the 60 hands decomposed one way."""
    data = work / "data"
    if not (data / "manifest.json").is_file():
        generate_dataset("hands", 60, 0, data)
    decompose_dataset(data, workers=2, orders=3, seed=0, root_face=root_face)
    cb = build_codebook(data, 96, work / "codebook.npz", seed=0, force=True, encoding="nearest")
    return teemesh.load_codebook(work / "codebook.npz").records, cb.programs, data


def picture(records, programs: Path, data: Path, name: str, own: bool):
    """A hand's program built on its own seed or the family seed, its intersecting faces orange."""
    text = (programs / f"{name}.tee").read_text()
    seed = data / "decomposed" / f"{name}.seed.obj" if own else programs / "seed.obj"
    if own:                                   # start on the given mesh, not on the header's family seed
        text = re.sub(r"^%seed mesh.*$", "%seed pillow", text, flags=re.M)
    mesh = teemesh.build(teemesh.check(text, codebook_size=len(records)).program, records,
                         Seed(teemesh.QuadMesh(*teemesh.read_mesh(seed)), (0,), 0)).mesh
    colors = np.tile(BASE_COLOR, (mesh.n_faces, 1))
    colors[geometric_check(mesh.V, mesh.F)["intersecting_faces"]] = HIGHLIGHT_COLOR
    return render_mesh(mesh.V, mesh.F, size=(240, 240), face_colors=colors)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, help="folder for the two datasets (default: a temp; reused)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "root_face.png")
    args = ap.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="teemesh-root-"))
    ways = {"area": rewritten(work / "area", None),
            "wrist": rewritten(work / "wrist", FAMILIES["hands"].root_face)}
    pictures, labels = [], []
    for name in HANDS:
        for way, (records, programs, data) in ways.items():
            for own in (True, False):
                pictures.append(picture(records, programs, data, name, own))
                labels.append(f"{name[6:]} {way}, {'own' if own else 'family'} seed")
    write_png(args.out, grid(pictures, 4, labels), overwrite=True)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

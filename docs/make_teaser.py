"""Render docs/teaser.png: a generated hand decomposed into TEE, rebuilt extrusion by extrusion.

    python docs/make_teaser.py [--out docs/teaser.png]
"""

import argparse
from pathlib import Path

import numpy as np

from teemesh.datasets import make_mesh
from teemesh.decomposition import decompose
from teemesh.mesh import face_loops
from teemesh.render import construction_strip, grid, loop_colors, render_mesh, write_png
from teemesh.tee.frames import program_frames
from teemesh.tee.writer import write

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", default=str(Path(__file__).resolve().parent / "teaser.png"))
parser.add_argument("--seed", type=int, default=3)
args = parser.parse_args()

mesh, params = make_mesh("hands", args.seed)
dec = decompose(mesh)
meshes, new, cap, labels = program_frames(dec.program, dec.codebook, dec.seed)
keep = sorted(set(np.rint(np.linspace(0, len(meshes) - 1, 7)).astype(int).tolist()))
view = (-30.0, 30.0)
strip = construction_strip([(meshes[i].V, meshes[i].F) for i in keep], new_faces=[new[i] for i in keep],
                           cap_faces=[cap[i] for i in keep], labels=[labels[i] for i in keep], size=(150, 150),
                           view=view, ncols=len(keep))
loops = render_mesh(mesh.V, mesh.F, size=(150, 150), view=view, face_colors=loop_colors(face_loops(mesh), mesh.n_faces))
image = grid([strip, grid([loops], 1, ["face loops"], gap=8)], 2, gap=0)
write_png(args.out, image)
body = [ln for ln in write(dec.program).splitlines() if not ln.startswith("%")]
print(f"{mesh.n_faces} faces, {len(dec.codebook)} extrusions; program begins: {body[0][:70]}")

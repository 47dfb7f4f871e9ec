"""Add a feature to an existing mesh: run a TEE program on a patch of its faces.

    python examples/add_feature.py [--out DIR]

Grows a two-box tower (records 0 and 1 of examples/boxes.codebook.json) out of
the face of examples/cube.obj and of examples/creature.obj that faces most
upwards; the new faces are drawn orange. The command-line equivalent is
``teemesh build tower.tee --codebook CB --on MESH.obj --faces F --ref-vertex V -o OUT.obj``.
"""

import argparse
from pathlib import Path

import numpy as np

import teemesh
from teemesh.render import BASE_COLOR, HIGHLIGHT_COLOR, grid, render_mesh, write_png
from teemesh.tee.execute import Seed

HERE = Path(__file__).resolve().parent

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", default="examples-out", help="output folder (default %(default)s)")
out = Path(parser.parse_args().out)
out.mkdir(parents=True, exist_ok=True)

loaded = teemesh.load_codebook(HERE / "boxes.codebook.json")
codebook = loaded.records
tower = f"%TEE 1.1\n%codebook sha256:{loaded.sha256} {len(codebook)}\n%seed pillow\nE0 E1\n"
program = teemesh.check(tower, codebook_size=len(codebook)).program
(out / "tower.tee").write_text(tower)

pictures = []
for name in ("cube", "creature"):
    mesh = teemesh.check_feq(*teemesh.read_mesh(HERE / f"{name}.obj")).mesh
    Q = mesh.V[mesh.F]
    normals = np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1])
    length = np.linalg.norm(normals, axis=1)
    face = int(np.argmax(normals[:, 2] / np.maximum(length, 1e-300)))       # the most upward face
    ref = int(mesh.F[face, 0])                    # a corner of the start patch orients the feature
    grown = teemesh.build(program, codebook, Seed(mesh, (face,), ref)).mesh
    print(f"{name}.obj: {mesh.n_faces} -> {grown.n_faces} faces (tower on face {face}, reference vertex {ref}), "
          f"FEQ: {teemesh.check_feq(grown.V, grown.F).feq}")
    teemesh.write_mesh(out / f"{name}_tower.obj", grown.V, grown.F, overwrite=True)
    colors = np.tile(BASE_COLOR, (grown.n_faces, 1))
    colors[mesh.n_faces:] = HIGHLIGHT_COLOR       # extrusion only appends faces
    pictures += [render_mesh(mesh.V, mesh.F, size=(240, 240)),
                 render_mesh(grown.V, grown.F, size=(240, 240), face_colors=colors)]
write_png(out / "add_feature.png", grid(pictures, 4, ["cube", "cube + tower", "creature", "creature + tower"]))
print(f"wrote {out / 'add_feature.png'}")

"""Build a mesh from a TEE program and its codebook, save it as OBJ and PNG.

    python examples/build_from_tee.py [--out DIR]

Runs examples/arm.tee (two boxes on the pillow, then an arm out of one side of
the second box) on the three-record codebook examples/boxes.codebook.json.
"""

import argparse
from pathlib import Path

import teemesh
from teemesh.render import render_mesh, write_png

HERE = Path(__file__).resolve().parent

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", default="examples-out", help="output folder (default %(default)s)")
out = Path(parser.parse_args().out)
out.mkdir(parents=True, exist_ok=True)

codebook = teemesh.load_codebook(HERE / "boxes.codebook.json").records
result = teemesh.check((HERE / "arm.tee").read_text(), codebook_size=len(codebook))
if not result.valid:
    raise SystemExit("\n".join(d.render("arm.tee") for d in result.diagnostics))
mesh = teemesh.build(result.program, codebook).mesh
print(f"arm.tee: {mesh.n_vertices} vertices, {mesh.n_faces} faces, FEQ: {teemesh.check_feq(mesh.V, mesh.F).feq}")
teemesh.write_mesh(out / "arm.obj", mesh.V, mesh.F, overwrite=True)
write_png(out / "arm.png", render_mesh(mesh.V, mesh.F, size=(320, 320)))
print(f"wrote {out / 'arm.obj'} and {out / 'arm.png'}")

"""Decompose an FEQ mesh into a TEE program, print it, and check the round trip.

    python examples/decompose_obj.py [MESH.obj] [--out DIR]

Default mesh: examples/creature.obj. Writes the program, its uncompressed
codebook (one record per extrusion) and the seed mesh into DIR.
"""

import argparse
from pathlib import Path

import teemesh
from teemesh.decomposition import compare_meshes
from teemesh.geometry.records import save_records

HERE = Path(__file__).resolve().parent

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("mesh", nargs="?", default=str(HERE / "creature.obj"))
parser.add_argument("--out", default="examples-out", help="output folder (default %(default)s)")
args = parser.parse_args()
out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)

report = teemesh.check_feq(*teemesh.read_mesh(args.mesh))
if not report.feq:
    raise SystemExit(f"{args.mesh}: not an FEQ mesh: {report.violation.message}")
dec = teemesh.decompose(report.mesh)                     # verified: it rebuilds the mesh exactly
text = teemesh.write(dec.program)
print(text, end="")
rebuilt = teemesh.build(dec.program, dec.codebook, dec.seed).mesh
cmp = compare_meshes(report.mesh, rebuilt, dec.vertex_map)
print(f"# {report.mesh.n_faces} faces, {len(dec.codebook)} extrusions; rebuilt: same connectivity "
      f"{cmp['same_connectivity']}, max error {cmp['max_error']:.2g}")
name = Path(args.mesh).stem
(out / f"{name}.tee").write_text(text)
save_records(out / f"{name}.npz", dec.codebook, meta={"source": str(args.mesh)})
teemesh.write_mesh(out / f"{name}.seed.obj", dec.seed.mesh.V, dec.seed.mesh.F, overwrite=True)

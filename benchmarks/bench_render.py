"""Rasteriser speed against face count (teemesh.render.render_mesh).

Meshes: Catmull-Clark levels of examples/creature.obj (88 faces, x4 per level),
rendered at 480 x 480 with 2x supersampling (the default) and edges drawn;
the best of ``--repeat`` runs is reported per mesh.

    python benchmarks/bench_render.py --quick      # up to ~2x10^4 faces
    python benchmarks/bench_render.py              # up to ~3.6x10^5 faces

The last line is ``RESULT key=value ...`` (``faces_<n>_s``: seconds per image).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from teemesh.mesh import QuadMesh, catmull_clark
from teemesh.mesh.io import read_mesh
from teemesh.render import render_mesh


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    V, F = read_mesh(Path(__file__).resolve().parents[1] / "examples" / "creature.obj")
    base = QuadMesh(V, F)
    results = {}
    for level in range(0, 4 if args.quick else 7):
        mesh = catmull_clark(base, level) if level else base
        best = float("inf")
        for _ in range(args.repeat):
            t = time.perf_counter()
            render_mesh(mesh.V, mesh.F)
            best = min(best, time.perf_counter() - t)
        results[mesh.n_faces] = best
        print(f"{mesh.n_faces:>8} faces: {best:.3f} s")
    print("RESULT " + " ".join(f"faces_{n}_s={t:.3f}" for n, t in results.items()))


if __name__ == "__main__":
    main()

"""Generated FEQ families: how many meshes decompose and rebuild exactly.

For each family of ``teemesh.datasets.FAMILIES``, meshes ``make_mesh(family,
mesh_seed(0, i))`` for ``i < N`` (the meshes of ``teemesh dataset FAMILY --seed
0``): faces, extrusions, the exact round-trip fraction (``decompose`` then
``build``, compared with ``compare_meshes``: same connectivity, error within
1e-6 of the bounding-box diagonal), generation and decomposition time per mesh,
and the first failure's message.

    python benchmarks/bench_datasets.py --quick      # 5 meshes per family
    python benchmarks/bench_datasets.py              # 50 meshes per family

The last line is ``RESULT key=value ...``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))

from teemesh.datasets import FAMILIES, make_mesh  # noqa: E402
from teemesh.datasets.manifest import mesh_seed  # noqa: E402
from teemesh.decomposition import compare_meshes, decompose  # noqa: E402
from teemesh.errors import TeemeshError  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="5 meshes per family")
    ap.add_argument("--n", type=int, default=None, help="meshes per family (default 50, --quick 5)")
    ap.add_argument("--families", default=",".join(sorted(FAMILIES)))
    args = ap.parse_args()
    n = args.n or (5 if args.quick else 50)
    result = {}
    for family in args.families.split(","):
        exact, faces, ext, t_gen, t_dec, first = 0, [], [], 0.0, 0.0, None
        for i in range(n):
            t0 = time.perf_counter()
            mesh, _ = make_mesh(family, mesh_seed(0, i))
            t1 = time.perf_counter()
            faces.append(mesh.n_faces)
            try:
                dec = decompose(mesh)
                ok = compare_meshes(mesh, dec.build().mesh, dec.vertex_maps[0])["exact"]
                ext.append(len(dec.codebook))
                error = None if ok else "rebuilt mesh differs"
            except TeemeshError as e:
                ok, error = False, e.message
            t_dec += time.perf_counter() - t1
            t_gen += t1 - t0
            exact += ok
            if error and first is None:
                first = f"{family}[{i}]: {error[:160]}"
        print(f"{family:11s} exact {exact}/{n}  faces {min(faces)}-{max(faces)}  extrusions "
              f"{min(ext, default=0)}-{max(ext, default=0)}  generate {1e3 * t_gen / n:.1f} ms/mesh  "
              f"decompose+build {t_dec / n:.2f} s/mesh" + (f"  first failure {first}" if first else ""), flush=True)
        result[f"{family}_exact"] = f"{exact}/{n}"
        result[f"{family}_faces"] = f"{min(faces)}-{max(faces)}"
    print("RESULT " + " ".join(f"{k}={v}" for k, v in result.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())

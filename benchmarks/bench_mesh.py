"""Halfedge build + face-loop enumeration + FEQ check on 10^4 .. 10^6 quads,
beside OpenMesh's vectorised build of the same mesh (when `openmesh` imports).

    python benchmarks/bench_mesh.py [--quick] [--repeats N]

Meshes: a random FEQ creature grown from the cube by extrusions, then
Catmull–Clark subdivided; face counts are within ~15% of the targets.
Prints a table and, last, one ``RESULT key=value ...`` line.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from teemesh.mesh import QuadMesh, catmull_clark, check_feq, face_loops, grow


def mesh_near(target: int, seed: int = 0) -> QuadMesh:
    """Grow a base of about ``target / 4^levels`` faces and subdivide it."""
    levels = max(0, int(np.floor(np.log(target / 300.0) / np.log(4))))
    base_target = target / 4**levels
    n = 1
    while grow(n, seed).mesh.n_faces < base_target:
        n += 1
    return catmull_clark(grow(n, seed).mesh, levels)


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="10^4 and 10^5 only, fewer repeats")
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args()
    targets = [10**4, 10**5] if args.quick else [10**4, 10**5, 10**6]
    repeats = args.repeats or (3 if args.quick else 5)
    try:
        import openmesh
    except ImportError:
        openmesh = None
    print(f"{'faces':>9} {'build s':>9} {'loops s':>9} {'feq s':>9} {'total s':>9} {'us/face':>8} "
          f"{'openmesh s':>10} {'ratio':>6}")
    result = {}
    for target in targets:
        mesh = mesh_near(target)
        V, F = mesh.V, mesh.F
        F32 = F.astype(np.int32)
        build = median_time(lambda: QuadMesh(V, F), repeats)
        loops = median_time(lambda: face_loops(mesh), repeats)
        total = median_time(lambda: check_feq(V, F), repeats)
        if not check_feq(V, F).feq:
            raise SystemExit("benchmark mesh is not FEQ")
        om = median_time(lambda: openmesh.PolyMesh(V, F32), repeats) if openmesh else float("nan")
        ratio = total / om if openmesh else float("nan")
        print(f"{mesh.n_faces:>9} {build:>9.4f} {loops:>9.4f} {total - build - loops:>9.4f} {total:>9.4f} "
              f"{1e6 * total / mesh.n_faces:>8.3f} {om:>10.4f} {ratio:>6.2f}")
        tag = f"1e{int(round(np.log10(target)))}"
        result[f"faces_{tag}"] = mesh.n_faces
        result[f"teemesh_s_{tag}"] = round(total, 4)
        result[f"openmesh_s_{tag}"] = round(om, 4)
        result[f"ratio_{tag}"] = round(ratio, 3)
        result[f"us_per_face_{tag}"] = round(1e6 * total / mesh.n_faces, 3)
    first, last = targets[0], targets[-1]
    tf, tl = (f"1e{int(round(np.log10(t)))}" for t in (first, last))
    result["growth_per_face"] = round(result[f"us_per_face_{tl}"] / result[f"us_per_face_{tf}"], 3)
    result["openmesh"] = "yes" if openmesh else "missing"
    print("RESULT " + " ".join(f"{k}={v}" for k, v in result.items()))


if __name__ == "__main__":
    main()

"""Do programs of one connectivity share their structure? TEE 1.0 against 1.1, two collapse orders.

Generated meshes (``teemesh.datasets.make_mesh``, the dataset generator's
meshes before rounding) of two families, hands (one connectivity) and trees
(several), are decomposed three ways:

- ``v10-area``: TEE 1.0 selections (the harmonic map of positions), leaves
  collapsed smallest area first (the paper's rule; the state before TEE 1.1);
- ``v11-area``: TEE 1.1 selections (the combinatorial map, SPEC.md 10.6);
- ``v11-faces``: TEE 1.1, leaves collapsed fewest faces first, so the whole
  program's structure depends on the connectivity alone.

Meshes are grouped by connectivity (equal face arrays). For each way: the
number of distinct *structures* (the program with every ``E<k>`` replaced by
``E``) summed over groups, against the number of groups (the ideal: one
structure per connectivity); sv words per extrusion (``gp P<n>``, each ``sv``
and its ids); tokens per face (body words). Every program must rebuild its
mesh exactly.

    python benchmarks/bench_structure.py --quick      # 6 hands, 6 trees
    python benchmarks/bench_structure.py              # 24 of each

The last line is ``RESULT key=value ...``.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
from collections import defaultdict

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))

from teemesh.datasets.families import make_mesh  # noqa: E402
from teemesh.decomposition import compare_meshes, decompose  # noqa: E402
from teemesh.tee.writer import write_step  # noqa: E402

WAYS = {"v10-area": ("1.0", "area"), "v11-area": ("1.1", "area"), "v11-faces": ("1.1", "faces")}


def sv_words(program) -> int:
    """Words of a program's selections: ``gp P<n>`` and each ``sv`` with its ids."""
    return sum(2 + sum(1 + len(loop) for loop in (sel.ids,) + tuple(sel.zoom))
               for stp in program.steps for sel in stp.selections)


def structure(program) -> str:
    """The body with every ``E<k>`` written ``E``."""
    return "\n".join(" ".join("E" if w.startswith("E") else w for w in write_step(s).split())
                     for s in program.steps)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--n", type=int, default=None, help="meshes per family (default 6 quick, 24 full)")
    a = ap.parse_args(argv)
    n = a.n if a.n is not None else (6 if a.quick else 24)
    res = {"mode": "quick" if a.quick else "full", "meshes_per_family": n}
    all_exact = True
    print(f"{'family':<8}{'way':<11}{'groups':>7}{'structures':>11}{'sv/ext':>8}{'tok/face':>9}{'exact':>7}")
    for family in ("hands", "trees"):
        meshes = [make_mesh(family, s)[0] for s in range(n)]
        group = [hashlib.sha256(m.F.tobytes()).hexdigest() for m in meshes]
        for way, (version, order) in WAYS.items():
            per_group, sv, ext, tok, faces, exact = defaultdict(set), 0, 0, 0, 0, True
            for g, m in zip(group, meshes):
                dec = decompose(m, version=version, collapse_order=order)
                exact &= compare_meshes(m, dec.rebuilt, dec.vertex_map, dec.face_map)["exact"]
                per_group[g].add(structure(dec.program))
                sv += sv_words(dec.program)
                ext += len(dec.extrusions)
                tok += sum(len(write_step(s).split()) for s in dec.program.steps)
                faces += m.n_faces
            all_exact &= exact
            distinct = sum(len(v) for v in per_group.values())
            print(f"{family:<8}{way:<11}{len(per_group):>7}{distinct:>11}{sv / ext:>8.2f}{tok / faces:>9.3f}"
                  f"{str(exact):>7}", flush=True)
            key = f"{family}_{way.replace('-', '_')}"
            res.update({f"{key}_groups": len(per_group), f"{key}_structures": distinct,
                        f"{key}_sv_per_ext": round(sv / ext, 3), f"{key}_tok_per_face": round(tok / faces, 3)})
    res["all_exact"] = int(all_exact)
    print("RESULT " + " ".join(f"{k}={v}" for k, v in res.items()))
    return 0 if all_exact else 1


if __name__ == "__main__":
    sys.exit(main())

"""Decomposition cost and TEE sequence length against face count.

Meshes: grown meshes (``grow(n, 0)``), Catmull-Clark levels of a grown mesh
(``grow(5, 1)``; each level multiplies faces by 4 and doubles the face loops,
so the decomposition gets more extrusions, not just more faces) and grid
boxes (``grid_box(n)``, ``6 n^2`` faces, ``3 (n - 1) + 1`` extrusions).

For each mesh: the analysis time (pass 1, the collapse search, with the
incremental loop bookkeeping), the whole decompose time (``verify=False``:
analysis and synthesis), the rebuild time (the executor on the program),
per-face cost of decompose and rebuild, the number of extrusions and of zoom
loops, and TEE tokens (whitespace-separated words of the program text,
header ``%`` lines and ``#`` comments excluded) per face and per triangle
(2 per quad) -- peers: MeshXL 9 tokens per triangle, MeshAnything V2 about
4-5. The growth exponents are least-squares slopes of log time against log
faces per family.

Before and after TEE 1.1 (SPEC.md 10.6): every mesh is also decomposed for the
TEE 1.0 selection map (the harmonic map of positions, ``version="1.0"``), and
both programs are measured: *sv words per extrusion* (the words of the
selections, ``gp P<n>`` and every ``sv`` with its ids, over the number of
extrusions) and tokens per face; both programs must rebuild the mesh exactly.

A case that cannot be decomposed is reported as FAILED; a case whose time,
extrapolated from the previous case of its family (as faces^1.5),
would exceed ``--budget`` seconds is skipped and marked so.

    python benchmarks/bench_decompose.py --quick      # ~50 .. 7x10^3 faces
    python benchmarks/bench_decompose.py              # up to ~10^5 faces (within the budget)

The last line is ``RESULT key=value ...``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))

import numpy as np  # noqa: E402

from teemesh.decompose import DecompositionError, compare_meshes, decompose  # noqa: E402
from teemesh.decompose.analysis import search  # noqa: E402
from teemesh.mesh import catmull_clark, grow  # noqa: E402
from teemesh.mesh.shapes import grid_box  # noqa: E402


def tee_tokens(text: str) -> int:
    return sum(len(ln.split()) for ln in text.splitlines()
               if ln.strip() and not ln.lstrip().startswith(("%", "#")))


def sv_words(program) -> int:
    """Words of a program's selections: ``gp P<n>`` and each ``sv`` with its ids."""
    return sum(2 + sum(1 + len(loop) for loop in (sel.ids,) + tuple(sel.zoom))
               for stp in program.steps for sel in stp.selections)


def cases(quick: bool):
    grown = [10, 30, 60] if quick else [10, 30, 60, 120, 240]
    levels = [1, 2, 3, 4] if quick else [1, 2, 3, 4, 5, 6]
    for n in grown:
        yield "grow", f"grow({n},0)", (lambda n=n: grow(n, 0).mesh)
    base = grow(5, 1).mesh

    def cc(level):
        m = base
        for _ in range(level):
            m = catmull_clark(m)
        return m

    for lv in levels:
        yield "cc", f"cc{lv}(grow(5,1))", (lambda lv=lv: cc(lv))
    for n in ([4, 8, 16, 32] if quick else [4, 8, 16, 32, 64, 128]):
        yield "grid", f"grid_box({n})", (lambda n=n: grid_box(n))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--budget", type=float, default=None,
                    help="seconds one decomposition may take (default 60 quick, 300 full)")
    a = ap.parse_args(argv)
    budget = a.budget if a.budget is not None else (60.0 if a.quick else 300.0)
    rows, last = [], {}
    print(f"{'mesh':<18}{'faces':>8}{'ext':>6}{'zoom':>6}{'pass1 s':>9}{'dec s':>9}{'us/face':>9}{'build s':>9}"
          f"{'us/face':>9}{'tokens':>8}{'tok/face':>9}{'tok/tri':>8}{'sv/ext':>8}{'1.0 sv/ext':>11}"
          f"{'1.0 tok/face':>13}  exact", flush=True)
    for fam, name, make in cases(a.quick):
        mesh = make()
        F = mesh.n_faces
        if fam in last:
            pf, pt = last[fam]
            pred = pt * (F / pf) ** 1.5
            if pred > budget:
                print(f"{name:<18}{F:>8}  skipped (predicted {pred:.0f} s > budget {budget:.0f} s)")
                rows.append((fam, F, None))
                continue
        t0 = time.perf_counter()
        search(mesh, 64)
        ta = time.perf_counter() - t0
        t0 = time.perf_counter()
        try:
            dec = decompose(mesh, verify=False)
        except DecompositionError as e:
            td = time.perf_counter() - t0
            print(f"{name:<18}{F:>8}  FAILED after {td:.1f} s: {e.message[:90]}", flush=True)
            rows.append((fam, F, "failed"))
            last[fam] = (F, td)
            continue
        td = time.perf_counter() - t0
        t0 = time.perf_counter()
        out = dec.build().mesh
        tb = time.perf_counter() - t0
        exact = compare_meshes(mesh, out, dec.vertex_map, dec.face_map)["exact"]
        tok = tee_tokens(dec.text)
        old = decompose(mesh, version="1.0", verify=False)
        exact = exact and compare_meshes(mesh, old.build().mesh, old.vertex_map, old.face_map)["exact"]
        sv, sv10 = sv_words(dec.program) / len(dec.extrusions), sv_words(old.program) / len(old.extrusions)
        tok10 = tee_tokens(old.text)
        last[fam] = (F, td)
        zoom = sum(len(sel.zoom) for stp in dec.program.steps for sel in stp.selections)
        rows.append((fam, F, dict(ext=len(dec.extrusions), ta=ta, td=td, tb=tb, tok=tok, exact=exact, sv=sv,
                                  sv10=sv10, tok10=tok10)))
        print(f"{name:<18}{F:>8}{len(dec.extrusions):>6}{zoom:>6}{ta:>9.3f}{td:>9.3f}{1e6 * td / F:>9.0f}{tb:>9.3f}"
              f"{1e6 * tb / F:>9.0f}{tok:>8}{tok / F:>9.3f}{tok / (2 * F):>8.3f}{sv:>8.2f}{sv10:>11.2f}"
              f"{tok10 / F:>13.3f}  {exact}", flush=True)
    done = [r for r in rows if isinstance(r[2], dict)]
    big = max(done, key=lambda r: r[1])
    ccs = [r for r in done if r[0] == "cc"]
    grs = [r for r in done if r[0] == "grow"]
    gbs = [r for r in done if r[0] == "grid"]

    def slope(rs, key="td"):
        rs = [r for r in rs if r[1] >= 100]          # below 10^2 faces fixed costs dominate
        if len(rs) < 2:
            return "na"
        return round(float(np.polyfit(np.log([r[1] for r in rs]), np.log([r[2][key] for r in rs]), 1)[0]), 2)

    fail_faces = [r[1] for r in rows if r[2] == "failed"]
    res = dict(
        mode="quick" if a.quick else "full",
        cases=len(done), skipped=sum(r[2] is None for r in rows), failed=sum(r[2] == "failed" for r in rows),
        all_exact=int(all(r[2]["exact"] for r in done)),
        max_faces=big[1], max_faces_dec_s=round(big[2]["td"], 3), max_faces_build_s=round(big[2]["tb"], 3),
        dec_us_per_face_max=round(1e6 * big[2]["td"] / big[1]),
        dec_exp_grow=slope(grs), dec_exp_cc=slope(ccs), dec_exp_grid=slope(gbs),
        pass1_exp_cc=slope(ccs, "ta"), pass1_exp_grid=slope(gbs, "ta"),
        build_exp_cc=slope(ccs, "tb"), build_exp_grid=slope(gbs, "tb"),
        min_failed_faces=min(fail_faces) if fail_faces else "none",
        tok_per_face_grow=round(float(np.mean([r[2]["tok"] / r[1] for r in grs])), 3) if grs else "na",
        tok_per_tri_grow=round(float(np.mean([r[2]["tok"] / (2 * r[1]) for r in grs])), 3) if grs else "na",
        tok_per_face_cc_max=round(ccs[-1][2]["tok"] / ccs[-1][1], 3) if ccs else "na",
        tok_per_face_grid_max=round(gbs[-1][2]["tok"] / gbs[-1][1], 3) if gbs else "na",
        sv_per_ext=round(float(np.mean([r[2]["sv"] for r in done])), 3),
        sv_per_ext_v10=round(float(np.mean([r[2]["sv10"] for r in done])), 3),
        tok_per_face=round(float(np.mean([r[2]["tok"] / r[1] for r in done])), 3),
        tok_per_face_v10=round(float(np.mean([r[2]["tok10"] / r[1] for r in done])), 3),
    )
    print("RESULT " + " ".join(f"{k}={v}" for k, v in res.items()))


if __name__ == "__main__":
    main()

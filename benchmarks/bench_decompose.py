"""Decomposition cost and TEE sequence length against face count.

Meshes: grown meshes (``grow(n, 0)``), a generated hand (``make_mesh("hands", 0)``,
214 faces), Catmull-Clark levels of a grown mesh (``grow(5, 1)``; each level
multiplies faces by 4 and doubles the face loops, so the decomposition gets more
extrusions, not just more faces) and grid boxes (``grid_box(n)``, ``6 n^2``
faces, ``3 (n - 1) + 1`` extrusions); ``--huge`` adds the opt-in 10^5 .. 10^6
face cases (Catmull-Clark levels 6 and 7 of ``grow(5, 1)``, 106,496 and 425,984
faces, and level 7 of ``grow(12, 1)``: 1,015,808 faces).

Each case runs in a fresh forked process, so its peak RSS is its own. For each
mesh: the analysis time (pass 1, the collapse search, with the incremental
loop bookkeeping; run alone up to 10^5 faces, above that its share of the first
decomposition, which runs it anyway), the whole decompose time (``decompose(mesh)`` as a user
runs it: analysis, synthesis and verification; the median of ``--repeat``
runs), its split into phases (analysis = the collapse search; records =
``record_extrusion`` and the placement of the record; encoding = the selections:
``encode_faces``, the patch indexes, remembering and the executor's
``select``; verification = the correspondence checks and ``compare_meshes``;
the rest is bookkeeping), the rebuild time (the executor on the program,
limits raised for the huge cases), the process's peak RSS, per-face cost of
decompose and rebuild, the number of extrusions and of zoom loops, and TEE
tokens (whitespace-separated words of the program text, header ``%`` lines and
``#`` comments excluded) per face and per triangle (2 per quad) -- peers:
MeshXL 9 tokens per triangle, MeshAnything V2 about 4-5. ``base/F`` is the size
of the output: the base-patch faces the records hold, summed over the extrusions,
per face of the mesh (it grows as F^0.5 over Catmull-Clark levels and grid boxes,
so the records as F^1.5); ``us/base`` is the decomposition's time per recorded
base face. The growth exponents are least-squares slopes of log time (or of the
recorded base faces: ``base_exp_*``) against log faces per family (meshes of at
least 100 faces).

Before and after TEE 1.1 (SPEC.md 10.6): every mesh (below 10^5 faces) is also
decomposed for the TEE 1.0 selection map (``version="1.0"``), and both programs
are measured: *sv words per extrusion* (the words of the selections, ``gp P<n>``
and every ``sv`` with its ids, over the number of extrusions) and tokens per
face; both programs must rebuild the mesh exactly.

Peer: when ``pygel3d`` is importable (it is not a dependency), the same meshes
are taken down to the 2-face pillow by PyGEL3D's ``hmesh.kill_face_loop`` (one
loop per call, the one around the smallest patch: pass 1 alone, no program) in
the same process, and timed.

A case that cannot be decomposed is reported as FAILED; a case whose time,
extrapolated from the previous case of its family (as faces^1.5), would exceed
``--budget`` seconds is skipped and marked so.

    python benchmarks/bench_decompose.py --quick      # ~50 .. 1.7x10^3 faces, under a minute
    python benchmarks/bench_decompose.py              # up to ~10^5 faces (within the budget)
    python benchmarks/bench_decompose.py --huge       # also 10^5 .. 10^6 faces (hours)
    python benchmarks/bench_decompose.py --huge --only cc6 --no-peers   # one case
    python benchmarks/bench_decompose.py --huge --only "grow(12" --no-peers --repeat 1   # 10^6 faces

With ``TEEMESH_THREADS=2`` the package runs a record beside its placement and remembers a patch
while the cap is placed, in a second thread (``teemesh.background``, opt-in; ``threads=2`` in the
RESULT line). The last line is ``RESULT key=value ...``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import importlib.util
import multiprocessing
import os
import resource
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))

import numpy as np  # noqa: E402

from teemesh import background  # noqa: E402
from teemesh.decomposition import DecompositionError, compare_meshes, decompose  # noqa: E402
from teemesh.decomposition import core as _core  # noqa: E402
from teemesh.decomposition import synthesize as _synth  # noqa: E402
from teemesh.decomposition.analysis import search  # noqa: E402
from teemesh.geometry import harmonic, patches  # noqa: E402
from teemesh.mesh import catmull_clark, grow  # noqa: E402
from teemesh.mesh.shapes import grid_box  # noqa: E402
from teemesh.tee import execute as _ex  # noqa: E402
from teemesh.tee.limits import Limits  # noqa: E402

#: Limits for rebuilding the huge cases (the defaults refuse builds of more than 2x10^7 face-steps).
BIG = Limits(max_build_work=10**13, max_output_faces=10**8)
#: Functions timed as each phase (they do not call one another): those :mod:`teemesh.decomposition.core`
#: (``search``) and :mod:`teemesh.decomposition.synthesize` call, and two of the executor's (``_ex.``).
#: A record made in the background thread beside its placement counts in full, so with the thread
#: the shares can add up to more than 100%.
PHASES = {"analysis": ("search",), "records": ("record_extrusion", "prepare_placement", "place_record"),
          "encoding": ("encode_faces", "PatchIndex", "_ex.remember_rows", "_ex.select"),
          "verification": ("compare_meshes", "step_correspondence")}


def _mean(values: list):
    """The mean rounded to 3 digits, ``"na"`` for no values (the 10^5-face cases have no TEE 1.0 row)."""
    return round(float(np.mean(values)), 3) if values else "na"


def tee_tokens(text: str) -> int:
    return sum(len(ln.split()) for ln in text.splitlines()
               if ln.strip() and not ln.lstrip().startswith(("%", "#")))


def sv_words(program) -> int:
    """Words of a program's selections: ``gp P<n>`` and each ``sv`` with its ids."""
    return sum(2 + sum(1 + len(loop) for loop in (sel.ids,) + tuple(sel.zoom))
               for stp in program.steps for sel in stp.selections)


def make(spec):
    """The mesh of a case ``(kind, parameter)``."""
    kind, p = spec
    if kind == "grow":
        return grow(p, 0).mesh
    if kind == "hand":
        from teemesh.datasets import make_mesh
        return make_mesh("hands", p)[0]
    if kind in ("cc", "cc12"):
        m = grow(5, 1).mesh if kind == "cc" else grow(12, 1).mesh
        for _ in range(p):
            m = catmull_clark(m)
        return m
    return grid_box(p)


def cases(quick: bool, huge: bool):
    """``(family, name, spec)`` in increasing size per family."""
    for n in ([10, 30, 60] if quick else [10, 30, 60, 120, 240]):
        yield "grow", f"grow({n},0)", ("grow", n)
    yield "hand", "hands #0", ("hand", 0)
    for lv in ([1, 2, 3] if quick else [1, 2, 3, 4, 5] + ([6, 7] if huge else [])):
        yield "cc", f"cc{lv}(grow(5,1))", ("cc", lv)
    if huge:
        yield "cc", "cc7(grow(12,1))", ("cc12", 7)
    for n in ([4, 8, 16] if quick else [4, 8, 16, 32, 64, 128]):
        yield "grid", f"grid_box({n})", ("grid", n)


class _PhaseClock:
    """Inclusive time of the :data:`PHASES` functions while patched into the modules that call them."""

    def __init__(self):
        self.t = dict.fromkeys(PHASES, 0.0)
        self._saved = []

    def __enter__(self):
        for phase, names in PHASES.items():
            for name in names:
                if name.startswith("_ex."):
                    mods, attr = (_ex,), name[4:]
                else:
                    mods, attr = tuple(m for m in (_core, _synth) if hasattr(m, name)), name
                for mod in mods:
                    fn = getattr(mod, attr)
                    self._saved.append((mod, attr, fn))
                    setattr(mod, attr, self._timed(phase, fn))
        return self

    def _timed(self, phase, fn):
        def run(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.t[phase] += time.perf_counter() - t0
        return run

    def __exit__(self, *exc):
        for mod, attr, fn in self._saved:
            setattr(mod, attr, fn)


def _pygel(mesh) -> dict | None:
    """PyGEL3D's ``kill_face_loop`` down to 2 faces: seconds and loops killed (``None`` without pygel3d)."""
    try:
        from pygel3d import hmesh
    except ImportError:
        return None
    from teemesh.mesh.io import write_mesh

    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "m.obj")
        write_mesh(path, mesh.V, mesh.F)
        g = hmesh.load(path)
        out = os.dup(1)
        os.dup2(os.open(os.devnull, os.O_WRONLY), 1)          # GEL prints each loop's area
        try:
            t0, kills = time.perf_counter(), 0
            while len(g.faces()) > 2 and kills < 4 * mesh.n_faces:
                before = len(g.faces())
                hmesh.kill_face_loop(g)
                kills += 1
                if len(g.faces()) == before:
                    break
            t = time.perf_counter() - t0
        finally:
            os.dup2(out, 1)
            os.close(out)
        return {"s": t, "kills": kills, "pillow": len(g.faces()) == 2}


def forget() -> None:
    """Let go of the maps and smoothing systems kept from earlier calls, so that a run is timed as in
    a new process (a repeated decomposition, or the rebuild after it, would find its patches' maps)."""
    harmonic.clear_combinatorial_memo()
    patches.clear_smoothing_memo()


def run_case(spec, repeat: int, peers: bool) -> dict:
    """Measure one case (in its own process)."""
    mesh = make(spec)
    F = mesh.n_faces
    ta = None
    if F <= 10**5:                      # pass 1 alone; above, its share of the first run (minutes at 10^6)
        t0 = time.perf_counter()
        search(mesh, 64)
        ta = time.perf_counter() - t0
    times = []
    try:
        for i in range(repeat):
            forget()
            t0 = time.perf_counter()
            if i == 0:
                with _PhaseClock() as clock:
                    dec = decompose(mesh)
            else:
                decompose(mesh)
            times.append(time.perf_counter() - t0)
    except DecompositionError as e:
        return {"faces": F, "failed": e.message[:90], "td": time.perf_counter() - t0}
    td = statistics.median(times)
    ta = clock.t["analysis"] if ta is None else ta
    forget()
    t0 = time.perf_counter()
    out = _ex.build(dec.program, dec.codebook, dec.seed, limits=BIG).mesh
    tb = time.perf_counter() - t0
    exact = compare_meshes(mesh, out, dec.vertex_map, dec.face_map)["exact"]
    tok = tee_tokens(dec.text)
    zoom = sum(len(sel.zoom) for stp in dec.program.steps for sel in stp.selections)
    row = dict(faces=F, ext=len(dec.extrusions), zoom=zoom, ta=ta, td=td, tb=tb, tok=tok, exact=exact,
               sv=sv_words(dec.program) / len(dec.extrusions), phases={k: v / times[0] for k, v in clock.t.items()},
               base=sum(len(e.base_faces) for e in dec.extrusions))
    del dec, out
    if F < 10**5:
        old = decompose(mesh, version="1.0", verify=False)
        row["exact"] = exact and compare_meshes(mesh, _ex.build(old.program, old.codebook, old.seed).mesh,
                                                old.vertex_map, old.face_map)["exact"]
        row["sv10"], row["tok10"] = sv_words(old.program) / len(old.extrusions), tee_tokens(old.text)
    row["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    row["pygel"] = _pygel(mesh) if peers else None
    return row


def _in_child(spec, repeat: int, peers: bool) -> dict:
    ctx = multiprocessing.get_context("fork")
    with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        try:
            return pool.submit(run_case, spec, repeat, peers).result()
        except cf.process.BrokenProcessPool:               # a peer that aborts takes the child with it
            if not peers:
                raise
    row = _in_child(spec, repeat, False)
    row["pygel"] = {"s": float("nan"), "kills": 0, "pillow": False, "crashed": True}
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--huge", action="store_true", help="also the 10^5 .. 10^6 face cases (opt-in; hours)")
    ap.add_argument("--repeat", type=int, default=None, help="decompose runs per case, median (default 1 quick, 3 full)")
    ap.add_argument("--no-peers", action="store_true", help="do not time PyGEL3D even when it is importable")
    ap.add_argument("--only", metavar="TEXT", default=None,
                    help="run only the cases whose name contains TEXT (e.g. --huge --only cc6)")
    ap.add_argument("--budget", type=float, default=None,
                    help="seconds one decomposition may take (default 20 quick, 300 full, 1800 huge)")
    a = ap.parse_args(argv)
    budget = a.budget if a.budget is not None else (20.0 if a.quick else 1800.0 if a.huge else 300.0)
    repeat = a.repeat or (1 if a.quick else 3)
    peers = not a.no_peers and importlib.util.find_spec("pygel3d") is not None
    rows, last = [], {}
    print(f"{'mesh':<18}{'faces':>8}{'ext':>6}{'zoom':>6}{'pass1 s':>9}{'dec s':>9}{'us/face':>9}{'build s':>9}"
          f"{'us/face':>9}{'RSS MB':>8}{'tokens':>8}{'tok/face':>9}{'tok/tri':>8}{'sv/ext':>8}{'1.0 sv/ext':>11}"
          f"{'1.0 tok/face':>13}{'base/F':>8}{'us/base':>8}  {'phases a/r/e/v %':<17}{'pygel s':>8}  exact",
          flush=True)
    for fam, name, spec in cases(a.quick, a.huge):
        if a.only is not None and a.only not in name:
            continue
        if fam in last:
            pf, pt = last[fam]
            F = make(spec).n_faces if spec[0] != "grid" else 6 * spec[1] ** 2
            pred = pt * (F / pf) ** 1.5
            if pred > budget:
                print(f"{name:<18}{F:>8}  skipped (predicted {pred:.0f} s > budget {budget:.0f} s)")
                rows.append((fam, F, None))
                continue
        r = _in_child(spec, repeat, peers)
        F = r["faces"]
        last[fam] = (F, r["td"])
        if "failed" in r:
            print(f"{name:<18}{F:>8}  FAILED after {r['td']:.1f} s: {r['failed']}", flush=True)
            rows.append((fam, F, "failed"))
            continue
        rows.append((fam, F, r))
        ph = "/".join(f"{100 * r['phases'][k]:.0f}" for k in PHASES)
        pg = f"{r['pygel']['s']:>8.3f}" if r["pygel"] else f"{'-':>8}"
        sv10 = f"{r['sv10']:>11.2f}{r['tok10'] / F:>13.3f}" if "sv10" in r else f"{'-':>11}{'-':>13}"
        print(f"{name:<18}{F:>8}{r['ext']:>6}{r['zoom']:>6}{r['ta']:>9.3f}{r['td']:>9.3f}{1e6 * r['td'] / F:>9.0f}"
              f"{r['tb']:>9.3f}{1e6 * r['tb'] / F:>9.0f}{r['rss_mb']:>8.0f}{r['tok']:>8}{r['tok'] / F:>9.3f}"
              f"{r['tok'] / (2 * F):>8.3f}{r['sv']:>8.2f}{sv10}{r['base'] / F:>8.2f}{1e6 * r['td'] / r['base']:>8.0f}"
              f"  {ph:<17}{pg}  {r['exact']}", flush=True)
    if not rows:
        ap.error(f"no case name contains {a.only!r}")
    done = [r for r in rows if isinstance(r[2], dict)]
    if not done:
        print("RESULT cases=0 failed=%d" % sum(r[2] == "failed" for r in rows))
        return
    big = max(done, key=lambda r: r[1])
    fams = {f: [r for r in done if r[0] == f] for f in ("grow", "cc", "grid", "hand")}
    grs, ccs, gbs = fams["grow"], fams["cc"], fams["grid"]

    def slope(rs, key="td"):
        rs = [r for r in rs if r[1] >= 100]          # below 10^2 faces fixed costs dominate
        if len(rs) < 2:
            return "na"
        return round(float(np.polyfit(np.log([r[1] for r in rs]), np.log([r[2][key] for r in rs]), 1)[0]), 2)

    def near(faces):
        """The decompose time of the case closest to ``faces`` faces (within a factor 1.5)."""
        r = min(done, key=lambda r: abs(np.log(r[1] / faces)))
        return round(r[2]["td"], 3) if abs(np.log(r[1] / faces)) < np.log(1.5) else "na"

    fail_faces = [r[1] for r in rows if r[2] == "failed"]
    pg = [r for r in done if r[2]["pygel"] and r[2]["pygel"].get("pillow")]
    res = dict(
        mode="huge" if a.huge else "quick" if a.quick else "full",
        cases=len(done), skipped=sum(r[2] is None for r in rows), failed=sum(r[2] == "failed" for r in rows),
        all_exact=int(all(r[2]["exact"] for r in done)),
        max_faces=big[1], max_faces_dec_s=round(big[2]["td"], 3), max_faces_build_s=round(big[2]["tb"], 3),
        dec_us_per_face_max=round(1e6 * big[2]["td"] / big[1]),
        dec_exp_grow=slope(grs), dec_exp_cc=slope(ccs), dec_exp_grid=slope(gbs),
        pass1_exp_cc=slope(ccs, "ta"), pass1_exp_grid=slope(gbs, "ta"),
        build_exp_cc=slope(ccs, "tb"), build_exp_grid=slope(gbs, "tb"),
        base_exp_cc=slope(ccs, "base"), base_exp_grid=slope(gbs, "base"),
        max_faces_base_per_face=round(big[2]["base"] / big[1], 2),
        max_faces_dec_us_per_base=round(1e6 * big[2]["td"] / big[2]["base"]),
        min_failed_faces=min(fail_faces) if fail_faces else "none",
        tok_per_face_grow=round(float(np.mean([r[2]["tok"] / r[1] for r in grs])), 3) if grs else "na",
        tok_per_tri_grow=round(float(np.mean([r[2]["tok"] / (2 * r[1]) for r in grs])), 3) if grs else "na",
        tok_per_face_cc_max=round(ccs[-1][2]["tok"] / ccs[-1][1], 3) if ccs else "na",
        tok_per_face_grid_max=round(gbs[-1][2]["tok"] / gbs[-1][1], 3) if gbs else "na",
        sv_per_ext=round(float(np.mean([r[2]["sv"] for r in done])), 3),
        sv_per_ext_v10=_mean([r[2]["sv10"] for r in done if "sv10" in r[2]]),
        tok_per_face=round(float(np.mean([r[2]["tok"] / r[1] for r in done])), 3),
        tok_per_face_v10=_mean([r[2]["tok10"] / r[1] for r in done if "tok10" in r[2]]),
        repeat=repeat, threads=2 if background.enabled() else 1,
        hand_dec_s=round(fams["hand"][0][2]["td"], 3) if fams["hand"] else "na",
        dec_s_360=near(360), dec_s_1440=near(1440),
        peak_rss_mb_max=round(max(r[2]["rss_mb"] for r in done)),
        max_faces_rss_mb=round(big[2]["rss_mb"]),
        **{f"max_faces_phase_{k}": round(v, 3) for k, v in big[2]["phases"].items()},
        pygel_cases=len(pg),
        pygel_max_faces_s=round(max(pg, key=lambda r: r[1])[2]["pygel"]["s"], 3) if pg else "na",
        pygel_exp=slope([(f, n, {"td": r["pygel"]["s"]}) for f, n, r in pg if f == "cc"]) if pg else "na",
    )
    print("RESULT " + " ".join(f"{k}={v}" for k, v in res.items()))


if __name__ == "__main__":
    main()

"""What the background thread saves: one large step, and a whole round trip, with and without it.

    python benchmarks/bench_threads.py            # a 62,500-face step; Catmull-Clark 6 of grow(2, 1) (57,344 faces)
    python benchmarks/bench_threads.py --quick    # a 10,000-face step; Catmull-Clark 5 (14,336 faces)

1. *Step*: the base patch is one side of ``grid_box(n)`` (``n^2`` faces). The executor's pair --
   ``prepare_placement`` and ``remember`` of the extended base patch -- and the decomposition's
   pair -- ``record_extrusion`` of the patch's loop and ``prepare_placement`` -- are timed run one
   after the other and with the second in the background thread (the package's own arrangement),
   medians of ``--repeat``; the smoothing memo is cleared before each run.
2. *Round trip*: ``decompose(mesh)`` and ``execute.build`` of its program in two fresh processes,
   ``TEEMESH_THREADS=1`` (the default) and ``2``; both must give the same program, records and rebuilt
   mesh (a checksum of the bytes is compared).

The peer is the package itself with one thread, in the same run. Ends with one ``RESULT`` line.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import multiprocessing
import os
import statistics
import time

import numpy as np

from bench_decompose import BIG, forget         # the huge cases' build limits (and the package path)
from teemesh import background
from teemesh.decomposition import compare_meshes, decompose
from teemesh.geometry.records import prepare_placement, record_extrusion, records_checksum
from teemesh.mesh import catmull_clark, grow
from teemesh.mesh.extrude import extrude, patch_boundary
from teemesh.mesh.shapes import grid_box
from teemesh.tee import execute as _ex
from teemesh.tee.writer import write


def _top(n: int):
    """``grid_box(n)``, its top side (a disk of ``n^2`` faces) and a reference vertex of its boundary."""
    mesh = grid_box(n)
    z = mesh.V[mesh.F].mean(axis=1)[:, 2]
    faces = np.flatnonzero(z > z.max() - 1e-9)
    _, bnd = patch_boundary(mesh, faces)
    return mesh, faces, int(mesh.tail(bnd[0]))


def _timed(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        forget()
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def step_pairs(n: int, repeat: int) -> dict:
    """Seconds of the two pairs on the top of ``grid_box(n)``, one after the other and overlapped."""
    mesh, faces, ref = _top(n)
    ext = extrude(mesh, faces)
    ext_faces = np.sort(np.concatenate([ext.cap_faces, ext.loop.faces]))

    def exe_seq():
        prepare_placement(mesh, faces, ref)
        _ex.remember(ext.mesh, ext_faces, ref)

    def exe_par():
        job = []
        prepare_placement(mesh, faces, ref, extruded=lambda r: job.append(background.submit(_ex.remember, r.mesh,
                                                                                              ext_faces, ref)))
        job[0].result()

    def rec():                      # the decomposition's record: the loop the extrusion made (its cap rail b)
        return record_extrusion(ext.mesh, ext.loop, cap_side="b")

    def dec_seq():
        rec()
        prepare_placement(mesh, faces, ref)

    def dec_par():
        job = background.submit(rec)
        prepare_placement(mesh, faces, ref)
        job.result()

    assert len(rec()[2]) == len(faces)                     # (warm-up, and the cap side is right)
    out = {}
    for name, fn in (("exe_seq", exe_seq), ("exe_par", exe_par), ("dec_seq", dec_seq), ("dec_par", dec_par)):
        out[name] = _timed(fn, repeat)
    return out


def round_trip(level: int) -> dict:
    """Decompose and rebuild Catmull-Clark ``level`` of ``grow(2, 1)`` (in this process)."""
    mesh = catmull_clark(grow(2, 1).mesh, level)
    t0 = time.perf_counter()
    dec = decompose(mesh)
    td = time.perf_counter() - t0
    forget()
    t0 = time.perf_counter()
    out = _ex.build(dec.program, dec.codebook, dec.seed, limits=BIG).mesh
    tb = time.perf_counter() - t0
    h = hashlib.sha256(write(dec.program).encode())
    h.update(records_checksum(dec.codebook).encode())
    h.update(out.V.tobytes())
    h.update(out.F.tobytes())
    return {"faces": mesh.n_faces, "td": td, "tb": tb, "sha": h.hexdigest()[:16],
            "exact": compare_meshes(mesh, out, dec.vertex_map, dec.face_map)["exact"]}


def _with_threads(value: str, fn, *args):
    """``fn(*args)`` in a fresh forked process with ``TEEMESH_THREADS`` set to ``value``."""
    saved = os.environ.pop("TEEMESH_THREADS", None)
    os.environ["TEEMESH_THREADS"] = value
    try:
        with cf.ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork")) as pool:
            return pool.submit(fn, *args).result()
    finally:
        os.environ.pop("TEEMESH_THREADS", None)
        if saved is not None:
            os.environ["TEEMESH_THREADS"] = saved


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 10,000-face step and Catmull-Clark level 5")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each step pair (median)")
    a = ap.parse_args(argv)
    if len(os.sched_getaffinity(0)) < 2:
        print("one CPU: the background thread is off")
        print("RESULT cpus=1")
        return
    n, level = (100, 5) if a.quick else (250, 6)
    s = _with_threads("2", step_pairs, n, a.repeat)
    print(f"step on {n * n} faces: executor {s['exe_seq']:.3f} s one after the other, {s['exe_par']:.3f} s "
          f"overlapped ({s['exe_seq'] / s['exe_par']:.2f}x); decomposition {s['dec_seq']:.3f} s, "
          f"{s['dec_par']:.3f} s ({s['dec_seq'] / s['dec_par']:.2f}x)", flush=True)
    one = _with_threads("1", round_trip, level)
    two = _with_threads("2", round_trip, level)
    print(f"round trip of Catmull-Clark {level} of grow(2, 1), {one['faces']} faces: decompose {one['td']:.1f} s "
          f"with one thread, {two['td']:.1f} s with two ({one['td'] / two['td']:.2f}x); rebuild {one['tb']:.1f} s, "
          f"{two['tb']:.1f} s ({one['tb'] / two['tb']:.2f}x); same bytes {one['sha'] == two['sha']}", flush=True)
    print(f"RESULT step_faces={n * n} exe_step_ratio={s['exe_seq'] / s['exe_par']:.2f} "
          f"dec_step_ratio={s['dec_seq'] / s['dec_par']:.2f} faces={one['faces']} dec_1_s={one['td']:.1f} "
          f"dec_2_s={two['td']:.1f} dec_ratio={one['td'] / two['td']:.2f} build_1_s={one['tb']:.1f} "
          f"build_2_s={two['tb']:.1f} build_ratio={one['tb'] / two['tb']:.2f} "
          f"same_bytes={int(one['sha'] == two['sha'])} exact={int(one['exact'] and two['exact'])}")


if __name__ == "__main__":
    main()

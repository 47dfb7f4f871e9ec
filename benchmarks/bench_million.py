"""The 10^6-face round trip with its memory over time: decompose, rebuild, compare.

    python benchmarks/bench_million.py            # Catmull-Clark 7 of grow(12, 1): 1,015,808 faces (about 45 minutes
                                                  # with TEEMESH_THREADS=2)
    python benchmarks/bench_million.py --quick    # level 4: 15,872 faces (seconds)
    python benchmarks/bench_million.py --png million.png   # and the RSS and progress over time as a PNG

The same calls as ``bench_decompose.py --huge --only "grow(12" --no-peers --repeat 1``
(``decompose(mesh)``, ``execute.build`` of its program with the huge cases' limits,
``compare_meshes``) in this process, with its RSS sampled every half second and printed, with
the time, the patches held and the patches mapped again (let go by the held-patch budget and read
later), every ``--every`` extrusions of pass 2. There is no peer: PyGEL3D's loop collapse is
infeasible at this size (``bench_decompose.py``). Ends with one ``RESULT key=value ...`` line.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import threading
import time

from bench_decompose import BIG, forget         # the huge cases' build limits (and the package path)
from teemesh import background
from teemesh.render import write_png
from teemesh.decomposition import compare_meshes, decompose
from teemesh.decomposition import synthesize as syn
from teemesh.mesh import catmull_clark, grow
from teemesh.tee import execute as _ex


def rss_gb() -> float:
    """This process's resident set (GB), from ``/proc/self/status``."""
    with open("/proc/self/status") as fh:
        return int(fh.read().split("VmRSS:")[1].split()[0]) / 1e6


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="Catmull-Clark level 4 instead of 7")
    ap.add_argument("--every", type=int, default=50, help="extrusions between progress lines")
    ap.add_argument("--png", metavar="PATH", help="also draw the RSS and the extrusions done over time (a new file)")
    a = ap.parse_args(argv)
    if a.png and os.path.exists(a.png):             # (checked before the hours of the run, not after)
        ap.error(f"--png {a.png}: the file exists (give a new path)")
    if a.png and importlib.util.find_spec("matplotlib") is None:
        ap.error("--png needs matplotlib (pip install -e '.[plot]')")
    level = 4 if a.quick else 7
    mesh = catmull_clark(grow(12, 1).mesh, level)
    peak = [rss_gb()]
    start = time.perf_counter()
    samples, done = [], []              # (s, RSS GB) every half second; (s, extrusions synthesised)

    def watch():
        while True:
            r = rss_gb()
            peak[0] = max(peak[0], r)
            samples.append((time.perf_counter() - start, r))
            time.sleep(0.5)

    threading.Thread(target=watch, daemon=True).start()
    print(f"Catmull-Clark {level} of grow(12, 1): {mesh.n_faces} faces", flush=True)
    t0 = time.perf_counter()
    step, remembered = syn.Synthesis.step, syn.Synthesis.remembered
    mapped, again = set(), [0, 0]        # extrusions whose patch was mapped; patches mapped again, their faces

    def reported(self, j, col):
        step(self, j, col)
        done.append((time.perf_counter() - start, j))
        if j % a.every == 0:
            print(f"extrusion {j}: {time.perf_counter() - t0:.0f} s, RSS {rss_gb():.2f} GB (peak {peak[0]:.2f}), "
                  f"{len(self.memory)} patches held, {again[0]} mapped again ({again[1]} faces)", flush=True)

    def counted(self, p):
        if p not in self.memory:
            if p in mapped:
                again[0] += 1
                again[1] += len(self.states[p][0])
            mapped.add(p)
        return remembered(self, p)

    syn.Synthesis.step, syn.Synthesis.remembered = reported, counted
    try:
        dec = decompose(mesh)
    finally:
        syn.Synthesis.step, syn.Synthesis.remembered = step, remembered
    td, peak_dec = time.perf_counter() - t0, peak[0]
    marks = [(time.perf_counter() - start, "decomposed")]
    base = sum(len(e.base_faces) for e in dec.extrusions)
    print(f"decompose {td:.1f} s, {len(dec.extrusions)} extrusions, peak RSS {peak_dec:.2f} GB", flush=True)
    forget()
    t0 = time.perf_counter()
    out = _ex.build(dec.program, dec.codebook, dec.seed, limits=BIG).mesh
    tb = time.perf_counter() - t0
    marks.append((time.perf_counter() - start, "rebuilt"))
    exact = compare_meshes(mesh, out, dec.vertex_map, dec.face_map)["exact"]
    print(f"rebuild {tb:.1f} s, exact {exact}, peak RSS {peak[0]:.2f} GB", flush=True)
    print(f"RESULT faces={mesh.n_faces} extrusions={len(dec.extrusions)} base_faces={base} decompose_s={td:.1f} "
          f"rebuild_s={tb:.1f} exact={int(exact)} peak_rss_decompose_gb={peak_dec:.2f} peak_rss_gb={peak[0]:.2f} "
          f"tokens={len(dec.text.split())} us_per_base={1e6 * td / base:.0f} mapped_again={again[0]} "
          f"mapped_again_faces={again[1]} threads={2 if background.enabled() else 1}")
    if a.png:
        title = f"Catmull-Clark {level} of grow(12, 1), {mesh.n_faces:,} faces, {2 if background.enabled() else 1} thread(s)"
        write_png(a.png, _figure(samples, done, marks, title), overwrite=False)
        print(f"wrote {a.png}")


def _figure(samples: list, done: list, marks: list, title: str):
    """The RSS and the extrusions synthesised over time: ``(H, W, 3) uint8``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    t, r = np.array(samples).T / np.array([[60.0], [1.0]])
    ax[0].plot(t, r, lw=1)
    ax[0].set(xlabel="minutes", ylabel="RSS (GB)", ylim=(0, None))
    for x, label in marks:
        for a in ax:
            a.axvline(x / 60, color="gray", ls="--", lw=0.8)
        ax[0].text(x / 60, r.max(), label, fontsize=7, ha="right", va="top", rotation=90)
    if done:
        s, j = np.array(done).T
        ax[1].plot(s / 60, j, lw=1)
    ax[1].set(xlabel="minutes", ylabel="extrusions synthesised")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


if __name__ == "__main__":
    main()

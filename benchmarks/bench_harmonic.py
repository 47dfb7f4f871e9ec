"""Harmonic map of a disk patch: teemesh (SuperLU, CHOLMOD) beside libigl.

    python benchmarks/bench_harmonic.py [--quick] [--repeats N]

Patch: a k x k quad grid on a sphere cap (radius 2 over [-1, 1]^2), split at
the face centres: (k+1)^2 + k^2 ~ 10^4, 10^5, 10^6 triangle-mesh vertices
(``--quick``: 10^4 and 10^5). Boundary: the grid's boundary cycle on the unit
circle by arc length (computed once, outside the timings).

Timed (median of interleaved repeats); every column maps the same patch and returns the
``(u, v)`` of all ``(k+1)^2 + k^2`` vertices (grid vertices and face centres):

- ``scipy``: ``quad_cotangent_laplacian(V, F)`` (cotan Laplacian of the centre
  split with the centres condensed out, assembled per quad) +
  ``HarmonicSolver(S, b, solver="splu")`` (interior split, SuperLU
  ``MMD_AT_PLUS_A`` factorisation) + one 2-column ``solve`` + the centres'
  values (what :func:`parametrize_patch` does for cotan weights);
- ``cholmod``: the same with ``solver="cholmod"`` (when scikit-sparse imports);
- ``tri``: ``cotangent_laplacian(Vt, T)`` on the triangles +
  ``HarmonicSolver(L, b, eliminate=centres, solver="splu")`` + solve (the
  generic triangle path, centres condensed by sparse products);
- ``full``: ``cotangent_laplacian(Vt, T)`` + ``HarmonicSolver(L, b,
  solver="splu")`` + solve (no condensation: the whole interior system);
- ``igl``: ``igl.harmonic(Vt, T, b, bc, 1)`` (cotmatrix + min_quad_with_fixed
  precompute + solve), when ``igl`` imports;
- ``patch`` (for reference, no ratio): ``parametrize_patch(V, F)`` end to end
  (validation, centre split, boundary cycle, circle, cotan map with the
  fallback check, default solver).

Not timed: building the patch, its triangulation, boundary cycle and circle
positions (the same inputs for all). Ratios are ours / igl (lower is faster).
``err`` is the largest difference between any column and ``scipy``.
Prints a table and, last, one ``RESULT key=value ...`` line.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from teemesh.geometry.harmonic import circle_boundary, parametrize_patch
from teemesh.geometry.laplacian import (
    boundary_loop, cotangent_laplacian, quad_cotangent_laplacian, triangulate_quads,
)
from teemesh.geometry.solver import HarmonicSolver, cholmod_available


def cap_patch(k: int) -> tuple[np.ndarray, np.ndarray]:
    """``k x k`` quads on a sphere cap: ``V ((k+1)^2, 3)``, ``F (k^2, 4)``, counter-clockwise from above."""
    x, y = np.meshgrid(np.linspace(-1.0, 1.0, k + 1), np.linspace(-1.0, 1.0, k + 1), indexing="ij")
    V = np.stack([x, y, np.sqrt(4.0 - x * x - y * y)], axis=-1).reshape(-1, 3)
    i = (np.arange(k)[:, None] * (k + 1) + np.arange(k)[None, :]).ravel()
    F = np.stack([i, i + k + 1, i + k + 2, i + 1], axis=1)
    return V, F


def k_for(target: int) -> int:
    """Grid size whose centre split has about ``target`` vertices."""
    return max(2, int(round((np.sqrt(2.0 * target - 1.0) - 1.0) / 2.0)))


def median_times(fns: dict, repeats: int) -> tuple[dict, dict]:
    """Median wall time of each callable and its last result; the repeats are
    interleaved (round robin), so that a change in machine load hits all alike."""
    times = {name: [] for name in fns}
    out = {}
    for _ in range(repeats):
        for name, fn in fns.items():
            t = time.perf_counter()
            out[name] = fn()
            times[name].append(time.perf_counter() - t)
    return {name: statistics.median(ts) for name, ts in times.items()}, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="10^4 and 10^5 vertices only")
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args()
    targets = [10**4, 10**5] if args.quick else [10**4, 10**5, 10**6]
    try:
        import igl
    except ImportError:
        igl = None
    chol = cholmod_available()
    print(f"cpus={os.cpu_count()} load1={os.getloadavg()[0]:.2f} cholmod={'yes' if chol else 'no'} "
          f"igl={'yes' if igl else 'no'} OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '-')}")
    print(f"{'verts':>9} {'tris':>9} {'scipy s':>9} {'cholmod s':>9} {'tri s':>9} {'full s':>9} {'igl s':>9} "
          f"{'scipy/igl':>9} {'chol/igl':>9} {'tri/igl':>9} {'full/igl':>9} {'err':>8} {'patch s':>9}")
    result = {}
    for target in targets:
        k = k_for(target)
        V, F = cap_patch(k)
        Vt, T = triangulate_quads(V, F)
        N = len(Vt)
        b = boundary_loop(T, N)
        bc = circle_boundary(Vt, b)
        centres = np.arange(len(V), N, dtype=np.int64)
        repeats = args.repeats or (5 if N < 2 * 10**5 else 3)

        def quad(solver):
            S, w = quad_cotangent_laplacian(V, F)
            x = HarmonicSolver(S, b, solver=solver, symmetric=True).solve(bc)
            return np.vstack([x, np.einsum("fj,fjk->fk", w, x[F]) / w.sum(axis=1)[:, None]])

        def tri(eliminate):
            L = cotangent_laplacian(Vt, T)
            return HarmonicSolver(L, b, eliminate=eliminate, solver="splu", symmetric=True).solve(bc)

        fns = {"scipy": lambda: quad("splu"), "tri": lambda: tri(centres), "full": lambda: tri(None)}
        if chol:
            fns["cholmod"] = lambda: quad("cholmod")
        if igl is not None:
            fns["igl"] = lambda: igl.harmonic(Vt, T, b, bc, 1)
        fns["patch"] = lambda: parametrize_patch(V, F).uv_all
        times, outs = median_times(fns, repeats)
        t_scipy, t_tri, t_full = times["scipy"], times["tri"], times["full"]
        t_chol, t_igl, t_patch = times.get("cholmod"), times.get("igl"), times["patch"]
        uv = outs["scipy"]
        err = max(float(np.abs(other - uv).max()) for name, other in outs.items() if name != "scipy")

        def ratio(t):
            return t / t_igl if (t is not None and t_igl) else float("nan")

        def fmt(t):
            return f"{t:9.3f}" if t is not None else f"{'-':>9}"

        print(f"{N:>9} {len(T):>9} {fmt(t_scipy)} {fmt(t_chol)} {fmt(t_tri)} {fmt(t_full)} {fmt(t_igl)} "
              f"{ratio(t_scipy):9.2f} {ratio(t_chol):9.2f} {ratio(t_tri):9.2f} {ratio(t_full):9.2f} {err:8.1e} "
              f"{fmt(t_patch)}")
        tag = f"{int(round(np.log10(target)))}"
        result[f"n{tag}"] = N
        for name, t in (("scipy", t_scipy), ("cholmod", t_chol), ("tri", t_tri), ("full", t_full), ("igl", t_igl),
                        ("patch", t_patch)):
            if t is not None:
                result[f"{name}_s_{tag}"] = f"{t:.4f}"
        if t_igl is not None:
            for name, t in (("scipy", t_scipy), ("cholmod", t_chol), ("tri", t_tri), ("full", t_full)):
                if t is not None:
                    result[f"{name}_vs_igl_{tag}"] = f"{ratio(t):.2f}"
        result[f"maxerr_{tag}"] = f"{err:.1e}"
    print("RESULT " + " ".join(f"{key}={value}" for key, value in result.items()))


if __name__ == "__main__":
    main()

"""The reference's bytes do not depend on NumPy's CPU dispatch.

NumPy picks vector versions of ``cos``, ``sin`` and ``atan2`` by the CPU (SVML-derived on
AVX-512 machines) whose last bits differ from the C library's; the generic extrusion, the
unit-circle boundaries of the maps and the recorded angles use :mod:`math` instead
(:mod:`teemesh.vectors`), and the small dense products avoid BLAS. Checked here against
the scalar functions and, on a machine with AVX-512, against a run with NumPy's AVX-512 paths
switched off (``NPY_DISABLE_CPU_FEATURES``).
"""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.vectors import circle_points, norm, polar_angles, rows_times

ROOT = Path(__file__).resolve().parent.parent
floats = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(floats, max_size=50))
def test_circle_points_are_the_c_librarys(theta):
    got = circle_points(np.array(theta, dtype=np.float64))
    assert got.shape == (len(theta), 2)
    assert [tuple(p) for p in got.tolist()] == [(math.cos(t), math.sin(t)) for t in theta]
    assert np.allclose(got, np.stack([np.cos(theta), np.sin(theta)], axis=1).reshape(-1, 2), rtol=0, atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(floats, floats), max_size=50))
def test_polar_angles_are_atan2(pairs):
    y = np.array([p[0] for p in pairs], dtype=np.float64)
    x = np.array([p[1] for p in pairs], dtype=np.float64)
    assert polar_angles(y, x).tolist() == [math.atan2(a, b) for a, b in pairs]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 30), st.integers(1, 4), st.integers(1, 4))
def test_rows_times_and_norm(seed, n, k, m):
    rng = np.random.default_rng(seed)
    X, M, v = rng.normal(size=(n, k)), rng.normal(size=(m, k)), rng.normal(size=k)
    got = rows_times(X, M)
    assert got.shape == (n, m) and np.allclose(got, X @ M.T, rtol=1e-14, atol=1e-14)
    want = sum((X[:, j:j + 1] * M[:, j] for j in range(1, k)), X[:, :1] * M[:, 0])
    assert np.array_equal(got, want)
    assert np.allclose(rows_times(X, v), X @ v, rtol=1e-14, atol=1e-14)
    assert norm(v) == float(np.sqrt(sum(x * x for x in v.tolist())))     # in order (k < 8)
    assert math.isclose(norm(v), float(np.linalg.norm(v)), rel_tol=1e-15)


_CHILD = """
import hashlib, sys
import numpy as np
from teemesh.decomposition import decompose
from teemesh.geometry.generic import ids_to_points, N_IDS
from teemesh.datasets import make_mesh
h = hashlib.sha256(ids_to_points(np.arange(N_IDS)).tobytes())
for r in decompose(make_mesh("hands", 0)[0], verify=False).codebook:
    for a in (r.uv, r.angles, r.displacement, r.frames):
        h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""
_AVX512 = "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR X86_V4"


def _features() -> dict:
    from numpy._core._multiarray_umath import __cpu_features__
    return __cpu_features__


@pytest.mark.skipif(not _features().get("AVX512_SKX"), reason="no AVX-512 here: NumPy has no other path to compare")
def test_same_bytes_without_numpys_avx512_paths():
    def run(env):
        out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=300,
                             env=dict(os.environ, PYTHONPATH=str(ROOT / "reference"), **env))
        assert out.returncode == 0, out.stderr
        return out.stdout.strip()

    found = [f for f in _AVX512.split() if _features().get(f)]
    assert run({}) == run({"NPY_DISABLE_CPU_FEATURES": " ".join(found)})

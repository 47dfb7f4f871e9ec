"""Generation metrics (teemesh.learn.evaluate) on sets whose answer is known."""

import numpy as np
import pytest

from teemesh.learn.evaluate import evaluate_sets, face_stats, mmd_coverage, nearest, normalise, one_nna
from teemesh.mesh.shapes import cube


def box(sx, sy, sz):
    m = cube()
    return m.V * np.array([sx, sy, sz]), m.F


def boxes(rng, n, elongation):
    """Boxes with random proportions; ``elongation`` stretches x."""
    return [box(elongation * rng.uniform(0.8, 1.25), rng.uniform(0.8, 1.25), rng.uniform(0.8, 1.25)) for _ in range(n)]


def test_identical_sets():
    shapes = boxes(np.random.default_rng(0), 8, 1.0)
    res = evaluate_sets(shapes, shapes, shapes, n_points=256)
    assert res["mmd"] == 0.0 and res["cov"] == 1.0
    assert res["novelty"]["max"] == 0.0 and res["nearest_train"] == list(range(8))
    assert res["nna"] == 0.0                    # exact copies of the reference shapes: below 0.5
    assert res["faces"]["wasserstein"] == 0.0


def test_same_distribution_cannot_be_told_apart():
    rng = np.random.default_rng(1)
    res = evaluate_sets(boxes(rng, 24, 1.0), boxes(rng, 24, 1.0), n_points=256)
    assert 0.3 <= res["nna"] <= 0.7
    assert res["cov"] >= 0.4 and res["mmd"] < 0.05


def test_disjoint_sets():
    rng = np.random.default_rng(2)
    far = evaluate_sets(boxes(rng, 12, 4.0), boxes(rng, 12, 1.0), n_points=256)
    assert far["nna"] >= 0.95 and far["cov"] <= 0.25
    near = evaluate_sets(boxes(rng, 12, 1.0), boxes(rng, 12, 1.0), n_points=256)
    assert far["mmd"] > 3 * near["mmd"]


def test_normalise_and_small_matrices():
    V = normalise(np.array([[0.0, 0, 0], [2, 0, 0], [2, 2, 2]]) + 5)
    assert np.allclose(V.min(0) + V.max(0), 0) and np.isclose(np.linalg.norm(V.max(0) - V.min(0)), 1)
    D = np.array([[0.0, 3.0], [1.0, 2.0], [0.5, 4.0]])
    assert mmd_coverage(D) == (1.0, 0.5)
    d, i = nearest(D)
    assert d.tolist() == [0.0, 1.0, 0.5] and i.tolist() == [0, 0, 0]
    # two far clusters, one per set: each shape's neighbour is in its own set
    assert one_nna(np.array([[0, 1.0], [1, 0]]), np.array([[0, 1.0], [1, 0]]), np.full((2, 2), 9.0)) == 1.0
    with pytest.raises(ValueError):
        mmd_coverage(np.zeros((0, 3)))
    f = face_stats([6, 10], [6, 6, 10])
    assert f["samples"]["median"] == 8 and f["reference"]["n"] == 3 and f["wasserstein"] > 0

"""Generation metrics under the Chamfer distance (``teemesh evaluate``).

The paper's FID needs Inception weights that cannot be downloaded here, so
generated shapes are compared with the standard point-cloud metrics
(Achlioptas et al. 2018; Yang et al. 2019), from surface samples
(:func:`teemesh.geometry.distance.sample_surface`) of shapes normalised to
their bounding-box centre and unit bounding-box diagonal:

- **MMD** (minimum matching distance): the mean, over reference shapes, of
  the Chamfer distance to the nearest sample (lower is better; 0 when every
  reference shape is generated exactly);
- **COV** (coverage): the fraction of reference shapes that are the nearest
  reference of some sample (higher is better; low for mode collapse);
- **1-NNA**: the leave-one-out accuracy of the 1-nearest-neighbour
  classifier telling samples from reference shapes (0.5 is ideal; near 1
  when the sets are told apart);
- **novelty**: each sample's Chamfer distance to its nearest training shape
  (0 for a copy);
- validity rates and the face-count distributions (with their 1-D
  Wasserstein distance).

All functions are plain NumPy/SciPy on ``(V, F)`` arrays and distance matrices.
"""

from __future__ import annotations

import numpy as np

from ..geometry.distance import chamfer_matrix, sample_surface

__all__ = ["normalise", "point_clouds", "mmd_coverage", "one_nna", "nearest", "face_stats", "evaluate_sets"]


def normalise(V: np.ndarray) -> np.ndarray:
    """``V : (n, 3)`` moved to its bounding-box centre and scaled to a unit bounding-box diagonal."""
    V = np.asarray(V, dtype=np.float64)
    lo, hi = V.min(axis=0), V.max(axis=0)
    d = float(np.linalg.norm(hi - lo))
    return (V - (lo + hi) / 2.0) / (d if d > 0 else 1.0)


def point_clouds(meshes, n_points: int = 1024, seed: int = 0) -> list[np.ndarray]:
    """``(n_points, 3) float64`` surface samples of each normalised mesh ``(V, F)``.

    Every mesh is sampled with the same ``seed``, so equal meshes give equal clouds.
    """
    return [sample_surface(normalise(V), F, n_points, seed=seed) for V, F in meshes]


def mmd_coverage(D: np.ndarray) -> tuple[float, float]:
    """``(MMD, COV)`` from ``D : (n_samples, n_reference)`` distances.

    MMD is the mean over reference shapes of the distance to the nearest
    sample; COV the fraction of reference shapes that are some sample's nearest.
    """
    D = np.asarray(D, dtype=np.float64)
    if D.size == 0:
        raise ValueError("MMD and COV need at least one sample and one reference shape")
    return float(D.min(axis=0).mean()), float(np.unique(D.argmin(axis=1)).size / D.shape[1])


def one_nna(D_ss: np.ndarray, D_rr: np.ndarray, D_sr: np.ndarray) -> float:
    """Leave-one-out 1-nearest-neighbour accuracy of telling samples from reference shapes.

    Parameters
    ----------
    D_ss : (n, n) float64
        Distances between samples.
    D_rr : (m, m) float64
        Distances between reference shapes.
    D_sr : (n, m) float64

    Returns
    -------
    float
        In ``[0, 1]``: 0.5 when the two sets cannot be told apart, near 1
        when they are apart, below 0.5 when samples copy reference shapes
        (0 for exact copies). A tie between neighbours of both sets counts
        in proportion.
    """
    n, m = D_sr.shape
    if n < 1 or m < 1 or n + m < 3:
        raise ValueError("1-NNA needs at least one sample, one reference shape and three shapes in all")
    D = np.block([[np.asarray(D_ss, float), np.asarray(D_sr, float)],
                  [np.asarray(D_sr, float).T, np.asarray(D_rr, float)]])
    np.fill_diagonal(D, np.inf)
    label = np.r_[np.zeros(n, bool), np.ones(m, bool)]
    best = D.min(axis=1, keepdims=True)
    near = D == best
    same = (near & (label[None, :] == label[:, None])).sum(axis=1)
    return float((same / near.sum(axis=1)).mean())


def nearest(D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(distance (n,) float64, index (n,) int64)`` of each row's nearest column (novelty)."""
    D = np.asarray(D, dtype=np.float64)
    idx = D.argmin(axis=1)
    return D[np.arange(len(D)), idx], idx.astype(np.int64)


def _summary(x) -> dict:
    x = np.asarray(x, dtype=np.float64)
    if not x.size:
        return {"n": 0, "mean": None, "median": None, "min": None, "max": None}
    return {"n": int(x.size), "mean": float(x.mean()), "median": float(np.median(x)), "min": float(x.min()),
            "max": float(x.max())}


def face_stats(sample_faces, reference_faces) -> dict:
    """Face-count distributions: ``{"samples": summary, "reference": summary, "wasserstein"}``."""
    from scipy.stats import wasserstein_distance

    w = (float(wasserstein_distance(sample_faces, reference_faces))
         if len(sample_faces) and len(reference_faces) else None)
    return {"samples": _summary(sample_faces), "reference": _summary(reference_faces), "wasserstein": w}


def evaluate_sets(samples, reference, train=None, *, n_points: int = 1024, seed: int = 0) -> dict:
    """Compare generated meshes with a held-out reference set (and a training set for novelty).

    Parameters
    ----------
    samples, reference : list of (V (n, 3) float64, F (m, 4) int64)
    train : list of (V, F), optional
    n_points : int
        Surface samples per shape.
    seed : int

    Returns
    -------
    dict
        ``mmd``, ``cov``, ``nna``, ``novelty`` (summary of nearest-training
        distances, or None), ``nearest_train`` (index per sample, or None),
        ``faces`` (:func:`face_stats`), ``samples``, ``reference``, ``points``.
    """
    S = point_clouds(samples, n_points, seed)
    R = point_clouds(reference, n_points, seed)
    D_sr = chamfer_matrix(S, R)
    mmd, cov = mmd_coverage(D_sr)
    nna = one_nna(chamfer_matrix(S, S), chamfer_matrix(R, R), D_sr)
    novelty = near = None
    if train:
        T = point_clouds(train, n_points, seed)
        dist, near = nearest(chamfer_matrix(S, T))
        novelty = _summary(dist)
        near = near.tolist()
    faces = face_stats([len(F) for _, F in samples], [len(F) for _, F in reference])
    return {"samples": len(S), "reference": len(R), "points": int(n_points), "mmd": mmd, "cov": cov, "nna": nna,
            "novelty": novelty, "nearest_train": near, "faces": faces}

"""The paper's clustering of extrusions ("Learning Extrusion Sequences").

Every record is applied to one generic base patch (:func:`generic_patch`: the
``n x n`` top side of :func:`teemesh.mesh.shapes.grid_box`), the positions of
the resulting cap vertices are flattened into one feature row
(:func:`record_features`), the rows are weighted so that what compounds along
a chain of extrusions (the cap's size and shape) counts as much as where the
cap goes (:func:`clustering_rows`), and K-means (scikit-learn;
``MiniBatchKMeans`` above :data:`MINIBATCH_ABOVE` records) groups them. For each cluster the
member nearest its centroid is the representative. A record outside the
fitted set (a held-out mesh's) takes the representative of its nearest
centroid (:meth:`Clustering.assign`). With ``K`` at least the number of
records every record is its own representative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.records import apply_extrusion
from ..mesh.halfedge import QuadMesh
from ..mesh.shapes import grid_box
from ..progress import progress

__all__ = ["GENERIC_PATCH_N", "MINIBATCH_ABOVE", "ROW_WEIGHTS", "generic_patch", "record_features", "clustering_rows",
           "Clustering", "cluster_features"]

GENERIC_PATCH_N = 6
MINIBATCH_ABOVE = 10_000
#: Weights of :func:`clustering_rows`: ``shape`` (the cap about its centre), ``log_size`` (the log of
#: its RMS radius) and ``unit_shape`` (the cap about its centre over that radius). Chosen by the
#: reconstruction study's test Chamfer error on 60 hands with 3 orders each (README, "Codebooks"):
#: at K = 24 it falls from 0.085 (unweighted cap positions) to 0.043.
ROW_WEIGHTS = {"shape": 1.0, "log_size": 3.0, "unit_shape": 2.0}
#: A length of the order of the generic cap's RMS radius (0.47 for a straight extrusion), which puts
#: the unit shape in the units of the shape.
_UNIT = 0.3


def generic_patch(n: int = GENERIC_PATCH_N) -> tuple[QuadMesh, np.ndarray, int]:
    """The generic base patch: the top side (``z = 1``) of ``grid_box(n)``.

    Returns
    -------
    mesh : QuadMesh
    faces : (n*n,) int64
    ref : int
        Its reference vertex, the corner ``(0, 0, 1)``.
    """
    box = grid_box(n)
    faces = np.flatnonzero((box.V[box.F][:, :, 2] == 1.0).all(axis=1))
    ref = int(np.flatnonzero((box.V == (0.0, 0.0, 1.0)).all(axis=1))[0])
    return box, faces, ref


def record_features(records, n: int = GENERIC_PATCH_N) -> np.ndarray:
    """Feature rows: each record applied to :func:`generic_patch`, its cap vertices' positions flattened.

    Parameters
    ----------
    records : list of ExtrusionRecord

    Returns
    -------
    X : (len(records), 3 * (n + 1)**2) float64
        Rows in record order; the cap vertices in ascending id order (the same
        for every record, as the patch is).
    """
    mesh, faces, ref = generic_patch(n)
    rows = []
    for r in progress(records, desc="features", unit="record"):
        res = apply_extrusion(mesh, faces, r, ref)
        cap = np.unique(res.mesh.F[res.cap_faces])
        rows.append(res.mesh.V[cap].ravel())
    return np.asarray(rows, dtype=np.float64).reshape(len(records), 3 * (n + 1) ** 2)


def clustering_rows(X: np.ndarray, weights: dict | None = None) -> np.ndarray:
    """The rows K-means clusters, from :func:`record_features` rows.

    Parameters
    ----------
    X : (n, 3c) float64
        Cap positions of each record on the generic patch (``c`` vertices).
    weights : dict, optional
        :data:`ROW_WEIGHTS` by default.

    Returns
    -------
    (n, 3 + 3c + 1 + 3c) float64
        The cap's centre ``m``; ``shape * (P - m)``; ``log_size * sqrt(c) * log r``
        with ``r`` the RMS distance of the cap vertices from ``m``; and
        ``unit_shape * 0.3 * (P - m) / r``. A record whose cap is a little
        wider, which every later extrusion of a chain inherits as its scale,
        is thus as far from the other as one whose cap is shifted a lot.
    """
    w = {**ROW_WEIGHTS, **(weights or {})}
    X = np.asarray(X, dtype=np.float64)
    n = len(X)
    P = X.reshape(n, -1, 3)
    m = P.mean(axis=1, keepdims=True)
    Q = P - m
    r = np.sqrt((Q ** 2).sum(axis=2).mean(axis=1))
    r = np.where(r > 0, r, 1.0)
    c = P.shape[1]
    return np.hstack([m[:, 0], w["shape"] * Q.reshape(n, -1), (w["log_size"] * np.sqrt(c) * np.log(r))[:, None],
                      w["unit_shape"] * _UNIT * (Q / r[:, None, None]).reshape(n, -1)])


def _nearest(X: np.ndarray, C: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Index ``(len(X),) int64`` of the nearest row of ``C`` for each row of ``X`` (ties: the lowest)."""
    cc = np.einsum("ij,ij->i", C, C)
    out = np.empty(len(X), dtype=np.int64)
    for lo in range(0, len(X), chunk):
        x = X[lo:lo + chunk]
        d = cc[None, :] - 2.0 * x @ C.T            # + |x|^2, the same along a row
        out[lo:lo + chunk] = np.argmin(d, axis=1)
    return out


@dataclass(frozen=True)
class Clustering:
    """K-means of fitted feature rows.

    Attributes
    ----------
    k : int
        Clusters asked for.
    method : str
        ``"identity"`` (every record its own cluster), ``"distinct"`` (every
        distinct row one cluster: fewer distinct rows than ``k``), ``"kmeans"``
        or ``"minibatch"``.
    centres : (c, d) float64
        The centroids of the non-empty clusters.
    representatives : (c,) int64
        For each centre, the fitted row nearest it among its members.
    labels : (n,) int64
        Centre of each fitted row.
    """

    k: int
    method: str
    centres: np.ndarray
    representatives: np.ndarray
    labels: np.ndarray

    def assign(self, X: np.ndarray) -> np.ndarray:
        """Representative (a fitted row index) for each row of ``X : (q, d)``, by the nearest centre."""
        if len(X) == 0:
            return np.zeros(0, dtype=np.int64)
        return self.representatives[_nearest(np.asarray(X, dtype=np.float64), self.centres)]


def cluster_features(X: np.ndarray, k: int, *, seed: int = 0) -> Clustering:
    """Cluster the feature rows ``X : (n, d) float64`` into at most ``k`` clusters.

    ``k >= n``: every row is its own cluster. Otherwise K-means
    (``sklearn.cluster.KMeans``, k-means++ seeded with ``seed``; for
    ``n > MINIBATCH_ABOVE`` ``MiniBatchKMeans``); clusters left empty are
    dropped, and when ``X`` has fewer than ``k`` distinct rows each distinct
    row is a cluster. Deterministic for a given ``seed``.
    """
    X = np.asarray(X, dtype=np.float64)
    n = len(X)
    if k < 1 or n == 0:
        raise ValueError(f"need k >= 1 and at least one record (k={k}, records={n})")
    if k >= n:
        idx = np.arange(n, dtype=np.int64)
        return Clustering(int(k), "identity", X.copy(), idx, idx)
    distinct, first = np.unique(X, axis=0, return_index=True)
    if len(distinct) <= k:
        order = np.sort(first)                    # each distinct row: its first occurrence
        labels = _nearest(X, X[order])
        return Clustering(int(k), "distinct", X[order].copy(), order.astype(np.int64), labels)
    from sklearn.cluster import KMeans, MiniBatchKMeans

    if n > MINIBATCH_ABOVE:
        model = MiniBatchKMeans(n_clusters=k, random_state=seed, n_init=3, batch_size=4096)
        method = "minibatch"
    else:
        model = KMeans(n_clusters=k, random_state=seed, n_init=1)
        method = "kmeans"
    model.fit(X)
    C = np.asarray(model.cluster_centers_, dtype=np.float64)
    labels = _nearest(X, C)
    used = np.unique(labels)
    remap = np.full(len(C), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    labels = remap[labels]
    C = C[used]
    d = np.linalg.norm(X - C[labels], axis=1)
    order = np.lexsort((np.arange(n), d, labels))      # by cluster, then distance, then index
    _, first = np.unique(labels[order], return_index=True)
    reps = order[first].astype(np.int64)
    return Clustering(int(k), method, C, reps, labels)

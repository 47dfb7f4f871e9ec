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
  classifier telling samples from reference shapes, balanced (the mean of its
  accuracy on the samples and on the reference shapes: the plain accuracy for
  sets of equal size, the paper's case); 0.5 is ideal whatever the two sizes,
  near 1 when the sets are told apart;
- **novelty**: each sample's Chamfer distance to its nearest training shape
  (0 for a copy);
- validity rates and the face-count distributions (with their 1-D
  Wasserstein distance).

The scores mean little alone, so :func:`ceiling_rows` gives the same metrics
for two generators that cannot be beaten in their own way: the training meshes
themselves (a perfect copy-the-training-set generator) and the held-out meshes
rebuilt from their own programs through the codebook on the built-in pillow
(:func:`rebuild_programs`: a generator that writes the test programs exactly;
what is lost is the codebook's quantisation and the shape of the seed pillow
that decomposition left, which sampled programs do not have either). The
training row uses as many training shapes as there are samples, so that it
compares like with like. (Unbalanced, the accuracy of 32 shapes against 6 of
the same distribution is about 0.73, not 0.5: each of the 32 mostly finds a
neighbour among the other 31.)

No render-based (FID-like) score is given: it needs image features from a
network trained on many shapes. No pretrained weights can be downloaded here,
and features from a network trained on the few dozen meshes of a dataset
would describe that training run more than the shapes, so the score would not
be comparable between datasets or with the paper's.

All functions are plain NumPy/SciPy on ``(V, F)`` arrays and distance matrices.
"""

from __future__ import annotations

import numpy as np

from ..geometry.distance import chamfer_matrix, sample_surface

__all__ = ["normalise", "point_clouds", "mmd_coverage", "one_nna", "nearest", "face_stats", "evaluate_sets",
           "ceiling_rows", "rebuild_programs"]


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
        The mean of the accuracy over the samples and over the reference shapes, in ``[0, 1]``:
        0.5 when the two sets cannot be told apart (whatever ``n`` and ``m``), near 1 when
        they are apart, below 0.5 when samples copy reference shapes (0 for exact copies). A
        tie between neighbours of both sets counts in proportion.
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
    right = (near & (label[None, :] == label[:, None])).sum(axis=1) / near.sum(axis=1)
    return float(0.5 * (right[:n].mean() + right[n:].mean()))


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


def _metrics(S: list, R: list, D_rr: np.ndarray) -> tuple[float, float, float | None]:
    """``(MMD, COV, 1-NNA)`` of sample clouds ``S`` against reference clouds ``R`` (``D_rr``: their
    distances); 1-NNA is None for fewer than three shapes in all."""
    D_sr = chamfer_matrix(S, R)
    mmd, cov = mmd_coverage(D_sr)
    return mmd, cov, one_nna(chamfer_matrix(S, S), D_rr, D_sr) if len(S) + len(R) >= 3 else None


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
    mmd, cov, nna = _metrics(S, R, chamfer_matrix(R, R))
    novelty = near = None
    if train:
        T = point_clouds(train, n_points, seed)
        dist, near = nearest(chamfer_matrix(S, T))
        novelty = _summary(dist)
        near = near.tolist()
    faces = face_stats([len(F) for _, F in samples], [len(F) for _, F in reference])
    return {"samples": len(S), "reference": len(R), "points": int(n_points), "mmd": mmd, "cov": cov, "nna": nna,
            "novelty": novelty, "nearest_train": near, "faces": faces}


def ceiling_rows(train, reference, rebuilt=None, *, size: int | None = None, n_points: int = 1024,
                 seed: int = 0) -> dict:
    """The metrics of :func:`evaluate_sets` for the two ceilings of a generator.

    Parameters
    ----------
    train, reference : list of (V (n, 3) float64, F (m, 4) int64)
        The training meshes and the held-out split the samples are compared with.
    rebuilt : list of (V, F), optional
        The held-out meshes rebuilt through the codebook (:func:`rebuild_programs`).
    size : int, optional
        Training shapes in the ``train`` row (the number of samples, so that its 1-NNA compares
        like with like), drawn without repetition with ``seed``; default and at most all of them.
    n_points, seed : int
        As in :func:`evaluate_sets`.

    Returns
    -------
    dict
        ``{"train": row, "codebook": row}``, each row ``{"n", "mmd", "cov", "nna",
        "faces_wasserstein"}`` (``n``: the shapes compared with ``reference``; ``nna`` None with
        fewer than three shapes in all), or None for a row with no shapes.
    """
    if not reference:
        raise ValueError("the ceilings need at least one reference shape")
    R = point_clouds(reference, n_points, seed)
    D_rr = chamfer_matrix(R, R)
    if size is not None and size < len(train):
        pick = np.sort(np.random.default_rng(seed).choice(len(train), size=size, replace=False))
        train = [train[i] for i in pick]

    def row(meshes):
        if not meshes:
            return None
        mmd, cov, nna = _metrics(point_clouds(meshes, n_points, seed), R, D_rr)
        w = face_stats([len(F) for _, F in meshes], [len(F) for _, F in reference])["wasserstein"]
        return {"n": len(meshes), "mmd": mmd, "cov": cov, "nna": nna, "faces_wasserstein": w}

    return {"train": row(train), "codebook": row(rebuilt or [])}


def rebuild_programs(programs_dir, codebook, split: str = "test") -> tuple[list, list[str]]:
    """Build the default program of every ``split`` mesh of a ``CB.programs/`` folder.

    Parameters
    ----------
    programs_dir : path-like
        Written by ``teemesh codebook build`` (:func:`teemesh.learn.prepare.read_programs`).
    codebook : LoadedCodebook
        The codebook the programs were written for (:func:`teemesh.tee.checking.load_codebook`).
    split : {"train", "val", "test"}

    Returns
    -------
    meshes : list of (V (n, 3) float64, F (m, 4) int64)
        The programs that build into FEQ meshes, on their family seed (``seed.obj``) or
        built-in seed, in index order.
    failures : list of str
        ``"<name>: <first error>"`` for each program that does not.

    Raises
    ------
    LearnError
        An unreadable programs folder, one written for another codebook, or no ``split`` program.
    """
    from ..checksums import sha256_tag
    from . import LearnError
    from .prepare import programs_seed, read_programs
    from .sample import check_program

    index, programs = read_programs(programs_dir)
    if index["codebook"] != sha256_tag(codebook.sha256):
        raise LearnError(f"{programs_dir}: the programs are written for {index['codebook'][:19]}..., "
                         f"the codebook is sha256:{codebook.sha256[:12]}...",
                         hint="pass the codebook the programs folder was built with (--codebook, --programs)")
    first = {}
    for prog in programs:
        if prog["split"] == split:
            first.setdefault(prog["name"], prog)
    if not first:
        raise LearnError(f"{programs_dir}: no {split} program", hint="choose another --split")
    meshes, failures = [], []
    seeds = {h: programs_seed(programs_dir, index, h) for h in {p["header"] for p in first.values()}}
    for name, prog in first.items():
        seed = seeds[prog["header"]]
        res = check_program(f"{prog['header']}\n{prog['body']}\n", codebook.records, k=codebook.size,
                            codebook_sha256=codebook.sha256, seed=None if seed is None else seed[1])
        if res.mesh is None:
            failures.append(f"{name}: {res.error}")
        else:
            meshes.append((res.mesh.V, res.mesh.F))
    return meshes, failures

"""A clustered codebook for a decomposed dataset (``teemesh codebook build``).

The training split's records are clustered (:mod:`teemesh.codebook.cluster`);
the representatives, in the order of the meshes and their records, are the
codebook. Every program of every split is rewritten with codebook indices
(:mod:`teemesh.codebook.rewrite`), each step's chosen by building the program
with the codebook beside its own records (:mod:`teemesh.codebook.assign`,
``closed-loop``) or, with ``encoding="nearest"``, a training record's
representative and a held-out record's nearest centroid's.

``CB.npz`` is :func:`teemesh.geometry.records.save_records` output whose meta
holds the provenance: ``format`` (``teemesh.codebook/1``), ``manifest_sha256``,
``k`` (asked), ``size``, ``seed``, ``method``, ``checksum`` (the records
checksum TEE headers reference), ``records`` (training records clustered),
``base_patch``, ``row_weights`` (:data:`teemesh.codebook.cluster.ROW_WEIGHTS`),
``encoding``, ``candidates`` and ``sources`` (``[mesh name, own record index]`` of each representative). ``CB.programs/`` holds ``<name>.tee`` (``<name>.order<k>.tee``),
``index.json`` (each program entry also lists ``geometric_ok``: whether each file builds with
the codebook on the family seed into a mesh that passes
:func:`teemesh.geometry.geometric_check`, and ``nearest_fallback``: whether ``nearest`` chose its
records because the ``closed-loop`` build failed or was not valid where ``nearest``'s is) and ``seed.obj``, the *family seed*: every program starts on
it (``%seed mesh sha256:... faces 0 ref 0``). It is the medoid of the
training meshes' seed pillows (the pillow whose corners are nearest, in sum
of squares, to the other pillows' corners), since records are displacements
in local frames, so the seed's proportions carry into every extrusion built
on it: the unit ``%seed pillow`` would build hands as curled slabs.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from .. import background
from .._files import atomic_write
from ..errors import MeshIOError
from ..geometry.records import records_checksum, save_records
from ..geometry.validity import geometric_check
from ..inputs import read_regular
from ..mesh.halfedge import QuadMesh
from ..mesh.io import read_mesh
from ..progress import progress
from ..tee.execute import BuildError, Seed, build, mesh_checksum
from ..tee.writer import write
from .cluster import GENERIC_PATCH_N, ROW_WEIGHTS, cluster_features, clustering_rows, record_features
from .assign import DEFAULT_CANDIDATES, ENCODINGS, candidate_records, closed_loop_extrusions
from .rewrite import parse_program, rewrite_steps
from .store import CodebookError, decomposed_dir, load_decomposed, own_seed, read_manifest

__all__ = ["CODEBOOK_FORMAT", "ClusteredCodebook", "mesh_features", "cluster_dataset", "CodebookResult",
           "build_codebook", "check_encoding", "encode_program", "programs_dir", "family_seed", "SEED_FILE"]

CODEBOOK_FORMAT = "teemesh.codebook/1"
#: The family seed's file name in ``CB.programs/``.
SEED_FILE = "seed.obj"


@dataclass(frozen=True)
class ClusteredCodebook:
    """Clustered records of a decomposed dataset (in memory).

    Attributes
    ----------
    records : list of ExtrusionRecord
        The codebook: the representatives.
    checksum : str
        ``sha256:<hex>`` of ``records``.
    k : int
        Clusters asked for.
    method : str
        See :class:`teemesh.codebook.cluster.Clustering`.
    fitted : int
        Training records clustered.
    sources : list of (str, int)
        Mesh name and own record index of each codebook record.
    mappings : dict of str to (K_own,) int64
        For each mesh, the codebook index of each of its own records (the ``nearest`` encoding:
        a training record's representative, a held-out record's nearest centroid's).
    features : (size, d) float64
        The feature rows of the codebook records.
    trees : dict
        Codebook index -> the record's centroid KD-tree, filled by the closed-loop encoder.
    """

    records: list
    checksum: str
    k: int
    method: str
    fitted: int
    sources: list
    mappings: dict
    features: np.ndarray
    trees: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def size(self) -> int:
        return len(self.records)


def mesh_features(meshes) -> dict:
    """``name -> (K_own, d) float64`` rows that K-means clusters, of each mesh's records
    (:func:`teemesh.codebook.cluster.record_features`, weighted by
    :func:`teemesh.codebook.cluster.clustering_rows`), computed in one pass."""
    allrec = [r for m in meshes for r in m.records]
    X = clustering_rows(record_features(allrec))
    out, lo = {}, 0
    for m in meshes:
        out[m.name] = X[lo:lo + len(m.records)]
        lo += len(m.records)
    return out


def cluster_dataset(meshes, features: dict, k: int, *, seed: int = 0) -> ClusteredCodebook:
    """Cluster the training meshes' records into a codebook and map every mesh's records onto it.

    Parameters
    ----------
    meshes : list of DecomposedMesh
    features : dict
        As :func:`mesh_features` returns for ``meshes``.
    k : int
    seed : int
    """
    train = [m for m in meshes if m.split == "train"]
    if not train:
        raise CodebookError("no decomposed mesh in the training split", hint="the codebook is fitted on it")
    X = np.vstack([features[m.name] for m in train])
    owner = [(m.name, i) for m in train for i in range(len(m.records))]
    offset = dict(zip([m.name for m in train], np.cumsum([0] + [len(m.records) for m in train])[:-1].tolist()))
    cl = cluster_features(X, k, seed=seed)
    reps = np.unique(cl.representatives)                 # fitted-row order: mesh order, then record order
    by_name = {m.name: m for m in train}
    records = [by_name[owner[r][0]].records[owner[r][1]] for r in reps]
    mappings = {}
    for m in meshes:
        if m.name in offset:
            rows = offset[m.name] + np.arange(len(m.records))
            rep = cl.representatives[cl.labels[rows]]
        else:
            rep = cl.assign(features[m.name])
        mappings[m.name] = np.searchsorted(reps, rep).astype(np.int64)
    return ClusteredCodebook(records, records_checksum(records), int(k), cl.method, len(X),
                             [owner[r] for r in reps], mappings, X[reps])


@dataclass(frozen=True)
class CodebookResult:
    """What :func:`build_codebook` wrote.

    Attributes
    ----------
    path, programs : Path
        The codebook file and the programs folder.
    codebook : ClusteredCodebook
    meta : dict
        The codebook file's meta.
    index : dict
        ``programs/index.json``.
    """

    path: Path
    programs: Path
    codebook: ClusteredCodebook
    meta: dict
    index: dict


def programs_dir(out) -> Path:
    """``CB.programs`` beside ``CB.npz``."""
    out = Path(out)
    return out.with_name(out.stem + ".programs")


def family_seed(data_dir, meshes) -> tuple[str, bytes, str, QuadMesh]:
    """The training meshes' medoid seed pillow.

    Parameters
    ----------
    data_dir : path
        The decomposed dataset.
    meshes : list of DecomposedMesh

    Returns
    -------
    name : str
        The mesh whose seed it is.
    data : bytes
        Its seed OBJ file, as the decomposition wrote it.
    checksum : str
        ``sha256:<hex>`` (:func:`teemesh.tee.execute.mesh_checksum`) of the mesh that file reads as.
    mesh : QuadMesh
        That mesh.

    Raises
    ------
    CodebookError
        No training mesh, an unreadable seed, or seeds of differing connectivity.
    """
    folder = decomposed_dir(data_dir)
    train = [m for m in meshes if m.split == "train"]
    if not train:
        raise CodebookError("no decomposed training mesh", hint="the dataset's train split is empty")
    seeds = []
    for m in train:
        try:
            seeds.append(read_mesh(folder / m.seed_path))
        except MeshIOError as e:
            raise CodebookError(f"{folder / m.seed_path}: {e}", hint=f"delete {m.name}.json and decompose again") \
                from None
    F0 = seeds[0][1]
    odd = [m.name for m, (V, F) in zip(train, seeds) if F.shape != F0.shape or not np.array_equal(F, F0)]
    if odd:
        raise CodebookError(f"the seed of {odd[0]} has another connectivity than that of {train[0].name}",
                            hint="decompositions end on the pillow; decompose the dataset again")
    X = np.stack([V.ravel() for V, _ in seeds])
    sq = (X * X).sum(axis=1)
    best = int(np.argmin((sq[:, None] + sq[None, :] - 2.0 * X @ X.T).sum(axis=1)))
    mesh = QuadMesh(*seeds[best])
    return train[best].name, read_regular(folder / train[best].seed_path, "mesh"), mesh_checksum(mesh), mesh


def build_codebook(data_dir, k: int, out, *, seed: int = 0, force: bool = False, encoding: str = "closed-loop",
                   candidates: int = DEFAULT_CANDIDATES, workers: int = 1) -> CodebookResult:
    """Cluster a decomposed dataset into ``k`` records and rewrite its programs.

    Parameters
    ----------
    data_dir : path
        A dataset folder decomposed by :func:`decompose_dataset`.
    k : int
        Clusters (``k >=`` the training records: every record is kept).
    out : path
        The codebook NPZ; the programs go to :func:`programs_dir` ``(out)``.
    seed : int
        K-means seed.
    force : bool
        Replace an existing codebook and programs folder.
    encoding : {"closed-loop", "nearest"}
        How each step's record is chosen (:mod:`teemesh.codebook.assign`); a
        program that fails to build closed-loop, or builds into a mesh that
        fails :func:`teemesh.geometry.geometric_check` where ``nearest``'s passes,
        falls back to ``nearest``.
    candidates : int
        Records tried per step by ``closed-loop``.
    workers : int
        Processes rewriting (and building, to check) the programs; the output does not depend on it.

    Raises
    ------
    CodebookError
    """
    out = Path(out)
    progdir = programs_dir(out)
    if not force:
        for p in (out, progdir):
            if p.exists():
                raise CodebookError(f"{p} exists", hint="pass --force to overwrite it")
    if k < 1:
        raise CodebookError(f"--k must be positive, got {k}")
    check_encoding(encoding, candidates)
    if not out.parent.is_dir():
        raise CodebookError(f"{out.parent} is not a folder")
    manifest = read_manifest(data_dir)
    meshes = load_decomposed(data_dir, manifest)
    features = mesh_features(meshes)
    cb = cluster_dataset(meshes, features, k, seed=seed)
    seed_name, seed_data, seed_sha, seed_mesh = family_seed(data_dir, meshes)
    meta = {"format": CODEBOOK_FORMAT, "manifest_sha256": manifest.get("sha256"), "k": int(k), "size": cb.size,
            "seed": int(seed), "method": cb.method, "checksum": cb.checksum, "records": cb.fitted,
            "base_patch": f"top {GENERIC_PATCH_N}x{GENERIC_PATCH_N} side of grid_box({GENERIC_PATCH_N})",
            "row_weights": dict(ROW_WEIGHTS), "encoding": encoding, "candidates": int(candidates),
            "sources": [[name, int(i)] for name, i in cb.sources]}
    entries, texts = [], {}
    job = partial(_rewrite_mesh, data_dir=data_dir, cb=cb, features=features, encoding=encoding,
                  candidates=candidates, start=Seed(seed_mesh, (0,), 0), seed_sha=seed_sha)
    with ExitStack() as stack:
        if workers > 1 and len(meshes) > 1:
            pool = stack.enter_context(ProcessPoolExecutor(max_workers=workers, initializer=_set_job,
                                                           initargs=(job,)))
            done = pool.map(_run_job, meshes, chunksize=max(1, len(meshes) // (8 * workers)))
        else:
            done = map(job, meshes)
        for entry, mesh_texts in progress(done, total=len(meshes), desc="rewrite", unit="mesh"):
            entries.append(entry)
            texts.update(mesh_texts)
    index = {"codebook": cb.checksum, "k": cb.size, "k_requested": int(k), "seed": int(seed),
             "encoding": encoding, "candidates": int(candidates),
             "manifest_sha256": manifest.get("sha256"), "programs": entries,
             "seed_mesh": {"file": SEED_FILE, "sha256": seed_sha, "source": seed_name}}
    _write_folder(progdir, {**texts, SEED_FILE: seed_data}, index)
    save_records(out, cb.records, meta=meta)
    return CodebookResult(out, progdir, cb, meta, index)


def _rewrite_mesh(m, *, data_dir, cb: ClusteredCodebook, features: dict, encoding: str, candidates: int,
                  start: Seed, seed_sha: str) -> tuple[dict, dict]:
    """Rewrite the programs of one decomposed mesh ``m``: its ``index.json`` entry and ``{file: text}``."""
    files, valid, fallback, texts = [], [], [], {}
    for fname, text in m.programs:
        prog = parse_program(text, path=fname)
        own = own_seed(data_dir, m, prog) if encoding == "closed-loop" else None       # nearest needs none
        ext, mesh = encode_program(m, prog, own, cb, features, encoding, candidates, start=start)
        new = rewrite_steps(prog, ext, cb.checksum, cb.size, seed_sha)
        ok = _builds_valid(new, cb.records, start) if mesh is None else bool(geometric_check(mesh.V, mesh.F)["ok"])
        swapped = False
        if encoding == "closed-loop" and mesh is not None and not ok:     # nearest, if that one is valid
            near = rewrite_steps(prog, nearest_extrusions(cb, m, prog), cb.checksum, cb.size, seed_sha)
            swapped = _builds_valid(near, cb.records, start)
            new, ok = (near, True) if swapped else (new, ok)
        texts[fname] = write(new)
        files.append(fname)
        fallback.append(encoding == "closed-loop" and (mesh is None or swapped))
        valid.append(ok)
    return {"name": m.name, "split": m.split, "files": files, "geometric_ok": valid,
            "nearest_fallback": fallback}, texts


_JOB = None


def _set_job(job) -> None:
    """Pool initializer: the rewrite job with its codebook, sent once per worker (whose process runs
    its background jobs at once: the pool uses the CPUs)."""
    global _JOB
    _JOB = job
    background.single_thread()


def _run_job(m):
    return _JOB(m)


def check_encoding(encoding: str, candidates: int) -> None:
    """:class:`CodebookError` unless ``encoding`` is one of :data:`ENCODINGS` and ``candidates >= 0``."""
    if encoding not in ENCODINGS:
        raise CodebookError(f"unknown encoding {encoding!r}", hint=f"use one of {', '.join(ENCODINGS)}")
    if candidates < 0:
        raise CodebookError(f"--candidates must be at least 0, got {candidates}")


def nearest_extrusions(cb: ClusteredCodebook, mesh, program) -> np.ndarray:
    """The ``nearest`` encoding's codebook index ``(n_steps,) int64`` of each step of ``program`` (``mesh``'s)."""
    return cb.mappings[mesh.name][[st.extrusion for st in program.steps]]


def encode_program(mesh, program, seed: Seed | None, cb: ClusteredCodebook, features: dict, encoding: str,
                   candidates: int, *, start: Seed | None = None):
    """The codebook index of each step of ``program`` (one of ``mesh``'s, starting on ``seed``,
    :func:`~teemesh.codebook.store.own_seed`; ``nearest`` needs none) under ``encoding``.

    Returns ``(extrusions (n_steps,) int64, built)``: ``built`` is the program built with them on
    ``start`` (default ``seed``) when ``closed-loop`` built it, else ``None`` (``nearest``, or a
    ``closed-loop`` build that failed, which falls back to ``nearest``).
    """
    open_loop = nearest_extrusions(cb, mesh, program)
    if encoding == "nearest":
        return open_loop, None
    cand = candidate_records(features[mesh.name], cb.features, cb.mappings[mesh.name], candidates)
    try:
        return closed_loop_extrusions(program, mesh.records, seed, cb.records, cand, start=start, trees=cb.trees)
    except BuildError:
        return open_loop, None


def _builds_valid(program, records, start) -> bool:
    """Whether ``program`` builds on ``start`` into a mesh that passes :func:`teemesh.geometry.geometric_check`."""
    try:
        mesh = build(program, records, start).mesh
    except BuildError:
        return False
    return bool(geometric_check(mesh.V, mesh.F)["ok"])


def _write_folder(progdir: Path, texts: dict, index: dict) -> None:
    """Fill a fresh folder beside ``progdir`` and swap it in, so a reader never sees a half-written one."""
    tmp = Path(tempfile.mkdtemp(dir=progdir.parent, prefix="." + progdir.name + "."))
    try:
        tmp.chmod(0o755)
        for fname, text in texts.items():
            atomic_write(tmp / fname, text if isinstance(text, bytes) else text.encode("utf-8"), overwrite=False)
        atomic_write(tmp / "index.json", (json.dumps(index, indent=1, sort_keys=True) + "\n").encode(),
                     overwrite=False)
        old = None
        if progdir.exists():
            old = progdir.with_name(tmp.name + ".old")
            progdir.rename(old)
        tmp.rename(progdir)
        if old is not None:
            shutil.rmtree(old)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise

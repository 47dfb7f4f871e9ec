"""The reconstruction study: meshes rebuilt with clustered codebooks of growing
size K (the paper's figure of reconstructions against K).

For each K the training records are clustered (:func:`cluster_dataset`), each
studied mesh's default program is rewritten with codebook records (by default
chosen closed-loop, :mod:`teemesh.codebook.assign`) and built on the mesh's own
seed mesh (``DATA/decomposed/<name>.seed.obj``), and the result is compared
with the dataset mesh:

- the reference is the dataset mesh in the numbering of the rebuild with the
  mesh's own records (vertices matched by position), so with K = all training
  records a training mesh's errors are zero up to floating point;
- ``chamfer``: symmetric Chamfer distance between ``samples`` points drawn on
  each surface (:func:`teemesh.geometry.distance.sample_surface`, the same
  seed for both, so equal surfaces give equal points), over the reference's
  bounding-box diagonal; ``hausdorff``: the same for the Hausdorff distance;
- ``connectivity_exact``: the rebuild has exactly the reference's faces;
- a program that cannot be built with the substituted records (an extrusion
  shrinks a patch to nothing, a selection no longer finds a disk) is a
  failure, counted per K.
"""

from __future__ import annotations

import csv
import importlib.util
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..errors import TeemeshError
from ..geometry.distance import bbox_diagonal, chamfer, hausdorff, sample_surface
from ..mesh.halfedge import QuadMesh
from ..mesh.io import read_mesh
from ..progress import progress
from ..tee.execute import Seed, build
from .assign import DEFAULT_CANDIDATES
from .build import check_encoding, cluster_dataset, encode_program, mesh_features
from .rewrite import parse_program, rewrite_steps
from .store import SPLITS, CodebookError, decomposed_dir, load_decomposed, own_seed, read_manifest

__all__ = ["SUMMARY_FIELDS", "MESH_FIELDS", "Reference", "reference_for", "StudyResult", "reconstruction_study",
           "parse_ks"]

SUMMARY_FIELDS = ("k", "codebook_size", "split", "meshes", "built", "failures", "connectivity_exact_rate",
                  "chamfer_mean", "chamfer_median", "chamfer_max", "hausdorff_mean", "hausdorff_max")
STRIP_CANDIDATES = 8
MESH_FIELDS = ("k", "codebook_size", "split", "name", "built", "connectivity_exact", "chamfer", "hausdorff",
               "error")


def parse_ks(text: str) -> list:
    """``"100,500,all"`` -> ``[100, 500, "all"]``; :class:`ValueError` with the bad item otherwise."""
    out = []
    for item in text.split(","):
        item = item.strip()
        if item == "all":
            out.append("all")
            continue
        if not item.isdigit() or int(item) < 1:
            raise ValueError(f"bad K {item!r}: give positive integers (or 'all') separated by commas")
        out.append(int(item))
    if not out:
        raise ValueError("no K given")
    return out


@dataclass(frozen=True)
class Reference:
    """What a studied mesh is compared with.

    Attributes
    ----------
    program : Program
        Its default decomposed program.
    seed : Seed
        Its seed mesh, start patch and reference vertex.
    F : (m, 4) int64
        The faces of the rebuild with its own records.
    V : (n, 3) float64
        The dataset mesh's positions in that numbering.
    points : (samples, 3) float64
        Points sampled on ``(V, F)``.
    diagonal : float
    """

    program: object
    seed: Seed
    F: np.ndarray
    V: np.ndarray
    points: np.ndarray
    diagonal: float


def reference_for(data_dir, mesh, *, samples: int, seed: int) -> Reference:
    """Build ``mesh`` (a :class:`DecomposedMesh`) with its own records and match it to the dataset mesh.

    Raises :class:`CodebookError` when the rebuild is not the dataset mesh
    (the decomposition's own check failed or the files changed since).
    """
    from scipy.spatial import cKDTree

    from ..decomposition import compare_meshes

    folder = decomposed_dir(data_dir)
    fname, text = mesh.programs[0]
    program = parse_program(text, path=fname)
    sd = own_seed(data_dir, mesh, program)
    try:
        oV, oF = read_mesh(Path(data_dir) / mesh.file)
        own = build(program, mesh.records, sd).mesh
    except TeemeshError as e:
        raise CodebookError(f"{mesh.name}: cannot rebuild it from its own records: {e.message}",
                            hint=f"delete {folder / (mesh.name + '.json')} and decompose again") from None
    dist, idx = cKDTree(oV).query(own.V)
    diag = bbox_diagonal(oV)
    inv = np.full(len(oV), -1, dtype=np.int64)
    inv[idx] = np.arange(len(idx))
    cmp = compare_meshes(QuadMesh(oV, oF), own, inv) if (inv >= 0).all() and len(oV) == len(own.V) else None
    if cmp is None or not cmp["same_connectivity"] or dist.max() > 1e-6 * diag:
        raise CodebookError(f"{mesh.name}: the rebuild with its own records is not the dataset mesh",
                            hint=f"delete {folder / (mesh.name + '.json')} and decompose again")
    V = oV[idx]
    return Reference(program, sd, own.F, V, sample_surface(V, own.F, samples, seed=seed), diag)


@dataclass
class StudyResult:
    """Rows of the study (dicts with :data:`SUMMARY_FIELDS` / :data:`MESH_FIELDS`) and the files written."""

    summary: list
    meshes: list
    files: list = field(default_factory=list)

    def summary_csv(self) -> str:
        return _csv(SUMMARY_FIELDS, self.summary)

    def meshes_csv(self) -> str:
        return _csv(MESH_FIELDS, self.meshes)


def _csv(fields, rows) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r[k] is None else r[k]) for k in fields})
    return buf.getvalue()


def _summarise(k, size, split, rows) -> dict:
    ok = [r for r in rows if r["built"]]
    ch = np.array([r["chamfer"] for r in ok])
    hd = np.array([r["hausdorff"] for r in ok])
    stat = (lambda f, a: float(f(a)) if len(a) else None)
    return {"k": k, "codebook_size": size, "split": split, "meshes": len(rows), "built": len(ok),
            "failures": len(rows) - len(ok),
            "connectivity_exact_rate": sum(r["connectivity_exact"] for r in rows) / len(rows) if rows else None,
            "chamfer_mean": stat(np.mean, ch), "chamfer_median": stat(np.median, ch), "chamfer_max": stat(np.max, ch),
            "hausdorff_mean": stat(np.mean, hd), "hausdorff_max": stat(np.max, hd)}


def reconstruction_study(data_dir, ks, *, split: str = "test", out=None, seed: int = 0, samples: int = 10_000,
                         max_meshes: int | None = None, force: bool = False, encoding: str = "closed-loop",
                         candidates: int = DEFAULT_CANDIDATES) -> StudyResult:
    """Rebuild training and ``split`` meshes with a clustered codebook for each K.

    Parameters
    ----------
    data_dir : path
        A decomposed dataset.
    ks : list of int or "all"
        Codebook sizes asked for; ``"all"`` is the number of training records.
    split : {"train", "val", "test"}
        The held-out split studied beside ``train``.
    out : path, optional
        Folder for ``reconstruction.csv`` (one row per K and split),
        ``reconstruction_meshes.csv`` (per mesh), ``reconstruction.png`` (the
        curves) and ``strip.png`` (one shape at each K: of the first
        :data:`STRIP_CANDIDATES` meshes of ``split`` and of ``train``, the
        one that builds at the most K, held-out first); nothing is written
        when ``None``.
    seed : int
        K-means and surface-sampling seed.
    samples : int
        Points sampled per surface.
    max_meshes : int, optional
        Study at most this many meshes of each split (all training meshes
        are still clustered).
    force : bool
        Replace existing output files.
    encoding : {"closed-loop", "nearest"}
        How each step's record is chosen, as :func:`teemesh.codebook.build_codebook` does.
    candidates : int
        Records tried per step by ``closed-loop``.
    """
    if split not in SPLITS:
        raise CodebookError(f"unknown split {split!r}", hint=f"use one of {', '.join(SPLITS)}")
    check_encoding(encoding, candidates)
    files = {name: Path(out) / name for name in ("reconstruction.csv", "reconstruction_meshes.csv",
                                                 "reconstruction.png", "strip.png")} if out is not None else {}
    if not force:
        for p in files.values():
            if p.exists():
                raise CodebookError(f"{p} exists", hint="pass --force to overwrite it")
    if out is not None and importlib.util.find_spec("matplotlib") is None:     # before the long part
        raise CodebookError("the reconstruction plot needs matplotlib", hint="pip install 'teemesh[plot]'")
    manifest = read_manifest(data_dir)
    meshes = load_decomposed(data_dir, manifest, splits=tuple(dict.fromkeys(("train", split))))
    n_train = sum(len(m.records) for m in meshes if m.split == "train")
    ks = [n_train if k == "all" else int(k) for k in ks]
    studied = {s: [m for m in meshes if m.split == s][:max_meshes] for s in dict.fromkeys(("train", split))}
    features = mesh_features(meshes)
    refs = {m.name: reference_for(data_dir, m, samples=samples, seed=seed)
            for ms in studied.values() for m in ms}
    summary, per_mesh = [], []
    strip_meshes = list({m.name: m for m in studied[split][:STRIP_CANDIDATES]
                       + studied["train"][:STRIP_CANDIDATES]}.values())
    strips = {m.name: [] for m in strip_meshes}
    bar = progress(total=len(ks) * len(refs), desc="study", unit="build")
    for k in ks:
        cb = cluster_dataset(meshes, features, k, seed=seed)
        for s, ms in studied.items():
            rows = []
            for m in ms:
                ref = refs[m.name]
                row = {"k": k, "codebook_size": cb.size, "split": s, "name": m.name, "built": False,
                       "connectivity_exact": False, "chamfer": None, "hausdorff": None, "error": None}
                ext, got = encode_program(m, ref.program, ref.seed, cb, features, encoding, candidates)
                if got is None:
                    try:
                        got = build(rewrite_steps(ref.program, ext, cb.checksum, cb.size), cb.records, ref.seed).mesh
                    except TeemeshError as e:
                        row["error"] = e.message
                if got is not None:
                    P = sample_surface(got.V, got.F, samples, seed=seed)
                    row.update(built=True, connectivity_exact=bool(got.F.shape == ref.F.shape
                                                                   and np.array_equal(got.F, ref.F)),
                               chamfer=chamfer(ref.points, P) / ref.diagonal,
                               hausdorff=hausdorff(ref.points, P) / ref.diagonal)
                if m.name in strips:
                    strips[m.name].append((cb.size, got))
                rows.append(row)
                bar.update(1)
            per_mesh += rows
            summary.append(_summarise(k, cb.size, s, rows))
    bar.close()
    result = StudyResult(summary, per_mesh)
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
        atomic_write(files["reconstruction.csv"], result.summary_csv().encode(), overwrite=force)
        atomic_write(files["reconstruction_meshes.csv"], result.meshes_csv().encode(), overwrite=force)
        _plot(summary, files["reconstruction.png"], force)
        result.files = [files["reconstruction.csv"], files["reconstruction_meshes.csv"], files["reconstruction.png"]]
        if strip_meshes:                      # the shape that builds at the most K (held-out first on ties)
            shown = max(strip_meshes, key=lambda m: sum(g is not None for _, g in strips[m.name]))
            _strip(refs[shown.name], shown.name, strips[shown.name], files["strip.png"], force)
            result.files.append(files["strip.png"])
    return result


def _plot(summary, path: Path, force: bool) -> None:
    """Chamfer / Hausdorff and the exact-connectivity and failure rates against the codebook size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4), dpi=100)
    nan = (lambda v: np.nan if v is None else v)
    for split in dict.fromkeys(r["split"] for r in summary):
        rows = [r for r in summary if r["split"] == split]
        x = [r["codebook_size"] for r in rows]
        ax.plot(x, [nan(r["chamfer_mean"]) for r in rows], "o-", label=f"{split}: Chamfer (mean)")
        ax.plot(x, [nan(r["hausdorff_mean"]) for r in rows], "s--", label=f"{split}: Hausdorff (mean)")
        bx.plot(x, [nan(r["connectivity_exact_rate"]) for r in rows], "o-", label=f"{split}: exact connectivity")
        bx.plot(x, [r["failures"] / r["meshes"] if r["meshes"] else np.nan for r in rows], "x--",
                label=f"{split}: build failures")
    for a in (ax, bx):
        a.set_xscale("log")
        a.set_xlabel("codebook size K")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    ax.set_ylabel("distance / bbox diagonal")
    bx.set_ylabel("fraction of meshes")
    bx.set_ylim(-0.05, 1.05)
    fig.suptitle("Reconstruction against codebook size")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    atomic_write(path, buf.getvalue(), overwrite=force)


def _strip(ref: Reference, name: str, rebuilt, path: Path, force: bool) -> None:
    """The dataset mesh, then its rebuild at each K (a blank tile where it failed), framed alike."""
    from ..render import grid, render_mesh, write_png

    size = (200, 200)
    images = [render_mesh(ref.V, ref.F, size=size, fit=ref.V)]
    labels = [f"{name} input"]
    for n, got in rebuilt:
        images.append(render_mesh(got.V, got.F, size=size, fit=ref.V) if got is not None
                      else np.full((size[1], size[0], 3), 255, dtype=np.uint8))
        labels.append(f"K={n}" + ("" if got is not None else " failed"))
    write_png(path, grid(images, ncols=len(images), labels=labels), overwrite=force)

"""Intake of a folder of user meshes: keep the FEQ ones, say why the others were rejected."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from .._files import atomic_write
from ..errors import TeemeshError
from ..mesh.feq import check_feq
from ..mesh.io import read_mesh
from ..mesh.subdivide import catmull_clark
from ..progress import progress
from .manifest import DatasetError, assign_splits, make_manifest, obj_bytes, prepare_out, write_manifest

__all__ = ["MESH_SUFFIXES", "mesh_files", "intake_folder"]

MESH_SUFFIXES = (".obj", ".off", ".ply")


def mesh_files(src) -> list[Path]:
    """The mesh files directly in ``src`` (``.obj``, ``.off``, ``.ply``, any case), sorted by name.

    Raises
    ------
    DatasetError
        ``src`` is not a folder or holds no mesh file.
    """
    src = Path(src)
    if not src.is_dir():
        raise DatasetError(f"{src} is not a folder", hint="--from takes a folder of .obj/.off/.ply meshes")
    files = sorted((p for p in src.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES
                    and not p.name.startswith(".")), key=lambda p: p.name)
    if not files:
        raise DatasetError(f"{src} holds no mesh file", hint="--from takes a folder of .obj/.off/.ply meshes")
    return files


def _unique_name(stem: str, taken: set) -> str:
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", stem) or "mesh"
    name, k = base, 2
    while name in taken:
        name, k = f"{base}_{k}", k + 1
    taken.add(name)
    return name


def intake_folder(src, out, *, seed: int = 0, levels: int = 0, force: bool = False) -> dict:
    """Copy the FEQ meshes of the folder ``src`` into the dataset folder ``out``.

    Each kept mesh is written as ``out/<stem>.obj`` (coordinates unchanged,
    subdivided ``levels`` times); the manifest (family ``folder``) lists them
    with ``params = {"source": file name}`` and splits fixed by ``seed``, and
    ``rejected`` lists every other mesh file with a ``reason``, the violation
    ``kind`` (``unreadable`` for a file that cannot be read, otherwise one of
    :data:`teemesh.mesh.VIOLATION_KINDS`) and, for FEQ violations, ``where``
    (the location :func:`teemesh.mesh.check_feq` gives: face, edge, vertex, loop).

    Returns
    -------
    dict (the manifest, also written to ``out/manifest.json``)

    Raises
    ------
    DatasetError
        ``src`` is not a folder of meshes, or ``out`` is not empty and not ``force``.
    """
    if int(levels) != levels or not 0 <= levels <= 6:
        raise DatasetError(f"--levels must be an integer in 0..6, got {levels}")
    files = mesh_files(src)
    out = prepare_out(out, force)
    kept, rejected, taken = [], [], set()
    for path in progress(files, desc="dataset --from", unit="mesh"):
        try:
            V, F = read_mesh(path)
        except TeemeshError as e:
            rejected.append({"file": path.name, "kind": "unreadable", "reason": f"unreadable: {e.message}"})
            continue
        report = check_feq(V, F)
        if not report.feq:
            v = report.violation
            rejected.append({"file": path.name, "kind": v.kind, "reason": f"not FEQ: {v.kind}: {v.message}",
                             "where": v.where})
            continue
        mesh = catmull_clark(report.mesh, levels) if levels else report.mesh
        kept.append((path, _unique_name(path.stem, taken), mesh))
    splits = assign_splits(len(kept), seed)
    meshes = []
    for (path, name, mesh), split in zip(kept, splits):
        data = obj_bytes(mesh.V, mesh.F, comment=f"teemesh dataset from {path.name} levels {levels}")
        atomic_write(out / f"{name}.obj", data, overwrite=force)
        meshes.append({"name": name, "file": f"{name}.obj", "family": "folder", "params": {"source": path.name},
                       "split": split, "faces": int(mesh.n_faces), "vertices": int(mesh.n_vertices),
                       "sha256": hashlib.sha256(data).hexdigest()})
    manifest = make_manifest("folder", seed, len(meshes), levels, meshes, rejected)
    write_manifest(out, manifest, force)
    return manifest

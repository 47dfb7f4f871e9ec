"""Writing a synthetic dataset of one family: OBJ files plus ``manifest.json``."""

from __future__ import annotations

import hashlib

import numpy as np

from .._files import atomic_write
from ..mesh.feq import check_feq
from ..mesh.halfedge import QuadMesh
from ..mesh.subdivide import catmull_clark
from ..progress import progress
from .families import FAMILIES, make_mesh
from .manifest import (DatasetError, assign_splits, held_out_fractions, make_manifest, mesh_seed, obj_bytes,
                       prepare_out, write_manifest)

__all__ = ["DECIMALS", "finish_mesh", "generate_dataset"]

#: Coordinates are rounded to this many decimals before writing (short, platform-stable text).
DECIMALS = 9


def finish_mesh(mesh: QuadMesh, levels: int, what: str) -> QuadMesh:
    """Check ``mesh`` is FEQ, subdivide it ``levels`` times (Catmull–Clark), round its coordinates.

    Raises
    ------
    DatasetError
        The mesh is not FEQ (``what`` names it in the message).
    """
    report = check_feq(mesh.V, mesh.F)
    if not report.feq:
        v = report.violation
        raise DatasetError(f"{what} is not FEQ: {v.kind}: {v.message}",
                           hint="this is a bug in the generator; please report the family, seed and parameters")
    if levels:
        mesh = catmull_clark(report.mesh, levels)
    return mesh.copy_with(np.round(mesh.V, DECIMALS) + 0.0)


def generate_dataset(family: str, n: int, seed: int, out, *, levels: int = 0, force: bool = False,
                     val: int | None = None, test: int | None = None) -> dict:
    """Generate ``n`` meshes of ``family`` into the folder ``out``.

    Mesh ``i`` is ``make_mesh(family, mesh_seed(seed, i))``, checked FEQ,
    subdivided ``levels`` times, written as ``out/<family>_<i>.obj``; splits come
    from :func:`~teemesh.datasets.manifest.assign_splits` with ``seed``. Same
    arguments -> the same bytes in every file.

    Parameters
    ----------
    family : str
        A key of :data:`~teemesh.datasets.families.FAMILIES`.
    n : int >= 1
    seed : int >= 0
    out : path
        Created if missing; an existing non-empty folder needs ``force``.
    levels : int >= 0
        Catmull–Clark levels (each multiplies the face count by 4).
    force : bool
        Write into a non-empty folder, replacing files of the same names.
    val, test : int, optional
        Meshes held out for validation and test (default: 10% of ``n`` each). Mesh ``i`` does not
        depend on them (nor on ``n``), so a larger dataset of the same seed holds the same files.

    Returns
    -------
    dict
        The manifest (also written to ``out/manifest.json``).

    Raises
    ------
    DatasetError
    """
    if family not in FAMILIES:
        raise DatasetError(f"unknown family {family!r}", hint=f"choose one of {', '.join(sorted(FAMILIES))}")
    if int(n) != n or n < 1:
        raise DatasetError(f"--n must be a positive integer, got {n}")
    if int(seed) != seed or seed < 0:
        raise DatasetError(f"--seed must be a non-negative integer, got {seed}")
    if int(levels) != levels or not 0 <= levels <= 6:
        raise DatasetError(f"--levels must be an integer in 0..6, got {levels}")
    fractions = held_out_fractions(n, val, test)
    out = prepare_out(out, force)
    splits = assign_splits(n, seed, fractions)
    width = max(4, len(str(n - 1)))
    meshes = []
    for i in progress(range(n), desc=f"dataset {family}", unit="mesh"):
        name = f"{family}_{i:0{width}d}"
        s = mesh_seed(seed, i)
        mesh, params = make_mesh(family, s)
        mesh = finish_mesh(mesh, levels, f"{name} (seed {s})")
        data = obj_bytes(mesh.V, mesh.F, comment=f"teemesh dataset {family} seed {s} levels {levels}")
        atomic_write(out / f"{name}.obj", data, overwrite=force)
        meshes.append({"name": name, "file": f"{name}.obj", "family": family, "seed": s, "params": params,
                       "split": splits[i], "faces": int(mesh.n_faces), "vertices": int(mesh.n_vertices),
                       "sha256": hashlib.sha256(data).hexdigest()})
    manifest = make_manifest(family, seed, n, levels, meshes, fractions=fractions)
    write_manifest(out, manifest, force)
    return manifest

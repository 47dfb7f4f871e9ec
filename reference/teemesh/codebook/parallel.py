"""Decompose a whole dataset in parallel, resumably.

The map runs on any :class:`concurrent.futures.Executor`: a process pool by
default (``workers``), or one you pass, such as a Dask cluster's::

    from distributed import Client
    with Client("tcp://scheduler:8786") as client:
        decompose_dataset("data/hands", executor=client.get_executor())

A task gets the mesh arrays and returns the programs, records and seed mesh;
only the calling process reads and writes the dataset folder, so workers need
no shared file system. Each mesh's status file is written last, so an
interrupted run resumes where it stopped: a mesh whose status matches the
input file's sha256, ``orders`` and ``seed`` is skipped, and the files a killed
run was writing are removed.
"""

from __future__ import annotations

import glob
import hashlib
import json
import time
from concurrent.futures import FIRST_COMPLETED, Executor, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np

from .. import background
from .._files import remove_partial_writes
from ..errors import TeemeshError
from ..progress import progress
from .store import decomposed_dir, read_manifest, read_status

__all__ = ["IN_FLIGHT", "decompose_mesh", "decompose_dataset"]

IN_FLIGHT = 256


def _failed(name: str, error: str | None, faces: int | None = None) -> dict:
    return {"name": name, "ok": False, "error": error, "faces": faces, "extrusions": None, "tokens": None,
            "connectivity_exact": False, "max_error": None}


def decompose_mesh(name: str, V: np.ndarray, F: np.ndarray, orders: int = 1, seed: int = 0,
                   collapse_order: str = "area", root_face: int | None = None) -> dict:
    """Decompose one mesh (the task each worker runs; module-level, so it pickles).

    Parameters
    ----------
    name : str
    V : (n, 3) float64
    F : (m, 4) int64
    orders, seed : int
    collapse_order : str
    root_face : int, optional
        As :func:`teemesh.decomposition.decompose`.

    Returns
    -------
    dict
        ``status`` (the status fields), and when it succeeded ``texts`` (the
        distinct program texts, default order first), ``records`` (list of
        ExtrusionRecord), ``seed_V`` and ``seed_F`` (the seed mesh). A mesh
        that cannot be decomposed is ``status["ok"] == False`` with the
        reason in ``status["error"]``, never an exception.
    """
    from ..decomposition import compare_meshes, decompose
    from ..mesh.halfedge import QuadMesh
    from ..tee.execute import portable_program
    from ..tee.writer import count_tokens, write

    status = _failed(name, None, int(len(F)))
    try:
        mesh = QuadMesh(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64))
        dec = decompose(mesh, seed=seed, orders=orders, collapse_order=collapse_order, root_face=root_face)
        cmp = compare_meshes(dec.mesh, dec.rebuilt, dec.vertex_map, dec.face_map)
        texts = []
        for v in dec.variants:                 # unshared variants (another seed) cannot use the one npz
            if v.program is not None and v.shared:
                text = write(portable_program(v.program, dec.codebook, dec.seed))
                if text not in texts:
                    texts.append(text)
    except (TeemeshError, ValueError, ArithmeticError, RecursionError) as e:
        status["error"] = f"{type(e).__name__}: {getattr(e, 'message', e)}"
        return {"status": status}
    status.update(ok=True, extrusions=len(dec.extrusions), tokens=count_tokens(texts[0]),
                  connectivity_exact=cmp["same_connectivity"], max_error=cmp["max_error"])
    return {"status": status, "texts": texts, "records": list(dec.codebook), "seed_V": dec.seed.mesh.V,
            "seed_F": dec.seed.mesh.F}


def _sha256_file(path: Path) -> str:
    from ..inputs import read_regular

    return hashlib.sha256(read_regular(path, "mesh")).hexdigest()


def _is_done(data_dir, name: str, source_sha: str, orders: int, seed: int, collapse_order: str,
             root_face: int | None) -> bool:
    """The status matches the input and settings, and a decomposed mesh still has its files
    (programs, seed mesh, and records that load with their checksum)."""
    from ..geometry.records import RecordError, load_records
    from ..inputs import InputFileError, contained

    st = read_status(data_dir, name)
    if st is None or st.get("source_sha256") != source_sha or st.get("orders") != orders or st.get("seed") != seed \
            or st.get("collapse_order", "area") != collapse_order or st.get("root_face") != root_face:
        return False
    if not st.get("ok"):
        return True
    folder = decomposed_dir(data_dir)
    try:
        files = [contained(folder, f) for f in st.get("programs") or ()] + [folder / f"{name}.seed.obj"]
        load_records(folder / f"{name}.npz")
    except (InputFileError, RecordError, TypeError):
        return False
    return bool(st.get("programs")) and all(f.is_file() and f.stat().st_size > 0 for f in files)


def _write_result(data_dir, name: str, result: dict, extra: dict) -> dict:
    """Write one mesh's files, the status last; returns the status."""
    from ..geometry.records import save_records
    from .._files import atomic_write
    from ..mesh.io import write_mesh

    folder = decomposed_dir(data_dir)
    (folder / f"{name}.json").unlink(missing_ok=True)          # not done until the new status is written
    status = {**result["status"], **extra, "programs": []}
    if status["ok"]:
        save_records(folder / f"{name}.npz", result["records"],
                     meta={"name": name, "source_sha256": extra["source_sha256"]})
        write_mesh(folder / f"{name}.seed.obj", result["seed_V"], result["seed_F"], overwrite=True)
        files = [f"{name}.tee"] + [f"{name}.order{k}.tee" for k in range(1, len(result["texts"]))]
        for f, text in zip(files, result["texts"]):
            atomic_write(folder / f, text.encode("utf-8"), overwrite=True)
        status["programs"] = files
    for stale in folder.glob(f"{glob.escape(name)}.order*.tee"):            # left by an earlier run with more orders
        if stale.name not in status["programs"]:
            stale.unlink()
    atomic_write(folder / f"{name}.json", (json.dumps(status, sort_keys=True, indent=1) + "\n").encode(),
                 overwrite=True)
    return status


def decompose_dataset(data_dir, *, executor: Executor | None = None, workers: int = 1, orders: int = 1,
                      seed: int = 0, collapse_order: str = "area", root_face: int | None = None) -> dict:
    """Decompose every mesh of a dataset into ``DATA/decomposed/`` (see :mod:`teemesh.codebook.store`).

    Parameters
    ----------
    data_dir : path
        A dataset folder with ``manifest.json`` (interface A).
    executor : concurrent.futures.Executor, optional
        Runs the tasks (e.g. ``distributed.Client(...).get_executor()``);
        it is not shut down here.
    workers : int
        Without ``executor``: 1 runs in this process, more start a process pool.
    orders, seed : int
        Extrusion orders per mesh and their seed (:func:`teemesh.decomposition.decompose`).
    collapse_order : {"area", "faces"}
        Leaves collapsed smallest area or fewest faces first (:func:`teemesh.decomposition.decompose`).
    root_face : int, optional
        The face no collapse removes, the same id in every mesh (meshes of one connectivity, such as
        a family's: :attr:`teemesh.datasets.Family.root_face`); recorded in each status.

    Returns
    -------
    dict
        ``meshes`` (in the manifest), ``decomposed`` (this run), ``skipped``
        (already done), ``ok`` and ``failed`` (all done meshes), ``failures``
        (``[{"name", "error"}]``), ``seconds`` and ``meshes_per_second`` (this run).
    """
    from ..errors import MeshIOError
    from ..inputs import InputFileError
    from ..mesh.io import read_mesh

    if workers < 1 or orders < 1:
        raise ValueError("workers and orders must be positive")
    manifest = read_manifest(data_dir)
    data = Path(data_dir)
    decomposed_dir(data).mkdir(exist_ok=True)
    remove_partial_writes(decomposed_dir(data))             # a killed run's unfinished writes
    todo, skipped = [], 0
    for m in manifest["meshes"]:
        path = data / m["file"]
        try:
            sha = _sha256_file(path)
        except InputFileError as e:
            raise TeemeshError(f"cannot read a mesh of the manifest: {e.message}") from None
        except OSError as e:
            raise TeemeshError(f"{path}: cannot read a mesh of the manifest: {e.strerror or e}") from None
        if _is_done(data, m["name"], sha, orders, seed, collapse_order, root_face):
            skipped += 1
        else:
            todo.append((m, sha))
    t0 = time.perf_counter()
    own = executor is None and workers > 1
    pool = ProcessPoolExecutor(max_workers=workers, initializer=background.single_thread) if own else executor
    window = 4 * workers if own else IN_FLIGHT       # tasks in flight (bounds the memory they hold)
    bar = progress(total=len(todo), desc="decompose", unit="mesh")

    def finish(name, result, extra):
        _write_result(data, name, result, extra)
        bar.update(1)

    try:
        pending = {}
        queue = list(reversed(todo))
        while queue or pending:
            while queue and len(pending) < window:
                m, sha = queue.pop()
                extra = {"source_sha256": sha, "orders": orders, "seed": seed, "collapse_order": collapse_order,
                         "file": m["file"], **({} if root_face is None else {"root_face": root_face})}
                try:
                    V, F = read_mesh(data / m["file"])
                except MeshIOError as e:
                    finish(m["name"], {"status": _failed(m["name"], str(e))}, extra)
                    continue
                if pool is None:
                    finish(m["name"], decompose_mesh(m["name"], V, F, orders, seed, collapse_order, root_face), extra)
                else:
                    pending[pool.submit(decompose_mesh, m["name"], V, F, orders, seed, collapse_order, root_face)] = \
                        (m["name"], extra)
            if pending:
                done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for fut in done:
                    name, extra = pending.pop(fut)
                    finish(name, fut.result(), extra)
    finally:
        bar.close()
        if own:
            pool.shutdown(cancel_futures=True)
    seconds = time.perf_counter() - t0
    statuses = [read_status(data, m["name"]) or {} for m in manifest["meshes"]]
    failures = [{"name": s.get("name"), "error": s.get("error")} for s in statuses if s and not s.get("ok")]
    return {"meshes": len(manifest["meshes"]), "decomposed": len(todo), "skipped": skipped,
            "ok": sum(bool(s.get("ok")) for s in statuses), "failed": len(failures), "failures": failures,
            "seconds": seconds, "meshes_per_second": len(todo) / seconds if todo and seconds > 0 else None}

"""Dataset manifests (``DATA/manifest.json``, format ``teemesh.dataset/1``): splits, hashes, validation.

A manifest lists every mesh of a dataset folder with its family, parameters
and split, and carries the SHA-256 of the canonical JSON of that list, so that
a codebook built from the folder can name exactly what it was built from.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from .._files import atomic_write, remove_partial_writes
from ..errors import TeemeshError
from ..inputs import InputFileError, read_json

__all__ = ["FORMAT", "MANIFEST", "SPLITS", "SPLIT_FRACTIONS", "DatasetError", "assign_splits", "held_out_fractions",
           "mesh_seed", "canonical_json", "meshes_sha256", "obj_bytes", "make_manifest", "write_manifest",
           "load_manifest", "prepare_out"]

FORMAT = "teemesh.dataset/1"
MANIFEST = "manifest.json"
SPLITS = ("train", "val", "test")
SPLIT_FRACTIONS = {"train": 0.8, "val": 0.1, "test": 0.1}
_ENTRY_KEYS = {"name": str, "file": str, "family": str, "params": dict, "split": str, "faces": int, "sha256": str}
_TOP_KEYS = {"format": str, "family": str, "seed": int, "n": int, "levels": int, "split_fractions": dict,
             "sha256": str, "meshes": list}


class DatasetError(TeemeshError):
    """A dataset folder or manifest that cannot be used (``TM-DATASET``)."""

    code = "TM-DATASET"


def mesh_seed(seed: int, index: int) -> int:
    """The seed of mesh ``index`` of a dataset with ``seed``: independent streams per mesh."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def held_out_fractions(n: int, val: int | None = None, test: int | None = None) -> dict:
    """Split fractions of ``n`` meshes that hold out exactly ``val`` and ``test`` of them (each ``None``: its
    default fraction; both ``None``: :data:`SPLIT_FRACTIONS`). With a count given, the fractions are
    those of the counts :func:`assign_splits` then draws (at least one each once ``n >= 3``).

    Raises
    ------
    DatasetError
        A count below 0, or counts that leave no training mesh.
    """
    f = dict(SPLIT_FRACTIONS)
    if val is None and test is None:
        return f
    for split, count in (("val", val), ("test", test)):
        if count is None:
            continue
        if int(count) != count or count < 0:
            raise DatasetError(f"--{split} must be a non-negative integer, got {count}")
        f[split] = int(count) / n
    n_val, n_test = _held_out(n, f)
    if n_val + n_test >= n:
        raise DatasetError(f"--val and --test hold out {n_val + n_test} of {n} meshes, leaving none to train on",
                           hint="lower --val / --test or raise --n")
    return {"train": (n - n_val - n_test) / n, "val": n_val / n, "test": n_test / n}


def _held_out(n: int, f: dict) -> tuple[int, int]:
    """(val, test) counts of ``n`` meshes for the fractions ``f``."""
    n_val, n_test = (int(math.floor(f[s] * n + 0.5)) for s in ("val", "test"))
    if n >= 3:
        n_val, n_test = max(1, n_val), max(1, n_test)
    return min(n_val, n), min(n_test, max(0, n - n_val))


def assign_splits(n: int, seed: int, fractions: dict | None = None) -> list[str]:
    """Split labels for ``n`` meshes, fixed by ``seed``.

    ``round(fraction * n)`` meshes go to ``val`` and to ``test`` (at least one
    each once ``n >= 3``), the rest to ``train``; which meshes is a
    permutation drawn from ``numpy.random.default_rng(seed)``.

    Returns
    -------
    list of str, length ``n``
    """
    n_val, n_test = _held_out(n, SPLIT_FRACTIONS if fractions is None else fractions)
    labels = np.array(["train"] * (n - n_val - n_test) + ["val"] * n_val + ["test"] * n_test, dtype=object)
    order = np.random.default_rng(int(seed)).permutation(n)
    out = np.empty(n, dtype=object)
    out[order] = labels
    return [str(s) for s in out]


def canonical_json(value) -> str:
    """Sorted keys, no spaces: the form that is hashed."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def meshes_sha256(meshes: list) -> str:
    """Hex SHA-256 of the canonical JSON of a manifest's ``meshes`` list."""
    return hashlib.sha256(canonical_json(meshes).encode("ascii")).hexdigest()


def obj_bytes(V: np.ndarray, F: np.ndarray, comment: str = "teemesh") -> bytes:
    """OBJ text of ``V (n, 3) float64``, ``F (m, 4) int64`` (1-based, ``repr`` floats) as bytes."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    head = f"# {comment}\n"
    verts = ("v %r %r %r\n" * len(V)) % tuple(V.ravel().tolist())
    faces = ("f %d %d %d %d\n" * len(F)) % tuple((F + 1).ravel().tolist())
    return (head + verts + faces).encode("ascii")


def make_manifest(family: str, seed: int, n: int, levels: int, meshes: list, rejected: list | None = None,
                  fractions: dict | None = None) -> dict:
    """The manifest dict (``rejected`` only for folder intake; ``fractions`` default ``SPLIT_FRACTIONS``)."""
    out = {"format": FORMAT, "family": family, "seed": int(seed), "n": int(n), "levels": int(levels),
           "split_fractions": dict(SPLIT_FRACTIONS if fractions is None else fractions),
           "sha256": meshes_sha256(meshes), "meshes": meshes}
    if rejected is not None:
        out["rejected"] = rejected
    return out


def write_manifest(out: Path, manifest: dict, force: bool) -> None:
    """Write ``out/manifest.json`` atomically (indented, sorted keys, trailing newline).

    With ``force``, the mesh files the manifest it replaces listed and this one does
    not (an earlier run with a larger ``--n``) are removed once it is written.
    """
    text = json.dumps(manifest, sort_keys=True, indent=1, allow_nan=False) + "\n"
    earlier = _listed_files(out) if force else set()
    atomic_write(Path(out) / MANIFEST, text.encode("ascii"), overwrite=force)
    for name in sorted(earlier - {m["file"] for m in manifest["meshes"]}):
        (Path(out) / name).unlink(missing_ok=True)


def _listed_files(out) -> set[str]:
    """The plain file names the manifest in ``out`` lists (none when it is missing or unreadable)."""
    try:
        doc = read_json(Path(out) / MANIFEST)
    except InputFileError:
        return set()
    meshes = doc.get("meshes") if isinstance(doc, dict) else None
    return {m["file"] for m in meshes or () if isinstance(m, dict) and isinstance(m.get("file"), str)
            and m["file"] and Path(m["file"]).name == m["file"] and m["file"] != MANIFEST}


def prepare_out(out, force: bool) -> Path:
    """Create the output folder; refuse an existing non-empty one without ``force``. With
    ``force``, the partial files of a run that was killed while writing there are removed."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DatasetError(f"{out} exists and is not a folder", hint="choose another --out")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise DatasetError(f"{out} exists and is not empty", hint="pass --force to write into it anyway")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise DatasetError(f"cannot create {out}: {e.strerror}") from None
    if force:
        remove_partial_writes(out)
    return out


def _fail(where: str, message: str) -> DatasetError:
    return DatasetError(f"{where}: {message}", hint="regenerate it with `teemesh dataset`")


def load_manifest(data_dir, *, check_files: bool = True) -> dict:
    """Read and validate ``data_dir/manifest.json``.

    Checks the format tag, the keys and their types, that names and files are
    unique, splits are ``train``/``val``/``test``, the ``sha256`` of the
    meshes list, and (``check_files``) that every file exists.

    Returns
    -------
    dict (the manifest)

    Raises
    ------
    DatasetError
    """
    path = Path(data_dir) / MANIFEST
    if not path.exists():
        raise DatasetError(f"{path}: no manifest", hint="make a dataset with `teemesh dataset FAMILY --out DIR`")
    try:
        manifest = read_json(path)
    except InputFileError as e:
        raise _fail(str(path), f"not readable JSON ({e.detail})") from None
    if not isinstance(manifest, dict):
        raise _fail(str(path), "the manifest is not a JSON object")
    if manifest.get("format") != FORMAT:
        raise _fail(str(path), f"format is {manifest.get('format')!r}, expected {FORMAT!r}")
    for key, kind in _TOP_KEYS.items():
        if not isinstance(manifest.get(key), kind) or isinstance(manifest.get(key), bool):
            raise _fail(str(path), f"key {key!r} missing or not a {kind.__name__}")
    names, files = set(), set()
    for i, entry in enumerate(manifest["meshes"]):
        where = f"{path}: meshes[{i}]"
        if not isinstance(entry, dict):
            raise _fail(where, "not a JSON object")
        for key, kind in _ENTRY_KEYS.items():
            if not isinstance(entry.get(key), kind) or isinstance(entry.get(key), bool):
                raise _fail(where, f"key {key!r} missing or not a {kind.__name__}")
        if entry["split"] not in SPLITS:
            raise _fail(where, f"split {entry['split']!r} is not one of {', '.join(SPLITS)}")
        if entry["name"] in names or entry["file"] in files:
            raise _fail(where, f"mesh {entry['name']!r} (file {entry['file']!r}) is listed twice")
        if Path(entry["file"]).name != entry["file"]:
            raise _fail(where, f"file {entry['file']!r} is not a plain file name inside the folder")
        names.add(entry["name"])
        files.add(entry["file"])
        if check_files and not (Path(data_dir) / entry["file"]).is_file():
            raise _fail(where, f"file {entry['file']!r} does not exist")
    if len(manifest["meshes"]) != manifest["n"]:
        raise _fail(str(path), f"n is {manifest['n']} but {len(manifest['meshes'])} meshes are listed")
    if meshes_sha256(manifest["meshes"]) != manifest["sha256"]:
        raise _fail(str(path), "sha256 does not match the meshes list (the manifest was edited)")
    return manifest

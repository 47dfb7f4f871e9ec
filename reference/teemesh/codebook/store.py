"""The dataset folder as the codebook tools see it: the manifest (interface A)
and the decomposed folder ``DATA/decomposed/`` that :func:`decompose_dataset`
fills.

Per mesh ``<name>`` the decomposed folder holds ``<name>.tee`` (the default
program) and ``<name>.order<k>.tee`` (more extrusion orders), ``<name>.npz``
(its uncompressed records, :func:`teemesh.geometry.records.save_records`),
``<name>.seed.obj`` (the pillow at the positions the collapses left) and
``<name>.json`` (the status, written last: a mesh with a status is done).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import TeemeshError
from ..inputs import InputFileError, contained, read_json, read_regular

__all__ = ["CodebookError", "DECOMPOSED", "SPLITS", "read_manifest", "decomposed_dir", "read_status",
           "DecomposedMesh", "load_decomposed", "own_seed"]

DECOMPOSED = "decomposed"
SPLITS = ("train", "val", "test")


class CodebookError(TeemeshError):
    """A dataset, decomposed folder or codebook that the codebook tools cannot use."""

    code = "TM-CODEBOOK"


def read_manifest(data_dir) -> dict:
    """``DATA/manifest.json``, validated by :func:`teemesh.datasets.load_manifest`.

    Mesh names must also be plain file names (they name the decomposed
    files). Raises :class:`~teemesh.datasets.DatasetError` or
    :class:`CodebookError`, each with a hint.
    """
    from ..datasets import load_manifest

    doc = load_manifest(data_dir, check_files=False)
    for m in doc["meshes"]:
        if "/" in m["name"] or "\\" in m["name"] or m["name"].startswith("."):
            raise CodebookError(f"{Path(data_dir) / 'manifest.json'}: mesh name {m['name']!r} is not a plain "
                                "file name", hint="rename the mesh in the manifest")
    return doc


def decomposed_dir(data_dir) -> Path:
    return Path(data_dir) / DECOMPOSED


def read_status(data_dir, name: str) -> dict | None:
    """The status of mesh ``name`` (``None`` when it is not done or the file is unreadable)."""
    try:
        doc = read_json(decomposed_dir(data_dir) / f"{name}.json")
    except InputFileError:
        return None
    return doc if isinstance(doc, dict) and doc.get("name") == name else None


@dataclass(frozen=True)
class DecomposedMesh:
    """One successfully decomposed mesh.

    Attributes
    ----------
    name, split, file : str
        From the manifest (``file`` relative to the dataset folder).
    status : dict
    records : list of ExtrusionRecord
        Its uncompressed codebook: ``E<k>`` of its programs is ``records[k]``.
    programs : list of (str, str)
        ``(file name, TEE text)``: the default program first, then the other orders.
    """

    name: str
    split: str
    file: str
    status: dict
    records: list
    programs: list

    @property
    def seed_path(self) -> str:
        """File name of its seed mesh in the decomposed folder."""
        return f"{self.name}.seed.obj"


def load_decomposed(data_dir, manifest: dict, *, splits=SPLITS) -> list[DecomposedMesh]:
    """Every mesh of ``splits`` whose decomposition succeeded, in manifest order.

    Raises :class:`CodebookError` when no mesh is decomposed, or when a done
    mesh's files are missing or unreadable.
    """
    from ..geometry.records import RecordError, load_records

    folder = decomposed_dir(data_dir)
    out = []
    for m in manifest["meshes"]:
        if m["split"] not in splits:
            continue
        st = read_status(data_dir, m["name"])
        if st is None or not st.get("ok"):
            continue
        try:
            records, _ = load_records(folder / f"{m['name']}.npz")
            programs = [(f, read_regular(contained(folder, f), "program").decode("utf-8")) for f in st["programs"]]
        except (RecordError, InputFileError, OSError, KeyError, TypeError, UnicodeDecodeError) as e:
            raise CodebookError(f"{folder}: the files of {m['name']} are damaged: {e}",
                                hint=f"delete {m['name']}.json and decompose again") from None
        out.append(DecomposedMesh(m["name"], m["split"], m["file"], st, records, programs))
    if not out:
        raise CodebookError(f"{folder}: no decomposed mesh in the splits {', '.join(splits)}",
                            hint="run `teemesh codebook decompose DATA` first")
    return out


def own_seed(data_dir, mesh: DecomposedMesh, program):
    """The :class:`teemesh.tee.execute.Seed` that ``program`` (one of ``mesh``'s, parsed) starts on:
    its seed pillow, with the program's start face and reference vertex (``%seed pillow``: 0 and 0).

    Raises :class:`CodebookError` when the seed file cannot be read.
    """
    from ..errors import MeshIOError
    from ..mesh.halfedge import QuadMesh
    from ..mesh.io import read_mesh
    from ..tee.execute import Seed

    path = decomposed_dir(data_dir) / mesh.seed_path
    try:
        V, F = read_mesh(path)
    except MeshIOError as e:
        raise CodebookError(f"{path}: {e}", hint=f"delete {mesh.name}.json and decompose again") from None
    head = program.header.seed
    if head.kind == "mesh":
        return Seed(QuadMesh(V, F), tuple(head.faces), int(head.ref))
    return Seed(QuadMesh(V, F), (0,), 0)

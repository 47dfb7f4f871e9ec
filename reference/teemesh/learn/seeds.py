"""The seed mesh of a ``%seed mesh`` header: one loader for the family seed of
a programs folder (:func:`teemesh.learn.prepare.programs_seed`) and for the copy
a model folder carries (:func:`teemesh.learn.model.model_seed`)."""

from __future__ import annotations

__all__ = ["header_seed", "read_seed"]


def header_seed(header: str):
    """The ``%seed`` node (:class:`teemesh.tee.nodes.Seed`) of a program's directive lines
    (joined by ``\\n``), or None when they do not parse as a TEE header."""
    from ..tee import check

    res = check(f"{header}\nE0\n")
    return res.program.header.seed if res.program is not None else None


def read_seed(path, node) -> tuple:
    """Read the mesh file ``path`` of the ``%seed mesh`` node ``node``.

    Returns
    -------
    data : bytes
        The file's bytes.
    seed : teemesh.tee.execute.Seed or None
        The mesh with the node's start faces and reference vertex; None when
        the mesh's checksum is not the node's.

    Raises
    ------
    teemesh.inputs.InputFileError, teemesh.errors.MeshIOError
        The file cannot be read as a mesh.
    """
    from ..checksums import sha256_tag
    from ..inputs import read_regular
    from ..mesh.halfedge import QuadMesh
    from ..mesh.io import read_mesh
    from ..tee.execute import Seed, mesh_checksum

    data = read_regular(path, "mesh")
    mesh = QuadMesh(*read_mesh(path))
    if mesh_checksum(mesh) != sha256_tag(node.sha256):
        return data, None
    return data, Seed(mesh, tuple(node.faces), int(node.ref))

"""FEQ validation: closed, connected, genus-0 quad meshes whose face loops
are neither self-intersecting nor self-adjacent."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidMeshError
from .halfedge import QuadMesh
from .loops import FaceLoops, face_loops

__all__ = ["VIOLATION_KINDS", "Violation", "FEQReport", "check_feq", "require_feq"]

#: Every ``kind`` a violation can have, in the order the checks run.
VIOLATION_KINDS = (
    "bad_array",                # V or F has the wrong shape, dtype or a non-finite value
    "not_quad",                 # a face without exactly 4 vertices
    "bad_index",                # a face refers to a vertex that does not exist
    "degenerate_face",          # a face repeats a vertex
    "isolated_vertex",          # a vertex on no face
    "non_manifold_edge",        # an edge on more than two faces
    "inconsistent_orientation", # an edge traversed twice in the same direction
    "open_boundary",            # an edge on only one face
    "non_manifold_vertex",      # the faces around a vertex form several fans
    "disconnected",             # more than one edge-connected component
    "genus",                    # Euler characteristic is not 2
    "self_intersecting_loop",   # a face loop passes through a face twice
    "self_adjacent_loop",       # two faces of one loop share a rail edge
)


@dataclass(frozen=True)
class Violation:
    """The first FEQ condition a mesh breaks.

    Attributes
    ----------
    kind : str
        One of :data:`VIOLATION_KINDS`.
    message : str
    where : dict
        JSON-serialisable location: ``face``, ``edge``, ``vertex``, ``loop``,
        ``faces`` as applicable.
    """

    kind: str
    message: str
    where: dict

    def to_dict(self) -> dict:
        return {"kind": self.kind, "message": self.message, **self.where}


@dataclass(frozen=True)
class FEQReport:
    """Outcome of :func:`check_feq`. ``mesh`` and ``loops`` are ``None`` when
    the connectivity is not an edge-manifold closed quad mesh."""

    feq: bool
    violation: Violation | None
    mesh: QuadMesh | None
    loops: FaceLoops | None
    counts: tuple[int, int, int]

    def to_dict(self) -> dict:
        """``vertices``, ``edges``, ``faces``, ``loops``, ``longest_loop``,
        ``euler_characteristic``, ``feq`` and ``violation`` (``None`` or a dict
        with ``kind``, ``message`` and the location)."""
        mesh, loops = self.mesh, self.loops
        return {
            "vertices": self.counts[0],
            "edges": self.counts[1],
            "faces": self.counts[2],
            "feq": self.feq,
            "violation": None if self.violation is None else self.violation.to_dict(),
            "euler_characteristic": None if mesh is None else mesh.euler_characteristic,
            "loops": None if loops is None else len(loops),
            "longest_loop": None if loops is None else int(loops.lengths.max()),
        }


def check_feq(V, F) -> FEQReport:
    """Check every FEQ condition and report the first one that fails.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, k) int, ``-1``-padded rows allowed (reported as ``not_quad``)

    Returns
    -------
    FEQReport
        Never raises for bad input: the failure is in ``violation``.
    """
    try:
        mesh = QuadMesh(V, F)
    except InvalidMeshError as e:
        return FEQReport(False, Violation(e.kind, e.detail, e.where), None, None, _polygon_counts(V, F))
    return _check_closed(mesh)


def _polygon_counts(V, F) -> tuple[int, int, int]:
    """Vertex, undirected edge and face counts of a ``-1``-padded polygon array."""
    V, F = np.asarray(V), np.asarray(F)
    if F.ndim != 2 or F.size == 0 or not np.issubdtype(F.dtype, np.integer):
        return (len(V), 0, len(F) if F.ndim else 0)
    nxt = np.roll(F, -1, axis=1)
    last = (F >= 0).sum(axis=1) - 1           # wrap the last real corner to the first
    rows = np.arange(len(F))
    nxt[rows, np.maximum(last, 0)] = F[:, 0]
    ok = (F >= 0) & (nxt >= 0)
    e = np.sort(np.stack([F[ok], nxt[ok]], axis=1), axis=1)
    return (len(V), len(np.unique(e, axis=0)), len(F))


def _check_closed(mesh: QuadMesh) -> FEQReport:
    counts = (mesh.n_vertices, mesh.n_edges, mesh.n_faces)
    loops = face_loops(mesh)
    ncomp, label = mesh.face_components()
    if ncomp > 1:
        sizes = np.bincount(label)
        return FEQReport(False, Violation(
            "disconnected", f"the mesh has {ncomp} connected components (face counts {sizes.tolist()[:10]})",
            {"components": int(ncomp), "faces": [int(np.flatnonzero(label == c)[0]) for c in range(min(ncomp, 10))]}),
            mesh, loops, counts)
    chi = mesh.euler_characteristic
    if chi != 2:
        return FEQReport(False, Violation(
            "genus", f"Euler characteristic is {chi}, so the genus is {(2 - chi) / 2:g}, not 0",
            {"euler_characteristic": int(chi)}), mesh, loops, counts)
    si = loops.self_intersecting()
    if len(si):
        k = int(si[0])
        fl = loops.face_loops
        face = int(np.flatnonzero((fl[:, 0] == k) & (fl[:, 1] == k))[0])
        return FEQReport(False, Violation(
            "self_intersecting_loop", f"face loop {k} passes through face {face} twice",
            {"loop": k, "face": face, "faces": loops.loop(k).faces.tolist()}), mesh, loops, counts)
    sa = loops.self_adjacent()
    if len(sa):
        h, t = (int(x) for x in sa[0])
        k = int(loops.pass_loop[2 * (h // 4) + (h + 1) % 2])
        edge = sorted(int(x) for x in (mesh.tail(h), mesh.head(h)))
        return FEQReport(False, Violation(
            "self_adjacent_loop",
            f"faces {h // 4} and {t // 4} of face loop {k} share edge {edge}, which is not one of its sleepers",
            {"loop": k, "edge": edge, "faces": [h // 4, t // 4]}), mesh, loops, counts)
    return FEQReport(True, None, mesh, loops, counts)


def require_feq(V, F) -> QuadMesh:
    """Build the mesh and raise unless it is FEQ.

    Raises
    ------
    InvalidMeshError
        ``kind`` and ``where`` of the first violation.
    """
    report = check_feq(V, F)
    if not report.feq:
        v = report.violation
        raise InvalidMeshError(v.kind, v.message, where=v.where)
    return report.mesh

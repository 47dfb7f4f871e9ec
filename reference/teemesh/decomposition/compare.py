"""Mesh correspondences of a decomposition: quads matched up to a rotation of
their corners, the comparison of a rebuilt mesh with its input, and the
vertex / face maps carried through one synthesis step."""

from __future__ import annotations

import numpy as np

from ..arrays import unique_ints
from ..mesh.halfedge import QuadMesh
from .analysis import Collapse

__all__ = ["canonical_rows", "match_rows", "compare_meshes", "step_correspondence"]


def canonical_rows(F: np.ndarray) -> np.ndarray:
    """``(m, 4)`` quads each rotated to start at its smallest vertex id (a rotation-invariant key)."""
    F = np.asarray(F, dtype=np.int64)
    start = np.argmin(F, axis=1)
    return F[np.arange(len(F))[:, None], (start[:, None] + np.arange(4)) % 4]


def match_rows(A: np.ndarray, B: np.ndarray) -> np.ndarray | None:
    """``idx`` with ``B[idx[i]] == A[i]`` up to a rotation of the corners, or ``None`` when the
    quads of ``A`` are not exactly those of ``B`` (``(m, 4)`` each)."""
    ca, cb = canonical_rows(A), canonical_rows(B)
    if len(ca) != len(cb):
        return None
    oa, ob = np.lexsort(ca.T[::-1]), np.lexsort(cb.T[::-1])
    if not np.array_equal(ca[oa], cb[ob]):
        return None
    idx = np.empty(len(ca), dtype=np.int64)
    idx[oa] = ob
    return idx


def compare_meshes(a: QuadMesh, b: QuadMesh, vertex_map, face_map=None, *, rtol: float = 1e-6) -> dict:
    """Compare ``a`` with ``b`` under ``vertex_map`` (a id -> b id).

    Returns a dict: ``same_connectivity`` (the mapped quads of ``a`` are
    exactly the quads of ``b``, each up to a rotation of its corners, and the
    map is a bijection), ``max_error`` (largest vertex distance over the bbox
    diagonal of ``a``) and ``exact`` (both, with ``max_error <= rtol``).
    """
    vm = np.asarray(vertex_map, dtype=np.int64)
    ok = (a.n_vertices == b.n_vertices and a.n_faces == b.n_faces and len(vm) == a.n_vertices
          and vm.min() >= 0 and vm.max() < b.n_vertices and len(unique_ints(vm)) == len(vm))
    err = float("inf")
    if ok:
        ok = match_rows(vm[a.F], b.F) is not None
        if ok and face_map is not None:
            fm = np.asarray(face_map, dtype=np.int64)
            ok = (len(fm) == a.n_faces and len(unique_ints(fm)) == len(fm) and fm.min() >= 0
                  and fm.max() < b.n_faces and np.array_equal(canonical_rows(vm[a.F]), canonical_rows(b.F[fm])))
        diag = float(np.linalg.norm(a.V.max(axis=0) - a.V.min(axis=0))) or 1.0
        err = float(np.linalg.norm(b.V[vm] - a.V, axis=1).max()) / diag
    return {"same_connectivity": bool(ok), "max_error": err, "exact": bool(ok and err <= rtol)}


def step_correspondence(first: bool, col: Collapse, res, B: QuadMesh, psi: np.ndarray, phi: np.ndarray):
    """The vertex and face maps ``(psi_n, phi_n)`` from the analysed mesh with the loop of ``col``
    (``col.before``) to the rebuilt mesh after the extrusion ``res`` applied to ``B``, given those of
    ``col.after`` -> ``B``; ``psi_n`` is ``None`` when it is not a bijection, ``phi_n`` when some
    face's corners differ (up to rotation).

    After the first step only what the step changed is checked (exactly what a from-scratch match of
    all quads would find): the other faces keep both their rows (the collapse renumbers them by
    ``vertex_map``, the extrusion leaves them) and their match, the vertices off the removed rail
    keep theirs."""
    D, Bn = col.before, res.mesh
    gone = col.gone_rail
    psi_n = psi[col.vertex_map]
    by_rail = np.argsort(res.outer_rail)
    at = np.minimum(np.searchsorted(res.outer_rail[by_rail], psi_n[gone]), len(by_rail) - 1)
    hit = res.outer_rail[by_rail[at]] == psi_n[gone]
    psi_n[gone] = np.where(hit, res.cap_rail[by_rail[at]], -1)
    if first:
        if (psi_n < 0).any() or len(unique_ints(psi_n)) != len(psi_n) or len(psi_n) != Bn.n_vertices:
            return None, None
        return psi_n, match_rows(psi_n[D.F], Bn.F)
    if len(psi_n) != Bn.n_vertices or not np.array_equal(np.sort(psi_n[gone]), np.arange(B.n_vertices, Bn.n_vertices)):
        return None, None
    phi_n = np.empty(D.n_faces, dtype=np.int64)
    alive = col.face_map >= 0
    phi_n[alive] = phi[col.face_map[alive]]
    lp = np.asarray(col.loop.faces)
    new = np.asarray(res.loop.faces)
    idx = match_rows(psi_n[D.F[lp]], Bn.F[new])
    if idx is None:
        return psi_n, None
    phi_n[lp] = new[idx]
    changed = np.concatenate([col.cap_faces, lp])
    if not np.array_equal(canonical_rows(psi_n[D.F[changed]]), canonical_rows(Bn.F[phi_n[changed]])):
        return psi_n, None
    return psi_n, phi_n

"""Harmonic maps of disk patches onto the unit disk (the paper's patch parametrisation).

A quad patch with disk topology is split at its face centres
(:func:`~teemesh.geometry.laplacian.triangulate_quads`), its boundary cycle is
placed on the unit circle by cumulative arc length with a reference vertex at
``(1, 0)`` (:func:`circle_boundary`), and the interior solves the discrete
Laplace equation ``L_II x_I = -L_IB x_B`` for ``u`` and ``v`` together: one
factorisation, one solve with a two-column right-hand side
(:class:`~teemesh.geometry.solver.HarmonicSolver`, :func:`harmonic_map`,
:func:`parametrize_patch`). :func:`parametrize_patch` condenses the face
centres out (:mod:`teemesh.geometry.solver`): with cotan weights it assembles
the condensed matrix straight from the quads
(:func:`~teemesh.geometry.laplacian.quad_cotangent_laplacian`), with the other
weights it condenses the triangle Laplacian.

Injectivity rule (TEE 1.0)
--------------------------
Let ``t`` be the number of triangles, ``x_B`` the boundary positions in cycle
order and ``A_B = 1/2 sum_k (u_k v_{k+1} - u_{k+1} v_k)`` the signed area of
the boundary polygon (for ``b`` points on the unit circle ``A_B = 1/2 sum_k
sin(theta_{k+1} - theta_k)``, a little below ``pi``). The area threshold is
``eps = 1e-12 * A_B / t`` (``AREA_RTOL * A_B / t``: 1e-12 times the mean
triangle area). The signed area of triangle ``(a, b, c)`` is ``1/2 ((u_b -
u_a)(v_c - v_a) - (v_b - v_a)(u_c - u_a))``. A map is *accepted* when its
linear system is non-singular, every coordinate is finite and every triangle
has signed area ``> eps``. The weights are tried in the order

1. ``"cotan"`` (:func:`~teemesh.geometry.laplacian.cotangent_laplacian`),
2. ``"mean_value"`` (:func:`~teemesh.geometry.laplacian.mean_value_laplacian`),
3. ``"uniform"`` (:func:`~teemesh.geometry.laplacian.uniform_laplacian`, Tutte),

and the first accepted map is returned with the name of its weights. The
uniform map is final: it is returned, without the area check, when neither
of the first two is accepted. With positive weights (mean-value and uniform
weights are positive) and the boundary on a convex polygon the map is one to
one (Tutte 1963, Floater 2003), so the last two steps differ only in floating
point. For a patch, "every triangle" means all ``4m`` triangles of the centre
split (face centres included).

Determinism: for a given solver backend the same input gives the same bits.
The SuperLU and CHOLMOD maps differ by rounding (~1e-13), which can change
the rule's outcome only for a triangle whose area is within rounding of
``eps``; ``solver="splu"`` is the reference.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ..errors import InvalidMeshError
from ..mesh import QuadMesh
from ..mesh.halfedge import graph_components
from ..arrays import as_cells, as_ids, as_vertices, check_choice
from ..vectors import circle_points
from .laplacian import (
    cotangent_laplacian, mean_value_laplacian, quad_centre_weights, quad_cotangent_laplacian, triangulate_quads,
    uniform_laplacian,
)
from .polygon import signed_area
from .solver import SOLVERS, HarmonicSolver

__all__ = [
    "WEIGHTS", "AREA_RTOL", "PatchMap", "circle_boundary", "signed_areas", "area_threshold", "laplacian",
    "harmonic_map", "parametrize_patch", "parametrize_disk", "combinatorial_map", "combinatorial_patch", "clear_combinatorial_memo",
]

#: Laplacian weights, in the order of the injectivity fallback.
WEIGHTS = ("cotan", "mean_value", "uniform")
#: Relative area threshold of the injectivity rule: ``eps = AREA_RTOL * A_B / t``.
AREA_RTOL = 1e-12

_SYMMETRIC = {"cotan": True, "mean_value": False, "uniform": True}


# -- boundary on the circle ----------------------------------------------------
def circle_boundary(V, boundary, ref=None) -> np.ndarray:
    """Place a boundary cycle on the unit circle by cumulative arc length.

    The cycle is read starting at ``ref``: ``ref`` goes to ``(1, 0)`` and the
    ``k``-th vertex after it to angle ``2 pi s_k / s``, with ``s_k`` the
    length of the boundary polyline (in ``V``) from ``ref`` to it and ``s``
    the whole boundary length; angles grow in cycle order
    (counter-clockwise).

    Parameters
    ----------
    V : (n, d) float
        Vertex positions (``d`` = 3 for a patch in space).
    boundary : (b,) int
        Boundary cycle, ``b >= 3`` distinct ids, in order.
    ref : int, optional
        Boundary vertex placed at ``(1, 0)``; default ``boundary[0]``.

    Returns
    -------
    uv : (b, 2) float64
        Row ``k`` is the position of ``boundary[k]`` (rows follow the input
        order, so ``uv`` pairs with ``boundary`` whatever ``ref`` is; the
        row of ``ref`` is exactly ``(1.0, 0.0)``).

    Raises
    ------
    ValueError
        ``ref`` is not on ``boundary``, or malformed ``boundary``.
    InvalidMeshError
        ``bad_array`` for malformed ``V``; ``degenerate_face`` when a boundary
        edge has zero length.
    """
    V = np.asarray(V)
    if V.ndim != 2 or not np.issubdtype(V.dtype, np.number) or np.iscomplexobj(V):
        raise InvalidMeshError("bad_array", f"V must be an (n, d) float array, got shape {V.shape}")
    V = np.asarray(V, dtype=np.float64)
    boundary = as_ids(boundary, len(V), "boundary")
    b = len(boundary)
    if b < 3:
        raise ValueError(f"a boundary cycle needs at least 3 vertices, got {b}")
    r = 0
    if ref is not None:
        if isinstance(ref, bool) or not isinstance(ref, (int, np.integer)):
            raise ValueError(f"ref must be a vertex id (int), got {ref!r}")
        hit = np.flatnonzero(boundary == ref)
        if len(hit) == 0:
            raise ValueError(f"ref vertex {int(ref)} is not on the boundary")
        r = int(hit[0])
    cyc = np.concatenate((boundary[r:], boundary[:r]))
    P = V[cyc]
    if not np.isfinite(P).all():
        raise InvalidMeshError("bad_array", "a boundary vertex has a non-finite coordinate")
    seg = np.linalg.norm(np.concatenate((P[1:], P[:1])) - P, axis=1)
    if (seg <= 0).any():
        k = int(np.flatnonzero(seg <= 0)[0])
        edge = [int(cyc[k]), int(cyc[(k + 1) % b])]
        raise InvalidMeshError("degenerate_face", f"boundary edge {edge} has zero length", where={"edge": edge},
                               hint="merge or move coincident boundary vertices")
    s = np.concatenate([[0.0], np.cumsum(seg[:-1])])
    theta = (2.0 * np.pi) * (s / seg.sum())
    uv_cyc = circle_points(theta)
    uv = np.empty((b, 2))
    uv[(np.arange(b) + r) % b] = uv_cyc
    return uv


# -- areas ---------------------------------------------------------------------
def signed_areas(uv, T) -> np.ndarray:
    """Signed areas of planar triangles.

    Parameters
    ----------
    uv : (n, 2) float
    T : (t, 3) int

    Returns
    -------
    area : (t,) float64
        ``((u_b - u_a)(v_c - v_a) - (v_b - v_a)(u_c - u_a)) / 2``; positive
        for counter-clockwise triangles.

    Raises
    ------
    InvalidMeshError
        ``bad_array`` or ``bad_index`` for malformed ``uv`` / ``T``, as the Laplacians refuse them.
    """
    uv = np.asarray(uv)
    if uv.ndim != 2 or uv.shape[1] != 2 or not np.issubdtype(uv.dtype, np.number) or np.iscomplexobj(uv):
        raise InvalidMeshError("bad_array", f"uv must be an (n, 2) float array, got shape {uv.shape} ({uv.dtype})")
    uv = np.asarray(uv, dtype=np.float64)
    T = as_cells(T, 3, len(uv), "T")
    a, b, c = uv[T[:, 0]], uv[T[:, 1]], uv[T[:, 2]]
    ab, ac = b - a, c - a
    return 0.5 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])


def area_threshold(boundary_uv, n_triangles: int) -> float:
    """``eps = AREA_RTOL * A_B / t`` of the injectivity rule.

    Parameters
    ----------
    boundary_uv : (b, 2) float
        Boundary positions in cycle order (any starting vertex).
    n_triangles : int
        ``t``.

    Returns
    -------
    eps : float
        ``A_B`` is the shoelace (signed) area of the boundary polygon.
    """
    area = signed_area(np.asarray(boundary_uv, dtype=np.float64))
    return AREA_RTOL * area / max(int(n_triangles), 1)


# -- maps ----------------------------------------------------------------------
def laplacian(V, T, weights: str = "cotan") -> csr_matrix:
    """The ``(n, n)`` Laplacian of the named weights (``"cotan"``, ``"mean_value"``, ``"uniform"``)."""
    check_choice(weights, WEIGHTS, "weights")
    if weights == "cotan":
        return cotangent_laplacian(V, T)
    if weights == "mean_value":
        return mean_value_laplacian(V, T)
    return uniform_laplacian(T, len(as_vertices(V)))


def harmonic_map(V, T, boundary, boundary_uv, *, weights: str = "cotan", solver: str = "splu",
                 eliminate=None) -> np.ndarray:
    """Harmonic map with fixed boundary: one factorisation, one 2-column solve.

    Parameters
    ----------
    V : (n, 3) float
    T : (t, 3) int
        Triangles over all ``n`` vertices (every component must touch the
        boundary).
    boundary : (b,) int
        Fixed vertices.
    boundary_uv : (b, 2) float
        Their positions (same order), e.g. from :func:`circle_boundary`.
    weights : {"cotan", "mean_value", "uniform"}
    solver : {"auto", "splu", "cholmod"}
    eliminate : (e,) int, optional
        Independent interior ids to condense out (see :class:`~teemesh.geometry.solver.HarmonicSolver`).

    Returns
    -------
    uv : (n, 2) float64
        ``uv[boundary] == boundary_uv``.

    Raises
    ------
    InvalidMeshError
        Malformed ``V`` / ``T``; a singular system (see :class:`~teemesh.geometry.solver.HarmonicSolver`).
    ValueError
        Unknown ``weights`` / ``solver``, malformed ``boundary`` /
        ``boundary_uv``.
    """
    check_choice(weights, WEIGHTS, "weights")
    check_choice(solver, SOLVERS, "solver")
    L = laplacian(V, T, weights)
    bu = np.asarray(boundary_uv, dtype=np.float64)
    if bu.ndim != 2 or bu.shape[1] != 2:
        raise ValueError(f"boundary_uv must have shape (b, 2), got {bu.shape}")
    try:
        hs = HarmonicSolver(L, boundary, eliminate=eliminate, solver=solver, symmetric=_SYMMETRIC[weights])
        return hs.solve(bu)
    except InvalidMeshError as err:
        if err.kind != "disconnected":
            raise
        # tell topology (a component without boundary) from geometry (zero weights)
        T = as_cells(T, 3, L.shape[0], "T")
        n = L.shape[0]
        G = csr_matrix((np.ones(3 * len(T), dtype=np.int32), (T.ravel(), T[:, [1, 2, 0]].ravel())), shape=(n, n))
        ncomp, label = connected_components(G, directed=False)
        has_b = np.zeros(ncomp, dtype=bool)
        has_b[label[np.asarray(boundary, dtype=np.int64)]] = True
        if has_b.all():
            raise InvalidMeshError("degenerate_face", f"the {weights} system is singular: {err.detail}",
                                   where=err.where, hint="use weights='uniform' or remove degenerate faces") from None
        raise


def _first_injective(map_with, T: np.ndarray, eps: float) -> tuple[np.ndarray, str]:
    """The injectivity rule: the first of cotan, mean-value whose map is accepted, else uniform."""
    for weights in WEIGHTS[:-1]:
        try:
            uv = map_with(weights)
        except InvalidMeshError as err:
            if err.kind != "degenerate_face":
                raise
            continue
        if (signed_areas(uv, T) > eps).all():
            return uv, weights
    return map_with("uniform"), "uniform"


# -- patches -------------------------------------------------------------------
@dataclass(frozen=True)
class PatchMap:
    """Harmonic parametrisation of a quad patch (arrays are read-only).

    Attributes
    ----------
    uv : (n, 2) float64
        Positions of the patch vertices in the unit disk.
    uv_centres : (m, 2) float64
        Positions of the face centres (vertex ``n + f`` of ``triangles``).
    triangles : (4m, 3) int64
        The centre split over ``n + m`` vertices (patch vertices, then
        centres), counter-clockwise in ``uv``.
    boundary : (b,) int64
        Boundary cycle, counter-clockwise, starting at the reference vertex
        (``uv[boundary[0]] == (1, 0)``).
    weights : str
        Weights of the map: ``"cotan"``, ``"mean_value"`` or ``"uniform"``.
    """

    uv: np.ndarray
    uv_centres: np.ndarray
    triangles: np.ndarray
    boundary: np.ndarray
    weights: str

    @property
    def uv_all(self) -> np.ndarray:
        """``(n + m, 2) float64``: ``uv`` then ``uv_centres`` (indexes ``triangles``)."""
        return np.vstack([self.uv, self.uv_centres])


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _patch_harmonic_map(V, F, Vt, T, boundary, buv, weights: str, solver: str) -> np.ndarray:
    """``(n + m, 2)`` map of a centre-split patch, face centres condensed out.

    Cotan weights assemble the condensed system directly from the quads
    (:func:`~teemesh.geometry.laplacian.quad_cotangent_laplacian`); the other
    weights condense the triangle Laplacian (``eliminate`` = the centres).
    A singular system raises ``InvalidMeshError("degenerate_face")``.
    """
    n, m = len(V), len(F)
    if weights != "cotan":
        return harmonic_map(Vt, T, boundary, buv, weights=weights, solver=solver,
                            eliminate=np.arange(n, n + m, dtype=np.int64))
    fixed = len(boundary) == n                       # no unknown but the centres (e.g. one or two faces)
    S, s = (None, quad_centre_weights(V, F)) if fixed else quad_cotangent_laplacian(V, F)
    d = s.sum(axis=1)
    try:
        if not (d > 0).all():
            raise InvalidMeshError("degenerate_face", f"face {int(np.flatnonzero(~(d > 0))[0])} has no area",
                                   where={"face": int(np.flatnonzero(~(d > 0))[0])})
        if fixed:                                    # what the solver returns with nothing to solve
            x = np.empty((n, 2))
            x[as_ids(boundary, n, "boundary")] = buv
        else:
            x = HarmonicSolver(S, boundary, solver=solver, symmetric=True).solve(buv)
    except InvalidMeshError as err:
        # the patch is connected: a component without boundary means zero weights
        raise InvalidMeshError("degenerate_face", f"the cotan system is singular: {err.detail}", where=err.where,
                               hint="use weights='uniform' or remove degenerate faces") from None
    centres = np.einsum("fj,fjk->fk", s, x[F]) / d[:, None]
    return np.vstack([x, centres])


def _patch_cycle(V, F, ref) -> tuple[QuadMesh, np.ndarray, np.ndarray, np.ndarray]:
    """Validate a disk patch; its centre split ``(Vt, T)`` and boundary cycle starting at ``ref``."""
    mesh = QuadMesh(V, F, closed=False)
    m = mesh.n_faces
    h = np.flatnonzero(mesh.twin >= 0)
    ncomp, label = graph_components(m, h // 4, mesh.twin[h] // 4)
    if ncomp != 1:
        f = int(np.flatnonzero(label != label[0])[0])
        raise InvalidMeshError("disconnected", f"the patch has {ncomp} components (face {f} is not connected to face 0)",
                               where={"faces": [0, f]}, hint="a patch must be one disk of faces")
    Vt, T = triangulate_quads(mesh.V, mesh.F)
    # the centre split's boundary is the quads' (a centre is interior; triangle 4f + i lies on halfedge 4f + i)
    cycles = mesh.boundary_cycles()
    if not cycles:
        raise InvalidMeshError("not_disk", "the mesh has no boundary (it is closed)", where={},
                               hint="a disk-shaped patch is required")
    if len(cycles) != 1:
        raise InvalidMeshError("not_disk", f"the mesh has {len(cycles)} boundary cycles, expected 1",
                               where={"cycles": len(cycles)}, hint="a disk-shaped patch has exactly one boundary")
    boundary = cycles[0]
    chi = mesh.euler_characteristic
    if chi != 1:
        raise InvalidMeshError("not_disk", f"the patch has Euler characteristic {chi}, a disk has 1",
                               where={"euler_characteristic": int(chi)}, hint="a patch must be a disk (no handles)")
    if ref is not None:
        if isinstance(ref, bool) or not isinstance(ref, (int, np.integer)):
            raise ValueError(f"ref must be a vertex id (int), got {ref!r}")
        hit = np.flatnonzero(boundary == ref)
        if len(hit) == 0:
            raise ValueError(f"ref vertex {int(ref)} is not on the patch boundary "
                             f"(boundary vertices: {np.sort(boundary)[:10].tolist()}...)")
        boundary = np.concatenate((boundary[int(hit[0]):], boundary[:int(hit[0])]))
    return mesh, Vt, T, boundary


def _patch_map(uv: np.ndarray, n: int, T: np.ndarray, boundary: np.ndarray, weights: str) -> PatchMap:
    return PatchMap(uv=_readonly(uv[:n]), uv_centres=_readonly(uv[n:]), triangles=_readonly(T),
                    boundary=_readonly(boundary.astype(np.int64)), weights=weights)


def parametrize_patch(V, F, ref=None, *, weights: str = "auto", solver: str = "splu") -> PatchMap:
    """The paper's patch parametrisation: centre split, circle boundary, harmonic map.

    Parameters
    ----------
    V : (n, 3) float
        Patch vertices (ids local to the patch, all used by ``F``).
    F : (m, 4) int
        Consistently oriented quads forming a disk.
    ref : int, optional
        Boundary vertex mapped to ``(1, 0)``; default: the lowest boundary
        vertex id.
    weights : {"auto", "cotan", "mean_value", "uniform"}
        ``"auto"`` applies the injectivity fallback rule (module docstring);
        a named weight is used as is (no area check).
    solver : {"auto", "splu", "cholmod"}

    Returns
    -------
    PatchMap

    Raises
    ------
    InvalidMeshError
        Malformed or non-manifold patch (the kinds of
        :class:`teemesh.mesh.QuadMesh` with ``closed=False``),
        ``disconnected``, ``not_disk`` (closed, several boundary cycles,
        Euler characteristic not 1), ``degenerate_face`` (zero-length
        boundary edge, or a singular system for a named weight).
    ValueError
        ``ref`` not a boundary vertex id; unknown ``weights`` / ``solver``.
    """
    check_choice(weights, ("auto",) + WEIGHTS, "weights")
    check_choice(solver, SOLVERS, "solver")
    mesh, Vt, T, boundary = _patch_cycle(V, F, ref)
    return _parametrize(mesh.V, mesh.F, Vt, T, boundary, weights, solver)


def parametrize_disk(V: np.ndarray, F: np.ndarray, boundary: np.ndarray, *, weights: str = "auto",
                     solver: str = "splu") -> PatchMap:
    """:func:`parametrize_patch` of a patch the caller knows to be a disk, with its boundary cycle.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, 4) int64
        A disk of consistently oriented quads over all ``n`` vertices (e.g. a
        :func:`~teemesh.geometry.patches.submesh` of faces that
        :func:`~teemesh.mesh.extrude.patch_boundary` accepted).
    boundary : (b,) int64
        Its boundary cycle in the faces' direction, starting at the reference
        vertex (the tails of ``patch_boundary``'s halfedges, in local ids).
    weights, solver
        As :func:`parametrize_patch`.

    Returns
    -------
    PatchMap
        The same bits as ``parametrize_patch(V, F, ref=boundary[0])``; the
        disk is not checked again.
    """
    check_choice(weights, ("auto",) + WEIGHTS, "weights")
    check_choice(solver, SOLVERS, "solver")
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    Vt, T = triangulate_quads(V, F)
    return _parametrize(V, F, Vt, T, np.asarray(boundary, dtype=np.int64), weights, solver)


def _parametrize(V, F, Vt, T, boundary, weights: str, solver: str) -> PatchMap:
    buv = circle_boundary(Vt, boundary)

    def map_with(w: str) -> np.ndarray:
        return _patch_harmonic_map(V, F, Vt, T, boundary, buv, w, solver)

    if weights == "auto":
        uv, used = _first_injective(map_with, T, area_threshold(buv, len(T)))
    else:
        uv, used = map_with(weights), weights
    return _patch_map(uv, len(V), T, boundary, used)


def combinatorial_map(F, ref=None, *, solver: str = "splu") -> PatchMap:
    """The selection map of TEE 1.1 (SPEC.md 11.1): a map of a disk patch that depends on ``F`` alone.

    The patch is split at its face centres as in :func:`parametrize_patch`;
    boundary vertex ``k`` of the cycle (counter-clockwise, ``k = 0`` the
    reference vertex) goes to angle ``2 pi k / b`` on the unit circle (spaced by
    count, not by length), and the interior solves the uniform (Tutte) Laplace
    equation of the centre split, every triangle edge with weight 1. It is a
    bijection onto the boundary polygon's interior (Tutte 1963), and the same
    ``F`` gives the same bits whatever the vertex positions.

    Parameters
    ----------
    F : (m, 4) int
        Consistently oriented quads forming a disk, over vertices ``0..n-1``
        (all used).
    ref : int, optional
        Boundary vertex mapped to ``(1, 0)``; default: the lowest boundary id.
    solver : {"auto", "splu", "cholmod"}

    Returns
    -------
    PatchMap
        ``weights == "uniform"``.

    Raises
    ------
    InvalidMeshError
        As :func:`parametrize_patch` (except ``degenerate_face``, which no
        connectivity causes).
    ValueError
        ``ref`` not a boundary vertex id; unknown ``solver``.
    """
    return combinatorial_patch(F, ref, solver=solver)[0]


def combinatorial_patch(F, ref=None, *, solver: str = "splu") -> tuple[PatchMap, QuadMesh]:
    """:func:`combinatorial_map` and the patch as an open :class:`~teemesh.mesh.QuadMesh` with zero
    positions (the disk is validated once; ``copy_with`` gives it any positions)."""
    check_choice(solver, SOLVERS, "solver")
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1:] != (4,) or not np.issubdtype(F.dtype, np.integer) or F.size == 0:
        raise InvalidMeshError("bad_array", f"F must be a non-empty (m, 4) integer array, got shape {F.shape}")
    if len(F) <= _MEMO_FACES and (ref is None or (isinstance(ref, (int, np.integer)) and not isinstance(ref, bool))):
        return _memo_map(np.ascontiguousarray(F, dtype=np.int64), None if ref is None else int(ref), solver)
    return _combinatorial_map(F, ref, solver)


#: Patches of up to this many faces have their :func:`combinatorial_map` memoised: it depends on
#: ``F``, ``ref`` and the solver alone, and a shape's like parts give like patches (in rebuilds of
#: Catmull-Clark meshes of grown shapes, the repeats were all in patches below this size).
_MEMO_FACES = 4096
#: At most this many faces of memoised maps are kept, each map counting 64 faces more for its
#: objects (the least recently used are let go; about 300 bytes a face: 40 MB in all).
_MEMO_HELD = 1 << 17
_memo: OrderedDict = OrderedDict()             # (rows, ref, solver) -> (PatchMap, QuadMesh)
_memo_faces = 0                                # what _memo holds, counted so
_memo_lock = threading.Lock()                  # the executor's background thread remembers too


def clear_combinatorial_memo() -> None:
    """Let go of the maps :func:`combinatorial_patch` keeps (a benchmark times a first remembering)."""
    global _memo_faces
    with _memo_lock:
        _memo.clear()
        _memo_faces = 0


def _memo_map(F: np.ndarray, ref: int | None, solver: str) -> tuple[PatchMap, QuadMesh]:
    global _memo_faces
    key = (F.tobytes(), ref, solver)
    with _memo_lock:
        if key in _memo:
            _memo.move_to_end(key)
            return _memo[key]
    got = _combinatorial_map(F, ref, solver)          # (outside the lock; an error is not kept)
    with _memo_lock:
        if key not in _memo:
            _memo[key] = got
            _memo_faces += len(F) + 64
        while _memo_faces > _MEMO_HELD and len(_memo) > 1:
            _, (_, mesh) = _memo.popitem(last=False)
            _memo_faces -= mesh.n_faces + 64
    return got


def _combinatorial_map(F: np.ndarray, ref, solver: str) -> tuple[PatchMap, QuadMesh]:
    n = int(F.max()) + 1 if F.min() >= 0 else 0
    mesh, Vt, T, boundary = _patch_cycle(np.zeros((n, 3)), F, ref)
    b = len(boundary)
    theta = (2.0 * np.pi / b) * np.arange(b)
    buv = circle_points(theta)
    m = mesh.n_faces
    uv = harmonic_map(Vt, T, boundary, buv, weights="uniform", solver=solver,
                      eliminate=np.arange(n, n + m, dtype=np.int64))
    return _patch_map(uv, n, T, boundary, "uniform"), mesh

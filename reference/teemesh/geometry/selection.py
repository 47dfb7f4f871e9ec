"""Selecting a base patch from a remembered patch by a closed (u, v) loop (SPEC.md section 11).

Every remembered extended base patch carries a map onto the unit disk: a
``(u, v)`` per vertex and, because each quad is split into four triangles
around an inserted centre vertex, a ``(u, v)`` per face centre. A later
extrusion names its base patch by a closed loop in that domain (written in TEE
as generic-extrusion ids, see :mod:`teemesh.geometry.generic`).

:func:`select_faces` is the normative rule: the faces whose centre lies
strictly inside the loop by the even-odd rule of
:func:`points_in_loop`; the executor uses it with the
regularisation of SPEC.md section 11.3 (:func:`nearest_centre` when no centre is
inside, :func:`largest_filled_component` when the faces are not a disk).
:func:`loop_clearance` measures how far a loop keeps from the centres (in face
sizes, :func:`face_sizes_uv`): how much the map may move before the loop
selects other faces. :func:`selection_boundary_uv` is the inverse: the loop
that selects a given disk of faces.

All functions take plain arrays: ``uv (n, 2)`` float per patch vertex and
``F (m, 4)`` int quads over local ids ``0..n-1``, counter-clockwise in (u, v)
(as a harmonic map of an outward-oriented patch gives them).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..arrays import unique_ints
from ..errors import InvalidMeshError, NotDiskError, SelectionError
from ..mesh import QuadMesh, patch_boundary
from .polygon import check_loop, point_segment_distance, signed_area

__all__ = [
    "points_in_loop", "face_centres_uv", "select_faces", "nearest_centre", "largest_filled_component", "face_sizes_uv",
    "loop_clearance", "segment_clearances", "selection_boundary_uv",
]


# -- arrays -----------------------------------------------------------------------

def _patch(uv, F) -> tuple[np.ndarray, QuadMesh]:
    """Validate ``uv (n, 2)`` and ``F (m, 4)``; return ``uv`` as float64 and the open QuadMesh."""
    uv = np.asarray(uv)
    if uv.ndim != 2 or uv.shape[1] != 2 or not np.issubdtype(uv.dtype, np.number):
        raise InvalidMeshError("bad_array", f"uv must be an (n, 2) float array, got shape {uv.shape}")
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    mesh = QuadMesh(np.c_[uv, np.zeros(len(uv))], F, closed=False)
    return uv, mesh


def _centres(uv: np.ndarray, F: np.ndarray, uv_centres) -> np.ndarray:
    if uv_centres is None:
        return face_centres_uv(uv, F)
    c = np.asarray(uv_centres, dtype=np.float64)
    if c.shape != (len(F), 2) or not np.isfinite(c).all():
        raise InvalidMeshError("bad_array", f"uv_centres must be a finite ({len(F)}, 2) array, got shape {c.shape}")
    return c


def face_centres_uv(uv, F) -> np.ndarray:
    """Default face centres: the mean of each quad's corner (u, v).

    Parameters
    ----------
    uv : (n, 2) float
    F : (m, 4) int

    Returns
    -------
    centres : (m, 2) float64
    """
    uv = np.asarray(uv, dtype=np.float64)
    return uv[np.asarray(F, dtype=np.int64)].mean(axis=1)


# -- the point-in-loop test ---------------------------------------------------------------

def points_in_loop(points, loop_uv, by_y=None) -> np.ndarray:
    """The normative point-in-loop test (TEE selection rule).

    Normative text. A point ``c = (x, y)`` is *inside* the closed polygon
    ``p_0 .. p_{L-1}`` (edge ``i`` runs from ``a = p_i`` to ``b = p_{(i+1) mod
    L}``) when the number of edges that *cross the ray* from ``c`` towards
    ``+x`` is odd. Edge ``i`` crosses the ray when exactly one of
    ``a.y <= y`` and ``b.y <= y`` holds (half-open in ``y``: an endpoint at the
    ray's height counts as below it, horizontal edges never cross) and, with
    ``lo``, ``hi`` its endpoints ordered so that ``lo.y <= y < hi.y``,

        ``(hi.x - lo.x) * (y - lo.y) - (x - lo.x) * (hi.y - lo.y) > 0``

    (``c`` strictly left of the upward edge). All arithmetic is IEEE-754
    binary64, each product and difference rounded as written (no fused
    multiply-add, no reassociation), so the result is the same on every
    platform. For a point exactly on the loop this resolves deterministically:
    on an axis-aligned square ``[0, 1]^2`` the open left and bottom sides and
    the corner ``(0, 0)`` are inside, the right and top sides outside. The
    orientation of the loop does not matter.

    Parameters
    ----------
    points : (q, 2) float
    loop_uv : (L, 2) float
        Implicitly closed; not validated here (see :func:`check_loop`).
    by_y : (q,) int, optional
        ``np.argsort(points[:, 1], kind="stable")``, when the caller keeps it (many loops, one set
        of points).

    Returns
    -------
    inside : (q,) bool
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    P = np.asarray(loop_uv, dtype=np.float64).reshape(-1, 2)
    A, B = P, np.concatenate((P[1:], P[:1]))
    up = A[:, 1] <= B[:, 1]
    lo = np.where(up[:, None], A, B)
    hi = np.where(up[:, None], B, A)
    dx, dy = hi[:, 0] - lo[:, 0], hi[:, 1] - lo[:, 1]
    # an edge crosses the ray of exactly the points with lo.y <= y < hi.y: with the points sorted by
    # y those are one run per edge, so only those (point, edge) pairs are tested
    by_y = np.argsort(pts[:, 1], kind="stable") if by_y is None else np.asarray(by_y)
    ys = pts[by_y, 1]
    first = np.searchsorted(ys, lo[:, 1], side="left")
    n = np.searchsorted(ys, hi[:, 1], side="left") - first
    n = np.maximum(n, 0)
    edge = np.repeat(np.arange(len(P)), n)
    point = by_y[np.arange(int(n.sum())) + np.repeat(first - (np.cumsum(n) - n), n)]
    x, y = pts[point, 0], pts[point, 1]
    left = dx[edge] * (y - lo[edge, 1]) - (x - lo[edge, 0]) * dy[edge] > 0
    return (np.bincount(point[left], minlength=len(pts)) & 1).astype(bool)


# -- the rule ---------------------------------------------------------------------------

def _require_disk(mesh: QuadMesh, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`patch_boundary` with its verdict re-raised as :class:`SelectionError`."""
    try:
        return patch_boundary(mesh, faces)
    except NotDiskError as err:
        reason = err.reason if err.reason in ("empty", "disconnected", "pinched", "holes") else "not_disk"
        raise SelectionError(reason, f"the selected faces are not a disk: {err.detail}",
                             where={**err.where, "selected": [int(f) for f in faces]},
                             hint="the loop must enclose one disk of face centres") from None


def select_faces(uv, F, loop_uv, *, uv_centres=None, validate: bool = True,
                 regularise: bool = False, patch: QuadMesh | None = None, by_y=None) -> np.ndarray:
    """Select the faces whose centre lies strictly inside a closed loop (normative rule).

    A face is selected iff its centre (u, v) is inside ``loop_uv`` by
    :func:`points_in_loop` (even-odd crossing number, half-open edge rule).
    The selection must then be a disk of the patch: edge-connected, with one
    boundary cycle, no vertex where the boundary passes twice, and Euler
    characteristic 1.

    Parameters
    ----------
    uv : (n, 2) float
        (u, v) of every patch vertex.
    F : (m, 4) int
        Quads over local vertex ids.
    loop_uv : (L, 2) float
        The loop, implicitly closed, validated by :func:`check_loop`.
    uv_centres : (m, 2) float, optional
        The face centres' own (u, v) from the harmonic map (the map places
        the inserted centre vertex itself). Default: :func:`face_centres_uv`.
    validate : bool
        Check the loop with :func:`check_loop`. The TEE executor passes
        ``False`` for a zoomed loop (SPEC.md 11.2): its ids were checked on
        the generic points, and the placed copy, a similarity image of a
        simple polygon, may be too small for the absolute tolerance.
    regularise : bool
        Apply the regularisations of SPEC.md section 11.3, as the TEE executor
        does: no centre inside selects :func:`nearest_centre`; faces that are
        not a disk are replaced by :func:`largest_filled_component` (a disk
        is kept as it is). Without it, both are errors.
    patch : QuadMesh, optional
        The open mesh of ``F`` when the caller keeps it (only its connectivity is read), so that
        many selections on one patch build it once.
    by_y : (m,) int, optional
        The centres' order by ``v`` as :func:`points_in_loop` takes it, when the caller keeps it.

    Returns
    -------
    faces : (p,) int64, sorted.

    Raises
    ------
    SelectionError
        ``bad_loop`` (see :func:`check_loop`), ``empty`` (no centre inside),
        ``disconnected``, ``holes``, ``pinched`` or ``not_disk``.
    InvalidMeshError
        When ``uv``/``F`` are not a valid open quad patch.
    """
    if patch is None:
        uv, mesh = _patch(uv, F)
    else:
        uv, mesh = np.asarray(uv, dtype=np.float64), patch
    loop = check_loop(loop_uv) if validate else np.asarray(loop_uv, dtype=np.float64).reshape(-1, 2)
    centres = _centres(uv, mesh.F, uv_centres)
    faces = np.flatnonzero(points_in_loop(centres, loop, by_y)).astype(np.int64)
    if faces.size == 0:
        if not regularise:
            raise SelectionError("empty", "the loop encloses no face centre",
                                 hint="the loop must enclose at least one face centre")
        return np.array([nearest_centre(centres, loop)], dtype=np.int64)
    if regularise:
        try:
            return patch_boundary(mesh, faces)[0]
        except NotDiskError:
            faces = largest_filled_component(mesh, faces)
    return _require_disk(mesh, faces)[0]


def nearest_centre(centres, loop_uv) -> int:
    """Regularisation (i) of the selection rule (SPEC.md section 11.3): the face whose centre is
    nearest to the loop's vertex centroid.

    The centroid is ``g = (sum_t p_t) / L``, each coordinate summed in binary64 in the order
    ``t = 0 .. L-1``; the distance is ``dx * dx + dy * dy`` in binary64, ties to the lowest face.

    Parameters
    ----------
    centres : (m, 2) float
        Face centres (u, v), ``m >= 1``.
    loop_uv : (L, 2) float

    Returns
    -------
    face : int
    """
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    P = np.asarray(loop_uv, dtype=np.float64).reshape(-1, 2)
    g = np.cumsum(P, axis=0)[-1] / len(P)            # cumsum: sequential, unlike np.sum's pairwise
    dx, dy = c[:, 0] - g[0], c[:, 1] - g[1]
    return int(np.argmin(dx * dx + dy * dy))


def _face_labels(mesh: QuadMesh, inside: np.ndarray) -> tuple[int, np.ndarray]:
    """Components of the face graph in which two faces are joined iff they share an edge and
    ``inside`` agrees on them: the components of the selection and of its complement at once."""
    m = mesh.n_faces
    h = np.flatnonzero(mesh.twin >= 0)
    f, g = h // 4, mesh.twin[h] // 4
    same = inside[f] == inside[g]
    graph = coo_matrix((np.ones(int(same.sum())), (f[same], g[same])), shape=(m, m)).tocsr()
    return connected_components(graph, directed=False)


def _first_largest(labels: np.ndarray, members: np.ndarray) -> int:
    """Label of the largest component among the sorted faces ``members`` (ties: the one with the
    lowest face)."""
    lab = labels[members]
    size = np.bincount(lab)[lab]
    return int(lab[np.flatnonzero(size == size.max())[0]])


def largest_filled_component(mesh, faces) -> np.ndarray:
    """Regularisation (ii) of the selection rule (SPEC.md section 11.3): the largest
    edge-connected component of ``faces`` with its holes filled.

    1. ``K``: the edge-connected component of ``faces`` (two faces are joined when they share
       an edge) with the most faces; ties: the one that holds the lowest face id.
    2. The complement of ``K`` splits into edge-connected components. On a mesh with a boundary
       (a remembered patch) those that hold a face with a boundary edge are *outside*; on a
       closed mesh the largest one is (ties: the one holding the lowest face id). Every other
       component is a hole of ``K`` and is added to it.

    On a disk of a disk (or of a closed genus-0 mesh) this is the identity.

    Parameters
    ----------
    mesh : QuadMesh or (m, 4) int
        The patch (an open mesh) or the closed mesh; an array is read as an open patch.
    faces : (p,) int
        Distinct face ids, ``p >= 1``.

    Returns
    -------
    faces : (q,) int64, sorted.
    """
    if not isinstance(mesh, QuadMesh):
        F = np.asarray(mesh, dtype=np.int64)
        mesh = QuadMesh(np.zeros((int(F.max()) + 1 if F.size else 0, 3)), F, closed=False)
    m = mesh.n_faces
    faces = unique_ints(np.asarray(faces, dtype=np.int64))
    inside = np.zeros(m, dtype=bool)
    inside[faces] = True
    _, lab = _face_labels(mesh, inside)
    keep = lab == _first_largest(lab, faces)
    rest = np.flatnonzero(~keep)
    if rest.size:
        _, lab = _face_labels(mesh, keep)
        border = np.flatnonzero(mesh.twin < 0) // 4
        if border.size:
            border = border[~keep[border]]
            outside = np.isin(lab, unique_ints(lab[border])) & ~keep
        else:
            outside = lab == _first_largest(lab, rest)
        keep = keep | ~outside
    return np.flatnonzero(keep).astype(np.int64)


def face_sizes_uv(uv, F) -> np.ndarray:
    """The local face size in (u, v): the square root of each quad's absolute shoelace area.

    Parameters
    ----------
    uv : (n, 2) float
    F : (m, 4) int

    Returns
    -------
    sizes : (m,) float64, positive (at least ``1e-150``).
    """
    q = np.asarray(uv, dtype=np.float64)[np.asarray(F, dtype=np.int64)]
    x, y = q[..., 0], q[..., 1]
    area = 0.5 * np.abs((x * y[:, [1, 2, 3, 0]] - x[:, [1, 2, 3, 0]] * y).sum(axis=1))
    return np.sqrt(np.maximum(area, 1e-300))


def loop_clearance(centres, sizes, loop_uv, *, cap: float = 1.0, by_x=None) -> float:
    """How far a loop keeps from every face centre, in units of each face's own size.

    ``min_f dist(c_f, loop) / size_f`` over all faces, capped at ``cap``: a
    loop with clearance ``x`` selects the same faces while no centre moves by
    more than ``x`` times its face's size (decomposition prefers loops with a
    large clearance, so that programs survive small changes of the geometry).

    Parameters
    ----------
    centres : (m, 2) float
        Face centres (u, v).
    sizes : (m,) float
        Face sizes (:func:`face_sizes_uv`).
    loop_uv : (L, 2) float
        The closed loop (its edges are the segments ``p_t -> p_{t+1 mod L}``).
    cap : float
        Centres farther than ``cap * size`` do not matter: only the (centre, edge) pairs within
        ``cap * max(size)`` in both u and v are measured.
    by_x : (m,) int, optional
        ``argsort(centres[:, 0])``, when the caller keeps it.

    Returns
    -------
    clearance : float, in ``[0, cap]``.
    """
    P = np.asarray(loop_uv, dtype=np.float64).reshape(-1, 2)
    _, ratio = _pair_clearances(centres, sizes, P, np.concatenate((P[1:], P[:1])), cap, by_x)
    return min(float(cap), float(ratio.min())) if len(ratio) else float(cap)


def segment_clearances(centres, sizes, A, B, *, cap: float = 1.0, by_x=None) -> np.ndarray:
    """:func:`loop_clearance` per segment: ``(k,) float64``, the least ``dist(c_f, A_i B_i) / size_f``
    over the faces within reach of segment ``i`` (``inf`` when none is), uncapped. The clearance
    of a loop is ``min(cap, min over its segments)``, bit for bit (rounding is monotone), so
    a caller that changes a few segments of a loop measures only those.

    Parameters
    ----------
    centres : (m, 2) float
    sizes : (m,) float
    A, B : (k, 2) float
        Segment ends.
    cap, by_x
        As :func:`loop_clearance` (the reach is ``cap * max(sizes)``).
    """
    A = np.asarray(A, dtype=np.float64).reshape(-1, 2)
    seg, ratio = _pair_clearances(centres, sizes, A, B, cap, by_x)
    out = np.full(len(A), np.inf)
    np.minimum.at(out, seg, ratio)
    return out


def _pair_clearances(centres, sizes, A, B, cap: float, by_x) -> tuple[np.ndarray, np.ndarray]:
    """The (segment, face) pairs within reach (:func:`segment_clearances`): each pair's segment
    ``(p,) int64`` and ``dist(c_f, A_i B_i) / size_f`` ``(p,) float64``."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(sizes, dtype=np.float64).reshape(-1)
    A = np.asarray(A, dtype=np.float64).reshape(-1, 2)
    B = np.asarray(B, dtype=np.float64).reshape(-1, 2)
    if not len(c):
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    reach = cap * float(s.max())
    by_x = np.argsort(c[:, 0], kind="stable") if by_x is None else np.asarray(by_x)
    xs = c[by_x, 0]
    lo = np.searchsorted(xs, np.minimum(A[:, 0], B[:, 0]) - reach, side="left")
    n = np.searchsorted(xs, np.maximum(A[:, 0], B[:, 0]) + reach, side="right") - lo
    seg = np.repeat(np.arange(len(A)), n)
    face = by_x[np.arange(int(n.sum())) + np.repeat(lo - (np.cumsum(n) - n), n)]
    y = c[face, 1]
    near = (y >= np.minimum(A[seg, 1], B[seg, 1]) - reach) & (y <= np.maximum(A[seg, 1], B[seg, 1]) + reach)
    seg, face = seg[near], face[near]
    return seg, point_segment_distance(c[face], A[seg], B[seg]) / s[face]


def selection_boundary_uv(uv, F, faces, uv_centres=None, *, check: bool = True) -> np.ndarray:
    """The loop that records a disk of faces: its boundary polyline in (u, v).

    Parameters
    ----------
    uv : (n, 2) float
    F : (m, 4) int
    faces : (p,) int
        A disk of faces.
    uv_centres : (m, 2) float, optional
        Face centres for the round-trip check (default :func:`face_centres_uv`).
    check : bool
        Verify that :func:`select_faces` recovers exactly ``faces`` from the
        returned loop (it does whenever the map is injective on the patch).

    Returns
    -------
    loop : (L, 2) float64
        (u, v) of the boundary vertices in order, counter-clockwise (positive
        signed area), not repeating the first point; it starts at the tail of
        the lowest boundary halfedge.

    Raises
    ------
    SelectionError
        ``empty``, ``disconnected``, ``holes``, ``pinched``, ``not_disk`` when
        ``faces`` is not a disk; ``not_recoverable`` when ``check`` is set and
        the loop does not select ``faces`` back (the map folds over).
    """
    uv, mesh = _patch(uv, F)
    faces, bnd = _require_disk(mesh, np.asarray(faces))
    loop = uv[mesh.tail(bnd)]
    if signed_area(loop) < 0:
        loop = np.r_[loop[:1], loop[:0:-1]]
    if check:
        centres = _centres(uv, mesh.F, uv_centres)
        got = np.flatnonzero(points_in_loop(centres, loop))
        if not np.array_equal(got, faces):
            diff = np.setxor1d(got, faces)
            raise SelectionError("not_recoverable",
                                 f"the boundary loop selects {len(got)} faces, not the {len(faces)} given "
                                 f"(face {int(diff[0])} differs): the (u, v) map is not injective there",
                                 where={"faces": [int(f) for f in diff]})
    return loop


"""Recorded extrusions: what decomposition stores for each face loop, and how
a record is applied to a new base patch (the paper's "The Extrusion operation").

Recording a loop whose cap side is the base patch:

1. the extended base patch (cap faces, then loop faces) and its positions are kept;
2. the loop is collapsed; the base patch interior is smoothed to convergence
   (:func:`~teemesh.geometry.patches.smooth_interior`);
3. the smoothed base patch is mapped harmonically onto the unit disk, the
   reference vertex at ``(1, 0)``; each quad adds its centre, so the domain has
   ``n + m`` vertices and ``4m`` triangles;
4. each domain vertex stores its displacement from the smoothed base patch to
   the cap, divided by the patch scale ``s`` (boundary perimeter / 2 pi);
5. the boundary frames ``R_j`` (columns tangent, normal, inward) and their
   angles ``theta_j`` in the disk are stored.

Applying a record to a patch ``P'`` with reference vertex ``r'``: smooth,
map, and compute its frames ``R'_j'`` at angles ``theta'_j'``; the record's
frame field at an angle is the linear blend of its two neighbouring frames,
``R~(theta)``; the frame transfer ``M = mean_j' R'_j' R~(theta'_j')^T``
averages, over the new boundary vertices, the map from each record frame to
the new frame there; each new cap vertex moves to
``smoothed + s' * M @ d~(u, v)``, where ``d~`` interpolates the displacements
barycentrically in the record's disk. On the patch a record was made from,
``M`` is the identity and the original cap comes back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..arrays import unique_ints
from .._files import atomic_write
from ..checksums import sha256_tag
from ..errors import InvalidMeshError, NotDiskError, TeemeshError
from ..mesh.extrude import ExtrusionResult, collapse, extrude, patch_boundary
from ..mesh.halfedge import QuadMesh
from ..mesh.loops import FaceLoop, loop_sides
from ..mesh.scale import SCALE_RANGE
from ..vectors import polar_angles, rows_times
from .harmonic import parametrize_disk
from .patches import boundary_frames, patch_scale, smooth_interior, submesh

__all__ = ["RECORD_FORMAT", "ExtrusionRecord", "RecordError", "record_extrusion", "apply_extrusion",
           "Placement", "prepare_placement", "place_record", "placed_result",
           "locate", "centroid_tree", "records_checksum", "save_records", "load_records", "records_to_json",
           "records_from_json"]

RECORD_FORMAT = "teemesh.extrusion-record/1"


class RecordError(TeemeshError):
    """A record cannot be made, applied, written or read."""

    code = "TM-RECORD"


@dataclass(frozen=True, eq=False)
class ExtrusionRecord:
    """One recorded extrusion (plain arrays).

    Attributes
    ----------
    uv : (N, 2) float64
        Disk domain: base-patch vertices, then face centres.
    triangles : (T, 3) int32
        Counter-clockwise triangles over ``uv`` (``T = 4m``). The integer fields are held as int32
        (a decomposition of 10^6 faces holds 4 x 10^7 base faces of records); files and
        :func:`records_checksum` write them as int64.
    displacement : (N, 3) float64
        Cap minus smoothed base position, divided by ``scale``.
    frames : (B, 3, 3) float64
        Boundary frames of the smoothed base patch, columns ``(t, n, b)``.
    angles : (B,) float64
        Angles of the boundary vertices in the disk, ``angles[0] == 0``, increasing.
    scale : float
        Boundary perimeter / 2 pi of the base patch.
    extended_V : (k, 3) float64
    extended_F : (p, 4) int32
        The extended base patch as it was (cap faces, then loop faces).
    """

    uv: np.ndarray
    triangles: np.ndarray
    displacement: np.ndarray
    frames: np.ndarray
    angles: np.ndarray
    scale: float
    extended_V: np.ndarray
    extended_F: np.ndarray

    def validate(self) -> None:
        """Raise :class:`RecordError` unless the arrays are consistent."""
        N = len(self.uv)
        checks = [
            (self.uv.ndim == 2 and self.uv.shape[1] == 2, "uv must be (N, 2)"),
            (self.triangles.ndim == 2 and self.triangles.shape[1] == 3, "triangles must be (T, 3)"),
            (self.displacement.shape == (N, 3), "displacement must be (N, 3)"),
            (self.frames.ndim == 3 and self.frames.shape[1:] == (3, 3), "frames must be (B, 3, 3)"),
            (self.angles.shape == (len(self.frames),) and len(self.angles) >= 3, "angles must be (B,), B >= 3"),
            (self.extended_F.ndim == 2 and self.extended_F.shape[1] == 4, "extended_F must be (p, 4)"),
        ]
        for ok, msg in checks:
            if not ok:
                raise RecordError(msg)
        arrays = (self.uv, self.displacement, self.frames, self.angles, self.extended_V)
        if not all(np.isfinite(a).all() for a in arrays) or not np.isfinite(self.scale) or self.scale <= 0:
            raise RecordError("record has non-finite values or a non-positive scale")
        lo, hi = SCALE_RANGE
        if not lo <= self.scale <= hi or (len(self.extended_V) and np.abs(self.extended_V).max() > hi) \
                or np.abs(self.displacement).max(initial=0.0) > hi:
            raise RecordError(f"record's scale {self.scale:.3g} or positions are outside [{lo:g}, {hi:g}]")
        if len(self.triangles) and (self.triangles.min() < 0 or self.triangles.max() >= N):
            raise RecordError("triangles refer to domain vertices that do not exist")
        if len(self.extended_F) and (self.extended_F.min() < 0 or self.extended_F.max() >= len(self.extended_V)):
            raise RecordError("extended_F refers to vertices that do not exist")
        if self.angles[0] != 0.0 or (np.diff(self.angles) <= 0).any() or self.angles[-1] >= 2 * np.pi:
            raise RecordError("angles must start at 0 and increase below 2 pi")
        if np.abs(np.linalg.norm(self.uv, axis=1).max() - 1.0) > 1e-9:
            raise RecordError("uv must lie in the unit disk with the boundary on the circle")
        eye = np.einsum("bij,bik->bjk", self.frames, self.frames)
        if np.abs(eye - np.eye(3)).max() > 1e-9:
            raise RecordError("frames must be orthonormal")


def _rotate_to(boundary: np.ndarray, ref: int) -> np.ndarray:
    hit = np.flatnonzero(boundary == ref)
    if len(hit) != 1:
        raise NotDiskError("bad_reference", f"reference vertex {ref} is not on the base patch boundary",
                           where={"vertex": int(ref)})
    return np.concatenate((boundary[int(hit[0]):], boundary[:int(hit[0])]))


def _boundary_angles(uv: np.ndarray, boundary: np.ndarray) -> np.ndarray:
    a = np.mod(polar_angles(uv[boundary, 1], uv[boundary, 0]), 2 * np.pi)
    a[0] = 0.0
    return a


def _local_patch(mesh: QuadMesh, faces, ref_vertex: int):
    """Base patch as local arrays ``(faces, Vp, Fp, ids, boundary)``, the boundary (local ids) starting
    at the reference."""
    faces, bnd = patch_boundary(mesh, faces)
    Vp, Fp, ids = submesh(mesh.V, mesh.F, faces)
    local = np.searchsorted(ids, mesh.tail(bnd))
    ref_local = np.searchsorted(ids, ref_vertex)
    if ref_local >= len(ids) or ids[ref_local] != ref_vertex:
        raise NotDiskError("bad_reference", f"reference vertex {ref_vertex} is not in the base patch",
                           where={"vertex": int(ref_vertex)})
    return faces, Vp, Fp, ids, _rotate_to(local, ref_local)


def record_extrusion(mesh: QuadMesh, loop: FaceLoop, *, cap_side: str = "b", ref_vertex: int | None = None,
                     known=None):
    """Record the extrusion that made ``loop`` and collapse it.

    Parameters
    ----------
    mesh : QuadMesh (closed)
    loop : FaceLoop
    cap_side : {"a", "b"}
        The side of the loop whose faces are the extrusion's cap; the rail on
        that side is removed by the collapse.
    ref_vertex : int, optional
        Reference vertex: a vertex of the rail that survives (default its first).
    known : (cap_faces, CollapseResult), optional
        The cap side's faces (sorted) and the collapse of ``loop`` keeping the other rail, when the
        caller has them (decomposition): then neither is computed again on the whole mesh.

    Returns
    -------
    record : ExtrusionRecord
    collapsed : CollapseResult
    base_faces : (p,) int64
        The base patch in ``collapsed.mesh``.
    ref : int
        The reference vertex's id in ``collapsed.mesh``.
    """
    if cap_side not in ("a", "b"):
        raise ValueError("cap_side must be 'a' or 'b'")
    if known is None:
        side_a, side_b = loop_sides(mesh, loop)
        cap_faces = side_b if cap_side == "b" else side_a
    else:
        cap_faces = known[0]
    keep = "a" if cap_side == "b" else "b"
    kept_rail = loop.rail_a if keep == "a" else loop.rail_b
    if ref_vertex is None:
        ref_vertex = int(kept_rail[0])
    if ref_vertex not in set(kept_rail.tolist()):
        raise NotDiskError("bad_reference", f"reference vertex {ref_vertex} is not on the surviving rail",
                           where={"vertex": int(ref_vertex), "loop": loop.id})
    ext_faces = np.concatenate([cap_faces, loop.faces])
    ext_V, ext_F, _ = submesh(mesh.V, mesh.F, ext_faces)

    col = collapse(mesh, loop, keep=keep) if known is None else known[1]
    new = col.mesh
    base_faces = col.face_map[cap_faces]
    ref_new = int(col.vertex_map[ref_vertex])
    _, Vp, Fp, ids, bnd = _local_patch(new, base_faces, ref_new)

    # the cap vertex behind each base-patch vertex (a rail copy for boundary vertices)
    cap_of = np.full(new.n_vertices, -1, dtype=np.int64)
    others = np.ones(mesh.n_vertices, dtype=bool)
    others[kept_rail] = False
    others = np.flatnonzero(others)
    cap_of[col.vertex_map[others]] = others
    cap_V = mesh.V[cap_of[ids]]
    cap_centres = mesh.V[mesh.F[cap_faces]].mean(axis=1)

    Vs = smooth_interior(Vp, Fp, bnd)
    pm = parametrize_disk(Vs, Fp, bnd)
    s = patch_scale(Vs, pm.boundary)
    d = np.vstack([cap_V - Vs, cap_centres - Vs[Fp].mean(axis=1)]) / s
    rec = ExtrusionRecord(
        uv=np.vstack([pm.uv, pm.uv_centres]),
        triangles=np.asarray(pm.triangles, dtype=np.int32),
        displacement=d,
        frames=boundary_frames(Vs, Fp, pm.boundary),
        angles=_boundary_angles(pm.uv, pm.boundary),
        scale=s,
        extended_V=ext_V,
        extended_F=ext_F.astype(np.int32),
    )
    return rec, col, base_faces, ref_new


#: KD-trees of centroids split each cell at its middle, not at the median (half the building time).
_MIDDLE_SPLIT = {"balanced_tree": False, "compact_nodes": False}


def centroid_tree(uv: np.ndarray, triangles: np.ndarray) -> cKDTree:
    """The KD-tree of the triangle centroids that :func:`locate` searches (build it once per record).
    Split at cell middles (:data:`_MIDDLE_SPLIT`): the 16 nearest are the same set as a median split's
    but for exact ties at the 16th distance (none among the 13 fingerprinted
    meshes' and Catmull-Clark 6 of ``grow(2, 1)``'s placements)."""
    A, B, C = (uv[triangles[:, i]] for i in range(3))
    return cKDTree((A + B + C) / 3.0, **_MIDDLE_SPLIT)


def locate(uv: np.ndarray, triangles: np.ndarray, points: np.ndarray, tree: cKDTree | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric coordinates of ``points`` in a triangulation.

    A point inside several triangles (on an edge; all coordinates
    ``>= -1e-12``) takes the lowest-numbered one; a point inside none (e.g.
    between the inscribed polygon and the circle of a disk domain) takes the
    triangle whose smallest barycentric coordinate is largest, with the
    coordinates clamped to ``>= 0`` and renormalised.

    Parameters
    ----------
    uv : (n, 2) float64
    triangles : (t, 3) int64
    points : (q, 2) float64
    tree : cKDTree, optional
        :func:`centroid_tree` ``(uv, triangles)``, when the caller keeps it.

    Returns
    -------
    tri : (q,) int64
    bary : (q, 3) float64
    """
    points = np.asarray(points, dtype=np.float64)
    A, B, C = (uv[triangles[:, i]] for i in range(3))
    det = (B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (C[:, 0] - A[:, 0]) * (B[:, 1] - A[:, 1])

    def bary(t, p):
        a, b, c, dt = A[t], B[t], C[t], det[t]
        l1 = ((p[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (c[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1])) / dt
        l2 = ((b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (p[..., 0] - a[..., 0]) * (b[..., 1] - a[..., 1])) / dt
        return 1.0 - l1 - l2, l1, l2

    def least(lam):                       # the smallest coordinate (as lam.min(axis=-1) of the stack)
        return np.minimum(np.minimum(lam[0], lam[1]), lam[2])

    k = min(16, len(triangles))
    tree = centroid_tree(uv, triangles) if tree is None else tree
    _, cand = tree.query(points, k=k)
    cand = np.sort(np.asarray(cand).reshape(len(points), k), axis=1)
    eps = -1e-12
    # the first candidate (in id order) holding the point: column by column, each column scored for
    # the points not yet found only (the same arithmetic per entry as scoring them all at once)
    tri = np.empty(len(points), dtype=np.int64)
    out = np.empty((len(points), 3))
    todo = np.arange(len(points))
    for c in range(k):
        t = cand[todo, c]
        lam = bary(t, points[todo])
        ok = least(lam) >= eps
        tri[todo[ok]], out[todo[ok]] = t[ok], np.stack([x[ok] for x in lam], axis=1)
        todo = todo[~ok]
        if not len(todo):
            break
    # held by none: the candidate whose smallest coordinate is largest, then the search below
    lam = bary(cand[todo], points[todo][:, None, :])
    score = least(lam)
    best = np.argmax(score, axis=1)
    tri[todo], out[todo] = cand[todo, best], np.stack([x[np.arange(len(todo)), best] for x in lam], axis=1)
    miss = todo
    if len(miss):
        # A triangle whose score reaches s (< 0) holds the point in its copy scaled by 1 + 3 |s| about
        # its centroid: only those within that reach of the point, in units of their own size (and
        # the ill-shaped ones, whose rounding is not bounded so), can beat the best candidate's
        # score; they are scored as a search over all triangles would score them. The triangles
        # are searched by size class (sizes within a factor of 4), each as far as its largest.
        G = (A + B + C) / 3.0
        size = np.sqrt(np.max([((X - G) ** 2).sum(axis=1) for X in (A, B, C)], axis=0))
        ill = np.flatnonzero(~(np.abs(det) >= 1e-6 * (2 * size) ** 2))
        grow = (1 + 3 * (np.abs(score.max(axis=1)) + 1e-6)) * (1 + 1e-9)
        # every missed point's candidates at once: (row, triangle) pairs, sorted (as np.union1d sorts)
        n, k = len(triangles), len(miss)
        fin = np.isfinite(grow * float(size.max()))
        rows, parts = [], []
        q = points[miss[fin]]
        q_norm, G_norm = np.sqrt((q ** 2).sum(axis=1)), np.sqrt((G ** 2).sum(axis=1))
        for members in _size_classes(size) if len(q) else []:
            reach = grow[fin] * float(size[members].max()) + 1e-12
            # a ball about p meets only centroids with ||G| - |p|| <= its radius: the misses lie near
            # the rim, so the tree is built over that annulus of the class only (the same balls)
            lo, hi = float((q_norm - reach).min()), float((q_norm + reach).max())
            slack = 1e-9 * (1.0 + abs(hi))
            members = members[(G_norm[members] >= lo - slack) & (G_norm[members] <= hi + slack)]
            if not len(members):
                continue
            balls = cKDTree(G[members], **_MIDDLE_SPLIT).query_ball_point(q, reach)
            got = np.array([len(b) for b in balls], dtype=np.int64)
            rows.append(np.repeat(np.flatnonzero(fin), got))
            parts.append(members[np.concatenate([np.asarray(b, dtype=np.int64) for b in balls])] if got.sum()
                         else np.zeros(0, dtype=np.int64))
        found = np.bincount(np.concatenate(rows), minlength=k) if rows else np.zeros(k, dtype=np.int64)
        # an unbounded reach (or, never seen, an empty one): every triangle
        every = np.flatnonzero(~fin | ((found == 0) & (len(ill) == 0)))
        row = np.concatenate(rows + [np.repeat(np.flatnonzero(fin), len(ill)), np.repeat(every, n)])
        cand = np.concatenate(parts + [np.tile(ill, int(fin.sum())), np.tile(np.arange(n), len(every))])
        key = unique_ints(row * n + cand)
        row, near = key // n, key % n
        lam_q = bary(near, points[miss][row])
        t = _first_best(row, k, least(lam_q), eps)
        tri[miss], out[miss] = near[t], np.stack([x[t] for x in lam_q], axis=1)
    out = np.clip(out, 0.0, None)
    out /= out.sum(axis=1, keepdims=True)
    return tri.astype(np.int64), out


def _size_classes(size: np.ndarray) -> list[np.ndarray]:
    """Triangles (ids, ascending) by size class: ``(top / 4^(c+1), top / 4^c]`` for ``c = 0 .. 5``
    (``top`` the largest size), the last class open below (zero and non-finite sizes included)."""
    top = float(size.max())
    if not (np.isfinite(top) and top > 0):
        return [np.arange(len(size))]
    with np.errstate(divide="ignore", invalid="ignore"):
        _, e = np.frexp(top / size)
    c = np.where(np.isfinite(size) & (size > 0), np.minimum((e - 1) // 2, 5), 5)
    return [m for m in (np.flatnonzero(c == j) for j in range(6)) if len(m)]


def _first_best(row: np.ndarray, k: int, score: np.ndarray, eps: float) -> np.ndarray:
    """For each of ``k`` rows (``row``: the sorted row of each entry, every row non-empty), the entry
    :func:`locate` takes: the first with ``score >= eps``, else the first with the largest score
    (a NaN counting as largest, as :func:`numpy.argmax` has it)."""
    idx = np.arange(len(row))
    start = np.searchsorted(row, np.arange(k))
    first_ok = np.minimum.reduceat(np.where(score >= eps, idx, len(row)), start)
    nan = np.isnan(score)
    top = np.maximum.reduceat(np.where(nan, -np.inf, score), start)
    first_top = np.minimum.reduceat(np.where(score == top[row], idx, len(row)), start)
    first_nan = np.minimum.reduceat(np.where(nan, idx, len(row)), start)
    fallback = np.where(first_nan < len(row), first_nan, first_top)
    return np.where(first_ok < len(row), first_ok, fallback)


def _blend_frames(record: ExtrusionRecord, theta: np.ndarray) -> np.ndarray:
    """Record frame field at angles ``theta (q,)``: ``(q, 3, 3)`` linear blends."""
    a = np.append(record.angles, 2 * np.pi)
    j = np.clip(np.searchsorted(a, theta, side="right") - 1, 0, len(record.angles) - 1)
    t = (theta - a[j]) / (a[j + 1] - a[j])
    R = record.frames
    return (1 - t)[:, None, None] * R[j] + t[:, None, None] * R[(j + 1) % len(R)]


@dataclass(frozen=True, eq=False)
class Placement:
    """A base patch prepared for records (:func:`prepare_placement`): what :func:`apply_extrusion`
    computes once, whichever record it applies.

    Attributes
    ----------
    extruded : ExtrusionResult
        The patch extruded with the cap where the patch was.
    target : (k,) int64
        Vertex of ``extruded.mesh`` each placed position goes to (patch vertices in ascending id
        order, boundary ones replaced by their cap-rail copy).
    smoothed : (k, 3) float64
        The smoothed base patch.
    uv : (k, 2) float64
        Its harmonic map, the reference vertex at ``(1, 0)``.
    frames : (B, 3, 3) float64
        Its boundary frames.
    theta : (B,) float64
        Their angles in the disk.
    scale : float
        Its patch scale.
    """

    extruded: ExtrusionResult
    target: np.ndarray
    smoothed: np.ndarray
    uv: np.ndarray
    frames: np.ndarray
    theta: np.ndarray
    scale: float


def prepare_placement(mesh: QuadMesh, faces, ref_vertex: int, *, extruded=None) -> Placement:
    """Extrude, smooth and map the base patch ``faces`` of ``mesh`` (closed) with reference
    ``ref_vertex`` (a boundary vertex, mapped to ``(1, 0)``), ready for :func:`place_record`.
    ``extruded(result)``, when given, is called with the extrusion (its connectivity is final,
    the cap not yet placed) before the patch is smoothed and mapped."""
    faces, Vp, Fp, ids, bnd = _local_patch(mesh, faces, ref_vertex)
    res = extrude(mesh, faces)
    if extruded is not None:
        extruded(res)
    Vs = smooth_interior(Vp, Fp, bnd)
    pm = parametrize_disk(Vs, Fp, bnd)
    target = ids.copy()
    copy_of = np.full(res.mesh.n_vertices, -1, dtype=np.int64)
    copy_of[res.outer_rail] = res.cap_rail
    on_rail = copy_of[ids] >= 0
    target[on_rail] = copy_of[ids[on_rail]]
    return Placement(res, target, Vs, pm.uv, boundary_frames(Vs, Fp, pm.boundary),
                     _boundary_angles(pm.uv, pm.boundary), patch_scale(Vs, pm.boundary))


def place_record(placement: Placement, record: ExtrusionRecord, tree: cKDTree | None = None) -> np.ndarray:
    """Positions ``(k, 3) float64`` of ``placement.target`` when ``record`` is applied there (``tree``:
    the record's :func:`centroid_tree`, when the caller keeps it)."""
    M = np.einsum("qij,qkj->ik", placement.frames, _blend_frames(record, placement.theta)) / len(placement.theta)
    tri, lam = locate(record.uv, record.triangles, placement.uv, tree)
    d = np.einsum("qk,qkc->qc", lam, record.displacement[record.triangles[tri]])
    return placement.smoothed + placement.scale * rows_times(d, M)


def placed_result(placement: Placement, positions: np.ndarray) -> ExtrusionResult:
    """The extrusion of ``placement`` with its targets at ``positions : (k, 3) float64``."""
    res = placement.extruded
    V = res.mesh.V.copy()
    V[placement.target] = positions
    if not np.isfinite(V).all():
        raise InvalidMeshError("bad_array", "applying the record produced non-finite positions")
    return ExtrusionResult(res.mesh.copy_with(V), res.loop, res.cap_faces)


def apply_extrusion(mesh: QuadMesh, faces, record: ExtrusionRecord, ref_vertex: int) -> ExtrusionResult:
    """Apply a record to the base patch ``faces`` of ``mesh`` (the paper's reverse procedure).

    Parameters
    ----------
    mesh : QuadMesh (closed)
    faces : (p,) int, a disk
    record : ExtrusionRecord
    ref_vertex : int
        A boundary vertex of the patch; it maps to ``(1, 0)``.

    Returns
    -------
    ExtrusionResult
        As :func:`teemesh.mesh.extrude`, with the cap placed by the record.
    """
    placement = prepare_placement(mesh, faces, ref_vertex)
    return placed_result(placement, place_record(placement, record))


# -- on-disk form -------------------------------------------------------------------

_FIELDS = ("uv", "triangles", "displacement", "frames", "angles", "extended_V", "extended_F")


def records_checksum(records: list[ExtrusionRecord]) -> str:
    """``sha256:<hex>`` of the records' content (independent of the file's bytes).

    Hashes, record by record and field by field in :data:`_FIELDS` order, the
    shape and the little-endian float64 / int64 bytes of each array, then the
    scale; TEE headers reference a codebook by this value.
    """
    import hashlib

    h = hashlib.sha256(RECORD_FORMAT.encode())
    for r in records:
        for f in _FIELDS:
            a = np.ascontiguousarray(getattr(r, f))
            a = a.astype("<i8" if np.issubdtype(a.dtype, np.integer) else "<f8")
            h.update(repr(a.shape).encode())
            h.update(a.tobytes())
        h.update(np.float64(r.scale).astype("<f8").tobytes())
    return sha256_tag(h.hexdigest())


def save_records(path, records: list[ExtrusionRecord], *, meta: dict | None = None) -> None:
    """Write records to one NPZ (ragged arrays concatenated, with offsets).

    Keys: ``format`` (JSON header with ``format``, ``count``, ``checksum`` and
    ``meta``), ``scale (K,)``, and for each field ``<field>`` plus
    ``<field>_offsets (K+1,)``. No pickled objects; the zip entries carry a
    fixed timestamp, so the same records give the same bytes; written atomically.
    """
    import io
    import zipfile

    head = {"format": RECORD_FORMAT, "count": len(records), "checksum": records_checksum(records),
            "meta": meta or {}}
    arrays = {"format": np.array(json.dumps(head, sort_keys=True)),
              "scale": np.array([r.scale for r in records], dtype=np.float64)}
    for f in _FIELDS:
        parts = [getattr(r, f) for r in records]
        arrays[f + "_offsets"] = np.r_[0, np.cumsum([len(p) for p in parts])].astype(np.int64)
        arrays[f] = np.concatenate(parts) if parts else np.zeros((0,))
        if f in _INT_FIELDS and parts:
            arrays[f] = arrays[f].astype(np.int64)         # the file's integers are int64
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            npy = io.BytesIO()
            np.lib.format.write_array(npy, np.asarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, npy.getvalue())
    atomic_write(path, buf.getvalue(), overwrite=True)


_INT_FIELDS = frozenset(("triangles", "extended_F"))
_SHAPES = {"uv": (-1, 2), "triangles": (-1, 3), "displacement": (-1, 3), "frames": (-1, 3, 3),
           "angles": (-1,), "extended_V": (-1, 3), "extended_F": (-1, 4)}


def _as_field(name: str, values) -> np.ndarray:
    """A field as float64 / int32 of its record shape; ``ValueError`` for anything else."""
    a = np.asarray(values)
    if a.dtype.kind not in ("iu" if name in _INT_FIELDS and a.size else "iuf") or a.dtype.hasobject:
        raise ValueError(f"{name} must hold {'integers' if name in _INT_FIELDS else 'real numbers'}, "
                         f"got dtype {a.dtype}")
    i32 = np.iinfo(np.int32)
    if name in _INT_FIELDS and a.size and not i32.min <= int(a.min()) <= int(a.max()) <= i32.max:
        raise ValueError(f"{name} holds integers beyond int32")
    return a.astype(np.int32 if name in _INT_FIELDS else np.float64).reshape(_SHAPES[name])


def load_records(path, *, data: bytes | None = None) -> tuple[list[ExtrusionRecord], dict]:
    """Read and validate an NPZ written by :func:`save_records` (or its bytes ``data``, read from ``path``).

    Only the expected entries are read, each within the limits of
    :func:`teemesh.inputs.read_npz`; the header's ``checksum`` is mandatory and
    must match the records.

    Returns ``(records, meta)``. Raises :class:`RecordError` on any problem.
    """
    from ..inputs import InputFileError, parse_json, read_npz

    expected = {"format": "U", "scale": "f", **{f: "iuf" for f in _FIELDS}, **{f + "_offsets": "iu" for f in _FIELDS}}
    try:
        arrays = read_npz(path, expected, kind="codebook", data=data)
        head = parse_json(str(arrays["format"]).encode("utf-8"), path)
    except InputFileError as e:
        raise RecordError(f"cannot read records: {e.message}") from None
    if not isinstance(head, dict) or head.get("format") != RECORD_FORMAT:
        found = head.get("format") if isinstance(head, dict) else head
        raise RecordError(f"{path}: not a {RECORD_FORMAT} file (found {str(found)[:80]!r})")
    checksum = head.get("checksum")
    if not isinstance(checksum, str):
        raise RecordError(f"{path}: the header has no checksum", hint="write the file with save_records")
    count, scale = head.get("count"), arrays["scale"]
    if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= len(scale.reshape(-1)):
        raise RecordError(f"{path}: bad record count {str(count)[:40]!r} for {scale.size} scales")
    out = []
    try:
        fields = {}
        for f in _FIELDS:
            off = arrays[f + "_offsets"].reshape(-1)
            if (len(off) != count + 1 or off[0] != 0 or (np.diff(off.astype(np.int64)) < 0).any()
                    or int(off[-1]) != len(arrays[f])):
                raise ValueError(f"{f}_offsets are not {count + 1} increasing offsets into {f}")
            fields[f] = (_as_field(f, arrays[f]), off.astype(np.int64))
        for i in range(count):
            kw = {f: a[off[i]:off[i + 1]] for f, (a, off) in fields.items()}
            rec = ExtrusionRecord(scale=float(scale.reshape(-1)[i]), **kw)
            rec.validate()
            out.append(rec)
    except (ValueError, TypeError, IndexError) as e:
        raise RecordError(f"{path}: malformed records: {e}") from None
    if records_checksum(out) != checksum:
        raise RecordError(f"{path}: checksum mismatch: the file is corrupt or was edited")
    meta = head.get("meta", {})
    return out, meta if isinstance(meta, dict) else {}


def records_to_json(records: list[ExtrusionRecord]) -> str:
    """The same content as JSON text (floats written with full precision)."""
    return json.dumps({"format": RECORD_FORMAT,
                       "records": [{"scale": r.scale, **{f: getattr(r, f).tolist() for f in _FIELDS}}
                                   for r in records]})


def records_from_json(text: str) -> list[ExtrusionRecord]:
    """Parse :func:`records_to_json` output and validate each record.

    Raises :class:`RecordError` for malformed, too deeply nested or out-of-range documents.
    """
    try:
        doc = json.loads(text)
        if not isinstance(doc, dict) or doc.get("format") != RECORD_FORMAT:
            raise RecordError(f"not a {RECORD_FORMAT} document")
        if not isinstance(doc.get("records"), list):
            raise RecordError("the document has no \"records\" list")
        recs = [ExtrusionRecord(scale=float(r["scale"]), **{f: _as_field(f, r[f]) for f in _FIELDS})
                for r in doc["records"]]
    except RecordError:
        raise
    except (ValueError, KeyError, TypeError, AttributeError, IndexError) as e:
        raise RecordError(f"bad record JSON: {str(e)[:200]}") from None
    except (RecursionError, OverflowError, MemoryError) as e:
        raise RecordError(f"record JSON too deep or out of range ({type(e).__name__})") from None
    for r in recs:
        r.validate()
    return recs

"""Extrusion of a disk-shaped base patch and its inverse, the face-loop collapse."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arrays import unique_ints
from ..errors import CollapseError, InvalidMeshError, NotDiskError
from ..vectors import norm
from .halfedge import QuadMesh, cycle_components, graph_components
from .loops import FaceLoop

__all__ = ["ExtrusionRails", "ExtrusionResult", "CollapseResult", "patch_boundary", "cap_normal", "extrude", "collapse",
           "collapse_maps", "collapse_face_map"]


class ExtrusionRails:
    """The rails of an extrusion's new face loop ``self.loop``: the outer one and its copy on the cap
    (and, with ``self.cap_faces``, its extended base patch)."""

    @property
    def outer_rail(self) -> np.ndarray:
        return self.loop.rail_a

    @property
    def cap_rail(self) -> np.ndarray:
        """``cap_rail[k]`` is the copy of ``outer_rail[k]``."""
        return self.loop.rail_b

    @property
    def extended_faces(self) -> np.ndarray:
        """``(p + L,) int64``: the extended base patch, the cap faces then the loop's (the patch a
        TEE program remembers)."""
        return np.concatenate([self.cap_faces, self.loop.faces])


@dataclass(frozen=True)
class ExtrusionResult(ExtrusionRails):
    """What :func:`extrude` returns.

    Attributes
    ----------
    mesh : QuadMesh
        The new mesh: ``n + L`` vertices, ``m + L`` faces.
    loop : FaceLoop
        The new face loop (faces ``m .. m+L-1``), ``rail_a`` = the old patch
        boundary (outer rail), ``rail_b`` = its copy (cap rail).
    cap_faces : (p,) int64
        The base patch faces, same ids, now the cap of the extrusion.
    """

    mesh: QuadMesh
    loop: FaceLoop
    cap_faces: np.ndarray



@dataclass(frozen=True)
class CollapseResult:
    """What :func:`collapse` returns.

    Attributes
    ----------
    mesh : QuadMesh
    vertex_map : (n,) int64
        New id of each old vertex (removed rail vertices map to the rail
        vertex they were merged into).
    face_map : (m,) int64
        New id of each old face, ``-1`` for the loop's faces.
    """

    mesh: QuadMesh
    vertex_map: np.ndarray
    face_map: np.ndarray


def patch_boundary(mesh: QuadMesh, faces) -> tuple[np.ndarray, np.ndarray]:
    """Check that ``faces`` is a disk and return its boundary cycle.

    Parameters
    ----------
    mesh : QuadMesh (closed, or open: its own boundary edges bound the patch too)
    faces : (p,) int
        Distinct face ids.

    Returns
    -------
    faces : (p,) int64
        Sorted face ids.
    boundary : (L,) int64
        Boundary halfedges (inside the patch) in counter-clockwise order,
        starting at the lowest halfedge id.

    Raises
    ------
    NotDiskError
        ``reason`` one of ``empty``, ``bad_face``, ``duplicate_face``,
        ``whole_mesh``, ``disconnected``, ``pinched``, ``holes``, ``not_disk``.
    """
    faces = np.asarray(faces)
    if faces.ndim != 1 or faces.size == 0:
        raise NotDiskError("empty", "the base patch has no faces")
    if not np.issubdtype(faces.dtype, np.integer):
        raise NotDiskError("bad_face", f"face ids must be integers, got {faces.dtype}")
    faces = faces.astype(np.int64)
    m = mesh.n_faces
    if faces.min() < 0 or faces.max() >= m:
        bad = int(faces[(faces < 0) | (faces >= m)][0])
        raise NotDiskError("bad_face", f"face {bad} does not exist (the mesh has {m} faces)", where={"face": bad})
    if not (faces[1:] > faces[:-1]).all():            # not given sorted: sort, and find repeats
        sorted_faces = unique_ints(faces)
        if len(sorted_faces) != len(faces):
            raise NotDiskError("duplicate_face", "a face id is given twice", where={"faces": faces.tolist()})
        faces = sorted_faces
    memo = mesh.connectivity_memo()
    key = ("disk", faces.tobytes())
    if key in memo:                                    # a patch asked about again (by another step)
        return faces, memo[key].copy()
    faces, bnd = _disk_boundary(mesh, faces)
    if len(memo) >= _MEMO_DISKS:
        memo.pop(next(k for k in memo if k[0] == "disk"), None)
    memo[key] = bnd
    return faces, bnd.copy()


#: How many recent disks :func:`patch_boundary` remembers per mesh connectivity.
_MEMO_DISKS = 16


def _disk_boundary(mesh: QuadMesh, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`patch_boundary` of sorted, distinct, valid face ids."""
    m = mesh.n_faces
    he = (4 * faces[:, None] + np.arange(4)).ravel()
    tw = mesh.twin[he]
    across = np.where(tw >= 0, tw // 4, 0)
    at = np.minimum(np.searchsorted(faces, across), len(faces) - 1)
    inner = (tw >= 0) & (faces[at] == across)   # an open mesh's own boundary counts as outside
    bnd = he[~inner]
    if len(bnd) == 0:
        raise NotDiskError("whole_mesh", "the base patch has no boundary (it is a whole closed component)",
                           hint="leave at least one face outside the base patch")
    interior = he[inner]
    fast = _one_disk(mesh, faces, bnd, len(interior)) if mesh.face_components()[0] == 1 else None
    if fast is not None:
        return faces, fast
    ncomp, label = graph_components(len(faces), np.searchsorted(faces, interior // 4), at[inner])
    if ncomp > 1:
        raise NotDiskError("disconnected", f"the base patch has {ncomp} edge-connected components",
                           where={"faces": [int(faces[np.flatnonzero(label == c)[0]]) for c in range(ncomp)]})
    tails = mesh.tail(bnd)
    uniq, counts = np.unique(tails, return_counts=True)
    if (counts > 1).any():
        v = int(uniq[counts > 1][0])
        raise NotDiskError("pinched", f"the base patch boundary passes through vertex {v} more than once",
                           where={"vertex": v})
    order = _cycle(mesh, bnd)
    if order is None or len(order) != len(bnd):
        raise NotDiskError("holes", "the base patch boundary has more than one cycle (the patch has holes)",
                           where={"boundary_edges": len(bnd), "first_cycle": len(order) if order is not None else 1})
    chi = _euler(mesh, faces, bnd, len(interior))
    if chi != 1:
        raise NotDiskError("not_disk", f"the base patch has Euler characteristic {chi}, a disk has 1",
                           where={"euler_characteristic": int(chi)})
    return faces, bnd[order]


def _cycle(mesh: QuadMesh, bnd: np.ndarray) -> np.ndarray | None:
    """Positions in ``bnd`` of the boundary cycle through ``bnd[0]``, in order (tails distinct), or
    ``None`` when it leaves the boundary."""
    tails = mesh.tail(bnd)
    by_tail = np.argsort(tails)
    at = np.minimum(np.searchsorted(tails[by_tail], mesh.head(bnd)), len(bnd) - 1)
    nxt = by_tail[at]
    if not np.array_equal(tails[nxt], mesh.head(bnd)):
        return None
    order = [0]
    i = int(nxt[0])
    while i != 0 and len(order) <= len(bnd):
        order.append(i)
        i = int(nxt[i])
    return np.asarray(order)


def _distinct(ids: np.ndarray, n: int) -> int:
    """How many distinct values ``ids`` (ints in ``[0, n)``) holds: a mask of ``n`` when that is
    cheaper than sorting."""
    if 16 * ids.size < n:
        return len(unique_ints(ids))
    seen = np.zeros(n, dtype=bool)
    seen[ids] = True
    return int(np.count_nonzero(seen))


def _euler(mesh: QuadMesh, faces: np.ndarray, bnd: np.ndarray, n_interior: int) -> int:
    return _distinct(mesh.F[faces], mesh.n_vertices) - (n_interior // 2 + len(bnd)) + len(faces)


def _one_disk(mesh: QuadMesh, faces: np.ndarray, bnd: np.ndarray, n_interior: int) -> np.ndarray | None:
    """The boundary cycle of a patch of a connected mesh when it is a disk (boundary tails distinct,
    one cycle, Euler characteristic 1), else ``None``. Such a patch is connected: without a repeated
    vertex each boundary cycle stays in one edge-connected piece, and every piece has a boundary,
    so :func:`patch_boundary` needs no component search."""
    if _distinct(mesh.tail(bnd), mesh.n_vertices) != len(bnd):
        return None
    order = _cycle(mesh, bnd)
    if order is None or len(order) != len(bnd) or _euler(mesh, faces, bnd, n_interior) != 1:
        return None
    return bnd[order]


def cap_normal(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unit area-weighted normal ``(3,) float64`` of the quads ``F (p, 4) int`` on
    ``V (n, 3) float64``, from the diagonals; zeros when it vanishes."""
    d1 = V[F[:, 2]] - V[F[:, 0]]
    d2 = V[F[:, 3]] - V[F[:, 1]]
    n = np.cross(d1, d2).sum(axis=0)
    length = norm(n)
    return n / length if length > 0 else np.zeros(3)


def extrude(mesh: QuadMesh, faces, *, offset: float = 0.0) -> ExtrusionResult:
    """Extrude the base patch ``faces``: cut it free and join it back with one face loop.

    The boundary vertices ``v[k]`` of the patch get copies ``c[k] = n + k``
    (the cap rail); patch faces keep their ids but use the copies; loop face
    ``m + k`` is ``(v[k], v[k+1], c[k+1], c[k])``. All other ids are kept, so
    :func:`collapse` gives back the input exactly.

    Parameters
    ----------
    mesh : QuadMesh (closed)
    faces : (p,) int
        A face set with disk topology (see :func:`patch_boundary`).
    offset : float
        Distance to move the cap (patch vertices and copies) along the
        patch's mean normal. ``0`` inserts a flat loop.

    Returns
    -------
    ExtrusionResult

    Raises
    ------
    NotDiskError
    """
    faces, bnd = patch_boundary(mesh, faces)
    n, m = mesh.n_vertices, mesh.n_faces
    L = len(bnd)
    v = mesh.tail(bnd)
    c = n + np.arange(L, dtype=np.int64)
    vmap = np.arange(n, dtype=np.int64)
    vmap[v] = c
    F = mesh.F.copy()
    F[faces] = vmap[mesh.F[faces]]
    nxt = np.roll(np.arange(L), -1)
    loop_F = np.stack([v, v[nxt], c[nxt], c], axis=1)
    V = np.vstack([mesh.V, mesh.V[v]])
    if offset:
        cap = unique_ints(F[faces])
        V[cap] += offset * cap_normal(mesh.V, mesh.F[faces])
    loop_faces = m + np.arange(L, dtype=np.int64)
    # twins updated locally: loop face k's halfedge 0 (v[k] -> v[k+1]) meets the outside across the
    # old boundary edge, 2 meets the cap's boundary halfedge, 1 and 3 meet the neighbouring loop faces
    h0 = 4 * loop_faces
    twin = np.concatenate([mesh.twin, np.empty(4 * L, dtype=np.int64)])
    out = mesh.twin[bnd]
    twin[out], twin[h0] = h0, out
    twin[bnd], twin[h0 + 2] = h0 + 2, bnd
    twin[h0 + 1], twin[h0[nxt] + 3] = h0[nxt] + 3, h0 + 1
    ncomp, label = mesh.face_components()
    new = QuadMesh.from_twins(V, np.vstack([F, loop_F]), twin,
                              (ncomp, np.concatenate([label, np.full(L, label[faces[0]], dtype=label.dtype)])))
    # Face k = (a[k], a[k+1], b[k+1], b[k]) is left by the halfedge a[k+1] -> b[k+1] (index 1).
    loop = FaceLoop(-1, loop_faces, v, c, 4 * loop_faces + 1)
    return ExtrusionResult(new, loop, faces)


def collapse_maps(n: int, m: int, loop: FaceLoop, keep: str = "a") -> tuple[np.ndarray, np.ndarray]:
    """:func:`collapse`'s ``(vertex_map, face_map)`` (``(n,)`` and ``(m,)`` int64) of a mesh with ``n``
    vertices and ``m`` faces, from the loop alone: the other rail merged into the kept one, then
    the survivors compacted in order (the loop's faces map to ``-1``)."""
    kept, gone = (loop.rail_a, loop.rail_b) if keep == "a" else (loop.rail_b, loop.rail_a)
    merge = np.arange(n, dtype=np.int64)
    merge[gone] = kept
    alive = np.ones(n, dtype=bool)
    alive[gone] = False
    return (np.cumsum(alive) - 1)[merge], collapse_face_map(m, loop)


def collapse_face_map(m: int, loop: FaceLoop) -> np.ndarray:
    """:func:`collapse`'s ``face_map`` ``(m,) int64`` of a mesh with ``m`` faces (the loop's faces map
    to ``-1``, the others are compacted in order)."""
    keep_face = np.ones(m, dtype=bool)
    keep_face[np.asarray(loop.faces)] = False
    return np.where(keep_face, np.cumsum(keep_face) - 1, -1)


def collapse(mesh: QuadMesh, loop: FaceLoop, *, keep: str = "a") -> CollapseResult:
    """Remove a face loop and stitch its rails together.

    Parameters
    ----------
    mesh : QuadMesh (closed)
    loop : FaceLoop
        From :meth:`FaceLoops.loop` or :attr:`ExtrusionResult.loop`.
    keep : {"a", "b"}
        Which rail survives; the other rail's vertices are merged into it and
        removed. Surviving vertices and faces keep their relative order
        (stable compaction), which is the canonical renumbering that makes
        ``collapse(extrude(M, P).mesh, loop)`` equal to ``M``.

    Returns
    -------
    CollapseResult

    Raises
    ------
    CollapseError
        ``reason`` one of ``bad_loop``, ``no_sides``, ``self_intersecting``,
        ``rail_repeats_vertex``, ``rails_touch``, or the mesh violation
        (``non_manifold_edge``, ``non_manifold_vertex``, ``degenerate_face`` ...)
        the stitched mesh would have.
    """
    if keep not in ("a", "b"):
        raise ValueError(f"keep must be 'a' or 'b', got {keep!r}")
    kept, gone = (loop.rail_a, loop.rail_b) if keep == "a" else (loop.rail_b, loop.rail_a)
    n, m = mesh.n_vertices, mesh.n_faces
    where = {"loop": loop.id, "loop_faces": loop.faces.tolist()}
    faces = np.asarray(loop.faces)
    if len(faces) < 1 or faces.min() < 0 or faces.max() >= m:
        raise CollapseError("bad_loop", "the loop refers to faces the mesh does not have", where=where)
    if len(unique_ints(faces)) == m:
        raise CollapseError("no_sides", f"loop {loop.id} covers the whole mesh; nothing would be left", where=where)
    if len(unique_ints(faces)) != len(faces):
        raise CollapseError("self_intersecting", f"loop {loop.id} passes through a face twice", where=where)
    for name, rail in (("a", loop.rail_a), ("b", loop.rail_b)):
        if len(unique_ints(rail)) != len(rail):
            raise CollapseError("rail_repeats_vertex", f"rail {name} of loop {loop.id} visits a vertex twice",
                                where=where, hint="the loop touches itself at a vertex")
    if np.intersect1d(kept, gone).size:
        v = int(np.intersect1d(kept, gone)[0])
        raise CollapseError("rails_touch", f"both rails of loop {loop.id} pass through vertex {v}",
                            where={**where, "vertex": v})
    vertex_map, face_map = collapse_maps(n, m, loop, keep)
    alive = np.ones(n, dtype=bool)
    alive[gone] = False
    V, F = mesh.V[alive], vertex_map[mesh.F[face_map >= 0]]
    twin = _stitched_twin(mesh, loop, vertex_map[kept], face_map, F, len(V))
    if twin is not None:
        # stitching the two sides keeps a connected mesh connected
        one = (1, np.zeros(len(F), dtype=np.int32)) if mesh.face_components()[0] == 1 else None
        return CollapseResult(QuadMesh.from_twins(V, F, twin, one), vertex_map, face_map)
    try:
        new = QuadMesh(V, F)
    except InvalidMeshError as e:
        raise CollapseError(e.kind, f"collapsing loop {loop.id} would break the mesh: {e.detail}",
                            where={**where, **e.where}) from None
    return CollapseResult(new, vertex_map, face_map)


def _stitched_twin(mesh: QuadMesh, loop: FaceLoop, merged: np.ndarray, face_map: np.ndarray,
                   F: np.ndarray, n: int) -> np.ndarray | None:
    """The twins ``(4m',) int64`` of the collapsed mesh ``F`` (rows ``vertex_map[mesh.F]`` of the
    surviving faces, over ``n`` vertices) when it is a valid closed mesh, else ``None`` (the caller
    then builds it in full, which finds and reports the fault).

    The halfedges across the two rails of each loop face become each other's twins; every other
    twin is renumbered. Only the faces around the merged rail (``merged``, new ids) change, so the
    mesh is valid when, there, no face repeats a vertex, every merged vertex keeps a face, every
    directed edge at a merged vertex is used once with a consistent twin, and the faces around
    each merged vertex form one fan. ``O(F)`` array work, no sort of the whole mesh."""
    m = mesh.n_faces
    h = np.asarray(loop.halfedges, dtype=np.int64)
    in_loop = face_map < 0
    out_a, out_b = mesh.twin[(h & ~3) | ((h + 3) & 3)], mesh.twin[(h & ~3) | ((h + 1) & 3)]
    if in_loop[out_a // 4].any() or in_loop[out_b // 4].any():
        return None                                   # the loop is adjacent to itself
    paired = mesh.twin.copy()
    paired[out_a], paired[out_b] = out_b, out_a
    he = (4 * np.flatnonzero(~in_loop)[:, None] + np.arange(4)).ravel()
    new_id = np.full(4 * m, -1, dtype=np.int64)
    new_id[he] = np.arange(len(he))
    twin = new_id[paired[he]]
    if (twin < 0).any():
        return None
    is_merged = np.zeros(n, dtype=bool)
    is_merged[merged] = True
    near = np.flatnonzero(is_merged[F].any(axis=1))
    rows = F[near]
    if any((rows[:, i] == rows[:, j]).any() for i in range(4) for j in range(i + 1, 4)):
        return None                                   # a face would repeat a vertex
    if not np.isin(merged, rows).all():
        return None                                   # a merged vertex would have no face
    hn = (4 * near[:, None] + np.arange(4)).ravel()
    tail, head = F.ravel()[hn], F.ravel()[(hn & ~3) | ((hn + 1) & 3)]
    at = is_merged[tail] | is_merged[head]
    hn, tail, head = hn[at], tail[at], head[at]
    if len(unique_ints(tail * n + head)) != len(hn):
        return None                                   # a directed edge used twice
    tw = twin[hn]
    Ft = F.ravel()
    if not (np.array_equal(Ft[tw], head) and np.array_equal(Ft[(tw & ~3) | ((tw + 1) & 3)], tail)
            and np.array_equal(twin[tw], hn)):
        return None
    # the fan of each merged vertex: its outgoing halfedges, each to the next one around it
    out = np.sort(hn[is_merged[tail]])
    rot = twin[(out & ~3) | ((out + 3) & 3)]
    pos = np.searchsorted(out, rot)
    if (pos >= len(out)).any() or not np.array_equal(out[np.minimum(pos, len(out) - 1)], rot):
        return None
    if cycle_components(pos)[0] != len(merged):
        return None                                   # a merged vertex with two fans
    return twin

"""Selections that recover a face set from a remembered patch (decomposition, pass 2).

:func:`encode_faces` writes a set of faces ``G`` of a remembered extended
base patch as ``gp`` selections whose union is exactly ``G`` (SPEC.md
section 11):

1. one loop: the boundary of ``G`` in the patch's harmonic map, pulled
   towards the selected face centres by the fractions :data:`SHRINK` and
   quantised to generic-extrusion ids, then thinned (every other id dropped
   while the loop still selects the same faces, then single ids), so a
   selection costs tokens for its shape, not for its number of faces;
2. if that fails because the faces are too small for the generic grid, or
   if the loop passes closer than :data:`CLEARANCE` face sizes to some face
   centre (it would select other faces once the geometry moves a little:
   :func:`teemesh.geometry.selection.loop_clearance`),
   **zoom**: a *frame* loop (a quantised square around the target) is put
   before it, so the next loop is placed in the frame's window (SPEC.md
   section 11.2) and the grid is finer by the ratio of the window radii;
   up to :data:`MAX_ZOOM` frames; of the exact loops found on the way, the
   one with the largest clearance is kept (the first level that reaches
   :data:`CLEARANCE` ends the search), and thinning keeps its clearance
   (up to :data:`CLEARANCE`);
3. if ``G`` is large *and* fine (zooming cannot help once the target fills
   its window), ``G`` is split at the median face centre along its longer
   (u, v) extent and each edge-connected piece is covered the same way; a
   piece's selection may pick more faces of ``G`` than the piece (pieces
   overlap), never a face outside ``G``; a single face whose boundary
   cannot be followed (a long sliver in (u, v)) is selected by a small
   square around its centre, zoomed into the gap to the nearest other
   centre.

Candidate loops are tested on the face centres in their bounding box only
(the normative rule of :func:`teemesh.geometry.selection.select_faces`: a
centre outside the box is outside the loop), then for the disk condition on
the patch; the synthesis then runs the executor's own
:func:`teemesh.tee.execute.select` on the selections.
"""

from __future__ import annotations

import math
from array import array
from bisect import bisect_left, bisect_right
from math import sqrt

import numpy as np

from ..arrays import unique_ints
from ..errors import NotDiskError, SelectionError
from ..geometry.generic import ids_to_points, quantize_loops, window, zoom_points
from ..geometry.polygon import check_loop, removal_keeps_simple
from ..geometry.selection import face_sizes_uv, loop_clearance, points_in_loop, segment_clearances
from ..mesh.extrude import patch_boundary
from ..mesh.halfedge import graph_components
from ..tee.execute import Remembered
from ..vectors import circle_points, norm

__all__ = ["SHRINK", "MAX_ZOOM", "CLEARANCE", "PatchIndex", "encode_faces"]

#: Fractions by which a loop's vertices are pulled from the boundary towards
#: the centres of their selected faces before quantisation (tried in order).
SHRINK = (0.0, 0.25, 0.4, 0.55)
#: Most frame loops before the selecting loop of one selection.
MAX_ZOOM = 8
#: The clearance (:func:`teemesh.geometry.selection.loop_clearance`, in face sizes) a selecting
#: loop should keep from every face centre: zoom goes on until a loop has it, and thinning never
#: takes a loop below it, so that a program still selects the same faces when the geometry moves
#: a little (a clustered codebook's records). The boundary through a disk's vertices keeps half a
#: face size from square faces.
CLEARANCE = 0.25
#: A frame must place the target within this fraction of its window radius.
_FILL = 0.92


class PatchIndex:
    """A remembered patch as an open :class:`QuadMesh` in (u, v), with its face centres sorted by u.

    Parameters
    ----------
    rem : Remembered
    """

    def __init__(self, rem: Remembered):
        self.rem = rem
        self.mesh = rem.patch
        self.sizes = face_sizes_uv(rem.uv, rem.F)
        self._by_x = np.argsort(rem.uv_centres[:, 0], kind="stable")
        self._by_y = rem.centres_by_y
        self._ys_v = rem.uv_centres[self._by_y, 1]
        self._reach = float(self.sizes.max()) if len(self.sizes) else 0.0
        self._bands()

    def _bands(self):
        """The scalar tests' index: the centres in horizontal bands of height ``h`` (twice the median
        face size), each band sorted by u, as sequences that index to Python floats (8 bytes an
        entry): a query box visits its bands and, in each, the run of its u range, so it meets the
        centres near the box rather than a whole vertical strip of the patch."""
        c = self.rem.uv_centres
        if not len(c):
            self._y0, self._h, self._ptr = 0.0, 1.0, [0, 0]
            self._bx = self._by = self._bs = array("d")
            self._band_reach = [0.0]
            return
        self._y0 = float(c[:, 1].min())
        self._h = max(2.0 * float(np.median(self.sizes)), 1e-300)
        band = np.floor((c[:, 1] - self._y0) / self._h).astype(np.int64)
        order = np.lexsort((c[:, 0], band))
        count = np.bincount(band)
        self._ptr = [0] + np.cumsum(count).tolist()
        self._bx, self._by, self._bs = (array("d", a) for a in (c[order, 0], c[order, 1], self.sizes[order]))
        top = np.zeros(len(count))
        np.maximum.at(top, band, self.sizes)
        self._band_reach = top.tolist()

    def _bands_between(self, lo: float, hi: float) -> range:
        """The bands that heights ``lo <= hi`` span: ``floor((y - y0) / h)``, the centres' formula,
        clamped to the bands (monotone in ``y``, so every centre between them is in one)."""
        top, b0, b1 = len(self._ptr) - 2, math.floor((lo - self._y0) / self._h), math.floor((hi - self._y0) / self._h)
        return range(0 if b0 < 0 else (top if b0 > top else b0), (0 if b1 < 0 else (top if b1 > top else b1)) + 1)

    def in_box(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Local faces whose centre lies in the closed box ``[lo, hi]``, in order of v (then of id):
        the order :func:`points_in_loop` sorts its points into."""
        a, b = np.searchsorted(self._ys_v, lo[1], side="left"), np.searchsorted(self._ys_v, hi[1], side="right")
        cand = self._by_y[a:b]
        x = self.rem.uv_centres[cand, 0]
        return cand[(x >= lo[0]) & (x <= hi[0])]

    def centre_in_triangle(self, tri: list) -> bool:
        """Whether some face centre is inside the triangle ``tri`` (three ``(u, v)`` pairs) by the
        rule of :func:`~teemesh.geometry.selection.points_in_loop` (the same binary64 operations, on
        Python floats: the few centres in the triangle's box are cheaper tested one by one)."""
        (x0, y0), (x1, y1), (x2, y2) = tri
        lo_x, hi_x, lo_y, hi_y = min(x0, x1, x2), max(x0, x1, x2), min(y0, y1, y2), max(y0, y1, y2)
        xs, ys, ptr = self._bx, self._by, self._ptr
        edges = []
        for (ax, ay), (bx, by) in (((x0, y0), (x1, y1)), ((x1, y1), (x2, y2)), ((x2, y2), (x0, y0))):
            if ay <= by:
                edges.append((ax, ay, bx - ax, by - ay, by))
            else:
                edges.append((bx, by, ax - bx, ay - by, ay))
        for b in self._bands_between(lo_y, hi_y):
            for k in range(bisect_left(xs, lo_x, ptr[b], ptr[b + 1]), bisect_right(xs, hi_x, ptr[b], ptr[b + 1])):
                y = ys[k]
                if not lo_y <= y <= hi_y:
                    continue
                x, odd = xs[k], False
                for lx, ly, dx, dy, hy in edges:
                    if ly <= y < hy and dx * (y - ly) - (x - lx) * dy > 0:
                        odd = not odd
                if odd:
                    return True
        return False

    def clears(self, a: list, b: list, floor: float) -> bool:
        """Whether the segment ``a b`` (two ``(u, v)`` pairs) keeps at least ``floor`` (in ``[0, 1]``)
        of each face's size from its centre: :meth:`segment_clearances` ``>= floor``. Only the
        centres of a band within ``floor`` times its largest size can be closer (the reach is
        widened by a relative ``1e-9`` for rounding); they are measured with the same binary64
        operations, in Python floats."""
        if floor <= 0.0:
            return True
        (ax, ay), (bx, by) = a, b
        x_lo, x_hi = (ax, bx) if ax <= bx else (bx, ax)
        y_lo, y_hi = (ay, by) if ay <= by else (by, ay)
        xs, ys, sizes, ptr, band_reach = self._bx, self._by, self._bs, self._ptr, self._band_reach
        reach = floor * self._reach * (1 + 1e-9)
        abx, aby = bx - ax, by - ay
        den = abx * abx + aby * aby
        den = den if den > 0 else 1.0
        for band in self._bands_between(y_lo - reach, y_hi + reach):
            r = floor * band_reach[band] * (1 + 1e-9)     # no centre of this band is farther off
            lo, hi = y_lo - r, y_hi + r
            for k in range(bisect_left(xs, x_lo - r, ptr[band], ptr[band + 1]),
                           bisect_right(xs, x_hi + r, ptr[band], ptr[band + 1])):
                y = ys[k]
                if not lo <= y <= hi:
                    continue
                x = xs[k]
                t = ((x - ax) * abx + (y - ay) * aby) / den
                t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                qx, qy = x - (ax + t * abx), y - (ay + t * aby)
                if sqrt(qx * qx + qy * qy) / sizes[k] < floor:
                    return False
        return True

    def loop_clears(self, pts: np.ndarray, floor: float) -> bool:
        """Whether the placed loop ``pts (L, 2)`` keeps ``floor`` (in ``[0, 1]``): :meth:`clearance`
        ``>= floor``, segment by segment (:meth:`clears`), stopping at the first that does not (a
        pair closer than ``floor`` times its face's size is within both tests' reach)."""
        P = pts.tolist()
        return all(self.clears(P[t - 1], P[t], floor) for t in range(len(P)))

    def clearance(self, pts: np.ndarray) -> float:
        """:func:`teemesh.geometry.selection.loop_clearance` of the placed loop ``pts (L, 2)``."""
        return loop_clearance(self.rem.uv_centres, self.sizes, pts, by_x=self._by_x)

    def segment_clearances(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """:func:`teemesh.geometry.selection.segment_clearances` of the segments ``A B`` (``(k, 2)``)."""
        return segment_clearances(self.rem.uv_centres, self.sizes, A, B, by_x=self._by_x)

    def local(self, faces: np.ndarray) -> np.ndarray:
        """Global face ids -> local rows; raises :class:`SelectionError` for faces outside the patch."""
        faces = np.asarray(faces, dtype=np.int64)
        rf = self.rem.faces
        loc = np.searchsorted(rf, faces)
        if (loc >= len(rf)).any() or not np.array_equal(rf[np.minimum(loc, len(rf) - 1)], faces):
            raise SelectionError("not_in_patch", "faces outside the remembered patch")
        return loc

    def components(self, local: np.ndarray) -> list[np.ndarray]:
        """Edge-connected components of the local faces ``local`` (each sorted); ``O(p log p)``."""
        local = np.sort(local)
        he = (4 * local[:, None] + np.arange(4)).ravel()
        tw = self.mesh.twin[he]
        nb = np.where(tw >= 0, tw // 4, -1)
        pos = np.minimum(np.searchsorted(local, nb), len(local) - 1)
        keep = (nb >= 0) & (local[pos] == nb)
        p = len(local)
        count, lab = graph_components(p, np.repeat(np.arange(p), 4)[keep], pos[keep])   # numbered by lowest face
        order = np.argsort(lab, kind="stable")
        return np.split(local[order], np.cumsum(np.bincount(lab, minlength=count))[:-1])


def _boundary(pi: PatchIndex, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Counter-clockwise boundary of a disk of local faces: (u, v) ``(L, 2)`` and the pull targets ``(L, 2)``."""
    rem = pi.rem
    try:
        _, bnd = patch_boundary(pi.mesh, local)
    except NotDiskError as e:
        raise SelectionError("not_disk", f"the faces are not a disk: {e.detail}") from None
    verts = pi.mesh.tail(bnd)
    loop = rem.uv[verts]
    Q = np.concatenate((loop[1:], loop[:1]))
    if np.sum(loop[:, 0] * Q[:, 1] - Q[:, 0] * loop[:, 1]) < 0:
        verts = np.concatenate((verts[:1], verts[:0:-1]))
        loop = rem.uv[verts]
    # each vertex's mean of its selected faces' centres, summed corner by corner in order (as np.add.at)
    corner = rem.F[local].ravel()
    uniq = unique_ints(corner)
    inv = np.searchsorted(uniq, corner)
    n = len(uniq)
    acc = np.stack([np.bincount(inv, weights=np.repeat(rem.uv_centres[local, k], 4), minlength=n) for k in (0, 1)],
                   axis=1)
    at = np.searchsorted(uniq, verts)
    return loop, acc[at] / np.bincount(inv, minlength=n)[at, None]


def _selects(pi: PatchIndex, pts: np.ndarray, need: np.ndarray, allowed: np.ndarray) -> np.ndarray | None:
    """Local faces whose centre is inside the placed loop ``pts`` (sorted) if they include every
    ``need`` face (sorted local ids) and only ``allowed`` faces (a boolean mask), else ``None``."""
    c = pi.rem.uv_centres
    box = pi.in_box(pts.min(axis=0), pts.max(axis=0))            # (in points_in_loop's order)
    got = np.sort(box[points_in_loop(c[box], pts, np.arange(len(box)))])
    if len(got) < len(need) or not allowed[got].all() or not np.isin(need, got, assume_unique=True).all():
        return None
    return got


def _simple(ids: tuple) -> bool:
    """Whether the id loop ``ids`` passes :func:`check_loop` (distinct ids are distinct points, so a
    repeated id, other than a last one equal to the first, fails without building the message)."""
    if len(set(ids)) != len(ids) and not (ids[-1] == ids[0] and len(set(ids[:-1])) == len(ids) - 1):
        return False
    try:
        check_loop(ids_to_points(ids))
    except SelectionError:
        return False
    return True


#: How far a frame loop is grown beyond the target, tried in order.
_GROW = (0.05, 0.08, 0.12, 0.18, 0.27, 0.4)


def _frame(c: np.ndarray, r: float, m: np.ndarray, rho: float):
    """Ids of a square frame loop in the window ``(c, r)`` whose own window holds the disk ``(m, rho)``
    within :data:`_FILL`, and that window; ``None`` when none is found."""
    mL, rhoL = (m - c) / r, rho / r
    ang = np.pi / 4 + np.pi / 2 * np.arange(4)
    square = circle_points(ang)
    snapped = quantize_loops(np.stack([mL + (rhoL / _FILL * 1.05 + grow) * square for grow in _GROW]))
    for ids in snapped:
        if len(ids) < 3:
            continue
        c2, r2 = window(c + r * ids_to_points(ids))
        if norm(m - c2) + rho <= _FILL * r2 and _simple(tuple(ids.tolist())):
            return tuple(int(i) for i in ids), c2, r2
    return None


def _placer(prefix: list):
    """``ids -> zoom_points(prefix + [ids])``, the prefix's window computed once."""
    if not prefix:
        return ids_to_points
    c, r = window(zoom_points(prefix))
    return lambda ids: c + r * ids_to_points(ids)


def _try(pi: PatchIndex, pts: np.ndarray, ids: tuple, need: np.ndarray, allowed: np.ndarray):
    """The faces a selection whose last loop ``ids`` lies at ``pts (L, 2)`` picks, if it is valid
    and fits ``need``/``allowed``."""
    if len(ids) < 3:
        return None
    got = _selects(pi, pts, need, allowed)          # the cheaper test first
    if got is None or not _simple(ids):
        return None
    try:
        return patch_boundary(pi.mesh, got)[0]          # select_faces' disk rule on the cached patch
    except NotDiskError:
        return None


def _thin(pi: PatchIndex, prefix: list, ids: tuple, got: np.ndarray, need: np.ndarray, allowed: np.ndarray,
          floor: float = 0.0):
    """Fewer ids for the same job: drop every other id while the loop still works, then single ids
    (first to last, one pass) whose corner triangle holds no face centre, each time keeping a
    clearance of at least ``floor``; returns ``(loops, faces)``.

    Dropping id ``t`` changes the even-odd count of exactly the points inside the corner triangle
    ``(t - 1, t, t + 1)`` (the edge test of :func:`~teemesh.geometry.selection.points_in_loop` does
    not depend on an edge's direction), so with no centre there the selection is the same faces,
    bit for bit. The other points keep their placed coordinates and every segment of the loop
    keeps ``floor`` (the loop's clearance is the least of its segments'), so only the new segment
    is measured."""
    place = _placer(prefix)
    while len(ids) > 3:
        if len(ids[::2]) < 3:
            break
        pts = place(ids[::2])
        if not pi.loop_clears(pts, floor):            # (the cheaper test first)
            break
        half = _try(pi, pts, ids[::2], need, allowed)
        if half is None:
            break
        ids, got = ids[::2], half
    flat = place(ids).tolist()
    P = ids_to_points(ids).tolist()
    t = 0
    while t < len(ids) and len(ids) > 3:
        L = len(ids)
        a, b = flat[t - 1], flat[(t + 1) % L]
        if (pi.centre_in_triangle([a, flat[t], b]) or not pi.clears(a, b, floor)
                or not removal_keeps_simple(P, t)):
            t += 1
            continue
        ids = ids[:t] + ids[t + 1:]
        del flat[t], P[t]
    return tuple(prefix) + (ids,), got


def _encode_one(pi: PatchIndex, local: np.ndarray, allowed: np.ndarray):
    """Loops of one selection that picks ``S`` with ``local`` within ``S`` within ``allowed``; ``None`` if none."""
    loop, pull = _boundary(pi, local)
    return _zoom_encode(pi, loop, pull, np.sort(local), allowed)


def _encode_centre(pi: PatchIndex, face: int, allowed: np.ndarray):
    """One face by a small square around its centre, well inside the gap to the nearest other centre
    (the rule selects by centres, so a face that is a long sliver in (u, v) is still reachable)."""
    c = pi.rem.uv_centres
    d = np.linalg.norm(c - c[face], axis=1)
    d[face] = np.inf
    rho = 0.3 * float(d.min()) if len(c) > 1 else 0.5
    square = c[face] + rho * np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    return _zoom_encode(pi, square, np.repeat(c[face][None], 4, axis=0), np.array([face]), allowed)


def _zoom_encode(pi: PatchIndex, loop: np.ndarray, pull: np.ndarray, need: np.ndarray, allowed: np.ndarray):
    """:func:`_encode_one` for a target loop ``loop (L, 2)`` in (u, v), with pull targets ``pull``."""
    m = (loop.min(axis=0) + loop.max(axis=0)) / 2.0
    rho = float(np.linalg.norm(loop - m, axis=1).max())
    prefix: list[tuple[int, ...]] = []
    c, r = np.zeros(2), 1.0
    best = None                                      # (clearance, frames, ids, faces) of the best exact loop
    for _ in range(MAX_ZOOM + 1):
        place = _placer(prefix)
        for snapped in quantize_loops(np.stack([((1 - t) * loop + t * pull - c) / r for t in SHRINK])):
            ids = tuple(snapped.tolist())
            if len(ids) < 3:
                continue
            pts = place(ids)
            # a loop replaces the best one only with a larger clearance: once there is a best
            # loop, that (cheaper) test comes first
            if best is not None and (best[0] >= 1.0 or not pi.loop_clears(pts, float(np.nextafter(best[0], 2.0)))):
                continue
            got = _try(pi, pts, ids, need, allowed)
            if got is not None:
                best = (pi.clearance(pts), list(prefix), ids, got)
        if best is not None and best[0] >= CLEARANCE:
            break
        fr = _frame(c, r, m, rho)
        if fr is None or fr[2] > 0.7 * r:            # the target fills its window: zooming cannot help
            break
        prefix.append(fr[0])
        c, r = fr[1], fr[2]
    if best is None:
        return None
    x, prefix, ids, got = best
    return _thin(pi, prefix, ids, got, need, allowed, floor=min(CLEARANCE, x))


def encode_faces(pi: PatchIndex, faces: np.ndarray) -> list[tuple[tuple[tuple[int, ...], ...], np.ndarray]]:
    """Selections on one remembered patch whose union is exactly ``faces``.

    Parameters
    ----------
    pi : PatchIndex
        The remembered patch.
    faces : (q,) int64
        Global face ids, sorted, all in the patch.

    Returns
    -------
    list of (loops, selected)
        ``loops``: the id loops of one ``gp`` selection (frames first);
        ``selected``: the global faces it picks, sorted. The first entry's
        selection covers the first piece tried (the whole set when one
        selection suffices).

    Raises
    ------
    SelectionError
        When a single face cannot be selected (the map folds there).
    """
    local = pi.local(faces)
    allowed = np.zeros(len(pi.rem.F), dtype=bool)
    allowed[local] = True
    covered = np.zeros_like(allowed)
    out = []
    todo = [np.sort(local)]
    while todo:
        piece = todo.pop(0)
        if covered[piece].all():
            continue
        res = None
        try:
            res = _encode_one(pi, piece, allowed)
        except SelectionError:
            if len(piece) == 1:
                raise
        if res is None and len(piece) == 1:
            res = _encode_centre(pi, int(piece[0]), allowed)
        if res is not None:
            loops, got = res
            covered[got] = True
            out.append((loops, pi.rem.faces[got]))
            continue
        if len(piece) == 1:
            raise SelectionError("not_recoverable", f"face {int(pi.rem.faces[piece[0]])} cannot be selected "
                                 f"even with {MAX_ZOOM} zoom loops", where={"faces": [int(pi.rem.faces[piece[0]])]})
        cen = pi.rem.uv_centres[piece]
        axis = int(np.argmax(np.ptp(cen, axis=0)))
        order = np.argsort(cen[:, axis], kind="stable")
        half = len(piece) // 2
        parts = []
        for part in (piece[order[:half]], piece[order[half:]]):
            parts.extend(pi.components(part))
        todo = parts + todo
    return out

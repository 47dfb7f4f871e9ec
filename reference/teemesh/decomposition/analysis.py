"""Pass 1 of decomposition: leaf loops and collapses down to the pillow.

A *leaf* is a face loop and a side of it such that every loop through a face
of that side also passes through the loop's own faces (the side holds no
complete other loop). :func:`search` repeatedly collapses the leaf with the
smallest base-patch size (``order="area"``: the 3D area of the side's faces,
the paper's rule; ``order="faces"``: their number, so that the order, like the
loop ids, depends on the connectivity alone; ties: fewer faces, lower loop
id, side ``a`` before ``b``), backtracking depth-first from dead ends. A
*root face* (``keep``) is never collapsed: every loop through it is passed
over, so the pillow reached holds it, as the paper's user-marked first face
loop fixes where a feature starts.

For an FEQ input the bookkeeping is incremental (:class:`LoopBook`): the
face loops of a collapsed mesh are the loops of the mesh before minus the
collapsed one (a pass ``2f + d`` keeps its loop), every loop keeps the side
of each surviving face, and loops that did not cross keep not crossing. So
the side labels and the loop-vs-loop relation are computed once, and after
a collapse only counters of the collapsed loop's faces and of its relation
row change; the one FEQ condition a collapse can break (a loop becoming
self-adjacent) is checked on the pass labels of the result. Loop ids are
those of the input mesh. Otherwise (``strict=False``, a non-FEQ input of a
partial decomposition) every step re-enumerates the loops
(:func:`leaf_loops`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import CollapseError, InvalidMeshError, NotDiskError
from ..mesh.extrude import collapse, patch_boundary
from ..mesh.halfedge import QuadMesh, prev_he
from ..mesh.loops import FaceLoop, FaceLoops, face_loops, loop_sides
from ..progress import progress

__all__ = ["ORDERS", "Leaf", "Collapse", "LoopBook", "leaf_loops", "search", "is_pillow", "quad_areas"]

#: Collapse orders of :func:`search`: the base-patch size leaves are sorted by.
ORDERS = ("area", "faces")


def quad_areas(mesh: QuadMesh) -> np.ndarray:
    Q = mesh.V[mesh.F]
    return 0.5 * np.linalg.norm(np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1]), axis=1)


def _check_order(order: str) -> None:
    if order not in ORDERS:
        raise ValueError(f"order must be one of {ORDERS}, got {order!r}")


@dataclass(frozen=True)
class Leaf:
    """A leaf candidate: ``loop`` with its leaf side (``side`` in ``{"a", "b"}``, faces ``faces``).

    ``area`` is the side's 3D area; ``size`` what leaves are sorted by (the
    area, or the face count: :data:`ORDERS`)."""

    area: float
    loop: FaceLoop
    side: str
    faces: np.ndarray
    size: float

    @property
    def key(self):
        return (self.size, len(self.faces), self.loop.id, self.side)


def leaf_loops(mesh: QuadMesh, order: str = "area") -> list[Leaf]:
    """Every (loop, side) whose side contains no complete other loop, sorted by
    (base size, face count, loop id, side); the size is the area or the face
    count (``order``, :data:`ORDERS`). Self-intersecting and non-separating
    loops are skipped."""
    _check_order(order)
    loops = face_loops(mesh)
    fl = loops.face_loops
    area = quad_areas(mesh)
    out = []
    for k in range(len(loops)):
        lp = loops.loop(k)
        if lp.self_intersecting:
            continue
        try:
            sides = loop_sides(mesh, lp)
        except InvalidMeshError:
            continue
        crossing = np.unique(fl[lp.faces])
        for name, S in zip("ab", sides):
            if len(S) == 0:
                continue
            if np.isin(np.unique(fl[S]), crossing).all():
                a = float(area[S].sum())
                out.append(Leaf(a, lp, name, S, a if order == "area" else float(len(S))))
    out.sort(key=lambda c: c.key)
    return out


@dataclass(frozen=True)
class Collapse:
    """One collapse of pass 1 (in collapse order).

    ``before`` is the mesh with the loop; ``loop`` / ``cap_side`` / ``cap_faces``
    are in ``before``'s numbering; ``vertex_map`` / ``face_map`` map ``before``
    to ``after``; ``base_faces`` is the base patch in ``after``.
    """

    before: QuadMesh
    after: QuadMesh
    loop: FaceLoop
    cap_side: str
    cap_faces: np.ndarray
    vertex_map: np.ndarray
    face_map: np.ndarray
    base_faces: np.ndarray
    area: float

    @property
    def kept_rail(self) -> np.ndarray:
        return self.loop.rail_a if self.cap_side == "b" else self.loop.rail_b

    @property
    def gone_rail(self) -> np.ndarray:
        return self.loop.rail_b if self.cap_side == "b" else self.loop.rail_a


def _try_collapse(mesh: QuadMesh, leaf, why: list[str]):
    """Collapse ``leaf`` keeping the side opposite its base patch: ``(CollapseResult, base faces, tag)``,
    or ``None`` with the reason appended to ``why`` when the result is not manifold or the base no disk."""
    keep = "a" if leaf.side == "b" else "b"
    tag = f"loop {leaf.loop.id} (faces {leaf.loop.faces.tolist()}), side {leaf.side}"
    try:
        col = collapse(mesh, leaf.loop, keep=keep)
        base = col.face_map[leaf.faces]
        patch_boundary(col.mesh, base)
    except (CollapseError, NotDiskError, InvalidMeshError) as e:
        why.append(f"{tag}: {getattr(e, 'message', e)}")
        return None
    return col, base, tag


def _untried(leaf: Leaf, root: int | None, why: list[str]) -> bool:
    """Whether ``leaf``'s loop passes through the root face (never collapsed; described in ``why``)."""
    if root is not None and root in leaf.loop.faces:
        why.append(f"loop {leaf.loop.id}: it passes through the root face")
        return True
    return False


def _valid_collapses(mesh: QuadMesh, why: list[str], order: str = "area", root: int | None = None):
    """Collapses of the leaves of :func:`leaf_loops`, in its order, that leave a manifold mesh and a
    disk base patch (the non-FEQ search), keeping the face ``root``; rejected leaves are described
    in ``why``."""
    for leaf in leaf_loops(mesh, order):
        if _untried(leaf, root, why):
            continue
        tried = _try_collapse(mesh, leaf, why)
        if tried is None:
            continue
        col, base, _ = tried
        yield Collapse(mesh, col.mesh, leaf.loop, leaf.side, leaf.faces, col.vertex_map, col.face_map,
                       np.sort(base), leaf.area)


def is_pillow(mesh: QuadMesh) -> bool:
    """The 2-face, 4-vertex seed mesh."""
    return mesh.n_faces == 2 and mesh.n_vertices == 4


class LoopBook:
    """What collapses do not change, computed once on the input mesh (FEQ, every loop separating).

    Attributes
    ----------
    pass_loop : (2 m0,) int64
        Loop of each input pass ``2f + d``.
    labels : (L, m0) int8
        Side of each input face for each loop: 0 its ``rail_a`` side (as
        :meth:`FaceLoops.loop` traces it on the input), 1 the ``rail_b`` side,
        2 on the loop.
    rel : (L, L) int8
        ``rel[k, j]``: the side of loop ``k`` that loop ``j`` lies on, 2 when they
        cross (or ``j == k``).
    """

    def __init__(self, mesh: QuadMesh, loops: FaceLoops):
        m, L = mesh.n_faces, len(loops)
        self.pass_loop = np.asarray(loops.pass_loop, dtype=np.int64)
        self.labels = np.full((L, m), 2, dtype=np.int8)
        for k in progress(range(L), desc="loop sides", total=L):
            a, b = loop_sides(mesh, loops.loop(k))
            self.labels[k, a] = 0
            self.labels[k, b] = 1
        fl = self.pass_loop.reshape(-1, 2)
        cross = np.eye(L, dtype=bool)
        cross[fl[:, 0], fl[:, 1]] = True
        cross[fl[:, 1], fl[:, 0]] = True
        rep = np.full(L, m, dtype=np.int64)
        np.minimum.at(rep, fl[:, 0], np.arange(m))
        np.minimum.at(rep, fl[:, 1], np.arange(m))
        self.rel = np.where(cross, 2, self.labels[:, rep]).astype(np.int8)


@dataclass(frozen=True)
class _State:
    """A mesh of the incremental search: ``orig`` (m,) input face of each face; ``alive`` (L,) loops
    left; ``count`` (L, 2) live loops on each side of each loop; ``nface`` (L, 2) faces on each side."""

    mesh: QuadMesh
    orig: np.ndarray
    alive: np.ndarray
    count: np.ndarray
    nface: np.ndarray

    def loops(self, book: LoopBook) -> FaceLoops:
        pl = book.pass_loop[(2 * self.orig[:, None] + np.arange(2)).ravel()]
        return FaceLoops(self.mesh, pl, np.bincount(pl, minlength=len(self.alive)).astype(np.int64))


def _start(mesh: QuadMesh, book: LoopBook) -> _State:
    L = len(book.rel)
    count = np.stack([(book.rel == s).sum(axis=1) for s in (0, 1)], axis=1)
    nface = np.stack([(book.labels == s).sum(axis=1) for s in (0, 1)], axis=1)
    return _State(mesh, np.arange(mesh.n_faces), np.ones(L, dtype=bool), count, nface)


def _leaves(state: _State, book: LoopBook, order: str = "area") -> tuple[list[Leaf], FaceLoops]:
    """The leaves of ``state``, sorted as :func:`leaf_loops` sorts them (loop ids of the input)."""
    loops = state.loops(book)
    area = quad_areas(state.mesh)
    mesh, out = state.mesh, []
    for k in np.flatnonzero(state.alive & ((state.count == 0) & (state.nface > 0)).any(axis=1)).tolist():
        lp = loops.loop(k)
        lab = book.labels[k, state.orig]
        s_a = int(lab[mesh.twin[prev_he(lp.halfedges[0])] // 4])
        for s in (0, 1):
            if state.count[k, s] == 0 and state.nface[k, s] > 0:
                S = np.flatnonzero(lab == s)
                a = float(area[S].sum())
                out.append(Leaf(a, lp, "a" if s == s_a else "b", S, a if order == "area" else float(len(S))))
    out.sort(key=lambda c: c.key)
    return out, loops


def _after(state: _State, book: LoopBook, col) -> _State:
    """The state after collapsing loop ``col.loop`` (``col`` a :class:`CollapseResult`)."""
    k = col.loop_id
    dead = state.orig[col.dead_faces]
    lab = book.labels[:, dead]
    nface = state.nface - np.stack([(lab == s).sum(axis=1) for s in (0, 1)], axis=1)
    count = state.count - np.stack([book.rel[:, k] == s for s in (0, 1)], axis=1)
    alive = state.alive.copy()
    alive[k] = False
    return _State(col.mesh, state.orig[col.face_map >= 0], alive, count, nface)


@dataclass(frozen=True)
class _Collapsed:
    mesh: QuadMesh
    face_map: np.ndarray
    dead_faces: np.ndarray
    loop_id: int


def _incremental_collapses(state: _State, book: LoopBook, why: list[str], order: str, root: int | None = None):
    """As :func:`_valid_collapses`, on the incremental state, also rejecting a collapse that leaves a
    self-adjacent loop (the result stays FEQ); yields ``(Collapse, next state)``."""
    mesh = state.mesh
    leaves, _ = _leaves(state, book, order)
    for leaf in leaves:
        if _untried(leaf, root, why):
            continue
        tried = _try_collapse(mesh, leaf, why)
        if tried is None:
            continue
        col, base, tag = tried
        nxt = _after(state, book, _Collapsed(col.mesh, col.face_map, leaf.loop.faces, leaf.loop.id))
        if not is_pillow(col.mesh):
            sa = nxt.loops(book).self_adjacent()
            if len(sa):
                f0, f1 = (int(x) // 4 for x in sa[0])
                why.append(f"{tag}: the collapsed mesh would not be FEQ (faces {f0} and {f1} of one face "
                           f"loop would share an edge that is not one of its sleepers)")
                continue
        yield (Collapse(mesh, col.mesh, leaf.loop, leaf.side, leaf.faces, col.vertex_map, col.face_map,
                        np.sort(base), leaf.area), nxt)


def search(mesh: QuadMesh, max_backtracks: int, strict: bool = True, order: str = "area", keep: int | None = None):
    """Depth-first search for a collapse sequence down to the pillow.

    Leaves are tried smallest base first (``order``: by area or by face count,
    :data:`ORDERS`); a dead end (no valid collapse before the pillow)
    backtracks. ``strict`` (an FEQ input): incremental bookkeeping, and every
    intermediate mesh stays FEQ. ``keep``: a face of ``mesh`` that no collapse
    may remove (the root face); the pillow then holds it.

    Returns
    -------
    collapses : list of Collapse
        The sequence found, or on failure the deepest one.
    stuck : None or (message, reasons, mesh)
        Why no sequence was found.
    """
    _check_order(order)
    incremental = strict and not is_pillow(mesh)
    if incremental:
        book = LoopBook(mesh, face_loops(mesh))

        def moves(st, root, why):
            return _incremental_collapses(st, book, why, order, root)
        state = _start(mesh, book)
    else:
        def moves(st, root, why):
            return ((c, c.after) for c in _valid_collapses(st, why, order, root))
        state = mesh
    mesh_of = (lambda st: st.mesh) if incremental else (lambda st: st)

    def kept(st, root, why):
        """The moves from ``st`` that keep the root face, with its id after each."""
        for col, nxt in moves(st, root, why):
            yield col, nxt, None if root is None else int(col.face_map[root])

    root = None if keep is None else int(keep)
    path: list = []
    why: list[str] = []
    gen = kept(state, root, why)
    best: tuple[list, list[str], QuadMesh] = ([], why, mesh)
    backtracks = 0
    bar = progress(total=None, desc="collapses")
    while not is_pillow(mesh_of(state)):
        step = next(gen, None)
        if step is None:
            if len(path) > len(best[0]) or not best[0]:
                best = ([c for c, _, _, _, _ in path], list(why), mesh_of(state))
            if not path or backtracks >= max_backtracks:
                bar.close()
                cols, w, stuck = best
                msg = (f"no leaf loop can be collapsed in the mesh with {stuck.n_faces} faces after "
                       f"{len(cols)} collapses")
                msg += ("; tried: " + "; ".join(w[:5]) + (" ..." if len(w) > 5 else "")) if w else " (no leaf loop)"
                if path:
                    msg += f" (gave up after {backtracks} backtracks)"
                return cols, (msg, w, stuck)
            backtracks += 1
            _, gen, why, state, root = path.pop()
            bar.update(-1)
            continue
        col, nxt, after = step
        path.append((col, gen, why, state, root))
        bar.update(1)
        state, root = nxt, after
        why = []
        gen = kept(state, root, why)
    bar.close()
    return [c for c, _, _, _, _ in path], None

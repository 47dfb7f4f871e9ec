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

from dataclasses import dataclass, field, replace

import numpy as np

from ..arrays import unique_ints
from ..errors import CollapseError, InvalidMeshError, NotDiskError
from ..mesh.extrude import collapse, collapse_face_map, collapse_maps, patch_boundary
from ..mesh.halfedge import QuadMesh, prev_he
from ..mesh.loops import FaceLoop, FaceLoops, face_loops, loop_sides
from ..progress import progress
from ..vectors import cross3
from .chain import Chain, ChainStep, Undo, mesh_chain, uncollapse, undo_of

__all__ = ["ORDERS", "LIVE_LEVELS", "Leaf", "kept_side", "Collapse", "Stage", "LoopBook", "side_labels", "leaf_loops",
           "search", "is_pillow", "quad_areas"]

#: Collapse orders of :func:`search`: the base-patch size leaves are sorted by.
ORDERS = ("area", "faces")
#: The search keeps the leaves still to try of its last ``LIVE_LEVELS`` levels; a backtrack further up
#: searches a level's mesh again from the leaf after the one it took.
LIVE_LEVELS = 4


def quad_areas(mesh: QuadMesh, faces: np.ndarray | None = None) -> np.ndarray:
    """Areas ``(m,) float64`` of the quads (of ``faces`` only, when given: the same bits) from their
    diagonals."""
    Q = mesh.V[mesh.F if faces is None else mesh.F[faces]]
    return 0.5 * np.linalg.norm(cross3(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1]), axis=1)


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
        crossing = unique_ints(fl[lp.faces])
        for name, S in zip("ab", sides):
            if len(S) == 0:
                continue
            if np.isin(unique_ints(fl[S]), crossing).all():
                a = float(area[S].sum())
                out.append(Leaf(a, lp, name, S, a if order == "area" else float(len(S))))
    out.sort(key=lambda c: c.key)
    return out


def kept_side(cap_side: str) -> str:
    """The rail (``"a"`` or ``"b"``) that collapsing a loop with its cap on ``cap_side`` keeps: the
    base patch's."""
    return "a" if cap_side == "b" else "b"


class _Rails:
    """The rails of a collapse with ``loop`` and ``cap_side`` (:class:`Stage`, :class:`Collapse`)."""

    @property
    def keep(self) -> str:
        """The rail :func:`~teemesh.mesh.extrude.collapse` keeps (the base patch's side)."""
        return kept_side(self.cap_side)

    @property
    def kept_rail(self) -> np.ndarray:
        return self.loop.rail_a if self.keep == "a" else self.loop.rail_b

    @property
    def gone_rail(self) -> np.ndarray:
        return self.loop.rail_b if self.keep == "a" else self.loop.rail_a


@dataclass(frozen=True)
class Stage(_Rails):
    """One collapse with its meshes and maps at hand (:meth:`Collapse.stage`): ``before`` is the mesh
    with the loop, ``after`` without; ``vertex_map`` / ``face_map`` map ``before`` to ``after``; the
    other fields as :class:`Collapse`'s."""

    before: QuadMesh
    after: QuadMesh
    loop: FaceLoop
    cap_side: str
    cap_faces: np.ndarray
    vertex_map: np.ndarray
    face_map: np.ndarray
    base_faces: np.ndarray
    area: float


@dataclass(frozen=True)
class Collapse(_Rails):
    """One collapse of pass 1 (in collapse order), collapse ``level`` of ``chain``.

    ``loop`` / ``cap_side`` / ``cap_faces`` are in the numbering of the mesh with the loop
    (``before``, :attr:`Chain.mesh` of ``level``); ``base_faces`` is the base patch in the mesh
    after (``level + 1``). The meshes and the maps (``vertex_map`` / ``face_map``: ``before`` to
    ``after``) are not stored: each is recomputed when read (:meth:`stage` reads them once).
    """

    chain: Chain = field(repr=False)
    level: int
    loop: FaceLoop
    cap_side: str
    cap_faces: np.ndarray
    base_faces: np.ndarray
    area: float
    sizes: tuple = field(repr=False)               # (vertices, faces) of ``before``

    @property
    def before(self) -> QuadMesh:
        return self.chain.mesh(self.level)

    @property
    def after(self) -> QuadMesh:
        return self.chain.mesh(self.level + 1)

    def maps(self) -> tuple[np.ndarray, np.ndarray]:
        """``(vertex_map, face_map)``."""
        return collapse_maps(*self.sizes, self.loop, self.keep)

    @property
    def vertex_map(self) -> np.ndarray:
        return self.maps()[0]

    @property
    def face_map(self) -> np.ndarray:
        return collapse_face_map(self.sizes[1], self.loop)

    def stage(self) -> Stage:
        """This collapse with its meshes and maps read once."""
        vmap, fmap = self.maps()
        return Stage(self.before, self.after, self.loop, self.cap_side, self.cap_faces, vmap, fmap,
                     self.base_faces, self.area)


def _try_collapse(mesh: QuadMesh, leaf, why: list[str]):
    """Collapse ``leaf`` keeping the side opposite its base patch: ``(CollapseResult, base faces, tag)``,
    or ``None`` with the reason appended to ``why`` when the result is not manifold or the base no disk."""
    keep = kept_side(leaf.side)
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


def _valid_collapses(mesh: QuadMesh, why: list[str], order: str = "area", root: int | None = None, start: int = 0):
    """Collapses of the leaves of :func:`leaf_loops`, in its order from leaf ``start`` on, that leave
    a manifold mesh and a disk base patch (the non-FEQ search), keeping the face ``root``; rejected
    leaves are described in ``why``. Yields ``(leaf index, leaf, CollapseResult, sorted base faces,
    next state)`` (the state: the collapsed mesh)."""
    for i, leaf in enumerate(leaf_loops(mesh, order)):
        if i < start or _untried(leaf, root, why):
            continue
        tried = _try_collapse(mesh, leaf, why)
        if tried is None:
            continue
        col, base, _ = tried
        yield i, leaf, col, np.sort(base), col.mesh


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
        self.labels = side_labels(mesh, loops)
        fl = self.pass_loop.reshape(-1, 2)
        cross = np.eye(L, dtype=bool)
        cross[fl[:, 0], fl[:, 1]] = True
        cross[fl[:, 1], fl[:, 0]] = True
        rep = np.full(L, m, dtype=np.int64)
        np.minimum.at(rep, fl[:, 0], np.arange(m))
        np.minimum.at(rep, fl[:, 1], np.arange(m))
        self.rel = np.where(cross, 2, self.labels[:, rep]).astype(np.int8)


def side_labels(mesh: QuadMesh, loops: FaceLoops) -> np.ndarray:
    """The side of every face for every loop (:attr:`LoopBook.labels`, ``(L, m) int8``): what
    :func:`~teemesh.mesh.loops.loop_sides` gives loop by loop, for all loops in one breadth-first
    walk over the faces (``O(L m)`` bytes written, instead of ``L`` searches of the whole mesh).

    Crossing an edge between two faces changes a face's side only for the loops through one of
    them: the child of a walk step is on the loops through it (label 2), and on the side of a loop
    through its parent alone that the crossed edge's rail gives (``rail_a``: 0, ``rail_b``: 1).
    For the other loops the child keeps its parent's label; before the walk first enters a loop
    that label is "the root's side" (3), fixed at the end by the rail through which the walk first
    entered the loop (its parent had not crossed it, so it lay on the root's side).

    Raises
    ------
    InvalidMeshError
        ``loop_not_separating`` when the labels are not consistent (a loop that does not split the
        mesh, or a mesh of several components).
    """
    m, L = mesh.n_faces, len(loops)
    pl = np.asarray(loops.pass_loop, dtype=np.int64)
    rail_a = np.empty(2 * m, dtype=np.int64)              # the rail_a halfedge of each pass
    for k in range(L):
        lp = loops.loop(k)
        f = np.asarray(lp.faces, dtype=np.int64)
        rail_a[2 * f + (pl[2 * f] != k)] = prev_he(np.asarray(lp.halfedges, dtype=np.int64))
    twin = mesh.twin
    labels = np.full((L, m), 2, dtype=np.int8)
    root_side = np.full(L, -1, dtype=np.int8)
    labels[:, 0] = 3
    labels[pl[:2], 0] = 2
    seen = np.zeros(m, dtype=bool)
    seen[0] = True
    frontier = np.zeros(1, dtype=np.int64)
    while len(frontier):
        he = (4 * frontier[:, None] + np.arange(4)).ravel()
        c = twin[he] // 4
        new = ~seen[c]
        c, first = np.unique(c[new], return_index=True)            # each new face once, one parent
        hp = he[new][first]
        p, hc = hp // 4, twin[hp]
        seen[c] = True
        labels[:, c] = labels[:, p]
        for d in (0, 1):                  # loops through the parent only: the side of the rail crossed
            k = pl[2 * p + d]
            off = (k != pl[2 * c]) & (k != pl[2 * c + 1])
            labels[k[off], c[off]] = np.where(hp[off] == rail_a[2 * p[off] + d], 0, 1)
        for d in (0, 1):                  # loops through the child: entered from the root's side?
            k = pl[2 * c + d]
            enter = labels[k, c] == 3
            side = np.where(hc[enter] == rail_a[2 * c[enter] + d], 0, 1).astype(np.int8)
            unset = root_side[k[enter]] < 0
            root_side[k[enter][unset]] = side[unset]
            if (root_side[k[enter]] != side).any():
                raise InvalidMeshError("loop_not_separating", "a loop does not split the mesh into two sides",
                                       where={"loop": int(k[enter][root_side[k[enter]] != side][0])})
            labels[k, c] = 2
        frontier = c
    for k in range(L):
        row = labels[k]
        row[row == 3] = root_side[k]
    # every rail neighbour on its side (a check: the walk above assumed separating loops)
    f2 = np.arange(2 * m) // 2
    rail_b = 4 * f2 + (rail_a - 4 * f2 + 2) % 4
    if (not seen.all() or (labels < 0).any()
            or (labels[pl, twin[rail_a] // 4] != 0).any() or (labels[pl, twin[rail_b] // 4] != 1).any()):
        raise InvalidMeshError("loop_not_separating", "a loop does not split the mesh into two sides",
                               where={})
    return labels


@dataclass(frozen=True)
class _State:
    """A mesh of the incremental search: ``orig`` (m,) input face of each face; ``alive`` (L,) loops
    left; ``count`` (L, 2) live loops on each side of each loop; ``nface`` (L, 2) faces on each side;
    ``area`` (m,) :func:`quad_areas` (a collapse changes only the faces on its removed rail)."""

    mesh: QuadMesh
    orig: np.ndarray
    alive: np.ndarray
    count: np.ndarray
    nface: np.ndarray
    area: np.ndarray

    def loops(self, book: LoopBook) -> FaceLoops:
        pl = book.pass_loop[(2 * self.orig[:, None] + np.arange(2)).ravel()]
        return FaceLoops(self.mesh, pl, np.bincount(pl, minlength=len(self.alive)).astype(np.int64))


def _start(mesh: QuadMesh, book: LoopBook) -> _State:
    L = len(book.rel)
    count = np.stack([(book.rel == s).sum(axis=1) for s in (0, 1)], axis=1)
    nface = np.stack([(book.labels == s).sum(axis=1) for s in (0, 1)], axis=1)
    return _State(mesh, np.arange(mesh.n_faces), np.ones(L, dtype=bool), count, nface, quad_areas(mesh))


def _leaves(state: _State, book: LoopBook, order: str = "area") -> tuple[list[Leaf], FaceLoops]:
    """The leaves of ``state``, sorted as :func:`leaf_loops` sorts them (loop ids of the input)."""
    loops = state.loops(book)
    area = state.area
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
    """The state after collapsing loop ``col.loop`` (``col`` a :class:`_Collapsed`)."""
    k = col.loop_id
    dead = state.orig[col.dead_faces]
    lab = book.labels[:, dead]
    nface = state.nface - np.stack([(lab == s).sum(axis=1) for s in (0, 1)], axis=1)
    count = state.count - np.stack([book.rel[:, k] == s for s in (0, 1)], axis=1)
    alive = state.alive.copy()
    alive[k] = False
    area = state.area[col.face_map >= 0]
    area[col.moved] = quad_areas(col.mesh, col.moved)
    return _State(col.mesh, state.orig[col.face_map >= 0], alive, count, nface, area)


def _before(state: _State, book: LoopBook, loop: FaceLoop, undo: Undo, dead: np.ndarray) -> _State:
    """The state :func:`_after` took to ``state`` by collapsing ``loop`` (``undo``:
    :func:`~teemesh.decomposition.chain.undo_of` of its mesh; ``dead``: the input faces of the loop)."""
    mesh = uncollapse(state.mesh, undo)
    orig = np.empty(mesh.n_faces, dtype=state.orig.dtype)
    kept = np.ones(mesh.n_faces, dtype=bool)
    kept[loop.faces] = False
    orig[kept], orig[loop.faces] = state.orig, dead
    lab = book.labels[:, dead]
    nface = state.nface + np.stack([(lab == s).sum(axis=1) for s in (0, 1)], axis=1)
    count = state.count + np.stack([book.rel[:, loop.id] == s for s in (0, 1)], axis=1)
    alive = state.alive.copy()
    alive[loop.id] = True
    area = np.empty(mesh.n_faces)
    area[kept] = state.area
    changed = np.concatenate((undo.faces, undo.touched))
    area[changed] = quad_areas(mesh, changed)
    return _State(mesh, orig, alive, count, nface, area)


@dataclass(frozen=True)
class _Collapsed:
    """A collapse for :func:`_after`: the mesh it gives, its face map, the loop's faces and id, and
    the faces (new ids) that had a vertex on the removed rail."""

    mesh: QuadMesh
    face_map: np.ndarray
    dead_faces: np.ndarray
    loop_id: int
    moved: np.ndarray


def _collapsed(before: QuadMesh, col, loop: FaceLoop, keep: str) -> _Collapsed:
    """:class:`_Collapsed` of the collapse ``col`` (a :class:`CollapseResult`) of ``loop`` in ``before``."""
    used = np.zeros(before.n_vertices, dtype=bool)
    used[loop.rail_b if keep == "a" else loop.rail_a] = True
    moved = col.face_map[np.flatnonzero(used[before.F].any(axis=1))]
    return _Collapsed(col.mesh, col.face_map, loop.faces, loop.id, moved[moved >= 0])


def _incremental_collapses(state: _State, book: LoopBook, why: list[str], order: str, root: int | None = None,
                           start: int = 0):
    """As :func:`_valid_collapses`, on the incremental state, also rejecting a collapse that leaves a
    self-adjacent loop (the result stays FEQ); the next state is a :class:`_State`."""
    mesh = state.mesh
    leaves, _ = _leaves(state, book, order)
    for i, leaf in enumerate(leaves):
        if i < start or _untried(leaf, root, why):
            continue
        tried = _try_collapse(mesh, leaf, why)
        if tried is None:
            continue
        col, base, tag = tried
        nxt = _after(state, book, _collapsed(mesh, col, leaf.loop, kept_side(leaf.side)))
        if not is_pillow(col.mesh):
            sa = nxt.loops(book).self_adjacent()
            if len(sa):
                f0, f1 = (int(x) // 4 for x in sa[0])
                why.append(f"{tag}: the collapsed mesh would not be FEQ (faces {f0} and {f1} of one face "
                           f"loop would share an edge that is not one of its sleepers)")
                continue
        yield i, leaf, col, np.sort(base), nxt


def search(mesh: QuadMesh, max_backtracks: int, strict: bool = True, order: str = "area", keep: int | None = None):
    """Depth-first search for a collapse sequence down to the pillow.

    Leaves are tried smallest base first (``order``: by area or by face count,
    :data:`ORDERS`); a dead end (no valid collapse before the pillow)
    backtracks. ``strict`` (an FEQ input): incremental bookkeeping, and every
    intermediate mesh stays FEQ. ``keep``: a face of ``mesh`` that no collapse
    may remove (the root face); the pillow then holds it.

    Memory: the intermediate meshes live in a :class:`Chain`, and only the last
    :data:`LIVE_LEVELS` levels keep their search (the leaves still to try); a
    backtrack further up takes that level's mesh from the chain and searches it
    again from the leaf after the one it took.

    Returns
    -------
    collapses : list of Collapse
        The sequence found, or on failure the deepest one.
    stuck : None or (message, reasons, mesh)
        Why no sequence was found.
    """
    _check_order(order)
    if strict and not is_pillow(mesh):
        book = LoopBook(mesh, face_loops(mesh))

        def moves(st, root, why, start):
            return _incremental_collapses(st, book, why, order, root, start)

        def advance(st, step):
            col = collapse(st.mesh, step.loop, keep=step.keep)
            return _after(st, book, _collapsed(st.mesh, col, step.loop, step.keep))

        def undo_step(st, step):
            return undo_of(st.mesh, *step), st.orig[step.loop.faces]

        def retreat(st, step, undo):
            return _before(st, book, step.loop, *undo)

        def new_chain():
            return Chain(_start(mesh, book), advance, retreat, undo_step, mesh_of)

        def mesh_of(st):
            return st.mesh

        def release(ch):
            return ch.as_meshes(mesh_of, lambda undo: undo[0])
    else:
        def moves(st, root, why, start):
            return _valid_collapses(st, why, order, root, start)

        def new_chain():
            return mesh_chain(mesh)

        def mesh_of(st):
            return st

        def release(ch):
            return ch
    chain = new_chain()

    def kept(st, root, why, start=0):
        """The moves from ``st`` that keep the root face, with its id after each."""
        for i, leaf, col, base, nxt in moves(st, root, why, start):
            yield i, leaf, base, nxt, None if root is None else int(col.face_map[root])

    def rebuilt(cols: list) -> list:
        """``cols`` on a chain of their own (the search's chain has moved on since)."""
        own = new_chain()
        for c in cols:
            own.extend(ChainStep(c.loop, c.keep))
        return released(cols, own)

    def released(cols: list, ch: Chain) -> list:
        """``cols`` on ``ch`` walked as meshes alone: the search's bookkeeping (the loop book's
        ``(L, m)`` labels and each held level's counts) is let go with the search."""
        meshes = release(ch)
        return [replace(c, chain=meshes) for c in cols]

    root = None if keep is None else int(keep)
    path: list = []                            # per level: [Collapse, its search or None, why, root, leaf index]
    why: list[str] = []
    state = chain.state(0)
    gen = kept(state, root, why)
    best: tuple[list, list[str], QuadMesh] = ([], why, mesh)
    backtracks = 0
    bar = progress(total=None, desc="collapses")
    while not is_pillow(mesh_of(state)):
        step = next(gen, None)
        if step is None:
            if len(path) > len(best[0]) or not best[0]:
                best = ([p[0] for p in path], list(why), mesh_of(state))
            if not path or backtracks >= max_backtracks:
                bar.close()
                cols, w, stuck = best
                msg = (f"no leaf loop can be collapsed in the mesh with {stuck.n_faces} faces after "
                       f"{len(cols)} collapses")
                msg += ("; tried: " + "; ".join(w[:5]) + (" ..." if len(w) > 5 else "")) if w else " (no leaf loop)"
                if path:
                    msg += f" (gave up after {backtracks} backtracks)"
                return rebuilt(cols), (msg, w, stuck)
            backtracks += 1
            col, gen, why, root, i = path.pop()
            chain.truncate(len(path))
            state = chain.state(len(path))
            if gen is None:                    # a frozen level: search it again after the leaf it took
                gen = kept(state, root, why, i + 1)
            bar.update(-1)
            continue
        i, leaf, base, nxt, after = step
        m = mesh_of(state)
        col = Collapse(chain, len(path), leaf.loop, leaf.side, leaf.faces, base, leaf.area,
                       (m.n_vertices, m.n_faces))
        path.append([col, gen, why, root, i])
        chain.push(ChainStep(leaf.loop, col.keep), nxt)
        if len(path) > LIVE_LEVELS:
            path[-LIVE_LEVELS - 1][1] = None    # freeze: its leaves and mesh are given up
        bar.update(1)
        state, root = nxt, after
        why = []
        gen = kept(state, root, why)
    bar.close()
    return released([p[0] for p in path], chain), None


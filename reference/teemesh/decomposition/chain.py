"""The levels of a collapse sequence in O(F) memory (decomposition, pass 1).

Level ``k`` is the input after ``k`` collapses. A :class:`Chain` holds a few
levels; every collapse keeps what undoes it (:class:`Undo`, ``O(loop)``), so any
other level is reached from a held one by collapsing forwards or
*uncollapsing* backwards (:func:`uncollapse`), with the same bits.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import NamedTuple

import numpy as np

from ..mesh.extrude import collapse
from ..mesh.halfedge import QuadMesh, next_he, prev_he
from ..mesh.loops import FaceLoop

__all__ = ["HELD", "HELD_FACES", "ChainStep", "Undo", "Chain", "undo_of", "uncollapse", "mesh_chain"]

#: Levels of a collapse sequence a :class:`Chain` holds besides the first and the last: the ones read
#: last, and more of those while they have at most :data:`HELD_FACES` faces in all (so a small mesh
#: is never uncollapsed).
HELD = 4
HELD_FACES = 10**5


class ChainStep(NamedTuple):
    """One collapse of a :class:`Chain`: ``loop`` collapsed keeping its rail ``keep`` (``"a"`` / ``"b"``)."""

    loop: FaceLoop
    keep: str


class Undo(NamedTuple):
    """What undoes a collapse (:func:`undo_of`): the mesh's sizes, the loop's faces and their
    rows, the removed rail's vertices and positions, the other faces on that rail and their rows,
    and for the twins the loop's halfedges (:attr:`FaceLoop.halfedges`) with the halfedges across
    their faces' ``rail_a`` and ``rail_b`` edges (``(L, 2)``; ``None`` when one of those is on the loop)."""

    n_vertices: int
    n_faces: int
    faces: np.ndarray
    rows: np.ndarray
    gone: np.ndarray
    positions: np.ndarray
    touched: np.ndarray
    touched_rows: np.ndarray
    halfedges: np.ndarray
    outer: np.ndarray | None


class Chain:
    """The states of a collapse sequence (level ``k``: the input after ``k`` collapses) in O(F)
    memory: held are level 0, the last level and the :data:`HELD` levels read last (more up to
    :data:`HELD_FACES` faces); any other level is walked to from the nearest held one, collapsing
    forwards or *uncollapsing* backwards (each collapse keeps what undoes it: its loop's faces and
    rows, the removed rail's vertices and positions, and the rows of the faces that used them).
    Both walks give the same bits as the search did (a mesh is built from the same arrays).
    Reading the levels in order, either way, costs one step per level.

    Parameters
    ----------
    start
        The state at level 0.
    advance : callable ``(state, step) -> state``
        The state after one collapse (``step``: a :class:`ChainStep`).
    retreat : callable ``(state, step, undo) -> state``
        The state before it, from ``undo = undo_of(state before, step)``.
    undo_of : callable ``(state, step) -> undo``
    mesh_of : callable ``state -> QuadMesh``
    """

    def __init__(self, start, advance, retreat, undo_of, mesh_of=lambda state: state):
        self._advance, self._retreat, self._undo_of, self._mesh_of = advance, retreat, undo_of, mesh_of
        self._steps: list = []                         # (ChainStep, undo) of collapse k: level k -> k + 1
        self._first, self._last = start, start
        self._held: OrderedDict = OrderedDict()
        self._faces = 0                                # faces of the held meshes

    def __len__(self) -> int:
        return len(self._steps)

    @property
    def held(self) -> tuple[int, ...]:
        """The levels held besides the first and the last, the one read longest ago first."""
        return tuple(self._held)

    @property
    def held_faces(self) -> int:
        """Faces of the meshes of :attr:`held`."""
        return self._faces

    def push(self, step, state) -> int:
        """Append a collapse of the last level and the state it leads to; returns its level."""
        prev = self._last
        self._steps.append((step, self._undo_of(prev, step)))
        self._last = state
        self._hold(len(self._steps) - 1, prev)
        return len(self._steps)

    def extend(self, step) -> int:
        """Append a collapse, its state computed from the last level's; returns its level."""
        return self.push(step, self._advance(self._last, step))

    def truncate(self, n: int) -> None:
        """Forget the collapses after level ``n``."""
        if n < len(self._steps):
            self._last = self.state(n)
            del self._steps[n:]
            for k in [k for k in self._held if k >= n]:
                self._faces -= self._mesh_of(self._held.pop(k)).n_faces

    def as_meshes(self, mesh_of, undo) -> "Chain":
        """The same levels as a :func:`mesh_chain` (the same steps and held levels, the same bits):
        ``mesh_of(state)`` is a state's mesh and ``undo(u)`` the :class:`Undo` within a step's undo,
        so that what else the states needed (a search's bookkeeping) is let go."""
        out = Chain(mesh_of(self._first), *_mesh_walk())
        out._steps = [(step, undo(u)) for step, u in self._steps]
        out._last = mesh_of(self._last)
        for k, st in self._held.items():
            out._held[k] = mesh_of(st)
            out._faces += out._held[k].n_faces
        return out

    def state(self, k: int):
        """The state at level ``k`` (``0 <= k <= len(self)``)."""
        n = len(self._steps)
        if not 0 <= k <= n:
            raise IndexError(f"level {k} of a chain of {n} collapses")
        known = {0: self._first, n: self._last, **self._held}
        c = min(known, key=lambda j: (abs(j - k), j))
        st = known[c]
        while c < k:
            st = self._advance(st, self._steps[c][0])
            c += 1
            self._hold(c, st)
        while c > k:
            c -= 1
            st = self._retreat(st, *self._steps[c])
            self._hold(c, st)
        return st

    def mesh(self, k: int) -> QuadMesh:
        """The mesh at level ``k``."""
        return self._mesh_of(self.state(k))

    def _hold(self, k: int, state) -> None:
        if k in (0, len(self._steps)):
            return
        if k in self._held:
            self._faces -= self._mesh_of(self._held[k]).n_faces
        self._held[k] = state
        self._held.move_to_end(k)
        self._faces += self._mesh_of(state).n_faces
        while len(self._held) > HELD and self._faces > HELD_FACES:
            self._faces -= self._mesh_of(self._held.popitem(last=False)[1]).n_faces


def undo_of(mesh: QuadMesh, loop: FaceLoop, keep: str) -> Undo:
    """What undoes :func:`~teemesh.mesh.extrude.collapse` of ``loop`` in ``mesh`` (``O(loop)``: the
    faces around the rail)."""
    gone = np.asarray(loop.rail_b if keep == "a" else loop.rail_a, dtype=np.int64)
    faces = np.asarray(loop.faces, dtype=np.int64)
    used = np.zeros(mesh.n_vertices, dtype=bool)
    used[gone] = True
    touched = np.flatnonzero(used[mesh.F].any(axis=1))
    touched = touched[~np.isin(touched, faces)]
    h = np.asarray(loop.halfedges, dtype=np.int64)
    outer = np.stack([mesh.twin[prev_he(h)], mesh.twin[next_he(h)]], axis=1)
    on_loop = np.isin(outer // 4, faces).any()
    return Undo(mesh.n_vertices, mesh.n_faces, faces, mesh.F[faces], gone, mesh.V[gone], touched, mesh.F[touched],
                h, None if on_loop else outer)


def uncollapse(after: QuadMesh, undo: Undo) -> QuadMesh:
    """The mesh :func:`undo_of` was taken from, from the mesh its collapse gave (the same arrays).
    Its twins are the collapsed mesh's, renumbered, with the loop's own put back (``O(F)`` array
    work and no validation: the mesh was valid)."""
    n, m, faces, rows, gone, positions, touched, touched_rows, h, outer = undo
    alive = np.ones(n, dtype=bool)
    alive[gone] = False
    old_id = np.flatnonzero(alive)
    V = np.empty((n, 3))
    V[old_id], V[gone] = after.V, positions
    kept = np.ones(m, dtype=bool)
    kept[faces] = False
    F = np.empty((m, 4), dtype=np.int64)
    kept_faces = np.flatnonzero(kept)
    F[kept_faces] = old_id[after.F]
    F[faces], F[touched] = rows, touched_rows
    if outer is None:
        return QuadMesh(V, F)
    he = (4 * kept_faces[:, None] + np.arange(4)).ravel()     # old id of each halfedge of ``after``
    twin = np.empty(4 * m, dtype=np.int64)
    twin[he] = he[after.twin]
    for rail, out in ((prev_he(h), outer[:, 0]), (next_he(h), outer[:, 1])):    # the rails' edges
        twin[rail], twin[out] = out, rail
    enter = (h & ~3) | ((h + 2) & 3)                          # where the loop enters each face
    nxt = np.r_[1:len(h), 0]
    twin[h], twin[enter[nxt]] = enter[nxt], h                 # the sleepers
    one = (1, np.zeros(m, dtype=np.int32)) if after.face_components()[0] == 1 else None
    return QuadMesh.from_twins(V, F, twin, one)


def _mesh_walk():
    """:class:`Chain`'s ``advance``, ``retreat`` and ``undo_of`` for a chain of meshes."""
    return (lambda m, step: collapse(m, step.loop, keep=step.keep).mesh, lambda m, step, undo: uncollapse(m, undo),
            lambda m, step: undo_of(m, *step))


def mesh_chain(mesh: QuadMesh) -> Chain:
    """A :class:`Chain` of meshes, from ``mesh``."""
    return Chain(mesh, *_mesh_walk())


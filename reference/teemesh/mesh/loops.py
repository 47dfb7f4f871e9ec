"""Face loops of a quad mesh: enumeration, ordering, rails, sleepers, sides.

A *loop pass* is a quad together with one of its two pairs of opposite
edges: pass ``2*f + d`` crosses face ``f`` through halfedges ``4f+d`` and
``4f+d+2`` (its sleeper edges). Two passes are joined across every edge, so
the passes form disjoint cycles: the face loops. Every face lies on exactly
two passes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..arrays import unique_ints
from ..errors import InvalidMeshError
from .halfedge import QuadMesh, graph_components, next_he, opposite_he, prev_he

__all__ = ["FaceLoop", "FaceLoops", "face_loops", "loop_sides"]


@dataclass(frozen=True)
class FaceLoop:
    """One face loop, in traversal order.

    Face ``k`` is the quad ``(a[k], a[k+1], b[k+1], b[k])`` (indices mod L),
    so ``rail_a`` and ``rail_b`` are the two rails (vertex cycles) and
    ``(rail_a[k], rail_b[k])`` is the sleeper edge between faces ``k-1`` and
    ``k``.

    Attributes
    ----------
    id : int
        Loop id in :class:`FaceLoops` (``-1`` for a loop made by extrusion).
    faces : (L,) int64
    rail_a, rail_b : (L,) int64
    halfedges : (L,) int64
        Halfedge by which face ``k`` is left towards face ``k+1``
        (it runs from ``rail_a[k+1]`` to ``rail_b[k+1]``).
    """

    id: int
    faces: np.ndarray
    rail_a: np.ndarray
    rail_b: np.ndarray
    halfedges: np.ndarray

    def __len__(self) -> int:
        return len(self.faces)

    @property
    def sleepers(self) -> np.ndarray:
        """``(L, 2) int64`` sleeper edges ``(rail_a[k], rail_b[k])``."""
        return np.stack([self.rail_a, self.rail_b], axis=1)

    @property
    def self_intersecting(self) -> bool:
        return len(unique_ints(self.faces)) != len(self.faces)

    def reversed_rails(self) -> "FaceLoop":
        """The same loop with the roles of ``rail_a`` and ``rail_b`` swapped."""
        L = len(self.faces)
        idx = (-np.arange(L)) % L          # walk backwards, keeping face orientation
        faces = self.faces[(idx - 1) % L]
        return FaceLoop(self.id, faces, self.rail_b[idx], self.rail_a[idx],
                        opposite_he(self.halfedges[(idx - 1) % L]))


@dataclass
class FaceLoops:
    """All face loops of a mesh.

    Attributes
    ----------
    mesh : QuadMesh
    pass_loop : (2m,) int64
        Loop id of each pass ``2*f + d``.
    lengths : (k,) int64
        Number of passes of each loop (faces, counted twice if it
        self-intersects).
    """

    mesh: QuadMesh
    pass_loop: np.ndarray
    lengths: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.lengths)

    @property
    def face_loops(self) -> np.ndarray:
        """``(m, 2) int64``: the two loops through each face."""
        return self.pass_loop.reshape(-1, 2)

    def self_intersecting(self) -> np.ndarray:
        """Sorted ids of loops that pass through some face twice."""
        fl = self.face_loops
        return unique_ints(fl[fl[:, 0] == fl[:, 1], 0])

    def self_adjacent(self) -> np.ndarray:
        """``(j, 2) int64`` halfedge pairs ``(h, twin)`` with ``h < twin`` whose
        faces lie on one loop that uses the edge as a rail edge."""
        mesh = self.mesh
        h = np.flatnonzero(mesh.twin > np.arange(len(mesh.twin)))
        t = mesh.twin[h]
        rail_pass_h = 2 * (h // 4) + (h + 1) % 2
        rail_pass_t = 2 * (t // 4) + (t + 1) % 2
        bad = self.pass_loop[rail_pass_h] == self.pass_loop[rail_pass_t]
        return np.stack([h[bad], t[bad]], axis=1)

    def loop(self, k: int) -> FaceLoop:
        """Loop ``k`` in order, starting at its lowest pass (``(L,)`` arrays)."""
        if not 0 <= k < len(self.lengths):
            raise IndexError(f"loop {k} out of range [0, {len(self.lengths)})")
        if k not in self._cache:
            self._cache[k] = _trace(self.mesh, k, np.flatnonzero(self.pass_loop == k))
        return self._cache[k]


def _trace(mesh: QuadMesh, k: int, passes: np.ndarray) -> FaceLoop:
    """Loop ``k`` from its passes ``(L,)`` (sorted): the walk from the lowest one, each step to the
    opposite halfedge across the twin, over a successor table of the loop's own halfedges."""
    f, d = passes // 2, passes % 2
    cand = np.sort(np.concatenate((4 * f + d, 4 * f + d + 2)))     # the halfedges a walk can enter by
    nxt = np.searchsorted(cand, opposite_he(mesh.twin[cand])).tolist()
    start = i = int(np.searchsorted(cand, 4 * f[0] + d[0]))
    order = [i]
    i = nxt[i]
    while i != start:
        order.append(i)
        i = nxt[i]
    hs = cand[order]
    tails = mesh.F.ravel()[hs]
    heads = mesh.F.ravel()[next_he(hs)]
    return FaceLoop(k, hs // 4, np.concatenate((tails[-1:], tails[:-1])), np.concatenate((heads[-1:], heads[:-1])), hs)


def face_loops(mesh: QuadMesh) -> FaceLoops:
    """Enumerate the face loops of a closed quad mesh (vectorised).

    Returns
    -------
    FaceLoops
    """
    if (mesh.twin < 0).any():
        raise InvalidMeshError("open_boundary", "face loops need a closed mesh",
                               where={"halfedge": int(np.flatnonzero(mesh.twin < 0)[0])})
    pass_loop = mesh.pass_loops()
    return FaceLoops(mesh, pass_loop, np.bincount(pass_loop).astype(np.int64))


def loop_sides(mesh: QuadMesh, loop: FaceLoop) -> tuple[np.ndarray, np.ndarray]:
    """The two face sets the loop separates.

    Returns
    -------
    side_a, side_b : (p,) int64, (q,) int64
        Sorted faces on the ``rail_a`` side and on the ``rail_b`` side.

    Raises
    ------
    InvalidMeshError
        ``kind="loop_not_separating"`` if removing the loop does not split the
        mesh into exactly two parts with one rail each.
    """
    m = mesh.n_faces
    in_loop = np.zeros(m, dtype=bool)
    in_loop[loop.faces] = True
    h = np.flatnonzero(mesh.twin >= 0)
    keep = ~in_loop[h // 4] & ~in_loop[mesh.twin[h] // 4]
    _, label = graph_components(m, h[keep] // 4, mesh.twin[h[keep]] // 4)
    # Face k is left by h_k (a[k+1] -> b[k+1]); its rail edges are prev(h_k)
    # (a[k] -> a[k+1]) and next(h_k) (b[k+1] -> b[k]).
    across_a = mesh.twin[prev_he(loop.halfedges)] // 4
    across_b = mesh.twin[next_he(loop.halfedges)] // 4
    la, lb = unique_ints(label[across_a]), unique_ints(label[across_b])
    if in_loop[across_a].any() or in_loop[across_b].any() or len(la) != 1 or len(lb) != 1 or la[0] == lb[0]:
        raise InvalidMeshError("loop_not_separating", f"loop {loop.id} does not split the mesh into two sides",
                               where={"loop": loop.id, "faces": loop.faces.tolist()})
    side_a = np.flatnonzero((label == la[0]) & ~in_loop)
    side_b = np.flatnonzero((label == lb[0]) & ~in_loop)
    if len(side_a) + len(side_b) + len(loop.faces) != m:
        raise InvalidMeshError("loop_not_separating", f"loop {loop.id} leaves faces on neither side",
                               where={"loop": loop.id})
    return side_a, side_b

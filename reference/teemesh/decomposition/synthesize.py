"""Pass 2 of the decomposition (synthesis): the extrusions of a collapse
sequence, in build order, as TEE steps and records.

:class:`Synthesis` runs the executor's state machine on the rebuilt mesh
(:func:`teemesh.tee.execute.remember_rows`, :func:`teemesh.tee.execute.select`,
``apply_extrusion``) while keeping a vertex and face correspondence between
the analysed mesh at each stage and the rebuilt one (see
:mod:`teemesh.decomposition.core`); :func:`synthesize` turns its steps into a
:class:`~teemesh.decomposition.result.Decomposition`.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections import OrderedDict
from concurrent.futures import Future
from typing import NamedTuple

import numpy as np

from .. import background
from ..arrays import unique_ints
from ..checksums import sha256_hex
from ..errors import InvalidMeshError, NotDiskError, SelectionError, TeemeshError
from ..geometry.generic import ids_to_points
from ..geometry.records import (ExtrusionRecord, place_record, placed_result, prepare_placement, record_extrusion,
                                records_checksum)
from ..geometry.polygon import check_loop
from ..mesh.extrude import CollapseResult, ExtrusionResult, patch_boundary
from ..mesh.halfedge import QuadMesh
from ..progress import progress
from ..tee import execute as _ex
from ..tee.header import VERSION
from ..tee.nodes import Codebook, Header, Program, Selection, Step
from ..tee.nodes import Seed as SeedDirective
from .analysis import Stage
from .compare import compare_meshes, step_correspondence
from .encode import PatchIndex, encode_faces
from .result import Decomposition, DecompositionError, Extrusion, error_message

__all__ = ["DRIFT", "HELD_PATCH_FACES", "Attempt", "Synthesis", "synthesize", "seed_problem", "seed_from", "selection_steps"]

#: Vertex error (over the bbox diagonal) above which a step is re-recorded on the rebuilt base patch.
DRIFT = 1e-10
#: Vertex error (over the bbox diagonal) at which a step's reference vertex is accepted.
TOL = 1e-6
#: Faces of the remembered patches (maps and indexes, about 300 bytes a face) that pass 2 holds
#: (more while one step's own patches exceed it): beyond them the one next read furthest ahead is let
#: go, and remembered again from its state when a later step selects on it (the same bits). Below
#: 10^5 faces a decomposition never reaches it.
HELD_PATCH_FACES = 2 * 10**6


def seed_problem(mesh: QuadMesh, start) -> str | None:
    """Why ``mesh`` with start patch ``start`` (default face 0) cannot be a TEE seed, or ``None``."""
    if mesh.euler_characteristic != 2:
        return f"its Euler characteristic is {mesh.euler_characteristic}, a seed must be genus 0"
    start = np.asarray([0] if start is None else start, dtype=np.int64)
    try:
        patch_boundary(mesh, start)
        patch_boundary(mesh, np.setdiff1d(np.arange(mesh.n_faces), start))
    except NotDiskError as e:
        return f"the start patch or the rest is not a disk ({e.message})"
    return None


def seed_from(mesh: QuadMesh, start: np.ndarray, ref: int, pillow: bool):
    """``(seed, vmap, fmap)``: the seed (rebuilt numbering) and the int64 vertex / face maps analysed -> seed."""
    if pillow:
        f0 = int(start[0])
        row = [int(x) for x in mesh.F[f0]]
        i = row.index(int(ref))
        row = row[i:] + row[:i]
        vmap = np.full(4, -1, dtype=np.int64)
        vmap[row] = np.arange(4)
        V = mesh.V[row]
        seed_mesh = QuadMesh(V, np.array([[0, 1, 2, 3], [3, 2, 1, 0]], dtype=np.int64))
        fmap = np.full(2, -1, dtype=np.int64)
        fmap[f0] = 0
        fmap[1 - f0] = 1
        return _ex.Seed(seed_mesh, (0,), 0), vmap, fmap
    return (_ex.Seed(mesh, tuple(int(f) for f in start), int(ref)), np.arange(mesh.n_vertices),
            np.arange(mesh.n_faces))


def selection_steps(chain: list) -> dict[int, list[int]]:
    """Extrusion ``p`` (0: the seed rest) -> the extrusions, ascending, whose base patch holds a face
    that ``p``'s extended base patch was the last to take: the steps that may select on ``p`` (the
    last of them: the last step that may). Extrusions absent are never selected on. Computed from
    the collapses alone (``chain``, build order: ``chain[j - 1]`` is extrusion ``j``), in the
    analysed meshes' face numbering, which the rebuilt mesh's follows (:class:`Synthesis` keeps the
    same owners in the rebuilt numbering)."""
    first = chain[0]
    owner = np.zeros(first.sizes[1] - len(first.loop.faces), dtype=np.int64)
    owner[first.base_faces] = -1                     # the start patch: extrusion 1's base, no parent
    steps: dict[int, list[int]] = {}
    for j, col in enumerate(chain, start=1):
        if j > 1:
            for p in unique_ints(owner[col.base_faces]).tolist():
                steps.setdefault(p, []).append(j)
        fmap = col.face_map                          # the mesh with extrusion j -> the one before it
        owner = owner[np.maximum(fmap, 0)]
        owner[col.cap_faces] = j
        owner[col.loop.faces] = j
    return steps


class Attempt(NamedTuple):
    """One try of a step (:meth:`Synthesis.attempt`): the record, the extrusion result it gives on
    the rebuilt mesh, the vertex and face correspondences after it, the vertex error (of the bbox
    diagonal), and the future of the extrusion's remembered patch when it is computed meanwhile
    (else ``None``)."""

    record: ExtrusionRecord
    result: ExtrusionResult
    psi: np.ndarray
    phi: np.ndarray
    error: float
    ahead: Future | None


class Synthesis:
    """The rebuilt mesh and its bookkeeping while the extrusions are synthesised one by one.

    Attributes
    ----------
    mesh : QuadMesh
        The input (its bbox diagonal scales the vertex errors).
    seed : teemesh.tee.execute.Seed
    B : QuadMesh
        The rebuilt mesh so far.
    psi, phi : int64 arrays
        Analysed vertex / face (of the mesh at this stage) -> rebuilt id.
    start : (s,) int64
        The seed's start patch.
    owner : (F,) int64
        The extrusion (0 = the seed rest) whose extended base patch last took each rebuilt face
        (-1: none yet).
    kind, history, size
        The extrusions whose extended base patch holds each face, shared by the faces with the
        same ones: ``history[kind[f]]`` (a step adds itself to the kinds of its cap, splitting a
        kind it does not cover, and a new kind for its loop); ``size[k]`` faces have kind ``k``.
    born, copied : (V,) int64
        The extrusion that made each rebuilt vertex, and the vertex it is the rail copy of (-1).
    states : dict
        For lazy remembering, without the meshes: extrusion -> (sorted extended base patch,
        reference vertex, positions of its vertices for the harmonic map); its rows then are
        those of the rebuilt mesh taken back through the rail copies made since (extrusion
        only renumbers a cap's boundary vertices to their copies). Kept only for the extrusions
        that a later step may select on and until the last of them (:attr:`uses`).
    ahead : dict
        Extrusion -> the future of its remembered patch, computed in the background thread while
        the step that made it placed its cap (patches of :data:`~teemesh.background.SMALL_FACES`
        faces or more; the same bits as computing it from :attr:`states`). Kept for the next step
        (one patch at most outside the held-patch budget), which usually selects on the extrusion
        just made; not read by it, it joins :attr:`memory`.
    memory, index
        The remembered patches and their :class:`PatchIndex`, computed from :attr:`states` when
        read: at most :data:`HELD_PATCH_FACES` faces of them (:attr:`held_faces`), or more while
        the patches of the step being synthesised alone exceed it (a step reads each of its
        parents' patches twice: to encode its selections, then to run the executor's rule on all
        of them at once; letting one go between would map it again). The one whose next step that
        may select on it is furthest is let go first (Belady's rule: those steps are known from the
        collapses; ties: the least recently read).
    uses : dict
        Extrusion -> the steps that may select on it (:func:`selection_steps`).
    records, steps, extrusions : lists
        One ``ExtrusionRecord``, tuple of ``Selection`` and ``Extrusion`` per step so far.
    """

    def __init__(self, mesh: QuadMesh, seed: _ex.Seed, psi: np.ndarray, phi: np.ndarray, version: str,
                 uses: dict[int, list[int]]):
        self.mesh, self.seed, self.psi, self.phi = mesh, seed, psi, phi
        self.uses = uses
        self.j = 0                      # the step being synthesised (after it: the next one)
        self.retire: dict[int, list[int]] = {}
        for p, js in uses.items():
            self.retire.setdefault(js[-1], []).append(p)
        self.B = B = seed.mesh
        self.start, _ = patch_boundary(B, np.asarray(seed.faces, dtype=np.int64))
        rest = np.setdiff1d(np.arange(B.n_faces), self.start)
        self.owner = np.full(B.n_faces, -1, dtype=np.int64)
        self.owner[rest] = 0
        self.kind = np.zeros(B.n_faces, dtype=np.int64)
        self.kind[rest] = 1
        self.history: list[set] = [set(), {0}]
        self.size = [len(self.start), len(rest)]
        self.smap = _ex.SELECTION_MAPS[version]
        self.born = np.zeros(B.n_vertices, dtype=np.int64)
        self.copied = np.full(B.n_vertices, -1, dtype=np.int64)
        self.states: dict = {}
        self.ahead: dict = {}           # extrusion -> Future of its remembered patch (computed meanwhile)
        self.memory: OrderedDict[int, _ex.Remembered] = OrderedDict()     # least recently used first
        self.index: dict[int, PatchIndex] = {}
        self.held_faces = 0
        self.keep_state(0, rest, seed.ref)
        self.diag = float(np.linalg.norm(mesh.V.max(axis=0) - mesh.V.min(axis=0))) or 1.0
        self.records: list[ExtrusionRecord] = []
        self.steps: list[tuple] = []
        self.extrusions: list[Extrusion] = []
        self.prev_cap = None
        self.prev_ref = None

    def keep_state(self, p: int, faces: np.ndarray, r: int, ahead=None) -> None:
        """Keep what remembering extrusion ``p`` needs (its extended base patch ``faces``, reference
        vertex ``r``) if a later step may select on it, and ``ahead``, the future of its
        remembered patch being computed (read by the first :meth:`remembered`)."""
        if p not in self.uses:
            return
        pos = self.B.V[unique_ints(self.B.F[faces])] if self.smap == "harmonic" else None
        self.states[p] = (faces, r, pos)
        if ahead is not None:
            self.ahead[p] = ahead

    def remembered(self, p: int) -> _ex.Remembered:
        """What the executor remembers of extrusion ``p`` (computed when first read, and again
        after :data:`HELD_PATCH_FACES` let it go)."""
        if p in self.memory:
            self.memory.move_to_end(p)
            return self.memory[p]
        faces, r, pos = self.states[p]
        try:
            if p in self.ahead:
                rem = self.ahead.pop(p).result()
            else:
                rows = self.B.F[faces]
                late = self.born[rows] > p
                while late.any():
                    rows = np.where(late, self.copied[rows], rows)
                    late = self.born[rows] > p
                rem = _ex.remember_rows(faces, rows, r, positions=pos, selection_map=self.smap)
        except TeemeshError as e:
            raise DecompositionError(f"extrusion {p} cannot be remembered (its extended base patch "
                                     f"cannot be mapped): {error_message(e)}",
                                     where={"extrusion": p, "faces": np.asarray(faces).tolist()}) from None
        self.hold(p, rem)
        return rem

    def hold(self, p: int, rem: _ex.Remembered) -> None:
        """Keep ``rem``, extrusion ``p``'s remembered patch, within :data:`HELD_PATCH_FACES` (the one
        next read furthest ahead let go first, of equals the least recently read; none that the
        step being synthesised may read)."""
        self.make_room(len(rem.faces))
        self.memory[p] = rem
        self.held_faces += len(rem.faces)

    def make_room(self, faces: int) -> None:
        """Let held patches go until ``faces`` more fit in :data:`HELD_PATCH_FACES`, the one next read
        furthest ahead first, none that the step :attr:`j` may read."""
        while self.memory and self.held_faces + faces > HELD_PATCH_FACES:
            furthest = max(self.memory, key=self.next_use)
            if self.next_use(furthest) <= self.j:
                break
            self.forget(furthest)

    def next_use(self, p: int) -> float:
        """The first step from the current one (:attr:`j`) on that may select on extrusion ``p``
        (``inf``: none)."""
        js = self.uses[p]
        i = bisect_left(js, self.j)
        return js[i] if i < len(js) else math.inf

    def patch_index(self, p: int) -> PatchIndex:
        """The :class:`PatchIndex` of :meth:`remembered` ``(p)`` (built once while it is held)."""
        rem = self.remembered(p)
        if p not in self.index:
            self.index[p] = PatchIndex(rem)
        return self.index[p]

    def forget(self, p: int) -> None:
        """Let go of the map and index of extrusion ``p`` (its state stays)."""
        rem = self.memory.pop(p, None)
        if rem is not None:
            self.held_faces -= len(rem.faces)
        self.index.pop(p, None)

    def encode(self, j: int, base: np.ndarray) -> tuple:
        """Selections ``(nodes, (p, faces))`` recovering ``base``, one per parent group."""
        nodes, faces_l = [], []
        for p in sorted({int(self.owner[f]) for f in base}, reverse=True):
            G = np.sort(base[self.owner[base] == p])
            try:
                parts = encode_faces(self.patch_index(p), G)
            except (SelectionError, NotDiskError, InvalidMeshError) as e:
                raise DecompositionError(
                    f"extrusion {j}: cannot encode the selection of faces {G.tolist()} on extrusion "
                    f"{p}: {error_message(e)}", where={"extrusion": j, "parent": p, "faces": G.tolist()}) from None
            for loops, got in parts:
                nodes.append(Selection(p, loops[0], loops[1:]))
                faces_l.append((p, got))
        return tuple(nodes), tuple(faces_l)

    def rule(self, j: int, base: np.ndarray, nodes) -> int:
        """The executor's reference vertex for these selections (which must give ``base``)."""
        try:
            got, r = _ex.select(self.B, {n.pref: self.remembered(n.pref) for n in nodes}, nodes, None)
        except _ex.BuildError as e:
            raise DecompositionError(f"extrusion {j}: the executor rejects the selections: {e.message}",
                                     where={"extrusion": j}) from None
        if not np.array_equal(np.sort(got), base):
            raise DecompositionError(f"extrusion {j}: the selections give faces {np.sort(got).tolist()}, "
                                     f"not the base patch {base.tolist()}", where={"extrusion": j})
        return r

    def candidates(self, j: int, base: np.ndarray):
        """(selection nodes, (p, faces), reference vertex, continuation) in order of preference:
        the forced start / continuation, else the selections with the first loop
        rotated to each of its starts (each giving the executor's reference vertex)."""
        if j == 1:
            if not np.array_equal(base, self.start):
                raise DecompositionError("extrusion 1 does not start from the seed's start patch")
            yield (), (), self.seed.ref, False
            return
        if self.prev_cap is not None and np.array_equal(base, self.prev_cap):
            yield (), (), self.prev_ref, True
        nodes, faces_l = self.encode(j, base)
        seen = set()
        loops0 = nodes[0].loops
        last = loops0[-1]
        try:
            check_loop(ids_to_points(last))             # a rotation of a loop is as simple as the loop
        except SelectionError:
            return
        for r in range(len(last)):
            turned = loops0[:-1] + (last[r:] + last[:r],)
            rot = (Selection(nodes[0].pref, turned[0], turned[1:]),) + nodes[1:]
            ref_r = self.rule(j, base, rot)
            if ref_r in seen:
                continue
            seen.add(ref_r)
            yield rot, faces_l, ref_r, False

    def attempt(self, j: int, col: Stage, base: np.ndarray, inv_psi: np.ndarray, ref_b: int,
                on_rebuilt: bool = False) -> Attempt:
        """Record extrusion j with reference vertex ``ref_b`` (rebuilt numbering) and apply it.

        Returns an :class:`Attempt`. With ``on_rebuilt`` the
        record is made with the base patch boundary (the kept rail) at its rebuilt positions, so
        that rounding errors of earlier steps do not compound along a chain of extrusions (the
        cap is placed relative to the base it is applied to)."""
        B, D_after = self.B, col.before           # the analysed mesh after extrusion j (col.after is before it)
        ref_before = int(inv_psi[ref_b])                     # in the analysed mesh before j
        kept = col.kept_rail
        hit = np.flatnonzero(col.vertex_map[kept] == ref_before)
        if len(hit) != 1:
            raise DecompositionError(f"extrusion {j}: reference vertex {ref_b} is not on the loop's rail",
                                     where={"extrusion": j})
        D_rec, collapsed = D_after, CollapseResult(col.after, col.vertex_map, col.face_map)
        if on_rebuilt:
            V = D_after.V.copy()
            V[kept] = B.V[self.psi[col.vertex_map[kept]]]
            D_rec = D_after.copy_with(V)
            Va = col.after.V.copy()
            Va[col.vertex_map[kept]] = V[kept]
            collapsed = CollapseResult(col.after.copy_with(Va), col.vertex_map, col.face_map)
        # the record (on the analysed mesh) is made in the background while the base patch of the
        # rebuilt mesh is mapped for it; their errors are reported in that order
        recording = background.submit(record_extrusion, D_rec, col.loop, cap_side=col.cap_side,
                                      ref_vertex=int(kept[hit[0]]), known=(col.cap_faces, collapsed),
                                      inline=len(base) < background.SMALL_FACES)
        ahead = []

        def extruded(res):
            # a patch a later step selects on is remembered meanwhile too (TEE 1.1's map reads the
            # connectivity alone); :meth:`remembered` takes it if this attempt is the one kept
            if (background.enabled() and j in self.uses and self.smap == "combinatorial"
                    and len(base) >= background.SMALL_FACES):
                ahead.append(background.submit(_ex.remember, res.mesh, res.extended_faces, ref_b))

        try:
            placement, failed = prepare_placement(B, base, ref_b, extruded=extruded), None
        except TeemeshError as e:
            placement, failed = None, e
        try:
            rec, _, rbase, rref = recording.result()
        except TeemeshError as e:
            raise DecompositionError(
                f"extrusion {j} (loop faces {col.loop.faces.tolist()} of the mesh with {D_after.n_faces} "
                f"faces) cannot be recorded: {error_message(e)}",
                where={"extrusion": j, "faces": col.loop.faces.tolist()}) from None
        if not (np.array_equal(np.sort(rbase), col.base_faces) and rref == ref_before):
            raise DecompositionError(f"extrusion {j}: re-recording gave another base patch or reference vertex",
                                     where={"extrusion": j})
        try:
            if failed is not None:
                raise failed
            res = placed_result(placement, place_record(placement, rec))
        except TeemeshError as e:
            raise DecompositionError(f"extrusion {j}: the record cannot be applied: {error_message(e)}",
                                     where={"extrusion": j}) from None
        psi_n, phi_n = step_correspondence(j == 1, col, res, B, self.psi, self.phi)   # D_after -> res.mesh
        if psi_n is None:
            raise DecompositionError(f"extrusion {j}: vertex correspondence broke", where={"extrusion": j})
        if phi_n is None:
            raise DecompositionError(f"extrusion {j}: the rebuilt connectivity differs from the analysed one",
                                     where={"extrusion": j})
        err = float(np.linalg.norm(res.mesh.V[psi_n] - D_after.V, axis=1).max()) / self.diag
        return Attempt(rec, res, psi_n, phi_n, err, (ahead or [None])[0])

    def step(self, j: int, col: Stage) -> None:
        """Synthesise extrusion ``j`` (the reverse of collapse ``col``) and apply it to :attr:`B`."""
        self.j = j
        base = np.sort(self.phi[col.base_faces])
        if (base < 0).any():
            raise DecompositionError(f"extrusion {j}: lost track of base faces", where={"extrusion": j})
        # the first extrusion's base is the seed's start patch: its parent is the seed
        parents = (0,) if j == 1 else tuple(sorted(set().union(
            *(self.history[k] for k in unique_ints(self.kind[base]).tolist()))))
        inv_psi = np.full(self.B.n_vertices, -1, dtype=np.int64)
        inv_psi[self.psi] = np.arange(len(self.psi))
        best_err, tried = np.inf, 0
        for sel_nodes, sel_faces, ref_b, continuation in self.candidates(j, base):
            tried += 1
            got = self.attempt(j, col, base, inv_psi, ref_b)
            if got.error > DRIFT:
                fixed = self.attempt(j, col, base, inv_psi, ref_b, on_rebuilt=True)
                if fixed.error < got.error:
                    got = fixed
            if got.error <= TOL:
                break
            best_err = min(best_err, got.error)
        else:
            msg = (f"extrusion {j} (base faces {base.tolist()}) does not reproduce its cap with any of "
                   f"{tried} reference vertices: best vertex error {best_err:.3g} of the bbox diagonal "
                   f"(degenerate base patch geometry?)")
            raise DecompositionError(msg, where={"extrusion": j, "error": best_err})
        rec, res, psi_n, phi_n, _, ahead = got
        self.records.append(rec)
        self.take(j, res)
        self.steps.append(sel_nodes)
        self.extrusions.append(Extrusion(j, base, int(ref_b), np.asarray(res.loop.faces), parents, sel_faces,
                                         continuation, col.area))
        self.prev_cap = np.sort(res.cap_faces)
        self.prev_ref = int(res.cap_rail[np.flatnonzero(res.outer_rail == ref_b)[0]])
        self.B, self.psi, self.phi = res.mesh, psi_n, phi_n
        self.j = j + 1                                     # what is held now is held for the next steps
        for p in [p for p in self.ahead if p != j]:        # not read by the step after it: held, as others
            done = self.ahead.pop(p)
            if done.exception() is None:                   # (a failure is met again, in order, when read)
                self.hold(p, done.result())
        self.keep_state(j, np.sort(res.extended_faces), ref_b, ahead)
        for p in self.retire.get(j, ()):              # no later step selects on these
            self.states.pop(p, None)
            self.ahead.pop(p, None)
            self.forget(p)
        self.make_room(0)                             # this step's patches beyond the budget

    def take(self, j: int, res) -> None:
        """Give extrusion ``j``'s cap and loop faces (``res``, an extrusion result) to ``j`` in the
        face owners and kinds, and its new vertices to ``j`` in :attr:`born`."""
        ext = res.extended_faces
        self.owner = np.concatenate((self.owner, np.full(len(res.loop.faces), -1, dtype=np.int64)))
        self.owner[ext] = j
        cap = np.asarray(res.cap_faces)
        kinds, inside = np.unique(self.kind[cap], return_counts=True)
        for k, c in zip(kinds.tolist(), inside.tolist()):
            if c < self.size[k]:
                self.kind[cap[self.kind[cap] == k]] = len(self.history)
                self.history.append(self.history[k] | {j})
                self.size[k] -= c
                self.size.append(c)
            else:
                self.history[k].add(j)
        self.kind = np.concatenate((self.kind, np.full(len(res.loop.faces), len(self.history), dtype=np.int64)))
        self.history.append({j})
        self.size.append(len(res.loop.faces))
        self.born = np.concatenate((self.born, np.full(len(res.cap_rail), j, dtype=np.int64)))
        self.copied = np.concatenate((self.copied, res.outer_rail))


def synthesize(mesh: QuadMesh, collapses: list, complete: bool, reason, verify: bool,
               version: str = VERSION) -> Decomposition:
    """Pass 2 for a collapse sequence (collapse order; the build order is its reverse)."""
    chain = collapses[::-1]                    # build order: chain[j-1] is extrusion j
    cur = collapses[-1].after if collapses else mesh

    if not complete:
        bad = seed_problem(cur, collapses[-1].base_faces if collapses else None)
        if bad is not None:
            return Decomposition(program=None, codebook=[], seed=None, extrusions=(), vertex_map=None,
                                 face_map=None, complete=False, mesh=mesh, rebuilt=None, remainder=cur,
                                 reason=f"{reason}; the remaining mesh cannot seed a TEE program: {bad}",
                                 collapses=tuple(collapses))
    if not chain:
        seed_obj = _ex.Seed(cur, (0,), int(cur.F[0, 0]))
        head = Header(version, SeedDirective("mesh", sha256_hex(_ex.mesh_checksum(cur)), (0,), int(cur.F[0, 0])),
                      Codebook(sha256_hex(records_checksum([])), 0))
        return Decomposition(program=Program(head, ()), codebook=[], seed=seed_obj, extrusions=(),
                             vertex_map=np.arange(mesh.n_vertices), face_map=np.arange(mesh.n_faces),
                             complete=False, mesh=mesh, rebuilt=cur, remainder=cur, reason=reason, collapses=())

    # reference vertex of extrusion 1: the first vertex of the first base face (analysed numbering)
    first = chain[0]
    ref0 = int(first.after.F[first.base_faces[0], 0]) if complete else None
    if not complete:
        _, bnd = patch_boundary(first.after, first.base_faces)
        ref0 = int(first.after.tail(bnd[0]))
    seed_obj, psi, phi = seed_from(first.after, first.base_faces, ref0, complete)
    syn = Synthesis(mesh, seed_obj, psi, phi, version, selection_steps(chain))
    for j, col in enumerate(progress(chain, desc="extrusions", unit="ext"), start=1):
        syn.step(j, col.stage())                 # its meshes and maps, read once

    used = {s.pref for sels in syn.steps for s in sels}
    steps = tuple(Step(sels, j - 1, j if j in used else None) for j, sels in enumerate(syn.steps, start=1))
    cb = Codebook(sha256_hex(records_checksum(syn.records)), len(syn.records))
    if complete:
        head = Header(version, SeedDirective("pillow"), cb)
    else:
        head = Header(version, SeedDirective("mesh", sha256_hex(_ex.mesh_checksum(seed_obj.mesh)), tuple(seed_obj.faces),
                                             seed_obj.ref), cb)
    B, psi, phi = syn.B, syn.psi, syn.phi
    dec = Decomposition(program=Program(head, steps), codebook=syn.records, seed=seed_obj,
                        extrusions=tuple(syn.extrusions), vertex_map=psi, face_map=phi, complete=complete,
                        mesh=mesh, rebuilt=B, remainder=None if complete else seed_obj.mesh, reason=reason,
                        collapses=tuple(collapses))
    if verify:
        # ``B`` is the executor's mesh: the loop above ran its state machine (the same ``select``,
        # ``remember`` and ``apply_extrusion`` calls on the same arguments), so no second build
        cmp = compare_meshes(mesh, B, psi, phi)
        if not cmp["exact"]:
            raise DecompositionError(f"the program does not rebuild the mesh: {cmp}", where=cmp)
    return dec

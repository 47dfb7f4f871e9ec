"""Whole-mesh decomposition of an FEQ mesh into a TEE program (the paper's
"From Features to Extrusion Sequences").

Pass 1 (analysis, :mod:`teemesh.decompose.analysis`): repeatedly pick a
*leaf* -- a face loop and a side of it such that every loop through a face
of that side also passes through the loop's own faces (so the side holds no
complete other loop) -- with the smallest base-patch area, and collapse it,
keeping the other rail. A collapse is only taken when the result is the
2-face pillow or again an FEQ mesh (for an FEQ input; greedy collapses that
break this lead to dead ends); a dead end backtracks (depth-first,
``max_backtracks``). The loop bookkeeping is incremental. Stop at the pillow
(the seed ``pillow``, start face 0 and reference vertex 0 in its numbering;
its positions are the ones the collapses left, so the program is built with
:attr:`Decomposition.seed`).

Pass 2 (synthesis): walk the extrusions in reverse collapse order (a
topological order of the extrusion DAG) while running the executor's state
machine on the rebuilt mesh (:func:`teemesh.tee.execute.remember`,
:func:`teemesh.tee.execute.select`, ``apply_extrusion``), keeping a face and
vertex correspondence between the analysed mesh at each stage and the
rebuilt one. For each extrusion:

- base patch == previous cap -> a continuation (reference vertex = cap copy
  of the previous one, which the executor also uses);
- otherwise, per parent ``p`` (the extrusion that last produced the faces:
  its cap or loop faces), the selections of :func:`teemesh.decompose.encode.encode_faces`
  on ``p``'s remembered harmonic map (as the executor computes it): one
  quantised boundary loop, with zoom loops before it when the faces are too
  small for the generic grid, or several zoomed pieces whose union is the
  faces; the reference vertex is what the executor's nearest-first-point
  rule gives; if the record made with that vertex does not reproduce the cap
  (degenerate patches), the first selection's last loop is rotated to the
  next start (another reference vertex) and tried again;
- the record is made by :func:`record_extrusion` on the analysed mesh with
  that same reference vertex, so applying it reproduces the cap; when the
  rebuilt base patch has drifted from the analysed one by more than
  :data:`DRIFT` (rounding compounds along long chains of extrusions), the
  record is also made on the rebuilt base patch boundary and the better one
  kept, so errors do not compound.

``P<n> Re`` is emitted exactly for the extrusions some later selection uses.

Linearisation (the paper: "only the branching nodes are topologically sorted,
and we thus do not permute chains of extrusions"): the default program builds
in reverse collapse order. :class:`ExtrusionDAG` (``Decomposition.dag``) holds
the DAG; ``decompose(mesh, seed=S, orders=N)`` adds ``N - 1`` programs in
random topological orders (maximal chains of the DAG's transitive reduction
contracted to super-nodes, super-nodes ordered at random with
``numpy.random.default_rng(S)``, extrusion 1 first). For each order pass 1 is
*replayed* (:func:`_replay`): the loops are collapsed in the reverse of that
order, each identified by the input faces its default-order collapse removed,
its cap side by one input face of its default-order cap side; pass 2 then runs
unchanged on that collapse sequence, so selections, continuations, the
``Re`` set and the seed's positions are those of that order, and ``verify``
checks each program.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import CollapseError, InvalidMeshError, NotDiskError, SelectionError, TeemeshError
from ..geometry.generic import ids_to_points
from ..geometry.records import ExtrusionRecord, apply_extrusion, record_extrusion, records_checksum
from ..geometry.polygon import check_loop
from ..mesh.extrude import CollapseResult, collapse, patch_boundary
from ..mesh.feq import check_feq
from ..mesh.halfedge import QuadMesh
from ..mesh.loops import face_loops, loop_sides
from ..tee import execute as _ex
from ..tee.header import VERSION
from ..tee.nodes import Codebook, Header, Program, Selection, Step
from ..tee.nodes import Seed as SeedDirective
from ..tee.writer import write
from .analysis import Collapse, is_pillow, quad_areas, search
from .encode import PatchIndex, encode_faces

__all__ = ["DecompositionError", "Extrusion", "Decomposition", "ExtrusionDAG", "Variant", "decompose",
           "compare_meshes"]


class DecompositionError(TeemeshError):
    """The mesh cannot be decomposed (not FEQ, no collapsible leaf, or a step
    that cannot be encoded); ``where`` names the loops / faces involved."""

    code = "TM-DECOMPOSE"

    def __init__(self, message: str, *, where: dict | None = None, hint: str | None = None):
        super().__init__(message, hint=hint)
        self.where = where or {}


# -- result types -------------------------------------------------------------------------

@dataclass(frozen=True)
class Extrusion:
    """One extrusion of the decomposition, in build order (number ``1..N``).

    Face and vertex ids are those of the rebuilt mesh at that step.

    Attributes
    ----------
    number : int
    base_faces : (p,) int64
        The base patch (sorted).
    ref : int
        Reference vertex (on the base patch boundary).
    loop_faces : (L,) int64
        Faces the extrusion creates.
    parents : tuple of int
        Extrusions (0 = the seed rest) whose extended base patch intersects
        the base patch (the paper's DAG edges).
    selections : tuple of (int, (q,) int64)
        ``(p, faces)`` for each ``gp P<p>`` (empty for a continuation / the
        first extrusion).
    continuation : bool
    area : float
        Base patch area in the analysed mesh.
    """

    number: int
    base_faces: np.ndarray
    ref: int
    loop_faces: np.ndarray
    parents: tuple[int, ...]
    selections: tuple
    continuation: bool
    area: float


@dataclass
class Decomposition:
    """What :func:`decompose` returns.

    Attributes
    ----------
    program : Program
        ``%seed pillow`` (complete) or ``%seed mesh`` (partial), one step per extrusion.
    codebook : list of ExtrusionRecord
        Uncompressed: record ``k`` is extrusion ``k + 1`` (``E<k>``).
    seed : teemesh.tee.execute.Seed
        The seed with the analysed geometry (pass it to ``build``): for a
        complete decomposition the pillow in the built-in numbering (start face
        0, reference vertex 0) at the positions the collapses left.
    extrusions : tuple of Extrusion
        Build order.
    vertex_map, face_map : int64 arrays
        Input mesh id -> rebuilt mesh id.
    complete : bool
        ``False`` when ``partial=True`` stopped before the pillow; ``remainder``
        is then the undecomposed mesh (the ``%seed mesh``) and ``reason`` says
        why. When the remainder cannot seed a TEE program (not genus 0),
        ``program``, ``seed``, ``vertex_map``, ``face_map`` and ``rebuilt`` are
        ``None`` and only ``collapses`` (the analysis) is given.
    mesh : QuadMesh
        The input.
    rebuilt : QuadMesh
        The mesh the synthesis built (what ``build()`` returns).
    collapses : tuple of Collapse
        Pass 1, in collapse order (the reverse of the build order).
    dag : ExtrusionDAG
        The extrusion DAG (nodes numbered as in the default program, 0 = seed).
    variants : list of Variant
        One per extrusion order; ``variants[0]`` is the default program
        (``program``, ``codebook``, ``seed``, ...), the others are the random
        topological orders requested with ``orders`` (see :func:`decompose`).
        :attr:`programs`, :attr:`texts` and :attr:`orders` are views of it.
    """

    program: Program | None
    codebook: list
    seed: _ex.Seed | None
    extrusions: tuple
    vertex_map: np.ndarray | None
    face_map: np.ndarray | None
    complete: bool
    mesh: QuadMesh
    rebuilt: QuadMesh | None
    remainder: QuadMesh | None = None
    reason: str | None = None
    collapses: tuple = field(default=(), repr=False)
    dag: "ExtrusionDAG | None" = field(default=None, repr=False)
    variants: list = field(default_factory=list, repr=False)

    @property
    def text(self) -> str:
        """The canonical TEE text."""
        return write(self.program)

    @property
    def programs(self) -> list:
        """One program per extrusion order (index 0 = the default order; ``None`` where that order failed)."""
        return [v.program for v in self.variants]

    @property
    def texts(self) -> list:
        """The TEE text of each order's program (``None`` where it failed)."""
        return [v.text for v in self.variants]

    @property
    def vertex_maps(self) -> list:
        """Input vertex -> rebuilt vertex for each order's program (they differ between orders)."""
        return [v.vertex_map for v in self.variants]

    @property
    def face_maps(self) -> list:
        return [v.face_map for v in self.variants]

    @property
    def orders(self) -> list:
        """The extrusion order of each program: a tuple of DAG node numbers (default-order numbering)."""
        return [v.order for v in self.variants]

    def build(self) -> _ex.BuildResult:
        """Run the executor on the program, codebook and seed."""
        if self.program is None:
            raise DecompositionError(f"nothing to build: {self.reason}")
        return _ex.build(self.program, self.codebook, self.seed)


@dataclass
class Variant:
    """One program of a :class:`Decomposition`, for one extrusion order.

    ``order`` lists the DAG nodes (default-order extrusion numbers) in the
    order this program builds them: its step ``k`` (``P<k>``) is extrusion
    ``order[k-1]``. When ``shared`` (always, unless an order's seed differs)
    the program uses the decomposition's codebook and seed
    (``codebook is Decomposition.codebook``; step ``k`` reads
    ``E<order[k-1] - 1>``, or a record appended after the default ones where
    this order records the extrusion from another reference vertex -- then
    every program's ``%codebook`` names the merged codebook); otherwise it has
    its own codebook (step ``k`` reads ``E<k-1>``) and seed. ``vertex_map`` / ``face_map``
    (input id -> rebuilt id) are always this order's own: the rebuilt
    numbering depends on the build order. ``program`` is ``None`` and
    ``error`` says why when the order could not be encoded or did not
    rebuild the mesh exactly.
    """

    order: tuple
    program: Program | None
    codebook: list
    seed: _ex.Seed | None
    vertex_map: np.ndarray | None
    face_map: np.ndarray | None
    extrusions: tuple = ()
    error: str | None = None
    shared: bool = False

    @property
    def text(self) -> str | None:
        return None if self.program is None else write(self.program)

    def build(self) -> _ex.BuildResult:
        if self.program is None:
            raise DecompositionError(f"nothing to build: {self.error}")
        return _ex.build(self.program, self.codebook, self.seed)


@dataclass(frozen=True)
class ExtrusionDAG:
    """The extrusion DAG of a decomposition (the paper's linearisation).

    Attributes
    ----------
    n : int
        Number of extrusions; the nodes are ``0..n`` (``0`` = the seed, ``k`` =
        extrusion ``k`` of the default program).
    edges : tuple of (int, int)
        ``(parent, child)``, sorted: ``parent``'s extended base patch (cap and
        loop faces; the seed's rest for ``0``) meets ``child``'s base patch.
        Every edge has ``parent < child``. This relation may hold redundant
        (transitive) edges: a cap's faces stay in the patches of the
        extrusions they came from.
    immediate_edges : tuple of (int, int)
        The transitive reduction of ``edges`` (the Hasse diagram: ``p`` is an
        *immediate* predecessor of ``c``); :attr:`chains`, :attr:`branching`
        and the order sampler use it. It has the same topological orders.
    """

    n: int
    edges: tuple

    @classmethod
    def from_extrusions(cls, n: int, extrusions) -> "ExtrusionDAG":
        return cls(n, tuple(sorted((int(p), int(e.number)) for e in extrusions for p in e.parents)))

    @property
    def nodes(self) -> tuple:
        return tuple(range(self.n + 1))

    @property
    def parents(self) -> dict:
        """Extrusion (``1..n``) -> sorted tuple of its parents in :attr:`edges`."""
        out = {k: [] for k in range(1, self.n + 1)}
        for p, c in self.edges:
            out[c].append(p)
        return {k: tuple(v) for k, v in out.items()}

    @property
    def immediate_edges(self) -> tuple:
        anc = [0] * (self.n + 1)                    # bitmask of proper ancestors
        par = self.parents
        keep = []
        for c in range(1, self.n + 1):              # parent < child: numbering is topological
            for p in par[c]:
                anc[c] |= anc[p] | (1 << p)
            for p in par[c]:
                if not any(q != p and (anc[q] >> p) & 1 for q in par[c]):
                    keep.append((p, c))
        return tuple(sorted(keep))

    @property
    def children(self) -> dict:
        """Node (``0..n``) -> sorted tuple of its immediate children."""
        out = {k: [] for k in range(self.n + 1)}
        for p, c in self.immediate_edges:
            out[p].append(c)
        return {k: tuple(v) for k, v in out.items()}

    @property
    def immediate_parents(self) -> dict:
        """Extrusion (``1..n``) -> sorted tuple of its immediate parents."""
        out = {k: [] for k in range(1, self.n + 1)}
        for p, c in self.immediate_edges:
            out[c].append(p)
        return {k: tuple(v) for k, v in out.items()}

    @property
    def depth(self) -> int:
        """Length (edges) of the longest path from node 0 (0 for no extrusions)."""
        d = [0] * (self.n + 1)
        for p, c in sorted(self.edges, key=lambda e: e[1]):   # parent < child: numbering is topological
            d[c] = max(d[c], d[p] + 1)
        return max(d)

    @property
    def branching(self) -> tuple:
        """Nodes (0 included) with more than one immediate child."""
        return tuple(k for k, v in self.children.items() if len(v) > 1)

    @property
    def chains(self) -> tuple:
        """Maximal chains of extrusions ``1..n``, each a tuple in build order.

        Consecutive members ``u, w`` are joined by the immediate edge
        ``u -> w`` where ``u`` has exactly one immediate child and ``w``
        exactly one immediate parent; every
        extrusion is in exactly one chain (singletons included). Chains are
        sorted by their first node. The seed (node 0) is in none.
        """
        ch, pa = self.children, self.immediate_parents
        nxt = {u: ch[u][0] for u in range(1, self.n + 1) if len(ch[u]) == 1 and len(pa[ch[u][0]]) == 1}
        has_prev = set(nxt.values())
        out = []
        for u in range(1, self.n + 1):
            if u in has_prev:
                continue
            c = [u]
            while c[-1] in nxt:
                c.append(nxt[c[-1]])
            out.append(tuple(c))
        return tuple(out)

    def topological_orders(self, count: int, seed: int = 0, *, distinct: bool = True) -> list:
        """``count`` random topological orders of extrusions ``1..n`` (tuples).

        Maximal :attr:`chains` are contracted into super-nodes; super-nodes
        are ordered by Kahn's algorithm, choosing uniformly (with
        ``numpy.random.default_rng(seed)``) among the ready ones, sorted by
        first node; each chain is emitted whole, so only branching is
        permuted. Extrusion 1 (the one from the seed's start patch) always
        comes first. With ``distinct``, orders already drawn (and the default
        ``1..n``) are redrawn, up to ``20 * count`` draws in all; when the DAG
        has fewer orders, repeats fill the list.
        """
        rng = np.random.default_rng(seed)
        chains = self.chains
        head_of = {u: c[0] for c in chains for u in c}
        cid = {c[0]: i for i, c in enumerate(chains)}
        preds = [set() for _ in chains]
        for p, c in self.immediate_edges:
            if p == 0 or head_of[p] == head_of[c]:
                continue
            preds[cid[head_of[c]]].add(cid[head_of[p]])
        first = cid[head_of[1]] if self.n else None

        def draw():
            done, order = set(), []
            if first is not None:
                done.add(first)
                order.extend(chains[first])
            while len(done) < len(chains):
                ready = [i for i in range(len(chains)) if i not in done and preds[i] <= done]
                i = ready[int(rng.integers(len(ready)))]
                done.add(i)
                order.extend(chains[i])
            return tuple(order)

        seen = {tuple(range(1, self.n + 1))} if distinct else set()
        out, tries = [], 0
        while len(out) < count:
            o = draw()
            tries += 1
            if o in seen and tries < 20 * count:
                continue
            seen.add(o)
            out.append(o)
        return out

    def is_topological(self, order) -> bool:
        pos = {u: i for i, u in enumerate(order)}
        return sorted(pos) == list(range(1, self.n + 1)) and all(p == 0 or pos[p] < pos[c] for p, c in self.edges)


def _labels(mesh: QuadMesh, collapses) -> tuple[np.ndarray, dict]:
    """Input face -> the extrusion (default numbering) whose loop removes it (0: reaches the seed),
    and for each extrusion one input face on its cap side."""
    N = len(collapses)
    label = np.zeros(mesh.n_faces, dtype=np.int64)
    cap_ref = {}
    ids = np.arange(mesh.n_faces)
    for idx, col in enumerate(collapses):
        j = N - idx
        label[ids[col.loop.faces]] = j
        cap_ref[j] = int(ids[col.cap_faces[0]])
        new = np.full(col.after.n_faces, -1, dtype=np.int64)
        keep = col.face_map >= 0
        new[col.face_map[keep]] = ids[keep]
        ids = new
    return label, cap_ref


def _replay(mesh: QuadMesh, order, label: np.ndarray, cap_ref: dict) -> list:
    """Collapse ``mesh`` in the reverse of the build order ``order`` (DAG nodes); returns the
    collapses in collapse order. Extrusion ``k``'s loop is the face loop made of the faces
    labelled ``k``; its cap side is the side holding ``cap_ref[k]``."""
    cur, ids, out = mesh, np.arange(mesh.n_faces), []
    for k in reversed(order):
        want = np.sort(np.flatnonzero(label[ids] == k))
        loops = face_loops(cur)
        lp = None
        for i in np.unique(loops.face_loops[want[0]]) if len(want) else ():
            cand = loops.loop(int(i))
            if np.array_equal(np.unique(cand.faces), want) and len(cand.faces) == len(want):
                lp = cand
                break
        if lp is None:
            raise DecompositionError(f"order {list(order)}: extrusion {k} is not a face loop after the "
                                     f"collapses before it", where={"extrusion": k})
        sides = loop_sides(cur, lp)
        ref = np.flatnonzero(ids == cap_ref[k])
        if len(ref) != 1:
            raise DecompositionError(f"order {list(order)}: lost the cap of extrusion {k}", where={"extrusion": k})
        side = "a" if np.isin(ref[0], sides[0]) else "b"
        S = sides[0] if side == "a" else sides[1]
        col = collapse(cur, lp, keep="b" if side == "a" else "a")
        base = col.face_map[S]
        patch_boundary(col.mesh, base)
        out.append(Collapse(cur, col.mesh, lp, side, S, col.vertex_map, col.face_map, np.sort(base),
                            float(quad_areas(cur)[S].sum())))
        new = np.full(col.mesh.n_faces, -1, dtype=np.int64)
        keep = col.face_map >= 0
        new[col.face_map[keep]] = ids[keep]
        cur, ids = col.mesh, new
    if not is_pillow(cur):
        raise DecompositionError(f"order {list(order)}: the collapses do not end at the pillow")
    return out


# -- helpers ------------------------------------------------------------------------------

def _canonical_rows(F: np.ndarray) -> np.ndarray:
    """``(m, 4)`` quads each rotated to start at its smallest vertex id (a rotation-invariant key)."""
    F = np.asarray(F, dtype=np.int64)
    start = np.argmin(F, axis=1)
    return F[np.arange(len(F))[:, None], (start[:, None] + np.arange(4)) % 4]


def _match_rows(A: np.ndarray, B: np.ndarray) -> np.ndarray | None:
    """``idx`` with ``B[idx[i]] == A[i]`` up to a rotation of the corners, or ``None`` when the
    quads of ``A`` are not exactly those of ``B`` (``(m, 4)`` each)."""
    ca, cb = _canonical_rows(A), _canonical_rows(B)
    if len(ca) != len(cb):
        return None
    oa, ob = np.lexsort(ca.T[::-1]), np.lexsort(cb.T[::-1])
    if not np.array_equal(ca[oa], cb[ob]):
        return None
    idx = np.empty(len(ca), dtype=np.int64)
    idx[oa] = ob
    return idx


def compare_meshes(a: QuadMesh, b: QuadMesh, vertex_map, face_map=None, *, rtol: float = 1e-6) -> dict:
    """Compare ``a`` with ``b`` under ``vertex_map`` (a id -> b id).

    Returns a dict: ``same_connectivity`` (the mapped quads of ``a`` are
    exactly the quads of ``b``, each up to a rotation of its corners, and the
    map is a bijection), ``max_error`` (largest vertex distance over the bbox
    diagonal of ``a``) and ``exact`` (both, with ``max_error <= rtol``).
    """
    vm = np.asarray(vertex_map, dtype=np.int64)
    ok = (a.n_vertices == b.n_vertices and a.n_faces == b.n_faces and len(vm) == a.n_vertices
          and vm.min() >= 0 and vm.max() < b.n_vertices and len(np.unique(vm)) == len(vm))
    err = float("inf")
    if ok:
        ok = _match_rows(vm[a.F], b.F) is not None
        if ok and face_map is not None:
            fm = np.asarray(face_map, dtype=np.int64)
            ok = (len(fm) == a.n_faces and len(np.unique(fm)) == len(fm) and fm.min() >= 0
                  and fm.max() < b.n_faces and np.array_equal(_canonical_rows(vm[a.F]), _canonical_rows(b.F[fm])))
        diag = float(np.linalg.norm(a.V.max(axis=0) - a.V.min(axis=0))) or 1.0
        err = float(np.linalg.norm(b.V[vm] - a.V, axis=1).max()) / diag
    return {"same_connectivity": bool(ok), "max_error": err, "exact": bool(ok and err <= rtol)}


def _step_correspondence(first: bool, col: Collapse, res, B: QuadMesh, psi: np.ndarray, phi: np.ndarray):
    """The vertex and face maps ``(psi_n, phi_n)`` from the analysed mesh with the loop of ``col``
    (``col.before``) to the rebuilt mesh after the extrusion ``res`` applied to ``B``, given those of
    ``col.after`` -> ``B``; ``psi_n`` is ``None`` when it is not a bijection, ``phi_n`` when some
    face's corners differ (up to rotation).

    After the first step only what the step changed is checked (exactly what a from-scratch match of
    all quads would find): the other faces keep both their rows (the collapse renumbers them by
    ``vertex_map``, the extrusion leaves them) and their match, the vertices off the removed rail
    keep theirs."""
    D, Bn = col.before, res.mesh
    gone = col.gone_rail
    psi_n = psi[col.vertex_map]
    by_rail = np.argsort(res.outer_rail)
    at = np.minimum(np.searchsorted(res.outer_rail[by_rail], psi_n[gone]), len(by_rail) - 1)
    hit = res.outer_rail[by_rail[at]] == psi_n[gone]
    psi_n[gone] = np.where(hit, res.cap_rail[by_rail[at]], -1)
    if first:
        if (psi_n < 0).any() or len(np.unique(psi_n)) != len(psi_n) or len(psi_n) != Bn.n_vertices:
            return None, None
        return psi_n, _match_rows(psi_n[D.F], Bn.F)
    if len(psi_n) != Bn.n_vertices or not np.array_equal(np.sort(psi_n[gone]), np.arange(B.n_vertices, Bn.n_vertices)):
        return None, None
    phi_n = np.empty(D.n_faces, dtype=np.int64)
    alive = col.face_map >= 0
    phi_n[alive] = phi[col.face_map[alive]]
    lp = np.asarray(col.loop.faces)
    new = np.asarray(res.loop.faces)
    idx = _match_rows(psi_n[D.F[lp]], Bn.F[new])
    if idx is None:
        return psi_n, None
    phi_n[lp] = new[idx]
    changed = np.concatenate([col.cap_faces, lp])
    if not np.array_equal(_canonical_rows(psi_n[D.F[changed]]), _canonical_rows(Bn.F[phi_n[changed]])):
        return psi_n, None
    return psi_n, phi_n


def _loop_error(e: Exception) -> str:
    return getattr(e, "message", str(e))


#: Vertex error (over the bbox diagonal) above which a step is re-recorded on the rebuilt base patch.
DRIFT = 1e-10


# -- pass 2 ------------------------------------------------------------------------------

def _seed_problem(mesh: QuadMesh, start) -> str | None:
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


def _seed_from(mesh: QuadMesh, start: np.ndarray, ref: int, pillow: bool):
    """Seed (rebuilt numbering) and the vertex/face maps analysed -> seed."""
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


def decompose(mesh: QuadMesh, seed: int = 0, *, orders: int = 1, partial: bool = False, verify: bool = True,
              max_backtracks: int = 64, collapse_order: str = "area", version: str = VERSION) -> Decomposition:
    """Decompose a closed FEQ quad mesh into a TEE program that rebuilds it.

    Parameters
    ----------
    mesh : QuadMesh
    seed : int
        Seed of ``numpy.random.default_rng`` for the random extrusion orders
        (the default program does not depend on it).
    orders : int
        Number of programs in total (``orders=N``: the default program, in
        reverse collapse order, plus ``N - 1`` programs in random topological
        orders of the extrusion DAG drawn by :meth:`ExtrusionDAG.topological_orders`,
        which permutes only branching and keeps maximal chains together). Each
        is synthesised afresh for its order (selections recomputed, continuations
        where the base patch is the previous cap) and, with ``verify``, checked
        to rebuild ``mesh`` exactly. An order that cannot be encoded is kept in
        :attr:`Decomposition.variants` with ``program=None`` and its ``error``.
        When the DAG has fewer distinct orders than asked, repeats (the same
        :class:`Variant` object) fill the list, so ``len(variants) == orders``
        for a complete decomposition; a partial one gets only the default
        program. Same ``seed`` and ``orders`` -> the same programs, byte for
        byte.
    partial : bool
        When no leaf can be collapsed before the pillow is reached (or the
        input is not FEQ), return the extrusions found so far with the
        remaining mesh as a ``%seed mesh`` instead of raising.
    version : {"1.1", "1.0"}
        The TEE version written: the selections target that version's
        selection map (SPEC.md 10.6; 1.0 is the harmonic map of positions).
    collapse_order : {"area", "faces"}
        Which leaf pass 1 collapses first: the smallest base-patch area (the
        paper's rule), or the fewest faces, so that the program's structure
        depends on the connectivity alone (:mod:`teemesh.decompose.analysis`).
    max_backtracks : int
        Dead ends of the leaf search (a mesh, not yet the pillow, with no
        collapsible leaf) that may be undone before giving up.
    verify : bool
        Check that the program reproduces ``mesh`` (same connectivity under
        the correspondence, vertices within 1e-6 of the bbox diagonal); raise
        :class:`DecompositionError` if not. The mesh checked is the one the
        synthesis built by running the executor's steps (identical to
        ``build()``'s, so it is not built a second time).

    Raises
    ------
    DecompositionError
    """
    if int(orders) != orders or orders < 1:
        raise ValueError(f"orders must be a positive integer, got {orders!r}")
    report = check_feq(mesh.V, mesh.F)
    if not report.feq and not partial:
        v = report.violation
        raise DecompositionError(f"the mesh is not FEQ: {v.message}", where=dict(v.where),
                                 hint="decomposition needs a closed genus-0 FEQ quad mesh")
    mesh = report.mesh if report.mesh is not None else mesh

    # pass 1
    collapses, stuck = search(mesh, max_backtracks, strict=report.feq, order=collapse_order)
    reason = None
    cur = collapses[-1].after if collapses else mesh
    if stuck is not None:
        msg, why, _ = stuck
        if not partial:
            raise DecompositionError(msg, where={"collapses": len(collapses), "faces": cur.n_faces, "tried": why})
        reason = msg
    complete = is_pillow(cur)
    if version not in _ex.SELECTION_MAPS:
        raise ValueError(f"version must be one of {sorted(_ex.SELECTION_MAPS)}, got {version!r}")
    dec = _synthesize(mesh, list(collapses), complete, reason, verify, version)
    dag = ExtrusionDAG.from_extrusions(len(collapses), dec.extrusions) if dec.extrusions else ExtrusionDAG(0, ())
    dec.dag = dag
    dec.variants = [Variant(tuple(range(1, dag.n + 1)), dec.program, dec.codebook, dec.seed, dec.vertex_map,
                            dec.face_map, dec.extrusions, shared=True)]
    if orders > 1 and complete and dec.program is not None:
        labels, cap_ref = _labels(mesh, collapses)
        for order in dag.topological_orders(orders - 1, seed=seed):
            same = next((v for v in dec.variants if v.order == order), None)
            if same is not None:                       # the DAG has fewer orders than asked: a repeat
                dec.variants.append(same)
                continue
            try:
                cols = _replay(mesh, order, labels, cap_ref)
                d = _synthesize(mesh, cols, True, None, verify, version)
                dec.variants.append(_share_codebook(dec, order, d, verify))
            except (DecompositionError, CollapseError, InvalidMeshError, NotDiskError) as e:
                dec.variants.append(Variant(order, None, [], None, None, None, (), error=_loop_error(e)))
        _merge_codebooks(dec, verify)
    return dec


def _merge_codebooks(dec: "Decomposition", verify: bool) -> None:
    """Make every program build with ``dec.codebook`` and ``dec.seed``: the records of unshared
    variants that differ from the default record of their extrusion (another reference vertex)
    are appended to the default codebook (unused by the default program) and all headers are
    rewritten to the merged codebook; a variant with another seed stays unshared."""
    own = [i for i, v in enumerate(dec.variants) if v.program is not None and not v.shared]
    if not own:
        return
    sums = [records_checksum([r]) for r in dec.codebook]
    index = {c: k for k, c in enumerate(sums)}
    records = list(dec.codebook)
    plans = {}
    for i in own:
        v = dec.variants[i]
        if not (np.array_equal(v.seed.mesh.F, dec.seed.mesh.F) and np.array_equal(v.seed.mesh.V, dec.seed.mesh.V)
                and v.seed.faces == dec.seed.faces and v.seed.ref == dec.seed.ref):
            continue
        ks = []
        for k, r in enumerate(v.codebook):
            c = records_checksum([r])
            if c == sums[v.order[k] - 1]:
                ks.append(v.order[k] - 1)
                continue
            if c not in index:
                index[c] = len(records)
                records.append(r)
            ks.append(index[c])
        plans[i] = ks
    if not plans:
        return
    h = dec.program.header
    head = Header(h.version, h.seed, Codebook(records_checksum(records)[7:], len(records)))
    new = list(dec.variants)
    for i, v in enumerate(dec.variants):
        if v.program is None or (not v.shared and i not in plans):
            continue
        ks = plans.get(i, [st.extrusion for st in v.program.steps])
        prog = Program(head, tuple(Step(st.selections, k, st.remember) for st, k in zip(v.program.steps, ks)))
        new[i] = Variant(v.order, prog, records, dec.seed, v.vertex_map, v.face_map, v.extrusions, shared=True)
    if verify:
        for i in plans:
            cmp = compare_meshes(dec.mesh, new[i].build().mesh, new[i].vertex_map, new[i].face_map)
            if not cmp["exact"]:
                raise DecompositionError(f"order {list(new[i].order)}: the merged codebook does not rebuild "
                                         f"the mesh: {cmp}", where=cmp)
    # repeats are the same object: keep them so
    ident = {id(v): new[i] for i, v in enumerate(dec.variants)}
    dec.variants = [ident[id(v)] for v in dec.variants]
    dec.program, dec.codebook = dec.variants[0].program, records



def _share_codebook(dec: "Decomposition", order, d: "Decomposition", verify: bool) -> Variant:
    """A :class:`Variant` for order ``order`` synthesised as ``d``; when each of its records equals
    the default codebook's record of the same extrusion (the usual case: the same loop recorded
    from the same reference vertex), its steps are rewritten to use the default codebook
    (step ``k`` -> ``E<order[k-1] - 1>``) and the default seed, so every program of ``dec`` builds
    with ``dec.codebook`` and ``dec.seed``; otherwise it keeps its own codebook and seed."""
    own = Variant(order, d.program, d.codebook, d.seed, d.vertex_map, d.face_map, d.extrusions)
    same_seed = (np.array_equal(d.seed.mesh.F, dec.seed.mesh.F) and np.array_equal(d.seed.mesh.V, dec.seed.mesh.V)
                 and d.seed.faces == dec.seed.faces and d.seed.ref == dec.seed.ref)
    if not same_seed or any(records_checksum([r]) != records_checksum([dec.codebook[order[k] - 1]])
                            for k, r in enumerate(d.codebook)):
        return own
    steps = tuple(Step(st.selections, order[k] - 1, st.remember) for k, st in enumerate(d.program.steps))
    prog = Program(dec.program.header, steps)
    shared = Variant(order, prog, dec.codebook, dec.seed, d.vertex_map, d.face_map, d.extrusions, shared=True)
    if verify:
        # the same records (by checksum) and seed as ``d``'s own: its build is ``d.rebuilt``
        cmp = compare_meshes(dec.mesh, d.rebuilt, d.vertex_map, d.face_map)
        if not cmp["exact"]:
            return own
    return shared

def _synthesize(mesh: QuadMesh, collapses: list, complete: bool, reason, verify: bool,
                version: str = VERSION) -> "Decomposition":
    """Pass 2 for a collapse sequence (collapse order; the build order is its reverse)."""
    chain = collapses[::-1]                    # build order: chain[j-1] is extrusion j
    N = len(chain)
    cur = collapses[-1].after if collapses else mesh

    if not complete:
        bad = _seed_problem(cur, collapses[-1].base_faces if collapses else None)
        if bad is not None:
            return Decomposition(None, [], None, (), None, None, False, mesh, None, cur,
                                 f"{reason}; the remaining mesh cannot seed a TEE program: {bad}",
                                 tuple(collapses))
    if N == 0:
        seed_obj = _ex.Seed(cur, (0,), int(cur.F[0, 0]))
        sha = _ex.mesh_checksum(cur)[7:]
        head = Header(version, SeedDirective("mesh", sha, (0,), int(cur.F[0, 0])), Codebook(records_checksum([])[7:], 0))
        return Decomposition(Program(head, ()), [], seed_obj, (), np.arange(mesh.n_vertices),
                             np.arange(mesh.n_faces), False, mesh, cur, cur, reason, ())

    # reference vertex of extrusion 1: the first vertex of the first base face (analysed numbering)
    first = chain[0]
    ref0 = int(first.after.F[first.base_faces[0], 0]) if complete else None
    if not complete:
        _, bnd = patch_boundary(first.after, first.base_faces)
        ref0 = int(first.after.tail(bnd[0]))
    seed_obj, psi, phi = _seed_from(first.after, first.base_faces, ref0, complete)

    B = seed_obj.mesh
    start, _ = patch_boundary(B, np.asarray(seed_obj.faces, dtype=np.int64))
    rest = np.setdiff1d(np.arange(B.n_faces), start)
    owner = np.full(B.n_faces, -1, dtype=np.int64)
    owner[rest] = 0
    # the extrusions whose extended base patch holds each face, shared by the faces with the same
    # ones: ``history[kind[f]]`` (a step adds itself to the kinds of its cap, splitting a kind it
    # does not cover, and a new kind for its loop)
    kind = np.zeros(B.n_faces, dtype=np.int64)
    kind[rest] = 1
    history: list[set] = [set(), {0}]
    size = [len(start), len(rest)]
    smap = _ex.SELECTION_MAPS[version]
    # for lazy remembering, without the meshes: extrusion -> (sorted extended base patch, reference
    # vertex, positions of its vertices for the harmonic map); its rows then are those of the rebuilt
    # mesh taken back through the rail copies made since (extrusion only renumbers a cap's boundary
    # vertices to their copies); an extrusion that owns no face is never selected on again: dropped
    born = np.zeros(B.n_vertices, dtype=np.int64)             # extrusion that made each rebuilt vertex
    copied = np.full(B.n_vertices, -1, dtype=np.int64)        # the vertex it is the rail copy of
    owned = {0: len(rest)}

    def state(p, faces, r):
        pos = B.V[np.unique(B.F[faces])] if smap == "harmonic" else None
        states[p] = (faces, r, pos)

    states: dict = {}
    state(0, rest, seed_obj.ref)
    memory: dict[int, _ex.Remembered] = {}
    index: dict[int, PatchIndex] = {}

    def remembered(p):
        if p not in memory:
            faces, r, pos = states[p]
            rows = B.F[faces]
            late = born[rows] > p
            while late.any():
                rows = np.where(late, copied[rows], rows)
                late = born[rows] > p
            try:
                memory[p] = _ex.remember_rows(faces, rows, r, positions=pos, selection_map=smap)
            except TeemeshError as e:
                raise DecompositionError(f"extrusion {p} cannot be remembered (its extended base patch "
                                         f"cannot be mapped): {_loop_error(e)}",
                                         where={"extrusion": p, "faces": np.asarray(faces).tolist()}) from None
        return memory[p]

    diag = float(np.linalg.norm(mesh.V.max(axis=0) - mesh.V.min(axis=0))) or 1.0
    tol = 1e-6
    records: list[ExtrusionRecord] = []
    steps_sel: list[tuple] = []
    infos: list[Extrusion] = []
    prev_cap = None
    prev_ref = None
    for j, col in enumerate(chain, start=1):
        D_after = col.before                # the analysed mesh after extrusion j (col.after is before it)
        base = np.sort(phi[col.base_faces])
        if (base < 0).any():
            raise DecompositionError(f"extrusion {j}: lost track of base faces", where={"extrusion": j})
        # the first extrusion's base is the seed's start patch: its parent is the seed
        parents = (0,) if j == 1 else tuple(sorted(set().union(*(history[k] for k in np.unique(kind[base]).tolist()))))

        def encode():
            """Selections (nodes, (p, faces)) recovering ``base``, one per parent group."""
            nodes, faces_l = [], []
            for p in sorted({int(owner[f]) for f in base}, reverse=True):
                G = np.sort(base[owner[base] == p])
                if p not in index:
                    index[p] = PatchIndex(remembered(p))
                try:
                    parts = encode_faces(index[p], G)
                except (SelectionError, NotDiskError, InvalidMeshError) as e:
                    raise DecompositionError(
                        f"extrusion {j}: cannot encode the selection of faces {G.tolist()} on extrusion "
                        f"{p}: {_loop_error(e)}", where={"extrusion": j, "parent": p, "faces": G.tolist()}) from None
                for loops, got in parts:
                    nodes.append(Selection(p, loops[0], loops[1:]))
                    faces_l.append((p, got))
            return tuple(nodes), tuple(faces_l)

        def rule(nodes):
            """The executor's base patch and reference vertex for these selections."""
            try:
                got, r = _ex.select(B, {n.pref: remembered(n.pref) for n in nodes}, nodes, None)
            except _ex.BuildError as e:
                raise DecompositionError(f"extrusion {j}: the executor rejects the selections: {e.message}",
                                         where={"extrusion": j}) from None
            if not np.array_equal(np.sort(got), base):
                raise DecompositionError(f"extrusion {j}: the selections give faces {np.sort(got).tolist()}, "
                                         f"not the base patch {base.tolist()}", where={"extrusion": j})
            return r

        def candidates():
            """(selection nodes, (p, faces), reference vertex, continuation) in order of preference:
            the forced start / continuation, else the selections with the first loop
            rotated to each of its starts (each giving the executor's reference vertex)."""
            if j == 1:
                if not np.array_equal(base, start):
                    raise DecompositionError("extrusion 1 does not start from the seed's start patch")
                yield (), (), seed_obj.ref, False
                return
            if prev_cap is not None and np.array_equal(base, prev_cap):
                yield (), (), prev_ref, True
            nodes, faces_l = encode()
            seen = set()
            loops0 = nodes[0].loops
            last = loops0[-1]
            for r in range(len(last)):
                turned = loops0[:-1] + (last[r:] + last[:r],)
                rot = (Selection(nodes[0].pref, turned[0], turned[1:]),) + nodes[1:]
                try:
                    check_loop(ids_to_points(turned[-1]))
                except SelectionError:
                    continue
                ref_r = rule(rot)
                if ref_r in seen:
                    continue
                seen.add(ref_r)
                yield rot, faces_l, ref_r, False

        inv_psi = np.full(B.n_vertices, -1, dtype=np.int64)
        inv_psi[psi] = np.arange(len(psi))

        def attempt(ref_b, on_rebuilt=False):
            """Record extrusion j with reference vertex ``ref_b`` (rebuilt numbering) and apply it.

            With ``on_rebuilt`` the record is made with the base patch boundary (the kept rail)
            at its rebuilt positions, so that rounding errors of earlier steps do not compound
            along a chain of extrusions (the cap is placed relative to the base it is applied to)."""
            ref_before = int(inv_psi[ref_b])                     # in the analysed mesh before j
            kept = col.kept_rail
            hit = np.flatnonzero(col.vertex_map[kept] == ref_before)
            if len(hit) != 1:
                raise DecompositionError(f"extrusion {j}: reference vertex {ref_b} is not on the loop's rail",
                                         where={"extrusion": j})
            D_rec, collapsed = D_after, CollapseResult(col.after, col.vertex_map, col.face_map)
            if on_rebuilt:
                V = D_after.V.copy()
                V[kept] = B.V[psi[col.vertex_map[kept]]]
                D_rec = D_after.copy_with(V)
                Va = col.after.V.copy()
                Va[col.vertex_map[kept]] = V[kept]
                collapsed = CollapseResult(col.after.copy_with(Va), col.vertex_map, col.face_map)
            try:
                rec, _, rbase, rref = record_extrusion(D_rec, col.loop, cap_side=col.cap_side,
                                                       ref_vertex=int(kept[hit[0]]), known=(col.cap_faces, collapsed))
            except TeemeshError as e:
                raise DecompositionError(
                    f"extrusion {j} (loop faces {col.loop.faces.tolist()} of the mesh with {D_after.n_faces} "
                    f"faces) cannot be recorded: {_loop_error(e)}",
                    where={"extrusion": j, "faces": col.loop.faces.tolist()}) from None
            if not (np.array_equal(np.sort(rbase), col.base_faces) and rref == ref_before):
                raise DecompositionError(f"extrusion {j}: re-recording gave another base patch or reference vertex",
                                         where={"extrusion": j})
            try:
                res = apply_extrusion(B, base, rec, ref_b)
            except TeemeshError as e:
                raise DecompositionError(f"extrusion {j}: the record cannot be applied: {_loop_error(e)}",
                                         where={"extrusion": j}) from None
            Bn = res.mesh
            # correspondence D_after -> Bn
            psi_n, phi_n = _step_correspondence(j == 1, col, res, B, psi, phi)
            if psi_n is None:
                raise DecompositionError(f"extrusion {j}: vertex correspondence broke", where={"extrusion": j})
            if phi_n is None:
                raise DecompositionError(f"extrusion {j}: the rebuilt connectivity differs from the analysed one",
                                         where={"extrusion": j})
            err = float(np.linalg.norm(Bn.V[psi_n] - D_after.V, axis=1).max()) / diag
            return rec, res, psi_n, phi_n, err

        best_err, tried = np.inf, 0
        for sel_nodes, sel_faces, ref_b, continuation in candidates():
            tried += 1
            rec, res, psi_n, phi_n, step_err = attempt(ref_b)
            if step_err > DRIFT:
                fixed = attempt(ref_b, on_rebuilt=True)
                if fixed[-1] < step_err:
                    rec, res, psi_n, phi_n, step_err = fixed
            if step_err <= tol:
                break
            best_err = min(best_err, step_err)
        else:
            msg = (f"extrusion {j} (base faces {base.tolist()}) does not reproduce its cap with any of "
                   f"{tried} reference vertices: best vertex error {best_err:.3g} of the bbox diagonal "
                   f"(degenerate base patch geometry?)")
            raise DecompositionError(msg, where={"extrusion": j, "error": best_err})
        records.append(rec)
        Bn = res.mesh
        ext = np.concatenate([res.cap_faces, res.loop.faces])
        owner = np.r_[owner, np.full(len(res.loop.faces), -1, dtype=np.int64)]
        was = owner[ext]
        for p, c in zip(*(a.tolist() for a in np.unique(was[was >= 0], return_counts=True))):
            owned[p] -= c
            if not owned[p]:
                del owned[p], states[p]
                memory.pop(p, None)
                index.pop(p, None)
        owner[ext] = j
        owned[j] = len(ext)
        cap = np.asarray(res.cap_faces)
        kinds, inside = np.unique(kind[cap], return_counts=True)
        for k, c in zip(kinds.tolist(), inside.tolist()):
            if c < size[k]:
                kind[cap[kind[cap] == k]] = len(history)
                history.append(history[k] | {j})
                size[k] -= c
                size.append(c)
            else:
                history[k].add(j)
        kind = np.r_[kind, np.full(len(res.loop.faces), len(history), dtype=np.int64)]
        history.append({j})
        size.append(len(res.loop.faces))
        born = np.r_[born, np.full(len(res.cap_rail), j, dtype=np.int64)]
        copied = np.r_[copied, res.outer_rail]
        steps_sel.append(sel_nodes)
        infos.append(Extrusion(j, base, int(ref_b), np.asarray(res.loop.faces), parents, sel_faces,
                               continuation, col.area))
        prev_cap = np.sort(res.cap_faces)
        prev_ref = int(res.cap_rail[np.flatnonzero(res.outer_rail == ref_b)[0]])
        B, psi, phi = Bn, psi_n, phi_n
        state(j, np.sort(ext), ref_b)

    used = {s.pref for sels in steps_sel for s in sels}
    steps = tuple(Step(sels, j - 1, j if j in used else None) for j, sels in enumerate(steps_sel, start=1))
    cb = Codebook(records_checksum(records)[7:], len(records))
    if complete:
        head = Header(version, SeedDirective("pillow"), cb)
    else:
        sm = seed_obj.mesh
        head = Header(version, SeedDirective("mesh", _ex.mesh_checksum(sm)[7:], tuple(seed_obj.faces), seed_obj.ref), cb)
    dec = Decomposition(Program(head, steps), records, seed_obj, tuple(infos), psi, phi, complete, mesh, B,
                        None if complete else seed_obj.mesh, reason, tuple(collapses))
    if verify:
        # ``B`` is the executor's mesh: the loop above ran its state machine (the same ``select``,
        # ``remember`` and ``apply_extrusion`` calls on the same arguments), so no second build
        cmp = compare_meshes(mesh, B, psi, phi)
        if not cmp["exact"]:
            raise DecompositionError(f"the program does not rebuild the mesh: {cmp}", where=cmp)
    return dec

"""Whole-mesh decomposition of an FEQ mesh into a TEE program (the paper's
"From Features to Extrusion Sequences").

Pass 1 (analysis, :mod:`teemesh.decomposition.analysis`): repeatedly pick a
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

Pass 2 (synthesis, :mod:`teemesh.decomposition.synthesize`): walk the extrusions in reverse collapse order (a
topological order of the extrusion DAG) while running the executor's state
machine on the rebuilt mesh (:func:`teemesh.tee.execute.remember`,
:func:`teemesh.tee.execute.select`, ``apply_extrusion``), keeping a face and
vertex correspondence between the analysed mesh at each stage and the
rebuilt one. For each extrusion:

- base patch == previous cap -> a continuation (reference vertex = cap copy
  of the previous one, which the executor also uses);
- otherwise, per parent ``p`` (the extrusion that last produced the faces:
  its cap or loop faces), the selections of :func:`teemesh.decomposition.encode.encode_faces`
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
  :data:`~teemesh.decomposition.synthesize.DRIFT` (rounding compounds along long chains of extrusions), the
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

import numpy as np

from ..arrays import unique_ints
from ..checksums import sha256_hex
from ..errors import CollapseError, InvalidMeshError, NotDiskError
from ..geometry.records import records_checksum
from ..mesh.extrude import collapse, patch_boundary
from ..mesh.feq import check_feq
from ..mesh.halfedge import QuadMesh
from ..mesh.loops import face_loops, loop_sides
from ..tee import execute as _ex
from ..tee.header import VERSION
from ..tee.nodes import Codebook, Header, Program, Step
from .analysis import Collapse, is_pillow, kept_side, quad_areas, search
from .chain import ChainStep, mesh_chain
from .compare import compare_meshes
from .dag import ExtrusionDAG
from .result import Decomposition, DecompositionError, Variant, error_message
from .synthesize import synthesize

__all__ = ["decompose"]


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
        fmap = col.face_map
        keep = fmap >= 0
        new = np.full(int(keep.sum()), -1, dtype=np.int64)
        new[fmap[keep]] = ids[keep]
        ids = new
    return label, cap_ref


def _replay(mesh: QuadMesh, order, label: np.ndarray, cap_ref: dict) -> list:
    """Collapse ``mesh`` in the reverse of the build order ``order`` (DAG nodes); returns the
    collapses in collapse order. Extrusion ``k``'s loop is the face loop made of the faces
    labelled ``k``; its cap side is the side holding ``cap_ref[k]``."""
    cur, ids, out, chain = mesh, np.arange(mesh.n_faces), [], mesh_chain(mesh)
    for k in reversed(order):
        want = np.sort(np.flatnonzero(label[ids] == k))
        loops = face_loops(cur)
        lp = None
        for i in unique_ints(loops.face_loops[want[0]]) if len(want) else ():
            cand = loops.loop(int(i))
            if np.array_equal(unique_ints(cand.faces), want) and len(cand.faces) == len(want):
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
        rail = kept_side(side)
        col = collapse(cur, lp, keep=rail)
        base = col.face_map[S]
        patch_boundary(col.mesh, base)
        out.append(Collapse(chain, len(chain), lp, side, S, np.sort(base), float(quad_areas(cur)[S].sum()),
                            (cur.n_vertices, cur.n_faces)))
        chain.push(ChainStep(lp, rail), col.mesh)
        new = np.full(col.mesh.n_faces, -1, dtype=np.int64)
        keep = col.face_map >= 0
        new[col.face_map[keep]] = ids[keep]
        cur, ids = col.mesh, new
    if not is_pillow(cur):
        raise DecompositionError(f"order {list(order)}: the collapses do not end at the pillow")
    return out


def _same_seed(a, b) -> bool:
    """Whether two :class:`teemesh.tee.execute.Seed` are the same mesh, start faces and reference vertex."""
    return (np.array_equal(a.mesh.F, b.mesh.F) and np.array_equal(a.mesh.V, b.mesh.V) and a.faces == b.faces
            and a.ref == b.ref)


def decompose(mesh: QuadMesh | tuple, seed: int = 0, *, orders: int = 1, partial: bool = False, verify: bool = True,
              max_backtracks: int = 64, collapse_order: str = "area", version: str = VERSION,
              root_face: int | None = None) -> Decomposition:
    """Decompose a closed FEQ quad mesh into a TEE program that rebuilds it.

    Parameters
    ----------
    mesh : QuadMesh, or (V, F) arrays as :func:`~teemesh.mesh.io.read_mesh` returns them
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
        depends on the connectivity alone (:mod:`teemesh.decomposition.analysis`).
    root_face : int, optional
        A face that is never collapsed (:func:`~teemesh.decomposition.analysis.search`): the
        program then starts on the pillow that holds it. Meshes of one family decomposed with the
        same root (a hand's wrist end: :attr:`teemesh.datasets.Family.root_face`) start on
        pillows of the same place and shape, so a program built on another one of them, such as
        a codebook's family seed, keeps its shape.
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
    report = check_feq(mesh.V, mesh.F) if isinstance(mesh, QuadMesh) else check_feq(*mesh)
    if not report.feq and (not partial or report.mesh is None and not isinstance(mesh, QuadMesh)):
        v = report.violation
        raise DecompositionError(f"the mesh is not FEQ: {v.message}", where=dict(v.where),
                                 hint="decomposition needs a closed genus-0 FEQ quad mesh")
    mesh = report.mesh if report.mesh is not None else mesh
    if root_face is not None and (isinstance(root_face, bool) or not isinstance(root_face, (int, np.integer))
                                  or not 0 <= root_face < mesh.n_faces):
        raise DecompositionError(f"the root face {root_face!r} is not a face of the mesh", where={"root_face": root_face},
                                 hint=f"give a face id from 0 to {mesh.n_faces - 1}")

    # pass 1
    collapses, stuck = search(mesh, max_backtracks, strict=report.feq, order=collapse_order, keep=root_face)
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
    dec = synthesize(mesh, list(collapses), complete, reason, verify, version)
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
                d = synthesize(mesh, cols, True, None, verify, version)
                dec.variants.append(_share_codebook(dec, order, d, verify))
            except (DecompositionError, CollapseError, InvalidMeshError, NotDiskError) as e:
                dec.variants.append(Variant(order, None, [], None, None, None, (), error=error_message(e)))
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
        if not _same_seed(v.seed, dec.seed):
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
    head = Header(h.version, h.seed, Codebook(sha256_hex(records_checksum(records)), len(records)))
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
    if not _same_seed(d.seed, dec.seed) or any(records_checksum([r]) != records_checksum([dec.codebook[order[k] - 1]])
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

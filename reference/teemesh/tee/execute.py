"""The TEE executor: run a checked program on the geometry layer (SPEC.md section 9).

State: the mesh, the current base patch with its reference vertex, and the
remembered extrusions. Extrusion 0 is the seed: its extended base patch is
the seed mesh minus the start patch (a disk on a genus-0 seed), mapped with
the start reference vertex at ``(1, 0)``. Each step

1. takes its base patch: the seed's start patch (first step), the previous
   cap (continuation; the reference vertex is the cap copy of the previous
   one, so the orientation is kept), or the union of the faces its selections
   pick (:func:`select`: the centres inside each selection's last loop, placed
   by zoom, in its remembered map, regularised to a disk as SPEC.md 11.1
   says; the union likewise); a selected patch's reference vertex is the
   boundary vertex, among those of the first selection's remembered patch
   that holds one, whose (u, v) there is nearest the first point of that
   selection's last loop (ties: the lowest vertex id);
2. applies codebook record ``k`` (:func:`teemesh.geometry.records.apply_extrusion`);
3. when remembered, stores the extended base patch (cap and loop faces) with
   its harmonic map, the reference vertex at ``(1, 0)``.

Face ids never change after they are made (extrusion only appends), so a
remembered patch stays valid. Every failure is a :class:`BuildError` whose
diagnostic points at the step's ``E<k>`` token (or the selection).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .. import background
from ..arrays import unique_ints
from ..checksums import sha256_hex, sha256_tag
from ..errors import TeemeshError
from ..geometry.generic import zoom_points
from ..geometry.harmonic import combinatorial_patch, parametrize_patch
from ..geometry.records import ExtrusionRecord, place_record, placed_result, prepare_placement
from ..geometry.selection import largest_filled_component, select_faces
from ..mesh.extrude import ExtrusionRails, patch_boundary
from ..mesh.halfedge import QuadMesh
from ..mesh.loops import FaceLoop
from ..mesh.shapes import cube, pillow
from .diagnostics import Diagnostic, Pos
from .limits import DEFAULT_LIMITS, Limits
from .nodes import Program
from .plan import plan

__all__ = ["SELECTION_MAPS", "BuildError", "BuildResult", "BuiltStep", "Remembered", "Seed", "builtin_seed",
           "mesh_checksum", "portable_program", "remember", "remember_rows", "select", "build", "build_steps"]

#: The selection map of each TEE version (SPEC.md 11.1): ``"combinatorial"``
#: (:func:`teemesh.geometry.harmonic.combinatorial_map`, connectivity alone) or
#: ``"harmonic"`` (TEE 1.0: :func:`teemesh.geometry.harmonic.parametrize_patch`
#: of the patch's positions).
SELECTION_MAPS = {"1.0": "harmonic", "1.1": "combinatorial"}


class BuildError(TeemeshError):
    """A program that checks but cannot be built; ``diagnostic`` says where and why."""

    code = "TEE-BUILD"

    def __init__(self, diagnostic: Diagnostic):
        super().__init__(f"{diagnostic.line}:{diagnostic.col}: error[{diagnostic.code}]: {diagnostic.message}",
                         hint=diagnostic.hint)
        self.diagnostic = diagnostic


def _fail(code: str, message: str, pos: Pos | None, hint: str | None = None) -> BuildError:
    line, col = (pos.line, pos.col) if pos is not None else (1, 1)
    return BuildError(Diagnostic(code, message, line, col, hint))


@dataclass(frozen=True)
class Seed:
    """Where a program starts: a closed genus-0 mesh, a start patch and its reference vertex."""

    mesh: QuadMesh
    faces: tuple[int, ...]
    ref: int


def builtin_seed(kind: str) -> Seed:
    """``cube``: :func:`teemesh.mesh.cube`, start face 1 (the top), reference vertex 4;
    ``pillow``: :func:`teemesh.mesh.pillow`, start face 0, reference vertex 0."""
    if kind == "cube":
        return Seed(cube(), (1,), 4)
    if kind == "pillow":
        return Seed(pillow(), (0,), 0)
    raise ValueError(f"no built-in seed {kind!r}")


def mesh_checksum(mesh: QuadMesh) -> str:
    """``sha256:<hex>`` of ``b"teemesh-mesh/1 <n> <m>\\n"``, then ``V`` as
    little-endian float64 and ``F`` as little-endian int64, row-major."""
    h = hashlib.sha256(f"teemesh-mesh/1 {mesh.n_vertices} {mesh.n_faces}\n".encode())
    h.update(np.ascontiguousarray(mesh.V, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(mesh.F, dtype="<i8").tobytes())
    return sha256_tag(h.hexdigest())


def portable_program(program: Program, records: list, seed: Seed) -> Program:
    """``program`` with the ``%codebook`` of ``records`` and a ``%seed mesh`` naming ``seed``'s
    geometry, start faces and reference vertex, so that the program, codebook and seed files alone
    rebuild the mesh."""
    from dataclasses import replace

    from ..geometry.records import records_checksum
    from .nodes import Codebook
    from .nodes import Seed as SeedDirective

    cb = Codebook(sha256_hex(records_checksum(records)), len(records))
    sd = SeedDirective("mesh", sha256_hex(mesh_checksum(seed.mesh)), tuple(int(f) for f in seed.faces),
                       int(seed.ref))
    return replace(program, header=replace(program.header, codebook=cb, seed=sd))


@dataclass(frozen=True)
class Remembered:
    """A remembered extended base patch and its harmonic map.

    Attributes
    ----------
    faces : (q,) int64
        Global face ids, sorted (the rows of ``F``).
    ids : (k,) int64
        Global vertex id of each local vertex.
    F : (q, 4) int64
        Local quads.
    uv : (k, 2) float64
    uv_centres : (q, 2) float64
    mesh : QuadMesh, optional
        The open patch (any positions) that its map validated, when the map built one.
    """

    faces: np.ndarray
    ids: np.ndarray
    F: np.ndarray
    uv: np.ndarray
    uv_centres: np.ndarray
    mesh: QuadMesh | None = field(default=None, repr=False, compare=False)

    @cached_property
    def patch(self) -> QuadMesh:
        """The patch as an open :class:`QuadMesh` at ``(u, v, 0)`` (built once; selections read its
        connectivity): a copy of :attr:`mesh`, the patch the map validated, when it is given."""
        V = np.c_[self.uv, np.zeros(len(self.uv))]
        return QuadMesh(V, self.F, closed=False) if self.mesh is None else self.mesh.copy_with(V)

    @cached_property
    def centres_by_y(self) -> np.ndarray:
        """The face centres' order by ``v`` (:func:`~teemesh.geometry.selection.points_in_loop`'s
        sort, kept: a patch is selected on by many steps)."""
        return np.argsort(self.uv_centres[:, 1], kind="stable")


def remember(mesh: QuadMesh, faces: np.ndarray, ref: int, *, selection_map: str = "combinatorial") -> Remembered:
    """Remember the patch ``faces`` of ``mesh``: its selection map with ``ref`` at ``(1, 0)``.

    Parameters
    ----------
    mesh : QuadMesh
    faces : (q,) int
        A disk of faces (an extended base patch, or the seed minus its start patch).
    ref : int
        A vertex on the patch boundary.
    selection_map : {"combinatorial", "harmonic"}
        A value of :data:`SELECTION_MAPS`: TEE 1.1's map of the patch's
        connectivity (the positions are not read), or TEE 1.0's harmonic map
        of its positions.

    Raises
    ------
    TeemeshError
        When the patch cannot be mapped.
    """
    faces = np.sort(np.asarray(faces, dtype=np.int64))
    rows = mesh.F[faces]
    return remember_rows(faces, rows, ref, positions=mesh.V[unique_ints(rows)] if selection_map == "harmonic" else None,
                         selection_map=selection_map)


def remember_rows(faces: np.ndarray, rows: np.ndarray, ref: int, *, positions=None,
                  selection_map: str = "combinatorial") -> Remembered:
    """:func:`remember` from the patch's own rows, without the mesh.

    Parameters
    ----------
    faces : (q,) int64, sorted
    rows : (q, 4) int64
        ``F[faces]`` of the mesh the patch is remembered in (global vertex ids).
    ref : int
    positions : (k, 3) float64, optional
        For ``"harmonic"``: the positions of the patch's vertices, ``np.unique(rows)`` in order.
    selection_map : {"combinatorial", "harmonic"}
    """
    ids, local = np.unique(rows, return_inverse=True)
    Fp = local.reshape(len(faces), 4).astype(np.int64)
    r = int(np.searchsorted(ids, ref))
    mesh = None
    if selection_map == "combinatorial":
        pm, mesh = combinatorial_patch(Fp, ref=r)
    elif selection_map == "harmonic":
        pm = parametrize_patch(np.asarray(positions, dtype=np.float64), Fp, ref=r)
    else:
        raise ValueError(f"selection_map must be one of {sorted(set(SELECTION_MAPS.values()))}, got {selection_map!r}")
    return Remembered(faces, ids, Fp, np.asarray(pm.uv), np.asarray(pm.uv_centres), mesh)


@dataclass(frozen=True)
class BuiltStep(ExtrusionRails):
    """What one extrusion of a build made, without the mesh (see :class:`teemesh.mesh.extrude.ExtrusionResult`).

    Attributes
    ----------
    loop : FaceLoop
        The new face loop; ``rail_a`` the outer rail, ``rail_b`` its cap copy.
    cap_faces : (p,) int64
    """

    loop: FaceLoop
    cap_faces: np.ndarray


@dataclass(frozen=True)
class BuildResult:
    """The built mesh and, in order, what every extrusion made (the intermediate meshes are
    not kept: :func:`build_steps` yields them one at a time)."""

    mesh: QuadMesh
    steps: tuple[BuiltStep, ...]


def select(mesh: QuadMesh, memory: dict, selections, pos: Pos | None = None) -> tuple[np.ndarray, int]:
    """A step's base patch and reference vertex from its selections (SPEC.md section 11).

    Each selection picks the faces of its remembered patch whose centre lies
    inside its last loop, placed by :func:`teemesh.geometry.generic.zoom_points`
    (no centre inside: the face nearest the loop's vertex centroid; not a disk:
    its largest component with holes filled, :func:`select_faces` with
    ``regularise``); the base patch is their union, regularised the same way on
    the mesh. The reference vertex is the boundary vertex, among those of the
    first selection's patch that holds one, whose (u, v) there is nearest the
    first point of that selection's last loop (ties: the lowest id); when no
    selection's patch holds one, the lowest-id boundary vertex.

    Parameters
    ----------
    mesh : QuadMesh
        The mesh being built.
    memory : dict
        Extrusion number -> :class:`Remembered`.
    selections : sequence of teemesh.tee.nodes.Selection
    pos : Pos, optional
        Where to report a failure.

    Returns
    -------
    faces : (p,) int64, sorted
    ref : int

    Raises
    ------
    BuildError
        ``TEE-E090`` (a regularised selection is no disk; not on a disk patch) or
        ``TEE-E091`` (the regularised union is no disk: it covers the whole mesh).
    """
    chosen = []
    for sel in selections:
        rem = memory[sel.pref]
        try:
            local = select_faces(rem.uv, rem.F, zoom_points(sel.loops), uv_centres=rem.uv_centres,
                                 validate=not sel.zoom, regularise=True, patch=rem.patch, by_y=rem.centres_by_y)
        except TeemeshError as e:
            raise _fail("TEE-E090", f"gp P{sel.pref} sv ...: {e.message}", sel.pos or pos,
                        "the loop must enclose the centres of a disk of faces of that extrusion") from None
        chosen.append(rem.faces[local])
    faces = unique_ints(np.concatenate(chosen))
    try:
        faces, bnd = patch_boundary(mesh, faces)
    except TeemeshError:
        try:
            faces, bnd = patch_boundary(mesh, largest_filled_component(mesh, faces))
        except TeemeshError as e:
            raise _fail("TEE-E091", f"the selected faces are not a disk: {e.message}", pos,
                        "the selections must not cover the whole mesh") from None
    boundary = unique_ints(mesh.tail(bnd))
    for sel in selections:
        rem = memory[sel.pref]
        cand = boundary[np.isin(boundary, rem.ids)]
        if len(cand):
            break
    else:
        # every selected face was extruded again since it was remembered: no (u, v) to compare
        return faces, int(boundary[0])
    start = zoom_points(sel.loops)[0]
    d = np.linalg.norm(rem.uv[np.searchsorted(rem.ids, cand)] - start, axis=1)
    return faces, int(cand[np.flatnonzero(d == d.min())[0]])


def build(program: Program, codebook: list[ExtrusionRecord], seed: Seed | None = None, *,
          limits: Limits = DEFAULT_LIMITS) -> BuildResult:
    """Run a program that passed :func:`teemesh.tee.check`.

    Parameters
    ----------
    program : Program
    codebook : list of ExtrusionRecord
        Record ``k`` is applied by ``E<k>``.
    seed : Seed, optional
        Required for ``%seed mesh`` (its mesh must have the directive's
        checksum; the directive's faces and reference vertex are used). For
        ``%seed cube`` / ``pillow`` a given seed replaces the built-in one,
        which applies the program to a patch of an existing mesh.
    limits : Limits
        ``max_output_faces`` (``TEE-E084``) and ``max_build_work`` (``TEE-E086``) are enforced here.

    Returns
    -------
    BuildResult
        Always a closed, edge- and vertex-manifold quad mesh. Only the last
        mesh is kept (memory linear in its size).

    Raises
    ------
    BuildError
    """
    mesh, done = None, []
    for mesh, res in build_steps(program, codebook, seed, limits=limits):
        if res is not None:
            done.append(BuiltStep(res.loop, res.cap_faces))
    return BuildResult(mesh, tuple(done))


def build_steps(program: Program, codebook: list[ExtrusionRecord], seed: Seed | None = None, *,
                limits: Limits = DEFAULT_LIMITS, choose=None):
    """:func:`build` one step at a time: yields ``(seed mesh, None)``, then ``(mesh, ExtrusionResult)``
    after each extrusion (``mesh is result.mesh``). Arguments and errors as :func:`build`; an error is
    raised when the generator reaches the failing step. A remembered patch is dropped after the last
    selection that reads it.

    ``choose(i, placement) -> int``, when given, picks the record of step ``i`` (0-based) in place
    of the program's ``E<k>``, from the step's :class:`teemesh.geometry.records.Placement` (an
    encoder's hook: :func:`teemesh.codebook.assign.closed_loop_extrusions`)."""
    head = program.header
    if head.version not in SELECTION_MAPS:
        raise _fail("TEE-E022", f"unsupported TEE version {head.version}", head.version_pos,
                    f"write %TEE {max(SELECTION_MAPS)}")
    smap = SELECTION_MAPS[head.version]
    if head.seed.kind == "mesh":
        if seed is None:
            raise _fail("TEE-E094", "%seed mesh needs the base mesh", head.seed.pos, "pass --seed MESH")
        if mesh_checksum(seed.mesh) != sha256_tag(head.seed.sha256):
            raise _fail("TEE-E094", "the base mesh's checksum differs from %seed mesh", head.seed.pos)
        seed = Seed(seed.mesh, tuple(head.seed.faces), int(head.seed.ref))
    elif seed is None:
        seed = builtin_seed(head.seed.kind)
    mesh = seed.mesh
    try:
        start, bnd = patch_boundary(mesh, np.asarray(seed.faces, dtype=np.int64))
        if seed.ref not in set(mesh.tail(bnd).tolist()):
            raise _fail("TEE-E094", f"the reference vertex {seed.ref} is not on the start patch boundary",
                        head.seed.pos)
        rest = np.setdiff1d(np.arange(mesh.n_faces), start)
        memory = {0: remember(mesh, rest, seed.ref, selection_map=smap)}
    except TeemeshError as e:
        if isinstance(e, BuildError):
            raise
        raise _fail("TEE-E094", f"bad seed: {e.message}", head.seed.pos) from None
    patch, ref = start, seed.ref
    steps = list(plan(program))
    last_use = {}                               # extrusion -> index of the last step that selects on it
    for i, step in enumerate(steps):
        for sel in step.selections:
            last_use[sel.pref] = i
    # each extrusion adds at least 4 faces: refuse at once what cannot fit max_build_work
    bound = np.cumsum(mesh.n_faces + 4 * np.arange(len(steps), dtype=np.float64))
    over = np.flatnonzero(bound > limits.max_build_work)
    if len(over):
        raise _fail("TEE-E086", f"{len(steps)} extrusions on a {mesh.n_faces}-face seed take at least "
                    f"{int(bound[-1])} face-steps (max_build_work = {limits.max_build_work})", steps[over[0]].pos)
    work = 0
    yield mesh, None
    for i, step in enumerate(steps):
        work += mesh.n_faces
        if work > limits.max_build_work:
            raise _fail("TEE-E086", f"building takes more than max_build_work = {limits.max_build_work} "
                        "face-steps", step.pos)
        if choose is None and step.extrusion >= len(codebook):
            raise _fail("TEE-E060", f"E{step.extrusion}: the codebook has {len(codebook)} records", step.pos)
        if step.base == "selection":
            patch, ref = select(mesh, memory, step.selections, step.pos)
        k = step.extrusion
        remembering = []

        def extruded(res, ref=ref, small=len(patch) < background.SMALL_FACES):
            # TEE 1.1's map reads the connectivity alone: remembered while the cap is placed
            if step.remember and smap == "combinatorial":
                remembering.append(background.submit(remember, res.mesh, res.extended_faces, ref, inline=small))

        try:
            placement = prepare_placement(mesh, patch, ref, extruded=extruded)
            if choose is not None:
                k = int(choose(i, placement))
            res = placed_result(placement, place_record(placement, codebook[k]))
        except TeemeshError as e:
            raise _fail("TEE-E092", f"E{k} cannot be applied: {e.message}", step.pos) from None
        if res.mesh.n_faces > limits.max_output_faces:
            raise _fail("TEE-E084", f"the mesh would have {res.mesh.n_faces} faces "
                        f"(max_output_faces = {limits.max_output_faces})", step.pos)
        mesh = res.mesh
        if step.remember:
            try:
                memory[step.number] = (remembering[0].result() if remembering else
                                       remember(mesh, res.extended_faces, ref, selection_map=smap))
            except TeemeshError as e:
                raise _fail("TEE-E092", f"extrusion {step.number} cannot be remembered: {e.message}", step.pos) from None
        for n in [n for n in memory if last_use.get(n, -1) <= i]:
            del memory[n]
        patch = res.cap_faces
        ref = int(res.cap_rail[np.flatnonzero(res.outer_rail == ref)[0]])
        yield mesh, res

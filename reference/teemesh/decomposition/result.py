"""What :func:`teemesh.decomposition.decompose` returns: the decomposition, its
extrusions and its programs (one :class:`Variant` per extrusion order), and
the error it raises."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import TeemeshError
from ..mesh.halfedge import QuadMesh
from ..tee import execute as _ex
from ..tee.nodes import Program
from ..tee.writer import write
from .dag import ExtrusionDAG

__all__ = ["DecompositionError", "Extrusion", "Decomposition", "Variant", "error_message"]


class DecompositionError(TeemeshError):
    """The mesh cannot be decomposed (not FEQ, no collapsible leaf, or a step
    that cannot be encoded); ``where`` names the loops / faces involved."""

    code = "TM-DECOMPOSE"

    def __init__(self, message: str, *, where: dict | None = None, hint: str | None = None):
        super().__init__(message, hint=hint)
        self.where = where or {}


def error_message(e: Exception) -> str:
    """The message of a :class:`~teemesh.errors.TeemeshError` (without its code), else ``str(e)``."""
    return getattr(e, "message", str(e))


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


@dataclass(kw_only=True)
class Decomposition:
    """What :func:`~teemesh.decomposition.decompose` returns (fields by keyword only).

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
    dag: ExtrusionDAG | None = field(default=None, repr=False)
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

"""The TEE syntax tree: frozen dataclasses.

Positions (``pos`` and friends, :class:`~teemesh.tee.diagnostics.Pos` or
``None``) are kept for diagnostics but excluded from equality, so that
``parse(write(p)).program == p``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .diagnostics import Pos

__all__ = ["Codebook", "Seed", "Header", "Selection", "Step", "Program", "SEED_KINDS"]

SEED_KINDS = ("cube", "pillow", "mesh")


def _pos(default=None):
    return field(default=default, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Codebook:
    """``%codebook sha256:<sha256> <size>``.

    Attributes
    ----------
    sha256 : str
        64 lowercase hexadecimal digits (without the ``sha256:`` prefix).
    size : int
        Number of records K; valid ``E<k>`` have ``0 <= k < K``.
    """

    sha256: str
    size: int
    pos: Pos | None = _pos()
    size_pos: Pos | None = _pos()


@dataclass(frozen=True, slots=True)
class Seed:
    """``%seed cube``, ``%seed pillow`` or ``%seed mesh sha256:<h> faces <f>... ref <v>``.

    Attributes
    ----------
    kind : str
        One of :data:`SEED_KINDS`.
    sha256 : str or None
        Checksum of the external base mesh (``mesh`` only).
    faces : tuple of int
        Start-patch faces of the base mesh, in file order (``mesh`` only).
    ref : int or None
        Reference vertex (``mesh`` only).
    """

    kind: str
    sha256: str | None = None
    faces: tuple[int, ...] = ()
    ref: int | None = None
    pos: Pos | None = _pos()
    face_pos: tuple[Pos, ...] = _pos(())


@dataclass(frozen=True, slots=True)
class Header:
    """The directives: ``%TEE`` version, optional codebook, seed.

    In a :class:`Program` ``version`` and ``seed`` are never ``None``;
    :func:`teemesh.tee.syntax.parse_partial` may leave them ``None``.
    """

    version: str | None
    seed: Seed | None
    codebook: Codebook | None = None
    version_pos: Pos | None = _pos()


@dataclass(frozen=True, slots=True)
class Selection:
    """``gp P<pref> sv <ids>... (sv <ids>...)*``: closed loops on the generic extrusion.

    Attributes
    ----------
    pref : int
        Number of the remembered extrusion to select from (0: the seed).
    ids : tuple of int
        Generic-extrusion ids of the first loop, written without repeating its start.
    zoom : tuple of tuple of int
        The later ``sv`` loops (SPEC.md section 11.2): each is placed in the
        window of the loop before it, and only the last loop of the selection
        selects faces. Empty for a single-loop selection.
    """

    pref: int
    ids: tuple[int, ...]
    zoom: tuple[tuple[int, ...], ...] = ()
    pos: Pos | None = _pos()
    pref_pos: Pos | None = _pos()
    id_pos: tuple[Pos, ...] = _pos(())
    zoom_pos: tuple[tuple[Pos, ...], ...] = _pos(())

    @property
    def loops(self) -> tuple[tuple[int, ...], ...]:
        """Every loop in order: ``(ids,) + zoom``."""
        return (self.ids,) + self.zoom

    @property
    def loop_pos(self) -> tuple[tuple[Pos, ...], ...]:
        """Positions of the ids of each loop (empty tuples when unknown)."""
        return (self.id_pos,) + (self.zoom_pos if len(self.zoom_pos) == len(self.zoom) else ((),) * len(self.zoom))


@dataclass(frozen=True, slots=True)
class Step:
    """``selection* E<extrusion> (P<remember> Re)?``: one extrusion.

    Attributes
    ----------
    selections : tuple of Selection
        Empty for a continuation (extrude the previous cap, or the seed's
        start patch for the first step).
    extrusion : int
        Codebook index ``k`` of ``E<k>``.
    remember : int or None
        ``n`` of a following ``P<n> Re``.
    """

    selections: tuple[Selection, ...]
    extrusion: int
    remember: int | None = None
    pos: Pos | None = _pos()
    remember_pos: Pos | None = _pos()


@dataclass(frozen=True, slots=True)
class Program:
    """A syntactically valid TEE file."""

    header: Header
    steps: tuple[Step, ...]

    @property
    def n_extrusions(self) -> int:
        """Number of steps (extrusions are numbered 1..n)."""
        return len(self.steps)

"""What each step extrudes: the interface between checker and executor.

:func:`plan` turns a valid :class:`~teemesh.tee.nodes.Program` into one
:class:`PlannedStep` per extrusion (SPEC.md section 5.1). An executor walks
the plan with a database of remembered extrusions: for ``base == "start"``
it extrudes the seed's start patch with the seed's reference vertex; for
``"cap"`` the cap of extrusion ``number - 1``, keeping its orientation; for
``"selection"`` the union of the faces each selection picks from its
remembered extrusion's extended base patch (extrusion 0: the seed minus its
start patch).
It then stores the result under ``number`` when ``remember`` is true.
Executor errors are reported as diagnostics at ``PlannedStep.pos``.
"""

from __future__ import annotations

from dataclasses import dataclass

from .diagnostics import Pos
from .nodes import Program, Selection

__all__ = ["PlannedStep", "plan"]


@dataclass(frozen=True, slots=True)
class PlannedStep:
    """One extrusion of a program, with its base patch resolved.

    Attributes
    ----------
    number : int
        1, 2, ... in program order.
    extrusion : int
        Codebook index ``k``.
    base : str
        ``"start"`` (seed start patch), ``"cap"`` (cap of ``number - 1``) or
        ``"selection"``.
    selections : tuple of Selection
        The loops whose selected faces are united (``base == "selection"``).
    remember : bool
        Store this extrusion under ``number`` for later ``gp P<number>``.
    pos : Pos or None
        Position of the ``E<k>`` token.
    """

    number: int
    extrusion: int
    base: str
    selections: tuple[Selection, ...]
    remember: bool
    pos: Pos | None


def plan(program: Program) -> tuple[PlannedStep, ...]:
    """The steps of a program that passed :func:`teemesh.tee.check`."""
    out = []
    for n, step in enumerate(program.steps, start=1):
        base = "selection" if step.selections else ("start" if n == 1 else "cap")
        out.append(PlannedStep(n, step.extrusion, base, step.selections, step.remember == n, step.pos))
    return tuple(out)

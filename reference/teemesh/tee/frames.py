"""The meshes a TEE program goes through, step by step: the seed's, then one
per extrusion, with the newest loop and cap of each (for construction strips)."""

from __future__ import annotations

from .execute import build_steps
from .plan import plan

__all__ = ["program_frames", "iter_frames"]


def program_frames(program, codebook, seed=None):
    """The meshes a program goes through: the seed's, then one per extrusion.

    Parameters
    ----------
    program : teemesh.tee.nodes.Program
        A checked program.
    codebook : list of ExtrusionRecord
    seed : teemesh.tee.execute.Seed, optional

    Returns
    -------
    meshes : list of QuadMesh
    new_faces, cap_faces : list of (k,) int64 or None
        Per frame, the newest loop's faces and cap (``None`` for the seed).
    labels : list of str
        ``"seed"``, then ``"<step> E<k>"``.

    Raises
    ------
    teemesh.tee.execute.BuildError
    """
    frames = list(iter_frames(program, codebook, seed))
    return tuple(list(col) for col in zip(*frames))


def iter_frames(program, codebook, seed=None, keep=None):
    """:func:`program_frames` one frame at a time, ``(mesh, new_faces, cap_faces, label)``, only the
    frames whose index (0 = the seed) is in ``keep`` (default all); the meshes in between are not kept.
    The whole program is built (a build error is raised even after the last kept frame)."""
    steps = plan(program)
    for i, (mesh, res) in enumerate(build_steps(program, codebook, seed)):   # %seed mesh without a seed raises
        if keep is not None and i not in keep:
            continue
        if res is None:
            yield mesh, None, None, "seed"
        else:
            yield mesh, res.loop.faces, res.cap_faces, f"{i} E{steps[i - 1].extrusion}"

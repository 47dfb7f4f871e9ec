"""Feature completion (the paper's third contribution; ``teemesh complete``).

The user picks a base patch on an existing FEQ mesh (faces forming a disk,
and a reference vertex on its boundary); the model writes a program whose
first extrusion starts there, and the program is run on that patch, as
``teemesh build --on`` does (:class:`teemesh.tee.execute.Seed`), e.g. to grow
a finger on a palm. Several constrained samples are drawn at once and the
first that builds into an FEQ mesh is kept. The program written out names
the mesh with ``%seed mesh sha256:... faces ... ref ...``, so it rebuilds on
that mesh alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import LearnError

__all__ = ["Completion", "base_patch", "complete"]


@dataclass
class Completion:
    """Outcome of :func:`complete`.

    Attributes
    ----------
    mesh : QuadMesh or None
        The edited mesh (FEQ), None when no attempt built.
    text : str or None
        The program that built it, with a ``%seed mesh`` header.
    attempts : list of SampleResult
        Every sample drawn, in order (failures keep text and error).
    faces : tuple of int
    ref : int
    """

    mesh: object
    text: str | None
    attempts: list
    faces: tuple
    ref: int


def base_patch(mesh, faces, ref: int | None = None) -> tuple[tuple[int, ...], int]:
    """Check a user's base patch: ``(faces, reference vertex)``.

    Parameters
    ----------
    mesh : QuadMesh
    faces : sequence of int
        Distinct face ids forming a disk of ``mesh`` (not the whole mesh).
    ref : int, optional
        A vertex on the patch boundary; default: the first of its boundary cycle.

    Raises
    ------
    LearnError
        Unknown or repeated faces, faces that are not a disk, a reference
        vertex not on the boundary.
    """
    from ..errors import TeemeshError
    from ..mesh.extrude import patch_boundary

    faces = tuple(int(f) for f in faces)
    if not faces:
        raise LearnError("no faces given", hint="pass --faces F,F,... (face ids of the base patch)")
    bad = [f for f in faces if not 0 <= f < mesh.n_faces]
    if bad:
        raise LearnError(f"face {bad[0]} is not on the mesh (it has {mesh.n_faces} faces)",
                         hint=f"face ids are 0..{mesh.n_faces - 1}")
    if len(set(faces)) != len(faces):
        raise LearnError("a face is listed twice", hint="list each face of the base patch once")
    try:
        _, bnd = patch_boundary(mesh, np.asarray(faces, dtype=np.int64))
    except TeemeshError as e:
        raise LearnError(f"the faces {','.join(map(str, faces[:8]))}{'...' if len(faces) > 8 else ''} are not a "
                         f"disk: {e.message}", hint="pick connected faces without holes, not the whole mesh") from None
    ring = [int(v) for v in mesh.tail(bnd)]
    if ref is None:
        return faces, ring[0]
    if int(ref) not in ring:
        shown = ", ".join(map(str, ring[:8])) + (" ..." if len(ring) > 8 else "")
        raise LearnError(f"vertex {ref} is not on the boundary of the base patch",
                         hint=f"its boundary vertices are {shown}")
    return faces, int(ref)


def _portable(text: str, mesh, faces, ref) -> str:
    """``text`` with ``%seed mesh`` naming ``mesh``, its start faces and reference vertex."""
    from dataclasses import replace

    from ..checksums import sha256_hex
    from ..tee import check, write
    from ..tee.execute import mesh_checksum
    from ..tee.nodes import Seed

    program = check(text).program
    seed = Seed("mesh", sha256_hex(mesh_checksum(mesh)), tuple(faces), int(ref))
    return write(replace(program, header=replace(program.header, seed=seed)))


def complete(model, tokenizer, meta: dict, codebook, mesh, faces, ref: int | None = None, *,
             temperature: float | None = None, top_k: int | None = None, top_p: float | None = None, seed: int = 0,
             attempts: int = 8, prefix: str = "",
             max_new_tokens: int | None = None, constraint_options: dict | None = None) -> Completion:
    """Grow a feature from a base patch of ``mesh`` with the model.

    Parameters
    ----------
    model, tokenizer, meta
        As returned by :func:`teemesh.learn.model.load_model`.
    codebook : LoadedCodebook or list of ExtrusionRecord
        The model's codebook.
    mesh : QuadMesh
        An FEQ mesh.
    faces : sequence of int
        The base patch (a disk).
    ref : int, optional
        Its reference vertex (see :func:`base_patch`).
    temperature, top_k, top_p, seed
        Sampling settings (:func:`teemesh.learn.sample.sample_programs`; None: its defaults).
    attempts : int
        Samples drawn; the first that builds is kept.
    prefix : str
        Body text every sample starts with (e.g. ``"E12"``: the first extrusion).
    max_new_tokens, constraint_options
        See :func:`teemesh.learn.sample.generate_bodies`.

    Returns
    -------
    Completion

    Raises
    ------
    LearnError
        A bad base patch, settings out of range, a codebook that is not the model's.
    """
    from ..tee.execute import Seed
    from .sample import DEFAULTS, check_codebook, check_program, check_settings, generate_bodies, program_header

    if codebook is None:
        raise LearnError("completion needs the model's codebook", hint="pass --codebook CB.npz")
    faces, ref = base_patch(mesh, faces, ref)
    settings = {"temperature": temperature, "top_k": top_k, "top_p": top_p}
    settings = {k: DEFAULTS[k] if v is None else v for k, v in settings.items()}
    check_settings(**settings, n=attempts)
    records, sha = check_codebook(codebook, meta)
    try:
        gen = generate_bodies(model, tokenizer, meta, attempts, **settings, seed=seed,
                              max_new_tokens=max_new_tokens, batch_size=attempts, prefix=prefix,
                              constraint_options=constraint_options)
    except ValueError as e:
        raise LearnError(f"prefix {prefix!r}: {e}", hint="give the start of a valid TEE body, e.g. E0") from None
    # the model's programs may start on its family seed (%seed mesh); here they start on the given patch
    head = "\n".join("%seed pillow" if ln.startswith("%seed") else ln for ln in program_header(meta).splitlines())
    start = Seed(mesh, faces, ref)
    tried = []
    for body, t in zip(gen.bodies, gen.tokens):
        res = check_program(f"{head}\n{body}\n", records, k=int(meta["k"]), codebook_sha256=sha, seed=start, tokens=t)
        tried.append(res)
        if res.built_feq:
            return Completion(res.mesh, _portable(res.text, mesh, faces, ref), tried, faces, ref)
    return Completion(None, None, tried, faces, ref)

"""Rewrite a decomposed program to a clustered codebook: each ``E<k>`` becomes
its record's representative, selections and ``P<n> Re`` stay as they are,
and the header names the new codebook and the family seed (or the built-in pillow)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..checksums import sha256_hex
from ..tee import check
from ..tee.nodes import Codebook, Header, Program, Seed
from .store import CodebookError

__all__ = ["parse_program", "rewrite_program", "rewrite_steps"]


def parse_program(text: str, *, path: str | None = None) -> Program:
    """The program of a decomposed TEE text; :class:`CodebookError` if it does not check."""
    res = check(text, path=path)
    if not res.valid:
        d = res.diagnostics[0]
        raise CodebookError(f"{path or 'program'}:{d.line}:{d.col}: {d.message}",
                            hint="decompose the dataset again")
    return res.program


def rewrite_program(program: Program, mapping: np.ndarray, codebook_sha256: str, size: int,
                    seed_sha256: str | None = None) -> Program:
    """``program`` with ``E<k>`` replaced by ``E<mapping[k]>`` and the header
    ``%codebook sha256:<codebook_sha256> <size>`` / ``%seed mesh sha256:<seed_sha256> faces 0 ref 0``
    (``%seed pillow`` without ``seed_sha256``).

    Parameters
    ----------
    program : Program
        A decomposed program (``%seed pillow``, or ``%seed mesh`` on a pillow
        with start face 0 and reference vertex 0, as :func:`decompose_dataset` writes).
    mapping : (K_own,) int64
        Index in the new codebook of each record of the program's own codebook.
    codebook_sha256 : str
        64 hex digits (or ``sha256:<hex>``) of the new codebook's records checksum.
    size : int
        Records in the new codebook.
    seed_sha256 : str, optional
        64 hex digits (or ``sha256:<hex>``) of the seed pillow every rewritten program starts on.
    """
    mapping = np.asarray(mapping, dtype=np.int64)
    for st in program.steps:
        if not 0 <= st.extrusion < len(mapping):
            raise CodebookError(f"E{st.extrusion} is outside the program's own codebook of {len(mapping)} records")
    return rewrite_steps(program, mapping[[st.extrusion for st in program.steps]], codebook_sha256, size,
                         seed_sha256)


def rewrite_steps(program: Program, extrusions: np.ndarray, codebook_sha256: str, size: int,
                  seed_sha256: str | None = None) -> Program:
    """:func:`rewrite_program` with the new codebook index of each step given, ``extrusions :
    (len(program.steps),) int64`` (as :func:`teemesh.codebook.assign.closed_loop_extrusions` chooses)."""
    seed = program.header.seed
    if seed.kind == "mesh" and (tuple(seed.faces) != (0,) or seed.ref != 0):
        raise CodebookError(f"the program starts on faces {list(seed.faces)}, reference {seed.ref} of its seed "
                            "mesh, not on the pillow's face 0 and vertex 0")
    extrusions = np.asarray(extrusions, dtype=np.int64)
    if extrusions.shape != (len(program.steps),) or (len(extrusions) and not
                                                      (0 <= extrusions.min() and extrusions.max() < size)):
        raise CodebookError(f"need one codebook index below {size} for each of the {len(program.steps)} steps")
    steps = tuple(replace(st, extrusion=int(k)) for st, k in zip(program.steps, extrusions))
    start = Seed("pillow") if seed_sha256 is None else Seed("mesh", sha256_hex(seed_sha256), (0,), 0)
    head = Header(program.header.version, start,
                  Codebook(sha256_hex(codebook_sha256), int(size)))
    return Program(head, steps)

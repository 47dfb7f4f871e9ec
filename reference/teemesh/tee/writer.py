"""Canonical TEE text (SPEC.md section 3.3).

The canonical form: ``%TEE``, then ``%codebook`` if any, then ``%seed``, one
per line; then one step per line, tokens separated by one space; LF line
ends, a final LF, no comments. ``parse(write(p)).program == p`` for every
:class:`~teemesh.tee.nodes.Program` ``p``.
"""

from __future__ import annotations

from .nodes import Header, Program, Seed, Step

__all__ = ["write", "write_header", "write_step", "count_tokens"]


def _seed(seed: Seed) -> str:
    if seed.kind != "mesh":
        return f"%seed {seed.kind}"
    faces = " ".join(str(f) for f in seed.faces)
    return f"%seed mesh sha256:{seed.sha256} faces {faces} ref {seed.ref}"


def write_header(header: Header) -> str:
    """The directive lines, each ending in LF.

    Raises
    ------
    ValueError
        ``version`` or ``seed`` is None (a partial header).
    """
    if header.version is None or header.seed is None:
        raise ValueError("a header needs a version and a seed to be written")
    lines = [f"%TEE {header.version}"]
    if header.codebook is not None:
        lines.append(f"%codebook sha256:{header.codebook.sha256} {header.codebook.size}")
    lines.append(_seed(header.seed))
    return "\n".join(lines) + "\n"


def write_step(step: Step) -> str:
    """One step as one line (without its LF)."""
    parts = []
    for sel in step.selections:
        parts.append(f"gp P{sel.pref}")
        for loop in sel.loops:
            parts.append("sv " + " ".join(map(str, loop)))
    parts.append(f"E{step.extrusion}")
    if step.remember is not None:
        parts.append(f"P{step.remember} Re")
    return " ".join(parts)


def write(program: Program) -> str:
    """The canonical text of ``program``."""
    body = "".join(write_step(s) + "\n" for s in program.steps)
    return write_header(program.header) + body


def count_tokens(text: str) -> int:
    """Body tokens of a TEE text (directive and comment lines excluded)."""
    return sum(len(line.split("#", 1)[0].split()) for line in text.splitlines() if not line.startswith("%"))

"""Static semantics of TEE 1.0 (SPEC.md section 5): no geometry is built.

The state machine: extrusions are numbered 1, 2, ... in order; extrusion 0
is the seed's start patch and is always remembered; ``P<n> Re`` right after
the n-th ``E`` remembers it; ``gp P<n>`` may only name a remembered
extrusion; ``E<k>`` needs ``k < K`` when the codebook size K is known; each
``sv`` loop (zoom loops included) is a simple polygon of distinct in-range ids.

Diagnostics of one file are reported in source order of discovery by
class; :class:`~teemesh.tee.diagnostics.Sink` sorts them.
"""

from __future__ import annotations

from .diagnostics import Pos, Sink
from .limits import DEFAULT_LIMITS, Limits
from .header import VERSIONS
from .nodes import Header, Program, Step

__all__ = ["N_IDS", "validate_header", "validate_body", "validate"]

#: Number of generic-extrusion ids (``teemesh.geometry.generic.N_IDS``).
N_IDS = 4225


def validate_header(header: Header, sink: Sink, *, codebook_size: int | None = None,
                    codebook_sha256: str | None = None) -> int | None:
    """Check what the grammar does not say about the header.

    Reports ``TEE-E022`` (version), ``TEE-E029`` (``%codebook`` with 0
    records), ``TEE-E033`` (a seed face listed twice) and ``TEE-E034``
    (``%codebook`` differs from ``codebook_size``/``codebook_sha256``).

    Returns
    -------
    K : int or None
        The codebook size that bounds ``E<k>``: the header's, else
        ``codebook_size``, else None (unchecked).
    """
    if header.version is not None and header.version not in VERSIONS:
        sink.add("TEE-E022", header.version_pos or Pos(1, 1), f"unsupported TEE version {header.version}",
                 f"this checker implements TEE {' and '.join(VERSIONS)}: write %TEE {VERSIONS[-1]}")
    K = codebook_size
    cb = header.codebook
    if cb is not None:
        if cb.size == 0:
            sink.add("TEE-E029", cb.size_pos or cb.pos, "%codebook has 0 records",
                     "give the number of records of the codebook file")
        elif codebook_size is not None and cb.size != codebook_size:
            sink.add("TEE-E034", cb.pos, f"%codebook says {cb.size} records, the codebook has {codebook_size}",
                     "use the codebook this program was written for")
        if codebook_sha256 is not None and cb.sha256 != codebook_sha256.lower():
            sink.add("TEE-E034", cb.pos, f"%codebook checksum {cb.sha256[:12]}... differs from the codebook's "
                     f"{codebook_sha256[:12]}...", "use the codebook this program was written for")
        if cb.size > 0:
            K = cb.size
    seed = header.seed
    if seed is not None and seed.kind == "mesh":
        first: dict[int, int] = {}
        for t, f in enumerate(seed.faces):
            if f in first:
                pos = seed.face_pos[t] if t < len(seed.face_pos) else seed.pos
                sink.add("TEE-E033", pos or Pos(1, 1), f"seed face {f} listed twice",
                         "list each start-patch face once")
            else:
                first[f] = t
    return K


def _loop_problems(ids, where, fallback: Pos, out: list) -> bool:
    """Cheap checks of one loop (E063, E064, E065); True if the loop is fine so far."""
    L = len(ids)
    pos = (lambda t: where[t]) if len(where) == L else (lambda t: fallback)
    bad = False
    for t, v in enumerate(ids):
        if v >= N_IDS:
            out.append((pos(t), "TEE-E063", f"id {v} is not on the generic extrusion (ids are 0..{N_IDS - 1})",
                        "quantise the loop onto the generic extrusion"))
            bad = True
    if bad:
        return False
    for t in range(L):
        if ids[t] == ids[(t + 1) % L]:
            if t + 1 < L:
                out.append((pos(t + 1), "TEE-E064", f"id {ids[t]} repeated consecutively",
                            "drop the repeat"))
            else:
                out.append((pos(t), "TEE-E064", f"last id {ids[t]} repeats the first: the loop closes by itself",
                            "write a loop without repeating its start"))
            bad = True
    if bad:
        return False
    seen: dict[int, int] = {}
    for t, v in enumerate(ids):
        if v in seen:
            out.append((pos(t), "TEE-E065", f"id {v} occurs twice in the loop (positions {seen[v] + 1} and {t + 1})",
                        "a selection loop visits each id once"))
            bad = True
        else:
            seen[v] = t
    return not bad


def validate_body(steps: tuple[Step, ...] | list[Step], sink: Sink, *, codebook_size: int | None = None,
                  limits: Limits = DEFAULT_LIMITS) -> tuple[int, ...]:
    """Check the body's static semantics, reporting ``TEE-E060``..``TEE-E066``.

    Parameters
    ----------
    steps : sequence of Step
        A body without syntax errors.
    sink : Sink
    codebook_size : int or None
        K; ``E<k>`` with ``k >= K`` is ``TEE-E060``. None: unchecked.
    limits : Limits
        Loops longer than ``max_loop_ids`` (already ``TEE-E083``) are not
        checked further.

    Returns
    -------
    remembered : tuple of int
        0 and the numbers of the correctly remembered extrusions, ascending.
    """
    found: list = []
    remembered = [0]
    rem = {0}
    suppressed: set[int] = set()      # numbers of wrong P<n> Re: no follow-up E062
    to_check = []
    count = 0
    for step in steps:
        for sel in step.selections:
            n = sel.pref
            if n not in rem and n not in suppressed:
                why = "is not extruded yet" if n > count else "was not remembered (no P%d Re after it)" % n
                found.append((sel.pref_pos or sel.pos or Pos(1, 1), "TEE-E062", f"gp P{n}: extrusion {n} {why}",
                              "gp names an extrusion remembered earlier with P<n> Re, or P0 (the seed)"))
            for ids, where in zip(sel.loops, sel.loop_pos):
                if len(ids) <= limits.max_loop_ids and _loop_problems(ids, where, sel.pos or Pos(1, 1), found):
                    to_check.append((ids, where, sel.pos or Pos(1, 1)))
        count += 1
        if codebook_size is not None and step.extrusion >= codebook_size:
            found.append((step.pos or Pos(1, 1), "TEE-E060",
                          f"E{step.extrusion}: the codebook has {codebook_size} records (0..{codebook_size - 1})",
                          "use an index below the codebook size"))
        if step.remember is not None:
            if step.remember != count:
                found.append((step.remember_pos or step.pos or Pos(1, 1), "TEE-E061",
                              f"P{step.remember} Re after extrusion {count}",
                              f"the extrusion just made is number {count}: write P{count} Re"))
                suppressed.add(step.remember)
            else:
                remembered.append(count)
                rem.add(count)
    if to_check:
        found.extend(_simplicity(to_check))
    for pos, code, msg, hint in found:
        sink.add(code, pos, msg, hint)
    return tuple(remembered)


def _simplicity(loops) -> list:
    """``TEE-E066`` for the loops ``(ids, id positions, fallback position)`` that are not simple polygons."""
    import numpy as np

    from teemesh.geometry.generic import ids_to_points   # numpy/scipy only when needed
    from teemesh.geometry.polygon import first_crossings

    lengths = [len(ids) for ids, _, _ in loops]
    pts = ids_to_points(np.fromiter((v for ids, _, _ in loops for v in ids), dtype=np.int64, count=sum(lengths)))
    res = first_crossings(pts, lengths)
    out = []
    for (ids, where, fallback), r in zip(loops, res):
        if r is None:
            continue
        i, j = r
        L = len(ids)
        e = lambda t: f"{ids[t]}-{ids[(t + 1) % L]}"
        how = "overlaps" if (j == i + 1 or (i == 0 and j == L - 1)) else "intersects"
        pos = where[i] if len(where) == L else fallback
        out.append((pos, "TEE-E066", f"selection loop is not simple: edge {e(i)} {how} edge {e(j)}",
                    "reorder the ids so the loop does not cross or touch itself"))
    return out


def validate(program: Program, *, codebook_size: int | None = None, codebook_sha256: str | None = None,
             limits: Limits = DEFAULT_LIMITS):
    """Static-semantic diagnostics of a parsed :class:`Program`.

    Returns
    -------
    diagnostics : tuple of Diagnostic
    remembered : tuple of int
    """
    sink = Sink(limits.max_diagnostics)
    K = validate_header(program.header, sink, codebook_size=codebook_size, codebook_sha256=codebook_sha256)
    remembered = validate_body(program.steps, sink, codebook_size=K, limits=limits)
    return sink.result(), remembered

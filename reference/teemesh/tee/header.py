"""Header directives: ``%TEE``, ``%codebook``, ``%seed`` (SPEC.md section 4).

Syntax only; :mod:`teemesh.tee.validate` checks what the grammar cannot
(version 1.0, a non-empty codebook, distinct seed faces, codebook match).
A malformed directive still counts as present, so that one fault gives one
diagnostic (a broken ``%seed`` is not also a missing one).
"""

from __future__ import annotations

import re

from .diagnostics import Pos, Sink
from .lexer import Directive, LexResult, classify_number
from .nodes import SEED_KINDS, Codebook, Header, Seed

__all__ = ["parse_header", "VERSION", "VERSIONS", "VERSION_RE", "CHECKSUM_RE"]

#: The version this package writes, and every version it reads (SPEC.md 4).
VERSION = "1.1"
VERSIONS = ("1.0", "1.1")

VERSION_RE = re.compile(r"(0|[1-9][0-9]{0,8})\.(0|[1-9][0-9]{0,8})")
CHECKSUM_RE = re.compile(r"sha256:([0-9a-f]{64})")

_DIRECTIVES = ("%TEE", "%codebook", "%seed")
_MESH_FORM = "mesh sha256:<64 hex> faces <f> <f> ... ref <v>"


def _number(sink: Sink, text: str, pos: Pos, what: str) -> int | None:
    """A directive's NUMBER argument (SPEC.md 2.4): no ``E``/``P`` prefix."""
    value, code, msg, hint = classify_number(text)
    prefixed = text[:1] in ("E", "P")
    if value is not None and not prefixed:
        return value
    if code is None or prefixed:
        sink.add("TEE-E027", pos, f"expected {what}, got {text[:20]!r}", "write an unsigned decimal number")
    else:
        sink.add(code, pos, msg, hint)
    return None


def _checksum(sink: Sink, text: str, pos: Pos) -> str | None:
    m = CHECKSUM_RE.fullmatch(text)
    if m:
        return m.group(1)
    if text.lower().startswith("sha256:") and CHECKSUM_RE.fullmatch(text.lower()):
        hint = "write the hexadecimal digits in lower case"
    else:
        hint = "write sha256: followed by the 64 lowercase hex digits of the file's SHA-256"
    sink.add("TEE-E028", pos, f"malformed checksum {text[:80]!r}", hint)
    return None


def _version(sink: Sink, d: Directive) -> str | None:
    if len(d.args) != 1 or not VERSION_RE.fullmatch(d.args[0][0]):
        pos = d.args[0][1] if d.args else d.pos
        got = "no argument" if not d.args else " ".join(a for a, _ in d.args)[:40]
        sink.add("TEE-E021", pos, f"malformed %TEE directive: expected a version MAJOR.MINOR, got {got}",
                 "write %TEE 1.1")
        return None
    return d.args[0][0]


def _codebook(sink: Sink, d: Directive) -> Codebook | None:
    if len(d.args) != 2:
        pos = d.args[2][1] if len(d.args) > 2 else d.pos
        sink.add("TEE-E027", pos, f"%codebook takes 2 arguments, got {len(d.args)}",
                 "write %codebook sha256:<64 hex> <number of records>")
        return None
    sha = _checksum(sink, *d.args[0])
    size = _number(sink, d.args[1][0], d.args[1][1], "the number of codebook records")
    if sha is None or size is None:
        return None
    return Codebook(sha, size, pos=d.pos, size_pos=d.args[1][1])


def _seed(sink: Sink, d: Directive) -> Seed | None:
    args = d.args
    if not args:
        sink.add("TEE-E027", d.pos, "%seed without a kind", "write %seed cube, %seed pillow or %seed " + _MESH_FORM)
        return None
    kind, kpos = args[0]
    if kind in ("cube", "pillow"):
        if len(args) > 1:
            sink.add("TEE-E027", args[1][1], f"%seed {kind} takes no further arguments",
                     "remove the extra words (comments start with '#')")
            return None
        return Seed(kind, pos=d.pos)
    if kind not in SEED_KINDS:
        sink.add("TEE-E031", kpos, f"unknown seed kind {kind[:20]!r}", "the seed is cube, pillow or mesh")
        return None
    return _seed_mesh(sink, d)


def _seed_mesh(sink: Sink, d: Directive) -> Seed | None:
    args = d.args
    end = args[-1][1]

    def bad(i, what):
        pos = args[i][1] if i < len(args) else end
        got = repr(args[i][0][:20]) if i < len(args) else "end of line"
        sink.add("TEE-E027", pos, f"%seed mesh: expected {what}, got {got}", "write %seed " + _MESH_FORM)
        return None

    if len(args) < 2 or args[1][0] == "faces":
        return bad(1, "the mesh checksum sha256:<64 hex>")
    sha = _checksum(sink, *args[1])
    if len(args) < 3 or args[2][0] != "faces":
        return bad(2, "'faces'")
    i = 3
    faces, face_pos = [], []
    ok = sha is not None
    while i < len(args) and args[i][0] != "ref":
        f = _number(sink, args[i][0], args[i][1], "a face number or 'ref'")
        ok &= f is not None
        faces.append(f)
        face_pos.append(args[i][1])
        i += 1
    if not faces:
        pos = args[i][1] if i < len(args) else args[2][1]
        sink.add("TEE-E032", pos, "%seed mesh lists no start-patch face", "list the faces after 'faces', e.g. faces 0 1")
        return None
    if i >= len(args):
        return bad(i, "'ref' and the reference vertex")
    if i + 1 >= len(args):
        return bad(i + 1, "the reference vertex number")
    ref = _number(sink, args[i + 1][0], args[i + 1][1], "the reference vertex number")
    if i + 2 < len(args):
        return bad(i + 2, "end of line")
    if not ok or ref is None:
        return None
    return Seed("mesh", sha, tuple(faces), ref, pos=d.pos, face_pos=tuple(face_pos))


def parse_header(lx: LexResult, sink: Sink) -> tuple[Header, bool]:
    """Read the directives found by the lexer.

    Returns
    -------
    header : Header
        Fields are ``None`` where missing or malformed.
    present : bool
        A ``%TEE`` directive was found (anywhere in the header).
    """
    if not lx.first_is_tee:
        if lx.first is None:
            sink.add("TEE-E020", Pos(1, 1), "empty file: no %TEE directive", "start the file with %TEE 1.1")
        elif any(d.name == "%TEE" for d in lx.directives):
            sink.add("TEE-E020", lx.first, "%TEE must be the first directive", "move %TEE 1.1 to the top")
        else:
            sink.add("TEE-E020", lx.first, "missing %TEE directive", "start the file with %TEE 1.1")
    seen: dict[str, Directive] = {}
    version = codebook = seed = None
    version_pos = None
    for d in lx.directives:
        if d.name not in _DIRECTIVES:
            hint = next((f"directive names are case-sensitive: write {k}" for k in _DIRECTIVES
                         if k.lower() == d.name.lower()), "the directives are %TEE, %codebook and %seed")
            sink.add("TEE-E023", d.pos, f"unknown directive {d.name[:20]!r}", hint)
            continue
        if d.name in seen:
            first = seen[d.name].pos
            sink.add("TEE-E024", d.pos, f"second {d.name} directive (the first is on line {first.line})",
                     "keep one")
            continue
        seen[d.name] = d
        if d.name == "%TEE":
            version = _version(sink, d)
            version_pos = d.args[0][1] if d.args else d.pos
        elif d.name == "%codebook":
            codebook = _codebook(sink, d)
        else:
            seed = _seed(sink, d)
    present = "%TEE" in seen
    if present and "%seed" not in seen:
        where = Pos(lx.lines[0], lx.cols[0]) if lx.kinds else lx.end
        sink.add("TEE-E030", where, "missing %seed directive",
                 "add %seed cube, %seed pillow or %seed " + _MESH_FORM + " after %TEE")
    return Header(version, seed, codebook, version_pos=version_pos), present

"""Diagnostics: every problem found in a TEE file, with a stable code.

A :class:`Diagnostic` carries a code from :data:`CODES`, a message, the
1-based line and column where the problem is, an optional hint and a
severity. :class:`Sink` collects diagnostics while a file is checked and
caps their number (``Limits.max_diagnostics``, code ``TEE-E085``).

Codes are grouped by class (SPEC.md section 7):

- ``lexical``  ``TEE-E001``..``TEE-E019``: bytes, characters and token forms;
- ``header``   ``TEE-E020``..``TEE-E039``: the ``%`` directives;
- ``grammar``  ``TEE-E040``..``TEE-E059``: the order of body tokens;
- ``semantic`` ``TEE-E060``..``TEE-E079``: static semantics of a well-formed body;
- ``limit``    ``TEE-E080``..``TEE-E089``: limits against hostile input;
- ``executor`` ``TEE-E090``..``TEE-E099``: faults found while building
  (:mod:`teemesh.tee.execute`, ``tee-check --build``).

``syntax`` tells whether a code is a syntax error, i.e. whether the grammar
``grammar/tee.lark`` rejects every file that has it.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import NamedTuple

__all__ = ["CodeInfo", "CODES", "SYNTAX_CODES", "Diagnostic", "Sink", "Pos"]


class Pos(NamedTuple):
    """A 1-based ``line`` and ``col`` (columns count Unicode code points)."""

    line: int
    col: int



@dataclass(frozen=True, slots=True)
class CodeInfo:
    """What one diagnostic code means.

    Attributes
    ----------
    name : str
        Short kebab-case name, stable like the code.
    cls : str
        ``lexical``, ``header``, ``grammar``, ``semantic``, ``limit`` or
        ``executor`` (``TEE-E090``..``TEE-E099``, reported while building).
    syntax : bool
        True if the grammar rejects every file with this error.
    trigger : str
        One line saying what triggers it (the SPEC.md table says the same).
    """

    name: str
    cls: str
    syntax: bool
    trigger: str


def _c(name, cls, syntax, trigger):
    return CodeInfo(name, cls, syntax, trigger)


CODES: dict[str, CodeInfo] = {
    # lexical
    "TEE-E001": _c("invalid-utf8", "lexical", True, "the bytes are not UTF-8; points at the first invalid byte"),
    "TEE-E002": _c("control-character", "lexical", True,
                   "an ASCII control character other than tab and line feed, or a carriage return not followed by line feed (NUL and DEL included), anywhere"),
    "TEE-E003": _c("byte-order-mark", "lexical", True, "the file starts with a byte order mark (U+FEFF)"),
    "TEE-E004": _c("unknown-token", "lexical", True,
                   "a word that is not E<k>, P<n>, Re, gp, sv, a number or a directive word (case matters; non-ASCII outside comments)"),
    "TEE-E005": _c("leading-zero", "lexical", True, "a number with a leading zero, such as E012, P01 or 007"),
    "TEE-E006": _c("number-too-long", "lexical", True, "a number of more than 9 digits"),
    "TEE-E007": _c("signed-number", "lexical", True, "a number with a sign, such as -3, +3 or E-3"),
    # header
    "TEE-E020": _c("missing-version", "header", True,
                   "the first non-blank, non-comment line is not a %TEE directive (an empty file included)"),
    "TEE-E021": _c("malformed-version", "header", True, "%TEE without exactly one argument MAJOR.MINOR (decimal, no leading zeros)"),
    "TEE-E022": _c("unsupported-version", "header", False, "a well-formed %TEE version other than 1.0 and 1.1"),
    "TEE-E023": _c("unknown-directive", "header", True, "a directive other than %TEE, %codebook and %seed (names are case-sensitive)"),
    "TEE-E024": _c("duplicate-directive", "header", True, "a second %TEE, %codebook or %seed directive"),
    "TEE-E025": _c("indented-directive", "header", True, "a directive that does not start in column 1"),
    "TEE-E026": _c("directive-in-body", "header", True, "a directive after the first body token"),
    "TEE-E027": _c("malformed-directive", "header", True, "%codebook or %seed with missing, extra or misplaced arguments"),
    "TEE-E028": _c("malformed-checksum", "header", True, "a checksum that is not sha256: followed by 64 lowercase hexadecimal digits"),
    "TEE-E029": _c("empty-codebook", "header", False, "%codebook with record count 0"),
    "TEE-E030": _c("missing-seed", "header", True, "no %seed directive (reported only if there is a %TEE directive)"),
    "TEE-E031": _c("unknown-seed", "header", True, "%seed with a kind other than cube, pillow and mesh"),
    "TEE-E032": _c("seed-without-faces", "header", True, "%seed mesh with no face number between faces and ref"),
    "TEE-E033": _c("duplicate-seed-face", "header", False, "%seed mesh listing the same face twice"),
    "TEE-E034": _c("codebook-mismatch", "header", False,
                   "the %codebook checksum or record count differs from the codebook the checker was given"),
    # grammar
    "TEE-E040": _c("unexpected-token", "grammar", True, "sv, or P<n> not followed by Re, where a step must start (gp or E<k>)"),
    "TEE-E041": _c("expected-pref", "grammar", True, "gp not followed by P<n>"),
    "TEE-E042": _c("expected-sv", "grammar", True, "gp P<n> not followed by sv"),
    "TEE-E043": _c("short-loop", "grammar", True, "sv followed by fewer than 3 ids"),
    "TEE-E044": _c("selection-without-extrusion", "grammar", True,
                   "a selection loop followed by neither gp nor E<k> (end of input included)"),
    "TEE-E045": _c("expected-re", "grammar", True, "P<n> after E<k> not followed by Re"),
    "TEE-E046": _c("misplaced-remember", "grammar", True, "Re not directly preceded by E<k> P<n>"),
    "TEE-E047": _c("stray-id", "grammar", True, "a number outside a selection loop"),
    # semantic
    "TEE-E060": _c("extrusion-out-of-range", "semantic", False,
                   "E<k> with k >= K, K the codebook size (from %codebook or given to the checker)"),
    "TEE-E061": _c("wrong-remember-number", "semantic", False, "P<n> Re after the m-th extrusion with n != m"),
    "TEE-E062": _c("not-remembered", "semantic", False, "gp P<n>, n > 0, with no earlier P<n> Re"),
    "TEE-E063": _c("id-out-of-range", "semantic", False, "an sv id >= 4225 (N_IDS)"),
    "TEE-E064": _c("consecutive-repeat", "semantic", False, "two consecutive equal ids in an sv loop, its last and first included"),
    "TEE-E065": _c("repeated-id", "semantic", False, "an id that occurs twice, not consecutively, in an sv loop"),
    "TEE-E066": _c("self-intersecting-loop", "semantic", False,
                   "an sv loop whose polygon on the generic extrusion is not simple"),
    # limits
    "TEE-E080": _c("file-too-large", "limit", False, "more than max_file_bytes bytes; checking stops"),
    "TEE-E081": _c("too-many-tokens", "limit", False, "more than max_tokens tokens; checking stops"),
    "TEE-E082": _c("too-many-extrusions", "limit", False, "more than max_extrusions E<k> tokens"),
    "TEE-E083": _c("loop-too-long", "limit", False, "an sv loop with more than max_loop_ids ids"),
    "TEE-E084": _c("too-many-faces", "limit", False, "building would make more than max_output_faces faces (executor)"),
    "TEE-E085": _c("too-many-diagnostics", "limit", False, "more than max_diagnostics diagnostics; the rest are not reported"),
    "TEE-E086": _c("too-much-work", "limit", False, "building would take more than max_build_work face-steps (executor)"),
    # executor (found while building; a file with one of these passes the checker)
    "TEE-E090": _c("selection-not-disk", "executor", False,
                   "a gp P<n> selection whose faces, regularised (section 11.3), are not a disk of the extended base patch of extrusion n (reserved: a conforming executor never reports it)"),
    "TEE-E091": _c("union-not-disk", "executor", False,
                   "the union of the faces a step's selections pick, regularised (section 11.3), is not a disk of the mesh (it covers the whole mesh)"),
    "TEE-E092": _c("degenerate-patch", "executor", False,
                   "a codebook record cannot be applied to the base patch, or an extrusion cannot be remembered (degenerate geometry)"),
    "TEE-E093": _c("codebook-unreadable", "executor", False,
                   "the codebook file cannot be read, or its records are malformed (tools exit with status 2)"),
    "TEE-E094": _c("bad-seed", "executor", False,
                   "%seed mesh without its base mesh or with another checksum, start faces that are not a disk, or a reference vertex not on the start patch boundary"),
    "TEE-E095": _c("result-not-feq", "executor", False, "the built mesh is not a closed FEQ quad mesh"),
}

SYNTAX_CODES = frozenset(code for code, info in CODES.items() if info.syntax)


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One problem in a TEE file.

    Attributes
    ----------
    code : str
        A key of :data:`CODES`, e.g. ``"TEE-E005"``.
    message : str
    line, col : int
        1-based position; columns count Unicode code points, a tab is one.
    hint : str or None
        One line telling the user what to do about it.
    severity : str
        ``"error"`` (TEE 1.0 defines no warnings).
    """

    code: str
    message: str
    line: int
    col: int
    hint: str | None = None
    severity: str = "error"

    @property
    def syntax(self) -> bool:
        """True for syntax errors (see :data:`SYNTAX_CODES`)."""
        return self.code in SYNTAX_CODES

    def render(self, path: str = "<input>") -> str:
        """``path:line:col: error[CODE]: message`` and, if any, ``  hint: ...``."""
        text = f"{path}:{self.line}:{self.col}: {self.severity}[{self.code}]: {self.message}"
        if self.hint:
            text += f"\n  hint: {self.hint}"
        return text

    def to_dict(self) -> dict:
        """JSON-ready ``{"code", "message", "line", "col", "hint"}``."""
        return {"code": self.code, "message": self.message, "line": self.line,
                "col": self.col, "hint": self.hint}


class Sink:
    """Collects diagnostics, keeping the first ``max_diagnostics`` by position.

    Diagnostics may arrive in any order; a bounded heap keeps the
    ``max_diagnostics + 1`` earliest (by line, column, then arrival), so
    memory stays bounded on hostile input. :meth:`result` sorts them and
    adds ``TEE-E085`` when more were reported than kept.

    Parameters
    ----------
    max_diagnostics : int
        How many diagnostics :meth:`result` returns before ``TEE-E085``.
    """

    def __init__(self, max_diagnostics: int):
        self.max = max_diagnostics
        self._heap: list = []
        self._seq = 0
        self.total = 0
        self.syntax_errors = 0

    def add(self, code: str, pos: Pos, message: str, hint: str | None = None) -> None:
        """Record one diagnostic at ``pos`` (``code`` must be in :data:`CODES`)."""
        info = CODES[code]
        self.total += 1
        if info.syntax:
            self.syntax_errors += 1
        self._seq += 1
        item = (-pos.line, -pos.col, -self._seq, Diagnostic(code, message, pos.line, pos.col, hint))
        if len(self._heap) <= self.max:
            heapq.heappush(self._heap, item)
        elif item[:3] > self._heap[0][:3]:
            heapq.heapreplace(self._heap, item)

    def result(self) -> tuple[Diagnostic, ...]:
        """Diagnostics sorted by position (then arrival), at most ``max`` plus ``TEE-E085``."""
        kept = [item[3] for item in sorted(self._heap, key=lambda it: it[:3], reverse=True)]
        out = kept[: self.max]
        if self.total > self.max:
            first_dropped = kept[self.max]
            out.append(Diagnostic(
                "TEE-E085", f"more than {self.max} diagnostics; {self.total - self.max} not reported",
                first_dropped.line, first_dropped.col,
                "fix the errors above and check again, or raise --max-diagnostics"))
        return tuple(out)

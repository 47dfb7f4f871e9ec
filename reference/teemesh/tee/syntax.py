"""TEE parser: recursive descent over the lexer's tokens (SPEC.md section 3).

::

    body      := step*
    step      := selection* extrude remember?
    selection := 'gp' PREF loop loop*
    loop      := 'sv' ID ID ID+
    extrude   := ETOK
    remember  := PREF 'Re'

After a grammar error the parser skips to the next ``E<k>`` or ``gp`` token
and goes on, so one file can report several errors. A ``BAD`` token (a word
the lexer already reported) triggers the same recovery without a second
diagnostic.
"""

from __future__ import annotations

from dataclasses import dataclass

from .diagnostics import Diagnostic, Pos, Sink
from .header import parse_header
from .lexer import BAD, E, GP, ID, P, RE, SV, LexResult, decode, lex
from .limits import DEFAULT_LIMITS, Limits
from .nodes import Header, Program, Selection, Step

__all__ = ["ParseResult", "Parsed", "parse", "parse_partial"]

_SYNC = (E, GP)


class _BodyParser:
    """One pass over the body tokens; see the module docstring."""

    def __init__(self, lx: LexResult, sink: Sink, limits: Limits):
        self.kinds, self.values, self.lines, self.cols = lx.kinds, lx.values, lx.lines, lx.cols
        self.n = len(self.kinds)
        self.sink = sink
        self.limits = limits
        self.end = lx.end
        self.ok = True
        self.n_e = 0
        self.steps: list[Step] = []

    def pos(self, i: int) -> Pos:
        return Pos(self.lines[i], self.cols[i]) if i < self.n else self.end

    def show(self, i: int) -> str:
        """Token ``i`` as written (or ``end of input``)."""
        if i >= self.n:
            return "end of input"
        kind, value = self.kinds[i], self.values[i]
        return f"{kind}{value}" if kind in (E, P) else (str(value) if kind == ID else kind)

    def error(self, code: str, i: int, message: str, hint: str | None = None) -> None:
        """Report at token ``i`` (or at the end); silent on a ``BAD`` token."""
        self.ok = False
        if i < self.n and self.kinds[i] == BAD:
            return
        self.sink.add(code, self.pos(i), message, hint)

    def skip(self, i: int) -> int:
        """Index of the next ``E<k>`` or ``gp`` at or after ``i``."""
        kinds, n = self.kinds, self.n
        while i < n and kinds[i] not in _SYNC:
            i += 1
        return i

    def parse(self) -> list[Step]:
        kinds, n = self.kinds, self.n
        i = 0
        while i < n:
            kind = kinds[i]
            if kind == E or kind == GP:
                i = self.step(i)
            elif kind == ID:
                self.error("TEE-E047", i, f"number {self.values[i]} outside a selection loop",
                           "ids follow 'gp P<n> sv'; extrusions are written E<k>")
                i = self.skip(i + 1)
            elif kind == RE or (kind == P and i + 1 < n and kinds[i + 1] == RE):
                self.error("TEE-E046", i, "'Re' must directly follow E<k> P<n>",
                           "remember an extrusion right after it: E<k> P<n> Re")
                i = self.skip(i + 1)
            else:
                why = {SV: "sv must follow gp P<n>", P: f"{self.show(i)} must follow E<k> and be followed by Re"}
                self.error("TEE-E040", i, f"unexpected {self.show(i)}: "
                           + why.get(kind, "a step starts with gp or E<k>"),
                           "write gp P<n> sv <ids> ... before E<k>")
                i = self.skip(i + 1)
        return self.steps

    def step(self, i: int) -> int:
        kinds, n = self.kinds, self.n
        sels = []
        while i < n and kinds[i] == GP:
            sel, i = self.selection(i)
            if sel is None:
                return i
            sels.append(sel)
            if i >= n or kinds[i] not in _SYNC:
                self.error("TEE-E044", i, f"selection loop followed by {self.show(i)}",
                           "a selection loop is followed by a zoom loop (sv), another gp or the E<k> "
                           "it is the base patch of")
                return self.skip(i)
        # kinds[i] is E
        k, epos = self.values[i], self.pos(i)
        self.n_e += 1
        if self.n_e == self.limits.max_extrusions + 1:
            self.sink.add("TEE-E082", epos, f"more than {self.limits.max_extrusions} extrusions",
                          "split the program or raise --max-extrusions")
        i += 1
        remember = rpos = None
        if i < n and kinds[i] == P:
            if i + 1 < n and kinds[i + 1] == RE:
                remember, rpos = self.values[i], self.pos(i)
                i += 2
            else:
                self.error("TEE-E045", i + 1, f"expected Re after P{self.values[i]}, got {self.show(i + 1)}",
                           "remember an extrusion with E<k> P<n> Re")
                return self.skip(i + 1)
        elif i < n and kinds[i] == RE:
            self.error("TEE-E046", i, f"'Re' after E{k} without P<n>", f"write E{k} P{self.n_e} Re")
            return self.skip(i + 1)
        self.steps.append(Step(tuple(sels), k, remember, pos=epos, remember_pos=rpos))
        return i

    def selection(self, i: int):
        """Parse ``gp P<n> sv ids... (sv ids...)*`` at ``i``; ``(None, resume)`` on error."""
        kinds, n = self.kinds, self.n
        gpos = self.pos(i)
        i += 1
        if i >= n or kinds[i] != P:
            self.error("TEE-E041", i, f"expected P<n> after gp, got {self.show(i)}",
                       "write gp P<n> with n a remembered extrusion (P0: the seed)")
            return None, self.skip(i)
        pref, ppos = self.values[i], self.pos(i)
        i += 1
        if i >= n or kinds[i] != SV:
            self.error("TEE-E042", i, f"expected sv after gp P{pref}, got {self.show(i)}",
                       f"write gp P{pref} sv <id> <id> <id> ...")
            return None, self.skip(i)
        loops, where = [], []
        while i < n and kinds[i] == SV:
            svi = i
            i += 1
            j = i
            while j < n and kinds[j] == ID:
                j += 1
            if j - i < 3:
                if j < n and kinds[j] == BAD:
                    self.ok = False
                    return None, self.skip(j)
                self.error("TEE-E043", svi, f"selection loop has {j - i} id{'s' if j - i != 1 else ''}; "
                           "at least 3 are needed", "a loop on the generic extrusion needs 3 or more ids")
                return None, self.skip(j)
            if j - i > self.limits.max_loop_ids:
                self.sink.add("TEE-E083", self.pos(i + self.limits.max_loop_ids),
                              f"selection loop has {j - i} ids, more than {self.limits.max_loop_ids}",
                              "simplify the loop or raise --max-loop-ids")
            loops.append(tuple(self.values[i:j]))
            where.append(tuple(map(Pos, self.lines[i:j], self.cols[i:j])))
            i = j
        sel = Selection(pref, loops[0], tuple(loops[1:]), pos=gpos, pref_pos=ppos, id_pos=where[0],
                        zoom_pos=tuple(where[1:]))
        return sel, i


@dataclass(slots=True)
class Parsed:
    """Everything :func:`parse_partial` learnt, for the validator and tools.

    Attributes
    ----------
    header : Header
        Possibly partial (fields ``None`` when missing or malformed).
    steps : tuple of Step
        Steps parsed (all of them when ``body_ok``).
    body_ok : bool
        The body has no lexical or grammar error and was read completely.
    tee_present : bool
        A ``%TEE`` directive was found.
    stopped : bool
        Reading stopped early (encoding error, ``TEE-E080``, ``TEE-E081``).
    tokens : int
    extrusions : int
        ``E<k>`` tokens read.
    sink : Sink
    """

    header: Header
    steps: tuple
    body_ok: bool
    tee_present: bool
    stopped: bool
    tokens: int
    extrusions: int
    sink: Sink

    @property
    def program(self) -> Program | None:
        """The :class:`Program` if there is no syntax error and nothing stopped reading."""
        if self.stopped or self.sink.syntax_errors or not self.body_ok:
            return None
        if self.header.version is None or self.header.seed is None:
            return None
        return Program(self.header, self.steps)


@dataclass(frozen=True)
class ParseResult:
    """Result of :func:`parse`.

    Attributes
    ----------
    program : Program or None
        ``None`` if there is a syntax error or a limit stopped reading.
    diagnostics : tuple of Diagnostic
        Syntax errors (and limit errors), sorted by position.
    tokens : int
        Tokens read, directive words included.
    extrusions : int
        ``E<k>`` tokens read.
    """

    program: Program | None
    diagnostics: tuple[Diagnostic, ...]
    tokens: int
    extrusions: int


def parse_partial(source: bytes | str, *, limits: Limits = DEFAULT_LIMITS, sink: Sink | None = None) -> Parsed:
    """Decode, lex and parse ``source``, reporting into ``sink``; never raises on any input."""
    sink = sink if sink is not None else Sink(limits.max_diagnostics)
    text = decode(source, sink, limits)
    if text is None:
        return Parsed(Header(None, None), (), False, False, True, 0, 0, sink)
    lx: LexResult = lex(text, sink, limits)
    if lx.stopped:
        return Parsed(Header(None, None), (), False, False, True, lx.n_tokens, lx.kinds.count(E), sink)
    header, present = parse_header(lx, sink)
    bp = _BodyParser(lx, sink, limits)
    steps = bp.parse()
    return Parsed(header, tuple(steps), bp.ok, present, False, lx.n_tokens, bp.n_e, sink)


def parse(source: bytes | str, *, limits: Limits = DEFAULT_LIMITS) -> ParseResult:
    """Parse a TEE file (syntax only; see :func:`teemesh.tee.check` for semantics).

    Parameters
    ----------
    source : bytes or str
        The file's bytes (must be UTF-8) or its text.
    limits : Limits

    Returns
    -------
    ParseResult
        Never raises for any ``source``: every problem is a diagnostic.
    """
    p = parse_partial(source, limits=limits)
    return ParseResult(p.program, p.sink.result(), p.tokens, p.extrusions)

"""TEE lexer: bytes or text to tokens with 1-based line and column.

One regular expression scans the whole text (SPEC.md section 2). Words are
maximal runs of characters other than space, ASCII controls, DEL and
``#``. A word starting with ``%`` opens a directive whose arguments are the
other words of its line; every other word is a body token. Problems are
reported to a :class:`~teemesh.tee.diagnostics.Sink` and the lexer goes on;
a bad body word becomes a ``BAD`` token the parser skips without a second
diagnostic. Only the limits ``max_file_bytes`` and ``max_tokens`` stop it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from .diagnostics import Pos, Sink
from .limits import Limits

__all__ = ["E", "P", "ID", "RE", "GP", "SV", "BAD", "MAX_DIGITS", "Directive", "LexResult",
           "lex", "decode", "classify_number"]

# body token kinds
E, P, ID, RE, GP, SV, BAD = "E", "P", "ID", "Re", "gp", "sv", "BAD"
KEYWORDS = {"Re": RE, "gp": GP, "sv": SV}

#: Most digits of a number.
MAX_DIGITS = 9

_END = r"(?![^\x00-\x20\x7f#])"
_NUM = r"(0|[1-9][0-9]{0,8})"
_SCAN = re.compile(
    rf"(?P<nl>\n)"
    rf"|(?P<e>E{_NUM}{_END})"
    rf"|(?P<id>{_NUM}{_END})"
    rf"|(?P<p>P{_NUM}{_END})"
    rf"|(?P<kw>(?:Re|gp|sv){_END})"
    rf"|(?P<comment>#[^\n]*)"
    rf"|(?P<ctrl>[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]|\r(?!\n))"
    rf"|(?P<word>[^\x00-\x20\x7f#]+)"
)
_CTRL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]|\r(?!\n)")
_NUMBERISH = re.compile(r"([EP]?)([+-]?)([0-9]+)")
_TOKEN_RUN = re.compile(r"(?:E[0-9]++|P[0-9]++|Re|gp|sv|[0-9]++){2,}")     # possessive: linear on long digit runs

_CTRL_NAMES = {0: "NUL", 9: "tab", 10: "line feed", 13: "carriage return", 127: "DEL"}


@dataclass(slots=True)
class Directive:
    """A ``%`` word at the start of a line and the other words of its line.

    Attributes
    ----------
    name : str
        The word, ``%`` included (``"%TEE"``).
    pos : Pos
    args : list of (str, Pos)
    indented : bool
        Not in column 1 (``TEE-E025`` already reported).
    """

    name: str
    pos: Pos
    args: list = field(default_factory=list)
    indented: bool = False


@dataclass(slots=True)
class LexResult:
    """What :func:`lex` found.

    Attributes
    ----------
    kinds, values, lines, cols : list
        Body tokens as parallel lists: kind (``E``, ``P``, ``ID``, ``Re``,
        ``gp``, ``sv``, ``BAD``), the int of ``E``, ``P`` and ``ID`` tokens
        (else None), 1-based line and column.
    directives : list of Directive
        Directives before the first body token, in file order.
    first : Pos or None
        Where the first token (directive or body) is.
    first_is_tee : bool
        The first token is the word ``%TEE``.
    n_tokens : int
        Tokens read, directive words included.
    stopped : bool
        A limit (``TEE-E080``/``TEE-E081``) or an encoding error stopped lexing.
    end : Pos
        Just after the last token (``1:1`` if none).
    """

    kinds: list = field(default_factory=list)
    values: list = field(default_factory=list)
    lines: list = field(default_factory=list)
    cols: list = field(default_factory=list)
    directives: list = field(default_factory=list)
    first: Pos | None = None
    first_is_tee: bool = False
    n_tokens: int = 0
    stopped: bool = False
    end: Pos = field(default_factory=lambda: Pos(1, 1))


def _char_name(ch: str) -> str:
    o = ord(ch)
    name = _CTRL_NAMES.get(o)
    return f"U+{o:04X}" + (f" ({name})" if name else "")


def decode(source: bytes | str, sink: Sink, limits: Limits) -> str | None:
    """Bytes to text, or ``None`` after reporting why not.

    Reports ``TEE-E080`` (too large), ``TEE-E001`` (not UTF-8, at the first
    bad byte; a ``str`` with lone surrogates counts as not UTF-8) and
    ``TEE-E003`` (byte order mark, which is then dropped).
    """
    if isinstance(source, str):
        try:
            data = source.encode("utf-8")
        except UnicodeEncodeError as exc:
            _bad_utf8(sink, source[: exc.start], f"{_char_name(source[exc.start])} (a lone surrogate)")
            return None
    else:
        data = bytes(source)
    if len(data) > limits.max_file_bytes:
        sink.add("TEE-E080", Pos(1, 1), f"file has more than {limits.max_file_bytes} bytes",
                 "split the program or raise --max-file-bytes")
        return None
    if isinstance(source, str):
        text = source
    else:
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            bad = data[exc.start: exc.start + 4].hex(" ")
            _bad_utf8(sink, data[: exc.start].decode("utf-8"), f"byte 0x{data[exc.start]:02x} (in {bad})")
            return None
    if text.startswith("\ufeff"):
        sink.add("TEE-E003", Pos(1, 1), "file starts with a byte order mark (U+FEFF)",
                 "save the file as UTF-8 without BOM")
        text = text[1:]
    return text


def _bad_utf8(sink: Sink, prefix: str, what: str) -> None:
    line = prefix.count("\n") + 1
    col = len(prefix) - (prefix.rfind("\n") + 1) + 1
    sink.add("TEE-E001", Pos(line, col), f"not UTF-8: invalid {what}",
             "TEE files are UTF-8 text; re-encode the file")


def classify_number(text: str):
    """Check a word that should be a number (optionally after ``E``/``P``).

    Returns
    -------
    (value, code, message, hint)
        ``value`` is an int and ``code`` None for a valid number; otherwise
        ``value`` is None and ``code`` is ``TEE-E005``, ``TEE-E006``,
        ``TEE-E007`` or, for a word that is no number at all, None.
    """
    m = _NUMBERISH.fullmatch(text)
    if m is None:
        return None, None, None, None
    prefix, sign, digits = m.groups()
    if sign:
        return None, "TEE-E007", f"signed number {text!r}", "numbers are unsigned decimals: drop the sign"
    if len(digits) > MAX_DIGITS:
        return None, "TEE-E006", f"number {text[:20]}{'...' if len(text) > 20 else ''} has {len(digits)} digits", \
            f"numbers have at most {MAX_DIGITS} digits"
    if len(digits) > 1 and digits[0] == "0":
        return None, "TEE-E005", f"number {text!r} has a leading zero", \
            f"write {prefix}{int(digits)}"
    return int(digits), None, None, None


def _unknown_word_hint(text: str) -> tuple[str, str]:
    """Message and hint for a word that is no token."""
    shown = text if len(text) <= 40 else text[:37] + "..."
    for ch in text:
        if ord(ch) > 127:
            return (f"unknown token {shown!r}: non-ASCII character {_char_name(ch)} outside a comment",
                    "outside comments TEE uses ASCII tokens only")
    low = text.lower()
    for kw in KEYWORDS:
        if low == kw.lower():
            return f"unknown token {shown!r}", f"tokens are case-sensitive: write {kw}"
    if text[0] in "ep" and text[1:].isdigit():
        return f"unknown token {shown!r}", f"tokens are case-sensitive: write {text[0].upper()}{text[1:]}"
    if text in ("E", "P"):
        what = "a codebook index" if text == "E" else "an extrusion number"
        return f"{text} without a number", f"write {text} followed by {what}, e.g. {text}12"
    if _TOKEN_RUN.fullmatch(text):
        return f"unknown token {shown!r}", "separate tokens with whitespace"
    return f"unknown token {shown!r}", "expected E<k>, P<n>, Re, gp, sv or a number"


def lex(text: str, sink: Sink, limits: Limits) -> LexResult:
    """Tokenise ``text`` (already decoded), reporting lexical problems.

    Also reports ``TEE-E025`` (indented directive), ``TEE-E026`` (directive
    in the body) and ``TEE-E081`` (too many tokens, which stops lexing).
    """
    res = LexResult()
    kinds, values, lines, cols = res.kinds, res.values, res.lines, res.cols
    k_add, v_add, l_add, c_add = kinds.append, values.append, lines.append, cols.append
    line, ls = 1, 0
    n = 0
    max_tokens = limits.max_tokens
    directive: Directive | None = None   # open directive on this line
    skip_line = False                   # words of a directive in the body
    body = False
    last = None
    last_line = last_ls = 0
    for m in _SCAN.finditer(text):
        kind = m.lastgroup
        if kind == "nl":
            line += 1
            ls = m.end()
            directive = None
            skip_line = False
            continue
        if kind == "comment":
            # the CR of a CRLF ends up in the comment: look one character past its end
            stop = m.end() + 1
            c = _CTRL.search(text, m.start(), stop)
            while c is not None and c.start() < m.end():
                what = ("carriage return not followed by line feed" if c.group() == "\r"
                        else f"control character {_char_name(c.group())}")
                sink.add("TEE-E002", Pos(line, c.start() - ls + 1), what + " in a comment",
                         "remove it; only tab is allowed besides printable characters")
                c = _CTRL.search(text, c.end(), stop)
            continue
        start = m.start()
        if kind == "ctrl":
            ch = m.group()
            what = "carriage return not followed by line feed" if ch == "\r" else f"control character {_char_name(ch)}"
            sink.add("TEE-E002", Pos(line, start - ls + 1), what,
                     "use LF or CRLF line ends" if ch == "\r" else "remove it; TEE files are printable text")
            continue
        n += 1
        if n > max_tokens:
            sink.add("TEE-E081", Pos(line, start - ls + 1), f"more than {max_tokens} tokens",
                     "split the program or raise --max-tokens")
            res.stopped = True
            break
        last, last_line, last_ls = m, line, ls
        if directive is not None:
            directive.args.append((m.group(), Pos(line, start - ls + 1)))
            continue
        if res.first is None:
            res.first = Pos(line, start - ls + 1)
            res.first_is_tee = m.group() == "%TEE"
        if skip_line:
            continue
        if kind == "e":
            k_add(E)
            v_add(int(m.group()[1:]))
        elif kind == "id":
            k_add(ID)
            v_add(int(m.group()))
        elif kind == "p":
            k_add(P)
            v_add(int(m.group()[1:]))
        elif kind == "kw":
            k_add(KEYWORDS[m.group()])
            v_add(None)
        else:
            col = start - ls + 1
            word = m.group()
            if word[0] == "%":
                if body:
                    sink.add("TEE-E026", Pos(line, col), f"directive {word[:20]} after the first body token",
                             "move all directives above the first extrusion")
                    skip_line = True
                    continue
                directive = Directive(word, Pos(line, col), indented=col != 1)
                res.directives.append(directive)
                if col != 1:
                    sink.add("TEE-E025", Pos(line, col), f"directive {word[:20]} does not start in column 1",
                             "remove the whitespace before '%'")
                continue
            value, code, msg, hint = classify_number(word) if word[0] in "EP0123456789+-" else (None,) * 4
            if code is None:
                # a valid number never gets here (the fast path takes it)
                msg, hint = _unknown_word_hint(word)
                code = "TEE-E004"
            sink.add(code, Pos(line, col), msg, hint)
            k_add(BAD)
            v_add(None)
        body = True
        l_add(line)
        c_add(start - ls + 1)
    res.n_tokens = min(n, max_tokens)
    if last is not None:
        res.end = Pos(last_line, last.end() - last_ls + 1)
    return res

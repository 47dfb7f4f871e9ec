"""Grammar-and-state constrained decoding of TEE bodies (a transformers ``LogitsProcessor``).

At every step only tokens that keep the generated body a valid TEE 1.0
program (SPEC.md sections 3 and 5) are allowed:

- the grammar ``(selection* E<k> (P<n> Re)?)*`` with single-loop selections
  ``gp P<m> sv ids...`` (the zoom form is never generated);
- ``E<k>`` with ``k < K``; ``P<n> Re`` only with ``n`` = the extrusions made;
  ``gp P<m>`` only of a remembered extrusion (0 included);
- ``sv`` ids below ``N_IDS``, never repeated, each keeping the closed loop a
  simple polygon (section 5.2, :func:`~teemesh.learn.loops.appendable_ids`,
  the checker's predicates), so a loop of at least 3 ids may close at any time;
- limits: ids per loop and extrusions (SPEC.md section 6's defaults unless
  tightened), selections per step (none unless set), and the token
  budget (``max_new_tokens``: when little is left, the program is steered to
  its shortest valid end); EOS only where the program may end.

The processor works from token *strings*: each vocabulary id is mapped once
to the text it adds (:func:`token_pieces`), so it serves the digit-split
tokenizer (``▁E 8 1 2 4``, numbers spanning several tokens), the whole-word
one and a base model's BPE alike. A piece is usable when it is whitespace,
or optional leading whitespace and one word fragment of TEE characters
(``E``, ``P`` and digits, or part of ``Re``/``gp``/``sv``); anything else
(other text, two words, trailing whitespace) is never allowed. Pieces are
grouped into classes (leading whitespace or not, head ``E``/``P``/none with
their digit values as arrays, keyword fragments), so a step runs a few
vectorised tests per class the grammar admits, never a Python loop over the
vocabulary; results are cached by grammar state. Whether an ``sv`` loop
selects a non-empty disk is geometry, known only when the program is built.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..geometry.generic import N_IDS
from ..tee.limits import Limits
from .loops import appendable_ids

#: SPEC.md section 6's default limits, the constraint's defaults.
SPEC_LIMITS = Limits()

__all__ = ["TeeConstraint", "TokenPieces", "token_pieces", "ConstraintState", "first_forbidden", "reserve_tokens",
           "SPEC_LIMITS"]

_KEYWORDS = ("Re", "gp", "sv")
_PIECE = re.compile(r"([ \t\n]*)([0-9A-Za-z]*)")
_NUMERIC = re.compile(r"([EP]?)([0-9]*)")
_MAX_DIGITS = 9       # a TEE NUMBER has at most 9 digits
_TABLE_DIGITS = 5     # numbers up to 99999 are tested against a table of prefixes


# -- the vocabulary as text pieces ------------------------------------------------------------

def token_pieces(tokenizer) -> list[str | None]:
    """The text each vocabulary id adds to a decoded sequence (None for special tokens).

    Decoding is context dependent (SentencePiece-style decoders drop the space
    of a first token), so each piece is read as ``decode([a, id])`` minus
    ``decode([a])`` for a fixed ordinary token ``a``.

    Parameters
    ----------
    tokenizer : transformers.PreTrainedTokenizerBase

    Returns
    -------
    list of (str or None), one per id ``0 .. len(tokenizer) - 1``.
    """
    n = len(tokenizer)
    special = set(tokenizer.all_special_ids)
    backend = getattr(tokenizer, "backend_tokenizer", None)

    def decode_many(seqs):
        if backend is not None:
            return backend.decode_batch(seqs, skip_special_tokens=False)
        return [tokenizer.decode(s, skip_special_tokens=False, clean_up_tokenization_spaces=False) for s in seqs]

    ordinary = [i for i in range(n) if i not in special]
    if not ordinary:
        return [None] * n
    singles = decode_many([[i] for i in ordinary[:256]])
    anchor = next((i for i, t in zip(ordinary, singles) if t.strip() and t.isascii()), ordinary[0])
    base = decode_many([[anchor]])[0]
    out: list[str | None] = []
    for i, t in enumerate(decode_many([[anchor, i] for i in range(n)])):
        out.append(None if i in special else (t[len(base):] if t.startswith(base) else None))
    return out


@dataclass(frozen=True)
class _Group:
    """Numeric pieces of one class: ``ids``, digit ``vals`` and ``lens`` (``(g,) int64``)."""

    ids: np.ndarray
    vals: np.ndarray
    lens: np.ndarray


class TokenPieces:
    """A vocabulary indexed by the shape of its text pieces.

    Parameters
    ----------
    pieces : sequence of (str or None)
        Text of each id (:func:`token_pieces`); None never allowed.
    eos_ids : sequence of int
        Ids that end a program.

    Attributes
    ----------
    info : list
        Per id ``(lead, frag)`` (leading whitespace?, the word fragment, empty
        for a whitespace piece) or None for an unusable piece.
    extendable : bool
        Every digit is a piece of its own, so any prefix of a number can be finished.
    """

    def __init__(self, pieces, eos_ids):
        self.size = len(pieces)
        self.eos = np.asarray(sorted(set(int(e) for e in eos_ids)), dtype=np.int64)
        self.info: list = [None] * self.size
        numeric: dict = {}
        literal: dict = {}
        ws = []
        eos = set(self.eos.tolist())
        for i, p in enumerate(pieces):
            if p is None or i in eos:
                continue
            m = _PIECE.fullmatch(p)
            if m is None or not p:
                continue
            lead, frag = bool(m.group(1)), m.group(2)
            if not frag:
                ws.append(i)
                self.info[i] = (True, "")
                continue
            n = _NUMERIC.fullmatch(frag)
            if n is not None:
                if len(n.group(2)) > _MAX_DIGITS:
                    continue
                numeric.setdefault((lead, n.group(1)), []).append(
                    (i, int(n.group(2)) if n.group(2) else 0, len(n.group(2))))
            elif any(frag in kw for kw in _KEYWORDS):
                literal.setdefault((lead, frag), []).append(i)
            else:
                continue
            self.info[i] = (lead, frag)
        self.ws = np.asarray(ws, dtype=np.int64)
        bare = numeric.get((False, ""), [])
        self.extendable = {v for _, v, n in bare if n == 1} == set(range(10))
        self.groups = {key: _Group(*(np.asarray([r[c] for r in rows], np.int64) for c in range(3)))
                       for key, rows in numeric.items()}
        # keyword fragments: (lead, written so far, keyword) -> ids after which the keyword can still be
        # finished with bare fragments
        self.literal: dict = {}
        for kw in _KEYWORDS:
            done = {kw}
            for k in range(len(kw) - 1, 0, -1):
                if any(kw.startswith(kw[:k] + f) and kw[:k] + f in done for (ld, f) in literal if not ld):
                    done.add(kw[:k])
            for (lead, frag), ids in literal.items():
                for k in range(len(kw)):
                    w = kw[:k]
                    if (w + frag) in done and (not lead or not w):
                        self.literal.setdefault((lead, w, kw), []).extend(ids)
        self.literal = {k: np.asarray(sorted(v), np.int64) for k, v in self.literal.items()}

    @classmethod
    def from_tokenizer(cls, tokenizer, eos_ids=None) -> "TokenPieces":
        """Index ``tokenizer``'s vocabulary; ``eos_ids`` defaults to its EOS token."""
        if eos_ids is None:
            eos_ids = [tokenizer.eos_token_id if tokenizer.eos_token_id is not None else tokenizer.bos_token_id]
        return cls(token_pieces(tokenizer), eos_ids)


# -- numbers ---------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def _prefix_index(digits: int):
    """For every value below ``10**digits``: where its n-digit prefixes sit in a prefix table.

    Returns ``idx (10**digits, digits) int64``, ``valid`` (same shape, bool: the
    value has at least n digits) and ``offsets (digits + 1,)`` (level n starts
    at ``offsets[n - 1]``; level n has ``10**n`` entries).
    """
    v = np.arange(10 ** digits, dtype=np.int64)[:, None]
    levels = np.arange(1, digits + 1)
    nd = np.searchsorted(10 ** levels, v, side="right") + 1
    offsets = np.cumsum(np.r_[0, 10 ** levels])
    idx = offsets[levels - 1] + v // 10 ** np.maximum(nd - levels, 0)
    return idx, levels <= nd, offsets


@lru_cache(maxsize=None)
def _full_counts(digits: int):
    """How many values below ``span = min(N_IDS, 10**digits)`` share each prefix: ``((t,) int64, span)``."""
    idx, valid, offsets = _prefix_index(digits)
    v = np.arange(min(N_IDS, 10 ** digits))
    return np.bincount(idx[v][valid[v]], minlength=offsets[-1]), v.size


class _Numbers:
    """The values a number may take, ``vals`` sorted ``(s,) int64``; vectorised tests on digit strings.

    A digit string is given as its value ``d`` and length ``n`` (``"05"`` is
    ``(5, 2)``); a leading zero is never valid. Values of at most
    :data:`_TABLE_DIGITS` digits are answered from a table of every prefix
    (one lookup), larger ones by binary search.
    """

    def __init__(self, vals):
        self.vals = np.asarray(vals, dtype=np.int64)
        self.digits = len(str(int(self.vals[-1]))) if self.vals.size else 0
        self.table = None
        if 0 < self.digits <= _TABLE_DIGITS:
            idx, valid, self.offsets = _prefix_index(self.digits)
            top = int(self.vals[-1]) + 1
            counts, span = _full_counts(self.digits)
            if top <= span and self.vals.size > span // 2:
                # most values below ``span`` (a loop's appendable ids): subtract the prefixes of the missing ones
                member = np.zeros(span, dtype=bool)
                member[self.vals] = True
                miss = np.flatnonzero(~member)
                self.table = (counts - np.bincount(idx[miss][valid[miss]], minlength=counts.size)) > 0
                self.member = member[:top]
            else:
                self.table = np.zeros(self.offsets[-1], dtype=bool)
                self.table[idx[self.vals][valid[self.vals]]] = True
                self.member = np.zeros(top, dtype=bool)
                self.member[self.vals] = True

    def has(self, word: str) -> bool:
        """Whether the digit string ``word`` is a value of the set (scalar :meth:`complete`)."""
        if not word or len(word) > _MAX_DIGITS or (len(word) > 1 and word[0] == "0"):
            return False
        v = int(word)
        if self.table is not None:
            return v < len(self.member) and bool(self.member[v])
        k = int(np.searchsorted(self.vals, v))
        return k < self.vals.size and int(self.vals[k]) == v

    def _bad(self, d, n):
        return (n < 1) | (n > _MAX_DIGITS) | ((n > 1) & (d < 10 ** np.maximum(n - 1, 0)))

    def _lookup(self, d, n):
        """Table prefix test (an n-digit prefix never has a leading zero, but ``"0"`` itself)."""
        ok = (n >= 1) & (n <= self.digits)
        ok[ok] = self.table[self.offsets[n[ok] - 1] + d[ok]]
        return ok

    def complete(self, d: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Digit strings ``(d, n)`` that are a value of the set."""
        if not self.vals.size:
            return np.zeros(d.shape, bool)
        if self.table is not None:
            ok = self._lookup(d, n)
            ok[ok] = self.member[np.minimum(d[ok], len(self.member) - 1)] & (d[ok] < len(self.member))
            return ok
        k = np.minimum(np.searchsorted(self.vals, d), self.vals.size - 1)
        return (self.vals[k] == d) & ~self._bad(d, n)

    def prefix(self, d: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Digit strings that begin some value of the set (the values themselves included)."""
        if self.table is not None:
            return self._lookup(d, n)
        ok = self.complete(d, n)
        if not self.vals.size:
            return ok
        bad = self._bad(d, n) | (d == 0)      # "0" is complete or nothing
        for j in range(1, max(1, self.digits - int(n.min(initial=1))) + 1):
            lo, hi = d * 10 ** j, (d + 1) * 10 ** j
            ok |= (np.searchsorted(self.vals, hi) > np.searchsorted(self.vals, lo)) & ~bad
        return ok

    @property
    def empty(self) -> bool:
        return not self.vals.size


# -- the state machine -----------------------------------------------------------------------

START, AFTER_E, AFTER_PR, AFTER_RE, AFTER_GP, AFTER_PG, LOOP = range(7)


@dataclass
class ConstraintState:
    """Where one sequence is in the grammar (SPEC.md section 5.1)."""

    phase: int = START
    count: int = 0
    remembered: tuple = (0,)
    selections: int = 0
    loop: tuple = ()
    pending: str | None = None        # the word being written
    kind: str | None = None           # its kind: E, Pr (remember), Pg (get), Re, gp, sv, I (an id)
    at_start: bool = True
    done: bool = False


def reserve_tokens(codebook_size: int, max_extrusions: int = SPEC_LIMITS.max_extrusions) -> int:
    """Tokens of budget below which :class:`TeeConstraint` steers a program to its end.

    Finishing from any state takes at most the rest of a word, then
    ``P<m> sv id id id E<k>`` and EOS, with one whitespace token and one token
    per character each (any tokenizer writes a word in at most that many).
    """
    word = 1 + max(4, len(str(codebook_size - 1)), len(str(max_extrusions)))
    return 8 * (1 + word) + 2


class TeeConstraint:
    """``LogitsProcessor`` that keeps every sampled TEE body valid.

    Parameters
    ----------
    pieces : TokenPieces
    codebook_size : int
        K: ``E<k>`` needs ``k < K``.
    max_new_tokens : int
        The generation budget; the program is steered to an end in time.
    max_extrusions : int
        Most ``E<k>`` (default: SPEC's ``max_extrusions``, 100,000).
    max_loop_ids : int
        Most ids of one ``sv`` loop, at least 3 (default: SPEC's ``max_loop_ids``, 1,024).
    max_selections : int, optional
        Most selections before one ``E<k>`` (default: no limit, as in SPEC).
    prompt_length : int, optional
        Tokens of the prompt (default: the width of the first ``input_ids``).
        Prompt tokens after leading special tokens are read as a body prefix.

    Attributes
    ----------
    seconds : float
        Time spent in calls, for measuring the constraint's cost.
    """

    def __init__(self, pieces: TokenPieces, codebook_size: int, *, max_new_tokens: int,
                 max_extrusions: int = SPEC_LIMITS.max_extrusions, max_loop_ids: int = SPEC_LIMITS.max_loop_ids,
                 max_selections: int | None = None, prompt_length: int | None = None):
        if codebook_size < 1 or max_new_tokens < 1 or max_extrusions < 1 or max_loop_ids < 3 or (
                max_selections is not None and max_selections < 1):
            raise ValueError("codebook_size, max_new_tokens, max_extrusions, max_selections >= 1 and max_loop_ids >= 3")
        self.pieces = pieces
        self.K = int(codebook_size)
        self.max_new = int(max_new_tokens)
        self.max_ext = int(max_extrusions)
        self.max_loop = int(max_loop_ids)
        self.max_sel = None if max_selections is None else int(max_selections)
        self.prompt_length = prompt_length
        self._E = _Numbers(np.arange(self.K))
        self.reserve = reserve_tokens(self.K, self.max_ext)
        # words the vocabulary can write at all: gp needs some P<m>, P<n> needs Re
        g = pieces.groups.get((True, "P"))
        self._any_p = g is not None and pieces.extendable and bool((g.lens == 0).any())
        self._p_words = frozenset(g.vals[g.lens > 0].tolist()) if g is not None else frozenset()
        self._can_re = (True, "", "Re") in pieces.literal
        self.states: list[ConstraintState] | None = None
        self.seconds = 0.0
        self._sets: dict = {}
        self._cache: dict = {}
        self._extensions: dict = {}
        self._seen = 0

    # -- what may come next --
    def _numbers(self, st: ConstraintState, kind: str) -> _Numbers:
        if kind == "E":
            return self._E
        if kind == "Pr":
            key = ("Pr", st.count)
        elif kind == "Pg":
            key = ("Pg", st.remembered)
        else:
            key = ("I", st.loop)
        got = self._sets.get(key)
        if got is None:
            vals = [st.count] if kind == "Pr" else st.remembered if kind == "Pg" else appendable_ids(st.loop)
            got = self._sets[key] = _Numbers(vals)
            if len(self._sets) > 8192:
                self._sets.clear()
        return got

    def _expect(self, st: ConstraintState, finish: bool) -> tuple[tuple[str, ...], bool]:
        """Kinds of the next word, and whether the program may end here."""
        more = not finish and st.count < self.max_ext
        gp = ("gp",) if self._any_p or not self._p_words.isdisjoint(st.remembered) else ()
        pr = ("Pr",) if self._can_re and (self._any_p or st.count in self._p_words) else ()
        ph = st.phase
        if ph == START:
            return ("E",) + gp if more else ("E",), False
        if ph == AFTER_E:
            return (("E",) + gp + pr if more else pr if not finish else ()), True
        if ph == AFTER_PR:
            return ("Re",), False
        if ph == AFTER_RE:
            return ("E",) + gp if more else (), True
        if ph == AFTER_GP:
            return ("Pg",), False
        if ph == AFTER_PG:
            return ("sv",), False
        L = len(st.loop)
        kinds = []
        if L < self.max_loop and not (finish and L >= 3):
            kinds.append("I")
        if L >= 3:
            kinds.append("E")
            if not finish and (self.max_sel is None or st.selections < self.max_sel):
                kinds.extend(gp)
        return tuple(kinds), False

    def _complete(self, st: ConstraintState) -> bool:
        w, k = st.pending, st.kind
        if k in _KEYWORDS:
            return w == k
        return self._numbers(st, k).has(w if k == "I" else w[1:])

    def _starts(self, st: ConstraintState, kinds, lead: bool, out: list) -> None:
        """Pieces (with or without leading whitespace) that start a word of one of ``kinds``."""
        for kind in kinds:
            if kind in _KEYWORDS:
                ids = self.pieces.literal.get((lead, "", kind))
                if ids is not None:
                    out.append(ids)
                continue
            g = self.pieces.groups.get((lead, "" if kind == "I" else kind[0]))
            if g is None:
                continue
            nums = self._numbers(st, kind)
            if nums.empty:
                continue
            test = nums.prefix if self.pieces.extendable else nums.complete
            if kind == "I":
                sel = g.lens > 0
                out.append(g.ids[sel][test(g.vals[sel], g.lens[sel])])
            else:
                out.append(g.ids[((g.lens == 0) & self.pieces.extendable) | test(g.vals, g.lens)])

    def _bare_start(self, st: ConstraintState, finish: bool) -> bool:
        """Whether a word may start without leading whitespace in ``st``, so that a whitespace piece may come first.

        An id is assumed to (its set is only computed if the model starts
        one): when none can follow after all, the rare case of a loop closed
        in by its own edges, a second whitespace and ``E<k>`` close the loop.
        """
        kinds = self._expect(st, finish)[0]
        if "I" in kinds and (False, "") in self.pieces.groups:
            return True
        bare: list = []
        self._starts(st, [k for k in kinds if k != "I"], False, bare)
        return any(b.size for b in bare)

    def _continuations(self, st: ConstraintState, out: list) -> None:
        """Pieces without leading whitespace that extend the pending word."""
        w, kind = st.pending, st.kind
        if kind in _KEYWORDS:
            ids = self.pieces.literal.get((False, w, kind))
            if ids is not None:
                out.append(ids)
            return
        g = self.pieces.groups.get((False, ""))
        if g is None:
            return
        digits = w if kind == "I" else w[1:]
        pv, pl = (int(digits), len(digits)) if digits else (0, 0)
        ext = self._extensions.get(pl)
        if ext is None:      # the bare digit pieces that fit after pl digits: ids, values, lengths, 10**len
            n = pl + g.lens
            sel = (g.lens > 0) & (n <= _MAX_DIGITS)
            ext = self._extensions[pl] = (g.ids[sel], g.vals[sel], n[sel], 10 ** g.lens[sel])
        ids, vals, n, scale = ext
        out.append(ids[self._numbers(st, kind).prefix(pv * scale + vals, n)])

    def allowed(self, st: ConstraintState, remaining: int) -> np.ndarray:
        """Token ids allowed next, ``(a,) int64`` (with ``remaining`` tokens of budget left)."""
        if st.done:
            return self.pieces.eos
        finish = remaining <= self.reserve
        last = remaining <= 1
        key = (st.phase, st.pending, st.kind, st.at_start, finish, last, remaining - 1 <= self.reserve,
               remaining <= 2, st.count, st.selections, st.remembered, st.loop)
        got = self._cache.get(key)
        if got is not None:
            return got
        out: list = []
        if st.pending is None:
            kinds, eos = self._expect(st, finish)
            if not last:
                self._starts(st, kinds, False, out)
                if st.at_start or not any(o.size for o in out):
                    # after whitespace, when no word can start bare, a second whitespace is still TEE
                    self._starts(st, kinds, True, out)
            if eos and not st.at_start:
                out.append(self.pieces.eos)
        else:
            complete = self._complete(st)
            if not last and not (finish and complete):
                self._continuations(st, out)
            if complete:
                nxt = self._after(st)
                kinds, eos = self._expect(nxt, finish)
                if not last:
                    if remaining - 1 > 1 and self._bare_start(nxt, remaining - 1 <= self.reserve):
                        out.append(self.pieces.ws)
                    self._starts(nxt, kinds, True, out)
                if eos:
                    out.append(self.pieces.eos)
        ids = np.concatenate(out) if out else np.zeros(0, np.int64)      # the classes are disjoint
        if not ids.size:          # no valid way on (the budget is too small): end rather than fail
            ids = self.pieces.eos
        if len(self._cache) > 65536:
            self._cache.clear()
        self._cache[key] = ids
        return ids

    # -- consuming tokens --
    def _after(self, st: ConstraintState) -> ConstraintState:
        """The state once the pending word is complete (a new object)."""
        nxt = ConstraintState(st.phase, st.count, st.remembered, st.selections, st.loop, None, None, False, st.done)
        w, kind = st.pending, st.kind
        if kind == "E":
            nxt.phase, nxt.count, nxt.selections, nxt.loop = AFTER_E, st.count + 1, 0, ()
        elif kind == "Pr":
            nxt.phase = AFTER_PR
        elif kind == "Re":
            nxt.phase, nxt.remembered = AFTER_RE, st.remembered + (st.count,)
        elif kind == "gp":
            nxt.phase, nxt.selections = AFTER_GP, st.selections + 1
        elif kind == "Pg":
            nxt.phase = AFTER_PG
        elif kind == "sv":
            nxt.phase, nxt.loop = LOOP, ()
        else:
            nxt.loop = st.loop + (int(w),)
        return nxt

    def _begin(self, st: ConstraintState, frag: str) -> None:
        c = frag[0]
        if c.isdigit():
            st.kind = "I"
        elif c == "E":
            st.kind = "E"
        elif c == "P":
            st.kind = "Pr" if st.phase == AFTER_E else "Pg"
        else:
            st.kind = next(kw for kw in _KEYWORDS if kw[0] == c)
        st.pending = frag

    def feed(self, st: ConstraintState, token: int) -> ConstraintState:
        """The state after ``token`` (which must be allowed)."""
        if st.done:
            return st
        if token in self._eos_set:
            if st.pending is not None:
                st = self._after(st)
            st.done = True
            return st
        lead, frag = self.pieces.info[token]
        if lead and st.pending is not None:
            st = self._after(st)
        if frag:
            if st.pending is None:
                self._begin(st, frag)
            else:
                st.pending += frag
        st.at_start = False
        return st

    @property
    def _eos_set(self) -> set:
        s = getattr(self, "_eos_cache", None)
        if s is None:
            s = self._eos_cache = set(self.pieces.eos.tolist())
        return s

    def _read_prompt(self, row: list[int]) -> ConstraintState:
        st = ConstraintState()
        i = 0
        while i < len(row) and (row[i] >= self.pieces.size or self.pieces.info[row[i]] is None) \
                and row[i] not in self._eos_set:
            i += 1
        for t in row[i:]:
            if t not in set(self.allowed(st, self.max_new + 1).tolist()):
                raise ValueError("the prompt is not the start of a valid TEE body")
            st = self.feed(st, t)
        return st

    # -- the LogitsProcessor protocol --
    def __call__(self, input_ids, scores):
        import torch

        t0 = time.perf_counter()
        width = input_ids.shape[1]
        if self.states is None:
            if self.prompt_length is None:
                self.prompt_length = width
            self.states = [self._read_prompt(r) for r in input_ids[:, :self.prompt_length].tolist()]
            self._seen = self.prompt_length
        new = input_ids[:, self._seen:].tolist()
        self._seen = width
        remaining = self.max_new - (width - self.prompt_length)
        mask = np.ones(tuple(scores.shape), dtype=bool)
        rows = []
        for r, toks in enumerate(new):
            st = self.states[r]
            for t in toks:
                st = self.feed(st, t)
            self.states[r] = st
            rows.append(self.allowed(st, remaining))
        cols = np.concatenate(rows)
        keep = cols < mask.shape[1]
        mask[np.repeat(np.arange(len(rows)), [a.size for a in rows])[keep], cols[keep]] = False
        scores[torch.from_numpy(mask).to(scores.device)] = float("-inf")     # index_put: faster than masked_fill
        self.seconds += time.perf_counter() - t0
        return scores


def first_forbidden(constraint: TeeConstraint, ids) -> int | None:
    """Replay a sequence through ``constraint``: the position of its first forbidden token, or None.

    Parameters
    ----------
    constraint : TeeConstraint
        Used as in generation: the budget left before token ``i`` is
        ``constraint.max_new - i``.
    ids : sequence of int
        The tokens after BOS: a body's tokens, then EOS.
    """
    st = ConstraintState()
    for i, t in enumerate(ids):
        if t not in set(constraint.allowed(st, constraint.max_new - i).tolist()):
            return i
        st = constraint.feed(st, t)
    return None

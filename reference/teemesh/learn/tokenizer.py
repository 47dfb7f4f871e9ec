"""TEE tokenizers built with the ``tokenizers`` library, as ``PreTrainedTokenizerFast``.

A training sample is the *body* of one TEE program (:func:`body_text`): its
tokens joined by single spaces, wrapped in BOS/EOS (:func:`encode_sample`).
Two kinds:

- ``"digit"`` (the default): a word splits into its letter part, marked as the
  start of a word with ``▁`` (U+2581, as in SentencePiece), and one token per
  digit: ``E8124`` is ``▁E 8 1 2 4``, the id ``305`` is ``▁ 3 0 5``. The
  vocabulary is 20 tokens (4 special, ``▁E ▁P ▁Re ▁gp ▁sv ▁`` and 10 digits)
  whatever the codebook size.
- ``"word"``: every TEE word is one token (``▁E8124``), from a given word list
  (:func:`word_vocabulary`: every ``E<k>`` of the codebook, ``P<n>``, the
  generic-extrusion ids and the keywords); the vocabulary grows with K.

In both, a token that begins a TEE word starts with ``▁`` and decoding joins
tokens and turns each ``▁`` into a space, so ``decode(encode(body)) == body``.
The tokenizer adds no special tokens by itself; :func:`encode_sample` adds
BOS and EOS, and works with a base model's own tokenizer too.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = ["KINDS", "SPECIAL_TOKENS", "WORD_START", "DIGIT_PIECES", "make_tokenizer", "word_vocabulary",
           "body_text", "encode_sample", "sample_markers"]

#: Tokenizer kinds of :func:`make_tokenizer`.
KINDS = ("digit", "word")
#: pad, bos, eos, unk (ids 0 to 3 in both kinds).
SPECIAL_TOKENS = ("<pad>", "<s>", "</s>", "<unk>")
#: Marks the first token of a TEE word.
WORD_START = "\u2581"
#: The non-special tokens of the digit-split kind.
DIGIT_PIECES = tuple(WORD_START + w for w in ("E", "P", "Re", "gp", "sv", "")) + tuple("0123456789")
_KEYWORDS = ("Re", "gp", "sv")
_COMMENT = re.compile(r"#[^\n]*")


def body_text(tee_text: str) -> str:
    """The body tokens of a TEE program joined by single spaces.

    Comments and directive lines (lines whose first word starts with ``%``)
    are dropped; the header of a generated program is rebuilt from the
    model's metadata.

    Parameters
    ----------
    tee_text : str
        A TEE program (assumed valid; nothing is checked here).

    Returns
    -------
    str
        For example ``"E0 E1 P2 Re gp P2 sv 3969 4033 651 625 E2 E0"``.
    """
    words = []
    for line in tee_text.splitlines():
        parts = _COMMENT.sub("", line).split()
        if parts and not parts[0].startswith("%"):
            words.extend(parts)
    return " ".join(words)


def word_vocabulary(k: int, max_extrusions: int) -> list[str]:
    """Every word a program on a ``k``-record codebook can use, for the ``"word"`` kind.

    Parameters
    ----------
    k : int
        Codebook size: ``E0`` .. ``E<k-1>``.
    max_extrusions : int
        Largest extrusion number: ``P0`` (the seed's start patch) ..
        ``P<max_extrusions>``.

    Returns
    -------
    list of str
        ``E`` words, ``P`` words, the generic-extrusion ids ``0`` ..
        ``N_IDS - 1`` and ``Re gp sv``, in that order.
    """
    from ..geometry.generic import N_IDS

    return ([f"E{i}" for i in range(k)] + [f"P{n}" for n in range(max_extrusions + 1)]
            + [str(i) for i in range(N_IDS)] + list(_KEYWORDS))


def make_tokenizer(kind: str = "digit", words: Iterable[str] | None = None):
    """A TEE tokenizer.

    Parameters
    ----------
    kind : {"digit", "word"}
        Digit-split (vocabulary 20) or whole-word.
    words : iterable of str, optional
        The words of the ``"word"`` kind (without ``▁``; duplicates ignored,
        first occurrence order kept), e.g. :func:`word_vocabulary`. Required
        for ``"word"``, not allowed for ``"digit"``.

    Returns
    -------
    transformers.PreTrainedTokenizerFast
        With ``pad_token="<pad>"`` (id 0), ``bos_token="<s>"`` (1),
        ``eos_token="</s>"`` (2), ``unk_token="<unk>"`` (3); adds no special
        tokens when encoding. ``save_pretrained`` / ``AutoTokenizer.from_pretrained``
        round-trip it.

    Raises
    ------
    ValueError
        An unknown ``kind``, or ``words`` missing or given for the wrong kind.
    """
    from tokenizers import Regex, Tokenizer, decoders, normalizers, pre_tokenizers
    from tokenizers.models import WordLevel
    from transformers import PreTrainedTokenizerFast

    if kind not in KINDS:
        raise ValueError(f"unknown tokenizer kind {kind!r}; use one of {', '.join(KINDS)}")
    if kind == "digit":
        if words is not None:
            raise ValueError("the digit tokenizer takes no word list")
        pieces = list(DIGIT_PIECES)
    else:
        if words is None:
            raise ValueError("the word tokenizer needs its word list (see word_vocabulary)")
        pieces = [WORD_START + w for w in dict.fromkeys(words)]
    vocab = {t: i for i, t in enumerate(list(SPECIAL_TOKENS) + pieces)}
    tok = Tokenizer(WordLevel(vocab, unk_token="<unk>"))
    tok.normalizer = normalizers.Sequence([normalizers.Replace(Regex(r"\s+"), " "), normalizers.Strip()])
    meta = pre_tokenizers.Metaspace(replacement=WORD_START, prepend_scheme="always", split=True)
    if kind == "digit":
        tok.pre_tokenizer = pre_tokenizers.Sequence(
            [meta, pre_tokenizers.Split(Regex("[0-9]"), behavior="isolated")])
    else:
        tok.pre_tokenizer = meta
    tok.decoder = decoders.Metaspace(replacement=WORD_START, prepend_scheme="always", split=True)
    return PreTrainedTokenizerFast(tokenizer_object=tok, pad_token="<pad>", bos_token="<s>", eos_token="</s>",
                                   unk_token="<unk>", clean_up_tokenization_spaces=False)


def sample_markers(tokenizer) -> tuple[int, int]:
    """``(bos_id, eos_id)`` that wrap a sample: the tokenizer's BOS, or its EOS when it has none.

    Works for the TEE tokenizers and for a base model's own tokenizer (GPT-2
    style tokenizers have only an end-of-text token).

    Raises
    ------
    ValueError
        The tokenizer has neither BOS nor EOS.
    """
    eos = tokenizer.eos_token_id
    bos = tokenizer.bos_token_id
    if eos is None:
        if bos is None:
            raise ValueError("the tokenizer has neither a BOS nor an EOS token")
        eos = bos
    return (eos if bos is None else bos), eos


def encode_sample(tokenizer, body: str) -> list[int]:
    """Token ids of one training sample: BOS, the body's tokens, EOS.

    Parameters
    ----------
    tokenizer : transformers.PreTrainedTokenizerBase
    body : str
        A program body (:func:`body_text`).

    Returns
    -------
    list of int
    """
    bos, eos = sample_markers(tokenizer)
    return [bos] + list(tokenizer.encode(body, add_special_tokens=False)) + [eos]

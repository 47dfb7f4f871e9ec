"""Learning to write TEE: tokenizers, token files, training and sampling.

The only part of teemesh that imports torch and transformers; nothing else
imports this package, and importing it imports nothing heavy. Modules:

- :mod:`~teemesh.learn.tokenizer`: TEE tokenizers (digit-split, whole-word)
  built with the ``tokenizers`` library as ``PreTrainedTokenizerFast``;
- :mod:`~teemesh.learn.prepare`: programs to nanoGPT-style token files;
- :mod:`~teemesh.learn.train`: training a causal LM (a small Llama from a
  config, or a local base model) with atomic checkpoints and resume;
- :mod:`~teemesh.learn.model`: loading a trained model with its tokenizer and
  metadata; turning a GGUF file into a local checkpoint.
"""

from ..errors import TeemeshError

__all__ = ["LearnError"]


class LearnError(TeemeshError):
    """Input to preparation, training or loading that cannot be used (a clear message and a hint)."""

    code = "TM-LEARN"


def check_keys(doc: dict, path, hint: str, **kinds) -> None:
    """Raise :class:`LearnError` unless each ``key`` of ``doc`` has its kind: ``"int"`` (not a
    bool), ``"int?"`` (or null), ``"str"``, ``"str?"``, ``"dict"``, or a tuple of allowed values."""
    names = {"int": int, "str": str, "dict": dict}
    for key, kind in kinds.items():
        value = doc.get(key)
        if isinstance(kind, tuple):
            ok = value in kind
        else:
            ok = (value is None and kind.endswith("?")) or (
                isinstance(value, names[kind.rstrip("?")]) and not isinstance(value, bool))
        if not ok:
            raise LearnError(f"{path}: key {key!r} is {str(value)[:40]!r}, expected "
                             f"{'one of ' + ', '.join(map(str, kind)) if isinstance(kind, tuple) else kind}",
                             hint=hint)

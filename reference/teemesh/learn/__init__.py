"""Learning to write TEE: tokenizers, token files, training, sampling, completion, evaluation.

The only part of teemesh that imports torch and transformers; only the demo
and the commands import it, and importing it imports nothing heavy (its
names below load on first use). Modules:

- :mod:`~teemesh.learn.tokenizer`: TEE tokenizers (digit-split, whole-word)
  built with the ``tokenizers`` library as ``PreTrainedTokenizerFast``;
- :mod:`~teemesh.learn.prepare`: programs to nanoGPT-style token files;
- :mod:`~teemesh.learn.seeds`: the seed mesh a folder of programs starts on;
- :mod:`~teemesh.learn.train`: training a causal LM (a small Llama from a
  config, or a local base model) with atomic checkpoints and resume;
- :mod:`~teemesh.learn.model`: loading a trained model with its tokenizer,
  metadata, codebook and seed; turning a GGUF file into a local checkpoint;
- :mod:`~teemesh.learn.constrain` (on :mod:`~teemesh.learn.loops`): the
  grammar-and-state constraint of decoding;
- :mod:`~teemesh.learn.sample`, :mod:`~teemesh.learn.complete`: sampling
  programs and completing a feature on a mesh;
- :mod:`~teemesh.learn.evaluate`: MMD, COV, 1-NNA and the ceiling rows.
"""

from ..errors import TeemeshError
from ..lazy import lazy_names

_LAZY = {
    "make_tokenizer": "teemesh.learn.tokenizer", "TrainConfig": "teemesh.learn.train",
    "load_model": "teemesh.learn.model", "model_codebook": "teemesh.learn.model", "model_seed": "teemesh.learn.model",
    "default_model": "teemesh.learn.model", "TeeConstraint": "teemesh.learn.constrain",
    "sample_programs": "teemesh.learn.sample", "evaluate_sets": "teemesh.learn.evaluate",
}

__all__ = ["LearnError", *_LAZY]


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


__getattr__, __dir__ = lazy_names(__name__, _LAZY)

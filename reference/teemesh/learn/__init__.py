"""Learning to write TEE: tokenizers, token files, training and sampling (issue 7).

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

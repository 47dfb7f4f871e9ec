"""Digit-split against whole-word TEE tokenizers: which trains the better model in the same time?

For each kind, ``teemesh prepare`` tokenises the same programs folder and ``teemesh train``
trains the default small Llama (:class:`teemesh.learn.train.TrainConfig`) for about the same
number of training-loop seconds: a 3-step calibration run measures the seconds per step, then
the real run takes ``budget / seconds_per_step`` steps (warm-up 10% of them). The figure
compared is the validation loss per TEE word (nats; ``val_loss`` per token times tokens per word of the
validation split, EOS counted as a word), so that different tokenisations compare fairly.

Usage: ``python benchmarks/bench_tokenizers.py [CB.programs] [--budget SECONDS] [--quick]``.
Without a folder (or with ``--quick``) programs of meshes grown by random extrusions are made
in a temp folder. The last line is ``RESULT digit_nats_per_word=... word_nats_per_word=...
digit_vocab=... word_vocab=... digit_tok_s=... word_tok_s=... digit_steps=... word_steps=...
digit_words_s=... word_words_s_k1000=... word_words_s_k20000=...`` (the last three: training
throughput in TEE words per second of the default model, random tokens, whole-word vocabularies
for K = 1,000 and 20,000).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("TEEMESH_PROGRESS", "0")

from teemesh.learn.prepare import prepare  # noqa: E402
from teemesh.learn.train import TrainConfig, train  # noqa: E402


def grown_programs(folder: Path, n: int) -> Path:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from learn_programs import write_programs

    return write_programs(folder, n_meshes=n, extrusions=8, orders=3)


def run(kind: str, programs: Path, work: Path, budget: float, cfg: dict) -> dict:
    prep = work / f"prep-{kind}"
    meta = prepare(programs, prep, tokenizer=kind, force=True)
    cal = train(TrainConfig(prep=str(prep), out=str(work / f"cal-{kind}"), steps=3, warmup=1, eval_interval=3,
                            eval_windows=1, checkpoint_interval=0, force=True, **cfg))
    steps = max(5, int(budget / (cal["seconds"] / 3)))
    info = train(TrainConfig(prep=str(prep), out=str(work / f"model-{kind}"), steps=steps,
                             warmup=max(1, steps // 10), eval_interval=steps, checkpoint_interval=0, force=True,
                             **cfg))
    info["vocab"] = meta["vocab_size"]
    info["tokens_per_word"] = meta["splits"]["val"]["tokens"] / meta["splits"]["val"]["words"]
    return info


def words_per_second(vocab: int, tokens_per_word: float, steps: int = 3) -> float:
    """Training throughput of the default model with a ``vocab``-token vocabulary, in TEE words/s."""
    import numpy as np
    import torch
    from transformers import LlamaConfig, LlamaForCausalLM

    cfg = TrainConfig()
    torch.manual_seed(0)
    model = LlamaForCausalLM(LlamaConfig(
        vocab_size=vocab, hidden_size=cfg.hidden_size, intermediate_size=cfg.intermediate_size,
        num_hidden_layers=cfg.layers, num_attention_heads=cfg.heads, num_key_value_heads=cfg.heads,
        max_position_embeddings=cfg.block_size, tie_word_embeddings=True))
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    x = torch.from_numpy(np.random.default_rng(0).integers(4, vocab, size=(steps + 1, cfg.batch_size,
                                                                            cfg.block_size)))
    for s in range(steps + 1):
        if s == 1:
            t0 = time.perf_counter()
        model(input_ids=x[s], labels=x[s]).loss.backward()
        opt.step()
        opt.zero_grad()
    return steps * cfg.batch_size * cfg.block_size / (time.perf_counter() - t0) / tokens_per_word


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("programs", nargs="?", help="a CB.programs folder (default: grown meshes)")
    ap.add_argument("--budget", type=float, default=None, help="seconds of training per tokenizer")
    ap.add_argument("--quick", action="store_true", help="tiny data, 20 s budget")
    args = ap.parse_args()
    budget = args.budget or (20.0 if args.quick else 180.0)
    cfg = {"block_size": 256} if args.quick else {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        programs = Path(args.programs) if args.programs and not args.quick else grown_programs(work / "CB", 10)
        res = {kind: run(kind, programs, work, budget, cfg) for kind in ("digit", "word")}
    from teemesh.geometry.generic import N_IDS

    # throughput against K: the whole-word softmax grows with the codebook, the digit one does not
    sweep = {k: words_per_second(4 + k + 64 + N_IDS + 3, 1.0) for k in (1000, 20000)}
    sweep_digit = words_per_second(20, res["digit"]["tokens_per_word"])
    print(f"{'kind':6} {'vocab':>6} {'params':>8} {'steps':>6} {'train s':>8} {'tok/s':>7} {'tok/word':>8} "
          f"{'val nats/tok':>12} {'val nats/word':>13}")
    for kind, r in res.items():
        print(f"{kind:6} {r['vocab']:6d} {r['parameters']:8d} {r['steps']:6d} {r['seconds']:8.1f} "
              f"{r['tokens_per_second']:7.0f} {r['tokens_per_word']:8.2f} {r['val_loss']:12.3f} "
              f"{r['val_nats_per_word']:13.3f}")
    print("training words/s: digit " + f"{sweep_digit:.0f}" + "".join(
        f", word K={k} {v:.0f}" for k, v in sweep.items()))
    d, w = res["digit"], res["word"]
    print(f"RESULT digit_nats_per_word={d['val_nats_per_word']:.3f} word_nats_per_word={w['val_nats_per_word']:.3f} "
          f"digit_vocab={d['vocab']} word_vocab={w['vocab']} digit_tok_s={d['tokens_per_second']:.0f} "
          f"word_tok_s={w['tokens_per_second']:.0f} digit_steps={d['steps']} word_steps={w['steps']} "
          f"digit_words_s={sweep_digit:.0f} " + " ".join(f"word_words_s_k{k}={v:.0f}" for k, v in sweep.items()))


if __name__ == "__main__":
    main()

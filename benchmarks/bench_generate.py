"""Training and sampling throughput of the default TEE model on this machine, constrained vs not.

The model is the default of ``teemesh train`` (:class:`teemesh.learn.train.TrainConfig`: a small
Llama from ``LlamaConfig``) with the default digit-split tokenizer, randomly initialised (speed
does not depend on the weights; an untrained model is the constraint's worst case, its selection
loops being long random polygons), or a trained model folder given with ``--model``. Measured:

- training tokens/s: AdamW steps (forward, backward, update) on ``batch x block`` windows;
- sampling tokens/s: ``model.generate`` with temperature 1 and top-k 50, unconstrained (no EOS,
  so every step is a token) and through :class:`teemesh.learn.constrain.TeeConstraint`, at batch
  sizes 1 and 16 (the fastest of 2 or 3 identical runs: the machine may be shared); the
  constraint's share is the time spent in it over the time of ``generate``;
- the share of constrained samples that parse and validate (must be 1).

Usage: ``python benchmarks/bench_generate.py [--quick] [--model MODEL] [--threads N]``. The last line is
``RESULT train_tok_s=... sample_tok_s=... constrained_tok_s=... overhead=...`` (overhead: the
constraint's share of sampling time at batch 16, the largest).
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np
import torch
from transformers import LlamaConfig, LlamaForCausalLM, LogitsProcessorList

from teemesh.learn.constrain import TeeConstraint, TokenPieces, _closing_clear, appendable_ids
from teemesh.learn.tokenizer import make_tokenizer
from teemesh.learn.train import TrainConfig
from teemesh.tee import check

K = 64          # codebook size of the random model (only bounds E<k>)


def make_model(tok) -> LlamaForCausalLM:
    cfg = TrainConfig()
    torch.manual_seed(0)
    return LlamaForCausalLM(LlamaConfig(
        vocab_size=len(tok), hidden_size=cfg.hidden_size, intermediate_size=cfg.intermediate_size,
        num_hidden_layers=cfg.layers, num_attention_heads=cfg.heads, num_key_value_heads=cfg.heads,
        max_position_embeddings=cfg.block_size, bos_token_id=tok.bos_token_id, eos_token_id=tok.eos_token_id,
        pad_token_id=tok.pad_token_id, tie_word_embeddings=True))


def train_throughput(model, vocab: int, batch: int, block: int, steps: int) -> float:
    model.train()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    rng = np.random.default_rng(0)
    x = torch.from_numpy(rng.integers(4, vocab, size=(steps + 1, batch, block)))
    loss = model(input_ids=x[0], labels=x[0]).loss       # warm-up step, not timed
    loss.backward()
    opt.step()
    opt.zero_grad()
    t0 = time.perf_counter()
    for s in range(1, steps + 1):
        loss = model(input_ids=x[s], labels=x[s]).loss
        loss.backward()
        opt.step()
        opt.zero_grad()
    return steps * batch * block / (time.perf_counter() - t0)


def sample_throughput(model, tok, pieces, batch: int, max_new: int, constrained: bool, k: int = K,
                      seed: int = 0) -> dict:
    model.eval()
    inp = torch.full((batch, 1), tok.bos_token_id, dtype=torch.long)
    procs = LogitsProcessorList()
    proc = None
    appendable_ids.cache_clear()        # no help from an earlier run with the same loops
    _closing_clear.cache_clear()
    if constrained:
        proc = TeeConstraint(pieces, k, max_new_tokens=max_new, prompt_length=1)
        procs.append(proc)
    torch.manual_seed(seed)
    t0 = time.perf_counter()
    with torch.no_grad():
        out = model.generate(inp, attention_mask=torch.ones_like(inp), do_sample=True, temperature=1.0, top_k=50,
                             max_new_tokens=max_new, logits_processor=procs, pad_token_id=tok.pad_token_id,
                             eos_token_id=tok.eos_token_id if constrained else None,
                             min_new_tokens=0)
    seconds = time.perf_counter() - t0
    rows = out[:, 1:].tolist()
    tokens, valid = 0, 0
    for row in rows:
        if constrained and tok.eos_token_id in row:
            row = row[:row.index(tok.eos_token_id)]
        tokens += len(row)
        if constrained:
            body = tok.decode(row, skip_special_tokens=True)
            valid += check(f"%TEE 1.1\n%seed pillow\n{body}\n", codebook_size=k).valid
    return {"tokens": tokens, "steps": out.shape[1] - 1, "seconds": seconds, "tok_s": tokens / seconds,
            "ms_per_step": 1e3 * seconds / max(1, out.shape[1] - 1),
            "constraint_s": proc.seconds if proc else 0.0, "valid": valid, "n": len(rows)}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and tokens")
    ap.add_argument("--model", metavar="MODEL", help="a trained model folder (`teemesh train`) to sample from")
    ap.add_argument("--threads", type=int, help="torch threads (default: torch's choice)")
    args = ap.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.model:
        from teemesh.learn.model import load_model

        model, tok, meta = load_model(args.model)
        k = int(meta["k"])
    else:
        k = K
        tok = make_tokenizer("digit")
        model = make_model(tok)
    pieces = TokenPieces.from_tokenizer(tok)
    n_params = sum(p.numel() for p in model.parameters())
    cfg = TrainConfig()
    steps = 3 if args.quick else 10
    block = min(cfg.block_size, model.config.max_position_embeddings)
    train = train_throughput(copy.deepcopy(model), len(tok), cfg.batch_size, block, steps)
    print(f"model: {args.model or 'random'}, Llama {n_params / 1e6:.2f}M parameters, {len(tok)} tokens, "
          f"torch threads {torch.get_num_threads()}")
    print(f"training: {train:,.0f} tokens/s (batch {cfg.batch_size} x {block}, {steps} AdamW steps, random tokens)")
    max_new = 96 if args.quick else 256
    repeats = 2 if args.quick else 3
    results = {}
    for batch in (1, 16):
        # the fastest of a few runs (same seeds, same tokens): the machine may be shared
        free = min((sample_throughput(model, tok, pieces, batch, max_new, False, k) for _ in range(repeats)),
                   key=lambda r: r["seconds"])
        con = min((sample_throughput(model, tok, pieces, batch, max_new, True, k) for _ in range(repeats)),
                  key=lambda r: r["seconds"])
        share = con["constraint_s"] / con["seconds"]
        results[batch] = (free, con, share)
        print(f"sampling batch {batch:2d}: unconstrained {free['tok_s']:7.0f} tok/s "
              f"({free['ms_per_step']:.2f} ms/step), "
              f"constrained {con['tok_s']:7.0f} tok/s ({con['ms_per_step']:.2f} ms/step), constraint "
              f"{100 * share:.1f}% of sampling time; {con['valid']}/{con['n']} constrained samples valid")
    free, con, share = results[16]
    valid = sum(r[1]["valid"] for r in results.values()) / sum(r[1]["n"] for r in results.values())
    print(f"RESULT train_tok_s={train:.0f} sample_tok_s={free['tok_s']:.0f} constrained_tok_s={con['tok_s']:.0f} "
          f"overhead={share:.3f} overhead_b1={results[1][2]:.3f} valid={valid:.3f} params={n_params}")


if __name__ == "__main__":
    main()

"""Generation: sample quality against training time, and training and sampling throughput.

**Quality** (the shipped model's recipe, ``teemesh.learn.model.DEFAULT_MODEL_RECIPE``: 600 hands, 24 of
them held out for test, 3 topological orders each, K = 256, whole-word tokens, valid programs only) is
prepared once into ``--work``; then for each training budget
(5, 10 and 30 minutes; ``--quick``: 16 hands, 1 order, K = 8, budgets of 1, 2 and 3 minutes; a budget
whose model and row an earlier run left in ``--work`` is kept, so an interrupted run resumes) a
3-step calibration gives the seconds per step, ``teemesh train`` runs ``budget / seconds_per_step``
steps of the default model, 32 constrained samples (8 with ``--quick``) are drawn with the recipe's
sampling settings (``teemesh.learn.model.DEFAULT_MODEL_SAMPLING``, redraws included) and built, and
1-NNA, COV and the face-count distance (1-D Wasserstein) against the test split are measured,
beside the ceiling rows (the training meshes, and the test meshes rebuilt through the codebook). The curve is written to ``--work``/generate_quality.png.

**Throughput** of the default small Llama at the shipped model's size (whole-word vocabulary of a
K = 256 codebook), randomly initialised (speed does not depend on the weights; an untrained model is
the constraint's worst case, its selection loops being long random polygons), or of a trained model
folder given with ``--model``:

- training tokens/s: AdamW steps (forward, backward, update) on ``batch x block`` windows;
- sampling tokens/s: ``model.generate`` with temperature 1 and top-k 50, unconstrained (no EOS, so
  every step is a token) and through :class:`teemesh.learn.constrain.TeeConstraint`, at batch sizes 1
  and 16 (the fastest of 2 or 3 identical runs: the machine may be shared); the constraint's share is
  the time spent in it over the time of ``generate``;
- the share of constrained samples that parse and validate (must be 1).

Usage: ``python benchmarks/bench_generate.py [--quick] [--work DIR] [--model MODEL] [--threads N]
[--no-quality]``. The last line is ``RESULT train_tok_s=... sample_tok_s=... constrained_tok_s=...
overhead=... overhead_b1=... valid=... params=...`` followed, unless ``--no-quality``, by
``nna_<m>m=... cov_<m>m=... faces_w_<m>m=... built_<m>m=... geo_ok_<m>m=...`` for each budget of
``m`` minutes and ``ceiling_train_nna=... ceiling_codebook_nna=...``.
"""

from __future__ import annotations

import argparse
import copy
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from transformers import LlamaConfig, LlamaForCausalLM, LogitsProcessorList

from teemesh.learn.constrain import TeeConstraint, TokenPieces
from teemesh.learn.loops import appendable_ids, closing_clear
from teemesh.learn.model import DEFAULT_MODEL_RECIPE as RECIPE
from teemesh.learn.tokenizer import make_tokenizer, word_vocabulary
from teemesh.learn.train import TrainConfig
from teemesh.tee import check

K = RECIPE["k"]                     # codebook size of the random model (the shipped model's)
BLOCK = 448                         # windows of the timed steps (the shipped programs: at most 386 tokens)


def make_model(tok) -> LlamaForCausalLM:
    cfg = TrainConfig()
    torch.manual_seed(0)
    return LlamaForCausalLM(LlamaConfig(
        vocab_size=len(tok), hidden_size=cfg.hidden_size, intermediate_size=cfg.intermediate_size,
        num_hidden_layers=cfg.layers, num_attention_heads=cfg.heads, num_key_value_heads=cfg.heads,
        max_position_embeddings=BLOCK, bos_token_id=tok.bos_token_id, eos_token_id=tok.eos_token_id,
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
    closing_clear.cache_clear()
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


def recipe_data(work: Path, quick: bool) -> Path:
    """Dataset, decomposition, codebook and token files of the recipe (``DEFAULT_MODEL_RECIPE``) in ``work``
    (kept when there)."""
    from teemesh.codebook import build_codebook, decompose_dataset
    from teemesh.datasets import generate_dataset
    from teemesh.learn.prepare import prepare

    if (work / "prep" / "meta.json").exists():
        return work
    work.mkdir(parents=True, exist_ok=True)
    held = None if quick else RECIPE["held_out"]
    generate_dataset(RECIPE["family"], 16 if quick else RECIPE["meshes"], 0, work / "data", force=True, val=held,
                     test=held)
    decompose_dataset(work / "data", workers=2, orders=1 if quick else RECIPE["orders"], seed=0)
    cb = build_codebook(work / "data", 8 if quick else RECIPE["k"], work / "codebook.npz", seed=0, force=True,
                        encoding=RECIPE["encoding"], workers=2)
    prepare(cb.programs, work / "prep", tokenizer=RECIPE["tokenizer"], valid_only=not quick and RECIPE["valid_only"],
            force=True)
    return work


def quality(work: Path, quick: bool) -> str:
    """Train for each budget, sample, build and evaluate; the RESULT fields."""
    from teemesh.learn.evaluate import ceiling_rows, evaluate_sets, rebuild_programs
    from teemesh.learn.model import DEFAULT_MODEL_SAMPLING, load_model, model_codebook, model_seed
    from teemesh.learn.sample import sample_programs
    from teemesh.learn.train import train
    from teemesh.mesh.io import read_mesh

    recipe_data(work, quick)
    budgets, n = ((1, 2, 3), 8) if quick else ((5, 10, 30), 32)
    manifest = json.loads((work / "data" / "manifest.json").read_text())
    split = {s: [read_mesh(work / "data" / m["file"]) for m in manifest["meshes"] if m["split"] == s]
             for s in ("train", "test")}
    probe = train(TrainConfig(prep=str(work / "prep"), out=str(work / "probe"), steps=3,
                              batch_size=RECIPE["batch_size"], warmup=1,
                              checkpoint_interval=0, quiet=True, force=True))
    per_step = probe["seconds"] / 3
    done_path = work / "generate_quality.json"
    done = {r["minutes"]: r for r in json.loads(done_path.read_text())["rows"]} if done_path.exists() else {}
    rows, fields = [], []
    for minutes in budgets:
        if minutes in done and (work / f"model_{minutes}m" / "teemesh.json").is_file():
            rows.append(done[minutes])                      # a budget an earlier run in ``work`` measured
            print(f"{minutes} min: kept from {done_path}")
            fields += _fields(done[minutes])
            continue
        steps = max(10, int(minutes * 60 / per_step))
        out = work / f"model_{minutes}m"
        info = train(TrainConfig(prep=str(work / "prep"), out=str(out), steps=steps, batch_size=RECIPE["batch_size"],
                                 warmup=max(1, steps // 20), eval_interval=max(1, steps // 4),
                                 checkpoint_interval=0, quiet=True, force=True))
        model, tok, meta = load_model(out)
        res = sample_programs(model, tok, meta, model_codebook(out, meta), n, seed=0, start=model_seed(out, meta),
                              **DEFAULT_MODEL_SAMPLING)
        built = [(r.mesh.V, r.mesh.F) for r in res if r.mesh is not None]
        ev = evaluate_sets(built, split["test"], n_points=512) if built else None
        row = {"minutes": minutes, "steps": steps, "seconds": info["seconds"], "val_loss": info["val_loss"],
               "built": len(built) / n, "geo_ok": sum(bool(r.geometric_ok) for r in res) / n,
               "nna": ev and ev["nna"], "cov": ev and ev["cov"], "faces_w": ev and ev["faces"]["wasserstein"]}
        rows.append(row)
        print(f"{minutes} min ({steps} steps, {info['seconds']:.0f} s): val loss {info['val_loss']:.3f}, "
              f"built {row['built']:.2f}, geometric ok {row['geo_ok']:.2f}, 1-NNA {row['nna']}, COV {row['cov']}, "
              f"faces W1 {row['faces_w']}")
        fields += _fields(row)
        done_path.write_text(json.dumps({"rows": rows, "ceiling": None}, indent=1) + "\n")   # resumable
    from teemesh.tee.checking import load_codebook

    rebuilt, _ = rebuild_programs(work / "codebook.programs", load_codebook(work / "codebook.npz"), "test")
    ceiling = ceiling_rows(split["train"], split["test"], rebuilt, size=n, n_points=512)
    fields += [f"ceiling_train_nna={ceiling['train']['nna']}", f"ceiling_codebook_nna={ceiling['codebook']['nna']}"]
    _plot(rows, ceiling, work / "generate_quality.png")
    (work / "generate_quality.json").write_text(json.dumps({"rows": rows, "ceiling": ceiling}, indent=1) + "\n")
    return " ".join(fields)


def _fields(row: dict) -> list[str]:
    m = row["minutes"]
    return [f"nna_{m}m={row['nna']}", f"cov_{m}m={row['cov']}", f"faces_w_{m}m={row['faces_w']}",
            f"built_{m}m={row['built']:.2f}", f"geo_ok_{m}m={row['geo_ok']:.2f}"]


def _plot(rows: list, ceiling: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = [r["minutes"] for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    for key, style in (("nna", "o-"), ("cov", "s-")):
        ax[0].plot(m, [r[key] for r in rows], style, label=key.upper() if key == "cov" else "1-NNA")
    ax[0].axhline(ceiling["train"]["nna"], color="gray", ls="--", lw=1, label="1-NNA, training meshes")
    ax[0].axhline(0.5, color="k", lw=0.5)
    ax[0].set(xlabel="training minutes", ylim=(0, 1.02))
    ax[0].legend(fontsize=7)
    ax[1].plot(m, [r["faces_w"] for r in rows], "o-")
    ax[1].set(xlabel="training minutes", ylabel="face-count distance (W1)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and tokens")
    ap.add_argument("--model", metavar="MODEL", help="a trained model folder (`teemesh train`) to sample from")
    ap.add_argument("--threads", type=int, help="torch threads (default: torch's choice)")
    ap.add_argument("--work", metavar="DIR", help="folder for the data and models (reused when it has them)")
    ap.add_argument("--no-quality", action="store_true", help="throughput only")
    args = ap.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.model:
        from teemesh.learn.model import load_model

        model, tok, meta = load_model(args.model)
        k = int(meta["k"])
    else:
        k = K
        tok = make_tokenizer("word", words=word_vocabulary(K, 64))
        model = make_model(tok)
    pieces = TokenPieces.from_tokenizer(tok)
    n_params = sum(p.numel() for p in model.parameters())
    cfg = TrainConfig(batch_size=RECIPE["batch_size"])
    steps = 3 if args.quick else 10
    block = model.config.max_position_embeddings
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
    result = (f"RESULT train_tok_s={train:.0f} sample_tok_s={free['tok_s']:.0f} constrained_tok_s={con['tok_s']:.0f} "
              f"overhead={share:.3f} overhead_b1={results[1][2]:.3f} valid={valid:.3f} params={n_params}")
    if not args.no_quality:
        work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="bench-generate-"))
        result += " " + quality(work, args.quick)
    print(result)


if __name__ == "__main__":
    main()

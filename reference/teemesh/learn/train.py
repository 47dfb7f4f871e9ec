"""Training a causal language model on TEE token files (``teemesh train``).

One readable loop in the manner of nanoGPT's ``train.py``: every training
example is one whole sample (BOS, a program body, EOS) of ``PREP/train.bin``,
padded after its EOS with the loss masked there; the samples of step ``s``
are drawn from ``numpy.random.default_rng([seed, s, process])``, so the data
order is fixed by the seed and a resumed run sees the same batches. The
context (``block_size``) holds the longest prepared sample and the sampler's
finishing reserve (:func:`context_length`; a shorter one is refused), so the
model always sees a program's start and end together and sampling with the
default budget can write every training program. AdamW with linear warm-up
and cosine decay, gradient clipping, a validation loss over the first
``eval_windows`` validation samples every ``eval_interval`` steps.

The model is a small ``LlamaForCausalLM`` built from a ``LlamaConfig`` by
default, or a local base model (``base_model``: full fine-tuning, or LoRA
through ``peft`` with ``lora``). The loop runs through ``accelerate``'s
``Accelerator``: plain ``python`` / ``teemesh train`` uses one device (the
GPU when there is one, else the CPU); ``accelerate launch -m teemesh train ...``
runs data-parallel on several GPUs unchanged (each process draws its own
windows; the main process logs, checkpoints and saves).

Checkpoints (``MODEL/checkpoint.pt``: model and optimizer state, step,
history, config) are written every ``checkpoint_interval`` steps to a temp
file that replaces the old one atomically; ``resume`` continues from it
after a kill, losing at most the current interval, and reproduces the
uninterrupted run. The result, in ``MODEL/``: ``save_pretrained`` weights and
config (loadable by ``AutoModelForCausalLM.from_pretrained``), the tokenizer,
``teemesh.json`` (see :func:`train`), ``history.json`` and ``loss.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from ..entry import finite, integer, positive
from ..inputs import InputFileError, open_regular
from ..progress import progress
from . import LearnError
from .model import MODEL_FORMAT, load_base_model, save_pretrained_atomic
from .prepare import load_prepared, load_split

__all__ = ["TrainConfig", "add_arguments", "config_from_args", "train", "model_size",
           "context_length", "sample_starts"]

_CHECKPOINT = "checkpoint.pt"
# fields that may differ between an interrupted run and its resumption
_RUNTIME_FIELDS = {"resume", "force", "threads", "quiet", "out"}     # a moved run folder still resumes


def _opt(default, help: str):
    return field(default=default, metadata={"help": help})


@dataclass
class TrainConfig:
    """Settings of one training run (every field is a ``teemesh train`` flag, ``_`` -> ``-``).

    The default model (``hidden_size=128``, 4 layers, 4 heads, MLP 256:
    about 0.66M parameters with the digit tokenizer) trains to a useful TEE
    generator in a few minutes on 2 CPU cores.
    """

    prep: str = _opt("", "folder written by `teemesh prepare`")
    out: str = _opt("", "output model folder")
    base_model: str | None = _opt(None, "local checkpoint folder or .gguf file to fine-tune "
                                        "(default: the one `teemesh prepare --base-model` used)")
    lora: bool = _opt(False, "fine-tune the base model with LoRA adapters (needs peft), merged at the end")
    lora_r: int = _opt(8, "LoRA rank")
    hidden_size: int = _opt(128, "small Llama: hidden size")
    layers: int = _opt(4, "small Llama: decoder layers")
    heads: int = _opt(4, "small Llama: attention heads")
    intermediate_size: int = _opt(256, "small Llama: MLP size")
    block_size: int | None = _opt(None, "the model's context length in tokens (default: the longest prepared "
                                        "sample plus the sampler's finishing reserve, rounded up to 64)")
    batch_size: int = _opt(4, "windows per step (per process)")
    steps: int = _opt(150, "optimiser steps")
    lr: float = _opt(3e-3, "peak learning rate (use about 1e-4 for a pretrained base model)")
    min_lr: float = _opt(3e-4, "learning rate at the end of the cosine decay")
    warmup: int = _opt(20, "linear warm-up steps")
    weight_decay: float = _opt(0.1, "AdamW weight decay of the matrices")
    grad_clip: float = _opt(1.0, "clip the gradient norm to this (0: off)")
    eval_interval: int = _opt(25, "steps between validation losses")
    eval_windows: int = _opt(32, "most validation samples per evaluation")
    checkpoint_interval: int = _opt(25, "steps between checkpoints (0: none)")
    seed: int = _opt(0, "seed of the initial weights and of the data order")
    threads: int | None = _opt(None, "torch threads (default: the CPU cores this process may use)")
    mixed_precision: str = _opt("no", "accelerate mixed precision on GPUs: no, fp16 or bf16")
    resume: bool = _opt(False, "continue from MODEL/checkpoint.pt after an interruption")
    force: bool = _opt(False, "start over in an existing MODEL folder")
    quiet: bool = _opt(False, "print nothing but errors")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add one flag per :class:`TrainConfig` field (``prep`` positional, ``--out`` required)."""
    parser.add_argument("prep", metavar="PREP", help=fields(TrainConfig)[0].metadata["help"])
    parser.add_argument("--out", required=True, metavar="MODEL", help=fields(TrainConfig)[1].metadata["help"])
    for f in fields(TrainConfig)[2:]:
        flag = "--" + f.name.replace("_", "-")
        text = f.metadata["help"]
        if f.type == "bool":
            parser.add_argument(flag, action="store_true", help=text)
        elif f.name in ("base_model", "threads", "block_size"):
            parser.add_argument(flag, type=str if f.name == "base_model" else positive, default=None,
                                metavar="PATH" if f.name == "base_model" else "N", help=text)
        elif f.name == "mixed_precision":
            parser.add_argument(flag, choices=("no", "fp16", "bf16"), default=f.default, help=text)
        else:
            kind = {"int": integer, "float": finite}[f.type]
            parser.add_argument(flag, type=kind, default=f.default, metavar="N" if kind is integer else "X",
                                help=f"{text} (default %(default)s)")


def config_from_args(args) -> TrainConfig:
    """The :class:`TrainConfig` of parsed ``teemesh train`` arguments."""
    return TrainConfig(**{f.name: getattr(args, f.name) for f in fields(TrainConfig)})


def context_length(meta: dict) -> int:
    """The default context of a prepared folder: ``max_sample_tokens`` plus the finishing reserve, rounded up to 64."""
    from .constrain import reserve_tokens

    need = meta["max_sample_tokens"] + reserve_tokens(meta["k"])
    return -(-need // 64) * 64


def sample_starts(data: np.ndarray, meta: dict) -> np.ndarray:
    """``(n,) int64``: where each sample (BOS ... EOS) of a prepared token stream starts.

    When BOS and EOS are one token (a base model's end-of-text), samples are
    marker pairs and every other marker starts one.
    """
    marks = np.flatnonzero(np.asarray(data) == meta["bos_token_id"])
    return marks[0::2] if meta["bos_token_id"] == meta["eos_token_id"] else marks


def _rows(data: np.ndarray, starts: np.ndarray, pick: np.ndarray, length: int, pad: int
          ) -> tuple[np.ndarray, np.ndarray]:
    """``(input_ids, labels)``, both ``(len(pick), w) int64``: samples ``pick`` padded to the longest of them.

    ``w <= length``; labels are -100 (ignored) after each sample's EOS.
    """
    ends = np.append(starts[1:], data.size)
    n = np.minimum(ends[pick] - starts[pick], length)
    w = int(n.max())
    x = np.full((len(pick), w), pad, dtype=np.int64)
    y = np.full((len(pick), w), -100, dtype=np.int64)
    for r, (s, m) in enumerate(zip(starts[pick].tolist(), n.tolist())):
        x[r, :m] = y[r, :m] = data[s:s + m]
    return x, y


def _check(cfg: TrainConfig) -> None:
    positive = ("hidden_size", "layers", "heads", "intermediate_size", "block_size", "batch_size", "steps",
                "eval_interval", "eval_windows", "lora_r")
    for name in positive:
        if getattr(cfg, name) < 1:
            raise LearnError(f"--{name.replace('_', '-')} must be at least 1, got {getattr(cfg, name)}",
                             hint="see teemesh train --help")
    for name in ("warmup", "checkpoint_interval"):
        if getattr(cfg, name) < 0:
            raise LearnError(f"--{name.replace('_', '-')} must not be negative", hint="see teemesh train --help")
    if cfg.hidden_size % (2 * cfg.heads):
        raise LearnError(f"--hidden-size {cfg.hidden_size} is not a multiple of 2 x --heads {cfg.heads} "
                         "(rotary embeddings need an even head size)", hint="e.g. --hidden-size 128 --heads 4")
    if not (cfg.lr > 0 and 0 <= cfg.min_lr <= cfg.lr):
        raise LearnError("need 0 <= --min-lr <= --lr and --lr > 0", hint="e.g. --lr 3e-3 --min-lr 3e-4")
    if cfg.lora and cfg.base_model is None:
        raise LearnError("--lora fine-tunes a base model", hint="pass --base-model PATH (or prepare with it)")


def _lr(cfg: TrainConfig, step: int) -> float:
    """Learning rate of step ``step`` (0-based): linear warm-up, then cosine to ``min_lr``."""
    if step < cfg.warmup:
        return cfg.lr * (step + 1) / cfg.warmup
    t = (step - cfg.warmup) / max(1, cfg.steps - cfg.warmup)
    return cfg.min_lr + 0.5 * (cfg.lr - cfg.min_lr) * (1.0 + math.cos(math.pi * min(1.0, t)))


def _draw(n: int, batch: int, seed: int, step: int, process: int) -> np.ndarray:
    """``(batch,) int64``: the samples of this step."""
    return np.random.default_rng([seed, step, process]).integers(0, n, size=batch)


def model_size(model) -> int:
    """Number of parameters."""
    return int(sum(p.numel() for p in model.parameters()))


def _build_model(cfg: TrainConfig, meta: dict):
    """``(model, base)``: a fresh small Llama, or the base model (LoRA-wrapped with ``cfg.lora``)."""
    import torch
    from transformers import LlamaConfig, LlamaForCausalLM

    torch.manual_seed(cfg.seed)
    if cfg.base_model is None:
        config = LlamaConfig(
            vocab_size=meta["vocab_size"], hidden_size=cfg.hidden_size, intermediate_size=cfg.intermediate_size,
            num_hidden_layers=cfg.layers, num_attention_heads=cfg.heads, num_key_value_heads=cfg.heads,
            max_position_embeddings=cfg.block_size, bos_token_id=meta["bos_token_id"],
            eos_token_id=meta["eos_token_id"], pad_token_id=meta["pad_token_id"], tie_word_embeddings=True)
        return LlamaForCausalLM(config), None
    model = load_base_model(cfg.base_model)
    rows = model.get_input_embeddings().num_embeddings
    if rows < meta["vocab_size"]:
        raise LearnError(f"{cfg.base_model}: {rows} token embeddings, but {cfg.prep} has a vocabulary of "
                         f"{meta['vocab_size']}", hint="prepare with --base-model set to this same model")
    if cfg.lora:
        try:
            from peft import LoraConfig, get_peft_model
        except ImportError:
            raise LearnError("--lora needs peft", hint="pip install peft, or drop --lora for full fine-tuning") from None
        model = get_peft_model(model, LoraConfig(r=cfg.lora_r, lora_alpha=2 * cfg.lora_r, lora_dropout=0.0,
                                                 target_modules=["q_proj", "k_proj", "v_proj", "o_proj"],
                                                 task_type="CAUSAL_LM"))
    return model, cfg.base_model


def _atomic_torch_save(obj, path: Path) -> None:
    import torch

    from .._files import new_file_mode

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name + ".", suffix=".tmp")
    try:
        os.fchmod(fd, new_file_mode())              # mkstemp's 0600 would hide the checkpoint from its group
        with os.fdopen(fd, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _load_checkpoint(path: Path) -> dict:
    """``MODEL/checkpoint.pt`` as saved by :func:`_save_checkpoint` (tensors only, no pickled code).

    Raises
    ------
    LearnError
        Not a regular file within ``INPUT_LIMITS["checkpoint"]``, or not a checkpoint.
    """
    import torch

    hint = "delete it, or pass --force to start over"
    try:
        with open_regular(path, "checkpoint") as fh:
            state = torch.load(fh, map_location="cpu", weights_only=True)
    except InputFileError as e:
        raise LearnError(f"{path}: {e.detail}", hint=hint) from None
    except Exception as e:       # a damaged file raises whatever the unpickler meets
        raise LearnError(f"{path}: not a readable checkpoint ({type(e).__name__})", hint=hint) from None
    keys = ("config", "model", "optimizer", "step", "history")
    if not isinstance(state, dict) or any(k not in state for k in keys) or not isinstance(state["config"], dict) \
            or isinstance(state["step"], bool) or not isinstance(state["step"], int):
        raise LearnError(f"{path}: not a teemesh training checkpoint (expected keys {', '.join(keys)})", hint=hint)
    return state


def _comparable(cfg: dict) -> dict:
    return {k: v for k, v in cfg.items() if k not in _RUNTIME_FIELDS}


def _evaluate(model, val: list, device) -> float | None:
    """Mean token NLL (nats) over the validation batches ``[(input_ids, labels)]``, or None without any."""
    import torch

    if not val:
        return None
    model.eval()
    total, count = 0.0, 0
    with torch.no_grad():
        for x, y in val:
            loss = model(input_ids=torch.from_numpy(x).to(device), labels=torch.from_numpy(y).to(device)).loss
            n = int((y[:, 1:] != -100).sum())
            total += float(loss) * n
            count += n
    model.train()
    return total / count


def _plot_losses(history: dict, path: Path) -> bool:
    """Write the loss curve PNG; False when matplotlib is missing."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    from .._files import atomic_write
    import io

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    ax.plot(history["step"], history["train_loss"], lw=0.8, label="train")
    if history["val_step"]:
        ax.plot(history["val_step"], history["val_loss"], "o-", label="validation")
    ax.set_xlabel("step")
    ax.set_ylabel("loss (nats / token)")
    ax.grid(alpha=0.3)
    ax.legend()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    atomic_write(path, buf.getvalue(), overwrite=True)
    return True


def _save_final(model, tokenizer, out: Path, info: dict, history: dict, carried: list) -> None:
    """save_pretrained into a temp folder, then move each file into ``out`` (atomic per file), with the
    ``carried`` files of the prepared folder (its codebook and seed mesh copies)."""
    from ..inputs import read_regular
    from .._files import atomic_write

    save_pretrained_atomic(model, tokenizer, out)
    for old in ("codebook.npz", "codebook.json", "seed.obj"):
        if (out / old).is_file() and old not in {p.name for p in carried}:
            (out / old).unlink()
    for path in carried:
        atomic_write(out / path.name, read_regular(path, "codebook"), overwrite=True)
    atomic_write(out / "history.json", (json.dumps(history) + "\n").encode(), overwrite=True)
    atomic_write(out / "teemesh.json", (json.dumps(info, indent=1, sort_keys=True) + "\n").encode(),
                 overwrite=True)


def _portable_config(cfg: TrainConfig) -> dict:
    """``cfg`` as a dict with its paths (``prep``, ``out``, ``base_model``) relative to the model folder."""
    doc = dataclasses.asdict(cfg)
    for key in ("prep", "out", "base_model"):
        if doc[key] is not None:
            doc[key] = os.path.relpath(doc[key], cfg.out)
    return doc


def _prepare_out(cfg: TrainConfig) -> Path:
    out = Path(cfg.out)
    if out.exists() and not out.is_dir():
        raise LearnError(f"{out} exists and is not a folder", hint="choose another --out")
    if out.is_dir() and any(out.iterdir()) and not (cfg.force or cfg.resume):
        raise LearnError(f"{out} exists", hint="pass --resume to continue its run, or --force to start over")
    if cfg.resume and not (out / _CHECKPOINT).exists() and (out / "teemesh.json").exists():
        raise LearnError(f"{out}: its training finished already (no checkpoint to resume)",
                         hint="pass --force instead of --resume to train it again")
    if cfg.force and not cfg.resume and (out / _CHECKPOINT).exists():
        (out / _CHECKPOINT).unlink()
    return out


def train(cfg: TrainConfig, *, on_step=None) -> dict:
    """Train (or fine-tune) a causal LM on a prepared folder and save it in ``cfg.out``.

    Parameters
    ----------
    cfg : TrainConfig
    on_step : callable, optional
        Called as ``on_step(step, loss)`` after each optimiser step (1-based
        ``step``), after any checkpoint of that step; tests raise from it to
        simulate a kill.

    Returns
    -------
    dict
        The ``MODEL/teemesh.json`` object: ``format``, ``codebook``, ``k``,
        ``tokenizer`` (digit|word|base), ``codebook_file`` (``codebook.npz``
        or ``.json`` in the model folder, or null), ``seed_file`` (``seed.obj``,
        the programs' seed mesh, or null), ``header``, ``max_length``
        (context length), ``max_sample_tokens``, ``bos_token_id``, ``eos_token_id``,
        ``pad_token_id``, ``base_model``, ``lora``, ``parameters``, ``steps``,
        ``train_loss`` (mean of the last 10 steps), ``val_loss`` (nats/token,
        null without a validation split), ``val_nats_per_word``,
        ``tokens_per_second`` (training), ``seconds``, ``device``,
        ``resumed_from`` (step or null) and ``config`` (the settings, with paths relative to
        the model folder).

    Raises
    ------
    LearnError
        Bad settings, an unusable prepared folder or base model, an existing
        ``out`` without ``force``/``resume``, or a checkpoint written with
        other settings.
    """
    import torch
    from accelerate import Accelerator
    from transformers import AutoTokenizer
    from transformers.utils import logging as hf_logging

    from ..progress import enabled

    if not enabled():
        hf_logging.disable_progress_bar()
    meta = load_prepared(cfg.prep)
    if cfg.base_model is None and meta["tokenizer"] == "base":
        cfg = dataclasses.replace(cfg, base_model=meta["base_model"])
    elif cfg.base_model is not None:
        cfg = dataclasses.replace(cfg, base_model=os.path.abspath(cfg.base_model))
    if cfg.base_model is not None and meta["tokenizer"] != "base":
        raise LearnError(f"{cfg.prep} was prepared with the {meta['tokenizer']} tokenizer, not the base model's",
                         hint="run `teemesh prepare ... --base-model PATH` for fine-tuning")
    need = context_length(meta)
    if cfg.block_size is None:
        cfg = dataclasses.replace(cfg, block_size=need)
    _check(cfg)
    if cfg.block_size < need:
        raise LearnError(f"--block-size {cfg.block_size} is shorter than {need} tokens: the longest sample of "
                         f"{cfg.prep} ({meta['max_sample_tokens']} tokens) and the sampler's finishing reserve",
                         hint=f"leave --block-size out (it then is {need}), or give at least {need}")
    out = _prepare_out(cfg)
    torch.set_num_threads(cfg.threads or len(os.sched_getaffinity(0)))
    train_data = load_split(cfg.prep, "train", meta)
    val_data = load_split(cfg.prep, "val", meta)
    train_starts, val_starts = sample_starts(train_data, meta), sample_starts(val_data, meta)
    if not train_starts.size:
        raise LearnError(f"{cfg.prep}: the train split has no sample", hint="prepare more programs")
    length = cfg.block_size
    pad = meta["pad_token_id"] if meta["pad_token_id"] is not None else meta["eos_token_id"]
    first = np.arange(min(cfg.eval_windows, val_starts.size))
    val = [_rows(val_data, val_starts, first[i:i + cfg.batch_size], length, pad)
           for i in range(0, first.size, cfg.batch_size)]
    carried = [Path(cfg.prep) / meta[k] for k in ("codebook_file", "seed_file") if meta.get(k)]
    for path in carried:
        if not path.is_file() or path.parent != Path(cfg.prep):
            raise LearnError(f"{path}: missing", hint="run `teemesh prepare` again")
    tok_dir = Path(cfg.prep) / "tokenizer"
    if not tok_dir.is_dir():
        raise LearnError(f"{tok_dir}: missing", hint="run `teemesh prepare` again")
    try:
        tokenizer = AutoTokenizer.from_pretrained(str(tok_dir), local_files_only=True)
    except Exception as e:       # a damaged tokenizer raises whatever its parser raises
        raise LearnError(f"{tok_dir}: cannot load the tokenizer: {type(e).__name__}: {str(e)[:200]}",
                         hint="run `teemesh prepare` again") from None

    accelerator = Accelerator(mixed_precision=cfg.mixed_precision)
    main = accelerator.is_main_process
    model, base = _build_model(cfg, meta)
    n_params = model_size(model)
    decay = [p for p in model.parameters() if p.requires_grad and p.dim() >= 2]
    no_decay = [p for p in model.parameters() if p.requires_grad and p.dim() < 2]
    optimizer = torch.optim.AdamW([{"params": decay, "weight_decay": cfg.weight_decay},
                                   {"params": no_decay, "weight_decay": 0.0}], lr=cfg.lr, betas=(0.9, 0.95))
    model, optimizer = accelerator.prepare(model, optimizer)
    history = {"step": [], "train_loss": [], "val_step": [], "val_loss": []}
    start, resumed_from = 0, None
    ckpt_path = out / _CHECKPOINT
    if cfg.resume and ckpt_path.exists():
        state = _load_checkpoint(ckpt_path)
        mine, theirs = _comparable(dataclasses.asdict(cfg)), _comparable(state["config"])
        diff = sorted(k for k in mine if mine[k] != theirs.get(k))
        if diff:
            raise LearnError(f"{ckpt_path} was written with other settings: "
                             + ", ".join(f"{k} {theirs.get(k)!r} -> {mine[k]!r}" for k in diff),
                             hint="resume with the same flags, or --force to start over")
        try:
            accelerator.unwrap_model(model).load_state_dict(state["model"])
            optimizer.load_state_dict(state["optimizer"])
        except (RuntimeError, ValueError, KeyError, TypeError) as e:
            raise LearnError(f"{ckpt_path}: does not fit the model: {str(e)[:200]}",
                             hint="delete it, or pass --force to start over") from None
        start = resumed_from = int(state["step"])
        history = state["history"]
    elif cfg.resume and main and not cfg.quiet:
        print(f"{out}: no checkpoint yet, starting from step 0", file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)

    model.train()
    device = accelerator.device
    seconds, tokens = 0.0, 0
    bar = progress(total=cfg.steps, desc="train", unit="step")
    bar.update(start)
    for step in range(start, cfg.steps):
        t0 = time.perf_counter()
        for group in optimizer.param_groups:
            group["lr"] = _lr(cfg, step)
        x, y = _rows(train_data, train_starts, _draw(train_starts.size, cfg.batch_size, cfg.seed, step,
                                                     accelerator.process_index), length, pad)
        x, y = torch.from_numpy(x).to(device), torch.from_numpy(y).to(device)
        loss = model(input_ids=x, labels=y).loss
        accelerator.backward(loss)
        if cfg.grad_clip > 0:
            accelerator.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        value = float(loss.detach())
        seconds += time.perf_counter() - t0
        tokens += int((y != -100).sum()) * accelerator.num_processes
        done = step + 1
        history["step"].append(done)
        history["train_loss"].append(value)
        if done % cfg.eval_interval == 0 or done == cfg.steps:
            v = _evaluate(model, val, device)
            if v is not None:
                history["val_step"].append(done)
                history["val_loss"].append(v)
        bar.update(1)
        bar.set_postfix(loss=f"{value:.3f}", val=f"{history['val_loss'][-1]:.3f}" if history["val_loss"] else "-")
        if cfg.checkpoint_interval and done % cfg.checkpoint_interval == 0 and done < cfg.steps:
            accelerator.wait_for_everyone()
            if main:
                _atomic_torch_save({"model": accelerator.unwrap_model(model).state_dict(),
                                    "optimizer": optimizer.state_dict(), "step": done, "history": history,
                                    "config": dataclasses.asdict(cfg)}, ckpt_path)
        if on_step is not None:
            on_step(done, value)
    bar.close()
    accelerator.wait_for_everyone()
    final = accelerator.unwrap_model(model)
    if cfg.lora:
        final = final.merge_and_unload()
    tail = history["train_loss"][-10:]
    val_loss = history["val_loss"][-1] if history["val_loss"] else None
    words = meta["splits"]["val"].get("words")
    info = {
        "format": MODEL_FORMAT, "codebook": meta["codebook"], "k": meta["k"], "tokenizer": meta["tokenizer"],
        "codebook_file": meta.get("codebook_file"), "seed_file": meta.get("seed_file"), "header": meta["header"],
        "max_length": length, "max_sample_tokens": meta["max_sample_tokens"],
        "bos_token_id": meta["bos_token_id"], "eos_token_id": meta["eos_token_id"],
        "pad_token_id": meta["pad_token_id"], "base_model": base, "lora": cfg.lora, "parameters": n_params,
        "steps": cfg.steps, "train_loss": float(np.mean(tail)) if tail else None, "val_loss": val_loss,
        "val_nats_per_word": (None if val_loss is None or not words
                              else val_loss * meta["splits"]["val"]["tokens"] / words),
        "tokens_per_second": tokens / seconds if seconds else None, "seconds": seconds,
        "device": str(device), "resumed_from": resumed_from, "config": _portable_config(cfg),
    }
    if main:
        final.generation_config.bos_token_id = meta["bos_token_id"]
        final.generation_config.eos_token_id = meta["eos_token_id"]
        final.generation_config.pad_token_id = meta["pad_token_id"] if meta["pad_token_id"] is not None \
            else meta["eos_token_id"]
        _save_final(final, tokenizer, out, info, history, carried)
        _plot_losses(history, out / "loss.png")
        if ckpt_path.exists():
            ckpt_path.unlink()
    return info

"""``teemesh prepare``, ``teemesh train`` and ``teemesh convert-gguf``: token files, training, base models.

    teemesh prepare CB.programs --out PREP [--tokenizer digit|word] [--base-model PATH] [--force] [--json]
    teemesh train PREP --out MODEL [--steps N ...] [--base-model PATH [--lora]] [--resume | --force] [--json]
    teemesh convert-gguf FILE.gguf --out DIR [--force]

Exit status: 0 written, 2 unreadable input or bad usage (an existing output
without ``--force``, a folder that is not what the command expects, bad
settings). torch and transformers are imported only when a command runs.
"""

from __future__ import annotations

import json

from ..errors import TeemeshError

from ._common import fail

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("prepare", help="TEE programs to token files (train.bin, val.bin, meta.json)",
                              description="Tokenise every program of a CB.programs folder (all topological "
                                          "orders; the test split is held out) into PREP/.")
    p.add_argument("programs", metavar="CB.programs", help="folder with index.json and .tee files")
    p.add_argument("--out", required=True, metavar="PREP")
    p.add_argument("--tokenizer", choices=("digit", "word"), default="digit",
                   help="digit-split (vocabulary 20, the default) or whole-word")
    p.add_argument("--base-model", metavar="PATH",
                   help="use this local checkpoint folder's (or .gguf file's) own tokenizer instead")
    p.add_argument("--codebook", metavar="CB.npz",
                   help="the programs' codebook, copied into PREP so the model carries it "
                        "(default: CB.npz or CB.json beside CB.programs, when there is one)")
    p.add_argument("--valid-only", action="store_true",
                   help="only the programs that build into geometrically valid meshes (index.json geometric_ok)")
    p.add_argument("--force", action="store_true", help="overwrite an existing PREP")
    p.add_argument("--json", action="store_true", help="print meta.json")
    p.set_defaults(func=_cmd_prepare)

    from ..learn.train import add_arguments

    t = subparsers.add_parser("train", help="train a causal LM on prepared token files",
                              description="Train a small Llama (or fine-tune --base-model, LoRA with --lora) "
                                          "on PREP/ and save it in MODEL/ (save_pretrained + teemesh.json). "
                                          "Runs under `accelerate launch -m teemesh train ...` too.")
    add_arguments(t)
    t.add_argument("--json", action="store_true", help="print teemesh.json")
    t.set_defaults(func=_cmd_train)

    c = subparsers.add_parser("convert-gguf", help="dequantise a .gguf model into a checkpoint folder",
                              description="Load FILE.gguf with transformers (needs gguf) and save_pretrained "
                                          "it, with its tokenizer, to DIR, for --base-model.")
    c.add_argument("gguf", metavar="FILE.gguf")
    c.add_argument("--out", required=True, metavar="DIR")
    c.add_argument("--force", action="store_true", help="overwrite an existing DIR")
    c.set_defaults(func=_cmd_convert)


def _cmd_prepare(args) -> int:
    from ..learn.prepare import prepare

    try:
        meta = prepare(args.programs, args.out, tokenizer=args.tokenizer, base_model=args.base_model,
                       codebook=args.codebook, valid_only=args.valid_only, force=args.force)
    except TeemeshError as e:
        return fail(e)
    if args.json:
        print(json.dumps(meta, sort_keys=True))
    else:
        s = meta["splits"]
        print(f"{args.programs}: {meta['tokenizer']} tokenizer (vocabulary {meta['vocab_size']}), "
              f"train {s['train']['samples']} samples / {s['train']['tokens']} tokens, "
              f"val {s['val']['samples']} / {s['val']['tokens']}, test {s['test']['samples']} held out "
              f"-> {args.out}")
    return 0


def _cmd_train(args) -> int:
    from ..learn.train import config_from_args, train

    from accelerate import PartialState

    try:
        info = train(config_from_args(args))
    except TeemeshError as e:
        return fail(e)
    if not PartialState().is_main_process:  # under `accelerate launch`, one report
        return 0
    if args.json:
        print(json.dumps(info, sort_keys=True))
    elif not args.quiet:
        val = "-" if info["val_loss"] is None else f"{info['val_loss']:.3f}"
        print(f"{args.prep}: {info['parameters']} parameters, {info['steps']} steps, train loss "
              f"{info['train_loss']:.3f}, val loss {val} nats/token, {info['tokens_per_second']:.0f} tokens/s "
              f"-> {args.out}")
    return 0


def _cmd_convert(args) -> int:
    from ..learn.model import gguf_to_checkpoint

    try:
        out = gguf_to_checkpoint(args.gguf, args.out, force=args.force)
    except TeemeshError as e:
        return fail(e)
    print(f"{args.gguf} -> {out}")
    return 0

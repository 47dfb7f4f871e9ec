"""Train the hands model shipped in the package (``teemesh/models/hands``), from nothing.

The recipe, each step a library call (the same as the commands in docs/generator.md):

1. ``teemesh dataset hands --n 60 --seed 0``: 60 hands (train/val/test 48/6/6);
2. ``teemesh codebook decompose --orders 3 --workers 2``: three topological orders per mesh;
3. ``teemesh codebook build --k 96``: the clustered codebook, the family seed and the rewritten programs;
4. ``teemesh prepare --tokenizer word --valid-only``: whole-word tokens (a program is about 260
   tokens), only the programs that build with the codebook on the family seed into geometrically
   valid hands (23 of the 48 training hands, 3 of the 6 validation hands);
5. ``teemesh train --steps 250 --batch-size 8``: the default small Llama (1.2M parameters).

The model folder gets the codebook and seed it carries, and ``programs.txt``: the bodies of its
training and validation programs, one per line, so that tests can replay every one of them
through the sampler's constraint. About 20 minutes on a 2-core CPU.

Usage: ``python docs/make_default_model.py [--out DIR] [--work DIR] [--steps N] [--root-face] [--force]``
(``--root-face``: decompose from the wrist, ``--root-face family``; measured in docs/generator.md,
not shipped).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from teemesh.codebook import build_codebook, decompose_dataset
from teemesh.datasets import FAMILIES, generate_dataset
from teemesh.learn.model import default_model
from teemesh.learn.prepare import prepare, read_programs
from teemesh.learn.train import TrainConfig, train


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=default_model(), help="model folder (default: the package's)")
    ap.add_argument("--work", type=Path, help="folder for the dataset, codebook and token files (default: a temp; "
                                              "an earlier run's is reused: decomposition resumes)")
    ap.add_argument("--steps", type=int, default=250)
    ap.add_argument("--root-face", action="store_true", help="decompose every hand from its wrist's end")
    ap.add_argument("--force", action="store_true", help="replace an existing model folder")
    args = ap.parse_args(argv)
    if args.out.exists() and any(args.out.iterdir()) and not args.force:
        print(f"{args.out} exists; pass --force to replace it", file=sys.stderr)
        return 2
    work = args.work or Path(tempfile.mkdtemp(prefix="teemesh-hands-"))
    data = work / "data"
    if not (data / "manifest.json").is_file():          # a --work folder of an earlier run is reused
        generate_dataset("hands", 60, 0, data)
    decompose_dataset(data, workers=2, orders=3, seed=0, root_face=FAMILIES["hands"].root_face if args.root_face else None)
    cb = build_codebook(data, 96, work / "codebook.npz", seed=0, force=True)
    prepare(cb.programs, work / "prep", tokenizer="word", valid_only=True, force=True)
    trained = work / "model"
    train(TrainConfig(prep=str(work / "prep"), out=str(trained), steps=args.steps, batch_size=8, threads=2,
                      eval_interval=50, checkpoint_interval=0, force=True))
    _, programs = read_programs(cb.programs)
    bodies = [p["body"] for p in programs if p["split"] in ("train", "val") and p["geometric_ok"]]
    (trained / "programs.txt").write_text("\n".join(bodies) + "\n")
    if args.out.exists():
        shutil.rmtree(args.out)
    shutil.copytree(trained, args.out, ignore=shutil.ignore_patterns("checkpoint.pt"))
    print(f"{args.out}: {len(bodies)} training and validation programs, "
          f"{sum(f.stat().st_size for f in args.out.rglob('*') if f.is_file()) / 2**20:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

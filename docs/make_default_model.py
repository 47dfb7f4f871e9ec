"""Train the hands model shipped in the package (``teemesh/models/hands``), from nothing.

The recipe (``teemesh.learn.model.DEFAULT_MODEL_RECIPE``), each step a library call (the same as the
commands in docs/generator.md):

1. ``teemesh dataset hands --n 600 --seed 0 --val 24 --test 24``: 600 hands (train/val/test 552/24/24;
   the first 240 are the files of ``--n 240``, so an earlier decomposition of those is reused);
2. ``teemesh codebook decompose --orders 3 --workers 2``: three topological orders per mesh;
3. ``teemesh codebook build --k 256 --encoding nearest --workers 2``: the clustered codebook, the family
   seed and the rewritten programs;
4. ``teemesh prepare --tokenizer word --valid-only``: whole-word tokens, only the programs that build
   with the codebook on the family seed into geometrically valid hands (1,071 of the 1,656 training
   programs, of 357 of the 552 training hands);
5. ``teemesh train --steps 1500 --batch-size 8``: the default small Llama (1.2M parameters);
6. the sampling settings it carries (``teemesh.learn.model.DEFAULT_MODEL_SAMPLING``).

The model folder gets the codebook and seed it carries, and ``programs.txt``: the bodies of its
training and validation programs, one per line, so that tests can replay every one of them
through the sampler's constraint. About 30 minutes on a 2-core CPU: the decomposition of the 600
hands about 13 (measured as 8 for the 360 beyond an earlier 240), the codebook 5, training 10.

Usage: ``python docs/make_default_model.py [--out DIR] [--work DIR] [--steps N] [--meshes N]
[--held-out N] [--k K] [--encoding nearest|closed-loop] [--root-face] [--force]``
(``--root-face``: decompose from the wrist, ``--root-face family``; measured in docs/generator.md,
not shipped).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from teemesh.codebook import ENCODINGS, build_codebook, decompose_dataset
from teemesh.datasets import FAMILIES, generate_dataset
from teemesh.learn.model import DEFAULT_MODEL_RECIPE as RECIPE, DEFAULT_MODEL_SAMPLING, default_model
from teemesh.learn.prepare import prepare, read_programs
from teemesh.learn.train import TrainConfig, train


def add_sampling(model_dir: Path) -> None:
    """Write the recipe's sampling settings (``DEFAULT_MODEL_SAMPLING``) into ``model_dir/teemesh.json``:
    ``teemesh sample`` uses them when no flag is given."""
    path = Path(model_dir) / "teemesh.json"
    meta = json.loads(path.read_text())
    meta["sampling"] = DEFAULT_MODEL_SAMPLING
    path.write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=default_model(), help="model folder (default: the package's)")
    ap.add_argument("--work", type=Path, help="folder for the dataset, codebook and token files (default: a temp; "
                                              "an earlier run's is reused: decomposition resumes)")
    ap.add_argument("--steps", type=int, default=RECIPE["steps"])
    ap.add_argument("--meshes", type=int, default=RECIPE["meshes"], help="generated hands (default %(default)s)")
    ap.add_argument("--held-out", type=int, default=RECIPE["held_out"],
                    help="hands held out for validation and for test, each (default %(default)s)")
    ap.add_argument("--k", type=int, default=RECIPE["k"], help="codebook records (default %(default)s)")
    ap.add_argument("--encoding", default=RECIPE["encoding"], choices=ENCODINGS,
                    help="codebook programs' records (default nearest: its samples measured better)")
    ap.add_argument("--root-face", action="store_true", help="decompose every hand from its wrist's end")
    ap.add_argument("--force", action="store_true", help="replace an existing model folder")
    args = ap.parse_args(argv)
    if args.out.exists() and any(args.out.iterdir()) and not args.force:
        print(f"{args.out} exists; pass --force to replace it", file=sys.stderr)
        return 2
    work = args.work or Path(tempfile.mkdtemp(prefix="teemesh-hands-"))
    data = work / "data"
    if not (data / "manifest.json").is_file():          # a --work folder of an earlier run is reused
        generate_dataset(RECIPE["family"], args.meshes, 0, data, val=args.held_out, test=args.held_out)
    decompose_dataset(data, workers=2, orders=RECIPE["orders"], seed=0,
                      root_face=FAMILIES["hands"].root_face if args.root_face else None)
    cb = build_codebook(data, args.k, work / "codebook.npz", seed=0, force=True, encoding=args.encoding, workers=2)
    prepare(cb.programs, work / "prep", tokenizer=RECIPE["tokenizer"], valid_only=RECIPE["valid_only"], force=True)
    trained = work / "model"
    train(TrainConfig(prep=str(work / "prep"), out=str(trained), steps=args.steps, batch_size=RECIPE["batch_size"],
                      threads=2,
                      eval_interval=50, checkpoint_interval=0, force=True))
    _, programs = read_programs(cb.programs)
    bodies = [p["body"] for p in programs if p["split"] in ("train", "val") and p["geometric_ok"]]
    (trained / "programs.txt").write_text("\n".join(bodies) + "\n")
    add_sampling(trained)
    if args.out.exists():
        shutil.rmtree(args.out)
    shutil.copytree(trained, args.out, ignore=shutil.ignore_patterns("checkpoint.pt"))
    print(f"{args.out}: {len(bodies)} training and validation programs, "
          f"{sum(f.stat().st_size for f in args.out.rglob('*') if f.is_file()) / 2**20:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

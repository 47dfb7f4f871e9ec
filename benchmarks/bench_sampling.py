"""A sweep of the sampling settings (temperature, top-k, top-p) of a trained model: the measurement the
defaults of :data:`teemesh.learn.sample.DEFAULTS` come from.

For each setting, ``--n`` constrained samples (the same seed) are drawn and built; measured: the share
that builds into FEQ meshes and the share that is ``geometric_ok``, the median face count against the
training meshes' median, 1-NNA and COV against the test split, the share of samples that copy a
training program, the share that is valid and new, and the constraint's share of the sampling time.

Usage: ``python benchmarks/bench_sampling.py [--model MODEL] [--data DATA] [--programs CB.programs]
[--n N] [--quick]``. Without flags: the shipped hands model and the recipe's data, rebuilt in a temp
folder (or reused from ``--work``). The last line is ``RESULT best=T/K/P`` followed by
``<T>/<K>/<P>=built,geo_ok,face_ratio,nna,cov,copies,valid_new,constraint_share`` for each setting
(``valid_new``: the share of samples that are ``geometric_ok`` and copy no training program; the best
setting has the most, then the 1-NNA nearest 0.5, then the highest COV).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

os.environ.setdefault("TEEMESH_PROGRESS", "0")

import numpy as np  # noqa: E402

from teemesh.learn.evaluate import evaluate_sets  # noqa: E402
from teemesh.learn.model import default_model, load_model, model_codebook, model_seed  # noqa: E402
from teemesh.learn.prepare import read_programs  # noqa: E402
from teemesh.learn.sample import sample_programs  # noqa: E402
from teemesh.learn.tokenizer import body_text  # noqa: E402
from teemesh.mesh.io import read_mesh  # noqa: E402

SETTINGS = [(0.5, 0, 1.0), (0.7, 0, 0.95), (0.9, 0, 0.95), (1.0, 0, 1.0), (1.0, 50, 1.0), (1.2, 0, 1.0),
            (1.0, 0, 0.9)]
QUICK = [(0.7, 0, 0.95), (1.0, 50, 1.0)]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=default_model())
    ap.add_argument("--data", type=Path, help="the dataset folder (manifest.json); default: the recipe's")
    ap.add_argument("--programs", type=Path, help="the CB.programs folder of the model's codebook")
    ap.add_argument("--work", type=Path, help="where the recipe's data are made (or reused)")
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--quick", action="store_true", help="two settings, 8 samples")
    args = ap.parse_args(argv)
    if args.data is None or args.programs is None:
        from bench_generate import recipe_data

        work = recipe_data(args.work or Path(tempfile.mkdtemp(prefix="bench-sampling-")), args.quick)
        args.data, args.programs = work / "data", work / "codebook.programs"
    n = 8 if args.quick else args.n
    model, tok, meta = load_model(args.model)
    book, start = model_codebook(args.model, meta), model_seed(args.model, meta)
    manifest = json.loads((args.data / "manifest.json").read_text())
    split = {s: [read_mesh(args.data / m["file"]) for m in manifest["meshes"] if m["split"] == s]
             for s in ("train", "test")}
    known = {p["body"] for p in read_programs(args.programs)[1] if p["split"] in ("train", "val")}
    train_median = float(np.median([len(F) for _, F in split["train"]]))
    fields, scores = [], {}
    for t, k, p in (QUICK if args.quick else SETTINGS):
        timing = {}
        res = sample_programs(model, tok, meta, book, n, temperature=t, top_k=k, top_p=p, seed=0, start=start,
                              timing=timing)
        built = [(r.mesh.V, r.mesh.F) for r in res if r.mesh is not None]
        ev = evaluate_sets(built, split["test"], n_points=512) if len(built) >= 2 else None
        ratio = float(np.median([len(F) for _, F in built])) / train_median if built else float("nan")
        row = {"built": len(built) / n, "geo_ok": sum(bool(r.geometric_ok) for r in res) / n, "face_ratio": ratio,
               "nna": ev["nna"] if ev else float("nan"), "cov": ev["cov"] if ev else float("nan"),
               "copies": sum(body_text(r.text) in known for r in res) / n,
               "valid_new": sum(bool(r.geometric_ok) and body_text(r.text) not in known for r in res) / n,
               "constraint_share": timing["constraint_seconds"] / timing["seconds"]}
        name = f"{t}/{k}/{p}"
        print(f"T {t} top-k {k} top-p {p}: " + ", ".join(f"{a} {b:.3f}" for a, b in row.items()), flush=True)
        fields.append(name + "=" + ",".join(f"{v:.3f}" for v in row.values()))
        # the score: samples that are valid and not copies first, then 1-NNA closest to 0.5, then coverage
        scores[name] = (row["valid_new"], -abs(row["nna"] - 0.5) if ev else -1, row["cov"])
    print("RESULT best=" + max(scores, key=scores.get) + " " + " ".join(fields))


if __name__ == "__main__":
    main()

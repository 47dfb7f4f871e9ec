"""How often programs still build when their geometry moves: the strict selection rule against
the regularised one (SPEC.md section 11.3).

Three counts, each with both rules (the strict rule is the executor without regularisation:
a loop that encloses no centre, or a raw selection or union that is no disk, is an error):

1. **perturbed records**: every record of each decomposed mesh's own codebook has its
   displacement scaled by ``1 + s u`` (``u`` uniform in ``[-1, 1]``, one per record, seeded;
   ``s = --scale``); a program *holds* when it builds with the face count of its rebuild;
2. **clustered codebooks**: the reconstruction study (``teemesh study reconstruction``) at each
   ``--k``, meshes built per split;
3. **random constrained samples**: an untrained tiny Llama (as in ``tests/test_learn_sample.py``)
   samples ``--samples`` programs through the TEE constraint on ``examples/boxes.codebook.json``;
   all validate, the count is how many build.

    python benchmarks/bench_selection_robust.py --quick          # a 12-hand dataset made in a temp dir
    python benchmarks/bench_selection_robust.py --data DATA      # a decomposed dataset (teemesh codebook decompose)

The last line is ``RESULT key=value ...``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "reference"))
os.environ.setdefault("TEEMESH_PROGRESS", "0")

import numpy as np  # noqa: E402

import teemesh.tee.execute as execute  # noqa: E402
from teemesh.codebook.store import load_decomposed, read_manifest  # noqa: E402
from teemesh.codebook.study import reconstruction_study, reference_for  # noqa: E402
from teemesh.errors import TeemeshError  # noqa: E402
from teemesh.geometry.selection import select_faces  # noqa: E402
from teemesh.tee.execute import build  # noqa: E402


@contextlib.contextmanager
def rule(name: str):
    """Run the executor with the ``"strict"`` or the ``"regularised"`` selection rule."""
    if name == "regularised":
        yield
        return
    sel, fill = execute.select_faces, execute.largest_filled_component
    execute.select_faces = lambda *a, regularise=False, **kw: select_faces(*a, **kw)
    execute.largest_filled_component = lambda mesh, faces: faces          # the union stays as it is
    try:
        yield
    finally:
        execute.select_faces, execute.largest_filled_component = sel, fill


def perturbed(records, scale: float, rng):
    return [replace(r, displacement=r.displacement * (1.0 + scale * rng.uniform(-1.0, 1.0))) for r in records]


def perturbation_count(data: Path, meshes, scale: float, seed: int) -> tuple[int, int, int]:
    """(programs that build, programs that hold, programs) with every record's displacement
    scaled by 1 +- scale."""
    built = held = 0
    for i, m in enumerate(meshes):
        ref = reference_for(data, m, samples=10, seed=0)
        recs = perturbed(m.records, scale, np.random.default_rng([seed, i]))
        try:
            got = build(ref.program, recs, ref.seed).mesh
        except TeemeshError:
            continue
        built += 1
        held += got.n_faces == len(ref.F)
    return built, held, len(meshes)


def sample_count(n: int, seed: int) -> tuple[list[str], callable]:
    """Texts of ``n`` constrained samples of an untrained tiny model and a function counting builds."""
    import torch
    from transformers import LlamaConfig, LlamaForCausalLM

    from teemesh.geometry.records import records_checksum, records_from_json
    from teemesh.learn.model import load_model
    from teemesh.learn.sample import check_program, generate_bodies, program_header
    from teemesh.learn.tokenizer import make_tokenizer
    from teemesh.learn.model import MODEL_FORMAT

    records = records_from_json((HERE.parent / "examples" / "boxes.codebook.json").read_text())
    tok = make_tokenizer("digit")
    torch.manual_seed(seed)
    torch.set_num_threads(1)
    cfg = LlamaConfig(vocab_size=len(tok), hidden_size=32, intermediate_size=64, num_hidden_layers=1,
                      num_attention_heads=2, num_key_value_heads=2, max_position_embeddings=256,
                      bos_token_id=1, eos_token_id=2, pad_token_id=0)
    sha = records_checksum(records)
    with tempfile.TemporaryDirectory() as tmp:
        LlamaForCausalLM(cfg).save_pretrained(tmp)
        tok.save_pretrained(tmp)
        meta = {"format": MODEL_FORMAT, "codebook": sha, "k": len(records), "tokenizer": "digit", "max_length": 256,
                "header": f"%TEE 1.1\n%codebook {sha} {len(records)}\n%seed pillow", "bos_token_id": 1,
                "eos_token_id": 2, "pad_token_id": 0}
        Path(tmp, "teemesh.json").write_text(json.dumps(meta))
        model, tok, meta = load_model(tmp)
        gen = generate_bodies(model, tok, meta, n, temperature=1.0, top_k=50, seed=seed)
    texts = [program_header(meta) + "\n" + b + "\n" for b in gen.bodies]

    def builds():
        res = [check_program(t, records, k=len(records)) for t in texts]
        return sum(r.mesh is not None for r in res), sum(r.validated for r in res)
    return texts, builds


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="12 hands, K = 10,30,all, 8 samples")
    ap.add_argument("--data", type=Path, help="a decomposed dataset (default: make hands in a temp dir)")
    ap.add_argument("--n", type=int, default=40, help="hands to make when --data is not given")
    ap.add_argument("--k", default="10,30,100,all")
    ap.add_argument("--split", default="test")
    ap.add_argument("--scale", type=float, default=0.05)
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.quick:
        args.n, args.k, args.samples = 12, "10,30,all", 8
    from teemesh.cli import main as cli

    with tempfile.TemporaryDirectory(prefix="bench-robust-") as tmp:
        data = args.data
        if data is None:
            data = Path(tmp) / "data"
            t0 = time.perf_counter()
            if cli(["dataset", "hands", "--n", str(args.n), "--seed", str(args.seed), "--out", str(data)]) or \
                    cli(["codebook", "decompose", str(data), "--workers", "1"]):
                print("RESULT status=failed stage=dataset")
                return 1
            print(f"dataset: {args.n} hands made and decomposed in {time.perf_counter() - t0:.1f} s")
        meshes = load_decomposed(data, read_manifest(data))
        out = {}
        for name in ("strict", "regularised"):
            with rule(name):
                built, held, total = perturbation_count(data, meshes, args.scale, args.seed)
                out[f"perturbed_built_{name}"], out[f"perturbed_held_{name}"] = built, held
                print(f"[{name}] perturbed records (displacement x 1 +- {args.scale:g}): {built}/{total} build, "
                      f"{held}/{total} with the same face count")
                study = reconstruction_study(data, [k if k == "all" else int(k) for k in args.k.split(",")],
                                             split=args.split, samples=2000, seed=args.seed)
                for row in study.summary:
                    exact = round(row["connectivity_exact_rate"] * row["meshes"])
                    print(f"[{name}] study K={row['k']} ({row['codebook_size']} records) {row['split']}: "
                          f"{row['built']}/{row['meshes']} built, {exact} with the exact connectivity")
                    out[f"study_{name}_k{row['k']}_{row['split']}"] = row["built"]
                    out[f"study_exact_{name}_k{row['k']}_{row['split']}"] = exact
        out["perturbed_total"] = total
    try:
        texts, builds = sample_count(args.samples, args.seed)
    except ImportError as e:
        print(f"samples: skipped ({e})")
    else:
        for name in ("strict", "regularised"):
            with rule(name):
                built, valid = builds()
            print(f"[{name}] constrained samples of an untrained model: {built}/{len(texts)} build ({valid} valid)")
            out[f"samples_{name}"] = built
        out["samples_total"] = len(texts)
    print("RESULT " + " ".join(f"{k}={v}" for k, v in out.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())

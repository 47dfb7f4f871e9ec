"""Train a tiny TEE model on a tiny hand dataset and sample shapes from it.

    python examples/train_and_sample.py [--out DIR] [--meshes N] [--steps N]

The whole pipeline in miniature (``teemesh demo`` is the full-size one):
generate hands, decompose them into TEE programs, cluster the extrusions into
a codebook, tokenise, train a small Llama-architecture model for a few steps
on the CPU, then sample programs with the grammar constraint and build them.
A model this small and this briefly trained writes valid programs (the
constraint sees to that) but not yet good hands.
"""

import argparse
from pathlib import Path

from teemesh.codebook import build_codebook, decompose_dataset
from teemesh.datasets import generate_dataset
from teemesh.learn.model import load_model, model_codebook, model_seed
from teemesh.learn.prepare import prepare
from teemesh.learn.sample import sample_programs
from teemesh.learn.train import TrainConfig, train
from teemesh.mesh.io import write_mesh

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", default="examples-out", help="output folder (default %(default)s)")
parser.add_argument("--meshes", type=int, default=8)
parser.add_argument("--steps", type=int, default=30)
args = parser.parse_args()
out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)

data = out / "data"
generate_dataset("hands", args.meshes, 0, data, force=True)
summary = decompose_dataset(data)
print(f"decomposed {summary['ok']} of {summary['meshes']} meshes")
cb = build_codebook(data, 8, out / "codebook.npz", force=True)
meta = prepare(cb.programs, out / "prep", tokenizer="word", force=True)
print(f"codebook: {cb.meta['size']} records; {meta['vocab_size']} token types")
info = train(TrainConfig(prep=str(out / "prep"), out=str(out / "model"), hidden_size=64, layers=2, heads=2,
                         intermediate_size=128, batch_size=4, steps=args.steps, eval_interval=10,
                         checkpoint_interval=0, force=True, quiet=True))
print(f"trained {info['parameters']} parameters for {info['steps']} steps: loss {info['train_loss']:.3f}")

model, tokenizer, model_meta = load_model(out / "model")          # it carries its codebook and seed mesh
book, start = model_codebook(out / "model", model_meta), model_seed(out / "model", model_meta)
for i, s in enumerate(sample_programs(model, tokenizer, model_meta, book, 4, seed=0, start=start)):
    verdict = "valid" if s.validated else "invalid"
    built = f"built, {s.mesh.n_faces} faces" if s.mesh is not None else f"not built: {s.error}"
    print(f"sample {i}: {s.tokens} tokens, {verdict}, {built}")
    if s.mesh is not None:
        write_mesh(out / f"sample_{i}.obj", s.mesh.V, s.mesh.F, overwrite=True)

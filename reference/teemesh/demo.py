"""The whole mission end to end: ``teemesh demo``.

Stages, each timed, each calling the package's own APIs (a stage whose module
is missing fails the demo with a clear message; nothing is made up):

1. ``dataset``: a small hand dataset (:func:`teemesh.datasets.generate_dataset`);
2. ``decompose``: every mesh to TEE programs, with round-trip verdicts
   (:func:`teemesh.codebook.decompose_dataset`);
3. ``study``: reconstruction error against the codebook size K
   (:func:`teemesh.codebook.study.reconstruction_study`);
4. ``codebook``: the clustered codebook at the chosen K and the rewritten
   programs (:func:`teemesh.codebook.build_codebook`);
5. ``prepare`` and ``train``: token files and the small model
   (:mod:`teemesh.learn.prepare`, :mod:`teemesh.learn.train`);
6. ``sample``: programs sampled with and without the grammar constraint, built
   into meshes (:func:`teemesh.learn.sample.sample_programs`);
7. ``evaluate``: MMD / COV / 1-NNA of the built samples against the test
   meshes (:mod:`teemesh.learn.evaluate`);
8. ``complete``: a feature completed on an existing mesh (:mod:`teemesh.learn.complete`);
9. ``report``: ``report.json``, ``report.md`` and the pictures.

The output folder (default ``teemesh-demo/``) holds a marker file
``.teemesh-demo``; an existing folder is replaced only with ``force`` and only
when it is empty or carries that marker.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import TeemeshError
from .learn.sample import DEFAULTS as SAMPLING

__all__ = ["DemoConfig", "DemoError", "REPORT_FORMAT", "STAGES", "run_demo", "report_markdown"]

REPORT_FORMAT = "teemesh.demo/1"
STAGES = ("dataset", "decompose", "study", "codebook", "prepare", "train", "sample", "evaluate", "complete",
          "report")
_MARKER = ".teemesh-demo"


class DemoError(TeemeshError):
    """A stage of the demo cannot run (``stage`` names it)."""

    code = "TM-DEMO"

    def __init__(self, message: str, *, stage: str | None = None, hint: str | None = None):
        super().__init__(message, hint=hint)
        self.stage = stage


@dataclass(frozen=True)
class DemoConfig:
    """Settings of one demo run (the defaults: the full demo, under 10 minutes on 2 CPU cores);
    :meth:`quick_preset` is the one- or two-minute version."""

    out: str = "teemesh-demo"
    seed: int = 0
    quick: bool = False
    family: str = "hands"
    meshes: int = 60
    orders: int = 3
    workers: int = 2
    k: int = 96
    #: How the codebook programs take their records (teemesh.codebook.assign): ``nearest``, with which the
    #: shipped model's samples measured better than with ``closed-loop`` (docs/generator.md).
    encoding: str = "nearest"
    study_ks: tuple = (8, 24, 96, "all")
    study_meshes: int | None = 12
    study_samples: int = 4000
    tokenizer: str = "word"
    valid_only: bool = True
    train_steps: int = 250
    hidden_size: int = 128
    layers: int = 4
    heads: int = 4
    intermediate_size: int = 256
    batch_size: int = 8
    samples: int = 32
    unconstrained_samples: int = 8
    temperature: float = SAMPLING["temperature"]
    top_k: int = SAMPLING["top_k"]
    top_p: float = SAMPLING["top_p"]
    retries: int = 2
    eval_points: int = 1024
    completion_attempts: int = 8

    @classmethod
    def quick_preset(cls, **overrides) -> "DemoConfig":
        base = cls(quick=True, meshes=16, orders=1, k=8, study_ks=(2, 8, "all"), study_meshes=6, study_samples=1500,
                   valid_only=False, train_steps=40, hidden_size=64, layers=2, heads=2, intermediate_size=128,
                   samples=8, unconstrained_samples=4, retries=0, eval_points=256)
        return replace(base, **overrides)


@dataclass
class _Run:
    cfg: DemoConfig
    out: Path
    report: dict = field(default_factory=dict)
    samples: list = field(default_factory=list)        # (name, QuadMesh, text) of built constrained samples
    completion: tuple | None = None                    # (existing mesh, completed mesh)
    nearest: list | None = None                        # index of each built sample's nearest training mesh

    @property
    def data(self) -> Path:
        return self.out / "data"


def _need(module: str, stage: str):
    """Import ``teemesh.<module>`` or fail the stage loudly."""
    import importlib

    try:
        return importlib.import_module(f"teemesh.{module}")
    except ImportError as e:
        raise DemoError(f"stage {stage!r} needs teemesh.{module}, which cannot be imported: {e}", stage=stage,
                        hint="install the extras: pip install -e \".[learn,plot]\"") from None


def _attr(mod, name: str, stage: str):
    try:
        return getattr(mod, name)
    except AttributeError:
        raise DemoError(f"stage {stage!r} needs {mod.__name__}.{name}, which does not exist", stage=stage) from None


# ----------------------------------------------------------------------------- output folder

def prepare_folder(out, force: bool) -> Path:
    """Create the output folder, or replace a previous demo's one with ``force``.

    Raises
    ------
    DemoError
        The folder exists without ``force``, or is not empty and not a demo folder.
    """
    out = Path(out)
    if out.exists():
        if not force:
            raise DemoError(f"{out} exists", hint="pass --force to replace it, or --out DIR for another folder")
        if not out.is_dir():
            raise DemoError(f"{out} exists and is not a folder")
        if any(out.iterdir()) and not (out / _MARKER).exists():
            raise DemoError(f"{out} is not empty and was not written by teemesh demo; it is left alone",
                            hint="choose another folder with --out DIR")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    (out / _MARKER).write_text("written by teemesh demo; `teemesh demo --force` may replace this folder\n")
    return out


# ----------------------------------------------------------------------------- stages

def _stage_dataset(run: _Run) -> None:
    datasets = _need("datasets", "dataset")
    generate = _attr(datasets, "generate_dataset", "dataset")
    manifest = generate(run.cfg.family, run.cfg.meshes, run.cfg.seed, run.data)
    faces = [m["faces"] for m in manifest["meshes"]]
    splits = {s: sum(m["split"] == s for m in manifest["meshes"]) for s in ("train", "val", "test")}
    run.report["dataset"] = {"family": manifest["family"], "meshes": len(faces), "seed": manifest["seed"],
                             "sha256": manifest["sha256"], "splits": splits,
                             "faces_mean": float(np.mean(faces)), "faces_min": int(min(faces)),
                             "faces_max": int(max(faces))}


def _stage_decompose(run: _Run) -> None:
    codebook = _need("codebook", "decompose")
    store = _need("codebook.store", "decompose")
    summary = _attr(codebook, "decompose_dataset", "decompose")(run.data, workers=run.cfg.workers,
                                                                 orders=run.cfg.orders, seed=run.cfg.seed)
    manifest = store.read_manifest(run.data)
    statuses = [store.read_status(run.data, m["name"]) for m in manifest["meshes"]]
    done = [s for s in statuses if s is not None]
    ok = [s for s in done if s["ok"]]
    exact = [s for s in ok if s["connectivity_exact"]]
    errors = [s["max_error"] for s in ok if s["max_error"] is not None]
    run.report["roundtrip"] = {
        "meshes": len(statuses), "orders": run.cfg.orders, "decomposed": len(ok), "failed": len(statuses) - len(ok),
        "failures": summary.get("failures", [])[:10],
        "connectivity_exact": len(exact), "exact_rate": len(exact) / len(statuses) if statuses else None,
        "max_error": float(max(errors)) if errors else None,
        "extrusions_mean": float(np.mean([s["extrusions"] for s in ok])) if ok else None,
        "tokens_mean": float(np.mean([s["tokens"] for s in ok])) if ok else None,
        "tokens_per_face": float(np.mean([s["tokens"] / s["faces"] for s in ok])) if ok else None,
        "meshes_per_second": summary.get("meshes_per_second"),
    }
    if not ok:
        raise DemoError("no mesh of the dataset could be decomposed", stage="decompose")


def _stage_study(run: _Run) -> None:
    study = _need("codebook.study", "study")
    result = study.reconstruction_study(run.data, list(run.cfg.study_ks), split="test", out=run.out / "study",
                                        seed=run.cfg.seed, samples=run.cfg.study_samples,
                                        max_meshes=run.cfg.study_meshes, encoding=run.cfg.encoding)
    run.report["study"] = {"split": "test", "curve": result.summary,
                           "files": [f"study/{Path(f).name}" for f in result.files]}


def _stage_codebook(run: _Run) -> None:
    codebook = _need("codebook", "codebook")
    res = _attr(codebook, "build_codebook", "codebook")(run.data, run.cfg.k, run.out / "codebook.npz",
                                                        seed=run.cfg.seed, encoding=run.cfg.encoding,
                                                        workers=run.cfg.workers)
    at_k = [r for r in run.report.get("study", {}).get("curve", []) if r["k"] == run.cfg.k and r["split"] == "test"]
    run.report["codebook"] = {"k": int(run.cfg.k), "size": int(res.meta["size"]), "checksum": res.meta["checksum"],
                              "method": res.meta.get("method"), "programs": len(res.index["programs"]),
                              "reconstruction_at_k": at_k[0] if at_k else None}


def _stage_prepare(run: _Run) -> None:
    prepare = _need("learn.prepare", "prepare")
    meta = prepare.prepare(run.out / "codebook.programs", run.out / "prep", tokenizer=run.cfg.tokenizer,
                           valid_only=run.cfg.valid_only)
    splits = meta.get("splits", {})
    run.report["prepare"] = {**{k: meta.get(k) for k in ("tokenizer", "vocab_size", "k", "max_sample_tokens")},
                             **{f"{s}_{q}": splits.get(s, {}).get(q) for s in ("train", "val")
                                for q in ("samples", "tokens", "dropped")}}


def _stage_train(run: _Run) -> None:
    train = _need("learn.train", "train")
    c = run.cfg
    cfg = train.TrainConfig(prep=str(run.out / "prep"), out=str(run.out / "model"), hidden_size=c.hidden_size,
                            layers=c.layers, heads=c.heads, intermediate_size=c.intermediate_size,
                            batch_size=c.batch_size, steps=c.train_steps, seed=c.seed,
                            eval_interval=max(10, c.train_steps // 4), checkpoint_interval=0, quiet=True)
    meta = train.train(cfg)
    run.report["train"] = {k: meta.get(k) for k in ("parameters", "steps", "train_loss", "val_loss",
                                                      "val_nats_per_word", "tokens_per_second", "seconds",
                                                      "device", "tokenizer", "max_length")}


def _load_trained(run: _Run, stage: str):
    """``(model, tokenizer, meta, codebook records, seed)``: the trained model with the codebook and seed it carries."""
    model_mod = _need("learn.model", stage)
    model, tokenizer, meta = model_mod.load_model(run.out / "model")
    codebook = model_mod.model_codebook(run.out / "model", meta)
    if codebook is None:
        raise DemoError(f"stage {stage!r}: the trained model carries no codebook", stage=stage)
    return model, tokenizer, meta, codebook.records, model_mod.model_seed(run.out / "model", meta)


def _stage_sample(run: _Run) -> None:
    sample = _need("learn.sample", "sample")
    sample_programs = _attr(sample, "sample_programs", "sample")
    from .mesh.io import write_mesh

    model, tokenizer, meta, codebook, start = _load_trained(run, "sample")
    c = run.cfg
    rates, built = {}, []
    folder = run.out / "samples"
    folder.mkdir()
    for constrained in (True, False):
        timing = {}
        n_draw = c.samples if constrained else c.unconstrained_samples
        results = sample_programs(model, tokenizer, meta, codebook, n_draw, temperature=c.temperature,
                                  top_k=c.top_k, top_p=c.top_p, seed=c.seed, constrained=constrained, start=start,
                                  retries=c.retries if constrained else 0, timing=timing)
        name = "constrained" if constrained else "unconstrained"
        n = len(results)
        parsed = sum(r.parsed for r in results)
        valid = sum(r.validated for r in results)
        meshes = [r.mesh for r in results]
        rates[name] = {"samples": n, "parsed_rate": parsed / n if n else None,
                       "valid_rate": valid / n if n else None,
                       "built_rate": sum(m is not None for m in meshes) / n if n else None,
                       "geometric_ok_rate": sum(bool(getattr(r, "geometric_ok", None)) for r in results) / n
                       if n else None,
                       "draws": sum(r.attempts for r in results),
                       "tokens_mean": float(np.mean([r.tokens for r in results])) if n else None,
                       "seconds": timing.get("seconds"), "constraint_seconds": timing.get("constraint_seconds"),
                       "errors": sorted({str(r.error) for r in results if r.error})[:5]}
        for i, (r, m) in enumerate(zip(results, meshes)):
            _write_text(folder / f"{name}_{i:03d}.tee", r.text)
            if m is not None:
                write_mesh(folder / f"{name}_{i:03d}.obj", m.V, m.F, overwrite=True)
                if constrained:
                    built.append((f"{name}_{i:03d}", m, r.text))
    run.report["sampling"] = {"temperature": c.temperature, "top_k": c.top_k, "top_p": c.top_p,
                              "retries": c.retries, **rates}
    run.samples = built


def _split_meshes(run: _Run, split: str):
    from .mesh.io import read_mesh

    manifest = json.loads((run.data / "manifest.json").read_text())
    return [read_mesh(run.data / m["file"]) for m in manifest["meshes"] if m["split"] == split]


def _stage_evaluate(run: _Run) -> None:
    evaluate = _need("learn.evaluate", "evaluate")
    from .learn.prepare import read_programs
    from .learn.tokenizer import body_text
    from .tee.checking import load_codebook

    generated = [(m.V, m.F) for _, m, _ in run.samples]
    if not generated:                                # reported, not hidden: the metrics need shapes
        run.report["evaluation"] = {"samples": 0, "skipped": "no constrained sample built into a mesh"}
        return
    c = run.cfg
    reference, train = _split_meshes(run, "test"), _split_meshes(run, "train")
    result = evaluate.evaluate_sets(generated, reference, train, n_points=c.eval_points, seed=c.seed)
    rebuilt, failures = evaluate.rebuild_programs(run.out / "codebook.programs",
                                                  load_codebook(run.out / "codebook.npz"), "test")
    ceiling = evaluate.ceiling_rows(train, reference, rebuilt, size=len(generated), n_points=c.eval_points,
                                    seed=c.seed)
    known = {p["body"] for p in read_programs(run.out / "codebook.programs")[1] if p["split"] in ("train", "val")}
    copies = sum(body_text(text) in known for _, _, text in run.samples)
    run.report["evaluation"] = {**{k: result[k] for k in ("samples", "reference", "points", "mmd", "cov", "nna",
                                                           "novelty", "faces")},
                                "ceiling": {**ceiling, "codebook_failed": len(failures)}, "copies": copies}
    run.nearest = result["nearest_train"]


def _stage_complete(run: _Run) -> None:
    complete = _attr(_need("learn.complete", "complete"), "complete", "complete")
    from .mesh.feq import check_feq
    from .mesh.io import read_mesh, write_mesh

    model, tokenizer, meta, codebook, _ = _load_trained(run, "complete")
    manifest = json.loads((run.data / "manifest.json").read_text())
    entry = next(m for m in manifest["meshes"] if m["split"] == "test")
    mesh = check_feq(*read_mesh(run.data / entry["file"])).mesh
    Q = mesh.V[mesh.F]
    area = np.linalg.norm(np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1]), axis=1)
    face = int(np.argmax(area))                      # the base patch: the mesh's largest face
    c = run.cfg
    result = complete(model, tokenizer, meta, codebook, mesh, [face], temperature=c.temperature, top_k=c.top_k,
                      top_p=c.top_p, seed=c.seed, attempts=c.completion_attempts)
    run.report["completion"] = {"mesh": entry["name"], "faces": int(mesh.n_faces), "base_patch": list(result.faces),
                                "ref": int(result.ref), "attempts": len(result.attempts),
                                "built": result.mesh is not None,
                                "result_faces": int(result.mesh.n_faces) if result.mesh is not None else None,
                                "errors": sorted({str(a.error) for a in result.attempts if a.error})[:5]}
    if result.mesh is not None:
        write_mesh(run.out / "completion.obj", result.mesh.V, result.mesh.F, overwrite=True)
        _write_text(run.out / "completion.tee", result.text)
        run.completion = (mesh, result.mesh)


# ----------------------------------------------------------------------------- pictures and report

def _pictures(run: _Run) -> list[str]:
    from .mesh.halfedge import QuadMesh
    from .mesh.io import read_mesh
    from .mesh.loops import face_loops
    from .render import (BASE_COLOR, HIGHLIGHT_COLOR, construction_strip, grid, loop_colors, render_mesh,
                         write_png)
    from .tee.frames import program_frames

    written = []
    manifest = json.loads((run.data / "manifest.json").read_text())
    shown = manifest["meshes"][:8]
    images, labels = [], []
    for m in shown:
        V, F = read_mesh(run.data / m["file"])
        mesh = QuadMesh(V, F)
        images.append(render_mesh(V, F, size=(200, 200), face_colors=loop_colors(face_loops(mesh), mesh.n_faces)))
        labels.append(f"{m['name']} ({m['faces']} faces)")
    write_png(run.out / "dataset.png", grid(images, 4, labels))
    written.append("dataset.png")

    first = shown[0]["name"]
    tee = run.data / "decomposed" / f"{first}.tee"
    if tee.exists():
        from .codebook.rewrite import parse_program
        from .geometry.records import load_records
        from .tee.checking import load_seed_mesh
        from .tee.execute import Seed

        records, _ = load_records(run.data / "decomposed" / f"{first}.npz")
        seed_mesh = load_seed_mesh(run.data / "decomposed" / f"{first}.seed.obj")
        program = parse_program(tee.read_text(), path=str(tee))
        meshes, new, cap, labels = program_frames(program, records, Seed(seed_mesh, (), 0))
        keep = sorted(set(np.rint(np.linspace(0, len(meshes) - 1, min(len(meshes), 10))).astype(int).tolist()))
        write_png(run.out / "construction.png",
                  construction_strip([(meshes[i].V, meshes[i].F) for i in keep], new_faces=[new[i] for i in keep],
                                     cap_faces=[cap[i] for i in keep], labels=[labels[i] for i in keep],
                                     size=(160, 160), ncols=5))
        written.append("construction.png")

    samples = run.samples
    if samples:
        write_png(run.out / "samples.png",
                  grid([render_mesh(m.V, m.F, size=(180, 180)) for _, m, _ in samples[:16]], 4,
                       [f"{name} ({m.n_faces} faces)" for name, m, _ in samples[:16]]))
        written.append("samples.png")
    if samples and run.nearest is not None:
        train = [m for m in manifest["meshes"] if m["split"] == "train"]
        images, labels = [], []
        for (name, m, _), j in list(zip(samples, run.nearest))[:8]:
            images += [render_mesh(m.V, m.F, size=(180, 180)),
                       render_mesh(*read_mesh(run.data / train[j]["file"]), size=(180, 180))]
            labels += [name, f"nearest: {train[j]['name']}"]
        write_png(run.out / "nearest.png", grid(images, 4, labels))
        written.append("nearest.png")
    completion = run.completion
    if completion is not None:
        before, after = completion
        colors = np.tile(BASE_COLOR, (after.n_faces, 1))
        colors[before.n_faces:] = HIGHLIGHT_COLOR
        write_png(run.out / "completion.png",
                  grid([render_mesh(before.V, before.F, size=(240, 240)),
                        render_mesh(after.V, after.F, size=(240, 240), face_colors=colors)], 2,
                       ["existing mesh", "completed feature"]))
        written.append("completion.png")
    written += [f for f in run.report.get("study", {}).get("files", []) if f.endswith(".png")]
    return written


def _fmt(x, spec=".3g") -> str:
    if x is None:
        return "n/a"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def _table(header: list, rows: list) -> list:
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows] + [""])


def _md_dataset(d: dict) -> list:
    sp = d["splits"]
    return ["## Dataset", "", f"{d['meshes']} {d['family']} meshes (train/val/test {sp['train']}/{sp['val']}/"
            f"{sp['test']}), {d['faces_min']}-{d['faces_max']} faces (mean {_fmt(d['faces_mean'])}).", ""]


def _md_roundtrip(r: dict) -> list:
    return ["## Decomposition round trip", "",
            "Every mesh decomposed into a TEE program and rebuilt from it (`DATA/decomposed/`).", ""] + _table(
        ["meshes", "decomposed", "connectivity exact", "exact rate", "max vertex error", "extrusions", "tokens",
         "tokens per face"],
        [[r["meshes"], r["decomposed"], r["connectivity_exact"], r["exact_rate"], r["max_error"],
          r["extrusions_mean"], r["tokens_mean"], r["tokens_per_face"]]])


def _md_study(s: dict) -> list:
    return ["## Reconstruction against codebook size K", "",
            "Each studied mesh's program rewritten with the K-record codebook and rebuilt; errors are relative to "
            "the bounding-box diagonal.", ""] + _table(
        ["split", "K asked", "K", "built", "connectivity exact", "Chamfer mean", "Chamfer max", "Hausdorff mean"],
        [[r["split"], r["k"], r["codebook_size"], f"{r['built']}/{r['meshes']}", r["connectivity_exact_rate"],
          r["chamfer_mean"], r["chamfer_max"], r["hausdorff_mean"]] for r in s["curve"]])


def _md_codebook(c: dict) -> list:
    at = c.get("reconstruction_at_k") or {}
    return ["## Codebook", "", f"K = {c['k']} ({c['size']} records, {c['method']}), {c['programs']} programs "
            f"rewritten (`codebook.npz`, `codebook.programs/`); test Chamfer at this K: "
            f"{_fmt(at.get('chamfer_mean'))}.", ""]


def _md_train(t: dict) -> list:
    return ["## Model", "", f"A Llama-architecture model with {_fmt(t['parameters'])} parameters ({t['tokenizer']} "
            f"tokenizer), {t['steps']} steps on {t['device']} in {_fmt(t['seconds'], '.1f')} s "
            f"({_fmt(t['tokens_per_second'], '.0f')} tokens/s): train loss {_fmt(t['train_loss'])}, validation "
            f"loss {_fmt(t['val_loss'])} nats/token (`model/`).", ""]


def _md_sampling(sm: dict) -> list:
    rows = [[name, x["samples"], x["parsed_rate"], x["valid_rate"], x["built_rate"], x["tokens_mean"]]
            for name, x in sm.items() if name in ("constrained", "unconstrained")]
    rows = [[*r, sm[r[0]].get("geometric_ok_rate"), sm[r[0]].get("draws")] for r in rows]
    return ["## Sampling", "", f"Temperature {sm['temperature']}, top-k {sm['top_k']}, top-p {sm.get('top_p')}, "
            f"up to {sm.get('retries', 0)} redraws of a sample that does not build into a valid mesh; programs and "
            "built meshes in `samples/`.", ""] + _table(
        ["decoding", "samples", "parse", "valid", "built (FEQ)", "tokens", "geometric ok", "draws"], rows)


def _md_evaluation(e: dict) -> list:
    if e.get("skipped"):
        return ["## Generation quality", "", f"Not measured: {e['skipped']}.", ""]
    ceiling = e.get("ceiling") or {}
    rows = [["samples", e["samples"], e["mmd"], e["cov"], e["nna"], (e.get("faces") or {}).get("wasserstein")]]
    for name, what in (("train", "training meshes (ceiling)"), ("codebook", "test meshes through the codebook")):
        r = ceiling.get(name)
        if r:
            rows.append([what, r["n"], r["mmd"], r["cov"], r["nna"], r["faces_wasserstein"]])
    faces = e.get("faces") or {}
    median = [_fmt((faces.get(k) or {}).get("median")) for k in ("samples", "reference")]
    return ["## Generation quality", "",
            f"{e['samples']} built constrained samples against {e['reference']} test meshes (Chamfer on "
            f"{e['points']} surface points per shape, shapes normalised to a unit bounding-box diagonal), beside "
            "the same metrics for the training meshes and for the test meshes rebuilt through the codebook. "
            f"Median face count {median[0]} (test meshes {median[1]}); "
            f"{e.get('copies', 0)} samples copy a training program; novelty (Chamfer to the nearest training "
            f"mesh) median {_fmt((e.get('novelty') or {}).get('median'))}.", ""] + _table(
        ["shapes", "n", "MMD (lower better)", "COV (higher better)", "1-NNA (0.5 ideal)", "face-count Wasserstein"],
        rows)


def _md_completion(cp: dict) -> list:
    what = (f"a feature was grown: {cp['result_faces']} faces (`completion.obj`, `completion.tee`)." if cp["built"]
            else f"no attempt built ({'; '.join(cp['errors']) or 'no error recorded'}).")
    return ["## Completion", "", f"From face {cp['base_patch']} of {cp['mesh']} ({cp['faces']} faces), "
            f"{cp['attempts']} attempts: {what}", ""]


_SECTIONS = (("dataset", _md_dataset, ["dataset.png"]), ("roundtrip", _md_roundtrip, ["construction.png"]),
             ("study", _md_study, ["study/reconstruction.png", "study/strip.png"]),
             ("codebook", _md_codebook, []), ("train", _md_train, []), ("sampling", _md_sampling, ["samples.png"]),
             ("evaluation", _md_evaluation, ["nearest.png"]), ("completion", _md_completion, ["completion.png"]))
_CAPTIONS = {"dataset.png": "dataset meshes, disjoint face loops coloured",
             "construction.png": "one mesh rebuilt extrusion by extrusion (newest loop orange, its cap light orange)",
             "study/reconstruction.png": "reconstruction against K", "study/strip.png": "one shape at each K",
             "samples.png": "built samples", "nearest.png": "samples beside their nearest training meshes",
             "completion.png": "the completed feature (orange)"}


def report_markdown(report: dict) -> str:
    """``report.md``: every figure of ``report.json`` in prose and tables, with the pictures."""
    status = report.get("status")
    lines = ["# teemesh demo", "",
             f"Status: **{status}**" + (f" (stage `{report.get('failed_stage')}`: {report.get('error')})"
                                        if status != "ok" else "") + ".",
             f"Mode: {'quick' if report.get('quick') else 'full'}, seed {report.get('seed')}.", ""]
    pictures = set(report.get("pictures", []))
    for key, section, pngs in _SECTIONS:
        if report.get(key):
            lines += section(report[key])
            lines += [ln for png in pngs if png in pictures for ln in (f"![{_CAPTIONS[png]}]({png})", "")]
    tm = report.get("timings")
    if tm:
        lines += ["## Timings (seconds)", ""] + _table(list(tm) + ["total"],
                                                      [[f"{v:.1f}" for v in [*tm.values(), sum(tm.values())]]])
    return "\n".join(lines)


def _write_text(path: Path, text: str) -> None:
    from ._files import atomic_write

    atomic_write(path, text.encode("utf-8"), overwrite=True)


def _write_report(run: _Run) -> None:
    from ._files import atomic_write

    atomic_write(run.out / "report.json", (json.dumps(run.report, indent=2, sort_keys=True, default=_json_default)
                                           + "\n").encode(), overwrite=True)
    atomic_write(run.out / "report.md", report_markdown(run.report).encode(), overwrite=True)


def _json_default(x):
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"cannot write {type(x).__name__} to JSON")


def run_demo(cfg: DemoConfig, *, force: bool = False, log=None) -> dict:
    """Run every stage into ``cfg.out`` and return the report (also written there).

    Parameters
    ----------
    cfg : DemoConfig
    force : bool
        Replace an existing demo folder.
    log : callable, optional
        Called with one line per finished stage.

    Raises
    ------
    DemoError
        The folder cannot be used, or a stage failed (``report.json`` then
        records the stages done, ``status: "failed"``, the stage and error).
    """
    from .progress import progress

    out = prepare_folder(cfg.out, force)
    run = _Run(cfg, out)
    run.report.update({"format": REPORT_FORMAT, "status": "running", "quick": cfg.quick, "seed": cfg.seed,
                       "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
                       "timings": {}, "pictures": []})
    stages = {"dataset": _stage_dataset, "decompose": _stage_decompose, "study": _stage_study,
              "codebook": _stage_codebook, "prepare": _stage_prepare, "train": _stage_train,
              "sample": _stage_sample, "evaluate": _stage_evaluate, "complete": _stage_complete}
    os.environ.setdefault("TOKENIZERS_PARALLELISM", "false")
    bar = progress(total=len(STAGES), desc="demo", unit="stage")
    current = None
    try:
        for current in STAGES:
            bar.set_postfix_str(current)
            t0 = time.perf_counter()
            try:
                if current == "report":
                    run.report["pictures"] = _pictures(run)
                else:
                    stages[current](run)
            except TeemeshError as e:
                if not isinstance(e, DemoError):
                    raise DemoError(f"stage {current!r} failed: {e.message}", stage=current, hint=e.hint) from None
                e.stage = e.stage or current
                raise
            run.report["timings"][current] = round(time.perf_counter() - t0, 3)
            if log:
                log(f"{current}: {run.report['timings'][current]:.1f} s")
            bar.update(1)
        run.report["status"] = "ok"
    except DemoError as e:
        run.report.update(status="failed", failed_stage=e.stage, error=e.message)
        _write_report(run)
        raise
    except BaseException as e:                       # a bug or an interrupt: recorded, then raised as is
        run.report.update(status="failed", failed_stage=current, error=f"{type(e).__name__}: {e}")
        _write_report(run)
        raise
    finally:
        bar.close()
    _write_report(run)
    return run.report

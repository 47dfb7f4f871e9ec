"""``teemesh sample``, ``teemesh complete`` and ``teemesh evaluate``: using a trained TEE model.

    teemesh sample --out DIR [--model M] [--n N] [--json] [--codebook CB] [--temperature T] [--top-k K]
                   [--top-p P] [--retries N] [--seed S] [--unconstrained] [--max-new-tokens N] [--batch-size B]
                   [--force]
    teemesh complete MESH.obj --faces 10,11,12 [--ref-vertex 7] [--model M] -o OUT.obj [--codebook CB]
                   [--seed S] [--attempts N] [--prefix TEXT] [--json] [--force]
    teemesh evaluate DIR --data DATA [--split test] [--codebook CB [--programs DIR]] [--points N] [--seed S]
                   [--gallery PNG] [--json] [--force]

Without ``--model`` the hands model shipped in the package is used; without
``--codebook``, the codebook the model folder carries. Sampling settings not
given are the model's (``teemesh.json`` ``sampling``: those measured best for
it), else :data:`teemesh.learn.sample.DEFAULTS`.

``sample`` writes ``DIR/sample_XXX.tee`` for every sample (failures keep
their text), ``DIR/sample_XXX.obj`` for those built into FEQ meshes,
``DIR/samples.json`` (the ``--json`` object plus one record per sample) and
``DIR/gallery.png``. ``complete`` writes the edited mesh and, beside it,
``OUT.tee`` (the program, with ``%seed mesh``). ``evaluate`` compares the
built samples of a ``sample`` folder with a dataset's held-out split
(:mod:`teemesh.learn.evaluate`), next to two ceilings (the training meshes,
and with ``--codebook`` the held-out meshes rebuilt from their programs in
``CB.programs/``), and draws each sample beside its nearest training shape. Exit status: 0 done, 1 an input that fails (a mesh that is
not FEQ, no completion attempt that builds), 2 unreadable input or bad usage.
torch and transformers are imported only when a command runs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..entry import count, positive, positive_finite
from ..errors import TeemeshError
from ._common import fail, read_feq, refuse_existing, usage, writable_folder, write_text

__all__ = ["register"]

_SAMPLES_FORMAT = "teemesh.samples/1"


def _sampling_flags(p, *, n: bool) -> None:
    from ..learn.constrain import SPEC_LIMITS
    from ..learn.sample import DEFAULTS

    p.add_argument("--model", metavar="M", help="folder written by `teemesh train` (default: the hands model "
                                                "shipped in the package)")
    p.add_argument("--codebook", metavar="CB", help="the model's codebook (.npz or .json), to build the samples "
                                                    "(default: the one the model folder carries)")
    if n:
        p.add_argument("--n", type=positive, default=16, help="number of samples (default 16)")
    p.add_argument("--temperature", type=positive_finite,
                   help=f"softmax temperature, any number > 0 (default: the model's, else {DEFAULTS['temperature']})")
    p.add_argument("--top-k", type=count,
                   help=f"sample from the k likeliest tokens; 0: all (default: the model's, else {DEFAULTS['top_k']})")
    p.add_argument("--top-p", type=positive_finite,
                   help=f"nucleus sampling, 0 < p <= 1; 1: all (default: the model's, else {DEFAULTS['top_p']})")
    p.add_argument("--seed", type=count, default=0)
    p.add_argument("--max-new-tokens", type=positive, metavar="N", help="default: the model's context length")
    p.add_argument("--max-loop-ids", type=positive, default=SPEC_LIMITS.max_loop_ids, metavar="N",
                   help="most ids per sv loop (default: SPEC's %(default)s)")
    p.add_argument("--max-selections", type=positive, metavar="N",
                   help="most selections before one extrusion (default: no limit, as in SPEC)")
    p.add_argument("--max-extrusions", type=positive, default=SPEC_LIMITS.max_extrusions, metavar="N",
                   help="most extrusions (default: SPEC's %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")


def register(subparsers) -> None:
    p = subparsers.add_parser("sample", help="sample TEE programs from a trained model and build them",
                              description="Sample programs (grammar-and-state constrained unless --unconstrained), "
                                          "parse, validate and build each.")
    _sampling_flags(p, n=True)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--unconstrained", action="store_true", help="sample without the constraint (for comparison)")
    p.add_argument("--batch-size", type=positive, default=16, help="sequences generated together (default 16)")
    p.add_argument("--retries", type=count, metavar="N",
                   help="redraw a sample that does not build into a valid mesh up to N times (default: the "
                        "model's, else 0)")
    p.set_defaults(func=_cmd_sample)

    c = subparsers.add_parser("complete", help="grow a feature from a base patch of a mesh with a trained model",
                              description="The model continues from user-chosen faces of an FEQ mesh.")
    c.add_argument("mesh", metavar="MESH.obj")
    c.add_argument("--faces", required=True, metavar="F,F,...", help="the base patch (a disk of faces)")
    c.add_argument("--ref-vertex", type=count, metavar="V", help="reference vertex on the patch boundary")
    c.add_argument("-o", "--output", required=True, metavar="OUT.obj")
    c.add_argument("--attempts", type=positive, default=8,
                   help="samples drawn; the first that builds is kept (default 8)")
    c.add_argument("--prefix", default="", metavar="TEXT", help="body text the program starts with, e.g. 'E12'")
    _sampling_flags(c, n=False)
    c.set_defaults(func=_cmd_complete)

    e = subparsers.add_parser("evaluate", help="MMD, coverage, 1-NNA and novelty of sampled shapes",
                              description="Compare the built samples of a `teemesh sample` folder with a dataset, "
                                          "beside two ceilings: the training meshes, and (--codebook) the held-out "
                                          "meshes rebuilt from their programs. --json adds \"ceiling\": {\"train\": "
                                          "ROW, \"codebook\": ROW, \"codebook_failed\": N}, ROW = {\"n\", \"mmd\", "
                                          "\"cov\", \"nna\", \"faces_wasserstein\"} or null.")
    e.add_argument("samples", metavar="DIR", help="folder written by `teemesh sample`")
    e.add_argument("--data", required=True, metavar="DATA", help="dataset folder with manifest.json")
    e.add_argument("--split", default="test", choices=("train", "val", "test"),
                   help="reference split (default test: held out)")
    e.add_argument("--codebook", metavar="CB", help="the codebook (.npz or .json) whose programs folder rebuilds "
                                                   "the reference split: the codebook ceiling row")
    e.add_argument("--programs", metavar="DIR", help="the programs folder of --codebook (default: CB.programs "
                                                    "beside CB)")
    e.add_argument("--points", type=positive, default=1024, help="surface samples per shape (default 1024)")
    e.add_argument("--seed", type=count, default=0)
    e.add_argument("--gallery", metavar="PNG", help="samples beside their nearest training shapes "
                                                   "(default DIR/nearest.png)")
    e.add_argument("--json", action="store_true")
    e.add_argument("--force", action="store_true", help="overwrite an existing gallery")
    e.set_defaults(func=_cmd_evaluate)


def _load(args):
    """``(model, tokenizer, meta, codebook or None, seed mesh or None)`` of ``--model`` and ``--codebook``.

    Without ``--model``, the shipped hands model; without ``--codebook``, the one the model carries.
    """
    from ..learn.model import default_model, load_model, model_codebook, model_seed
    from ..learn.sample import check_codebook

    path = default_model() if args.model is None else args.model
    model, tokenizer, meta = load_model(path)
    if args.codebook is None:
        codebook = model_codebook(path, meta)
    else:
        codebook = _read_codebook(args.codebook, "pass the codebook the model was trained on")
        check_codebook(codebook, meta)
    return model, tokenizer, meta, codebook, model_seed(path, meta)


def _read_codebook(path, hint: str):
    """:func:`teemesh.tee.checking.load_codebook`; its :class:`~teemesh.tee.checking.InputError`
    (``TEE-E093``) gets ``hint``."""
    from ..tee.checking import InputError, load_codebook

    try:
        return load_codebook(path)
    except InputError as e:
        raise InputError(e.message, e.code, hint=hint) from None


def _options(args) -> dict:
    if args.max_loop_ids < 3:
        raise TeemeshError("--max-loop-ids must be at least 3", hint="e.g. --max-loop-ids 16")
    return {"max_loop_ids": args.max_loop_ids, "max_selections": args.max_selections,
            "max_extrusions": args.max_extrusions}


def _gallery(meshes, labels, path: Path, force: bool) -> bool:
    """A grid of renders; False when there is nothing to draw."""
    if not meshes:
        return False
    from ..render import grid, render_mesh, write_png

    images = [render_mesh(m.V, m.F, size=(200, 200)) for m in meshes]
    write_png(path, grid(images, ncols=min(4, len(images)), labels=labels), overwrite=force)
    return True


def _settle_sampling(args, meta: dict, keys: tuple) -> None:
    """Fill the sampling flags ``keys`` that were not given: the model's own settings (``teemesh.json``
    ``sampling``, measured for it), else :data:`teemesh.learn.sample.DEFAULTS` (``retries`` 0)."""
    from ..learn.sample import DEFAULTS

    own = meta.get("sampling") or {}
    fallback = {**DEFAULTS, "retries": 0}
    for key in keys:
        if getattr(args, key) is None:
            setattr(args, key, own.get(key, fallback[key]))


def _cmd_sample(args) -> int:
    from ..learn.model import default_model
    from ..learn.sample import sample_programs
    from ..mesh.io import write_mesh

    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())) and not args.force:
        return fail(TeemeshError(f"{out} exists and is not empty", hint="pass --force to overwrite its files"))
    problem = writable_folder(out)                    # before the model takes its time to load
    if problem:
        return fail(TeemeshError(problem))
    try:
        options = _options(args)
        model, tokenizer, meta, codebook, start = _load(args)
        _settle_sampling(args, meta, ("temperature", "top_k", "top_p", "retries"))
        timing: dict = {}
        results = sample_programs(model, tokenizer, meta, codebook, args.n, temperature=args.temperature,
                                  top_k=args.top_k, top_p=args.top_p, seed=args.seed, constrained=not args.unconstrained,
                                  max_new_tokens=args.max_new_tokens, batch_size=args.batch_size,
                                  constraint_options=options if not args.unconstrained else None, start=start,
                                  retries=args.retries, timing=timing)
    except TeemeshError as e:
        return fail(e)
    out.mkdir(parents=True, exist_ok=True)
    records, built, labels = [], [], []
    for i, r in enumerate(results):
        name = f"sample_{i:03d}"
        write_text(out / f"{name}.tee", r.text, args.force)
        rec = {"file": f"{name}.tee", "mesh": None, **r.to_dict()}
        if r.mesh is not None:
            write_mesh(out / f"{name}.obj", r.mesh.V, r.mesh.F, overwrite=args.force)
            rec["mesh"] = f"{name}.obj"
            built.append(r.mesh)
            labels.append(f"{name} ({r.mesh.n_faces} faces)")
        records.append(rec)
    summary = {"format": _SAMPLES_FORMAT, "model": str(args.model or default_model()), "codebook": meta.get("codebook"),
               "k": meta.get("k"), "constrained": not args.unconstrained, "temperature": args.temperature,
               "top_k": args.top_k, "top_p": args.top_p, "seed": args.seed, "retries": args.retries,
               "n": len(results),
               "parsed": sum(r.parsed for r in results), "validated": sum(r.validated for r in results),
               "built_feq": sum(r.built_feq for r in results) if codebook is not None else None,
               "geometric_ok": sum(bool(r.geometric_ok) for r in results) if codebook is not None else None,
               "draws": sum(r.attempts for r in results),
               "faces": [int(r.mesh.n_faces) for r in results if r.mesh is not None]}
    has_gallery = _gallery(built[:16], labels[:16], out / "gallery.png", args.force)
    write_text(out / "samples.json", json.dumps({**summary, "samples": records}, indent=1, sort_keys=True) + "\n",
                args.force)
    tokens = timing.get("tokens", 0)
    seconds = timing.get("seconds", 0.0)
    shown = {**summary, "out": str(out), "gallery": str(out / "gallery.png") if has_gallery else None,
             "tokens": tokens, "seconds": seconds, "tokens_per_second": tokens / seconds if seconds else None,
             "constraint_share": timing.get("constraint_seconds", 0.0) / seconds if seconds else None}
    if args.json:
        print(json.dumps(shown, sort_keys=True))
    else:
        faces = summary["faces"]
        built_text = ("not built (no --codebook)" if codebook is None else
                      f"{summary['built_feq']} built into FEQ meshes"
                      + (f" ({min(faces)}..{max(faces)} faces)" if faces else "")
                      + f", {summary['geometric_ok']} geometrically valid ({summary['draws']} draws)")
        print(f"{summary['n']} samples ({'constrained' if summary['constrained'] else 'unconstrained'}): "
              f"{summary['parsed']} parse, {summary['validated']} valid, {built_text} -> {out}")
        if codebook is None:
            print("  hint: the model carries no codebook; pass --codebook CB to build the samples", file=sys.stderr)
    return 0


def _parse_faces(text: str) -> list[int]:
    try:
        return [int(f) for f in text.split(",") if f.strip()]
    except ValueError:
        raise TeemeshError(f"--faces {text!r}: not a list of face ids", hint="e.g. --faces 10,11,12") from None


def _cmd_complete(args) -> int:
    from ..learn.complete import complete
    from ..mesh.io import write_mesh

    out = Path(args.output)
    program_path = out.with_suffix(".tee")
    refuse_existing([out, program_path], args.force)
    try:
        faces = _parse_faces(args.faces)
    except TeemeshError as e:
        return fail(e)
    mesh, status = read_feq(args.mesh)
    if mesh is None:
        return status
    try:
        options = _options(args)
        model, tokenizer, meta, codebook, _ = _load(args)
        _settle_sampling(args, meta, ("temperature", "top_k", "top_p"))     # complete has --attempts instead
        if codebook is None:
            raise TeemeshError("completion needs the model's codebook, and the model carries none",
                               hint="pass --codebook CB (.npz or .json)")
        res = complete(model, tokenizer, meta, codebook, mesh, faces, args.ref_vertex,
                       temperature=args.temperature, top_k=args.top_k, top_p=args.top_p, seed=args.seed,
                       attempts=args.attempts,
                       prefix=args.prefix, max_new_tokens=args.max_new_tokens, constraint_options=options)
    except TeemeshError as e:
        return fail(e)
    info = {"mesh": args.mesh, "faces": list(res.faces), "ref_vertex": res.ref, "attempts": len(res.attempts),
            "built": res.mesh is not None, "output": str(out) if res.mesh is not None else None,
            "program": str(program_path) if res.mesh is not None else None,
            "result_faces": int(res.mesh.n_faces) if res.mesh is not None else None,
            "errors": [a.error for a in res.attempts if a.error]}
    if res.mesh is not None:
        write_mesh(out, res.mesh.V, res.mesh.F, overwrite=args.force)
        write_text(program_path, res.text, args.force)
    if args.json:
        print(json.dumps(info, sort_keys=True))
    elif res.mesh is not None:
        print(f"{args.mesh}: grew {res.mesh.n_faces - mesh.n_faces} faces from {len(res.faces)} "
              f"(attempt {len(res.attempts)} of {args.attempts}) -> {out}, program {program_path}")
    else:
        print(f"{args.mesh}: none of {len(res.attempts)} attempts built; first error: {info['errors'][0]}",
              file=sys.stderr)
    return 0 if res.mesh is not None else 1


def _read_meshes(root: Path, files) -> list:
    from ..mesh.io import read_mesh

    from ..inputs import contained

    return [read_mesh(contained(root, f)) for f in files]


def _dataset(data: Path) -> list[dict]:
    """The ``meshes`` entries of ``DATA/manifest.json`` (``name``, ``file``, ``split``)."""
    from ..inputs import InputFileError, read_json

    try:
        manifest = read_json(data / "manifest.json")
    except InputFileError as e:
        raise TeemeshError(f"{data}: no readable manifest.json ({e.detail})",
                           hint="give a folder written by `teemesh dataset`") from None
    meshes = manifest.get("meshes") if isinstance(manifest, dict) else None
    if not isinstance(meshes, list) or not all(isinstance(m, dict) and isinstance(m.get("file"), str)
                                               and m.get("split") in ("train", "val", "test") for m in meshes):
        raise TeemeshError(f"{data}/manifest.json: expected \"meshes\": [{{\"file\", \"split\", ...}}]",
                           hint="give a folder written by `teemesh dataset`")
    return meshes


def _print_rows(res: dict) -> None:
    """The samples' metrics beside the ceiling rows, as a small table."""
    rows = {"samples": {"n": res["samples"], "mmd": res["mmd"], "cov": res["cov"], "nna": res["nna"],
                        "faces_wasserstein": res["faces"]["wasserstein"]}, **res["ceiling"]}
    print(f"  {'':9}{'n':>5} {'MMD':>10} {'COV':>7} {'1-NNA':>7} {'faces W1':>9}")
    for name in ("samples", "train", "codebook"):
        r = rows[name]
        if r is None:
            print(f"  {name:9}{'-':>5}")
            continue
        w = "-" if r["faces_wasserstein"] is None else f"{r['faces_wasserstein']:.3g}"
        nna = "-" if r["nna"] is None else f"{r['nna']:.3f}"
        print(f"  {name:9}{r['n']:>5} {r['mmd']:>10.4g} {r['cov']:>7.3f} {nna:>7} {w:>9}")
    if res["ceiling"]["codebook_failed"]:
        print(f"  codebook: {res['ceiling']['codebook_failed']} {res['split']} programs did not build")


def _cmd_evaluate(args) -> int:
    from ..learn.evaluate import ceiling_rows, evaluate_sets, rebuild_programs

    root, data = Path(args.samples), Path(args.data)
    gallery = Path(args.gallery) if args.gallery else root / "nearest.png"
    if gallery.exists() and not args.force:
        return fail(TeemeshError(f"{gallery} exists", hint="pass --force to overwrite it, or --gallery PNG"))
    if args.points < 16:
        return usage("evaluate", "--points must be at least 16")
    if args.programs and not args.codebook:
        return usage("evaluate", "--programs needs --codebook", hint="give the codebook the programs are written for")
    from ..inputs import InputFileError, read_json

    try:
        summary = read_json(root / "samples.json")
    except InputFileError as e:
        return fail(TeemeshError(f"{root}: no readable samples.json ({e.detail})",
                                 hint="give a folder written by `teemesh sample`"))
    if not isinstance(summary, dict) or summary.get("format") != _SAMPLES_FORMAT:
        return fail(TeemeshError(f"{root}/samples.json: not a {_SAMPLES_FORMAT} file",
                                 hint="run `teemesh sample` again"))
    try:
        entries = _dataset(data)
        files = [s["mesh"] for s in summary.get("samples", []) if s.get("mesh")]
        samples = _read_meshes(root, files)
        reference = _read_meshes(data, [m["file"] for m in entries if m["split"] == args.split])
        train_entries = [m for m in entries if m["split"] == "train"]
        train = _read_meshes(data, [m["file"] for m in train_entries])
        rebuilt = failures = None
        if args.codebook:
            from ..codebook.build import programs_dir

            codebook = _read_codebook(args.codebook, "give a codebook written by `teemesh codebook build`")
            rebuilt, failures = rebuild_programs(args.programs or programs_dir(args.codebook), codebook,
                                                 args.split)
    except TeemeshError as e:
        return fail(e)
    if not samples:
        return fail(TeemeshError(f"{root}: no built sample to evaluate",
                                 hint="sample with --codebook so samples are built"))
    if not reference:
        return fail(TeemeshError(f"{data}: the {args.split} split is empty", hint="choose another --split"))
    res = evaluate_sets(samples, reference, train, n_points=args.points, seed=args.seed)
    n = summary.get("n") or 0
    res["validity"] = {key: (summary[key] / n if n and summary.get(key) is not None else None)
                       for key in ("parsed", "validated", "built_feq")}
    res.update(split=args.split, constrained=summary.get("constrained"), gallery=None)
    res["ceiling"] = ceiling_rows(train, reference, rebuilt, size=len(samples), n_points=args.points,
                                  seed=args.seed)
    res["ceiling"]["codebook_failed"] = None if failures is None else len(failures)
    near = res.pop("nearest_train")
    if near is not None:
        from ..render import grid, render_mesh, write_png

        names = [m.get("name", m["file"]) for m in train_entries]
        images, labels = [], []
        for i in range(min(8, len(samples))):
            j = near[i]
            images += [render_mesh(*samples[i], size=(200, 200)), render_mesh(*train[j], size=(200, 200))]
            labels += [files[i].removesuffix(".obj"), f"nearest: {names[j]}"]
        write_png(gallery, grid(images, ncols=2, labels=labels), overwrite=args.force)
        res["gallery"] = str(gallery)
        res["nearest_train"] = [names[j] for j in near]
    if args.json:
        print(json.dumps(res, sort_keys=True))
    else:
        nov = res["novelty"]
        print(f"{res['samples']} samples vs {res['reference']} {args.split} shapes: MMD {res['mmd']:.4g}, "
              f"COV {res['cov']:.3f}, 1-NNA " + ("-" if res["nna"] is None else f"{res['nna']:.3f}")
              + (f", novelty median {nov['median']:.4g}" if nov else "")
              + f"; faces median {res['faces']['samples']['median']:.0f} vs {res['faces']['reference']['median']:.0f}")
        _print_rows(res)
        if res["gallery"]:
            print(f"gallery: {res['gallery']}")
    return 0

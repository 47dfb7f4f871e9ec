"""Sampling TEE programs from a trained model (``teemesh sample``).

A model generates program *bodies* (BOS, body tokens, EOS: the training
format of :mod:`teemesh.learn.tokenizer`); the header is rebuilt from the
model's ``teemesh.json`` (``%TEE 1.0``, ``%codebook sha256:... K``,
``%seed pillow``). Every sample is parsed and validated
(:func:`teemesh.tee.check`) and, given the codebook, built
(:func:`teemesh.tee.execute.build`) into a mesh checked FEQ. Failures keep
their text and first error. With ``constrained=True`` (the default) decoding
goes through :class:`~teemesh.learn.constrain.TeeConstraint`, so every
sample parses and validates; building can still fail (a selection loop that
selects no disk, degenerate geometry), and is counted.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from ..tee.header import VERSION
from . import LearnError

__all__ = ["SampleResult", "Generation", "program_header", "generate_bodies", "check_program", "check_settings",
           "check_codebook", "sample_programs", "DEFAULTS"]

#: Default sampling settings, from the sweep in docs/generator.md (hands, the shipped model's recipe).
DEFAULTS = {"temperature": 0.7, "top_k": 0, "top_p": 0.95}


@dataclass
class SampleResult:
    """One sampled program.

    Attributes
    ----------
    text : str
        The whole TEE program (header and body), also when it is invalid.
    tokens : int
        Tokens the model generated (EOS excluded).
    parsed : bool
        No syntax error.
    validated : bool
        Valid TEE 1.0 (syntax and static semantics, against the codebook size).
    mesh : QuadMesh or None
        The built mesh when it was built and is FEQ.
    error : str or None
        The first problem (``line:col: error[TEE-Exxx]: message``), None when built.
    geometric_ok : bool or None
        :func:`teemesh.geometry.geometric_check`'s ``ok`` for the built mesh (no self-intersection,
        folded or degenerate face, outward); None when not built.
    attempts : int
        Draws it took (:func:`sample_programs` with ``retries``).
    """

    text: str
    tokens: int
    parsed: bool
    validated: bool
    mesh: object = None
    error: str | None = None
    geometric_ok: bool | None = None
    attempts: int = 1

    @property
    def built_feq(self) -> bool:
        return self.mesh is not None

    @property
    def valid(self) -> bool:
        """Built into an FEQ mesh that is geometrically valid."""
        return self.built_feq and bool(self.geometric_ok)

    def to_dict(self) -> dict:
        """``{"tokens", "parsed", "validated", "built_feq", "faces", "error", "geometric_ok", "attempts"}``."""
        return {"tokens": self.tokens, "parsed": self.parsed, "validated": self.validated,
                "built_feq": self.built_feq, "faces": int(self.mesh.n_faces) if self.mesh is not None else None,
                "error": self.error, "geometric_ok": self.geometric_ok, "attempts": self.attempts}


@dataclass
class Generation:
    """Raw generation output and its cost.

    Attributes
    ----------
    bodies : list of str
        Decoded bodies, words joined by single spaces.
    tokens : list of int
        Generated tokens per body (EOS and padding excluded).
    seconds : float
        Wall time of ``model.generate`` (constraint included).
    constraint_seconds : float
        Time spent in the constraint (0 when unconstrained).
    """

    bodies: list = field(default_factory=list)
    tokens: list = field(default_factory=list)
    seconds: float = 0.0
    constraint_seconds: float = 0.0


def program_header(meta: dict) -> str:
    """The header lines of a generated program, from the model's ``teemesh.json``.

    ``meta["header"]`` when present (the training programs' header), else
    ``%TEE 1.1``, ``%codebook <meta["codebook"]> <meta["k"]>``, ``%seed pillow``.
    """
    if meta.get("header"):
        return meta["header"].strip()
    return f"%TEE {VERSION}\n%codebook {meta['codebook']} {meta['k']}\n%seed pillow"


def check_settings(temperature: float, top_k: int, top_p: float, n: int) -> None:
    """Refuse sampling settings that mean nothing: temperature <= 0, top-k < 0, top-p outside (0, 1], n < 1.

    Raises
    ------
    LearnError
    """
    if not (math.isfinite(temperature) and temperature > 0):
        raise LearnError(f"temperature {temperature} is not a positive number", hint="e.g. --temperature 0.7")
    if int(top_k) != top_k or top_k < 0:
        raise LearnError(f"top-k {top_k} is not a whole number >= 0", hint="0 keeps every token, e.g. --top-k 20")
    if not (math.isfinite(top_p) and 0 < top_p <= 1):
        raise LearnError(f"top-p {top_p} is outside (0, 1]", hint="1 keeps every token, e.g. --top-p 0.95")
    if n < 1:
        raise LearnError(f"n must be at least 1, got {n}", hint="e.g. --n 16")


def generate_bodies(model, tokenizer, meta: dict, n: int, *, temperature: float = DEFAULTS["temperature"],
                    top_k: int = DEFAULTS["top_k"], top_p: float = DEFAULTS["top_p"], seed: int = 0, constrained: bool = True, max_new_tokens: int | None = None,
                    batch_size: int = 16, prefix: str = "", constraint_options: dict | None = None,
                    threads: int = 1) -> Generation:
    """Sample ``n`` program bodies.

    Parameters
    ----------
    model : transformers.PreTrainedModel
    tokenizer : transformers.PreTrainedTokenizerBase
    meta : dict
        The model's ``teemesh.json`` (``k``, ``max_length``, ``bos_token_id``, ``eos_token_id``).
    n : int
    temperature, top_k, top_p : float, int, float
        Softmax temperature (> 0), the top-k cut (0: none) and the nucleus (1: none).
    seed : int
        Same seed and settings, same bodies (on the same machine and torch version).
    constrained : bool
    max_new_tokens : int, optional
        Default: the model's context length minus the prompt.
    batch_size : int
        Sequences generated together.
    prefix : str
        Body text every sample starts with (it must start a valid body when constrained).
    constraint_options : dict, optional
        ``max_extrusions``, ``max_loop_ids``, ``max_selections`` of :class:`TeeConstraint`.
    threads : int
        torch threads while generating (restored afterwards). One by default: a small model's
        steps are too short to share, and on a busy machine two threads waited on each other
        30 times longer than one computed (4 hand samples: 209 s against 6.4 s).

    Returns
    -------
    Generation
    """
    import torch
    from transformers import LogitsProcessorList

    from ..progress import progress
    from .constrain import TeeConstraint, TokenPieces
    from .tokenizer import sample_markers

    bos, eos = sample_markers(tokenizer)
    bos = bos if meta.get("bos_token_id") is None else int(meta["bos_token_id"])
    eos = eos if meta.get("eos_token_id") is None else int(meta["eos_token_id"])
    pad = eos if meta.get("pad_token_id") is None else int(meta["pad_token_id"])
    prompt = [bos] + (list(tokenizer.encode(prefix.strip(), add_special_tokens=False)) if prefix.strip() else [])
    room = int(meta.get("max_length", 512)) - len(prompt)
    if room < 1:
        raise LearnError("the prefix fills the model's context", hint="use a shorter prefix")
    max_new = room if max_new_tokens is None else min(int(max_new_tokens), room)
    if max_new < 1:
        raise LearnError(f"max_new_tokens must be at least 1, got {max_new_tokens}", hint="e.g. --max-new-tokens 512")
    pieces = TokenPieces.from_tokenizer(tokenizer, [eos]) if constrained else None
    out = Generation()
    model.eval()
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        with torch.random.fork_rng(devices=[]), torch.no_grad():
            torch.manual_seed(seed)
            bar = progress(total=n, desc="sampling", unit="sample")
            for start in range(0, n, batch_size):
                b = min(batch_size, n - start)
                inp = torch.tensor([prompt] * b, dtype=torch.long, device=model.device)
                processors = LogitsProcessorList()
                if constrained:
                    proc = TeeConstraint(pieces, int(meta["k"]), max_new_tokens=max_new, prompt_length=len(prompt),
                                         **(constraint_options or {}))
                    processors.append(proc)
                t0 = time.perf_counter()
                gen = model.generate(inp, attention_mask=torch.ones_like(inp), do_sample=True, temperature=temperature,
                                     top_k=top_k, top_p=top_p, max_new_tokens=max_new, logits_processor=processors,
                                     eos_token_id=eos, pad_token_id=pad, bos_token_id=bos)
                out.seconds += time.perf_counter() - t0
                if constrained:
                    out.constraint_seconds += proc.seconds
                for row in gen[:, len(prompt):].tolist():
                    if eos in row:
                        row = row[:row.index(eos)]
                    out.tokens.append(len(row))
                    text = tokenizer.decode(row, skip_special_tokens=True)
                    out.bodies.append(" ".join((prefix + " " + text).split()))
                bar.update(b)
            bar.close()
    finally:
        torch.set_num_threads(before)
    return out


def check_program(text: str, codebook, *, k: int, codebook_sha256: str | None = None, seed=None,
                  tokens: int = 0) -> SampleResult:
    """Parse, validate and (given ``codebook``) build one program.

    Parameters
    ----------
    text : str
        A whole TEE program.
    codebook : list of ExtrusionRecord or None
        None: parse and validate only.
    k : int
        Codebook size that bounds ``E<k>``.
    codebook_sha256 : str, optional
        64 hex digits a ``%codebook`` directive must agree with.
    seed : teemesh.tee.execute.Seed, optional
        Build on this seed instead of the program's ``%seed`` (feature completion).
    tokens : int
        Recorded in the result.

    Returns
    -------
    SampleResult
    """
    from ..geometry import geometric_check
    from ..mesh.feq import check_feq
    from ..tee import check
    from ..tee.execute import BuildError, build

    res = check(text, codebook_size=k, codebook_sha256=codebook_sha256)
    parsed = res.program is not None
    if not res.valid:
        d = res.diagnostics[0]
        return SampleResult(text, tokens, parsed, False, None, f"{d.line}:{d.col}: error[{d.code}]: {d.message}")
    if codebook is None:
        return SampleResult(text, tokens, True, True, None, "not built: no codebook given")
    if not res.program.steps:
        return SampleResult(text, tokens, True, True, None, "not built: the program makes no extrusion")
    try:
        mesh = build(res.program, codebook, seed).mesh
    except BuildError as e:
        d = e.diagnostic
        return SampleResult(text, tokens, True, True, None, f"{d.line}:{d.col}: error[{d.code}]: {d.message}")
    except Exception as e:          # a bug in the executor: keep the sample and say so, as tee-check does
        return SampleResult(text, tokens, True, True, None, f"internal error while building: {type(e).__name__}: {e}")
    report = check_feq(mesh.V, mesh.F)
    if not report.feq:
        v = report.violation
        return SampleResult(text, tokens, True, True, None, f"error[TEE-E095]: the built mesh is not FEQ: {v.kind}")
    ok = geometric_check(report.mesh.V, report.mesh.F)["ok"]
    return SampleResult(text, tokens, True, True, report.mesh, None, ok)


def check_codebook(codebook, meta: dict):
    """``(records or None, sha256 hex or None)``; a codebook that is not the model's is refused."""
    if codebook is None:
        return None, None
    from ..checksums import sha256_hex
    from ..geometry.records import records_checksum

    records = list(getattr(codebook, "records", codebook))
    sha = records_checksum(records)
    want = meta.get("codebook")
    if want is not None and sha != want:
        raise LearnError(f"the codebook ({sha[:19]}...) is not the model's ({str(want)[:19]}...)",
                         hint="pass the codebook the model was trained on")
    if len(records) != int(meta["k"]):
        raise LearnError(f"the codebook has {len(records)} records, the model {meta['k']}",
                         hint="pass the codebook the model was trained on")
    return records, sha256_hex(sha)


def sample_programs(model, tokenizer, meta: dict, codebook, n: int, *, temperature: float = DEFAULTS["temperature"],
                    top_k: int = DEFAULTS["top_k"], top_p: float = DEFAULTS["top_p"], seed: int = 0, constrained: bool = True, max_new_tokens: int | None = None,
                    batch_size: int = 16, constraint_options: dict | None = None, start=None, retries: int = 0,
                    timing: dict | None = None) -> list[SampleResult]:
    """Sample ``n`` programs, then parse, validate and build each.

    Parameters
    ----------
    model, tokenizer, meta
        As returned by :func:`teemesh.learn.model.load_model`.
    codebook : LoadedCodebook, list of ExtrusionRecord, or None
        The model's codebook (its checksum must match ``meta["codebook"]``);
        None: samples are parsed and validated but not built.
    n : int
    temperature, top_k, top_p : float, int, float
        See :func:`generate_bodies` (defaults: :data:`DEFAULTS`).
    seed : int
    constrained : bool
        Decode through :class:`~teemesh.learn.constrain.TeeConstraint`.
    max_new_tokens, batch_size, constraint_options
        See :func:`generate_bodies`.
    start : teemesh.tee.execute.Seed, optional
        The seed mesh of a ``%seed mesh`` header (:func:`teemesh.learn.model.model_seed`).
    retries : int
        Redraw a sample that does not build into a valid mesh (FEQ and
        ``geometric_ok``) up to this many times; redraw ``r`` uses the seed
        ``seed + r * 2**20``, so the result is still a function of ``seed``.
    timing : dict, optional
        Filled with ``seconds``, ``constraint_seconds`` and ``tokens``.

    Returns
    -------
    list of SampleResult, in sampling order.

    Raises
    ------
    LearnError
        Settings out of range, or a codebook that is not the model's.
    """
    check_settings(temperature, top_k, top_p, n)
    if retries < 0:
        raise LearnError(f"retries must not be negative, got {retries}", hint="e.g. --retries 4")
    records, sha = check_codebook(codebook, meta)
    head = program_header(meta)
    results: list = [None] * n
    todo = list(range(n))
    cost = {"seconds": 0.0, "constraint_seconds": 0.0, "tokens": 0}
    for r in range(retries + 1):
        gen = generate_bodies(model, tokenizer, meta, len(todo), temperature=temperature, top_k=top_k, top_p=top_p,
                              seed=seed + r * 2**20, constrained=constrained, max_new_tokens=max_new_tokens,
                              batch_size=batch_size, constraint_options=constraint_options)
        cost["seconds"] += gen.seconds
        cost["constraint_seconds"] += gen.constraint_seconds
        cost["tokens"] += sum(gen.tokens)
        for i, body, t in zip(todo, gen.bodies, gen.tokens):
            results[i] = check_program(f"{head}\n{body}\n", records, k=int(meta["k"]), codebook_sha256=sha,
                                       seed=start, tokens=t)
            results[i].attempts = r + 1
        todo = [i for i in todo if not results[i].valid]
        if not todo or records is None:
            break
    if timing is not None:
        timing.update(cost)
    return results

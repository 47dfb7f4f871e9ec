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

import time
from dataclasses import dataclass, field

from ..tee.header import VERSION
from . import LearnError

__all__ = ["SampleResult", "Generation", "program_header", "generate_bodies", "check_program", "sample_programs",
           "TEMPERATURE_RANGE", "TOP_K_RANGE"]

#: Sampling settings of the paper (temperature 0.5 to 1.5, top-k 5 to 100).
TEMPERATURE_RANGE = (0.5, 1.5)
TOP_K_RANGE = (5, 100)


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
    """

    text: str
    tokens: int
    parsed: bool
    validated: bool
    mesh: object = None
    error: str | None = None
    geometric_ok: bool | None = None

    @property
    def built_feq(self) -> bool:
        return self.mesh is not None

    def to_dict(self) -> dict:
        """``{"tokens", "parsed", "validated", "built_feq", "faces", "error", "geometric_ok"}``."""
        return {"tokens": self.tokens, "parsed": self.parsed, "validated": self.validated,
                "built_feq": self.built_feq, "faces": int(self.mesh.n_faces) if self.mesh is not None else None,
                "error": self.error, "geometric_ok": self.geometric_ok}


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


def _check_settings(temperature: float, top_k: int, n: int) -> None:
    lo, hi = TEMPERATURE_RANGE
    if not lo <= temperature <= hi:
        raise LearnError(f"temperature {temperature} is outside {lo}..{hi}", hint="the paper samples with 0.5 to 1.5")
    lo, hi = TOP_K_RANGE
    if not lo <= top_k <= hi:
        raise LearnError(f"top-k {top_k} is outside {lo}..{hi}", hint="the paper samples with top-k 5 to 100")
    if n < 1:
        raise LearnError(f"n must be at least 1, got {n}", hint="e.g. --n 16")


def generate_bodies(model, tokenizer, meta: dict, n: int, *, temperature: float = 1.0, top_k: int = 50,
                    seed: int = 0, constrained: bool = True, max_new_tokens: int | None = None,
                    batch_size: int = 16, prefix: str = "", constraint_options: dict | None = None) -> Generation:
    """Sample ``n`` program bodies.

    Parameters
    ----------
    model : transformers.PreTrainedModel
    tokenizer : transformers.PreTrainedTokenizerBase
    meta : dict
        The model's ``teemesh.json`` (``k``, ``max_length``, ``bos_token_id``, ``eos_token_id``).
    n : int
    temperature, top_k : float, int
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
                                 top_k=top_k, max_new_tokens=max_new, logits_processor=processors,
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


def _records(codebook, meta: dict):
    """``(records or None, sha256 hex or None)``; a codebook that is not the model's is refused."""
    if codebook is None:
        return None, None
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
    return records, sha.removeprefix("sha256:")


def sample_programs(model, tokenizer, meta: dict, codebook, n: int, *, temperature: float = 1.0, top_k: int = 50,
                    seed: int = 0, constrained: bool = True, max_new_tokens: int | None = None,
                    batch_size: int = 16, constraint_options: dict | None = None,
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
    temperature : float
        0.5 to 1.5 (:data:`TEMPERATURE_RANGE`).
    top_k : int
        5 to 100 (:data:`TOP_K_RANGE`).
    seed : int
    constrained : bool
        Decode through :class:`~teemesh.learn.constrain.TeeConstraint`.
    max_new_tokens, batch_size, constraint_options
        See :func:`generate_bodies`.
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
    _check_settings(temperature, top_k, n)
    records, sha = _records(codebook, meta)
    gen = generate_bodies(model, tokenizer, meta, n, temperature=temperature, top_k=top_k, seed=seed,
                          constrained=constrained, max_new_tokens=max_new_tokens, batch_size=batch_size,
                          constraint_options=constraint_options)
    if timing is not None:
        timing.update(seconds=gen.seconds, constraint_seconds=gen.constraint_seconds, tokens=sum(gen.tokens))
    head = program_header(meta)
    return [check_program(f"{head}\n{body}\n", records, k=int(meta["k"]), codebook_sha256=sha, tokens=t)
            for body, t in zip(gen.bodies, gen.tokens)]

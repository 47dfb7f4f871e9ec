"""Programs to token files, nanoGPT style (``teemesh prepare``).

Input: a programs folder in the codebook layout (``CB.programs/``):
``index.json = {"codebook": "sha256:...", "k": K, "programs": [{"name", "split",
"files": [...]}]}`` and the ``.tee`` files it lists (every topological order of
a mesh is one more sample: the paper's augmentation). Output folder ``PREP/``:

- ``train.bin``, ``val.bin``: every sample of the split (BOS, body tokens, EOS;
  :func:`~teemesh.learn.tokenizer.encode_sample`) concatenated, as raw
  little-endian ``uint16`` (``uint32`` when the vocabulary needs it), readable
  with ``np.memmap(path, dtype=meta["dtype"], mode="r")``;
- ``meta.json``: see :func:`prepare`;
- ``tokenizer/``: the tokenizer (``save_pretrained``);
- ``codebook.npz`` (or ``.json``): a copy of the programs' codebook, when it
  is given or lies beside the programs folder (``CB.npz`` for
  ``CB.programs/``), so that the trained model carries it;
- ``seed.obj``: a copy of the programs' family seed (``CB.programs/seed.obj``,
  listed in ``index.json``), when their header is ``%seed mesh``.

Programs of the ``test`` split are held out: counted, never tokenised.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np

from ..checksums import sha256_of, sha256_tag
from ..inputs import InputFileError, contained, open_regular, read_json, read_regular
from ..progress import progress
from . import LearnError, check_keys
from .model import load_base_tokenizer
from .seeds import header_seed, read_seed
from .tokenizer import body_text, encode_sample, make_tokenizer, sample_markers, word_vocabulary

__all__ = ["FORMAT", "SPLITS", "prepare", "read_programs", "programs_seed", "load_split", "load_prepared"]

FORMAT = "teemesh.prepare/1"
#: Splits written to token files (``test`` is held out).
SPLITS = ("train", "val")
_CHECKSUM = re.compile(r"^sha256:[0-9a-f]{64}$")
_HEADER_KEYS = ("%TEE", "%codebook", "%seed")


def read_programs(programs_dir) -> tuple[dict, list[dict]]:
    """Read ``index.json`` and every program it lists.

    Parameters
    ----------
    programs_dir : path-like
        A folder in the codebook's ``CB.programs/`` layout.

    Returns
    -------
    index : dict
        ``index.json`` as read.
    programs : list of dict
        One per file, in index order: ``{"name", "split", "file", "header", "body",
        "geometric_ok"}``; ``header`` is the program's directive lines joined by ``\\n``;
        ``geometric_ok`` as ``index.json`` lists it (None when it does not).

    Raises
    ------
    LearnError
        Missing or malformed ``index.json``, a listed file that is missing,
        or a header whose ``%codebook`` disagrees with the index.
    """
    root = Path(programs_dir)
    index_path = root / "index.json"
    hint = "give the programs folder written by `teemesh codebook build` (CB.programs/ with index.json)"
    if not index_path.is_file():
        raise LearnError(f"{root}: no index.json", hint=hint)
    try:
        index = read_json(index_path)
    except InputFileError as e:
        raise LearnError(f"{index_path}: unreadable: {e.detail}", hint=hint) from None
    if not (isinstance(index, dict) and isinstance(index.get("programs"), list)
            and isinstance(index.get("codebook"), str) and _CHECKSUM.match(index["codebook"])
            and isinstance(index.get("k"), int) and index["k"] >= 1):
        raise LearnError(f"{index_path}: expected {{\"codebook\": \"sha256:<64 hex>\", \"k\": K >= 1, "
                         "\"programs\": [...]}", hint=hint)
    out = []
    for entry in index["programs"]:
        if not (isinstance(entry, dict) and isinstance(entry.get("name"), str)
                and entry.get("split") in ("train", "val", "test") and isinstance(entry.get("files"), list)
                and all(isinstance(f, str) for f in entry["files"])):
            raise LearnError(f"{index_path}: bad program entry {entry!r}",
                             hint="each needs \"name\", \"split\" (train|val|test) and \"files\" (a list)")
        ok = entry.get("geometric_ok")
        ok = ok if isinstance(ok, list) and len(ok) == len(entry["files"]) else [None] * len(entry["files"])
        for name, valid in zip(entry["files"], ok):
            try:
                path = contained(root, name, listed_in=index_path)
                text = read_regular(path, "program").decode("utf-8")
            except InputFileError as e:
                raise LearnError(f"{e.path}: unreadable: {e.detail}", hint="run `teemesh codebook build` again") \
                    from None
            except UnicodeDecodeError as e:
                raise LearnError(f"{path}: unreadable: {e}", hint="run `teemesh codebook build` again") from None
            header = [ln.split("#")[0].strip() for ln in text.splitlines() if ln.lstrip().startswith("%")]
            cb = [ln.split() for ln in header if ln.startswith("%codebook")]
            if cb and (len(cb[0]) != 3 or cb[0][1] != index["codebook"] or cb[0][2] != str(index["k"])):
                raise LearnError(f"{path}: %codebook disagrees with index.json ({index['codebook']} {index['k']})",
                                 hint="the programs folder mixes codebooks; rebuild it")
            out.append({"name": entry["name"], "split": entry["split"], "file": name,
                        "header": "\n".join(header), "body": body_text(text),
                        "geometric_ok": None if valid is None else bool(valid)})
    return index, out


def _tokenizer_for(kind: str, base_model, k: int, programs: list[dict]):
    if base_model is not None:
        return load_base_tokenizer(base_model), "base"
    if kind == "digit":
        return make_tokenizer("digit"), "digit"
    if kind == "word":
        max_e = max((sum(w.startswith("E") for w in p["body"].split()) for p in programs), default=1)
        return make_tokenizer("word", words=word_vocabulary(k, max(max_e, 1))), "word"
    raise LearnError(f"unknown tokenizer {kind!r}", hint="use --tokenizer digit or --tokenizer word")


def _codebook_bytes(programs_dir, codebook, checksum: str) -> tuple[bytes, str] | None:
    """``(file bytes, suffix)`` of the programs' codebook, or None when none is given or beside the folder."""
    from ..tee.checking import InputError, load_codebook

    root = Path(programs_dir)
    if codebook is None:
        stem = root.name.removesuffix(".programs")
        found = [root.with_name(stem + s) for s in (".npz", ".json") if root.with_name(stem + s).is_file()]
        if not found:
            return None
        codebook = found[0]
    try:
        data = read_regular(codebook, "codebook")
        loaded = load_codebook(codebook, data=data)
    except (InputError, InputFileError) as e:
        raise LearnError(f"{codebook}: {getattr(e, 'message', None) or e.detail}",
                         hint="give the codebook written with the programs (CB.npz)") from None
    if sha256_tag(loaded.sha256) != checksum:
        raise LearnError(f"{codebook}: its checksum sha256:{loaded.sha256[:12]}... is not the programs' "
                         f"{checksum[:19]}...", hint="give the codebook written with the programs (CB.npz)")
    return data, ".npz" if data.startswith(b"PK") else ".json"


def programs_seed(programs_dir, index: dict, header: str):
    """The family seed the programs start on (``%seed mesh``, ``index["seed_mesh"]``), or None for a built-in seed.

    Returns
    -------
    (bytes, teemesh.tee.execute.Seed) or None
        The seed file's bytes, and the mesh with the header's start faces and reference vertex.

    Raises
    ------
    LearnError
        No ``seed_mesh`` entry, an unreadable file, or a mesh whose checksum is not the header's.
    """
    from ..errors import MeshIOError

    node = header_seed(header)
    if node is None or node.kind != "mesh":
        return None
    hint = "run `teemesh codebook build` again (it writes CB.programs/seed.obj)"
    entry = index.get("seed_mesh")
    if not (isinstance(entry, dict) and isinstance(entry.get("file"), str)):
        raise LearnError(f"{programs_dir}: the programs start on %seed mesh, but index.json names no seed_mesh",
                         hint=hint)
    try:
        path = contained(Path(programs_dir), entry["file"], listed_in=Path(programs_dir) / "index.json")
        data, seed = read_seed(path, node)
    except (InputFileError, MeshIOError) as e:
        raise LearnError(f"{programs_dir}: the seed mesh {entry['file']!r} is unreadable: "
                         f"{getattr(e, 'detail', None) or e}", hint=hint) from None
    if seed is None:
        raise LearnError(f"{path}: not the mesh of the programs' %seed sha256:{node.sha256[:12]}...", hint=hint)
    return data, seed


def prepare(programs_dir, out, *, tokenizer: str = "digit", base_model=None, codebook=None,
            valid_only: bool = False, force: bool = False) -> dict:
    """Tokenise a programs folder into ``out/{train.bin, val.bin, meta.json, tokenizer/}``.

    Parameters
    ----------
    programs_dir : path-like
        ``CB.programs/`` (see :func:`read_programs`).
    out : path-like
        Output folder; created. An existing non-empty folder is refused
        unless ``force``.
    tokenizer : {"digit", "word"}
        TEE tokenizer kind (ignored with ``base_model``).
    base_model : path-like, optional
        A local checkpoint folder or ``.gguf`` file whose own tokenizer is used
        (``meta["tokenizer"] == "base"``).
    codebook : path-like, optional
        The programs' codebook, copied into ``out`` (default: ``CB.npz`` or
        ``CB.json`` beside ``CB.programs/``, when there is one).
    valid_only : bool
        Tokenise only the programs that ``index.json`` lists as ``geometric_ok``
        (they build, with the codebook on the family seed, into meshes without
        self-intersections or folds); the others are counted in
        ``splits[s]["dropped"]``.
    force : bool

    Returns
    -------
    dict
        The ``meta.json`` object: ``format``, ``tokenizer`` (digit|word|base),
        ``base_model`` (absolute path or null), ``vocab_size``, ``dtype``,
        ``bos_token_id``, ``eos_token_id``, ``pad_token_id``, ``codebook``,
        ``k``, ``codebook_file`` (the copy's file name, or null),
        ``seed_file`` (``seed.obj``, or null for a built-in seed), ``valid_only``, ``header``
        (the directive lines shared by the programs, to rebuild a generated
        program), ``max_sample_tokens`` (BOS and EOS included), ``source``,
        ``index_sha256`` and ``splits`` = ``{split: {"meshes", "samples",
        "words", "dropped", "tokens", "sha256"}}`` (``words``: TEE words plus one EOS per
        sample; ``tokens``/``sha256`` of the ``.bin``; the ``test`` split only
        counts meshes, samples and words).

    Raises
    ------
    LearnError
        Bad input (see :func:`read_programs`), no training program, a word
        the tokenizer does not know, differing headers, a codebook that is not
        the programs', or an existing ``out``.
    """
    from .._files import atomic_write

    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())) and not force:
        raise LearnError(f"{out} exists", hint="pass --force to overwrite it, or choose another --out")
    index, programs = read_programs(programs_dir)
    if valid_only and any(p["geometric_ok"] is None for p in programs):
        raise LearnError(f"{programs_dir}/index.json lists no geometric_ok", hint="run `teemesh codebook build` again")
    dropped = {s: sum(valid_only and p["split"] == s and not p["geometric_ok"] for p in programs)
               for s in (*SPLITS, "test")}
    programs = [p for p in programs if not valid_only or p["geometric_ok"]]
    if not any(p["split"] == "train" for p in programs):
        raise LearnError(f"{programs_dir}: no program in the train split",
                         hint="the dataset's split_fractions must give train some meshes")
    headers = {p["header"] for p in programs}
    if len(headers) > 1:
        raise LearnError(f"{programs_dir}: programs have {len(headers)} different headers",
                         hint="one programs folder must share one codebook and one seed")
    book = _codebook_bytes(programs_dir, codebook, index["codebook"])
    header = headers.pop()
    seed = programs_seed(programs_dir, index, header)
    seed_data = None if seed is None else seed[0]
    tok, kind = _tokenizer_for(tokenizer, base_model, index["k"], programs)
    vocab_size = len(tok)
    dtype = np.uint16 if vocab_size <= 65536 else np.uint32
    unk = tok.unk_token_id if kind != "base" else None
    streams = {s: [] for s in SPLITS}
    stats = {s: {"meshes": set(), "samples": 0, "words": 0} for s in (*SPLITS, "test")}
    longest = 0
    for p in progress(programs, desc="prepare", unit="program"):
        st = stats[p["split"]]
        st["meshes"].add(p["name"])
        st["samples"] += 1
        st["words"] += len(p["body"].split()) + 1
        if p["split"] == "test":
            continue
        ids = encode_sample(tok, p["body"])
        if unk is not None and unk in ids:
            bad = [w for w in p["body"].split() if unk in tok.encode(w, add_special_tokens=False)]
            raise LearnError(f"{p['file']}: word {bad[0]!r} is not in the {kind} vocabulary",
                             hint="the program is not valid TEE for this codebook; check it with tee-check")
        longest = max(longest, len(ids))
        streams[p["split"]].append(np.asarray(ids, dtype=dtype))
    out.mkdir(parents=True, exist_ok=True)
    splits = {}
    for s in (*SPLITS, "test"):
        entry = {**{k: (len(v) if k == "meshes" else v) for k, v in stats[s].items()}, "dropped": dropped[s]}
        if s in streams:
            arr = np.concatenate(streams[s]) if streams[s] else np.zeros(0, dtype=dtype)
            data = arr.astype(arr.dtype.newbyteorder("<"), copy=False).tobytes()
            atomic_write(out / f"{s}.bin", data, overwrite=force)
            entry.update(tokens=int(arr.size), sha256=sha256_of(data))
        splits[s] = entry
    for old in ("codebook.npz", "codebook.json", "seed.obj"):      # no stale file of another run
        if (out / old).is_file():
            (out / old).unlink()
    if book is not None:
        atomic_write(out / f"codebook{book[1]}", book[0], overwrite=force)
    if seed_data is not None:
        atomic_write(out / "seed.obj", seed_data, overwrite=force)
    if (out / "tokenizer").is_dir():  # no stale files of another tokenizer
        shutil.rmtree(out / "tokenizer")
    tok.save_pretrained(str(out / "tokenizer"))
    bos, eos = sample_markers(tok)
    meta = {
        "format": FORMAT, "tokenizer": kind,
        "base_model": None if base_model is None else os.path.abspath(base_model),
        "vocab_size": vocab_size, "dtype": np.dtype(dtype).name,
        "bos_token_id": int(bos), "eos_token_id": int(eos),
        "pad_token_id": None if tok.pad_token_id is None else int(tok.pad_token_id),
        "codebook": index["codebook"], "k": index["k"], "header": header,
        "codebook_file": None if book is None else f"codebook{book[1]}",
        "seed_file": None if seed_data is None else "seed.obj", "valid_only": bool(valid_only),
        "max_sample_tokens": longest, "source": os.path.abspath(programs_dir),
        "index_sha256": sha256_of((Path(programs_dir) / "index.json").read_bytes()), "splits": splits,
    }
    atomic_write(out / "meta.json", (json.dumps(meta, indent=1, sort_keys=True) + "\n").encode(), overwrite=force)
    return meta


def load_prepared(prep_dir) -> dict:
    """``meta.json`` of a prepared folder, checked.

    Raises
    ------
    LearnError
        Not a folder written by :func:`prepare`.
    """
    path = Path(prep_dir) / "meta.json"
    hint = "give the folder written by `teemesh prepare`"
    try:
        meta = read_json(path)
    except InputFileError as e:
        raise LearnError(f"{path}: unreadable: {e.detail}", hint=hint) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise LearnError(f"{path}: not a {FORMAT} meta.json", hint=hint)
    check_keys(meta, path, hint, tokenizer=("digit", "word", "base"), dtype=("uint16", "uint32"), vocab_size="int",
               bos_token_id="int", eos_token_id="int", pad_token_id="int", codebook="str", k="int", splits="dict")
    if not 1 <= meta["vocab_size"] <= 2**32 or not all(0 <= meta[k] < meta["vocab_size"] for k in (
            "bos_token_id", "eos_token_id", "pad_token_id")) or meta["k"] < 1:
        raise LearnError(f"{path}: vocab_size, k or the special token ids are out of range", hint=hint)
    if meta["tokenizer"] == "base":
        check_keys(meta, path, hint, base_model="str")
    return meta


def load_split(prep_dir, split: str, meta: dict | None = None) -> np.ndarray:
    """The token stream of one split, memory-mapped.

    Returns
    -------
    (n,) uint16 or uint32
        Read-only (an empty array for an empty split).
    """
    meta = load_prepared(prep_dir) if meta is None else meta
    path = Path(prep_dir) / f"{split}.bin"
    dtype = np.dtype(meta["dtype"]).newbyteorder("<")
    hint = "run `teemesh prepare` again"
    try:
        with open_regular(path, "tokens") as fh:
            size = os.fstat(fh.fileno()).st_size
    except InputFileError as e:
        raise LearnError(f"{path}: {e.detail}", hint=hint) from None
    if size % dtype.itemsize:
        raise LearnError(f"{path}: {size} bytes is not a whole number of {meta['dtype']} tokens", hint=hint)
    if size == 0:
        return np.zeros(0, dtype=dtype)
    data = np.memmap(path, dtype=dtype, mode="r")
    if int(data.max()) >= meta["vocab_size"]:
        raise LearnError(f"{path}: token id {int(data.max())} is past the vocabulary ({meta['vocab_size']} ids)",
                         hint=hint)
    return data

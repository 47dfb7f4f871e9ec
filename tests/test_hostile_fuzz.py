"""A fuzzer over mesh, codebook and program bytes: mutations of real files (byte flips, insertions,
deletions, truncation, hostile tokens) and raw bytes. A reader returns its result or raises
its coded error, nothing else. ``TEEMESH_FUZZ_EXAMPLES`` sets the examples per reader
(default 150, a few seconds each)."""

from __future__ import annotations

import io
import os
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teemesh.errors import TeemeshError
from teemesh.geometry.records import records_from_json, save_records
from teemesh.mesh.feq import check_feq
from teemesh.mesh.io import read_mesh, write_off, write_ply
from teemesh.tee.checking import InputError, check, load_codebook, read_source

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
EXAMPLES_PER_READER = int(os.environ.get("TEEMESH_FUZZ_EXAMPLES", 150))
FUZZ = settings(max_examples=EXAMPLES_PER_READER, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

NASTY = [b"nan", b"-inf", b"1e400", b"-1", b"0", b"99999999999999999999", b"9" * 400, b"1e-320", b"\x00", b"\xff",
         b"[" * 3000, b"{", b"\"", b"2147483648", b"-0", b"1.5", b"\\", b"#", b"\n", b" " * 50, b"4294967296",
         b"18446744073709551616", b"element vertex 99999999", b"property list uchar int vertex_indices\n"]


@pytest.fixture(scope="module")
def mesh_seeds(tmp_path_factory):
    """A folder to write into, and the cube as OBJ, OFF and PLY bytes."""
    tmp = tmp_path_factory.mktemp("fuzz-mesh")
    V, F = read_mesh(EXAMPLES / "cube.obj")
    write_off(tmp / "c.off", V, F)
    write_ply(tmp / "c.ply", V, F)
    return tmp, [(".obj", (EXAMPLES / "cube.obj").read_bytes()), (".off", (tmp / "c.off").read_bytes()),
                 (".ply", (tmp / "c.ply").read_bytes())]


@pytest.fixture(scope="module")
def codebook_seeds(tmp_path_factory):
    """A folder to write into, and the example codebook as JSON and NPZ bytes."""
    tmp = tmp_path_factory.mktemp("fuzz-cb")
    text = (EXAMPLES / "boxes.codebook.json").read_bytes()
    save_records(tmp / "c.npz", records_from_json(text.decode()))
    return tmp, [text, (tmp / "c.npz").read_bytes()]


_TOKEN = re.compile(rb"[^\s,\[\]{}:]+")


def _mutate(data: bytes, edits) -> bytes:
    """Apply ``(position, op, payload)`` edits: flip, insert, delete, truncate, or replace a token."""
    b = bytearray(data)
    for pos, op, payload in edits:
        if not b:
            b = bytearray(payload)
            continue
        i = pos % len(b)
        if op == "flip":
            b[i] = payload[0]
        elif op == "insert":
            b[i:i] = payload
        elif op == "delete":
            del b[i:i + len(payload) * 8]
        elif op == "truncate":
            del b[i:]
        else:                                                # a token replaced by a hostile one
            tokens = list(_TOKEN.finditer(bytes(b)))
            if tokens:
                m = tokens[pos % len(tokens)]
                b[m.start():m.end()] = NASTY[payload[0] % len(NASTY)]
    return bytes(b)


EDITS = st.lists(st.tuples(st.integers(0, 2**20), st.sampled_from(["flip", "insert", "delete", "truncate", "token",
                                                                     "token", "token"]),
                           st.binary(min_size=1, max_size=6)), min_size=1, max_size=6)


@FUZZ
@given(data=st.data())
def test_mesh_readers_never_crash(mesh_seeds, data):
    tmp, seeds = mesh_seeds
    suffix, seed = data.draw(st.sampled_from(seeds))
    raw = data.draw(st.one_of(EDITS.map(lambda e: _mutate(seed, e)), st.binary(max_size=400)))
    path = tmp / f"m{suffix}"
    path.write_bytes(raw)
    try:
        V, F = read_mesh(path)
    except TeemeshError as e:
        assert e.code == "TM-IO" and "\n" not in e.message
        return
    assert V.dtype == np.float64 and V.ndim == 2 and V.shape[1] == 3 and np.isfinite(V).all()
    assert F.dtype == np.int64 and F.ndim == 2 and (F < len(V)).all()
    check_feq(V, F)                                           # a verdict, never an exception


def _fuzzed_file(data, tmp: Path, seeds: list, name: str) -> Path:
    """``tmp / name`` holding a mutation of one of ``seeds`` (bytes) or raw bytes, drawn from ``data``."""
    seed = data.draw(st.sampled_from(seeds))
    path = tmp / name
    path.write_bytes(data.draw(st.one_of(EDITS.map(lambda e: _mutate(seed, e)), st.binary(max_size=400))))
    return path


@FUZZ
@given(data=st.data())
def test_codebook_loader_never_crashes(codebook_seeds, data):
    path = _fuzzed_file(data, *codebook_seeds, "cb.bin")
    try:
        cb = load_codebook(path)
    except InputError as e:
        assert e.code == "TEE-E093"
        return
    assert cb.size >= 1 and len(cb.sha256) == 64
    for r in cb.records:
        r.validate()


@pytest.fixture(scope="module")
def program_seeds(tmp_path_factory):
    """A folder to write into, and TEE files: the example and conformance cases with selections and zoom."""
    suite = ROOT / "conformance" / "tee-1.1"
    files = [EXAMPLES / "arm.tee", suite / "valid" / "body" / "paper-example.tee",
             suite / "valid" / "loop" / "zoom-three-loops.tee", suite / "valid" / "header" / "seed-mesh.tee"]
    return tmp_path_factory.mktemp("fuzz-tee"), [f.read_bytes() for f in files]


@FUZZ
@given(data=st.data())
def test_program_reader_never_crashes(program_seeds, data):
    path = _fuzzed_file(data, *program_seeds, "p.tee")
    res = check(read_source(str(path)), path=str(path), codebook_size=3)
    assert res.valid == (not res.diagnostics)
    for d in res.diagnostics:
        assert re.fullmatch(r"TEE-E0\d\d", d.code) and d.line >= 1 and d.col >= 1


def test_mutation_helper_is_deterministic():
    data = b"v 0 0 0\nf 1 2 3\n"
    assert _mutate(data, [(3, "token", b"\x02")]) == b"v 0 0 1e400\nf 1 2 3\n"
    assert _mutate(data, [(2, "truncate", b"x")]) == b"v "
    assert io.BytesIO(_mutate(data, [(0, "insert", b"ab")])).read(2) == b"ab"

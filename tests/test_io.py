"""Tests of teemesh.mesh.io: OBJ / OFF / ASCII PLY reading and writing."""

from __future__ import annotations

import os
import stat
from contextlib import contextmanager

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teemesh.errors import MeshIOError
from teemesh.mesh.io import obj as io_obj
from teemesh.mesh.io import off as io_off
from teemesh.mesh.io import parse as io_parse
from teemesh.mesh.io import ply as io_ply
from teemesh.mesh.io import (
    SUPPORTED_FORMATS, read_mesh, read_obj, read_off, read_ply, write_mesh, write_obj,
    write_off, write_ply)

FORMATS = list(SUPPORTED_FORMATS)
READERS = {".obj": read_obj, ".off": read_off, ".ply": read_ply}
WRITERS = {".obj": write_obj, ".off": write_off, ".ply": write_ply}


def fixture_settings(max_examples: int = 100):
    # tmp_path is shared by the examples of a test; each example overwrites its file
    return settings(max_examples=max_examples, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


CUBE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                   [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=np.float64)
CUBE_F = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4],
                   [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]], dtype=np.int64)

CUBE_OBJ = """# teemesh
v 0.0 0.0 0.0
v 1.0 0.0 0.0
v 1.0 1.0 0.0
v 0.0 1.0 0.0
v 0.0 0.0 1.0
v 1.0 0.0 1.0
v 1.0 1.0 1.0
v 0.0 1.0 1.0
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
"""

SPECIAL_FLOATS = [0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, 5e-324, -5e-324,
                  2.2250738585072014e-308, 2.225073858507201e-308, 1.7976931348623157e308,
                  0.1, 1 / 3, -2.5, 123456789.123456789, 1e16, 1e-7]


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def write_bytes(path, data) -> str:
    if isinstance(data, str):
        data = data.encode("utf-8")
    with open(path, "wb") as fh:
        fh.write(data)
    return str(path)


@contextmanager
def strict_only():
    """Disable every fast path, so that readers use the line-by-line parsers."""
    with pytest.MonkeyPatch.context() as mp:
        for module in (io_parse, io_obj, io_off, io_ply):
            for name in ("fast_floats", "fast_ints", "token_grid"):
                if hasattr(module, name):
                    mp.setattr(module, name, lambda *a, **k: None)
        yield


def outcome(reader, path):
    """('ok', V, F) or ('error', line, message) of one read."""
    try:
        V, F = reader(path)
    except MeshIOError as exc:
        return ("error", exc.line, str(exc))
    return ("ok", V, F)


def assert_same_outcome(a, b):
    assert a[0] == b[0], (a, b)
    if a[0] == "ok":
        assert same_bits(a[1], b[1])
        assert a[2].dtype == b[2].dtype == np.int64
        assert np.array_equal(a[2], b[2])
    else:
        assert a[1:] == b[1:]


def assert_valid_mesh(V, F):
    assert V.dtype == np.float64 and V.ndim == 2 and V.shape[1] == 3 and len(V) >= 1
    assert np.isfinite(V).all()
    assert F.dtype == np.int64 and F.ndim == 2
    if len(F):
        assert F.shape[1] >= 3
        assert F.min() >= -1 and F.max() < len(V)
        valid = F >= 0
        assert (valid.sum(axis=1) >= 3).all()
        assert not (valid[:, 1:] & ~valid[:, :-1]).any()      # padding only at the end
    else:
        assert F.shape == (0, 3)


# --------------------------------------------------------------------------
# round trips
# --------------------------------------------------------------------------

@pytest.mark.parametrize("ext", FORMATS)
def test_cube_round_trip(tmp_path, ext):
    path = tmp_path / f"cube{ext}"
    write_mesh(path, CUBE_V, CUBE_F)
    V, F = read_mesh(path)
    assert V.dtype == np.float64 and V.shape == (8, 3)
    assert F.dtype == np.int64 and F.shape == (6, 4)
    assert same_bits(V, CUBE_V)
    assert np.array_equal(F, CUBE_F)
    assert (F >= 0).all()                           # all quads: no padding
    assert READERS[ext](path)[1].tolist() == CUBE_F.tolist()


def test_cube_obj_exact_bytes(tmp_path):
    write_obj(tmp_path / "c.obj", CUBE_V, CUBE_F)
    assert (tmp_path / "c.obj").read_bytes() == CUBE_OBJ.encode("ascii")


def test_cube_off_and_ply_exact_bytes(tmp_path):
    write_off(tmp_path / "c.off", CUBE_V, CUBE_F[:2])
    assert (tmp_path / "c.off").read_text() == (
        "OFF\n8 2 0\n" + "".join(ln[2:] + "\n" for ln in CUBE_OBJ.splitlines()[1:9])
        + "4 0 3 2 1\n4 4 5 6 7\n")
    write_ply(tmp_path / "c.ply", CUBE_V[:3], [[0, 1, 2]])
    assert (tmp_path / "c.ply").read_text() == (
        "ply\nformat ascii 1.0\ncomment teemesh\nelement vertex 3\n"
        "property double x\nproperty double y\nproperty double z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0.0 0.0 0.0\n1.0 0.0 0.0\n1.0 1.0 0.0\n3 0 1 2\n")


@pytest.mark.parametrize("ext", FORMATS)
def test_special_floats_round_trip_bit_exact(tmp_path, ext):
    V = np.array(SPECIAL_FLOATS + SPECIAL_FLOATS[:1], dtype=np.float64).reshape(-1, 3)
    F = np.array([[0, 1, 2], [3, 4, 5]])
    write_mesh(tmp_path / f"s{ext}", V, F)
    text = (tmp_path / f"s{ext}").read_text()
    assert "-0.0" in text and "5e-324" in text and "1e+300" in text
    V2, F2 = read_mesh(tmp_path / f"s{ext}")
    assert same_bits(V2, V)
    assert np.signbit(V2.ravel()[1])                 # -0.0 kept its sign
    assert np.array_equal(F2, F)


@pytest.mark.parametrize("ext", FORMATS)
def test_mixed_degrees_padded(tmp_path, ext):
    F = np.array([[0, 1, 2, -1, -1], [0, 1, 2, 3, -1], [4, 5, 6, 7, 0], [1, 2, 3, -1, -1]])
    write_mesh(tmp_path / f"m{ext}", CUBE_V, F)
    V2, F2 = read_mesh(tmp_path / f"m{ext}")
    assert F2.shape == (4, 5)
    assert F2.tolist() == F.tolist()
    # a padding column that no face uses disappears: k is the largest degree read
    write_mesh(tmp_path / f"n{ext}", CUBE_V, np.c_[CUBE_F, np.full(6, -1)])
    assert read_mesh(tmp_path / f"n{ext}")[1].tolist() == CUBE_F.tolist()


@pytest.mark.parametrize("ext", FORMATS)
def test_no_faces(tmp_path, ext):
    write_mesh(tmp_path / f"p{ext}", CUBE_V, np.zeros((0, 4), dtype=np.int64))
    V, F = read_mesh(tmp_path / f"p{ext}")
    assert same_bits(V, CUBE_V)
    assert F.shape == (0, 3) and F.dtype == np.int64


finite_floats = st.one_of(st.floats(allow_nan=False, allow_infinity=False),
                          st.sampled_from(SPECIAL_FLOATS))


@st.composite
def meshes(draw):
    n = draw(st.integers(1, 10))
    V = np.array(draw(st.lists(finite_floats, min_size=3 * n, max_size=3 * n)),
                 dtype=np.float64).reshape(n, 3)
    degrees = draw(st.lists(st.integers(3, 6), max_size=6))
    F = np.full((len(degrees), max(degrees, default=3)), -1, dtype=np.int64)
    for r, d in enumerate(degrees):
        F[r, :d] = draw(st.lists(st.integers(0, n - 1), min_size=d, max_size=d))
    return V, F


@fixture_settings()
@given(mesh=meshes(), ext=st.sampled_from(FORMATS))
def test_random_round_trip_bit_exact(tmp_path, mesh, ext):
    V, F = mesh
    path = tmp_path / f"r{ext}"
    write_mesh(path, V, F, overwrite=True)
    first = path.read_bytes()
    V2, F2 = read_mesh(path)
    assert same_bits(V2, V)
    assert F2.dtype == np.int64
    assert F2.tolist() == F.tolist() if len(F) else F2.shape == (0, 3)
    write_mesh(path, V2, F2, overwrite=True)         # deterministic, stable bytes
    assert path.read_bytes() == first


# --------------------------------------------------------------------------
# writing: determinism, overwrite, atomicity, validation
# --------------------------------------------------------------------------

@pytest.mark.parametrize("ext", FORMATS)
def test_write_is_deterministic(tmp_path, ext):
    rng = np.random.default_rng(7)
    V = rng.standard_normal((50, 3)) * 10.0 ** rng.integers(-30, 30, (50, 1))
    F = rng.integers(0, 50, (40, 4))
    F[::3, 3] = -1
    write_mesh(tmp_path / f"a{ext}", V, F)
    write_mesh(tmp_path / f"b{ext}", V.copy(), F.astype(np.int32))
    assert (tmp_path / f"a{ext}").read_bytes() == (tmp_path / f"b{ext}").read_bytes()


@pytest.mark.parametrize("ext", FORMATS)
def test_overwrite_refused(tmp_path, ext):
    path = tmp_path / f"x{ext}"
    path.write_bytes(b"original")
    with pytest.raises(MeshIOError) as info:
        write_mesh(path, CUBE_V, CUBE_F)
    assert "exists" in info.value.message and "overwrite=True" in info.value.hint
    assert info.value.path == str(path) and info.value.line is None
    assert path.read_bytes() == b"original"
    assert os.listdir(tmp_path) == [path.name]       # no temporary left behind
    write_mesh(path, CUBE_V, CUBE_F, overwrite=True)
    assert np.array_equal(read_mesh(path)[1], CUBE_F)
    assert os.listdir(tmp_path) == [path.name]


def test_overwrite_keeps_mode_and_new_file_uses_umask(tmp_path):
    path = tmp_path / "m.obj"
    write_obj(path, CUBE_V, CUBE_F)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    os.chmod(path, 0o640)
    write_obj(path, CUBE_V, CUBE_F[:1], overwrite=True)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


def test_failed_replace_leaves_original_and_no_temp(tmp_path, monkeypatch):
    path = tmp_path / "a.off"
    write_off(path, CUBE_V, CUBE_F)
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(MeshIOError, match="Input/output error"):
        write_off(path, CUBE_V, CUBE_F[:2], overwrite=True)
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["a.off"]


def test_write_errors(tmp_path):
    with pytest.raises(MeshIOError, match="does not exist"):
        write_obj(tmp_path / "no" / "such.obj", CUBE_V, CUBE_F)
    (tmp_path / "d.obj").mkdir()
    with pytest.raises(MeshIOError, match="directory"):
        write_obj(tmp_path / "d.obj", CUBE_V, CUBE_F, overwrite=True)
    with pytest.raises(MeshIOError) as info:
        write_mesh(tmp_path / "a.stl", CUBE_V, CUBE_F)
    assert ".obj" in info.value.hint and ".ply" in info.value.hint


@pytest.mark.parametrize("V, F, message", [
    (CUBE_V[:, :2], CUBE_F, "shape"),
    (np.zeros((0, 3)), np.zeros((0, 3), int), "no vertices"),
    (np.where(np.eye(8, 3) == 1, np.nan, 0.0), CUBE_F, "not finite"),
    (np.where(np.eye(8, 3) == 1, np.inf, 0.0), CUBE_F, "not finite"),
    (CUBE_V, CUBE_F.astype(float), "integer"),
    (CUBE_V, CUBE_F + 8, "not a vertex index"),
    (CUBE_V, [[0, 1, -2]], "not a vertex index"),
    (CUBE_V, [[0, -1, 1, 2]], "padding"),
    (CUBE_V, [[0, 1, -1, -1]], "at least 3"),
    (CUBE_V, [0, 1, 2], "2-D"),
])
def test_write_rejects_bad_arrays(tmp_path, V, F, message):
    for ext in FORMATS:
        with pytest.raises(MeshIOError, match=message):
            write_mesh(tmp_path / f"bad{ext}", V, F)
    assert os.listdir(tmp_path) == []


def test_write_ply_degree_limit(tmp_path):
    V = np.c_[np.cos(np.arange(300)), np.sin(np.arange(300)), np.zeros(300)]
    F = np.arange(300)[None, :]
    with pytest.raises(MeshIOError, match="255"):
        write_ply(tmp_path / "big.ply", V, F)
    write_obj(tmp_path / "big.obj", V, F)            # OBJ and OFF have no limit
    assert read_obj(tmp_path / "big.obj")[1].tolist() == F.tolist()


def test_float32_input_written_exactly(tmp_path):
    V = (CUBE_V / 3).astype(np.float32)
    write_obj(tmp_path / "f.obj", V, CUBE_F)
    assert same_bits(read_obj(tmp_path / "f.obj")[0], V.astype(np.float64))


# --------------------------------------------------------------------------
# reading: accepted syntax
# --------------------------------------------------------------------------

def test_obj_syntax_variants(tmp_path):
    text = (
        "# comment\r\n"
        "mtllib a.mtl\r\n"
        "o thing\r\n"
        "v 0 0 0 1.0\r\n"                        # w ignored
        "v 1 0 0 0.5 0.5 0.5\r\n"                # colours ignored
        "v 1 1 0   \r\n"                         # trailing whitespace
        "vt 0 0\r\nvn 0 0 1\r\nvp 0.5\r\n"
        "\r\n"
        "v 0 1 0 # trailing comment\r\n"
        "g group\r\nusemtl m\r\ns off\r\n"
        "f 1/1/1 2/1/1 3/1/1 4/1/1\r\n"
        "f 1//1 2//1 3//1\r\n"
        "f 1/1 3/1 4/1\r\n"
        "f -4 -3 -1\r\n"                         # relative to the 4 vertices so far
        "l 1 2\r\n"
        "v 2 2 \\\r\n 2\r\n"                     # continuation
        "f 1 2 \\\r\n 5\r\n")
    V, F = read_obj(write_bytes(tmp_path / "v.obj", text))
    assert V.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 2, 2]]
    assert F.tolist() == [[0, 1, 2, 3], [0, 1, 2, -1], [0, 2, 3, -1], [0, 1, 3, -1],
                          [0, 1, 4, -1]]


def test_obj_forward_reference_and_bom(tmp_path):
    V, F = read_obj(write_bytes(tmp_path / "b.obj",
                                "\ufefff 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"))
    assert F.tolist() == [[0, 1, 2]] and V.shape == (3, 3)


def test_off_syntax_variants(tmp_path):
    text = ("# leading comment\n\nOFF 4 2 5 # counts on the header line\n"
            "0 0 0\n1 0 0   # comment\n\n1 1 0\n0 1 0\n"
            "3 0 1 2 255 0 0\n"                      # colour after the indices
            "4 0 1 2 3\n")
    V, F = read_off(write_bytes(tmp_path / "a.off", text))
    assert V.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    assert F.tolist() == [[0, 1, 2, -1], [0, 1, 2, 3]]
    V, F = read_off(write_bytes(tmp_path / "b.off",
                                "COFF\n3 1\n0 0 0 1 0 0 1\n1 0 0 1 0 0 1\n0 1 0 1 0 0 1\n"
                                "3 2 1 0\n"))
    assert V.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]] and F.tolist() == [[2, 1, 0]]


def test_ply_general_header(tmp_path):
    text = ("ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info x\r\n"
            "element vertex 4\r\nproperty uchar red\r\nproperty float z\r\n"
            "property list uchar float junk\r\nproperty int x\r\nproperty double y\r\n"
            "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
            "element face 2\r\nproperty uchar flags\r\n"
            "property list uint8 uint32 vertex_index\r\nproperty float quality\r\n"
            "end_header\r\n"
            "1 0.5 2 9 9 0 0\r\n2 0.5 0 1 1e1\r\n3 0.5 1 7 1 1\r\n4 0.5 0 0 1\r\n"
            "0 1\r\n"
            "0 3 0 1 2 0.5\r\n0 4 0 1 2 3 0.25\r\n")
    V, F = read_ply(write_bytes(tmp_path / "a.ply", text))
    assert V.tolist() == [[0, 0, 0.5], [1, 10, 0.5], [1, 1, 0.5], [0, 1, 0.5]]
    assert F.tolist() == [[0, 1, 2, -1], [0, 1, 2, 3]]


def test_ply_face_element_before_vertex(tmp_path):
    text = ("ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
            "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n")
    V, F = read_ply(write_bytes(tmp_path / "a.ply", text))
    assert F.tolist() == [[0, 1, 2]] and V.tolist()[1] == [1, 0, 0]
    path = write_bytes(tmp_path / "b.ply", text.replace("3 0 1 2", "3 0 1 3"))
    with pytest.raises(MeshIOError, match="out of range") as info:
        read_ply(path)
    assert info.value.line == 10


def test_read_mesh_dispatch(tmp_path):
    path = tmp_path / "UPPER.OBJ"
    path.write_text(CUBE_OBJ)
    assert np.array_equal(read_mesh(path)[1], CUBE_F)
    assert np.array_equal(read_mesh(str(path))[1], CUBE_F)
    (tmp_path / "cube.stl").write_text(CUBE_OBJ)
    with pytest.raises(MeshIOError) as info:
        read_mesh(tmp_path / "cube.stl")
    assert "'.stl'" in info.value.message
    assert all(ext in info.value.hint for ext in SUPPORTED_FORMATS)
    with pytest.raises(MeshIOError, match="no extension"):
        read_mesh(tmp_path / "noext")


# --------------------------------------------------------------------------
# reading: file-system errors
# --------------------------------------------------------------------------

def test_missing_file_and_directory(tmp_path):
    missing = tmp_path / "missing.obj"
    with pytest.raises(MeshIOError, match="no such file") as info:
        read_mesh(missing)
    assert info.value.path == str(missing) and info.value.line is None
    (tmp_path / "dir.off").mkdir()
    with pytest.raises(MeshIOError, match="directory") as info:
        read_mesh(tmp_path / "dir.off")
    assert info.value.line is None


def test_permission_denied(tmp_path, monkeypatch):
    path = tmp_path / "locked.ply"
    path.write_text("ply\n")

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(io_parse, "open", denied, raising=False)
    with pytest.raises(MeshIOError, match="permission denied") as info:
        read_ply(path)
    assert info.value.path == str(path) and info.value.line is None


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root ignores file permissions")
def test_permission_denied_real(tmp_path):
    path = tmp_path / "locked.obj"
    path.write_text(CUBE_OBJ)
    path.chmod(0)
    try:
        with pytest.raises(MeshIOError, match="permission denied"):
            read_obj(path)
    finally:
        path.chmod(0o644)


# --------------------------------------------------------------------------
# reading: malformed files, each with the line to blame
# --------------------------------------------------------------------------

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
OFF_TRI = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
PLY_HEAD = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n")
PLY_TRI = PLY_HEAD + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"

MALFORMED = [
    # OBJ
    ("obj-bad-float", ".obj", "v 0 0 0\nv 1 x 0\n", 2, "invalid coordinate 'x'"),
    ("obj-hex-float", ".obj", "v 0 0 0x1\n", 1, "invalid coordinate"),
    ("obj-underscore", ".obj", "v 0 0 1_0\n", 1, "invalid coordinate"),
    ("obj-few-coords", ".obj", "v 0 0 0\nv 1 0\n", 2, "3 coordinates"),
    ("obj-index-0", ".obj", TRI + "f 0 1 2\n", 4, "index 0"),
    ("obj-out-of-range", ".obj", TRI + "f 1 2 9\n", 4, "out of range"),
    ("obj-relative-range", ".obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", 3, "relative"),
    ("obj-unknown", ".obj", TRI + "\nfoo 1 2\nf 1 2 3\n", 5, "'foo'"),
    ("obj-keyword-indented", ".obj", TRI + "  cstype bezier\n", 4, "'cstype'"),
    ("obj-nan", ".obj", "v 0 0 0\nv 0 nan 0\n", 2, "non-finite"),
    ("obj-inf", ".obj", "v 0 -inf 0\n", 1, "non-finite"),
    ("obj-overflow", ".obj", "v 0 1e999 0\n", 1, "non-finite"),
    ("obj-two-vertices", ".obj", TRI + "f 1 2\n", 4, "at least 3"),
    ("obj-bad-corner", ".obj", TRI + "f 1/2/3/4 2 3\n", 4, "invalid face vertex"),
    ("obj-corner-slash", ".obj", TRI + "f 1/ 2 3\n", 4, "invalid face vertex"),
    ("obj-float-index", ".obj", TRI + "f 1 2.0 3\n", 4, "invalid face vertex"),
    ("obj-huge-index", ".obj", TRI + "f 1 2 " + "9" * 5000 + "\n", 4, "too large"),
    ("obj-crlf", ".obj", "v 0 0 0\r\nv 1 2\r\n", 2, "3 coordinates"),
    ("obj-continued", ".obj", "v 0 0 \\\n 0\nv 1\n", 3, "3 coordinates"),
    ("obj-earliest", ".obj", TRI + "f 1 2 3 9\nbogus\nv 1 1 x\n", 4, "out of range"),
    ("obj-earliest-2", ".obj", TRI + "f 1 2 3 4\nbogus\nv 1 1 x\n", 5, "'bogus'"),
    ("obj-comments-only", ".obj", "# nothing\n\n", None, "no vertices"),
    ("obj-non-utf8", ".obj", b"v 0 0 0\nv \xff 0 0\n", 2, "UTF-8"),
    ("obj-nul", ".obj", b"v 0 0 0\nv 1 1 1\x00\n", 2, "NUL"),
    ("obj-empty", ".obj", b"", None, "empty"),
    ("obj-blank", ".obj", b" \n\n\t\n", None, "empty"),
    # OFF
    ("off-no-header", ".off", "3 1 0\n0 0 0\n", 1, "'OFF'"),
    ("off-binary", ".off", "OFF BINARY\n3 1 0\n", 1, "binary OFF"),
    ("off-4d", ".off", "4OFF\n3 1 0\n", 1, "variant"),
    ("off-bad-counts", ".off", "OFF\n3 x 0\n", 2, "invalid count 'x'"),
    ("off-negative-count", ".off", "OFF\n-3 1 0\n", 2, "negative"),
    ("off-count-arity", ".off", "OFF\n3 1 0 7\n", 2, "counts"),
    ("off-no-counts", ".off", "OFF\n# only a comment\n", 1, "counts"),
    ("off-truncated", ".off", "OFF\n# c\n3 1 0\n0 0 0\n1 0 0\n", 3, "truncated"),
    ("off-truncated-faces", ".off", OFF_TRI.replace("3 1 0", "3 2 0"), 2, "truncated"),
    ("off-too-many-lines", ".off", OFF_TRI + "3 2 1 0\n", 7, "unexpected data"),
    ("off-bad-float", ".off", OFF_TRI.replace("1 0 0", "1 0 0.0.1"), 4, "invalid coordinate"),
    ("off-nan", ".off", OFF_TRI.replace("0 1 0", "0 NaN 0"), 5, "non-finite"),
    ("off-few-coords", ".off", OFF_TRI.replace("1 0 0", "1 0"), 4, "3 coordinates"),
    ("off-two-vertices", ".off", OFF_TRI.replace("3 0 1 2", "2 0 1"), 6, "at least 3"),
    ("off-short-face", ".off", OFF_TRI.replace("3 0 1 2", "4 0 1 2"), 6, "declares 4"),
    ("off-out-of-range", ".off", OFF_TRI.replace("3 0 1 2", "3 0 1 3"), 6, "out of range"),
    ("off-negative-index", ".off", OFF_TRI.replace("3 0 1 2", "3 0 -1 2"), 6,
     "out of range"),
    ("off-no-vertices", ".off", "OFF\n0 0 0\n", 2, "no vertices"),
    ("off-non-utf8", ".off", b"OFF\n1 0 0\n\xc3\x28 0 0\n", 3, "UTF-8"),
    ("off-empty", ".off", b"\n", None, "empty"),
    # PLY
    ("ply-binary", ".ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
     b"property float x\nproperty float y\nproperty float z\nend_header\n"
     b"\x00\x00\x80\x3f\xff\xfe\x00\x00\x00\x00\x00\x00", 2, "binary PLY is not supported"),
    ("ply-not-ply", ".ply", "PLY\nformat ascii 1.0\n", 1, "first line must be 'ply'"),
    ("ply-bad-format", ".ply", "ply\nformat text 1.0\n", 2, "unknown PLY format"),
    ("ply-missing-x", ".ply", PLY_TRI.replace("property float x\n", "property float w\n"), 3,
     "no 'x' property"),
    ("ply-list-mismatch", ".ply", PLY_TRI.replace("3 0 1 2", "3 0 1"), 13,
     "declares 3 items"),
    ("ply-extra-values", ".ply", PLY_TRI.replace("3 0 1 2", "3 0 1 2 7"), 13,
     "unexpected extra"),
    ("ply-too-few-values", ".ply", PLY_TRI.replace("1 0 0\n", "1 0\n"), 11,
     "missing value for property 'z'"),
    ("ply-bad-float", ".ply", PLY_TRI.replace("1 0 0\n", "1 zero 0\n"), 11,
     "invalid coordinate"),
    ("ply-nan", ".ply", PLY_TRI.replace("0 1 0\n", "0 1 nan\n"), 12, "non-finite"),
    ("ply-out-of-range", ".ply", PLY_TRI.replace("3 0 1 2", "3 0 1 3"), 13, "out of range"),
    ("ply-two-vertices", ".ply", PLY_TRI.replace("3 0 1 2", "2 0 1"), 13, "at least 3"),
    ("ply-truncated", ".ply", PLY_HEAD + "0 0 0\n1 0 0\n", 3, "truncated"),
    ("ply-truncated-faces", ".ply", PLY_HEAD + "0 0 0\n1 0 0\n0 1 0\n", 7, "truncated"),
    ("ply-trailing-data", ".ply", PLY_TRI + "\n1 2 3\n", 15, "unexpected data"),
    ("ply-no-end-header", ".ply", PLY_HEAD.replace("end_header\n", ""), 8, "end_header"),
    ("ply-unknown-type", ".ply", PLY_TRI.replace("float y", "floaty y"), 5,
     "unknown PLY type"),
    ("ply-unknown-keyword", ".ply", PLY_TRI.replace("element face", "elemnt face"), 7,
     "unknown PLY header keyword"),
    ("ply-no-face-list", ".ply", PLY_TRI.replace("vertex_indices", "corners"), 7,
     "no 'vertex_indices'"),
    ("ply-face-scalar", ".ply", PLY_TRI.replace("list uchar int vertex_indices",
                                                "int vertex_indices"), 8, "must be a list"),
    ("ply-float-indices", ".ply", PLY_TRI.replace("uchar int", "uchar float"), 8, "integer"),
    ("ply-no-vertex", ".ply", "ply\nformat ascii 1.0\nend_header\n", 3, "no 'vertex'"),
    ("ply-zero-vertices", ".ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
     "property float y\nproperty float z\nend_header\n", 3, "no vertices"),
    ("ply-property-first", ".ply", "ply\nformat ascii 1.0\nproperty float x\n", 3,
     "before any 'element'"),
    ("ply-bad-count", ".ply", PLY_TRI.replace("vertex 3", "vertex three"), 3,
     "invalid element count"),
    ("ply-header-non-utf8", ".ply", b"ply\ncomment \xff\xfe\n", 2, "UTF-8"),
    ("ply-body-non-utf8", ".ply", PLY_HEAD.encode() + b"0 0 0\n\xe9 0 0\n", 11, "UTF-8"),
    ("ply-empty", ".ply", b"", None, "empty"),
]


@pytest.mark.parametrize("name, ext, content, line, message", MALFORMED,
                         ids=[case[0] for case in MALFORMED])
def test_malformed(tmp_path, name, ext, content, line, message):
    path = write_bytes(tmp_path / f"{name}{ext}", content)
    for reader in (READERS[ext], read_mesh):
        with pytest.raises(MeshIOError) as info:
            reader(path)
        exc = info.value
        assert exc.line == line, str(exc)
        assert message in exc.message, str(exc)
        assert exc.path == path
        where = path if line is None else f"{path}:{line}:"
        assert where in str(exc) and str(exc).startswith("error[TM-IO]")
    with strict_only():                         # the strict parser says the same
        assert outcome(READERS[ext], path)[1:] == (exc.line, str(exc))


def test_binary_ply_has_hint(tmp_path):
    path = write_bytes(tmp_path / "b.ply", MALFORMED[[c[0] for c in MALFORMED]
                                                     .index("ply-binary")][2])
    with pytest.raises(MeshIOError) as info:
        read_ply(path)
    assert "ascii" in info.value.hint.lower()


def test_non_finite_has_hint(tmp_path):
    with pytest.raises(MeshIOError) as info:
        read_obj(write_bytes(tmp_path / "n.obj", "v 0 0 nan\n"))
    assert "finite" in info.value.hint


# --------------------------------------------------------------------------
# fuzzing: only MeshIOError, and fast paths agree with the strict parsers
# --------------------------------------------------------------------------

def check_fuzz_outcome(result, data: bytes):
    if result[0] == "ok":
        assert_valid_mesh(result[1], result[2])
    else:
        line, message = result[1], result[2]
        assert message.startswith("error[TM-IO]") and len(message) > 20
        n_lines = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n").count(b"\n") + 1
        assert line is None or 1 <= line <= n_lines


@fixture_settings(150)
@given(data=st.binary(max_size=300), ext=st.sampled_from(FORMATS))
def test_fuzz_random_bytes(tmp_path, data, ext):
    path = write_bytes(tmp_path / f"fuzz{ext}", data)
    check_fuzz_outcome(outcome(READERS[ext], path), data)


VOCAB = ["v", "f", "vn", "vt", "o", "OFF", "ply", "format ascii 1.0", "end_header",
         "element vertex 3", "element face 1", "property float x", "property float y",
         "property float z", "property list uchar int vertex_indices", "0", "1", "2", "3",
         "-1", "4", "1.5", "-0.0", "1e300", "nan", "inf", "1/2", "1//2", "1/2/3", "/", "#",
         "\\", "\n", "\r\n", "\n", " ", " ", "\t", "\x00", "\xff", "é", "x",
         "\nvn 0 0 1\n", "\n# note\n", "\nv 1 2 3\n", "\nv 1 2 3 0.5\n", "\nf 1 2 3\n",
         "\nf -1 -2 -3\n", "\n3 0 1 2\n", "\n0.5 1 2\n", "\n4 0 0 0 0\n"]


@fixture_settings(150)
@given(parts=st.lists(st.sampled_from(VOCAB), max_size=40), ext=st.sampled_from(FORMATS))
def test_fuzz_token_soup(tmp_path, parts, ext):
    data = " ".join(parts).encode("utf-8")
    path = write_bytes(tmp_path / f"soup{ext}", data)
    result = outcome(READERS[ext], path)
    check_fuzz_outcome(result, data)
    with strict_only():
        assert_same_outcome(outcome(READERS[ext], path), result)


@fixture_settings(200)
@given(mesh=meshes(), ext=st.sampled_from(FORMATS), data=st.data())
def test_fuzz_mutated_files(tmp_path, mesh, ext, data):
    """Damage a valid file; fast and strict parsing must agree exactly."""
    path = tmp_path / f"mut{ext}"
    write_mesh(path, *mesh, overwrite=True)
    text = path.read_bytes()
    for _ in range(data.draw(st.integers(1, 3))):
        at = data.draw(st.integers(0, len(text)))
        cut = data.draw(st.integers(0, 4))
        new = data.draw(st.sampled_from(VOCAB)).encode("utf-8")
        text = text[:at] + new + text[at + cut:]
    write_bytes(path, text)
    result = outcome(READERS[ext], str(path))
    check_fuzz_outcome(result, text)
    with strict_only():
        assert_same_outcome(outcome(READERS[ext], str(path)), result)


@pytest.mark.parametrize("ext", FORMATS)
def test_fast_path_matches_strict_on_larger_mesh(tmp_path, ext):
    rng = np.random.default_rng(3)
    V = rng.standard_normal((500, 3)) * 10.0 ** rng.integers(-300, 300, (500, 3))
    F = rng.integers(0, 500, (400, 5))
    F[rng.random(400) < 0.5, 4] = -1
    F[rng.random(400) < 0.3, 3:] = -1
    path = tmp_path / f"big{ext}"
    write_mesh(path, V, F)
    fast = outcome(READERS[ext], path)
    assert fast[0] == "ok" and same_bits(fast[1], V) and np.array_equal(fast[2], F)
    with strict_only():
        assert_same_outcome(outcome(READERS[ext], path), fast)


def test_common_files_take_the_fast_path(tmp_path, monkeypatch):
    """Writer output and typical exporter output never need the slow parsers."""
    def forbidden(*args, **kwargs):
        raise AssertionError("strict parser used")

    F = np.array([[0, 1, 2, -1], [0, 1, 2, 3], [4, 5, 6, 7]])
    for ext in FORMATS:
        write_mesh(tmp_path / f"w{ext}", CUBE_V, F)
    exported = ("# Blender\r\nmtllib a.mtl\r\no Cube\r\n"
                + "".join(f"v {x:.6f} {y:.6f} {z:.6f}\r\n" for x, y, z in CUBE_V)
                + "vt 0 0\r\nvn 0 0 1\r\ns off\r\nusemtl m\r\n"
                + "".join("f " + " ".join(f"{i + 1}/1/1" for i in row) + "\r\n"
                          for row in CUBE_F))
    write_bytes(tmp_path / "e.obj", exported)
    monkeypatch.setattr(io_obj, "_obj_slow", forbidden)
    monkeypatch.setattr(io_off, "_off_slow", forbidden)
    monkeypatch.setattr(io_ply, "_ply_row", forbidden)
    for ext in FORMATS:
        V2, F2 = read_mesh(tmp_path / f"w{ext}")
        assert same_bits(V2, CUBE_V) and F2.tolist() == F.tolist()
    V2, F2 = read_obj(tmp_path / "e.obj")
    assert same_bits(V2, CUBE_V) and F2.tolist() == CUBE_F.tolist()

"""The NumPy rasteriser, PNG writer, grids and ``teemesh render``: pixel-level truths."""

import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from teemesh import render
from teemesh.cli import main
from teemesh.mesh import QuadMesh, cube, face_loops, grow
from teemesh.render import (BASE_COLOR, construction_strip, disjoint_loops, grid, loop_colors, png_bytes,
                            render_mesh, text_image, write_png)

EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"


def read_png(data: bytes) -> np.ndarray:
    """A minimal PNG decoder (8-bit RGB or grey, non-interlaced, all five filters)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    W, H, depth, ctype, _, _, interlace = header
    assert depth == 8 and ctype in (0, 2) and interlace == 0
    bpp = 3 if ctype == 2 else 1
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(H, W * bpp + 1)
    out = np.zeros((H, W * bpp), dtype=np.int32)
    for y in range(H):
        kind, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        prev = out[y - 1] if y else np.zeros(W * bpp, dtype=np.int32)
        row = np.zeros(W * bpp, dtype=np.int32)
        for x in range(W * bpp):
            a = row[x - bpp] if x >= bpp else 0
            b, c = prev[x], (prev[x - bpp] if x >= bpp else 0)
            if kind == 0:
                pred = 0
            elif kind == 1:
                pred = a
            elif kind == 2:
                pred = b
            elif kind == 3:
                pred = (a + b) // 2
            else:
                p = a + b - c
                pred = a if abs(p - a) <= min(abs(p - b), abs(p - c)) else (b if abs(p - b) <= abs(p - c) else c)
            row[x] = (line[x] + pred) % 256
        out[y] = row
    return out.astype(np.uint8).reshape(H, W, bpp) if bpp == 3 else out.astype(np.uint8).reshape(H, W)


def unit_cube() -> QuadMesh:
    return cube()


def expected_square(n: int) -> np.ndarray:
    """Pixels covered by the unit cube seen head-on in an ``n x n`` image: the framed square
    spans ``[m, n - m]`` (``m`` the documented margin) and a pixel is in when its centre is."""
    lo, hi = render._MARGIN * n, n - render._MARGIN * n
    centres = np.arange(n) + 0.5
    inside = (centres >= lo) & (centres <= hi)
    return inside[:, None] & inside[None, :]


@pytest.mark.parametrize("perspective", [False, True])
def test_cube_head_on_covers_the_expected_square(perspective):
    c = unit_cube()
    img = render_mesh(c.V, c.F, size=(100, 100), view=(0, 0), perspective=perspective, supersample=1)
    assert img.shape == (100, 100, 3) and img.dtype == np.uint8
    covered = (img != 255).any(axis=2)
    assert np.array_equal(covered, expected_square(100))
    assert (img[~covered] == 255).all()                 # background stays pure white


def test_cube_head_on_shows_the_front_face_colour():
    c = unit_cube()
    colors = np.zeros((6, 3))
    colors[:, 1] = 1.0                                  # every face green ...
    colors[2] = (1.0, 0.0, 0.0)                         # ... but the front (y = 0) one red
    img = render_mesh(c.V, c.F, size=(64, 64), view=(0, 0), face_colors=colors, edges=False, supersample=1)
    centre = img[32, 32]
    assert centre[0] > 0 and centre[1] == 0 and centre[2] == 0
    behind = render_mesh(c.V, c.F, size=(64, 64), view=(180, 0), face_colors=colors, edges=False, supersample=1)
    assert behind[32, 32, 0] == 0 and behind[32, 32, 1] > 0


@pytest.mark.parametrize("perspective", [False, True])
@pytest.mark.parametrize("az", [0, 180])
def test_z_buffer_keeps_the_nearer_of_two_cubes(perspective, az):
    a, b = cube(), cube()
    V = np.concatenate([a.V, b.V + [0, 3, 0]])          # b behind a, seen from -y
    F = np.concatenate([a.F, b.F + 8])
    colors = np.repeat([[1.0, 0, 0], [0, 0, 1.0]], 6, axis=0)
    img = render_mesh(V, F, size=(80, 80), view=(az, 0), face_colors=colors, edges=False,
                      perspective=perspective, supersample=1)
    centre = img[40, 40]
    if az == 0:
        assert centre[0] > 0 and centre[2] == 0
    else:
        assert centre[2] > 0 and centre[0] == 0


def test_edges_are_dark_lines_on_the_faces():
    c = unit_cube()
    img = render_mesh(c.V, c.F, size=(100, 100), view=(0, 0), perspective=False, supersample=1)
    plain = render_mesh(c.V, c.F, size=(100, 100), view=(0, 0), perspective=False, supersample=1, edges=False)
    row = img[50].astype(int).sum(axis=1)
    first = int(np.flatnonzero((img[50] != 255).any(axis=1))[0])
    assert row[first] < row[50] - 150                    # the outline is much darker than the face
    assert np.array_equal(img[50, 50], plain[50, 50])    # the face's middle is untouched


def test_supersampling_keeps_the_background_white_and_softens_the_outline():
    c = unit_cube()
    img = render_mesh(c.V, c.F, size=(101, 101), view=(20, 15), supersample=3)
    covered = (img != 255).any(axis=2)
    plain = render_mesh(c.V, c.F, size=(101, 101), view=(20, 15), supersample=1)
    assert (img[0] == 255).all() and (img[:, 0] == 255).all()
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > len(np.unique(plain.reshape(-1, 3), axis=0))
    assert abs(int(covered.sum()) - int((plain != 255).any(axis=2).sum())) < 0.1 * covered.sum()


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 12), seed=st.integers(0, 10_000), az=st.floats(-180, 180), el=st.floats(-89, 89))
def test_random_meshes_fill_the_frame_and_leave_the_margin_white(n, seed, az, el):
    mesh = grow(n, seed).mesh
    W, H = 64, 48
    img = render_mesh(mesh.V, mesh.F, size=(W, H), view=(az, el), supersample=1)
    covered = (img != 255).any(axis=2)
    rows, cols = np.flatnonzero(covered.any(axis=1)), np.flatnonzero(covered.any(axis=0))
    m = render._MARGIN
    # framed on the vertices' projection: the picture touches the margin on one axis, never crosses it
    assert rows.min() >= int(m * H) - 1 and rows.max() <= H - int(m * H)
    assert cols.min() >= int(m * W) - 1 and cols.max() <= W - int(m * W)
    assert (cols.max() - cols.min() + 1 >= (1 - 2 * m) * W - 3) or (rows.max() - rows.min() + 1 >= (1 - 2 * m) * H - 3)


def test_rendering_is_deterministic_and_png_decodes(tmp_path):
    mesh = grow(8, 3).mesh
    a = png_bytes(render_mesh(mesh.V, mesh.F, size=(60, 40)))
    b = png_bytes(render_mesh(mesh.V, mesh.F, size=(60, 40)))
    assert a == b
    img = render_mesh(mesh.V, mesh.F, size=(60, 40))
    path = tmp_path / "m.png"
    write_png(path, img)
    assert path.read_bytes() == a
    assert np.array_equal(read_png(a), img)
    mpl_image = pytest.importorskip("matplotlib.image")
    assert np.array_equal(np.rint(mpl_image.imread(path)[..., :3] * 255).astype(np.uint8), img)


def test_png_of_random_pixels_round_trips():
    rng = np.random.default_rng(0)
    for shape in [(1, 1, 3), (7, 5, 3), (4, 9)]:
        img = rng.integers(0, 256, shape, dtype=np.uint8)
        assert np.array_equal(read_png(png_bytes(img)), img)
    with pytest.raises(ValueError):
        png_bytes(np.zeros((4, 4, 3)))                   # float, not uint8


def test_write_png_can_refuse_an_existing_file(tmp_path):
    from teemesh.errors import OutputFileError

    path = tmp_path / "x.png"
    path.write_bytes(b"mine")
    with pytest.raises(OutputFileError):
        write_png(path, np.zeros((2, 2, 3), dtype=np.uint8), overwrite=False)
    assert path.read_bytes() == b"mine"


def test_polygons_and_triangles_render():
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1], [0.5, 0, 1.5]], dtype=float)
    F = np.array([[0, 1, 2, 3], [3, 2, 4, -1]])
    img = render_mesh(V, F, size=(50, 50), view=(0, 0), supersample=1, perspective=False)
    covered = (img != 255).any(axis=2)
    assert covered[10, 25] and not covered[10, 5]        # the triangle's apex, not beside it
    with pytest.raises(ValueError):
        render_mesh(V, np.array([[0, 1, 9, 3]]))


def test_grid_layout_and_labels():
    a = np.zeros((10, 20, 3), dtype=np.uint8)
    b = np.zeros((6, 4, 3), dtype=np.uint8)
    g = grid([a, b, a], 2, gap=2)
    assert g.shape == (2 + 2 * (10 + 2), 2 + (20 + 2) + (4 + 2), 3)   # columns as wide as their widest
    assert (g[2:12, 2:22] == 0).all() and (g[0] == 255).all()
    assert (g[4:10, 24:28] == 0).all() and (g[2:4, 24:28] == 255).all()       # b centred in its cell
    labelled = grid([a, b, a], 2, ["one", "two", "three"], gap=2)
    assert labelled.shape[0] == g.shape[0] + 2 * (render._FONT_H + 4)
    assert (text_image("A") != 255).any() and (text_image(" ") == 255).all()
    assert text_image("ab", scale=2).shape == (2 * render._FONT_H, 4 * render._FONT_W, 3)
    with pytest.raises(ValueError):
        grid([a], 1, ["x", "y"])


@settings(max_examples=10, deadline=None)
@given(n=st.integers(1, 15), seed=st.integers(0, 10_000))
def test_disjoint_loops_are_disjoint_and_maximal(n, seed):
    mesh = grow(n, seed).mesh
    loops = face_loops(mesh)
    kept = disjoint_loops(loops)
    counts = np.bincount(np.concatenate(kept), minlength=mesh.n_faces)
    assert counts.max() == 1
    covered = counts > 0
    for k in range(len(loops.lengths)):                  # every other loop meets a kept one
        assert covered[loops.loop(k).faces].any()
    colors = loop_colors(loops, mesh.n_faces)
    for faces in kept:
        assert (colors[faces] == colors[faces[0]]).all()
    assert not np.allclose(colors[covered], BASE_COLOR)


def test_construction_strip_has_one_frame_per_mesh():
    meshes = [(cube().V, cube().F), (grow(2, 1).mesh.V, grow(2, 1).mesh.F)]
    strip = construction_strip(meshes, new_faces=[None, [6, 7]], labels=["a", "b"], size=(40, 30), ncols=8)
    assert strip.shape == (8 + 30 + render._FONT_H + 4 + 8, 8 + 2 * (40 + 8), 3)


# --------------------------------------------------------------------------- teemesh render

def test_cli_renders_a_mesh_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "c.png"
    assert main(["render", str(EXAMPLES / "creature.obj"), "-o", str(out), "--size", "90,60"]) == 0
    img = read_png(out.read_bytes())
    assert img.shape == (60, 90, 3) and (img != 255).any()
    before = out.read_bytes()
    assert main(["render", str(EXAMPLES / "creature.obj"), "-o", str(out), "--loops"]) == 2
    assert "--force" in capsys.readouterr().err and out.read_bytes() == before
    assert main(["render", str(EXAMPLES / "creature.obj"), "-o", str(out), "--loops", "--force",
                 "--size", "90,60", "--view", "10,20"]) == 0
    assert out.read_bytes() != before


def test_cli_construction_strip(tmp_path):
    out = tmp_path / "s.png"
    args = ["render", str(EXAMPLES / "arm.tee"), "--steps", "--codebook", str(EXAMPLES / "boxes.codebook.json"),
            "-o", str(out), "--size", "50,40"]
    assert main(args) == 0
    img = read_png(out.read_bytes())
    assert img.shape == (8 + 40 + render._FONT_H + 4 + 8, 8 + 5 * (50 + 8), 3)   # seed + 4 extrusions
    assert main(args[:-2] + ["--size", "50,40", "--frames", "2", "--force"]) == 0
    assert read_png(out.read_bytes()).shape[1] == 8 + 2 * (50 + 8)


@pytest.mark.parametrize("extra, status", [
    (["--view", "1"], 2), (["--size", "0,5"], 2), (["--steps"], 2), (["--codebook", "x.json"], 2)])
def test_cli_bad_usage_exits_2(tmp_path, capsys, extra, status):
    out = tmp_path / "x.png"
    assert main(["render", str(EXAMPLES / "creature.obj"), "-o", str(out), *extra]) == status
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err and not out.exists()


def test_cli_input_problems(tmp_path, capsys):
    out = str(tmp_path / "x.png")
    assert main(["render", str(tmp_path / "missing.obj"), "-o", out]) == 2
    assert main(["render", str(EXAMPLES / "arm.tee"), "--steps", "-o", out]) == 2          # no codebook
    bad = tmp_path / "bad.tee"
    bad.write_text("%TEE 1.1\n%codebook sha256:" + "0" * 64 + " 3\n%seed pillow\nE7\n")
    assert main(["render", str(bad), "--steps", "--codebook", str(EXAMPLES / "boxes.codebook.json"), "-o", out]) == 1
    tri = tmp_path / "tri.obj"
    tri.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n")
    assert main(["render", str(tri), "-o", out, "--loops"]) == 1
    assert main(["render", str(tri), "-o", out]) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_cli_strip_of_a_seed_mesh_program(tmp_path, capsys):
    tee = tmp_path / "creature.tee"
    assert main(["decompose", str(EXAMPLES / "creature.obj"), "-o", str(tee)]) == 0
    out = tmp_path / "strip.png"
    args = ["render", str(tee), "--steps", "--codebook", str(tmp_path / "creature.npz"), "-o", str(out),
            "--size", "40,40", "--frames", "3"]
    assert main(args) == 2 and "--seed" in capsys.readouterr().err                  # %seed mesh needs its mesh
    assert main(args + ["--seed", str(tmp_path / "creature.seed.obj")]) == 0
    assert read_png(out.read_bytes()).shape[1] == 8 + 3 * (40 + 8)

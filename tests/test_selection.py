"""Face selection by a closed (u, v) loop: the point-in-loop test, loop validation and the normative rule."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.errors import NotDiskError, SelectionError
from teemesh.geometry.generic import ids_to_points, quantize_loop
from teemesh.geometry.harmonic import parametrize_patch
from teemesh.geometry.polygon import check_loop
from teemesh.geometry.selection import face_centres_uv, points_in_loop, select_faces, selection_boundary_uv
from teemesh.mesh import QuadMesh, patch_boundary
from teemesh.mesh.shapes import grid_patch_faces, random_disk_patch

SQ = 0.99 / np.sqrt(2)          # half-side of the square grid image: its corners lie inside the disk


# -- test patches ----------------------------------------------------------------------

def square_patch(k):
    """k x k grid on [-SQ, SQ]^2 (inside the unit disk). Returns uv (n, 2), F (m, 4)."""
    V, F = grid_patch_faces(k)
    return (V[:, :2] * 2 - 1) * SQ, F


def square_to_uv(xy, k):
    """Grid coordinates (0..k on each axis) to the (u, v) of :func:`square_patch`."""
    return (np.asarray(xy, dtype=np.float64) / k * 2 - 1) * SQ


def disk_patch(k):
    """k x k grid mapped onto the unit disk (elliptical square-to-disk map; boundary on the circle)."""
    V, F = grid_patch_faces(k)
    x, y = V[:, 0] * 2 - 1, V[:, 1] * 2 - 1
    return np.stack([x * np.sqrt(1 - y * y / 2), y * np.sqrt(1 - x * x / 2)], axis=1), F


def perturbed_patch(k, seed):
    """Square grid with interior vertices moved by up to 0.3 cell; still injective."""
    uv, F = square_patch(k)
    rng = np.random.default_rng(seed)
    h = 2 * SQ / k
    interior = (np.abs(uv) < SQ - 1e-9).all(axis=1)
    uv = uv.copy()
    uv[interior] += rng.uniform(-0.3 * h, 0.3 * h, size=(int(interior.sum()), 2))
    assert_injective(uv, F)
    return uv, F


def assert_injective(uv, F):
    """Every centre-fan triangle (corner, next corner, mean centre) is counter-clockwise."""
    c = face_centres_uv(uv, F)
    a, b = uv[F], uv[F[:, [1, 2, 3, 0]]]
    cross = ((b[..., 0] - a[..., 0]) * (c[:, None, 1] - a[..., 1])
             - (b[..., 1] - a[..., 1]) * (c[:, None, 0] - a[..., 0]))
    assert (cross > 0).all()


def patch_mesh(uv, F):
    return QuadMesh(np.c_[uv, np.zeros(len(uv))], F, closed=False)


PATCHES = {
    "square": square_patch,
    "disk": disk_patch,
    "perturbed": lambda k: perturbed_patch(k, seed=k),
}


def area(P):
    P = np.asarray(P, dtype=np.float64)
    Q = np.roll(P, -1, axis=0)
    return 0.5 * float(np.sum(P[:, 0] * Q[:, 1] - Q[:, 0] * P[:, 1]))


def naive_inside(p, loop):
    """Transcription of the normative text, one point, plain Python floats."""
    x, y = float(p[0]), float(p[1])
    count = 0
    L = len(loop)
    for i in range(L):
        a, b = loop[i], loop[(i + 1) % L]
        if (a[1] <= y) != (b[1] <= y):
            lo, hi = (a, b) if a[1] <= b[1] else (b, a)
            if (hi[0] - lo[0]) * (y - lo[1]) - (x - lo[0]) * (hi[1] - lo[1]) > 0:
                count += 1
    return count % 2 == 1


# -- the normative point-in-loop rule -----------------------------------------------------

UNIT_SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)


def test_points_in_loop_half_open_square():
    pts = np.array([[.5, .5], [2, .5], [-1, .5], [.5, -1], [.5, 2],      # inside, 4x outside
                    [0, .5], [.5, 0], [0, 0],                               # left, bottom side, corner (0,0): in
                    [1, .5], [.5, 1], [1, 0], [1, 1], [0, 1]])             # right, top side, other corners: out
    want = [True, False, False, False, False, True, True, True, False, False, False, False, False]
    assert points_in_loop(pts, UNIT_SQUARE).tolist() == want
    assert points_in_loop(pts, UNIT_SQUARE[::-1]).tolist() == want       # orientation does not matter
    assert [naive_inside(p, UNIT_SQUARE) for p in pts] == want


def test_points_in_loop_concave_and_vertex_height():
    # an L shape; the point (0.5, 1) is at the height of the reflex vertex (1, 1)
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=np.float64)
    pts = np.array([[.5, .5], [1.5, .5], [.5, 1.5], [1.5, 1.5], [.5, 1.0], [1.5, 1.0], [-1, 1.0], [3, 1]])
    assert points_in_loop(pts, ell).tolist() == [True, True, True, False, True, False, False, False]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 30))
def test_points_in_loop_matches_transcription(seed, L):
    rng = np.random.default_rng(seed)
    loop = np.round(rng.uniform(-1, 1, (L, 2)), 1)          # coarse values: many exact ties with the points
    pts = np.round(rng.uniform(-1.2, 1.2, (200, 2)), 1)
    got = points_in_loop(pts, loop)
    assert got.tolist() == [naive_inside(p, loop) for p in pts]
    kept = np.argsort(pts[:, 1], kind="stable")                  # the caller's kept order: the same answer
    assert np.array_equal(points_in_loop(pts, loop, kept), got)


def test_points_in_loop_many_points():
    # each edge tests only the points in its band of v (sorted once): the same answer as all pairs
    rng = np.random.default_rng(5)
    ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    loop = np.c_[np.cos(ang), np.sin(ang)]
    pts = rng.uniform(-1.5, 1.5, (1000, 2))
    whole = points_in_loop(pts, loop)
    assert whole.tolist() == [naive_inside(p, loop) for p in pts]
    r2 = (pts ** 2).sum(axis=1)
    clear = (r2 < 0.98) | (r2 > 1.0)                  # the 40-gon lies between radii 0.9969 and 1
    assert np.array_equal(whole[clear], r2[clear] < 0.98)


# -- loop validation ------------------------------------------------------------------------

@pytest.mark.parametrize("loop, where", [
    (np.zeros((4, 3)), {}),                                                  # not (L, 2)
    (np.array([[0, 0], [1, 0], [np.nan, 1]]), {"point": 2}),
    (np.array([[0, 0], [1, 0], [0, 0]]), {"points": 2}),                     # 2 points once closed
    (np.array([[0, 0], [1, 0], [1, 1], [1, 0], [0, 1]]), {"points": [1, 3]}),   # a repeated point
    (np.array([[0, 0], [2, 0], [1, 0], [1, 1]]), {"edges": [0, 1]}),         # a back-tracking spike
    (np.array([[0, 0], [1, 0], [2, 0]]), {"edges": [0, 2]}),                 # collinear triangle: folds at 0
    (np.array([[0, 0], [1, 1], [1, 0], [0, 1]]), {"edges": [0, 2]}),         # a figure 8
    (np.array([[0, 0], [2, 0], [2, 2], [1, 0.0], [0, 2]]), {"edges": [0, 2]}),   # touches edge 0 at (1, 0)
])
def test_check_loop_rejects(loop, where):
    with pytest.raises(SelectionError) as err:
        check_loop(loop)
    assert err.value.reason == "bad_loop" and err.value.code == "TM-SELECT"
    assert err.value.where == where


def test_check_loop_accepts_simple_and_closing_repeat():
    assert check_loop(UNIT_SQUARE).shape == (4, 2)
    closed = np.vstack([UNIT_SQUARE, UNIT_SQUARE[:1]])                         # repeated start point
    assert np.array_equal(check_loop(closed), UNIT_SQUARE)
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=np.float64)
    assert np.array_equal(check_loop(ell[::-1]), ell[::-1])
    # collinear neighbours that go on (no fold) are fine
    assert check_loop(np.array([[0, 0], [1, 0], [2, 0], [2, 1]])).shape == (4, 2)


# -- rule 1: hand truths --------------------------------------------------------------------

def grid_loop(xy, k=3):
    return square_to_uv(xy, k)


def test_select_centre_face_and_bottom_row():
    uv, F = square_patch(3)
    assert select_faces(uv, F, grid_loop([[1.2, 1.2], [1.8, 1.2], [1.8, 1.8], [1.2, 1.8]])).tolist() == [4]
    assert select_faces(uv, F, grid_loop([[0.1, 0.1], [2.9, 0.1], [2.9, 0.9], [0.1, 0.9]])).tolist() == [0, 1, 2]
    whole = select_faces(uv, F, np.c_[np.cos(np.arange(16) / 16 * 2 * np.pi), np.sin(np.arange(16) / 16 * 2 * np.pi)])
    assert whole.tolist() == list(range(9)) and whole.dtype == np.int64


def test_select_uses_given_centres():
    uv, F = square_patch(3)
    loop = grid_loop([[1.2, 1.2], [1.8, 1.2], [1.8, 1.8], [1.2, 1.8]])
    centres = face_centres_uv(uv, F)
    centres[[4, 5]] = centres[[5, 4]]          # the map put face 5's centre where face 4's was
    assert select_faces(uv, F, loop, uv_centres=centres).tolist() == [5]


def test_boundary_of_centre_face_is_its_corners_ccw():
    uv, F = square_patch(3)
    loop = selection_boundary_uv(uv, F, [4])
    assert np.array_equal(loop, uv[[5, 6, 10, 9]])
    assert area(loop) > 0
    # a clockwise (mirrored) map still gives a counter-clockwise loop
    mirrored = uv * [-1, 1]
    loop_m = selection_boundary_uv(mirrored, F, [4])
    assert area(loop_m) > 0 and sorted(map(tuple, loop_m)) == sorted(map(tuple, mirrored[[5, 6, 10, 9]]))


def test_boundary_rejects_folded_map():
    uv, F = square_patch(3)
    folded = uv.copy()
    folded[5], folded[6] = uv[6], uv[5]       # swap two vertices: the map folds over
    with pytest.raises(SelectionError) as err:
        selection_boundary_uv(folded, F, [0, 1])
    assert err.value.reason == "not_recoverable"


# -- rule 1: errors -----------------------------------------------------------------------

def raises_reason(reason, fn, *args, **kw):
    with pytest.raises(SelectionError) as err:
        fn(*args, **kw)
    assert err.value.reason == reason, str(err.value)
    return err.value


def test_error_empty():
    uv, F = square_patch(3)
    around_vertex = grid_loop([[0.9, 0.9], [1.1, 0.9], [1.1, 1.1], [0.9, 1.1]])
    raises_reason("empty", select_faces, uv, F, around_vertex)


def test_error_disconnected_dumbbell():
    """A simple loop whose neck runs along a grid line, between the centres."""
    uv, F = square_patch(3)
    dumbbell = grid_loop([[.1, .1], [.9, .1], [.9, .9], [2.1, .9], [2.1, .1], [2.9, .1], [2.9, .98], [.1, .98]])
    check_loop(dumbbell)
    err = raises_reason("disconnected", select_faces, uv, F, dumbbell)
    assert err.where["selected"] == [0, 2]


def test_two_loops_as_one_polygon_are_a_bad_loop():
    """Two squares (around faces 0 and 5) joined by a bridge walked both ways: not simple."""
    uv, F = square_patch(3)
    a = [[.2, .2], [.8, .2], [.8, .8], [.2, .8]]
    b = [[2.2, 1.2], [2.8, 1.2], [2.8, 1.8], [2.2, 1.8]]
    raises_reason("bad_loop", select_faces, uv, F, grid_loop(a[:3] + b + [b[0]] + a[3:]))


def test_error_figure_eight_is_bad_loop():
    uv, F = square_patch(3)
    eight = grid_loop([[.2, .2], [2.8, 2.8], [2.8, 2.2], [.2, .8]])
    raises_reason("bad_loop", select_faces, uv, F, eight)


def test_error_holes_keyhole():
    """A simple keyhole loop: everything but the centre face, a ring."""
    uv, F = square_patch(3)
    keyhole = grid_loop([[-.1, -.1], [1.2, -.1], [1.2, 1.8], [1.8, 1.8], [1.8, 1.2], [1.3, 1.2], [1.3, -.1],
                         [3.1, -.1], [3.1, 3.1], [-.1, 3.1]])
    check_loop(keyhole)
    assert points_in_loop(face_centres_uv(uv, F), keyhole).tolist() == [True] * 4 + [False] + [True] * 4
    raises_reason("holes", select_faces, uv, F, keyhole)


def test_error_pinched_notch():
    """A notch along the diagonal removes faces 4 and 8: the rest touches itself at grid vertex (2, 2)."""
    uv, F = square_patch(3)
    notch = grid_loop([[-.1, -.1], [3.1, -.1], [3.1, 3.0], [1.3, 1.2], [1.2, 1.3], [3.0, 3.1], [-.1, 3.1]])
    check_loop(notch)
    err = raises_reason("pinched", select_faces, uv, F, notch)
    assert err.where["vertex"] == 2 * 4 + 2


# -- rule 1: every disk round-trips --------------------------------------------------------

@pytest.mark.parametrize("name", ["square", "disk", "perturbed"])
def test_every_disk_subset_of_3x3_round_trips(name):
    uv, F = PATCHES[name](3)
    mesh = patch_mesh(uv, F)
    disks = reasons = 0
    for r in range(1, 10):
        for faces in itertools.combinations(range(9), r):
            try:
                patch_boundary(mesh, list(faces))
            except NotDiskError as e:
                reasons += 1
                with pytest.raises(SelectionError) as err:
                    selection_boundary_uv(uv, F, list(faces))
                assert err.value.reason == e.reason
                continue
            disks += 1
            loop = selection_boundary_uv(uv, F, list(faces))
            assert select_faces(uv, F, loop).tolist() == list(faces)
    assert disks + reasons == 511 and disks > 200


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["square", "disk", "perturbed"]), st.sampled_from([6, 8]), st.integers(0, 2**32 - 1))
def test_random_disks_round_trip(name, k, seed):
    uv, F = PATCHES[name](k)
    faces = random_disk_patch(patch_mesh(uv, F), np.random.default_rng(seed), max_faces=k * k // 2, tries=6 * k * k)
    loop = selection_boundary_uv(uv, F, faces)
    assert np.array_equal(select_faces(uv, F, loop), faces)


# Largest distance from a point of the unit disk to its nearest generic id: with ring k nearest
# in radius (|r - k/32| <= 1/64) and angular half-spacing pi/(8k), the squared distance is at most
# (1/64)^2 + pi^2 (1 + 1/(2k)) / 65536 <= 4.70e-4 (k >= 1), and (1/64)^2 near the centre.
SNAP = 0.0217


def loop_clearance(loop, centres):
    """Smallest distance from any centre to the closed polyline."""
    a, b = loop, np.roll(loop, -1, axis=0)
    ab = b - a
    t = np.clip(((centres[:, None] - a[None]) * ab[None]).sum(-1) / (ab ** 2).sum(-1)[None], 0, 1)
    q = a[None] + t[..., None] * ab[None]
    return np.sqrt(((centres[:, None] - q) ** 2).sum(-1)).min()


def test_generic_points_cover_the_disk_within_snap():
    from teemesh.geometry.generic import generic_points
    from scipy.spatial import cKDTree
    r = np.sqrt(np.random.default_rng(0).uniform(0, 1, 20000))
    a = np.random.default_rng(1).uniform(0, 2 * np.pi, 20000)
    d, _ = cKDTree(generic_points()).query(np.c_[r * np.cos(a), r * np.sin(a)])
    assert d.max() <= SNAP


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["square", "disk", "perturbed"]), st.sampled_from([8, 16, 24]), st.integers(0, 2**32 - 1))
def test_quantised_loop_recovers_when_centres_clear_the_snap(name, k, seed):
    """Moving every loop vertex by at most SNAP moves every point of the loop by at most SNAP, so
    no centre farther than SNAP from the loop changes side: quantising cannot change the set."""
    uv, F = PATCHES[name](k)
    faces = random_disk_patch(patch_mesh(uv, F), np.random.default_rng(seed), max_faces=k * k // 3, tries=6 * k * k)
    loop = selection_boundary_uv(uv, F, faces)
    q = ids_to_points(quantize_loop(loop))
    if loop_clearance(loop, face_centres_uv(uv, F)) > SNAP:
        assert np.array_equal(select_faces(uv, F, q), faces)


@settings(max_examples=10, deadline=None)
@given(st.sampled_from([5, 8]), st.integers(0, 2**32 - 1))
def test_round_trip_on_a_harmonic_map(k, seed):
    """A bumpy 3D grid mapped by the paper's parametrisation (its own centre (u, v))."""
    V, F = grid_patch_faces(k)
    V = V.copy()
    V[:, 2] = 0.3 * np.sin(3 * V[:, 0]) * np.cos(2 * V[:, 1])
    pm = parametrize_patch(V, F)
    uv, uc = np.asarray(pm.uv), np.asarray(pm.uv_centres)
    faces = random_disk_patch(patch_mesh(uv, F), np.random.default_rng(seed), max_faces=k * k // 2, tries=6 * k * k)
    loop = selection_boundary_uv(uv, F, faces, uv_centres=uc)
    assert np.array_equal(select_faces(uv, F, loop, uv_centres=uc), faces)


@settings(max_examples=80)
@given(st.integers(0, 2**32), st.integers(0, 13), st.booleans())
def test_removal_keeps_simple_agrees_with_the_full_test(seed, t, swap):
    import random

    from hypothesis import assume

    from teemesh.geometry.generic import ids_to_points
    from teemesh.geometry.polygon import first_crossings, removal_keeps_simple
    from teemesh.tee.random_programs import random_loop
    rng = random.Random(seed)
    ids = list(random_loop(rng, 14))
    assume(len(ids) >= 4)
    if swap:                                        # a concave, often barely simple loop
        i = rng.randrange(len(ids) - 1)
        ids[i], ids[i + 1] = ids[i + 1], ids[i]
    P = ids_to_points(ids)
    assume(first_crossings(P, [len(P)])[0] is None)  # only simple loops are thinned
    t %= len(P)
    Q = np.delete(P, t, axis=0)
    assert removal_keeps_simple(P, t) == (first_crossings(Q, [len(Q)])[0] is None)

"""The generic extrusion: closed-form ids, quantisation of (u, v) loops."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.geometry.generic import N_IDS, RINGS, generic_points, ids_to_points, quantize_loop


def test_closed_form_ids():
    P = generic_points()
    assert P.shape == (N_IDS, 2) and N_IDS == 4225
    assert np.array_equal(P[0], [0.0, 0.0])
    for k in (1, 7, RINGS):
        j = np.arange(8 * k)
        ids = 1 + 4 * k * (k - 1) + j
        assert np.allclose(np.linalg.norm(P[ids], axis=1), k / RINGS, atol=1e-15)
        assert np.allclose(np.mod(np.arctan2(P[ids, 1], P[ids, 0]), 2 * np.pi), 2 * np.pi * j / (8 * k), atol=1e-12)
    assert not P.flags.writeable


def test_ids_to_points_rejects_unknown_ids():
    with pytest.raises(IndexError):
        ids_to_points([0, N_IDS])


def test_quantize_drops_repeats_and_closing_point():
    ids = np.array([5, 17, 40, 99])
    pts = ids_to_points(ids)
    dense = np.repeat(pts, 3, axis=0)
    assert quantize_loop(np.vstack([dense, pts[:1]])).tolist() == ids.tolist()


def test_quantize_ties_go_to_the_lower_id():
    P = generic_points()
    mid = (P[1] + P[2]) / 2                       # equidistant from ids 1 and 2
    assert np.linalg.norm(mid - P[1]) == np.linalg.norm(mid - P[2])
    assert quantize_loop(np.array([mid, [0.9, 0.0], [0.0, 0.9]]))[0] == 1


@settings(max_examples=50)
@given(st.lists(st.integers(0, N_IDS - 1), min_size=1, max_size=40))
def test_quantize_of_id_points_is_identity_up_to_repeats(ids):
    got = quantize_loop(ids_to_points(ids))
    want = [i for t, i in enumerate(ids) if t == 0 or ids[t - 1] != i]
    while len(want) > 1 and want[-1] == want[0]:
        want.pop()
    assert got.tolist() == want


# -- zoom (SPEC.md 11.2) ----------------------------------------------------------------------

from teemesh.geometry.generic import window, zoom_points  # noqa: E402

loops_st = st.lists(st.lists(st.integers(0, N_IDS - 1), min_size=3, max_size=12, unique=True),
                    min_size=1, max_size=5)


def test_window_is_the_bbox_centre_and_circumradius():
    c, r = window(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]))
    assert c.tolist() == [1.0, 0.5] and r == np.sqrt(1.25)


def test_a_single_loop_is_placed_at_its_generic_points():
    assert np.array_equal(zoom_points([(1, 4, 7)]), ids_to_points([1, 4, 7]))


@settings(max_examples=60)
@given(loops_st)
def test_zoomed_loops_lie_in_the_window_of_the_loop_before(loops):
    placed = ids_to_points(loops[0])
    for t in range(1, len(loops)):
        c, r = window(placed)
        assert (np.linalg.norm(placed - c, axis=1) <= r * (1 + 1e-12)).all()
        nxt = zoom_points(loops[:t + 1])
        # a similarity: distances scale by r, so the shape (and simplicity) is kept
        g = ids_to_points(loops[t])
        assert np.allclose(np.linalg.norm(nxt[1:] - nxt[0], axis=1), r * np.linalg.norm(g[1:] - g[0], axis=1),
                           rtol=1e-9, atol=1e-300)
        assert (np.linalg.norm(nxt - c, axis=1) <= r * (1 + 1e-12)).all()     # generic points are in the unit disk
        placed = nxt
    assert np.array_equal(placed, zoom_points(loops))

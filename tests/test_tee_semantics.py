"""TEE static semantics (SPEC.md section 5): numbering, remembering, loops, simplicity."""

import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teemesh.geometry.generic import N_IDS, ids_to_points
from teemesh.tee import check, plan, validate, write
from teemesh.tee.random_programs import random_loop, random_program
from teemesh.geometry.polygon import EPS, first_crossings
from teemesh.tee.validate import N_IDS as TEE_N_IDS

H = "%TEE 1.0\n%seed cube\n"
SHA = "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"


def v(k, j):
    return 1 + 4 * k * (k - 1) + j


def diags(src, **kw):
    return [(d.code, d.line, d.col) for d in check(src, **kw).diagnostics]


def test_n_ids_matches_the_generic_extrusion():
    assert TEE_N_IDS == N_IDS == 4225


@pytest.mark.parametrize("body,expected", [
    ("E5", [("TEE-E060", 4, 1)]),
    ("E4 E9 E5", [("TEE-E060", 4, 4), ("TEE-E060", 4, 7)]),
])
def test_codebook_index(body, expected):
    assert diags(f"%TEE 1.0\n%codebook sha256:{SHA} 5\n%seed cube\n" + body) == expected


@pytest.mark.parametrize("body,expected", [
    ("E1 E2 P1 Re", [("TEE-E061", 3, 7)]),
    ("E1 P0 Re", [("TEE-E061", 3, 4)]),
    ("E1 P2 Re E2 P2 Re", [("TEE-E061", 3, 4)]),
    ("E1 E2 gp P1 sv 1 4 7 E3", [("TEE-E062", 3, 10)]),
    ("E1 P1 Re gp P2 sv 1 4 7 E2", [("TEE-E062", 3, 13)]),
    ("gp P1 sv 1 4 7 E1 P1 Re", [("TEE-E062", 3, 4)]),
    ("gp P0 sv 1 4 4225 E1", [("TEE-E063", 3, 14)]),
    ("gp P0 sv 5000 4 6000 E1", [("TEE-E063", 3, 10), ("TEE-E063", 3, 17)]),
    ("gp P0 sv 1 4 4 7 E1", [("TEE-E064", 3, 14)]),
    ("gp P0 sv 1 4 7 1 E1", [("TEE-E064", 3, 16)]),
    ("gp P0 sv 1 4 7 4 9 E1", [("TEE-E065", 3, 16)]),
    ("gp P0 sv 1 4 1 4 E1", [("TEE-E065", 3, 14), ("TEE-E065", 3, 16)]),
    (f"gp P0 sv {v(4, 0)} {v(4, 16)} {v(4, 8)} {v(4, 24)} E1", [("TEE-E066", 3, 10)]),
    (f"gp P0 sv {v(3, 0)} {v(1, 0)} {v(2, 0)} {v(3, 6)} E1", [("TEE-E066", 3, 10)]),
])
def test_semantic_codes_and_positions(body, expected):
    assert diags(H + body) == expected


def test_wrong_remember_is_not_reported_again_by_gp():
    # P2 Re after extrusion 1 is one fault: the later gp P2 adds nothing
    assert [c for c, *_ in diags(H + "E1 P2 Re E2 gp P2 sv 1 4 7 E3")] == ["TEE-E061"]


def test_one_check_per_loop_in_order():
    # out of range ids hide the repeat checks; repeats hide the simplicity check
    assert [c for c, *_ in diags(H + "gp P0 sv 9999 4 4 E1")] == ["TEE-E063"]
    assert [c for c, *_ in diags(H + f"gp P0 sv {v(4, 0)} {v(4, 16)} {v(4, 16)} {v(4, 8)} {v(4, 24)} E1")] \
        == ["TEE-E064"]


def test_remembered_and_extrusions():
    res = check(H + "E1 P1 Re E2 E3 P3 Re gp P3 sv 1 4 7 gp P1 sv 9 13 17 E4 P4 Re gp P0 sv 1 4 7 E5\n")
    assert res.valid and res.extrusions == 5 and res.remembered == (0, 1, 3, 4)


def test_validate_on_a_program():
    p = check(H + "E1 P2 Re\n").program
    diagnostics, remembered = validate(p)
    assert [d.code for d in diagnostics] == ["TEE-E061"] and remembered == (0,)


def test_plan_resolves_bases():
    p = check(H + "E1 E2 P2 Re gp P2 sv 1 4 7 E3 E4 P4 Re\n").program
    steps = plan(p)
    assert [(s.number, s.extrusion, s.base, s.remember) for s in steps] == [
        (1, 1, "start", False), (2, 2, "cap", True), (3, 3, "selection", False), (4, 4, "cap", True)]
    assert steps[2].selections[0].pref == 2 and steps[2].pos.col == 28


# ---------------------------------------------------------------- polygon

def crossings(*loops):
    return first_crossings(ids_to_points([i for lp in loops for i in lp]), [len(lp) for lp in loops])


def test_polygon_hand_truths():
    square = [v(4, 0), v(4, 8), v(4, 16), v(4, 24)]            # (r,0) (0,r) (-r,0) (0,-r)
    bowtie = [v(4, 0), v(4, 16), v(4, 8), v(4, 24)]
    spike = [v(3, 0), v(1, 0), v(2, 0), v(3, 6)]               # 1 folds back onto 25-1
    touch = [v(2, 0), v(2, 8), v(3, 18), 0, v(3, 6)]           # centre 0 on edge 9-17
    straight = [v(2, 0), v(2, 4), v(2, 8), 0]                  # 180 degree vertex: simple
    assert crossings(square, bowtie, spike, touch, straight) == [None, (0, 2), (0, 1), (0, 2), None]


def test_collinear_triangle_folds():
    assert crossings([v(1, 0), v(2, 0), v(3, 0)]) == [(0, 2)]
    assert crossings([v(2, 0), v(1, 0), v(3, 0)]) == [(0, 1)]


def test_big_loops_take_the_chunked_path(monkeypatch):
    import teemesh.geometry.polygon as poly
    ring = list(range(v(32, 0), v(32, 0) + 256))
    crossed = ring[:100] + ring[101:102] + ring[100:101] + ring[102:]
    ref = poly.first_crossings(ids_to_points(ring + crossed), [256, 256])
    monkeypatch.setattr(poly, "_BATCH", 500)
    assert poly.first_crossings(ids_to_points(ring + crossed), [256, 256]) == ref == [None, (99, 101)]


def brute_force(pts):
    """Independent O(L^2) reference with exact-ish predicates on the same EPS."""
    L = len(pts)

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def sgn(x):
        return 0 if abs(x) <= EPS else (1 if x > 0 else -1)

    def on(a, b, c):
        return all(min(a[k], b[k]) - EPS <= c[k] <= max(a[k], b[k]) + EPS for k in (0, 1))

    for t in range(L):
        a, b, c = pts[t - 1], pts[t], pts[(t + 1) % L]
        if sgn(orient(a, b, c)) == 0 and np.dot(a - b, c - b) > 0:
            return True
    for i in range(L):
        for j in range(i + 2, L):
            if i == 0 and j == L - 1:
                continue
            a, b, c, d = pts[i], pts[(i + 1) % L], pts[j], pts[(j + 1) % L]
            s = [sgn(orient(a, b, c)), sgn(orient(a, b, d)), sgn(orient(c, d, a)), sgn(orient(c, d, b))]
            if (s[0] * s[1] < 0 and s[2] * s[3] < 0) or (s[0] == 0 and on(a, b, c)) or \
                    (s[1] == 0 and on(a, b, d)) or (s[2] == 0 and on(c, d, a)) or (s[3] == 0 and on(c, d, b)):
                return True
    return False


@settings(max_examples=200)
@given(st.lists(st.lists(st.integers(0, 80), min_size=3, max_size=9, unique=True), min_size=1, max_size=6))
def test_polygon_agrees_with_brute_force(loops):
    # ids 0..80 are the centre and rings 1-4: many collinear and crossing configurations
    got = crossings(*loops)
    assert [g is not None for g in got] == [brute_force(ids_to_points(lp)) for lp in loops]


@settings(max_examples=100)
@given(st.randoms(use_true_random=False))
def test_generated_loops_are_simple(rng):
    loops = [random_loop(rng, 40) for _ in range(5)]
    assert crossings(*loops) == [None] * 5


@settings(max_examples=100)
@given(st.randoms(use_true_random=False))
def test_generated_programs_are_valid(rng):
    p = random_program(rng)
    res = check(write(p))
    assert res.valid, res.diagnostics
    assert res.extrusions == len(p.steps)
    assert res.remembered == (0, *[s.remember for s in p.steps if s.remember is not None])


def test_loop_check_is_deterministic_over_a_big_sample():
    rng = random.Random(7)
    p = random_program(rng, 2000, p_select=0.8, max_loop=30)
    a = check(write(p))
    b = check(write(p))
    assert a.valid and a.diagnostics == b.diagnostics == ()

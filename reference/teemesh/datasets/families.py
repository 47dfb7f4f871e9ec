"""Parametric FEQ families built by extrusion along skeletons.

Each family is a function ``family(params) -> QuadMesh`` together with a
parameter sampler ``sample(rng) -> dict``; :func:`make_mesh` draws the
parameters from ``numpy.random.default_rng(seed)``, lets keyword arguments
override them, and returns the mesh with the parameters actually used (plain
JSON values, rounded so that ``make_mesh(family, seed, **params)`` rebuilds the
same mesh bit for bit). Coordinates: ``+z`` is "up" along the main limb,
``-y`` the front (the palm side of a hand).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import TeemeshError
from ..mesh.halfedge import QuadMesh
from .skeleton import grid_block, grow_chain, rotation, turn

__all__ = ["Family", "FAMILIES", "HAND_ROOT_FACE", "make_mesh", "hand", "sample_hand", "body", "sample_body", "quadruped",
           "sample_quadruped", "tree", "sample_tree"]

_DIGITS = 6
_FRONT = np.array([0.0, -1.0, 0.0])


def _r(x):
    """Round floats (also inside lists) to :data:`_DIGITS` decimals: JSON-stable parameters."""
    if isinstance(x, (list, tuple)):
        return [_r(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return round(float(x), _DIGITS)
    if isinstance(x, np.integer):
        return int(x)
    return x


# -- hands ---------------------------------------------------------------------------------

#: Length of each finger (index, middle, ring, little) relative to ``finger_length``.
FINGER_PROPORTIONS = (0.92, 1.0, 0.95, 0.76)
#: Share of a digit's length per phalanx (proximal, middle, distal).
PHALANX_SHARES = (0.45, 0.32, 0.23)
#: Share of a digit's curl per joint.
JOINT_SHARES = (0.4, 0.35, 0.25)
#: Length of the thumb's knuckle (the fingers' is 0.12).
THUMB_KNUCKLE = 0.3


def sample_hand(rng: np.random.Generator) -> dict:
    """Random hand parameters (all lengths in palm-width units of about 2)."""
    finger_length = rng.uniform(1.7, 2.3)
    curl = rng.uniform(0.0, 1.3)
    return {
        "palm_width": rng.uniform(1.7, 2.2),
        "palm_length": rng.uniform(1.7, 2.3),
        "thickness": rng.uniform(0.4, 0.6),
        "finger_width": rng.uniform(0.72, 0.88),
        "finger_lengths": [p * finger_length * rng.uniform(0.93, 1.07) for p in FINGER_PROPORTIONS],
        "bend": [curl * rng.uniform(0.7, 1.3) for _ in FINGER_PROPORTIONS],
        "spread": rng.uniform(0.0, 0.3),
        "thumb_length": finger_length * rng.uniform(0.55, 0.7),
        "thumb_abduction": rng.uniform(0.35, 0.9),
        "thumb_opposition": rng.uniform(0.1, 0.7),
        "thumb_bend": rng.uniform(0.0, 0.8),
        "wrist_length": rng.uniform(0.3, 0.6),
    }


def _digit_bones(d, length: float, curl: float, width: float, first=None):
    """Bones of a digit growing along ``d``: a knuckle (turned by ``first``, cap
    shrunk by ``width``), three phalanges curling towards the front, a tip."""
    bones = []
    R0 = np.eye(3) if first is None else first
    bones.append((0.12, R0, width))
    d = R0 @ d
    for share, joint in zip(PHALANX_SHARES, JOINT_SHARES):
        R = turn(d, _FRONT, curl * joint)
        d = R @ d
        bones.append((share * length, R, 1.0))
    bones.append((0.1, np.eye(3), 0.6))
    return bones


#: The first face of the wrist's end (``grid_block((4, 2, 3), ...).cells(2, 0, 0, 0)``; extrusions keep
#: cap face ids): a hand's programs start there, as a hand grows from its wrist.
HAND_ROOT_FACE = 36


def hand(p: dict) -> QuadMesh:
    """A hand: palm block (4 x 2 x 3 cells); four fingers from the top cell pairs
    across the thickness, a thumb from the middle row of one side, a wrist stub from
    the bottom; every digit has a knuckle, three phalanges and a tip (5 extrusions)."""
    W, L, T = p["palm_width"], p["palm_length"], p["thickness"]
    block = grid_block((4, 2, 3), (W, T, L))
    mesh = block.mesh
    up = np.array([0.0, 0.0, 1.0])
    n_fingers = len(FINGER_PROPORTIONS)
    for k in range(n_fingers):
        spread = p["spread"] * (2.0 * k / (n_fingers - 1) - 1.0)
        bones = _digit_bones(up, p["finger_lengths"][k], p["bend"][k], p["finger_width"],
                             first=rotation((0.0, 1.0, 0.0), spread))
        mesh = grow_chain(mesh, block.cells(2, 1, k, slice(0, 2)), up, bones).mesh
    side = np.array([-1.0, 0.0, 0.0])
    # the thumb turns half at its knuckle and half at its proximal phalanx, and its knuckle is
    # long enough (THUMB_KNUCKLE) that the turned cap clears the palm: a short knuckle turned
    # by the whole angle folded its wall and pushed the thumb into the palm
    half = {k: 0.5 * p[k] for k in ("thumb_opposition", "thumb_abduction")}
    R = turn(side, _FRONT, half["thumb_opposition"]) @ turn(side, up, half["thumb_abduction"])
    bones = _digit_bones(side, p["thumb_length"], p["thumb_bend"], p["finger_width"], first=R)
    d = R @ side
    length, R1, scale = bones[1]
    bones[1] = (length, R1 @ turn(d, _FRONT, half["thumb_opposition"]) @ turn(d, up, half["thumb_abduction"]), scale)
    # the thumb's base is a palm row tall: shrink its z extent to about the finger width
    squeeze = np.diag([1.0, 1.0, min(1.0, 3.0 * W / (4.0 * L))])
    bones[0] = (THUMB_KNUCKLE, bones[0][1], p["finger_width"] * squeeze)
    mesh = grow_chain(mesh, block.cells(0, 0, slice(0, 2), 1), side, bones).mesh
    wrist = block.cells(2, 0, slice(None), slice(None))
    return grow_chain(mesh, wrist, -up, [(p["wrist_length"], np.eye(3), np.diag([0.8, 0.85, 1.0]))]).mesh


# -- humanoid upper bodies ----------------------------------------------------------------

def sample_body(rng: np.random.Generator) -> dict:
    """Random upper-body parameters (torso about 1.6 wide, 2 tall)."""
    return {
        "torso_width": rng.uniform(1.4, 1.9),
        "torso_height": rng.uniform(1.6, 2.2),
        "torso_depth": rng.uniform(0.5, 0.8),
        "neck_length": rng.uniform(0.15, 0.35),
        "head_scale": rng.uniform(1.3, 1.8),
        "head_length": rng.uniform(0.6, 0.9),
        "arm_length": rng.uniform(1.5, 2.2),
        "arm_drop": [rng.uniform(0.2, 1.3) for _ in range(2)],
        "elbow_bend": [rng.uniform(0.0, 1.2) for _ in range(2)],
        "hand_length": rng.uniform(0.3, 0.5),
        "waist_length": rng.uniform(0.3, 0.6),
        "waist_scale": rng.uniform(0.8, 1.0),
    }


def body(p: dict) -> QuadMesh:
    """A humanoid upper body: torso block (3 x 1 x 3 cells); neck and head from the
    middle top cell; an arm (shoulder, upper arm, forearm, hand, fingertips) from the
    top cell of each side; the waist from the bottom."""
    W, H, D = p["torso_width"], p["torso_height"], p["torso_depth"]
    block = grid_block((3, 1, 3), (W, D, H))
    up = np.array([0.0, 0.0, 1.0])
    mesh = grow_chain(block.mesh, block.cells(2, 1, 1, 0), up, [
        (p["neck_length"], np.eye(3), 0.7),
        (0.08, np.eye(3), p["head_scale"]),
        (p["head_length"], np.eye(3), 1.0),
        (0.1, np.eye(3), 0.6)]).mesh
    for end, x in ((0, -1.0), (1, 1.0)):
        side = np.array([x, 0.0, 0.0])
        R = turn(side, -up, p["arm_drop"][end])
        d = R @ side
        bones = [(0.12, R, 0.8), (0.55 * p["arm_length"], np.eye(3), 1.0)]
        E = turn(d, _FRONT, p["elbow_bend"][end])
        bones += [(0.45 * p["arm_length"], E, 1.0), (p["hand_length"], np.eye(3), 1.0), (0.08, np.eye(3), 0.6)]
        mesh = grow_chain(mesh, block.cells(0, end, 0, 2), side, bones).mesh
    waist = block.cells(2, 0, slice(None), slice(None))
    return grow_chain(mesh, waist, -up, [(p["waist_length"], np.eye(3), p["waist_scale"])]).mesh


# -- quadrupeds ----------------------------------------------------------------------------

def sample_quadruped(rng: np.random.Generator) -> dict:
    """Random quadruped parameters (body about 2.7 long along x)."""
    return {
        "body_length": rng.uniform(2.2, 3.2),
        "body_width": rng.uniform(0.8, 1.2),
        "body_height": rng.uniform(0.7, 1.0),
        "leg_length": rng.uniform(0.9, 1.5),
        "knee_bend": [rng.uniform(0.0, 0.6) for _ in range(4)],
        "leg_splay": rng.uniform(0.0, 0.3),
        "neck_length": rng.uniform(0.5, 0.9),
        "neck_angle": rng.uniform(0.3, 1.1),
        "head_length": rng.uniform(0.4, 0.7),
        "tail_length": rng.uniform(0.4, 1.2),
        "tail_curl": rng.uniform(0.0, 0.8),
    }


def quadruped(p: dict) -> QuadMesh:
    """A quadruped: body block (4 x 3 x 1 cells), four legs (hip, thigh, shin, foot)
    from the bottom corner cells, neck and head from the front, a tail from the back."""
    Lb, Wb, Hb = p["body_length"], p["body_width"], p["body_height"]
    block = grid_block((4, 3, 1), (Lb, Wb, Hb))
    down = np.array([0.0, 0.0, -1.0])
    front = np.array([1.0, 0.0, 0.0])
    mesh = block.mesh
    for k, (i, j) in enumerate(((0, 0), (0, 2), (3, 0), (3, 2))):
        out = np.array([0.0, -1.0 if j == 0 else 1.0, 0.0])
        R = turn(down, out, p["leg_splay"])
        d = R @ down
        bones = [(0.1, R, 0.85), (0.5 * p["leg_length"], np.eye(3), 1.0)]
        K = turn(d, -front if i == 0 else front, p["knee_bend"][k])
        bones += [(0.5 * p["leg_length"], K, 1.0), (0.12, K.T, 1.0), (0.06, np.eye(3), 0.7)]
        mesh = grow_chain(mesh, block.cells(2, 0, i, j), down, bones).mesh
    up = np.array([0.0, 0.0, 1.0])
    N = turn(front, up, p["neck_angle"])
    d = N @ front
    mesh = grow_chain(mesh, block.cells(0, 1, 1, 0), front, [
        (0.1, N, 0.8), (p["neck_length"], np.eye(3), 1.0),
        (p["head_length"], turn(d, front, 0.7 * p["neck_angle"]), 1.2), (0.1, np.eye(3), 0.6)]).mesh
    back = -front
    T = turn(back, up, 0.5)
    bones = [(0.08, T, 0.5)]
    d = T @ back
    for _ in range(3):
        C = turn(d, down, p["tail_curl"] / 3.0)
        d = C @ d
        bones.append((p["tail_length"] / 3.0, C, 1.0))
    return grow_chain(mesh, block.cells(0, 0, 1, 0), back, bones).mesh


# -- random branching creatures / trees ----------------------------------------------------

def sample_tree(rng: np.random.Generator) -> dict:
    """Random branching parameters: a trunk and up to ``branches`` limbs from free side faces."""
    return {
        "trunk_segments": int(rng.integers(3, 6)),
        "segment_length": rng.uniform(0.5, 0.9),
        "branches": int(rng.integers(3, 8)),
        "branch_segments": int(rng.integers(2, 4)),
        "branch_angle": rng.uniform(0.3, 1.1),
        "shrink": rng.uniform(0.6, 0.85),
        "sway": rng.uniform(0.0, 0.4),
        "layout": int(rng.integers(0, 2**31 - 1)),
    }


def tree(p: dict) -> QuadMesh:
    """A random branching creature or tree: a trunk of segments grown from the top of
    a cube, then limbs (each a chain of segments, thinner by ``shrink``) from side faces
    of earlier segments, placed by the seed ``layout``; a face next to an earlier
    limb's base is never used, so features keep apart."""
    rng = np.random.default_rng(p["layout"])
    block = grid_block((1, 1, 1), (0.5, 0.5, 0.4))
    up = np.array([0.0, 0.0, 1.0])
    bones, d = [], up
    for _ in range(p["trunk_segments"]):
        R = turn(d, rng.normal(size=3), p["sway"] * rng.uniform(0.0, 1.0))
        d = R @ d
        bones.append((p["segment_length"], R, 1.0))
    start = block.cells(2, 1, 0, 0)
    mesh = block.mesh
    n0 = mesh.n_faces
    mesh = grow_chain(mesh, start, up, bones).mesh
    # side faces (loop faces) of segments, with their segment's level and outward normal
    blocked = set(int(f) for f in start) | set(int(f) for f in mesh.face_adjacency()[start].ravel())
    candidates = [(f, 1) for f in range(n0, mesh.n_faces)]
    for _ in range(p["branches"]):
        free = [(f, lv) for f, lv in candidates if f not in blocked]
        if not free:
            break
        f, level = free[int(rng.integers(len(free)))]
        adj = mesh.face_adjacency()
        blocked |= {f} | set(int(g) for g in adj[f])
        Q = mesh.V[mesh.F[f]]
        n = np.cross(Q[2] - Q[0], Q[3] - Q[1])
        n /= np.linalg.norm(n)
        R = turn(n, up, p["branch_angle"] * rng.uniform(0.5, 1.0))
        limb, dd = [(0.1, R, p["shrink"])], R @ n
        for _ in range(p["branch_segments"]):
            S = turn(dd, rng.normal(size=3), p["sway"] * rng.uniform(0.0, 1.0))
            dd = S @ dd
            limb.append((p["segment_length"] * p["shrink"] ** level, S, 1.0))
        before = mesh.n_faces
        mesh = grow_chain(mesh, np.array([f]), n, limb).mesh
        # the knuckle's loop faces are too close to the base; later segments can carry limbs
        candidates += [(g, level + 1) for g in range(before + 4, mesh.n_faces)]
    return mesh


# -- registry ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Family:
    """A parametric family: ``build(params) -> QuadMesh``, ``sample(rng) -> params``.

    ``root_face``, where the family has one, is the face its meshes grow from, the same id in
    every mesh of it (one connectivity): decomposed with ``decompose(mesh, root_face=...)``,
    every program starts on a pillow of the same place and shape.
    """

    name: str
    build: Callable[[dict], QuadMesh]
    sample: Callable[[np.random.Generator], dict]
    description: str
    root_face: int | None = None


FAMILIES: dict[str, Family] = {
    "hands": Family("hands", hand, sample_hand, "palm, four fingers and a thumb of three phalanges, wrist",
                    root_face=HAND_ROOT_FACE),
    "bodies": Family("bodies", body, sample_body, "humanoid upper body: torso, neck, head, arms, hands"),
    "quadrupeds": Family("quadrupeds", quadruped, sample_quadruped, "body, four legs, neck and head, tail"),
    "trees": Family("trees", tree, sample_tree, "random branching creatures/trees: trunk and limbs"),
}


def make_mesh(family: str, seed: int, **params) -> tuple[QuadMesh, dict]:
    """Build one mesh of ``family`` from ``seed``; keyword arguments override drawn parameters.

    Returns
    -------
    mesh : QuadMesh
    params : dict
        The parameters used (JSON values), enough to rebuild the mesh:
        ``make_mesh(family, seed, **params)`` gives the same arrays.

    Raises
    ------
    TeemeshError
        Unknown family or parameter name, a parameter of the wrong shape, a negative seed.
    """
    if family not in FAMILIES:
        raise TeemeshError(f"unknown family {family!r}", hint=f"choose one of {', '.join(sorted(FAMILIES))}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TeemeshError(f"the seed must be a non-negative integer, got {seed!r}")
    fam = FAMILIES[family]
    drawn = fam.sample(np.random.default_rng(int(seed)))
    unknown = sorted(set(params) - set(drawn))
    if unknown:
        raise TeemeshError(f"unknown parameter {unknown[0]!r} for family {family!r}",
                           hint=f"parameters: {', '.join(sorted(drawn))}")
    for key, value in params.items():
        want = drawn[key]
        if isinstance(want, list):
            ok = isinstance(value, (list, tuple)) and len(value) == len(want)
        else:
            ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
        if not ok:
            shape = f"a list of {len(want)} numbers" if isinstance(want, list) else "a number"
            raise TeemeshError(f"parameter {key!r} of family {family!r} must be {shape}, got {value!r}")
    drawn.update(params)
    used = {k: _r(v) for k, v in drawn.items()}
    return fam.build(used), used

"""Random valid TEE programs, for tests and benchmarks (deterministic per ``rng``).

Every program :func:`random_program` returns passes :func:`teemesh.tee.check`.
Selection loops are star-shaped around the disk's centre: points with
distinct angles, in angular order, no gap of half a turn or more, so the
polygon is simple by construction (an independent check of the validator).
"""

from __future__ import annotations

from fractions import Fraction

from .header import VERSION
from .nodes import Codebook, Header, Program, Seed, Selection, Step

__all__ = ["RINGS", "random_loop", "random_header", "random_program"]

RINGS = 32          # teemesh.geometry.generic.RINGS


def _vid(k: int, j: int) -> int:
    return 1 + 4 * k * (k - 1) + j if k else 0


def random_loop(rng, max_len: int = 12) -> tuple[int, ...]:
    """A simple loop of 3..max_len distinct ids (``rng``: a ``random.Random``)."""
    m = rng.randint(3, max(3, max_len))
    for _ in range(20):
        pts = {}
        for _ in range(m):
            k = rng.randint(1, RINGS)
            j = rng.randrange(8 * k)
            pts.setdefault(Fraction(j, 8 * k), (k, j))
        angles = sorted(pts)
        if len(angles) < 3:
            continue
        gaps = [b - a for a, b in zip(angles, angles[1:])] + [1 - angles[-1] + angles[0]]
        if max(gaps) >= Fraction(1, 2):
            continue
        ids = [_vid(*pts[a]) for a in angles]
        s = rng.randrange(len(ids))
        ids = ids[s:] + ids[:s]
        if rng.random() < 0.5:
            ids.reverse()
        return tuple(ids)
    return (1, 4, 7)


def _hex(rng) -> str:
    return "".join(rng.choice("0123456789abcdef") for _ in range(64))


def random_header(rng, codebook: bool | None = None) -> Header:
    """A valid header: version 1.0, maybe a codebook, one of the three seeds."""
    cb = None
    if codebook or (codebook is None and rng.random() < 0.5):
        cb = Codebook(_hex(rng), rng.randint(1, 30000))
    kind = rng.choice(["cube", "pillow", "mesh"])
    if kind == "mesh":
        faces = tuple(rng.sample(range(1000), rng.randint(1, 6)))
        seed = Seed("mesh", _hex(rng), faces, rng.randrange(1000))
    else:
        seed = Seed(kind)
    return Header(VERSION, seed, cb)


def random_program(rng, n_steps: int | None = None, *, p_select: float = 0.3, p_remember: float = 0.3,
                   p_zoom: float = 0.0, max_loop: int = 12, header: Header | None = None) -> Program:
    """A random valid program with ``n_steps`` steps (default: 0..12); each selection gets
    1..2 zoom loops with probability ``p_zoom``."""
    header = header if header is not None else random_header(rng)
    K = header.codebook.size if header.codebook else 100_000
    n_steps = rng.randint(0, 12) if n_steps is None else n_steps
    remembered = [0]
    steps = []
    for n in range(1, n_steps + 1):
        sels = ()
        if rng.random() < p_select:
            sels = tuple(Selection(rng.choice(remembered), random_loop(rng, max_loop),
                                   tuple(random_loop(rng, max_loop) for _ in range(rng.randint(1, 2)))
                                   if rng.random() < p_zoom else ())
                         for _ in range(rng.randint(1, 3)))
        rem = n if rng.random() < p_remember else None
        steps.append(Step(sels, rng.randrange(K), rem))
        if rem is not None:
            remembered.append(n)
    return Program(header, tuple(steps))

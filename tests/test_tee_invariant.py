"""SPEC.md 11.5: in TEE 1.1 the faces a program builds depend on its text and the seed's connectivity alone."""

import random
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teemesh.tee.execute import BuildError, Seed, build, builtin_seed
from teemesh.tee.checking import load_codebook
from teemesh.tee.random_programs import random_program
from teemesh.tee.nodes import Codebook, Header
from teemesh.tee.nodes import Seed as SeedDirective

SUITE = Path(__file__).resolve().parents[1] / "conformance" / "tee-1.1"
BOOK = load_codebook(SUITE / "data" / "codebook-main.json").records          # 13 real records
K = len(BOOK)


def outcome(program, codebook, seed=None):
    """``("mesh", F)`` or ``("error", code, step position)``."""
    try:
        return ("mesh", build(program, codebook, seed).mesh.F)
    except BuildError as e:
        return ("error", e.diagnostic.code, e.diagnostic.line, e.diagnostic.col)


def moved_seed(kind: str, rng: np.random.Generator) -> Seed:
    """The built-in seed with every vertex moved (and the whole mesh scaled and rotated)."""
    s = builtin_seed(kind)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    V = (s.mesh.V + rng.uniform(-0.3, 0.3, size=s.mesh.V.shape)) @ Q.T * rng.uniform(0.1, 10.0)
    return Seed(s.mesh.copy_with(V), s.faces, s.ref)


def program(seed: int, version: str, kind: str):
    rng = random.Random(seed)
    head = Header(version, SeedDirective(kind), Codebook("0" * 64, K))
    return random_program(rng, rng.randint(1, 8), p_select=0.5, p_remember=0.5, p_zoom=0.2, header=head)


def same_faces(a, b) -> bool:
    return a[0] == b[0] == "mesh" and np.array_equal(a[1], b[1])


def comparable(a, b) -> bool:
    """Not a geometric failure (TEE-E092) on one side only."""
    geometric = [x[0] == "error" and x[1] == "TEE-E092" for x in (a, b)]
    return geometric[0] == geometric[1]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from(["pillow", "cube"]))
def test_faces_do_not_depend_on_records_or_seed_positions(seed, kind):
    prog = program(seed, "1.1", kind)
    rng = np.random.default_rng(seed)
    own = outcome(prog, BOOK)
    others = [outcome(prog, [BOOK[i] for i in rng.permutation(K)]),          # other records, same K
              outcome(prog, [BOOK[int(rng.integers(K))]] * K),               # every record the same
              outcome(prog, BOOK, moved_seed(kind, rng))]                    # the seed's vertices moved
    for other in others:
        if comparable(own, other):
            assert own[0] == other[0] and (same_faces(own, other) if own[0] == "mesh" else own == other)


def test_most_random_programs_build_so_the_property_is_not_vacuous():
    built = sum(outcome(program(s, "1.1", "pillow"), BOOK)[0] == "mesh" for s in range(60))
    assert built >= 45


def test_one_record_codebook_keeps_the_faces_of_a_decomposed_program():
    from teemesh.decomposition import decompose
    from teemesh.mesh import check_feq
    from teemesh.mesh.io import read_mesh

    mesh = check_feq(*read_mesh(Path(__file__).resolve().parents[1] / "examples" / "creature.obj")).mesh
    dec = decompose(mesh)
    assert dec.program.header.version == "1.1" and any(s.selections for s in dec.program.steps)
    own = build(dec.program, dec.codebook, dec.seed).mesh
    for r in (0, len(dec.codebook) // 2, len(dec.codebook) - 1):
        same = build(dec.program, [dec.codebook[r]] * len(dec.codebook), dec.seed).mesh
        assert np.array_equal(same.F, own.F) and same.n_vertices == own.n_vertices
        assert not np.allclose(same.V, own.V)                               # only the positions moved


def test_tee_1_0_files_keep_selecting_in_the_geometric_map():
    # the same random programs as 1.0 files: other records do change their faces for some of them
    changed = 0
    for s in range(40):
        prog = program(s, "1.0", "pillow")
        own, other = outcome(prog, BOOK), outcome(prog, list(reversed(BOOK)))
        changed += own[0] == other[0] == "mesh" and not same_faces(own, other)
    assert changed >= 1

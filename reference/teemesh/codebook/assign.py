"""Which codebook record each step of a decomposed program takes.

``nearest`` (open loop): each record takes the representative of its nearest
centroid (:meth:`teemesh.codebook.cluster.Clustering.assign`), whatever the
steps before it built. ``closed-loop`` (analysis by synthesis, the default):
the program is built with the codebook while its own records build the
reference in lockstep; at each step, of a few candidate records (the
representative of the nearest centroid and the ``candidates`` codebook records
whose feature rows are nearest the step's own record's), the one whose placed
vertices land nearest, in sum of squares, to where the reference puts them
is taken. A cap that came out too small is thus followed by records that
make up for it, instead of every later finger inheriting the error. Both
keep the program's selections, so the faces are those of the decomposed
mesh (SPEC.md section 11); only the ``E<k>`` change.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..geometry.records import centroid_tree, place_record
from ..tee import nodes
from ..tee.execute import Seed, build_steps

__all__ = ["ENCODINGS", "DEFAULT_CANDIDATES", "candidate_records", "closed_loop_extrusions"]

ENCODINGS = ("closed-loop", "nearest")
#: Codebook records tried per step by ``closed-loop``, besides the nearest centroid's representative.
#: On 60 hands (3 orders each, 6 test meshes, docs/benchmarks.md), test Chamfer at K = 96: 0.0237 with 4
#: candidates, 0.0217 with 16, 0.0213 with all 96 (0.0293 with none, which is ``nearest``).
DEFAULT_CANDIDATES = 16


def candidate_records(own: np.ndarray, codebook: np.ndarray, nearest: np.ndarray, m: int) -> np.ndarray:
    """Candidate codebook records for each own record.

    Parameters
    ----------
    own : (K_own, d) float64
        Feature rows of a program's own records.
    codebook : (K, d) float64
        Feature rows of the codebook records.
    nearest : (K_own,) int64
        The ``nearest`` encoding's choice for each own record.
    m : int
        Records nearest in feature space to add (``>= 0``).

    Returns
    -------
    (K_own, c) int64
        ``nearest`` first, then the ``min(m, K)`` nearest codebook rows by
        distance (ties: the lowest index); ``c = min(m, K) + 1``.
    """
    own = np.asarray(own, dtype=np.float64)
    codebook = np.asarray(codebook, dtype=np.float64)
    m = min(int(m), len(codebook))
    d = (codebook * codebook).sum(axis=1)[None, :] - 2.0 * own @ codebook.T
    order = np.argsort(d, axis=1, kind="stable")[:, :m]
    return np.hstack([np.asarray(nearest, dtype=np.int64)[:, None], order.astype(np.int64)])


def closed_loop_extrusions(program, records: list, seed: Seed, codebook: list, candidates: np.ndarray, *,
                           start: Seed | None = None, trees: dict | None = None):
    """Choose each step's codebook record by the reference it should reproduce.

    Parameters
    ----------
    program : Program
        A decomposed program, ``E<k>`` indexing ``records``.
    records : list of ExtrusionRecord
        Its own records.
    seed : Seed
        Its own seed; ``program`` built with ``records`` on it is the reference.
    codebook : list of ExtrusionRecord
    candidates : (len(records), c) int64
        Codebook indices tried for each own record (:func:`candidate_records`).
    start : Seed, optional
        What the rewritten program is built on (the family seed); ``seed`` by default.
        It must have the connectivity of ``seed``.
    trees : dict, optional
        Codebook index -> :func:`~teemesh.geometry.records.centroid_tree` of that record, filled as
        records are tried (pass one dict for every program of a codebook).

    Returns
    -------
    extrusions : (len(program.steps),) int64
        The codebook index chosen at each step.
    mesh : QuadMesh
        The program built with them on ``start``.

    Raises
    ------
    BuildError
        A step of the rewritten build fails.
    """
    reference = build_steps(program, records, seed)
    next(reference)
    chosen = np.zeros(len(program.steps), dtype=np.int64)
    trees = {} if trees is None else trees

    def tree(c: int):
        if c not in trees:
            trees[c] = centroid_tree(codebook[c].uv, codebook[c].triangles)
        return trees[c]

    def choose(i, placement):
        _, res = next(reference)
        goal = res.mesh.V[placement.target]
        cand = candidates[program.steps[i].extrusion]
        err = [float(((place_record(placement, codebook[c], tree(int(c))) - goal) ** 2).sum()) for c in cand]
        chosen[i] = cand[int(np.argmin(err))]
        return chosen[i]

    unpinned = replace(program, header=replace(program.header, seed=nodes.Seed("pillow")))   # start replaces it
    mesh = None
    for mesh, _ in build_steps(unpinned, codebook, start or seed, choose=choose):
        pass
    return chosen, mesh

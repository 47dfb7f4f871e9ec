"""Make the build cases of the TEE 1.1 conformance suite (SPEC.md section 8.5).

    python conformance/make_build_cases.py [--suite DIR]            # report what differs; exit 1 if anything does
    python conformance/make_build_cases.py [--suite DIR] --write    # (re)write the build cases and the manifest

Deterministic (fixed parameters and a seeded generator). It writes, under the suite:

- ``data/codebook-main.json`` and ``data/codebook-small.json``: codebooks (the JSON form of
  ``teemesh.geometry.records.records_to_json``) made of real records, ``record_extrusion`` of
  extrusions of the cube, the pillow and flat k x k patches of grid cubes, with straight,
  tapered, twisted, leaning and domed caps;
- ``data/seed-*.obj``: base meshes for ``%seed mesh`` programs;
- ``valid/geometry/<case>.tee`` and ``<case>.obj``, the mesh the reference builds (its vertex and
  face numbering is normative, SPEC.md 10.1);
- ``invalid/geometry/<case>.tee`` and ``<case>.json`` (``{"error": code}``, authored here, and
  checked against the reference);
- the build cases' ``codebook``, ``seed``, ``options`` and given ``statements`` in ``manifest.json`` (then the
  manifest is rebuilt with ``conformance/regenerate.py``'s ``regenerate``).

Selection loops are not typed in: each ``gp P<n> sv`` loop is computed from the remembered
extrusion's harmonic map in the reference executor, as the quantised (u, v) boundary of a chosen
disk of faces (``selection_boundary_uv`` + ``quantize_loop``; for a zoomed selection, after a
square frame loop around it, in the frame's window), and kept only if it selects exactly
those faces again (``select_faces`` on ``zoom_points``). Every valid case's mesh is checked to be FEQ.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "reference"))

import teemesh.tee.execute as execute  # noqa: E402
from teemesh.geometry.generic import ids_to_points, quantize_loop, window, zoom_points  # noqa: E402
from teemesh.geometry.records import record_extrusion, records_checksum  # noqa: E402
from teemesh.geometry.records import records_from_json, records_to_json  # noqa: E402
from teemesh.errors import NotDiskError  # noqa: E402
from teemesh.geometry.polygon import first_crossings  # noqa: E402
from teemesh.geometry.selection import points_in_loop, select_faces, selection_boundary_uv  # noqa: E402
from teemesh.vectors import circle_points, norm, rows_times  # noqa: E402
from teemesh.mesh.extrude import patch_boundary  # noqa: E402
from teemesh.mesh import QuadMesh, check_feq, cube, extrude, pillow  # noqa: E402
from teemesh.mesh.io import write_mesh  # noqa: E402
from teemesh.mesh.shapes import grid_box  # noqa: E402
from teemesh.tee import check  # noqa: E402
from teemesh.tee.checking import load_codebook, load_seed_mesh  # noqa: E402
from teemesh.tee.conformance import BUILD_CATEGORY, regenerate  # noqa: E402
from teemesh.tee.conformance_impl import protocol_build  # noqa: E402
from teemesh.tee.limits import Limits  # noqa: E402

SEED = 20240611
MANIFEST = "manifest.json"
DATA = "data"
CATEGORY = BUILD_CATEGORY              # "geometry"


# -- meshes ----------------------------------------------------------------------------

def top_faces(mesh: QuadMesh) -> np.ndarray:
    """Faces in the plane ``z = max z``, sorted by centre ``(y, x)``."""
    z = mesh.V[:, 2].max()
    top = np.flatnonzero(np.all(np.isclose(mesh.V[mesh.F][:, :, 2], z), axis=1))
    c = mesh.V[mesh.F[top]].mean(axis=1)
    return top[np.lexsort((np.round(c[:, 0], 9), np.round(c[:, 1], 9)))]


def block(mesh: QuadMesh, k: int, n: int, i0: int = 0, j0: int = 0) -> np.ndarray:
    """A ``k x k`` block of the top ``n x n`` grid starting at column ``i0``, row ``j0``."""
    top = top_faces(mesh).reshape(n, n)                 # [row (y), column (x)]
    return np.sort(top[j0:j0 + k, i0:i0 + k].ravel())


# -- records -----------------------------------------------------------------------------

def _normal(V, F):
    n = np.cross(V[F[:, 2]] - V[F[:, 0]], V[F[:, 3]] - V[F[:, 1]]).sum(axis=0)
    return n / norm(n)


def make_record(mesh: QuadMesh, faces, offset: float, *, scale: float = 1.0, angle: float = 0.0,
                lean=(0.0, 0.0, 0.0), dome: float = 0.0, jitter: float = 0.0, rng=None):
    """Extrude ``faces`` by ``offset``, reshape the cap, and record the extrusion.

    The cap is scaled by ``scale`` about its centre, rotated by ``angle`` (radians) about the
    patch normal, shifted by ``lean``, its interior vertices raised by ``dome`` times one minus
    their squared relative distance from the centre, and jittered by ``jitter`` (normal noise).
    """
    res = extrude(mesh, faces, offset=offset)
    V = res.mesh.V.copy()
    Fc = res.mesh.F[res.cap_faces]
    cap = np.unique(Fc)
    n = _normal(V, Fc)
    c = V[cap].mean(axis=0)
    K = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * rows_times(K, K.T)
    d = V[cap] - c
    V[cap] = c + scale * rows_times(d, R) + np.asarray(lean, dtype=np.float64)
    if dome:
        r2 = (d ** 2).sum(axis=1)
        V[cap] += dome * (1.0 - r2 / r2.max())[:, None] * n
    if jitter:
        V[cap] += jitter * rng.normal(size=(len(cap), 3))
    record, *_ = record_extrusion(res.mesh.copy_with(V), res.loop)
    return record


def codebooks(rng):
    """``{"main": [...], "small": [...]}``: lists of ``(description, record)``."""
    g2, g3 = grid_box(2), grid_box(3)
    main = [
        ("cube top, offset 0.5", make_record(cube(), [1], 0.5)),
        ("cube top, offset 1.0", make_record(cube(), [1], 1.0)),
        ("cube top, offset 0.6, tapered to 0.6", make_record(cube(), [1], 0.6, scale=0.6)),
        ("cube top, offset 0.5, twisted by 30 degrees", make_record(cube(), [1], 0.5, angle=np.pi / 6)),
        ("cube top, offset 0.8, tapered to 0.75, twisted by -20 degrees",
         make_record(cube(), [1], 0.8, scale=0.75, angle=-np.pi / 9)),
        ("pillow face 0, offset 0.4", make_record(pillow(), [0], 0.4)),
        ("2x2 grid cube, 2x2 top patch, offset 0.4", make_record(g2, block(g2, 2, 2), 0.4)),
        ("3x3 grid cube, 3x3 top patch, offset 0.5, tapered to 0.7",
         make_record(g3, block(g3, 3, 3), 0.5, scale=0.7)),
        ("3x3 grid cube, 2x2 corner patch, offset 0.6, twisted by 15 degrees",
         make_record(g3, block(g3, 2, 3), 0.6, angle=np.pi / 12)),
        ("3x3 grid cube, centre top face, offset 0.3", make_record(g3, block(g3, 1, 3, 1, 1), 0.3)),
        ("3x3 grid cube, 3x3 top patch, offset 0.3, domed by 0.25", make_record(g3, block(g3, 3, 3), 0.3, dome=0.25)),
        ("cube top, offset 0.5, leaning by (0.3, 0.1, 0)", make_record(cube(), [1], 0.5, lean=(0.3, 0.1, 0.0))),
        ("2x2 grid cube, 2x2 top patch, offset 0.5, jittered cap",
         make_record(g2, block(g2, 2, 2), 0.5, jitter=0.03, rng=rng)),
    ]
    small = main[:2]
    return {"main": main, "small": small}


def seed_meshes():
    """``{name: QuadMesh}`` of the base meshes written to ``data/seed-<name>.obj``."""
    g3 = grid_box(3)
    V = g3.V.copy()
    # a degenerate copy: one bottom vertex moved onto its neighbour (a zero-length edge)
    bottom = np.flatnonzero(np.isclose(V[:, 2], 0.0) & np.isclose(V[:, 1], 0.0))
    a, b = bottom[np.argsort(V[bottom, 0])][1:3]
    V[a] = V[b]
    # bottom interior vertices: a spike (cotangent map of the seed patch folds: mean-value
    # weights) and all four collapsed onto one point (zero-length edges: uniform weights)
    W = g3.V
    inner = np.flatnonzero(np.isclose(W[:, 2], 0) & (W[:, 0] > 0.1) & (W[:, 0] < 0.9) & (W[:, 1] > 0.1) & (W[:, 1] < 0.9))
    spiked, collapsed = W.copy(), W.copy()
    spiked[inner[0]] += [0.3, 0.3, -6.7]
    collapsed[inner] = [0.5, 0.5, 0.0]
    return {"grid3": g3, "box": grid_box(2, (2.0, 1.5, 1.0)), "degenerate": g3.copy_with(V),
            "spiked": g3.copy_with(spiked), "collapsed": g3.copy_with(collapsed)}, (int(a), int(b))


# -- programs ------------------------------------------------------------------------------

@dataclass
class Sel:
    """``gp P<n> sv`` the loop that selects the global faces ``faces`` of remembered extrusion ``n``."""

    n: int
    faces: tuple
    zoom: bool = False                  # one frame loop first (SPEC 11.2), the selecting loop in its window
    shape: str = "disk"                 # "disk": faces is a disk, the loop is its boundary; "keyhole": an
    #                                     annulus around the map's origin cut by a slit at angle 0; "star": the
    #                                     first seeded random star polygon whose centres inside are faces
    #                                     (both select faces that are not a disk: SPEC 11.1, regularisation)


@dataclass
class Step:
    """``Sel ... Sel tail`` (``tail`` is ``E<k>`` and maybe ``P<n> Re``), written on one line."""

    sels: list
    tail: str


@dataclass
class Spec:
    name: str
    valid: bool
    body: list                          # str and Step items
    seed: str = "cube"                  # cube, pillow, or a seed mesh name
    start: tuple = ()                   # %seed mesh faces
    ref: int = 0                        # %seed mesh ref
    codebook: str = "main"
    directive: bool = False             # write %codebook
    options: dict = field(default_factory=dict)
    error: str | None = None
    header: str | None = None           # a literal header (overrides seed/directive)
    seed_file: str | None = "auto"      # the seed file given to the build ("auto": the %seed mesh one)
    comment: str = ""
    version: str = "1.1"                # %TEE version: "1.0" selects in the harmonic map (SPEC 11.1)
    statements: tuple = ()              # SPEC.md statement ids; () keeps the manifest's


class Maker:
    """Computes selection loops and expected results with the reference executor."""

    def __init__(self, books, seeds):
        self.books = books               # name -> LoadedCodebook (read back from the written file)
        self.seeds = seeds               # name -> QuadMesh (read back from the written file)

    def header(self, spec: Spec) -> str:
        if spec.header is not None:
            return spec.header
        lines = [f"%TEE {spec.version}"]
        if spec.directive:
            cb = self.books[spec.codebook]
            lines.append(f"%codebook sha256:{cb.sha256} {cb.size}")
        if spec.seed in ("cube", "pillow"):
            lines.append(f"%seed {spec.seed}")
        else:
            sha = execute.mesh_checksum(self.seeds[spec.seed])
            lines.append(f"%seed mesh {sha} faces {' '.join(map(str, spec.start))} ref {spec.ref}")
        return "\n".join(lines) + "\n"

    def seed_mesh(self, spec: Spec):
        if spec.seed_file is None:
            return None
        name = spec.seed if spec.seed_file == "auto" else spec.seed_file
        return self.seeds.get(name)

    def memory(self, spec: Spec, text: str) -> dict:
        """The remembered extrusions after running the complete program ``text``."""
        res = check(text, codebook_size=self.books[spec.codebook].size)
        if not res.valid:
            raise SystemExit(f"{spec.name}: prefix is not valid: {[d.render() for d in res.diagnostics]}")
        got = []
        orig = execute.remember

        def spy(mesh, faces, ref, **kw):
            rem = orig(mesh, faces, ref, **kw)
            got.append(rem)
            return rem

        execute.remember = spy
        try:
            mesh = self.seed_mesh(spec)
            seed = execute.Seed(mesh, (), 0) if mesh is not None and spec.seed not in ("cube", "pillow") else None
            execute.build(res.program, self.books[spec.codebook].records, seed)
        finally:
            execute.remember = orig
        return dict(zip(res.remembered, got))

    @staticmethod
    def irregular_loop(spec: Spec, rem, local, shape: str) -> str:
        """Ids of a loop whose face centres inside are exactly ``local``, not a disk of the patch."""
        def selects(ids):
            if len(ids) < 3 or first_crossings(ids_to_points(ids), [len(ids)])[0] is not None:
                return False
            got = np.flatnonzero(points_in_loop(rem.uv_centres, ids_to_points(ids)))
            return np.array_equal(got, local)

        if shape == "keyhole":
            a, b = np.linspace(0.1, 2 * np.pi - 0.1, 200), np.linspace(2 * np.pi - 0.3, 0.3, 200)
            ids = quantize_loop(np.vstack([0.8 * circle_points(a), 0.2 * circle_points(b)]))
            found = selects(ids)
        else:
            rng = np.random.default_rng(SEED)
            for _ in range(20000):
                k = int(rng.integers(5, 10))
                c, ang, rad = rng.uniform(-0.5, 0.5, 2), np.sort(rng.uniform(0, 2 * np.pi, k)), rng.uniform(0.05, 1, k)
                ids = quantize_loop(np.clip(c + rad[:, None] * circle_points(ang), -0.99, 0.99))
                if found := selects(ids):
                    break
        if not found:
            raise SystemExit(f"{spec.name}: no {shape} loop selects exactly {rem.faces[local].tolist()}")
        try:
            patch_boundary(QuadMesh(np.c_[rem.uv, np.zeros(len(rem.uv))], rem.F, closed=False), local)
        except NotDiskError:
            return " ".join(map(str, ids))
        raise SystemExit(f"{spec.name}: faces {rem.faces[local].tolist()} are a disk: nothing to regularise")

    @staticmethod
    def loop(spec: Spec, rem, faces, zoom: bool = False, shape: str = "disk") -> str:
        faces = np.sort(np.asarray(faces, dtype=np.int64))
        local = np.searchsorted(rem.faces, faces)
        if not np.array_equal(rem.faces[np.minimum(local, len(rem.faces) - 1)], faces):
            raise SystemExit(f"{spec.name}: faces {faces} are not all in the remembered patch {rem.faces.tolist()}")
        if shape != "disk":
            return Maker.irregular_loop(spec, rem, local, shape)
        uv = selection_boundary_uv(rem.uv, rem.F, local, rem.uv_centres)
        loops = []
        c, r = np.zeros(2), 1.0
        if zoom:
            m = (uv.min(axis=0) + uv.max(axis=0)) / 2
            rho = float(np.linalg.norm(uv - m, axis=1).max())
            frame = quantize_loop(m + 1.5 * rho * np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]))
            loops.append(frame.tolist())
            c, r = window(ids_to_points(frame))
        loops.append(quantize_loop((uv - c) / r).tolist())
        back = select_faces(rem.uv, rem.F, zoom_points(loops), uv_centres=rem.uv_centres)
        if not np.array_equal(back, local):
            raise SystemExit(f"{spec.name}: the quantised loop of {faces.tolist()} selects {rem.faces[back].tolist()}")
        return " sv ".join(" ".join(map(str, ids)) for ids in loops)

    def text(self, spec: Spec) -> str:
        out = self.header(spec)
        if spec.comment:
            out = "".join(f"# {line}\n" for line in spec.comment.splitlines()) + out
        for item in spec.body:
            if isinstance(item, str):
                out += item
                continue
            memory = self.memory(spec, out) if item.sels else {}
            parts = [f"gp P{s.n} sv {self.loop(spec, memory[s.n], s.faces, s.zoom, s.shape)}" for s in item.sels]
            out += " ".join(parts + [item.tail]) + "\n"
        return out


def specs(seed_faces) -> list[Spec]:
    """Every build case. Face ids follow the engine's numbering (SPEC.md 10.1): the cube's faces are
    0..5 (1 the top, the start patch); an extrusion of a patch of a mesh with m faces and boundary
    length L adds the loop faces m..m+L-1, loop face m+k above boundary edge k, the boundary read
    from its lowest halfedge (for the cube's top, face 6 is above face 2, 7 above 3, 8 above 4, 9
    above 5)."""
    g3 = grid_box(3)
    top3 = top_faces(g3).reshape(3, 3)
    t = lambda i, j: int(top3[j, i])                    # noqa: E731  (column i, row j)
    block3 = tuple(sorted(top3.ravel().tolist()))
    c3 = t(1, 1)
    corner = int(np.flatnonzero((g3.V == [1.0, 1.0, 1.0]).all(axis=1))[0])     # top corner x=y=1
    box = grid_box(2, (2.0, 1.5, 1.0))
    topb = tuple(sorted(top_faces(box).tolist()))
    box_ref = int(np.flatnonzero((box.V == [0.0, 0.0, 1.0]).all(axis=1))[0])
    g3_ref = int(np.flatnonzero((g3.V == [0.0, 0.0, 1.0]).all(axis=1))[0])
    c3_ring = sorted(set(g3.F[c3].tolist()))
    c3_ref = c3_ring[0]
    far = int(np.flatnonzero((g3.V == [0.0, 0.0, 0.0]).all(axis=1))[0])       # not on any top face
    # the middle row of side faces of the 3x3 grid cube, on the side y = 0
    side_y0_mid = [int(f) for f in range(g3.n_faces)
                   if np.allclose(g3.V[g3.F[f], 1], 0.0) and 0.3 < g3.V[g3.F[f], 2].mean() < 0.7]
    # the loop face that extrusion 1 of the centre face puts above its edge shared with t(1, 0)
    shared = next(i for i in range(4) if {int(g3.F[c3, i]), int(g3.F[c3, (i + 1) % 4])} <= set(g3.F[t(1, 0)].tolist()))
    above = g3.n_faces + shared
    deg_a, deg_b = seed_faces
    deg_face = next(int(f) for f in range(g3.n_faces) if deg_a in g3.F[f] and deg_b in g3.F[f]
                    and np.allclose(g3.V[g3.F[f], 1], 0.0))
    S = Step
    V = lambda name, body, **kw: Spec(name, True, body, **kw)            # noqa: E731
    X = lambda name, error, body, **kw: Spec(name, False, body, error=error, **kw)  # noqa: E731
    return [
        # -- continuation chains on the built-in seeds
        V("cube-one-extrusion", ["E0\n"]),
        V("cube-chain", ["E0\nE1  # a longer one\nE11\n"], comment="continuations keep the cap's orientation"),
        V("cube-chain-tapered", ["E2 E2 E2\n"]),
        V("cube-chain-twisted", ["E3 E3\nE4\n"]),
        V("cube-chain-leaning", ["E11 E11 E3 E11\n"]),
        V("cube-grid-records", ["E6\n# records with interior domain vertices, on a one-face patch\nE7 E10\n"]),
        V("cube-jittered", ["E12 E0 E12\n"]),
        V("cube-codebook-directive", ["E8 E9\n"], directive=True),
        V("cube-long-chain", ["E0 E2 E3 E4\n\tE1 E11 E2 E8\n"]),
        V("pillow-one-extrusion", ["E5\n"], seed="pillow"),
        V("pillow-chain", ["E5 E0\nE3\n"], seed="pillow"),
        V("pillow-grid-records", ["E7 E2 E10\n"], seed="pillow", directive=True),
        # -- selections on remembered extrusions
        V("cube-select-cap", ["E0 P1 Re\n", S([Sel(1, (1,))], "E1")]),
        V("cube-select-loop-face", ["E0 P1 Re\n", S([Sel(1, (6,))], "E0"), "E2\n"]),
        V("cube-select-cap-and-loop-face", ["E1 P1 Re\n", S([Sel(1, (1, 7))], "E3 P2 Re"),
                                            S([Sel(2, (1,))], "E0")]),
        V("cube-select-loop-strip", ["E0 P1 Re\n", S([Sel(1, (6, 7, 8))], "E6")]),
        V("cube-select-twice", ["E4 P1 Re\n", S([Sel(1, (8,))], "E0 P2 Re"), S([Sel(2, (11,))], "E2"),
                                S([Sel(1, (6,))], "E3")]),
        # -- the seed patch P0: the seed minus its start patch
        V("cube-seed-bottom", ["E0\n", S([Sel(0, (0,))], "E2")]),
        V("cube-seed-side", ["E1\n# extrude a side of the seed\n", S([Sel(0, (3,))], "E3"), "E0\n"]),
        V("cube-seed-two-sides", ["E0\n", S([Sel(0, (2, 3))], "E6")]),
        V("pillow-seed-patch", ["E5\n", S([Sel(0, (1,))], "E0")], seed="pillow"),
        # -- unions of two selections
        V("cube-union-stacked", ["E0 P1 Re E1 P2 Re\n", S([Sel(1, (6,)), Sel(2, (10,))], "E0")]),
        V("cube-union-seed-and-loop", ["E0 P1 Re\n", S([Sel(0, (2,)), Sel(1, (6,))], "E2")]),
        V("cube-union-overlapping", ["E3 P1 Re\n", S([Sel(1, (1, 6)), Sel(1, (6, 7))], "E6")]),
        # -- zoom: a frame loop, then the selecting loop placed in its window (SPEC 11.2)
        V("cube-select-zoom", ["E0 P1 Re\n", S([Sel(1, (6,), zoom=True)], "E1")]),
        V("cube-union-zoom-and-plain", ["E0 P1 Re\n", S([Sel(0, (2,)), Sel(1, (6,), zoom=True)], "E2")]),
        V("mesh-grid3-zoom-sub-block", ["E7 P1 Re\n", S([Sel(1, (t(0, 0), t(1, 0)), zoom=True)], "E8")],
          seed="grid3", start=block3, ref=g3_ref),
        # -- %seed mesh with an external base mesh
        V("mesh-grid3-block", ["E7 E10\n"], seed="grid3", start=block3, ref=g3_ref, directive=True),
        V("mesh-grid3-one-face", ["E0 E3\n"], seed="grid3", start=(c3,), ref=c3_ref),
        V("mesh-grid3-sub-block", ["E7 P1 Re\n", S([Sel(1, (t(0, 0), t(1, 0), t(0, 1), t(1, 1)))], "E8 P2 Re"),
                                   S([Sel(2, (t(0, 0),))], "E0")],
          seed="grid3", start=block3, ref=g3_ref),
        V("mesh-grid3-row", ["E10 P1 Re\n", S([Sel(1, (t(0, 2), t(1, 2), t(2, 2)))], "E6")],
          seed="grid3", start=block3, ref=corner),
        V("mesh-grid3-seed-patch", ["E9\n", S([Sel(0, tuple(side_y0_mid[:2]))], "E6"), "E1\n"],
          seed="grid3", start=(c3,), ref=c3_ref),
        V("mesh-grid3-union", ["E9 P1 Re\n", S([Sel(0, (t(1, 0),)), Sel(1, (above,))], "E6")],
          seed="grid3", start=(c3,), ref=c3_ref),
        V("mesh-box", ["E6 E6\nE10\n"], seed="box", start=topb, ref=box_ref),
        # -- the injectivity fallback (SPEC 10.3) in the seed patch's map
        V("mesh-spiked-seed-mean-value", ["E0\n", S([Sel(0, (side_y0_mid[0],))], "E2")],
          seed="spiked", start=(c3,), ref=c3_ref),
        V("mesh-collapsed-seed-uniform", ["E0\n", S([Sel(0, (side_y0_mid[0],))], "E2")],
          seed="collapsed", start=(c3,), ref=c3_ref),
        # -- regularisation (SPEC 11.1): loops that are slightly off still select a disk
        V("cube-select-no-centre-nearest", ["E0 P1 Re\ngp P1 sv 3721 3722 3481 E0\n"],
          comment="a sliver at the rim encloses no face centre: the face nearest its vertex centroid"),
        V("cube-seed-select-no-centre-nearest", ["E0\ngp P0 sv 3721 3722 3481 E1\n"]),
        V("cube-zoom-no-centre-nearest", ["E0 P1 Re\ngp P1 sv 3721 3722 3481 sv 1 3 5 E0\n"],
          comment="the frame is a small triangle at the rim; the zoomed loop lies between face centres"),
        V("cube-select-two-faces-lowest", ["E0 P1 Re\n", S([Sel(1, (6, 8), shape="star")], "E1")],
          comment="two opposite loop faces: equal components, the one with the lowest face id"),
        V("cube-seed-select-ring-filled", ["E0\n", S([Sel(0, (2, 3, 4, 5), shape="keyhole")], "E2")],
          comment="the four sides without the bottom: the hole is filled"),
        V("mesh-grid3-select-largest", ["E7 P1 Re\n", S([Sel(1, (45, 49, 50, 52, 53), shape="star")], "E0")],
          seed="grid3", start=block3, ref=g3_ref,
          comment="a face and a piece of four: the largest component, although it lacks the lowest id"),
        V("cube-union-disjoint-lowest", ["E0 P1 Re\n", S([Sel(0, (0,)), Sel(1, (1,))], "E0")],
          comment="a union of two separate faces: the one with the lowest id"),
        V("cube-union-opposite-lowest", ["E0 P1 Re\n", S([Sel(1, (6,)), Sel(1, (8,))], "E0")]),
        V("cube-union-ring-filled", ["E0 P1 Re\n", S([Sel(1, (6, 7)), Sel(1, (8, 9))], "E3")],
          comment="a ring of loop faces around the cap: the cap, a hole of the union, is filled"),
        V("cube-reextruded-stored-faces", ["E0 P1 Re\n", S([Sel(1, (1,))], "E0"),
                                           S([Sel(1, (1, 6)), Sel(1, (7,))], "E2")],
          comment="the cap was extruded again; in the faces stored with P1 it still meets face 6, so the "
                  "first selection stays a disk (SPEC 11.3 rule 2) and the union keeps faces 6 and 7",
          statements=("S-11.1-2", "S-11.3-1")),
        V("cube-union-reference-second", ["E0 P1 Re E0 P2 Re\n", S([Sel(1, (6,)), Sel(2, (1,))], "E0")],
          comment="the first selection's face is dropped: the reference vertex comes from the second"),
        # -- a %TEE 1.0 selection in the map of the remembered positions, not smoothed (SPEC 10.3, 10.6)
        V("v10-unsmoothed-twisted-cap", ["E1 P1 Re\n", S([Sel(1, (1, 7))], "E3 P2 Re"), S([Sel(2, (1, 7))], "E2")], version="1.0",
          comment="%TEE 1.0: the map of P2 is of its twisted positions, not smoothed (smoothed, the "
                  "second selection picks other faces)",
          statements=("S-4-6", "S-10.3-1", "S-11.1-2")),
        # -- invalid: executor faults
        X("union-covers-whole-mesh", "TEE-E091",
          ["E0 P1 Re\n", S([Sel(0, (0, 2, 3, 4, 5)), Sel(1, (1, 6, 7, 8, 9))], "E0")]),
        X("degenerate-base-patch", "TEE-E092", ["E0\n", S([Sel(0, (deg_face,))], "E0")],
          seed="degenerate", start=(c3,), ref=c3_ref),
        X("seed-checksum-mismatch", "TEE-E094", ["E0\n"], seed="grid3", start=(c3,), ref=c3_ref, seed_file="box"),
        X("seed-mesh-not-given", "TEE-E094", ["E0\n"], seed="grid3", start=(c3,), ref=c3_ref, seed_file=None),
        X("seed-start-not-a-disk", "TEE-E094", ["E0\n"], seed="grid3", start=(t(0, 0), t(2, 2)), ref=g3_ref),
        X("seed-ref-not-on-boundary", "TEE-E094", ["E0\n"], seed="grid3", start=(c3,), ref=far),
        X("codebook-too-small", "TEE-E060", ["E0 E1 E5\n"], codebook="small"),
        X("too-many-faces", "TEE-E084", ["E0 E0 E0\n"], options={"max_output_faces": 12}),
        X("too-much-work", "TEE-E086", ["E0 E0 E0\n"], options={"max_build_work": 20},
          statements=("S-6-1", "S-6-2", "S-14-1")),
        X("result-not-feq", "TEE-E095", ["# no extrusion: the result is the pillow, which is not FEQ\n"],
          seed="pillow"),
        X("codebook-checksum-mismatch", "TEE-E034", ["E0\n"],
          header="%TEE 1.1\n%codebook sha256:" + "0" * 64 + " 13\n%seed cube\n"),
    ]


def tee10_specs(all_specs) -> list[Spec]:
    """``tee10-<name>``: the valid cases with selections as ``%TEE 1.0`` files, which keep selecting in
    the harmonic map of the remembered patch's positions (SPEC.md 11.1), the fallback cases included."""
    out = []
    for spec in all_specs:
        if spec.valid and spec.version != "1.0" and any(isinstance(item, Step) or "gp" in item for item in spec.body):
            extra = ("S-4-6", "S-10.3-1") if spec.statements else ()
            out.append(Spec(**{**spec.__dict__, "name": f"tee10-{spec.name}", "version": "1.0",
                               "statements": tuple(sorted({*spec.statements, *extra}))}))
    return out


# -- writing -----------------------------------------------------------------------------------

def generate(root: Path) -> dict:
    """Write every build case and data file under ``root``; return the manifest fields per case."""
    rng = np.random.default_rng(SEED)
    data = root / DATA
    data.mkdir(parents=True, exist_ok=True)
    books = {}
    for name, recs in codebooks(rng).items():
        path = data / f"codebook-{name}.json"
        path.write_text(records_to_json([r for _, r in recs]) + "\n", encoding="utf-8")
        books[name] = load_codebook(path)
        assert books[name].sha256 == records_checksum([r for _, r in recs]).removeprefix("sha256:")
    meshes, seed_faces = seed_meshes()
    seeds = {}
    for name, mesh in meshes.items():
        path = data / f"seed-{name}.obj"
        write_mesh(path, mesh.V, mesh.F, overwrite=True)
        seeds[name] = load_seed_mesh(path)
        assert np.array_equal(seeds[name].V, mesh.V) and np.array_equal(seeds[name].F, mesh.F)
    maker = Maker(books, seeds)
    fields = {}
    names = set()
    cases = specs(seed_faces)
    for spec in cases + tee10_specs(cases):
        assert spec.name not in names, spec.name
        names.add(spec.name)
        kind = "valid" if spec.valid else "invalid"
        folder = root / kind / CATEGORY
        folder.mkdir(parents=True, exist_ok=True)
        text = maker.text(spec)
        (folder / f"{spec.name}.tee").write_text(text, encoding="utf-8")
        out, mesh = protocol_build(text.encode(), books[spec.codebook], maker.seed_mesh(spec),
                                   limits=Limits(**spec.options))
        if spec.valid:
            if mesh is None:
                raise SystemExit(f"{spec.name}: the reference cannot build it: {out['diagnostics']}")
            assert check_feq(mesh.V, mesh.F).feq
            write_mesh(folder / f"{spec.name}.obj", mesh.V, mesh.F, overwrite=True)
        else:
            if spec.error not in out["codes"]:
                raise SystemExit(f"{spec.name}: the reference reports {out['diagnostics']}, not {spec.error}")
            (folder / f"{spec.name}.json").write_text(json.dumps({"error": spec.error}) + "\n", encoding="utf-8")
        entry = {"codebook": f"{DATA}/codebook-{spec.codebook}.json"}
        seed_name = spec.seed if spec.seed_file == "auto" else spec.seed_file
        if spec.seed not in ("cube", "pillow") and seed_name is not None:
            entry["seed"] = f"{DATA}/seed-{seed_name}.obj"
        if spec.options:
            entry["options"] = dict(spec.options)
        if spec.statements:
            entry["statements"] = list(spec.statements)
        fields[f"{kind}/{CATEGORY}/{spec.name}"] = entry
    return fields


def _files(root: Path) -> dict:
    out = {}
    for sub in (DATA, f"valid/{CATEGORY}", f"invalid/{CATEGORY}"):
        for p in sorted((root / sub).glob("*")) if (root / sub).is_dir() else []:
            if p.is_file():
                out[str(p.relative_to(root))] = p.read_bytes()
    return out


#: How far a coordinate made here may be from the stored one (relative to ``max(1, |x|)``): the
#: harmonic maps' SuperLU calls BLAS, whose kernel OpenBLAS picks by the CPU, so another machine
#: can round the last bits differently (``np.linalg`` is not used; SPEC.md section 10.1).
FLOAT_TOLERANCE = 1e-9
_FLOAT = re.compile(rb"-?(?:\d+\.\d*(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)")
_TAG = re.compile(rb"sha256:[0-9a-f]{64}")


def _numbers_close(old: bytes, new: bytes) -> bool:
    """Whether two files are the same text (checksums included) but for floating-point literals
    within :data:`FLOAT_TOLERANCE`."""
    if _TAG.findall(old) != _TAG.findall(new):
        return False
    old, new = b"#".join(_TAG.split(old)), b"#".join(_TAG.split(new))
    if _FLOAT.sub(b"#", old) != _FLOAT.sub(b"#", new):
        return False
    a = np.array([float(x) for x in _FLOAT.findall(old)])
    b = np.array([float(x) for x in _FLOAT.findall(new)])
    return bool((np.abs(a - b) <= FLOAT_TOLERANCE * np.maximum(1.0, np.abs(a))).all())


def differing(old: dict, new: dict) -> list[str]:
    """Paths of ``new`` (path -> bytes) that ``old`` lacks or holds otherwise: not the same bytes, nor
    the same within :data:`FLOAT_TOLERANCE` -- where a codebook differs only so, the TEE files may
    name it by its new checksum (``%codebook sha256:...``) in place of the stored one's."""
    tags = {}
    for p in sorted(new):
        if p.startswith(DATA + "/") and p.endswith(".json") and old.get(p) not in (None, new[p]) \
                and _numbers_close(old[p], new[p]):
            tags[records_checksum(records_from_json(new[p].decode())).encode()] = \
                records_checksum(records_from_json(old[p].decode())).encode()
    out = []
    for p in sorted(new):
        if old.get(p) == new[p]:
            continue
        text = _TAG.sub(lambda m: tags.get(m.group(0), m.group(0)), new[p])
        if p not in old or not _numbers_close(old[p], text):
            out.append(p)
    return out


def _merged_manifest(suite: Path, fields: dict) -> dict:
    manifest = json.loads((suite / MANIFEST).read_text(encoding="utf-8"))
    cases = [c for c in manifest["cases"] if c.get("category") != CATEGORY or c["name"] in fields]
    known = {c["name"] for c in cases}
    for name, entry in fields.items():
        if name not in known:
            kind = name.split("/")[0]
            suffix = ".obj" if kind == "valid" else ".json"
            cases.append({"name": name, "category": CATEGORY, "path": name + ".tee", "expected": name + suffix,
                          "valid": kind == "valid", "mode": "build", "statements": []})
    for c in cases:
        if c["name"] in fields:
            for key in ("codebook", "seed", "options"):
                c.pop(key, None)
            c.update(fields[c["name"]])
    manifest["cases"] = cases
    return manifest


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="write the files")
    parser.add_argument("--suite", type=Path, default=HERE / "tee-1.1")
    args = parser.parse_args(argv)
    suite = args.suite
    with tempfile.TemporaryDirectory(prefix="tee-build-cases-") as tmp:
        tmp = Path(tmp)
        fields = generate(tmp)
        new = _files(tmp)
        old = _files(suite)
        problems = [f"{p}: differs" for p in differing(old, new)]
        problems += [f"{p}: not made by this script" for p in sorted(set(old) - set(new))]
        manifest = _merged_manifest(suite, fields)
        current = json.loads((suite / MANIFEST).read_text(encoding="utf-8"))
        if args.write:
            for p, content in new.items():
                (suite / p).parent.mkdir(parents=True, exist_ok=True)
                if old.get(p) != content:
                    shutil.copyfile(tmp / p, suite / p)
            (suite / MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n", encoding="utf-8")
            problems = [p for p in problems if p.endswith("not made by this script")]
            problems += regenerate(suite, write=True)
        else:
            if manifest != current:
                problems.append("manifest.json: build cases' codebook, seed or options differ")
            problems += [p for p in regenerate(suite, write=False) if f"/{CATEGORY}/" in p or "manifest" in p]
    n_valid = sum(1 for n in fields if n.startswith("valid/"))
    for p in problems:
        print(p)
    print(f"{n_valid} valid and {len(fields) - n_valid} invalid build cases; "
          + ("ok" if not problems else f"{len(problems)} problem(s)"))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

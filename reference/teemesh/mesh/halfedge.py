"""Quad mesh with flat halfedge arrays.

Halfedge ``h = 4*f + i`` runs from ``F[f, i]`` to ``F[f, (i + 1) % 4]``, so
``next``, ``prev``, ``face`` and ``opposite`` (the other sleeper-side
halfedge of the same quad) are index arithmetic; only ``twin`` is stored.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components

from ..arrays import as_vertices
from ..errors import InvalidMeshError

__all__ = ["QuadMesh", "next_he", "prev_he", "opposite_he", "graph_components", "cycle_components"]


def next_he(h: np.ndarray) -> np.ndarray:
    """Next halfedge in the same quad. ``h`` : non-negative int array."""
    return (h & ~3) | ((h + 1) & 3)


def prev_he(h: np.ndarray) -> np.ndarray:
    """Previous halfedge in the same quad."""
    return (h & ~3) | ((h + 3) & 3)


def opposite_he(h: np.ndarray) -> np.ndarray:
    """Halfedge on the opposite side of the same quad (``i -> i + 2``)."""
    return h ^ 2


#: Up to this many nodes :func:`graph_components` hooks roots in NumPy instead of calling SciPy
#: (whose set-up costs more than the search on small graphs).
_SMALL_GRAPH = 1024


def graph_components(n: int, a: np.ndarray, b: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of the graph on ``n`` nodes with edges ``a[i]-b[i]`` (``a``, ``b``:
    ``(e,) int``): ``(count, (n,) int32 labels)``, components numbered by their lowest node (as
    SciPy numbers them)."""
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    if n <= _SMALL_GRAPH:
        root = np.arange(n, dtype=np.int64)
        for _ in range(32):                      # each round hooks every larger root to a smaller one
            ra, rb = root[a], root[b]
            cut = ra != rb
            if not cut.any():
                count, label = np.unique(root, return_inverse=True)
                return len(count), label.astype(np.int32)
            np.minimum.at(root, np.maximum(ra[cut], rb[cut]), np.minimum(ra[cut], rb[cut]))
            while True:                          # pointer jumping: every node to its root
                up = root[root]
                if np.array_equal(up, root):
                    break
                root = up
    g = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n)).tocsr()
    return connected_components(g, directed=False)


def cycle_components(succ: np.ndarray) -> tuple[int, np.ndarray]:
    """Components of a graph in which node ``i`` points to every ``succ[i, :]``.

    ``succ : (n, k) int`` (or ``(n,)``). Precondition: the graph is symmetric
    (``j`` in ``succ[i]`` iff ``i`` in ``succ[j]``) or a permutation, so that its
    strong components are its components; then the CSR matrix is built
    directly (fixed row length) and never transposed.
    """
    succ = succ.reshape(len(succ), -1)
    n, k = succ.shape
    # scipy's strong-components search does not terminate on a row that lists
    # a column twice (non-canonical CSR); a repeat becomes a harmless self-loop.
    dups = [(succ[:, j, None] == succ[:, :j]).any(axis=1) for j in range(1, k)]
    if any(d.any() for d in dups):
        succ = succ.copy()
        me = np.arange(n)
        for j, dup in enumerate(dups, start=1):
            succ[dup, j] = me[dup]
    itype = np.int32 if n * k < 2**31 else np.int64
    g = csr_matrix((np.ones(n * k), succ.ravel().astype(itype), np.arange(0, n * k + 1, k, dtype=itype)),
                   shape=(n, n))
    return connected_components(g, directed=True, connection="strong")


class QuadMesh:
    """An edge-manifold, consistently oriented quad mesh.

    Parameters
    ----------
    V : (n, 3) float64
        Vertex positions.
    F : (m, 4) int
        Quad corners, counter-clockwise seen from outside. Rows padded with
        ``-1`` (as returned by :func:`teemesh.mesh.io.read_mesh` for mixed
        polygons) are reported as ``not_quad``.
    closed : bool
        Require every edge to have two faces (default). With ``False``
        boundary halfedges get ``twin == -1``.

    Raises
    ------
    InvalidMeshError
        With ``kind`` one of ``bad_array``, ``not_quad``, ``bad_index``,
        ``degenerate_face``, ``isolated_vertex``, ``non_manifold_edge``,
        ``inconsistent_orientation``, ``open_boundary``,
        ``non_manifold_vertex``, and ``where`` naming the face, edge or vertex.

    Attributes
    ----------
    V : (n, 3) float64
    F : (m, 4) int64
    twin : (4m,) int64
        Opposite halfedge across the edge; ``-1`` on a boundary.
    he_edge : (4m,) int64
        Undirected edge id of each halfedge.
    edges : (e, 2) int64
        Edge endpoints, ``edges[k, 0] < edges[k, 1]``.
    """

    def __init__(self, V, F, *, closed: bool = True):
        V = as_vertices(V)
        F = np.asarray(F)
        if F.ndim != 2 or (F.size and not np.issubdtype(F.dtype, np.integer)):
            raise InvalidMeshError("bad_array", f"F must be an (m, 4) int array, got shape {F.shape} ({F.dtype})")
        F = np.ascontiguousarray(F, dtype=np.int64)
        n, m = len(V), len(F)
        if m == 0:
            raise InvalidMeshError("bad_array", "the mesh has no faces")
        if F.shape[1] != 4 or (F < 0).any():
            degree = (F >= 0).sum(axis=1)
            bad = int(np.flatnonzero(degree != 4)[0]) if (degree != 4).any() else 0
            raise InvalidMeshError("not_quad", f"face {bad} has {int(degree[bad])} vertices, expected 4",
                                   where={"face": bad, "degree": int(degree[bad])},
                                   hint="teemesh works on pure quad meshes")
        if (F >= n).any():
            bad = int(np.flatnonzero((F >= n).any(axis=1))[0])
            raise InvalidMeshError("bad_index", f"face {bad} refers to vertex {int(F[bad].max())}, but there are {n} vertices",
                                   where={"face": bad})
        dup = np.zeros(m, dtype=bool)
        for i, j in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)):
            dup |= F[:, i] == F[:, j]
        if dup.any():
            bad = int(np.flatnonzero(dup)[0])
            raise InvalidMeshError("degenerate_face", f"face {bad} repeats a vertex: {F[bad].tolist()}",
                                   where={"face": bad, "vertices": F[bad].tolist()})
        used = np.zeros(n, dtype=bool)
        used[F.ravel()] = True
        if not used.all():
            bad = int(np.flatnonzero(~used)[0])
            raise InvalidMeshError("isolated_vertex", f"vertex {bad} belongs to no face", where={"vertex": bad},
                                   hint="remove unreferenced vertices")
        self.V, self.F, self.closed = V, F, closed
        self._he_edge = self._edges = None
        self._build_twins(n, m)
        self._face_components = None
        self._pass_loops = None
        self._memo = None
        if closed:
            # Splitting every non-manifold vertex into its fans gives closed surfaces,
            # each with Euler characteristic <= 2, and one more vertex per extra fan;
            # so chi == 2 * components proves there is no non-manifold vertex.
            ncomp, _ = self.face_components()
            if self.euler_characteristic != 2 * ncomp:
                self._check_vertex_fans(n)
        else:
            self._check_vertex_fans(n)

    @classmethod
    def from_twins(cls, V: np.ndarray, F: np.ndarray, twin: np.ndarray, components=None) -> "QuadMesh":
        """A closed mesh from arrays already known to be valid (no validation), for operations that
        update the connectivity locally (:func:`teemesh.mesh.extrude`).

        Parameters
        ----------
        V : (n, 3) float64
        F : (m, 4) int64
        twin : (4m,) int64
            As :attr:`twin`; the caller guarantees it is the twin of ``F``.
        components : (int, (m,) labels), optional
            :meth:`face_components`, when known.
        """
        mesh = object.__new__(cls)
        mesh.V = np.ascontiguousarray(V, dtype=np.float64)
        mesh.F = np.ascontiguousarray(F, dtype=np.int64)
        mesh.closed, mesh.twin = True, np.asarray(twin, dtype=np.int64)
        mesh._he_edge = mesh._edges = None
        mesh._face_components, mesh._pass_loops, mesh._memo = components, None, None
        return mesh

    # -- construction -------------------------------------------------------
    def _build_twins(self, n: int, m: int) -> None:
        if not (self.closed and self._build_twins_closed(n, m)):
            self._build_twins_sorted(n, m)

    def _build_twins_closed(self, n: int, m: int) -> bool:
        """Fast path for a valid closed mesh: CSR counting sort, no comparison sort.

        Returns ``False`` (leaving nothing set) when the mesh is not a closed,
        consistently oriented, edge-manifold mesh; the general path then
        finds and reports the fault.
        """
        h = np.arange(4 * m, dtype=np.int64)
        A = csr_matrix((h, (self.F.ravel(), self.F[:, [1, 2, 3, 0]].ravel())), shape=(n, n))
        if A.nnz != 4 * m:                       # a directed edge used twice
            return False
        B = A.T.tocsr()                          # csr_tocsc writes each row's columns in order
        B.has_sorted_indices = True
        A.sort_indices()
        if not (np.array_equal(A.indptr, B.indptr) and np.array_equal(A.indices, B.indices)):
            return False                         # some edge has a single direction: open
        twin = np.empty(4 * m, dtype=np.int64)
        twin[A.data] = B.data
        self.twin = twin
        return True

    def _build_twins_sorted(self, n: int, m: int) -> None:
        tail = self.F.ravel()
        head = self.F[:, [1, 2, 3, 0]].ravel()
        lo, hi = np.minimum(tail, head), np.maximum(tail, head)
        key = lo * n + hi
        order = np.argsort(key)
        sk = key[order]
        is_start = np.empty(len(sk), dtype=bool)
        is_start[0] = True
        np.not_equal(sk[1:], sk[:-1], out=is_start[1:])
        start = np.flatnonzero(is_start)
        count = np.diff(np.r_[start, len(sk)])

        def edge_where(run: int) -> dict:
            h = order[start[run]:start[run] + count[run]]
            return {"edge": [int(lo[h[0]]), int(hi[h[0]])], "faces": sorted(int(x) for x in h // 4)}

        if (count > 2).any():
            run = int(np.flatnonzero(count > 2)[0])
            w = edge_where(run)
            raise InvalidMeshError("non_manifold_edge", f"edge {w['edge']} is shared by {int(count[run])} faces {w['faces']}",
                                   where=w)
        pair = np.flatnonzero(count == 2)
        h0, h1 = order[start[pair]], order[start[pair] + 1]
        same = tail[h0] == tail[h1]
        if same.any():
            run = int(pair[np.flatnonzero(same)[0]])
            w = edge_where(run)
            raise InvalidMeshError("inconsistent_orientation",
                                   f"edge {w['edge']} is traversed in the same direction by faces {w['faces']}",
                                   where=w, hint="orient all faces consistently (counter-clockwise seen from outside)")
        if self.closed and (count == 1).any():
            run = int(np.flatnonzero(count == 1)[0])
            w = edge_where(run)
            raise InvalidMeshError("open_boundary", f"edge {w['edge']} has only one face ({w['faces'][0]})", where=w,
                                   hint="a closed mesh is required")
        twin = np.full(4 * m, -1, dtype=np.int64)
        twin[h0], twin[h1] = h1, h0
        he_edge = np.empty(4 * m, dtype=np.int64)
        he_edge[order] = np.cumsum(is_start) - 1
        self.twin = twin
        first = order[start]
        self._he_edge, self._edges = he_edge, np.stack([lo[first], hi[first]], axis=1)

    def _check_vertex_fans(self, n: int) -> None:
        """Each vertex's faces must form one fan (disk, or half-disk on a boundary)."""
        if self.closed:
            # next outgoing halfedge around the same vertex: a permutation
            ncomp, label = cycle_components(next_he(self.twin))
        else:
            h = np.flatnonzero(self.twin >= 0)
            ncomp, label = graph_components(4 * len(self.F), h, next_he(self.twin[h]))
        tail = self.F.ravel()
        pairs = np.unique(np.stack([tail, label], axis=1), axis=0) if ncomp != n else None
        if pairs is not None:
            fans = np.bincount(pairs[:, 0], minlength=n)
            bad = int(np.flatnonzero(fans > 1)[0])
            raise InvalidMeshError("non_manifold_vertex",
                                   f"the faces around vertex {bad} form {int(fans[bad])} separate fans",
                                   where={"vertex": bad, "faces": sorted(int(x) for x in np.flatnonzero((self.F == bad).any(axis=1)))})

    # -- queries ------------------------------------------------------------
    @property
    def n_vertices(self) -> int:
        return len(self.V)

    @property
    def n_faces(self) -> int:
        return len(self.F)

    @property
    def n_edges(self) -> int:
        if self._edges is None and self.closed:
            return 2 * self.n_faces
        return len(self.edges)

    def _edge_ids(self) -> None:
        """Number the edges by ``(lo, hi)`` from the twins (a closed mesh of the fast path, or of
        :meth:`from_twins`: one halfedge per edge runs from its lower end)."""
        tail, head = self.F.ravel(), self.F[:, [1, 2, 3, 0]].ravel()
        up = np.flatnonzero(tail < head)
        up = up[np.lexsort((head[up], tail[up]))]
        ids = np.arange(len(up), dtype=np.int64)
        he_edge = np.empty(len(tail), dtype=np.int64)
        he_edge[up] = ids
        he_edge[self.twin[up]] = ids
        self._he_edge, self._edges = he_edge, np.stack([tail[up], head[up]], axis=1)

    @property
    def he_edge(self) -> np.ndarray:
        """``(4m,) int64``: the undirected edge id of each halfedge."""
        if self._he_edge is None:
            self._edge_ids()
        return self._he_edge

    @property
    def edges(self) -> np.ndarray:
        """``(e, 2) int64`` edge endpoints, ``edges[k, 0] < edges[k, 1]``, ordered by ``(lo, hi)``."""
        if self._edges is None:
            self._edge_ids()
        return self._edges

    @property
    def euler_characteristic(self) -> int:
        return self.n_vertices - self.n_edges + self.n_faces

    def tail(self, h: np.ndarray) -> np.ndarray:
        """Start vertex of halfedges ``h``."""
        return self.F.ravel()[h]

    def head(self, h: np.ndarray) -> np.ndarray:
        """End vertex of halfedges ``h``."""
        return self.F.ravel()[next_he(h)]

    def face_components(self) -> tuple[int, np.ndarray]:
        """Edge-connected components of faces: ``(count, (m,) int32 labels)`` (cached).

        On a closed mesh two faces across an edge share the loop that crosses
        it, so the components come from the small graph joining the two loops
        of each face.
        """
        if self._face_components is None:
            if self.closed:
                fl = self.pass_loops().reshape(-1, 2)
                ncomp, comp = graph_components(int(fl.max()) + 1, fl[:, 0], fl[:, 1])
                self._face_components = (ncomp, comp[fl[:, 0]])
            else:
                adj = self.face_adjacency()
                self._face_components = cycle_components(np.where(adj >= 0, adj, np.arange(len(adj))[:, None]))
        return self._face_components

    def connectivity_memo(self) -> dict:
        """A dict kept with this mesh's connectivity (and shared with its :meth:`copy_with` copies), in
        which functions of the connectivity alone keep recent results (each bounds its own entries)."""
        if self._memo is None:
            self._memo = {}
        return self._memo

    def pass_loops(self) -> np.ndarray:
        """``(2m,) int64``: the face loop of each pass ``2f + d`` (closed meshes; cached).

        Pass ``2f + d`` crosses face ``f`` through its halfedges ``4f + d`` and
        ``4f + d + 2``. Loops are numbered in the order of their first pass.
        """
        if self._pass_loops is None:
            m = self.n_faces
            t = self.twin.reshape(m, 4)
            across = ((t >> 2) << 1) | (t & 1)        # the pass across each halfedge
            _, label = cycle_components(np.stack([across[:, :2], across[:, 2:]], axis=2).reshape(2 * m, 2))
            k = int(label.max()) + 1
            first = np.full(k, 2 * m, dtype=np.int64)
            np.minimum.at(first, label, np.arange(2 * m))
            rank = np.empty(k, dtype=np.int64)
            rank[np.argsort(first)] = np.arange(k)
            self._pass_loops = rank[label]
        return self._pass_loops

    def face_adjacency(self) -> np.ndarray:
        """``(m, 4) int64``: the face across each halfedge, ``-1`` on a boundary."""
        adj = np.where(self.twin >= 0, self.twin // 4, -1)
        return adj.reshape(-1, 4)

    def boundary_cycles(self) -> list[np.ndarray]:
        """The boundary of an open mesh as cycles of vertices, each following its boundary halfedges
        (the faces on the left) from its lowest vertex; cycles ordered by that vertex. ``[]`` when
        closed. ``O(b log b)`` for ``b`` boundary halfedges (edge-manifold with single vertex fans,
        as the constructor checks, so every boundary vertex has one boundary successor).

        Returns
        -------
        list of (k,) int64
        """
        h = np.flatnonzero(self.twin < 0)
        tail = self.F.ravel()[h]
        succ = dict(zip(tail.tolist(), self.F.ravel()[next_he(h)].tolist()))
        out, seen = [], set()
        for v in np.sort(tail).tolist():
            if v in seen:
                continue
            cyc = [v]
            w = succ[v]
            while w != v:
                cyc.append(w)
                w = succ[w]
            seen.update(cyc)
            out.append(np.array(cyc, dtype=np.int64))
        return out

    def copy_with(self, V=None) -> "QuadMesh":
        """Same connectivity, new positions ``V (n, 3)`` (no re-validation)."""
        other = object.__new__(QuadMesh)
        other.__dict__.update(self.__dict__)
        other.V = self.V.copy() if V is None else np.ascontiguousarray(V, dtype=np.float64)
        if other.V.shape != self.V.shape:
            raise InvalidMeshError("bad_array", f"V must have shape {self.V.shape}, got {other.V.shape}")
        return other

    def __repr__(self) -> str:
        return f"QuadMesh(vertices={self.n_vertices}, edges={self.n_edges}, faces={self.n_faces})"

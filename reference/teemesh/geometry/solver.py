"""The discrete Dirichlet problem ``L_II x_I = -L_IB x_B``: one factorisation, many right-hand sides.

Solvers. ``"splu"`` is SuperLU (:func:`scipy.sparse.linalg.splu` with
``permc_spec="MMD_AT_PLUS_A"`` and ``diag_pivot_thresh=0``: the interior
systems are symmetric positive definite or, for mean-value weights,
diagonally dominant M-matrices, so no pivoting is needed; ~2x faster than the
default COLAMD) on the system renumbered in reverse Cuthill-McKee order
(:class:`OrderedLU`: SuperLU's minimum-degree ordering takes time that explodes
with a scattered numbering, as a mesh's patches have). ``"cholmod"`` is CHOLMOD from scikit-sparse, the optional
accelerator (symmetric weights only; mean-value systems always use SuperLU).
``"auto"`` uses CHOLMOD when ``sksparse.cholmod`` imports and the system is
symmetric, else SuperLU. The default is ``"splu"``, the reference: its
results (bit for bit) do not depend on which optional packages are
installed; CHOLMOD is opt-in. The two agree to rounding (~1e-13).

Static condensation. Face centres are an independent set of interior
vertices (no two are adjacent), so their rows can be eliminated exactly
before factoring: ``S = A_KK - A_KE D_E^-1 A_EK`` with ``D_E`` diagonal. This
halves the system of a centre-split quad patch; :class:`HarmonicSolver` does
it for the ids passed as ``eliminate``. The result equals the full solve up
to rounding (~1e-14), and a system is singular exactly when the full one is.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix, diags, issparse
from scipy.sparse.csgraph import connected_components, reverse_cuthill_mckee
from scipy.sparse.linalg import splu

from ..errors import InvalidMeshError
from ..arrays import as_ids, check_choice

__all__ = ["SOLVERS", "HarmonicSolver", "OrderedLU", "cholmod_available"]

#: Linear solvers.
SOLVERS = ("auto", "splu", "cholmod")


# -- optional CHOLMOD ---------------------------------------------------------
@lru_cache(maxsize=None)
def _cholmod():
    """``(cholesky, CholmodError)`` from scikit-sparse, or ``None``.

    The 0.4.x API (``cholesky(A, ordering_method=...)`` returning a callable
    factor) is probed once on a 2 x 2 system; an install without it (missing,
    broken shared library, or another API) counts as unavailable.
    """
    try:
        from sksparse.cholmod import CholmodError, cholesky
        probe = cholesky(csc_matrix(np.array([[2.0, -1.0], [-1.0, 2.0]])), ordering_method="amd")
        if not np.allclose(np.asarray(probe(np.array([1.0, 1.0]))).ravel(), [1.0, 1.0]):
            return None
    except Exception:
        return None
    return cholesky, CholmodError


def cholmod_available() -> bool:
    """Whether the optional CHOLMOD backend (``sksparse.cholmod``) imports."""
    return _cholmod() is not None


# -- helpers ------------------------------------------------------------------
def _blocks(L: csr_matrix, rows: np.ndarray, cls: np.ndarray, local: np.ndarray, sizes) -> list[tuple]:
    """Rows ``rows`` of the canonical ``L`` split into column blocks by class: block ``c`` keeps the
    columns ``j`` with ``cls[j] == c``, renumbered ``local[j]`` (``sizes[c]`` columns), as canonical
    CSR arrays ``(data, indices, indptr, shape)`` (the entries of ``L[rows]``, in their order)."""
    ptr = L.indptr
    cnt = ptr[rows + 1] - ptr[rows]
    total = int(cnt.sum())
    at = np.arange(total, dtype=np.int64) + np.repeat(ptr[rows] - (np.cumsum(cnt) - cnt), cnt)
    idx, dat = L.indices[at], L.data[at]
    row = np.repeat(np.arange(len(rows)), cnt)
    col_cls = cls[idx]
    out = []
    for c, size in enumerate(sizes):       # three blocks, not a loop over elements
        keep = col_cls == c
        bptr = np.zeros(len(rows) + 1, dtype=np.int64)
        np.cumsum(np.bincount(row[keep], minlength=len(rows)), out=bptr[1:])
        out.append((dat[keep], local[idx[keep]], bptr, (len(rows), size)))
    return out


def _csr(block: tuple) -> csr_matrix:
    """A CSR matrix from :func:`_blocks` arrays."""
    data, indices, indptr, shape = block
    return csr_matrix((data, indices, indptr), shape=shape)


def _is_symmetric(L: csr_matrix) -> bool:
    """Exact (bitwise) symmetry of a canonical CSR matrix."""
    Lt = L.T.tocsr()
    Lt.sum_duplicates()
    return (np.array_equal(L.indptr, Lt.indptr) and np.array_equal(L.indices, Lt.indices)
            and np.array_equal(L.data, Lt.data))


# -- solver -------------------------------------------------------------------
class OrderedLU:
    """SuperLU factors of a square sparse matrix ``A`` (structurally symmetric: a mesh Laplacian's
    interior block) renumbered in reverse Cuthill-McKee order ``q``, then ordered by multiple
    minimum degree on ``A + A^T``, without pivoting (``A`` positive definite or a diagonally dominant
    M-matrix).

    SuperLU's minimum-degree ordering is slow on a scattered numbering (``benchmarks/bench_ordering.py``:
    a 128 x 128 grid's smoothing system numbered at random, 6.7 s against 25 ms row by row, for about
    the same fill); the renumbering (linear time) gives it a local one. ``solve`` takes and returns the original
    numbering. (A structure that is not symmetric is still factored, its order then being that of
    the structure read by rows.)

    Raises
    ------
    RuntimeError
        SuperLU's "Factor is exactly singular".
    """

    def __init__(self, A: csc_matrix):
        A = A if A.format == "csc" else csc_matrix(A)
        n = A.shape[0]
        self.q = q = reverse_cuthill_mckee(A, symmetric_mode=True).astype(np.int64)
        inv = np.empty(n, dtype=np.int64)
        inv[q] = np.arange(n)
        # A[q][:, q] as CSC arrays: column k is A's column q[k], its rows renumbered (SuperLU's
        # call sorts them)
        count = np.diff(A.indptr)[q]
        ptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(count, out=ptr[1:])
        at = np.arange(ptr[-1], dtype=np.int64) + np.repeat(A.indptr[q] - ptr[:-1], count)
        B = csc_matrix((A.data[at], inv[A.indices[at]], ptr), shape=(n, n))
        self._lu = splu(B, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0)

    @property
    def fill(self) -> int:
        """Entries of the factors, ``nnz(L) + nnz(U)``."""
        return int(self._lu.L.nnz + self._lu.U.nnz)

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        """``x`` with ``A x = b`` (``A^T x = b`` with ``trans="T"``); ``b : (k,) or (k, c) float64``."""
        x = np.empty_like(b, dtype=np.float64)
        x[self.q] = self._lu.solve(np.ascontiguousarray(b[self.q], dtype=np.float64), trans=trans)
        return x


class HarmonicSolver:
    """Factor the interior block of a Laplacian once; solve for boundary values.

    Solves ``L_II x_I = -L_IB x_B`` (the discrete Dirichlet problem) for any
    number of right-hand-side columns.

    Parameters
    ----------
    L : (n, n) sparse matrix, float64
        Laplacian, stiffness sign convention (rows sum to zero). Converted to
        canonical CSR.
    boundary : (b,) int
        Distinct vertex ids whose values are given (Dirichlet vertices); the
        values passed to :meth:`solve` follow this order.
    eliminate : (e,) int, optional
        Interior ids forming an independent set of ``L``'s graph (no entry
        ``L[i, j] != 0`` between two of them, e.g. the face centres of a
        centre-split quad patch), condensed out before factoring.
    solver : {"auto", "splu", "cholmod"}
        See the module docstring. ``"cholmod"`` raises ``ImportError`` when
        scikit-sparse is not installed; a non-symmetric ``L`` always uses
        SuperLU.
    symmetric : bool, optional
        Whether ``L`` is symmetric; checked exactly when omitted.

    Attributes
    ----------
    n : int
    boundary : (b,) int64
    interior : (n - b,) int64
        Sorted ids of the unknowns (including eliminated ones).
    backend : str
        ``"splu"``, ``"cholmod"`` or ``"none"`` (no unknown after condensation).
    symmetric : bool

    Raises
    ------
    InvalidMeshError
        ``disconnected`` when some vertex has no path of non-zero weights to
        a boundary vertex (a component without boundary, or zero weights
        from degenerate geometry: :func:`harmonic_map` tells the two apart),
        ``degenerate_face`` when the system is singular for another reason.
    ValueError
        Malformed arguments (programmer errors).
    ImportError
        ``solver="cholmod"`` without a working scikit-sparse.
    """

    def __init__(self, L, boundary, *, eliminate=None, solver: str = "splu", symmetric: bool | None = None):
        if not issparse(L) or L.ndim != 2 or L.shape[0] != L.shape[1]:
            raise ValueError("L must be a square scipy.sparse matrix")
        check_choice(solver, SOLVERS, "solver")
        L = csr_matrix(L, dtype=np.float64)
        L.sum_duplicates()
        n = L.shape[0]
        boundary = as_ids(boundary, n, "boundary")
        if len(boundary) == 0:
            raise ValueError("boundary must not be empty (the Dirichlet problem needs fixed values)")
        if symmetric is None:
            symmetric = _is_symmetric(L)
        cls = np.zeros(n, dtype=np.int8)          # 0 kept interior, 1 eliminated, 2 boundary
        cls[boundary] = 2
        if eliminate is not None:
            eliminate = as_ids(eliminate, n, "eliminate")
            if (cls[eliminate] == 2).any():
                raise ValueError("eliminate must contain interior ids only")
            cls[eliminate] = 1
        K = np.flatnonzero(cls == 0)
        E = np.flatnonzero(cls == 1)
        local = np.zeros(n, dtype=np.int64)
        local[K] = np.arange(len(K))
        local[E] = np.arange(len(E))
        local[boundary] = np.arange(len(boundary))
        sizes = (len(K), len(E), len(boundary))
        self.n, self.boundary, self._L = n, boundary, L
        self.interior = np.flatnonzero(cls != 2)
        self._K, self._E = K, E
        AKK, AKE, BK = _blocks(L, K, cls, local, sizes)
        self._BK = _csr(BK)
        if len(E):
            self._AKE = _csr(AKE)
            AEK, AEE, BE = (_csr(b) for b in _blocks(L, E, cls, local, sizes))
            self._BE = BE
            rows = np.repeat(np.arange(len(E)), np.diff(AEE.indptr))
            if ((AEE.indices != rows) & (AEE.data != 0)).any():
                raise ValueError("eliminate is not an independent set of L's graph")
            self._dE = AEE.diagonal()
            if not (np.isfinite(self._dE).all() and (self._dE != 0).all()):
                self._singular()
            self._AEK = AEK
            S = csr_matrix(_csr(AKK) - self._AKE @ diags(1.0 / self._dE) @ AEK)
            S.sum_duplicates()
            S = (S.data, S.indices, S.indptr, S.shape)
        else:
            S = AKK                                   # canonical: the rows and columns of the canonical L
        self.symmetric = bool(symmetric)
        self.backend = "none"
        self._factor = None
        if len(K) == 0:
            return
        chol = _cholmod()
        if solver == "cholmod" and chol is None:
            raise ImportError("solver='cholmod' needs scikit-sparse (pip install 'scikit-sparse<0.5')")
        data, indices, indptr, shape = S
        if solver in ("auto", "cholmod") and chol is not None and self.symmetric:
            cholesky, cholmod_error = chol
            # CSR arrays read as CSC are S^T; CHOLMOD reads the lower triangle only.
            # AMD ordering: CHOLMOD's default also tries METIS on large systems,
            # which costs more than it saves here (2-D meshes, one solve)
            try:
                self._factor = cholesky(csc_matrix((data, indices, indptr), shape=shape),
                                        ordering_method="amd")
            except cholmod_error:
                self._singular()
            self.backend = "cholmod"
        else:
            try:
                # S^T as CSC without a conversion; solve with trans="T"
                self._factor = OrderedLU(csc_matrix((data, indices, indptr), shape=shape))
            except RuntimeError:                # "Factor is exactly singular"
                self._singular()
            self.backend = "splu"

    def _singular(self):
        """Raise the error that explains a singular interior system."""
        ncomp, label = connected_components(self._L, directed=False)
        has_b = np.zeros(ncomp, dtype=bool)
        has_b[label[self.boundary]] = True
        if not has_b.all():
            v = int(np.flatnonzero(~has_b[label])[0])
            raise InvalidMeshError("disconnected", f"vertex {v} has no path of non-zero weights to a boundary "
                                   "vertex (a disconnected mesh, or zero weights from degenerate geometry)",
                                   where={"vertex": v}, hint="every component needs a fixed (boundary) vertex")
        raise InvalidMeshError("degenerate_face", "the harmonic system is singular (degenerate geometry: "
                               "zero-area triangles or zero-length edges)", where={},
                               hint="use weights='uniform' or remove degenerate faces")

    def _solve_kept(self, rhs: np.ndarray) -> np.ndarray:
        if self.backend == "cholmod":
            return np.asarray(self._factor(rhs))
        return self._factor.solve(rhs, trans="T")

    def solve(self, boundary_values) -> np.ndarray:
        """Harmonic extension of boundary values.

        Parameters
        ----------
        boundary_values : (b,) or (b, k) float
            Values at ``boundary`` (same order).

        Returns
        -------
        x : (n,) or (n, k) float64
            ``x[boundary] == boundary_values``; the interior solves
            ``L_II x_I = -L_IB x_B``.

        Raises
        ------
        ValueError
            Wrong shape or a non-finite value.
        InvalidMeshError
            ``degenerate_face`` when the solution is not finite.
        """
        xb = np.asarray(boundary_values, dtype=np.float64)
        vector = xb.ndim == 1
        xb = xb.reshape(len(xb), -1) if xb.ndim in (1, 2) else xb
        if xb.ndim != 2 or len(xb) != len(self.boundary):
            raise ValueError(f"boundary_values must have shape ({len(self.boundary)},) or "
                             f"({len(self.boundary)}, k), got {np.shape(boundary_values)}")
        if not np.isfinite(xb).all():
            raise ValueError("boundary_values must be finite")
        x = np.empty((self.n, xb.shape[1]))
        x[self.boundary] = xb
        rK = -(self._BK @ xb)
        if len(self._E):
            rE = -(self._BE @ xb)
            rK -= self._AKE @ (rE / self._dE[:, None])
        if len(self._K):
            xK = self._solve_kept(rK)
            x[self._K] = xK.reshape(len(self._K), -1)
        if len(self._E):
            xKp = x[self._K]
            x[self._E] = (rE - self._AEK @ xKp) / self._dE[:, None]
        if not np.isfinite(x).all():
            raise InvalidMeshError("degenerate_face", "the harmonic map is not finite (degenerate geometry)",
                                   where={}, hint="use weights='uniform' or remove degenerate faces")
        return x[:, 0] if vector else x

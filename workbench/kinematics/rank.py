"""Rank-revealing factorizations of the joint matrix ``J · t = 0`` (body twist coordinates).

Two interchangeable paths produce a :class:`NullSpace` (rank, the independent coordinates
chosen by pivoting, and the kinematic modes of eq. 2 on demand):

* :func:`dense_null_space` -- SVD (rank, and the cokernel for the singularity test) and a
  column-pivoted QR that picks the independent coordinates; the oracle for small systems.
* :func:`sparse_null_space` -- a multifrontal QR with bodies as super-variables. Bodies are
  eliminated in a minimum-degree order of the body graph (SuperLU's MMD); eliminating body
  b gathers every pending row block that involves b (the front), together with every
  other front body whose pending rows are all in the front (a supernode). Their columns are
  triangularised by a Householder QR with column pivoting (LAPACK ``geqp3``; tall fronts
  first by a blocked ``geqrf`` whose R is accepted without pivoting only when ``trcon``
  proves it well conditioned): the pivoting decides which coordinates are independent, and
  a diagonal ``|R_ii| <= tol`` ends the front's rank. The reflectors are applied to the
  front's other columns (``ormqr``) and the rows below the pivots are passed on as a new
  block over the remaining front bodies (compressed to at most its column count by a QR).
  Every step is an orthogonal row transformation, so each rank decision is backward stable
  with a perturbation of size ``tol`` in the scaled matrix (rows of unit norm,
  translations per body size): the guarantee of SuiteSparseQR's rank detection. Work and
  memory ~ those of a sparse Cholesky of JᵀJ: O(N) for chains, ~N^1.5 flops for planar
  lattices (``studies/benchmarks/kinematics_scaling.py`` measures the times).

Both return modes in the eq. 2 form ``t^(k) = [-C̄1⁻¹ C̄2 e_k; e_k]``: coordinate k of the
independent set is 1, the other independent ones 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from workbench.checks import check_matrix
from workbench.errors import WorkbenchError
from workbench.jit import one_off

__all__ = [
    "NullSpace",
    "Step",
    "dense_null_space",
    "independent_rows",
    "joint_blocks",
    "sparse_null_space",
]


def _upper_solve(r: np.ndarray, b: np.ndarray, trans: int = 0) -> np.ndarray:
    """``R x = b`` (``trans=1``: ``Rᵀ x = b``) for upper triangular R (below the diagonal
    ignored), by LAPACK ``trtrs`` directly: one elimination step's solve, called once per
    step of a sweep, where scipy's checking wrapper cost 15 times the solve."""
    if b.size == 0:
        return np.zeros(b.shape)
    x, info = lapack.dtrtrs(r, b, lower=0, trans=trans)
    if info != 0:  # pragma: no cover - pivots have |R_ii| > tol > 0
        raise WorkbenchError(f"triangular solve failed (LAPACK trtrs info {info})")
    return x


@dataclass(frozen=True)
class Step:
    """One elimination step: ``R11 t[pivot] + R12 t[free] + B1 t[other] = 0``.

    Attributes
    ----------
    pivot : ndarray of int, shape (rho,)
        Columns determined by this step (the pivots of the front's own columns).
    free : ndarray of int, shape (f,)
        Own columns that stay independent (coordinates of the modes).
    slots : ndarray of int, shape (f,)
        Position of each ``free`` column among all independent coordinates.
    r11 : ndarray, shape (rho, rho)
        Upper triangular (entries below the diagonal are ignored).
    r12 : ndarray, shape (rho, f)
        Coupling to the own free columns.
    b1 : ndarray, shape (rho, len(other))
        Coupling to columns eliminated later.
    other : ndarray of int
        Those later columns.
    """

    pivot: np.ndarray
    free: np.ndarray
    slots: np.ndarray
    r11: np.ndarray
    r12: np.ndarray
    b1: np.ndarray
    other: np.ndarray


@dataclass
class NullSpace:
    """The null space of the (scaled) joint matrix.

    Attributes
    ----------
    n : int
        Number of coordinates (columns).
    rank : int
        Numerical rank.
    free : ndarray of int, shape (mobility,)
        Independent coordinates chosen by pivoting (column indices), in mode order.
    dense_basis : ndarray, shape (n, mobility), or None
        The modes (dense path), identity on ``free``.
    cokernel : ndarray, shape (m, m - rank), or None
        Orthonormal basis of the left null space (dense path only).
    singular_values : ndarray or None
        Singular values (dense path only).
    """

    n: int
    rank: int
    free: np.ndarray
    dense_basis: np.ndarray | None = None
    cokernel: np.ndarray | None = None
    singular_values: np.ndarray | None = None
    steps: list[Step] = field(default_factory=list)

    @property
    def mobility(self) -> int:
        """Dimension of the null space."""
        return int(len(self.free))

    def modes(self, coefficients: np.ndarray) -> np.ndarray:
        """Null-space vectors for coefficients on the independent coordinates.

        Parameters
        ----------
        coefficients : ndarray, shape (mobility, k)
            Values of the independent coordinates (identity: the eq. 2 modes).

        Returns
        -------
        ndarray, shape (n, k)
            The null-space vectors (in the scaled coordinates).
        """
        s = np.asarray(coefficients, dtype=float)
        if self.dense_basis is not None:
            return self.dense_basis @ s
        k = s.shape[1]
        t = np.zeros((self.n, k))
        for step in reversed(self.steps):
            if len(step.free):
                t[step.free] = s[step.slots]
            if len(step.pivot):
                rhs = np.zeros((len(step.pivot), k))
                if len(step.free):
                    rhs += step.r12 @ t[step.free]
                if len(step.other):
                    rhs += step.b1 @ t[step.other]
                t[step.pivot] = -_upper_solve(step.r11, rhs)
        return t

    def range_residual(self, matrix: sp.spmatrix | np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Residual of the least-squares problem ``min |matrix x - rhs|``.

        Its norm is the distance of ``rhs`` from the range of the factorized matrix (the
        projection onto the cokernel). Dense path: through the cokernel basis; sparse path:
        corrected semi-normal equations with the R factor of the elimination (two sweeps,
        one refinement step).

        Parameters
        ----------
        matrix : sparse or dense matrix, shape (m, n)
            The matrix that was factorized.
        rhs : ndarray, shape (m,)
            Right-hand side.

        Returns
        -------
        ndarray, shape (m,)
            ``rhs - matrix x`` at the least-squares solution.
        """
        b = np.asarray(rhs, dtype=float)
        if self.cokernel is not None:
            y = self.cokernel
            return y @ (y.T @ b)
        residual = b.copy()
        for _ in range(2):
            x = self._seminormal_solve(np.asarray(matrix.T @ residual).ravel())
            residual = residual - np.asarray(matrix @ x).ravel()
        return residual

    def _seminormal_solve(self, d: np.ndarray) -> np.ndarray:
        """Solve ``R_pᵀ R_p x = d`` on the pivot columns (free columns of x are 0)."""
        acc = np.zeros(self.n)
        zs = []
        for step in self.steps:
            if len(step.pivot):
                z = _upper_solve(step.r11, d[step.pivot] - acc[step.pivot], trans=1)
                if len(step.other):
                    acc[step.other] += step.b1.T @ z
                zs.append(z)
            else:
                zs.append(None)
        x = np.zeros(self.n)
        for step, z in zip(reversed(self.steps), reversed(zs), strict=True):
            if z is None:
                continue
            rhs = z - step.b1 @ x[step.other] if len(step.other) else z
            x[step.pivot] = _upper_solve(step.r11, rhs)
        return x

    def left_apply(self, rows: np.ndarray) -> np.ndarray:
        """``rows @ modes`` without forming the modes (one forward sweep).

        Parameters
        ----------
        rows : ndarray, shape (k, n)
            Linear functionals of the coordinates.

        Returns
        -------
        ndarray, shape (k, mobility)
            Their values on each mode.
        """
        g = np.asarray(rows, dtype=float)
        if self.dense_basis is not None:
            return g @ self.dense_basis
        tbar = g.T.copy()  # (n, k)
        out = np.zeros((self.mobility, g.shape[0]))
        for step in self.steps:
            if len(step.pivot):
                y = _upper_solve(step.r11, tbar[step.pivot], trans=1)
                if len(step.free):
                    tbar[step.free] -= step.r12.T @ y
                if len(step.other):
                    tbar[step.other] -= step.b1.T @ y
            if len(step.free):
                out[step.slots] += tbar[step.free]
        return out.T


def dense_null_space(matrix: np.ndarray, tol: float) -> NullSpace:
    """Null space by SVD; independent coordinates by a column-pivoted QR of the basis.

    Parameters
    ----------
    matrix : ndarray, shape (m, n)
        The (scaled) joint matrix.
    tol : float
        Singular values ``<= tol * max(1, s_max)`` count as zero.

    Returns
    -------
    NullSpace
        With ``dense_basis``, ``cokernel`` and ``singular_values``.
    """
    m, n = matrix.shape
    if m == 0:
        return NullSpace(n, 0, np.arange(n), np.eye(n), np.zeros((0, 0)), np.zeros(0))
    u, s, vt = la.svd(matrix, full_matrices=True, lapack_driver="gesvd")
    rank = int(np.sum(s > tol * max(1.0, float(s[0]) if len(s) else 1.0)))
    basis = vt[rank:].T  # (n, mobility)
    if basis.shape[1]:
        _, _, piv = la.qr(basis.T, mode="economic", pivoting=True)
        free = np.sort(piv[: basis.shape[1]])
        modes = basis @ np.linalg.inv(basis[free])
        modes[free] = np.eye(len(free))
    else:
        free = np.zeros(0, dtype=np.int64)
        modes = basis
    return NullSpace(n, rank, free, modes, u[:, rank:], s)


def independent_rows(
    matrix: np.ndarray | sp.spmatrix, *, rtol: float = 1e-9, count: int | None = None,
    pinned: int = 0,
) -> np.ndarray:
    """The one rule for choosing independent constraint rows: greedily, in row order.

    A row is kept when its component orthogonal to the rows kept before it exceeds ``rtol``
    times its norm, so earlier rows win. List the rows that must stay whole first (the
    drive, tree joints) and the loop-closing ones last: the rows left out are the redundant
    ones, reported on the joints listed last (the planar four-bar from spatial revolutes: 3
    rows of its last joint). Zero rows are never kept.

    Two exact implementations of that rule (the same rows wherever no row lies within
    rounding of the threshold; ``tests/kinematics/test_independent_rows.py``):

    * a dense ``matrix``: modified Gram–Schmidt over the rows in order (twice per row),
      O(R K N) for K kept rows;
    * a scipy sparse ``matrix`` (a joint Jacobian, a few bodies per row): a frontal
      Householder QR of its transpose with the rows as pivots in their order and dependent
      rows skipped (``_frontal_rows``). Only the rows of a moving front are stored
      (those touching coordinates already reached); the front is compressed to at most
      as many rows as it has pending columns. Work ~ R × (front size)²: linear in the
      length of a chain, ~ N^1.5 for a lattice listed row by row. Up to
      :data:`workbench.jit.ONE_OFF_WORK` rows in a process where numba has not started, it
      is run by the interpreter (:func:`workbench.jit.one_off`): the same rows, without
      numba's start-up.

    With ``count`` (a configuration that has drifted off the overconstrained manifold, where
    a threshold cannot tell redundant from independent), exactly ``count`` rows are kept:
    the first ``pinned`` rows, then the best-conditioned of the others (QR with column
    pivoting of their parts orthogonal to the pinned rows; dense, also for a sparse
    ``matrix``).

    Parameters
    ----------
    matrix : array-like or scipy sparse matrix, shape (R, N)
        One configuration's constraint rows.
    rtol : float, default 1e-9
        Relative threshold of the greedy rule, in (0, 1).
    count : int or None
        Keep exactly this many rows (0 <= count <= R) instead of the greedy rule.
    pinned : int, default 0
        With ``count``: the number of leading rows always kept.

    Returns
    -------
    ndarray of int64, shape (K,)
        Indices of the kept rows, ascending.

    Raises
    ------
    ValueError
        (:class:`~workbench.errors.WorkbenchError`) for a matrix that is not 2-D and finite,
        ``rtol`` outside (0, 1), ``count`` or ``pinned`` out of range.
    """
    if sp.issparse(matrix):
        csr = sp.csr_matrix(matrix, dtype=np.float64, copy=True)
        if csr.ndim != 2:  # pragma: no cover - scipy sparse matrices are 2-D
            raise WorkbenchError(f"matrix: expected shape (R, N), got {csr.shape}")
        if not np.all(np.isfinite(csr.data)):
            raise WorkbenchError("matrix: non-finite values")
        jac = None
    else:
        jac = check_matrix(matrix, "matrix")
        csr = None
    if not 0.0 < float(rtol) < 1.0:
        raise WorkbenchError(f"rtol must be in (0, 1), got {rtol!r}")
    if count is None:
        if csr is None:
            return _greedy_rows(jac, float(rtol))
        csr.sum_duplicates()
        csr.eliminate_zeros()
        csc = csr.tocsc()
        csc.sort_indices()
        norms = np.sqrt(np.asarray(csr.multiply(csr).sum(axis=1)).ravel())
        # one evaluation: interpreted in a process where numba has not started (few rows)
        return one_off(_frontal_rows, csr.shape[0])(
            csr.indptr.astype(np.int64), csr.indices.astype(np.int64), csr.data,
            csc.indptr.astype(np.int64), csc.indices.astype(np.int64), csc.data,
            norms, float(rtol),
        )
    if jac is None:
        jac = csr.toarray()
    n_rows = jac.shape[0]
    count = int(count)
    pinned = int(pinned)
    if not 0 <= pinned <= count <= n_rows:
        raise WorkbenchError(
            f"count and pinned must satisfy 0 <= pinned <= count <= {n_rows}, "
            f"got count={count}, pinned={pinned}"
        )
    head = list(range(pinned))
    rest = jac[pinned:].copy()
    if pinned:
        q, _ = np.linalg.qr(jac[:pinned].T)
        rest -= (rest @ q) @ q.T
    if count == pinned:
        return np.array(head, dtype=np.int64)
    _, _, perm = la.qr(rest.T, mode="economic", pivoting=True)
    chosen = sorted(pinned + int(i) for i in perm[: count - pinned])
    return np.array(head + chosen, dtype=np.int64)


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _greedy_rows(jac: np.ndarray, rtol: float) -> np.ndarray:  # pragma: no cover - compiled
    """Modified Gram–Schmidt over the rows in order, twice per row; dependent rows skipped."""
    nr, n = jac.shape
    basis = np.empty((min(nr, n), n))
    keep = np.empty(nr, dtype=np.int64)
    nk = 0
    r = np.empty(n)
    for i in range(nr):
        norm = 0.0
        for c in range(n):
            norm += jac[i, c] * jac[i, c]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        for c in range(n):
            r[c] = jac[i, c] / norm
        for _ in range(2):  # twice is enough (re-orthogonalisation)
            for q in range(nk):
                d = 0.0
                for c in range(n):
                    d += basis[q, c] * r[c]
                for c in range(n):
                    r[c] -= d * basis[q, c]
        res = 0.0
        for c in range(n):
            res += r[c] * r[c]
        res = np.sqrt(res)
        if res > rtol and nk < basis.shape[0]:
            for c in range(n):
                basis[nk, c] = r[c] / res
            keep[nk] = i
            nk += 1
    return keep[:nk].copy()


@numba.njit(cache=True, nogil=True)
def _frontal_rows(
    r_ptr: np.ndarray, r_idx: np.ndarray, r_val: np.ndarray,
    c_ptr: np.ndarray, c_idx: np.ndarray, c_val: np.ndarray,
    norms: np.ndarray, rtol: float,
) -> np.ndarray:  # pragma: no cover - compiled
    """The greedy rule on a sparse matrix A (CSR and CSC): frontal Householder QR of Aᵀ.

    The rows of A, normalised, are the columns of Aᵀ, eliminated in their order; a row is
    kept when the norm of its column, after the reflectors of the rows kept before it,
    exceeds ``rtol`` (that norm is its distance from their span, the greedy rule's test).
    The front holds, for the coordinates (columns of A) already reached, the transformed
    entries of the pending rows (the rows of A touching them, not yet decided); a coordinate
    enters when the first row touching it is decided, with its entries in every row touching
    it, so that front rows that vanish on the pending rows vanish on all later ones. Each
    kept row consumes one front row (its pivot, R's row, not needed); when the front has
    more rows than pending columns, it is compressed by an orthogonal transformation of its
    rows (distances are unchanged).
    """
    n_rows = r_ptr.size - 1
    n_cols = c_ptr.size - 1
    cap_c = 64
    cap_r = 64
    ft = np.zeros((cap_c, cap_r))  # ft[front column, front row]: column-major front
    front_of = np.full(n_rows, -1, dtype=np.int64)  # row of A -> front column
    row_at = np.empty(cap_c, dtype=np.int64)  # front column -> row of A
    entered = np.zeros(n_cols, dtype=np.bool_)
    keep = np.empty(n_rows, dtype=np.int64)
    nk = 0
    nc = 0  # front columns (pending rows of A)
    nr = 0  # front rows
    v = np.empty(cap_r)
    for i in range(n_rows):
        if norms[i] == 0.0:  # no stored entries: never kept, never in the front
            continue
        # the coordinates of row i enter the front
        for k in range(r_ptr[i], r_ptr[i + 1]):
            c = r_idx[k]
            if entered[c]:
                continue
            entered[c] = True
            if nr == cap_r:
                cap_r *= 2
                grown = np.zeros((cap_c, cap_r))
                grown[:nc, :nr] = ft[:nc, :nr]
                ft = grown
                v = np.empty(cap_r)
            for p in range(nc):
                ft[p, nr] = 0.0
            for kk in range(c_ptr[c], c_ptr[c + 1]):
                j = c_idx[kk]
                if front_of[j] < 0:
                    if nc == cap_c:
                        cap_c *= 2
                        grown = np.zeros((cap_c, cap_r))
                        grown[:nc, : nr + 1] = ft[:nc, : nr + 1]
                        ft = grown
                        grown_at = np.empty(cap_c, dtype=np.int64)
                        grown_at[:nc] = row_at[:nc]
                        row_at = grown_at
                    for r in range(nr + 1):
                        ft[nc, r] = 0.0
                    front_of[j] = nc
                    row_at[nc] = j
                    nc += 1
                ft[front_of[j], nr] = c_val[kk] / norms[j]
            nr += 1
        p_i = front_of[i]
        nrm2 = 0.0
        for r in range(nr):
            nrm2 += ft[p_i, r] * ft[p_i, r]
        nrm = np.sqrt(nrm2)
        if nrm > rtol:
            keep[nk] = i
            nk += 1
            # Householder reflector taking the column onto the first front row
            for r in range(nr):
                v[r] = ft[p_i, r]
            alpha = -nrm if v[0] >= 0.0 else nrm
            v[0] -= alpha
            vtv = 2.0 * (nrm2 - alpha * ft[p_i, 0])  # |v|² = |x|² - 2 α x0 + α²
            for p in range(nc):
                if p == p_i:
                    continue
                s = 0.0
                for r in range(nr):
                    s += v[r] * ft[p, r]
                if s != 0.0:
                    s *= 2.0 / vtv
                    for r in range(nr):
                        ft[p, r] -= s * v[r]
            # drop the pivot row (R's row): the last front row takes its place
            nr -= 1
            for p in range(nc):
                ft[p, 0] = ft[p, nr]
        # row i is decided: its front column leaves (the last one takes its place)
        last = nc - 1
        if p_i != last:
            for r in range(nr):
                ft[p_i, r] = ft[last, r]
            row_at[p_i] = row_at[last]
            front_of[row_at[p_i]] = p_i
        front_of[i] = -1
        nc -= 1
        if nr > nc + 8:
            # compress: orthogonal transformation of the front rows to nc rows
            _compress_front(ft, nc, nr)
            nr = nc
    return keep[:nk].copy()


@numba.njit(cache=True, nogil=True)
def _compress_front(ft: np.ndarray, nc: int, nr: int) -> None:  # pragma: no cover - compiled
    """Householder QR from the left of the front rows (ft[:nc, :nr] is the transpose).

    Afterwards the first ``min(nr, nc)`` rows hold the triangular factor and the others are
    zero (columns' norms and mutual products are unchanged).
    """
    v = np.empty(nr)
    for k in range(min(nc, nr)):
        nrm2 = 0.0
        for r in range(k, nr):
            nrm2 += ft[k, r] * ft[k, r]
        if nrm2 == 0.0:
            continue
        nrm = np.sqrt(nrm2)
        alpha = -nrm if ft[k, k] >= 0.0 else nrm
        for r in range(k, nr):
            v[r] = ft[k, r]
        v[k] -= alpha
        vtv = 2.0 * (nrm2 - alpha * ft[k, k])
        for p in range(k, nc):
            s = 0.0
            for r in range(k, nr):
                s += v[r] * ft[p, r]
            if s != 0.0:
                s *= 2.0 / vtv
                for r in range(k, nr):
                    ft[p, r] -= s * v[r]
        for r in range(k + 1, nr):
            ft[k, r] = 0.0


# ------------------------------------------------------------------------ sparse path
_BELOW: dict[tuple[int, int], np.ndarray] = {}


def _triu(matrix: np.ndarray) -> np.ndarray:
    """``np.triu(matrix)`` (a copy, below the diagonal zero) with the mask of each shape
    built once: np.triu builds it on every call, 10 times the copy for a front's R."""
    mask = _BELOW.get(matrix.shape)
    if mask is None:
        mask = np.tri(*matrix.shape, k=-1, dtype=bool)
        mask.setflags(write=False)
        if len(_BELOW) < 4096:  # the shapes of fronts repeat; a bound all the same
            _BELOW[matrix.shape] = mask
    out = matrix.copy()
    out[mask] = 0.0
    return out


def _eliminate(
    own: np.ndarray, rest: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Rank-revealing QR of a front's own columns, applied to the rest of the front.

    Returns ``(R, QᵀW, piv, rank)``: ``R`` (min(rows, own), own) upper triangular with the
    columns in pivot order ``piv``, ``QᵀW`` the other columns transformed by the same
    orthogonal Q. Tall fronts are first reduced by a blocked unpivoted QR (``geqrf``); if
    its R is verified well conditioned (``trcon`` reciprocal condition > 1e3 tol and every
    ``|R_ii| > tol``) the front has full column rank; otherwise (and for small fronts) a
    column-pivoted QR (``geqp3``) decides: the rank is the number of leading pivots with
    ``|R_ii| > tol``.
    """
    n_rows, n_own = own.shape
    n_rest = rest.shape[1]

    def apply(qr: np.ndarray, tau: np.ndarray, target: np.ndarray) -> np.ndarray:
        if target.shape[1] == 0 or len(tau) == 0:
            return target
        out, _, _ = lapack.dormqr("L", "T", qr, tau, target, max(1, 64 * target.shape[1]))
        return out

    if n_rows >= n_own > 12:
        qr, tau, _, _ = lapack.dgeqrf(own)
        transformed = apply(qr, tau, np.asfortranarray(rest))
        r = _triu(qr[:n_own])
        diag = np.abs(np.diagonal(r))
        if diag.min() > tol:
            rcond, _ = lapack.dtrcon(r, norm="1", uplo="U", diag="N")
            if rcond > 1e3 * tol:
                return r, transformed, np.arange(n_own), n_own
        qr2, jpvt, tau2, _, _ = lapack.dgeqp3(r)
        if n_rest:
            transformed[:n_own] = apply(qr2, tau2, np.asfortranarray(transformed[:n_own]))
        r2 = _triu(qr2)
        piv = jpvt - 1
    else:
        qr2, jpvt, tau2, _, _ = lapack.dgeqp3(np.asfortranarray(own))
        k = min(n_rows, n_own)
        transformed = apply(qr2[:, :k], tau2[:k], np.asfortranarray(rest))
        r2 = _triu(qr2[:k])
        piv = jpvt - 1
    diag = np.abs(np.diagonal(r2))
    small = np.nonzero(diag <= tol)[0]
    rho = int(small[0]) if len(small) else len(diag)
    return r2, transformed, piv, rho


def joint_blocks(
    matrix: sp.csr_matrix, row_start: np.ndarray, bodies: np.ndarray, group: int = 6
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Dense row blocks of a joint matrix, one per joint.

    Parameters
    ----------
    matrix : scipy.sparse matrix, shape (m, group * B)
        The joint matrix.
    row_start : ndarray of int, shape (J + 1,)
        Joint j owns rows ``row_start[j]:row_start[j + 1]``.
    bodies : ndarray of int, shape (J, 2)
        The two bodies of each joint (-1: the ground, no columns).

    Returns
    -------
    list of (ndarray of int, ndarray)
        Per joint: its moving bodies (k,) and the block (rows, group * k).
    """
    csr = sp.csr_matrix(matrix)
    if csr.shape[0] == 0:
        return []
    counts = np.diff(row_start)
    joint_of = np.repeat(np.arange(len(counts)), counts)
    out_cols = []
    for side in range(bodies.shape[1]):
        body = bodies[joint_of, side]
        cols = np.where(body[:, None] >= 0, body[:, None] * group + np.arange(group), 0)
        rows = np.repeat(np.arange(csr.shape[0]), group).reshape(-1, group)
        values = np.asarray(csr[rows.ravel(), cols.ravel()]).reshape(-1, group)
        values[body < 0] = 0.0
        out_cols.append(values)
    blocks = []
    for j in range(len(counts)):
        r0, r1 = int(row_start[j]), int(row_start[j + 1])
        sides = [k for k in range(bodies.shape[1]) if bodies[j, k] >= 0]
        if not sides or r1 == r0:
            continue
        block = np.concatenate([out_cols[k][r0:r1] for k in sides], axis=1)
        blocks.append((bodies[j, sides].astype(np.int64), block))
    return blocks


def _superlu_order(n_bodies: int, pairs: np.ndarray) -> np.ndarray:
    """Minimum-degree order (SuperLU's MMD on the body graph's Laplacian + I)."""
    if len(pairs) == 0 or n_bodies < 3:
        return np.arange(n_bodies, dtype=np.int64)
    adj = sp.coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n_bodies, n_bodies)
    )
    adj = (adj + adj.T).tocsr()
    adj.data[:] = 1.0
    degree = np.asarray(adj.sum(axis=1)).ravel()
    laplacian = (sp.diags(degree + 1.0) - adj).tocsc()
    lu = spla.splu(
        laplacian,
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    return np.argsort(lu.perm_c).astype(np.int64)


def sparse_null_space(
    matrix: sp.csr_matrix,
    tol: float,
    group: int = 6,
    blocks: list[tuple[np.ndarray, np.ndarray]] | None = None,
) -> NullSpace:
    """Null space by multifrontal QR with bodies (``group`` columns each) as super-variables.

    Parameters
    ----------
    matrix : scipy.sparse matrix, shape (m, group * B)
        The (scaled) joint matrix; rows touch at most a few bodies.
    tol : float
        A pivot ``|R_ii| <= tol`` (rows have unit norm) ends the rank of a front.
    group : int
        Columns per body.
    blocks : list of (ndarray of int, ndarray), optional
        The rows of ``matrix`` as dense blocks over their bodies (:func:`joint_blocks`);
        default: one block per row.

    Returns
    -------
    NullSpace
        With the elimination ``steps`` for :meth:`NullSpace.modes` and
        :meth:`NullSpace.left_apply`.

    Notes
    -----
    Eliminating body b gathers all pending blocks that involve it (the front); every other
    body of the front whose pending rows are all in the front is fully summed and is
    eliminated together with b (a supernode), with one column-pivoted QR over all their
    columns.
    """
    csr = sp.csr_matrix(matrix)
    m, n = csr.shape
    n_bodies = n // group
    if blocks is None:
        blocks = []
        for i in range(m):
            cols = csr.indices[csr.indptr[i] : csr.indptr[i + 1]]
            bodies = np.unique(cols // group)
            if len(bodies):
                full = (bodies[:, None] * group + np.arange(group)).ravel()
                blocks.append((bodies, csr[i][:, full].toarray()))
    # the bookkeeping of a step in Python ints, sets and lists: a front has a few bodies,
    # where numpy's set routines (setdiff1d, isin) cost 20 times the work per call
    pending: dict[int, tuple[tuple[int, ...], np.ndarray]] = {}
    body_blocks: list[set[int]] = [set() for _ in range(n_bodies)]
    pairs = []
    for block_id, (bodies, block) in enumerate(blocks):
        members_of = tuple(int(v) for v in np.asarray(bodies).tolist())
        pending[block_id] = (members_of, block)
        for v in members_of:
            body_blocks[v].add(block_id)
        pairs.extend((members_of[0], v) for v in members_of[1:])
    next_id = len(blocks)
    pair_array = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    order = _superlu_order(n_bodies, pair_array)
    done = [False] * n_bodies
    rank = 0
    steps = []
    local = list(range(group))
    empty = np.zeros(0, dtype=np.int64)
    for b in order.tolist():
        if done[b]:
            continue
        ids = body_blocks[b]
        if not ids:
            done[b] = True
            free = np.arange(b * group, (b + 1) * group, dtype=np.int64)
            steps.append((empty, free, None, None, None, empty))
            continue
        ids = set(ids)
        union_set: set[int] = set()
        for i in ids:
            union_set.update(pending[i][0])
        # amalgamation: pull in every pending block of a front body that adds no new body
        for v in list(union_set):
            for i in body_blocks[v]:
                if i not in ids and union_set.issuperset(pending[i][0]):
                    ids.add(i)
        members = [pending.pop(i) for i in sorted(ids)]  # rows in block order
        union = sorted(union_set)
        summed = [v for v in union if v == b or body_blocks[v] <= ids]
        summed_set = set(summed)
        others = [v for v in union if v not in summed_set]
        for v in union:
            body_blocks[v].difference_update(ids)
        for v in summed:
            done[v] = True
        pos = {v: k for k, v in enumerate(summed + others)}
        n_rows = sum(blk.shape[0] for _, blk in members)
        n_own = group * len(summed)
        front = np.zeros((n_rows, group * len(union)), order="F")
        r0 = 0
        for mb, blk in members:
            r1 = r0 + blk.shape[0]
            for k, v in enumerate(mb):
                c = pos[v] * group
                front[r0:r1, c : c + group] = blk[:, k * group : (k + 1) * group]
            r0 = r1
        own = front[:, :n_own]
        rest = front[:, n_own:]
        r_own, applied, piv, rho = _eliminate(own, rest, tol)
        own_cols = np.array([v * group + c for v in summed for c in local], dtype=np.int64)
        other_cols = np.array([v * group + c for v in others for c in local], dtype=np.int64)
        piv_cols = own_cols[piv[:rho]]
        free_cols = own_cols[piv[rho:]]
        steps.append(
            (
                piv_cols,
                free_cols,
                r_own[:rho, :rho].copy(),
                r_own[:rho, rho:].copy(),
                applied[:rho].copy(),
                other_cols,
            )
        )
        rank += rho
        remainder = applied[rho:]
        if others and remainder.shape[0]:
            if remainder.shape[0] > remainder.shape[1]:
                remainder = _triu(lapack.dgeqrf(remainder)[0][: remainder.shape[1]])
            keep = np.abs(remainder).max(axis=1) > 0
            remainder = remainder[keep]
            if remainder.shape[0]:
                pending[next_id] = (tuple(others), remainder)
                for o in others:
                    body_blocks[o].add(next_id)
                next_id += 1
    free = np.concatenate([st[1] for st in steps]) if steps else np.zeros(0, dtype=np.int64)
    order_free = np.sort(free)
    slot = np.empty(n, dtype=np.int64)
    slot[order_free] = np.arange(len(order_free))
    final_steps = [Step(pc, fc, slot[fc], r11, r12, b1, oc) for pc, fc, r11, r12, b1, oc in steps]
    return NullSpace(n, rank, order_free, steps=final_steps)

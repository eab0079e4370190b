"""Projection of body twists onto the mode space along a motion (compiled, per step).

At every stored configuration the mode space is the null space of the constraint rows
``J(q)`` on body twists (:mod:`workbench.motion.twist_constraints`); the orthogonal projection
``x − Jᵀ (J Jᵀ)⁻¹ J x`` turns an integrated velocity into the kinematic-method answer
(:meth:`workbench.motion.trajectory.Trajectory.mode_axes`). Two paths:

* up to :data:`DENSE_PROJECTION_ROWS` rows: per-step pivoted Cholesky of ``J Jᵀ`` over all
  rows, keeping the ``rank`` best of them at every step (redundancies that move from one
  joint component to another along the motion are handled); a plain Cholesky when every
  row is independent;
* more rows: the rows independent at assembly, with a per-step sparse Cholesky whose
  ordering and symbolic factorisation are computed once, factorised by dense blocks of the
  rows of one joint, several steps at a time (:mod:`workbench.motion._sparse_projection`).

Both report the per-step conditioning ``(smallest / largest pivot)²`` (configuration
singularities) and ``‖J x‖∞`` (the velocity residual, free since ``J x`` is formed anyway).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from workbench.errors import WorkbenchError
from workbench.kinematics.rows import JacobianBlocks, jacobian_blocks, row_dot
from workbench.motion._sparse_projection import (
    PIVOT_FLOOR,
    analyse,
    conditioning_sparse,
    project_sparse,
)

__all__ = ["DENSE_PROJECTION_ROWS", "ModeProjection", "mode_projection", "row_conditioning"]

#: :func:`row_conditioning` builds the rows' blocks for at most this many coefficients at once.
CHUNK_COEFFICIENTS = 4_000_000

#: Up to this many independent rows per step the projection uses dense per-step algebra.
DENSE_PROJECTION_ROWS = 64


def _shared_pairs(bodies: np.ndarray) -> np.ndarray:
    """Contributions to the lower triangle of J Jᵀ: rows (r, q), r >= q, sharing a body.

    Returns an int64 array (P, 4) of ``(r, q, side_r, side_q)``: ``(J Jᵀ)[r, q]`` is the sum
    over its entries of ``coeffs[r, side_r] · coeffs[q, side_q]`` (6-vectors).
    """
    nr = bodies.shape[0]
    out = []
    for s1 in range(2):
        for s2 in range(2):
            br, bq = bodies[:, s1][:, None], bodies[:, s2][None, :]
            r, q = np.nonzero((br == bq) & (br >= 0) & (np.arange(nr)[:, None]
                                                         >= np.arange(nr)[None, :]))
            out.append(np.column_stack([r, q, np.full_like(r, s1), np.full_like(r, s2)]))
    return np.concatenate(out).astype(np.int64).reshape(-1, 4)


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz"})
def _project_small(
    bodies: np.ndarray, pairs: np.ndarray, coeffs: np.ndarray, x: np.ndarray, rank: int,
    targets: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """x − J_Sᵀ (J_S J_Sᵀ)⁻¹ J_S x per step, S the ``rank`` rows chosen by pivoted Cholesky.

    ``targets`` b (M, R), or shape (0, 0) for none: right-hand sides, ``J_S x`` becomes
    ``(J x − b)_S`` (the point of ``J_S y = b_S`` closest to x; the accelerations' dense
    solve, :mod:`workbench.motion.second_order`) and ‖J x − b‖∞ is returned.

    J is given by blocks (bodies (R, 2), coeffs (M, R, 2, 6)) and may contain redundant
    rows: the pivoted Cholesky factorisation of J Jᵀ (assembled from the contributions
    ``pairs`` of :func:`_shared_pairs`) picks, at every step anew, the ``rank``
    best-conditioned rows, so a redundancy that moves from one joint component to another
    along the motion is handled. Also returns (smallest / largest pivot)² and ‖J x‖∞ per
    step.
    """
    m, nr = coeffs.shape[0], coeffs.shape[1]
    r_use = min(rank, nr)
    out = x.copy()
    ratio = np.ones(m)
    jx_max = np.zeros(m)
    a = np.empty((nr, nr))
    rhs = np.empty(nr)
    perm = np.empty(nr, dtype=np.int64)
    diag = np.empty(nr)
    lam = np.empty(max(r_use, 1))
    lmat = np.zeros((nr, max(r_use, 1)))
    with_b = targets.shape[0] > 0
    for k in range(m):
        top = 0.0
        for r in range(nr):
            acc = row_dot(bodies, coeffs, x, k, r)
            if with_b:
                acc -= targets[k, r]
            rhs[r] = acc
            top = max(top, abs(acc))
            for q in range(r + 1):
                a[r, q] = 0.0
        jx_max[k] = top
        for e in range(pairs.shape[0]):
            r, q, s1, s2 = pairs[e, 0], pairs[e, 1], pairs[e, 2], pairs[e, 3]
            acc = 0.0
            for c in range(6):
                acc += coeffs[k, r, s1, c] * coeffs[k, q, s2, c]
            a[r, q] += acc
        lo = np.inf
        hi = 0.0
        # pivot floor, relative to the step's largest diagonal (as the sparse path): keeps a
        # step where the rows lose rank (a singular configuration) finite
        top_diag = 0.0
        for r in range(nr):
            top_diag = max(top_diag, a[r, r])
        tiny = max(PIVOT_FLOOR * top_diag, 1e-300)
        if r_use == nr:
            # independent rows: plain left-looking Cholesky (no pivot search), rows of L
            # contiguous so the inner products vectorise (fastmath reassociation)
            for j in range(nr):
                perm[j] = j
                acc = a[j, j]
                for q in range(j):
                    acc -= lmat[j, q] * lmat[j, q]
                d = np.sqrt(max(acc, tiny))
                lo = min(lo, d)
                hi = max(hi, d)
                lmat[j, j] = d
                inv_d = 1.0 / d
                for t in range(j + 1, nr):
                    acc = a[t, j]
                    for q in range(j):
                        acc -= lmat[t, q] * lmat[j, q]
                    lmat[t, j] = acc * inv_d
        else:
            # left-looking pivoted Cholesky, r_use steps: L (nr x r_use) with rows in original
            # order, so every inner product runs over a contiguous row (vectorised: fastmath
            # reassociation); only the lower triangle of a is used
            for r in range(nr):
                perm[r] = r
                diag[r] = a[r, r]
            for j in range(r_use):
                best = j
                for t in range(j + 1, nr):
                    if diag[perm[t]] > diag[perm[best]]:
                        best = t
                perm[j], perm[best] = perm[best], perm[j]
                p = perm[j]
                d = np.sqrt(max(diag[p], tiny))
                lo = min(lo, d)
                hi = max(hi, d)
                inv_d = 1.0 / d
                # column j of L in pivoted order: only the rows not pivoted yet (the others
                # are zero there)
                for t in range(j, nr):
                    r = perm[t]
                    acc = a[r, p] if r >= p else a[p, r]
                    for q in range(j):
                        acc -= lmat[r, q] * lmat[p, q]
                    lmat[r, j] = acc * inv_d
                lmat[p, j] = d  # the (floored) pivot itself
                for t in range(j + 1, nr):
                    diag[perm[t]] -= lmat[perm[t], j] ** 2
        ratio[k] = (lo / hi) ** 2 if hi > 0.0 else 1.0
        # solve (L_S L_Sᵀ) λ_S = (J x)_S on the selected rows S = perm[:r_use]
        for j in range(r_use):
            acc = rhs[perm[j]]
            for q in range(j):
                acc -= lmat[perm[j], q] * lam[q]
            lam[j] = acc / lmat[perm[j], j]
        for j in range(r_use - 1, -1, -1):
            acc = lam[j] / lmat[perm[j], j]
            lam[j] = acc
            for q in range(j):
                lam[q] -= lmat[perm[j], q] * acc
        for j in range(r_use):
            r = perm[j]
            for side in range(2):
                b = bodies[r, side]
                if b >= 0:
                    for c in range(6):
                        out[k, b, c] -= coeffs[k, r, side, c] * lam[j]
    return out, ratio, jx_max


@dataclass(frozen=True)
class ModeProjection:
    """Twists projected onto the mode space, with per-step diagnostics.

    Attributes
    ----------
    twists_com : ndarray, shape (M, B, 6)
        ``x − J_Sᵀ (J_S J_Sᵀ)⁻¹ J_S x`` per step: projected ``[omega, v_com]`` per body.
    conditioning : ndarray, shape (M,)
        ``(smallest / largest Cholesky pivot of J_S J_Sᵀ)²``, about ``1/cond(J_S J_Sᵀ)``: small
        at configuration singularities, where the rows used become dependent.
    residual : ndarray, shape (M,)
        ``‖J x‖∞`` over the rows given (the velocity-level constraint residual of x).
    """

    twists_com: np.ndarray
    conditioning: np.ndarray
    residual: np.ndarray


def mode_projection(
    blocks: JacobianBlocks, x: np.ndarray, *, rank: int | None = None
) -> ModeProjection:
    """Orthogonal projection of twists onto the null space of the constraint rows, per step.

    Parameters
    ----------
    blocks : JacobianBlocks
        Constraint rows along the motion, M steps: independent ones (:func:`mode_row_indices`),
        or, up to ``DENSE_PROJECTION_ROWS`` rows, all of them with ``rank`` given.
    x : ndarray, shape (M, B, 6)
        Twists at the centre of mass, ``[omega, v_com]``, per body (``twist_com``: the
        coordinates of the rows, :mod:`workbench.motion.twist_constraints`).
    rank : int, optional
        Rank of J (6 B − mobility): the projection then uses the ``rank`` best rows of
        every step (pivoted Cholesky), robust to redundancies that move along the motion.
        Default: all rows (they must be independent).

    Returns
    -------
    projection : ModeProjection
        Small systems (R <= ``DENSE_PROJECTION_ROWS``): compiled per-step pivoted Cholesky of
        J Jᵀ. Larger ones: compiled per-step sparse Cholesky with one fill-reducing
        ordering and symbolic factorisation for the whole run; a pivot floor keeps singular
        configurations finite.
    """
    m, nb = x.shape[:2]
    nr = blocks.coeffs.shape[1]
    if x.shape != (m, blocks.n_bodies, 6) or blocks.coeffs.shape[0] != m:
        raise WorkbenchError(
            f"x: expected shape ({blocks.coeffs.shape[0]}, {blocks.n_bodies}, 6), got {x.shape}"
        )
    if nr == 0:
        return ModeProjection(x.copy(), np.ones(m), np.zeros(m))
    if nr <= DENSE_PROJECTION_ROWS:
        bodies = blocks.bodies.astype(np.int64)
        out, ratio, residual = _project_small(
            bodies, _shared_pairs(bodies), np.ascontiguousarray(blocks.coeffs),
            np.ascontiguousarray(x, dtype=np.float64), nr if rank is None else int(rank),
            np.zeros((0, 0)),
        )
        return ModeProjection(out, ratio, residual)
    if rank is not None and rank < nr:
        raise WorkbenchError(
            f"rank: {rank} < {nr} rows needs the dense path (at most {DENSE_PROJECTION_ROWS} "
            "rows); select independent rows (mode_row_indices) instead"
        )
    out, ratio, residual = project_sparse(
        analyse(blocks.bodies), np.ascontiguousarray(blocks.coeffs),
        np.ascontiguousarray(x, dtype=np.float64),
    )
    return ModeProjection(out, ratio, residual)


def row_conditioning(
    mechanism, positions: np.ndarray, rotations: np.ndarray, rows, *,
    below: float | None = None,
) -> np.ndarray:
    """Per-step conditioning of constraint rows along a motion, without projecting.

    The ``conditioning`` of :func:`mode_projection` (``(smallest / largest Cholesky pivot of
    J Jᵀ)²``, all ``rows`` used) computed in chunks of steps, so that the Jacobian blocks of
    a long run of a large mechanism are never all in memory, and with factorisations only.

    Parameters
    ----------
    mechanism : Mechanism
    positions : ndarray, shape (M, B, 3)
    rotations : ndarray, shape (M, B, 3, 3)
    rows : list of ConstraintRow
        Independent at least at most steps.
    below : float, optional
        Stop after the first chunk with a step whose conditioning is below this: the steps
        after it are reported as 1.

    Returns
    -------
    conditioning : ndarray, shape (M,)
    """
    m = positions.shape[0]
    out = np.ones(m)
    if not rows or m == 0:
        return out
    chunk = max(1, CHUNK_COEFFICIENTS // (12 * len(rows)))
    pattern = None
    for k0 in range(0, m, chunk):
        k1 = min(m, k0 + chunk)
        blocks = jacobian_blocks(mechanism, positions[k0:k1], rotations[k0:k1], rows)
        if len(rows) <= DENSE_PROJECTION_ROWS:
            x = np.zeros((k1 - k0, blocks.n_bodies, 6))
            out[k0:k1] = mode_projection(blocks, x).conditioning
        else:
            if pattern is None:
                pattern = analyse(blocks.bodies)
            out[k0:k1] = conditioning_sparse(pattern, blocks.coeffs)
        if below is not None and np.any(out[k0:k1] < below):
            break
    return out

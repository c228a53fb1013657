"""A small dense box-constrained QP solver (primal active set; numpy and LAPACK's Cholesky solve).

    min_x 0.5 x^T H x + g^T x   s.t.  lo <= x <= hi

with H symmetric positive definite. The retargeting solver calls it once per
Gauss-Newton step with 2-30 variables; an exact active-set method is both
faster than a general QP solver at this size (no setup, no allocation of a
sparse structure) and exact (every output lies inside the box).
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def positive_definite(M: np.ndarray) -> bool:
    """``M`` (symmetric) has a Cholesky factor: LAPACK's dpotrf, without numpy.linalg's per-call overhead (a
    third of the time at the retargeting's 16 x 16)."""
    return M.shape[0] == 0 or lapack.dpotrf(M, lower=1, clean=0)[1] == 0


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    # A is symmetric (the model Hessian, or its free block with the identity elsewhere) and in the common case
    # positive definite: LAPACK's Cholesky solve first (dposv reads one triangle), then LU, then least squares
    _, x, info = lapack.dposv(A, b)
    if info == 0:
        return x
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:            # singular (e.g. no smoothness term): minimum-norm solution
        return np.linalg.lstsq(A, b, rcond=None)[0]


def solve_box_qp(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                 max_iter: int | None = None) -> tuple[np.ndarray, int]:
    """Solve the box QP; any ``lo <= hi`` works.

    Returns ``(x, iterations)``. The unconstrained minimiser ``-H^-1 g`` is
    computed first: inside the box, it is the answer (one iteration, the
    common case of a Newton step well inside the joint limits and the trust
    region). Otherwise the active-set iterations start from its projection
    onto the box, with the bounds it was clipped to as the working set (a
    feasible start that is usually one or two iterations from the optimum).
    """
    n = g.shape[0]
    x_free = _solve(H, -g)
    below, above = x_free < lo, x_free > hi
    if not (below.any() or above.any()):
        return x_free, 1
    x = np.where(below, lo, np.where(above, hi, x_free))
    active_lo = below.copy()
    active_hi = above.copy()
    max_iter = max_iter or 3 * n + 5
    eye = np.eye(n)
    for it in range(1, max_iter + 1):
        active = active_lo | active_hi
        free = ~active
        # the minimiser on the free variables with the working set at its bounds (x holds them there):
        # one full-size solve with the working set's rows and columns replaced by the identity
        if not active.any():
            target = x_free
        elif free.any():
            target = _solve(np.where(free[:, None] & free[None, :], H, eye),
                            np.where(free, -g - H @ np.where(active, x, 0.0), x))
        else:
            target = x.copy()
        # ratio test (only when the subspace minimiser leaves the box): move from x towards it, stop at
        # the first bound
        d = target - x
        if ((target < lo) | (target > hi)).any():
            t = np.full(n, np.inf)
            neg = free & (d < 0)
            pos = free & (d > 0)
            t[neg] = (lo[neg] - x[neg]) / d[neg]
            t[pos] = (hi[pos] - x[pos]) / d[pos]
            blocking = int(np.argmin(t))          # t[blocking] < 1: a free target is outside the box
            x = x + max(float(t[blocking]), 0.0) * d
            if pos[blocking]:
                x[blocking] = hi[blocking]
                active_hi[blocking] = True
            else:
                x[blocking] = lo[blocking]
                active_lo[blocking] = True
            continue
        x = target
        if free.all():
            return x, it
        # subspace optimum reached: check the multipliers of the active bounds
        grad = H @ x + g
        viol = np.where(active_lo, -grad, np.where(active_hi, grad, 0.0))
        worst = int(np.argmax(viol))
        if viol[worst] <= 1e-12:
            return x, it                         # inside the box: the target passed the bound test
        active_lo[worst] = False
        active_hi[worst] = False
    return np.minimum(np.maximum(x, lo), hi), max_iter

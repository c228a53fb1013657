"""A small dense box-constrained QP solver (primal active set, pure numpy).

    min_x 0.5 x^T H x + g^T x   s.t.  lo <= x <= hi

with H symmetric positive definite. The retargeting solver calls it once per
Gauss-Newton step with 2-30 variables; an exact active-set method is both
faster than a general QP solver at this size (no setup, no allocation of a
sparse structure) and exact (every output lies inside the box).
"""
from __future__ import annotations

import numpy as np


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:            # singular (e.g. no smoothness term): minimum-norm solution
        return np.linalg.lstsq(A, b, rcond=None)[0]


def solve_box_qp(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                 max_iter: int | None = None) -> tuple[np.ndarray, int]:
    """Solve the box QP starting from the feasible point ``clip(0, lo, hi)``.

    Returns ``(x, iterations)``. ``lo <= 0 <= hi`` is the common case (a step
    from a feasible point); any ``lo <= hi`` works.
    """
    n = g.shape[0]
    x = np.minimum(np.maximum(0.0, lo), hi)
    grad = H @ x + g
    # start with the bounds that the gradient pushes against
    active_lo = (x <= lo) & (grad > 0)
    active_hi = (x >= hi) & (grad < 0)
    max_iter = max_iter or 3 * n + 5
    for it in range(1, max_iter + 1):
        free = ~(active_lo | active_hi)
        target = x.copy()
        target[active_lo] = lo[active_lo]
        target[active_hi] = hi[active_hi]
        if free.all():
            target = _solve(H, -g)
        elif free.any():
            fi = np.flatnonzero(free)
            ci = np.flatnonzero(~free)
            rhs = -g[fi] - H[fi[:, None], ci] @ target[ci]
            target[fi] = _solve(H[fi[:, None], fi], rhs)
        # ratio test: move from x towards the subspace minimiser, stop at the first bound
        d = target - x
        t = np.full(n, np.inf)
        neg = free & (d < 0)
        pos = free & (d > 0)
        t[neg] = (lo[neg] - x[neg]) / d[neg]
        t[pos] = (hi[pos] - x[pos]) / d[pos]
        blocking = int(np.argmin(t))
        if t[blocking] < 1.0:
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
        viol = np.where(active_lo, -grad, 0.0) + np.where(active_hi, grad, 0.0)
        worst = int(np.argmax(viol))
        if viol[worst] <= 1e-12:
            return np.minimum(np.maximum(x, lo), hi), it
        active_lo[worst] = False
        active_hi[worst] = False
    return np.minimum(np.maximum(x, lo), hi), max_iter

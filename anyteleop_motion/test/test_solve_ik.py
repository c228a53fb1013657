"""The QP: box and rows hold, the working-set scheme gives the full problem's solution, fallbacks."""
from __future__ import annotations

import numpy as np

from anyteleop_motion.solve_ik import solve_ik, solve_qp


class Rows:
    """A working-set inequality set over fixed rows C dq >= l (like CollisionLimit)."""

    def __init__(self, C, l):
        self.C, self.l = C, l
        self.working = np.zeros(len(l), dtype=bool)

    def rows(self, relaxed=False):
        lo = np.minimum(self.l, 0) if relaxed else self.l
        return self.C[self.working], lo[self.working], np.full(int(self.working.sum()), 1e20)

    def refine(self, dq, relaxed=False):
        lo = np.minimum(self.l, 0) if relaxed else self.l
        v = (self.C @ dq < lo - 1e-7) & ~self.working
        self.working |= v
        return bool(v.any())


def test_working_set_matches_the_full_qp():
    rng = np.random.default_rng(1)
    for _ in range(50):
        n = 8
        A = rng.normal(size=(6, n))
        e = rng.normal(size=6)
        C = rng.normal(size=(12, n))
        l = rng.normal(size=12) * 0.1 - 0.05
        lb, ub = -np.ones(n), np.ones(n)
        H, g = A.T @ A + 1e-3 * np.eye(n), -A.T @ e
        full, ok, _ = solve_qp(H, g, lb, ub, C, l, np.full(12, 1e20))
        res = solve_ik([(A, e), (np.sqrt(1e-3) * np.eye(n), np.zeros(n))], n, 0.0, 0.0, [(lb, ub)], Rows(C, l))
        if ok:
            assert res.solved and not res.relaxed
            f_ws, f_full = (0.5 * x @ H @ x + g @ x for x in (res.dq, full))
            assert abs(f_ws - f_full) <= 1e-6 * (1 + abs(f_full))
            assert np.allclose(res.dq, full, atol=1e-3)        # (weakly curved directions: H has 1e-3 ones)
            assert np.all(C @ res.dq >= l - 1e-5)
            assert np.all(res.dq >= lb - 1e-9) and np.all(res.dq <= ub + 1e-9)


def test_boxes_intersect_and_always_contain_zero():
    n = 3
    A = np.eye(n)
    e = np.array([5.0, -5.0, 0.5])
    res = solve_ik([(A, e)], n, 0.0, 0.0, [(-np.ones(n), np.ones(n)), (np.array([0.2, -2, -2]), np.full(n, 2.0))])
    assert np.allclose(res.dq, [1.0, -1.0, 0.5], atol=1e-6)       # [0.2, 1] contains... clipped to 0 <= lb
    res = solve_ik([(A, e)], n, 0.0, 0.0, [(np.full(n, 0.5), np.full(n, 1.0))])
    assert np.all(res.dq >= -1e-9)                                 # lb raised above 0 becomes 0


def test_infeasible_rows_are_relaxed_then_hold():
    n = 2
    A = np.eye(n)
    e = np.array([1.0, 0.0])
    # a row demanding dq0 >= 5 with |dq| <= 1: infeasible; relaxed it becomes dq0 >= 0
    rows = Rows(np.array([[1.0, 0.0]]), np.array([5.0]))
    rows.working[:] = True
    res = solve_ik([(A, e)], n, 0.0, 0.0, [(-np.ones(n), np.ones(n))], rows)
    assert res.solved and res.relaxed
    assert res.dq[0] >= -1e-9

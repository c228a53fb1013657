"""One differential-IK step as a QP (proxsuite): min sum |J dq - e|^2 + lm |e_pose|^2 |dq|^2
subject to box limits and linear inequality rows."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from proxsuite import proxqp


@dataclass
class IKResult:
    dq: np.ndarray
    solved: bool
    relaxed: bool          # the collision rows had to be relaxed (pairs inside the buffer)
    n_rows: int
    iterations: int


class QPSolver:
    """Dense proxsuite QPs with box constraints, one warm-started problem object per size.

    Consecutive IK steps are similar, so each solve starts from the previous
    solution of the same size (``WARM_START_WITH_PREVIOUS_RESULT``).
    """

    def __init__(self, eps: float = 1e-7, max_iter: int = 100) -> None:
        self.eps = eps
        self.max_iter = max_iter
        self._qps: dict[tuple[int, int], proxqp.dense.QP] = {}

    def _qp(self, n: int, n_in: int) -> tuple[proxqp.dense.QP, bool]:
        key = (n, n_in)
        qp = self._qps.get(key)
        if qp is not None:
            return qp, False
        qp = proxqp.dense.QP(n, 0, n_in, True)
        st = qp.settings
        st.eps_abs = self.eps
        st.eps_rel = 0.0
        st.check_duality_gap = True
        st.eps_duality_gap_abs = self.eps
        st.eps_duality_gap_rel = 0.0
        st.max_iter = self.max_iter
        st.verbose = False
        st.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._qps[key] = qp
        return qp, True

    def solve(self, H, g, lb, ub, C, l, u) -> tuple[np.ndarray, bool, int]:
        n, n_in = len(g), C.shape[0]
        qp, new = self._qp(n, n_in)
        args = (H, g, None, None, C if n_in else None, l if n_in else None, u if n_in else None, lb, ub)
        if new:
            qp.init(*args)
        else:
            qp.update(*args)
        qp.solve()
        st = qp.results.info.status
        x = np.asarray(qp.results.x, dtype=float).copy()
        ok = st == proxqp.QPSolverOutput.PROXQP_SOLVED and bool(np.all(np.isfinite(x)))
        if not ok:                                 # do not warm-start the next problem from garbage
            del self._qps[(n, n_in)]
        return x, ok, int(qp.results.info.iter)



def solve_qp(H: np.ndarray, g: np.ndarray, lb: np.ndarray, ub: np.ndarray,
             C: np.ndarray, l: np.ndarray, u: np.ndarray, solver: QPSolver | None = None) -> \
        tuple[np.ndarray, bool, int]:
    """min 1/2 x'Hx + g'x s.t. lb <= x <= ub, l <= Cx <= u; returns (x, solved, iterations)."""
    return (solver or QPSolver()).solve(H, g, lb, ub, C, l, u)


def solve_ik(tasks: list[tuple[np.ndarray, np.ndarray]], nq: int, lm_damping: float, pose_error_sq: float,
             boxes: list[tuple[np.ndarray, np.ndarray]], rows=None, max_rounds: int = 6,
             tolerance: float = 1e-6, solver: QPSolver | None = None) -> IKResult:
    """Assemble and solve the QP.

    ``tasks``: list of (J, e); ``boxes``: list of (lb, ub), intersected; ``rows``: an object with
    ``rows(relaxed) -> (C, l, u)`` and ``refine(dq, relaxed) -> bool`` (a working-set inequality
    limit such as CollisionLimit), or None. If the strict problem fails, the rows are relaxed
    (pairs inside the buffer need only not approach); if that fails too, dq = 0 (hold).
    """
    H = np.zeros((nq, nq))
    g = np.zeros(nq)
    for J, e in tasks:
        H += J.T @ J
        g -= J.T @ e
    H[np.diag_indices(nq)] += lm_damping * pose_error_sq
    lb = np.full(nq, -np.inf)
    ub = np.full(nq, np.inf)
    for lo, hi in boxes:
        lb = np.maximum(lb, lo)
        ub = np.minimum(ub, hi)
    lb = np.minimum(lb, 0.0)            # dq = 0 is always box-feasible
    ub = np.maximum(ub, 0.0)
    empty = (np.zeros((0, nq)), np.zeros(0), np.zeros(0))
    if rows is not None and hasattr(rows, 'limit_to_box'):
        rows.limit_to_box(lb, ub)
    iterations = 0
    n_rows = 0
    for relaxed in (False, True):
        x = None
        for _ in range(max_rounds):
            C, l, u = rows.rows(relaxed) if rows is not None else empty
            x, ok, it = solve_qp(H, g, lb, ub, C, l, u, solver)
            iterations += it
            n_rows = C.shape[0]
            if not ok or (C.shape[0] and float(np.max(l - C @ x)) > tolerance):
                x = None
                break
            x = np.clip(x, lb, ub)
            if rows is None or not rows.refine(x, relaxed):
                return IKResult(x, True, relaxed, n_rows, iterations)
        if x is not None:               # rounds exhausted: the last solution, rows partly unchecked
            return IKResult(x, True, relaxed, n_rows, iterations)
    return IKResult(np.zeros(nq), False, True, n_rows, iterations)

"""Box-constrained robust Gauss-Newton / Levenberg-Marquardt (pure numpy).

Minimises

    E(x) = sum_i c_i rho(|r_i(x)|) + beta |x - x_ref|^2     s.t.  lo <= x <= hi

where ``r_i`` are residual blocks (3-vectors or scalars) with analytic
Jacobians (from pinocchio, see :mod:`kinematics`). Each iteration builds the
generalised Gauss-Newton model of ``E`` (the exact curvature of the loss of
the residual, the Gauss-Newton approximation of the kinematics), adds
a box trust region (``|dx|_inf <= radius``, adapted from the ratio of actual
to predicted decrease) to the joint bounds and solves that box-constrained QP
exactly (:func:`box_qp.solve_box_qp`); a step is kept only if ``E``
decreases. The iterates always satisfy the bounds.

Curvature models (``SolverOptions.curvature``, chosen by measurement, see
docs/retargeting.md):

* ``newton`` (default): the generalised Gauss-Newton Hessian plus the
  kinematic second-order term ``sum_i drho_i/dr_i . d2 r_i/dx2`` (analytic,
  from the joint axes and Jacobians), used whenever the sum is positive
  definite, else the Gauss-Newton part alone. Retargeting residuals are large
  (a robot hand cannot match a human hand), so Gauss-Newton alone converges
  only linearly.
* ``gauss_newton``: the exact curvature of the loss of the residual, the
  Gauss-Newton approximation of the kinematics.
* ``irls``: the isotropic iteratively-reweighted-least-squares curvature
  (``rho'/s`` in every direction).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from anyteleop_retargeting.box_qp import positive_definite, solve_box_qp
from anyteleop_retargeting.losses import Loss

#: residual function: x -> (r (k, d), J (k, d, n), second_order or None) where
#: second_order(lam (k, d)) = sum_i lam_i . d2 r_i / dx2  (n x n)
ResidualFn = Callable[[np.ndarray], tuple]


CURVATURES = ('newton', 'gauss_newton', 'irls')


@dataclass
class SolverOptions:
    max_iterations: int = 30
    #: stop when the predicted decrease of E of the last step is below this (absolute)
    cost_tolerance: float = 1e-10
    #: stop when the largest joint step is below this (rad or m)
    step_tolerance: float = 1e-6
    #: stop after an accepted step when the largest component of the projected gradient of E (the
    #: gradient without the components that push a variable against the bound it sits on) is below this;
    #: 0 disables the test
    gradient_tolerance: float = 1e-5
    #: initial trust radius (largest joint step, rad or m) and its bounds
    trust_radius: float = 0.2
    min_trust_radius: float = 1e-7
    max_trust_radius: float = 2.0
    curvature: str = 'newton'         # 'newton', 'gauss_newton' or 'irls'

    def __post_init__(self) -> None:
        if self.curvature not in CURVATURES:
            raise ValueError(f'solver curvature must be one of {CURVATURES}, got {self.curvature!r}')
        if self.max_iterations < 1:
            raise ValueError('solver max_iterations must be >= 1')


@dataclass
class SolveResult:
    x: np.ndarray
    cost: float
    iterations: int
    evaluations: int
    converged: bool
    residuals: np.ndarray          # (k, d) at the solution


class RobustGaussNewton:
    """The retargeting solver; one instance per optimiser (it keeps no state between solves)."""

    def __init__(self, options: SolverOptions | None = None) -> None:
        self.options = options or SolverOptions()

    @staticmethod
    def cost(r: np.ndarray, x: np.ndarray, weights: np.ndarray, loss: Loss, beta: float,
             x_ref: np.ndarray) -> float:
        s = np.sqrt((r * r).sum(axis=1))
        dx = x - x_ref
        return float(weights @ loss.value(s) + beta * (dx @ dx))

    def solve(self, fn: ResidualFn, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray,
              weights: np.ndarray, loss: Loss, beta: float, x_ref: np.ndarray) -> SolveResult:
        opt = self.options
        n = x0.shape[0]
        x = np.minimum(np.maximum(np.asarray(x0, dtype=float), lo), hi)
        ev = _Evaluation(fn(x), x, weights, loss, beta, x_ref)
        evals = 1
        radius = opt.trust_radius
        eye2b = 2.0 * beta * np.eye(n)
        converged = False
        it = 0
        H = g = None
        for it in range(1, opt.max_iterations + 1):  # noqa: B007 - it is reported
            if H is None:
                H, g = self._model(ev, x, weights, beta, x_ref, eye2b, lo, hi)
            dx, _ = solve_box_qp(H, g, np.maximum(lo - x, -radius), np.minimum(hi - x, radius))
            pred = -(g @ dx + 0.5 * dx @ (H @ dx))
            step = float(np.max(np.abs(dx)))
            if pred < opt.cost_tolerance or step < opt.step_tolerance:
                converged = True
                break
            x_new = np.minimum(np.maximum(x + dx, lo), hi)
            ev_new = _Evaluation(fn(x_new), x_new, weights, loss, beta, x_ref)
            evals += 1
            actual = ev.cost - ev_new.cost
            ratio = actual / pred
            if ratio < 0.25:
                radius = 0.25 * step
            elif ratio > 0.75 and step > 0.99 * radius:
                radius = min(2.0 * radius, opt.max_trust_radius)
            if actual > 0:
                x, ev = x_new, ev_new
                H = None
                if actual < opt.cost_tolerance or projected_gradient_max(ev.g, x, lo, hi) < opt.gradient_tolerance:
                    converged = True
                    break
            elif radius < opt.min_trust_radius:
                converged = True              # no descent left at this precision
                break
        return SolveResult(x, ev.cost, it, evals, converged, ev.r)

    def _model(self, ev: '_Evaluation', x, weights, beta, x_ref, eye2b, lo=None, hi=None):
        """Gradient and Hessian model of E at x (see the module docstring)."""
        J, Ju, g = ev.J, ev.Ju, ev.g
        k, d, n = J.shape
        a = ev.b if self.options.curvature == 'irls' else ev.a
        Jf = J.reshape(k * d, n)
        # sum_i w_i J_i^T (a_i u u^T + b_i (I - u u^T)) J_i
        H = (Jf.T * np.repeat(weights * ev.b, d)) @ Jf + (Ju.T * (weights * (a - ev.b))) @ Ju + eye2b
        if ev.so is not None and self.options.curvature == 'newton':
            Hn = H + ev.so(ev.wd[:, None] * ev.u)
            if positive_definite(Hn):
                return Hn, g
            if lo is not None:
                # Often indefinite only along joints held at a bound by the gradient (they stay there):
                # keep the Newton model on the free joints, decouple the held ones (Gauss-Newton diagonal).
                held = ((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0))
                if held.any() and not held.all():
                    free = ~held
                    Hm = Hn.copy()
                    Hm[held, :] = 0.0
                    Hm[:, held] = 0.0
                    Hm[held, held] = np.diag(H)[held]
                    if positive_definite(Hm[np.ix_(free, free)]):
                        return Hm, g
        return H, g


def projected_gradient_max(g: np.ndarray, x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Largest |component| of the gradient ``g`` at ``x`` after dropping the components that push a variable
    at a bound against it (zero exactly at a KKT point of the box-constrained problem)."""
    pg = np.where(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)), 0.0, g)
    return float(np.max(np.abs(pg))) if pg.size else 0.0


class _Evaluation:
    """Residuals, Jacobians, loss terms and the gradient of E at one point (computed once, reused by the model)."""

    __slots__ = ('r', 'J', 'so', 's', 'drho', 'a', 'b', 'cost', 'u', 'Ju', 'wd', 'g')

    def __init__(self, out, x, weights, loss: Loss, beta, x_ref) -> None:
        self.r, self.J, self.so = out
        self.s = np.sqrt((self.r * self.r).sum(axis=1))
        rho, self.drho, self.a, self.b = loss.terms(self.s)
        dx = x - x_ref
        self.cost = float(weights @ rho + beta * (dx @ dx))
        self.u = self.r / np.maximum(self.s, 1e-12)[:, None]              # (k, d) unit residuals
        self.Ju = np.einsum('kd,kdn->kn', self.u, self.J)                  # u^T J per block (k, n)
        self.wd = weights * self.drho
        self.g = self.wd @ self.Ju + 2.0 * beta * dx

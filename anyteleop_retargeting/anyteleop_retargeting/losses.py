"""Robust losses of a residual's norm (pure numpy).

A loss maps the norm ``s = |r|`` of one residual block (a 3-vector or a
scalar) to a cost ``rho(s)``. The solver needs, per block, the value, the
first derivative and the curvature of ``rho(|r|)`` with respect to ``r``:

    d rho / d r   = rho'(s) * r / s
    d2 rho / d r2 = rho''(s) * u u^T + rho'(s) / s * (I - u u^T),   u = r / s

:meth:`Loss.terms` returns ``rho``, ``rho'`` and the two curvature factors
``a = rho''`` (along the residual) and ``b = rho'/s`` (across it). Both are
non-negative for the convex losses here, so the generalised Gauss-Newton
Hessian built from them is positive semidefinite.
"""
from __future__ import annotations

import numpy as np

_TINY = 1e-12


class Loss:
    """Base class: ``terms(s) -> (rho, drho, a, b)``, arrays shaped like ``s``."""

    name = 'base'

    def terms(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def value(self, s: np.ndarray) -> np.ndarray:
        return self.terms(np.asarray(s, dtype=float))[0]


class SquaredLoss(Loss):
    """``rho(s) = s^2 / 2``: plain least squares."""

    name = 'squared'

    def terms(self, s):
        one = np.ones_like(s)
        return 0.5 * s * s, s, one, one


class HuberLoss(Loss):
    """Smooth-L1 (PyTorch ``SmoothL1Loss(beta=delta)``, the peer's loss).

    ``rho(s) = s^2 / (2 delta)`` for ``s < delta``, ``s - delta / 2`` beyond:
    quadratic near zero, linear for outliers (a bad keypoint pulls with a
    bounded force).
    """

    name = 'huber'

    def __init__(self, delta: float = 0.02) -> None:
        if not delta > 0:
            raise ValueError(f'huber delta must be > 0, got {delta}')
        self.delta = float(delta)

    def terms(self, s):
        d = self.delta
        quad = s < d
        drho = np.minimum(s / d, 1.0)                       # s / d inside, 1 beyond
        rho = np.where(quad, 0.5 * s * drho, s - 0.5 * d)
        a = quad / d                                        # 1 / d inside, 0 beyond
        b = np.where(quad, 1.0 / d, 1.0 / np.maximum(s, _TINY))   # rho' / s (its limit 1 / d at s = 0)
        return rho, drho, a, b


def make_loss(kind: str, delta: float = 0.02) -> Loss:
    kind = kind.lower()
    if kind in ('huber', 'smooth_l1'):
        return HuberLoss(delta)
    if kind in ('squared', 'l2', 'quadratic'):
        return SquaredLoss()
    raise ValueError(f'unknown loss {kind!r} (known: huber, squared)')

"""Low-pass filter of the joint targets (pure numpy)."""
from __future__ import annotations

import numpy as np


class LowPassFilter:
    """First-order filter ``y += alpha (x - y)``; ``alpha = 1`` passes the input through.

    The output is a convex combination of past inputs, so it stays inside any
    box (joint limits) and any affine coupling (mimic joints) the inputs satisfy.
    """

    def __init__(self, alpha: float) -> None:
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f'low-pass alpha must be in (0, 1], got {alpha}')
        self.alpha = float(alpha)
        self.y: np.ndarray | None = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self.y is None or self.alpha >= 1.0:
            self.y = x.copy()
        else:
            self.y = self.y + self.alpha * (x - self.y)
        return self.y.copy()

    def reset(self) -> None:
        self.y = None

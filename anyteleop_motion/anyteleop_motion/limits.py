"""IK limits: box bounds on the step dq, and linear inequality rows ``l <= C dq <= u``."""
from __future__ import annotations

import numpy as np

from anyteleop_motion.collision import CollisionModel
from anyteleop_motion.configuration import Configuration

INF = 1e20


class ConfigurationLimit:
    """q + dq stays within [lower, upper] (when q is already outside, dq may not push further out)."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)

    def box(self, conf: Configuration) -> tuple[np.ndarray, np.ndarray]:
        lb = np.minimum(self.lower - conf.q, 0.0)
        ub = np.maximum(self.upper - conf.q, 0.0)
        return lb, ub


class StepLimit:
    """|dq_j| <= v_max_j * horizon_s (a velocity limit over the IK horizon); ``frozen`` joints get 0."""

    def __init__(self, v_max: np.ndarray, horizon_s: float) -> None:
        self.bound = np.asarray(v_max, dtype=float) * horizon_s
        self.frozen = np.zeros(len(self.bound), dtype=bool)

    def box(self, conf: Configuration) -> tuple[np.ndarray, np.ndarray]:
        b = np.where(self.frozen, 0.0, self.bound)
        return -b, b


class CollisionLimit:
    """Velocity damper on every checked pair closer than ``influence_distance``.

    With d the pair's signed distance and d_s = margin + buffer:
    ``J_d dq >= -gain * (d - d_s)``: the linearised distance after the step keeps
    at least ``d_s + (1 - gain)(d - d_s)``, so the pair approaches d_s
    geometrically and never crosses it to first order. Pairs already inside
    d_s must move apart (``relaxed``: must not approach further).

    The rows are handed to the QP as a working set (an exact active-set
    scheme): the QP is solved with the rows that were binding recently, and
    rows its solution violates are added until it satisfies all of them (the
    solution of a problem with fewer constraints that satisfies all of them is
    optimal for the full problem).
    """

    def __init__(self, collision: CollisionModel, margin: np.ndarray, buffer: float,
                 influence_distance: float, gain: float) -> None:
        self.collision = collision
        self.margin = margin          # per-pair effective margin (array, shared with the safety filter)
        self.buffer = buffer
        self.influence = influence_distance
        self.gain = gain
        self._J = np.zeros((0, collision.robot.nq))
        self._lo = np.zeros(0)
        self._active = np.zeros(0, dtype=int)
        self._working = np.zeros(0, dtype=bool)
        self._recent: set[int] = set()

    def begin(self, conf: Configuration, distances: np.ndarray) -> None:
        """Linearise every pair within the influence distance at conf.q (``distances`` exact there)."""
        active = np.flatnonzero(distances < self.influence)
        J = self.collision.distance_jacobians(active, conf.data)
        keep = np.linalg.norm(J, axis=1) > 1e-9   # no joint changes this distance: nothing to constrain
        self._active, self._J = active[keep], J[keep]
        d = distances[self._active]
        self._lo = -self.gain * (d - (self.margin[self._active] + self.buffer))
        self._working = np.array([k in self._recent for k in self._active.tolist()], dtype=bool)

    def limit_to_box(self, lb: np.ndarray, ub: np.ndarray, fraction: float = 0.5) -> None:
        """A row asking a pair to move apart by more than ``fraction`` of what the box allows
        alone is lowered to that (a pair inside the buffer whose joints sit at their limits
        must not make the whole QP infeasible; it still may not approach)."""
        if len(self._lo) == 0:
            return
        best = np.maximum(self._J * lb, self._J * ub).sum(axis=1)     # max of J dq over the box
        self._lo = np.minimum(self._lo, np.maximum(fraction * best, 0.0))

    @property
    def n_active(self) -> int:
        return len(self._active)

    def rows(self, relaxed: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        lo = self._lo[self._working]
        if relaxed:
            lo = np.minimum(lo, 0.0)
        return self._J[self._working], lo, np.full(len(lo), INF)

    def refine(self, dq: np.ndarray, relaxed: bool = False, tol: float = 1e-7) -> bool:
        """Add the rows dq violates to the working set; True if any was added."""
        if len(self._active) == 0:
            return False
        lo = np.minimum(self._lo, 0.0) if relaxed else self._lo
        violated = (self._J @ dq < lo - tol) & ~self._working
        if not violated.any():
            self._recent = set(self._active[self._working].tolist())
            return False
        self._working |= violated
        return True

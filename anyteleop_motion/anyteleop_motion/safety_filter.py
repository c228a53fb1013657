"""Safety filter: a command state is published only if a verified stop exists from it.

Invariant: the filter always holds a *fallback* — a jerk-limited braking
trajectory (Ruckig, velocity interface to rest) starting at the last published
state — that was verified to stay within the position limits and above the
collision margin at every cycle sample until rest. Each cycle:

1. the tracking proposal s1 (one cycle ahead) gets its own braking trajectory B;
2. B is sampled at the cycle times (the states that would be published while
   braking); the samples must stay within the position limits, and every
   checked pair must keep ``d >= margin_k`` at every sample. A pair is
   certified without evaluation where ``d(q_r) - bound_k . |q_s - q_r| >=
   margin_k`` for a sample r where its distance is known (first q0), with
   ``bound`` the configuration-independent Lipschitz bounds of the collision
   model; the remaining (pair, sample) combinations are evaluated with hull
   distances (conservative advancement along the braking samples);
3. accepted: publish s1, B becomes the fallback; rejected: publish the
   fallback's next sample (the robot brakes along a verified trajectory).

The published stream therefore never leaves the position limits nor comes
closer than the margin at a cycle sample (for hull geometry, which contains the
meshes), and velocity/acceleration/jerk stay within Ruckig's limits because
every switch happens at a shared state.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from anyteleop_motion.collision import CollisionModel
from anyteleop_motion.streaming import JointStreamer, MotionState, PlannedTrajectory


@dataclass
class FilterStats:
    accepted: int = 0
    rejected: dict[str, int] = field(default_factory=lambda: {'position_limit': 0, 'collision': 0,
                                                             'ruckig': 0, 'budget': 0})
    sampled_pairs: int = 0          # pair evaluations spent on sampling braking trajectories

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())


class SafetyFilter:
    def __init__(self, collision: CollisionModel, streamer: JointStreamer, lower: np.ndarray,
                 upper: np.ndarray, margin: np.ndarray, sample_budget: int = 800,
                 distance_tolerance: float = 2e-5) -> None:
        self.collision = collision
        self.streamer = streamer
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.margin = margin                  # per-pair effective margin (shared array)
        self.sample_budget = sample_budget
        self.tolerance = distance_tolerance   # GJK distances are accurate to ~1e-6 m: keep clear of that
        self.dt = streamer.dt
        self.stats = FilterStats()
        self.fallback: PlannedTrajectory | None = None
        self.t_fallback = 0.0

    def reset(self, state: MotionState) -> None:
        """Start from a state at rest (the robot's measured joint state)."""
        self.fallback = PlannedTrajectory(None, MotionState.rest(state.q))
        self.t_fallback = 0.0

    @property
    def braking(self) -> bool:
        """True while the published stream follows a fallback that has not reached rest."""
        return self.fallback is not None and self.t_fallback < self.fallback.duration - 1e-12

    def verify(self, q0: np.ndarray, d0: np.ndarray, brake: PlannedTrajectory) -> str | None:
        """None if the braking trajectory is safe at every cycle sample (see module doc), else the reason."""
        Q = brake.samples()                                   # (n_samples, nq), t = 0, dt, ..., duration
        lo, hi = Q.min(axis=0), Q.max(axis=0)
        # a joint already outside its limit may not go further out (never freeze the robot there)
        if np.any(lo < np.minimum(self.lower, q0) - 1e-9) or np.any(hi > np.maximum(self.upper, q0) + 1e-9):
            return 'position_limit'
        P = self.collision.pair_bound
        D = np.abs(Q - q0).max(axis=0)
        slack = d0 - P @ D - (self.margin + self.tolerance)
        unsure = np.flatnonzero(slack < 0.0)
        if len(unsure) == 0:
            return None
        # conservative advancement along the samples: a pair's distance evaluated at sample r
        # certifies every later sample s with d_r - P_k |q_s - q_r| >= margin_k. ``first[k]`` is the
        # first sample that pair k's current reference does not certify; the next evaluation is at
        # the smallest of them, for the pairs due there, which then get a new reference (and only
        # their ``first`` is recomputed).
        Pu = P[unsure]
        margin = self.margin[unsure] + self.tolerance
        n_s = len(Q)
        first = self._first_uncertified(d0[unsure] - np.abs(Q - q0) @ Pu.T, margin, 0, n_s)
        evaluations = 0
        while True:
            s = int(first.min())
            if s >= n_s:
                break
            need = np.flatnonzero(first == s)
            evaluations += len(need)
            if evaluations > self.sample_budget:
                self.stats.sampled_pairs += evaluations
                return 'budget'
            self.collision.update(Q[s])
            d = self.collision.pair_distances(unsure[need])
            if np.any(d < margin[need]):
                self.stats.sampled_pairs += evaluations
                return 'collision'
            if s + 1 < n_s:
                lower = d[None, :] - np.abs(Q[s + 1:] - Q[s]) @ Pu[need].T
                first[need] = self._first_uncertified(lower, margin[need], s + 1, n_s)
            else:
                first[need] = n_s
        self.stats.sampled_pairs += evaluations
        return None

    @staticmethod
    def _first_uncertified(lower: np.ndarray, margin: np.ndarray, offset: int, n_s: int) -> np.ndarray:
        """Per column (pair) of ``lower`` (samples offset.., pairs), the first sample whose bound is
        below the pair's margin, or n_s when every sample is certified."""
        bad = lower < margin[None, :]
        return np.where(bad.any(axis=0), offset + bad.argmax(axis=0), n_s)

    def step(self, q0: np.ndarray, d0: np.ndarray, proposal: MotionState | None) -> tuple[MotionState, bool]:
        """The state to publish this cycle and whether it is the proposal.

        q0: the last published position; d0: the pair distances at q0; proposal: the
        tracking state one cycle ahead, or None to brake (stale target, hold, fault).
        """
        if proposal is not None:
            brake = self.streamer.plan_brake(proposal)
            reason = 'ruckig' if brake is None else self.verify(q0, d0, brake)
            if reason is None:
                self.stats.accepted += 1
                self.fallback = brake
                self.t_fallback = 0.0
                return proposal, True
            self.stats.rejected[reason] += 1
        self.t_fallback = min(self.t_fallback + self.dt, self.fallback.duration)
        return self.fallback.at(self.t_fallback), False

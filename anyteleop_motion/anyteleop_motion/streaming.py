"""Jerk-limited streaming of joint targets with Ruckig (pure Python, no rclpy).

Every cycle the streamer plans a time-optimal, jerk-limited trajectory from the
current command state (position, velocity, acceleration) to the latest joint
target and samples it one cycle ahead; it also plans braking trajectories
(velocity interface, to zero velocity and acceleration) for the safety filter.
Both respect the per-joint velocity, acceleration and jerk limits, and the
state is continuous (position, velocity, acceleration) across re-plans.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import (ControlInterface, DurationDiscretization, InputParameter, Result, Ruckig,
                    Synchronization, Trajectory)


@dataclass
class MotionState:
    """Position, velocity, acceleration of all joints (command order)."""
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray

    @classmethod
    def rest(cls, q: np.ndarray) -> 'MotionState':
        q = np.asarray(q, dtype=float).copy()
        return cls(q, np.zeros_like(q), np.zeros_like(q))

    def copy(self) -> 'MotionState':
        return MotionState(self.q.copy(), self.v.copy(), self.a.copy())

    def at_rest(self, tol: float = 1e-9) -> bool:
        return bool(np.all(np.abs(self.v) <= tol) and np.all(np.abs(self.a) <= tol))


class PlannedTrajectory:
    """A Ruckig trajectory starting at t = 0 from a known state; ``at(t)`` samples it."""

    def __init__(self, traj: Trajectory | None, start: MotionState, rest_at_end: bool = False,
                 dt: float = 0.0) -> None:
        self.traj = traj
        self.dt = dt
        self.start = start
        self.rest_at_end = rest_at_end
        self.duration = float(traj.duration) if traj is not None else 0.0

    def at(self, t: float) -> MotionState:
        """The state at time t (clamped to [0, duration])."""
        if self.traj is None:
            return self.start.copy()
        t = min(max(t, 0.0), self.duration)
        p, v, a = self.traj.at_time(t)
        s = MotionState(np.array(p), np.array(v), np.array(a))
        if self.rest_at_end and t >= self.duration:
            s.v[:] = 0.0
            s.a[:] = 0.0
        return s

    def samples(self, dt: float | None = None) -> np.ndarray:
        """Positions at t = 0, dt, 2 dt, ..., duration (rows). ``dt`` defaults to the planning cycle.

        (Ruckig 0.19's ``position_extrema`` of velocity-interface trajectories reported wrong minima
        here, so limits are checked on these samples: exactly the states that get published.)
        """
        if self.traj is None:
            return self.start.q[None, :].copy()
        dt = dt or self.dt
        n = int(np.floor(self.duration / dt + 1e-6))
        times = [k * dt for k in range(n + 1)]
        if self.duration - times[-1] > 1e-9:
            times.append(self.duration)
        return np.array([self.traj.at_time(t)[0] for t in times])


class JointStreamer:
    """Ruckig planning with fixed limits for n joints at a cycle time dt."""

    def __init__(self, v_max: np.ndarray, a_max: np.ndarray, j_max: np.ndarray, dt: float) -> None:
        self.n = len(v_max)
        self.dt = float(dt)
        self.v_max = np.asarray(v_max, dtype=float)
        self.a_max = np.asarray(a_max, dtype=float)
        self.j_max = np.asarray(j_max, dtype=float)
        self._otg = Ruckig(self.n, self.dt)
        self._inp = InputParameter(self.n)
        self._inp.max_velocity = self.v_max.tolist()
        self._inp.max_acceleration = self.a_max.tolist()
        self._inp.max_jerk = self.j_max.tolist()
        self._inp.duration_discretization = DurationDiscretization.Discrete
        self.errors = 0

    def _set_state(self, s: MotionState) -> None:
        inp = self._inp
        # numerical noise can put a state a hair over a limit: Ruckig would then report an error
        inp.current_position = s.q.tolist()
        inp.current_velocity = np.clip(s.v, -self.v_max, self.v_max).tolist()
        inp.current_acceleration = np.clip(s.a, -self.a_max, self.a_max).tolist()

    def plan_to(self, s: MotionState, q_target: np.ndarray, v_target: np.ndarray | None = None) -> \
            PlannedTrajectory | None:
        """Time-optimal trajectory from s to (q_target, v_target, a = 0); None on a Ruckig error."""
        inp = self._inp
        self._set_state(s)
        inp.control_interface = ControlInterface.Position
        inp.synchronization = Synchronization.Phase
        inp.target_position = np.asarray(q_target, dtype=float).tolist()
        inp.target_velocity = (np.zeros(self.n) if v_target is None else
                               np.clip(v_target, -self.v_max, self.v_max)).tolist()
        inp.target_acceleration = [0.0] * self.n
        return self._calculate(s)

    def plan_brake(self, s: MotionState) -> PlannedTrajectory | None:
        """Fastest stop (each joint independently) from s; None on a Ruckig error."""
        if s.at_rest():
            return PlannedTrajectory(None, MotionState.rest(s.q), dt=self.dt)
        inp = self._inp
        self._set_state(s)
        inp.control_interface = ControlInterface.Velocity
        inp.synchronization = Synchronization.No
        inp.target_velocity = [0.0] * self.n
        inp.target_acceleration = [0.0] * self.n
        return self._calculate(s, rest_at_end=True)

    def _calculate(self, s: MotionState, rest_at_end: bool = False) -> PlannedTrajectory | None:
        """Ruckig on the input set up from s; None (counted in ``errors``) on a Ruckig error."""
        traj = Trajectory(self.n)
        res = self._otg.calculate(self._inp, traj)
        if res not in (Result.Working, Result.Finished):
            self.errors += 1
            return None
        return PlannedTrajectory(traj, s.copy(), rest_at_end=rest_at_end, dt=self.dt)

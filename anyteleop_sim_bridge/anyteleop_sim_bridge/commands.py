"""Joint commands: validation of incoming trajectories and their sampling in time (pure numpy).

A command is what the motion node publishes (``trajectory_msgs/JointTrajectory``):
joint names and one point or a short horizon of points, each with
``time_from_start``. The node converts the ROS message into plain lists and
calls :meth:`CommandValidator.parse`; a malformed command becomes a
:class:`Rejection` with a reason (counted in diagnostics as
``rejected.<reason>``), never an exception and never a partial command.

Reasons: ``no_joints``, ``unknown_joint``, ``duplicate_joint``, ``no_points``,
``wrong_length`` (positions or velocities not one per joint name),
``non_finite`` (NaN/inf anywhere), ``bad_time`` (negative or decreasing
``time_from_start``). Positions outside the joint limits are not rejected but
clamped to the limit and counted (``clamped``).

A command may name a subset of the robot's joints (e.g. only the hand); the
other joints keep their previous targets.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

REJECTION_REASONS = ('no_joints', 'unknown_joint', 'duplicate_joint', 'no_points', 'wrong_length',
                     'non_finite', 'bad_time')


@dataclass(frozen=True)
class Rejection:
    reason: str
    detail: str


@dataclass
class TrajectoryPoint:
    time_from_start: float
    positions: Sequence[float]
    velocities: Sequence[float] = ()


def points_from_msg(msg) -> list[TrajectoryPoint]:
    """The points of a ``trajectory_msgs/JointTrajectory`` (duck-typed: no ROS import here)."""
    return [TrajectoryPoint(p.time_from_start.sec + p.time_from_start.nanosec * 1e-9,
                            list(p.positions), list(p.velocities)) for p in msg.points]


@dataclass
class JointCommand:
    """A validated command over ``indices`` (into the robot's joint list), times relative to its start.

    ``clamped`` counts the position values that were outside the limits (and were clamped).
    """
    indices: np.ndarray            # int, robot joint indices commanded
    times: np.ndarray              # (P,) seconds from start, non-decreasing
    positions: np.ndarray          # (P, J)
    velocities: np.ndarray | None  # (P, J) or None when the command gave none
    clamped: int = 0
    start_time: float = 0.0        # in the consumer's clock (sim time), set on acceptance
    hold: np.ndarray | None = None  # previous targets of the commanded joints, set on acceptance

    def sample(self, t: float, hold: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Target positions and velocities at consumer time ``t``.

        ``hold`` is the previous target of the commanded joints: a trajectory
        whose first point is in the future is interpolated from it (as
        ros2_control's JointTrajectoryController does). Past the last point the
        last positions are held with zero velocity.
        """
        tr = t - self.start_time
        if hold is None:
            hold = self.hold if self.hold is not None else self.positions[0]
        times, pos = self.times, self.positions
        if tr >= times[-1]:
            return pos[-1].copy(), np.zeros(pos.shape[1])
        if tr < times[0]:
            span = times[0]
            a = 0.0 if span <= 0 else max(tr, 0.0) / span
            q = hold + a * (pos[0] - hold)
            v = (pos[0] - hold) / span if span > 0 else np.zeros_like(hold)
            return q, v
        k = int(np.searchsorted(times, tr, side='right')) - 1
        k = min(max(k, 0), len(times) - 2)
        dt = times[k + 1] - times[k]
        a = 0.0 if dt <= 0 else (tr - times[k]) / dt
        q = pos[k] + a * (pos[k + 1] - pos[k])
        if self.velocities is not None:
            v = self.velocities[k] + a * (self.velocities[k + 1] - self.velocities[k])
        else:
            v = (pos[k + 1] - pos[k]) / dt if dt > 0 else np.zeros(pos.shape[1])
        return q, v


@dataclass
class CommandValidator:
    """Checks commands against one robot's joint names and position limits."""
    joint_names: Sequence[str]
    lower: np.ndarray
    upper: np.ndarray
    _index: dict[str, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._index = {n: i for i, n in enumerate(self.joint_names)}
        self.lower = np.asarray(self.lower, dtype=float)
        self.upper = np.asarray(self.upper, dtype=float)
        if len(self.lower) != len(self.joint_names) or len(self.upper) != len(self.joint_names):
            raise ValueError('limits must have one value per joint')

    def parse(self, names: Sequence[str], points: Sequence[TrajectoryPoint]) -> JointCommand | Rejection:
        names = list(names)
        if not names:
            return Rejection('no_joints', 'command names no joints')
        unknown = [n for n in names if n not in self._index]
        if unknown:
            return Rejection('unknown_joint', f'unknown joint names {unknown[:5]} (robot has {len(self._index)})')
        if len(set(names)) != len(names):
            return Rejection('duplicate_joint', 'a joint is named twice')
        if not points:
            return Rejection('no_points', 'trajectory has no points')
        n = len(names)
        times = np.empty(len(points))
        pos = np.empty((len(points), n))
        have_vel = any(len(p.velocities) for p in points)
        vel = np.zeros((len(points), n)) if have_vel else None
        for k, pt in enumerate(points):
            if len(pt.positions) != n:
                return Rejection('wrong_length', f'point {k}: {len(pt.positions)} positions for {n} joints')
            if have_vel and len(pt.velocities) != n:
                return Rejection('wrong_length', f'point {k}: {len(pt.velocities)} velocities for {n} joints')
            t = float(pt.time_from_start)
            if not math.isfinite(t):
                return Rejection('non_finite', f'point {k}: time_from_start is {t}')
            times[k] = t
            pos[k] = pt.positions
            if vel is not None:
                vel[k] = pt.velocities
        if not (np.all(np.isfinite(pos)) and (vel is None or np.all(np.isfinite(vel)))):
            return Rejection('non_finite', 'NaN or inf in positions/velocities')
        if times[0] < 0 or np.any(np.diff(times) < 0):
            return Rejection('bad_time', f'time_from_start must be >= 0 and non-decreasing, got {times.tolist()}')
        idx = np.array([self._index[nm] for nm in names], dtype=int)
        lo, hi = self.lower[idx], self.upper[idx]
        clamped = np.clip(pos, lo, hi)
        n_clamped = int(np.count_nonzero(clamped != pos))
        return JointCommand(idx, times, clamped, vel, clamped=n_clamped)

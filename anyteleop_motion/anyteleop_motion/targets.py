"""Validation of incoming targets and the operating state machine inputs (pure Python, no rclpy).

* ``WristTargetGate``: rejects non-finite or malformed poses, zero quaternions,
  stale stamps, stamps ahead of the clock (``stamp_in_future``,
  :mod:`anyteleop_core.timing`) and stamps before the last accepted one
  (``out_of_order``); clamps the position into the workspace box.
* ``HandTargetGate``: maps a JointState-like (names, positions) onto the hand
  joints (unknown names ignored, mimic joints filled), rejects non-finite
  values and length mismatches, clips into the command limits.
* ``DeviationMonitor``: measured vs commanded joints, with hysteresis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from anyteleop_core.timing import StampOrder
from anyteleop_core.transforms import quat_to_matrix, so3_exp, so3_log

from anyteleop_motion.config import SafetyConfig, Workspace
from anyteleop_motion.model import RobotModel


class TargetRejected(ValueError):
    """A target was refused; ``reason`` is the diagnostics key (``rejected.<reason>``)."""

    def __init__(self, reason: str, detail: str = '') -> None:
        super().__init__(f'{reason}: {detail}' if detail else reason)
        self.reason = reason
        self.detail = detail


@dataclass
class WristTarget:
    T: np.ndarray            # 4x4 in the base frame, position clamped into the workspace
    stamp: float             # capture time carried by the header (s)
    received: float          # local receipt time (s)
    clamped: bool            # the position was outside the workspace box


class WristTargetGate:
    """Validates wrist targets, clamps them into the workspace and estimates their velocity.

    The twist (linear m/s, angular rad/s, base axes) is the finite difference of
    consecutive accepted targets over their stamp difference, low-pass filtered
    with ``smoothing`` (weight of the newest difference); gaps longer than the
    target timeout reset it to zero.
    """

    def __init__(self, workspace: Workspace, safety: SafetyConfig, smoothing: float = 0.5) -> None:
        self.lo = np.array(workspace.min, dtype=float)
        self.hi = np.array(workspace.max, dtype=float)
        self.safety = safety
        self.smoothing = smoothing
        self.last: WristTarget | None = None
        self.twist = np.zeros(6)
        self.clamped_count = 0
        self.order = StampOrder()

    def accept(self, position, quat_xyzw, stamp: float, now: float) -> WristTarget:
        """Validate one pose; raises TargetRejected (nothing changes) or returns the accepted target."""
        try:
            p = np.asarray(position, dtype=float).reshape(3)
            q = np.asarray(quat_xyzw, dtype=float).reshape(4)
        except (TypeError, ValueError) as e:
            raise TargetRejected('malformed', str(e)) from e
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q)) and math.isfinite(stamp)):
            raise TargetRejected('non_finite', f'position {p}, quaternion {q}, stamp {stamp}')
        n = float(np.linalg.norm(q))
        if not 0.5 < n < 1.5:
            raise TargetRejected('bad_quaternion', f'|q| = {n:.3g}')
        if stamp > 0 and now - stamp > self.safety.max_target_age_s:
            raise TargetRejected('too_old', f'stamp {now - stamp:.3f} s old')
        bad = self.order.reason(stamp, now)
        if bad is not None:
            raise TargetRejected(*bad)
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(q / n)
        pc = np.clip(p, self.lo, self.hi)
        clamped = bool(np.any(pc != p))
        self.clamped_count += clamped
        T[:3, 3] = pc
        self.order.accept(stamp)
        prev = self.last
        self.last = WristTarget(T, stamp, now, clamped)
        self._update_twist(prev, self.last)
        return self.last

    def _update_twist(self, prev: WristTarget | None, cur: WristTarget) -> None:
        if prev is None:
            self.twist[:] = 0.0
            return
        dt = cur.stamp - prev.stamp if cur.stamp > 0 and prev.stamp > 0 else cur.received - prev.received
        if not 1e-3 <= dt <= self.safety.target_timeout_s:
            self.twist[:] = 0.0 if dt > self.safety.target_timeout_s else self.twist
            return
        raw = np.empty(6)
        raw[:3] = (cur.T[:3, 3] - prev.T[:3, 3]) / dt
        raw[3:] = so3_log(cur.T[:3, :3] @ prev.T[:3, :3].T) / dt
        self.twist += self.smoothing * (raw - self.twist)

    def predicted(self, now: float, max_horizon: float) -> np.ndarray:
        """The last target moved on by its twist for (now - receipt), at most max_horizon s, clamped."""
        T = self.last.T.copy()
        h = min(max(now - self.last.received, 0.0), max_horizon)
        if h > 0:
            T[:3, 3] = np.clip(T[:3, 3] + self.twist[:3] * h, self.lo, self.hi)
            T[:3, :3] = so3_exp(self.twist[3:] * h) @ T[:3, :3]
        return T

    def fresh(self, now: float) -> bool:
        return self.last is not None and now - self.last.received <= self.safety.target_timeout_s


class HandTargetGate:
    def __init__(self, robot: RobotModel, safety: SafetyConfig) -> None:
        self.robot = robot
        self.safety = safety
        self.hand_set = set(robot.hand_joints)
        self.target: np.ndarray | None = None       # full-length array; NaN where never given
        self.received: float | None = None
        self.ignored_names: set[str] = set()
        self.order = StampOrder()

    def accept(self, names, positions, now: float, stamp: float = 0.0) -> np.ndarray:
        """``stamp``: the header stamp (0 = unstamped): ahead of ``now`` or before the last accepted
        one it is rejected (``stamp_in_future``, ``out_of_order``)."""
        names = list(names)
        bad = self.order.reason(stamp, now) if math.isfinite(stamp) else ('non_finite', f'stamp {stamp}')
        if bad is not None:
            raise TargetRejected(*bad)
        try:
            pos = np.asarray(positions, dtype=float).reshape(-1)
        except (TypeError, ValueError) as e:
            raise TargetRejected('malformed', str(e)) from e
        if len(names) != len(pos):
            raise TargetRejected('malformed', f'{len(names)} names but {len(pos)} positions')
        if not np.all(np.isfinite(pos)):
            raise TargetRejected('non_finite', 'hand target positions')
        idx, val = [], []
        for n, x in zip(names, pos):
            if n in self.hand_set:
                idx.append(self.robot.joint_index[n])
                val.append(x)
            else:
                self.ignored_names.add(n)
        if not idx:
            raise TargetRejected('unknown_joints', f'none of {names[:4]}... is a hand joint')
        t = self.target.copy() if self.target is not None else np.full(self.robot.nq, np.nan)
        t[idx] = val
        for mm in self.robot.mimics:
            if mm.leader in idx and mm.follower not in idx:
                t[mm.follower] = mm.multiplier * t[mm.leader] + mm.offset
        ok = ~np.isnan(t)
        t[ok] = np.clip(t[ok], self.robot.lower_cmd[ok], self.robot.upper_cmd[ok])
        self.target = t
        self.received = now
        self.order.accept(stamp)
        return t

    def fresh(self, now: float) -> bool:
        return self.received is not None and now - self.received <= self.safety.target_timeout_s


class DeviationMonitor:
    """Flags a measured joint state far from the command (arm and, optionally, hand thresholds).

    ``deviating`` turns on beyond the threshold and off below half of it.
    """

    def __init__(self, robot: RobotModel, safety: SafetyConfig) -> None:
        th = np.full(robot.nq, np.inf)
        if safety.deviation_threshold is not None:
            th[robot.arm_idx] = safety.deviation_threshold
        if safety.hand_deviation_threshold is not None:
            th[robot.hand_idx] = safety.hand_deviation_threshold
        self.threshold = th
        self.deviating = False
        self.worst = 0.0
        self.worst_joint = ''
        self.names = robot.joint_names

    def update(self, measured: np.ndarray, commanded: np.ndarray) -> bool:
        err = np.abs(np.asarray(measured) - np.asarray(commanded))
        ratio = err / self.threshold
        k = int(np.argmax(ratio))
        self.worst, self.worst_joint = float(err[k]), self.names[k]
        if self.deviating:
            self.deviating = bool(ratio[k] > 0.5)
        else:
            self.deviating = bool(ratio[k] > 1.0)
        return self.deviating

"""The synthetic operator in the loop: where its hand goes next, from what it sees (pure numpy).

Each control step (:meth:`OperatorModel.step`) the operator

1. sees the scene as it was ``reaction_s`` ago (seeded per operator in ``reaction_range_s``, 150-250 ms):
   an :class:`~anyteleop_detection.synthetic.task_plans.Observation` (object poses, task state, the
   robot hand's *measured* pose, base frame);
2. asks its task plan for the goal of the robot hand (pose, finger posture, phase);
3. inverts the wrist mapping anchored where it stands: "my hand is here and the robot hand is
   *measured* there" (``mapping.anchor(T_op, T_measured)``, ``mapping.inverse(goal)``, a
   :class:`anyteleop_retargeting.wrist_mapping.WristMapper` or anything with those two methods), so
   it corrects from what the robot did, not from what was commanded;
4. when the system shows its hand as not tracked, brings it back to where it started (the centre of
   the view; the relative wrist mapping re-anchors when tracking resumes, so the robot does not
   jump) and waits there; else moves its hand towards that operator-frame pose at ``gain`` (1/s) of
   the remaining error, at most ``max_speed_m_s`` (0.6) and ``max_turn_deg_s``, with a small seeded
   tremor (an Ornstein-Uhlenbeck wobble of ``tremor_m`` / ``tremor_deg``), and blends its fingers
   towards the phase's posture (a ``hand_model`` preset) at ``finger_speed_rad_s``. The hand stays
   inside the reach box (``reach_min`` / ``reach_max``, operator frame) when one is given. In a
   phase the plan marks ``steady`` (closing the fingers on an object) the operator keeps the robot
   hand at the grasp (turn and place; with ``hold_place_while_closing`` the wrist holds its place and
   only its turn is corrected) and never waits on a stall; in a ``careful`` one (at the object,
   holding it) it moves at ``careful_gain`` and at most ``careful_speed_m_s``; lifting and carrying the
   object (``Goal.holding``) at most ``holding_speed_m_s``, its speed changing by at most
   ``holding_accel_m_s2``; a robot hand error below ``deadband_m`` / ``deadband_deg`` is left alone;
   when the robot hand stalls (``stall_s`` / ``stall_m``) the operator waits instead of pushing on.

The output (:class:`OperatorCommand`) is the operator's wrist pose in the operator frame (the frame
the wrist mapping reads: the camera's, for one camera) and its 21 joint angles, which the synthetic
camera renders.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from anyteleop_core.transforms import make_transform, rotation_angle_deg, so3_exp, so3_log
from anyteleop_detection.synthetic import hand_model as hm
from anyteleop_detection.synthetic.task_plans import Goal, Observation


@dataclass
class HumanLimits:
    max_speed_m_s: float = 0.6
    max_turn_deg_s: float = 120.0
    gain: float = 2.0                            # 1/s: fraction of the error closed per second
    reaction_range_s: tuple = (0.15, 0.25)
    tremor_m: float = 0.001
    tremor_deg: float = 0.3
    tremor_tau_s: float = 0.3
    finger_speed_rad_s: float = 3.0
    #: at the object (``Goal.careful``: reaching in, closing the fingers) a person moves slower and with a
    #: lower gain, so the loop through the reaction delay and the system's lag does not overshoot into it
    careful_gain: float = 1.0
    careful_speed_m_s: float = 0.15
    #: holding the object (``Goal.holding``: lifting and carrying it) a person moves it slower still and starts
    #: and stops gently: at most ``holding_speed_m_s``, its hand's speed changing by at most
    #: ``holding_accel_m_s2`` (the robot hand's grasp of the can, palm, ring finger and thumb on its rim, lets it
    #: fall when the hand sets off at the careful speed)
    holding_speed_m_s: float = 0.06
    holding_accel_m_s2: float = 0.15
    #: errors of the robot hand below these are not corrected (a person does not chase what it can barely
    #: see, nor push on when the robot hand stops a few millimetres short of an unreachable goal)
    deadband_m: float = 0.006
    deadband_deg: float = 3.0
    #: the robot hand moved less than ``stall_m`` in ``stall_s`` while more than 3 ``stall_m`` from its goal
    #: (blocked, or not following): the operator holds its hand instead of pushing on
    stall_s: float = 0.6
    stall_m: float = 0.005
    #: while the fingers close on the object (``Goal.steady``) the wrist holds its place and only its turn is
    #: corrected (True), or the robot hand's place is corrected too (False: the hand estimate also moves as the
    #: hand closes, up to 3 cm along the fingers, and the robot hand slides off the object with it)
    hold_place_while_closing: bool = False
    #: where the hand can go in the operator frame (the camera's view): a box, None = anywhere
    reach_min: tuple | None = None
    reach_max: tuple | None = None

    def __post_init__(self) -> None:
        if (self.reach_min is None) != (self.reach_max is None):
            raise ValueError('set both reach_min and reach_max, or neither')
        lo, hi = self.reaction_range_s
        if not 0.0 <= lo <= hi:
            raise ValueError(f'reaction_range_s must be 0 <= low <= high, got {self.reaction_range_s}')
        if self.deadband_m < 0 or self.deadband_deg < 0:
            raise ValueError('deadband_m and deadband_deg must be >= 0')
        for k in ('max_speed_m_s', 'max_turn_deg_s', 'gain', 'tremor_tau_s', 'finger_speed_rad_s', 'careful_gain',
                  'careful_speed_m_s', 'holding_speed_m_s', 'holding_accel_m_s2'):
            if not getattr(self, k) > 0:
                raise ValueError(f'{k} must be > 0, got {getattr(self, k)}')


@dataclass
class OperatorCommand:
    t: float
    T_op_wrist: np.ndarray        # 4x4 operator wrist pose in the operator frame (with tremor)
    angles: np.ndarray            # (21,) hand_model joint angles (rad)
    goal: Goal | None             # the plan's goal it acts on (None: nothing seen yet)


class OperatorModel:
    def __init__(self, plan, mapping, T_op_start: np.ndarray, limits: HumanLimits | None = None,
                 seed: int = 0, posture: str = 'open') -> None:
        self.plan = plan
        self.mapping = mapping
        self.limits = limits or HumanLimits()
        self.rng = np.random.default_rng(seed)
        lo, hi = self.limits.reaction_range_s
        self.reaction_s = float(self.rng.uniform(lo, hi))
        self.T = np.array(T_op_start, dtype=float)           # the intended hand pose (no tremor)
        self.T_start = self.T.copy()
        self.angles = hm.preset(posture)
        self.goal: Goal | None = None
        self._seen: deque[Observation] = deque()
        self._tremor = np.zeros(6)
        self.t: float | None = None
        self.path_m = 0.0                                     # operator hand path length
        self._v = np.zeros(3)                                 # the hand's velocity of the last step (m/s)
        self._robot_path: deque[tuple[float, np.ndarray]] = deque()   # (t, measured robot hand position)
        self.stalls = 0                                       # steps spent waiting on a stalled robot

    def _perceive(self, obs: Observation | None) -> Observation | None:
        """The newest observation at least ``reaction_s`` old (older ones are forgotten)."""
        if obs is not None:
            self._seen.append(obs)
        if self.t is None:
            return None
        while len(self._seen) > 1 and self._seen[1].t <= self.t - self.reaction_s:
            self._seen.popleft()
        if self._seen and self._seen[0].t <= self.t - self.reaction_s:
            return self._seen[0]
        return None

    def _stalled(self, seen: Observation) -> bool:
        """The robot hand stood still (within ``stall_m``) for ``stall_s`` while far from its goal."""
        lim = self.limits
        p = seen.hand[:3, 3]
        if not self._robot_path or self._robot_path[-1][0] < seen.t:
            self._robot_path.append((seen.t, p.copy()))
        while len(self._robot_path) > 1 and self._robot_path[1][0] <= seen.t - lim.stall_s:
            self._robot_path.popleft()
        t0, p0 = self._robot_path[0]
        far = float(np.linalg.norm(self.goal.pose[:3, 3] - p)) > 3 * lim.stall_m
        return seen.t - t0 >= lim.stall_s and far and float(np.linalg.norm(p - p0)) < lim.stall_m

    def target(self, seen: Observation, goal: Goal) -> np.ndarray:
        """Operator-frame pose that would put the robot hand at the goal, from where it was seen."""
        self.mapping.anchor(self.T, seen.hand)
        return self.mapping.inverse(goal.pose)

    def _deadband(self, seen: Observation, T_goal: np.ndarray) -> np.ndarray:
        """``T_goal`` with the position (rotation) of the hand as it is where the robot hand's error is small."""
        lim = self.limits
        far = float(np.linalg.norm(self.goal.pose[:3, 3] - seen.hand[:3, 3])) > lim.deadband_m
        p = T_goal[:3, 3] if far else self.T[:3, 3]
        R = (T_goal[:3, :3] if rotation_angle_deg(self.goal.pose[:3, :3], seen.hand[:3, :3]) > lim.deadband_deg
             else self.T[:3, :3])
        return make_transform(R, p)

    def step(self, t: float, obs: Observation | None, dt: float) -> OperatorCommand:
        """Advance to time ``t`` (s) by ``dt`` (s); ``obs`` is what the scene shows now (None: nothing new)."""
        if not dt > 0:
            raise ValueError(f'dt must be > 0, got {dt}')
        self.t = float(t)
        lim = self.limits
        seen = self._perceive(obs)
        if seen is not None:
            if seen.tracked:
                self.goal = self.plan.update(seen)
                T_goal = self._deadband(seen, self.target(seen, self.goal))
                if self.goal.steady and lim.hold_place_while_closing:
                    # the wrist holds its place while the fingers close; its turn is still corrected from the
                    # robot hand as seen (the hand estimate turns as the fingers close)
                    T_goal = make_transform(T_goal[:3, :3], self.T[:3, 3])
                elif not self.goal.steady and self._stalled(seen):
                    T_goal = self.T
                    self.stalls += 1
                if lim.reach_min is not None:
                    T_goal[:3, 3] = np.clip(T_goal[:3, 3], lim.reach_min, lim.reach_max)
            else:
                T_goal = self.T_start
            careful = seen.tracked and self.goal is not None and self.goal.careful
            holding = careful and self.goal.holding
            gain = lim.careful_gain if careful else lim.gain
            speed = (lim.holding_speed_m_s if holding else lim.careful_speed_m_s) if careful else lim.max_speed_m_s
            dp = T_goal[:3, 3] - self.T[:3, 3]
            step = dp * min(gain * dt, 1.0)
            n = float(np.linalg.norm(step))
            if n > speed * dt:
                step *= speed * dt / n
            if holding:
                dv = step / dt - self._v
                m = float(np.linalg.norm(dv))
                if m > lim.holding_accel_m_s2 * dt:
                    step = (self._v + dv * (lim.holding_accel_m_s2 * dt / m)) * dt
            self._v = step / dt
            w = so3_log(T_goal[:3, :3] @ self.T[:3, :3].T) * min(gain * dt, 1.0)
            a = float(np.linalg.norm(w))
            a_max = np.radians(lim.max_turn_deg_s) * dt
            if a > a_max:
                w *= a_max / a
            self.path_m += float(np.linalg.norm(step))
            self.T = make_transform(so3_exp(w) @ self.T[:3, :3], self.T[:3, 3] + step)
            want = hm.preset(self.goal.posture) if self.goal is not None else self.angles
            self.angles = self.angles + np.clip(want - self.angles, -lim.finger_speed_rad_s * dt,
                                                lim.finger_speed_rad_s * dt)
        # tremor: Ornstein-Uhlenbeck, stationary deviation tremor_m / tremor_deg
        k = min(dt / lim.tremor_tau_s, 1.0)
        sig = np.r_[np.full(3, lim.tremor_m), np.full(3, np.radians(lim.tremor_deg))]
        self._tremor += -k * self._tremor + sig * np.sqrt(2 * k) * self.rng.standard_normal(6)
        shown = make_transform(so3_exp(self._tremor[3:]) @ self.T[:3, :3], self.T[:3, 3] + self._tremor[:3])
        return OperatorCommand(self.t, shown, self.angles.copy(), self.goal)

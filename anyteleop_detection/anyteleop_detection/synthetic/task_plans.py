"""Task plans of the synthetic operator: what the robot hand should do next, from what is seen (pure numpy).

A plan reads an :class:`Observation` (object poses and task state as ``/scene/object_poses`` and
``/scene/task_state`` give them, and the robot hand's *measured* pose, all in the robot's base
frame) and returns a :class:`Goal`: the pose the robot hand root (``palm_link``) should reach, the
operator's finger posture (a ``hand_model`` preset) and the phase's name. A phase ends when the
measured hand is within tolerance of its pose and the posture had its time (``settle``: when the
robot's measured fingers stopped closing); the grasp geometry is the sim's scripted solvers'
(:mod:`anyteleop_core.grasps`).

Postures of the phases: ``open`` (approach, release), ``thumb_in`` (pre-shape: the fingers open, the
thumb turned in across the palm, which the retargeting maps to the robot's ``thumb_in``; the
``pregrasp`` preset, thumb abducted, maps to the robot's thumb turned out, 0.03 rad of the 1.4),
``power_grasp`` (the robot's ``power``), ``pinch``.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from anyteleop_core.grasps import LATERAL, grasp_offset, lateral_pick
from anyteleop_core.transforms import make_transform, rotation_angle_deg

#: robot-hand posture of the grasp geometry -> the operator's finger posture (hand_model preset)
POSTURE_OF = {'open': 'open', 'thumb_in': 'thumb_in', 'power': 'power_grasp', 'pinch': 'pinch'}
#: the phases' operator finger postures (each is a hand_model preset)
PHASE_POSTURES = ('open', 'thumb_in', 'power_grasp', 'pinch')
#: the phases in which the operator holds its wrist still: closing the fingers on the object
STEADY = ('thumb_in', 'close', 'settle')
#: the phases at the object and holding it: the operator moves slowly and carefully there (``Goal.careful``;
#: the robot hand's power grasp of the can holds it by the palm, one or two fingers and the thumb on its rim,
#: a grasp a fast lift or carry shakes loose)
CAREFUL = ('near', 'reach', 'thumb_in', 'close', 'settle', 'lift', 'carry')
#: the phases holding the object (``Goal.holding``)
HOLDING = ('lift', 'carry')
#: the phases of a pick whose pose follows the object as it is seen (not once the hand is at the object:
#: re-aiming at an object the hand pushes would chase it)
PRE_CLOSE = ('high', 'above', 'pregrasp', 'near')


@dataclass
class Observation:
    """What a person watching the scene sees at time ``t`` (s), in the robot's base frame."""
    t: float
    hand: np.ndarray                                     # 4x4 measured robot hand root pose
    objects: dict[str, np.ndarray] = field(default_factory=dict)   # name -> 4x4 (``target``: the goal)
    success: bool = False                                # the task's success test holds
    tracked: bool = True                                 # the system shows the operator's hand as tracked
    fingers: np.ndarray | None = None                    # the robot hand's measured joint angles (rad), if seen


@dataclass
class Goal:
    pose: np.ndarray          # 4x4 robot hand root target (base frame)
    posture: str              # operator finger posture (hand_model preset)
    phase: str
    done: bool = False        # the plan has nothing left to do (holding)
    steady: bool = False      # the operator keeps its wrist still (while its fingers close on the object)
    careful: bool = False     # at the object: the operator moves slowly (``HumanLimits.careful_*``)
    holding: bool = False     # lifting or carrying the object: slower still (``HumanLimits.holding_*``)


@dataclass
class Tolerance:
    position_m: float = 0.015
    #: ``reach`` (the palm at the grasp, the fingers close from there) ends within this distance: at 15 mm the
    #: palm stopped 11 mm short of the can and the closing fingers only touched it; so does ``near`` (the robot
    #: hand has caught up with the operator's before the last stretch)
    grasp_position_m: float = 0.008
    rotation_deg: float = 12.0
    posture_s: float = 0.6            # a posture change gets this long before the phase may end
    phase_timeout_s: float = 6.0      # a phase not reached by then ends anyway
    #: ``settle`` ends when the robot's fingers (``Observation.fingers``) moved less than ``fingers_rad`` in
    #: ``fingers_s``: they have closed on the object (without finger observations it ends after ``posture_s``)
    fingers_rad: float = 0.02
    fingers_s: float = 0.3
    #: at the end of ``reach`` the object as seen is farther than this (across the table) from where the palm's
    #: grasp holds it (knocked as the palm came in, or the palm stopped short): the reach goes on to the object
    #: where it is now instead of closing the fingers on a gap (at most ``reach_again`` times per pick)
    object_gap_m: float = 0.008
    reach_again: int = 2


class RelocatePlan:
    """Relocate: lateral power grasp of the cylinder ``obj`` from +y, lift, carry its centre to ``target``.

    Phases: ``high`` (``clearance`` above the approach point), then the sim's scripted pick
    (``above``, ``pregrasp``, ``reach``, ``thumb_in``, ``close``, ``settle``, ``lift``), then ``carry``;
    with ``near_m`` > 0 a ``near`` stop that far before the grasp along the approach comes between
    ``pregrasp`` and ``reach`` (careful, ending within ``grasp_position_m``): a robot hand that lagged behind
    the operator's on the way in (held back at the table margin) catches up there, clear of the object, and
    does not run into it at the catch-up's speed.
    ``grasp_posture``: the operator's posture for the robot's power grasp (``power_grasp``; a person
    who sees the robot's fingers close too little squeezes harder: ``fist``). ``height``: the grasp point
    this far above the object's centre along its axis (a grasp the motion generator's table margin lets
    the hand reach).

    The carry aims from the object's observed position (the error between object and target moves the
    hand), so a can that slipped in the hand still arrives. A lost grasp is grasped again (``regrasps``
    counts them): while lifting or carrying, the object no longer where the hand holds it (more than
    ``lost_m`` from its grasp point: it did not come up, or fell out); at the object before the lift, the
    object pushed more than ``pushed_m`` from where the pick aimed. The hand opens and backs off
    ``back_off_m`` up, then picks the object where it is seen now, from ``above`` (not from ``high``: the
    hand is already clear of it).
    """

    def __init__(self, obj: str, radius: float, tol: Tolerance | None = None, lift: float = 0.12,
                 lost_m: float = 0.05, approach=(0.0, 1.0, 0.0), clearance: float = 0.10,
                 grasp_posture: str = 'power_grasp', press_m: float = 0.0, height: float = 0.0,
                 pushed_m: float = 0.04, back_off_m: float = 0.06, near_m: float = 0.0) -> None:
        self.pushed_m, self.back_off_m = float(pushed_m), float(back_off_m)
        self.near_m = float(near_m)
        self._aim: np.ndarray | None = None      # the grasp point the current pick aims at (base frame)
        self.press_m = float(press_m)
        self.height = float(height)
        self.postures = {**POSTURE_OF, 'power': grasp_posture}
        self.obj, self.radius, self.lift, self.lost_m = obj, float(radius), float(lift), float(lost_m)
        self.clearance = float(clearance)
        self.tol = tol or Tolerance()
        self.approach = np.asarray(approach, dtype=float)
        self.R = LATERAL
        self.regrasps = 0
        self._steps: list[tuple[str, np.ndarray, str]] = []
        self._k = 0
        self._t_phase: float | None = None
        self._posture = 'open'
        self._posture_t = 0.0
        self._fingers: deque[tuple[float, np.ndarray]] = deque()    # (t, measured robot finger angles)
        self.reaches_again = 0                   # reaches continued to an object seen away from the palm (all picks)
        self._reached_again = 0                  # ... in the current pick

    # ---------------------------------------------------------------- plan
    def _pick(self, obs: Observation) -> None:
        c = self._grasp_point(obs)
        self._aim = c
        steps = []
        posture = 'open'
        for w in lateral_pick(c, self.radius, self.R, self.approach, lift=self.lift):
            posture = self.postures[w.posture] if w.posture else posture
            steps.append((w.name, self._pressed(w), posture))
        # a person first brings the hand over the approach point from above, clear of the object
        high = make_transform(steps[0][1][:3, :3], steps[0][1][:3, 3] + [0.0, 0.0, self.clearance])
        if self.near_m > 0:
            k = [name for name, _, _ in steps].index('reach')
            steps.insert(k, ('near', self._near(steps[k][1]), 'open'))
        self._steps = [('high', high, 'open')] + steps + [('carry', steps[-1][1], posture)]
        self._k = 0
        self._t_phase = obs.t
        self._reached_again = 0

    def _pressed(self, w) -> np.ndarray:
        """A waypoint's pose; from ``reach`` on, ``press_m`` further along the approach (palm against the object)."""
        p = w.position + (self.press_m * self.approach if w.name not in ('above', 'pregrasp') else 0.0)
        return make_transform(w.rotation, p)

    def _near(self, T_reach: np.ndarray) -> np.ndarray:
        """The ``near`` stop: the reach pose ``near_m`` back along the approach."""
        return make_transform(T_reach[:3, :3], T_reach[:3, 3] - self.near_m * self.approach)

    def _poses_at(self, c: np.ndarray) -> dict[str, np.ndarray]:
        """Every waypoint's pose of a pick aimed at the grasp point ``c`` (``high`` and ``near`` included)."""
        poses = {w.name: self._pressed(w) for w in lateral_pick(c, self.radius, self.R, self.approach, lift=self.lift)}
        poses['high'] = poses['above'].copy()
        poses['high'][2, 3] += self.clearance
        poses['near'] = self._near(poses['reach'])
        return poses

    def _reaim(self, obs: Observation) -> None:
        """Until the hand goes in (``PRE_CLOSE``), the grasp follows the object where it is seen now."""
        c = self._grasp_point(obs)
        self._aim = c
        fresh = self._poses_at(c)
        for i in range(self._k, len(self._steps)):
            name, T, posture = self._steps[i]
            if name in PRE_CLOSE:
                self._steps[i] = (name, fresh[name], posture)

    def _gap(self, obs: Observation) -> float:
        """How far the object, as seen, is from where the palm's grasp (measured hand) holds it, across the
        table (m; the height is the table margin's, not the operator's to correct)."""
        held = obs.hand[:3, :3] @ grasp_offset(self.radius) + obs.hand[:3, 3]
        return float(np.linalg.norm((self._grasp_point(obs) - held)[:2]))

    def _reach_again(self, obs: Observation) -> None:
        """The pick from ``reach`` on aims at the object where it is seen now (the phase stays ``reach``)."""
        c = self._grasp_point(obs)
        self._aim = c
        fresh = self._poses_at(c)
        for i in range(self._k, len(self._steps)):
            name, _, posture = self._steps[i]
            self._steps[i] = (name, fresh['lift' if name == 'carry' else name], posture)
        self._reached_again += 1
        self.reaches_again += 1
        self._t_phase = obs.t

    def _grasp_point(self, obs: Observation) -> np.ndarray:
        T = obs.objects[self.obj]
        return T[:3, 3] + self.height * T[:3, 2]

    def _holding(self, obs: Observation) -> bool:
        held = obs.hand[:3, :3] @ grasp_offset(self.radius) + obs.hand[:3, 3]
        return float(np.linalg.norm(self._grasp_point(obs) - held)) <= self.lost_m

    def _lost(self, obs: Observation, name: str) -> bool:
        """The grasp is lost: the object out of the hand (lifting, carrying) or pushed away (at it, before)."""
        if name in HOLDING:
            return not self._holding(obs)
        if name in CAREFUL and self._aim is not None:
            return float(np.linalg.norm(self._grasp_point(obs) - self._aim)) > self.pushed_m
        return False

    def _fingers_still(self, obs: Observation) -> bool:
        """The robot's fingers stopped moving (``tol.fingers_rad`` in ``tol.fingers_s``); True when not seen."""
        if obs.fingers is None:
            return True
        f = np.asarray(obs.fingers, dtype=float)
        if not self._fingers or self._fingers[-1][0] < obs.t:
            self._fingers.append((obs.t, f.copy()))
        while len(self._fingers) > 1 and self._fingers[1][0] <= obs.t - self.tol.fingers_s:
            self._fingers.popleft()
        t0, f0 = self._fingers[0]
        return obs.t - t0 >= self.tol.fingers_s - 1e-9 and float(np.abs(f - f0).max()) < self.tol.fingers_rad

    def _reached(self, obs: Observation, T: np.ndarray, name: str = '') -> bool:
        tol = self.tol.grasp_position_m if name in ('near', 'reach') else self.tol.position_m
        return (np.linalg.norm(obs.hand[:3, 3] - T[:3, 3]) <= tol
                and rotation_angle_deg(obs.hand[:3, :3], T[:3, :3]) <= self.tol.rotation_deg)

    def update(self, obs: Observation) -> Goal:
        if not self._steps:
            self._pick(obs)
        if self._steps[self._k][0] in PRE_CLOSE:
            self._reaim(obs)
        name, T, posture = self._steps[self._k]
        if self._lost(obs, name):
            self.regrasps += 1
            back = make_transform(obs.hand[:3, :3], obs.hand[:3, 3] + [0.0, 0.0, self.back_off_m])
            self._pick(obs)
            self._steps[0] = ('release', back, 'open')           # instead of ``high``
            name, T, posture = self._steps[0]
        if name == 'carry':
            target = obs.objects['target'][:3, 3]
            T = make_transform(self.R, obs.hand[:3, 3] + (target - obs.objects[self.obj][:3, 3]))
            return Goal(T, posture, name, done=obs.success, careful=True, holding=True)
        if posture != self._posture:
            self._posture, self._posture_t = posture, obs.t
        settled = obs.t - self._posture_t >= self.tol.posture_s
        if name == 'settle':
            settled = self._fingers_still(obs) and settled
        timed_out = obs.t - self._t_phase >= self.tol.phase_timeout_s
        if (settled and (name in STEADY or self._reached(obs, T, name))) or timed_out:
            if (name == 'reach' and self._reached_again < self.tol.reach_again
                    and self._gap(obs) > self.tol.object_gap_m):
                # a person sees the palm is not at the object (knocked as the palm came in, or stopped short)
                # and brings it there before closing the fingers
                self._reach_again(obs)
                return Goal(self._steps[self._k][1].copy(), posture, name, careful=True)
            self._k += 1
            self._t_phase = obs.t
            self._fingers.clear()
            name, T, posture = self._steps[self._k]
            if posture != self._posture:
                self._posture, self._posture_t = posture, obs.t
        return Goal(T.copy(), posture, name, steady=name in STEADY, careful=name in CAREFUL, holding=name in HOLDING)


PLANS = {'relocate': RelocatePlan}

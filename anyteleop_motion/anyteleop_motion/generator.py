"""The motion generator: wrist/hand targets in, safe jerk-limited joint commands out (no rclpy).

Composition (each piece a module of this package):

    targets.WristTargetGate / HandTargetGate   validate, clamp into the workspace
    configuration.Configuration                FK + Jacobians at the last command
    tasks (FramePoseTask, PostureTask, DampingTask) + limits (ConfigurationLimit,
    StepLimit, CollisionLimit) -> solve_ik (proxsuite QP)       joint target q_ik
    streaming.JointStreamer (Ruckig)           jerk-limited proposal one cycle ahead
    safety_filter.SafetyFilter                 publish only states with a verified stop
    targets.DeviationMonitor                   measured vs commanded

Modes: ``waiting`` (no joint state yet: nothing is commanded), ``holding`` (no
fresh wrist target; the arm rests, the hand may follow its target),
``tracking``, ``stopping`` (the wrist target went stale: brake to rest along the
verified fallback), ``deviation`` (the measured state is far from the command:
brake, hold, report; resumes when it comes back within half the threshold),
``stale_state`` (joint states given with a time stopped arriving for longer than
``motion.safety.state_timeout_s``: brake to a hold on the last command, no new
motion; when they return and the brake has come to rest, restart at rest from
the measured state).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anyteleop_core.robots import RobotConfig, load_robot_config
from anyteleop_core.scenes import SceneSpec, load_scene, static_solids_in_base

from anyteleop_motion.collision import CollisionModel, check_links_exist
from anyteleop_motion.config import MotionConfig
from anyteleop_motion.configuration import Configuration
from anyteleop_motion.limits import CollisionLimit, ConfigurationLimit, StepLimit
from anyteleop_motion.model import RobotModel
from anyteleop_motion.safety_filter import SafetyFilter
from anyteleop_motion.solve_ik import IKResult, QPSolver, solve_ik
from anyteleop_motion.tasks import DampingTask, FramePoseTask, PostureTask
from anyteleop_motion.streaming import JointStreamer, MotionState
from anyteleop_motion.targets import (DeviationMonitor, HandTargetGate, TargetRejected, WristTarget,
                                      WristTargetGate)

WAITING, HOLDING, TRACKING, STOPPING, DEVIATION = 'waiting', 'holding', 'tracking', 'stopping', 'deviation'
STALE_STATE = 'stale_state'


@dataclass
class Command:
    """One cycle's output."""
    state: MotionState            # the commanded positions/velocities/accelerations (one cycle ahead)
    mode: str
    accepted: bool                # the tracking proposal passed the safety filter
    target: WristTarget | None    # the wrist target this cycle followed (tracking only)
    new_target: bool              # first cycle that followed this target
    min_distance: float           # smallest checked-pair distance at the previous command (m)
    ik: IKResult | None


class MotionGenerator:
    def __init__(self, robot: RobotConfig | str, motion: MotionConfig | None = None,
                 rate_hz: float | None = None, scene: SceneSpec | str | None = None,
                 scene_robot: str = 'robot0') -> None:
        """``scene``: the scene the robot is placed in (parsed, a name in config/scenes/ or a path),
        ``scene_robot`` its robot slot there. The collision world is the scene's static geometry in
        the robot's base frame (:func:`anyteleop_core.scenes.static_solids_in_base`); without a scene
        only the robot's own links are checked."""
        cfg = load_robot_config(robot) if isinstance(robot, str) else robot
        if isinstance(scene, str):
            scene = load_scene(scene)
        #: the environment obstacles (robot base frame)
        self.obstacles = static_solids_in_base(scene, scene_robot) if scene is not None else []
        self.robot = RobotModel(cfg, motion)
        self.motion = self.robot.motion
        if rate_hz is not None:
            if not rate_hz > 0:
                raise ValueError(f'rate_hz must be > 0, got {rate_hz}')
            self.motion.rate_hz = float(rate_hz)
        r, mc = self.robot, self.motion
        self.dt = mc.dt
        self.collision = CollisionModel(r, mc.collision, self.obstacles)
        check_links_exist(self.collision)
        self.margin = self.collision.pair_margin.copy()       # per pair; lowered for pairs that start inside
        self.streamer = JointStreamer(r.v_max, r.a_max, r.j_max, self.dt)
        self.filter = SafetyFilter(self.collision, self.streamer, r.lower, r.upper, self.margin)
        ik = mc.ik
        self.pose_task = FramePoseTask(r.ee_frame, ik.position_cost, ik.orientation_cost)
        self.posture_task = PostureTask(r.arm_idx, r.nq, ik.posture_cost)
        self.posture_task.set_target(r.home[r.arm_idx])
        self.hand_task = PostureTask(r.hand_idx, r.nq, ik.hand_cost)
        self.damping_task = DampingTask(r.nq, ik.damping)
        self.config_limit = ConfigurationLimit(r.lower_cmd, r.upper_cmd)
        self.step_limit = StepLimit(r.v_max, ik.horizon_s)
        self.collision_limit = CollisionLimit(self.collision, self.margin, mc.collision.qp_buffer,
                                              mc.collision.influence_distance, mc.collision.damper_gain)
        self.wrist_gate = WristTargetGate(mc.workspace, mc.safety)
        self.hand_gate = HandTargetGate(r, mc.safety)
        self.deviation = DeviationMonitor(r, mc.safety)
        self.state: MotionState | None = None
        self.mode = WAITING
        self._data = r.model.createData()
        self._qp = QPSolver()
        self._refresh_below = mc.collision.influence_distance + 0.05
        self._last_followed: WristTarget | None = None
        self.qp_failures = 0
        self.qp_relaxed = 0
        self.cycles = 0
        self.last_min_distance = float('inf')
        self.measured: np.ndarray | None = None       # the last measured joint state given with its time
        self.measured_at: float | None = None
        self.stale_stops = 0                          # times the joint states went stale

    # ------------------------------------------------------------------ inputs
    @property
    def joint_names(self) -> list[str]:
        return self.robot.joint_names

    @property
    def started(self) -> bool:
        return self.state is not None

    def start(self, q_measured: np.ndarray) -> None:
        """Begin at the measured joint positions, at rest (no jump)."""
        q = np.asarray(q_measured, dtype=float).reshape(self.robot.nq)
        if not np.all(np.isfinite(q)):
            raise TargetRejected('non_finite', 'joint state')
        # a simulator or driver may report a joint a hair outside its limit (pybullet: float32
        # rounding, contact push): the command never leaves the limits, so start from the closest
        # state inside them
        q = np.clip(q, self.robot.lower, self.robot.upper)
        self.state = MotionState.rest(q)
        self.filter.reset(self.state)
        self.collision.reset_cache()
        self.collision.update(q)
        d = self.collision.distances()
        # a pair that starts inside the margin may not get closer (and regains the margin when it can)
        self.margin[:] = np.minimum(self.collision.pair_margin, d - 1e-6)
        self.mode = HOLDING

    def set_wrist_target(self, position, quat_xyzw, stamp: float, now: float) -> WristTarget:
        """Accept a wrist (hand root) target in the base frame; raises TargetRejected."""
        return self.wrist_gate.accept(position, quat_xyzw, stamp, now)

    def set_hand_target(self, names, positions, now: float, stamp: float = 0.0) -> np.ndarray:
        """Accept hand joint targets by name (``stamp``: the header's, 0 = unstamped); raises TargetRejected."""
        return self.hand_gate.accept(names, positions, now, stamp)

    def set_measured(self, q_measured: np.ndarray, now: float | None = None) -> bool:
        """Compare a measured joint state with the command; True while deviating. With ``now`` (the
        clock of :meth:`step`) the joint states are also aged: none for ``state_timeout_s`` -> stale_state."""
        if self.state is None:
            return False
        if now is not None:
            self.measured = np.array(q_measured, dtype=float)
            self.measured_at = now
        return self.deviation.update(q_measured, self.state.q)

    def state_stale(self, now: float) -> bool:
        """Joint states were given with their time and the last is older than ``state_timeout_s``."""
        return self.measured_at is not None and now - self.measured_at > self.motion.safety.state_timeout_s

    # ------------------------------------------------------------------ cycle
    def step(self, now: float) -> Command:
        if self.state is None:
            raise RuntimeError('MotionGenerator.step before start(): wait for the first joint state')
        self.cycles += 1
        s0 = self.state
        conf = Configuration(self.robot, s0.q, self._data)
        # lower bounds of all pair distances, exact within the influence distance (+ 5 cm)
        d0 = self.collision.distances_bounded(s0.q, self._refresh_below, conf.data)
        np.maximum(self.margin, np.minimum(self.collision.pair_margin, d0 - 1e-6), out=self.margin)
        min_d = float(d0.min()) if len(d0) else float('inf')
        self.last_min_distance = min_d

        proposal, ik, followed = None, None, None
        if self.state_stale(now):
            if self.mode != STALE_STATE:
                self.stale_stops += 1
            self.mode = STALE_STATE
        elif self.mode == STALE_STATE and (self.filter.braking or np.any(s0.v) or np.any(s0.a)):
            pass                                      # states are back: finish the brake first
        elif self.mode == STALE_STATE:
            # resume from the measured state, at rest (where the robot stands after the brake)
            self.start(self.measured)
            self.cycles -= 1
            return self.step(now)
        elif self.deviation.deviating:
            self.mode = DEVIATION
        elif self.wrist_gate.fresh(now):
            self.mode = TRACKING
            followed = self.wrist_gate.last
            proposal, ik = self._track(conf, d0, followed, now)
        elif self.mode in (TRACKING, STOPPING) and (self.filter.braking or self.mode == TRACKING):
            self.mode = STOPPING
        else:
            self.mode = HOLDING
            arm = self.robot.arm_idx
            if self.hand_gate.target is not None and not np.any(s0.v[arm]) and not np.any(s0.a[arm]):
                proposal, ik = self._track(conf, d0, None, now)
        new_state, accepted = self.filter.step(s0.q, d0, proposal)
        if self.mode == STOPPING and not self.filter.braking:
            self.mode = HOLDING
        self.state = new_state
        new_target = followed is not None and followed is not self._last_followed
        if followed is not None:
            self._last_followed = followed
        return Command(new_state, self.mode, accepted, followed, new_target, min_d, ik)

    def _track(self, conf: Configuration, d0: np.ndarray, wrist: WristTarget | None, now: float):
        r = self.robot
        ikc = self.motion.ik
        tasks = []
        err_sq = 0.0
        v_ff = None
        self.step_limit.frozen[:] = False
        if wrist is not None:
            T = self.wrist_gate.predicted(now + self.dt, ikc.prediction_s) if ikc.velocity_feedforward else wrist.T
            self.pose_task.set_target(T)
            Jw, ew = self.pose_task.compute(conf)
            if ikc.velocity_feedforward and np.any(self.wrist_gate.twist):
                v_ff = self._feedforward(conf)
            tasks.append((Jw, ew))
            err_sq = float(ew @ ew)
            if self.posture_task.cost > 0:
                tasks.append(self.posture_task.compute(conf, nullspace_of=Jw))
        else:
            self.step_limit.frozen[r.arm_idx] = True
        if len(r.hand_idx):
            target = conf.q[r.hand_idx].copy()
            if self.hand_gate.target is not None:
                given = self.hand_gate.target[r.hand_idx]
                ok = ~np.isnan(given)
                target[ok] = given[ok]
            self.hand_task.set_target(target)
            tasks.append(self.hand_task.compute(conf))
        tasks.append(self.damping_task.compute(conf))
        self.collision_limit.begin(conf, d0)
        ik = solve_ik(tasks, r.nq, self.motion.ik.lm_damping, err_sq,
                      [self.config_limit.box(conf), self.step_limit.box(conf)], self.collision_limit,
                      solver=self._qp)
        if not ik.solved:
            self.qp_failures += 1
        elif ik.relaxed:
            self.qp_relaxed += 1
        q_target = self.state.q + ik.dq
        if v_ff is not None:
            # a moving target: aim where it will be lead_s from now, arriving with its velocity
            # (on a constant-velocity reference this plan is exactly the reference)
            q_target = np.clip(q_target + v_ff * self.motion.ik.lead_s, r.lower_cmd, r.upper_cmd)
        traj = self.streamer.plan_to(self.state, q_target, v_ff)
        if traj is None:
            return None, ik
        return traj.at(self.dt), ik

    def _feedforward(self, conf: Configuration) -> np.ndarray:
        """Arm joint velocities that move the hand root with the target's estimated twist (damped LS)."""
        r = self.robot
        J = conf.frame_jacobian(r.ee_frame)[:, r.arm_idx]
        w = np.sqrt(np.array([self.motion.ik.position_cost] * 3 + [self.motion.ik.orientation_cost] * 3))
        Jw = w[:, None] * J
        qd = Jw.T @ np.linalg.solve(Jw @ Jw.T + 1e-3 * np.eye(6), w * self.wrist_gate.twist)
        lim = self.motion.ik.feedforward_scale * r.v_max[r.arm_idx]
        scale = float(np.max(np.abs(qd) / lim)) if np.any(qd) else 0.0
        if scale > 1.0:
            qd /= scale                 # keep the direction
        v = np.zeros(r.nq)
        v[r.arm_idx] = qd
        return v

"""The real-robot bridge's logic: joint maps, unit conversion, clamping, watchdog (pure, no rclpy).

A real bridge config (``config/real/<name>.yaml``) maps the project's joint
names (the robot config's URDF, what ``joint_command`` names) onto the
driver's controllers::

    robot: xarm7_allegro                 # config/robots/<name>.yaml: joint names and limits
    joint_states_topics: [/joint_states] # the driver(s)' joint states (driver names)
    command_timeout: 0.2                 # s without a fresh command -> brake to a stop, hold
    state_timeout: 0.5                   # s without driver joint states -> brake to a stop, hold
    resume_after: 0.1                    # s of commands without a gap > command_timeout / 2 -> forward again
    max_deviation: 0.35                  # rad/m: resuming, a command this far from the measured state is refused
    controllers:
      - name: xarm7_traj_controller
        type: joint_trajectory           # -> /<name>/joint_trajectory (trajectory_msgs/JointTrajectory)
        time_from_start: 0.0             # > 0: override the points' time_from_start (s); 0 keep
        joints:                          # in the driver's order
          - {driver: joint1, project: joint1}
          ...
      - name: allegro_hand_position_controller
        type: forward_position           # -> /<name>/commands (std_msgs/Float64MultiArray)
        joints:
          - {driver: ah_joint00, project: joint_12.0, scale: 1.0, offset: 0.0}
          ...
    limits:                              # optional overrides, project units (rad / m)
      joint1: {lower: -3.0, upper: 3.0}

Conversion: ``driver = scale * project + offset`` (positions), ``driver =
scale * project`` (velocities, accelerations); driver joint states go back with
the inverse. Limits are the URDF's (tightened by ``limits``); a commanded
position outside them is clamped before conversion and counted.

Whatever is forwarded is bounded relative to the previous command actually
sent (:class:`CommandLimiter`, what ros2_control's joint_limits do), whatever
the motion node sends and however late it arrives: per forwarded command, a
step of at most ``v_max * T`` and a change of step of at most ``a_max * T^2``
per joint, with ``T`` the robot's command period (``1 / motion.rate_hz`` of the
robot config) and ``v_max`` / ``a_max`` the robot config's ``motion.limits``
(the ones the motion node plans with), and never a velocity that could not
stop before a position limit. When commands stop, the bridge brakes along
those limits to zero velocity, then holds.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from anyteleop_core.paths import config_path, list_configs
from anyteleop_core.robots import compose_urdf, load_robot_config
from anyteleop_core.config import REQUIRED, ConfigError, Reader, read_yaml
from anyteleop_motion.config import load_motion_config

from anyteleop_sim_bridge.commands import CommandValidator, JointCommand, Rejection, TrajectoryPoint

CONTROLLER_TYPES = ('joint_trajectory', 'forward_position')


class RealConfigError(ConfigError):
    """A real bridge config is wrong; the message names the file and the key."""


@dataclass(frozen=True)
class JointLink:
    driver: str
    project: str
    scale: float = 1.0
    offset: float = 0.0


@dataclass
class ControllerSpec:
    name: str
    type: str
    topic: str
    joints: list[JointLink]
    time_from_start: float = 0.0

    @property
    def driver_names(self) -> list[str]:
        return [j.driver for j in self.joints]


@dataclass
class RealBridgeConfig:
    path: Path | None
    robot: str
    joint_names: list[str]                 # the project's movable joints (URDF order)
    lower: np.ndarray
    upper: np.ndarray
    controllers: list[ControllerSpec]
    joint_states_topics: list[str] = field(default_factory=lambda: ['/joint_states'])
    command_timeout: float = 0.2
    state_timeout: float = 0.5
    max_deviation: float = 0.35
    resume_after: float = 0.1
    v_max: np.ndarray | None = None        # per joint (rad/s, m/s): the robot config's motion.limits
    a_max: np.ndarray | None = None        # per joint (rad/s^2, m/s^2)
    period: float = 1.0 / 120.0            # s: the robot's command period (1 / motion.rate_hz)


def urdf_joint_limits(urdf_text: str, velocity: bool = False):
    """Movable joints of a URDF (document order) with position limits (+-inf for continuous),
    with ``velocity`` also the velocity limits (0 where none is given)."""
    root = ET.fromstring(urdf_text)
    names, lo, hi, vel = [], [], [], []
    for j in root.findall('joint'):
        kind = j.get('type')
        if kind not in ('revolute', 'prismatic', 'continuous'):
            continue
        lim = j.find('limit')
        names.append(j.get('name'))
        vel.append(float(lim.get('velocity', '0')) if lim is not None else 0.0)
        if kind == 'continuous' or lim is None:
            lo.append(-math.inf)
            hi.append(math.inf)
        else:
            lo.append(float(lim.get('lower', '-inf')))
            hi.append(float(lim.get('upper', 'inf')))
    if velocity:
        return names, np.array(lo), np.array(hi), np.array(vel)
    return names, np.array(lo), np.array(hi)


def robot_kinematic_limits(robot: str, names: Sequence[str], urdf_velocity: np.ndarray):
    """(v_max, a_max, period) of a robot config's joints: its ``motion.limits`` as the motion node
    applies them (group caps, overrides, ``velocity_scale`` of the URDF velocity) and 1 / ``rate_hz``."""
    cfg = load_robot_config(robot)
    motion = load_motion_config(cfg)
    hand = set(urdf_joint_limits(cfg.hand.urdf.read_text())[0]) if cfg.hand else set()
    lims = [motion.limits.for_joint(n, n in hand, float(v)) for n, v in zip(names, urdf_velocity)]
    return np.array([x[0] for x in lims]), np.array([x[1] for x in lims]), 1.0 / motion.rate_hz


def parse_real_config(data: Any, path: Path | None = None, robot_override: str | None = None) -> RealBridgeConfig:
    """A real bridge config (a mapping as loaded from YAML) read with the one Reader: unknown keys are
    errors, every error names the file and the key."""
    r = Reader(data, '', path or 'real bridge config', RealConfigError)
    r.string('description', '')
    robot = robot_override or r.string('robot', '' if robot_override else REQUIRED)
    names, lower, upper, urdf_velocity = urdf_joint_limits(compose_urdf(load_robot_config(robot)), velocity=True)
    limits = r.sub('limits')
    for jn, lim in limits.entries():
        if jn not in names:
            raise limits.fail(jn, f'not a joint of robot {robot} ({names})')
        i = names.index(jn)
        lo, hi = lim.number('lower', None, allow_none=True), lim.number('upper', None, allow_none=True)
        lo, hi = lower[i] if lo is None else lo, upper[i] if hi is None else hi
        if lo > hi:
            raise limits.fail(jn, f'lower {lo} > upper {hi}')
        lower[i], upper[i] = max(lo, lower[i]), min(hi, upper[i])
        lim.finish()
    controllers: list[ControllerSpec] = []
    seen_project: dict[str, str] = {}
    for c in r.items('controllers', REQUIRED):
        name = c.string('name').strip('/')
        kind = c.string('type', choices=CONTROLLER_TYPES)
        topic = c.string('topic', '') or f'/{name}/{"joint_trajectory" if kind == "joint_trajectory" else "commands"}'
        joints = []
        for j in c.items('joints'):
            project = j.string('project')
            if project not in names:
                raise j.fail('project', f'{project!r} is not a joint of robot {robot} (joints: {names})')
            if project in seen_project:
                raise j.fail('project', f'{project!r} already mapped by {seen_project[project]}')
            seen_project[project] = name
            scale = j.number('scale', 1.0)
            if scale == 0:
                raise j.fail('scale', 'must not be 0')
            joints.append(JointLink(j.string('driver'), project, scale, j.number('offset', 0.0)))
            j.finish()
        if not joints:
            raise c.fail('joints', 'expected at least one joint')
        if len({j.driver for j in joints}) != len(joints):
            raise c.fail('joints', 'a driver joint is listed twice')
        controllers.append(ControllerSpec(name, kind, topic, joints, c.number('time_from_start', 0.0, minimum=0.0)))
        c.finish()
    if not controllers:
        raise r.fail('controllers', 'expected a non-empty list')
    if isinstance(r.raw('joint_states_topics'), str):                 # one topic without the list
        topics = [r.string('joint_states_topics')]
    else:
        topics = r.strings('joint_states_topics', ['/joint_states'])
    if not topics:
        raise r.fail('joint_states_topics', 'expected a list of topic names')
    cfg = RealBridgeConfig(path, str(robot), names, lower, upper, controllers, topics,
                           r.number('command_timeout', 0.2, positive=True),
                           r.number('state_timeout', 0.5, positive=True),
                           r.number('max_deviation', 0.35, minimum=0.0),   # 0 disables the check
                           r.number('resume_after', 0.1, minimum=0.0))
    cfg.v_max, cfg.a_max, cfg.period = robot_kinematic_limits(str(robot), names, urdf_velocity)
    r.finish()
    return cfg


def real_config_path(name_or_path: str | Path) -> Path:
    return config_path('real', name_or_path)


def load_real_config(name_or_path: str | Path, robot_override: str | None = None) -> RealBridgeConfig:
    path = real_config_path(name_or_path)
    data = read_yaml(path, RealConfigError, 'real bridge config',
                     lambda: f'known: {list_configs("real")}')
    return parse_real_config(data, path, robot_override)


# ----------------------------------------------------------------------------- runtime logic

@dataclass
class ControllerOutput:
    """What to send to one controller: driver-order arrays (trajectory: one row per point)."""
    controller: ControllerSpec
    times: np.ndarray                 # (P,)
    positions: np.ndarray             # (P, J) driver units
    velocities: np.ndarray | None     # (P, J) or None


class DriverState:
    """The latest driver joint states (driver names), merged from one or more topics."""

    def __init__(self, cfg: RealBridgeConfig) -> None:
        self.needed = {j.driver for c in cfg.controllers for j in c.joints}
        self.position: dict[str, float] = {}
        self.velocity: dict[str, float] = {}
        self.stamp: dict[str, float] = {}     # receive time (monotonic s) per joint

    def update(self, names: Sequence[str], positions: Sequence[float], velocities: Sequence[float],
               now: float) -> str | None:
        """Store a JointState; returns a rejection reason or None."""
        if len(positions) != len(names) or (len(velocities) and len(velocities) != len(names)):
            return 'state_wrong_length'
        if not all(math.isfinite(float(v)) for v in positions):
            return 'state_non_finite'
        for k, n in enumerate(names):
            if n in self.needed:
                self.position[n] = float(positions[k])
                if len(velocities) and math.isfinite(float(velocities[k])):
                    self.velocity[n] = float(velocities[k])
                self.stamp[n] = now
        return None

    def complete(self) -> bool:
        return self.needed <= set(self.position)

    def age(self, now: float) -> float:
        """Age of the oldest needed joint's state (inf until all were seen)."""
        if not self.complete():
            return math.inf
        return now - min(self.stamp[n] for n in self.needed)


def braking_step(distance: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """A step (>= 0) after which steps shrinking by ``dv`` each command stop within ``distance``
    (the discrete form of v = sqrt(2 a d): s + (s - dv) + ... <= d; the sum exceeds
    s^2 / (2 dv) + s / 2 by at most dv / 8 when s is not a multiple of dv, hence the margin)."""
    d = np.maximum(distance - dv / 8.0, 0.0)
    # a last step of at most dv, then rest, also stops within the distance
    return np.maximum(dv * (np.sqrt(0.25 + 2.0 * d / dv) - 0.5), np.clip(distance, 0.0, dv))


class CommandLimiter:
    """Bounds each forwarded position relative to the previous one sent (project units, every joint).

    Per command and joint: position within [lower, upper]; step ``|q_k - q_{k-1}| <= v_max T``;
    change of step ``|s_k - s_{k-1}| <= a_max T^2``; never faster than it can stop before a position
    limit, nor (relative to the target's own step) than it can stop at a target it approaches, so a
    far or jumping target is approached along the limits without overshoot. A smooth command within
    the limits passes unchanged. ``brake()`` is one step towards rest.
    """

    def __init__(self, lower, upper, v_max, a_max, period: float) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.ds = np.asarray(v_max, dtype=float) * period           # step bound
        self.dv = np.asarray(a_max, dtype=float) * period ** 2      # change-of-step bound
        self.period = period
        self.q: np.ndarray | None = None                            # the last position sent
        self.step = np.zeros(len(self.lower))                       # the last step sent
        self._target: np.ndarray | None = None
        self.limited_total = 0                                      # commands changed by the limiter

    @property
    def started(self) -> bool:
        return self.q is not None

    @property
    def at_rest(self) -> bool:
        return self.q is None or not np.any(self.step)

    def reset(self, q: np.ndarray) -> None:
        """Start at rest at ``q`` (clipped into the limits)."""
        self.q = np.clip(np.asarray(q, dtype=float), self.lower, self.upper)
        self.step = np.zeros(len(self.q))
        self._target = None

    def limit(self, target: np.ndarray) -> np.ndarray:
        """The next position to send towards ``target`` (project units, every joint); remembered."""
        target = np.clip(np.asarray(target, dtype=float), self.lower, self.upper)
        q, s0, dv = self.q, self.step, self.dv
        st = np.zeros(len(q)) if self._target is None else np.clip(target - self._target, -self.ds, self.ds)
        want = target - q
        # arrive at the target without overshooting it (relative to the target's own motion)
        want = np.where(want > 0, np.minimum(want, st + braking_step(want - st, dv)), want)
        want = np.where(want < 0, np.maximum(want, st - braking_step(st - want, dv)), want)
        # the hard bounds: step, change of step, stop before the position limits (jointly feasible
        # from any state this limiter sent; the change-of-step bound wins otherwise)
        lo = np.maximum(-self.ds, s0 - dv)
        hi = np.minimum(self.ds, s0 + dv)
        hi = np.maximum(np.minimum(hi, braking_step(self.upper - q, dv)), s0 - dv)
        lo = np.minimum(np.maximum(lo, -braking_step(q - self.lower, dv)), s0 + dv)
        s = np.clip(want, np.minimum(lo, hi), hi)
        q_new = np.clip(q + s, self.lower, self.upper)
        if np.any(np.abs(q_new - target) > 1e-12):
            self.limited_total += 1
        self.step = q_new - q
        self.q = q_new
        self._target = target
        return q_new.copy()

    def brake(self) -> np.ndarray:
        """One step towards rest (the step shrinks by a_max T^2 per command)."""
        s = np.sign(self.step) * np.maximum(np.abs(self.step) - self.dv, 0.0)
        q_new = np.clip(self.q + s, self.lower, self.upper)
        self.step = q_new - self.q
        self.q = q_new
        self._target = None
        return q_new.copy()

    def velocity(self) -> np.ndarray:
        return self.step / self.period


class StepMonitor:
    """Checks a stream of sent positions (project units) against the limits a :class:`CommandLimiter`
    enforces: ``max_step_ratio`` (largest step / (v_max T)), ``max_accel_ratio`` (largest change of step /
    (a_max T^2)), and the commands that broke one (``velocity_violations``, ``acceleration_violations``,
    ``position_violations``; ``violations`` counts a command once)."""

    def __init__(self, lower, upper, v_max, a_max, period: float, tol: float = 1e-6) -> None:
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        self.ds = np.asarray(v_max, dtype=float) * period
        self.dv = np.asarray(a_max, dtype=float) * period ** 2
        self.tol = tol
        self.last: np.ndarray | None = None
        self.step: np.ndarray | None = None
        self.n = 0
        self.max_step_ratio = 0.0
        self.max_accel_ratio = 0.0
        self.velocity_violations = self.acceleration_violations = self.position_violations = 0
        self.violations = 0

    def add(self, q) -> None:
        q = np.asarray(q, dtype=float)
        self.n += 1
        bad = False
        if not (np.all(q >= self.lower - 1e-9) and np.all(q <= self.upper + 1e-9)) or not np.all(np.isfinite(q)):
            self.position_violations += 1
            bad = True
        if self.last is not None:
            s = q - self.last
            r = float(np.max(np.abs(s) / self.ds))
            self.max_step_ratio = max(self.max_step_ratio, r)
            if r > 1 + self.tol:
                self.velocity_violations += 1
                bad = True
            if self.step is not None:
                a = float(np.max(np.abs(s - self.step) / self.dv))
                self.max_accel_ratio = max(self.max_accel_ratio, a)
                if a > 1 + self.tol:
                    self.acceleration_violations += 1
                    bad = True
            self.step = s
        self.last = q
        self.violations += bad


class CommandForwarder:
    """Project command -> per-controller driver commands (reordered, converted, clamped, limited)."""

    def __init__(self, cfg: RealBridgeConfig) -> None:
        self.cfg = cfg
        self.validator = CommandValidator(cfg.joint_names, cfg.lower, cfg.upper)
        self._index = {n: i for i, n in enumerate(cfg.joint_names)}
        self.clamped_total = 0
        self.limiter = CommandLimiter(cfg.lower, cfg.upper, cfg.v_max, cfg.a_max, cfg.period)

    def project_state(self, state: DriverState) -> tuple[list[str], list[float], list[float]]:
        """Driver joint states -> project names/units (the joints of the map only)."""
        names, pos, vel = [], [], []
        for c in self.cfg.controllers:
            for j in c.joints:
                if j.driver in state.position:
                    names.append(j.project)
                    pos.append((state.position[j.driver] - j.offset) / j.scale)
                    vel.append(state.velocity.get(j.driver, 0.0) / j.scale)
        return names, pos, vel

    def _measured(self, state: DriverState) -> np.ndarray:
        q = np.zeros(len(self.cfg.joint_names))           # joints without a controller are never sent
        for n, x in zip(*self.project_state(state)[:2]):
            q[self._index[n]] = x
        return q

    def convert(self, names: Sequence[str], points: Sequence[TrajectoryPoint],
                state: DriverState) -> list[ControllerOutput] | Rejection:
        """:meth:`check` then :meth:`forward`."""
        parsed = self.check(names, points, state)
        return parsed if isinstance(parsed, Rejection) else self.forward(parsed, state)

    def check(self, names: Sequence[str], points: Sequence[TrajectoryPoint],
              state: DriverState, resuming: bool = True) -> JointCommand | Rejection:
        """Validate a command (names, lengths, NaN, limits clamped); changes nothing. ``resuming`` (the
        bridge holds): also refuse it farther than ``max_deviation`` from the measured state. While
        forwarding the limiter keeps every step bounded, and refusing a command there would only turn a
        robot lagging under load into a hold."""
        parsed = self.validator.parse(names, points)
        if isinstance(parsed, Rejection):
            return parsed
        assert isinstance(parsed, JointCommand)
        cmd_names = [self.cfg.joint_names[i] for i in parsed.indices]
        col = {n: k for k, n in enumerate(cmd_names)}
        if resuming and self.cfg.max_deviation > 0:
            measured = dict(zip(*self.project_state(state)[:2]))
            for n, k in col.items():
                if n in measured:
                    dev = float(np.max(np.abs(parsed.positions[:, k] - measured[n])))
                    if dev > self.cfg.max_deviation:
                        return Rejection('far_from_state', f'{n}: command {dev:.3f} from the measured position '
                                                           f'(max_deviation {self.cfg.max_deviation})')
        return parsed

    def forward(self, parsed: JointCommand, state: DriverState) -> list[ControllerOutput]:
        """Every controller's output for a checked command: its first point, limited.

        Joints of a controller that the command does not name keep their last sent value (before the
        first command: the measured one, so a hand-only command holds the arm where it is).
        """
        self.clamped_total += parsed.clamped
        lim = self.limiter
        if not lim.started:
            lim.reset(self._measured(state))
        target = lim.q.copy()
        target[parsed.indices] = parsed.positions[0]
        q = lim.limit(target)
        vel = lim.velocity()
        if parsed.velocities is not None:
            exact = np.abs(q[parsed.indices] - parsed.positions[0]) <= 1e-12
            given = np.clip(parsed.velocities[0], -lim.ds[parsed.indices] / lim.period,
                            lim.ds[parsed.indices] / lim.period)
            vel[parsed.indices] = np.where(exact, given, vel[parsed.indices])
        return self.outputs(q, vel, float(parsed.times[0]))

    def brake(self) -> list[ControllerOutput] | None:
        """One braking step of every controller, or None when at rest (or nothing was sent yet)."""
        if self.limiter.at_rest:
            return None
        q = self.limiter.brake()
        return self.outputs(q, self.limiter.velocity(), self.cfg.period)

    def outputs(self, q: np.ndarray, v: np.ndarray, time_from_start: float) -> list[ControllerOutput]:
        """Every controller's one-point command for project positions/velocities (every joint)."""
        outputs = []
        for c in self.cfg.controllers:
            idx = [self._index[j.project] for j in c.joints]
            scale = np.array([j.scale for j in c.joints])
            offset = np.array([j.offset for j in c.joints])
            t = c.time_from_start if c.time_from_start > 0 else time_from_start
            outputs.append(ControllerOutput(c, np.array([t]), (scale * q[idx] + offset)[None, :],
                                            (scale * v[idx])[None, :]))
        return outputs


@dataclass
class Watchdog:
    """Decides whether the bridge may forward: fresh driver states and fresh commands, with hysteresis.

    Holding starts when commands are older than ``command_timeout`` (or driver states older than
    ``state_timeout``); forwarding resumes only once commands have arrived for ``resume_after`` s
    without a gap longer than ``command_timeout / 2``: a stream that stalls now and then under load
    holds for at least ``resume_after`` each time instead of flapping with every late command.
    """
    command_timeout: float
    state_timeout: float
    resume_after: float = 0.0
    last_command: float | None = None
    run_start: float | None = None
    holding: bool = True
    holds: int = 0                      # times forwarding stopped

    def command_received(self, now: float) -> None:
        if self.last_command is None or now - self.last_command > self.command_timeout / 2:
            self.run_start = now
        self.last_command = now

    def reason_to_hold(self, now: float, state: DriverState) -> str | None:
        """None when forwarding is allowed, else why not (also the hold reason for the motion node)."""
        reason = self._reason(now, state)
        if reason is None and self.holding and now - self.run_start < self.resume_after:
            reason = f'resuming: commands fresh for {now - self.run_start:.2f} of {self.resume_after} s'
        if reason is not None and not self.holding:
            self.holds += 1
        self.holding = reason is not None
        return reason

    def _reason(self, now: float, state: DriverState) -> str | None:
        if not state.complete():
            missing = sorted(state.needed - set(state.position))
            return f'no driver joint states yet (missing {missing[:4]}{"..." if len(missing) > 4 else ""})'
        if state.age(now) > self.state_timeout:
            return f'driver joint states stale ({state.age(now):.2f} s old)'
        if self.last_command is None:
            return 'no command yet'
        if now - self.last_command > self.command_timeout:
            return f'commands stale ({now - self.last_command:.2f} s since the last one)'
        return None

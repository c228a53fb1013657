"""The real-robot bridge's logic: joint maps, unit conversion, clamping, watchdog (pure, no rclpy).

A real bridge config (``config/real/<name>.yaml``) maps the project's joint
names (the robot config's URDF, what ``joint_command`` names) onto the
driver's controllers::

    robot: xarm7_allegro                 # config/robots/<name>.yaml: joint names and limits
    joint_states_topics: [/joint_states] # the driver(s)' joint states (driver names)
    command_timeout: 0.2                 # s without a fresh command -> stop forwarding, hold
    state_timeout: 0.5                   # s without driver joint states -> stop forwarding, hold
    max_deviation: 0.35                  # rad/m: a command this far from the measured state is refused (0: off)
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


def urdf_joint_limits(urdf_text: str) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Movable joints of a URDF (document order) with position limits (+-inf for continuous)."""
    root = ET.fromstring(urdf_text)
    names, lo, hi = [], [], []
    for j in root.findall('joint'):
        kind = j.get('type')
        if kind not in ('revolute', 'prismatic', 'continuous'):
            continue
        lim = j.find('limit')
        names.append(j.get('name'))
        if kind == 'continuous' or lim is None:
            lo.append(-math.inf)
            hi.append(math.inf)
        else:
            lo.append(float(lim.get('lower', '-inf')))
            hi.append(float(lim.get('upper', 'inf')))
    return names, np.array(lo), np.array(hi)


def parse_real_config(data: Any, path: Path | None = None, robot_override: str | None = None) -> RealBridgeConfig:
    """A real bridge config (a mapping as loaded from YAML) read with the one Reader: unknown keys are
    errors, every error names the file and the key."""
    r = Reader(data, '', path or 'real bridge config', RealConfigError)
    r.string('description', '')
    robot = robot_override or r.string('robot', '' if robot_override else REQUIRED)
    names, lower, upper = urdf_joint_limits(compose_urdf(load_robot_config(robot)))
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
                           r.number('max_deviation', 0.35, minimum=0.0))   # 0 disables the check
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


class CommandForwarder:
    """Project command -> per-controller driver commands (reordered, converted, clamped)."""

    def __init__(self, cfg: RealBridgeConfig) -> None:
        self.cfg = cfg
        self.validator = CommandValidator(cfg.joint_names, cfg.lower, cfg.upper)
        self._index = {n: i for i, n in enumerate(cfg.joint_names)}
        self.clamped_total = 0
        self.last_target: dict[str, float] = {}      # project units, per project joint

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

    def convert(self, names: Sequence[str], points: Sequence[TrajectoryPoint],
                state: DriverState) -> list[ControllerOutput] | Rejection:
        """Validate a command and build every controller's output.

        Joints of a controller that the command does not name are filled with
        their last commanded value, or the measured one (so a hand-only
        command holds the arm where it is).
        """
        parsed = self.validator.parse(names, points)
        if isinstance(parsed, Rejection):
            return parsed
        assert isinstance(parsed, JointCommand)
        cmd_names = [self.cfg.joint_names[i] for i in parsed.indices]
        col = {n: k for k, n in enumerate(cmd_names)}
        if self.cfg.max_deviation > 0:
            measured = dict(zip(*self.project_state(state)[:2]))
            for n, k in col.items():
                if n in measured:
                    dev = float(np.max(np.abs(parsed.positions[:, k] - measured[n])))
                    if dev > self.cfg.max_deviation:
                        return Rejection('far_from_state', f'{n}: command {dev:.3f} from the measured position '
                                                           f'(max_deviation {self.cfg.max_deviation})')
        self.clamped_total += parsed.clamped
        outputs = []
        n_pts = len(parsed.times)
        for c in self.cfg.controllers:
            pos = np.empty((n_pts, len(c.joints)))
            vel = np.zeros((n_pts, len(c.joints))) if parsed.velocities is not None else None
            for k, j in enumerate(c.joints):
                if j.project in col:
                    v = parsed.positions[:, col[j.project]]
                    if vel is not None:
                        vel[:, k] = parsed.velocities[:, col[j.project]] * j.scale
                else:
                    held = self.last_target.get(j.project)
                    if held is None:
                        held = (state.position[j.driver] - j.offset) / j.scale
                        i = self._index[j.project]
                        held = float(np.clip(held, self.cfg.lower[i], self.cfg.upper[i]))
                    v = np.full(n_pts, held)
                pos[:, k] = j.scale * v + j.offset
            times = parsed.times.copy()
            if c.time_from_start > 0:
                times = times - times[0] + c.time_from_start
            outputs.append(ControllerOutput(c, times, pos, vel))
        for n, k in col.items():
            self.last_target[n] = float(parsed.positions[0, k])
        return outputs


@dataclass
class Watchdog:
    """Decides whether the bridge may forward: fresh driver states and fresh commands."""
    command_timeout: float
    state_timeout: float
    last_command: float | None = None

    def command_received(self, now: float) -> None:
        self.last_command = now

    def reason_to_hold(self, now: float, state: DriverState) -> str | None:
        """None when forwarding is allowed, else why not (also the hold reason for the motion node)."""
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

"""One arm-hand robot in a pybullet world: loading, dynamics fixes, joint position control (no rclpy).

The robot is the composed URDF of ``config/robots/<name>.yaml``
(``anyteleop_core.robots``), loaded with a fixed base at its scene base
pose. Its joints (the URDF's movable joints, in URDF order) are the names of
``joint_command`` and ``joint_states``. A floating hand's base joints are
``float_x .. float_yaw``.

Dynamics (the notes: the Allegro's joint damping on ~1e-6 kg m^2 inertias
blows pybullet up within a few steps): joint damping is zeroed, inertias are
read from the file (``URDF_USE_INERTIA_FROM_FILE``) and floored where the
file's tensor is invalid (pybullet then zeroes it), and the hand links get a
high-friction contact model with friction anchors so grasps hold.

Control: pybullet's POSITION_CONTROL motors (a velocity constraint solved
with the contacts) with a target position, a feed-forward velocity, a force
limit, and per-group gains (``arm``, ``hand``, ``float``).
"""
from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pybullet as pb
import yaml

from anyteleop_core.robots import (FLOATING_JOINTS, RobotConfig, composed_urdf_path, load_urdf_tree)
from anyteleop_core.transforms import matrix_to_quat, rpy_to_matrix

from anyteleop_sim_bridge.commands import CommandValidator, JointCommand


@contextmanager
def quiet_stdout():
    """Silence pybullet's C-level printf (URDF importer warnings) for the duration (fd 1)."""
    fd = 1
    try:
        sys.stdout.flush()
    except (AttributeError, OSError, ValueError):
        pass
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


@dataclass(frozen=True)
class GroupGains:
    """Position-control settings of one joint group."""
    position_gain: float
    velocity_gain: float
    force_scale: float = 1.0        # multiplies the URDF effort limit
    min_force: float = 0.0          # floor on the force limit (N or N m)


DEFAULT_GAINS = {
    'arm': GroupGains(position_gain=0.6, velocity_gain=1.0, force_scale=2.0, min_force=50.0),
    'hand': GroupGains(position_gain=0.5, velocity_gain=1.0, force_scale=0.1, min_force=0.7),
    'float': GroupGains(position_gain=0.6, velocity_gain=1.0, force_scale=1.0, min_force=100.0),
}
HAND_FRICTION = 1.5
INERTIA_FLOOR_RADIUS = 0.01   # inertia floor: that of a point mass at this radius


def _movable_joint_names(urdf_path: Path) -> list[str]:
    root = load_urdf_tree(urdf_path)
    return [j.get('name') for j in root.findall('joint') if j.get('type') in ('revolute', 'continuous', 'prismatic')]


def read_home(cfg: RobotConfig) -> dict[str, float] | list[float] | None:
    """The ``home`` posture of a robot config's ``robot:`` section, if it has one."""
    home = getattr(cfg, 'home', None)
    if home is not None:
        return home
    try:
        data = yaml.safe_load(Path(cfg.path).read_text()) or {}
    except (OSError, yaml.YAMLError):
        return None
    return (data.get('robot') or {}).get('home')


def resolve_home(joint_names: Sequence[str], lower: np.ndarray, upper: np.ndarray,
                 *sources, where: str = 'home') -> np.ndarray:
    """Initial joint positions: zeros clamped into the limits, then each source applied in order.

    A source is a mapping name -> value (unknown names are an error) or a list
    with one value per joint.
    """
    q = np.clip(np.zeros(len(joint_names)), lower, upper)
    index = {n: i for i, n in enumerate(joint_names)}
    for src in sources:
        if src is None:
            continue
        if isinstance(src, Mapping):
            for name, value in src.items():
                if name not in index:
                    raise ValueError(f'{where}: unknown joint {name!r} (joints: {list(joint_names)})')
                q[index[name]] = float(value)
        else:
            vals = [float(v) for v in src]
            if len(vals) != len(joint_names):
                raise ValueError(f'{where}: {len(vals)} values for {len(joint_names)} joints')
            q[:] = vals
    return np.clip(q, lower, upper)


class SimRobot:
    """A robot body in a pybullet client, commanded by joint name."""

    def __init__(self, client: int, cfg: RobotConfig, name: str, base_xyz=(0, 0, 0), base_rpy=(0, 0, 0),
                 home=None, gains: Mapping[str, GroupGains] | None = None, self_collision: bool = False) -> None:
        self.client = client
        self.cfg = cfg
        self.name = name
        self.base_xyz = np.asarray(base_xyz, dtype=float)
        self.base_rpy = np.asarray(base_rpy, dtype=float)
        self.base_quat = matrix_to_quat(rpy_to_matrix(*self.base_rpy))
        urdf = composed_urdf_path(cfg)
        flags = pb.URDF_USE_INERTIA_FROM_FILE
        if self_collision:
            flags |= pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
        with quiet_stdout():
            self.body = pb.loadURDF(str(urdf), self.base_xyz.tolist(), self.base_quat.tolist(),
                                    useFixedBase=True, flags=flags, physicsClientId=client)
        self._link_index: dict[str, int] = {}
        movable: list[int] = []
        names: list[str] = []
        lower, upper, effort, vmax = [], [], [], []
        for j in range(pb.getNumJoints(self.body, physicsClientId=client)):
            info = pb.getJointInfo(self.body, j, physicsClientId=client)
            self._link_index[info[12].decode()] = j
            if info[2] in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
                movable.append(j)
                names.append(info[1].decode())
                lo, hi = float(info[8]), float(info[9])
                if lo > hi:   # continuous joint
                    lo, hi = -np.inf, np.inf
                lower.append(lo)
                upper.append(hi)
                effort.append(float(info[10]) if info[10] > 0 else 100.0)
                vmax.append(float(info[11]) if info[11] > 0 else 10.0)
        self.joint_indices = np.array(movable, dtype=int)
        self.joint_names = names
        self.lower = np.array(lower)
        self.upper = np.array(upper)
        self.effort = np.array(effort)
        self.velocity_limit = np.array(vmax)
        hand_names = set(_movable_joint_names(cfg.hand.urdf)) if cfg.hand else set()
        self.groups = np.array(['float' if n in FLOATING_JOINTS else 'hand' if n in hand_names else 'arm'
                                for n in names])
        self.hand_link_indices = self._hand_links(cfg)
        self._stabilize()
        self.set_gains(gains or {})
        self.validator = CommandValidator(self.joint_names, self.lower, self.upper)
        self.home = resolve_home(self.joint_names, self.lower, self.upper, read_home(cfg), home,
                                 where=f'robot {name} ({cfg.path}) home')
        self._target = self.home.copy()
        self._target_vel = np.zeros(len(names))
        self.limit_resets = 0                   # joints put back on their limit (enforce_limits)
        self._commands: dict[int, JointCommand] = {}
        self._owner = np.full(len(names), -1, dtype=int)
        self._next_slot = 0
        self.reset()

    # ------------------------------------------------------------------ setup
    def _hand_links(self, cfg: RobotConfig) -> list[int]:
        if not cfg.hand:
            return []
        hand_links = {link.get('name') for link in load_urdf_tree(cfg.hand.urdf).findall('link')}
        return [i for n, i in self._link_index.items() if n in hand_links]

    def _stabilize(self) -> None:
        c = self.client
        for j in range(pb.getNumJoints(self.body, physicsClientId=c)):
            pb.changeDynamics(self.body, j, jointDamping=0.0, physicsClientId=c)
            mass, _, inertia = pb.getDynamicsInfo(self.body, j, physicsClientId=c)[:3]
            if mass > 0:
                floor = mass * INERTIA_FLOOR_RADIUS ** 2
                fixed = [max(float(v), floor) for v in inertia]
                if any(f != float(v) for f, v in zip(fixed, inertia)):
                    pb.changeDynamics(self.body, j, localInertiaDiagonal=fixed, physicsClientId=c)
        for j in self.hand_link_indices:
            pb.changeDynamics(self.body, j, lateralFriction=HAND_FRICTION, spinningFriction=0.01,
                              rollingFriction=0.0, frictionAnchor=1, physicsClientId=c)
        # pybullet's default velocity motors would act as joint friction: disable them
        pb.setJointMotorControlArray(self.body, self.joint_indices.tolist(), pb.VELOCITY_CONTROL,
                                     forces=[0.0] * len(self.joint_indices), physicsClientId=c)

    def set_gains(self, gains: Mapping[str, GroupGains]) -> None:
        g = {**DEFAULT_GAINS, **gains}
        self.kp = np.array([g[k].position_gain for k in self.groups])
        self.kd = np.array([g[k].velocity_gain for k in self.groups])
        self.max_force = np.array([max(g[k].force_scale * e, g[k].min_force)
                                   for k, e in zip(self.groups, self.effort)])

    # ------------------------------------------------------------------ names
    def link_index(self, link: str) -> int:
        if link not in self._link_index:
            raise KeyError(f'robot {self.name}: no link {link!r}')
        return self._link_index[link]

    def link_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and quaternion [x, y, z, w] of a link frame."""
        s = pb.getLinkState(self.body, self.link_index(link), computeForwardKinematics=True,
                            physicsClientId=self.client)
        return np.array(s[4]), np.array(s[5])

    def group_names(self, group: str) -> list[str]:
        return [n for n, g in zip(self.joint_names, self.groups) if g == group]

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray | None = None) -> None:
        """Teleport to ``q`` (default: home), zero velocity, targets = q, commands cleared."""
        q = self.home if q is None else np.clip(np.asarray(q, dtype=float), self.lower, self.upper)
        for j, v in zip(self.joint_indices, q):
            pb.resetJointState(self.body, int(j), float(v), 0.0, physicsClientId=self.client)
        self._target = q.copy()
        self._target_vel = np.zeros(len(q))
        self._commands.clear()
        self._owner[:] = -1

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measured joint positions, velocities and applied motor efforts."""
        states = pb.getJointStates(self.body, self.joint_indices.tolist(), physicsClientId=self.client)
        q = np.array([s[0] for s in states])
        dq = np.array([s[1] for s in states])
        tau = np.array([s[3] for s in states])
        return q, dq, tau

    def enforce_limits(self) -> int:
        """Put every joint pushed past its URDF position limit (finger contacts: pybullet's limit
        constraint is soft) back on the limit, at rest; returns how many were."""
        states = pb.getJointStates(self.body, self.joint_indices.tolist(), physicsClientId=self.client)
        n = 0
        for k, st in enumerate(states):
            q = st[0]
            if q < self.lower[k] or q > self.upper[k]:
                pb.resetJointState(self.body, int(self.joint_indices[k]), float(np.clip(q, self.lower[k],
                                                                                       self.upper[k])),
                                   0.0, physicsClientId=self.client)
                n += 1
        self.limit_resets += n
        return n

    @property
    def target(self) -> np.ndarray:
        return self._target.copy()

    # ------------------------------------------------------------------ commands
    def command(self, cmd: JointCommand, now: float) -> None:
        """Accept a validated command starting at sim time ``now`` (replaces older ones on its joints).

        The trajectory starts from the robot's desired position at ``now`` (the
        previous commands sampled then), so a stream of one-point commands is a
        continuous piecewise-linear trajectory.
        """
        desired, _ = self._desired(now)
        cmd.start_time = now
        cmd.hold = desired[cmd.indices].copy()
        slot = self._next_slot
        self._next_slot += 1
        self._owner[cmd.indices] = slot
        self._commands[slot] = cmd
        live = set(self._owner.tolist())
        for s in [s for s in self._commands if s not in live]:
            del self._commands[s]

    def _desired(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        q = self._target.copy()
        v = np.zeros_like(q)
        for slot, cmd in self._commands.items():
            mask = self._owner[cmd.indices] == slot
            qs, vs = cmd.sample(now)
            idx = cmd.indices[mask]
            q[idx] = qs[mask]
            v[idx] = vs[mask]
        return q, v

    def set_targets(self, names: Sequence[str], positions: Sequence[float], duration: float = 0.0,
                    now: float = 0.0) -> None:
        """Convenience for scripts: go to ``positions`` of ``names`` over ``duration`` seconds."""
        from anyteleop_sim_bridge.commands import TrajectoryPoint
        parsed = self.validator.parse(names, [TrajectoryPoint(max(duration, 0.0), list(positions))])
        if not isinstance(parsed, JointCommand):
            raise ValueError(f'robot {self.name}: {parsed.reason}: {parsed.detail}')
        self.command(parsed, now)

    def apply(self, now: float, dt: float = 0.0) -> None:
        """Sample the active commands at sim time ``now`` (the step's start) and set the motors.

        pybullet's position motor ends a step near ``target + target_velocity * dt``,
        so the robot reaches the command's position of ``now + dt`` after the step.
        The motors never aim outside the joint position limits: the target is clamped into them and
        the target velocity (at most the URDF's) may not carry it past them within the step ``dt``
        (pybullet does not enforce the URDF limits of a position-controlled joint).
        """
        q, v = self._desired(now)
        self._target = np.clip(q, self.lower, self.upper)
        self._target_vel = v
        vel = np.clip(v, -self.velocity_limit, self.velocity_limit)
        if dt > 0:
            with np.errstate(invalid='ignore'):
                vel = np.clip(vel, np.minimum((self.lower - self._target) / dt, 0.0),
                              np.maximum((self.upper - self._target) / dt, 0.0))
            vel = np.nan_to_num(vel, nan=0.0, posinf=0.0, neginf=0.0)
        pb.setJointMotorControlArray(
            self.body, self.joint_indices.tolist(), pb.POSITION_CONTROL,
            targetPositions=self._target.tolist(), targetVelocities=vel.tolist(),
            forces=self.max_force.tolist(), positionGains=self.kp.tolist(), velocityGains=self.kd.tolist(),
            physicsClientId=self.client)

    def contacts_with(self, other_body: int) -> int:
        """Number of contact points between this robot and a body."""
        return len(pb.getContactPoints(self.body, other_body, physicsClientId=self.client))

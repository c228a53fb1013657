"""Manipulation tasks: initial-state randomisation, per-step mechanics and success tests (no rclpy).

A task is named by the scene file's ``task.type`` and configured by the
other keys of ``task:``. Each task:

* ``reset(rng)`` draws its own random initial state (e.g. the target) after
  the scene randomised the objects' poses;
* ``pre_step()`` runs before every physics step (the door's latch and spring);
* ``evaluate()`` returns a :class:`TaskStatus`: whether the success test holds
  now, a progress measure in 0..1 and a human-readable detail;
* ``extra_poses()`` adds named poses to ``/scene/object_poses`` (targets,
  articulated links).

Tasks (keys, defaults):

``relocate``  ``object`` (name), ``target: {xyz, randomize}``, ``success_radius`` (0.03 m):
    the object's centre within the radius of the target.
``flip_mug``  ``object``, ``upright_tolerance_deg`` (15), ``rest_tolerance`` (0.01 m):
    the mug's axis within the tolerance of world +z and the mug resting on the table
    (its centre within ``rest_tolerance`` of the upright resting height).
``open_door`` ``object`` (a ``model: door``), ``latch_release`` (0.6 rad of lever turn
    unlatches), ``open_angle`` (0.5 rad), ``lever_spring`` (0.4 N m), ``hinge_friction``
    (0.2 N m): the door is held shut until the lever is turned; success when the
    hinge angle reaches ``open_angle``.
``handover``  ``object``, ``giver``, ``receiver`` (robot names), ``target: {xyz, randomize}``,
    ``success_radius`` (0.05 m), ``min_height`` (0.05 m): the object within the radius of the
    target, at least ``min_height`` above the table, touching the receiver and not the giver.
``none``      no objects of its own, never succeeds (free teleoperation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pybullet as pb

from anyteleop_core.config import Reader
from anyteleop_core.scenes import SceneConfigError, parse_randomization
from anyteleop_core.transforms import quat_to_matrix

from anyteleop_sim_bridge import objects as obj

if TYPE_CHECKING:
    from anyteleop_sim_bridge.simulation import Simulation


@dataclass(frozen=True)
class TaskStatus:
    success: bool
    progress: float
    detail: str


class Task:
    """A task reads its keys of the scene's ``task:`` section from ``r`` (:func:`make_task` rejects the
    keys no task read)."""
    name = 'none'

    def __init__(self, r: Reader, sim: 'Simulation') -> None:
        self.sim = sim
        self.r = r

    def _object(self, key: str = 'object', kind: tuple[str, ...] | None = None) -> str:
        name = self.r.string(key)
        if name not in self.sim.objects:
            raise self.r.fail(key, f'no object {name!r} in the scene (objects: {sorted(self.sim.objects)})')
        if kind and self.sim.objects[name].spec.kind not in kind:
            raise self.r.fail(key, f'object {name!r} must be a {" or ".join(kind)}')
        return name

    def _robot(self, key: str) -> str:
        name = self.r.string(key)
        if name not in self.sim.robots:
            raise self.r.fail(key, f'{name!r} is not a robot of the scene (robots: {sorted(self.sim.robots)})')
        return name

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def pre_step(self) -> None:
        pass

    def evaluate(self) -> TaskStatus:
        return TaskStatus(False, 0.0, 'no task')

    def extra_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {}

    def close(self) -> None:
        pass


class _TargetMixin:
    """A randomised target position with a visual-only marker (published as ``target``)."""

    def _init_target(self, r: Reader, default_xyz: tuple[float, float, float]) -> None:
        t = r.sub('target')                                # {xyz, randomize}
        self.nominal_target = np.array(t.vec('xyz', 3, default_xyz))
        self.target_random = parse_randomization(t.raw('randomize'), t.name('randomize'))
        t.finish()
        self.target = self.nominal_target.copy()
        sim = self.sim                                     # type: ignore[attr-defined]
        path = obj.write_urdf(obj.marker_urdf(0.015, (0.1, 0.9, 0.1, 0.5), 'target'), 'target')
        self.marker = pb.loadURDF(str(path), self.target.tolist(), useFixedBase=True, physicsClientId=sim.client)
        pb.setCollisionFilterGroupMask(self.marker, -1, 0, 0, physicsClientId=sim.client)

    def _reset_target(self, rng: np.random.Generator) -> None:
        off = self.target_random.sample(rng)
        self.target = self.nominal_target + [off.get('x', 0.0), off.get('y', 0.0), off.get('z', 0.0)]
        pb.resetBasePositionAndOrientation(self.marker, self.target.tolist(), [0, 0, 0, 1],
                                           physicsClientId=self.sim.client)   # type: ignore[attr-defined]

    def _target_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.target.copy(), np.array([0.0, 0.0, 0.0, 1.0])


class RelocateTask(_TargetMixin, Task):
    name = 'relocate'

    def __init__(self, r, sim) -> None:
        super().__init__(r, sim)
        self.object = self._object()
        self.radius = r.number('success_radius', 0.03, positive=True)
        self._init_target(r, (0.45, 0.0, 0.2))
        self._start_dist = 1.0

    def reset(self, rng) -> None:
        self._reset_target(rng)
        p, _ = self.sim.object_pose(self.object)
        self._start_dist = max(float(np.linalg.norm(p - self.target)), 1e-6)

    def distance(self) -> float:
        p, _ = self.sim.object_pose(self.object)
        return float(np.linalg.norm(p - self.target))

    def evaluate(self) -> TaskStatus:
        d = self.distance()
        return TaskStatus(d <= self.radius, float(np.clip(1 - d / self._start_dist, 0, 1)),
                          f'{self.object} {100 * d:.1f} cm from target')

    def extra_poses(self):
        return {'target': self._target_pose()}


class FlipMugTask(Task):
    name = 'flip_mug'

    def __init__(self, r, sim) -> None:
        super().__init__(r, sim)
        self.object = self._object(kind=('mug', 'cylinder'))
        self.tolerance = math.radians(r.number('upright_tolerance_deg', 15.0, positive=True, maximum=180.0))
        self.rest_tolerance = r.number('rest_tolerance', 0.01, positive=True)
        spec = sim.objects[self.object].spec
        height = float(spec.params.get('height', spec.params.get('length', 0.10)))
        table_top = 0.0
        if sim.spec.table is not None:
            table_top = sim.spec.table.pose.xyz[2] + sim.spec.table.size[2] / 2
        self.upright_z = table_top + height / 2

    def tilt(self) -> float:
        """Angle between the mug's axis and world +z, rad."""
        _, q = self.sim.object_pose(self.object)
        return float(np.arccos(np.clip(quat_to_matrix(q)[2, 2], -1.0, 1.0)))

    def evaluate(self) -> TaskStatus:
        tilt = self.tilt()
        p, _ = self.sim.object_pose(self.object)
        resting = abs(p[2] - self.upright_z) <= self.rest_tolerance
        ok = tilt <= self.tolerance and resting
        progress = float(np.clip(1 - tilt / (math.pi / 2), 0, 1))
        return TaskStatus(ok, progress, f'mug tilt {math.degrees(tilt):.0f} deg, '
                                        f'{"on the table" if resting else "off the table"}')


class OpenDoorTask(Task):
    name = 'open_door'

    def __init__(self, r, sim) -> None:
        super().__init__(r, sim)
        self.object = self._object(kind=('door',))
        self.latch_release = r.number('latch_release', 0.6, positive=True)
        self.open_angle = r.number('open_angle', 0.5, positive=True)
        self.lever_spring = r.number('lever_spring', 0.4, minimum=0.0)
        self.hinge_friction = r.number('hinge_friction', 0.2, minimum=0.0)
        self.latch_torque = r.number('latch_torque', 60.0, minimum=0.0)
        body = sim.objects[self.object].body
        self.body = body
        joints = {pb.getJointInfo(body, j, physicsClientId=sim.client)[1].decode(): j
                  for j in range(pb.getNumJoints(body, physicsClientId=sim.client))}
        self.hinge, self.lever = joints['door_hinge'], joints['door_lever']
        for j in (self.hinge, self.lever):
            pb.changeDynamics(body, j, jointDamping=0.0, physicsClientId=sim.client)
        self.latched = True

    def angles(self) -> tuple[float, float]:
        """(hinge, lever) angles, rad."""
        c = self.sim.client
        return (pb.getJointState(self.body, self.hinge, physicsClientId=c)[0],
                pb.getJointState(self.body, self.lever, physicsClientId=c)[0])

    def reset(self, rng) -> None:
        c = self.sim.client
        pb.resetJointState(self.body, self.hinge, 0.0, 0.0, physicsClientId=c)
        pb.resetJointState(self.body, self.lever, 0.0, 0.0, physicsClientId=c)
        self.latched = True

    def pre_step(self) -> None:
        c = self.sim.client
        hinge, lever = self.angles()
        # the latch engages when the door is (nearly) shut and the lever is not turned
        self.latched = hinge < 0.02 and lever < self.latch_release
        if self.latched:
            pb.setJointMotorControl2(self.body, self.hinge, pb.POSITION_CONTROL, targetPosition=0.0,
                                     force=self.latch_torque, positionGain=0.2, physicsClientId=c)
        else:
            pb.setJointMotorControl2(self.body, self.hinge, pb.VELOCITY_CONTROL, targetVelocity=0.0,
                                     force=self.hinge_friction, physicsClientId=c)
        pb.setJointMotorControl2(self.body, self.lever, pb.POSITION_CONTROL, targetPosition=0.0,
                                 force=self.lever_spring, positionGain=0.05, physicsClientId=c)

    def evaluate(self) -> TaskStatus:
        hinge, lever = self.angles()
        lever_part = 1.0 if hinge >= 0.02 else min(max(lever, 0.0) / self.latch_release, 1.0)
        progress = 0.3 * lever_part + 0.7 * float(np.clip(hinge / self.open_angle, 0, 1))
        return TaskStatus(hinge >= self.open_angle, progress,
                          f'door {math.degrees(hinge):.0f} deg, lever {math.degrees(lever):.0f} deg'
                          f'{" (latched)" if self.latched else ""}')

    @property
    def geometry(self) -> obj.DoorGeometry:
        p = self.sim.objects[self.object].spec.params
        fields = obj.DoorGeometry.__dataclass_fields__
        return obj.DoorGeometry(**{k: float(v) for k, v in p.items() if k in fields})

    def link_frame(self, which: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation matrix of the ``panel`` (hinge) or ``lever`` joint frame."""
        link = self.hinge if which == 'panel' else self.lever
        s = pb.getLinkState(self.body, link, computeForwardKinematics=True, physicsClientId=self.sim.client)
        return np.array(s[4]), quat_to_matrix(np.array(s[5]))

    def _link_pose(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        s = pb.getLinkState(self.body, link, computeForwardKinematics=True, physicsClientId=self.sim.client)
        return np.array(s[0]), np.array(s[1])

    def extra_poses(self):
        frame = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.sim.client)
        return {self.object: self._link_pose(self.hinge),          # the panel (its centre)
                f'{self.object}/lever': self._link_pose(self.lever),
                f'{self.object}/frame': (np.array(frame[0]), np.array(frame[1]))}


class HandoverTask(_TargetMixin, Task):
    name = 'handover'

    def __init__(self, r, sim) -> None:
        super().__init__(r, sim)
        self.object = self._object()
        self.giver = self._robot('giver')
        self.receiver = self._robot('receiver')
        if self.giver == self.receiver:
            raise r.fail('receiver', 'giver and receiver must be different robots')
        self.radius = r.number('success_radius', 0.05, positive=True)
        self.min_height = r.number('min_height', 0.05, minimum=0.0)
        self._init_target(r, (0.0, 0.3, 0.2))
        self._start_dist = 1.0

    def reset(self, rng) -> None:
        self._reset_target(rng)
        p, _ = self.sim.object_pose(self.object)
        self._start_dist = max(float(np.linalg.norm(p - self.target)), 1e-6)

    def evaluate(self) -> TaskStatus:
        p, _ = self.sim.object_pose(self.object)
        body = self.sim.objects[self.object].body
        d = float(np.linalg.norm(p - self.target))
        giver = self.sim.robots[self.giver].contacts_with(body) > 0
        receiver = self.sim.robots[self.receiver].contacts_with(body) > 0
        table_top = 0.0
        if self.sim.spec.table is not None:
            table_top = self.sim.spec.table.pose.xyz[2] + self.sim.spec.table.size[2] / 2
        lifted = p[2] - table_top >= self.min_height
        ok = d <= self.radius and receiver and not giver and lifted
        holder = 'both' if giver and receiver else self.giver if giver else self.receiver if receiver else 'nobody'
        return TaskStatus(ok, float(np.clip(1 - d / self._start_dist, 0, 1)),
                          f'{self.object} {100 * d:.1f} cm from target, held by {holder}')

    def extra_poses(self):
        return {'target': self._target_pose()}


TASKS: dict[str, type[Task]] = {t.name: t for t in (Task, RelocateTask, FlipMugTask, OpenDoorTask, HandoverTask)}


def make_task(params: dict[str, Any], sim: 'Simulation') -> Task:
    """The task of a scene's ``task:`` section (``type`` one of TASKS); a key the task does not read is an error."""
    r = Reader(params, 'task', sim.spec.path or sim.spec.name, SceneConfigError)
    task = TASKS[r.string('type', 'none', choices=sorted(TASKS))](r, sim)
    r.finish()
    return task

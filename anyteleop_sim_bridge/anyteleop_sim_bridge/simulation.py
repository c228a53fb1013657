"""The simulated scene: a pybullet world with a table, objects, robots and a task (no rclpy).

    sim = Simulation(load_scene('relocate'), seed=0)
    sim.command('robot0', names, [TrajectoryPoint(0.01, positions)])   # validated like joint_command
    sim.step(4)                                   # 4 physics steps (1/240 s each)
    q, dq, tau = sim.robots['robot0'].state()
    status = sim.evaluate()                       # the task's success test

Time is simulation time (``sim.time``, seconds since construction); the node
paces it against the wall clock or runs it as fast as possible.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pybullet as pb

from anyteleop_core.robots import load_robot_config
from anyteleop_core.scenes import ObjectSpec, SceneConfigError, SceneSpec
from anyteleop_core.transforms import matrix_to_quat, rpy_to_matrix

from anyteleop_sim_bridge import objects as obj
from anyteleop_sim_bridge.commands import JointCommand, Rejection, TrajectoryPoint
from anyteleop_sim_bridge.sim_robot import SimRobot, quiet_stdout

OBJECT_SPINNING_FRICTION = 0.003
OBJECT_ROLLING_FRICTION = 0.0002


def pose_quat(xyz, rpy) -> tuple[list[float], list[float]]:
    return [float(v) for v in xyz], [float(v) for v in matrix_to_quat(rpy_to_matrix(*rpy))]


@dataclass
class SceneObject:
    """One loaded object: its body and nominal (un-randomised) pose."""
    spec: ObjectSpec
    body: int
    urdf: str

    @property
    def name(self) -> str:
        return self.spec.name


def object_urdf(spec: ObjectSpec) -> str:
    """The URDF text of a scene object (primitives and authored models)."""
    p = spec.params
    where = f'objects.{spec.name}'
    rgba = spec.rgba
    try:
        if spec.visual_only:
            radius = float(p.get('radius', 0.02))
            return obj.marker_urdf(radius, rgba or (0.1, 0.9, 0.1, 0.5), name=spec.name)
        if spec.kind == 'box':
            return obj.box_urdf(tuple(p['size']), spec.mass, rgba or (0.8, 0.3, 0.2, 1.0), name=spec.name)
        if spec.kind == 'cylinder':
            return obj.cylinder_urdf(float(p['radius']), float(p['length']), spec.mass,
                                     rgba or (0.2, 0.5, 0.8, 1.0), name=spec.name)
        if spec.kind == 'sphere':
            return obj.sphere_urdf(float(p['radius']), spec.mass, rgba or (0.3, 0.7, 0.3, 1.0), name=spec.name)
        if spec.kind == 'mug':
            keys = ('radius', 'height', 'wall', 'bottom', 'segments', 'handle')
            kw = {k: p[k] for k in keys if k in p}
            unknown = set(p) - set(keys) - {'length', 'shape'}
            if unknown:
                raise SceneConfigError(f'{where}: unknown mug keys {sorted(unknown)} (known: {keys})')
            if 'length' in p and 'height' not in p:
                kw['height'] = p['length']
            return obj.mug_urdf(mass=spec.mass, rgba=rgba or (0.9, 0.9, 0.85, 1.0), name=spec.name, **kw)
        if spec.kind == 'door':
            fields = obj.DoorGeometry.__dataclass_fields__
            unknown = set(p) - set(fields) - {'size', 'shape'}
            if unknown:
                raise SceneConfigError(f'{where}: unknown door keys {sorted(unknown)} (known: {sorted(fields)})')
            geom = obj.DoorGeometry(**{k: float(v) for k, v in p.items() if k in fields})
            return obj.door_urdf(geom, name=spec.name)
    except (KeyError, TypeError, ValueError) as e:
        if isinstance(e, SceneConfigError):
            raise
        raise SceneConfigError(f'{where}: bad parameters for {spec.kind}: {e}') from e
    raise SceneConfigError(f'{where}: unknown kind {spec.kind!r}')


class Simulation:
    """One pybullet world built from a scene spec."""

    def __init__(self, spec: SceneSpec, seed: int = 0, gui: bool = False) -> None:
        from anyteleop_sim_bridge.tasks import make_task   # tasks import this module's types
        self.spec = spec
        if gui and not (os.environ.get('DISPLAY') or os.environ.get('WAYLAND_DISPLAY')):
            raise RuntimeError('gui: true needs a display (DISPLAY is not set); use gui: false')
        self.client = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self.client < 0:
            raise RuntimeError('pybullet could not connect (GUI needs a display)')
        c = self.client
        self.dt = 1.0 / spec.physics.rate_hz
        pb.setGravity(*spec.physics.gravity, physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSolverIterations=spec.physics.solver_iterations,
                                     deterministicOverlappingPairs=1, physicsClientId=c)
        self.time = 0.0
        self.steps = 0
        self.table_body = -1
        if spec.table is not None:
            t = spec.table
            path = obj.write_urdf(obj.table_urdf(t.size), 'table')
            xyz, q = pose_quat(t.pose.xyz, t.pose.rpy)
            self.table_body = pb.loadURDF(str(path), xyz, q, useFixedBase=True, physicsClientId=c)
            pb.changeDynamics(self.table_body, -1, lateralFriction=t.friction, physicsClientId=c)
            # a floor below the table catches whatever falls
            floor_z = t.pose.xyz[2] - t.size[2] / 2 - 0.7
            col = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
            self.floor_body = pb.createMultiBody(0, col, -1, [0, 0, floor_z], physicsClientId=c)
        self.robots: dict[str, SimRobot] = {}
        for r in spec.robots:
            cfg = load_robot_config(r.robot)
            self.robots[r.name] = SimRobot(c, cfg, r.name, r.base.xyz, r.base.rpy, home=r.home,
                                           self_collision=r.self_collision)
        self.objects: dict[str, SceneObject] = {}
        for o in spec.objects:
            self.objects[o.name] = self._load_object(o)
        self.rng = np.random.default_rng(seed)
        self.task = make_task(spec.task, self)
        self.initial_object_poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.reset()

    # ------------------------------------------------------------------ building
    def _load_object(self, o: ObjectSpec) -> SceneObject:
        c = self.client
        text = object_urdf(o)
        path = obj.write_urdf(text, o.name)
        xyz, q = pose_quat(o.pose.xyz, o.pose.rpy)
        fixed = o.fixed or o.visual_only or o.kind == 'door'
        with quiet_stdout():
            body = pb.loadURDF(str(path), xyz, q, useFixedBase=fixed, physicsClientId=c)
        for link in range(-1, pb.getNumJoints(body, physicsClientId=c)):
            pb.changeDynamics(body, link, lateralFriction=o.friction, spinningFriction=OBJECT_SPINNING_FRICTION,
                              rollingFriction=OBJECT_ROLLING_FRICTION, physicsClientId=c)
        if o.visual_only:
            pb.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=c)
        return SceneObject(o, body, text)

    def close(self) -> None:
        if self.client >= 0:
            self.task.close()
            pb.disconnect(self.client)
            self.client = -1

    # ------------------------------------------------------------------ state
    def set_object_pose(self, name: str, xyz, rpy=None, quat=None) -> None:
        o = self.objects[name]
        if quat is None:
            xyz, quat = pose_quat(xyz, rpy if rpy is not None else (0, 0, 0))
        pb.resetBasePositionAndOrientation(o.body, [float(v) for v in xyz], [float(v) for v in quat],
                                           physicsClientId=self.client)
        pb.resetBaseVelocity(o.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and quaternion [x, y, z, w] of an object's root."""
        p, q = pb.getBasePositionAndOrientation(self.objects[name].body, physicsClientId=self.client)
        return np.array(p), np.array(q)

    def object_velocity(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        v, w = pb.getBaseVelocity(self.objects[name].body, physicsClientId=self.client)
        return np.array(v), np.array(w)

    def object_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every published pose: each object's root, then the task's extra poses (door links, targets)."""
        out = {}
        for name, o in self.objects.items():
            if o.spec.kind == 'door':
                continue      # the door task publishes its links
            out[name] = self.object_pose(name)
        out.update(self.task.extra_poses())
        return out

    def reset(self, seed: int | None = None, settle_s: float = 0.25) -> None:
        """Robots to home, objects to freshly randomised initial poses, the task re-initialised.

        With ``seed`` the randomisation restarts from that seed (same seed, same state).
        """
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        for r in self.robots.values():
            r.reset()
        for name, o in self.objects.items():
            s = o.spec
            off = s.randomize.sample(self.rng)
            xyz = np.array(s.pose.xyz) + [off.get('x', 0.0), off.get('y', 0.0), off.get('z', 0.0)]
            rpy = np.array(s.pose.rpy)
            R = rpy_to_matrix(off.get('roll', 0.0), off.get('pitch', 0.0), off.get('yaw', 0.0)) @ rpy_to_matrix(*rpy)
            if s.kind == 'door':
                pb.resetBasePositionAndOrientation(o.body, xyz.tolist(), matrix_to_quat(R).tolist(),
                                                   physicsClientId=self.client)
            else:
                self.set_object_pose(name, xyz, quat=matrix_to_quat(R))
        self.task.reset(self.rng)
        n = int(round(settle_s / self.dt))
        for _ in range(n):
            self._physics_step()
        self.initial_object_poses = {k: (p.copy(), q.copy()) for k, (p, q) in self.object_poses().items()}

    # ------------------------------------------------------------------ commands and stepping
    def command(self, robot: str, names: Sequence[str], points: Sequence[TrajectoryPoint],
                start_delay: float = 0.0) -> JointCommand | Rejection:
        """Validate and accept a joint command for ``robot`` (starting ``start_delay`` s from now)."""
        r = self.robots[robot]
        parsed = r.validator.parse(names, points)
        if isinstance(parsed, JointCommand):
            r.command(parsed, self.time + start_delay)
        return parsed

    def _physics_step(self) -> None:
        t_next = self.time + self.dt
        # pybullet's position motor ends the step near target + target_velocity * dt: sample the
        # command at the step's start so the robot is at the command's t_next position after it
        for r in self.robots.values():
            r.apply(self.time, self.dt)
        self.task.pre_step()
        pb.stepSimulation(physicsClientId=self.client)
        for r in self.robots.values():
            r.enforce_limits()
        self.time = t_next
        self.steps += 1

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self._physics_step()

    def evaluate(self):
        return self.task.evaluate()

    def contacts(self, body_a: int, body_b: int) -> int:
        return len(pb.getContactPoints(body_a, body_b, physicsClientId=self.client))

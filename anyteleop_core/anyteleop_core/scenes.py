"""Task scene files (``config/scenes/<name>.yaml``): the environment of the robots (pure).

The one parser of the format, read through :class:`anyteleop_core.config.Reader`
(typed fields, unknown keys rejected, errors naming file and key). The
simulation (anyteleop_sim_bridge) builds its world from it, the web viewer
(anyteleop_web) draws the same ``robots``, ``table`` and ``objects``, and the
motion node takes its collision world from it (:func:`static_solids_in_base`).
A scene file::

    description: what the scene is for
    physics: {rate_hz: 240, solver_iterations: 50, gravity: [0, 0, -9.81]}
    table: {shape: box, size: [1.0, 1.4, 0.05], pose: {xyz: [0.45, 0, -0.025]}, friction: 0.8,
            rgba: [0.55, 0.42, 0.3]}         # shape (only box), friction and rgba optional
    robots:
      - name: robot0                 # the ROS namespace of the robot's topics
        robot: ur5_allegro           # config/robots/<name>.yaml (or a path)
        base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}   # the robot's base link (its URDF root) in the world
        home: {shoulder_pan_joint: -0.7, ...}   # optional, overrides the robot config's home
        self_collision: false        # optional, pybullet self-collision of the simulated body
    objects:
      - name: can
        shape: cylinder              # box (size: [x, y, z]) | cylinder (radius, length; along z) | sphere (radius)
        radius: 0.03
        length: 0.12
        mass: 0.1
        friction: 1.0
        rgba: [0.2, 0.5, 0.8, 1.0]   # optional, [r, g, b] or [r, g, b, a] in 0..1
        pose: {xyz: [0.5, 0.0, 0.06], rpy: [0, 0, 0]}
        randomize: {x: [-0.04, 0.04], y: [-0.05, 0.05], yaw: [-3.1416, 3.1416]}   # added to pose
        fixed: false                 # true: a static body (a wall, a shelf), never randomised
        visual_only: false           # true: drawn, no collision (a marker)
      - name: mug
        model: mug                   # an authored model (mug, door) instead of a primitive; its own keys
        shape: cylinder              # optional: what a viewer draws for the model
        ...
    task:
      type: relocate                 # relocate | flip_mug | open_door | handover | none
      ...                            # the task's own keys (anyteleop_sim_bridge.tasks)

One pose grammar: ``{xyz: [..], rpy: [..]}`` (:class:`anyteleop_core.config.Pose`).
World frame ``world``: z up, metres, the table top at z = 0 in the provided scenes.

Static geometry (:func:`static_solids`): the table and every ``fixed``
primitive object that is not ``visual_only``. Movable objects are not part of
it, nor are authored models (the door's frame is fixed but placed anew by its
randomisation each episode).
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from anyteleop_core.config import REQUIRED, ConfigError, Pose, Reader, read_config
from anyteleop_core.paths import config_path, list_configs
from anyteleop_core.transforms import matrix_to_rpy

SHAPES = ('box', 'cylinder', 'sphere')
MODELS = ('mug', 'door')
RANDOM_KEYS = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
MIN_PHYSICS_RATE_HZ = 240.0
_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')

__all__ = ['MODELS', 'RANDOM_KEYS', 'SHAPES', 'ObjectSpec', 'PhysicsSpec', 'Pose', 'Randomization', 'RobotSpec',
           'SceneConfigError', 'SceneSpec', 'Shape', 'Solid', 'TableSpec', 'list_scenes', 'load_scene',
           'override_robots', 'parse_randomization', 'parse_scene', 'scene_path', 'split_named',
           'static_solids', 'static_solids_in_base']


class SceneConfigError(ConfigError):
    """A scene file is wrong; the message names the file and the key."""


@dataclass(frozen=True)
class Shape:
    """A primitive: ``box`` (size: full extents x, y, z), ``cylinder`` (radius, length along z) or
    ``sphere`` (radius,)."""
    kind: str
    size: tuple[float, ...]


@dataclass(frozen=True)
class Solid:
    """A named primitive at a pose (in the frame the caller states: world, or a robot's base)."""
    name: str
    shape: Shape
    pose: Pose

    def matrix(self) -> np.ndarray:
        return self.pose.matrix()


@dataclass(frozen=True)
class Randomization:
    """Uniform offsets ``{x: [lo, hi], ..., yaw: [lo, hi]}`` added to a nominal pose."""
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)

    def sample(self, rng: np.random.Generator) -> dict[str, float]:
        return {k: float(rng.uniform(lo, hi)) if hi > lo else lo for k, (lo, hi) in self.ranges.items()}


@dataclass
class ObjectSpec:
    name: str
    kind: str                       # box | cylinder | sphere | mug | door
    params: dict[str, Any]          # the shape's / model's own keys (size, radius, ...), as written
    pose: Pose
    randomize: Randomization
    mass: float
    friction: float
    rgba: tuple[float, float, float, float] | None
    fixed: bool
    visual_only: bool
    shape: Shape | None = None      # the primitive (for a model: what a viewer draws, if given)


@dataclass
class RobotSpec:
    name: str
    robot: str
    base: Pose
    home: dict[str, float] | None
    self_collision: bool = False


@dataclass
class TableSpec:
    size: tuple[float, float, float]
    pose: Pose
    friction: float
    rgba: tuple[float, float, float, float] | None = None

    @property
    def shape(self) -> Shape:
        return Shape('box', self.size)


@dataclass
class PhysicsSpec:
    rate_hz: float = 240.0
    solver_iterations: int = 50
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)


@dataclass
class SceneSpec:
    name: str
    path: Path | None
    physics: PhysicsSpec
    table: TableSpec | None
    robots: list[RobotSpec]
    objects: list[ObjectSpec]
    task: dict[str, Any]
    description: str = ''

    def object(self, name: str) -> ObjectSpec:
        for o in self.objects:
            if o.name == name:
                return o
        raise SceneConfigError(f'{self.path}: no object named {name!r} (objects: {[o.name for o in self.objects]})')

    def robot(self, name: str) -> RobotSpec:
        for r in self.robots:
            if r.name == name:
                return r
        raise SceneConfigError(f'{self.path or self.name}: no robot named {name!r} '
                               f'(robots: {[r.name for r in self.robots]})')


# --------------------------------------------------------------------------- fields

def _reader(value: Any, where: str) -> Reader:
    return Reader(value, where, '', SceneConfigError)


def _randomization(r: Reader) -> Randomization:
    out = {}
    for k in r.keys():
        if k not in RANDOM_KEYS:
            raise r.fail(None, f'unknown key {k!r} (allowed: {", ".join(RANDOM_KEYS)})')
        lo, hi = r.vec(k, 2)
        if hi < lo:
            raise r.fail(k, f'range [{lo}, {hi}] is empty')
        out[k] = (lo, hi)
    return Randomization(out)


def parse_randomization(value: Any, where: str) -> Randomization:
    """Offsets ``{x: [lo, hi], ..., yaw: [lo, hi]}`` (``where`` names them in errors)."""
    return _randomization(_reader(value, where))


def _positive_vec(r: Reader, key: str, n: int) -> tuple[float, ...]:
    v = r.vec(key, n)
    if min(v) <= 0:
        raise r.fail(key, f'must be > 0, got {list(v)}')
    return v


def _rgba(r: Reader, key: str = 'rgba') -> tuple[float, float, float, float] | None:
    v = r.raw(key)
    if v is None:
        return None
    if not isinstance(v, (list, tuple)) or len(v) not in (3, 4):
        raise r.fail(key, f'expected [r, g, b] or [r, g, b, a] (0..1), got {v!r}')
    c = r.check_vec(list(v) + [1.0] * (4 - len(v)), 4, key)
    if any(x < 0 or x > 1 for x in c):
        raise r.fail(key, f'colour components must be in 0..1, got {v!r}')
    return c   # type: ignore[return-value]


def _shape(r: Reader, kind: str) -> Shape:
    if kind == 'box':
        return Shape('box', _positive_vec(r, 'size', 3))
    if kind == 'cylinder':
        return Shape('cylinder', (r.number('radius', positive=True), r.number('length', positive=True)))
    return Shape('sphere', (r.number('radius', positive=True),))


_OBJECT_KEYS = ('name', 'shape', 'model', 'pose', 'randomize', 'mass', 'friction', 'rgba', 'fixed', 'visual_only')


def _object(r: Reader) -> ObjectSpec:
    name = r.string('name')
    model = r.string('model', None, choices=MODELS, allow_none=True)
    kind_of_shape = r.string('shape', None if model else REQUIRED, choices=SHAPES, allow_none=bool(model))
    shape = _shape(r, kind_of_shape) if kind_of_shape else None
    fixed = r.flag('fixed', False)
    visual_only = r.flag('visual_only', False)
    randomize = _randomization(r.sub('randomize'))
    if fixed and randomize.ranges:
        raise r.fail('randomize', 'a fixed object is static geometry at its pose: it is not randomised')
    spec = ObjectSpec(name=name, kind=model or kind_of_shape, params={}, pose=r.pose('pose'), randomize=randomize,
                      mass=r.number('mass', 0.1, positive=True), friction=r.number('friction', 1.0, positive=True),
                      rgba=_rgba(r), fixed=fixed, visual_only=visual_only, shape=shape)
    if model:
        # a model's own keys (its geometry) are checked by the model's builder in the simulation
        spec.params = {str(k): r.raw(k) for k in r.keys() if k not in _OBJECT_KEYS}
    else:
        spec.params = {k: r.data[k] for k in ('size', 'radius', 'length') if k in r.data}
    r.finish()
    return spec


def _robot(r: Reader) -> RobotSpec:
    name = r.string('name').strip('/')
    robot = r.string('robot')
    base = r.pose('base')
    home = None
    if r.has('home'):
        h = r.sub('home')
        home = {str(k): h.number(k) for k in h.keys()}
        h.finish()
    spec = RobotSpec(name, robot, base, home, r.flag('self_collision', False))
    r.finish()
    return spec


def _unique(r: Reader, key: str, names: list[str]) -> None:
    if len(set(names)) != len(names):
        raise r.fail(key, f'duplicate {key[:-1]} names {names}')


def parse_scene(data: Any, path: Path | None = None, name: str = 'scene') -> SceneSpec:
    """A scene mapping (``path`` or ``name`` names it in errors)."""
    r = Reader(data, '', str(path) if path else name, SceneConfigError)
    description = r.string('description', '')
    ph = r.sub('physics')
    physics = PhysicsSpec(ph.number('rate_hz', 240.0, minimum=MIN_PHYSICS_RATE_HZ),
                          ph.integer('solver_iterations', 50, minimum=1),
                          ph.vec('gravity', 3, (0.0, 0.0, -9.81)))   # type: ignore[arg-type]
    ph.finish()
    table = None
    if r.raw('table') is not None:
        t = r.sub('table')
        t.string('shape', 'box', choices=('box',))
        table = TableSpec(_positive_vec(t, 'size', 3), t.pose('pose'),   # type: ignore[arg-type]
                          t.number('friction', 0.8, positive=True), _rgba(t))
        t.finish()
    robots = [_robot(x) for x in r.items('robots')]
    _unique(r, 'robots', [x.name for x in robots])
    for x in robots:
        if not _NAME.match(x.name):
            raise r.fail('robots', f'robot name {x.name!r} is not a valid namespace name')
    objects = [_object(x) for x in r.items('objects')]
    _unique(r, 'objects', [o.name for o in objects])
    task = r.sub('task')
    task_data = dict(task.data)
    r.finish()
    return SceneSpec(name, path, physics, table, robots, objects, task_data, description)


# --------------------------------------------------------------------------- files

def scene_path(name_or_path: str | Path) -> Path:
    return config_path('scenes', name_or_path)


def list_scenes() -> list[str]:
    return list_configs('scenes')


def load_scene(name_or_path: str | Path) -> SceneSpec:
    """Load ``config/scenes/<name>.yaml`` (or a path)."""
    path = scene_path(name_or_path)
    r = read_config(path, SceneConfigError, 'scene file', hint=lambda: f'known scenes: {list_scenes()}')
    return parse_scene(r.data, path, path.stem)


# --------------------------------------------------------------------------- robot slots

def split_named(entry: str, what: str, value_required: bool = True) -> tuple[str, str]:
    """``"<name>:<value>"`` -> (name, value): the one form of named entries in node parameters
    (``robot0:ur5_allegro``, ``operator0:cam0``, ``robot1: 0 0.8 0``). ``name`` is a namespace name
    (a leading ``/`` is dropped); with ``value_required=False`` a bare ``"<name>"`` gives (name, '')."""
    name, sep, value = entry.partition(':')
    name, value = name.strip().strip('/'), value.strip()
    if not _NAME.match(name) or (value_required and not value) or (sep and not value):
        raise SceneConfigError(f'{what}: {entry!r}: expected "<name>:<value>"' +
                               ('' if value_required else ' or "<name>"') + ' (name: letters, digits, _)')
    return name, value


def override_robots(scene: SceneSpec, entries: list[str]) -> SceneSpec:
    """Put other robots into a scene's robot slots: entries ``"<robot name>:<robot config>"``.

    The slot keeps its name (namespace) and base pose; its ``home`` is dropped (it was
    written for the scene's own robot), so the new robot starts from its config's
    ``robot.home``. Raises SceneConfigError for a malformed entry or an unknown slot.
    """
    robots = list(scene.robots)
    for entry in entries:
        name, robot = split_named(entry, 'robot override')
        if all(r.name != name for r in robots):
            raise SceneConfigError(f'robot override {entry!r}: scene {scene.name} has no robot {name!r} '
                                   f'(robots: {sorted(r.name for r in robots)})')
        i = next(k for k, r in enumerate(robots) if r.name == name)
        robots[i] = dataclasses.replace(robots[i], robot=robot, home=None)
    return dataclasses.replace(scene, robots=robots)


# --------------------------------------------------------------------------- static geometry

def static_solids(scene: SceneSpec) -> list[Solid]:
    """The scene's static geometry in the world frame: the table, then every ``fixed`` primitive
    object that is not ``visual_only`` (movable objects and authored models are not part of it)."""
    out = []
    if scene.table is not None:
        out.append(Solid('table', scene.table.shape, scene.table.pose))
    for o in scene.objects:
        if o.fixed and not o.visual_only and o.kind in SHAPES and o.shape is not None:
            out.append(Solid(o.name, o.shape, o.pose))
    return out


def static_solids_in_base(scene: SceneSpec, robot: str) -> list[Solid]:
    """:func:`static_solids` expressed in the base frame of the scene's robot ``robot`` (its ``base`` pose)."""
    T_base_world = np.linalg.inv(scene.robot(robot).base.matrix())
    out = []
    for s in static_solids(scene):
        T = T_base_world @ s.matrix()
        pose = Pose(tuple(float(v) for v in T[:3, 3]),             # type: ignore[arg-type]
                    tuple(float(v) for v in matrix_to_rpy(T[:3, :3])))   # type: ignore[arg-type]
        out.append(Solid(s.name, s.shape, pose))
    return out

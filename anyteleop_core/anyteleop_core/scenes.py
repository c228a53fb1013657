"""Task scene files (``config/scenes/<name>.yaml``): parsing with errors naming file and key (pure).

The one parser of the format: the simulation (anyteleop_sim_bridge) builds
its world from it, the web viewer (anyteleop_web.scene_config) draws the
same ``robots``, ``table`` and ``objects``. A scene file::

    physics: {rate_hz: 240, solver_iterations: 50, gravity: [0, 0, -9.81]}
    table: {shape: box, size: [1.0, 1.4, 0.05], pose: {xyz: [0.45, 0, -0.025]}, friction: 0.8}
    robots:
      - name: robot0                 # the ROS namespace of the robot's topics
        robot: ur5_allegro           # config/robots/<name>.yaml (or a path)
        base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
        home: {shoulder_pan_joint: -0.7, ...}   # optional, overrides the robot config's home
    objects:
      - name: can
        shape: cylinder              # box | cylinder | sphere (what a viewer draws)
        radius: 0.03
        length: 0.12
        mass: 0.1
        friction: 1.0
        pose: {xyz: [0.5, 0.0, 0.06], rpy: [0, 0, 0]}
        randomize: {x: [-0.04, 0.04], y: [-0.05, 0.05], yaw: [-3.1416, 3.1416]}   # added to pose
      - name: mug
        model: mug                   # an authored model (mug, door) instead of a primitive
        ...
    task:
      type: relocate                 # relocate | flip_mug | open_door | handover | none
      ...                            # the task's own keys (anyteleop_sim_bridge.tasks)

World frame ``world``: z up, metres, the table top at z = 0 in the provided scenes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from anyteleop_core.paths import config_path, list_configs
from anyteleop_core.config import read_yaml

SHAPES = ('box', 'cylinder', 'sphere')
MODELS = ('mug', 'door')
RANDOM_KEYS = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')


class SceneConfigError(ValueError):
    """A scene file is wrong; the message names the file and the key."""


def _floats(value: Any, n: int, where: str) -> tuple[float, ...]:
    try:
        v = tuple(float(x) for x in value)
    except (TypeError, ValueError) as e:
        raise SceneConfigError(f'{where}: expected {n} numbers, got {value!r}') from e
    if len(v) != n or not all(math.isfinite(x) for x in v):
        raise SceneConfigError(f'{where}: expected {n} finite numbers, got {value!r}')
    return v


def _float(d: dict, key: str, where: str, default: float | None = None, positive: bool = False) -> float:
    if key not in d:
        if default is None:
            raise SceneConfigError(f'{where}: missing key {key!r}')
        return default
    try:
        v = float(d[key])
    except (TypeError, ValueError) as e:
        raise SceneConfigError(f'{where}.{key}: expected a number, got {d[key]!r}') from e
    if not math.isfinite(v) or (positive and v <= 0):
        raise SceneConfigError(f'{where}.{key}: expected a {"positive" if positive else "finite"} number, '
                               f'got {d[key]!r}')
    return v


def _mapping(value: Any, where: str) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise SceneConfigError(f'{where}: expected a mapping, got {value!r}')
    return value


@dataclass(frozen=True)
class Pose:
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


def parse_pose(value: Any, where: str) -> Pose:
    d = _mapping(value, where)
    unknown = set(d) - {'xyz', 'rpy'}
    if unknown:
        raise SceneConfigError(f'{where}: unknown pose keys {sorted(unknown)} (use xyz, rpy)')
    return Pose(_floats(d.get('xyz', (0, 0, 0)), 3, f'{where}.xyz'),   # type: ignore[arg-type]
                _floats(d.get('rpy', (0, 0, 0)), 3, f'{where}.rpy'))   # type: ignore[arg-type]


@dataclass(frozen=True)
class Randomization:
    """Uniform offsets ``{x: [lo, hi], ..., yaw: [lo, hi]}`` added to a nominal pose."""
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)

    def sample(self, rng: np.random.Generator) -> dict[str, float]:
        return {k: float(rng.uniform(lo, hi)) if hi > lo else lo for k, (lo, hi) in self.ranges.items()}


def parse_randomization(value: Any, where: str) -> Randomization:
    d = _mapping(value, where)
    out = {}
    for k, v in d.items():
        if k not in RANDOM_KEYS:
            raise SceneConfigError(f'{where}: unknown key {k!r} (allowed: {", ".join(RANDOM_KEYS)})')
        lo, hi = _floats(v, 2, f'{where}.{k}')
        if hi < lo:
            raise SceneConfigError(f'{where}.{k}: range [{lo}, {hi}] is empty')
        out[k] = (lo, hi)
    return Randomization(out)


@dataclass
class ObjectSpec:
    name: str
    kind: str                       # box | cylinder | sphere | mug | door
    params: dict[str, Any]          # the shape's / model's own keys (size, radius, ...)
    pose: Pose
    randomize: Randomization
    mass: float
    friction: float
    rgba: tuple[float, float, float, float] | None
    fixed: bool
    visual_only: bool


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

    def object(self, name: str) -> ObjectSpec:
        for o in self.objects:
            if o.name == name:
                return o
        raise SceneConfigError(f'{self.path}: no object named {name!r} (objects: {[o.name for o in self.objects]})')


def _parse_object(d: dict, where: str) -> ObjectSpec:
    if 'name' not in d:
        raise SceneConfigError(f'{where}: missing key "name"')
    model = d.get('model')
    kind = str(model if model else d.get('shape', '')).lower()
    if kind not in SHAPES + MODELS:
        raise SceneConfigError(f'{where}: unknown {"model" if model else "shape"} {kind!r} '
                               f'(shapes: {", ".join(SHAPES)}; models: {", ".join(MODELS)})')
    if not model:
        if kind == 'box':
            _floats(d.get('size'), 3, f'{where}.size')
        elif kind == 'cylinder':
            _float(d, 'radius', where, positive=True)
            _float(d, 'length', where, positive=True)
        elif kind == 'sphere':
            _float(d, 'radius', where, positive=True)
    rgba = d.get('rgba', d.get('color'))
    if rgba is not None:
        if not isinstance(rgba, (list, tuple)) or len(rgba) not in (3, 4):
            raise SceneConfigError(f'{where}.rgba: expected [r, g, b] or [r, g, b, a] (0..1), got {rgba!r}')
        rgba = _floats(list(rgba) + [1.0] * (4 - len(rgba)), 4, f'{where}.rgba')
    known = {'name', 'shape', 'model', 'pose', 'randomize', 'mass', 'friction', 'rgba', 'color', 'fixed',
             'visual_only'}
    params = {k: v for k, v in d.items() if k not in known}
    return ObjectSpec(
        name=str(d['name']), kind=kind, params=params,
        pose=parse_pose(d.get('pose'), f'{where}.pose'),
        randomize=parse_randomization(d.get('randomize'), f'{where}.randomize'),
        mass=_float(d, 'mass', where, 0.1, positive=True),
        friction=_float(d, 'friction', where, 1.0, positive=True),
        rgba=rgba, fixed=bool(d.get('fixed', False)), visual_only=bool(d.get('visual_only', False)))


def parse_scene(data: Any, path: Path | None = None, name: str = 'scene') -> SceneSpec:
    where = str(path) if path else name
    if not isinstance(data, dict):
        raise SceneConfigError(f'{where}: expected a mapping at the top level')
    known = {'physics', 'table', 'robots', 'objects', 'task', 'description'}
    unknown = set(data) - known
    if unknown:
        raise SceneConfigError(f'{where}: unknown top-level keys {sorted(unknown)} (known: {sorted(known)})')
    ph = _mapping(data.get('physics'), f'{where}: physics')
    physics = PhysicsSpec(
        rate_hz=_float(ph, 'rate_hz', f'{where}: physics', 240.0, positive=True),
        solver_iterations=int(_float(ph, 'solver_iterations', f'{where}: physics', 50, positive=True)),
        gravity=_floats(ph.get('gravity', (0, 0, -9.81)), 3, f'{where}: physics.gravity'))  # type: ignore[arg-type]
    if physics.rate_hz < 240.0:
        raise SceneConfigError(f'{where}: physics.rate_hz must be >= 240 (got {physics.rate_hz})')
    table = None
    if data.get('table') is not None:
        t = _mapping(data['table'], f'{where}: table')
        table = TableSpec(_floats(t.get('size'), 3, f'{where}: table.size'),   # type: ignore[arg-type]
                          parse_pose(t.get('pose'), f'{where}: table.pose'),
                          _float(t, 'friction', f'{where}: table', 0.8, positive=True))
    robots_raw = data.get('robots') or []
    if not isinstance(robots_raw, list):
        raise SceneConfigError(f'{where}: robots: expected a list of {{name, robot, base}}')
    robots = []
    for i, r in enumerate(robots_raw):
        w = f'{where}: robots[{i}]'
        r = _mapping(r, w)
        for k in ('name', 'robot'):
            if k not in r:
                raise SceneConfigError(f'{w}: missing key {k!r}')
        home = r.get('home')
        if home is not None and not isinstance(home, (dict, list)):
            raise SceneConfigError(f'{w}.home: expected a mapping joint -> position or a list')
        robots.append(RobotSpec(str(r['name']).strip('/'), str(r['robot']), parse_pose(r.get('base'), f'{w}.base'),
                                home, bool(r.get('self_collision', False))))
    names = [r.name for r in robots]
    if len(set(names)) != len(names):
        raise SceneConfigError(f'{where}: robots: duplicate robot names {names}')
    objects_raw = data.get('objects') or []
    if not isinstance(objects_raw, list):
        raise SceneConfigError(f'{where}: objects: expected a list of {{name, shape|model, ...}}')
    objects = [_parse_object(_mapping(o, f'{where}: objects[{i}]'), f'{where}: objects[{i}]')
               for i, o in enumerate(objects_raw)]
    onames = [o.name for o in objects]
    if len(set(onames)) != len(onames):
        raise SceneConfigError(f'{where}: objects: duplicate object names {onames}')
    task = _mapping(data.get('task'), f'{where}: task')
    return SceneSpec(name, path, physics, table, robots, objects, dict(task))


def scene_path(name_or_path: str | Path) -> Path:
    return config_path('scenes', name_or_path)


def list_scenes() -> list[str]:
    return list_configs('scenes')


def load_scene(name_or_path: str | Path) -> SceneSpec:
    """Load ``config/scenes/<name>.yaml`` (or a path)."""
    path = scene_path(name_or_path)
    data = read_yaml(path, SceneConfigError, 'scene file', lambda: f'known scenes: {list_scenes()}')
    return parse_scene(data, path, path.stem)


def override_robots(scene: SceneSpec, entries: list[str]) -> SceneSpec:
    """Put other robots into a scene's robot slots: entries ``"<robot name>:<robot config>"``.

    The slot keeps its name (namespace) and base pose; its ``home`` is dropped (it was
    written for the scene's own robot), so the new robot starts from its config's
    ``robot.home``. Raises SceneConfigError for a malformed entry or an unknown slot.
    """
    import dataclasses
    slots = {r.name: r for r in scene.robots}
    robots = list(scene.robots)
    for entry in entries:
        name, sep, robot = entry.partition(':')
        name, robot = name.strip().strip('/'), robot.strip()
        if not sep or not name or not robot:
            raise SceneConfigError(f'robot override {entry!r}: expected "<robot name>:<robot config>"')
        if name not in slots:
            raise SceneConfigError(f'robot override {entry!r}: scene {scene.name} has no robot {name!r} '
                                   f'(robots: {sorted(slots)})')
        i = next(k for k, r in enumerate(robots) if r.name == name)
        robots[i] = dataclasses.replace(robots[i], robot=robot, home=None)
    return dataclasses.replace(scene, robots=robots)

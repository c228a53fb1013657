"""What the viewer draws besides robots: poses, shapes, scene files, workspaces (pure, no rclpy).

Everything here is configuration as data, with errors that name the file and
the key. Formats accepted:

* a **pose**: ``{xyz: [x, y, z], rpy: [r, p, y]}`` (either key optional), or
  ``{position: [x, y, z], orientation: [qx, qy, qz, qw]}``, or a list of 3
  (xyz), 6 (xyz rpy) or 7 (xyz + quaternion x y z w) numbers;
* a **shape**: ``{shape: box, size: [x, y, z]}`` (or ``half_extents``),
  ``{shape: sphere, radius: r}``, ``{shape: cylinder, radius: r, length: l}``
  (along z; ``height`` accepted), ``{shape: mesh, mesh: path.stl|.obj|.dae,
  scale: s}``, each with an optional ``color`` / ``rgba`` ([r, g, b(, a)] in 0..1);
* a **scene file** (``config/scenes/<name>.yaml``): parsed and checked by
  the simulation's parser (:mod:`anyteleop_core.scenes`, the authority for
  the format); the viewer draws its ``robots``, ``table`` (a box of its
  ``size``) and ``objects`` (each its ``shape``; an authored model without
  one as a placeholder box). It also takes a shorthand: ``robots`` /
  ``objects`` as a mapping name -> entry, a pose under ``base_pose`` /
  ``pose`` / ``base``, in any pose form above. Object poses then follow
  ``/scene/object_poses``.
* a **workspace** of a robot (its config's ``motion.workspace`` or top-level
  ``workspace``): ``{min: [x, y, z], max: [x, y, z]}`` or ``{center: [...],
  size: [...]}``, in the robot base frame.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from meshcat import geometry as mg

from anyteleop_core import scenes
from anyteleop_core.transforms import make_transform, matrix_to_rpy, quat_to_matrix, rpy_to_matrix
from anyteleop_core.config import read_yaml_mapping

#: one error class for the scene files and the viewer's own configuration (the message names where and which key)
SceneConfigError = scenes.SceneConfigError


DEFAULT_OBJECT_RGBA = (0.85, 0.45, 0.15, 1.0)
DEFAULT_TABLE_RGBA = (0.55, 0.42, 0.30, 1.0)
OBSTACLE_RGBA = (0.55, 0.55, 0.58, 1.0)
MODEL_PLACEHOLDER_SIZE = (0.08, 0.08, 0.08)


def _floats(value: Any, n: int | tuple[int, ...], where: str) -> list[float]:
    counts = (n,) if isinstance(n, int) else n
    try:
        vals = [float(v) for v in value]
    except (TypeError, ValueError) as e:
        raise SceneConfigError(f'{where}: expected {" or ".join(map(str, counts))} numbers, got {value!r}') from e
    if len(vals) not in counts or not all(np.isfinite(vals)):
        raise SceneConfigError(f'{where}: expected {" or ".join(map(str, counts))} finite numbers, got {value!r}')
    return vals


def parse_pose(value: Any, where: str) -> np.ndarray:
    """Any accepted pose form -> 4x4 matrix."""
    if value is None:
        return np.eye(4)
    if isinstance(value, dict):
        unknown = set(value) - {'xyz', 'rpy', 'position', 'orientation', 'frame', 'frame_id'}
        if unknown:
            raise SceneConfigError(f'{where}: unknown pose keys {sorted(unknown)} '
                                   '(use xyz/rpy or position/orientation)')
        t = _floats(value.get('xyz', value.get('position', (0, 0, 0))), 3, f'{where}.xyz')
        if 'orientation' in value:
            q = np.array(_floats(value['orientation'], 4, f'{where}.orientation'))
            if np.linalg.norm(q) < 1e-9:
                raise SceneConfigError(f'{where}.orientation: zero quaternion')
            R = quat_to_matrix(q / np.linalg.norm(q))
        else:
            R = rpy_to_matrix(*_floats(value.get('rpy', (0, 0, 0)), 3, f'{where}.rpy'))
        return make_transform(R, t)
    v = _floats(value, (3, 6, 7), where)
    if len(v) == 3:
        return make_transform(np.eye(3), v)
    if len(v) == 6:
        return make_transform(rpy_to_matrix(*v[3:]), v[:3])
    q = np.array(v[3:])
    if np.linalg.norm(q) < 1e-9:
        raise SceneConfigError(f'{where}: zero quaternion')
    return make_transform(quat_to_matrix(q / np.linalg.norm(q)), v[:3])


_NAMED = re.compile(r'^\s*([A-Za-z_][A-Za-z0-9_/]*)\s*[:=]\s*(.*)$')


def parse_named(entry: str, where: str) -> tuple[str, str]:
    """``'robot0: 0 0 0'`` / ``'robot0=ur5_allegro'`` -> (name, rest)."""
    m = _NAMED.match(entry)
    if not m:
        raise SceneConfigError(f'{where}: expected "name: value", got {entry!r}')
    return m.group(1).strip('/'), m.group(2).strip()


def parse_named_pose(entry: str, where: str) -> tuple[str, np.ndarray]:
    """``'robot0: x y z [roll pitch yaw | qx qy qz qw]'`` (spaces or commas) -> (name, 4x4)."""
    name, rest = parse_named(entry, where)
    numbers = [s for s in re.split(r'[\s,]+', rest.strip('[]() ')) if s]
    return name, parse_pose(numbers, f'{where} ({name})')


# ---------------------------------------------------------------------- shapes

@dataclass
class ShapeSpec:
    kind: str                          # box, sphere, cylinder, mesh
    size: tuple[float, ...] = ()       # box: full extents; sphere: (r,); cylinder: (r, length)
    mesh: Path | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rgba: tuple[float, float, float, float] = DEFAULT_OBJECT_RGBA

    def geometry(self):
        """The meshcat geometry (cylinders along z)."""
        from anyteleop_web.robot_geometry import ZCylinder
        if self.kind == 'box':
            return mg.Box(list(self.size))
        if self.kind == 'sphere':
            return mg.Sphere(self.size[0])
        if self.kind == 'cylinder':
            return ZCylinder(self.size[1], self.size[0])
        if self.kind == 'mesh':
            assert self.mesh is not None
            loader = {'.stl': mg.StlMeshGeometry, '.obj': mg.ObjMeshGeometry,
                      '.dae': mg.DaeMeshGeometry}[self.mesh.suffix.lower()]
            return loader.from_file(str(self.mesh))
        raise SceneConfigError(f'unknown shape kind {self.kind!r}')


def _rgba(value: Any, default: tuple, where: str) -> tuple[float, float, float, float]:
    if value is None:
        return default
    v = _floats(value, (3, 4), where)
    if any(c < 0 or c > 1 for c in v):
        raise SceneConfigError(f'{where}: colour components must be in 0..1, got {value!r}')
    return tuple(v + [1.0] if len(v) == 3 else v)  # type: ignore[return-value]


def parse_shape(d: Any, where: str, base_dir: Path | None = None,
                default_rgba: tuple = DEFAULT_OBJECT_RGBA) -> ShapeSpec:
    if not isinstance(d, dict):
        raise SceneConfigError(f'{where}: expected a mapping with a "shape", got {d!r}')
    rgba = _rgba(d.get('color', d.get('rgba')), default_rgba, f'{where}.color')
    if 'shape' not in d and 'type' not in d and 'model' in d:
        # an authored model of the simulation (mug, door) without a drawable shape: a placeholder
        return ShapeSpec('box', MODEL_PLACEHOLDER_SIZE, rgba=rgba)
    kind = str(d.get('shape', d.get('type', 'box'))).lower()
    if kind in ('box', 'cube'):
        if 'half_extents' in d:
            size = tuple(2 * v for v in _floats(d['half_extents'], 3, f'{where}.half_extents'))
        elif 'size' in d or 'extents' in d:
            raw = d.get('size', d.get('extents'))
            size = tuple(_floats([raw] * 3 if isinstance(raw, (int, float)) else raw, 3, f'{where}.size'))
        else:
            raise SceneConfigError(f'{where}: a box needs "size" (full extents) or "half_extents"')
        if min(size) <= 0:
            raise SceneConfigError(f'{where}.size: extents must be positive, got {size}')
        return ShapeSpec('box', size, rgba=rgba)
    if kind == 'sphere':
        if 'radius' not in d:
            raise SceneConfigError(f'{where}: a sphere needs "radius"')
        r = _floats([d['radius']], 1, f'{where}.radius')[0]
        if r <= 0:
            raise SceneConfigError(f'{where}.radius must be positive')
        return ShapeSpec('sphere', (r,), rgba=rgba)
    if kind in ('cylinder', 'capsule'):
        length = d.get('length', d.get('height'))
        if 'radius' not in d or length is None:
            raise SceneConfigError(f'{where}: a cylinder needs "radius" and "length"')
        r, h = _floats([d['radius'], length], 2, f'{where}.radius/length')
        if r <= 0 or h <= 0:
            raise SceneConfigError(f'{where}: radius and length must be positive')
        return ShapeSpec('cylinder', (r, h), rgba=rgba)
    if kind == 'mesh':
        if 'mesh' not in d and 'file' not in d:
            raise SceneConfigError(f'{where}: a mesh needs "mesh" (a .stl/.obj/.dae path)')
        p = Path(str(d.get('mesh', d.get('file'))))
        if not p.is_absolute():
            p = (base_dir or Path.cwd()) / p
        if p.suffix.lower() not in ('.stl', '.obj', '.dae'):
            raise SceneConfigError(f'{where}.mesh: {p.name} is not .stl, .obj or .dae')
        if not p.exists():
            raise SceneConfigError(f'{where}.mesh: {p} does not exist')
        s = d.get('scale', 1.0)
        scale = tuple(_floats([s] * 3 if isinstance(s, (int, float)) else s, 3, f'{where}.scale'))
        return ShapeSpec('mesh', (), mesh=p, scale=scale, rgba=rgba)  # type: ignore[arg-type]
    raise SceneConfigError(f'{where}: unknown shape {kind!r} (box, sphere, cylinder, mesh)')


# ---------------------------------------------------------------------- scene file

@dataclass
class SceneObject:
    name: str
    shape: ShapeSpec
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))


@dataclass
class RobotPlacement:
    name: str
    config: str | None
    base_pose: np.ndarray
    home: dict[str, float] = field(default_factory=dict)


@dataclass
class SceneFile:
    path: Path | None = None
    robots: dict[str, RobotPlacement] = field(default_factory=dict)
    table: SceneObject | None = None
    objects: dict[str, SceneObject] = field(default_factory=dict)


def _named_entries(value: Any, where: str) -> list[tuple[str, dict]]:
    if value is None:
        return []
    if isinstance(value, dict):
        out = []
        for k, v in value.items():
            if not isinstance(v, dict):
                raise SceneConfigError(f'{where}.{k}: expected a mapping, got {v!r}')
            out.append((str(k), v))
        return out
    if isinstance(value, list):
        out = []
        for i, v in enumerate(value):
            if not isinstance(v, dict) or 'name' not in v:
                raise SceneConfigError(f'{where}[{i}]: expected a mapping with "name"')
            out.append((str(v['name']), {k: x for k, x in v.items() if k != 'name'}))
        return out
    raise SceneConfigError(f'{where}: expected a mapping or a list, got {type(value).__name__}')


_POSE_KEYS = ('pose', 'base_pose', 'base', 'initial_pose')


def _pose_of(d: dict, where: str) -> np.ndarray:
    for k in _POSE_KEYS:
        if k in d:
            return parse_pose(d[k], f'{where}.{k}')
    return np.eye(4)


def _with_pose(d: dict, key: str, where: str) -> dict:
    """``d`` with its pose (any accepted key and form) as ``key: {xyz, rpy}``, the scene format's pose."""
    T = _pose_of(d, where)                  # checks any form, the error naming the entry
    raw = next((d[k] for k in _POSE_KEYS if k in d), None)
    out = {k: v for k, v in d.items() if k not in _POSE_KEYS}
    if isinstance(raw, dict) and set(raw) <= {'xyz', 'rpy'}:
        out[key] = raw                      # already in the scene format: its numbers as written
    else:
        out[key] = {'xyz': [float(v) for v in T[:3, 3]], 'rpy': [float(v) for v in matrix_to_rpy(T[:3, :3])]}
    return out


def _scene_format(data: dict, p: Path) -> dict:
    """The viewer's shorthand in the scene format of :mod:`anyteleop_core.scenes`.

    Shorthand: everything nested under ``scene:``; ``robots`` / ``objects`` as a
    mapping name -> entry; a robot's ``config`` for ``robot``; a pose under
    ``pose``, ``base_pose``, ``base`` or ``initial_pose``, in any form of
    :func:`parse_pose` (errors name the entry: ``robots.<name>.base.xyz``).
    """
    if isinstance(data.get('scene'), dict) and not ({'robots', 'objects', 'table'} & set(data)):
        data = data['scene']     # a file that nests everything under "scene:"
    out = dict(data)
    if data.get('robots') is not None:
        out['robots'] = []
        for name, d in _named_entries(data['robots'], f'{p}: robots'):
            d = dict(d)
            if 'robot' not in d and 'config' in d:
                d['robot'] = d.pop('config')
            out['robots'].append(_with_pose({'name': name, **d}, 'base', f'{p}: robots.{name}'))
    if data.get('objects') is not None:
        out['objects'] = [_with_pose({'name': name, **d}, 'pose', f'{p}: objects.{name}')
                          for name, d in _named_entries(data['objects'], f'{p}: objects')]
    if isinstance(data.get('table'), dict):
        out['table'] = _with_pose(data['table'], 'pose', f'{p}: table')
    return out


def _pose_matrix(pose: scenes.Pose) -> np.ndarray:
    return make_transform(rpy_to_matrix(*pose.rpy), pose.xyz)


def load_scene_file(path: str | Path) -> SceneFile:
    """A scene file as the viewer draws it, checked by the simulation's parser (:mod:`anyteleop_core.scenes`).

    The drawn shape of an object is its ``shape`` (an authored model without one
    is a placeholder box); the table is a box of its ``size`` (``color``
    optional); a robot's ``home`` must be a mapping joint -> position.
    """
    p = Path(path)
    data = _scene_format(read_yaml_mapping(p, SceneConfigError, 'scene file', empty_ok=True), p)
    spec = scenes.parse_scene(data, p, p.stem)
    scene = SceneFile(path=p)
    for r in spec.robots:
        scene.robots[r.name] = RobotPlacement(r.name, r.robot, _pose_matrix(r.base),
                                              parse_joint_map(r.home, f'{p}: robots.{r.name}.home'))
    if spec.table is not None:
        t = data['table']
        shape = {'shape': 'box', 'size': list(spec.table.size), 'color': t.get('color', t.get('rgba'))}
        scene.table = SceneObject('table', parse_shape(shape, f'{p}: table', p.parent, DEFAULT_TABLE_RGBA),
                                  _pose_matrix(spec.table.pose))
    for o, d in zip(spec.objects, data.get('objects') or []):
        scene.objects[o.name] = SceneObject(o.name, parse_shape(d, f'{p}: objects.{o.name}', p.parent),
                                            _pose_matrix(o.pose))
    return scene


def parse_joint_map(value: Any, where: str) -> dict[str, float]:
    """``{joint: position}`` with finite numbers (``{}`` for None)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise SceneConfigError(f'{where}: expected a mapping joint -> position, got {value!r}')
    out = {}
    for k, v in value.items():
        out[str(k)] = _floats([v], 1, f'{where}.{k}')[0]
    return out


# ---------------------------------------------------------------------- robot config sections

_OBSTACLE_SHAPES = ('box', 'sphere', 'cylinder', 'capsule')


def robot_obstacles(robot_sections: dict[str, Any], where: str) -> list[SceneObject]:
    """The robot config's ``motion.collision.obstacles`` (base frame) as drawable objects.

    Items: ``{name, box: [x, y, z] | sphere: r | cylinder: [r, l] | capsule: [r, l], xyz, rpy}``
    (capsules drawn as cylinders).
    """
    motion = robot_sections.get('motion') if isinstance(robot_sections.get('motion'), dict) else {}
    coll = motion.get('collision') if isinstance(motion.get('collision'), dict) else {}
    items = coll.get('obstacles')
    if items is None:
        return []
    if not isinstance(items, list):
        raise SceneConfigError(f'{where}: motion.collision.obstacles: expected a list')
    out = []
    for i, it in enumerate(items):
        w = f'{where}: motion.collision.obstacles[{i}]'
        if not isinstance(it, dict):
            raise SceneConfigError(f'{w}: expected a mapping')
        shapes = [k for k in _OBSTACLE_SHAPES if k in it]
        if len(shapes) != 1:
            raise SceneConfigError(f'{w}: needs exactly one of {list(_OBSTACLE_SHAPES)}')
        kind = shapes[0]
        v = it[kind]
        if kind == 'box':
            spec = parse_shape({'shape': 'box', 'size': v}, w, default_rgba=OBSTACLE_RGBA)
        elif kind == 'sphere':
            spec = parse_shape({'shape': 'sphere', 'radius': v[0] if isinstance(v, (list, tuple)) else v}, w,
                               default_rgba=OBSTACLE_RGBA)
        else:
            r, length = _floats(v, 2, f'{w}.{kind}')
            spec = parse_shape({'shape': 'cylinder', 'radius': r, 'length': length}, w, default_rgba=OBSTACLE_RGBA)
        pose = parse_pose({'xyz': it.get('xyz', (0, 0, 0)), 'rpy': it.get('rpy', (0, 0, 0))}, w)
        out.append(SceneObject(str(it.get('name', f'obstacle{i}')), spec, pose))
    return out


def workspace_box(robot_sections: dict[str, Any], where: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(center, size) of a robot's workspace box in its base frame, or None if it has none."""
    motion = robot_sections.get('motion') if isinstance(robot_sections.get('motion'), dict) else {}
    ws = motion.get('workspace', robot_sections.get('workspace'))
    if ws is None:
        return None
    if not isinstance(ws, dict):
        raise SceneConfigError(f'{where}: workspace: expected a mapping')
    if 'min' in ws and 'max' in ws:
        lo = np.array(_floats(ws['min'], 3, f'{where}: workspace.min'))
        hi = np.array(_floats(ws['max'], 3, f'{where}: workspace.max'))
        if np.any(hi <= lo):
            raise SceneConfigError(f'{where}: workspace.max must exceed workspace.min on every axis')
        return (lo + hi) / 2, hi - lo
    if 'center' in ws and 'size' in ws:
        c = np.array(_floats(ws['center'], 3, f'{where}: workspace.center'))
        s = np.array(_floats(ws['size'], 3, f'{where}: workspace.size'))
        if np.any(s <= 0):
            raise SceneConfigError(f'{where}: workspace.size must be positive')
        return c, s
    raise SceneConfigError(f'{where}: workspace needs min/max or center/size')

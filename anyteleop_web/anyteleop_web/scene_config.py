"""What the viewer draws besides robots: scene objects, workspaces, parameter poses (pure, no rclpy).

The viewer reads no scene dialect of its own: it takes the parsed scene
(:class:`anyteleop_core.scenes.SceneSpec`, the simulator's parser and
grammar) and the robot's parsed motion config, and turns them into drawables:

* the scene's ``table`` (a box of its ``size``, its ``rgba`` or a wood colour)
  and ``objects`` (each its primitive ``shape``; an authored model without one
  as a placeholder box), in the world frame; object poses then follow
  ``/scene/object_poses``;
* a robot's workspace (``motion.workspace`` of its config: min/max in the
  robot base frame) as (center, size).

Named poses in node parameters (``base_poses``, ``operator_anchors``):
``"<name>: x y z [roll pitch yaw]"`` (metres, radians; spaces or commas).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
from meshcat import geometry as mg

from anyteleop_core import scenes
from anyteleop_core.config import Pose
from anyteleop_core.robots import Workspace

#: one error class for the scene files and the viewer's own configuration (the message names where and which key)
SceneConfigError = scenes.SceneConfigError

DEFAULT_OBJECT_RGBA = (0.85, 0.45, 0.15, 1.0)
DEFAULT_TABLE_RGBA = (0.55, 0.42, 0.30, 1.0)
MODEL_PLACEHOLDER_SIZE = (0.08, 0.08, 0.08)


@dataclass
class ShapeSpec:
    kind: str                          # box, sphere, cylinder
    size: tuple[float, ...] = ()       # box: full extents; sphere: (r,); cylinder: (r, length)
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
        raise SceneConfigError(f'unknown shape kind {self.kind!r}')


@dataclass
class SceneObject:
    name: str
    shape: ShapeSpec
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))


def shape_spec(shape: scenes.Shape | None, rgba: tuple | None, default_rgba: tuple = DEFAULT_OBJECT_RGBA) -> ShapeSpec:
    """What to draw for a scene primitive (None: the placeholder box of an authored model)."""
    if shape is None:
        return ShapeSpec('box', MODEL_PLACEHOLDER_SIZE, rgba or default_rgba)
    return ShapeSpec(shape.kind, tuple(shape.size), rgba or default_rgba)


def scene_objects(spec: scenes.SceneSpec) -> list[SceneObject]:
    """The table (named ``table``) and the objects of a parsed scene, at their nominal world poses."""
    out = []
    if spec.table is not None:
        out.append(SceneObject('table', shape_spec(spec.table.shape, spec.table.rgba, DEFAULT_TABLE_RGBA),
                               spec.table.pose.matrix()))
    for o in spec.objects:
        out.append(SceneObject(o.name, shape_spec(o.shape, o.rgba), o.pose.matrix()))
    return out


def workspace_box(ws: Workspace) -> tuple[np.ndarray, np.ndarray]:
    """(center, size) of a robot's workspace box (its base frame)."""
    lo, hi = np.asarray(ws.min, float), np.asarray(ws.max, float)
    return (lo + hi) / 2, hi - lo


def parse_named_pose(entry: str, what: str) -> tuple[str, np.ndarray]:
    """``'robot0: x y z [roll pitch yaw]'`` (spaces or commas) -> (name, 4x4)."""
    name, rest = scenes.split_named(entry, what)
    numbers = [s for s in re.split(r'[\s,]+', rest.strip('[]() ')) if s]
    try:
        v = [float(s) for s in numbers]
    except ValueError as e:
        raise SceneConfigError(f'{what}: {entry!r}: expected "<name>: x y z [roll pitch yaw]"') from e
    if len(v) not in (3, 6) or not np.all(np.isfinite(v)):
        raise SceneConfigError(f'{what}: {entry!r}: expected "<name>: x y z [roll pitch yaw]" (3 or 6 finite numbers)')
    return name, Pose(tuple(v[:3]), tuple(v[3:]) if len(v) == 6 else (0.0, 0.0, 0.0)).matrix()   # type: ignore[arg-type]

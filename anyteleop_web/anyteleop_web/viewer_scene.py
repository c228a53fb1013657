"""The teleoperation scene in meshcat terms: robots, table, objects, hands, targets (pure, no rclpy).

:class:`ViewerScene` owns a :class:`~anyteleop_web.scene_model.SceneModel`
and knows the layout of the scene tree::

    /meshcat/robots/<robot>                 base pose (world)
    /meshcat/robots/<robot>/links/<visual>  each visual, posed by the joint state (base frame)
    /meshcat/robots/<robot>/target          the wrist target triad (base frame)
    /meshcat/robots/<robot>/workspace       the workspace box (base frame), when configured
    /meshcat/robots/<robot>/stale           red marker shown while no joint states arrive
    /meshcat/table, /meshcat/objects/<name> the scene (world)
    /meshcat/operators/<op>                 the operator frame's display anchor (world)
    /meshcat/operators/<op>/hand/...        the hand skeleton (operator frame)

Inputs are plain numbers (the node converts messages); every input is
checked (finite, known names) and a bad one is reported through the return
value, never applied half-way.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from meshcat import geometry as mg

from anyteleop_core.hand import BONES, NUM_KEYPOINTS
from anyteleop_web import hand_skeleton, meshcat_codec
from anyteleop_web.robot_geometry import RobotVisualModel
from anyteleop_web.scene_config import SceneObject, ShapeSpec
from anyteleop_web.scene_model import SceneModel

ROOT = '/meshcat'
DEFAULT_UNKNOWN_OBJECT = ShapeSpec('box', (0.05, 0.05, 0.05), rgba=(0.9, 0.2, 0.6, 1.0))
#: an unknown pose whose name has "target" in it (the tasks' goal positions): a green marker
TARGET_MARKER = ShapeSpec('sphere', (0.025,), rgba=(0.1, 0.85, 0.2, 0.6))
STALE_RGBA = (0.9, 0.1, 0.1, 0.8)
WORKSPACE_RGBA = (0.2, 0.6, 1.0, 0.12)


@dataclass
class _Robot:
    name: str
    model: RobotVisualModel
    base: np.ndarray
    stamp_ms: float | None = None
    dirty: bool = True
    stale: bool | None = None
    link_paths: dict[str, str] = field(default_factory=dict)


@dataclass
class UpdateResult:
    applied: int = 0
    unknown: list[str] = field(default_factory=list)
    non_finite: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.unknown and not self.non_finite


class ViewerScene:
    def __init__(self, scene: SceneModel | None = None) -> None:
        self.scene = scene or SceneModel(ROOT)
        self.robots: dict[str, _Robot] = {}
        self.objects: dict[str, SceneObject] = {}
        self.operators: dict[str, np.ndarray] = {}
        self._pending_stamps: dict[str, float] = {}

    # ------------------------------------------------------------------ construction
    def add_robot(self, name: str, model: RobotVisualModel, base_pose: np.ndarray | None = None,
                  workspace: tuple[np.ndarray, np.ndarray] | None = None, home: dict[str, float] | None = None,
                  simplify_m: float = 0.0) -> int:
        """Send a robot's meshes once (posed at ``home`` until joint states arrive); returns the triangle count.

        ``workspace`` (center, size) is in the robot base frame; ``simplify_m`` > 0 sends meshes
        simplified on a grid of that size (fewer triangles for slow browsers). The environment
        (table, objects) is the scene's: :meth:`add_object`.
        """
        if name in self.robots:
            raise ValueError(f'robot {name!r} added twice')
        if home:
            _, unknown, bad = model.set_joint_positions(list(home), list(home.values()))
            if unknown or bad:
                raise ValueError(f'robot {name!r}: home names unknown/non-finite joints {unknown + bad}')
        r = _Robot(name, model, np.eye(4) if base_pose is None else np.asarray(base_pose, float))
        base = f'{ROOT}/robots/{name}'
        tris = 0
        for v in model.visuals(simplify_m):
            path = f'{base}/links/{v.name}'
            r.link_paths[v.name] = path
            self.scene.set_object(path, meshcat_codec.encode_set_object(path, v.geometry,
                                                                         meshcat_codec.material(v.rgba)))
            tris += v.triangles
        self.scene.set_transform(base, r.base)
        self.scene.set_object(f'{base}/target', meshcat_codec.encode_set_object(
            f'{base}/target', mg.triad(0.12)))
        self.scene.set_property(f'{base}/target', 'visible', False)
        self.scene.set_object(f'{base}/stale', meshcat_codec.encode_set_object(
            f'{base}/stale', mg.Sphere(0.06), meshcat_codec.material(STALE_RGBA)))
        self.scene.set_transform(f'{base}/stale', _translation(0.0, 0.0, 1.2))
        if workspace is not None:
            center, size = workspace
            self.scene.set_object(f'{base}/workspace', meshcat_codec.encode_set_object(
                f'{base}/workspace', mg.Box([float(s) for s in size]),
                meshcat_codec.material(WORKSPACE_RGBA, kind='lambert')))
            self.scene.set_transform(f'{base}/workspace', _translation(*center))
        self.robots[name] = r
        self._push_robot(r)
        self.set_robot_stale(name, True)
        return tris

    def add_object(self, obj: SceneObject) -> None:
        path = f'{ROOT}/objects/{obj.name}' if obj.name != 'table' else f'{ROOT}/table'
        self.scene.set_object(path, meshcat_codec.encode_set_object(
            path, obj.shape.geometry(), meshcat_codec.material(obj.shape.rgba)))
        self.objects[obj.name] = obj
        self.scene.set_transform(path, obj.pose)

    def add_operator(self, name: str, anchor: np.ndarray | None = None) -> None:
        if name in self.operators:
            return
        T = hand_skeleton.DEFAULT_ANCHOR if anchor is None else np.asarray(anchor, float)
        self.operators[name] = T
        base = f'{ROOT}/operators/{name}'
        self.scene.set_transform(base, T)
        for k in range(NUM_KEYPOINTS):
            p = f'{base}/hand/joint_{k}'
            self.scene.set_object(p, meshcat_codec.encode_set_object(
                p, mg.Sphere(hand_skeleton.JOINT_RADIUS), meshcat_codec.material(hand_skeleton.joint_rgba(k))))
        for bone in BONES:
            p = f'{base}/hand/bone_{bone[1]}'
            self.scene.set_object(p, meshcat_codec.encode_set_object(
                p, mg.Cylinder(1.0, hand_skeleton.BONE_RADIUS), meshcat_codec.material(hand_skeleton.bone_rgba(bone))))
        self.scene.set_property(f'{base}/hand', 'visible', False)

    # ------------------------------------------------------------------ updates
    def update_joint_state(self, robot: str, names: Sequence[str], positions: Sequence[float],
                           stamp_ms: float | None = None) -> UpdateResult:
        """Apply a joint state (known, finite joints only); transforms go out at the next flush()."""
        r = self.robots[robot]
        applied, unknown, bad = r.model.set_joint_positions(list(names), list(positions))
        if applied:
            r.dirty = True
            if stamp_ms is not None:
                r.stamp_ms = stamp_ms
        return UpdateResult(applied, unknown, bad)

    def set_robot_stale(self, robot: str, stale: bool) -> bool:
        """Show/hide the robot's "no joint states" marker; returns True if it changed."""
        r = self.robots[robot]
        if r.stale == stale:
            return False
        r.stale = stale
        self.scene.set_property(f'{ROOT}/robots/{robot}/stale', 'visible', bool(stale))
        return True

    def set_base_pose(self, robot: str, T: np.ndarray) -> None:
        r = self.robots[robot]
        r.base = np.asarray(T, float)
        self.scene.set_transform(f'{ROOT}/robots/{robot}', r.base)

    def update_target(self, robot: str, T_base: np.ndarray | None) -> None:
        """Show the wrist target (base frame), or hide it with None."""
        path = f'{ROOT}/robots/{robot}/target'
        if T_base is None:
            self.scene.set_property(path, 'visible', False)
            return
        self.scene.set_transform(path, T_base)
        self.scene.set_property(path, 'visible', True)

    def update_objects(self, names: Sequence[str], poses: Sequence[np.ndarray]) -> list[str]:
        """Move objects (world poses); unseen names get a default marker. Returns the new names."""
        new = []
        items = []
        for n, T in zip(names, poses):
            if n not in self.objects:
                shape = TARGET_MARKER if 'target' in n.lower() else DEFAULT_UNKNOWN_OBJECT
                self.add_object(SceneObject(n, shape, np.asarray(T, float)))
                new.append(n)
            path = f'{ROOT}/objects/{n}' if n != 'table' else f'{ROOT}/table'
            items.append((path, np.asarray(T, float)))
        self.scene.set_transforms(items)
        return new

    def update_hand(self, operator: str, keypoints_wrist: Sequence[float] | None,
                    wrist_in_operator: np.ndarray | None = None) -> None:
        """Pose the skeleton (``None`` keypoints hide it: hand lost)."""
        if operator not in self.operators:
            self.add_operator(operator)
        base = f'{ROOT}/operators/{operator}/hand'
        if keypoints_wrist is None:
            self.scene.set_property(base, 'visible', False)
            return
        W = hand_skeleton.DEFAULT_WRIST_IN_OPERATOR if wrist_in_operator is None else wrist_in_operator
        pts = hand_skeleton.keypoints_in_world(keypoints_wrist, W, np.eye(4))   # operator frame
        tfs = hand_skeleton.skeleton_transforms(pts)
        self.scene.set_transforms((f'{base}/{k}', T) for k, T in tfs.items())
        self.scene.set_property(base, 'visible', True)

    def flush(self) -> dict[str, float]:
        """Push the link transforms of robots that moved; returns robot -> source stamp (ms) pushed."""
        stamps: dict[str, float] = {}
        for r in self.robots.values():
            if r.dirty:
                self._push_robot(r)
                if r.stamp_ms is not None:
                    stamps[r.name] = r.stamp_ms
        return stamps

    def _push_robot(self, r: _Robot) -> None:
        pl = r.model.placements()
        self.scene.set_transforms((r.link_paths[n], T) for n, T in pl.items())
        r.dirty = False


def _translation(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T

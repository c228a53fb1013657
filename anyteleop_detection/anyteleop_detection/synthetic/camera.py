"""Virtual pinhole cameras and camera rigs (pure numpy).

Image convention (docs/interfaces.md): pixel coordinates with the origin at
the top-left pixel *corner*, so pixel (i, j) covers [i, i+1) x [j, j+1) and
its centre is (i + 0.5, j + 0.5); ``u = fx x / z + cx``, ``v = fy y / z + cy``
in the camera optical frame (x right, y down, z forward). No distortion.

A camera's pose is ``T_world_camera`` (the optical frame in the world frame;
world z up, metres). Rigs are data: ``rigs.yaml`` next to this module, or a
user YAML file of the same form, read with :class:`anyteleop_core.config.Reader`
(unknown keys are an error; errors name the file and the key).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from anyteleop_core.config import REQUIRED, ConfigError, Reader, read_config, select_entry
from anyteleop_core.transforms import make_transform

RIGS_FILE = Path(__file__).with_name('rigs.yaml')


@dataclass(frozen=True)
class Intrinsics:
    width: int = 640
    height: int = 480
    fx: float = 600.0
    fy: float = 600.0
    cx: float = 320.0
    cy: float = 240.0

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0 or self.fx <= 0 or self.fy <= 0:
            raise ValueError(f'invalid intrinsics {self}')

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """(N, 3) optical-frame points -> (N, 2) pixels."""
        p = np.asarray(points_cam, dtype=float).reshape(-1, 3)
        return np.column_stack([self.fx * p[:, 0] / p[:, 2] + self.cx, self.fy * p[:, 1] / p[:, 2] + self.cy])

    def backproject(self, uv: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) and depths (N,) -> optical-frame points (N, 3)."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        z = np.asarray(z, dtype=float).reshape(-1)
        return np.column_stack([(uv[:, 0] - self.cx) / self.fx * z, (uv[:, 1] - self.cy) / self.fy * z, z])

    def gl_projection(self, near: float, far: float) -> np.ndarray:
        """4x4 matrix taking optical-frame points to OpenGL clip space (image row 0 = NDC y = +1).

        Maps u in [0, width] (pixel corners) to NDC x in [-1, 1] and v in
        [0, height] to NDC y in [+1, -1], depth z in [near, far] to [-1, 1].
        """
        W, Hh = self.width, self.height
        a = (far + near) / (far - near)
        b = -2.0 * far * near / (far - near)
        return np.array([
            [2 * self.fx / W, 0, 2 * self.cx / W - 1, 0],
            [0, -2 * self.fy / Hh, 1 - 2 * self.cy / Hh, 0],
            [0, 0, a, b],
            [0, 0, 1, 0],
        ])


def look_at(position, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_world_camera`` of an optical frame at ``position`` looking at ``target`` (image up ~ ``up``)."""
    p = np.asarray(position, dtype=float)
    z = np.asarray(target, dtype=float) - p
    if np.linalg.norm(z) < 1e-9:
        raise ValueError('camera position equals its target')
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=float))   # right = forward x up; optical y = down
    if np.linalg.norm(x) < 1e-9:
        raise ValueError('camera looks along its up vector')
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_transform(np.column_stack([x, y, z]), p)


@dataclass
class VirtualCamera:
    camera_id: str
    intrinsics: Intrinsics
    T_world_camera: np.ndarray
    depth: bool = True   # publishes aligned depth (an RGB-D camera)
    extra: dict = field(default_factory=dict)

    def world_to_camera(self, points_world: np.ndarray) -> np.ndarray:
        p = np.asarray(points_world, dtype=float).reshape(-1, 3)
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        return (p - t) @ R


class RigConfigError(ConfigError):
    """A rig file is wrong; the message names the file and the key."""


def camera_from_reader(camera_id: str, r: Reader) -> VirtualCamera:
    """One camera of a rig entry: ``intrinsics`` {width, height, f | fx, fy, cx, cy} (defaults 640x480,
    f 600, centred) and either ``position`` + ``look_at`` (+ ``up``) or ``pose`` (``{xyz, rpy}``, the
    optical frame in the world); optional ``depth`` (bool, default true)."""
    intr = r.sub('intrinsics')
    width, height = intr.integer('width', 640, minimum=1), intr.integer('height', 480, minimum=1)
    f = intr.number('f', 600.0, positive=True)
    intrinsics = Intrinsics(width, height, intr.number('fx', f, positive=True), intr.number('fy', f, positive=True),
                            intr.number('cx', width / 2), intr.number('cy', height / 2))
    intr.finish()
    if r.has('pose'):
        T = r.pose('pose').matrix()
    elif r.has('position') and r.has('look_at'):
        try:
            T = look_at(r.vec('position', 3), r.vec('look_at', 3), r.vec('up', 3, (0.0, 0.0, 1.0)))
        except ValueError as e:
            raise r.fail(None, str(e)) from e
    else:
        raise r.fail(None, 'needs "pose" or "position" and "look_at"')
    depth = r.flag('depth', True)
    r.finish()
    return VirtualCamera(camera_id, intrinsics, T, depth)


def load_rigs(path: str | Path | None = None) -> dict[str, dict[str, VirtualCamera]]:
    """All rigs of a rig file: ``{rig_name: {camera_id: VirtualCamera}}``."""
    path = Path(path) if path else RIGS_FILE
    r = read_config(path, RigConfigError, 'rig file')
    rigs_r = r.sub('rigs', REQUIRED)
    rigs = {}
    for name, rig_r in rigs_r.entries():
        cams = rig_r.sub('cameras', REQUIRED)
        if not cams.keys():
            raise rig_r.fail('cameras', 'expected a mapping of camera ids')
        rigs[name] = {cid: camera_from_reader(cid, c) for cid, c in cams.entries()}
        rig_r.finish()
    if not rigs:
        raise r.fail('rigs', 'expected a mapping of rig names')
    r.finish()
    return rigs


def rig(name_or_path: str = 'front') -> dict[str, VirtualCamera]:
    """A rig by name (from ``rigs.yaml``) or the single rig of a YAML file path (``path[:name]``)."""
    return select_entry(name_or_path, load_rigs, 'rig', 'camera rig')

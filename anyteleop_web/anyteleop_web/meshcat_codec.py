"""meshcat wire commands: geometry -> the msgpack ``set_object`` bytes meshcat's viewer decodes.

Uses meshcat's own Python geometry classes and command lowering (the format
its JavaScript viewer, served from the installed package, understands), but
not its ZMQ server (see :mod:`anyteleop_web.meshcat_loopback` for why).
"""
from __future__ import annotations

import json
from typing import Any, Sequence

import numpy as np
import umsgpack
from meshcat import geometry as mg
from meshcat.commands import SetObject
from meshcat.path import Path as MeshcatPath


def meshcat_path(path: str) -> MeshcatPath:
    return MeshcatPath(tuple(p for p in path.split('/') if p))


def rgba_to_hex(rgba: Sequence[float]) -> int:
    """[r, g, b(, a)] in 0..1 -> 0xRRGGBB."""
    r, g, b = (int(round(min(max(float(c), 0.0), 1.0) * 255)) for c in list(rgba)[:3])
    return (r << 16) | (g << 8) | b


def material(rgba: Sequence[float] = (0.8, 0.8, 0.8, 1.0), kind: str = 'phong') -> mg.Material:
    alpha = float(rgba[3]) if len(rgba) > 3 else 1.0
    cls = {'phong': mg.MeshPhongMaterial, 'lambert': mg.MeshLambertMaterial,
           'basic': mg.MeshBasicMaterial}[kind]
    return cls(color=rgba_to_hex(rgba), opacity=alpha, transparent=alpha < 1.0)


def encode_set_object(path: str, geometry: Any, mat: mg.Material | None = None) -> bytes:
    """msgpack bytes of a meshcat ``set_object`` command (as meshcat's Visualizer would send)."""
    if isinstance(geometry, mg.Object):
        cmd = SetObject(geometry, path=meshcat_path(path))
    else:
        cmd = SetObject(geometry, mat or material(), meshcat_path(path))
    return umsgpack.packb(cmd.lower())


def decode(data: bytes) -> dict:
    """Inverse of the encoders (msgpack -> dict), for tests and debugging."""
    return umsgpack.unpackb(data)


def triangle_mesh(vertices: np.ndarray, faces: np.ndarray) -> mg.TriangularMeshGeometry:
    v = np.ascontiguousarray(vertices, dtype=np.float32)
    f = np.ascontiguousarray(faces, dtype=np.uint32)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f'mesh needs (N,3) vertices and (M,3) faces, got {v.shape} and {f.shape}')
    if f.size and int(f.max()) >= len(v):
        raise ValueError('mesh face index out of range')
    return mg.TriangularMeshGeometry(v, f)


def encode_batch(cmds: list[dict], **extra: Any) -> str:
    """A text frame of several meshcat commands (deletes, properties, transforms) for our page's client."""
    msg = {'type': 'batch', 'cmds': cmds}
    msg.update(extra)
    return json.dumps(msg, separators=(',', ':'))

"""Independent full-mesh collision checking (for tests and benchmarks; no rclpy).

Shares no code path with the per-cycle collision model: link poses come from
pybullet's forward kinematics of the composed URDF (not pinocchio), geometry is
read from the URDF ``<collision>`` elements here (not through pinocchio's
URDF parser) with meshes loaded as full triangle BVHs by coal's mesh loader
(not convex hulls), and distances are computed pair by pair with
``coal.distance``. Scene obstacles are the scene's primitives (the same
numbers, built again here).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import coal
import numpy as np

from anyteleop_core.scenes import Solid


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _quat_xyzw(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _origin(el) -> np.ndarray:
    T = np.eye(4)
    o = el.find('origin') if el is not None else None
    if o is not None:
        T[:3, 3] = [float(v) for v in o.get('xyz', '0 0 0').split()]
        T[:3, :3] = _rpy(*[float(v) for v in o.get('rpy', '0 0 0').split()])
    return T


@dataclass
class _Geom:
    geometry: coal.CollisionGeometry
    T_link: np.ndarray       # geometry pose in its link frame
    center: np.ndarray = None  # bounding sphere in the geometry frame
    radius: float = np.inf

    def __post_init__(self) -> None:
        g = self.geometry
        if isinstance(g, coal.Box):
            self.center, self.radius = np.zeros(3), float(np.linalg.norm(np.asarray(g.halfSide)))
        elif isinstance(g, coal.Sphere):
            self.center, self.radius = np.zeros(3), float(g.radius)
        elif isinstance(g, (coal.Cylinder, coal.Capsule)):
            extra = g.radius if isinstance(g, coal.Capsule) else 0.0
            self.center, self.radius = np.zeros(3), float(np.hypot(g.radius, g.halfLength) + extra)
        else:
            V = np.asarray(g.vertices())
            self.center = (V.min(axis=0) + V.max(axis=0)) / 2
            self.radius = float(np.linalg.norm(V - self.center, axis=1).max())


class MeshCollisionChecker:
    """Full-mesh distances between named links (and scene obstacles) at joint configurations."""

    def __init__(self, urdf_path: str | Path, obstacles: Sequence[Solid] = (), base_link: str | None = None) -> None:
        import pybullet as pb
        self._pb = pb
        self.client = pb.connect(pb.DIRECT)
        self.body = pb.loadURDF(str(urdf_path), useFixedBase=True, physicsClientId=self.client)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        for i in range(pb.getNumJoints(self.body, physicsClientId=self.client)):
            info = pb.getJointInfo(self.body, i, physicsClientId=self.client)
            if info[2] in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
                self.joint_index[info[1].decode()] = i
            self.link_index[info[12].decode()] = i
        root = ET.parse(str(urdf_path)).getroot()
        self.root_link = self._root_link(root)
        self.link_index[self.root_link] = -1
        self.geoms: dict[str, list[_Geom]] = {}
        loader = coal.MeshLoader()
        for link in root.findall('link'):
            out = []
            for col in link.findall('collision'):
                g = col.find('geometry')
                shape = g[0]
                if shape.tag == 'mesh':
                    scale = np.array([float(v) for v in shape.get('scale', '1 1 1').split()])
                    geom = loader.load(shape.get('filename'), scale)
                elif shape.tag == 'box':
                    geom = coal.Box(*[float(v) for v in shape.get('size').split()])
                elif shape.tag == 'sphere':
                    geom = coal.Sphere(float(shape.get('radius')))
                elif shape.tag == 'cylinder':
                    geom = coal.Cylinder(float(shape.get('radius')), float(shape.get('length')))
                else:
                    raise ValueError(f'unsupported collision geometry {shape.tag!r} in link {link.get("name")}')
                out.append(_Geom(geom, _origin(col)))
            if out:
                self.geoms[link.get('name')] = out
        self._T_root_base = np.eye(4)
        if base_link and base_link != self.root_link:
            self._T_root_base = self._link_pose_at(base_link, {})
        self.obstacles: dict[str, _Geom] = {}
        for ob in obstacles:
            T = np.eye(4)
            T[:3, :3] = _rpy(*ob.pose.rpy)
            T[:3, 3] = ob.pose.xyz
            if ob.shape.kind == 'box':
                geom = coal.Box(*ob.shape.size)
            elif ob.shape.kind == 'sphere':
                geom = coal.Sphere(ob.shape.size[0])
            else:
                geom = coal.Cylinder(*ob.shape.size)
            self.obstacles[ob.name] = _Geom(geom, self._T_root_base @ T)

    @staticmethod
    def _root_link(root) -> str:
        children = {j.find('child').get('link') for j in root.findall('joint')}
        roots = [link.get('name') for link in root.findall('link') if link.get('name') not in children]
        if len(roots) != 1:
            raise ValueError(f'URDF has {len(roots)} root links: {roots}')
        return roots[0]

    def close(self) -> None:
        self._pb.disconnect(self.client)

    # ------------------------------------------------------------------ kinematics (pybullet)
    def set_configuration(self, q_by_name: dict[str, float]) -> None:
        for name, value in q_by_name.items():
            self._pb.resetJointState(self.body, self.joint_index[name], float(value), physicsClientId=self.client)

    def link_pose(self, link: str) -> np.ndarray:
        """World (URDF root) pose of a link frame at the current configuration."""
        i = self.link_index[link]
        T = np.eye(4)
        if i == -1:
            pos, orn = self._pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
            inertial = self._pb.getDynamicsInfo(self.body, -1, physicsClientId=self.client)
            # pybullet reports the base's inertial frame; the link frame is that times inertial^-1
            T_com = np.eye(4)
            T_com[:3, :3], T_com[:3, 3] = _quat_xyzw(orn), pos
            T_in = np.eye(4)
            T_in[:3, :3], T_in[:3, 3] = _quat_xyzw(inertial[4]), inertial[3]
            return T_com @ np.linalg.inv(T_in)
        st = self._pb.getLinkState(self.body, i, computeForwardKinematics=True, physicsClientId=self.client)
        T[:3, :3], T[:3, 3] = _quat_xyzw(st[5]), st[4]
        return T

    def _link_pose_at(self, link: str, q_by_name: dict[str, float]) -> np.ndarray:
        self.set_configuration(q_by_name)
        return self.link_pose(link)

    # ------------------------------------------------------------------ distances (coal, full meshes)
    def _placed(self, name: str, poses: dict[str, np.ndarray]) -> list[tuple[_Geom, np.ndarray]]:
        if name in self.obstacles:
            g = self.obstacles[name]
            return [(g, g.T_link)]
        if name not in poses:
            poses[name] = self.link_pose(name)
        return [(g, poses[name] @ g.T_link) for g in self.geoms.get(name, [])]

    def distances(self, q_by_name: dict[str, float], pairs: list[tuple[str, str]],
                  exact_below: float = np.inf) -> np.ndarray:
        """Minimum full-mesh distance of every (link, link-or-obstacle) pair at a configuration.

        With ``exact_below``, geometry pairs whose bounding spheres are at least that far apart
        are not evaluated: the value returned for such a pair is a lower bound >= exact_below.
        """
        self.set_configuration(q_by_name)
        poses: dict[str, np.ndarray] = {}
        out = np.full(len(pairs), np.inf)
        req = coal.DistanceRequest()
        for k, (a, b) in enumerate(pairs):
            for ga, Ta in self._placed(a, poses):
                ca = Ta[:3, :3] @ ga.center + Ta[:3, 3]
                for gb, Tb in self._placed(b, poses):
                    cb = Tb[:3, :3] @ gb.center + Tb[:3, 3]
                    bound = float(np.linalg.norm(ca - cb)) - ga.radius - gb.radius
                    if bound >= exact_below:
                        out[k] = min(out[k], bound)
                        continue
                    res = coal.DistanceResult()
                    out[k] = min(out[k], coal.distance(ga.geometry, coal.Transform3s(Ta[:3, :3], Ta[:3, 3]),
                                                       gb.geometry, coal.Transform3s(Tb[:3, :3], Tb[:3, 3]),
                                                       req, res))
        return out

"""Collision model for the per-cycle constraints: convex hulls, scene primitives, checked pairs.

* Link geometry comes from the URDF ``<collision>`` elements of the composed
  robot; every mesh is replaced by its convex hull (coal/qhull), which contains
  the mesh, so a hull distance is a lower bound of the mesh distance.
* Scene obstacles (the static geometry of the scene the robot is placed in:
  boxes, spheres, cylinders as :class:`anyteleop_core.scenes.Solid` in the
  robot base frame, :func:`anyteleop_core.scenes.static_solids_in_base`) are
  attached to the world. Without them only the robot's own links are checked.
* Checked pairs: every pair of geometries on different rigid bodies, minus
  (SRDF-like) pairs of links connected through at most one moving joint
  ("adjacent"), pairs of two world-fixed bodies, the arm SRDF's
  ``disable_collisions``, ``allowed_pairs`` and ``ignore_links`` of the
  config, hand-internal pairs (with ``finger_collision``, pairs between
  links of two different fingers are kept), self pairs unless
  ``self_collision``, and (``auto_allow_home``) pairs already closer than the
  margin at the home posture (the palm and the Allegro thumb base overlap).
* ``pair_bound`` holds, per pair and joint, an upper bound of how fast the
  pair's distance can change with that joint (m/rad or m/m), independent of
  the configuration: the safety filter uses it to certify a whole braking
  trajectory from one distance evaluation.
"""
from __future__ import annotations

import fnmatch
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Sequence

import coal
import numpy as np
import pinocchio as pin

from anyteleop_core.robots import RobotConfigError
from anyteleop_core.scenes import Shape, Solid

from anyteleop_motion.config import CollisionConfig
from anyteleop_motion.model import RobotModel


@dataclass(frozen=True)
class Pair:
    """One checked pair: geometry indices, link (or obstacle) names, ``scene`` when g2 is an obstacle."""
    g1: int
    g2: int
    link1: str
    link2: str
    scene: bool
    fingers: bool = False        # between two different fingers of the hand (finger_margin applies)


def shape_geometry(shape: Shape) -> coal.CollisionGeometry:
    """The coal geometry of a scene primitive (cylinders along z, like coal's)."""
    if shape.kind == 'box':
        return coal.Box(*shape.size)
    if shape.kind == 'sphere':
        return coal.Sphere(shape.size[0])
    if shape.kind == 'cylinder':
        return coal.Cylinder(shape.size[0], shape.size[1])
    raise ValueError(f'unknown obstacle shape {shape.kind!r}')


def _geometry_radius(geom: coal.CollisionGeometry) -> float:
    """Radius of a ball around the geometry's own origin that contains it."""
    if isinstance(geom, coal.Box):
        return float(np.linalg.norm(geom.halfSide))
    if isinstance(geom, coal.Sphere):
        return float(geom.radius)
    if isinstance(geom, (coal.Cylinder, coal.Capsule)):
        return float(np.hypot(geom.radius, geom.halfLength) + (geom.radius if isinstance(geom, coal.Capsule) else 0))
    if hasattr(geom, 'points'):
        pts = np.asarray(geom.points())
        return float(np.linalg.norm(pts, axis=1).max()) if len(pts) else 0.0
    if hasattr(geom, 'vertices'):
        pts = np.asarray(geom.vertices())
        return float(np.linalg.norm(pts, axis=1).max()) if len(pts) else 0.0
    geom.computeLocalAABB()
    a = geom.aabb_local
    return float(max(np.linalg.norm(a.min_), np.linalg.norm(a.max_)))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k, 3) arrays (np.cross is slow on small arrays)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def srdf_disabled_pairs(srdf_path) -> list[tuple[str, str]]:
    root = ET.parse(srdf_path).getroot()
    return [(e.get('link1'), e.get('link2')) for e in root.iter('disable_collisions')]


class CollisionModel:
    """Hull geometry of a robot plus its scene, the checked pairs, distances and their Jacobians."""

    def __init__(self, robot: RobotModel, config: CollisionConfig | None = None,
                 obstacles: Sequence[Solid] = ()) -> None:
        """``obstacles``: world-fixed primitives in the robot base frame (the scene's static geometry)."""
        self.robot = robot
        self.config = config or robot.motion.collision
        m = robot.model
        self.geom_model = pin.buildGeomFromUrdf(m, str(robot.urdf_path), pin.COLLISION)
        gm = self.geom_model
        for g in gm.geometryObjects:
            geo = g.geometry
            if isinstance(geo, coal.BVHModelBase):
                geo.buildConvexHull(True, 'Qt')
                g.geometry = geo.convex
        self.n_robot_geoms = gm.ngeoms
        self.link_of = [m.frames[g.parentFrame].name for g in gm.geometryObjects]
        # scene obstacles, fixed to the world (pinocchio's world = URDF root)
        self.obstacles = list(obstacles)
        names = [ob.name for ob in self.obstacles]
        if len(set(names)) != len(names):
            raise ValueError(f'obstacle names must be unique, got {names}')
        for ob in self.obstacles:
            T = robot.T_world_base @ ob.matrix()
            go = pin.GeometryObject(f'obstacle/{ob.name}', 0, 0, pin.SE3(T[:3, :3], T[:3, 3]),
                                    shape_geometry(ob.shape))
            gm.addGeometryObject(go)
            self.link_of.append(ob.name)
        self.joint_of = np.array([g.parentJoint for g in gm.geometryObjects])
        #: (njoints, nv): the velocity indices of the joints that move joint j's body
        self._support = np.zeros((m.njoints, m.nv))
        for j in range(1, m.njoints):
            for s in m.supports[j]:
                if s > 0:
                    jm = m.joints[s]
                    self._support[j, jm.idx_v:jm.idx_v + jm.nv] = 1.0

        self._hand_links = self._links_below(robot.ee_frame)
        self._moving = self._moving_joint_sets()
        self.auto_allowed: list[tuple[str, str]] = []
        self.pairs: list[Pair] = []
        self._select_pairs()
        for p in self.pairs:
            gm.addCollisionPair(pin.CollisionPair(p.g1, p.g2))
        self.geom_data = pin.GeometryData(gm)
        for req in self.geom_data.distanceRequests:
            req.enable_signed_distance = True
        self.data = m.createData()
        self.n_pairs = len(self.pairs)
        self.pair_bound = self._pair_bounds()
        self.is_scene = np.array([p.scene for p in self.pairs], dtype=bool)
        #: the minimum distance of each pair (margin; finger_margin between fingers; hand_obstacle_margin
        #: between a hand link and a scene obstacle)
        self.pair_margin = np.array([self._margin_of(p) for p in self.pairs], dtype=float)
        self._g1 = np.array([p.g1 for p in self.pairs], dtype=int)
        self._g2 = np.array([p.g2 for p in self.pairs], dtype=int)
        self._d_last: np.ndarray | None = None
        self._q_last: np.ndarray | None = None
        self.refreshed = np.zeros(0, dtype=int)

    # ------------------------------------------------------------------ structure
    def _links_below(self, frame_id: int) -> set[str]:
        """Names of the links at or below a frame in the kinematic tree."""
        m = self.robot.model
        below = set()
        for fid, f in enumerate(m.frames):
            k = fid
            while True:
                if k == frame_id:
                    below.add(f.name)
                    break
                parent = m.frames[k].parentFrame
                if parent == k or k == 0:
                    break
                k = parent
        return below

    def _finger_of(self, g: int) -> int | None:
        """The first joint below the hand root on geometry g's chain (its finger), None on the palm."""
        m = self.robot.model
        root_joint = m.frames[self.robot.ee_frame].parentJoint
        j, child = int(self.joint_of[g]), None
        while j > 0 and j != root_joint:
            j, child = m.parents[j], j
        return child if j == root_joint else None

    def _moving_joint_sets(self) -> list[frozenset[int]]:
        """For every geometry, the set of (1-DOF) joints between it and the world."""
        m = self.robot.model
        out = []
        for j in self.joint_of.tolist():
            s = set()
            while j > 0:
                s.add(int(j))
                j = m.parents[j]
            out.append(frozenset(s))
        return out

    def _joints_between(self, g1: int, g2: int) -> frozenset[int]:
        return self._moving[g1] ^ self._moving[g2]

    def _select_pairs(self) -> None:
        cfg = self.config
        disabled: set[frozenset[str]] = set()
        if self.robot.cfg.arm is not None and self.robot.cfg.arm.srdf is not None:
            disabled |= {frozenset(p) for p in srdf_disabled_pairs(self.robot.cfg.arm.srdf)}
        n = self.geom_model.ngeoms
        candidates = []
        for g1 in range(self.n_robot_geoms):
            l1 = self.link_of[g1]
            if cfg.ignored(l1):
                continue
            for g2 in range(g1 + 1, n):
                scene = g2 >= self.n_robot_geoms
                l2 = self.link_of[g2]
                if not scene and cfg.ignored(l2):
                    continue
                if self.joint_of[g1] == self.joint_of[g2]:
                    continue                       # same rigid body (or both fixed to the world)
                between = self._joints_between(g1, g2)
                if not between:
                    continue
                if not scene:
                    if not cfg.self_collision:
                        continue
                    if len(between) <= 1:
                        continue                   # adjacent links
                    if frozenset((l1, l2)) in disabled:
                        continue
                    if l1 in self._hand_links and l2 in self._hand_links:
                        f1, f2 = self._finger_of(g1), self._finger_of(g2)
                        if not cfg.finger_collision or f1 is None or f2 is None or f1 == f2:
                            continue           # hand-internal: only finger vs other finger, on request
                if cfg.allowed(l1, l2):
                    continue
                fingers = (not scene and l1 in self._hand_links and l2 in self._hand_links)
                candidates.append(Pair(g1, g2, l1, l2, scene, fingers))
        if cfg.auto_allow_home and candidates:
            d = self.distances_at(self.robot.home, candidates)
            keep = []
            for p, di in zip(candidates, d):
                if di < self._margin_of(p):
                    self.auto_allowed.append((p.link1, p.link2))
                else:
                    keep.append(p)
            candidates = keep
        self.pairs = candidates

    def _margin_of(self, p: Pair) -> float:
        cfg = self.config
        if p.fingers:
            return cfg.finger_margin
        if p.scene and cfg.hand_obstacle_margin is not None and p.link1 in self._hand_links:
            return cfg.hand_obstacle_margin
        return cfg.margin

    def distances_at(self, q: np.ndarray, pairs: list[Pair]) -> np.ndarray:
        """Distances of arbitrary pairs at q (one-off; used while building)."""
        m = self.robot.model
        data = m.createData()
        pin.forwardKinematics(m, data, np.asarray(q, dtype=float))
        gm = self.geom_model
        out = np.empty(len(pairs))
        for k, p in enumerate(pairs):
            M1 = data.oMi[gm.geometryObjects[p.g1].parentJoint] * gm.geometryObjects[p.g1].placement
            M2 = data.oMi[gm.geometryObjects[p.g2].parentJoint] * gm.geometryObjects[p.g2].placement
            req = coal.DistanceRequest()
            req.enable_signed_distance = True
            res = coal.DistanceResult()
            out[k] = coal.distance(gm.geometryObjects[p.g1].geometry, coal.Transform3s(M1.rotation, M1.translation),
                                   gm.geometryObjects[p.g2].geometry, coal.Transform3s(M2.rotation, M2.translation),
                                   req, res)
        return out

    def _reach(self, g: int) -> np.ndarray:
        """Per joint (nq), a bound of the distance from that joint's origin to any point of geometry g."""
        m = self.robot.model
        go = self.geom_model.geometryObjects[g]
        out = np.zeros(self.robot.nq)
        radius = _geometry_radius(go.geometry) + float(np.linalg.norm(go.placement.translation))
        j = int(go.parentJoint)
        acc = radius
        while j > 0:
            idx = j - 1                            # q index of a 1-DOF joint (nq == nv == njoints - 1)
            if self.robot.is_prismatic[idx]:
                out[idx] = 1.0
                acc += max(abs(self.robot.lower[idx]), abs(self.robot.upper[idx]))
            else:
                out[idx] = acc
            acc += float(np.linalg.norm(m.jointPlacements[j].translation))
            j = m.parents[j]
        return out

    def _pair_bounds(self) -> np.ndarray:
        """(n_pairs, nq): |d(q') - d(q)| <= sum_j bound[k, j] |q'_j - q_j| for pair k."""
        P = np.zeros((self.n_pairs, self.robot.nq))
        reach = [self._reach(g) for g in range(self.n_robot_geoms)]
        for k, p in enumerate(self.pairs):
            between = self._joints_between(p.g1, p.g2)
            mask = np.zeros(self.robot.nq, dtype=bool)
            mask[[j - 1 for j in between]] = True
            r1 = reach[p.g1] * (np.isin(np.arange(self.robot.nq) + 1, list(self._moving[p.g1])) & mask)
            r2 = reach[p.g2] * (np.isin(np.arange(self.robot.nq) + 1, list(self._moving[p.g2])) & mask) \
                if not p.scene else 0.0
            P[k] = r1 + r2
        return P

    # ------------------------------------------------------------------ evaluation
    def update(self, q: np.ndarray, data: pin.Data | None = None) -> None:
        """Forward kinematics and geometry placements at q."""
        data = data or self.data
        pin.forwardKinematics(self.robot.model, data, q)
        pin.updateGeometryPlacements(self.robot.model, data, self.geom_model, self.geom_data)

    def distances(self) -> np.ndarray:
        """Signed distances of all checked pairs at the last ``update``."""
        pin.computeDistances(self.geom_model, self.geom_data)
        res = self.geom_data.distanceResults
        return np.fromiter((r.min_distance for r in res), float, self.n_pairs)

    def pair_distances(self, idx) -> np.ndarray:
        """Signed distances of some pairs (indices) at the last ``update``."""
        gm, gd = self.geom_model, self.geom_data
        return np.array([pin.computeDistance(gm, gd, int(k)).min_distance for k in idx])

    def distance_jacobians(self, idx, data: pin.Data | None = None) -> np.ndarray:
        """Rows d(distance)/dq of pairs ``idx`` from their last distance results (nearest points, normal).

        ``data`` must hold ``pin.computeJointJacobians`` at the q of those results (its ``J``).
        """
        data = data or self.data
        idx = np.asarray(idx, dtype=int)
        if len(idx) == 0:
            return np.zeros((0, self.robot.nq))
        res = self.geom_data.distanceResults
        results = [res[int(k)] for k in idx]
        N = np.array([r.normal for r in results])
        P1 = np.array([r.getNearestPoint1() for r in results])
        P2 = np.array([r.getNearestPoint2() for r in results])
        # data.J (WORLD): spatial velocity at the world origin, so a point p moves with
        # v + w x p, and n . (v + w x p) = n . v + (p x n) . w; each side only through the
        # joints that support its body
        Jv, Jw = data.J[:3], data.J[3:]
        nJv = N @ Jv
        s1 = self._support[self.joint_of[self._g1[idx]]]
        s2 = self._support[self.joint_of[self._g2[idx]]]
        return (nJv + _cross(P2, N) @ Jw) * s2 - (nJv + _cross(P1, N) @ Jw) * s1

    # ------------------------------------------------------------------ cached lower bounds
    def reset_cache(self) -> None:
        self._d_last = None

    def distances_bounded(self, q: np.ndarray, refresh_below: float, data: pin.Data | None = None) -> np.ndarray:
        """Per pair a *lower bound* of the distance at q, exact for pairs whose bound is below ``refresh_below``.

        Distances evaluated at an earlier q_k bound the current one from below by
        ``d_k - pair_bound . |q - q_k|``; only pairs whose bound falls below
        ``refresh_below`` are re-evaluated (and their results, nearest points and
        normals, are then current for ``distance_jacobians``). Calls ``update(q)``.
        """
        self.update(q, data)
        q = np.asarray(q, dtype=float)
        if self._d_last is None:
            d = self.distances()
            self._d_last = d.copy()
            self._q_last = np.broadcast_to(q, (self.n_pairs, len(q))).copy()
            self.refreshed = np.arange(self.n_pairs)
            return d
        lb = self._d_last - np.einsum('kj,kj->k', self.pair_bound, np.abs(q - self._q_last))
        stale = np.flatnonzero(lb < refresh_below)
        if len(stale):
            d = self.pair_distances(stale)
            lb[stale] = d
            self._d_last[stale] = d
            self._q_last[stale] = q
        self.refreshed = stale
        return lb

    def pair_names(self) -> list[tuple[str, str]]:
        return [(p.link1, p.link2) for p in self.pairs]

    def summary(self) -> str:
        n_scene = int(self.is_scene.sum())
        return (f'{self.n_pairs} checked pairs ({self.n_pairs - n_scene} self, {n_scene} scene), '
                f'{len(self.obstacles)} obstacles, {len(self.auto_allowed)} pairs allowed at home')


def check_links_exist(collision: CollisionModel) -> None:
    """Config patterns that match no link are probably typos: raise naming them."""
    cfg = collision.config
    links = set(collision.link_of[:collision.n_robot_geoms]) | {f.name for f in collision.robot.model.frames}
    bad = [p for p in cfg.ignore_links if not any(fnmatch.fnmatchcase(x, p) for x in links)]
    for a, b in cfg.allowed_pairs:
        for pat in (a, b):
            if not any(fnmatch.fnmatchcase(x, pat) for x in links) and pat not in {o.name for o in collision.obstacles}:
                bad.append(pat)
    if bad:
        raise RobotConfigError(f'{collision.robot.cfg.path}: motion.collision names links that do not exist: '
                               f'{sorted(set(bad))}')

"""A robot's visual geometry for meshcat, posed from joint states (pure, no rclpy).

The robot is the composed arm + hand URDF of ``anyteleop_core.robots``.
pinocchio parses it (kinematics) and loads its visual meshes through coal (the
same triangles the rest of the stack uses); each visual becomes one meshcat
object, sent once, and a joint state only moves them: the viewer sends 16
numbers per visual per update, never a mesh.

Joint positions arrive by name (``sensor_msgs/JointState``): known names are
applied, unknown names are reported (the node counts them as rejections and
keeps the rest), non-finite values are refused per joint.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pinocchio as pin
from meshcat import geometry as mg

from anyteleop_core import robots
from anyteleop_web import meshcat_codec

#: fallback colour of a visual with none in the URDF
DEFAULT_RGBA = (0.75, 0.75, 0.78, 1.0)


class ZCylinder(mg.Cylinder):
    """A cylinder along z (URDF convention); three.js cylinders are along y."""

    def intrinsic_transform(self) -> np.ndarray:
        # Object.lower() flattens row-major; three.js reads column-major: send the transpose.
        R = np.array([[1.0, 0.0, 0.0, 0.0],
                      [0.0, 0.0, -1.0, 0.0],
                      [0.0, 1.0, 0.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0]])      # rotation about x by +90 deg: y -> z
        return R.T


@dataclass
class Visual:
    """One visual of a robot: its name (scene sub-path), meshcat geometry and colour."""
    name: str
    geometry: object
    rgba: tuple[float, float, float, float]
    triangles: int


def simplify_mesh(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: merge the vertices of each ``cell``-sized grid cube into their mean.

    Triangles that collapse (two corners in one cell) and duplicates are
    dropped; the winding of the others is kept. Every output vertex is within
    ``cell * sqrt(3)`` of the input vertices it replaces, so the shape moves by
    less than that. ``cell <= 0`` returns the mesh unchanged.
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    if cell <= 0 or len(f) == 0:
        return v, f
    keys = np.floor(v / cell).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    merged = np.zeros((counts.size, 3))
    np.add.at(merged, inverse, v)
    merged /= counts[:, None]
    nf = inverse[f]
    keep = (nf[:, 0] != nf[:, 1]) & (nf[:, 1] != nf[:, 2]) & (nf[:, 0] != nf[:, 2])
    nf = nf[keep]
    _, first = np.unique(np.sort(nf, axis=1), axis=0, return_index=True)
    nf = nf[np.sort(first)]
    used = np.unique(nf)
    remap = np.full(counts.size, -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    return merged[used], remap[nf]


def _visual_geometry(gobj, cell: float = 0.0) -> tuple[object, int]:
    """pinocchio GeometryObject -> (meshcat geometry, triangle count), meshes simplified to ``cell`` (m)."""
    import coal
    geo = gobj.geometry
    if isinstance(geo, coal.Box):
        return mg.Box([2 * float(h) for h in geo.halfSide]), 12
    if isinstance(geo, coal.Sphere):
        return mg.Sphere(float(geo.radius)), 400
    if isinstance(geo, coal.Cylinder):
        return ZCylinder(2 * float(geo.halfLength), float(geo.radius)), 200
    if hasattr(geo, 'num_tris') and hasattr(geo, 'vertices'):
        verts = np.asarray(geo.vertices(), dtype=np.float32)
        n = int(geo.num_tris)
        faces = np.empty((n, 3), dtype=np.uint32)
        for i in range(n):
            t = geo.tri_indices(i)
            faces[i] = (t[0], t[1], t[2])
        verts, faces = simplify_mesh(verts, faces, cell)
        if len(faces) == 0:                       # a tiny part below the cell size: keep it as it was
            verts, faces = np.asarray(geo.vertices(), dtype=np.float32), np.array(
                [[geo.tri_indices(i)[k] for k in range(3)] for i in range(n)], dtype=np.uint32)
        return meshcat_codec.triangle_mesh(verts, faces), len(faces)
    raise ValueError(f'visual {gobj.name!r}: unsupported geometry type {type(geo).__name__}')


class RobotVisualModel:
    """Kinematics and visuals of one composed robot.

    ``set_joint_positions`` then ``placements()`` gives each visual's pose in
    the robot base frame (the URDF root link).
    """

    #: URDF digest -> (model, visual model, visuals): robots of one config share them
    _shared: dict[str, tuple] = {}

    def __init__(self, urdf_text: str, name: str = 'robot') -> None:
        self.name = name
        key = hashlib.sha256(urdf_text.encode()).hexdigest()
        shared = self._shared.get(key)
        if shared is None:
            try:
                model = pin.buildModelFromXML(urdf_text)
                visual_model = pin.buildGeomFromUrdfString(model, urdf_text, pin.GeometryType.VISUAL)
            except (ValueError, RuntimeError) as e:
                raise ValueError(f'robot {name!r}: URDF could not be loaded by pinocchio: {e}') from e
            shared = self._shared[key] = [model, visual_model, {}]
        self._shared_entry = shared
        self.model, self.visual_model = shared[0], shared[1]
        self.data = self.model.createData()
        self.geom_data = pin.GeometryData(self.visual_model)
        self.q = pin.neutral(self.model)
        # joint name -> (q index, kind) for the 1-DOF joints a JointState can name
        self._joints: dict[str, tuple[int, str]] = {}
        for jid in range(1, self.model.njoints):
            j = self.model.joints[jid]
            jname = self.model.names[jid]
            if j.nq == 1 and j.nv == 1:
                self._joints[jname] = (j.idx_q, 'scalar')
            elif j.nq == 2 and j.nv == 1:          # continuous (unbounded) revolute: cos, sin
                self._joints[jname] = (j.idx_q, 'continuous')
        self._dirty = True
        self._placements: dict[str, np.ndarray] = {}
        names = [g.name for g in self.visual_model.geometryObjects]
        if len(set(names)) != len(names):
            raise ValueError(f'robot {name!r}: duplicate visual names')

    @classmethod
    def from_robot_config(cls, name_or_path: str, robot_name: str | None = None) -> 'RobotVisualModel':
        """Load ``config/robots/<name>.yaml`` and compose its URDF (robots.py)."""
        cfg = robots.load_robot_config(name_or_path)
        return cls(robots.compose_urdf(cfg), robot_name or cfg.name)

    # ------------------------------------------------------------------ joints
    @property
    def joint_names(self) -> list[str]:
        return list(self._joints)

    def joint_positions(self) -> dict[str, float]:
        out = {}
        for n, (i, kind) in self._joints.items():
            out[n] = float(self.q[i]) if kind == 'scalar' else float(np.arctan2(self.q[i + 1], self.q[i]))
        return out

    def set_joint_positions(self, names: Sequence[str], positions: Sequence[float]) -> tuple[int, list[str], list[str]]:
        """Apply named positions; returns (applied count, unknown names, non-finite names)."""
        if len(names) != len(positions):
            raise ValueError(f'{len(names)} joint names but {len(positions)} positions')
        unknown: list[str] = []
        bad: list[str] = []
        applied = 0
        for n, v in zip(names, positions):
            entry = self._joints.get(n)
            if entry is None:
                unknown.append(n)
                continue
            v = float(v)
            if not np.isfinite(v):
                bad.append(n)
                continue
            i, kind = entry
            if kind == 'scalar':
                if self.q[i] != v:
                    self.q[i] = v
                    self._dirty = True
            else:
                c, s = np.cos(v), np.sin(v)
                if self.q[i] != c or self.q[i + 1] != s:
                    self.q[i], self.q[i + 1] = c, s
                    self._dirty = True
            applied += 1
        return applied, unknown, bad

    # ------------------------------------------------------------------ geometry
    def visuals(self, simplify_m: float = 0.0) -> list[Visual]:
        """The meshcat geometry of every visual (built once per URDF and cell; slow-ish: call at startup).

        ``simplify_m`` > 0 merges mesh vertices on a grid of that size (see :func:`simplify_mesh`).
        """
        cache = self._shared_entry[2]
        if simplify_m in cache:
            return cache[simplify_m]
        out = []
        for g in self.visual_model.geometryObjects:
            geom, ntri = _visual_geometry(g, simplify_m)
            rgba = tuple(float(c) for c in g.meshColor) if g.meshColor is not None else DEFAULT_RGBA
            if len(rgba) != 4:
                rgba = DEFAULT_RGBA
            out.append(Visual(g.name, geom, rgba, ntri))  # type: ignore[arg-type]
        cache[simplify_m] = out
        return out

    def placements(self) -> dict[str, np.ndarray]:
        """Pose of each visual in the robot base frame (4x4), for the current joint positions."""
        if self._dirty or not self._placements:
            pin.forwardKinematics(self.model, self.data, self.q)
            pin.updateGeometryPlacements(self.model, self.data, self.visual_model, self.geom_data)
            self._placements = {g.name: self.geom_data.oMg[i].homogeneous.copy()
                                for i, g in enumerate(self.visual_model.geometryObjects)}
            self._dirty = False
        return self._placements

    def frame_pose(self, frame: str) -> np.ndarray:
        """Pose of a named link/frame in the base frame for the current joint positions."""
        if not self.model.existFrame(frame):
            raise ValueError(f'robot {self.name!r} has no frame {frame!r}')
        pin.forwardKinematics(self.model, self.data, self.q)
        fid = self.model.getFrameId(frame)
        pin.updateFramePlacement(self.model, self.data, fid)
        return self.data.oMf[fid].homogeneous.copy()

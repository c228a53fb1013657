"""Robot hand kinematics for retargeting: pinocchio model, joint limits, mimic joints.

:class:`HandModel` loads a hand URDF with pinocchio and reads what pinocchio's
parser does not expose the way retargeting needs it: the ``<mimic>`` couplings
(pinocchio is asked for an ordinary model in which a mimic joint is a joint
of its own). :class:`JointMap` maps the optimisation variables ``x`` (the
independent joints) to the full configuration ``q = A x + b`` (mimic joints
follow their source, fixed joints keep their value) and gives the bounds on
``x`` under which every joint, mimic joints included, stays inside its URDF
limits. :class:`LinkKinematics` returns link positions and their analytic
Jacobians with respect to ``x``.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

#: joints prepended by ``add_dummy_free_joint`` (the names dex-retargeting uses)
DUMMY_JOINT_NAMES = ('dummy_x_translation_joint', 'dummy_y_translation_joint', 'dummy_z_translation_joint',
                     'dummy_x_rotation_joint', 'dummy_y_rotation_joint', 'dummy_z_rotation_joint')


class KinematicsError(ValueError):
    """A URDF or a link/joint name is wrong; the message names both the name and the URDF."""


@dataclass(frozen=True)
class Mimic:
    joint: str
    source: str
    multiplier: float
    offset: float


def _add_dummy_free_joint(root: ET.Element) -> None:
    """Prepend x, y, z prismatic and x, y, z revolute joints above the URDF's root link."""
    children = {j.find('child').get('link') for j in root.findall('joint') if j.find('child') is not None}
    roots = [lk.get('name') for lk in root.findall('link') if lk.get('name') not in children]
    if len(roots) != 1:
        raise KinematicsError(f'URDF has {len(roots)} root links {roots}; expected one')
    names = ['dummy_root'] + [f'dummy_link_{i}' for i in range(5)] + [roots[0]]
    for n in names[:-1]:
        link = ET.SubElement(root, 'link', name=n)
        inertial = ET.SubElement(link, 'inertial')
        ET.SubElement(inertial, 'mass', value='0.01')
        ET.SubElement(inertial, 'inertia', ixx='1e-6', iyy='1e-6', izz='1e-6', ixy='0', ixz='0', iyz='0')
    axes = ['1 0 0', '0 1 0', '0 0 1'] * 2
    for i, jn in enumerate(DUMMY_JOINT_NAMES):
        j = ET.SubElement(root, 'joint', name=jn, type='prismatic' if i < 3 else 'revolute')
        ET.SubElement(j, 'parent', link=names[i])
        ET.SubElement(j, 'child', link=names[i + 1])
        ET.SubElement(j, 'axis', xyz=axes[i])
        lim = 1.0 if i < 3 else np.pi
        ET.SubElement(j, 'limit', lower=str(-lim), upper=str(lim), effort='10', velocity='10')


class HandModel:
    """A hand URDF as a pinocchio model plus its mimic couplings and joint limits."""

    def __init__(self, urdf_path: str | Path, add_dummy_free_joint: bool = False) -> None:
        self.urdf_path = Path(urdf_path)
        try:
            root = ET.parse(self.urdf_path).getroot()
        except (ET.ParseError, OSError) as e:
            raise KinematicsError(f'cannot read URDF {self.urdf_path}: {e}') from e
        if add_dummy_free_joint:
            _add_dummy_free_joint(root)
        self.mimics: list[Mimic] = []
        for j in root.findall('joint'):
            m = j.find('mimic')
            if m is not None:
                self.mimics.append(Mimic(j.get('name'), m.get('joint'), float(m.get('multiplier', 1.0)),
                                         float(m.get('offset', 0.0))))
        xml = ET.tostring(root, encoding='unicode')
        try:
            self.model = pin.buildModelFromXML(xml)
        except (RuntimeError, ValueError) as e:
            raise KinematicsError(f'pinocchio cannot build {self.urdf_path}: {e}') from e
        if self.model.nq != self.model.nv:
            raise KinematicsError(f'{self.urdf_path}: continuous/spherical/free joints are not supported '
                                  f'(nq={self.model.nq}, nv={self.model.nv})')
        self.data = self.model.createData()
        self.joint_names: list[str] = [self.model.names[i] for i in range(1, self.model.njoints)
                                       if self.model.nqs[i] > 0]
        self.lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper = np.array(self.model.upperPositionLimit, dtype=float)
        for m in self.mimics:
            for name in (m.joint, m.source):
                if name not in self.joint_names:
                    raise KinematicsError(f'{self.urdf_path}: mimic joint {m.joint!r} refers to {name!r}, '
                                          f'which is not a movable joint of the URDF')
        self.link_names: list[str] = [f.name for f in self.model.frames
                                      if f.type in (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT)]
        self.root_link = self.model.frames[1].name if len(self.model.frames) > 1 else ''

    def add_link(self, name: str, parent: str, xyz=(0.0, 0.0, 0.0)) -> None:
        """A virtual link (a point fixed in ``parent``), e.g. a wrist point the URDF lacks."""
        if self.model.existFrame(name):
            raise KinematicsError(f'link {name!r} already exists in URDF {self.urdf_path}')
        pf = self.frame_id(parent)
        frame = self.model.frames[pf]
        placement = frame.placement * pin.SE3(np.eye(3), np.asarray(xyz, dtype=float))
        self.model.addFrame(pin.Frame(name, frame.parentJoint, pf, placement, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        self.link_names.append(name)

    @property
    def dof(self) -> int:
        return self.model.nq

    def frame_id(self, link: str) -> int:
        if not self.model.existFrame(link):
            raise KinematicsError(f'link {link!r} is not in URDF {self.urdf_path} '
                                  f'(links: {", ".join(sorted(set(self.link_names)))})')
        return self.model.getFrameId(link)

    def joint_index(self, joint: str) -> int:
        if joint not in self.joint_names:
            raise KinematicsError(f'joint {joint!r} is not a movable joint of URDF {self.urdf_path} '
                                  f'(joints: {", ".join(self.joint_names)})')
        return self.joint_names.index(joint)

    def link_positions(self, q: np.ndarray, links: list[str]) -> np.ndarray:
        """Positions (k, 3) of ``links`` in the root frame at configuration ``q``."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.array([self.data.oMf[self.frame_id(n)].translation for n in links])

    def link_pose(self, q: np.ndarray, link: str) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.array(self.data.oMf[self.frame_id(link)].homogeneous)


class JointMap:
    """Optimisation variables x (independent joints) <-> full configuration q = A x + b.

    ``target_joints`` (default: all joints that are not mimic joints) are the
    variables; other non-mimic joints are held at ``fixed`` values (default:
    0 clipped into their limits). With ``has_joint_limits=False`` the bounds
    are +-1e4 (as in the peer), except that a mimic joint's URDF limits still
    hold.
    """

    def __init__(self, hand: HandModel, target_joints: list[str] | None = None,
                 fixed: dict[str, float] | None = None, use_mimic: bool = True,
                 has_joint_limits: bool = True) -> None:
        self.hand = hand
        names = hand.joint_names
        mimics = {m.joint: m for m in hand.mimics} if use_mimic else {}
        if target_joints is None:
            target_joints = [n for n in names if n not in mimics]
        for n in target_joints:
            hand.joint_index(n)
            if n in mimics:
                raise KinematicsError(f'{hand.urdf_path}: joint {n!r} is a mimic joint (of '
                                      f'{mimics[n].source!r}) and cannot be a target joint')
        self.target_joints = list(target_joints)
        nq, nx = len(names), len(self.target_joints)
        lower = hand.lower.copy()
        upper = hand.upper.copy()
        if not has_joint_limits:
            lower[:] = -1e4
            upper[:] = 1e4
        self.q_lower, self.q_upper = lower, upper
        fixed = dict(fixed or {})
        A = np.zeros((nq, nx))
        b = np.zeros(nq)
        var_of = {n: i for i, n in enumerate(self.target_joints)}
        for n in fixed:
            hand.joint_index(n)

        def resolve(name: str, depth: int = 0) -> tuple[np.ndarray, float]:
            """Row of A and entry of b for joint ``name`` (follows mimic chains)."""
            if depth > len(names):
                raise KinematicsError(f'{hand.urdf_path}: mimic joints form a cycle at {name!r}')
            row = np.zeros(nx)
            if name in var_of:
                row[var_of[name]] = 1.0
                return row, 0.0
            if name in mimics:
                m = mimics[name]
                src_row, src_b = resolve(m.source, depth + 1)
                return m.multiplier * src_row, m.multiplier * src_b + m.offset
            i = names.index(name)
            value = float(np.clip(fixed.get(name, 0.0), lower[i], upper[i]))
            return row, value

        for i, n in enumerate(names):
            A[i], b[i] = resolve(n)
        self.A, self.b = A, b
        # bounds on x: each variable's own limits intersected with the ranges its mimics allow
        x_lo = np.array([lower[names.index(n)] for n in self.target_joints])
        x_hi = np.array([upper[names.index(n)] for n in self.target_joints])
        for i, n in enumerate(names):
            nz = np.nonzero(A[i])[0]
            if n in var_of or len(nz) != 1:
                continue
            v, m = nz[0], A[i, nz[0]]
            lo_i, hi_i = (lower[i] - b[i]) / m, (upper[i] - b[i]) / m
            if m < 0:
                lo_i, hi_i = hi_i, lo_i
            x_lo[v] = max(x_lo[v], lo_i)
            x_hi[v] = min(x_hi[v], hi_i)
        bad = [self.target_joints[v] for v in range(nx) if x_lo[v] > x_hi[v] + 1e-9]
        if bad:
            raise KinematicsError(f'{hand.urdf_path}: the mimic joint limits leave no feasible range for {bad}')
        self.x_lower, self.x_upper = x_lo, np.maximum(x_hi, x_lo)

    @property
    def nx(self) -> int:
        return len(self.target_joints)

    def q_of(self, x: np.ndarray) -> np.ndarray:
        """Full configuration (URDF/pinocchio joint order), clipped into the joint limits."""
        return np.clip(self.A @ x + self.b, self.q_lower, self.q_upper)

    def x_of(self, q: np.ndarray) -> np.ndarray:
        """Variables of a full configuration (the target joints' values)."""
        idx = [self.hand.joint_names.index(n) for n in self.target_joints]
        return np.clip(np.asarray(q, dtype=float)[idx], self.x_lower, self.x_upper)

    def x_middle(self) -> np.ndarray:
        lo = np.maximum(self.x_lower, -np.pi)
        hi = np.minimum(self.x_upper, np.pi)
        return 0.5 * (lo + hi)


#: lam (k, 3) @ _NEG_SKEW -> the rows of -[lam]x (k, 9): -[lam]x v = v x lam
_NEG_SKEW = np.zeros((3, 9))
for _i, _j, _k, _sign in ((0, 1, 2, 1.0), (0, 2, 1, -1.0), (1, 0, 2, -1.0), (1, 2, 0, 1.0), (2, 0, 1, 1.0),
                          (2, 1, 0, -1.0)):
    _NEG_SKEW[_k, 3 * _i + _j] = _sign


class LinkKinematics:
    """Positions and Jacobians (w.r.t. x) of a fixed list of links, in the root frame."""

    def __init__(self, hand: HandModel, joint_map: JointMap, links: list[str]) -> None:
        self.hand = hand
        self.map = joint_map
        self.links = list(links)
        self.frame_ids = [hand.frame_id(n) for n in self.links]
        self._model, self._data = hand.model, hand.data
        self._A = joint_map.A
        nq, nx = joint_map.A.shape
        #: q = x (no mimic or fixed joints): the chain rule through A is skipped
        self._identity = nq == nx and bool(np.array_equal(joint_map.A, np.eye(nq)))
        self._upper = np.triu(np.ones((nq, nq)))
        self._strict_upper = np.triu(np.ones((nq, nq)), 1)
        # columns of the joints that move each link (the support of its parent joint): a link's Jacobian is
        # the world Jacobian of those joints, shifted to the link's origin
        m = hand.model
        mask = np.zeros((len(self.frame_ids), m.nv))
        for i, f in enumerate(self.frame_ids):
            for j in m.supports[m.frames[f].parentJoint]:
                if j > 0:
                    mask[i, m.joints[j].idx_v:m.joints[j].idx_v + m.joints[j].nv] = 1.0
        self._mask = mask[:, None, :]
        self._cached_x: np.ndarray | None = None
        self._cached = None

    def evaluate(self, x: np.ndarray):
        """``(q, P (k, 3), Jx (k, 3, nx), second_order)`` at variables ``x``.

        ``second_order(lam)`` with ``lam`` (k, 3) returns the ``nx x nx`` matrix
        ``sum_k lam_k . d2 p_k / dx2`` (the kinematic curvature a Newton step
        needs): for joints j <= k supporting a link, d/dq_j of the Jacobian
        column k is ``w_j x Jv_k`` (w the joint axis in the root frame).

        The last result is kept: a call at the same ``x`` returns it without
        computing again (a solve of the next frame starts where the last one
        ended). The returned arrays are not to be modified.
        """
        if self._cached_x is not None and np.array_equal(x, self._cached_x):
            return self._cached
        q = self.map.q_of(x)
        m, d = self._model, self._data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        P = np.array([d.oMf[f].translation for f in self.frame_ids])
        # the LOCAL_WORLD_ALIGNED frame Jacobians from the world Jacobian of all joints (one array, not one
        # pinocchio call per link): angular part w_j, linear part v_j + w_j x p (p the link's origin)
        Jworld = d.J
        Jw_all = Jworld[3:]
        Jw = self._mask * Jw_all
        Jv = self._mask * (Jworld[:3] + (P @ _NEG_SKEW).reshape(-1, 3, 3) @ Jw_all)
        A = self._A
        upper, strict = self._upper, self._strict_upper
        identity = self._identity
        nq = Jv.shape[2]
        Jw_t = Jw.reshape(-1, nq).T

        def second_order(lam: np.ndarray) -> np.ndarray:
            # Jv_l x lam = -[lam]x Jv_l: one batched product with the skew matrices of lam
            K = (lam @ _NEG_SKEW).reshape(-1, 3, 3)
            M = Jw_t @ (K @ Jv).reshape(-1, nq)                            # M[j, l] = w_j . (Jv_l x lam)
            T = M * upper + (M * strict).T
            return T if identity else A.T @ T @ A

        self._cached_x = np.array(x, dtype=float)
        self._cached = (q, P, (Jv if identity else Jv @ A), second_order)
        return self._cached

    def positions(self, x: np.ndarray) -> np.ndarray:
        q = self.map.q_of(x)
        pin.framesForwardKinematics(self._model, self._data, q)
        return np.array([self._data.oMf[f].translation for f in self.frame_ids])

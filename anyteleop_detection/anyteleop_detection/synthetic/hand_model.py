"""Parametric human hand: 21 joint angles -> 16 bone frames and 21 MediaPipe-order keypoints.

Pure numpy. Outputs are expressed in the **wrist frame** of
``anyteleop_core.hand`` (docs/interfaces.md): origin at the wrist keypoint,
+z towards the middle MCP, +x the palm normal on the palm side, +y towards the
thumb on a right hand. The hand is built in an internal *anatomical* frame
(origin at the wrist joint centre, same axes up to a few degrees); the wrist,
index MCP and middle MCP keypoints are fixed to the palm, so the wrist frame
is a constant transform of it (``T_anatomical_wrist``) and
``hand.wrist_frame(keypoints)`` of the model's keypoints is the identity
whatever the joint angles (tested).

Keypoint definitions follow MediaPipe's landmarks, not anatomy, where the two
differ: MediaPipe puts its wrist landmark about 12 mm from the wrist joint
centre (distal, towards the little finger) and its thumb CMC landmark about
11 mm palmar-distal of the CMC joint. Both offsets were fitted on renders of
this very skin (reprojection of MediaPipe 0.10.21's landmarks over 100 views);
the wrist landmark is palm-fixed, the CMC one moves with the metacarpal. The
other 19 keypoints are the joint centres and the fingertips (their fitted
offsets were all below 3 mm).

A right hand is computed; a left hand is its mirror image (y -> -y of every
point, ``M T M`` of every frame with ``M = diag(1, -1, 1)``), exactly the
mirroring convention of ``anyteleop_core.hand.mirror_keypoints``.

Joint angles (radians, 21): per finger (index, middle, ring, pinky) MCP
flexion, MCP spread, PIP flexion, DIP flexion; thumb CMC flexion, CMC
abduction, CMC rotation, MCP flexion, IP flexion. Flexion is positive towards
the palm; a finger's spread is positive towards the thumb side. Proportions
follow ``../shared/notes/synthetic-hand.md`` (adult hand, wrist to middle MCP
8.6 cm at scale 1), the thumb base layout follows MediaPipe's own median
landmarks on the shared real video.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from anyteleop_core import hand as H
from anyteleop_core.transforms import make_transform

FINGERS = ('index', 'middle', 'ring', 'pinky')
DIGITS = ('thumb',) + FINGERS
#: the keypoint indices of each digit's chain, base first (MediaPipe order)
DIGIT_KEYPOINTS = {
    'thumb': (1, 2, 3, 4), 'index': (5, 6, 7, 8), 'middle': (9, 10, 11, 12),
    'ring': (13, 14, 15, 16), 'pinky': (17, 18, 19, 20),
}

JOINT_NAMES: tuple[str, ...] = tuple(
    f'{f}_{j}' for f in FINGERS for j in ('mcp_flex', 'mcp_spread', 'pip', 'dip')
) + ('thumb_cmc_flex', 'thumb_cmc_abd', 'thumb_cmc_rot', 'thumb_mcp', 'thumb_ip')
NUM_JOINTS = len(JOINT_NAMES)  # 21
JOINT_INDEX = {n: i for i, n in enumerate(JOINT_NAMES)}

#: joint limits (rad), used to clamp presets/motions (anatomical ranges, generous)
JOINT_LIMITS = {}
for _f in FINGERS:
    JOINT_LIMITS[f'{_f}_mcp_flex'] = (np.radians(-30), np.radians(95))
    JOINT_LIMITS[f'{_f}_mcp_spread'] = (np.radians(-30), np.radians(30))
    JOINT_LIMITS[f'{_f}_pip'] = (np.radians(-5), np.radians(110))
    JOINT_LIMITS[f'{_f}_dip'] = (np.radians(-10), np.radians(90))
JOINT_LIMITS.update({
    'thumb_cmc_flex': (np.radians(-30), np.radians(70)),
    'thumb_cmc_abd': (np.radians(-30), np.radians(60)),
    'thumb_cmc_rot': (np.radians(-40), np.radians(60)),
    'thumb_mcp': (np.radians(-20), np.radians(80)),
    'thumb_ip': (np.radians(-20), np.radians(90)),
})
LOWER = np.array([JOINT_LIMITS[n][0] for n in JOINT_NAMES])
UPPER = np.array([JOINT_LIMITS[n][1] for n in JOINT_NAMES])

#: bones (rigid parts) the skin is attached to; index = bone id
BONE_NAMES: tuple[str, ...] = ('palm',) + tuple(
    f'{d}_{s}' for d in DIGITS for s in ('proximal', 'middle', 'distal'))
NUM_BONES = len(BONE_NAMES)  # 16: palm (with forearm) + 5 digits x 3 segments
BONE_INDEX = {n: i for i, n in enumerate(BONE_NAMES)}

_MIRROR = np.diag([1.0, -1.0, 1.0, 1.0])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _frame_from_zx(z: np.ndarray, x_hint: np.ndarray) -> np.ndarray:
    """Rotation whose z axis is ``z`` and whose x axis is ``x_hint`` made orthogonal."""
    z = z / np.linalg.norm(z)
    x = x_hint - z * (x_hint @ z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True)
class HandProportions:
    """Adult right-hand geometry at scale 1, metres, in the wrist frame."""

    #: MCP joint centres (x palm normal, y across towards the thumb, z along)
    knuckles: dict = field(default_factory=lambda: {
        'index': (0.0, 0.0215, 0.0832),
        'middle': (0.0, 0.0, 0.0860),
        'ring': (0.0045, -0.0185, 0.0812),
        'pinky': (0.0105, -0.0340, 0.0728),
    })
    #: proximal / middle / distal segment lengths (the distal one to the tip keypoint)
    segments: dict = field(default_factory=lambda: {
        'index': (0.0390, 0.0230, 0.0205),
        'middle': (0.0440, 0.0270, 0.0215),
        'ring': (0.0410, 0.0260, 0.0210),
        'pinky': (0.0330, 0.0195, 0.0195),
        'thumb': (0.0360, 0.0310, 0.0265),   # CMC->MCP, MCP->IP, IP->tip
    })
    #: finger radii at the MCP and at the tip
    radii: dict = field(default_factory=lambda: {
        'index': (0.0098, 0.0070), 'middle': (0.0100, 0.0071), 'ring': (0.0094, 0.0067),
        'pinky': (0.0083, 0.0060), 'thumb': (0.0125, 0.0086),
    })
    #: rest fan angle of each finger (rad, + towards the thumb) at zero spread
    fan: dict = field(default_factory=lambda: {
        'index': np.radians(4.0), 'middle': 0.0, 'ring': np.radians(-4.0), 'pinky': np.radians(-9.0),
    })
    #: thumb CMC keypoint and the rest direction of its metacarpal
    thumb_cmc: tuple = (0.0085, 0.0245, 0.0215)
    thumb_dir: tuple = (0.16, 0.60, 0.78)
    #: the thumb's own flexion direction at rest (towards the pulp: palm side and across the palm)
    thumb_flex_dir: tuple = (0.75, -0.55, 0.0)
    #: where MediaPipe's wrist and thumb-CMC landmarks sit (anatomical frame; the CMC landmark relative to
    #: the CMC joint at zero thumb angles, carried by the metacarpal)
    wrist_landmark: tuple = (0.0, -0.0078, 0.0091)
    thumb_cmc_landmark_offset: tuple = (0.0076, 0.0021, 0.0078)


@dataclass
class HandState:
    """Output of the forward kinematics for one pose."""

    keypoints: np.ndarray        # (21, 3) wrist frame, metres
    bones: np.ndarray            # (16, 4, 4) bone frames in the wrist frame
    handedness: str


class HandModel:
    """The kinematic hand: ``fk(angles)`` -> keypoints and bone frames (wrist frame)."""

    def __init__(self, handedness: str = 'right', scale: float = 1.0,
                 proportions: HandProportions | None = None) -> None:
        self.handedness = H.check_handedness(handedness)
        if not (0.5 <= scale <= 1.6):
            raise ValueError(f'hand scale {scale} outside [0.5, 1.6]')
        self.scale = float(scale)
        self.proportions = proportions or HandProportions()
        self._rest_bones: np.ndarray | None = None
        kp_a, _ = self._fk_anatomical(np.zeros(NUM_JOINTS))
        _, self.T_anatomical_wrist = H.to_wrist_frame(kp_a, 'right')
        self._T_wrist_anatomical = np.linalg.inv(self.T_anatomical_wrist)

    # ------------------------------------------------------------------ kinematics
    def fk(self, angles=None) -> HandState:
        """Forward kinematics (right-hand computation, mirrored for a left hand)."""
        q = np.zeros(NUM_JOINTS) if angles is None else np.asarray(angles, dtype=float)
        if q.shape != (NUM_JOINTS,):
            raise ValueError(f'expected {NUM_JOINTS} joint angles, got shape {q.shape}')
        if not np.all(np.isfinite(q)):
            raise ValueError('joint angles must be finite')
        kp_a, bones_a = self._fk_anatomical(q)
        R, o = self.T_anatomical_wrist[:3, :3], self.T_anatomical_wrist[:3, 3]
        kp = (kp_a - o) @ R
        bones = self._T_wrist_anatomical @ bones_a
        if self.handedness == 'left':
            kp = kp * np.array([1.0, -1.0, 1.0])
            bones = _MIRROR @ bones @ _MIRROR
        return HandState(kp, bones, self.handedness)

    def keypoints(self, angles=None) -> np.ndarray:
        return self.fk(angles).keypoints

    def rest_bones(self) -> np.ndarray:
        """Bone frames at the mesh's rest pose (``REST_POSE``), for skinning."""
        if self._rest_bones is None:
            self._rest_bones = self.fk(rest_angles()).bones
        return self._rest_bones

    def skinning_matrices(self, angles) -> np.ndarray:
        """(16, 4, 4) transforms taking rest-pose skin points to this pose (wrist frame)."""
        bones = self.fk(angles).bones
        return bones @ np.linalg.inv(self.rest_bones())

    def _fk_anatomical(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Right-hand keypoints (21, 3) and bone frames (16, 4, 4) in the anatomical frame."""
        p = self.proportions
        s = self.scale
        kp = np.zeros((H.NUM_KEYPOINTS, 3))
        bones = np.tile(np.eye(4), (NUM_BONES, 1, 1))
        # four fingers: MCP (spread then flexion), PIP, DIP; flexion about the local y axis
        for fi, f in enumerate(FINGERS):
            qm, qs, qp, qd = q[4 * fi:4 * fi + 4]
            base = np.asarray(p.knuckles[f]) * s
            R = _rx(-(p.fan[f] + qs)) @ _ry(qm)
            lengths = np.asarray(p.segments[f]) * s
            idx = DIGIT_KEYPOINTS[f]
            kp[idx[0]] = base
            pos = base
            for k, (L, flex) in enumerate(zip(lengths, (0.0, qp, qd))):
                R = R @ _ry(flex)
                bones[BONE_INDEX[f'{f}_{("proximal", "middle", "distal")[k]}']] = make_transform(R, pos)
                pos = pos + R[:, 2] * L
                kp[idx[k + 1]] = pos
        # thumb: CMC (rotation about its axis, abduction, flexion), MCP, IP
        qf, qa, qr, qm, qi = q[16:21]
        base = np.asarray(p.thumb_cmc) * s
        R0 = _frame_from_zx(np.asarray(p.thumb_dir, float), np.asarray(p.thumb_flex_dir, float))
        R = R0 @ _rz(qr) @ _rx(-qa) @ _ry(qf)
        R_meta = R
        lengths = np.asarray(p.segments['thumb']) * s
        idx = DIGIT_KEYPOINTS['thumb']
        pos = base
        for k, (L, flex) in enumerate(zip(lengths, (0.0, qm, qi))):
            R = R @ _ry(flex)
            bones[BONE_INDEX[f'thumb_{("proximal", "middle", "distal")[k]}']] = make_transform(R, pos)
            pos = pos + R[:, 2] * L
            kp[idx[k + 1]] = pos
        kp[H.WRIST] = np.asarray(p.wrist_landmark) * s
        # the CMC landmark moves with the metacarpal (its offset is given at zero thumb angles)
        kp[idx[0]] = base + R_meta @ (R0.T @ np.asarray(p.thumb_cmc_landmark_offset)) * s
        return kp, bones


# ---------------------------------------------------------------------- poses

def angles_from_dict(values: dict, base=None) -> np.ndarray:
    """Joint-angle vector from ``{joint_name: degrees}``; unknown names raise KeyError."""
    q = np.zeros(NUM_JOINTS) if base is None else np.array(base, dtype=float)
    for name, deg in values.items():
        if name not in JOINT_INDEX:
            raise KeyError(f'unknown joint {name!r}; known: {", ".join(JOINT_NAMES)}')
        q[JOINT_INDEX[name]] = np.radians(float(deg))
    return q


def _fingers(mcp, pip, dip, spread=(0, 0, 0, 0)) -> dict:
    d = {}
    for i, f in enumerate(FINGERS):
        for name, v in (('mcp_flex', mcp), ('pip', pip), ('dip', dip)):
            d[f'{f}_{name}'] = v[i] if isinstance(v, (tuple, list)) else v
        d[f'{f}_mcp_spread'] = spread[i]
    return d


def _thumb(flex, abd, rot, mcp, ip) -> dict:
    return {'thumb_cmc_flex': flex, 'thumb_cmc_abd': abd, 'thumb_cmc_rot': rot,
            'thumb_mcp': mcp, 'thumb_ip': ip}


#: named hand shapes, joint angles in degrees (anything absent is 0); the thumbs of the grasps,
#: the pinch and the pointing hand were placed by least squares on the thumb tip's target
PRESETS_DEG: dict[str, dict] = {
    'rest': {**_fingers(0, 0, 0, (3, 0, -3, -6)), **_thumb(0, 8, 0, 0, 0)},
    'open': {**_fingers(3, 4, 2, (0, 0, 0, 0)), **_thumb(0, 0, 0, 5, 5)},
    'spread': {**_fingers(0, 0, 0, (14, 2, -12, -24)), **_thumb(-10, 22, -5, 0, 0)},
    'relaxed': {**_fingers((18, 22, 26, 30), (25, 28, 30, 32), (12, 14, 15, 16), (4, 0, -3, -6)),
                **_thumb(8, 20, 10, 12, 12)},
    'power_grasp': {**_fingers((60, 62, 64, 66), (75, 78, 78, 76), (38, 40, 40, 38), (2, 0, -3, -6)),
                    **_thumb(26, -21, -1, 8, 9)},
    'fist': {**_fingers((82, 85, 87, 88), (100, 102, 102, 100), (60, 62, 62, 60), (0, 0, -2, -4)),
             **_thumb(22, -12, -11, 37, 42)},
    'point': {**_fingers((2, 80, 85, 88), (4, 100, 100, 98), (2, 55, 58, 58), (2, 0, -2, -4)),
              **_thumb(25, -14, -12, 33, 38)},
    'pinch': {**_fingers((60, 20, 22, 26), (48, 28, 30, 32), (22, 16, 16, 16), (2, 0, -3, -6)),
              **_thumb(35, 3, -5, 15, 16)},
    'pregrasp': {**_fingers((20, 22, 24, 26), (25, 26, 27, 28), (12, 12, 12, 12), (6, 2, -4, -10)),
                 **_thumb(5, 40, 10, 5, 5)},
    # the fingers of 'open', the thumb of 'power_grasp' turned in across the palm: the pre-shape before a
    # lateral power grasp (the Allegro's retargeted thumb rotation joint_12 at 1.40 rad, the robot's thumb_in)
    'thumb_in': {**_fingers(3, 4, 2, (0, 0, 0, 0)), **_thumb(26, -21, -1, 8, 9)},
}


def preset(name: str) -> np.ndarray:
    """Joint angles (rad, 21) of a named hand shape (see ``PRESETS_DEG``)."""
    if name not in PRESETS_DEG:
        raise KeyError(f'unknown hand preset {name!r}; known: {", ".join(sorted(PRESETS_DEG))}')
    return np.clip(angles_from_dict(PRESETS_DEG[name]), LOWER, UPPER)


def rest_angles() -> np.ndarray:
    """The pose the skin mesh is modelled in (straight fingers, slightly spread)."""
    return preset('rest')

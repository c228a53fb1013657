"""The operator's hand as a skeleton of spheres and bones, posed by transforms only (pure, no rclpy).

21 MediaPipe keypoints (``anyteleop_core.hand``) become 21 spheres and 20
unit cylinders; a new hand pose moves and stretches them (one 4x4 each), so
a browser never receives new geometry while the hand moves.

Placement: the keypoints are in the wrist frame, the wrist pose is in the
operator frame (the reference camera's optical frame: x right, y down, z
forward), and the operator frame is put into the world by a display anchor
(a viewer parameter; the default puts the camera at world (-0.3, -0.6, 0.4)
looking along world +x, so a hand 0.5 m in front of the camera shows beside
the first robot, at (0.2, -0.6, 0.4)). The anchor is for display only.
"""
from __future__ import annotations

import numpy as np

from anyteleop_core.hand import BONES, NUM_KEYPOINTS, as_keypoints

#: colour per finger (thumb, index, middle, ring, little), palm bones grey
FINGER_RGBA = ((0.95, 0.35, 0.25, 1.0), (0.95, 0.75, 0.20, 1.0), (0.30, 0.80, 0.35, 1.0),
               (0.25, 0.55, 0.95, 1.0), (0.70, 0.40, 0.90, 1.0))
PALM_RGBA = (0.85, 0.85, 0.85, 1.0)
JOINT_RADIUS = 0.008
BONE_RADIUS = 0.004
MIN_BONE_LENGTH = 1e-4
_PARENTS = [parent for parent, _ in BONES]
_CHILDREN = [child for _, child in BONES]

#: optical frame (x right, y down, z forward) -> world, camera looking along world +x
DEFAULT_ANCHOR = np.array([[0.0, 0.0, 1.0, -0.3],
                           [-1.0, 0.0, 0.0, -0.6],
                           [0.0, -1.0, 0.0, 0.4],
                           [0.0, 0.0, 0.0, 1.0]])
#: where the wrist is drawn (operator frame) when the message carries no wrist pose
DEFAULT_WRIST_IN_OPERATOR = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0.5], [0, 0, 0, 1.0]])


def finger_of(keypoint: int) -> int:
    """0..4 for thumb..little, -1 for the wrist."""
    return -1 if keypoint == 0 else (keypoint - 1) // 4


def bone_rgba(bone: tuple[int, int]) -> tuple[float, float, float, float]:
    parent, child = bone
    if parent == 0 and child != 1:
        return PALM_RGBA
    return FINGER_RGBA[finger_of(child)]


def joint_rgba(k: int) -> tuple[float, float, float, float]:
    return PALM_RGBA if k == 0 else FINGER_RGBA[finger_of(k)]


def bone_transforms(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, 4, 4): per row of the (n, 3) points ``a``, ``b``, the 4x4 taking a unit cylinder along y centred at
    the origin onto the segment a-b (all segments at once: one hand's 20 bones cost one numpy pass, not 20)."""
    a = np.asarray(a, float).reshape(-1, 3)
    b = np.asarray(b, float).reshape(-1, 3)
    d = b - a
    length = np.sqrt(np.einsum('ij,ij->i', d, d))
    short = length < MIN_BONE_LENGTH
    y = d / np.where(short, 1.0, length)[:, None]
    helper = np.zeros_like(y)
    near_x = np.abs(y[:, 0]) >= 0.9
    helper[~near_x, 0] = 1.0
    helper[near_x, 2] = 1.0
    x = np.cross(y, helper)
    x /= np.where(short, 1.0, np.sqrt(np.einsum('ij,ij->i', x, x)))[:, None]
    z = np.cross(x, y)
    T = np.zeros((len(a), 4, 4))
    T[:, :3, 0] = x
    T[:, :3, 1] = y * length[:, None]
    T[:, :3, 2] = z
    T[short, :3, :3] = np.diag([1.0, MIN_BONE_LENGTH, 1.0])
    T[:, :3, 3] = (a + b) / 2
    T[:, 3, 3] = 1.0
    return T


def bone_transform(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """4x4 taking a unit cylinder along y centred at the origin onto the segment a-b."""
    return bone_transforms(a, b)[0]


def keypoints_in_world(keypoints_wrist, wrist_in_operator: np.ndarray, operator_in_world: np.ndarray) -> np.ndarray:
    """(21, 3) world points from wrist-frame keypoints and the two frame poses."""
    kp = as_keypoints(keypoints_wrist)
    T = np.asarray(operator_in_world, float) @ np.asarray(wrist_in_operator, float)
    return kp @ T[:3, :3].T + T[:3, 3]


def skeleton_transforms(points_world: np.ndarray) -> dict[str, np.ndarray]:
    """``{'joint_<k>': 4x4, 'bone_<k>': 4x4}`` for the spheres and the bones (child index k)."""
    P = np.asarray(points_world, float).reshape(NUM_KEYPOINTS, 3)
    if not np.all(np.isfinite(P)):
        raise ValueError('hand keypoints are not finite')
    joints = np.broadcast_to(np.eye(4), (NUM_KEYPOINTS, 4, 4)).copy()
    joints[:, :3, 3] = P
    out: dict[str, np.ndarray] = {f'joint_{k}': joints[k] for k in range(NUM_KEYPOINTS)}
    bones = bone_transforms(P[_PARENTS], P[_CHILDREN])
    out.update((f'bone_{child}', T) for child, T in zip(_CHILDREN, bones))
    return out

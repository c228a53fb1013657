"""The human hand conventions every module shares (pure numpy, no rclpy).

21 keypoints in MediaPipe order; the wrist frame of docs/interfaces.md:

* origin at the wrist keypoint (0);
* +z from the wrist towards the middle-finger MCP (9);
* +x the normal of the plane (wrist, index MCP, middle MCP), on the palm side
  (the side the fingers curl towards);
* +y = z x x: from the little finger towards the index finger (and thumb) on a
  RIGHT hand; from the index towards the little finger on a LEFT hand.

So a left hand's wrist-frame keypoints are the mirror image (y -> -y) of the
equivalent right hand's, and a left-hand operator drives a right robot hand by
negating y. This is the frame dex-retargeting uses for right hands
(``../shared/data/README.md``).
"""
from __future__ import annotations

import numpy as np

KEYPOINT_NAMES = (
    'wrist',
    'thumb_cmc', 'thumb_mcp', 'thumb_ip', 'thumb_tip',
    'index_mcp', 'index_pip', 'index_dip', 'index_tip',
    'middle_mcp', 'middle_pip', 'middle_dip', 'middle_tip',
    'ring_mcp', 'ring_pip', 'ring_dip', 'ring_tip',
    'pinky_mcp', 'pinky_pip', 'pinky_dip', 'pinky_tip',
)
NUM_KEYPOINTS = 21
WRIST, THUMB_TIP, INDEX_MCP, INDEX_TIP, MIDDLE_MCP, MIDDLE_TIP, RING_TIP, PINKY_MCP, PINKY_TIP = \
    0, 4, 5, 8, 9, 12, 16, 17, 20
FINGERTIPS = (4, 8, 12, 16, 20)
#: parent of each keypoint in the hand tree (-1 for the wrist)
PARENTS = (-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19)
#: the 20 bones (parent, child) in keypoint order
BONES = tuple((PARENTS[i], i) for i in range(1, NUM_KEYPOINTS))
HANDEDNESS = ('right', 'left')


def as_keypoints(flat) -> np.ndarray:
    """A flat 63-vector (message field) -> (21, 3) array (a view when possible)."""
    a = np.asarray(flat, dtype=float)
    return a.reshape(NUM_KEYPOINTS, 3)


def check_handedness(handedness: str) -> str:
    h = handedness.lower()
    if h not in HANDEDNESS:
        raise ValueError(f'handedness must be one of {HANDEDNESS}, got {handedness!r}')
    return h


def wrist_frame(keypoints: np.ndarray, handedness: str = 'right') -> np.ndarray:
    """Rotation (3x3, columns = wrist x, y, z axes) of the wrist frame in the keypoints' frame.

    The palm plane is the plane of wrist, index MCP and middle MCP (the index
    MCP has x = 0); built from those three points. Raises
    ValueError for a degenerate hand (coincident points).
    """
    kp = np.asarray(keypoints, dtype=float).reshape(NUM_KEYPOINTS, 3)
    z = kp[MIDDLE_MCP] - kp[WRIST]
    across = kp[INDEX_MCP] - kp[MIDDLE_MCP]
    if check_handedness(handedness) == 'left':
        across = -across
    nz = np.linalg.norm(z)
    if nz < 1e-9:
        raise ValueError('degenerate hand: wrist and middle MCP coincide')
    z = z / nz
    x = np.cross(across, z)
    nx = np.linalg.norm(x)
    if nx < 1e-9:
        raise ValueError('degenerate hand: palm points are collinear')
    x = x / nx
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def to_wrist_frame(keypoints: np.ndarray, handedness: str = 'right') -> tuple[np.ndarray, np.ndarray]:
    """Express keypoints (any frame) in their wrist frame.

    Returns ``(keypoints_wrist (21, 3), T_frame_wrist (4x4))`` where
    ``T_frame_wrist`` is the wrist frame's pose in the input frame.
    """
    kp = np.asarray(keypoints, dtype=float).reshape(NUM_KEYPOINTS, 3)
    R = wrist_frame(kp, handedness)
    origin = kp[WRIST]
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = origin
    return (kp - origin) @ R, T


def bone_lengths(keypoints: np.ndarray) -> np.ndarray:
    kp = np.asarray(keypoints, dtype=float).reshape(NUM_KEYPOINTS, 3)
    parents = np.array([p for p, _ in BONES])
    children = np.array([c for _, c in BONES])
    return np.linalg.norm(kp[children] - kp[parents], axis=1)


def palm_length(keypoints: np.ndarray) -> float:
    kp = np.asarray(keypoints, dtype=float).reshape(NUM_KEYPOINTS, 3)
    return float(np.linalg.norm(kp[MIDDLE_MCP] - kp[WRIST]))


def shape_descriptor(keypoints: np.ndarray) -> np.ndarray:
    """The hand-shape descriptor of docs/interfaces.md: the 20 bone lengths
    (BONES order) divided by the palm length |wrist - middle MCP|.

    Constant for one operator whatever the pose; a frame whose descriptor is
    far from the operator's reference is likely a bad detection.
    """
    pl = palm_length(keypoints)
    if pl < 1e-9:
        raise ValueError('degenerate hand: zero palm length')
    return bone_lengths(keypoints) / pl


def mirror_keypoints(keypoints_wrist: np.ndarray) -> np.ndarray:
    """Wrist-frame keypoints of the mirror hand (left <-> right): y -> -y."""
    kp = np.array(keypoints_wrist, dtype=float).reshape(NUM_KEYPOINTS, 3)
    kp[:, 1] *= -1
    return kp

"""Exact-ground-truth hand geometry for the detection tests (no rclpy, no MediaPipe).

A procedural adult right hand (wrist frame of docs/interfaces.md; the
knuckle positions and segment lengths of ../shared/notes/synthetic-hand.md),
random wrist poses in front of a camera, projection, and a depth image
rendered by z-buffering points sampled on capsules around the bones.
Imported by the tests with ``importlib`` (pytest runs in importlib mode).
"""
from __future__ import annotations

import numpy as np

from anyteleop_core.hand import BONES, NUM_KEYPOINTS
from anyteleop_core.transforms import make_transform, so3_exp
from anyteleop_detection.camera_model import CameraIntrinsics

# (y across towards the thumb, z along) of the MCPs in metres; middle MCP on the z axis
_MCP = {5: (0.020, 0.083), 9: (0.0, 0.086), 13: (-0.019, 0.0815), 17: (-0.036, 0.073)}
_SEGMENTS = {5: (0.039, 0.023, 0.0205), 9: (0.044, 0.027, 0.0215), 13: (0.041, 0.026, 0.021),
             17: (0.033, 0.0195, 0.0195)}
_THUMB = (0.042, 0.032, 0.0275)
#: capsule radius around each keypoint (skin surface), metres
RADII = np.array([0.013, 0.012, 0.011, 0.010, 0.009] + [0.012, 0.009, 0.008, 0.007] * 4)
#: the capsule hand's skin-to-joint depth over its palm length (``make_hand``: 86 mm), the value
#: ``RgbdWristPose.surface_depth_per_palm`` takes for this hand
SURFACE_DEPTH_PER_PALM = RADII / _MCP[9][1]


def make_hand(flex: float = 0.3, spread: float = 0.1, thumb: float = 0.3) -> np.ndarray:
    """21 wrist-frame keypoints of a right hand; flex 0 = flat, 1 = about 90 deg per joint."""
    kp = np.zeros((NUM_KEYPOINTS, 3))
    for base, (y, z) in _MCP.items():
        kp[base] = (0.0, y, z)
        direction = np.array([0.0, np.sin(spread * np.sign(y) * 0.3), 1.0])
        direction /= np.linalg.norm(direction)
        p = kp[base].copy()
        angle = 0.0
        for j, length in enumerate(_SEGMENTS[base]):
            angle += flex * np.pi / 2 * (0.8 if j == 0 else 1.0)
            d = np.array([np.sin(angle), direction[1] * np.cos(angle), direction[2] * np.cos(angle)])
            p = p + length * d / np.linalg.norm(d)
            kp[base + 1 + j] = p
    kp[1] = (0.010, 0.022, 0.025)
    p = kp[1].copy()
    d = np.array([0.25 + 0.4 * thumb, 0.75, 0.55])
    for j, length in enumerate(_THUMB):
        d = d + np.array([0.25 * thumb, -0.1, 0.15])
        p = p + length * d / np.linalg.norm(d)
        kp[2 + j] = p
    return kp


def random_pose(rng: np.random.Generator, distance: float, max_tilt_deg: float = 50.0,
                lateral: float = 0.3) -> np.ndarray:
    """A wrist pose in the camera optical frame: palm roughly towards the camera, at ``distance``."""
    # base orientation: fingers up in the image (-y), palm normal (+x wrist) away from the camera (+z)
    R0 = np.column_stack([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = so3_exp(axis * np.radians(rng.uniform(0, max_tilt_deg))) @ R0
    R = so3_exp(np.array([0, 0, 1.0]) * rng.uniform(-np.pi / 3, np.pi / 3)) @ R
    centre = np.array([rng.uniform(-lateral, lateral) * distance, rng.uniform(-lateral, lateral) * distance * 0.6,
                       distance])
    # place the hand's centre (not the wrist) at the chosen point
    return make_transform(R, centre - R @ np.array([0.0, 0.0, 0.07]))


def camera_points(T: np.ndarray, kp_wrist: np.ndarray) -> np.ndarray:
    return kp_wrist @ T[:3, :3].T + T[:3, 3]


def intrinsics_640() -> CameraIntrinsics:
    return CameraIntrinsics(640, 480, 600.0, 600.0, 319.5, 239.5, (), 'plumb_bob', 'test')


def render_depth(intr: CameraIntrinsics, points_cam: np.ndarray, radii: np.ndarray = RADII,
                 background_m: float = 1.5, samples: int = 24) -> np.ndarray:
    """float32 metres: the hand as capsules around its bones in front of a flat background."""
    depth = np.full((intr.height, intr.width), background_m, dtype=np.float64)
    rng = np.random.default_rng(0)
    sphere = rng.normal(size=(400, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    pts = []
    for a, b in BONES:
        for s in np.linspace(0.0, 1.0, samples):
            c = (1 - s) * points_cam[a] + s * points_cam[b]
            r = (1 - s) * radii[a] + s * radii[b]
            pts.append(c + r * sphere)
    P = np.concatenate(pts)
    P = P[P[:, 2] > 0.05]
    uv = intr.project(P)
    col = np.floor(uv[:, 0]).astype(int)
    row = np.floor(uv[:, 1]).astype(int)
    ok = (col >= 0) & (col < intr.width) & (row >= 0) & (row < intr.height)
    np.minimum.at(depth, (row[ok], col[ok]), P[ok, 2])
    # close the small holes between sampled points (a 3x3 min filter on the hand only)
    import cv2
    closed = cv2.erode(depth.astype(np.float32), np.ones((3, 3), np.uint8))
    return np.where(closed < background_m - 1e-6, np.minimum(depth, closed + 0.0), depth).astype(np.float32)

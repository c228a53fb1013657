"""One camera's hand detection as the fusion sees it (pure numpy, no rclpy).

:class:`Observation` is the fusion's view of an ``anyteleop_msgs/HandDetection``:
the wrist pose in the camera's optical frame as a rotation matrix and a
position, the wrist-frame keypoints as a (21, 3) array, the shape descriptor.
:func:`observation_from_msg` converts a message by attribute access only, so
this module imports no ROS package (the node passes the message in).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anyteleop_core.hand import NUM_KEYPOINTS, as_keypoints, shape_descriptor
from anyteleop_core.transforms import quat_to_matrix
from anyteleop_core.interfaces import (CALIBRATION_DONE, CALIBRATION_IN_PROGRESS, CALIBRATION_LOADED,  # noqa: F401
                                       CALIBRATION_NOT_NEEDED, POSE_SOURCE_NONE, POSE_SOURCE_RGB, POSE_SOURCE_RGBD,
                                       STATE_LOST, STATE_REACQUIRED, STATE_TRACKING)

STATES = (STATE_LOST, STATE_TRACKING, STATE_REACQUIRED)
POSE_SOURCES = (POSE_SOURCE_NONE, POSE_SOURCE_RGB, POSE_SOURCE_RGBD)

NUM_DESCRIPTOR = NUM_KEYPOINTS - 1


@dataclass
class Observation:
    """One detection of one camera.

    ``R``, ``p``: the wrist frame's pose in the camera optical frame (valid when
    ``pose_source != POSE_SOURCE_NONE`` and the hand is not lost).
    """
    camera: str
    stamp_ns: int
    state: int = STATE_LOST
    handedness: str = 'right'
    keypoints_wrist: np.ndarray | None = None   # (21, 3), metres, wrist frame
    R: np.ndarray | None = None                 # (3, 3)
    p: np.ndarray | None = None                 # (3,), metres
    pose_source: int = POSE_SOURCE_NONE
    descriptor: np.ndarray | None = None        # (20,)
    keypoints_camera: np.ndarray | None = None  # (21, 3) optical frame, metres, from depth (RGB-D only)
    detection_score: float = 1.0
    confidence: float = 1.0                     # the detector's own confidence (passed through for one camera)
    camera_id: str = ''                         # as the message said (checked against ``camera``)
    quat_xyzw: np.ndarray | None = None         # the message's orientation, as received

    @property
    def has_hand(self) -> bool:
        return self.state != STATE_LOST

    @property
    def has_pose(self) -> bool:
        return self.has_hand and self.pose_source != POSE_SOURCE_NONE and self.R is not None


def observation_from_msg(msg, camera: str, stamp_ns: int) -> Observation:
    """``anyteleop_msgs/HandDetection`` -> :class:`Observation` (no validation: see ``validation``).

    The shape descriptor is recomputed from ``keypoints_wrist`` when the
    message carries none. A non-unit quaternion is kept as received in
    ``quat_xyzw`` so the input gate can reject it.
    """
    o = msg.wrist_pose.orientation
    q = np.array([o.x, o.y, o.z, o.w], dtype=float)
    pos = msg.wrist_pose.position
    obs = Observation(
        camera=camera, stamp_ns=int(stamp_ns), state=int(msg.state), handedness=str(msg.handedness).lower(),
        pose_source=int(msg.wrist_pose_source), detection_score=float(msg.detection_score),
        confidence=float(msg.confidence), camera_id=str(msg.camera_id), quat_xyzw=q)
    if obs.state == STATE_LOST:
        return obs
    obs.keypoints_wrist = as_keypoints(msg.keypoints_wrist).copy()
    obs.p = np.array([pos.x, pos.y, pos.z], dtype=float)
    n = float(np.linalg.norm(q))
    if obs.pose_source != POSE_SOURCE_NONE and np.isfinite(n) and n > 1e-9:
        obs.R = quat_to_matrix(q)
    desc = np.asarray(msg.shape_descriptor, dtype=float)
    if desc.size == 0 and np.all(np.isfinite(obs.keypoints_wrist)):
        try:
            desc = shape_descriptor(obs.keypoints_wrist)
        except ValueError:
            desc = np.full(NUM_DESCRIPTOR, np.nan)
    obs.descriptor = desc
    if msg.has_keypoints_camera:
        obs.keypoints_camera = as_keypoints(msg.keypoints_camera).copy()
    return obs

"""HandResult (``detector``) -> ``anyteleop_msgs/HandDetection`` (message types only, no rclpy)."""
from __future__ import annotations

import numpy as np
from anyteleop_msgs.msg import HandDetection

from anyteleop_core.transforms import matrix_to_quat
from anyteleop_detection.detector import HandResult


def fill_pose(pose, T: np.ndarray) -> None:
    x, y, z, w = matrix_to_quat(T[:3, :3])
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = \
        float(x), float(y), float(z), float(w)
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in T[:3, 3])


def to_msg(result: HandResult, header, camera_id: str) -> HandDetection:
    """The message of one hand in one frame. A LOST result carries zeros and identity (docs/interfaces.md)."""
    msg = HandDetection()
    msg.header = header
    msg.camera_id = camera_id
    msg.handedness = result.handedness
    msg.state = int(result.state)
    msg.wrist_pose.orientation.w = 1.0
    if result.state == HandDetection.STATE_LOST:
        return msg
    msg.handedness_score = float(result.handedness_score)
    msg.keypoints_wrist = np.asarray(result.keypoints_wrist, dtype=np.float64).reshape(63)
    msg.keypoints_image = np.asarray(result.keypoints_image, dtype=np.float32).reshape(42)
    if result.keypoints_camera is not None:
        msg.has_keypoints_camera = True
        msg.keypoints_camera = np.asarray(result.keypoints_camera, dtype=np.float64).reshape(63)
    if result.wrist_pose is not None:
        fill_pose(msg.wrist_pose, result.wrist_pose)
    msg.wrist_pose_source = int(result.pose_source)
    msg.shape_descriptor = [float(v) for v in result.shape_descriptor]
    msg.detection_score = float(result.detection_score)
    msg.confidence = float(result.confidence)
    return msg

"""Synthetic operator: a rendered, articulated human hand with exact ground truth (no rclpy).

Public API (documented in docs/synthetic.md):

* :class:`SyntheticOperator` — motion + hand + camera rig; ``frames()``, ``frame(t)``,
  ``ground_truth(t)``, ``keypoint_stream()``;
* :class:`HandModel`, :func:`preset`, ``JOINT_NAMES`` — the kinematic hand (21 angles -> 21 keypoints);
* :func:`load_motion`, :class:`Motion` — scripted motions (``motions.yaml``);
* :func:`load_rig`, :class:`VirtualCamera`, :class:`Intrinsics`, :func:`look_at` — cameras (``rigs.yaml``);
* :class:`Renderer`, :class:`Background` — the moderngl/EGL rasteriser (imported lazily).
"""
from anyteleop_detection.synthetic.backgrounds import Background
from anyteleop_detection.synthetic.camera import Intrinsics, VirtualCamera, look_at
from anyteleop_detection.synthetic.camera import rig as load_rig
from anyteleop_detection.synthetic.hand_model import JOINT_NAMES, PRESETS_DEG, HandModel, preset
from anyteleop_detection.synthetic.motion import Motion, hand_orientation, mirror_pose
from anyteleop_detection.synthetic.motion import motion as load_motion
from anyteleop_detection.synthetic.scene import CameraView, HandTruth, SyntheticFrame, SyntheticOperator


def __getattr__(name):
    if name in ('Renderer', 'HandInstance', 'Markers', 'RenderResult'):
        from anyteleop_detection.synthetic import renderer
        return getattr(renderer, name)
    raise AttributeError(name)


__all__ = ['Background', 'Intrinsics', 'VirtualCamera', 'look_at', 'load_rig', 'JOINT_NAMES', 'PRESETS_DEG',
           'HandModel', 'preset', 'Motion', 'hand_orientation', 'mirror_pose', 'load_motion', 'CameraView',
           'HandTruth', 'SyntheticFrame', 'SyntheticOperator', 'Renderer', 'HandInstance', 'Markers',
           'RenderResult']

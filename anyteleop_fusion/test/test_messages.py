"""The pure modules' constants and conversions agree with the built messages."""
import numpy as np

from anyteleop_fusion import observation as ob
from anyteleop_fusion.synthetic_streams import SyntheticRig, standard_cameras, to_detection_msg
from anyteleop_msgs.msg import HandDetection, OperatorHand


def test_constants_match_the_messages():
    for name in ('STATE_LOST', 'STATE_TRACKING', 'STATE_REACQUIRED', 'POSE_SOURCE_NONE', 'POSE_SOURCE_RGB',
                 'POSE_SOURCE_RGBD'):
        assert getattr(ob, name) == getattr(HandDetection, name), name
    for name in ('STATE_LOST', 'STATE_TRACKING', 'STATE_REACQUIRED', 'CALIBRATION_NOT_NEEDED',
                 'CALIBRATION_IN_PROGRESS', 'CALIBRATION_DONE', 'CALIBRATION_LOADED'):
        assert getattr(ob, name) == getattr(OperatorHand, name), name


def test_message_round_trip(human_keypoints):
    rig = SyntheticRig(standard_cameras(2), human_keypoints, seed=0, lost=[('cam1', 0, 1)])
    fr = rig.frame(0)
    o = fr.observations['cam0']
    back = ob.observation_from_msg(to_detection_msg(o, o.stamp_ns), 'cam0', o.stamp_ns)
    assert back.state == o.state and back.camera_id == 'cam0' and back.handedness == 'right'
    assert np.allclose(back.R, o.R, atol=1e-12) and np.array_equal(back.p, o.p)
    assert np.array_equal(back.keypoints_wrist, o.keypoints_wrist)
    assert np.array_equal(back.descriptor, o.descriptor)
    lost = ob.observation_from_msg(to_detection_msg(fr.observations['cam1'], 0), 'cam1', 0)
    assert lost.state == ob.STATE_LOST and not lost.has_pose


def test_missing_descriptor_is_computed_and_no_pose_source_means_no_rotation(human_keypoints):
    rig = SyntheticRig(standard_cameras(1), human_keypoints, seed=0)
    o = rig.frame(3).observations['cam0']
    m = to_detection_msg(o, o.stamp_ns)
    m.shape_descriptor = []
    m.wrist_pose_source = HandDetection.POSE_SOURCE_NONE
    back = ob.observation_from_msg(m, 'cam0', o.stamp_ns)
    assert np.allclose(back.descriptor, o.descriptor)
    assert back.R is None and back.has_hand and not back.has_pose

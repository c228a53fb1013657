"""The operator hand -> targets pipeline of retargeting_node and anyteleop replay, tested directly."""
import math

import numpy as np
import pytest

from anyteleop_core.bag import ensure_type, make_typestore
from anyteleop_core.interfaces import STATE_LOST, STATE_REACQUIRED, STATE_TRACKING
from anyteleop_core.robots import load_robot_config
from anyteleop_motion.config import load_motion_config
from anyteleop_retargeting.pipeline import (BAD_HANDEDNESS, BAD_WRIST_POSE, LOST, HandInput, HandPipeline,
                                            HandTargets, Rejection, wrist_matrix)
from anyteleop_ros.testing import shared_data

IDENTITY = (0.0, 0.0, 0.0, 1.0)


@pytest.fixture(scope='module')
def human():
    return np.load(shared_data('human_joint_right.npz'))['keypoints']


@pytest.fixture
def pipe():
    return HandPipeline.for_robot('ur5_allegro')


def frame(kp, t, state=STATE_TRACKING, handedness='right', position=(0.0, 0.0, 0.5), quaternion=IDENTITY):
    return HandInput(t, state, handedness, np.asarray(kp, dtype=float).reshape(-1), position, quaternion)


def test_accepted_frames_give_joint_targets_and_a_wrist_target(pipe, human):
    lo, hi = pipe.retargeter.joint_map.q_lower, pipe.retargeter.joint_map.q_upper
    first = pipe.process(frame(human[0], 10.0))
    assert isinstance(first, HandTargets) and first.reanchor and pipe.tracking
    assert np.allclose(first.wrist, pipe.mapper.home)              # relative mode starts at the home pose
    out = pipe.process(frame(human[1], 10.033, position=(0.05, 0.0, 0.5)))
    assert isinstance(out, HandTargets) and not out.reanchor and out.stamp == 10.033
    assert out.q.shape == (len(pipe.joint_names),) and np.all(out.q >= lo - 1e-9) and np.all(out.q <= hi + 1e-9)
    # camera x -> base y, relative to the anchor
    assert np.allclose(out.wrist[:3, 3] - first.wrist[:3, 3], [0.0, 0.05, 0.0])
    assert out.output.error_m >= 0 and out.output.iterations >= 1


def test_the_workspace_box_is_the_robot_configs_motion_workspace(human):
    pipe = HandPipeline.for_robot('ur5_allegro')
    ws = load_motion_config(load_robot_config('ur5_allegro')).workspace
    assert np.allclose(pipe.mapper.lo, ws.min) and np.allclose(pipe.mapper.hi, ws.max)
    pipe.process(frame(human[0], 10.0))
    far = pipe.process(frame(human[1], 10.03, position=(3.0, -3.0, -3.0)))     # far right, up and near
    assert np.allclose(far.wrist[:3, 3], [ws.max[0], ws.max[1], ws.max[2]])
    assert HandPipeline.for_robot(hand='allegro_right').mapper.lo is None     # no robot config: no box


@pytest.mark.parametrize('change, reason', [
    (dict(kp=np.full((21, 3), np.nan)), 'non_finite'),
    (dict(kp=np.zeros((21, 3))), 'degenerate'),
    (dict(scale=10.0), 'implausible_size'),
    (dict(kp=np.zeros(20)), 'wrong_shape'),
    (dict(quaternion=(0.0, 0.0, 0.0, math.nan)), BAD_WRIST_POSE),
    (dict(quaternion=(0.0, 0.0, 0.0, 0.0)), BAD_WRIST_POSE),
    (dict(quaternion=(0.0, 0.0, 0.0, 2.0)), BAD_WRIST_POSE),            # not a unit quaternion
    (dict(position=(0.0, math.inf, 0.5)), BAD_WRIST_POSE),
    (dict(handedness='both'), BAD_HANDEDNESS),
])
def test_each_bad_input_is_rejected_by_name_and_changes_nothing(pipe, human, change, reason):
    before = pipe.process(frame(human[0], 10.0))
    anchors = pipe.mapper.anchors
    kp = change.get('kp', human[1] * change.get('scale', 1.0))
    args = {k: v for k, v in change.items() if k not in ('kp', 'scale')}
    res = pipe.process(frame(kp, 10.03, **args))
    assert isinstance(res, Rejection) and res.reason == reason and res.detail
    assert pipe.tracking                                           # a rejection keeps the tracking state
    after = pipe.process(frame(human[2], 10.06))                   # no re-anchor: the hand was not lost
    assert isinstance(after, HandTargets) and not after.reanchor and pipe.mapper.anchors == anchors
    assert np.allclose(after.wrist[:3, 3], before.wrist[:3, 3])


def test_lost_holds_and_the_next_frame_re_anchors_without_a_jump(pipe, human):
    pipe.process(frame(human[0], 10.0))
    last = pipe.process(frame(human[1], 10.03, position=(0.05, 0.0, 0.5)))
    lost = pipe.process(frame(human[2], 10.06, state=STATE_LOST))
    assert isinstance(lost, Rejection) and lost.reason == LOST and not pipe.tracking
    # tracking (not re-acquired) after a loss still re-anchors; 3 s later: a new anchor, no jump
    again = pipe.process(frame(human[3], 13.0, position=(-0.3, 0.2, 0.9)))
    assert isinstance(again, HandTargets) and again.reanchor and pipe.mapper.anchors == 2
    assert np.allclose(again.wrist, last.wrist)


def test_reacquired_re_anchors_without_a_jump(pipe, human):
    pipe.process(frame(human[0], 10.0))
    last = pipe.process(frame(human[1], 10.03))
    res = pipe.process(frame(human[2], 13.0, state=STATE_REACQUIRED, position=(-0.3, 0.2, 0.9),
                             quaternion=(0.0, 0.0, math.sin(0.5), math.cos(0.5))))
    assert isinstance(res, HandTargets) and res.reanchor and pipe.mapper.anchors == 2
    assert np.allclose(res.wrist, last.wrist)
    moved = pipe.process(frame(human[3], 13.03, position=(-0.25, 0.2, 0.9),
                               quaternion=(0.0, 0.0, math.sin(0.5), math.cos(0.5))))
    assert np.allclose(moved.wrist[:3, 3] - last.wrist[:3, 3], [0.0, 0.05, 0.0])


def test_a_left_hand_drives_the_right_robot_hand_mirrored(pipe, human):
    right = pipe.process(frame(human[5], 10.0)).q
    pipe2 = HandPipeline.for_robot('ur5_allegro')
    left = pipe2.process(frame(human[5] * np.array([1, -1, 1]), 10.0, handedness='LEFT')).q
    assert np.allclose(left, right, atol=1e-6)


def test_wrist_matrix():
    T = wrist_matrix((0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 1.1))           # normalised
    assert np.allclose(T[:3, :3], np.eye(3)) and np.allclose(T[:3, 3], [0.1, 0.2, 0.3])
    assert wrist_matrix((0.1, 0.2), IDENTITY) is None


@pytest.mark.parametrize('flavour', ['rclpy', 'rosbags'])
def test_input_from_either_message_flavour(human, flavour):
    kp = human[0].reshape(-1).astype(float)
    if flavour == 'rclpy':
        from anyteleop_msgs.msg import OperatorHand
        m = OperatorHand()
        m.header.stamp.sec, m.header.stamp.nanosec = 1000, 500_000_000
        m.handedness, m.state, m.keypoints_wrist = 'left', STATE_REACQUIRED, kp.tolist()
        m.wrist_pose.position.x, m.wrist_pose.position.y, m.wrist_pose.position.z = 0.1, 0.2, 0.3
        m.wrist_pose.orientation.z, m.wrist_pose.orientation.w = 0.6, 0.8
    else:
        ts = make_typestore()
        ensure_type(ts, 'anyteleop_msgs/msg/OperatorHand')
        T = ts.types
        m = T['anyteleop_msgs/msg/OperatorHand'](
            header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=1000, nanosec=500_000_000),
                                            frame_id='operator0/operator'),
            operator_id='operator0', handedness='left', state=STATE_REACQUIRED, keypoints_wrist=kp,
            wrist_pose=T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=0.1, y=0.2, z=0.3),
                                                   orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.6,
                                                                                                 w=0.8)),
            wrist_pose_source=2, camera_id='cam0', confidence=0.9, calibration_state=0, calibration_progress=1.0,
            calibration_residual_deg=0.0)
    h = HandInput.from_message(m)
    assert h.stamp == pytest.approx(1000.5) and h.state == STATE_REACQUIRED and h.handedness == 'left'
    assert np.array_equal(np.asarray(h.keypoints_wrist, dtype=float), kp)
    assert h.wrist_position == (0.1, 0.2, 0.3) and h.wrist_quaternion == pytest.approx((0.0, 0.0, 0.6, 0.8))


def test_a_future_stamped_frame_is_rejected_and_latches_nothing(pipe, human):
    """An operator hand stamped an hour ahead of the clock is `stamp_in_future` (it used to pass through
    to wrist_target with its stamp); the correctly stamped frames after it go on, without a re-anchor;
    a frame before the last accepted one is `out_of_order`."""
    first = pipe.process(frame(human[0], 10.0), now=10.0)
    assert isinstance(first, HandTargets)
    res = pipe.process(frame(human[1], 10.0 + 3600.0), now=10.03)
    assert isinstance(res, Rejection) and res.reason == 'stamp_in_future' and pipe.tracking
    after = pipe.process(frame(human[2], 10.06), now=10.06)
    assert isinstance(after, HandTargets) and not after.reanchor
    res = pipe.process(frame(human[3], 10.05), now=10.07)
    assert isinstance(res, Rejection) and res.reason == 'out_of_order'
    assert isinstance(pipe.process(frame(human[4], 10.09)), HandTargets)    # offline: no clock, order only

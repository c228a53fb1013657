"""The input gate: one test per rejection reason, and what is accepted."""
import numpy as np
import pytest

from anyteleop_core.hand import shape_descriptor, to_wrist_frame
from anyteleop_core.transforms import so3_exp
from anyteleop_fusion.observation import POSE_SOURCE_NONE, POSE_SOURCE_RGB, STATE_LOST, STATE_TRACKING, Observation
from anyteleop_fusion.validation import HandFilter, InputGate

S = 1_000_000_000
NOW = 5000 * S


@pytest.fixture
def hand():
    rng = np.random.default_rng(0)
    kp = np.cumsum(rng.normal(0, 0.02, (21, 3)), axis=0)
    kp_w, _ = to_wrist_frame(kp)
    return kp_w


def good(hand, camera='cam0', stamp=NOW, **kw):
    R = so3_exp(np.array([0.1, 0.2, 0.3]))
    from anyteleop_core.transforms import matrix_to_quat
    fields = dict(camera=camera, camera_id=camera, stamp_ns=stamp, state=STATE_TRACKING, handedness='right',
                  keypoints_wrist=hand.copy(), R=R, p=np.array([0.0, 0.0, 0.5]), pose_source=POSE_SOURCE_RGB,
                  descriptor=shape_descriptor(hand), quat_xyzw=matrix_to_quat(R))
    fields.update(kw)
    return Observation(**fields)


def gate():
    return InputGate(['cam0', 'cam1'], max_age_s=1.0, max_future_s=0.2)


def test_good_detection_is_accepted(hand):
    g = gate()
    assert g.check(good(hand), NOW) is None
    assert g.check(good(hand, stamp=NOW + S // 30), NOW) is None


def test_lost_detection_needs_no_valid_hand():
    g = gate()
    lost = Observation(camera='cam1', camera_id='cam1', stamp_ns=NOW, state=STATE_LOST)
    assert g.check(lost, NOW) is None


def test_unknown_camera(hand):
    assert gate().check(good(hand, camera='cam7'), NOW) == 'unknown_camera'
    assert gate().check(good(hand, camera='cam0', camera_id='cam1'), NOW) == 'unknown_camera'


def test_out_of_order_and_duplicate(hand):
    g = gate()
    assert g.check(good(hand, stamp=NOW), NOW) is None
    assert g.check(good(hand, stamp=NOW), NOW) == 'out_of_order'
    assert g.check(good(hand, stamp=NOW - S // 30), NOW) == 'out_of_order'
    assert g.check(good(hand, camera='cam1', stamp=NOW - S // 30), NOW) is None    # per camera
    g.forget('cam0')
    assert g.check(good(hand, stamp=NOW - S // 30), NOW) is None


def test_stamps_far_in_the_past_or_future(hand):
    assert gate().check(good(hand, stamp=NOW - 2 * S), NOW) == 'stamp_in_past'
    assert gate().check(good(hand, stamp=NOW + S), NOW) == 'stamp_in_future'


def test_non_finite_values(hand):
    kp = hand.copy()
    kp[3, 1] = np.nan
    assert gate().check(good(hand, keypoints_wrist=kp), NOW) == 'non_finite'
    assert gate().check(good(hand, p=np.array([0.0, np.inf, 0.5])), NOW) == 'non_finite'
    d = shape_descriptor(hand)
    d[0] = np.nan
    assert gate().check(good(hand, descriptor=d), NOW) == 'non_finite'
    assert gate().check(good(hand, quat_xyzw=np.array([np.nan, 0, 0, 1.0])), NOW) == 'non_finite'


def test_bad_pose_state_handedness_descriptor(hand):
    assert gate().check(good(hand, quat_xyzw=np.array([0.0, 0.0, 0.0, 0.5])), NOW) == 'bad_pose'
    assert gate().check(good(hand, pose_source=7), NOW) == 'bad_pose'
    assert gate().check(good(hand, state=9), NOW) == 'bad_state'
    assert gate().check(good(hand, handedness='both'), NOW) == 'bad_handedness'
    assert gate().check(good(hand, descriptor=np.ones(5)), NOW) == 'bad_descriptor'
    # no wrist pose at all is acceptable input (the fusion just cannot use its motion)
    assert gate().check(good(hand, pose_source=POSE_SOURCE_NONE, R=None), NOW) is None


def test_rejected_stamp_is_not_remembered(hand):
    g = gate()
    kp = hand.copy()
    kp[0, 0] = np.nan
    assert g.check(good(hand, keypoints_wrist=kp, stamp=NOW), NOW) == 'non_finite'
    assert g.check(good(hand, stamp=NOW), NOW) is None


def test_hand_filter_keeps_one_hand_and_counts_the_other(hand):
    """Bimanual: a detector with hands 'both' sends a right and a left detection with one stamp per frame; a
    fusion with handedness 'left' takes the left ones (LOST included), ignores and counts the rest, and its gate
    then sees one detection per stamp (no out_of_order for the second hand of a frame)."""
    left, g = HandFilter('left'), gate()
    frames = [[good(hand, stamp=NOW + i * S // 30, handedness=h) for h in ('right', 'left')] for i in range(3)]
    frames.append([Observation(camera='cam0', camera_id='cam0', stamp_ns=NOW + 3 * S // 30, state=STATE_LOST,
                               handedness=h) for h in ('right', 'left')])
    taken = [o for frame in frames for o in frame if left.wants(o)]
    assert [o.handedness for o in taken] == ['left'] * 4 and taken[-1].state == STATE_LOST
    assert left.ignored == 4
    assert [g.check(o, NOW) for o in taken] == [None] * 4
    # a LOST detection of a detector with hands 'any' names no hand: not this fusion's
    assert not left.wants(Observation(camera='cam0', stamp_ns=NOW, state=STATE_LOST, handedness=''))
    assert left.ignored == 5


def test_hand_filter_any_takes_everything_and_a_bad_setting_is_refused(hand):
    anyhand = HandFilter('')
    assert all(anyhand.wants(good(hand, handedness=h)) for h in ('right', 'left', ''))
    assert anyhand.ignored == 0
    with pytest.raises(ValueError, match='handedness'):
        HandFilter('both')

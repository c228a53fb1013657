"""Shared geometry: rotations, rigid fit, and the wrist-frame convention of docs/interfaces.md."""
import numpy as np
import pytest

from anyteleop_core import hand, transforms as tf
from anyteleop_ros.testing import shared_data

rng = np.random.default_rng(1)


def random_rotation():
    return tf.so3_exp(rng.normal(size=3) * 1.5)


def test_quaternion_round_trip_and_w_nonnegative():
    for _ in range(200):
        R = random_rotation()
        q = tf.matrix_to_quat(R)
        assert q[3] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-12
        np.testing.assert_allclose(tf.quat_to_matrix(q), R, atol=1e-9)


def test_so3_log_exp_inverse_including_near_pi():
    for angle in (1e-9, 0.3, 2.0, np.pi - 1e-6, np.pi):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = tf.so3_exp(axis * angle)
        np.testing.assert_allclose(tf.so3_exp(tf.so3_log(R)), R, atol=1e-6)
        assert tf.rotation_angle_deg(R, np.eye(3)) == pytest.approx(np.degrees(angle), abs=1e-4)


def test_rigid_fit_recovers_a_transform_and_ignores_zero_weights():
    src = rng.normal(size=(21, 3))
    T = tf.make_transform(random_rotation(), rng.normal(size=3))
    dst = src @ T[:3, :3].T + T[:3, 3]
    dst[3] += 5.0                                   # an outlier, weighted out
    w = np.ones(21)
    w[3] = 0
    np.testing.assert_allclose(tf.rigid_fit(src, dst, w), T, atol=1e-9)
    np.testing.assert_allclose(tf.invert_transform(T) @ T, np.eye(4), atol=1e-12)


def test_rpy_matches_urdf_convention():
    R = tf.rpy_to_matrix(0.1, -0.4, 1.2)
    Rx, Ry, Rz = tf.so3_exp([0.1, 0, 0]), tf.so3_exp([0, -0.4, 0]), tf.so3_exp([0, 0, 1.2])
    np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-12)


def test_wrist_frame_is_identity_on_the_peer_data_and_invariant_to_pose():
    kp = np.load(shared_data('human_joint_right.npz'))['keypoints']
    for frame in kp[::20]:
        np.testing.assert_allclose(hand.wrist_frame(frame, 'right'), np.eye(3), atol=1e-9)
        # move the hand anywhere: its wrist-frame keypoints do not change
        T = tf.make_transform(random_rotation(), rng.normal(size=3))
        moved = frame @ T[:3, :3].T + T[:3, 3]
        local, T_est = hand.to_wrist_frame(moved, 'right')
        np.testing.assert_allclose(local, frame, atol=1e-9)
        np.testing.assert_allclose(T_est[:3, :3], T[:3, :3], atol=1e-9)


def test_left_hand_is_the_mirror_of_the_right_hand():
    kp = np.load(shared_data('human_joint_right.npz'))['keypoints'][100]
    left_world = kp * np.array([1, -1, 1])          # a mirror image of a right hand is a left hand
    R_left = hand.wrist_frame(left_world, 'left')
    assert np.linalg.det(R_left) == pytest.approx(1.0)
    local_left, _ = hand.to_wrist_frame(left_world, 'left')
    np.testing.assert_allclose(local_left, hand.mirror_keypoints(kp), atol=1e-9)
    # and the shape descriptor is mirror invariant and pose invariant
    np.testing.assert_allclose(hand.shape_descriptor(left_world), hand.shape_descriptor(kp), atol=1e-12)


def test_degenerate_hands_raise():
    with pytest.raises(ValueError, match='degenerate'):
        hand.wrist_frame(np.zeros((21, 3)))
    with pytest.raises(ValueError, match='handedness'):
        hand.wrist_frame(np.ones((21, 3)), 'both')
    assert len(hand.BONES) == 20 and hand.PARENTS[hand.INDEX_TIP] == 7


def test_canonical_quat_is_unit_with_w_non_negative():
    np.testing.assert_allclose(tf.canonical_quat([0.0, 0.0, 2.0, -2.0]), [0.0, 0.0, -np.sqrt(0.5), np.sqrt(0.5)])
    np.testing.assert_allclose(tf.canonical_quat([0.0, 0.0, 0.0, 3.0]), [0.0, 0.0, 0.0, 1.0])

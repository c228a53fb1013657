"""Offline re-targeting of a recorded operator hand onto other robots: the new bag holds the
new robot's targets and commands, every command inside the joint limits, the fingers follow
the human's, the wrist follows the operator's wrist motion, and the operator messages are
copied byte for byte."""
import numpy as np
import pytest

from anyteleop_core.bag import BagWriter, read_bag
from anyteleop_bringup.replay import replay
from anyteleop_ros.testing import shared_data
from anyteleop_core.transforms import matrix_to_quat, so3_exp

FPS = 30.0
N = 240            # 8 s of the recorded hand


def make_operator_bag(path, n=N, bad=None):
    """``n`` frames; ``bad``: frame index -> what is wrong with it (quaternion, keypoints, handedness, lost)."""
    bad = bad or {}
    kp = np.load(shared_data('human_joint_right.npz'))['keypoints'][:n]
    w = BagWriter(path, 'mcap')
    ts = w.typestore
    w.add_topic('/operator0/operator_hand', 'anyteleop_msgs/msg/OperatorHand')
    T = ts.types
    wrist = []
    for i in range(n):
        t = 1000.0 + i / FPS
        # the operator's wrist moves 10 cm sideways (camera x) and back, rotating slightly
        p = np.array([0.1 * np.sin(np.pi * i / n), 0.0, 0.5])
        q = matrix_to_quat(so3_exp([0.0, 0.0, 0.3 * np.sin(np.pi * i / n)]) @ so3_exp([np.pi / 2, 0, 0]))
        wrist.append(p)
        if bad.get(i) == 'quaternion':
            q = 2.0 * q                                  # finite, but not a unit quaternion
        keypoints = np.full(63, np.nan) if bad.get(i) == 'keypoints' else kp[i].reshape(-1).astype(np.float64)
        msg = T['anyteleop_msgs/msg/OperatorHand'](
            header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
                sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id='operator0/operator'),
            operator_id='operator0', handedness='both' if bad.get(i) == 'handedness' else 'right',
            state=2 if i == 0 else 0 if bad.get(i) == 'lost' else 1, keypoints_wrist=keypoints,
            wrist_pose=T['geometry_msgs/msg/Pose'](
                position=T['geometry_msgs/msg/Point'](x=p[0], y=p[1], z=p[2]),
                orientation=T['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3])),
            wrist_pose_source=2, camera_id='cam0', confidence=0.9, calibration_state=0,
            calibration_progress=1.0, calibration_residual_deg=0.0)
        w.write('/operator0/operator_hand', ts.serialize_cdr(msg, msg.__msgtype__), int(t * 1e9))
    w.close()
    return kp, np.array(wrist)


@pytest.mark.slow
@pytest.mark.parametrize('robot', ['xarm7_allegro', 'iiwa_inspire'])
def test_replay_onto_another_robot(tmp_path, robot):
    from anyteleop_motion.generator import MotionGenerator
    kp, wrist = make_operator_bag(tmp_path / 'in')
    # placed in the relocate scene's robot0 slot: motion avoids that scene's table, as the motion node does
    st = replay(tmp_path / 'in', tmp_path / 'out', robot, progress=False, scene='relocate')
    assert st.hands == N and st.accepted == N and st.rejected == 0
    assert st.cycles >= int((N - 1) / FPS * 118)            # ~120 Hz over the demo
    out = read_bag(tmp_path / 'out')
    assert read_bag(tmp_path / 'in', deserialize=False)['/operator0/operator_hand'] == \
        read_bag(tmp_path / 'out', deserialize=False)['/operator0/operator_hand']
    assert len(out['/robot0/hand_target']) == N and len(out['/robot0/wrist_target']) == N
    cmds = np.array([m.points[0].positions for _, m in out['/robot0/joint_command']])
    assert np.all(np.isfinite(cmds))
    gen = MotionGenerator(robot)
    lo, hi = gen.robot.lower, gen.robot.upper
    assert np.all(cmds >= lo - 1e-9) and np.all(cmds <= hi + 1e-9)
    # fingers: the commanded hand joints follow the retargeted targets (same names, close at the end)
    names = list(out['/robot0/joint_command'][0][1].joint_names)
    ht_names = list(out['/robot0/hand_target'][0][1].name)
    targets = np.array([m.position for _, m in out['/robot0/hand_target']])
    idx = [names.index(n) for n in ht_names if n in names]
    tidx = [ht_names.index(n) for n in ht_names if n in names]
    assert np.ptp(targets[:, tidx], axis=0).max() > 0.2          # the human hand articulates
    np.testing.assert_allclose(cmds[-1, idx], targets[-1, tidx], atol=0.15)
    # wrist: the target follows the operator's sideways motion (camera x -> base y, relative mode)
    wt = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in out['/robot0/wrist_target']])
    moved = wt - wt[0]
    assert np.ptp(moved, axis=0).max() == pytest.approx(0.1, abs=0.03)
    assert abs(np.corrcoef(moved[:, np.argmax(np.ptp(moved, axis=0))], wrist[:, 0] - wrist[0, 0])[0, 1]) > 0.95


@pytest.mark.slow
def test_replay_rejects_the_frames_the_node_rejects(tmp_path):
    """The retargeting node's pipeline: a quaternion of norm 2, NaN keypoints and a wrong handedness are rejected,
    a lost frame is held (neither accepted nor rejected); each accepted frame gives one pair of targets."""
    n = 60
    make_operator_bag(tmp_path / 'in', n, {10: 'quaternion', 20: 'keypoints', 30: 'handedness', 40: 'lost'})
    st = replay(tmp_path / 'in', tmp_path / 'out', 'xarm7_allegro', progress=False)
    assert (st.hands, st.accepted, st.rejected, st.motion_rejected) == (n, n - 4, 3, 0)
    out = read_bag(tmp_path / 'out')
    assert len(out['/robot0/hand_target']) == len(out['/robot0/wrist_target']) == n - 4
    wt = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in out['/robot0/wrist_target']])
    assert np.all(np.isfinite(wt))

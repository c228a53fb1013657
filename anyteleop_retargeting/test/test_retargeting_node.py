"""retargeting_node in a real graph: real process, real DDS."""
import math

import numpy as np
import pytest

from anyteleop_ros.testing import NodeProcess, TopicProbe, shared_data, wait_for

pytestmark = pytest.mark.graph


def make_msg(kp, t, state=1, handedness='right', position=(0.0, 0.0, 0.5)):
    from anyteleop_msgs.msg import OperatorHand
    m = OperatorHand()
    m.header.stamp.sec = int(t)
    m.header.stamp.nanosec = int((t % 1) * 1e9)
    m.header.frame_id = 'operator0/operator'
    m.operator_id = 'operator0'
    m.handedness = handedness
    m.state = state
    m.keypoints_wrist = [float(v) for v in np.asarray(kp, dtype=float).reshape(-1)]
    m.wrist_pose.position.x, m.wrist_pose.position.y, m.wrist_pose.position.z = position
    m.wrist_pose.orientation.w = 1.0
    return m


@pytest.fixture(scope='module')
def human():
    return np.load(shared_data('human_joint_right.npz'))['keypoints']


def test_node_publishes_targets_and_rejects_bad_input(human):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from anyteleop_ros.node_common import parse_diagnostic_values
    from anyteleop_msgs.msg import OperatorHand
    from anyteleop_retargeting.retargeter import Retargeter

    from anyteleop_core.robots import project_root
    limits = Retargeter.from_file(project_root() / 'config' / 'retargeting' / 'allegro_right.yaml').hand
    with NodeProcess('anyteleop_retargeting', 'retargeting_node',
                     ros_args=['-r', '__ns:=/robot0', '-r', 'operator_hand:=/operator0/operator_hand',
                               '-p', 'robot:=ur5_allegro', '-p', 'diagnostics_period:=0.3']) as node, \
            TopicProbe() as probe:
        probe.subscribe('/robot0/hand_target', JointState)
        probe.subscribe('/robot0/wrist_target', PoseStamped)
        probe.subscribe('/diagnostics', DiagnosticArray)
        pub = probe.publisher('/operator0/operator_hand', OperatorHand)
        probe.wait_for_subscribers('/operator0/operator_hand', 1, timeout=30)

        def send(msg, expect_more=True):
            before = probe.count('/robot0/hand_target')
            pub.publish(msg)
            if expect_more:
                wait_for(lambda: probe.count('/robot0/hand_target') > before, 15, 'hand_target', node)
            return before

        wait_for(lambda: probe.node.count_publishers('/robot0/hand_target') >= 1, 15, 'publisher', node)
        for i in range(20):
            send(make_msg(human[i], 1000 + i / 30, position=(0.01 * i, 0.0, 0.5)))
        js = probe.last('/robot0/hand_target')
        ws = probe.last('/robot0/wrist_target')
        assert list(js.name) == limits.joint_names
        q = np.array(js.position)
        assert np.all(q >= limits.lower - 1e-9) and np.all(q <= limits.upper + 1e-9)
        wait_for(lambda: probe.count('/robot0/wrist_target') >= 20, 10, 'wrist targets', node)
        ws = probe.get('/robot0/wrist_target')[19]
        assert ws.header.frame_id == 'robot0/base_link'
        assert (js.header.stamp.sec, js.header.stamp.nanosec) == (ws.header.stamp.sec, ws.header.stamp.nanosec)
        assert js.header.stamp.sec == 1000 and abs(js.header.stamp.nanosec - int(19 / 30 * 1e9)) < 1000
        # relative mode: operator moved 0.19 m along camera x -> robot moved along base y
        p0 = probe.get('/robot0/wrist_target')[0].pose.position
        assert ws.pose.position.y - p0.y == pytest.approx(0.19, abs=1e-6)

        # lost: nothing published; bad inputs: rejected and counted, nothing published
        n = probe.count('/robot0/hand_target')
        pub.publish(make_msg(human[20], 1001.0, state=OperatorHand.STATE_LOST))
        pub.publish(make_msg(np.full((21, 3), np.nan), 1001.1))
        pub.publish(make_msg(np.zeros((21, 3)), 1001.2))
        pub.publish(make_msg(human[21] * 10, 1001.3))
        bad = make_msg(human[22], 1001.4)
        bad.wrist_pose.orientation.w = math.nan
        pub.publish(bad)

        def rejected():
            for arr in probe.get('/diagnostics'):
                for st in arr.status:
                    if st.name == '/robot0/retargeting_node':
                        v = parse_diagnostic_values(st)
                        if v.get('rejected_total', 0) >= 4:
                            return v
            return None
        wait_for(lambda: rejected() is not None, 15, 'rejections on /diagnostics', node)
        v = rejected()
        assert v['rejected.non_finite'] >= 1 and v['rejected.degenerate'] >= 1
        assert v['rejected.implausible_size'] >= 1 and v['rejected.bad_wrist_pose'] >= 1
        assert 'solve_ms_median' in v and 'residual_m_mean' in v
        assert probe.count('/robot0/hand_target') == n

        # tracking resumes with the hand elsewhere: the wrist target does not jump
        last = probe.last('/robot0/wrist_target').pose.position
        send(make_msg(human[30], 1002.0, state=OperatorHand.STATE_REACQUIRED, position=(-0.3, 0.2, 0.9)))
        wait_for(lambda: probe.count('/robot0/wrist_target') > 20, 10, 'wrist target after reacquire', node)
        now = probe.last('/robot0/wrist_target').pose.position
        assert (now.x, now.y, now.z) == pytest.approx((last.x, last.y, last.z), abs=1e-9)
        # a left operator hand drives the right robot hand (mirrored)
        send(make_msg(human[31] * np.array([1, -1, 1]), 1002.1, handedness='left'))
        assert node.alive()


def test_node_refuses_bad_parameters():
    with NodeProcess('anyteleop_retargeting', 'retargeting_node', ros_args=['-p', 'hand:=no_such_hand']) as node:
        code = node.wait(30)
    assert code == 2 and 'no_such_hand' in node.output()

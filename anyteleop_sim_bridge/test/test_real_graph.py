"""real_bridge against a fake ros2_control driver, both real node processes over DDS."""
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from anyteleop_ros.node_common import QOS_LATCHED, parse_diagnostic_values
from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for

pytestmark = pytest.mark.graph

CONFIG = str(Path(__file__).with_name('real_test.yaml'))
ARM = ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint']
HAND = [f'joint_{k}.0' for k in range(16)]
NAMES = ARM + HAND
ARM_TOPIC = '/arm_controller/joint_trajectory'
HAND_TOPIC = '/hand_controller/commands'


def _cmd(q):
    msg = JointTrajectory()
    msg.joint_names = NAMES
    pt = JointTrajectoryPoint()
    pt.positions = [float(v) for v in q]
    pt.time_from_start.nanosec = 10_000_000
    msg.points = [pt]
    return msg


def _diag(probe, name):
    for arr in reversed(probe.get('/diagnostics')):
        for st in arr.status:
            if st.name == name:
                return parse_diagnostic_values(st)
    return {}


def _target(t):
    q = np.zeros(len(NAMES))
    q[0] = 0.3 * np.sin(t)                 # shoulder_pan
    q[2] = 0.4 + 0.6 * t                   # elbow: runs past its limit 1.0 after 1 s
    q[6] = 0.2 * t                         # joint_0.0 (sign-flipped on the driver)
    q[7] = 0.3 * t                         # joint_1.0 (offset 0.1 on the driver)
    q[18] = 0.5                            # joint_12.0 (thumb rotation, lower limit 0.263)
    return q


def _stream(probe, pub, seconds, rate=100.0, t0=0.0):
    sent = []
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < seconds:
        q = _target(t0 + k / rate)
        pub.publish(_cmd(q))
        sent.append(q)
        k += 1
        time.sleep(max(0.0, start + k / rate - time.monotonic()))
    return sent


def test_real_bridge_against_a_fake_ros2_control_driver():
    bridge = NodeProcess('anyteleop_sim_bridge', 'real_bridge', name='real_bridge',
                         ros_args=['-r', '__ns:=/robot0', '-p', f'config:={CONFIG}'])
    probe = TopicProbe('real_test')
    fake = None
    try:
        probe.subscribe(ARM_TOPIC, JointTrajectory)
        probe.subscribe(HAND_TOPIC, Float64MultiArray)
        probe.subscribe('/robot0/hold', Bool, qos=QOS_LATCHED)
        probe.subscribe('/robot0/joint_states', JointState)
        probe.subscribe('/diagnostics', DiagnosticArray)
        pub = probe.publisher('/robot0/joint_command', JointTrajectory)
        probe.wait_for_subscribers('/robot0/joint_command', timeout=40)
        wait_for(lambda: probe.last('/robot0/hold') is not None, 20, 'the hold signal', bridge)
        assert probe.last('/robot0/hold').data is True               # no driver yet

        # 1. no driver joint states: nothing is forwarded, the refusals are counted
        _stream(probe, pub, 0.3)
        wait_for(lambda: _diag(probe, '/robot0/real_bridge').get('rejected.no_driver_state', 0) >= 10, 10,
                 'no_driver_state rejections', bridge)
        assert probe.count(ARM_TOPIC) == 0 and probe.count(HAND_TOPIC) == 0

        # 2. the driver comes up (alphabetical joint order, like ur_robot_driver)
        fake = NodeProcess('anyteleop_sim_bridge', 'fake_ros2_control', name='fake',
                           ros_args=['-p', f'config:={CONFIG}', '-p', 'rate:=100.0'])
        wait_for(lambda: probe.count('/robot0/joint_states') > 5, 30, 'project joint states', bridge, fake)
        js = probe.last('/robot0/joint_states')
        assert set(js.name) == set(NAMES)
        probe.wait_for_subscribers(ARM_TOPIC, 2, timeout=20)        # the fake driver and the probe

        def elbow():
            m = probe.last('/robot0/joint_states')
            return dict(zip(m.name, m.position))['elbow_joint']
        # discovery between the bridge and the driver takes a moment: hold the first target until
        # the driver follows it (what a motion node starting from the measured state would do)
        deadline = time.monotonic() + 20
        while abs(elbow() - 0.4) > 0.01:
            assert time.monotonic() < deadline, 'the driver never followed the forwarded command'
            pub.publish(_cmd(_target(0.0)))
            time.sleep(0.02)

        # 3. streaming: types, order, conversion, clamping, rate
        def forwarded():
            return _diag(probe, '/robot0/real_bridge').get('forwarded_total', 0)
        time.sleep(1.2)                                              # a fresh diagnostics message
        f0 = forwarded()
        n_arm0, n_hand0 = probe.count(ARM_TOPIC), probe.count(HAND_TOPIC)
        sent = _stream(probe, pub, 2.0)
        assert probe.last('/robot0/hold').data is False              # forwarding while commands flow
        # every command is forwarded once (the bridge's own count; under heavy load a KEEP_LAST(10)
        # reader may miss samples, so the probe's counts are only checked loosely), except those of the
        # first resume_after (0.1 s) after the hold of the pause before: the bridge resumes only then
        wait_for(lambda: forwarded() - f0 >= 0.95 * len(sent) - 0.1 * 100, 5, 'forwarded commands', bridge)
        assert forwarded() - f0 <= len(sent)
        arm_msgs = probe.get(ARM_TOPIC)[n_arm0:]
        hand_msgs = probe.get(HAND_TOPIC)[n_hand0:]
        print(f'forwarded {forwarded() - f0:.0f} commands for {len(sent)} sent; the probe received '
              f'{len(arm_msgs)} arm / {len(hand_msgs)} hand messages')
        assert len(arm_msgs) >= 0.5 * len(sent) and len(hand_msgs) >= 0.5 * len(sent)
        # the stream has ended, so the watchdog may already have braked (points with time_from_start =
        # the command period) and sent its empty stop trajectory (checked in part 4): the last forwarded
        # command is the last message with the stream's 10 ms point
        if arm_msgs and not arm_msgs[-1].points:
            arm_msgs = arm_msgs[:-1]
        assert all(m.points for m in arm_msgs)                    # one stop message at most, at the end
        arm_msgs = [m for m in arm_msgs if m.points[0].time_from_start.nanosec == 10_000_000]
        a = arm_msgs[-1]
        assert isinstance(a, JointTrajectory) and len(a.points) == 1
        assert a.joint_names == ['ur_wrist_3_joint', 'ur_wrist_2_joint', 'ur_wrist_1_joint', 'ur_elbow_joint',
                                 'ur_shoulder_lift_joint', 'ur_shoulder_pan_joint']
        last = sent[-1]
        pos = dict(zip(a.joint_names, a.points[0].positions))
        assert pos['ur_elbow_joint'] == pytest.approx(1.0)        # clamped at the configured limit
        assert abs(pos['ur_shoulder_pan_joint'] - last[0]) < 0.05
        assert a.points[0].time_from_start.nanosec == 10_000_000
        h = hand_msgs[-1]
        assert isinstance(h, Float64MultiArray) and len(h.data) == 16
        assert h.data[0] == pytest.approx(-last[6], abs=0.01)     # scale -1
        assert h.data[1] == pytest.approx(last[7] + 0.1, abs=0.01)  # offset +0.1
        assert h.data[12] == pytest.approx(0.5)
        elbows = [dict(zip(m.joint_names, m.points[0].positions))['ur_elbow_joint'] for m in arm_msgs]
        assert max(elbows) <= 1.0 + 1e-9                          # never past the limit
        wait_for(lambda: _diag(probe, '/robot0/real_bridge').get('clamped_total', 0) > 0, 5, 'clamp count', bridge)
        # the fake driver followed: the project joint states come back in project units
        js = probe.last('/robot0/joint_states')
        q = dict(zip(js.name, js.position))
        assert q['elbow_joint'] == pytest.approx(1.0, abs=0.02)
        assert q['joint_0.0'] == pytest.approx(sent[-1][6], abs=0.02)
        assert q['joint_1.0'] == pytest.approx(sent[-1][7], abs=0.02)

        # 4. watchdog: commands stop -> hold, braking commands to rest, then the trajectory controller
        # gets one empty trajectory
        wait_for(lambda: probe.last('/robot0/hold').data is True, 0.3 + 2.0, 'hold after stale commands', bridge)
        wait_for(lambda: len(probe.last(ARM_TOPIC).points) == 0, 2, 'an empty (stop) trajectory', bridge)
        n_hand = probe.count(HAND_TOPIC)
        time.sleep(0.3)
        assert probe.count(HAND_TOPIC) == n_hand                 # nothing more is sent
        # resuming far from the measured state is refused (max_deviation 0.5 rad)
        far = _target(0.0)
        far[0] = 1.5
        pub.publish(_cmd(far))
        wait_for(lambda: _diag(probe, '/robot0/real_bridge').get('rejected.far_from_state', 0) >= 1, 5,
                 'far_from_state rejection', bridge)
        assert probe.count(HAND_TOPIC) == n_hand

        # 5. the driver dies: stale driver states -> hold, commands refused
        fake.stop()
        time.sleep(0.8)
        _stream(probe, pub, 0.2, t0=2.0)
        wait_for(lambda: _diag(probe, '/robot0/real_bridge').get('rejected.stale_driver_state', 0) >= 5, 5,
                 'stale_driver_state rejections', bridge)
        assert probe.last('/robot0/hold').data is True
        assert bridge.alive()
    finally:
        probe.close()
        if fake is not None and fake.alive():
            fake.stop()
        bridge.stop()

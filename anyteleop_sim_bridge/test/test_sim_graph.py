"""The sim_bridge node in a real ROS graph (its own process, real DDS)."""
import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from anyteleop_ros.node_common import QOS_LATCHED, parse_diagnostic_values
from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for
from anyteleop_msgs.msg import ObjectPoses, TaskState

pytestmark = pytest.mark.graph


def _traj(names, positions, tfs=0.5):
    msg = JointTrajectory()
    msg.joint_names = list(names)
    pt = JointTrajectoryPoint()
    pt.positions = [float(v) for v in positions]
    pt.time_from_start.sec = int(tfs)
    pt.time_from_start.nanosec = int((tfs % 1) * 1e9)
    msg.points = [pt]
    return msg


def _diag(probe, name='/sim_bridge'):
    for arr in reversed(probe.get('/diagnostics')):
        for st in arr.status:
            if st.name == name:
                return parse_diagnostic_values(st)
    return None


@pytest.fixture
def relocate():
    node = NodeProcess('anyteleop_sim_bridge', 'sim_bridge',
                       ros_args=['-p', 'scene:=relocate', '-p', 'seed:=2', '-p', 'reset_randomize:=false'])
    probe = TopicProbe('sim_test')
    probe.subscribe('/robot0/joint_states', JointState)
    probe.subscribe('/scene/object_poses', ObjectPoses)
    probe.subscribe('/scene/task_state', TaskState, qos=QOS_LATCHED)
    probe.subscribe('/diagnostics', DiagnosticArray)
    try:
        wait_for(lambda: probe.count('/robot0/joint_states') > 50, 40, 'joint states', node)
        yield node, probe
    finally:
        probe.close()
        node.stop()


def test_topics_rates_and_formats(relocate):
    node, probe = relocate
    n0, t0 = probe.count('/robot0/joint_states'), time.monotonic()
    time.sleep(2.0)
    rate = (probe.count('/robot0/joint_states') - n0) / (time.monotonic() - t0)
    print(f'joint_states rate {rate:.1f} Hz (wall clock; the benchmark measures it)')
    assert rate > 0
    # one joint state per 2 physics steps: 120 Hz of simulated time, whatever the machine's load
    wait_for(lambda: (_diag(probe) or {}).get('sim_time', 0) > 1.0, 20, 'diagnostics with sim_time', node)
    d = _diag(probe)
    sim_rate = d['count'] / (d['sim_time'] - 0.25)      # 0.25 s: the initial reset's settling
    assert sim_rate == pytest.approx(120.0, rel=0.15)
    js = probe.last('/robot0/joint_states')
    assert len(js.name) == 22 and js.name[0] == 'shoulder_pan_joint' and 'joint_15.0' in js.name
    assert len(js.position) == len(js.velocity) == len(js.effort) == 22
    assert all(math.isfinite(v) for v in js.position)
    poses = probe.last('/scene/object_poses')
    assert poses.header.frame_id == 'world' and set(poses.names) == {'can', 'target'}
    q = poses.poses[0].orientation
    assert abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1) < 1e-6 and q.w >= 0
    ts = probe.last('/scene/task_state')
    assert ts.task == 'relocate' and ts.episode_state == TaskState.EPISODE_IDLE and not ts.success


def test_commands_are_executed_and_bad_ones_counted(relocate):
    node, probe = relocate
    pub = probe.publisher('/robot0/joint_command', JointTrajectory)
    probe.wait_for_subscribers('/robot0/joint_command')
    js = probe.last('/robot0/joint_states')
    goal = np.array(js.position)
    goal[0] += 0.2
    goal[7] = 0.8                                            # a finger joint
    pub.publish(_traj(js.name, goal))
    wait_for(lambda: np.abs(np.array(probe.last('/robot0/joint_states').position) - goal).max() < 2e-3,
             10, 'the robot reaching the commanded position', node)
    bad = [_traj(['no_such_joint'], [0.0]),
           _traj(js.name, [0.0] * 5),
           _traj(js.name[:2], [0.1, float('nan')])]
    for msg in bad:
        pub.publish(msg)
    wait_for(lambda: (_diag(probe) or {}).get('rejected_total', 0) >= 3, 10, 'rejections in diagnostics', node)
    d = _diag(probe)
    assert d['rejected.unknown_joint'] == 1 and d['rejected.wrong_length'] == 1 and d['rejected.non_finite'] == 1
    time.sleep(0.3)
    assert np.abs(np.array(probe.last('/robot0/joint_states').position) - goal).max() < 2e-3   # unchanged
    assert node.alive()


def _wait_for_fresh_poses(probe, node, n: int = 3):
    """Wait until ``n`` object-pose messages arrived after this call: the pose read next was published after
    a reset that has returned (on a loaded machine the last message held may still predate it)."""
    n0 = probe.count('/scene/object_poses')
    wait_for(lambda: probe.count('/scene/object_poses') >= n0 + n, 10, 'object poses after the reset', node)


def test_episode_services_and_reset_restores_the_initial_state(relocate):
    node, probe = relocate
    # start from the scene's initial state (the module's earlier tests moved the arm, which can nudge the can)
    assert probe.call_trigger('/scene/reset').success
    wait_for(lambda: probe.last('/scene/task_state').episode_state == TaskState.EPISODE_IDLE, 5, 'idle')
    _wait_for_fresh_poses(probe, node)
    time.sleep(0.5)
    initial_q = np.array(probe.last('/robot0/joint_states').position)
    initial_can = probe.last('/scene/object_poses').poses[0].position
    r = probe.call_trigger('/scene/start_episode')
    assert r.success
    wait_for(lambda: probe.last('/scene/task_state').episode_state == TaskState.EPISODE_RUNNING, 5, 'running')
    assert probe.last('/scene/task_state').episode == 1
    assert not probe.call_trigger('/scene/start_episode').success        # already running
    pub = probe.publisher('/robot0/joint_command', JointTrajectory)
    probe.wait_for_subscribers('/robot0/joint_command')
    js = probe.last('/robot0/joint_states')
    pub.publish(_traj(js.name[:2], np.array(js.position[:2]) + 0.3, tfs=0.3))
    wait_for(lambda: np.abs(np.array(probe.last('/robot0/joint_states').position) - initial_q).max() > 0.25,
             10, 'the robot moving away', node)
    assert probe.call_trigger('/scene/stop_episode').success
    wait_for(lambda: probe.last('/scene/task_state').episode_state == TaskState.EPISODE_STOPPED, 5, 'stopped')
    assert probe.last('/scene/task_state').elapsed > 0
    assert probe.call_trigger('/scene/reset').success
    wait_for(lambda: probe.last('/scene/task_state').episode_state == TaskState.EPISODE_IDLE, 5, 'idle')
    wait_for(lambda: np.abs(np.array(probe.last('/robot0/joint_states').position) - initial_q).max() < 1e-3,
             5, 'the robot back at its initial state', node)
    _wait_for_fresh_poses(probe, node)
    can = probe.last('/scene/object_poses').poses[0].position
    assert abs(can.x - initial_can.x) < 1e-3 and abs(can.y - initial_can.y) < 1e-3


def test_two_robots_in_separate_namespaces():
    node = NodeProcess('anyteleop_sim_bridge', 'sim_bridge', ros_args=['-p', 'scene:=handover'])
    probe = TopicProbe('sim_test2')
    try:
        for r in ('robot0', 'robot1'):
            probe.subscribe(f'/{r}/joint_states', JointState)
        wait_for(lambda: min(probe.count('/robot0/joint_states'), probe.count('/robot1/joint_states')) > 20,
                 40, 'joint states of both robots', node)
        q0 = np.array(probe.last('/robot0/joint_states').position)
        js1 = probe.last('/robot1/joint_states')
        goal = np.array(js1.position)
        goal[0] += 0.25
        pub = probe.publisher('/robot1/joint_command', JointTrajectory)
        probe.wait_for_subscribers('/robot1/joint_command')
        pub.publish(_traj(js1.name, goal, tfs=0.3))
        wait_for(lambda: abs(probe.last('/robot1/joint_states').position[0] - goal[0]) < 2e-3, 10,
                 'robot1 moving', node)
        assert np.abs(np.array(probe.last('/robot0/joint_states').position) - q0).max() < 1e-3
    finally:
        probe.close()
        node.stop()


def test_bad_scene_parameter_is_a_clear_error():
    node = NodeProcess('anyteleop_sim_bridge', 'sim_bridge', ros_args=['-p', 'scene:=no_such_scene'])
    code = node.wait(40)
    assert code == 2
    assert 'no_such_scene' in node.output() and 'known scenes' in node.output()


def test_optional_simulated_camera():
    from sensor_msgs.msg import CameraInfo, Image
    node = NodeProcess('anyteleop_sim_bridge', 'sim_bridge',
                       ros_args=['-p', 'scene:=relocate', '-p', 'camera_enabled:=true', '-p', 'camera_rate:=5.0',
                                 '-p', 'camera_width:=160', '-p', 'camera_height:=120'])
    probe = TopicProbe('sim_cam')
    try:
        probe.subscribe('/scene/camera/color/image_raw', Image)
        probe.subscribe('/scene/camera/color/camera_info', CameraInfo)
        wait_for(lambda: probe.count('/scene/camera/color/image_raw') >= 2 and
                 probe.count('/scene/camera/color/camera_info') >= 2, 60, 'camera images', node)
        img = probe.last('/scene/camera/color/image_raw')
        assert (img.width, img.height, img.encoding, img.step) == (160, 120, 'rgb8', 480)
        px = np.frombuffer(bytes(img.data), dtype=np.uint8).reshape(120, 160, 3)
        assert px.std() > 10                    # a rendered scene, not a blank frame
        info = probe.last('/scene/camera/color/camera_info')
        assert info.k[0] > 0 and info.k[2] == pytest.approx(80.0)
    finally:
        probe.close()
        node.stop()

"""The motion node in a real graph: a joint-state feeder process + motion_node over DDS.

(The feeder stands in for the simulation bridge: it publishes joint_states and
follows joint_command exactly.)
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from anyteleop_ros.node_common import matrix_to_pose, parse_diagnostic_values
from anyteleop_ros.testing import NodeProcess, TopicProbe, wait_for
from anyteleop_motion.model import RobotModel
from anyteleop_core.robots import load_robot_config

pytestmark = pytest.mark.graph
NS = '/robot0'


def _diag(probe, key_prefix='/robot0/motion_node'):
    for arr in reversed(probe.get('/diagnostics')):
        for st in arr.status:
            if st.name == key_prefix:
                return parse_diagnostic_values(st)
    return None


def _pose_msg(T, stamp_s, frame='robot0/base_link'):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec = int(stamp_s)
    msg.header.stamp.nanosec = int((stamp_s % 1) * 1e9)
    matrix_to_pose(T, msg.pose)
    return msg


@pytest.fixture(scope='module')
def model():
    return RobotModel(load_robot_config('ur5_allegro'))


def test_trajectory_output_rate_format_and_safety(model):
    feeder = NodeProcess('anyteleop_motion', 'joint_state_feeder', name='feeder',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro'])
    motion = NodeProcess('anyteleop_motion', 'motion_node', name='motion',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro'])
    with feeder, motion, TopicProbe() as probe:
        probe.subscribe(f'{NS}/joint_command', JointTrajectory)
        probe.subscribe('/diagnostics', DiagnosticArray)
        target_pub = probe.publisher(f'{NS}/wrist_target', PoseStamped)
        hand_pub = probe.publisher(f'{NS}/hand_target', JointState)
        # start-up: commands begin at the feeder's (home) joint state, no jump
        wait_for(lambda: probe.count(f'{NS}/joint_command') >= 20, 40, 'first joint commands', feeder, motion)
        first = probe.get(f'{NS}/joint_command')[0]
        assert list(first.joint_names) == model.joint_names
        assert 'no scene (parameter scene): no environment obstacles' in motion.output()
        assert len(first.points) == 1
        assert np.allclose(first.points[0].positions, model.home, atol=1e-9)
        probe.wait_for_subscribers(f'{NS}/wrist_target', 1)
        # 30 Hz wrist targets on a circle + hand targets, for 3 s; then one NaN, one wrong frame
        T0 = model.ee_pose(model.home)
        t_start = time.time()
        n0 = probe.count(f'{NS}/joint_command')
        while time.time() - t_start < 3.0:
            t = time.time() - t_start
            T = T0.copy()
            T[:3, 3] += [0.05 * math.sin(2 * t), 0.05 * (math.cos(2 * t) - 1), 0.0]
            target_pub.publish(_pose_msg(T, time.time()))
            hs = JointState(name=model.hand_joints, position=[0.3] * len(model.hand_joints))
            hand_pub.publish(hs)
            time.sleep(1 / 30)
        bad = _pose_msg(T0, time.time())
        bad.pose.position.x = float('nan')
        target_pub.publish(bad)
        target_pub.publish(_pose_msg(T0, time.time(), frame='world'))
        target_pub.publish(_pose_msg(T0, time.time(), frame='robot1/base_link'))     # another robot's base
        elapsed = time.time() - t_start
        msgs = probe.get(f'{NS}/joint_command')[n0:]
        rate = len(msgs) / elapsed
        # (a plausibility check on a shared machine; test/bench/bench_motion.py measures the rate)
        assert 60 < rate < 135, f'command rate {rate:.1f} Hz'
        stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs])
        assert np.all(np.diff(stamps) >= 0)                         # publish times, in order
        dt = msgs[-1].points[0].time_from_start
        assert dt.sec == 0 and abs(dt.nanosec - 1e9 / 120) < 2    # one point, one cycle ahead
        Q = np.array([m.points[0].positions for m in msgs])
        V = np.array([m.points[0].velocities for m in msgs])
        assert np.all(np.isfinite(Q)) and np.all(np.isfinite(V))
        assert np.all(Q >= model.lower - 1e-9) and np.all(Q <= model.upper + 1e-9)
        assert np.all(np.abs(V) <= model.v_max * (1 + 1e-6))
        # it tracked: the arm moved, the fingers closed to 0.3 rad (the thumb may stop short of it:
        # at 0.3 rad its base would come closer to the wrist than margin + buffer)
        assert np.ptp(Q[:, model.arm_idx], axis=0).max() > 0.02
        fingers = [model.joint_index[f'joint_{i}.0'] for i in range(12)]
        assert np.abs(Q[-1, fingers] - 0.3).max() < 1e-3
        # stale target: the robot comes to rest within timeout + braking time and holds
        time.sleep(1.0)
        last = probe.last(f'{NS}/joint_command')
        assert np.allclose(last.points[0].velocities, 0.0, atol=1e-9)
        # diagnostics: rate, cycle time, target age, rejections by reason
        wait_for(lambda: (_diag(probe) or {}).get('rejected.wrong_frame', 0) >= 2 and
                 _diag(probe).get('mode') == 'holding', 10, 'diagnostics with the rejections, holding', motion)
        d = _diag(probe)
        assert d['rejected.non_finite'] >= 1
        for key in ('rate_hz', 'proc_ms_median', 'proc_ms_p99', 'input_age_ms_median', 'target_to_command_ms_median',
                    'target_wait_ms_median', 'mode', 'min_distance_m'):
            assert key in d, key
        assert d['mode'] == 'holding'
        assert d['target_wait_ms_median'] < 100
        assert motion.alive() and feeder.alive()


def test_forward_position_output(model):
    names = model.arm_joints
    feeder = NodeProcess('anyteleop_motion', 'joint_state_feeder', name='feeder',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro', '-p', 'tau_s:=0.02'])
    motion = NodeProcess('anyteleop_motion', 'motion_node', name='motion',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro',
                                   '-p', 'output_format:=forward_position',
                                   '-p', f'joint_names:=[{",".join(names)}]', '-p', 'rate_hz:=100.0'])
    topic = f'{NS}/forward_position_controller/commands'
    with feeder, motion, TopicProbe() as probe:
        probe.subscribe(topic, Float64MultiArray)
        wait_for(lambda: probe.count(topic) >= 50, 40, 'forward position commands', feeder, motion)
        n0, t0 = probe.count(topic), time.monotonic()
        time.sleep(2.0)
        rate = (probe.count(topic) - n0) / (time.monotonic() - t0)
        assert 50 < rate < 115, rate                                 # rate_hz:=100 (plausibility)
        msg = probe.last(topic)
        assert len(msg.data) == len(names)
        assert np.allclose(msg.data, model.home[model.arm_idx], atol=1e-9)


def test_bad_parameters_exit_with_a_clear_error():
    with NodeProcess('anyteleop_motion', 'motion_node', name='motion',
                     ros_args=['-p', 'robot:=no_such_robot']) as proc:
        code = proc.wait(30)
        assert code == 2
        assert 'no_such_robot' in proc.output()
    with NodeProcess('anyteleop_motion', 'motion_node', name='motion',
                     ros_args=['-p', 'output_format:=velocity']) as proc:
        assert proc.wait(30) == 2
        assert 'output_format' in proc.output()


def test_with_the_simulation_bridge(model):
    """sim_bridge (pybullet, relocate scene: robot0 = UR5 + Allegro at the scene's own home) + motion_node:
    the motion node starts from the simulated joint state, the sim accepts every command and its
    joints follow them. The motion node is given the same scene: its collision world is the scene's table."""
    sim = NodeProcess('anyteleop_sim_bridge', 'sim_bridge', name='sim',
                      ros_args=['--params-file', 'config/nodes/sim_bridge.yaml', '-p', 'scene:=relocate'])
    motion = NodeProcess('anyteleop_motion', 'motion_node', name='motion',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro', '-p', 'scene:=relocate'])
    with sim, motion, TopicProbe() as probe:
        probe.subscribe(f'{NS}/joint_command', JointTrajectory)
        probe.subscribe(f'{NS}/joint_states', JointState)
        probe.subscribe('/diagnostics', DiagnosticArray)
        target_pub = probe.publisher(f'{NS}/wrist_target', PoseStamped)
        wait_for(lambda: probe.count(f'{NS}/joint_command') >= 20 and probe.count(f'{NS}/joint_states') >= 5, 60,
                 'commands from the sim state', sim, motion)
        js = probe.last(f'{NS}/joint_states')
        first = probe.get(f'{NS}/joint_command')[0]
        measured = dict(zip(js.name, js.position))
        start = np.array([measured[n] for n in first.joint_names])
        assert np.abs(np.array(first.points[0].positions) - start).max() < 0.02     # no jump
        # follow a small circle around the start pose for 3 s
        q0 = np.array(first.points[0].positions)
        T0 = model.ee_pose(q0)
        probe.wait_for_subscribers(f'{NS}/wrist_target', 1)
        t_start = time.time()
        while time.time() - t_start < 3.0:
            t = time.time() - t_start
            T = T0.copy()
            T[:3, 3] += [0.04 * math.sin(2 * t), 0.04 * (math.cos(2 * t) - 1), 0.0]
            target_pub.publish(_pose_msg(T, time.time()))
            time.sleep(1 / 30)
        cmd = probe.last(f'{NS}/joint_command')
        js = probe.last(f'{NS}/joint_states')
        measured = dict(zip(js.name, js.position))
        arm_cmd = np.array([cmd.points[0].positions[cmd.joint_names.index(n)] for n in model.arm_joints])
        arm_meas = np.array([measured[n] for n in model.arm_joints])
        assert np.abs(arm_cmd - q0[model.arm_idx]).max() > 0.01                     # it moved
        assert np.abs(arm_cmd - arm_meas).max() < 0.1                              # the sim followed
        # the sim rejected nothing of the motion node's output
        sim_diag = _diag(probe, '/sim_bridge')
        assert sim_diag is not None and sim_diag.get('rejected_total', 0) == 0
        assert motion.alive() and sim.alive()
        assert "collision world: scene relocate, robot robot0 at its base there: ['table']" in motion.output()


def test_bridge_hold_signal_holds_at_the_measured_state_and_resumes(model):
    """/<robot>/hold true (the real bridge is not forwarding): the node keeps publishing, at rest
    at the measured joint state, and ignores the wrist target; false: it follows the target again."""
    from std_msgs.msg import Bool

    from anyteleop_ros.node_common import QOS_LATCHED
    feeder = NodeProcess('anyteleop_motion', 'joint_state_feeder', name='feeder',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro', '-p', 'tau_s:=0.02'])
    motion = NodeProcess('anyteleop_motion', 'motion_node', name='motion',
                         ros_args=['-r', f'__ns:={NS}', '-p', 'robot:=ur5_allegro'])
    cmd_topic = f'{NS}/joint_command'
    with feeder, motion, TopicProbe() as probe:
        probe.subscribe(cmd_topic, JointTrajectory)
        hold = probe.publisher(f'{NS}/hold', Bool, QOS_LATCHED)
        wrist = probe.publisher(f'{NS}/wrist_target', PoseStamped)
        wait_for(lambda: probe.count(cmd_topic) >= 20, 40, 'commands', feeder, motion)
        hold.publish(Bool(data=True))
        time.sleep(1.0)
        T = model.ee_pose(model.home).copy()
        T[0, 3] += 0.08                                        # a reachable target 8 cm away
        n0 = probe.count(cmd_topic)
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:
            wrist.publish(_pose_msg(T, time.time()))
            time.sleep(1 / 30)
        held = probe.get(cmd_topic)[n0:]
        assert len(held) > 100                                 # still publishing at 120 Hz
        q = np.array([m.points[0].positions for m in held])
        v = np.array([m.points[0].velocities for m in held])
        assert np.ptp(q, axis=0).max() < 1e-3 and np.abs(v).max() < 1e-9   # at rest, not following
        hold.publish(Bool(data=False))
        n1 = probe.count(cmd_topic)
        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end:
            wrist.publish(_pose_msg(T, time.time()))
            time.sleep(1 / 30)
        moved = np.array([m.points[0].positions for m in probe.get(cmd_topic)[n1:]])
        assert np.ptp(moved, axis=0).max() > 0.02              # follows the target again
        steps = np.abs(np.diff(moved, axis=0)).max()
        assert steps < 0.05                                     # smoothly, no jump on resume

"""A trial's episode bag (learning.episode_bag): the demo graph's topics and types, messages stamped with
the sim's clock, the episode events from the sim's EpisodeTracker, and ``anyteleop export``'s code
reads it unchanged: one whole episode from its start event, state and action by joint name."""
import numpy as np
import pytest

from anyteleop_bringup import demos
from anyteleop_bringup.learning.episode_bag import TOPICS, EpisodeBag
from anyteleop_core.bag import make_typestore, read_bag, to_typestore
from anyteleop_core.interfaces import EPISODE_RUNNING, EPISODE_STOPPED, EPISODE_SUCCEEDED
from anyteleop_core.scenes import load_scene
from anyteleop_fusion.fusion import FusedHand
from anyteleop_sim_bridge.commands import TrajectoryPoint
from anyteleop_sim_bridge.simulation import Simulation
from anyteleop_sim_bridge.tasks import TaskStatus

FPS = 15.0
CYCLES = 8          # motion cycles per camera frame (120 Hz)


def fused(t):
    return FusedHand(int(round(t * 1e9)), 1, 'cam0', 'right', np.full((21, 3), 0.01), np.eye(3),
                     np.array([0.0, 0.1, 0.6]), 1, 0.9, 0, 1.0, 0.0)


def record(path, frames=6, succeed_after=None):
    """A short episode: the robot commanded to hold where it is, one operator frame and target per frame;
    from frame ``succeed_after`` the success test is reported as holding."""
    sim = Simulation(load_scene('relocate'), seed=3)
    try:
        robot = next(iter(sim.robots))
        sr = sim.robots[robot]
        bag = EpisodeBag(path, sim.task.name, success_hold_s=0.2)
        bag.start(sim, robot)
        t_start = sim.time
        q0 = sr.state()[0]
        hand = [n for n, g in zip(sr.joint_names, sr.groups) if g == 'hand']
        for f in range(frames):
            t = sim.time
            bag.operator_hand(fused(t))
            bag.targets(t, hand, np.zeros(len(hand)), np.eye(4))
            for _ in range(CYCLES):
                now = sim.time
                sim.command(robot, sr.joint_names, [TrajectoryPoint(1 / 120, q0.tolist())])
                sim.step(2)
                bag.command(now, sr.joint_names, q0, np.zeros_like(q0), np.zeros_like(q0), 1 / 120)
                forced = succeed_after is not None and f >= succeed_after
                bag.sim_state(sim, robot, task=not forced)
                if forced:
                    bag.task_status(sim.time, TaskStatus(True, 1.0, 'held'))
        end = sim.time
        bag.close(end)
        return t_start, end, list(sr.joint_names)
    finally:
        sim.close()


def test_the_bag_has_the_graph_topics_and_the_export_reads_one_whole_episode(tmp_path):
    t_start, end, names = record(tmp_path / 'bag')
    msgs = read_bag(tmp_path / 'bag')
    want = {('/robot0/' + n if n in ('joint_states', 'joint_command', 'hand_target', 'wrist_target') else
             '/operator0/' + n if n == 'operator_hand' else n) for n, *_ in TOPICS}
    assert set(msgs) == want
    js = msgs['/robot0/joint_states']
    assert len(js) == 1 + 6 * CYCLES                        # the start state, then one per motion cycle
    for ts, m in js:                                       # the bag time is the header stamp (sim clock)
        assert ts == m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec
    assert list(js[0][1].name) == names
    ht = msgs['/robot0/hand_target'][0][1]
    assert len(ht.position) == 16 and len(ht.velocity) == 0   # an empty sequence reads back (see to_typestore)
    states = [m.episode_state for _, m in msgs['/scene/task_state']]
    assert states[0] == EPISODE_RUNNING and states[-1] == EPISODE_STOPPED
    assert all(m.episode == 1 for _, m in msgs['/scene/task_state'])
    ex = demos.prepare_export([tmp_path / 'bag'])
    assert len(ex.episodes) == 1 and ex.robot == 'ur5_allegro' and ex.scene == 'relocate'
    ep = ex.episodes[0].frames
    assert not ep.success
    assert ep.requested_start == pytest.approx(t_start)
    assert ep.start - ep.requested_start < 1.0 / 15 + 1e-6  # the first operator frame: one camera frame in
    assert ex.joint_names == names
    q = ep.arrays['joint_positions']
    np.testing.assert_allclose(ep.arrays['joint_command'], np.tile(q[0], (len(q), 1)), atol=0.05)


def test_a_held_success_ends_the_episode_as_succeeded(tmp_path):
    record(tmp_path / 'bag', frames=6, succeed_after=2)
    msgs = read_bag(tmp_path / 'bag')
    states = [m.episode_state for _, m in msgs['/scene/task_state']]
    assert EPISODE_SUCCEEDED in states and EPISODE_STOPPED not in states
    ok = [ts for ts, m in msgs['/scene/task_state'] if m.success]
    done = next(ts for ts, m in msgs['/scene/task_state'] if m.episode_state == EPISODE_SUCCEEDED)
    assert (done - ok[0]) * 1e-9 == pytest.approx(0.2, abs=1.0 / 120 + 1e-6)   # held success_hold_s
    ex = demos.prepare_export([tmp_path / 'bag'])
    assert ex.episodes[0].frames.success


def test_to_typestore_keeps_every_field_of_an_rclpy_message():
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    ts = make_typestore()
    m = JointState(name=['a', 'b'], position=[1.0, 2.0])
    m.header.stamp.sec, m.header.frame_id = 7, 'base'
    back = ts.deserialize_cdr(ts.serialize_cdr(to_typestore(ts, 'sensor_msgs/msg/JointState', m),
                                               'sensor_msgs/msg/JointState'), 'sensor_msgs/msg/JointState')
    assert back.name == ['a', 'b'] and list(back.position) == [1.0, 2.0] and len(back.velocity) == 0
    assert back.header.stamp.sec == 7 and back.header.frame_id == 'base'
    tr = JointTrajectory(joint_names=['a'], points=[JointTrajectoryPoint(positions=[0.5], velocities=[0.1])])
    tr.points[0].time_from_start.nanosec = 8_333_333
    t2 = to_typestore(ts, 'trajectory_msgs/msg/JointTrajectory', tr)
    assert t2.points[0].positions.tolist() == [0.5] and t2.points[0].time_from_start.nanosec == 8_333_333

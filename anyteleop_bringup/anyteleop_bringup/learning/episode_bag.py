"""A teleoperation trial's episode as a rosbag2 bag: the topics, types and stamps the demo graph records.

:class:`EpisodeBag` is handed the trial's quantities as they happen on the simulated clock and
writes each as the message the graph's node would publish (the real message classes, filled as
the nodes fill them, the fused hand by the fusion node's own converter), CDR-serialised through
:class:`anyteleop_core.bag.BagWriter` (the recorder node's writer), the bag timestamp being the
message stamp:

=============================  ===============================  ==========================================
topic                          type                             what (publisher in the graph)
=============================  ===============================  ==========================================
``/robot0/joint_states``       sensor_msgs/msg/JointState       measured joints, every motion cycle (sim)
``/robot0/joint_command``      trajectory_msgs/JointTrajectory  each 120 Hz command (motion)
``/robot0/hand_target``        sensor_msgs/msg/JointState       hand joint targets (retargeting)
``/robot0/wrist_target``       geometry_msgs/msg/PoseStamped    wrist target, robot base frame (retargeting)
``/operator0/operator_hand``   anyteleop_msgs/msg/OperatorHand  the fused hand, capture stamp (fusion)
``/scene/object_poses``        anyteleop_msgs/msg/ObjectPoses   every other motion cycle (sim)
``/scene/task_state``          anyteleop_msgs/msg/TaskState     episode events and success (sim)
=============================  ===============================  ==========================================

The episode (``TaskState`` RUNNING, episode 1) starts at :meth:`start`, after the first joint
state and object poses, so every robot and scene stream has data from the start event; the sim's
:class:`~anyteleop_sim_bridge.episode.EpisodeTracker` turns the success test into SUCCEEDED (held
``success_hold_s``); :meth:`close` ends a still running episode as STOPPED. ``anyteleop export``
reads the bag as it reads the graph's.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from anyteleop_bringup.recorder_node import message_class
from anyteleop_core.bag import BagWriter, qos_to_rosbags
from anyteleop_core.interfaces import EPISODE_RUNNING
from anyteleop_fusion.fusion_node import fused_to_msg
from anyteleop_msgs.msg import TaskState
from anyteleop_ros.node_common import matrix_to_pose, ns_to_duration, ns_to_time
from anyteleop_sim_bridge.episode import EpisodeTracker
from anyteleop_sim_bridge.sim_node import object_poses_msg

#: (topic relative to the robot / operator namespace or absolute, type, reliable, transient local): the QoS
#: of the graph's publishers (anyteleop_ros.node_common QOS_STREAM and, for the task state, QOS_LATCHED)
TOPICS = (('joint_states', 'sensor_msgs/msg/JointState', True, False),
          ('joint_command', 'trajectory_msgs/msg/JointTrajectory', True, False),
          ('hand_target', 'sensor_msgs/msg/JointState', True, False),
          ('wrist_target', 'geometry_msgs/msg/PoseStamped', True, False),
          ('operator_hand', 'anyteleop_msgs/msg/OperatorHand', True, False),
          ('/scene/object_poses', 'anyteleop_msgs/msg/ObjectPoses', True, False),
          ('/scene/task_state', 'anyteleop_msgs/msg/TaskState', True, True))
TASK_STATE_PERIOD_S = 0.1          # the sim node's task_state_rate (10 Hz), and on every change
POSES_EVERY = 2                    # object poses at half the joint-state rate (the sim node's 60 of 120 Hz)


def stamp_msg(t: float) -> Time:
    return ns_to_time(round(t * 1e9))


class EpisodeBag:
    """Writes one episode (see the module doc) to ``path`` (a new bag directory)."""

    def __init__(self, path: str | Path, task: str, robot_ns: str = '/robot0', operator_ns: str = '/operator0',
                 storage: str = 'mcap', success_hold_s: float = 0.5, base_frame: str = 'robot0/base_link') -> None:
        self.path = Path(path)
        self.task = task
        self.base_frame = base_frame
        self.operator_id = operator_ns.strip('/')
        self.writer = BagWriter(self.path, storage)
        self.topic = {}
        for name, typename, reliable, latched in TOPICS:
            ns = operator_ns if name == 'operator_hand' else robot_ns
            topic = name if name.startswith('/') else f'{ns}/{name}'
            message_class(typename)                      # the class the graph publishes exists here
            self.writer.add_topic(topic, typename, qos_to_rosbags(reliable, latched))
            self.topic[name.rsplit('/', 1)[-1]] = topic
        self.episode = EpisodeTracker(success_hold_s)
        self._task_key = None
        self._task_t = -np.inf
        self._ticks = 0
        self.detail = ''

    def _write(self, key: str, msg, t: float) -> None:
        self.writer.write_message(self.topic[key], msg, int(round(t * 1e9)))

    def joint_states(self, t: float, names, q, v, effort) -> None:
        m = JointState()
        m.header.stamp = stamp_msg(t)
        m.name = list(names)
        m.position, m.velocity, m.effort = (np.asarray(x, dtype=float).tolist() for x in (q, v, effort))
        self._write('joint_states', m, t)

    def command(self, t: float, names, q, v, a, period_s: float) -> None:
        m = JointTrajectory()
        m.header.stamp = stamp_msg(t)
        m.joint_names = list(names)
        pt = JointTrajectoryPoint()
        pt.positions, pt.velocities, pt.accelerations = (np.asarray(x, dtype=float).tolist() for x in (q, v, a))
        pt.time_from_start = ns_to_duration(round(period_s * 1e9))
        m.points = [pt]
        self._write('joint_command', m, t)

    def targets(self, t: float, joint_names, q, T_base_wrist: np.ndarray) -> None:
        """The retargeting's output for the operator frame captured at ``t`` (both stamped ``t``)."""
        js = JointState()
        js.header.stamp = stamp_msg(t)
        js.name = list(joint_names)
        js.position = [float(x) for x in q]
        ps = PoseStamped()
        ps.header.stamp = js.header.stamp
        ps.header.frame_id = self.base_frame
        matrix_to_pose(T_base_wrist, ps.pose)
        self._write('hand_target', js, t)
        self._write('wrist_target', ps, t)

    def operator_hand(self, fused) -> None:
        """The fusion's :class:`~anyteleop_fusion.fusion.FusedHand` (stamped with its capture time)."""
        m = fused_to_msg(fused, f'{self.operator_id}/operator', self.operator_id)
        self._write('operator_hand', m, fused.stamp_ns * 1e-9)

    def object_poses(self, t: float, poses: dict) -> None:
        self._write('object_poses', object_poses_msg(poses, stamp_msg(t)), t)

    def start(self, sim, robot: str) -> None:
        """The sim's joint states and object poses now, then the episode's start event."""
        self.sim_state(sim, robot, task=False)
        self.episode.start(sim.time)
        self._task_state(sim.time, False, 0.0, '', force=True)

    def sim_state(self, sim, robot: str, task: bool = True) -> None:
        """What the sim node publishes after a physics tick: the joint states, every other tick the object
        poses, and the task state (10 Hz and on every change); all stamped with the sim's time."""
        t = sim.time
        sr = sim.robots[robot]
        self.joint_states(t, sr.joint_names, *sr.state())
        if self._ticks % POSES_EVERY == 0:
            self.object_poses(t, sim.object_poses())
        self._ticks += 1
        if task:
            self.task_status(t, sim.evaluate())

    def task_status(self, t: float, status) -> None:
        """The task's success test at ``t`` (a :class:`~anyteleop_sim_bridge.tasks.TaskStatus`)."""
        self.episode.update(t, bool(status.success))
        self.detail = status.detail
        self._task_state(t, bool(status.success), float(status.progress), status.detail)

    def _task_state(self, t: float, success: bool, progress: float, detail: str, force: bool = False) -> None:
        key = (self.episode.index, self.episode.state, success)
        if not force and key == self._task_key and t - self._task_t < TASK_STATE_PERIOD_S - 1e-9:
            return
        self._task_key, self._task_t = key, t
        m = TaskState()
        m.header.stamp = stamp_msg(t)
        m.header.frame_id = 'world'
        m.task = self.task
        m.episode = self.episode.index
        m.episode_state = self.episode.state
        m.success = success
        m.progress = progress
        m.elapsed = float(self.episode.elapsed(t))
        m.detail = detail
        self._write('task_state', m, t)

    def close(self, t: float) -> None:
        """End the episode (a running one as STOPPED) and finalise the bag."""
        if self.episode.state == EPISODE_RUNNING:
            self.episode.stop(t)
            self._task_state(t, False, 0.0, self.detail, force=True)
        self.writer.close()

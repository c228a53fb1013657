"""``anyteleop_motion joint_state_feeder``: a kinematic robot for running the motion node without a simulator.

Publishes ``joint_states`` (sensor_msgs/JointState, all joints of ``robot``)
at ``rate_hz``, starting at the robot config's home posture (or ``start``
positions), and moves each joint towards the last ``joint_command``
(trajectory_msgs/JointTrajectory, first point, by name) or
``forward_position_controller/commands`` (Float64MultiArray in ``joint_names``
order) as a first-order lag with time constant ``tau_s`` (0: exact). It checks
nothing; it stands in for the simulation bridge in graph tests and demos
without physics.
"""
from __future__ import annotations

import math
import time

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_ros.node_common import AnyteleopNode, QOS_STREAM, make_executor, run_node

from anyteleop_motion.model import RobotModel


PARAMETERS = ParameterTable('joint_state_feeder', [
    Param('robot', 'ur5_allegro', 'robot config name (config/robots/) or path'),
    Param('rate_hz', 200.0, 'joint state rate', positive=True),
    Param('tau_s', 0.0, 'time constant of the first-order lag towards the command (0: exact)', minimum=0.0),
    Param('start', [0.0], 'start positions, one per joint in the model order (else the robot config\'s home)'),
    Param('joint_names', [''], 'order of `forward_position_controller/commands`; [""] = all joints in the model '
          'order'),
])


class JointStateFeeder(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('joint_state_feeder')
        from anyteleop_core.robots import load_robot_config
        p = self.declare_table(PARAMETERS)
        robot = p['robot']
        self.rate = p['rate_hz']
        self.tau = p['tau_s']
        start = p['start']
        names = [n for n in p['joint_names'] if n]
        model = RobotModel(load_robot_config(str(robot)))
        self.names = model.joint_names
        self.q = model.home.copy()
        if len(start) == len(self.names):
            self.q = np.asarray(start, dtype=float)
        self.target = self.q.copy()
        self.fwd_idx = np.array([self.names.index(n) for n in (names or self.names)])
        self.index = {n: i for i, n in enumerate(self.names)}
        self.pub = self.create_publisher(JointState, 'joint_states', QOS_STREAM)
        self.create_subscription(JointTrajectory, 'joint_command', self.on_trajectory, QOS_STREAM)
        self.create_subscription(Float64MultiArray, 'forward_position_controller/commands', self.on_forward,
                                 QOS_STREAM)
        self.last = time.monotonic()
        self.create_timer(1.0 / self.rate, self.tick)

    def on_trajectory(self, msg: JointTrajectory) -> None:
        if not msg.points:
            return
        for n, x in zip(msg.joint_names, msg.points[0].positions):
            i = self.index.get(n)
            if i is not None and math.isfinite(x):
                self.target[i] = x

    def on_forward(self, msg: Float64MultiArray) -> None:
        if len(msg.data) == len(self.fwd_idx) and all(math.isfinite(x) for x in msg.data):
            self.target[self.fwd_idx] = msg.data

    def tick(self) -> None:
        now = time.monotonic()
        dt, self.last = now - self.last, now
        if self.tau > 0:
            self.q += (self.target - self.q) * (1.0 - math.exp(-dt / self.tau))
        else:
            self.q[:] = self.target
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(self.names)
        msg.position = self.q.tolist()
        self.pub.publish(msg)


def main(args=None) -> int:
    return run_node(JointStateFeeder, args, executor_factory=make_executor)


if __name__ == '__main__':
    raise SystemExit(main())

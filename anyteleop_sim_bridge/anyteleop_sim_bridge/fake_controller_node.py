"""``anyteleop_sim_bridge fake_ros2_control``: a stand-in ros2_control driver for tests and demos.

It reads the driver side of a real bridge config (``config/real/<name>.yaml``:
the controllers, their types and driver joint names) and behaves like the
controller manager of a real robot would, over real DDS:

* ``/<controller>/joint_trajectory`` (trajectory_msgs/JointTrajectory) for
  ``joint_trajectory`` controllers: joint names must be the controller's (any
  order, as JointTrajectoryController allows); the trajectory starts on
  receipt (header stamp 0) and is interpolated from the current position; an
  empty trajectory stops and holds;
* ``/<controller>/commands`` (std_msgs/Float64MultiArray) for
  ``forward_position`` controllers: exactly one value per controller joint, in
  the controller's order, applied at once;
* publishes ``/joint_states`` (or ``joint_states_topic``) at ``rate`` Hz in
  ``joint_order`` (default: alphabetical, like ur_robot_driver's, so a bridge
  must reorder), after ``start_delay_s``.

Malformed commands are rejected and counted (diagnostics ``rejected.<reason>``),
as the real controllers would refuse them. Every command it receives is checked,
in project units, against the position, velocity and acceleration limits the
real bridge enforces relative to the previous command of that controller
(:class:`~anyteleop_sim_bridge.real_bridge.StepMonitor`; diagnostics
``max_step_ratio.<controller>``, ``max_accel_ratio.<controller>``,
``limit_violations.<controller>``).
"""
from __future__ import annotations

import time

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_core.timing import set_realtime
from anyteleop_ros.node_common import AnyteleopNode, QOS_STREAM, DiagnosticsReporter, run_node

from anyteleop_sim_bridge.commands import points_from_msg
from anyteleop_sim_bridge.real_bridge import StepMonitor, load_real_config
from anyteleop_sim_bridge.real_node import QOS_COMMANDS


PARAMETERS = ParameterTable('fake_ros2_control', [
    Param('config', 'ur5_allegro', 'config/real/<name>.yaml: the controllers and driver joint names it serves'),
    Param('rate', 100.0, 'Hz of its joint states', positive=True),
    Param('joint_order', [''], 'joint order of its joint states; [""] = alphabetical (like ur_robot_driver: the '
          'bridge must reorder)'),
    Param('initial_positions', [0.0], 'one per `joint_order` entry, or [0.0] for zeros'),
    Param('start_delay_s', 0.0, 'publish joint states only after this long', minimum=0.0),
    Param('joint_states_topic', '/joint_states', 'where it publishes its joint states'),
    Param('realtime_priority', 0, '> 0: SCHED_FIFO priority of its executor thread (a real driver runs real-time); '
          '0 = normal scheduling', minimum=0, maximum=99),
])


class FakeControllerNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('fake_ros2_control')
        p = self.declare_table(PARAMETERS)
        config, rate, topic = p['config'], p['rate'], p['joint_states_topic']
        if p['realtime_priority'] > 0 and (error := set_realtime(p['realtime_priority'])) is not None:
            self.get_logger().warning(f'realtime_priority not granted ({error})')
        order = [s for s in p['joint_order'] if s]
        initial = p['initial_positions']
        self.start_delay = p['start_delay_s']
        cfg = load_real_config(config)
        all_joints = [j.driver for c in cfg.controllers for j in c.joints]
        self.order = order or sorted(all_joints)
        if sorted(self.order) != sorted(all_joints):
            raise ValueError(f'joint_order {self.order} must list exactly the driver joints {all_joints}')
        self.index = {n: i for i, n in enumerate(self.order)}
        self.q = np.zeros(len(self.order))
        if len(initial) == len(self.order):
            self.q[:] = initial
        elif initial not in ([0.0], []):
            raise ValueError(f'initial_positions needs {len(self.order)} values (joint_order), got {len(initial)}')
        self.diag = DiagnosticsReporter(self, 'fake_driver')
        self.received: dict[str, int] = {c.name: 0 for c in cfg.controllers}
        self.monitors: dict[str, StepMonitor] = {}
        self._maps: dict[str, tuple] = {}
        for c in cfg.controllers:
            k = [cfg.joint_names.index(j.project) for j in c.joints]
            self.monitors[c.name] = StepMonitor(cfg.lower[k], cfg.upper[k], cfg.v_max[k], cfg.a_max[k], cfg.period)
            self._maps[c.name] = (np.array([j.scale for j in c.joints]), np.array([j.offset for j in c.joints]))
        self._traj: dict[str, tuple] = {}
        for c in cfg.controllers:
            if c.type == 'joint_trajectory':
                self.create_subscription(JointTrajectory, c.topic,
                                         lambda m, c=c: self.on_trajectory(c, m), QOS_COMMANDS)
            else:
                self.create_subscription(Float64MultiArray, c.topic,
                                         lambda m, c=c: self.on_forward(c, m), QOS_COMMANDS)
        self.pub = self.create_publisher(JointState, topic, QOS_STREAM)
        self._t0 = time.monotonic()
        self.create_timer(1.0 / rate, self.tick)

    def on_trajectory(self, c, msg: JointTrajectory) -> None:
        names = list(msg.joint_names)
        if not msg.points:
            self._traj.pop(c.name, None)         # empty trajectory: stop, hold where we are
            self.received[c.name] += 1
            return
        if sorted(names) != sorted(c.driver_names):
            self.diag.reject('wrong_joints', f'{c.name}: got {names}, controller has {c.driver_names}')
            return
        pts = points_from_msg(msg)
        if any(len(p.positions) != len(names) for p in pts):
            self.diag.reject('wrong_length', f'{c.name}: positions do not match joint_names')
            return
        idx = np.array([self.index[n] for n in names])
        times = np.array([p.time_from_start for p in pts])
        pos = np.array([p.positions for p in pts])
        self._traj[c.name] = (idx, time.monotonic(), self.q[idx].copy(), times, pos)
        self.received[c.name] += 1
        order = [names.index(n) for n in c.driver_names]
        self._monitor(c, pos[0][order])

    def _monitor(self, c, driver_positions) -> None:
        scale, offset = self._maps[c.name]
        self.monitors[c.name].add((np.asarray(driver_positions, dtype=float) - offset) / scale)

    def on_forward(self, c, msg: Float64MultiArray) -> None:
        if len(msg.data) != len(c.joints):
            self.diag.reject('wrong_length', f'{c.name}: {len(msg.data)} values for {len(c.joints)} joints')
            return
        idx = np.array([self.index[n] for n in c.driver_names])
        self.q[idx] = np.asarray(msg.data, dtype=float)
        self.received[c.name] += 1
        self._monitor(c, msg.data)

    def tick(self) -> None:
        now = time.monotonic()
        for idx, t_start, q0, times, pos in self._traj.values():
            t = now - t_start
            if t >= times[-1]:
                self.q[idx] = pos[-1]
            elif t < times[0]:
                a = t / times[0] if times[0] > 0 else 1.0
                self.q[idx] = q0 + a * (pos[0] - q0)
            else:
                k = int(np.searchsorted(times, t, side='right')) - 1
                a = (t - times[k]) / max(times[k + 1] - times[k], 1e-9)
                self.q[idx] = pos[k] + a * (pos[k + 1] - pos[k])
        if now - self._t0 < self.start_delay:
            return
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(self.order)
        msg.position = self.q.tolist()
        msg.velocity = [0.0] * len(self.order)
        self.pub.publish(msg)
        self.diag.tick()
        for name, n in self.received.items():
            self.diag.set(f'received.{name}', n)
            m = self.monitors[name]
            self.diag.set(f'max_step_ratio.{name}', m.max_step_ratio)
            self.diag.set(f'max_accel_ratio.{name}', m.max_accel_ratio)
            self.diag.set(f'limit_violations.{name}', m.violations)


def main(args=None) -> int:
    return run_node(FakeControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

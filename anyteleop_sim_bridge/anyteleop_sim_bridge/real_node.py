"""``anyteleop_sim_bridge real_bridge``: the motion node's commands onto a real robot's ros2_control drivers.

In the robot's namespace (``/<robot>``):

* subscribes ``joint_command`` (trajectory_msgs/JointTrajectory, project joint
  names) and the driver's joint states (``joint_states_topics`` of the config,
  driver joint names, default ``/joint_states``);
* publishes, per controller of the config, ``/<controller>/joint_trajectory``
  (trajectory_msgs/JointTrajectory, driver names and order) or
  ``/<controller>/commands`` (std_msgs/Float64MultiArray, driver order);
* publishes ``joint_states`` (sensor_msgs/JointState, project names and units,
  converted from the driver's) for the motion node;
* publishes ``hold`` (std_msgs/Bool, latched): True while the bridge is not
  forwarding (no or stale driver joint states, no or stale commands, or not yet
  ``resume_after`` s of fresh commands since). The bridge then brakes the robot
  to rest along its limits and holds; a motion node holds its output at the
  measured joint state and keeps publishing, and forwarding resumes once its
  commands have been fresh for ``resume_after`` s (while holding, a command
  farther than ``max_deviation`` from the measured state is refused).

Every command is validated (names, lengths, NaN: rejected and counted),
clamped to the limits (counted ``clamped_total``) and refused until the driver's
joint states of every mapped joint have arrived (``rejected.no_driver_state``)
or while they are stale (``rejected.stale_driver_state``). A command whose
header stamp is older than ``command_timeout`` is dropped (``rejected.stale_command``),
one stamped more than :data:`anyteleop_core.timing.FUTURE_TOLERANCE_S` ahead of
the bridge's clock too (``rejected.stamp_in_future``). What is forwarded is the
command's first point after :class:`~anyteleop_sim_bridge.real_bridge.CommandLimiter`
(position, velocity and acceleration limits relative to the previous command
sent; ``limited_total`` counts the commands it changed). When the bridge stops
forwarding (commands older than ``command_timeout``: an upstream node died or
stalls), it sends braking commands at ``watchdog_rate`` until the limiter is at
rest, then each trajectory controller receives one empty JointTrajectory
(ros2_control: stop and hold the current position).
"""
from __future__ import annotations

import time

from rclpy.qos import QoSProfile
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_core.timing import set_realtime, stamp_in_future
from anyteleop_ros.node_common import (AnyteleopNode, QOS_LATCHED, QOS_STREAM, DiagnosticsReporter, ns_to_duration,
                                           run_node, stamp_to_sec)

from anyteleop_sim_bridge.commands import Rejection, points_from_msg
from anyteleop_sim_bridge.real_bridge import CommandForwarder, DriverState, Watchdog, load_real_config


#: the controllers' commands: reliable, and a history deep enough that a reader stalled (load, a paused
#: driver) for several seconds of 120 Hz commands loses none (a lost command would be a double step)
QOS_COMMANDS = QoSProfile(depth=1000, reliability=QOS_STREAM.reliability, durability=QOS_STREAM.durability,
                          history=QOS_STREAM.history)


PARAMETERS = ParameterTable('real_bridge', [
    Param('config', 'ur5_allegro', 'joint maps, controllers, timeouts and limits: config/real/<name>.yaml or a '
          'path'),
    Param('robot', '', 'overrides the config\'s robot (config/robots/<name>.yaml); "" = the config\'s'),
    Param('watchdog_rate', 120.0, 'Hz of the stale-command / stale-state check and of the braking commands',
          positive=True),
    Param('realtime_priority', 20, '> 0: SCHED_FIFO priority of the executor thread (commands, watchdog, '
          'braking); needs CAP_SYS_NICE, else a warning; 0 = normal scheduling', minimum=0, maximum=99),
])


class RealBridgeNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('real_bridge')
        p = self.declare_table(PARAMETERS)
        config, robot, watchdog_rate = p['config'], p['robot'], p['watchdog_rate']
        self.cfg = load_real_config(config, robot_override=robot or None)
        if p['realtime_priority'] > 0:
            error = set_realtime(p['realtime_priority'])
            if error is not None:
                self.get_logger().warning(f'realtime_priority {p["realtime_priority"]} not granted ({error}); '
                                          f'running with the default scheduler')
        self.state = DriverState(self.cfg)
        self.forwarder = CommandForwarder(self.cfg)
        self.watchdog = Watchdog(self.cfg.command_timeout, self.cfg.state_timeout, self.cfg.resume_after)
        self.diag = DiagnosticsReporter(self, 'bridge')
        self.pubs = {}
        for c in self.cfg.controllers:
            kind = JointTrajectory if c.type == 'joint_trajectory' else Float64MultiArray
            self.pubs[c.name] = self.create_publisher(kind, c.topic, QOS_COMMANDS)
        self.js_pub = self.create_publisher(JointState, 'joint_states', QOS_STREAM)
        self.hold_pub = self.create_publisher(Bool, 'hold', QOS_LATCHED)
        for topic in self.cfg.joint_states_topics:
            self.create_subscription(JointState, topic, self.on_driver_state, QOS_STREAM)
        self.create_subscription(JointTrajectory, 'joint_command', self.on_command, QOS_STREAM)
        self.create_timer(1.0 / watchdog_rate, self.check)
        self._holding: bool | None = None
        self._forwarding = False
        self._braking = False
        self.sent = 0
        self.braking_sent = 0
        self.check()
        self.get_logger().info(
            f'robot {self.cfg.robot}: controllers '
            + ', '.join(f'{c.name} ({c.type}, {len(c.joints)} joints -> {c.topic})' for c in self.cfg.controllers)
            + f'; driver joint states from {self.cfg.joint_states_topics}')

    # ------------------------------------------------------------------ driver side
    def on_driver_state(self, msg: JointState) -> None:
        reason = self.state.update(list(msg.name), list(msg.position), list(msg.velocity), time.monotonic())
        if reason:
            self.diag.reject(reason, f'driver joint state with {len(msg.name)} names, '
                                     f'{len(msg.position)} positions')
            return
        names, pos, vel = self.forwarder.project_state(self.state)
        out = JointState()
        out.header.stamp = msg.header.stamp if (msg.header.stamp.sec or msg.header.stamp.nanosec) \
            else self.get_clock().now().to_msg()
        out.name, out.position, out.velocity = names, pos, vel
        self.js_pub.publish(out)

    # ------------------------------------------------------------------ commands
    def on_command(self, msg: JointTrajectory) -> None:
        t0 = time.perf_counter()
        now = time.monotonic()
        stamp = msg.header.stamp
        if stamp.sec or stamp.nanosec:
            clock = self.get_clock().now().nanoseconds * 1e-9
            ahead = stamp_in_future(stamp_to_sec(stamp), clock)
            if ahead is not None:
                self.diag.reject('stamp_in_future', f'command stamped {ahead:.3f} s ahead of the clock')
                return
            age = clock - stamp_to_sec(stamp)
            if age > self.cfg.command_timeout:
                self.diag.reject('stale_command', f'command stamped {age:.3f} s ago')
                return
        if not self.state.complete():
            self.diag.reject('no_driver_state', 'no joint states from the driver yet: not forwarding')
            return
        if self.state.age(now) > self.cfg.state_timeout:
            self.diag.reject('stale_driver_state', f'driver joint states {self.state.age(now):.2f} s old')
            return
        parsed = self.forwarder.check(list(msg.joint_names), points_from_msg(msg), self.state,
                                      resuming=self.watchdog.holding)
        if isinstance(parsed, Rejection):
            self.diag.reject(parsed.reason, parsed.detail)
            return
        self.watchdog.command_received(now)
        if self.watchdog.reason_to_hold(now, self.state) is not None:
            self.check(brake=False)         # holding (or not resumed yet): the timer brakes
            return
        self.publish(self.forwarder.forward(parsed, self.state))
        self.sent += 1
        self.diag.set('clamped_total', self.forwarder.clamped_total)
        self.diag.set('limited_total', self.forwarder.limiter.limited_total)
        self.diag.set('forwarded_total', self.sent)
        self.diag.tick(proc_ms=(time.perf_counter() - t0) * 1e3, input_stamp=stamp if stamp.sec else None)
        if self._holding:
            self.check(brake=False)

    def publish(self, outputs) -> None:
        for out in outputs:
            c = out.controller
            if c.type == 'joint_trajectory':
                m = JointTrajectory()
                m.joint_names = c.driver_names
                for k in range(len(out.times)):
                    pt = JointTrajectoryPoint()
                    pt.positions = out.positions[k].tolist()
                    if out.velocities is not None:
                        pt.velocities = out.velocities[k].tolist()
                    pt.time_from_start = ns_to_duration(round(out.times[k] * 1e9))
                    m.points.append(pt)
            else:
                m = Float64MultiArray()
                m.data = out.positions[0].tolist()
            self.pubs[c.name].publish(m)

    # ------------------------------------------------------------------ watchdog
    def check(self, brake: bool = True) -> None:
        """The watchdog (timer, ``watchdog_rate``): hold state, and with ``brake`` one braking step."""
        reason = self.watchdog.reason_to_hold(time.monotonic(), self.state)
        holding = reason is not None
        if holding and self._forwarding:
            self._forwarding = False
            self._braking = True
            self.get_logger().warning(f'holding: {reason}: braking to a stop')
        elif not holding:
            self._forwarding = True
            self._braking = False
        if self._braking and brake:
            out = self.forwarder.brake()
            if out is not None:
                self.publish(out)
                self.braking_sent += 1
            else:
                # at rest: stop the trajectory controllers (ros2_control holds the current position)
                for c in self.cfg.controllers:
                    if c.type == 'joint_trajectory':
                        m = JointTrajectory()
                        m.joint_names = c.driver_names
                        self.pubs[c.name].publish(m)
                self._braking = False
        if holding != self._holding:
            self._holding = holding
            self.hold_pub.publish(Bool(data=holding))
        self.diag.set('hold', str(holding).lower())
        self.diag.set('hold_reason', reason or '')
        self.diag.set('holds_total', self.watchdog.holds)
        self.diag.set('braking_sent', self.braking_sent)
        if holding:
            self.diag.set_level(DiagnosticStatus.WARN, f'holding: {reason}')
        else:
            self.diag.set_level(DiagnosticStatus.OK, 'forwarding')


def main(args=None) -> int:
    return run_node(RealBridgeNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

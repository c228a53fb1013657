"""``anyteleop_motion motion_node``: collision-aware 120 Hz arm + hand commands for one robot.

In the robot's namespace (``/<robot>``):

* subscribes ``wrist_target`` (geometry_msgs/PoseStamped, frame = the robot
  base link, optionally prefixed ``<ns>/``; the pose of the hand root link),
  ``hand_target`` (sensor_msgs/JointState, hand joints by name),
  ``joint_states`` (sensor_msgs/JointState; the first complete one starts the
  node, later ones are compared with the command; none for
  ``motion.safety.state_timeout_s`` of the robot config -> mode ``stale_state``:
  brake to a hold on the last command, resume from the measured state when
  they return);
* publishes ``joint_command`` (trajectory_msgs/JointTrajectory, all joints,
  one point one cycle ahead with positions, velocities, accelerations) or, with
  ``output_format: forward_position``, ``forward_position_controller/commands``
  (std_msgs/Float64MultiArray in the order of ``joint_names``), at ``rate_hz``.

The control loop runs in its own thread on absolute deadlines (a late cycle
runs at once, so the average rate holds); the ROS executor only stores inputs.
All the logic is in :class:`anyteleop_motion.generator.MotionGenerator`.

Every input stamped more than :data:`anyteleop_core.timing.FUTURE_TOLERANCE_S`
ahead of the node's clock is rejected and never remembered
(``rejected.stamp_in_future``, ``rejected.hand_stamp_in_future``,
``rejected.joint_states_stamp_in_future``); wrist and hand targets are ordered
against the last accepted stamp (``out_of_order``).
"""
from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from anyteleop_ros.node_common import (AnyteleopNode, QOS_LATCHED, QOS_STREAM, DiagnosticsReporter, make_executor,
                                           ns_to_duration, run_node, stamp_to_sec)
from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_core.robots import is_robot_frame
from anyteleop_core.stats import RollingStats
from anyteleop_core.timing import set_realtime, stamp_in_future

from anyteleop_motion.generator import DEVIATION, STALE_STATE, MotionGenerator
from anyteleop_motion.targets import TargetRejected

OUTPUT_FORMATS = ('trajectory', 'forward_position')

PARAMETERS = ParameterTable('motion_node', [
    Param('robot', 'ur5_allegro', 'a name from config/robots/ or a path to a robot config YAML (limits, collision '
          'settings, workspace and safety timeouts are its `motion:` section)'),
    Param('scene', '', 'the scene the robot stands in (config/scenes/<name>.yaml or a path): its static geometry '
          '(table, fixed objects) is the collision world; "" = self-collision only'),
    Param('scene_robot', '', "the robot's slot in the scene; \"\" = this node's namespace (robot0, ...)"),
    Param('output_format', 'trajectory', '`trajectory` (joint_command) or `forward_position` '
          '(forward_position_controller/commands)', choices=OUTPUT_FORMATS),
    Param('rate_hz', 0.0, 'command rate (Hz); 0 = motion.rate_hz of the robot config', minimum=0.0),
    Param('joint_names', [''], 'forward_position order; [""] = all joints in the model order'),
    Param('diagnostics_period_s', 1.0, 'period of the diagnostics report (s)', positive=True),
    Param('realtime_priority', 20, '> 0: SCHED_FIFO priority of the control loop thread (executor: one lower); '
          'needs CAP_SYS_NICE, else a warning; 0 = normal scheduling', minimum=0, maximum=99),
    Param('max_catchup_s', 0.1, 'a loop later than this drops the missed cycles instead of catching up (s)',
          positive=True),
])


class MotionNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('motion_node')
        p = self.declare_table(PARAMETERS)
        robot = p['robot']
        self.output_format = p['output_format']
        rate = p['rate_hz']
        names = list(p['joint_names'])
        self.diag_period = p['diagnostics_period_s']
        self.rt_priority = p['realtime_priority']
        self.max_catchup_s = p['max_catchup_s']
        scene = p['scene']
        scene_robot = p['scene_robot'] or self.get_namespace().strip('/')
        self.gen = MotionGenerator(str(robot), rate_hz=rate if rate > 0 else None, scene=scene or None,
                                   scene_robot=scene_robot)
        if scene:
            self.get_logger().info(f'collision world: scene {scene}, robot {scene_robot} at its base there: '
                                   f'{[o.name for o in self.gen.obstacles]}')
        else:
            self.get_logger().warning('no scene (parameter scene): no environment obstacles, '
                                      'only self-collision is checked')
        self.period = self.gen.dt
        self.joint_names = self.gen.joint_names
        names = [n for n in names if n]
        unknown = sorted(set(names) - set(self.joint_names))
        if unknown:
            raise ValueError(f'parameter joint_names: unknown joints {unknown}; robot {robot} has {self.joint_names}')
        self.out_names = names or list(self.joint_names)
        self.out_idx = np.array([self.joint_names.index(n) for n in self.out_names])
        self.base_link = self.gen.robot.cfg.base_link

        self.lock = threading.Lock()
        self.measured = np.full(len(self.joint_names), np.nan)
        self.index = {n: i for i, n in enumerate(self.joint_names)}

        self.diag = DiagnosticsReporter(self, 'motion', period_s=self.diag_period)
        self.target_to_command = RollingStats()
        self.target_wait = RollingStats()
        self.overruns = 0
        self.skipped = 0
        if self.output_format == 'trajectory':
            self.pub = self.create_publisher(JointTrajectory, 'joint_command', QOS_STREAM)
        else:
            self.pub = self.create_publisher(Float64MultiArray, 'forward_position_controller/commands', QOS_STREAM)
        self.create_subscription(PoseStamped, 'wrist_target', self.on_wrist_target, QOS_STREAM)
        self.create_subscription(JointState, 'hand_target', self.on_hand_target, QOS_STREAM)
        self.create_subscription(JointState, 'joint_states', self.on_joint_states, QOS_STREAM)
        # the real bridge's hold signal: true = it is not forwarding; hold at the measured state
        self.hold = False
        self.create_subscription(Bool, 'hold', self.on_hold, QOS_LATCHED)
        self.create_timer(self.diag_period, self.update_diagnostics)

        self.get_logger().info(f'{self.gen.robot.summary()}; {self.gen.collision.summary()}; '
                               f'{1.0 / self.period:.1f} Hz, output {self.output_format}; '
                               f'waiting for joint_states')
        if self.gen.collision.auto_allowed:
            self.get_logger().info(f'pairs closer than the margin at home, not checked: '
                                   f'{self.gen.collision.auto_allowed}')
        # the executor thread holds the GIL while it handles a message: a 1 ms switch interval
        # (default 5 ms) bounds how long the control loop waits for it
        sys.setswitchinterval(0.001)
        if self.rt_priority > 0:
            # the executor thread too (one step lower): a real-time loop waiting for the GIL held by
            # a preempted normal thread would inherit its preemption (priority inversion)
            self._set_fifo(max(1, self.rt_priority - 1), 'executor thread')
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.loop, name='motion_loop', daemon=True)
        self._thread.start()

    def _set_fifo(self, priority: int, what: str) -> None:
        error = set_realtime(priority)                      # the calling thread
        if error is None:
            self.get_logger().info(f'{what} runs with SCHED_FIFO priority {priority}')
        else:
            self.get_logger().warning(f'realtime_priority {priority} not granted for the {what} ({error}); '
                                      f'running with the default scheduler')

    # ------------------------------------------------------------------ inputs
    def on_wrist_target(self, msg: PoseStamped) -> None:
        frame = msg.header.frame_id
        if not is_robot_frame(frame, self.get_namespace(), self.base_link):
            self.diag.reject('wrong_frame', f'frame {frame!r}, expected {self.base_link!r}')
            return
        p, q = msg.pose.position, msg.pose.orientation
        now = time.time()
        try:
            with self.lock:
                self.gen.set_wrist_target((p.x, p.y, p.z), (q.x, q.y, q.z, q.w), stamp_to_sec(msg.header.stamp), now)
        except TargetRejected as e:
            self.diag.reject(e.reason, e.detail)

    def on_hand_target(self, msg: JointState) -> None:
        try:
            with self.lock:
                self.gen.set_hand_target(msg.name, msg.position, time.time(), stamp_to_sec(msg.header.stamp))
        except TargetRejected as e:
            self.diag.reject(f'hand_{e.reason}', e.detail)

    def on_hold(self, msg: Bool) -> None:
        if bool(msg.data) != self.hold:
            self.hold = bool(msg.data)
            self.get_logger().warning('bridge holds the robot: commanding the measured state' if self.hold
                                      else 'bridge forwards again: resuming from the measured state')

    def on_joint_states(self, msg: JointState) -> None:
        if len(msg.name) != len(msg.position):
            self.diag.reject('joint_states_malformed', f'{len(msg.name)} names, {len(msg.position)} positions')
            return
        pos = np.asarray(msg.position, dtype=float)
        if not np.all(np.isfinite(pos)):
            self.diag.reject('joint_states_non_finite', 'NaN/inf position')
            return
        now = time.time()
        ahead = stamp_in_future(stamp_to_sec(msg.header.stamp), now)
        if ahead is not None:
            self.diag.reject('joint_states_stamp_in_future', f'stamp {ahead:.3f} s ahead of the clock')
            return
        for n, x in zip(msg.name, pos):
            i = self.index.get(n)
            if i is not None:
                self.measured[i] = x
        if np.isnan(self.measured).any():
            return
        with self.lock:
            if not self.gen.started:
                self.gen.start(self.measured)
                self.get_logger().info('first complete joint state received: commanding from it')
            else:
                was = self.gen.deviation.deviating
                now_dev = self.gen.set_measured(self.measured, now)
                if now_dev and not was:
                    self.get_logger().error(
                        f'joint state far from the command ({self.gen.deviation.worst_joint}: '
                        f'{self.gen.deviation.worst:.3f}): stopping and holding')
                elif was and not now_dev:
                    self.get_logger().info('joint state back near the command: resuming')

    # ------------------------------------------------------------------ control loop
    def loop(self) -> None:
        if self.rt_priority > 0:
            self._set_fifo(self.rt_priority, 'control loop')
        deadline = time.monotonic()
        while not self._stop.is_set():
            deadline += self.period
            delay = deadline - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -self.max_catchup_s:         # far behind (machine stalled): drop, re-phase
                self.skipped += int(-delay / self.period)
                deadline = time.monotonic()
            # (a cycle that is late by less than max_catchup_s runs at once: the average rate holds)
            if self._stop.is_set():
                break
            try:
                self.cycle()
            except Exception as e:  # noqa: BLE001 - a cycle error must not kill the loop; it is reported
                self.diag.reject('cycle_error', f'{type(e).__name__}: {e}')

    def cycle(self) -> None:
        t0 = time.perf_counter()
        with self.lock:
            if not self.gen.started:
                return
            now = time.time()
            if self.hold:
                # restart at rest at the measured state each cycle: no extrapolation, no jump on resume
                if not np.isnan(self.measured).any():
                    self.gen.start(self.measured)
                cmd = None
                s = self.gen.state
            else:
                was = self.gen.mode
                cmd = self.gen.step(now)
                s = cmd.state
                if (cmd.mode == STALE_STATE) != (was == STALE_STATE):
                    self.get_logger().warning(
                        f'joint states stale (none for {self.gen.motion.safety.state_timeout_s} s): braking to a '
                        f'hold' if cmd.mode == STALE_STATE else 'joint states back: resuming from the measured state')
        if not (np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.v)) and np.all(np.isfinite(s.a))):
            self.diag.reject('non_finite_command', 'generator produced a non-finite state: not published')
            return
        stamp = self.get_clock().now().to_msg()
        if self.output_format == 'trajectory':
            msg = JointTrajectory()
            msg.header.stamp = stamp
            msg.joint_names = list(self.joint_names)
            pt = JointTrajectoryPoint()
            pt.positions = s.q.tolist()
            pt.velocities = s.v.tolist()
            pt.accelerations = s.a.tolist()
            pt.time_from_start = ns_to_duration(round(self.period * 1e9))
            msg.points = [pt]
        else:
            msg = Float64MultiArray()
            msg.data = s.q[self.out_idx].tolist()
        self.pub.publish(msg)
        proc_ms = (time.perf_counter() - t0) * 1e3
        if proc_ms > self.period * 1e3:
            self.overruns += 1
        self.diag.tick(proc_ms)
        pub_wall = time.time()
        if cmd is not None and cmd.target is not None:
            self.diag.input_age.add((pub_wall - cmd.target.stamp) * 1e3)
            if cmd.new_target:
                self.target_to_command.add((pub_wall - cmd.target.stamp) * 1e3)
                self.target_wait.add((pub_wall - cmd.target.received) * 1e3)

    # ------------------------------------------------------------------ diagnostics
    def update_diagnostics(self) -> None:
        g = self.gen
        d = self.diag
        if not g.started:
            d.set_level(DiagnosticStatus.WARN, 'waiting for a complete joint_states message')
        elif g.mode == STALE_STATE:
            d.set_level(DiagnosticStatus.ERROR, f'holding: no joint states for '
                                                f'{g.motion.safety.state_timeout_s} s')
        elif g.mode == DEVIATION:
            d.set_level(DiagnosticStatus.ERROR, f'holding: joint state far from the command '
                                                f'({g.deviation.worst_joint}: {g.deviation.worst:.3f})')
        else:
            d.set_level(DiagnosticStatus.OK, g.mode)
        d.set('mode', 'bridge_hold' if self.hold else g.mode)
        for key, stats in (('target_to_command_ms', self.target_to_command), ('target_wait_ms', self.target_wait)):
            sm = stats.summary()
            if sm['n']:
                d.set(f'{key}_median', float(sm['median']))
                d.set(f'{key}_p99', float(sm['p99']))
        st = g.filter.stats
        d.set('filter_accepted', st.accepted)
        d.set('filter_rejected', st.rejected_total)
        for reason, n in st.rejected.items():
            d.set(f'filter_rejected.{reason}', n)
        d.set('qp_failures', g.qp_failures)
        d.set('qp_relaxed', g.qp_relaxed)
        d.set('targets_clamped', g.wrist_gate.clamped_count)
        d.set('stale_state_stops', g.stale_stops)
        d.set('cycle_overruns', self.overruns)
        d.set('cycles_skipped', self.skipped)
        if g.started and math.isfinite(g.last_min_distance):
            d.set('min_distance_m', float(g.last_min_distance))
        if g.hand_gate.ignored_names:
            d.set('hand_target_ignored_names', ','.join(sorted(g.hand_gate.ignored_names)))

    def on_shutdown(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        if not self._thread.is_alive():
            self.gen = None         # release the native objects before the interpreter finalises


def main(args=None) -> int:
    return run_node(MotionNode, args, executor_factory=make_executor)


if __name__ == '__main__':
    raise SystemExit(main())

"""``anyteleop_sim_bridge sim_bridge``: the pybullet simulation of a task scene on ROS 2.

For each robot ``<r>`` of the scene (names relative to the node's namespace,
so ``/<r>/...`` when the node runs in ``/``):

* subscribes ``<r>/joint_command`` (trajectory_msgs/JointTrajectory, the
  motion node's output: joint names and one or more points; a subset of the
  robot's joints is allowed). Malformed commands are rejected and counted
  (``rejected.<reason>``: unknown_joint, duplicate_joint, wrong_length,
  non_finite, bad_time, no_points, no_joints); out-of-limit positions are
  clamped and counted (``clamped_total``). The header stamp places the
  trajectory in time (0 = now), as ros2_control's JointTrajectoryController does;
  a stamp more than :data:`anyteleop_core.timing.FUTURE_TOLERANCE_S` ahead of the
  node's clock is rejected (``rejected.stamp_in_future``). When commands stop,
  the robot holds the last commanded position (past a trajectory's last point
  its target stays there at zero velocity). The motors never aim outside the
  joint limits, and a joint pushed past one (finger contacts) is put back on it
  (counted ``limit_resets``).
* publishes ``<r>/joint_states`` (sensor_msgs/JointState: position, velocity,
  effort of every movable joint, URDF order) every ``round(physics_rate /
  joint_states_rate)`` physics steps (240 / 2 = 120 Hz by default).

Scene-wide (``scene/...``): ``scene/object_poses`` (anyteleop_msgs/ObjectPoses,
frame ``world``), ``scene/task_state`` (anyteleop_msgs/TaskState, latched, at
``task_state_rate`` and on every change), std_srvs/Trigger services
``scene/reset``, ``scene/start_episode``, ``scene/stop_episode``, and with
``camera_enabled`` a rendered ``scene/camera/color/image_raw`` (+ camera_info).

Physics runs in its own thread, real-time paced (``real_time: true``) or as
fast as it can (``real_time: false``); the executor thread only converts
messages and calls the simulation under a lock.
"""
from __future__ import annotations

import math
import threading
import time
from collections import deque

import numpy as np
from geometry_msgs.msg import Pose
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_core.timing import stamp_in_future
from anyteleop_core.transforms import canonical_quat
from anyteleop_ros.node_common import (AnyteleopNode, QOS_LATCHED, QOS_STREAM, DiagnosticsReporter, make_executor,
                                           run_node, stamp_to_sec)
from anyteleop_core.scenes import load_scene, override_robots
from anyteleop_core.stats import RollingStats
from anyteleop_msgs.msg import ObjectPoses, TaskState

from anyteleop_sim_bridge.commands import Rejection, points_from_msg
from anyteleop_sim_bridge.episode import STATE_NAMES, EpisodeTracker
from anyteleop_sim_bridge.simulation import Simulation



def object_poses_msg(poses: dict, stamp) -> ObjectPoses:
    """``/scene/object_poses`` for the sim's ``{name: (xyz, quat xyzw)}`` at ``stamp`` (a Time message): world
    frame, each quaternion unit with w >= 0; an object whose pose is not finite is left out."""
    msg = ObjectPoses()
    msg.header.stamp = stamp
    msg.header.frame_id = 'world'
    for name, (p, q) in poses.items():
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            continue
        msg.names.append(name)
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
        pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = (
            float(v) for v in canonical_quat(q))
        msg.poses.append(pose)
    return msg

class PacedClock:
    """Maps simulation time to wall time for real-time pacing; re-anchors after a long stall."""

    def __init__(self, sim_time: float, max_lag_s: float = 0.1) -> None:
        self.max_lag_s = max_lag_s
        self.overruns = 0
        self.anchor(sim_time)

    def anchor(self, sim_time: float) -> None:
        self._wall0 = time.monotonic()
        self._sim0 = sim_time

    def wait(self, sim_time: float) -> None:
        """Sleep until wall time catches up with ``sim_time``; count and re-anchor when far behind."""
        due = self._wall0 + (sim_time - self._sim0)
        now = time.monotonic()
        if due > now:
            time.sleep(due - now)
        elif now - due > self.max_lag_s:
            self.overruns += 1
            self.anchor(sim_time)


PARAMETERS = ParameterTable('sim_bridge', [
    Param('scene', 'relocate', 'the scene: config/scenes/<name>.yaml or a path'),
    Param('robots', [''], 'robot overrides `"<robot name>:<robot config>"` (e.g. `robot0:xarm7_allegro`); [""] = '
          'the scene\'s robots'),
    Param('seed', 0, 'randomisation seed of the initial states'),
    Param('real_time', True, 'pace physics to the wall clock; false = as fast as possible'),
    Param('joint_states_rate', 120.0, 'Hz: joint states every `round(physics rate / this)` steps (240 / 120 = 2)',
          positive=True),
    Param('object_poses_rate', 60.0, 'Hz (rounded to a divisor of the joint-state rate)', positive=True),
    Param('task_state_rate', 10.0, 'Hz, and on every change (latched topic)', positive=True),
    Param('reset_randomize', True, '`scene/reset` draws a new random initial state (false: the first one again)'),
    Param('success_hold_s', 0.5, 'the success test must hold this long to end an episode as succeeded',
          minimum=0.0),
    Param('gui', False, 'pybullet GUI (needs a display)'),
    Param('camera_enabled', False, 'render `scene/camera/color/image_raw` (TINY renderer, CPU)'),
    Param('camera_rate', 10.0, 'scene camera Hz', positive=True),
    Param('camera_width', 320, 'scene camera image width (px)', positive=True),
    Param('camera_height', 240, 'scene camera image height (px)', positive=True),
    Param('camera_eye', [1.3, 0.0, 0.7], 'scene camera position (world, m)'),
    Param('camera_target', [0.4, 0.0, 0.1], 'point the scene camera looks at (world, m)'),
    Param('camera_fov_deg', 60.0, 'scene camera vertical field of view', positive=True, maximum=180.0),
])


class SimBridgeNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('sim_bridge')
        p = self.declare_table(PARAMETERS)
        scene = p['scene']
        robot_overrides = [e for e in p['robots'] if e.strip()]
        self.seed = p['seed']
        self.real_time = p['real_time']
        js_rate = p['joint_states_rate']
        poses_rate = p['object_poses_rate']
        task_rate = p['task_state_rate']
        self.reset_randomize = p['reset_randomize']
        success_hold = p['success_hold_s']
        gui = p['gui']
        self.camera_enabled = p['camera_enabled']
        cam_rate = p['camera_rate']
        self.cam_size = (p['camera_width'], p['camera_height'])
        self.cam_eye = p['camera_eye']
        self.cam_target = p['camera_target']
        self.cam_fov = p['camera_fov_deg']

        spec = load_scene(scene)
        if robot_overrides:
            spec = override_robots(spec, robot_overrides)
        self.sim = Simulation(spec, seed=self.seed, gui=gui)
        self.lock = threading.Lock()
        rate = self.sim.spec.physics.rate_hz
        self.steps_per_tick = max(1, int(round(rate / js_rate)))
        self.pose_every = max(1, int(round(js_rate / poses_rate)))
        self.task_every = max(1, int(round(js_rate / task_rate)))
        self.episode = EpisodeTracker(success_hold)
        self.diag = DiagnosticsReporter(self, 'sim')
        self.step_ms = RollingStats(1000)
        self.clamped = 0

        self.js_pubs = {}
        self._js_msgs = {}
        for name, robot in self.sim.robots.items():
            self.js_pubs[name] = self.create_publisher(JointState, f'{name}/joint_states', QOS_STREAM)
            msg = JointState()
            msg.name = list(robot.joint_names)
            self._js_msgs[name] = msg
            self.create_subscription(JointTrajectory, f'{name}/joint_command',
                                     lambda m, n=name: self.on_command(n, m), QOS_STREAM)
        self.poses_pub = self.create_publisher(ObjectPoses, 'scene/object_poses', QOS_STREAM)
        self.task_pub = self.create_publisher(TaskState, 'scene/task_state', QOS_LATCHED)
        self.create_service(Trigger, 'scene/reset', self.on_reset)
        self.create_service(Trigger, 'scene/start_episode', self.on_start)
        self.create_service(Trigger, 'scene/stop_episode', self.on_stop)
        if self.camera_enabled:
            self.img_pub = self.create_publisher(Image, 'scene/camera/color/image_raw', QOS_STREAM)
            self.info_pub = self.create_publisher(CameraInfo, 'scene/camera/color/camera_info', QOS_STREAM)
            self.create_timer(1.0 / cam_rate, self.publish_camera)

        self._last_task: tuple | None = None
        self._physics_error: BaseException | None = None
        self.create_timer(0.5, self._check_physics)
        self._rtf_window: deque[tuple[float, float]] = deque()
        self._rtf_next = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._physics_loop, name='physics', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'scene {self.sim.spec.name!r}: robots {list(self.sim.robots)}, objects {list(self.sim.objects)}, '
            f'task {self.sim.task.name}; physics {rate:.0f} Hz, joint_states every {self.steps_per_tick} steps '
            f'({rate / self.steps_per_tick:.0f} Hz), {"real time" if self.real_time else "as fast as possible"}')

    # ------------------------------------------------------------------ inputs
    def on_command(self, robot: str, msg: JointTrajectory) -> None:
        delay = 0.0
        stamp = msg.header.stamp
        if stamp.sec or stamp.nanosec:
            now = self.get_clock().now().nanoseconds * 1e-9
            ahead = stamp_in_future(stamp_to_sec(stamp), now)
            if ahead is not None:
                self.diag.reject('stamp_in_future', f'{robot}/joint_command stamped {ahead:.3f} s ahead')
                return
            if self.real_time:
                delay = max(stamp_to_sec(stamp) - now, -0.5)
        with self.lock:
            res = self.sim.command(robot, list(msg.joint_names), points_from_msg(msg), start_delay=delay)
        if isinstance(res, Rejection):
            self.diag.reject(res.reason, f'{robot}/joint_command: {res.detail}')
        elif res.clamped:
            self.clamped += res.clamped
            self.diag.set('clamped_total', self.clamped)

    def on_reset(self, request, response):
        with self.lock:
            self.sim.reset(seed=None if self.reset_randomize else self.seed)
            self.episode.reset()
            self._anchor_pacing()
        response.success = True
        response.message = f'scene reset ({self.sim.evaluate().detail})'
        self.publish_task_state(force=True)
        return response

    def on_start(self, request, response):
        with self.lock:
            response.success, response.message = self.episode.start(self.sim.time)
        self.publish_task_state(force=True)
        return response

    def on_stop(self, request, response):
        with self.lock:
            response.success, response.message = self.episode.stop(self.sim.time)
        self.publish_task_state(force=True)
        return response

    # ------------------------------------------------------------------ physics thread
    def _anchor_pacing(self) -> None:
        if getattr(self, "_pacer", None) is not None:
            self._pacer.anchor(self.sim.time)

    def _physics_loop(self) -> None:
        self._pacer = PacedClock(self.sim.time)
        tick = 0
        try:
            while not self._stop.is_set():
                t0 = time.perf_counter()
                with self.lock:
                    self.sim.step(self.steps_per_tick)
                    ms = (time.perf_counter() - t0) * 1e3 / self.steps_per_tick
                    states = {n: r.state() for n, r in self.sim.robots.items()}
                    poses = self.sim.object_poses() if tick % self.pose_every == 0 else None
                    sim_time = self.sim.time
                self.step_ms.add(ms)
                stamp = self.get_clock().now().to_msg()
                for name, (q, dq, tau) in states.items():
                    msg = self._js_msgs[name]
                    msg.header.stamp = stamp
                    msg.position, msg.velocity, msg.effort = q.tolist(), dq.tolist(), tau.tolist()
                    self.js_pubs[name].publish(msg)
                self.diag.tick(proc_ms=(time.perf_counter() - t0) * 1e3)
                if poses is not None:
                    self.publish_poses(poses, stamp)
                if tick % self.task_every == 0:
                    self.publish_task_state()
                else:
                    self.publish_task_state(only_on_change=True)
                self._update_rtf(sim_time)
                tick += 1
                if self.real_time:
                    self._pacer.wait(sim_time)
        except Exception as e:  # noqa: BLE001 - a physics failure must be visible, not silent
            if self._stop.is_set() or not self.context.ok():
                return          # shutting down: the context went away under a publish
            self.get_logger().error(f'physics loop stopped: {type(e).__name__}: {e}')
            self._physics_error = e     # the executor thread raises it: the node exits non-zero

    def _check_physics(self) -> None:
        if self._physics_error is not None:
            raise RuntimeError(f'the physics thread died: {self._physics_error!r}')

    def _update_rtf(self, sim_time: float) -> None:
        now = time.monotonic()
        w = self._rtf_window
        w.append((now, sim_time))
        while len(w) > 2 and now - w[0][0] > 2.0:
            w.popleft()
        self.diag.set('sim_time', sim_time)     # current with the diagnostics' count (tests compare them)
        if len(w) >= 2 and w[-1][0] > w[0][0] and now >= self._rtf_next:
            self._rtf_next = now + 0.5          # the diagnostics go out at 1 Hz: twice as often is plenty
            s = self.step_ms.summary()
            self.diag.set('real_time_factor', (w[-1][1] - w[0][1]) / (w[-1][0] - w[0][0]))
            self.diag.set('step_ms_median', s['median'])
            self.diag.set('step_ms_p99', s['p99'])
            self.diag.set('overruns', self._pacer.overruns)
            self.diag.set('limit_resets', sum(r.limit_resets for r in self.sim.robots.values()))
            self.diag.set('episode', self.episode.index)
            self.diag.set('episode_state', STATE_NAMES[self.episode.state])

    # ------------------------------------------------------------------ outputs
    def publish_poses(self, poses, stamp) -> None:
        self.poses_pub.publish(object_poses_msg(poses, stamp))

    def publish_task_state(self, force: bool = False, only_on_change: bool = False) -> None:
        with self.lock:
            status = self.sim.evaluate()
            now = self.sim.time
            self.episode.update(now, bool(status.success))
            key = (self.episode.index, self.episode.state, bool(status.success))
            elapsed = self.episode.elapsed(now)
        if only_on_change and not force and key == self._last_task:
            return
        self._last_task = key
        msg = TaskState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'world'
        msg.task = self.sim.task.name
        msg.episode = self.episode.index
        msg.episode_state = self.episode.state
        msg.success = bool(status.success)
        msg.progress = float(status.progress)
        msg.elapsed = float(elapsed)
        msg.detail = status.detail
        self.task_pub.publish(msg)

    def publish_camera(self) -> None:
        import pybullet as pb
        w, h = self.cam_size
        view = pb.computeViewMatrix(self.cam_eye, self.cam_target, [0, 0, 1])
        proj = pb.computeProjectionMatrixFOV(self.cam_fov, w / h, 0.02, 5.0)
        with self.lock:
            img = pb.getCameraImage(w, h, view, proj, renderer=pb.ER_TINY_RENDERER,
                                    physicsClientId=self.sim.client)[2]
        rgb = np.reshape(np.asarray(img, dtype=np.uint8), (h, w, 4))[:, :, :3]
        stamp = self.get_clock().now().to_msg()
        msg = Image()
        msg.header.stamp = stamp
        msg.header.frame_id = 'scene/camera_optical_frame'
        msg.height, msg.width, msg.encoding, msg.step = h, w, 'rgb8', 3 * w
        msg.data = rgb.tobytes()
        self.img_pub.publish(msg)
        f = 0.5 * h / math.tan(math.radians(self.cam_fov) / 2)
        info = CameraInfo()
        info.header = msg.header
        info.height, info.width = h, w
        info.distortion_model = 'plumb_bob'
        info.d = [0.0] * 5
        info.k = [f, 0.0, w / 2, 0.0, f, h / 2, 0.0, 0.0, 1.0]
        info.p = [f, 0.0, w / 2, 0.0, 0.0, f, h / 2, 0.0, 0.0, 0.0, 1.0, 0.0]
        info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        self.info_pub.publish(info)

    def on_shutdown(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        with self.lock:
            self.sim.close()


def main(args=None) -> int:
    return run_node(SimBridgeNode, args, executor_factory=make_executor)


if __name__ == '__main__':
    raise SystemExit(main())

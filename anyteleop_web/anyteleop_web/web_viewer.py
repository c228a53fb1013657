"""``anyteleop_web web_viewer``: the browser view of the teleoperation graph (thin rclpy node).

Subscribes (relative names unless noted):

* ``<robot>/joint_states`` (sensor_msgs/JointState) for each robot of ``robots``
* ``<robot>/wrist_target`` (geometry_msgs/PoseStamped, robot base frame)
* ``scene/object_poses`` (anyteleop_msgs/ObjectPoses, world), ``scene/task_state`` (TaskState, latched)
* ``<operator>/operator_hand`` (anyteleop_msgs/OperatorHand) for each operator
* ``<operator>/<camera>/hand_preview/compressed`` (sensor_msgs/CompressedImage, JPEG)
* ``/diagnostics`` (diagnostic_msgs/DiagnosticArray)

and serves the scene and the status pages over HTTP on ``host:port``
(127.0.0.1:7070 by default) from a server thread of this process; the
control loop runs elsewhere. Episode buttons call ``scene/start_episode``,
``scene/stop_episode``, ``scene/reset`` (std_srvs/Trigger) when they exist.

With ``operate_operator`` set, the ``/operate`` page is a browser operator:
its camera frames, tracked in the page, are published as
``<operate_operator>/<operate_camera>/hand_detection`` (anyteleop_msgs/HandDetection,
QOS_STREAM), the messages a camera + hand_detector pair publishes
(:mod:`anyteleop_web.browser_operator`).

The scene logic lives in :mod:`anyteleop_web.viewer_scene` (and the modules
it uses), the status logic in :mod:`anyteleop_web.status`, the server in
:mod:`anyteleop_web.server`; this module converts messages and parameters.
"""
from __future__ import annotations

import concurrent.futures
import os
import re
import time
from pathlib import Path

import numpy as np
from anyteleop_msgs.msg import ObjectPoses, OperatorHand, TaskState
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CompressedImage, JointState
from std_srvs.srv import Trigger

from anyteleop_core import robots as robot_registry
from anyteleop_core import scenes
from anyteleop_core.paths import project_root
from anyteleop_core.interfaces import EPISODE_NAMES
from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_ros.node_common import (AnyteleopNode, QOS_DIAGNOSTICS, QOS_LATCHED, QOS_PREVIEW, QOS_STREAM,
                                           DiagnosticsReporter, all_finite, make_executor, ns_to_time, pose_to_matrix,
                                           run_node, stamp_to_ns)
from anyteleop_msgs.msg import HandDetection
from std_msgs.msg import Header

from anyteleop_detection.detector import HAND_SELECTIONS, DetectorConfig, HandDetector, HandResult
from anyteleop_detection.messages import to_msg
from anyteleop_web import scene_config
from anyteleop_web.browser_operator import Accepted, BrowserOperator, OperateConfig
from anyteleop_web.robot_geometry import RobotVisualModel
from anyteleop_web.server import WebServer, is_loopback
from anyteleop_web.status import ModuleBoard, OperatorBoard, PreviewStore, RobotBoard
from anyteleop_web.viewer_scene import ViewerScene

_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
#: an operator: a namespace name, or nested ones (a bimanual operator's hands: ``operator0/right``)
_OPERATOR = re.compile(r'^[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$')
EPISODE_SERVICES = {'start': 'start_episode', 'stop': 'stop_episode', 'reset': 'reset'}


def renice_process(increment: int) -> None:
    """Raise the niceness of every thread of this process (the DDS threads exist already; a plain
    ``os.nice`` changes the calling thread only on Linux), and of the threads started later."""
    base = os.getpriority(os.PRIO_PROCESS, 0)
    try:
        tids = [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        tids = [0]
    for tid in tids:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, min(19, max(base, os.getpriority(os.PRIO_PROCESS, tid)) + increment))
        except OSError:
            pass


def _level(v) -> int:
    return v[0] if isinstance(v, (bytes, bytearray)) and v else int(v) if not isinstance(v, bytes) else 0


PARAMETERS = ParameterTable('web_viewer', [
    Param('robots', [''], 'robots to show: `"<namespace>:<robot config>"` (config from config/robots/ or a path); '
          'with `scene_file`, robots put into its slots as the simulator does; [""]: the scene file\'s robots, '
          'else `robot0:ur5_allegro`'),
    Param('scene_file', '', 'scene YAML (config/scenes/*.yaml, repo-relative or absolute): robot base poses, '
          'table, objects'),
    Param('base_poses', [''], 'overrides: `"<robot>: x y z [roll pitch yaw]"` (world, m, rad)'),
    Param('operators', ['operator0'], 'operator namespaces to show; more are discovered from '
          '`/<op>/operator_hand` topics'),
    Param('cameras', [''], 'extra preview cameras `"<operator>:<camera>"`; normally discovered from '
          '`/<op>/<cam>/hand_preview/compressed`'),
    Param('operator_anchors', [''], 'display pose of an operator frame (the reference camera\'s optical frame) in '
          'the world, `"<operator>: x y z r p y"`; default camera at (-0.3, -0.6, 0.4) looking along +x'),
    Param('discover', True, 'discover operators and preview cameras from the topic list every 2 s'),
    Param('host', '127.0.0.1', 'address to listen on; anything but loopback exposes the viewer (see Remote '
          'access)'),
    Param('port', 7070, 'TCP port (0: any free port, printed in the log)', minimum=0, maximum=65535),
    Param('access_token', '', 'if set, every browser must open the URL once with `?token=<it>` (then a cookie)'),
    Param('update_rate_hz', 60.0, 'scene updates pushed to the browsers, at most', positive=True),
    Param('preview_rate_hz', 10.0, 'MJPEG frames per second per browser, at most', positive=True),
    Param('stale_timeout_s', 2.0, 'a robot without joint states this long gets a red marker (last pose kept)',
          positive=True),
    Param('hand_timeout_s', 0.5, 'the hand skeleton hides after this long without `OperatorHand` (or on '
          '`STATE_LOST`)', positive=True),
    Param('target_timeout_s', 1.0, 'the wrist-target triad hides after this long', positive=True),
    Param('module_stale_s', 3.0, 'a module row greys out after this long without diagnostics', positive=True),
    Param('camera_position', [0.0], 'initial browser camera position (world); anything but 3 numbers = auto '
          '(frames the robots)'),
    Param('camera_target', [0.0], 'initial browser camera target (world); anything but 3 numbers = auto'),
    Param('hide_axes', False, 'hide meshcat\'s world axes'),
    Param('mesh_simplify_m', 0.003, 'robot meshes merged on a grid of this size (m) before sending (3 mm: UR5 + '
          'Allegro 122,930 -> about 40,000 triangles); 0 = full meshes', minimum=0.0),
    Param('nice', 10, 'raise the viewer\'s niceness (all its threads) by this much so it yields the CPU to the '
          'control loop; on a saturated machine this starves the viewer, `nice:=0` gives it a fair share',
          minimum=0, maximum=19),
    Param('show_workspaces', True, 'draw each robot config\'s `motion.workspace` box (translucent blue)'),
    Param('operate_operator', '', 'the browser operator (`/operate`) publishes as this operator namespace; '
          '"" = no `/operate` page'),
    Param('operate_camera', 'browser', 'its camera id: topic `<operate_operator>/<operate_camera>/hand_detection`'),
    Param('operate_hfov_deg', 60.0, 'horizontal field of view of the browser\'s camera (deg): the intrinsics of '
          'its RGB-only wrist pose', minimum=10.0, maximum=170.0),
    Param('operate_hands', 'right', 'which hand drives, as the detector\'s `hands`', choices=HAND_SELECTIONS),
    Param('operate_model', 'full', 'MediaPipe model the page runs', choices=('full', 'lite')),
    Param('operate_cpu_inference', True, 'the page runs the models on the CPU (WebAssembly SIMD); false: WebGL '
          '(on a software renderer about 30x slower per frame, docs/web.md)'),
    Param('operate_width', 640, 'camera width the page asks for (px)', minimum=16, maximum=4096),
    Param('operate_height', 480, 'camera height the page asks for (px)', minimum=16, maximum=4096),
    Param('operate_max_rate_hz', 60.0, 'frames per second a page may send; more are rejected (`rate_limited`)',
          positive=True),
    Param('operate_max_age_s', 0.5, 'frames captured longer ago (server clock) are rejected (`stamp_in_past`)',
          positive=True),
])


class WebViewerNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('web_viewer')
        p = self._read_parameters()
        if p['nice'] > 0:
            renice_process(int(p['nice']))
        self.diag = DiagnosticsReporter(self, 'web')
        self.scene = ViewerScene()
        self.modules = ModuleBoard(stale_s=p['module_stale_s'])
        self.operator_board = OperatorBoard(stale_s=p['hand_timeout_s'])
        self.robot_board = RobotBoard(stale_s=p['stale_timeout_s'])
        self.previews = PreviewStore()
        self.hand_timeout_s = p['hand_timeout_s']
        self.target_timeout_s = p['target_timeout_s']
        self._task: dict | None = None
        self._service_ready: dict[str, bool] = {}
        self._hand_seen: dict[str, float] = {}
        self._target_seen: dict[str, float] = {}
        self._subs: dict[str, object] = {}
        self._last_stamp = None

        self._build_scene(p)
        for robot in self.scene.robots:
            self.get_logger().info(f'{robot}: no joint states yet (red marker until they arrive)')
        self._camera = self._camera_config(p)
        self.hide_axes = p['hide_axes']

        # inputs
        for robot in self.scene.robots:
            self._subs[f'{robot}/joint_states'] = self.create_subscription(
                JointState, f'{robot}/joint_states', lambda m, r=robot: self._on_joint_state(r, m), QOS_STREAM)
            self._subs[f'{robot}/wrist_target'] = self.create_subscription(
                PoseStamped, f'{robot}/wrist_target', lambda m, r=robot: self._on_target(r, m), QOS_STREAM)
        self.create_subscription(ObjectPoses, 'scene/object_poses', self._on_objects, QOS_STREAM)
        self.create_subscription(TaskState, 'scene/task_state', self._on_task, QOS_LATCHED)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, QOS_DIAGNOSTICS)
        for op in p['operators']:
            self._add_operator(op)
        for entry in p['cameras']:
            op, cam = scenes.split_named(entry, 'parameter cameras')
            self._add_camera(op, cam)
        self._episode_clients = {a: self.create_client(Trigger, f'scene/{s}') for a, s in EPISODE_SERVICES.items()}

        # server (its own thread)
        host = p['host']
        if not is_loopback(host):
            self.get_logger().warning(
                f'web viewer listens on {host}:{p["port"]}, NOT loopback only: anyone who can reach this '
                'address sees the cameras and the scene and can start/stop/reset episodes'
                + ('' if p['access_token'] else ' (no access_token set!)'))
        self.operate = self._browser_operator(p, host)
        self.server = WebServer(self.scene.scene, self.previews, host=host, port=p['port'],
                                status=self._status_json, config=self._config_json, actions=self._episode_action,
                                access_token=p['access_token'], preview_rate_hz=p['preview_rate_hz'],
                                log=self._log, operate=self.operate,
                                operate_page={'model': p['operate_model'], 'width': p['operate_width'],
                                              'cpu_inference': p['operate_cpu_inference'],
                                              'height': p['operate_height'],
                                              'max_num_hands': 2 if p['operate_hands'] == 'both' else 1,
                                              'operator': p['operate_operator'], 'camera': p['operate_camera']})
        try:
            self.url = self.server.start()
        except Exception as e:
            raise RuntimeError(str(e)) from e
        self.diag.set('url', self.url)
        self.get_logger().info(f'web viewer at {self.url} (listening on {self.server.bound}); '
                               f'robots: {list(self.scene.robots)}; operators: {p["operators"]}')

        self.create_timer(1.0 / p['update_rate_hz'], self._on_update)
        self.create_timer(0.25, self._on_watch)
        if p['discover']:
            self.create_timer(2.0, self._discover)
            self._discover()

    # ------------------------------------------------------------------ browser operator
    def _browser_operator(self, p: dict, host: str) -> BrowserOperator | None:
        op, cam = p['operate_operator'], p['operate_camera']
        if not op:
            return None
        if not _NAME.match(op) or not _NAME.match(cam):
            raise ValueError(f'parameters operate_operator / operate_camera: {op!r} / {cam!r} are not valid names')
        self._operate_frame = f'{op}/{cam}_optical_frame'
        self._operate_camera = cam
        self._operate_pub = self.create_publisher(HandDetection, f'{op}/{cam}/hand_detection', QOS_STREAM)
        config = OperateConfig(max_rate_hz=p['operate_max_rate_hz'], max_age_s=p['operate_max_age_s'],
                               hfov_deg=p['operate_hfov_deg'], require_token=not is_loopback(host))
        detector = HandDetector(DetectorConfig(model=p['operate_model'], hands=p['operate_hands']),
                                landmarks_from_elsewhere=True)
        self._operate_hands = detector.config.wanted
        self.get_logger().info(f'browser operator at /operate -> {op}/{cam}/hand_detection '
                               f'({p["operate_hfov_deg"]:.0f} deg field of view, hands {p["operate_hands"]})')
        return BrowserOperator(config, detector, self._publish_browser, self._browser_released, time.time)

    def _publish_browser(self, acc: Accepted) -> None:        # server thread
        header = Header()
        header.frame_id = self._operate_frame
        header.stamp = ns_to_time(int(acc.stamp_s * 1e9))
        for r in acc.results:
            self._operate_pub.publish(to_msg(r, header, self._operate_camera))

    def _browser_released(self) -> None:                      # server thread: the driving page went away
        header = Header()
        header.frame_id = self._operate_frame
        header.stamp = ns_to_time(time.time_ns())
        for side in self._operate_hands:
            self._operate_pub.publish(to_msg(HandResult(handedness=side if side != 'any' else ''), header,
                                             self._operate_camera))
        self.get_logger().info('browser operator page gone: hand reported lost (the robot holds)')

    # ------------------------------------------------------------------ parameters
    def _read_parameters(self) -> dict:
        p = self.declare_table(PARAMETERS)
        for key in ('robots', 'base_poses', 'cameras', 'operator_anchors'):
            p[key] = [s for s in p[key] if s.strip()]
        for key in ('camera_position', 'camera_target'):
            p[key] = list(p[key]) if len(p[key]) == 3 else []
        for op in p['operators']:
            if not _OPERATOR.match(op):
                raise ValueError(f'parameter operators: {op!r} is not a valid namespace name')
        return p

    def _build_scene(self, p: dict) -> None:
        """The robots at their bases and the scene's table and objects.

        With ``scene_file`` the robots are the scene's (``robots`` entries ``<slot>:<config>`` put other
        robots into its slots, as the simulator does); without it ``robots`` names them
        (``<namespace>:<config>``, default robot0:ur5_allegro) at the origin, side by side along y.
        """
        spec = None
        if p['scene_file']:
            path = Path(p['scene_file'])
            spec = scenes.load_scene(path if path.is_absolute() else project_root() / path)
            spec = scenes.override_robots(spec, p['robots'])
            placements = [(r.name, r.robot, r.base.matrix(), r.home or {}) for r in spec.robots]
        else:
            placements = []
            for i, e in enumerate(p['robots'] or ['robot0:ur5_allegro']):
                name, cfg = scenes.split_named(e, 'parameter robots')
                base = np.eye(4)
                base[1, 3] = 1.0 * i
                placements.append((name, cfg, base, {}))
        overrides = dict(scene_config.parse_named_pose(e, 'parameter base_poses') for e in p['base_poses'])
        for name, cfg, base, scene_home in placements:
            if name in overrides:
                base = overrides[name]
            elif spec is None and len(placements) > 1:
                self.get_logger().warning(f'{name}: no base pose (scene_file or base_poses); '
                                          f'drawn at y={base[1, 3]:.1f} m')
            t0 = time.perf_counter()
            rcfg = robot_registry.load_robot_config(cfg)
            model = RobotVisualModel(robot_registry.compose_urdf(rcfg), name)
            ws = scene_config.workspace_box(robot_registry.robot_workspace(rcfg)) if p['show_workspaces'] else None
            home = {**rcfg.home, **scene_home}
            tris = self.scene.add_robot(name, model, base, ws, home, p['mesh_simplify_m'])
            self.robot_board.add(name, rcfg.name)
            self.get_logger().info(f'{name}: {rcfg.name}, {len(model.joint_names)} joints, '
                                   f'{tris} triangles, loaded in {time.perf_counter() - t0:.2f} s')
        if spec is not None:
            for obj in scene_config.scene_objects(spec):
                self.scene.add_object(obj)
        self._anchors = dict(scene_config.parse_named_pose(e, 'parameter operator_anchors')
                             for e in p['operator_anchors'])

    def _camera_config(self, p: dict) -> dict:
        bases = np.array([r.base[:3, 3] for r in self.scene.robots.values()]) if self.scene.robots \
            else np.zeros((1, 3))
        c = bases.mean(axis=0)
        spread = float(np.ptp(bases, axis=0).max()) if len(bases) > 1 else 0.0
        target = p['camera_target'] or [float(c[0]) + 0.2, float(c[1]), float(c[2]) + 0.35]
        pos = p['camera_position'] or [float(c[0]) + 1.3 + 0.4 * spread, float(c[1]) - 1.3 - 0.9 * spread,
                                       float(c[2]) + 1.0 + 0.3 * spread]
        return {'position': pos, 'target': target}

    # ------------------------------------------------------------------ operators / cameras
    def _add_operator(self, op: str) -> None:
        if op in self.scene.operators:
            return
        self.scene.add_operator(op, self._anchors.get(op))
        self.operator_board.ensure(op)
        self._subs[f'{op}/operator_hand'] = self.create_subscription(
            OperatorHand, f'{op}/operator_hand', lambda m, o=op: self._on_hand(o, m), QOS_STREAM)
        self.get_logger().info(f'showing operator {op}')

    def _add_camera(self, op: str, cam: str) -> None:
        key = f'{op}/{cam}/hand_preview/compressed'
        if key in self._subs:
            return
        self._add_operator(op)
        self.operator_board.add_camera(op, cam)
        self._subs[key] = self.create_subscription(
            CompressedImage, key, lambda m, o=op, c=cam: self._on_preview(o, c, m), QOS_PREVIEW)
        self.get_logger().info(f'preview of {op}/{cam}')

    def _discover(self) -> None:
        ns = self.get_namespace().rstrip('/')
        for topic, types in self.get_topic_names_and_types():
            if ns and not topic.startswith(ns + '/'):
                continue
            rel = topic[len(ns) + 1:] if ns else topic.lstrip('/')
            parts = rel.split('/')
            if len(parts) >= 2 and parts[-1] == 'operator_hand' and 'anyteleop_msgs/msg/OperatorHand' in types:
                if _OPERATOR.match('/'.join(parts[:-1])):          # operator0, or a hand: operator0/left
                    self._add_operator('/'.join(parts[:-1]))
            elif (len(parts) == 4 and parts[2:] == ['hand_preview', 'compressed']
                  and 'sensor_msgs/msg/CompressedImage' in types):
                if _NAME.match(parts[0]) and _NAME.match(parts[1]):
                    self._add_camera(parts[0], parts[1])

    # ------------------------------------------------------------------ callbacks
    def _on_joint_state(self, robot: str, msg: JointState) -> None:
        if len(msg.name) != len(msg.position) or not msg.name:
            self.diag.reject('malformed_joint_state',
                             f'{robot}: {len(msg.name)} names, {len(msg.position)} positions')
            self.robot_board.reject(robot, 'malformed_joint_state')
            return
        stamp_ms = stamp_to_ns(msg.header.stamp) * 1e-6 if msg.header.stamp.sec else None
        res = self.scene.update_joint_state(robot, msg.name, msg.position, stamp_ms)
        if res.unknown:
            self.diag.reject('unknown_joint', f'{robot}: joints {res.unknown[:6]} are not in its model '
                                              f'(known joints applied: {res.applied})')
            self.robot_board.reject(robot, 'unknown_joint', res.unknown)
        if res.non_finite:
            self.diag.reject('non_finite_joint', f'{robot}: non-finite positions for {res.non_finite[:6]}')
            self.robot_board.reject(robot, 'non_finite_joint')
        if res.applied:
            self.robot_board.joint_state(robot)
            if msg.header.stamp.sec:
                self._last_stamp = msg.header.stamp

    def _on_target(self, robot: str, msg: PoseStamped) -> None:
        T = pose_to_matrix(msg.pose)
        if not all_finite(T):
            self.diag.reject('non_finite_target', f'{robot}: wrist target has NaN/inf')
            return
        if msg.header.frame_id.strip('/') == 'world':           # the contract says base frame; accept world too
            T = np.linalg.inv(self.scene.robots[robot].base) @ T
        self.scene.update_target(robot, T)
        self._target_seen[robot] = time.monotonic()

    def _on_objects(self, msg: ObjectPoses) -> None:
        if len(msg.names) != len(msg.poses):
            self.diag.reject('malformed_object_poses', f'{len(msg.names)} names, {len(msg.poses)} poses')
            return
        names, poses = [], []
        for n, pose in zip(msg.names, msg.poses):
            T = pose_to_matrix(pose)
            if not _NAME.match(n) or not all_finite(T):
                self.diag.reject('bad_object_pose', f'object {n!r}: bad name or non-finite pose')
                continue
            names.append(n)
            poses.append(T)
        for n in self.scene.update_objects(names, poses):
            self.get_logger().info(f'object {n!r} is not in the scene file: drawn as a default box')

    def _on_hand(self, op: str, msg: OperatorHand) -> None:
        kp = np.asarray(msg.keypoints_wrist, dtype=float)
        self.operator_board.update_hand(op, msg.state, msg.handedness, msg.camera_id, msg.confidence,
                                        msg.calibration_state, msg.calibration_progress,
                                        msg.calibration_residual_deg)
        if msg.state == OperatorHand.STATE_LOST:
            self.scene.update_hand(op, None)
            return
        W = pose_to_matrix(msg.wrist_pose) if msg.wrist_pose_source != HandDetection.POSE_SOURCE_NONE else None
        if kp.size != 63 or not all_finite(kp) or (W is not None and not all_finite(W)):
            self.diag.reject('bad_operator_hand', f'{op}: keypoints/wrist pose not finite')
            return
        self.scene.update_hand(op, kp, W)
        self._hand_seen[op] = time.monotonic()

    def _on_preview(self, op: str, cam: str, msg: CompressedImage) -> None:
        data = bytes(msg.data)
        if not data.startswith(b'\xff\xd8'):
            try:
                import cv2
                img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
                ok, enc = (False, None) if img is None else cv2.imencode('.jpg', img)
            except Exception:  # noqa: BLE001 - a bad image is a rejection, not a crash
                ok = False
            if not ok:
                self.diag.reject('bad_preview', f'{op}/{cam}: format {msg.format!r} could not be decoded')
                return
            data = enc.tobytes()
        self.previews.put(f'{op}/{cam}', data)

    def _on_task(self, msg: TaskState) -> None:
        self._task = {'task': msg.task, 'episode': int(msg.episode),
                      'state': EPISODE_NAMES.get(int(msg.episode_state), str(msg.episode_state)),
                      'success': bool(msg.success), 'progress': float(msg.progress) if np.isfinite(msg.progress)
                      else 0.0, 'elapsed': float(msg.elapsed) if np.isfinite(msg.elapsed) else 0.0,
                      'detail': msg.detail}

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            self.modules.update(st.name, st.hardware_id, _level(st.level), st.message,
                                {kv.key: kv.value for kv in st.values})

    # ------------------------------------------------------------------ timers
    def _on_update(self) -> None:
        t0 = time.perf_counter()
        stamps = self.scene.flush()
        proc_ms = (time.perf_counter() - t0) * 1e3           # FK + scene store (not the hand-off to the server)
        seq = self.scene.scene.seq
        if seq != getattr(self, '_notified_seq', -1):
            self._notified_seq = seq
            self.server.notify_scene(stamps)
            if stamps:
                self.diag.tick(proc_ms, self._last_stamp)

    def _on_watch(self) -> None:
        for robot, stale, _ in self.robot_board.transitions():
            self.scene.set_robot_stale(robot, stale)
            if stale:
                self.get_logger().warning(f'{robot}: no joint states for {self.robot_board.stale_s:.1f} s '
                                          '(publisher gone?); showing its last pose with a red marker')
            else:
                self.get_logger().info(f'{robot}: receiving joint states')
        now = time.monotonic()
        for op, t in list(self._hand_seen.items()):
            if now - t > self.hand_timeout_s:
                self.scene.update_hand(op, None)
                del self._hand_seen[op]
        for robot, t in list(self._target_seen.items()):
            if now - t > self.target_timeout_s:
                self.scene.update_target(robot, None)
                del self._target_seen[robot]
        self._service_ready = {a: c.service_is_ready() for a, c in self._episode_clients.items()}
        lat = self.server.browser_latency.summary()
        self.diag.set('clients', self.server.client_count())
        self.diag.set('batch_rate_hz', round(self.server.batch_rate.rate(), 2))
        if lat['n']:
            self.diag.set('browser_latency_ms_median', float(lat['median']))
            self.diag.set('browser_latency_ms_p99', float(lat['p99']))
        if self.operate is not None:
            st = self.operate.status()
            self.diag.set('operate.accepted', st['accepted'])
            self.diag.set('operate.driver', st['driver'] or 'none')
            for reason, n in st['rejected'].items():
                self.diag.set(f'operate.rejected.{reason}', n)
            if st['latency_ms_median'] is not None:
                self.diag.set('operate.latency_ms_median', st['latency_ms_median'])

    # ------------------------------------------------------------------ server callbacks (server thread)
    def _status_json(self) -> dict:
        return {'operators': self.operator_board.snapshot(), 'robots': self.robot_board.snapshot(),
                'modules': self.modules.snapshot(), 'previews': self.previews.snapshot(),
                'task': self._task, 'services': dict(self._service_ready), 'clients': self.server.client_info()}

    def _config_json(self) -> dict:
        return {'camera': self._camera, 'hide_axes': self.hide_axes, 'robots': list(self.scene.robots),
                'operators': self.operator_board.operators()}

    def _episode_action(self, action: str) -> concurrent.futures.Future:
        out: concurrent.futures.Future = concurrent.futures.Future()
        client = self._episode_clients[action]
        if not client.service_is_ready():
            out.set_result((False, f'service {client.srv_name} is not available (is the simulation running?)'))
            return out
        fut = client.call_async(Trigger.Request())

        def done(f) -> None:
            try:
                res = f.result()
                out.set_result((bool(res.success), res.message or ('ok' if res.success else 'failed')))
            except Exception as e:  # noqa: BLE001
                out.set_result((False, f'{client.srv_name} failed: {e}'))
        fut.add_done_callback(done)
        self.get_logger().info(f'episode {action} requested from the web page')
        return out

    def _log(self, level: str, msg: str) -> None:
        (self.get_logger().warning if level == 'warn' else self.get_logger().info)(msg)

    def on_shutdown(self) -> None:
        self.server.stop()


def main(args=None) -> int:
    return run_node(WebViewerNode, args, executor_factory=make_executor)


if __name__ == '__main__':
    raise SystemExit(main())

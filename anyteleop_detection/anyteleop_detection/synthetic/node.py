"""``synthetic_camera``: the synthetic operator as ROS camera drivers, with ground truth.

Publishes, for every camera of parameter ``cameras`` (relative names, inside
the operator namespace), exactly what ``camera_driver`` publishes (it uses the
same ``CameraPublisher``): ``<camera>/color/image_raw`` (rgb8),
``<camera>/color/camera_info`` and, for RGB-D cameras with ``depth: true``,
``<camera>/aligned_depth_to_color/image_raw`` (16UC1, mm) and its
camera_info; plus ``<camera>/ground_truth`` (anyteleop_msgs/HandGroundTruth,
QOS_STREAM; one per hand per frame with ``handedness: both``). All of one
frame carry the same stamp (the capture time, wall clock); all cameras of a
frame see the same instant of the motion.

``mode``: ``live`` renders every frame (Mesa llvmpipe via EGL), ``cached``
renders the whole motion once into a disk cache (progress bar on stderr)
and plays it back. ``pacing``: ``realtime`` (the motion runs at wall-clock
speed; a slow renderer drops frames like a real camera), or ``lockstep``
(frame by frame: the next frame is published once every camera's
``<camera>/hand_detection`` for the current stamp arrived, or after
``lockstep_timeout_s``), for offline evaluation without drops; the first
frame waits (up to ``lockstep_connect_s``) until every camera's image has a
subscriber and its ``hand_detection`` a publisher, so that no frame is lost
to DDS discovery.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from anyteleop_msgs.msg import HandDetection, HandGroundTruth

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_ros.node_common import (AnyteleopNode, QOS_STREAM, DiagnosticsReporter, make_executor,
                                           matrix_to_pose, ns_to_time, run_node, stamp_to_ns)
from anyteleop_detection.camera_driver_node import CameraPublisher
from anyteleop_detection.camera_model import PIXEL_CENTER_OFFSET, CameraIntrinsics
from anyteleop_detection.sources import Frame
from anyteleop_detection.synthetic.backgrounds import STYLES
from anyteleop_detection.synthetic.camera import VirtualCamera, rig as load_rig
from anyteleop_detection.synthetic.hand_mesh import SKIN_TONES, SLEEVE_COLOURS
from anyteleop_detection.synthetic.scene import CameraView, HandTruth, SyntheticOperator

MODES = ('live', 'cached')
PACINGS = ('realtime', 'lockstep')
PARAMETERS = ParameterTable('synthetic_camera', [
    Param('cameras', [''], 'camera ids of the rig to serve ([""] = all cameras of the rig)'),
    Param('rig', 'front', 'rig name (synthetic/rigs.yaml) or a rig YAML path (`file.yaml[:name]`)'),
    Param('motion', 'teleop_demo', 'motion name (synthetic/motions.yaml) or a motion YAML path (`file.yaml[:name]`)'),
    Param('handedness', 'right', 'the operator\'s hand; `both`: bimanual, the right hand performs `motion`, the left '
          'hand `left_motion`, both in every image', choices=('right', 'left', 'both')),
    Param('left_motion', '', 'with `handedness: both`: the left hand\'s motion (name or YAML path; "" = `motion`, '
          'mirrored); it runs on the clock of `motion` (holds its last pose if shorter)'),
    Param('hand_spacing_m', 0.30, 'with `handedness: both`: distance between the two hands\' workspace centres '
          'along world x (the right hand on the operator\'s right)', minimum=0.0),
    Param('hand_scale', 1.0, 'hand size factor (1.0 = wrist to middle fingertip 17.9 cm)', positive=True),
    Param('skin', 'light', 'skin tone', choices=tuple(SKIN_TONES)),
    Param('sleeve', 'navy', 'sleeve colour', choices=tuple(SLEEVE_COLOURS)),
    Param('background', 'plain', 'backdrop', choices=STYLES),
    Param('background_seed', 0, 'backdrop seed (each camera gets seed + its index)'),
    Param('background_depth_m', 1.6, 'depth of the background wall in the depth image (0 = no depth return)',
          minimum=0.0),
    Param('noise_sigma', 2.0, 'sensor noise, 8-bit levels', minimum=0.0),
    Param('rate', 30.0, 'frames per second', positive=True),
    Param('mode', 'cached', '`live`: render every frame; `cached`: render the motion once into a disk cache '
          '(progress bar on stderr), then play it back', choices=MODES),
    Param('cache_dir', '', '"" = `~/.cache/anyteleop/synthetic/frames` (`$ANYTELEOP_CACHE`)'),
    Param('decoded_playback', True, 'cached mode: keep each frame decoded after its first playback (memory-mapped '
          'files in the cache entry, 1.5 MB per 640x480 RGB-D frame) instead of decoding JPEG + PNG every frame'),
    Param('pacing', 'realtime', '`realtime`: the motion runs on the wall clock (a slow renderer drops frames, like '
          'a real camera); `lockstep`: next frame when every camera\'s `<camera>/hand_detection` for the current '
          'stamp arrived (or after `lockstep_timeout_s`), for offline evaluation without drops', choices=PACINGS),
    Param('lockstep_timeout_s', 2.0, 'lockstep: publish the next frame after this long without every answer',
          positive=True),
    Param('lockstep_connect_s', 30.0, 'lockstep: the first frame waits up to this long until every camera\'s image '
          'has a subscriber and its `hand_detection` a publisher (no frame lost to discovery); then it starts '
          'anyway, with a warning', minimum=0.0),
    Param('time_scale', 1.0, 'motion speed factor (0.5 = slow motion)', positive=True),
    Param('start_time', 0.0, 's into the motion'),
    Param('loop', True, 'restart the motion at its end'),
    Param('exit_at_end', False, 'with `loop: false`: shut the node down at the end of the motion'),
    Param('publish_depth', True, 'publish aligned depth for RGB-D cameras'),
    Param('frame_id_prefix', '', '"" = the namespace: `<ns>/<camera>_optical_frame`'),
])


def ros_intrinsics(cam: VirtualCamera) -> CameraIntrinsics:
    """The synthetic camera's intrinsics in the CameraInfo (pixel-centre) convention."""
    i = cam.intrinsics
    return CameraIntrinsics(i.width, i.height, i.fx, i.fy, i.cx - PIXEL_CENTER_OFFSET, i.cy - PIXEL_CENTER_OFFSET,
                            distortion=(0.0, 0.0, 0.0, 0.0, 0.0), source='device')


def truth_msg(truth: HandTruth, view: CameraView, camera_id: str, frame_id: str, stamp_ns: int) -> HandGroundTruth:
    m = HandGroundTruth()
    m.header.stamp = ns_to_time(stamp_ns)
    m.header.frame_id = frame_id
    m.camera_id = camera_id
    m.handedness = truth.handedness
    m.keypoints_camera = view.keypoints_camera.reshape(-1).tolist()
    m.keypoints_world = truth.keypoints_world.reshape(-1).tolist()
    m.keypoints_wrist = truth.keypoints_wrist.reshape(-1).tolist()
    matrix_to_pose(view.T_camera_wrist, m.wrist_pose_camera)
    matrix_to_pose(truth.T_world_wrist, m.wrist_pose_world)
    matrix_to_pose(view.camera.T_world_camera, m.camera_pose_world)
    m.motion_segment = truth.segment
    m.joint_angles = [float(a) for a in truth.angles]
    return m


class SyntheticCameraNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('synthetic_camera')
        p = self.declare_table(PARAMETERS)
        self.p = p
        cams = [c for c in (p['cameras'] or []) if c]
        rig = load_rig(p['rig'])
        both = p['handedness'] == 'both'
        self.op = SyntheticOperator(
            motion=p['motion'], handedness='right' if both else p['handedness'], hand_scale=float(p['hand_scale']),
            rig=rig, cameras=cams or None, background=p['background'], background_seed=int(p['background_seed']),
            background_depth_m=float(p['background_depth_m']), skin=p['skin'], sleeve=p['sleeve'],
            noise_sigma=float(p['noise_sigma']), other_motion=(p['left_motion'] or p['motion']) if both else None,
            hand_spacing_m=float(p['hand_spacing_m']))
        self.camera_ids = list(self.op.cameras)
        prefix = p['frame_id_prefix'] or self.get_namespace().strip('/')
        self.frame_ids = {c: f'{prefix}/{c}_optical_frame' if prefix else f'{c}_optical_frame'
                          for c in self.camera_ids}
        self.pubs: dict[str, CameraPublisher] = {}
        self.gt_pubs = {}
        for cid in self.camera_ids:
            cam = self.op.cameras[cid]
            pub = CameraPublisher(self, cid, self.frame_ids[cid], bool(cam.depth and p['publish_depth']))
            pub.set_intrinsics(ros_intrinsics(cam))
            self.pubs[cid] = pub
            self.gt_pubs[cid] = self.create_publisher(HandGroundTruth, f'{cid}/ground_truth', QOS_STREAM)
        self.diag = DiagnosticsReporter(self, 'camera')
        self.diag.set('mode', p['mode'])
        self.diag.set('pacing', p['pacing'])
        self.diag.set('cameras', ','.join(self.camera_ids))
        self.cache = None
        if p['mode'] == 'cached':
            from anyteleop_detection.synthetic.cache import FrameCache
            self.cache = FrameCache(self.op, p['rate'], p['cache_dir'] or None, decoded=bool(p['decoded_playback']))
            if not self.cache.complete:
                self.get_logger().info(f'rendering {len(self.cache)} frames x {len(self.camera_ids)} cameras into '
                                       f'{self.cache.dir} (once)')
            secs = self.cache.build(progress=True)
            if secs:
                self.get_logger().info(f'cache built in {secs:.1f} s')
        # lockstep: which cameras answered the current stamp
        self._answered: set[str] = set()
        self._current_stamp = -1
        self._answer = threading.Event()
        if p['pacing'] == 'lockstep':
            for cid in self.camera_ids:
                self.create_subscription(HandDetection, f'{cid}/hand_detection',
                                         lambda m, c=cid: self._on_detection(c, m), QOS_STREAM)
        self.frames = 0
        self.dropped = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='synthetic_camera', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'synthetic camera: {self.op.handedness} hand, motion {self.op.motion.name!r} '
            + (f'and {self.op.other[0].handedness} hand, motion {self.op.other[1].name!r}, '
               if self.op.other is not None else '') +
            f'({self.op.duration:.1f} s), cameras {self.camera_ids}, {p["mode"]}, {p["pacing"]} at {p["rate"]} Hz')

    # ------------------------------------------------------------------ lockstep
    def _on_detection(self, camera_id: str, msg: HandDetection) -> None:
        if stamp_to_ns(msg.header.stamp) == self._current_stamp:
            self._answered.add(camera_id)
            if self._answered >= set(self.camera_ids):
                self._answer.set()

    # ------------------------------------------------------------------ frames
    def _motion_time(self, index: int, wall0: float) -> float:
        p = self.p
        if p['pacing'] == 'realtime':
            t = (time.monotonic() - wall0) * p['time_scale']
        else:
            t = index / p['rate'] * p['time_scale']
        return t + p['start_time']

    def _produce(self, t_motion: float, index: int, stamp_ns: int) -> float:
        """Render (or load) and publish one frame of every camera; returns the render/load time (ms)."""
        k = None
        if self.cache is not None:   # the cached frame nearest to t_motion, and its exact time
            k = int(np.clip(round(t_motion * self.cache.fps), 0, len(self.cache) - 1))
            t_motion = float(self.cache.times[k])
        truths = self.op.ground_truths(t_motion)
        truth = truths[0]
        t0 = time.perf_counter()
        frames = {}
        views = {}
        for cid in self.camera_ids:
            if k is not None:
                v = self.op.view(truth, cid, render=False)
                rgb, depth_mm = self.cache.load(k, cid)
            else:
                v = self.op.view(truth, cid, render=True)       # every hand in the image
                rgb, depth_mm = v.rgb, v.depth_mm()
            views[cid] = [v] + [self.op.view(g, cid, render=False) for g in truths[1:]]
            frames[cid] = Frame(rgb=rgb, stamp_ns=stamp_ns, index=index, depth_mm=depth_mm)
        render_ms = (time.perf_counter() - t0) * 1e3
        for cid in self.camera_ids:
            self.pubs[cid].publish(frames[cid])
            for g, v in zip(truths, views[cid]):       # one ground truth per hand per frame
                self.gt_pubs[cid].publish(truth_msg(g, v, cid, self.frame_ids[cid], stamp_ns))
        self.diag.set('segment', truth.segment)
        self.diag.set('motion_time', float(truth.t))
        return render_ms

    def _run(self) -> None:
        try:
            self._loop()
        finally:
            self.op.close()   # the GL context belongs to this thread

    def _wait_for_detectors(self) -> None:
        """Lockstep: hold the first frame until every camera's detector is connected (or the wait expires)."""
        deadline = time.monotonic() + self.p['lockstep_connect_s']

        def missing() -> list[str]:
            return [cid for cid in self.camera_ids
                    if self.count_subscribers(f'{cid}/color/image_raw') < 1
                    or self.count_publishers(f'{cid}/hand_detection') < 1]
        waiting = missing()
        if waiting:
            self.get_logger().info(f'lockstep: waiting for the detector(s) of {waiting}')
        while waiting and time.monotonic() < deadline and not self._stop.is_set():
            self._stop.wait(0.05)
            waiting = missing()
        if waiting:
            self.get_logger().warning(f'lockstep: no detector connected for {waiting} after '
                                      f'{self.p["lockstep_connect_s"]} s; starting anyway')

    def _loop(self) -> None:
        p = self.p
        if p['pacing'] == 'lockstep':
            self._wait_for_detectors()
        period = 1.0 / p['rate']
        dur = self.op.duration
        wall0 = time.monotonic()
        next_t = wall0
        index = 0
        while not self._stop.is_set():
            t_motion = self._motion_time(index, wall0)
            if t_motion > dur:
                if not p['loop']:
                    self.get_logger().info('motion finished')
                    if p['exit_at_end']:
                        self._stop.set()
                        self.executor_shutdown()
                    return
                t_motion %= dur
            stamp_ns = time.time_ns()
            self._current_stamp = stamp_ns
            self._answered = set()
            self._answer.clear()
            if self._stop.is_set() or not self.context.ok():
                return
            try:
                ms = self._produce(t_motion, index, stamp_ns)
            except Exception as e:  # noqa: BLE001 - a render failure is reported, the node keeps going
                if self._stop.is_set() or not self.context.ok():
                    return        # shutting down: publishers are gone
                self.diag.reject('render_failed', repr(e))
                ms = float('nan')
            self.frames += 1
            self.diag.tick(proc_ms=ms)
            self.diag.set('render_ms', ms)
            index += 1
            if p['pacing'] == 'lockstep':
                if not self._answer.wait(p['lockstep_timeout_s']):
                    self.diag.reject('lockstep_timeout', f'no detection for frame {index - 1} within '
                                     f'{p["lockstep_timeout_s"]} s')
                continue
            next_t += period
            now = time.monotonic()
            if next_t < now - period:      # more than one period late: drop the missed frames
                missed = int((now - next_t) / period)
                self.dropped += missed
                next_t += missed * period
                self.diag.set('frames_dropped', self.dropped)
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)

    def executor_shutdown(self) -> None:
        import rclpy
        ctx = self.context
        if ctx.ok():
            rclpy.try_shutdown(context=ctx)

    def on_shutdown(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        if self.cache is not None:
            self.cache.close()


def main(args=None) -> int:
    return run_node(SyntheticCameraNode, args, executor_factory=make_executor)


if __name__ == '__main__':
    raise SystemExit(main())

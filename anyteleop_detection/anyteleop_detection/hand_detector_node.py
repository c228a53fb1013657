"""``hand_detector``: MediaPipe hand detection with wrist pose for one camera.

Subscribes (relative names, inside the operator namespace):
``<camera_id>/color/image_raw``, ``<camera_id>/color/camera_info`` and, with
``use_depth``, ``<camera_id>/aligned_depth_to_color/image_raw``. With
``capture: true`` the node owns the camera itself (the camera_driver source
parameters) and publishes those image topics for other consumers, so the
detector gets each frame without an inter-process hop.

Publishes ``<camera_id>/hand_detection`` (anyteleop_msgs/HandDetection, one
per configured hand per frame, QOS_STREAM) and
``<camera_id>/hand_preview/compressed`` (JPEG with the keypoints drawn, at
``preview_rate``, QOS_PREVIEW). The logic is ``anyteleop_detection.detector``.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
from anyteleop_msgs.msg import HandDetection
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from anyteleop_ros.node_common import (AnyteleopNode, QOS_IMAGE, QOS_PREVIEW, QOS_STREAM, DiagnosticsReporter,
                                           make_executor, ns_to_time, run_node, stamp_to_ns)
from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_core.stats import RollingStats
from anyteleop_detection import image_transport
from anyteleop_detection.camera_driver_node import CameraPublisher
from anyteleop_detection.capture_params import (SOURCE_PARAMETERS, capture_setup, optical_frame_id,
                                                resolve_intrinsics)
from anyteleop_detection.depth import depth_to_metres
from anyteleop_detection.detector import DetectorConfig, HandDetector, HandResult
from anyteleop_detection.frame_sync import ColorDepthSync, GapCounter
from anyteleop_detection.hand_calibration import (HandCalibrationSaver, load_hand_calibration, save_hand_calibration,
                                                  with_hand_calibration)
from anyteleop_detection.messages import to_msg
from anyteleop_detection.preview import draw_preview, encode_jpeg
from anyteleop_detection.ros_convert import (MAX_IMAGE_PIXELS, FrameRejected, camera_info_to_intrinsics, check_sizes,
                                             image_to_depth, image_to_rgb)
from anyteleop_detection.sources import CaptureLoop, Frame, make_source
from anyteleop_detection.tracking import STATE_NAMES, TrackerConfig

PARAMETERS = ParameterTable('hand_detector', [
    Param('camera_id', 'cam0', 'subscribes `<camera_id>/color/...`, publishes `<camera_id>/hand_detection`'),
    Param('frame_id', '', 'capture mode: the images\' frame; "" = `<namespace>/<camera_id>_optical_frame`'),
    Param('model', 'full', 'MediaPipe model complexity 1 (`full`) or 0 (`lite`)', choices=('full', 'lite')),
    Param('hands', 'right', '`both`: bimanual, one message per hand per frame; `any`: the best hand, whichever '
          'it is', choices=('right', 'left', 'both', 'any')),
    Param('max_num_hands', 0, '0 = 1 (2 for `both`); more makes MediaPipe run palm detection every frame',
          minimum=0),
    Param('min_detection_confidence', 0.5, 'MediaPipe\'s', minimum=0.0, maximum=1.0),
    Param('min_tracking_confidence', 0.2, 'MediaPipe\'s: landmark presence below which tracking drops the hand',
          minimum=0.0, maximum=1.0),
    Param('redetect_on_loss', True, 'a frame where MediaPipe\'s tracking lost a hand also goes through palm '
          'detection'),
    Param('image_mirrored', False, 'the stream is selfie-mirrored (see *Handedness*)'),
    Param('use_depth', False, 'RGB-D: subscribe `<camera_id>/aligned_depth_to_color/image_raw`'),
    Param('depth_wait_s', 0.05, 'how long a colour frame waits for its depth frame', minimum=0.0),
    Param('depth_window_radius', 2, 'depth lookup window radius (2: 5x5 px)', minimum=0),
    Param('depth_min_m', 0.1, 'valid depth range: nearest (m)', minimum=0.0),
    Param('depth_max_m', 3.0, 'valid depth range: farthest (m)', positive=True),
    Param('depth_tolerance_m', 0.02, 'in-window depth tolerance (m)', minimum=0.0),
    Param('depth_outlier_m', 0.015, '3D outlier threshold of the wrist fit (m)', positive=True),
    Param('pnp_refine', True, 'RGB only: refine the pose on the reprojection error'),
    Param('palm_length_m', 0.0, 'the operator\'s palm length, wrist to middle MCP (m); scales MediaPipe\'s '
          'keypoints (RGB-only distance, retargeting proportions); 0 = not known', minimum=0.0, maximum=0.15),
    Param('palm_template', [0.0], 'the operator\'s palm shape: 18 numbers, wrist, thumb CMC and the four MCPs '
          '(x, y, z in the wrist frame, m) for the palm fit of the rotation; [0.0] = not known'),
    Param('estimate_hand_size', True, 'estimate what is not known (palm length, palm shape) from the RGB-D frames'),
    Param('palm_gate_deg', 25.0, 'RGB-D: the palm fit\'s rotation is used only within this of the all-keypoint '
          'fit (deg; 180 = always the palm fit)', minimum=0.0, maximum=180.0),
    Param('hand_calibration_file', '', 'the operator\'s hand calibration (YAML, next to the fusion\'s '
          '`calibration_file`; "" = none): read at start for what `palm_length_m` / `palm_template` leave unset, '
          'and written when this detector\'s RGB-D estimate is new (docs/detection.md)'),
    Param('load_hand_calibration', True, 'read `hand_calibration_file` at start if it exists'),
    Param('save_hand_calibration', True, 'write `hand_calibration_file` when the RGB-D estimate is new'),
    Param('filter_pose', True, 'One Euro filter with velocity lead on wrist pose and keypoints (docs/detection.md)'),
    Param('max_image_speed', 40.0, 'tracking: faster image motion (palm lengths / s) is an implausible jump '
          '(re-acquired)', positive=True),
    Param('max_speed_mps', 5.0, 'tracking with depth: a faster wrist (m/s) is an implausible jump (re-acquired)',
          positive=True),
    Param('max_gap_s', 0.5, 'tracking: a longer frame gap re-acquires', positive=True),
    Param('reacquire_frames', 1, 'consecutive detections before a new hand is reported', minimum=1),
    Param('image_qos', 'reliable', '`best_effort` matches an external driver that publishes best effort',
          choices=('reliable', 'best_effort')),
    Param('image_queue_depth', 2, 'images kept while the detector is busy; 1 = always process the newest frame '
          '(lowest latency when the detector is slower than the camera; the teleop graphs use 1)',
          minimum=1, maximum=100),
    Param('max_image_pixels', MAX_IMAGE_PIXELS, 'subscribed images (colour and depth) with more pixels are rejected '
          '(`image_too_large`) before their data is read', minimum=1),
    Param('preview_rate', 10.0, 'Hz of the preview (encoded only while someone subscribes); 0 = no preview',
          minimum=0.0),
    Param('preview_max_width', 640, 'preview width at most (px)', positive=True),
    Param('preview_jpeg_quality', 70, 'preview JPEG quality', minimum=1, maximum=100),
    Param('capture', False, 'in-process capture: the node owns the camera (the source parameters below, as '
          'camera_driver\'s)'),
    Param('publish_images', True, 'capture mode: also publish the image topics (only while someone subscribes)'),
    Param('wait_for_subscribers', 0, 'capture mode: start once this many readers take `hand_detection`',
          minimum=0),
    *SOURCE_PARAMETERS,
])


class HandDetectorNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('hand_detector')
        p = self.declare_table(PARAMETERS)
        self.p = p
        self.camera_id = str(p['camera_id'])
        self.max_pixels = int(p['max_image_pixels'])
        if not self.camera_id:
            raise ValueError('parameter camera_id must not be empty')
        tracker = TrackerConfig(max_image_speed=float(p['max_image_speed']), max_speed_mps=float(p['max_speed_mps']),
                                max_gap_s=float(p['max_gap_s']), reacquire_frames=int(p['reacquire_frames']))
        self.config = DetectorConfig(
            model=str(p['model']), hands=str(p['hands']), max_num_hands=int(p['max_num_hands']),
            min_detection_confidence=float(p['min_detection_confidence']),
            min_tracking_confidence=float(p['min_tracking_confidence']), image_mirrored=bool(p['image_mirrored']),
            redetect_on_loss=bool(p['redetect_on_loss']),
            depth_window_radius=int(p['depth_window_radius']), depth_min_m=float(p['depth_min_m']),
            depth_max_m=float(p['depth_max_m']), depth_tolerance_m=float(p['depth_tolerance_m']),
            depth_outlier_m=float(p['depth_outlier_m']), pnp_refine=bool(p['pnp_refine']), tracker=tracker,
            palm_length_m=float(p['palm_length_m']),
            palm_template=() if list(p['palm_template']) == [0.0] else tuple(float(v) for v in p['palm_template']),
            estimate_hand_size=bool(p['estimate_hand_size']), palm_gate_deg=float(p['palm_gate_deg']),
            filter_pose=bool(p['filter_pose']))
        self.hand_file = Path(p['hand_calibration_file']).expanduser() if p['hand_calibration_file'] else None
        self.hand_saver = HandCalibrationSaver() if self.hand_file is not None and p['save_hand_calibration'] else None
        if self.hand_file is not None and p['load_hand_calibration'] and self.hand_file.exists():
            hand = load_hand_calibration(self.hand_file)
            self.config = with_hand_calibration(self.config, hand)
            if self.hand_saver is not None:
                self.hand_saver.saved(hand)
            self.get_logger().info(f'hand calibration from {self.hand_file}: palm length '
                                   f'{self.config.palm_length_m * 1e3:.1f} mm')
        self.detector = HandDetector(self.config)
        self.diag = DiagnosticsReporter(self, 'detection')
        self.diag.set('model', self.config.model)
        self.diag.set('hands', self.config.hands)
        self.det_pub = self.create_publisher(HandDetection, f'{self.camera_id}/hand_detection', QOS_STREAM)
        self.preview_pub = self.create_publisher(CompressedImage, f'{self.camera_id}/hand_preview/compressed',
                                                 QOS_PREVIEW)
        self._preview_period = 1.0 / float(p['preview_rate']) if float(p['preview_rate']) > 0 else None
        self._last_preview = 0.0
        self.hop_ms = RollingStats()
        self.mediapipe_ms = RollingStats()
        self.gaps = GapCounter()
        self._detected = RollingStats()
        self._last_state = 'none'
        self._intr = None
        self._lock = threading.Lock()       # the detector is used from one thread at a time
        self.capture_loop = None
        if bool(p['capture']):
            self._start_capture()
        else:
            self._start_subscriptions()
        self.create_timer(1.0, self._update_diagnostics)
        self.get_logger().info(
            f"hand detector on {self.camera_id} ({'in-process capture' if self.capture_loop else 'subscribed'}), "
            f"model {self.config.model}, hands {self.config.hands}, depth {'on' if p['use_depth'] else 'off'}")

    # ------------------------------------------------------------------ subscribed mode
    def _start_subscriptions(self) -> None:
        cam = self.camera_id
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(self.p['image_queue_depth']),
                         reliability=ReliabilityPolicy.BEST_EFFORT if self.p['image_qos'] == 'best_effort'
                         else QOS_IMAGE.reliability, durability=QOS_IMAGE.durability)
        self.create_subscription(Image, f'{cam}/color/image_raw', self._on_image, qos)
        self.create_subscription(CameraInfo, f'{cam}/color/camera_info', self._on_camera_info, qos)
        self.sync = None
        if bool(self.p['use_depth']):
            self.sync = ColorDepthSync(max_wait_ns=int(float(self.p['depth_wait_s']) * 1e9))
            self.create_subscription(Image, f'{cam}/aligned_depth_to_color/image_raw', self._on_depth, qos)
            # runs only while a colour frame waits for its depth (a 200 Hz timer costs ~4 % of a core)
            self._expire_timer = self.create_timer(0.005, self._expire_pending)
            self._expire_timer.cancel()

    def _on_camera_info(self, msg: CameraInfo) -> None:
        try:
            intr = camera_info_to_intrinsics(msg)
        except FrameRejected as e:
            self.diag.reject(e.reason, e.detail)
            return
        self._intr = intr

    def _on_image(self, msg: Image) -> None:
        t_recv = time.perf_counter()
        stamp_ns = stamp_to_ns(msg.header.stamp)
        self.hop_ms.add((self.get_clock().now().nanoseconds - stamp_ns) * 1e-6)
        try:
            rgb = image_to_rgb(msg, self.max_pixels)
            if self._intr is None:
                raise FrameRejected('no_camera_info', f'no CameraInfo on {self.camera_id}/color/camera_info yet')
            check_sizes(rgb, self._intr, None)
        except FrameRejected as e:
            self.diag.reject(e.reason, e.detail)
            return
        self.gaps.add(stamp_ns)
        if self.sync is None:
            self._process(rgb, None, self._intr, msg.header, t_recv)
            return
        for _, (rgb_, header, t0), depth in self.sync.add_color(stamp_ns, time.monotonic_ns(),
                                                                (rgb, msg.header, t_recv)):
            self._process(rgb_, depth, self._intr, header, t0)
        if self.sync.pending and self._expire_timer.is_canceled():
            self._expire_timer.reset()

    def _on_depth(self, msg: Image) -> None:
        try:
            raw, enc = image_to_depth(msg, self.max_pixels)
            depth = depth_to_metres(raw, enc)
        except FrameRejected as e:
            self.diag.reject(e.reason, e.detail)
            return
        except ValueError as e:
            self.diag.reject('depth_encoding', str(e))
            return
        for _, (rgb, header, t0), d in self.sync.add_depth(stamp_to_ns(msg.header.stamp), depth):
            self._process(rgb, d, self._intr, header, t0)
        if not self.sync.pending:
            self._expire_timer.cancel()

    def _expire_pending(self) -> None:
        for _, (rgb, header, t0), _d in self.sync.expire(time.monotonic_ns()):
            self._process(rgb, None, self._intr, header, t0)
        if not self.sync.pending:
            self._expire_timer.cancel()

    # ------------------------------------------------------------------ capture mode
    def _start_capture(self) -> None:
        setup = capture_setup(self.p)
        self._setup = setup
        self.frame_id = optical_frame_id(self, self.camera_id, str(self.p['frame_id']))
        self.source = make_source(setup.config)
        self.source.open()
        depth = setup.config.kind == 'realsense' and setup.config.enable_depth
        self.images_out = CameraPublisher(self, self.camera_id, self.frame_id, depth) \
            if bool(self.p['publish_images']) else None
        self._mailbox: Frame | None = None
        self._cv = threading.Condition()
        self._running = True
        self._busy = False
        self.captured = 0
        self.dropped = 0
        self.capture_loop = CaptureLoop(self.source, self._on_captured, pace=setup.pace, rate_hz=setup.rate,
                                        consumer_ready=self._mailbox_empty, resizer=setup.resizer,
                                        on_error=self._on_capture_error, max_frames=setup.max_frames)
        self._worker = threading.Thread(target=self._work, name='detector', daemon=True)
        self._worker.start()
        self._wait_subs = int(self.p['wait_for_subscribers'])
        if self._wait_subs > 0:
            self._wait_timer = self.create_timer(0.05, self._start_when_subscribed)
        else:
            self.capture_loop.start()

    def _start_when_subscribed(self) -> None:
        if self.det_pub.get_subscription_count() >= self._wait_subs:
            self._wait_timer.cancel()
            self.capture_loop.start()

    def _mailbox_empty(self) -> bool:
        return self._mailbox is None and not self._busy

    def _on_captured(self, frame: Frame) -> None:
        if self._intr is None:
            h, w = frame.rgb.shape[:2]
            self._intr = resolve_intrinsics(self.source, self._setup, self.source.size or (w, h))
            if self.images_out is not None:
                self.images_out.set_intrinsics(self._intr)
            if self._intr.source == 'fov_guess':
                self.get_logger().warning(f'no device or file intrinsics: GUESSING them from a '
                                          f'{self._setup.fov_deg:.0f} deg horizontal field of view')
        with self._cv:
            if self._mailbox is not None:
                self.dropped += 1
            self._mailbox = frame
            self.captured += 1
            self._cv.notify()
        if self.images_out is not None and self.images_out.subscribers() > 0:
            self.images_out.publish(frame)

    def _work(self) -> None:
        while True:
            with self._cv:
                while self._running and self._mailbox is None:
                    self._cv.wait(0.5)
                if not self._running:
                    return
                frame, self._mailbox = self._mailbox, None
                self._busy = True
            try:
                t0 = time.perf_counter()
                header = Image().header
                header.frame_id = self.frame_id
                header.stamp = ns_to_time(frame.stamp_ns)
                self.hop_ms.add((time.time_ns() - frame.stamp_ns) * 1e-6)
                depth = frame.depth_mm.astype(np.float32) * np.float32(0.001) if frame.depth_mm is not None else None
                if depth is not None:
                    depth[frame.depth_mm == 0] = np.nan
                self._process(frame.rgb, depth, self._intr, header, t0)
            finally:
                self._busy = False

    def _on_capture_error(self, e: Exception) -> None:
        self.get_logger().error(f'camera source failed: {type(e).__name__}: {e}')
        self.diag.set_level(2, f'source failed: {e}')

    # ------------------------------------------------------------------ shared
    def _process(self, rgb: np.ndarray, depth_m, intr, header, t0: float) -> None:
        try:
            if depth_m is not None and depth_m.shape != rgb.shape[:2]:
                self.diag.reject('depth_size_mismatch', f'depth is {depth_m.shape[1]}x{depth_m.shape[0]}, '
                                                        f'colour is {rgb.shape[1]}x{rgb.shape[0]}: frame without depth')
                depth_m = None
            with self._lock:
                results = self.detector.process(rgb, header.stamp.sec + header.stamp.nanosec * 1e-9, intr, depth_m)
        except Exception as e:  # noqa: BLE001 - one bad frame must never kill the node
            self.diag.reject('processing_error', f'{type(e).__name__}: {e}')
            return
        for r in results:
            self.det_pub.publish(to_msg(r, header, self.camera_id))
        self.mediapipe_ms.add(self.detector.last_mediapipe_ms)
        self._detected.add(1.0 if any(r.detected for r in results) else 0.0)
        self._last_state = ','.join(f'{r.handedness or "hand"}:{STATE_NAMES[r.state]}' for r in results)
        self.diag.tick((time.perf_counter() - t0) * 1e3, header.stamp)
        if self._preview_period is not None:
            now = time.monotonic()
            if now - self._last_preview >= self._preview_period and self.preview_pub.get_subscription_count() > 0:
                self._last_preview = now
                self._publish_preview(rgb, results, header)

    def _publish_preview(self, rgb: np.ndarray, results: list[HandResult], header) -> None:
        img = draw_preview(rgb, results, int(self.p['preview_max_width']), self.config.image_mirrored,
                           label=self.camera_id)
        msg = CompressedImage()
        msg.header = header
        msg.format = 'jpeg'
        msg.data = encode_jpeg(img, int(self.p['preview_jpeg_quality']))
        self.preview_pub.publish(msg)

    def _update_diagnostics(self) -> None:
        d = self.diag
        hop = self.hop_ms.summary()
        if hop['n']:
            d.set('image_age_ms_median', hop['median'])
            d.set('image_age_ms_p99', hop['p99'])
        mp = self.mediapipe_ms.summary()
        if mp['n']:
            d.set('mediapipe_ms_median', mp['median'])
        det = self._detected.summary()
        if det['n']:
            d.set('detected_fraction', det['mean'])
        d.set('state', self._last_state)
        for k in ('losses', 'reacquisitions', 'jumps'):
            d.set(k, sum(tr.counts[k] for tr in self.detector.trackers.values()))
        for k, v in self.detector.counts.items():
            d.set(f'detector.{k}', v)
        d.set('frames_skipped', self.gaps.skipped)
        palm = self.detector.palm_length_m
        d.set('palm_length_mm', round(palm * 1e3, 1) if np.isfinite(palm) else 'unknown')
        self._save_hand_calibration()
        if getattr(self, 'sync', None) is not None:
            for k, v in self.sync.counts.items():
                d.set(f'depth.{k}', v)
        if self.capture_loop is not None:
            d.set('capture_frames', self.captured)
            d.set('capture_dropped', self.dropped)

    def _save_hand_calibration(self) -> None:
        if self.hand_saver is None:
            return
        with self._lock:
            cal = self.hand_saver.due(self.detector, self.get_namespace().strip('/'))
        if cal is None:
            return
        try:
            save_hand_calibration(self.hand_file, cal)
        except OSError as e:
            self.get_logger().error(f'cannot write the hand calibration {self.hand_file}: {e}')
            self.hand_saver = None
            return
        self.hand_saver.saved(cal)
        self.get_logger().info(f'hand calibration written to {self.hand_file}: palm length '
                               f'{cal.palm_length_m * 1e3:.1f} mm')

    def on_shutdown(self) -> None:
        if self.capture_loop is not None:
            self.capture_loop.stop()
            with self._cv:
                self._running = False
                self._cv.notify()
            self._worker.join(timeout=3)
            self.source.close()
        self.detector.close()


def main(args=None) -> int:
    image_transport.configure_fastdds(free_large_samples=True)     # one huge image does not stay allocated
    return run_node(HandDetectorNode, args, executor_factory=make_executor)

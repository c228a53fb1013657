"""``camera_driver``: publish a video file, image folder, webcam or RealSense as ROS camera topics.

Topics (relative, inside the operator namespace; docs/interfaces.md):
``<camera_id>/color/image_raw`` (rgb8), ``<camera_id>/color/camera_info``,
and for a RealSense with depth ``<camera_id>/aligned_depth_to_color/image_raw``
(16UC1, mm) and its ``camera_info``. The header stamp is the capture time.
Parameters: :data:`PARAMETERS` (``capture_params.SOURCE_PARAMETERS`` plus
``camera_id``, ``frame_id``, ``exit_at_end`` and ``wait_for_subscribers``).
"""
from __future__ import annotations

import threading
import time

from anyteleop_msgs.msg import HandDetection
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image

from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_ros.node_common import (AnyteleopNode, QOS_IMAGE, QOS_STREAM, DiagnosticsReporter, make_executor,
                                           ns_to_time, run_node, stamp_to_ns)
from anyteleop_detection import image_transport
from anyteleop_detection.capture_params import (SOURCE_PARAMETERS, capture_setup, optical_frame_id,
                                                resolve_intrinsics)
from anyteleop_detection.ros_convert import fill_camera_info, fill_image
from anyteleop_detection.sources import CaptureLoop, Frame, make_source


PARAMETERS = ParameterTable('camera_driver', [
    Param('camera_id', 'cam0', 'topic prefix `<camera_id>/...`'),
    Param('frame_id', '', '"" = `<namespace>/<camera_id>_optical_frame`'),
    *SOURCE_PARAMETERS,
    Param('exit_at_end', False, 'shut the node down when the source ends (a file played once, `max_frames`)'),
    Param('wait_for_subscribers', 0, 'start capturing only once this many readers subscribe to '
          '`<camera_id>/color/image_raw` and as many to its `camera_info` (0 = at once; offline and benchmark use)',
          minimum=0),
])


class CameraPublisher:
    """The colour (+ depth) image and camera_info publishers of one camera."""

    def __init__(self, node: Node, camera_id: str, frame_id: str, depth: bool) -> None:
        self.frame_id = frame_id
        self.color = node.create_publisher(Image, f'{camera_id}/color/image_raw', QOS_IMAGE)
        self.color_info = node.create_publisher(CameraInfo, f'{camera_id}/color/camera_info', QOS_IMAGE)
        self.depth = self.depth_info = None
        if depth:
            self.depth = node.create_publisher(Image, f'{camera_id}/aligned_depth_to_color/image_raw', QOS_IMAGE)
            self.depth_info = node.create_publisher(CameraInfo, f'{camera_id}/aligned_depth_to_color/camera_info',
                                                    QOS_IMAGE)
        self._info = CameraInfo()

    def set_intrinsics(self, intr) -> None:
        fill_camera_info(self._info, intr)
        self._info.header.frame_id = self.frame_id

    def subscribers(self) -> int:
        n = self.color.get_subscription_count()
        if self.depth is not None:
            n += self.depth.get_subscription_count()
        return n

    def publish(self, frame: Frame) -> None:
        img = Image()
        img.header.frame_id = self.frame_id
        img.header.stamp = ns_to_time(frame.stamp_ns)
        fill_image(img, frame.rgb, 'rgb8')
        self._info.header.stamp = img.header.stamp
        # camera_info first, depth before colour: a detector that processes on the colour image has
        # the intrinsics and the depth of that very frame already
        self.color_info.publish(self._info)
        if self.depth is not None and frame.depth_mm is not None:
            d = Image()
            d.header = img.header
            fill_image(d, frame.depth_mm, '16UC1')
            self.depth_info.publish(self._info)
            self.depth.publish(d)
        self.color.publish(img)


class CameraDriver(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('camera_driver')
        p = self.declare_table(PARAMETERS)
        self.camera_id = p['camera_id']
        if not self.camera_id:
            raise ValueError('parameter camera_id must not be empty')
        self.frame_id = optical_frame_id(self, self.camera_id, p['frame_id'])
        self.exit_at_end = p['exit_at_end']
        self.setup = capture_setup(p)
        self.source = make_source(self.setup.config)
        self.source.open()                     # SourceUnavailable (RuntimeError) names the missing device
        depth = self.setup.config.kind == 'realsense' and self.setup.config.enable_depth
        self.out = CameraPublisher(self, self.camera_id, self.frame_id, depth)
        self.diag = DiagnosticsReporter(self, 'camera')
        self.diag.set('source', self.setup.config.kind)
        self._intr = None
        self._ack = threading.Event()
        self._last_stamp_ns = 0
        if self.setup.pace == 'consumer':
            self.create_subscription(HandDetection, f'{self.camera_id}/hand_detection', self._on_detection,
                                     QOS_STREAM)
        self.loop = CaptureLoop(self.source, self._on_frame, pace=self.setup.pace, rate_hz=self.setup.rate,
                                consumer_ready=self._ack.is_set, resizer=self.setup.resizer,
                                on_end=self._on_end, on_error=self._on_error, max_frames=self.setup.max_frames)
        self.get_logger().info(f'{self.setup.config.kind} source open ({self.source.size[0]}x{self.source.size[1]}'
                               f' at {self.source.nominal_fps:.1f} Hz nominal), publishing '
                               f'{self.camera_id}/color/image_raw, pace {self.setup.pace}'
                               if self.source.size else f'{self.setup.config.kind} source open')
        self._wait_subs = p['wait_for_subscribers']
        if self._wait_subs > 0:
            self._wait_timer = self.create_timer(0.05, self._start_when_subscribed)
        else:
            self.loop.start()

    def _start_when_subscribed(self) -> None:
        """Offline/benchmark use: no frame is published before ``wait_for_subscribers`` readers take the images
        and as many take their camera_info. DDS matches each topic on its own: a detector whose image
        subscription is matched before its camera_info one would reject the first frame (``no_camera_info``)."""
        if min(self.out.color.get_subscription_count(), self.out.color_info.get_subscription_count()) \
                >= self._wait_subs:
            self._wait_timer.cancel()
            self.get_logger().info(f'{self._wait_subs} subscriber(s) present: starting the capture')
            self.loop.start()

    def _on_detection(self, msg: HandDetection) -> None:
        if stamp_to_ns(msg.header.stamp) >= self._last_stamp_ns:
            self._ack.set()

    def _on_frame(self, frame: Frame) -> None:
        t0 = time.perf_counter()
        if self._intr is None:
            h, w = frame.rgb.shape[:2]
            self._intr = resolve_intrinsics(self.source, self.setup, self.source.size or (w, h))
            self.out.set_intrinsics(self._intr)
            self.diag.set('intrinsics_source', self._intr.source)
            self.diag.set('width', self._intr.width)
            self.diag.set('height', self._intr.height)
            if self._intr.source == 'fov_guess':
                self.get_logger().warning(
                    f'no device or file intrinsics: GUESSING them from a {self.setup.fov_deg:.0f} deg horizontal '
                    f'field of view (fx = {self._intr.fx:.1f} px); set camera_info_file for real ones')
        self._ack.clear()
        self._last_stamp_ns = frame.stamp_ns
        self.out.publish(frame)
        self.diag.tick((time.perf_counter() - t0) * 1e3)
        self.diag.set('consumer_timeouts', self.loop.consumer_timeouts)

    def _on_end(self) -> None:
        self.get_logger().info(f'source ended after {self.loop.frames} frames')
        self.diag.set('ended', 'true')
        if self.exit_at_end:
            self.context.try_shutdown()

    def _on_error(self, e: Exception) -> None:
        self.get_logger().error(f'camera source failed: {type(e).__name__}: {e}')
        self.diag.set_level(2, f'source failed: {e}')

    def on_shutdown(self) -> None:
        self.loop.stop()
        self.source.close()


def main(args=None) -> int:
    image_transport.configure_fastdds()
    return run_node(CameraDriver, args, executor_factory=make_executor)

"""Camera frame sources: video file, image folder, OpenCV webcam, Intel RealSense (no rclpy).

Every source yields :class:`Frame` (RGB uint8, optional depth uint16 in
millimetres aligned to colour, the capture wall time in ns) and knows its
intrinsics when the device reports them. A missing file or device raises
:class:`SourceUnavailable` (a RuntimeError) naming it.

    src = make_source(SourceConfig(kind='video', path='hand.mp4', loop=True))
    src.open()
    frame = src.read()          # None at the end of a file that does not loop
    src.close()

:class:`CaptureLoop` runs a source in a thread with pacing (the file's frame
rate, as fast as possible, or one frame per consumer acknowledgement) and
hands each frame to a callback: the camera driver node publishes it, the
detector's in-process capture mode detects on it directly.
"""
from __future__ import annotations

import dataclasses
import glob
import math
import os
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np

from anyteleop_detection.camera_model import CameraIntrinsics, center_crop_box

SOURCE_KINDS = ('video', 'images', 'webcam', 'realsense')
PACE_MODES = ('realtime', 'max', 'consumer')
IMAGE_SUFFIXES = ('.png', '.jpg', '.jpeg', '.bmp', '.ppm', '.tif', '.tiff')


class SourceUnavailable(RuntimeError):
    """The configured file or device cannot be opened; the message names it."""


@dataclasses.dataclass
class Frame:
    rgb: np.ndarray                     # (H, W, 3) uint8 RGB
    stamp_ns: int                       # capture time, wall clock (time.time_ns())
    index: int                          # frame counter of the source (restarts on loop)
    depth_mm: np.ndarray | None = None  # (H, W) uint16 millimetres aligned to colour, 0 = none


@dataclasses.dataclass(frozen=True)
class SourceConfig:
    kind: str = 'video'
    path: str = ''                # video file, or image folder / glob pattern
    loop: bool = True
    device: str = '0'             # webcam: index or /dev/videoN path
    serial: str = ''              # realsense: serial number ('' = the only/first device)
    width: int = 0                # requested capture size (webcam, realsense); 0 = device default
    height: int = 0
    fps: float = 0.0              # requested rate (webcam, realsense), image-folder rate; 0 = default
    enable_depth: bool = True     # realsense

    def __post_init__(self) -> None:
        if self.kind not in SOURCE_KINDS:
            raise ValueError(f'source must be one of {SOURCE_KINDS}, got {self.kind!r}')
        if self.width < 0 or self.height < 0 or (self.width == 0) != (self.height == 0):
            raise ValueError(f'width and height must both be 0 or both positive, got {self.width}x{self.height}')
        if self.fps < 0 or not math.isfinite(self.fps):
            raise ValueError(f'fps must be >= 0, got {self.fps}')


class FrameSource:
    name = 'source'
    #: True when the device paces itself (read blocks until the next frame)
    live = False

    def __init__(self) -> None:
        self.intrinsics: CameraIntrinsics | None = None
        self.nominal_fps: float = 30.0
        self.size: tuple[int, int] | None = None

    def open(self) -> None:
        raise NotImplementedError

    def read(self) -> Frame | None:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self) -> 'FrameSource':
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class VideoFileSource(FrameSource):
    name = 'video'

    def __init__(self, path: str, loop: bool = True) -> None:
        super().__init__()
        self.path = Path(path)
        self.loop = loop
        self._cap = None
        self._index = 0

    def open(self) -> None:
        import cv2
        if not str(self.path):
            raise SourceUnavailable('video source: no video_path given')
        if not self.path.is_file():
            raise SourceUnavailable(f'video file {self.path} does not exist')
        # one decoding thread: as fast here (2.8 vs 2.6 ms per 720p frame) and it leaves the other core to
        # the consumers of the frame just published
        cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_N_THREADS, 1])
        if not cap.isOpened():
            cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise SourceUnavailable(f'video file {self.path} could not be opened by OpenCV')
        self._cap = cap
        fps = cap.get(cv2.CAP_PROP_FPS)
        self.nominal_fps = float(fps) if fps and math.isfinite(fps) and fps > 0 else 30.0
        self.size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))

    def read(self) -> Frame | None:
        import cv2
        ok, bgr = self._cap.read()
        if not ok and self.loop and self._index > 0:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            self._index = 0
            ok, bgr = self._cap.read()
        if not ok:
            return None
        frame = Frame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), time.time_ns(), self._index)
        self._index += 1
        return frame

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None


class ImageFolderSource(FrameSource):
    """Images of a folder (sorted by name) or of a glob pattern, at ``fps`` (default 30)."""
    name = 'images'

    def __init__(self, path: str, loop: bool = True, fps: float = 0.0) -> None:
        super().__init__()
        self.path = path
        self.loop = loop
        self.nominal_fps = fps or 30.0
        self.files: list[str] = []
        self._i = 0
        self.unreadable = 0

    def open(self) -> None:
        if not self.path:
            raise SourceUnavailable('images source: no image_dir given')
        if os.path.isdir(self.path):
            files = [str(p) for p in sorted(Path(self.path).iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES]
        else:
            files = sorted(glob.glob(self.path))
        if not files:
            raise SourceUnavailable(f'image folder/pattern {self.path} holds no images ({", ".join(IMAGE_SUFFIXES)})')
        self.files = files

    def read(self) -> Frame | None:
        import cv2
        for _ in range(len(self.files)):
            if self._i >= len(self.files):
                if not self.loop:
                    return None
                self._i = 0
            name = self.files[self._i]
            index = self._i
            self._i += 1
            bgr = cv2.imread(name, cv2.IMREAD_COLOR)
            if bgr is None:
                self.unreadable += 1
                continue
            if self.size is None:
                self.size = (bgr.shape[1], bgr.shape[0])
            return Frame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), time.time_ns(), index)
        return None


class WebcamSource(FrameSource):
    name = 'webcam'
    live = True

    def __init__(self, device: str = '0', width: int = 0, height: int = 0, fps: float = 0.0) -> None:
        super().__init__()
        self.device = str(device)
        self.req = (width, height, fps)
        self._cap = None
        self._index = 0

    def open(self) -> None:
        import cv2
        dev: int | str = int(self.device) if self.device.isdigit() else self.device
        path = f'/dev/video{dev}' if isinstance(dev, int) else dev
        if path.startswith('/dev/') and not os.path.exists(path):
            raise SourceUnavailable(f'webcam {path} does not exist (no such video device; '
                                    f'present: {", ".join(sorted(glob.glob("/dev/video*"))) or "none"})')
        cap = cv2.VideoCapture(dev, cv2.CAP_V4L2) if isinstance(dev, int) else cv2.VideoCapture(dev)
        if not cap.isOpened():
            raise SourceUnavailable(f'webcam {path} could not be opened by OpenCV')
        w, h, fps = self.req
        if w:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, w)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
        if fps:
            cap.set(cv2.CAP_PROP_FPS, fps)
        self._cap = cap
        got = cap.get(cv2.CAP_PROP_FPS)
        self.nominal_fps = float(got) if got and got > 0 else (fps or 30.0)
        self.size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))

    def read(self) -> Frame | None:
        import cv2
        ok, bgr = self._cap.read()
        if not ok:
            raise SourceUnavailable(f'webcam {self.device} stopped delivering frames')
        stamp = time.time_ns()
        frame = Frame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), stamp, self._index)
        self._index += 1
        return frame

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None


def import_pyrealsense2():
    try:
        import pyrealsense2 as rs
    except ImportError as e:
        raise SourceUnavailable(f'Intel RealSense: pyrealsense2 cannot be imported ({e}); '
                                f'on Debian it needs libusb-1.0-0') from None
    return rs


class RealSenseSource(FrameSource):
    """Colour + depth aligned to colour; intrinsics from the device; selection by serial number."""
    name = 'realsense'
    live = True

    def __init__(self, serial: str = '', width: int = 0, height: int = 0, fps: float = 0.0,
                 enable_depth: bool = True) -> None:
        super().__init__()
        self.serial = serial
        self.req = (width or 640, height or 480, int(fps or 30))
        self.enable_depth = enable_depth
        self._pipe = None
        self._align = None
        self._depth_to_mm = 1.0
        self._index = 0

    @staticmethod
    def connected_serials() -> list[str]:
        rs = import_pyrealsense2()
        ctx = rs.context()
        return [d.get_info(rs.camera_info.serial_number) for d in ctx.query_devices()]

    def open(self) -> None:
        rs = import_pyrealsense2()
        serials = self.connected_serials()
        if not serials:
            raise SourceUnavailable('Intel RealSense: no device connected'
                                    + (f' (serial {self.serial} requested)' if self.serial else ''))
        if self.serial and self.serial not in serials:
            raise SourceUnavailable(f'Intel RealSense serial {self.serial} not connected; '
                                    f'connected: {", ".join(serials)}')
        w, h, fps = self.req
        cfg = rs.config()
        cfg.enable_device(self.serial or serials[0])
        cfg.enable_stream(rs.stream.color, w, h, rs.format.rgb8, fps)
        if self.enable_depth:
            cfg.enable_stream(rs.stream.depth, w, h, rs.format.z16, fps)
        pipe = rs.pipeline()
        try:
            profile = pipe.start(cfg)
        except RuntimeError as e:
            raise SourceUnavailable(f'Intel RealSense {self.serial or serials[0]}: cannot start '
                                    f'{w}x{h}@{fps}: {e}') from None
        self._pipe = pipe
        if self.enable_depth:
            self._align = rs.align(rs.stream.color)
            scale = profile.get_device().first_depth_sensor().get_depth_scale()
            self._depth_to_mm = scale * 1000.0
        vp = profile.get_stream(rs.stream.color).as_video_stream_profile()
        i = vp.get_intrinsics()
        model = 'plumb_bob' if i.model in (rs.distortion.brown_conrady, rs.distortion.modified_brown_conrady,
                                           rs.distortion.inverse_brown_conrady) else 'plumb_bob'
        self.intrinsics = CameraIntrinsics(i.width, i.height, i.fx, i.fy, i.ppx, i.ppy,
                                           tuple(float(c) for c in i.coeffs), model, 'device')
        self.nominal_fps = float(fps)
        self.size = (i.width, i.height)

    def read(self) -> Frame | None:
        frames = self._pipe.wait_for_frames(5000)
        stamp = time.time_ns()
        if self._align is not None:
            frames = self._align.process(frames)
        color = frames.get_color_frame()
        rgb = np.asanyarray(color.get_data()).copy()
        depth = None
        if self._align is not None:
            d = np.asanyarray(frames.get_depth_frame().get_data())
            depth = d.copy() if abs(self._depth_to_mm - 1.0) < 1e-6 else \
                np.clip(np.round(d * self._depth_to_mm), 0, 65535).astype(np.uint16)
        frame = Frame(rgb, stamp, self._index, depth)
        self._index += 1
        return frame

    def close(self) -> None:
        if self._pipe is not None:
            try:
                self._pipe.stop()
            except RuntimeError:
                pass
            self._pipe = None


def make_source(cfg: SourceConfig) -> FrameSource:
    if cfg.kind == 'video':
        return VideoFileSource(cfg.path, cfg.loop)
    if cfg.kind == 'images':
        return ImageFolderSource(cfg.path, cfg.loop, cfg.fps)
    if cfg.kind == 'webcam':
        return WebcamSource(cfg.device, cfg.width, cfg.height, cfg.fps)
    return RealSenseSource(cfg.serial, cfg.width, cfg.height, cfg.fps, cfg.enable_depth)


# ---------------------------------------------------------------------- resizing

class FrameResizer:
    """Centre-crop to the output aspect ratio, then resize; intrinsics follow."""

    def __init__(self, out_w: int, out_h: int) -> None:
        if out_w <= 0 or out_h <= 0:
            raise ValueError(f'output size must be positive, got {out_w}x{out_h}')
        self.out = (int(out_w), int(out_h))

    def __call__(self, frame: Frame) -> Frame:
        import cv2
        h, w = frame.rgb.shape[:2]
        if (w, h) == self.out:
            return frame
        x0, y0, cw, ch = center_crop_box(w, h, *self.out)
        # area averaging only where bilinear would alias (below half size): 2.5 vs 0.5 ms at 960x720 -> 640x480
        interp = cv2.INTER_AREA if self.out[0] < 0.5 * cw else cv2.INTER_LINEAR
        rgb = cv2.resize(frame.rgb[y0:y0 + ch, x0:x0 + cw], self.out, interpolation=interp)
        depth = None
        if frame.depth_mm is not None:
            depth = cv2.resize(frame.depth_mm[y0:y0 + ch, x0:x0 + cw], self.out, interpolation=cv2.INTER_NEAREST)
        return Frame(rgb, frame.stamp_ns, frame.index, depth)

    def intrinsics(self, intr: CameraIntrinsics) -> CameraIntrinsics:
        if (intr.width, intr.height) == self.out:
            return intr
        x0, y0, cw, ch = center_crop_box(intr.width, intr.height, *self.out)
        return intr.cropped_resized(x0, y0, cw, ch, *self.out)


# ---------------------------------------------------------------------- capture loop

class CaptureLoop:
    """Read a source in a thread and hand every frame to ``on_frame``.

    pace ``realtime``: one frame per 1/rate s (rate = ``rate_hz`` or the
    source's own); ``max``: as fast as the source reads; ``consumer``: the
    next frame once ``consumer_ready()`` is true (the consumer has taken the
    previous one) or after ``consumer_timeout_s``. Live devices pace
    themselves (``realtime`` adds no sleep then). A file's frame is decoded
    and resized first, then stamped at the moment it is handed over (a
    simulated camera whose frames are ready at their stamp); a live frame is
    stamped when the device delivers it. ``on_end`` is called when a
    non-looping source is exhausted, ``on_error`` with the exception when
    reading fails.
    """

    def __init__(self, source: FrameSource, on_frame: Callable[[Frame], None], pace: str = 'realtime',
                 rate_hz: float = 0.0, consumer_ready: Callable[[], bool] | None = None,
                 consumer_timeout_s: float = 1.0, resizer: FrameResizer | None = None,
                 on_end: Callable[[], None] | None = None, on_error: Callable[[Exception], None] | None = None,
                 max_frames: int = 0) -> None:
        if pace not in PACE_MODES:
            raise ValueError(f'pace must be one of {PACE_MODES}, got {pace!r}')
        if pace == 'consumer' and consumer_ready is None:
            raise ValueError("pace 'consumer' needs a consumer_ready callback")
        self.source = source
        self.on_frame = on_frame
        self.pace = pace
        self.rate_hz = rate_hz
        self.consumer_ready = consumer_ready
        self.consumer_timeout_s = consumer_timeout_s
        self.resizer = resizer
        self.on_end = on_end
        self.on_error = on_error
        self.max_frames = max_frames
        self.frames = 0
        self.consumer_timeouts = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def period_s(self) -> float:
        rate = self.rate_hz or self.source.nominal_fps or 30.0
        return 1.0 / rate

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name=f'capture-{self.source.name}', daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 3.0) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _wait_consumer(self) -> None:
        deadline = time.monotonic() + self.consumer_timeout_s
        while not self._stop.is_set() and not self.consumer_ready():
            if time.monotonic() > deadline:
                self.consumer_timeouts += 1
                return
            time.sleep(0.0005)

    def _run(self) -> None:
        next_due = time.monotonic()
        try:
            while not self._stop.is_set():
                if self.max_frames and self.frames >= self.max_frames:
                    break
                frame = self.source.read()
                if frame is None:
                    break
                if self.resizer is not None:      # before pacing: a paced frame is ready when stamped
                    frame = self.resizer(frame)
                if self.pace == 'realtime' and not self.source.live:
                    now = time.monotonic()
                    if next_due - now > 0:
                        self._stop.wait(next_due - now)
                    next_due = max(next_due + self.period_s, time.monotonic() - self.period_s)
                    frame.stamp_ns = time.time_ns()
                elif self.pace == 'consumer' and self.frames > 0:
                    self._wait_consumer()
                    frame.stamp_ns = time.time_ns()
                elif not self.source.live:
                    frame.stamp_ns = time.time_ns()
                if self._stop.is_set():
                    break
                self.on_frame(frame)
                self.frames += 1
        except Exception as e:  # noqa: BLE001 - reported to the owner
            if self.on_error is not None:
                self.on_error(e)
                return
            raise
        if not self._stop.is_set() and self.on_end is not None:
            self.on_end()

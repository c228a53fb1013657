"""sensor_msgs <-> numpy for images and camera info, with input validation (messages only, no rclpy).

Every check that fails raises :class:`FrameRejected` with a short ``reason``
(the ``rejected.<reason>`` diagnostics key) and a human-readable detail:

==========================  ===============================================
reason                      input
==========================  ===============================================
``empty_frame``             width or height 0, or no data
``image_too_large``         more pixels than ``max_pixels`` (checked before anything reads the data)
``encoding``                a colour encoding other than rgb8, bgr8, rgba8, bgra8, mono8
``corrupt_frame``           step too small, data shorter than step * height
``depth_encoding``          a depth encoding other than 16UC1, mono16, 32FC1
``depth_size_mismatch``     depth image size differs from the colour image's
``no_camera_info``          no CameraInfo received yet for this camera
``camera_info_invalid``     K not finite / non-positive focal length
``camera_info_size``        CameraInfo size differs from the image size
``bad_jpeg``                a CompressedImage that does not decode
==========================  ===============================================
"""
from __future__ import annotations

import numpy as np

from anyteleop_detection.camera_model import CameraIntrinsics

#: the detector's default ``max_image_pixels``: 4096 x 4096 (a 4K frame is 8.3 Mpx)
MAX_IMAGE_PIXELS = 4096 * 4096
COLOR_ENCODINGS = {'rgb8': 3, 'bgr8': 3, 'rgba8': 4, 'bgra8': 4, 'mono8': 1}
DEPTH_DTYPES = {'16UC1': np.dtype(np.uint16), 'mono16': np.dtype(np.uint16), '32FC1': np.dtype(np.float32)}


class FrameRejected(ValueError):
    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f'{reason}: {detail}')
        self.reason = reason
        self.detail = detail


def _check_layout(msg, bytes_per_pixel: int, max_pixels: int | None) -> np.ndarray:
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if max_pixels is not None and h * w > max_pixels:
        raise FrameRejected('image_too_large', f'{w}x{h} image ({h * w} px) is larger than {max_pixels} px')
    if h <= 0 or w <= 0 or len(msg.data) == 0:
        raise FrameRejected('empty_frame', f'{w}x{h} image with {len(msg.data)} bytes')
    if step < w * bytes_per_pixel:
        raise FrameRejected('corrupt_frame', f'step {step} < width {w} x {bytes_per_pixel} bytes')
    if len(msg.data) < step * h:
        raise FrameRejected('corrupt_frame', f'{len(msg.data)} bytes of data, step x height = {step * h}')
    buf = np.frombuffer(msg.data, dtype=np.uint8, count=step * h)
    return buf.reshape(h, step)[:, :w * bytes_per_pixel]


def image_to_rgb(msg, max_pixels: int | None = None) -> np.ndarray:
    """sensor_msgs/Image (rgb8, bgr8, rgba8, bgra8, mono8) -> (H, W, 3) uint8 RGB (a view for rgb8); an image
    of more than ``max_pixels`` is rejected before its data is read."""
    enc = msg.encoding.lower()
    if enc not in COLOR_ENCODINGS:
        raise FrameRejected('encoding', f'colour encoding {msg.encoding!r} not supported '
                                        f'({", ".join(COLOR_ENCODINGS)})')
    c = COLOR_ENCODINGS[enc]
    rows = _check_layout(msg, c, max_pixels)
    img = rows.reshape(int(msg.height), int(msg.width), c)
    if enc == 'rgb8':
        return img
    import cv2
    code = {'bgr8': cv2.COLOR_BGR2RGB, 'rgba8': cv2.COLOR_RGBA2RGB, 'bgra8': cv2.COLOR_BGRA2RGB,
            'mono8': cv2.COLOR_GRAY2RGB}[enc]
    return cv2.cvtColor(np.ascontiguousarray(img if c > 1 else img[:, :, 0]), code)


def image_to_depth(msg, max_pixels: int | None = None) -> tuple[np.ndarray, str]:
    """sensor_msgs/Image 16UC1/mono16 (mm) or 32FC1 (m) -> (array, encoding) in host byte order."""
    enc = msg.encoding
    if enc not in DEPTH_DTYPES:
        raise FrameRejected('depth_encoding', f'depth encoding {enc!r} not supported (16UC1 mm, 32FC1 m)')
    dt = DEPTH_DTYPES[enc]
    rows = _check_layout(msg, dt.itemsize, max_pixels)
    src = dt.newbyteorder('>' if msg.is_bigendian else '<')
    arr = np.ascontiguousarray(rows).view(src).reshape(int(msg.height), int(msg.width))
    if not src.isnative:
        arr = arr.astype(dt)
    return arr, enc


def fill_image(msg, array: np.ndarray, encoding: str):
    """Fill a sensor_msgs/Image from a contiguous (H, W[, C]) array (header untouched)."""
    a = np.ascontiguousarray(array)
    msg.height, msg.width = int(a.shape[0]), int(a.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = int(a.strides[0])
    msg.data = a.tobytes()
    return msg


def camera_info_to_intrinsics(msg) -> CameraIntrinsics:
    """sensor_msgs/CameraInfo -> CameraIntrinsics (FrameRejected 'camera_info_invalid' if unusable)."""
    try:
        return CameraIntrinsics.from_k(int(msg.width), int(msg.height), list(msg.k), list(msg.d),
                                       msg.distortion_model or 'plumb_bob', 'camera_info')
    except ValueError as e:
        raise FrameRejected('camera_info_invalid', str(e)) from None


def fill_camera_info(msg, intr: CameraIntrinsics):
    f = intr.camera_info_fields()
    msg.width, msg.height = f['width'], f['height']
    msg.distortion_model = f['distortion_model']
    msg.d = [float(v) for v in f['d']]
    msg.k = f['k']
    msg.r = f['r']
    msg.p = f['p']
    return msg


def check_sizes(rgb: np.ndarray, intr: CameraIntrinsics | None, depth: np.ndarray | None) -> None:
    h, w = rgb.shape[:2]
    if intr is not None and (intr.width, intr.height) != (w, h):
        raise FrameRejected('camera_info_size', f'CameraInfo is {intr.width}x{intr.height}, image is {w}x{h}')
    if depth is not None and depth.shape[:2] != (h, w):
        raise FrameRejected('depth_size_mismatch', f'depth is {depth.shape[1]}x{depth.shape[0]}, colour is {w}x{h}')

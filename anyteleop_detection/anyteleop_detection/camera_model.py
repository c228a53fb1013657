"""Pinhole camera intrinsics (pure numpy/OpenCV, no rclpy).

Pixel conventions (docs/interfaces.md, docs/detection.md):

* ``CameraIntrinsics.K`` follows ROS ``sensor_msgs/CameraInfo``: integer
  coordinates are pixel CENTRES (the centre of the top-left pixel is (0, 0)).
* Image keypoints (``HandDetection.keypoints_image``, MediaPipe's landmarks
  times the image size) have their origin at the top-left pixel CORNER, so
  ``u_corner = u_K + 0.5``. :meth:`CameraIntrinsics.normalize` and
  :meth:`CameraIntrinsics.project` take and return corner-origin pixels.

Intrinsics come from a device, from a calibration file in the standard ROS
camera_info YAML format (:func:`load_camera_info_yaml`), from a CameraInfo
message, or, when nothing else is known, from a stated horizontal field of
view (:meth:`CameraIntrinsics.from_fov`, ``source == 'fov_guess'``).
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

#: corner-origin pixel coordinate minus centre-origin (K) coordinate
PIXEL_CENTER_OFFSET = 0.5
DISTORTION_MODELS = ('plumb_bob', 'rational_polynomial', 'equidistant', '')


@dataclasses.dataclass(frozen=True)
class CameraIntrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = ()
    distortion_model: str = 'plumb_bob'
    #: where the numbers came from: 'device', 'file', 'camera_info', 'fov_guess'
    source: str = 'unknown'

    def __post_init__(self) -> None:
        vals = (self.fx, self.fy, self.cx, self.cy, *self.distortion)
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f'camera intrinsics must be finite, got fx={self.fx} fy={self.fy} '
                             f'cx={self.cx} cy={self.cy} D={self.distortion}')
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f'focal lengths must be positive, got fx={self.fx} fy={self.fy}')
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f'image size must be positive, got {self.width}x{self.height}')
        object.__setattr__(self, '_K', np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]]))
        object.__setattr__(self, '_D', np.asarray(self.distortion, dtype=float))
        object.__setattr__(self, '_has_distortion', bool(np.any(self._D != 0.0)))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> 'CameraIntrinsics':
        """Square pixels, principal point at the image centre, focal length from the horizontal FOV."""
        if not 1.0 < hfov_deg < 179.0:
            raise ValueError(f'horizontal field of view must be in (1, 179) deg, got {hfov_deg}')
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(int(width), int(height), fx, fx, width / 2.0 - PIXEL_CENTER_OFFSET,
                   height / 2.0 - PIXEL_CENTER_OFFSET, (), 'plumb_bob', 'fov_guess')

    @classmethod
    def from_k(cls, width: int, height: int, k, d=(), distortion_model: str = 'plumb_bob',
               source: str = 'camera_info') -> 'CameraIntrinsics':
        """From a row-major 3x3 K (9 numbers, as in CameraInfo.k) and distortion D."""
        k = np.asarray(k, dtype=float).reshape(-1)
        if k.size != 9:
            raise ValueError(f'K must have 9 elements, got {k.size}')
        return cls(int(width), int(height), float(k[0]), float(k[4]), float(k[2]), float(k[5]),
                   tuple(float(v) for v in np.asarray(d, dtype=float).reshape(-1)),
                   distortion_model or 'plumb_bob', source)

    # ------------------------------------------------------------------ properties
    @property
    def K(self) -> np.ndarray:
        return self._K.copy()

    @property
    def D(self) -> np.ndarray:
        return self._D.copy()

    @property
    def has_distortion(self) -> bool:
        return self._has_distortion

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2 * math.atan(self.width / 2.0 / self.fx))

    def camera_info_fields(self) -> dict:
        """The CameraInfo fields (k, d, r, p, distortion_model, width, height) as plain lists."""
        K = self.K
        P = np.zeros((3, 4))
        P[:, :3] = K
        return {'width': self.width, 'height': self.height, 'distortion_model': self.distortion_model,
                'd': list(self.distortion), 'k': K.reshape(-1).tolist(),
                'r': np.eye(3).reshape(-1).tolist(), 'p': P.reshape(-1).tolist()}

    # ------------------------------------------------------------------ geometry
    def normalize(self, uv_corner: np.ndarray) -> np.ndarray:
        """Corner-origin pixels (N, 2) -> undistorted normalised image coordinates (N, 2) (x/z, y/z)."""
        uv = np.asarray(uv_corner, dtype=float).reshape(-1, 2) - PIXEL_CENTER_OFFSET
        if self.has_distortion:
            import cv2
            if self.distortion_model == 'equidistant':
                out = cv2.fisheye.undistortPoints(uv.reshape(-1, 1, 2), self.K, self.D[:4])
            else:
                out = cv2.undistortPoints(uv.reshape(-1, 1, 2), self.K, self.D)
            return out.reshape(-1, 2)
        return np.column_stack([(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy])

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera optical-frame points (N, 3), z > 0 -> corner-origin pixels (N, 2) (with distortion)."""
        P = np.asarray(points_cam, dtype=float).reshape(-1, 3)
        if self.has_distortion:
            import cv2
            if self.distortion_model == 'equidistant':
                uv, _ = cv2.fisheye.projectPoints(P.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K,
                                                  self.D[:4])
            else:
                uv, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), self.K, self.D)
            return uv.reshape(-1, 2) + PIXEL_CENTER_OFFSET
        z = P[:, 2]
        return np.column_stack([self.fx * P[:, 0] / z + self.cx, self.fy * P[:, 1] / z + self.cy]) \
            + PIXEL_CENTER_OFFSET

    def backproject(self, uv_corner: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Corner-origin pixels (N, 2) and depths along the optical axis (N,) -> points (N, 3)."""
        xn = self.normalize(uv_corner)
        z = np.asarray(z, dtype=float).reshape(-1)
        return np.column_stack([xn[:, 0] * z, xn[:, 1] * z, z])

    def cropped_resized(self, x0: int, y0: int, crop_w: int, crop_h: int,
                        out_w: int, out_h: int) -> 'CameraIntrinsics':
        """Intrinsics of the image cropped to (x0, y0, crop_w, crop_h) then resized to out_w x out_h."""
        sx, sy = out_w / crop_w, out_h / crop_h
        o = PIXEL_CENTER_OFFSET
        return dataclasses.replace(
            self, width=int(out_w), height=int(out_h), fx=self.fx * sx, fy=self.fy * sy,
            cx=(self.cx - x0 + o) * sx - o, cy=(self.cy - y0 + o) * sy - o)

    def mirrored(self) -> 'CameraIntrinsics':
        """Intrinsics of the horizontally flipped image."""
        return dataclasses.replace(self, cx=self.width - 1 - self.cx)


def center_crop_box(in_w: int, in_h: int, out_w: int, out_h: int) -> tuple[int, int, int, int]:
    """The largest centred box of in_w x in_h with the aspect ratio of out_w x out_h: (x0, y0, w, h)."""
    if out_w * in_h > out_h * in_w:       # output wider than input: crop height
        w, h = in_w, int(round(in_w * out_h / out_w))
    else:
        w, h = int(round(in_h * out_w / out_h)), in_h
    return (in_w - w) // 2, (in_h - h) // 2, w, h


# ---------------------------------------------------------------------- camera_info YAML

def _yaml_matrix(data: dict, key: str, rows: int, cols: int | None, path: Path) -> np.ndarray:
    if key not in data:
        raise KeyError(f'{path}: camera_info YAML has no key {key!r}')
    m = data[key]
    if not isinstance(m, dict) or 'data' not in m:
        raise ValueError(f'{path}: {key} must be a mapping with rows, cols, data')
    arr = np.asarray(m['data'], dtype=float).reshape(-1)
    r, c = int(m.get('rows', rows)), int(m.get('cols', cols if cols is not None else arr.size))
    if r * c != arr.size or (rows and r != rows) or (cols is not None and c != cols):
        raise ValueError(f'{path}: {key} is {r}x{c} with {arr.size} numbers, expected '
                         f'{rows}x{cols if cols is not None else "n"}')
    return arr


def load_camera_info_yaml(path: str | Path) -> CameraIntrinsics:
    """Read a calibration file in the ROS camera_info YAML format (camera_calibration_parsers).

    Keys: image_width, image_height, camera_matrix {rows: 3, cols: 3, data},
    distortion_model, distortion_coefficients {rows: 1, cols: n, data}
    (rectification_matrix and projection_matrix are accepted and ignored:
    the detector works on unrectified images with K and D).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f'camera_info file {path} does not exist')
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ValueError(f'{path}: not valid YAML: {e}') from None
    if not isinstance(data, dict):
        raise ValueError(f'{path}: camera_info YAML must be a mapping')
    for key in ('image_width', 'image_height'):
        if key not in data:
            raise KeyError(f'{path}: camera_info YAML has no key {key!r}')
    k = _yaml_matrix(data, 'camera_matrix', 3, 3, path)
    model = str(data.get('distortion_model', 'plumb_bob'))
    if model not in DISTORTION_MODELS:
        raise ValueError(f'{path}: distortion_model {model!r} not supported ({", ".join(DISTORTION_MODELS[:3])})')
    d = _yaml_matrix(data, 'distortion_coefficients', 1, None, path) if 'distortion_coefficients' in data else ()
    try:
        return CameraIntrinsics.from_k(int(data['image_width']), int(data['image_height']), k, d, model, 'file')
    except ValueError as e:
        raise ValueError(f'{path}: {e}') from None


def save_camera_info_yaml(intr: CameraIntrinsics, path: str | Path, camera_name: str = 'camera') -> None:
    """Write intrinsics in the ROS camera_info YAML format."""
    f = intr.camera_info_fields()
    doc = {'image_width': intr.width, 'image_height': intr.height, 'camera_name': camera_name,
           'camera_matrix': {'rows': 3, 'cols': 3, 'data': f['k']},
           'distortion_model': intr.distortion_model,
           'distortion_coefficients': {'rows': 1, 'cols': len(f['d']), 'data': f['d']},
           'rectification_matrix': {'rows': 3, 'cols': 3, 'data': f['r']},
           'projection_matrix': {'rows': 3, 'cols': 4, 'data': f['p']}}
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))

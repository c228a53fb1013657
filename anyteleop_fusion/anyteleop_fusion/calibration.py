"""Self-calibration of the cameras' relative rotations from the hand itself (pure, no rclpy).

No extrinsic calibration is given. When the reference camera (the first of
the list, whose optical frame is the operator frame) and camera ``c`` see
the hand at the same instant, both measure the same physical wrist frame:

    R_ref_wrist = R_ref_c  R_c_wrist   =>   R_ref_c = R_ref_wrist  R_c_wrist^T

so every simultaneous pair is one sample of camera ``c``'s rotation in the
operator frame. When both detections carry depth-measured camera-frame
keypoints (RGB-D), the sample is instead the rigid (Kabsch) rotation between
the two sets of 21 keypoints, which does not depend on the detector's wrist
orientation (see :class:`PairCalibrator`). :class:`PairCalibrator` collects ``frames`` such samples (50
by default, as in the AnyTeleop paper) and averages them robustly
(:mod:`anyteleop_fusion.rotation_averaging`: median, outlier cut, mean of the
inliers). A rough translation (median of ``p_ref - R_ref_c p_c`` over the
inliers) is kept too: with RGB-only depth it is off by centimetres, so the
fusion uses it only to re-anchor after the hand was lost in every camera.

:class:`SelfCalibration` runs one :class:`PairCalibrator` per non-reference
camera, and collects the calibration frames' shape descriptors for the
operator's shape reference (:mod:`anyteleop_fusion.confidence`).
:func:`save_calibration` / :func:`load_calibration` store the result as YAML.
"""
from __future__ import annotations

import datetime
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import yaml

from anyteleop_core.transforms import matrix_to_quat, quat_to_matrix, rigid_fit
from anyteleop_fusion.confidence import ShapeReference, ShapeReferenceBuilder
from anyteleop_fusion.observation import (CALIBRATION_DONE, CALIBRATION_IN_PROGRESS, CALIBRATION_LOADED,
                                          CALIBRATION_NOT_NEEDED, NUM_DESCRIPTOR, Observation)
from anyteleop_fusion.rotation_averaging import robust_rotation_average

FILE_VERSION = 1


@dataclass
class CameraExtrinsic:
    """Camera ``c``'s optical frame in the operator frame: ``x_op = R @ x_c + t``."""
    R: np.ndarray
    t: np.ndarray
    residual_deg: float = 0.0       # RMS spread of the inlier per-frame rotations
    frames: int = 0
    inliers: int = 0
    translation_spread_m: float = 0.0
    method: str = ''                # 'keypoints' or 'wrist_orientation' (how it was estimated)

    @staticmethod
    def identity() -> 'CameraExtrinsic':
        return CameraExtrinsic(R=np.eye(3), t=np.zeros(3))


class _Samples:
    """Per-frame samples of one kind: rotations R_ref_c and the positions for the translation."""

    def __init__(self, max_frames: int) -> None:
        self.max_frames = max_frames
        self.R: list[np.ndarray] = []
        self.t_ref: list[np.ndarray] = []     # a point in the reference frame ...
        self.t_cam: list[np.ndarray] = []     # ... and the same point in the camera frame

    def add(self, R: np.ndarray, p_ref: np.ndarray, p_cam: np.ndarray) -> None:
        self.R.append(R)
        self.t_ref.append(np.asarray(p_ref, dtype=float))
        self.t_cam.append(np.asarray(p_cam, dtype=float))
        if len(self.R) > self.max_frames:     # a sliding window while the data is poor
            del self.R[0], self.t_ref[0], self.t_cam[0]

    def __len__(self) -> int:
        return len(self.R)


class PairCalibrator:
    """One camera against the reference: collects simultaneous detections, then estimates.

    Two kinds of per-frame sample of ``R_ref_c``:

    * ``keypoints`` (both detections carry depth-measured camera-frame
      keypoints, RGB-D): the Kabsch rotation between the two 21-point sets. It
      does not depend on the detector's wrist orientation, whose errors depend
      on the view (measured on rendered hands with the real detector: wrist
      orientations of two cameras disagree by 20-40 deg, camera keypoints
      agree to 1.6 deg after 50 frames);
    * ``wrist_orientation`` (otherwise): ``R_ref_wrist R_c_wrist^T``.

    The estimate uses the keypoint samples once there are ``frames`` of them;
    the wrist samples only when ``frames`` of them exist and keypoint samples
    are rare (under half as many: an RGB-only pair).
    """

    def __init__(self, frames: int = 50, min_inlier_fraction: float = 0.5, floor_deg: float = 3.0,
                 k: float = 2.5, max_frames: int = 300, retry_every: int = 10) -> None:
        if frames < 3:
            raise ValueError(f'calibration needs at least 3 frames, got {frames}')
        self.frames = frames
        self.min_inlier_fraction = min_inlier_fraction
        self.floor_deg = floor_deg
        self.k = k
        self.max_frames = max(max_frames, frames)
        self.retry_every = retry_every
        self.samples = {'keypoints': _Samples(self.max_frames), 'wrist_orientation': _Samples(self.max_frames)}
        self.result: CameraExtrinsic | None = None
        self.last_attempt: CameraExtrinsic | None = None

    @property
    def count(self) -> int:
        """Frames of the kind that will be used (the larger count)."""
        return max(len(s) for s in self.samples.values())

    @property
    def progress(self) -> float:
        if self.result is not None:
            return 1.0
        return min(0.99, self.count / self.frames)     # 1.0 only once an estimate was accepted

    def add(self, ref: Observation, cam: Observation) -> bool:
        """One simultaneous pair of detections (both with a wrist pose); True when it completed the calibration."""
        if ref.keypoints_camera is not None and cam.keypoints_camera is not None:
            T = rigid_fit(cam.keypoints_camera, ref.keypoints_camera)
            return self._add('keypoints', T[:3, :3], ref.keypoints_camera.mean(axis=0),
                             cam.keypoints_camera.mean(axis=0))
        return self.add_wrist(ref.R, ref.p, cam.R, cam.p)

    def add_wrist(self, R_ref: np.ndarray, p_ref: np.ndarray, R_cam: np.ndarray, p_cam: np.ndarray) -> bool:
        """One simultaneous pair of wrist poses (reference camera, this camera)."""
        return self._add('wrist_orientation', R_ref @ R_cam.T, p_ref, p_cam)

    def _add(self, kind: str, R: np.ndarray, p_ref: np.ndarray, p_cam: np.ndarray) -> bool:
        if self.result is not None:
            return False
        self.samples[kind].add(R, p_ref, p_cam)
        kind = self._usable_kind()
        if kind is None:
            return False
        n = len(self.samples[kind])
        if n > self.frames and (n - self.frames) % self.retry_every:
            return False
        est = self.estimate(kind)
        self.last_attempt = est
        if est.inliers >= self.min_inlier_fraction * n:
            self.result = est
            return True
        return False

    def _usable_kind(self) -> str | None:
        kp, wr = len(self.samples['keypoints']), len(self.samples['wrist_orientation'])
        if kp >= self.frames:
            return 'keypoints'
        if wr >= self.frames and kp < 0.5 * wr:
            return 'wrist_orientation'
        return None

    def estimate(self, kind: str = 'wrist_orientation') -> CameraExtrinsic:
        s = self.samples[kind]
        avg = robust_rotation_average(np.array(s.R), floor_deg=self.floor_deg, k=self.k)
        ref_p = np.array(s.t_ref)[avg.inliers]
        cam_p = np.array(s.t_cam)[avg.inliers]
        ts = ref_p - cam_p @ avg.R.T
        t = np.median(ts, axis=0)
        return CameraExtrinsic(R=avg.R, t=t, residual_deg=avg.residual_deg, frames=len(s), inliers=avg.n_inliers,
                               translation_spread_m=float(np.median(np.linalg.norm(ts - t, axis=1))), method=kind)


@dataclass
class CalibrationResult:
    """What a finished (or loaded) calibration knows; what the YAML file holds."""
    reference: str
    extrinsics: dict[str, CameraExtrinsic]                # non-reference cameras
    shape: ShapeReference | None = None
    handedness: str = ''
    meta: dict = field(default_factory=dict)


class SelfCalibration:
    """Calibration state of one operator's cameras (reference first)."""

    def __init__(self, cameras: Iterable[str], frames: int = 50, min_inlier_fraction: float = 0.5,
                 floor_deg: float = 3.0, k: float = 2.5, shape_min_scale: float = 0.03,
                 shape_k: float = 3.0) -> None:
        self.cameras = tuple(cameras)
        if not self.cameras:
            raise ValueError('at least one camera is needed')
        if len(set(self.cameras)) != len(self.cameras):
            raise ValueError(f'camera ids must be unique, got {list(self.cameras)}')
        self.reference = self.cameras[0]
        self._opts = dict(frames=frames, min_inlier_fraction=min_inlier_fraction, floor_deg=floor_deg, k=k)
        self._shape_opts = dict(min_scale=shape_min_scale, k=shape_k)
        self.reset()

    # ---- lifecycle
    def reset(self) -> None:
        """Forget everything and calibrate again from the next frames."""
        self.pairs = {c: PairCalibrator(**self._opts) for c in self.cameras[1:]}
        self.extrinsics: dict[str, CameraExtrinsic] = {self.reference: CameraExtrinsic.identity()}
        self._shape_builder = ShapeReferenceBuilder(**self._shape_opts)
        self.shape: ShapeReference | None = None
        self.loaded = False
        self.handedness = ''

    def load(self, result: CalibrationResult) -> None:
        missing = [c for c in self.cameras[1:] if c not in result.extrinsics]
        if result.reference != self.reference or missing:
            raise ValueError(f'calibration is for reference {result.reference!r} and cameras '
                             f'{sorted(result.extrinsics)}, not {list(self.cameras)}')
        self.reset()
        for c in self.cameras[1:]:
            self.extrinsics[c] = result.extrinsics[c]
        self.shape = result.shape
        self.handedness = result.handedness
        self.loaded = True

    # ---- state
    @property
    def needed(self) -> bool:
        return len(self.cameras) > 1

    @property
    def done(self) -> bool:
        return all(c in self.extrinsics for c in self.cameras)

    @property
    def state(self) -> int:
        if not self.needed:
            return CALIBRATION_NOT_NEEDED
        if self.loaded:
            return CALIBRATION_LOADED
        return CALIBRATION_DONE if self.done else CALIBRATION_IN_PROGRESS

    @property
    def progress(self) -> float:
        if not self.needed or self.done:
            return 1.0
        return min(1.0 if c in self.extrinsics else self.pairs[c].progress for c in self.cameras[1:])

    @property
    def residual_deg(self) -> float:
        """Worst camera's spread (the finished ones, else the last attempts)."""
        vals = [e.residual_deg for c, e in self.extrinsics.items() if c != self.reference]
        vals += [p.last_attempt.residual_deg for c, p in self.pairs.items()
                 if c not in self.extrinsics and p.last_attempt is not None]
        return max(vals) if vals else 0.0

    def is_calibrated(self, camera: str) -> bool:
        return camera in self.extrinsics

    def result(self) -> CalibrationResult:
        return CalibrationResult(reference=self.reference,
                                 extrinsics={c: e for c, e in self.extrinsics.items() if c != self.reference},
                                 shape=self.shape, handedness=self.handedness)

    # ---- input
    def add_group(self, group: Mapping[str, Observation]) -> list[str]:
        """Feed one fusion frame; returns the cameras that became calibrated with it."""
        if self.done:
            return []
        ref = group.get(self.reference)
        if ref is None or not ref.has_pose:
            return []
        finished = []
        for c, pc in self.pairs.items():
            if c in self.extrinsics:
                continue
            obs = group.get(c)
            if obs is None or not obs.has_pose or obs.handedness != ref.handedness:
                continue
            self._shape_builder.add(ref.descriptor)
            self._shape_builder.add(obs.descriptor)
            if pc.add(ref, obs):
                self.extrinsics[c] = pc.result
                finished.append(c)
        if finished and self.done:
            self.shape = self._shape_builder.build()
            self.handedness = ref.handedness
        return finished


# ----------------------------------------------------------------------------- YAML

def save_calibration(path: str | Path, result: CalibrationResult, operator: str = '') -> None:
    """Write the calibration as YAML (creates the parent directory)."""
    path = Path(path)
    doc = {
        'version': FILE_VERSION,
        'operator': operator,
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'reference_camera': result.reference,
        'handedness': result.handedness,
        'cameras': {
            c: {'rotation_xyzw': [float(v) for v in matrix_to_quat(e.R)],
                'translation_m': [float(v) for v in e.t],
                'residual_deg': float(e.residual_deg), 'frames': int(e.frames), 'inliers': int(e.inliers),
                'translation_spread_m': float(e.translation_spread_m), 'method': e.method}
            for c, e in result.extrinsics.items()},
    }
    if result.shape is not None:
        doc['shape_reference'] = {'descriptor': [float(v) for v in result.shape.descriptor],
                                  'scale': float(result.shape.scale)}
    path.parent.mkdir(parents=True, exist_ok=True)
    header = ('# AnyTeleop fusion self-calibration (anyteleop_fusion). rotation_xyzw / translation_m:\n'
              '# each camera optical frame in the operator frame (the reference camera optical frame).\n')
    path.write_text(header + yaml.safe_dump(doc, sort_keys=False))


def _vector(path: Path, key: str, value, n: int) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{path}: key {key!r} must be a list of {n} numbers, got {value!r}') from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f'{path}: key {key!r} must be a list of {n} finite numbers, got {value!r}')
    return a


def load_calibration(path: str | Path) -> CalibrationResult:
    """Read a file written by :func:`save_calibration`; ValueError naming file and key on bad content."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ValueError(f'{path}: not valid YAML ({e})') from None
    if not isinstance(doc, dict):
        raise ValueError(f'{path}: expected a mapping at the top level')
    if doc.get('version') != FILE_VERSION:
        raise ValueError(f'{path}: key \'version\' must be {FILE_VERSION}, got {doc.get("version")!r}')
    ref = doc.get('reference_camera')
    if not isinstance(ref, str) or not ref:
        raise ValueError(f'{path}: key \'reference_camera\' must be a camera id')
    cams = doc.get('cameras')
    if not isinstance(cams, dict):
        raise ValueError(f'{path}: key \'cameras\' must map camera ids to their rotation')
    extrinsics = {}
    for c, entry in cams.items():
        if not isinstance(entry, dict):
            raise ValueError(f'{path}: key \'cameras.{c}\' must be a mapping')
        q = _vector(path, f'cameras.{c}.rotation_xyzw', entry.get('rotation_xyzw'), 4)
        if abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise ValueError(f'{path}: key \'cameras.{c}.rotation_xyzw\' is not a unit quaternion')
        t = _vector(path, f'cameras.{c}.translation_m', entry.get('translation_m', [0.0, 0.0, 0.0]), 3)
        extrinsics[str(c)] = CameraExtrinsic(
            R=quat_to_matrix(q), t=t, residual_deg=float(entry.get('residual_deg', 0.0)),
            frames=int(entry.get('frames', 0)), inliers=int(entry.get('inliers', 0)),
            translation_spread_m=float(entry.get('translation_spread_m', 0.0)), method=str(entry.get('method', '')))
    shape = None
    if doc.get('shape_reference') is not None:
        sr = doc['shape_reference']
        if not isinstance(sr, dict):
            raise ValueError(f'{path}: key \'shape_reference\' must be a mapping')
        desc = _vector(path, 'shape_reference.descriptor', sr.get('descriptor'), NUM_DESCRIPTOR)
        scale = sr.get('scale')
        if not isinstance(scale, (int, float)) or not scale > 0:
            raise ValueError(f'{path}: key \'shape_reference.scale\' must be a positive number')
        shape = ShapeReference(descriptor=desc, scale=float(scale))
    return CalibrationResult(reference=ref, extrinsics=extrinsics, shape=shape,
                             handedness=str(doc.get('handedness', '')),
                             meta={'operator': doc.get('operator', ''), 'created': doc.get('created', '')})

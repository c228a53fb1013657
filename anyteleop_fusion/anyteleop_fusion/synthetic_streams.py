"""Ground-truth hand detection streams of several virtual cameras (pure numpy; tests and benchmark).

A known wrist trajectory in the operator frame carries a real hand's
keypoints (``../shared/data/human_joint_right.npz``, wrist frame); cameras at
known extrinsics see it, each with its own free-running clock, and report
what a detector would, with realistic errors:

* keypoint noise (a few mm, isotropic) -> noisy wrist-frame keypoints and
  shape descriptor;
* wrist-rotation noise (a few degrees, random axis);
* position noise, lateral (mm) and along the optical axis, white plus a
  slowly varying part (an AR(1) process with a time constant of about a
  second: detector errors are correlated in time); an RGB-only camera's
  distance also carries a scale bias (its hand-size prior is off by a few
  percent: centimetres at half a metre);
* optional outlier frames (a flipped / wrong wrist orientation, a wrong
  position), degraded segments (occlusion: large noise, distorted finger
  lengths, dropouts) and lost segments.

This is the fusion's own test generator; the synthetic operator of
``anyteleop_detection`` renders images instead and runs the real detector.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator, Sequence

import numpy as np

from anyteleop_core.hand import PARENTS, shape_descriptor, to_wrist_frame
from anyteleop_core.transforms import matrix_to_quat, so3_exp
from anyteleop_fusion.observation import (POSE_SOURCE_RGB, POSE_SOURCE_RGBD, STATE_LOST, STATE_REACQUIRED,
                                          STATE_TRACKING, Observation)

__all__ = ['CameraModel', 'Degradation', 'Outliers', 'SyntheticRig', 'SyntheticFrame', 'WristTrajectory',
           'look_at', 'standard_cameras', 'aligned_position_errors', 'single_camera_track',
           'POSE_SOURCE_RGB', 'POSE_SOURCE_RGBD']


def look_at(position, target, up=(0.0, -1.0, 0.0)) -> np.ndarray:
    """Rotation of an optical frame (x right, y down, z forward) at ``position`` looking at ``target``.

    ``up`` is the scene's up direction in the frame the positions are given in
    (-y of the reference camera's optical frame by default).
    """
    z = np.asarray(target, float) - np.asarray(position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass
class CameraModel:
    """One virtual camera: extrinsics (``x_op = R x_cam + t``) and its error model."""
    name: str
    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    t: np.ndarray = field(default_factory=lambda: np.zeros(3))
    pose_source: int = POSE_SOURCE_RGB
    rotation_sigma_deg: float = 3.0         # per axis
    rotation_bias_deg: tuple = (0.0, 0.0, 0.0)   # constant wrist-orientation error of this view (wrist frame,
                                            # rotation vector): detectors' 3D hand shape errors depend on the view
    lateral_sigma_m: float = 0.0015         # white, per frame
    depth_sigma_m: float = 0.002            # white, per frame
    slow_lateral_sigma_m: float = 0.002     # slowly varying (AR(1), ``slow_tau_s``)
    slow_depth_sigma_m: float = 0.008
    slow_tau_s: float = 1.0
    depth_scale: float = 1.0                # RGB-only distance bias (1.05: 5 % too far)
    keypoint_sigma_m: float = 0.002
    stamp_offset_s: float = 0.0             # capture clock offset of this camera
    stamp_jitter_s: float = 0.001
    detection_score: float = 0.95
    camera_keypoint_sigma_m: float = 0.003   # RGB-D: depth-measured camera-frame keypoints
    surface_offset_m: float = 0.006          # ... lie on the skin facing the camera, not at the joint centres


@dataclass
class Degradation:
    """Frames [start, stop) of one camera are bad (self-occlusion, edge-on hand)."""
    camera: str
    start: int
    stop: int
    rotation_sigma_deg: float = 20.0
    position_sigma_m: float = 0.03
    keypoint_sigma_m: float = 0.010
    finger_scale_sigma: float = 0.25        # random finger length factors around 1
    dropout: float = 0.3                    # probability of a lost frame
    detection_score: float = 0.9            # detectors stay confident when wrong

    def covers(self, camera: str, i: int) -> bool:
        return camera == self.camera and self.start <= i < self.stop


@dataclass
class Outliers:
    """Every ``every``-th frame (from ``phase``) of one camera is a gross error."""
    camera: str
    every: int = 4
    phase: int = 1
    rotation_deg: tuple[float, float] = (40.0, 180.0)
    position_m: float = 0.10

    def covers(self, camera: str, i: int) -> bool:
        return camera == self.camera and i % self.every == self.phase % self.every


@dataclass
class WristTrajectory:
    """A smooth wrist motion in the operator frame: sums of sines (position and rotation vector)."""
    center: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.5]))
    # palm towards the reference camera, fingers up: wrist x = -z_op, z = -y_op
    R0: np.ndarray = field(default_factory=lambda: np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0],
                                                            [-1.0, 0.0, 0.0]]))
    amplitude_m: tuple = (0.12, 0.08, 0.06)
    freq_hz: tuple = (0.21, 0.17, 0.13)
    rot_amplitude_rad: tuple = (0.5, 0.4, 0.6)
    rot_freq_hz: tuple = (0.11, 0.07, 0.09)

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        ph = np.arange(3.0)
        p = self.center + np.array(self.amplitude_m) * np.sin(2 * np.pi * np.array(self.freq_hz) * t + ph)
        w = np.array(self.rot_amplitude_rad) * np.sin(2 * np.pi * np.array(self.rot_freq_hz) * t + ph)
        return self.R0 @ so3_exp(w), p


def standard_cameras(n: int = 2, rgbd: bool = False) -> list[CameraModel]:
    """The reference camera plus 1-2 others at known, clearly different viewpoints.

    RGB-only cameras carry different distance biases (-4 %, +6 %, +3 %) and a
    slowly varying depth error of 8 mm; RGB-D cameras 2 mm.
    """
    target = np.array([0.0, 0.0, 0.5])
    src = POSE_SOURCE_RGBD if rgbd else POSE_SOURCE_RGB
    slow_depth, scales = (0.002, (1.0, 1.0, 1.0)) if rgbd else (0.008, (0.96, 1.06, 1.03))
    poses = [(np.zeros(3), np.eye(3))]
    p1 = target + np.array([0.45 * np.sin(np.radians(55)), -0.12, -0.45 * np.cos(np.radians(55))])
    poses.append((p1, look_at(p1, target)))
    p2 = target + np.array([-0.30, -0.38, -0.12])
    poses.append((p2, look_at(p2, target, up=(0.0, 0.0, 1.0))))
    if not 1 <= n <= 3:
        raise ValueError('standard_cameras supports 1 to 3 cameras')
    return [CameraModel(name=f'cam{i}', R=R, t=t, pose_source=src, slow_depth_sigma_m=slow_depth,
                        depth_scale=scales[i], stamp_offset_s=0.004 * i)
            for i, (t, R) in enumerate(poses[:n])]


@dataclass
class SyntheticFrame:
    index: int
    t: float                                  # nominal frame time (s)
    observations: dict[str, Observation]      # what each camera reports
    truth: dict[str, tuple[np.ndarray, np.ndarray]]   # per camera: true (R, p) in the OPERATOR frame
                                              # at that camera's capture time


def _distort_fingers(kp: np.ndarray, scales: np.ndarray) -> np.ndarray:
    out = kp.copy()
    for i in range(1, 21):
        par = PARENTS[i]
        out[i] = out[par] + scales[(i - 1) // 4] * (kp[i] - kp[par])
    return out


class SyntheticRig:
    """Cameras watching one hand; ``frame(i)`` is deterministic for a seed."""

    def __init__(self, cameras: Sequence[CameraModel], keypoints: np.ndarray, fps: float = 30.0,
                 trajectory: WristTrajectory | None = None, degradations: Sequence[Degradation] = (),
                 outliers: Sequence[Outliers] = (), lost: Sequence[tuple[str, int, int]] = (),
                 seed: int = 0, t0: float = 1000.0, handedness: str = 'right', max_frames: int = 20000) -> None:
        self.cameras = list(cameras)
        self.keypoints = np.asarray(keypoints, dtype=float)
        self.fps = fps
        self.trajectory = trajectory or WristTrajectory()
        self.degradations = list(degradations)
        self.outliers = list(outliers)
        self.lost = list(lost)          # (camera, start, stop): the camera reports LOST
        self.seed = seed
        self.t0 = t0
        self.handedness = handedness
        self.max_frames = max_frames
        self._slow = {c.name: self._ar_noise(c, k) for k, c in enumerate(self.cameras)}

    def _ar_noise(self, cam: CameraModel, k: int) -> np.ndarray:
        """(max_frames, 3) stationary AR(1) position error of one camera, its optical frame."""
        rng = np.random.default_rng((self.seed, k, 11))
        rho = float(np.exp(-1.0 / (self.fps * cam.slow_tau_s)))
        sigma = np.array([cam.slow_lateral_sigma_m, cam.slow_lateral_sigma_m, cam.slow_depth_sigma_m])
        w = rng.normal(0.0, 1.0, (self.max_frames, 3)) * sigma * np.sqrt(1.0 - rho * rho)
        x = np.empty_like(w)
        x[0] = rng.normal(0.0, 1.0, 3) * sigma
        for i in range(1, len(w)):
            x[i] = rho * x[i - 1] + w[i]
        return x

    def truth_at(self, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """The true wrist (R, p) in the operator frame at a capture stamp."""
        return self.trajectory.pose(stamp_ns * 1e-9 - self.t0)

    def camera(self, name: str) -> CameraModel:
        return next(c for c in self.cameras if c.name == name)

    def is_lost(self, camera: str, i: int) -> bool:
        """Whether ``camera`` reports LOST in frame ``i`` (a lost segment or a degraded-segment dropout)."""
        if any(c == camera and a <= i < b for c, a, b in self.lost):
            return True
        deg = next((d for d in self.degradations if d.covers(camera, i)), None)
        if deg is None or deg.dropout <= 0:
            return False
        k = [c.name for c in self.cameras].index(camera)
        return bool(np.random.default_rng((self.seed, i, k, 7)).random() < deg.dropout)

    def frames(self, n: int, start: int = 0) -> Iterator[SyntheticFrame]:
        for i in range(start, start + n):
            yield self.frame(i)

    def frame(self, i: int) -> SyntheticFrame:
        rng = np.random.default_rng((self.seed, i))
        kp_true = self.keypoints[i % len(self.keypoints)]
        obs, truth = {}, {}
        for cam in self.cameras:
            t = i / self.fps + cam.stamp_offset_s + rng.normal(0.0, cam.stamp_jitter_s)
            R_w, p_w = self.trajectory.pose(t)
            truth[cam.name] = (R_w, p_w)
            obs[cam.name] = self._observe(cam, i, t, R_w, p_w, kp_true, rng)
        return SyntheticFrame(index=i, t=i / self.fps, observations=obs, truth=truth)

    def _observe(self, cam: CameraModel, i: int, t: float, R_w, p_w, kp_true, rng) -> Observation:
        stamp_ns = int(round((self.t0 + t) * 1e9))
        deg = next((d for d in self.degradations if d.covers(cam.name, i)), None)
        out = next((o for o in self.outliers if o.covers(cam.name, i)), None)
        if self.is_lost(cam.name, i):
            return Observation(camera=cam.name, camera_id=cam.name, stamp_ns=stamp_ns, state=STATE_LOST)
        # true pose in the camera frame
        R_c = cam.R.T @ R_w
        p_c = cam.R.T @ (p_w - cam.t)
        rot_sigma = np.radians(deg.rotation_sigma_deg if deg else cam.rotation_sigma_deg)
        R_m = R_c @ so3_exp(np.radians(cam.rotation_bias_deg)) @ so3_exp(rng.normal(0.0, rot_sigma, 3))
        white = rng.normal(0.0, [cam.lateral_sigma_m, cam.lateral_sigma_m, cam.depth_sigma_m])
        p_m = cam.depth_scale * p_c + self._slow[cam.name][i % self.max_frames] + white
        kp = kp_true
        if deg is not None:
            kp = _distort_fingers(kp, 1.0 + rng.normal(0.0, deg.finger_scale_sigma, 5))
            p_m = p_m + rng.normal(0.0, deg.position_sigma_m, 3)
        kp = kp + rng.normal(0.0, deg.keypoint_sigma_m if deg else cam.keypoint_sigma_m, kp.shape)
        if out is not None:
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            R_m = R_m @ so3_exp(axis * np.radians(rng.uniform(*out.rotation_deg)))
            p_m = p_m + rng.normal(0.0, out.position_m / np.sqrt(3), 3)
        kc = None
        if cam.pose_source == POSE_SOURCE_RGBD:
            kc = kp_true @ R_c.T + p_c
            kc = kc - cam.surface_offset_m * kc / np.linalg.norm(kc, axis=1, keepdims=True)
            kc = kc + rng.normal(0.0, deg.keypoint_sigma_m if deg else cam.camera_keypoint_sigma_m, kc.shape)
            if out is not None:          # a 2D failure: fingers confused (thumb <-> little, index <-> ring)
                kc = kc[[0, *range(17, 21), *range(13, 17), *range(9, 13), *range(5, 9), *range(1, 5)]]
        kp_w, _ = to_wrist_frame(kp, self.handedness)
        state = STATE_REACQUIRED if i == 0 or self.is_lost(cam.name, i - 1) else STATE_TRACKING
        return Observation(camera=cam.name, camera_id=cam.name, stamp_ns=stamp_ns, state=state,
                           handedness=self.handedness, keypoints_wrist=kp_w, R=R_m, p=p_m,
                           pose_source=cam.pose_source, descriptor=shape_descriptor(kp_w),
                           keypoints_camera=kc, detection_score=deg.detection_score if deg else cam.detection_score,
                           confidence=deg.detection_score if deg else cam.detection_score)


# ----------------------------------------------------------------------------- evaluation helpers

def aligned_position_errors(P: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Per-frame |p - g| after removing the mean offset (the fused origin is arbitrary), metres."""
    d = np.asarray(P, dtype=float) - np.asarray(G, dtype=float)
    return np.linalg.norm(d - d.mean(axis=0), axis=1)


def single_camera_track(frames: Sequence[SyntheticFrame], cam: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """What one camera alone gives, rotated into the operator frame with its TRUE rotation, holding
    the last position while it is lost; with the truth at its capture times. Returns (P, G), (n, 3)."""
    P, G = [], []
    last = None
    for fr in frames:
        o = fr.observations[cam.name]
        g = fr.truth[cam.name][1]
        if o.has_pose:
            last = cam.R @ o.p
        P.append(last if last is not None else g)
        G.append(g)
    return np.array(P), np.array(G)


def to_detection_msg(obs: Observation, stamp_ns: int, frame_id: str = ''):
    """An :class:`Observation` as the ``anyteleop_msgs/HandDetection`` a detector would publish."""
    from anyteleop_msgs.msg import HandDetection     # message package only, no rclpy
    m = HandDetection()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    m.header.frame_id = frame_id or f'{obs.camera}_optical_frame'
    m.camera_id = obs.camera_id
    m.state = obs.state
    if obs.has_hand:
        m.handedness = obs.handedness
        m.handedness_score = 0.95
        m.keypoints_wrist = np.asarray(obs.keypoints_wrist, dtype=float).reshape(63)
        if obs.R is not None:
            q = matrix_to_quat(obs.R)
            o = m.wrist_pose.orientation
            o.x, o.y, o.z, o.w = (float(v) for v in q)
        m.wrist_pose.position.x, m.wrist_pose.position.y, m.wrist_pose.position.z = (float(v) for v in obs.p)
        m.wrist_pose_source = obs.pose_source
        if obs.keypoints_camera is not None:
            m.has_keypoints_camera = True
            m.keypoints_camera = np.asarray(obs.keypoints_camera, dtype=float).reshape(63)
        m.shape_descriptor = [float(v) for v in obs.descriptor]
        m.detection_score = float(obs.detection_score)
        m.confidence = float(obs.confidence)
    return m

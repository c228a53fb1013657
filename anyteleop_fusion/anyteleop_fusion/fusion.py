"""The per-operator fusion: calibration, confidence, selection, relative motion (pure, no rclpy).

:class:`Fuser` turns one *fusion frame* (the detections of the cameras that
were paired by capture time, :mod:`anyteleop_fusion.pairing`) into one
:class:`FusedHand` in the operator frame (the reference camera's optical
frame):

1. **calibration** (:mod:`.calibration`): while cameras are uncalibrated, the
   frame's simultaneous wrist poses feed their rotation estimates; a camera
   takes part in the fusion once its own rotation is known (the reference
   camera from the start);
2. **confidence** (:mod:`.confidence`): detection score times the agreement of
   the frame's hand shape with the operator's reference shape;
3. **selection** (:mod:`.selection`): the most confident usable camera, with
   hysteresis;
4. **motion** (:mod:`.motion`): the selected camera's change of wrist pose
   since the previous fusion frame, rotated into the operator frame, is added
   to the fused pose. Each fusion frame adds exactly one increment, from one
   camera: the selected one when it saw the hand in the previous frame too,
   else another camera that did (so a switch neither jumps nor counts motion
   twice), else none (the pose holds); then the slow pulls of :mod:`.motion`
   towards the confidence-weighted mean absolute pose of the cameras whose
   absolute pose is trusted and that see the hand this frame (whichever camera
   is selected). The finger keypoints (wrist frame, camera independent) are
   the selected camera's.

States: no usable camera -> ``LOST`` (pose and keypoints hold); the first
usable frame after that -> ``REACQUIRED``, the fused pose re-anchored to the
trusted cameras' mean absolute pose, else to the selected camera's (consumers
re-anchor too, so the robot does not jump). A camera whose own detector says ``REACQUIRED`` gives no increment
for that frame.

With one camera the fusion is a pass-through: the output is the input
(state, keypoints, pose in the camera's optical frame = operator frame,
detection confidence).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Mapping

import numpy as np

from anyteleop_core.transforms import project_to_so3, rotation_angle_deg
from anyteleop_fusion.calibration import CalibrationResult, SelfCalibration
from anyteleop_fusion.confidence import detection_confidence
from anyteleop_fusion.motion import MotionAccumulator
from anyteleop_fusion.observation import (POSE_SOURCE_NONE, STATE_LOST, STATE_REACQUIRED, STATE_TRACKING,
                                          Observation)
from anyteleop_fusion.selection import CameraSelector


@dataclass
class FusionConfig:
    """Tuning of the fusion (the node's parameters of the same names)."""
    calibration_frames: int = 50
    calibration_min_inlier_fraction: float = 0.5
    calibration_outlier_floor_deg: float = 3.0
    calibration_outlier_k: float = 2.5
    shape_min_scale: float = 0.03
    shape_scale_k: float = 3.0
    switch_margin: float = 0.2
    switch_hold_frames: int = 5
    switch_immediate_margin: float = 0.4
    min_confidence: float = 0.0
    orientation_gain: float = 0.15
    position_gain: float = 0.15
    pull_gate_deg: float = 15.0
    pull_gate_m: float = 0.01


@dataclass
class FusedHand:
    """One fused output, in the operator frame."""
    stamp_ns: int
    state: int
    camera: str                     # the selected camera ('' when lost)
    handedness: str
    keypoints_wrist: np.ndarray     # (21, 3)
    R: np.ndarray                   # wrist orientation in the operator frame
    p: np.ndarray                   # wrist position in the operator frame, metres
    pose_source: int
    confidence: float
    calibration_state: int
    calibration_progress: float
    calibration_residual_deg: float
    motion_camera: str = ''         # whose increment moved the pose this frame ('' none)
    confidences: dict[str, float] = field(default_factory=dict)


class Fuser:
    def __init__(self, cameras: Iterable[str], config: FusionConfig | None = None,
                 calibration: CalibrationResult | None = None) -> None:
        self.config = cfg = config or FusionConfig()
        self.calibration = SelfCalibration(
            cameras, frames=cfg.calibration_frames, min_inlier_fraction=cfg.calibration_min_inlier_fraction,
            floor_deg=cfg.calibration_outlier_floor_deg, k=cfg.calibration_outlier_k,
            shape_min_scale=cfg.shape_min_scale, shape_k=cfg.shape_scale_k)
        self.cameras = self.calibration.cameras
        self.reference = self.calibration.reference
        if calibration is not None:
            self.calibration.load(calibration)
        self.selector = CameraSelector(margin=cfg.switch_margin, hold_frames=cfg.switch_hold_frames,
                                       immediate_margin=cfg.switch_immediate_margin,
                                       min_confidence=cfg.min_confidence, priority=self.cameras)
        self.motion = MotionAccumulator(orientation_gain=cfg.orientation_gain, position_gain=cfg.position_gain)
        self.passthrough = len(self.cameras) == 1
        self._prev: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._lost = True
        self._keypoints = np.zeros((21, 3))
        self._handedness = ''
        self._pose_source = POSE_SOURCE_NONE
        self.newly_calibrated: list[str] = []
        self.frames = 0
        self.selected_count: dict[str, int] = {c: 0 for c in self.cameras}

    def recalibrate(self) -> None:
        """Drop the calibration; non-reference cameras wait for a new one."""
        self.calibration.reset()

    # ------------------------------------------------------------------ one frame
    def step(self, group: Mapping[str, Observation], stamp_ns: int | None = None) -> FusedHand:
        """Fuse one frame: ``group`` maps camera -> its observation (absent cameras: missing)."""
        self.frames += 1
        if self.passthrough:
            return self._passthrough(group, stamp_ns)
        cal = self.calibration
        self.newly_calibrated = cal.add_group(group) if not cal.done else []
        conf = {c: detection_confidence(o.descriptor, o.detection_score, cal.shape)
                for c, o in group.items() if o.has_pose and cal.is_calibrated(c)}
        sel = self.selector.select(conf)
        motion_camera = ''
        if sel is None:
            self._lost = True
            state = STATE_LOST
            stamp = stamp_ns if stamp_ns is not None else min((o.stamp_ns for o in group.values()), default=0)
            confidence = 0.0
        else:
            obs = group[sel]
            E = cal.extrinsics[sel]
            if self._lost:
                trusted = self._trusted_pose(group, conf, sel, anchoring=True)
                self.motion.anchor(*(trusted or (E.R @ obs.R, E.R @ obs.p + E.t)))
                self._lost = False
                state = STATE_REACQUIRED
            else:
                motion_camera = self._motion_source(group, sel, conf)
                step = None
                if motion_camera:
                    R1, p1 = self._prev[motion_camera]
                    o2 = group[motion_camera]
                    self.motion.apply_delta(cal.extrinsics[motion_camera].R, R1, p1, o2.R, o2.p)
                    step = cal.extrinsics[motion_camera].R @ (o2.p - p1)
                trusted = self._trusted_pose(group, conf, sel, step=step)
                if trusted is not None:
                    self.motion.pull_orientation(trusted[0])
                    self.motion.pull_position(trusted[1])
                state = STATE_TRACKING
            self._keypoints = obs.keypoints_wrist
            self._handedness = obs.handedness
            self._pose_source = obs.pose_source
            stamp = obs.stamp_ns
            confidence = conf[sel]
            self.selected_count[sel] += 1
        self._prev = {c: (o.R, o.p) for c, o in group.items() if o.has_pose}
        return FusedHand(stamp_ns=stamp, state=state, camera=sel or '', handedness=self._handedness,
                         keypoints_wrist=self._keypoints, R=self.motion.R.copy(), p=self.motion.p.copy(),
                         pose_source=self._pose_source, confidence=confidence,
                         calibration_state=cal.state, calibration_progress=cal.progress,
                         calibration_residual_deg=cal.residual_deg, motion_camera=motion_camera,
                         confidences=conf)

    def _trusted_pose(self, group: Mapping[str, Observation], conf: Mapping[str, float], sel: str,
                      step: np.ndarray | None = None, anchoring: bool = False) -> tuple[np.ndarray, np.ndarray] | None:
        """The confidence-weighted mean absolute pose (operator frame) of this frame's cameras whose absolute
        pose is trusted (the reference camera and the cameras calibrated from depth-measured keypoints): the
        selected camera when trusted, and every other one whose absolute orientation is within ``pull_gate_deg``
        of the selected camera's and (unless ``anchoring``) that tracked the hand since the previous frame with
        a position step within ``pull_gate_m`` of this frame's increment ``step`` (a camera with a bad or jumpy
        detection does not pull); None: no such camera."""
        ext = self.calibration.extrinsics
        cfg = self.config
        candidates = [c for c in conf if c == self.reference or ext[c].method == 'keypoints']
        if not candidates:
            return None
        absolute = {c: (ext[c].R @ group[c].R, ext[c].R @ group[c].p + ext[c].t) for c in candidates}
        R_sel = ext[sel].R @ group[sel].R

        def consistent(c: str) -> bool:
            if rotation_angle_deg(absolute[c][0], R_sel) > cfg.pull_gate_deg:
                return False
            if anchoring:
                return True
            if step is None or c not in self._prev or group[c].state != STATE_TRACKING:
                return False
            return bool(np.linalg.norm(ext[c].R @ (group[c].p - self._prev[c][1]) - step) <= cfg.pull_gate_m)

        cams = [c for c in candidates if c == sel or consistent(c)]
        if len(cams) <= 1:
            return absolute[cams[0]] if cams else None
        w = np.array([max(conf[c], 1e-6) for c in cams])
        w = w / w.sum()
        R = sum(wi * absolute[c][0] for wi, c in zip(w, cams))
        p = sum(wi * absolute[c][1] for wi, c in zip(w, cams))
        return project_to_so3(R), p

    def _motion_source(self, group: Mapping[str, Observation], sel: str, conf: Mapping[str, float]) -> str:
        """The one camera whose increment this frame moves the fused pose ('' none)."""
        def continuous(c: str) -> bool:
            return c in self._prev and c in conf and group[c].state == STATE_TRACKING
        if continuous(sel):
            return sel
        others = [c for c in conf if c != sel and continuous(c)]
        return max(others, key=lambda c: conf[c]) if others else ''

    def _passthrough(self, group: Mapping[str, Observation], stamp_ns: int | None) -> FusedHand:
        cal = self.calibration
        obs = group.get(self.reference)
        if obs is None or not obs.has_hand:
            stamp = obs.stamp_ns if obs is not None else (stamp_ns or 0)
            return FusedHand(stamp_ns=stamp, state=STATE_LOST, camera='', handedness=self._handedness,
                             keypoints_wrist=self._keypoints, R=self.motion.R.copy(), p=self.motion.p.copy(),
                             pose_source=self._pose_source, confidence=0.0, calibration_state=cal.state,
                             calibration_progress=1.0, calibration_residual_deg=0.0)
        self._keypoints = obs.keypoints_wrist
        self._handedness = obs.handedness
        self._pose_source = obs.pose_source
        self.motion.anchor(obs.R if obs.R is not None else np.eye(3), obs.p if obs.p is not None else np.zeros(3))
        self.selected_count[self.reference] += 1
        return FusedHand(stamp_ns=obs.stamp_ns, state=obs.state, camera=self.reference, handedness=obs.handedness,
                         keypoints_wrist=obs.keypoints_wrist, R=self.motion.R.copy(), p=self.motion.p.copy(),
                         pose_source=obs.pose_source, confidence=float(obs.confidence),
                         calibration_state=cal.state, calibration_progress=1.0, calibration_residual_deg=0.0,
                         motion_camera=self.reference)


__all__ = ['FusionConfig', 'FusedHand', 'Fuser', 'STATE_LOST', 'STATE_TRACKING', 'STATE_REACQUIRED']
